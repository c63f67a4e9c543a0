//! Reads a skid-steer robot from URDF and derives the parameters of the Caracciolo model
//! (spec `equations.md` sec. 1): mass m, yaw inertia I about the centre of mass, the axle
//! distances l_f and l_r, the half track c and the wheel radius R.
//!
//! One kinematic-tree pass serves the parameters and the physics plant: the four wheels are
//! found by structure (continuous joints whose child carries a collision), every other
//! joint is merged (fixed) or locked at zero (movable), and each rigid part's mass, centre of
//! mass, full inertia tensor and collision shapes are lumped in its own frame
//! ([`RigidPart`]). A positioned XML pass before urdf-rs gives errors with line and column
//! and limits the input (size, nesting depth).
//!
//! This is the only crate besides the physics crate that reads URDF; it re-exports
//! [`urdf_rs`] so that both use the same version.
//!
//! ```no_run
//! let (_robot, vehicle) =
//!     skidlab_urdf::load_vehicle(std::path::Path::new("robots/p3at.urdf"))?;
//! println!("m = {} kg, l_f = {} m", vehicle.params.m(), vehicle.params.l_f());
//! # Ok::<(), skidlab_urdf::UrdfError>(())
//! ```

// `UrdfError` carries every value its message names (the six inertia entries, the position):
// it is built once per failed load, so its size does not matter.
#![allow(clippy::result_large_err)]

mod dae;
mod derive;
mod error;
mod frame;
mod mesh;
mod plausible;
mod tree;
mod vehicle;
mod wheels;
pub mod xacro;
mod xml;

#[cfg(test)]
mod tests;

pub use error::UrdfError;
pub use urdf_rs;
pub use vehicle::{
    LoadOptions, LockedJoint, MAX_WHEEL_RADIUS_M, ParamsReport, PerWheel, Placement,
    RADIUS_TOLERANCE_M, RigidPart, Shape, ShapeKind, TorqueLimit, UrdfText, Vehicle, Warning,
    WheelInfo, load_vehicle, load_vehicle_with, parse_vehicle, parse_vehicle_with, read_limited,
    read_urdf, static_loads_n, vehicle_from_robot, vehicle_from_text, wheel_key,
};
pub use xml::{MAX_DEPTH, MAX_FILE_BYTES, Pos};
