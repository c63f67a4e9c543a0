//! Physics plant of skidlab: the four-wheel URDF vehicle in rapier3d on a flat ground with
//! terrain-dependent Coulomb friction (spec secs. 1, 2, 8). This is the only crate that
//! depends on rapier3d; everything leaves it in `f64` through [`skidlab_core`] types.
//!
//! Build a [`RapierPlant`] from a URDF path, a [`skidlab_core::TerrainMap`], an initial
//! [`PlanarPose`] and [`RapierOptions`]; drive it through [`skidlab_core::Plant`]. The
//! settings and the measurements behind them are in `docs/physics.md`.

mod hooks;
mod options;
mod plant;

pub use options::{
    DriveMode, EDGE_MARGIN_M, Envelope, FrictionChoice, JointKind, RapierOptions,
    START_EDGE_MARGIN_M, SideCoupling, WheelGeometry, WheelInertia,
};
pub use plant::{Attitude, BuildError, PlanarPose, RapierPlant, WheelContact, chain_axles_error};
pub use skidlab_urdf::{Vehicle, WheelInfo};
