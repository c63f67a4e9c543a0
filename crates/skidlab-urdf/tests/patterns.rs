//! The patterns of real ROS description packages, each in a small URDF of `tests/fixtures/`
//! written for skidlab, against hand calculations: fixed joints merged with the full inertia
//! tensor, massless and prefixed links, a base_footprint root, wheels three joints deep with
//! mixed axis conventions, rockers locked at zero, tyres offset along the axle, mesh-only
//! wheels, implausible values, stray text, input limits.

use std::path::{Path, PathBuf};

use skidlab_core::GRAVITY_M_S2;
use skidlab_urdf::{
    LoadOptions, UrdfError, Vehicle, load_vehicle, load_vehicle_with, parse_vehicle,
};

#[macro_use]
mod common;

use common::{quiet, warned};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn load(name: &str, opts: &LoadOptions) -> Vehicle {
    common::load_or_panic(&fixture(name), opts, name)
}

fn close(what: &str, got: f64, want: f64) {
    common::assert_close(what, got, want, "by hand");
}

#[test]
fn fixed_children_are_merged_with_their_full_inertia_tensor() {
    let v = load("fixed_merge.urdf", &quiet());
    // Reference link: the prefixed base link (the root is the footprint).
    assert_eq!(v.base_link, "acme_base_link");
    assert_eq!(
        v.chassis.links,
        [
            "acme_base_link",
            "acme_base_footprint",
            "acme_inertial_link",
            "acme_imu_link"
        ]
    );
    // acme_inertial_link: 10 kg, CoM (0.02, 0, 0) in its frame, which sits at (0.05, 0.03,
    // 0.1) yawed by +90°: CoM (0.05, 0.05, 0.1) in the base frame. Its tensor rotated by
    // Rz(90°): ixx' = iyy = 0.2, iyy' = ixx = 0.1, izz' = 0.3, ixy' = −ixy = −0.01,
    // ixz' = −iyz = −0.03, iyz' = ixz = 0.02.
    let c = &v.chassis;
    close("chassis mass", c.mass_kg, 10.0);
    for (k, want) in [0.05, 0.05, 0.1].iter().enumerate() {
        close("chassis com", c.com_m[k], *want);
    }
    let want = [[0.2, -0.01, -0.03], [-0.01, 0.1, 0.02], [-0.03, 0.02, 0.3]];
    for a in 0..3 {
        for b in 0..3 {
            close("chassis tensor", c.inertia_kgm2[a][b], want[a][b]);
        }
    }
    // Full CoM with four 1 kg wheels at (±0.2, ±0.25, 0): m = 14.
    let m = 14.0;
    let (x, y) = (0.5 / m, 0.5 / m);
    close("x_com", v.com_in_base_m[0], x);
    close("y_com", v.com_in_base_m[1], y);
    close("z_com", v.com_in_base_m[2], 1.0 / m);
    let sq = |dx: f64, dy: f64| dx * dx + dy * dy;
    let i = 0.3
        + 10.0 * sq(0.05 - x, 0.05 - y)
        + [(0.2, 0.25), (0.2, -0.25), (-0.2, 0.25), (-0.2, -0.25)]
            .iter()
            .map(|&(wx, wy)| 0.003 + sq(wx - x, wy - y))
            .sum::<f64>();
    let p = &v.params;
    close("I", p.i(), i);
    close("l_f", p.l_f(), 0.2 - x);
    close("l_r", p.l_r(), 0.2 + x);
    close("c", p.c(), 0.25);
    // Lateral offset y = 0.0357 m > 1 % of the 0.5 m track: warned, and in the loads.
    close("lateral offset", v.lateral_offset_m, y);
    assert!(
        warned(&v, &["left of the middle", "1 %"]),
        "{:?}",
        v.warnings
    );
    let w = m * GRAVITY_M_S2;
    let front = (x + 0.2) / 0.4;
    let left = (y + 0.25) / 0.5;
    close("N_FL", v.static_loads_n[0], w * front * left);
    close(
        "N_RR",
        v.static_loads_n[3],
        w * (1.0 - front) * (1.0 - left),
    );
    // No effort limits: the torque limit is the scaled m g R.
    assert_eq!(v.torque_limit.source, "scaled");
    close("limit", v.torque_limit.side_nm, w * 0.1);
}

