//! The parameters derived from the two robots of `robots/`, against hand calculations from the
//! literal values of the URDF files, and the error of every bad input under
//! `tests/bad_inputs/urdf/`.

use std::path::{Path, PathBuf};

use skidlab_core::{GRAVITY_M_S2, WheelId};
use skidlab_urdf::{LoadOptions, UrdfError, Vehicle, load_vehicle, parse_vehicle};

mod common;

/// `robots/NAME` of the project.
fn robot_path(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots")).join(name)
}

fn robot(name: &str) -> Vehicle {
    common::load_or_panic(&robot_path(name), &LoadOptions::default(), name)
}

fn assert_close(what: &str, got: f64, want: f64) {
    common::assert_close(what, got, want, "hand calculation");
}

/// Everything a hand calculation needs, typed in from a URDF: chassis mass, chassis CoM x
/// (y = 0), chassis izz, wheel mass, wheel izz (about the wheel's own z axis, link frame =
/// base frame since the joints carry no rpy), wheel joint x (front +x_w, rear −x_w) and
/// y (±y_w), wheel radius.
struct Hand {
    m_chassis: f64,
    x_chassis: f64,
    z_chassis: f64,
    izz_chassis: f64,
    m_wheel: f64,
    izz_wheel: f64,
    x_w: f64,
    y_w: f64,
    r: f64,
}

/// l_f and l_r as typed in from the hand calculation's result.
fn assert_lengths(v: &Vehicle, l_f: f64, l_r: f64) {
    assert_close("l_f literal", v.params.l_f(), l_f);
    assert_close("l_r literal", v.params.l_r(), l_r);
}

/// The wheel izz of the file is the solid cylinder of the wheel's mass and radius and width
/// `width_m`: m (3 R² + w²) / 12.
fn assert_cylinder_izz(h: &Hand, width_m: f64) {
    assert_close(
        "cylinder izz",
        h.m_wheel * (3.0 * h.r * h.r + width_m * width_m) / 12.0,
        h.izz_wheel,
    );
}

fn check_against_hand(v: &Vehicle, h: &Hand) {
    // m: chassis + 4 wheels.
    let m = h.m_chassis + 4.0 * h.m_wheel;
    // CoM: the wheels are symmetric about the origin, so only the chassis moves it.
    let x_com = h.m_chassis * h.x_chassis / m;
    let z_com = h.m_chassis * h.z_chassis / m;
    // l_f, l_r from the axle positions.
    let l_f = h.x_w - x_com;
    let l_r = x_com + h.x_w;
    // I: own izz of each body plus m d² in the plane, d measured from the combined CoM.
    let i_chassis = h.izz_chassis + h.m_chassis * (h.x_chassis - x_com).powi(2);
    let i_front = h.izz_wheel + h.m_wheel * (l_f * l_f + h.y_w * h.y_w);
    let i_rear = h.izz_wheel + h.m_wheel * (l_r * l_r + h.y_w * h.y_w);
    let i = i_chassis + 2.0 * i_front + 2.0 * i_rear;

    let p = &v.params;
    assert_close("m", p.m(), m);
    assert_close("I", p.i(), i);
    assert_close("l_f", p.l_f(), l_f);
    assert_close("l_r", p.l_r(), l_r);
    assert_close("c", p.c(), h.y_w);
    assert_close("R", p.r(), h.r);
    assert_close("x_com", v.com_in_base_m[0], x_com);
    assert_close("y_com", v.com_in_base_m[1], 0.0);
    assert_close("z_com", v.com_in_base_m[2], z_com);
    assert_close("chassis mass", v.chassis_mass_kg, h.m_chassis);
    assert!(p.l_f() < p.l_r(), "CoM must be closer to the front axle");

    // Static loads (spec sec. 1) sum to m g and balance the moment about the CoM.
    let n = p.static_loads_n();
    assert_close("sum N", n.iter().sum::<f64>(), m * GRAVITY_M_S2);
    assert_close(
        "N_front",
        n[0],
        m * GRAVITY_M_S2 * l_r / (2.0 * (l_f + l_r)),
    );
    assert_close("N_rear", n[2], m * GRAVITY_M_S2 * l_f / (2.0 * (l_f + l_r)));
    let report = v.report();
    assert_close(
        "report loads",
        report.static_normal_load_n.front_left
            + report.static_normal_load_n.front_right
            + report.static_normal_load_n.rear_left
            + report.static_normal_load_n.rear_right,
        m * GRAVITY_M_S2,
    );
    assert_close("wheelbase", report.wheelbase_m, 2.0 * h.x_w);

    // Wheels in FL FR RL RR order, spinning about +y, at axle height z = 0.
    let names = [
        "front_left_wheel_joint",
        "front_right_wheel_joint",
        "rear_left_wheel_joint",
        "rear_right_wheel_joint",
    ];
    for ((w, id), name) in v.wheels.iter().zip(WheelId::ALL).zip(names) {
        assert_eq!(w.id, id);
        assert_eq!(w.joint_name, name);
        assert_eq!(w.link_name, name.replace("_joint", "_link"));
        let sx = if id.is_front() { 1.0 } else { -1.0 };
        let sy = if id.is_left() { 1.0 } else { -1.0 };
        assert_close("wheel x", w.origin_in_base_m[0], sx * h.x_w);
        assert_close("wheel y", w.origin_in_base_m[1], sy * h.y_w);
        assert_close("wheel z", w.origin_in_base_m[2], 0.0);
        assert_close("axis y", w.axis[1], 1.0);
        assert_close("wheel mass", w.mass_kg, h.m_wheel);
        assert_close("wheel radius", w.radius_m, h.r);
    }
}

