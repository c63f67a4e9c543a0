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

/// Asserts that the message `m` names every one of `needles`.
pub fn assert_mentions(m: &str, needles: &[&str]) {
    for n in needles {
        assert!(m.contains(n), "`{n}` missing from: {m}");
    }
}

/// Asserts that `$result` is an `Err` of the `UrdfError` variant `$variant` whose message names
/// every one of `$needles`.
// Not every test crate asks for it.
#[allow(unused_macros)]
macro_rules! assert_urdf_err {
    ($result:expr, $variant:ident, $needles:expr) => {
        match $result {
            Err(e @ skidlab_urdf::UrdfError::$variant { .. }) => {
                common::assert_mentions(&e.to_string(), $needles)
            }
            other => panic!("expected {}, got {other:?}", stringify!($variant)),
        }
    };
}

/// The first warning of `v` that contains `needle`.
pub fn warning<'a>(v: &'a Vehicle, needle: &str) -> Option<&'a str> {
    v.warnings
        .iter()
        .map(|w| w.message.as_str())
        .find(|m| m.contains(needle))
}

/// True if one warning of `v` contains every one of `needles`.
pub fn warned(v: &Vehicle, needles: &[&str]) -> bool {
    v.warnings
        .iter()
        .any(|w| needles.iter().all(|n| w.message.contains(n)))
}

/// Asserts that one warning of `v` contains every one of `needles` (`yes`) or none does
/// (`!yes`), listing the warnings otherwise.
pub fn assert_warned(v: &Vehicle, needles: &[&str], yes: bool) {
    assert_eq!(warned(v, needles), yes, "{needles:?}: {:?}", v.warnings);
}

/// The six parameters (m, I, l_f, l_r, c, R) of two vehicles side by side.
pub fn param_pairs(a: &Vehicle, b: &Vehicle) -> [(&'static str, f64, f64); 6] {
    let (p, q) = (&a.params, &b.params);
    [
        ("m", p.m(), q.m()),
        ("I", p.i(), q.i()),
        ("l_f", p.l_f(), q.l_f()),
        ("l_r", p.l_r(), q.l_r()),
        ("c", p.c(), q.c()),
        ("R", p.r(), q.r()),
    ]
}