#[test]
// 3.14 and 1.57 are the fixture's deliberately inexact angles.
#[allow(clippy::approx_constant)]
fn deep_wheels_with_mixed_axes_are_normalised() {
    let v = load("deep_mixed_axes.urdf", &quiet());
    assert_eq!(v.base_link, "rover_base_link");
    // Axles (0.1 kg) and massless hubs are merged into the chassis: 5 + 4 × 0.1.
    close("chassis mass", v.chassis_mass_kg, 5.4);
    close("mass", v.params.m(), 9.4);
    assert!(v.chassis.links.iter().any(|l| l == "rover_rear_left_hub"));
    let names: Vec<&str> = v.wheels.iter().map(|w| w.joint_name.as_str()).collect();
    assert_eq!(
        names,
        [
            "rover_front_left_wheel_joint",
            "rover_front_right_wheel_joint",
            "rover_rear_left_wheel_joint",
            "rover_rear_right_wheel_joint"
        ]
    );
    // FL: roll −1.57 with axis −z gives −y; FR: roll +1.57 with −z gives +y; RL: yaw 3.14
    // with +y gives −y; RR: +y.
    let signs: Vec<f64> = v.wheels.iter().map(|w| w.axis_sign).collect();
    assert_eq!(signs, [-1.0, 1.0, -1.0, 1.0]);
    // Misalignment: |1.57 − π/2| = 0.796 mrad, |3.14 − π| = 1.593 mrad, 0 for RR.
    let mis: Vec<f64> = v.wheels.iter().map(|w| w.axle_misalignment_rad).collect();
    let half_pi_gap = std::f64::consts::FRAC_PI_2 - 1.57;
    let pi_gap = std::f64::consts::PI - 3.14;
    for (got, want) in mis.iter().zip([half_pi_gap, half_pi_gap, pi_gap, 0.0]) {
        assert!((got - want).abs() < 1e-9, "{mis:?}");
    }
    assert!(warned(&v, &["rover_rear_left_wheel_joint", "mrad off"]));
    assert!(!warned(&v, &["rover_rear_right_wheel_joint", "mrad off"]));
    // Every forward axis in the base frame is +y.
    for w in &v.wheels {
        assert!(w.axis[1] * w.axis_sign > 0.999, "{:?}", w.axis);
    }
    // Wheels at y = ±(0.2 + 0.03): track 0.46; wheelbase 0.4; radius 0.1.
    close("c", v.params.c(), 0.23);
    close("wheelbase", v.wheelbase_m(), 0.4);
    close("r", v.params.r(), 0.1);
}

#[test]
fn rockers_are_locked_and_the_tyre_sets_radius_and_track() {
    let v = load("rocker_mimic.urdf", &quiet());
    let locked: Vec<(&str, Option<&str>)> = v
        .locked_joints
        .iter()
        .map(|j| (j.name.as_str(), j.mimics.as_deref()))
        .collect();
    assert_eq!(
        locked,
        [
            ("rocker_L_joint", None),
            ("rocker_R_joint", Some("rocker_L_joint"))
        ]
    );
    assert!(warned(
        &v,
        &["revolute joint `rocker_L_joint`", "locked at 0"]
    ));
    assert!(warned(&v, &["rocker_R_joint", "mimics `rocker_L_joint`"]));
    // The base link is the reference although the footprint is the root.
    assert_eq!(v.base_link, "base_link");
    // The larger cylinder is the tyre.
    close("r", v.params.r(), 0.06);
    // Left wheels: rocker at y = 0.12 yawed by π, wheel origin y = −0.08 in the rocker, so
    // the joint is at y = 0.2; the tyre is 0.03 along the wheel's +y, i.e. −y in the base:
    // 0.17. Right: −0.12 − 0.08 + 0.03 = −0.17. Track 0.34 (joint origins: 0.40).
    close("c", v.params.c(), 0.17);
    for w in &v.wheels {
        close("joint |y|", w.origin_in_base_m[1].abs(), 0.2);
        close("contact z", w.contact_in_base_m[2], -0.04 - 0.08 - 0.06);
    }
    // Wheelbase: 0.15 on each side of the rocker pivots, mirrored by the yaw.
    close("wheelbase", v.wheelbase_m(), 0.3);
    // The missing meshes do not stop the derivation.
    assert!(warned(&v, &["wheel_outline.stl", "no collision shape"]));
    assert!(warned(&v, &["chassis.stl", "no collision shape"]));
    // Effort 2 N m per wheel: 4 N m per side.
    assert_eq!(v.torque_limit.source, "urdf effort");
    close("limit", v.torque_limit.side_nm, 4.0);
}