#[test]
fn p3at_parameters_match_hand_calculation() {
    let v = robot("p3at.urdf");
    assert_eq!(v.name, "p3at");
    assert_eq!(v.base_link, "base_link");
    // Literal values of robots/p3at.urdf:
    //   base_link  mass 10.0, inertial origin (0.013, 0, 0.08), izz 0.212333
    //   wheels     mass 0.75, izz 0.0028328125, joints at (±0.13, ±0.2, 0), radius 0.11
    // By hand: m = 13, x_com = 0.13 / 13 = 0.01, l_f = 0.12, l_r = 0.14,
    //   I = 0.212333 + 10 · 0.003² + 2 (0.0028328125 + 0.75 (0.12² + 0.2²))
    //     + 2 (0.0028328125 + 0.75 (0.14² + 0.2²)) = 0.39475425 kg m².
    let h = Hand {
        m_chassis: 10.0,
        x_chassis: 0.013,
        z_chassis: 0.08,
        izz_chassis: 0.212333,
        m_wheel: 0.75,
        izz_wheel: 0.0028328125,
        x_w: 0.13,
        y_w: 0.2,
        r: 0.11,
    };
    check_against_hand(&v, &h);
    assert_close("I literal", v.params.i(), 0.39475425);
    assert_lengths(&v, 0.12, 0.14);
    // Front loads 13 · 9.81 · 0.14 / 0.52 / ... per wheel: 34.335 N; rear 29.43 N.
    let n = v.params.static_loads_n();
    assert_close("N_FL literal", n[0], 34.335);
    assert_close("N_RL literal", n[2], 29.43);
    // The wheel inertia in the file is the solid cylinder of R = 0.11, w = 0.095, m = 0.75.
    assert_cylinder_izz(&h, 0.095);
    assert_close("width", v.wheels[0].width_m, 0.095);
}

#[test]
fn husky_parameters_match_hand_calculation() {
    let v = robot("husky.urdf");
    assert_eq!(v.name, "husky");
    // Literal values of robots/husky.urdf:
    //   base_link  mass 39.6, inertial origin (0.032, 0, 0.115), izz 2.69412
    //   wheels     mass 2.6, izz 0.0205268895, joints at (±0.256, ±0.2775, 0), radius 0.165
    // By hand: m = 50, x_com = 39.6 · 0.032 / 50 = 0.025344, l_f = 0.230656, l_r = 0.281344.
    let h = Hand {
        m_chassis: 39.6,
        x_chassis: 0.032,
        z_chassis: 0.115,
        izz_chassis: 2.69412,
        m_wheel: 2.6,
        izz_wheel: 0.0205268895,
        x_w: 0.256,
        y_w: 0.2775,
        r: 0.165,
    };
    check_against_hand(&v, &h);
    assert_lengths(&v, 0.230656, 0.281344);
    assert_cylinder_izz(&h, 0.1143);
    assert_close("cylinder iyy", 2.6 * 0.165 * 0.165 / 2.0, 0.0353925);
}

