//! Every URDF of `../shared/robots-real/` (manufacturers' and communities' files, unchanged)
//! through the reader, against the figures of that folder's README: mass exact; radius,
//! track and wheelbase within 1 %. Skipped, with a message, when the folder is absent.

use skidlab_urdf::{LoadOptions, UrdfError, Vehicle, load_vehicle};

mod common;

use common::real_dir;

/// (file, mass kg, wheel radius m, track m, wheelbase m, radius override) from the README
/// of robots-real. Leo's row there refers to a leo.urdf that is not in the folder: its figures
/// are read here from leo_sim.urdf by hand: wheel joints at x = 0.00263 ± 0.15256 m (rocker
/// origins plus the wheel origins, the left rocker yawed by π); the tyre is the larger of the
/// two cylinders (r 0.0625 m, 0.04485 m inboard of the joint along the axle), so the track
/// from the tyre centres is 2 (0.14167 + 0.08214 − 0.04485) = 0.35792 m (the joint origins
/// would give 0.44762, +25 %). The Scout Mini's wheels are mesh-only and the mesh is not in
/// the folder: its radius is the override 0.08 (README: the tyre in the mesh measures 0.080),
/// and its track the joint origins' 0.4165. Leo's mass is the exact sum of the file's values,
/// 1.584994 + 2 × 1.387336 + 4 × 0.283642 + 0.001237 = 5.495471 kg (the README rounds it to
/// 5.4955).
/// (file, mass kg, radius m, track m, wheelbase m, radius override m).
type Figures = (&'static str, f64, f64, f64, f64, Option<f64>);

const FIGURES: &[Figures] = &[
    ("husky.urdf", 56.582, 0.1651, 0.5708, 0.512, None),
    ("jackal.urdf", 18.432, 0.098, 0.37559, 0.262, None),
    ("pioneer3at.urdf", 27.4, 0.111, 0.394, 0.269, None),
    ("scout_mini.urdf", 72.0, 0.08, 0.4165, 0.46395, Some(0.08)),
    ("leo_sim.urdf", 5.495471, 0.0625, 0.35792, 0.30512, None),
];

fn load(dir: &std::path::Path, file: &str, radius: Option<f64>) -> Vehicle {
    let opts = LoadOptions {
        wheel_radius_m: radius,
        ..common::quiet()
    };
    common::load_or_panic(&dir.join(file), &opts, file)
}

fn within(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: got {got}, README {want} (tolerance {} %)",
        100.0 * rel
    );
}

#[test]
fn params_agree_with_the_readme() {
    let Some(dir) = real_dir() else { return };
    for &(file, m, r, track, wheelbase, radius) in FIGURES {
        let v = load(&dir, file, radius);
        let p = &v.params;
        within(&format!("{file} mass"), p.m(), m, 1e-9);
        within(&format!("{file} radius"), p.r(), r, 0.01);
        within(&format!("{file} track"), 2.0 * p.c(), track, 0.01);
        within(
            &format!("{file} wheelbase"),
            v.wheelbase_m(),
            wheelbase,
            0.01,
        );
        let sum: f64 = v.static_loads_n.iter().sum();
        within(&format!("{file} loads"), sum, m * 9.81, 1e-9);
        println!(
            "{file}: m {:.4} kg, r {:.4} m, track {:.5} m, wheelbase {:.5} m, lateral CoM \
             offset {:+.4} m, {} warning(s)",
            p.m(),
            p.r(),
            2.0 * p.c(),
            v.wheelbase_m(),
            v.lateral_offset_m,
            v.warnings.len()
        );
        for w in &v.warnings {
            println!("  warning: {w}");
        }
    }
}

#[test]
fn each_file_draws_the_warnings_its_quirks_deserve() {
    let Some(dir) = real_dir() else { return };
    let has = |v: &Vehicle, needles: &[&str]| {
        v.warnings
            .iter()
            .any(|w| needles.iter().all(|n| w.message.contains(n)))
    };
    // Husky: the mass is on inertial_link, 8.5 cm right of base_link's origin; 46 of 56.6 kg
    // gives -0.0692 m, 12 % of the track.
    let v = load(&dir, "husky.urdf", None);
    assert!(
        (v.lateral_offset_m + 0.0692).abs() < 5e-4,
        "{}",
        v.lateral_offset_m
    );
    assert!(has(&v, &["right of the middle", "1 %"]), "{:?}", v.warnings);
    assert!(v.chassis.links.iter().any(|l| l == "inertial_link"));
    assert!(has(&v, &["top_plate.stl", "no collision shape"]));
    // The static loads include the offset: the right wheels carry more.
    assert!(v.static_loads_n[1] > 1.5 * v.static_loads_n[0]);
    // Jackal: wheels hang from chassis_link (fixed under an empty base_link).
    let v = load(&dir, "jackal.urdf", None);
    assert_eq!(v.base_link, "base_link");
    assert!(v.chassis.links.iter().any(|l| l == "chassis_link"));
    // Pioneer 3-AT: 0.1 kg parts with 1 kg m^2, wheel spin inertia above m r^2, wheels three
    // joints deep (axles and hubs merged into the chassis).
    let v = load(&dir, "pioneer3at.urdf", None);
    assert!(has(&v, &["p3at_front_left_axle", "radius of gyration"]));
    assert!(has(&v, &["p3at_front_left_wheel", "above m r^2"]));
    assert!(v.chassis.links.iter().any(|l| l == "p3at_back_right_hub"));
    // Leo (sim): two revolute rockers, one mimicking the other, locked with a warning.
    let v = load(&dir, "leo_sim.urdf", None);
    let locked: Vec<&str> = v.locked_joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(locked, ["rocker_L_joint", "rocker_R_joint"]);
    assert!(has(
        &v,
        &["rocker_R_joint", "mimics `rocker_L_joint`", "locked at 0"]
    ));
    assert!(v.wheels.iter().all(|w| w.radius_source == "cylinder"));
    // Scout Mini: mixed axis signs with a 0.8 mrad tilt, spin inertia 7 m r^2.
    let v = load(&dir, "scout_mini.urdf", Some(0.08));
    let signs: Vec<f64> = v.wheels.iter().map(|w| w.axis_sign).collect();
    assert_eq!(signs, [-1.0, 1.0, -1.0, 1.0]);
    for w in &v.wheels {
        assert!(
            (w.axle_misalignment_rad - 7.96e-4).abs() < 1e-5,
            "{}",
            w.axle_misalignment_rad
        );
    }
    assert!(has(
        &v,
        &["front_left_wheel", "mrad off the chassis y axis"]
    ));
    assert!(has(&v, &["front_left_wheel_link", "above m r^2"]));
}

#[test]
fn scout_mini_without_its_mesh_names_the_mesh_and_the_override() {
    let Some(dir) = real_dir() else { return };
    let path = dir.join("scout_mini.urdf");
    common::assert_mesh_wheel_error(
        &path,
        &common::quiet(),
        &[
            "scout_mini.urdf",
            "package://scout_description/meshes/wheel.dae",
            "--wheel-radius",
            "wheel_radius_m",
            "--package-path",
        ],
    );
    // The default options read ROS_PACKAGE_PATH; without the mesh on it the error is the same.
    if std::env::var_os("ROS_PACKAGE_PATH").is_none() {
        assert!(matches!(
            load_vehicle(&path),
            Err(UrdfError::MeshWheel { .. })
        ));
    }
}