#[test]
fn mesh_only_wheels_need_the_mesh_or_a_radius() {
    // Without the package folder: a clear error naming the mesh and the overrides.
    common::assert_mesh_wheel_error(
        &fixture("mesh_wheels.urdf"),
        &quiet(),
        &[
            "mesh_wheels.urdf",
            "wheel.stl",
            "--wheel-radius",
            "--package-path",
        ],
    );
    // With it: the radius from the mesh vertices (16-gon of radius 0.09), the tread centre
    // 0.015 outboard (mesh spans −0.02 .. 0.05 along the axle).
    let opts = LoadOptions {
        package_paths: vec![fixture("packages")],
        ..quiet()
    };
    let v = load("mesh_wheels.urdf", &opts);
    // Vertices are f32 in mesh-loader: 0.09 is 0.0900000036.
    assert!((v.params.r() - 0.09).abs() < 1e-6, "r = {}", v.params.r());
    assert!(v.wheels[0].radius_source.starts_with("mesh bounds"));
    assert!((v.params.c() - 0.215).abs() < 1e-6, "c = {}", v.params.c());
    let signs: Vec<f64> = v.wheels.iter().map(|w| w.axis_sign).collect();
    assert_eq!(signs, [1.0, -1.0, 1.0, -1.0]);
    // The chassis mesh is not in the package: a warning, no shape.
    assert!(warned(&v, &["chassis.dae", "no collision shape"]));
    // With a radius instead: track from the joint origins, said so.
    let opts = LoadOptions {
        wheel_radius_m: Some(0.09),
        ..quiet()
    };
    let v = load("mesh_wheels.urdf", &opts);
    close("r override", v.params.r(), 0.09);
    close("c from joints", v.params.c(), 0.2);
    assert!(warned(&v, &["radius 0.09 m given", "joint origin"]));
    // A bad override is refused.
    let opts = LoadOptions {
        wheel_radius_m: Some(-1.0),
        ..quiet()
    };
    assert!(matches!(
        load_vehicle_with(&fixture("mesh_wheels.urdf"), &opts),
        Err(UrdfError::Option { .. })
    ));
}

#[test]
fn implausible_values_and_stray_text_are_warned_not_fatal() {
    let v = load("implausible.urdf", &quiet());
    assert!(
        warned(&v, &["sonar", "radius of gyration"]),
        "{:?}",
        v.warnings
    );
    assert!(warned(&v, &["front_left_wheel_link", "above m r^2"]));
    let stray = v
        .warnings
        .iter()
        .find(|w| w.message.contains("text `0`"))
        .expect("stray text warned");
    // The `0` after <geometry> on line 15 of the fixture.
    let at = stray.at.expect("position");
    assert_eq!((at.line, at.column), (15, 17), "{stray}");
}

#[test]
fn locking_a_joint_on_request_keeps_it_from_being_a_wheel() {
    let text = std::fs::read_to_string(fixture("implausible.urdf")).expect("fixture");
    // A fifth continuous joint with a round collision (a spinning sensor): ambiguous...
    let extra = r#"<link name="spinner"><inertial><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
        <collision><geometry><sphere radius="0.03"/></geometry></collision></link>
        <joint name="spinner_joint" type="continuous"><parent link="base_link"/><child link="spinner"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/></joint></robot>"#;
    let text = text.replace("</robot>", extra);
    assert_urdf_err!(
        parse_vehicle(&text, "five.urdf"),
        NotSkidSteer,
        &["spinner_joint", "--lock-joint"]
    );
    // ...until it is locked.
    let opts = LoadOptions {
        lock_joints: vec!["spinner_joint".into()],
        ..quiet()
    };
    let (_, v) = skidlab_urdf::parse_vehicle_with(&text, "five.urdf", None, &opts).expect("loads");
    assert_eq!(v.locked_joints.len(), 1);
    assert!(v.locked_joints[0].on_request);
    assert!(v.chassis.links.iter().any(|l| l == "spinner"));
    // An unknown joint name is refused.
    let opts = LoadOptions {
        lock_joints: vec!["nope".into()],
        ..quiet()
    };
    assert!(matches!(
        skidlab_urdf::parse_vehicle_with(&text, "five.urdf", None, &opts),
        Err(UrdfError::UnknownLockJoint { name, known, .. })
            if name == "nope" && known.iter().any(|j| j == "spinner_joint")
    ));
}