#[test]
fn chassis_collision_is_clear_of_the_ground() {
    // base_link sits at z = R when the wheels touch the ground; every chassis collision box
    // must stay above z = -R in the base frame (it actually sits above the axles, z > 0).
    for name in ["p3at.urdf", "husky.urdf"] {
        let (robot, v) = match load_vehicle(&robot_path(name)) {
            Ok(x) => x,
            Err(e) => panic!("{e}"),
        };
        let base = robot
            .links
            .iter()
            .find(|l| l.name == "base_link")
            .expect("base_link");
        assert!(!base.collision.is_empty() && !base.visual.is_empty());
        for c in &base.collision {
            let skidlab_urdf::urdf_rs::Geometry::Box { size } = &c.geometry else {
                panic!("{name}: chassis collision must be a box");
            };
            let bottom = c.origin.xyz[2] - size[2] / 2.0;
            assert!(bottom > 0.0, "{name}: chassis bottom at {bottom} m");
            assert!(bottom > -v.params.r());
        }
    }
}

/// The bad-input corpus of the project.
const BAD_INPUTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/bad_inputs/urdf");

fn bad(name: &str) -> (String, Result<Vehicle, UrdfError>) {
    let path = Path::new(BAD_INPUTS).join(name);
    (
        path.display().to_string(),
        load_vehicle(&path).map(|(_, v)| v),
    )
}

/// Loads a bad input, checks the variant with `check`, that the message names the file and
/// contains every string of `mentions`.
fn expect_error(name: &str, check: impl Fn(&UrdfError) -> bool, mentions: &[&str]) {
    let (path, result) = bad(name);
    let err = match result {
        Ok(v) => panic!("{name}: expected an error, got {v:?}"),
        Err(e) => e,
    };
    assert!(check(&err), "{name}: wrong variant: {err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains(&path),
        "{name}: message does not name the file: {msg}"
    );
    for m in mentions {
        assert!(
            msg.contains(m),
            "{name}: message does not mention `{m}`: {msg}"
        );
    }
}

#[test]
fn missing_wheel_names_the_wheel() {
    expect_error(
        "missing_wheel.urdf",
        |e| matches!(e, UrdfError::MissingWheel { wheel: "rear_right", found_joints, .. } if found_joints.len() == 3),
        &["rear_right", "front_left_wheel_joint"],
    );
}

#[test]
fn three_wheels_is_missing_front_left() {
    expect_error(
        "three_wheels.urdf",
        |e| {
            matches!(
                e,
                UrdfError::MissingWheel {
                    wheel: "front_left",
                    ..
                }
            )
        },
        &["front_left", "front_wheel_joint"],
    );
}

#[test]
fn no_inertial_names_the_link() {
    expect_error(
        "no_inertial.urdf",
        |e| matches!(e, UrdfError::MissingInertial { link, .. } if link == "front_left_wheel_link"),
        &["front_left_wheel_link"],
    );
}

#[test]
fn zero_and_negative_mass() {
    expect_error(
        "zero_mass.urdf",
        |e| matches!(e, UrdfError::NonPositiveMass { link, value, .. } if link == "base_link" && *value == 0.0),
        &["base_link", "mass 0 kg"],
    );
    expect_error(
        "negative_mass.urdf",
        |e| matches!(e, UrdfError::NonPositiveMass { link, value, .. } if link == "rear_left_wheel_link" && *value == -0.75),
        &["rear_left_wheel_link", "-0.75"],
    );
}

#[test]
fn non_positive_definite_inertia() {
    expect_error(
        "bad_inertia.urdf",
        |e| matches!(e, UrdfError::InertiaNotPositiveDefinite { link, ixy, minors, .. } if link == "base_link" && *ixy == 0.2 && minors[1] < 0.0),
        &["base_link", "ixy = 0.2"],
    );
}

