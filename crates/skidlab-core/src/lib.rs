//! Shared vocabulary of skidlab (spec `equations.md` sec. 1): immutable model parameters
//! (MuJoCo's `mjModel` side), plain-data states and samples (the `mjData` side), and the
//! block traits that the simulator loop wires (Drake's plant / sensor / controller split).
//!
//! Symbols follow the spec; every field carries its unit in its name.

pub mod block;
pub mod ground;
pub mod io;
pub mod kinds;
pub mod kinematics;
pub mod num;
pub mod params;
pub mod process;
pub mod reference;
pub mod sgn;
pub mod stop;
pub mod terrain;

pub use block::{
    ControlTrace, Controller, Plant, PlantError, PlantTruth, PoseSample, RefSample, Reference,
    WheelTorques,
};
pub use ground::{FrictionRaster, GridSource, Ground, GroundError, HeightGrid};
pub use kinds::{
    ControllerChoice, ControllerKind, Discretisation, EstimatorKind, Eta2SourceKind,
    IntegratorKind, PlantKind, SideCoupling, UnknownKind, WheelContact,
};
pub use params::{GRAVITY_M_S2, ParamError, Slope, TerrainParams, VehicleParams, WheelId};
pub use reference::Trajectory;
pub use sgn::{sgn, sgn_reg};
pub use terrain::{Material, Region, RegionShape, TerrainMap};
