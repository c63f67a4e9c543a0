//! The plant built from the URDF tree pass (skidlab-urdf fixtures): mixed axis conventions
//! all drive forward, the full CoM (lateral offset included) sets the settled loads, locked
//! rockers carry their wheels.

use std::path::{Path, PathBuf};

use skidlab_core::{Material, Plant, TerrainMap, WheelTorques};
use skidlab_physics::{DriveMode, PlanarPose, RapierOptions, RapierPlant};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../skidlab-urdf/tests/fixtures")
        .join(name)
}

fn asphalt() -> TerrainMap {
    TerrainMap::uniform(Material::preset("asphalt").expect("preset"))
}

fn plant(name: &str, drive: DriveMode) -> RapierPlant {
    let opts = RapierOptions {
        drive,
        ..RapierOptions::default()
    };
    match RapierPlant::from_urdf_path(fixture(name), asphalt(), PlanarPose::default(), opts) {
        Ok(p) => p,
        Err(e) => panic!("{name}: {e}"),
    }
}

/// The truth after `duration_s` of `name` with all four wheels at `w` [rad/s], and the rim
/// speed R w [m/s].
fn driven(name: &str, w: f64, duration_s: f64) -> (skidlab_core::PlantTruth, f64) {
    let mut p = plant(name, DriveMode::WheelSpeed([w; 4]));
    p.advance(&WheelTorques::default(), duration_s)
        .expect("drive");
    (p.truth(), p.vehicle().params.r() * w)
}

#[test]
fn mixed_axis_signs_all_drive_forward() {
    // deep_mixed_axes.urdf: FL and RL axes point along −y in the file, FR and RR along +y;
    // after normalisation the same positive speed on all four drives straight ahead.
    let (t, rim) = driven("deep_mixed_axes.urdf", 3.0, 2.0);
    // Rim speed 0.3 m/s; measured 0.2999 m/s after 2 s, |ω| below 1e-3 rad/s, |y| below 1 mm
    // (the 0.8 and 1.6 mrad axle misalignments of the file steer a little).
    assert!((t.vx_m_s - rim).abs() < 0.01 * rim, "{t:?}");
    assert!(t.x_m > 0.5, "{t:?}");
    assert!(t.omega_rad_s.abs() < 0.01, "{t:?}");
}

#[test]
fn settled_loads_follow_the_full_com() {
    // fixed_merge.urdf: the CoM is 3.57 cm left of the centre line: the left wheels carry
    // (0.25 + 0.0357) / 0.5 = 57 % of the weight, in the reader's loads and in rapier's.
    let p = plant("fixed_merge.urdf", DriveMode::Torque);
    let want = p.vehicle().static_loads_n;
    let got = p.static_loads_measured();
    let left = got[0] + got[2];
    let total: f64 = got.iter().sum();
    let want_left = (want[0] + want[2]) / want.iter().sum::<f64>();
    // Four rigid wheels make the split statically indeterminate diagonal by diagonal, but
    // the side split is set by the moment about x: measured within 0.5 % of the reader's.
    assert!(
        (left / total - want_left).abs() < 0.005,
        "left share {} vs {want_left} ({got:?})",
        left / total
    );
}

#[test]
fn wheels_on_locked_rockers_roll() {
    let (t, rim) = driven("rocker_mimic.urdf", 4.0, 1.0);
    assert!((t.vx_m_s - rim).abs() < 0.02 * rim, "{t:?}");
}