#[test]
fn zero_radius_and_mismatch() {
    expect_error(
        "zero_radius.urdf",
        |e| matches!(e, UrdfError::WheelRadius { link, value, .. } if link == "rear_left_wheel_link" && *value == 0.0),
        &["rear_left_wheel_link", "radius 0 m"],
    );
    expect_error(
        "radius_mismatch.urdf",
        |e| matches!(e, UrdfError::RadiusMismatch { radii_m, .. } if radii_m[1] == 0.115 && radii_m[0] == 0.11),
        &["front_right_wheel_link", "0.115"],
    );
}

#[test]
fn not_a_urdf() {
    for name in [
        "not_xml.urdf",
        "empty.urdf",
        "not_urdf.urdf",
        "truncated.urdf",
    ] {
        expect_error(
            name,
            |e| matches!(e, UrdfError::Parse { .. } | UrdfError::Syntax { .. }),
            &[],
        );
    }
}

#[test]
fn geometry_and_structure_errors() {
    expect_error(
        "fixed_wheel.urdf",
        |e| matches!(e, UrdfError::WheelJointType { joint, .. } if joint == "front_left_wheel_joint"),
        &["front_left_wheel_joint", "fixed"],
    );
    expect_error(
        "com_behind_rear_axle.urdf",
        |e| matches!(e, UrdfError::NotSkidSteer { .. }),
        &["l_r", "rear_left_wheel_joint"],
    );
    expect_error(
        "one_sided.urdf",
        |e| matches!(e, UrdfError::NotSkidSteer { .. }),
        &["front_right_wheel_joint", "0.25"],
    );
    expect_error(
        "vertical_axis.urdf",
        |e| matches!(e, UrdfError::NotSkidSteer { .. }),
        &["rear_left_wheel_joint"],
    );
    expect_error(
        "no_collision.urdf",
        |e| matches!(e, UrdfError::MissingCollision { link, .. } if link == "rear_right_wheel_link"),
        &["rear_right_wheel_link"],
    );
    expect_error(
        "unrotated_cylinder.urdf",
        |e| matches!(e, UrdfError::WheelGeometry { link, .. } if link == "front_right_wheel_link"),
        &["front_right_wheel_link", "1.5707963267948966"],
    );
    expect_error(
        "nan_origin.urdf",
        |e| matches!(e, UrdfError::NotFinite { value, .. } if value.is_nan()),
        &["rear_left_wheel_joint", "NaN"],
    );
    expect_error(
        "unknown_parent.urdf",
        |e| matches!(e, UrdfError::InvalidTree { .. }),
        &["rear_right_wheel_joint", "chassis"],
    );
    expect_error(
        "two_roots.urdf",
        |e| matches!(e, UrdfError::InvalidTree { .. }),
        &["sensor_link"],
    );
}

#[test]
fn every_bad_input_is_rejected() {
    // Every fixture in the directory must give an error (none may load, none may panic).
    let mut n = 0;
    for entry in std::fs::read_dir(BAD_INPUTS).expect("fixture dir") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "urdf") {
            n += 1;
            assert!(load_vehicle(&path).is_err(), "{} loaded", path.display());
        }
    }
    assert!(n >= 10, "only {n} bad inputs");
}

#[test]
fn missing_file_is_io_error() {
    let path = Path::new("/nonexistent/skidlab/robot.urdf");
    match load_vehicle(path) {
        Err(UrdfError::Io { path: p, .. }) => assert!(p.contains("robot.urdf")),
        other => panic!("expected Io, got {other:?}"),
    }
}

#[test]
fn mangled_inputs_never_panic() {
    // Every prefix (in steps) and a set of single-byte corruptions of a good file must give
    // Ok or Err, never a panic.
    let text = std::fs::read_to_string(robot_path("p3at.urdf")).expect("p3at");
    let bytes = text.as_bytes();
    for end in (0..bytes.len()).step_by(53) {
        let prefix = String::from_utf8_lossy(&bytes[..end]);
        let _ = parse_vehicle(&prefix, "prefix");
    }
    let replacements = [b'-', b'0', b'<', b'"', b'x', b' '];
    for (k, pos) in (0..bytes.len()).step_by(97).enumerate() {
        let mut b = bytes.to_vec();
        b[pos] = replacements[k % replacements.len()];
        let s = String::from_utf8_lossy(&b);
        let _ = parse_vehicle(&s, "mangled");
    }
}
