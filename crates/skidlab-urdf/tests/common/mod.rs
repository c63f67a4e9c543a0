//! Helpers shared by the integration tests of the URDF reader.
// Each test crate uses a part of this module.
#![allow(dead_code)]

use std::path::Path;

use skidlab_urdf::{LoadOptions, UrdfError, Vehicle, load_vehicle_with};

mod real_dir;
mod xacro_here;
// Not every test crate asks for them.
#[allow(unused_imports)]
pub use real_dir::real_dir;
#[allow(unused_imports)]
pub use xacro_here::xacro_available;

/// The loading options without `ROS_PACKAGE_PATH` (the machine's packages stay out).
pub fn quiet() -> LoadOptions {
    LoadOptions {
        use_ros_package_path: false,
        ..LoadOptions::default()
    }
}

/// The vehicle of the URDF at `path`; a panic naming `what` and the error otherwise.
pub fn load_or_panic(path: &Path, opts: &LoadOptions, what: &str) -> Vehicle {
    match load_vehicle_with(path, opts) {
        Ok((_, v)) => v,
        Err(e) => panic!("{what}: {e}"),
    }
}

/// Asserts |got − want| < 1e-9; `by` names where `want` comes from.
pub fn assert_close(what: &str, got: f64, want: f64, by: &str) {
    assert!((got - want).abs() < 1e-9, "{what}: got {got}, {by} {want}");
}

/// Asserts that loading the URDF at `path` fails on a mesh-only wheel with a message that
/// names every one of `needles`.
pub fn assert_mesh_wheel_error(path: &Path, opts: &LoadOptions, needles: &[&str]) {
    match load_vehicle_with(path, opts) {
        Err(e @ UrdfError::MeshWheel { .. }) => {
            let m = e.to_string();
            for n in needles {
                assert!(m.contains(n), "`{n}` missing from: {m}");
            }
        }
        other => panic!("expected MeshWheel, got {other:?}"),
    }
}