#[test]
fn not_positive_definite_inertia_names_link_and_line() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad_inputs/urdf/bad_inertia.urdf");
    let err = load_vehicle(&path).expect_err("not PD");
    let m = err.to_string();
    let UrdfError::InertiaNotPositiveDefinite { at, .. } = &err else {
        panic!("{err:?}");
    };
    // `:line:column` of the <inertia> element follows the file name.
    assert!(at.starts_with(':') && at.len() > 3, "{at}");
    assert!(m.contains(&format!("bad_inertia.urdf{at}")), "{m}");
}

#[test]
fn parse_errors_give_line_column_and_element() {
    let text = "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n  <link name=\"a\">\n    <inertial><origin xyz=\"0 0\"/></inertial>\n  </link>\n</robot>\n";
    let m = parse_vehicle(text, "short.urdf")
        .expect_err("bad xyz")
        .to_string();
    assert!(m.starts_with("short.urdf:4:15: in <origin>"), "{m}");
    assert!(m.contains("xyz=\"0 0\""), "{m}");
    let text = "<robot name=\"r\">\n  <link name=\"a\">\n  </joint>\n</robot>";
    let m = parse_vehicle(text, "tags.urdf")
        .expect_err("mismatch")
        .to_string();
    assert!(m.starts_with("tags.urdf:3:"), "{m}");
    let text = "<robot name=\"r\">\n<joint name=\"j\" type=\"hinge\"/></robot>";
    let m = parse_vehicle(text, "type.urdf")
        .expect_err("type")
        .to_string();
    assert!(m.contains("type.urdf:2:1") && m.contains("hinge"), "{m}");
}

#[test]
fn input_limits() {
    // 30 000-deep nesting: refused by the streaming pass, no stack overflow.
    let n = 30_000;
    let text = format!(
        "<robot name=\"deep\">{}{}</robot>",
        "<gazebo>".repeat(n),
        "</gazebo>".repeat(n)
    );
    let m = parse_vehicle(&text, "deep.urdf")
        .expect_err("deep")
        .to_string();
    assert!(
        m.contains("deep.urdf:1:") && m.contains("nested deeper"),
        "{m}"
    );
    // Above the size limit, and not a regular file.
    let dir = std::env::temp_dir().join(format!("skidlab-urdf-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let big = dir.join("big.urdf");
    let pad = " ".repeat(1 << 20);
    let mut s = String::from("<robot name=\"big\">");
    for _ in 0..9 {
        s.push_str(&pad);
    }
    s.push_str("</robot>");
    std::fs::write(&big, s).expect("write");
    assert!(matches!(
        load_vehicle(&big),
        Err(UrdfError::TooLarge { .. })
    ));
    assert!(matches!(
        load_vehicle(&dir),
        Err(UrdfError::NotRegularFile { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_light_fixed_link_with_zero_inertia_is_a_point_mass() {
    // As in /tmp/probe panther_zero_inertia_imu.urdf (Husarion Panther with a 0.05 kg IMU
    // whose inertia components are all 0): accepted, warned, its mass counted.
    let text = std::fs::read_to_string(fixture("fixed_merge.urdf")).expect("read");
    let zero = r#"<inertial><origin xyz="0.1 0 0"/><mass value="0.05"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    let imu = text.replace(
        r#"<link name="acme_imu_link"/>"#,
        &format!("<link name=\"acme_imu_link\">\n    {zero}\n  </link>"),
    );
    let (_, v) = skidlab_urdf::parse_vehicle_with(&imu, "imu.urdf", None, &quiet()).expect("loads");
    close("chassis mass", v.chassis.mass_kg, 10.05);
    let w = v
        .warnings
        .iter()
        .find(|w| w.message.contains("point mass"))
        .expect("warned");
    assert!(
        w.message.contains("acme_imu_link") && w.message.contains("acme_imu_joint"),
        "{w}"
    );
    assert_eq!(w.at.map(|p| p.line), Some(22));
    // The same on a wheel link, which spins on its own joint: refused, saying why.
    let wheel = text.replacen(
        r#"<inertia ixx="0.003" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.003"/>"#,
        r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
        1,
    );
    assert_ne!(wheel, text);
    assert_urdf_err!(
        skidlab_urdf::parse_vehicle_with(&wheel, "wheel.urdf", None, &quiet()),
        InertiaNotPositiveDefinite,
        &[
            "acme_front_left_wheel_link",
            "moves on its own continuous joint",
            "point mass"
        ]
    );
}
