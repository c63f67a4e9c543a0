//! Unit tests of the tree pass on a tricky robot written here.

use crate::{UrdfError, parse_vehicle};

const TOL: f64 = 1e-12;

fn inertial(m: f64, xyz: &str, rpy: &str, d: [f64; 3]) -> String {
    format!(
        r#"<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{m}"/>
           <inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial>"#,
        d[0], d[1], d[2]
    )
}

fn wheel(
    link: &str,
    joint: &str,
    kind: &str,
    xyz: &str,
    rpy: &str,
    axis: &str,
    shape: &str,
) -> String {
    format!(
        r#"<link name="{link}">{}
             <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
             <geometry>{shape}</geometry></collision></link>
           <joint name="{joint}" type="{kind}"><parent link="axle_mount"/><child link="{link}"/>
             <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/><limit lower="-10" upper="10" effort="10" velocity="10"/></joint>"#,
        inertial(0.5, "0 0 0", "0 0 0", [0.002, 0.003, 0.002])
    )
}

/// A robot that exercises fixed joints, joint and inertial rpy, a root that is not
/// base_link, mirrored left wheels (yaw π, axis −y), `back`/no-`_joint` names, a revolute
/// wheel and a sphere wheel.
fn tricky() -> String {
    let cyl = r#"<cylinder radius="0.1" length="0.05"/>"#;
    let pi = std::f64::consts::PI;
    format!(
        r#"<?xml version="1.0"?><robot name="tricky">
          <link name="base_footprint">{fp}</link>
          <link name="base_link">{base}</link>
          <link name="payload">{payload}</link>
          <link name="axle_mount">{mount}</link>
          <joint name="footprint_joint" type="fixed"><parent link="base_footprint"/><child link="base_link"/><origin xyz="0 0 0.1"/></joint>
          <joint name="payload_joint" type="fixed"><parent link="base_link"/><child link="payload"/><origin xyz="0.05 0 0.1" rpy="0 0 {h}"/></joint>
          <joint name="mount_joint" type="fixed"><parent link="base_link"/><child link="axle_mount"/></joint>
          {fl}{fr}{rl}{rr}
        </robot>"#,
        fp = inertial(0.1, "0 0 0", "0 0 0", [1e-3, 1e-3, 1e-3]),
        base = inertial(5.0, "0.02 0 0.05", "0 0 0", [0.1, 0.2, 0.3]),
        payload = inertial(
            1.0,
            "0.02 0 0",
            "1.5707963267948966 0 0",
            [0.01, 0.02, 0.03]
        ),
        mount = inertial(0.5, "0 0 0", "0 0 0", [1e-3, 1e-3, 1e-3]),
        h = std::f64::consts::FRAC_PI_2,
        fl = wheel(
            "wfl",
            "front_left_wheel",
            "continuous",
            "0.2 0.25 0",
            &format!("0 0 {pi}"),
            "0 -1 0",
            cyl
        ),
        fr = wheel(
            "wfr",
            "front_right_wheel",
            "revolute",
            "0.2 -0.25 0",
            "0 0 0",
            "0 1 0",
            cyl
        ),
        rl = wheel(
            "wrl",
            "back_left_wheel",
            "continuous",
            "-0.2 0.25 0",
            &format!("0 0 {pi}"),
            "0 -1 0",
            cyl
        ),
        rr = wheel(
            "wrr",
            "back_right_wheel",
            "continuous",
            "-0.2 -0.25 0",
            "0 0 0",
            "0 1 0",
            r#"<sphere radius="0.1"/>"#
        ),
    )
}

#[test]
fn fixed_joints_rpy_and_mirrored_wheels() {
    let (_, v) = parse_vehicle(&tricky(), "tricky").expect("tricky loads");
    assert_eq!(v.base_link, "base_link");
    // Hand calculation, base_link frame. Link CoMs:
    //   base_footprint 0.1 kg at (0, 0, -0.1)          (root, 0.1 below base_link)
    //   base_link      5.0 kg at (0.02, 0, 0.05)
    //   payload        1.0 kg at (0.05, 0, 0.1) + Rz(90°)(0.02, 0, 0) = (0.05, 0.02, 0.1)
    //   axle_mount     0.5 kg at (0, 0, 0)
    //   wheels         0.5 kg each at (±0.2, ±0.25, 0)
    let m = 0.1 + 5.0 + 1.0 + 0.5 + 4.0 * 0.5;
    let x = (5.0 * 0.02 + 1.0 * 0.05) / m;
    let y = (1.0 * 0.02) / m;
    let z = (0.1 * -0.1 + 5.0 * 0.05 + 1.0 * 0.1) / m;
    // Own izz: payload rotated by Rz(90°) Rx(90°): its z row is (0, 1, 0), so izz = iyy
    // = 0.02; wheels yawed by 180° keep izz = 0.002.
    let sq = |dx: f64, dy: f64| dx * dx + dy * dy;
    let i = 1e-3
        + 0.1 * sq(-x, -y)
        + 0.3
        + 5.0 * sq(0.02 - x, -y)
        + 0.02
        + 1.0 * sq(0.05 - x, 0.02 - y)
        + 1e-3
        + 0.5 * sq(-x, -y)
        + [(0.2, 0.25), (0.2, -0.25), (-0.2, 0.25), (-0.2, -0.25)]
            .iter()
            .map(|&(wx, wy)| 0.002 + 0.5 * sq(wx - x, wy - y))
            .sum::<f64>();
    let p = &v.params;
    assert!((p.m() - m).abs() < TOL);
    assert!((v.com_in_base_m[0] - x).abs() < TOL);
    assert!((v.com_in_base_m[1] - y).abs() < TOL);
    assert!((v.com_in_base_m[2] - z).abs() < TOL);
    assert!((p.i() - i).abs() < TOL, "I = {} vs {i}", p.i());
    assert!((p.l_f() - (0.2 - x)).abs() < TOL);
    assert!((p.l_r() - (x + 0.2)).abs() < TOL);
    assert!((p.c() - 0.25).abs() < TOL);
    assert!((p.r() - 0.1).abs() < TOL);
    // Everything but the wheels is the chassis: footprint, base, payload, axle mount.
    assert!((v.chassis_mass_kg - 6.6).abs() < TOL);
    assert_eq!(
        v.chassis.links,
        ["base_link", "base_footprint", "payload", "axle_mount"]
    );
    for w in &v.wheels {
        assert!(
            (w.axis[1] - 1.0).abs() < TOL,
            "{}: axis {:?}",
            w.joint_name,
            w.axis
        );
        assert_eq!(w.mass_kg, 0.5);
    }
    assert_eq!(v.wheels[2].joint_name, "back_left_wheel");
    assert_eq!(v.wheels[3].width_m, 0.2);
}

#[test]
fn wheels_are_found_by_structure_not_by_name() {
    // Joint names that say nothing: the positions decide, and a fixed part named like a wheel
    // is not one.
    let text = tricky()
        .replace("\"front_left_wheel\"", "\"j1\"")
        .replace("\"front_right_wheel\"", "\"j2\"")
        .replace("\"back_left_wheel\"", "\"j3\"")
        .replace("\"back_right_wheel\"", "\"j4\"")
        .replace(
            "</robot>",
            r#"<link name="cover"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
               <joint name="front_left_wheel_cover" type="fixed"><parent link="base_link"/><child link="cover"/></joint></robot>"#,
        );
    let (_, v) = parse_vehicle(&text, "t").expect("loads");
    let names: Vec<&str> = v.wheels.iter().map(|w| w.joint_name.as_str()).collect();
    assert_eq!(names, ["j1", "j2", "j3", "j4"]);
}

#[test]
fn wheel_on_a_movable_link_is_locked_with_a_warning() {
    // Hang the wheels from a revolute link: it is locked at zero and named in a warning.
    let text = tricky().replace(
        r#"<joint name="mount_joint" type="fixed">"#,
        r#"<joint name="mount_joint" type="revolute"><limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
    );
    let (_, v) = parse_vehicle(&text, "t").expect("loads");
    assert_eq!(v.locked_joints.len(), 1);
    assert_eq!(v.locked_joints[0].name, "mount_joint");
    assert!(
        v.warnings
            .iter()
            .any(|w| mentions_all(&w.message, &["mount_joint", "locked"])),
        "{:?}",
        v.warnings
    );
    assert!(v.warnings[0].at.is_some());
}

/// The reason of the `InvalidTree` error that `urdf` gives (panics on anything else).
fn invalid_tree_reason(urdf: &str) -> String {
    match parse_vehicle(urdf, "t") {
        Err(UrdfError::InvalidTree { reason, .. }) => reason,
        other => panic!("{other:?}"),
    }
}

/// The tricky robot with one more fixed joint from `parent` to `child`.
fn with_extra_joint(parent: &str, child: &str) -> String {
    tricky().replace(
        "</robot>",
        &format!(
            r#"<joint name="extra" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint></robot>"#
        ),
    )
}

#[test]
fn duplicate_names_and_loops() {
    let dup = tricky().replace(r#"<link name="payload">"#, r#"<link name="axle_mount">"#);
    invalid_tree_reason(&dup);
    assert!(invalid_tree_reason(&with_extra_joint("base_link", "payload")).contains("payload"));
    invalid_tree_reason(&with_extra_joint("base_footprint", "base_footprint"));
    invalid_tree_reason(&with_extra_joint("payload", "base_footprint"));
}

#[test]
fn messages_name_source_link_and_value() {
    let text = tricky().replace(r#"<mass value="1"/>"#, r#"<mass value="-2.5"/>"#);
    let err = parse_vehicle(&text, "robots/tricky.urdf").expect_err("negative mass");
    let msg = err.to_string();
    assert!(
        msg.contains("robots/tricky.urdf") && msg.contains("payload") && msg.contains("-2.5"),
        "{msg}"
    );
}

#[test]
fn other_urdf_rs_errors_carry_the_line_of_the_refused_element() {
    // URDF 1.1 refuses an origin with both rpy and quat_xyzw; the pass does not check it,
    // urdf-rs does, and the joint it is in is found by parsing each element alone.
    let text = tricky()
        .replace(
            r#"<robot name="tricky">"#,
            r#"<robot name="tricky" version="1.1">"#,
        )
        .replace(
            r#"<origin xyz="0 0 0.1"/></joint>"#,
            r#"<origin xyz="0 0 0.1" rpy="0 0 0" quat_xyzw="0 0 0 1"/></joint>"#,
        );
    let err = parse_vehicle(&text, "q.urdf").expect_err("rpy and quat");
    let m = err.to_string();
    assert!(matches!(err, UrdfError::Syntax { line: 10, .. }), "{m}");
    assert!(
        m.starts_with("q.urdf:10:11: in <joint>: joint `footprint_joint`: urdf-rs:")
            && m.contains("quat_xyzw"),
        "{m}"
    );
}

#[test]
fn repeated_limit_and_second_shape_are_warned_and_the_first_used() {
    let text = tricky()
        .replace(
            r#"<limit lower="-10" upper="10" effort="10" velocity="10"/>"#,
            r#"<limit lower="-10" upper="10" effort="10" velocity="10"/><limit effort="99" velocity="1"/>"#,
        )
        .replacen(
            r#"<geometry><cylinder radius="0.1" length="0.05"/>"#,
            r#"<geometry><cylinder radius="0.1" length="0.05"/><box size="9 9 9"/>"#,
            1,
        );
    let (_, v) = parse_vehicle(&text, "t").expect("loads");
    assert_eq!(v.torque_limit.side_nm, 20.0);
    assert!((v.params.r() - 0.1).abs() < TOL);
    let dup: Vec<&str> = v
        .warnings
        .iter()
        .filter(|w| w.message.contains("used the first"))
        .map(|w| w.message.as_str())
        .collect();
    assert_eq!(dup.len(), 5, "{dup:?}");
    assert!(
        dup.iter().any(|m| m.contains("second shape <box>")),
        "{dup:?}"
    );
}

#[test]
fn mimic_and_rangeless_revolute_wheels_are_warned() {
    // A mimic on a continuous wheel (as in scout_v2 with the rear wheels mimicking the front
    // ones) and a revolute wheel with lower = upper: both stay wheels, each named in a warning
    // with the line of its joint.
    let text = tricky()
        .replacen(
            r#"<axis xyz="0 -1 0"/>"#,
            r#"<axis xyz="0 -1 0"/><mimic joint="back_left_wheel" multiplier="2"/>"#,
            1,
        )
        .replacen(
            r#"type="revolute"><parent link="axle_mount"/><child link="wfr"/>
             <origin xyz="0.2 -0.25 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10" upper="10""#,
            r#"type="revolute"><parent link="axle_mount"/><child link="wfr"/>
             <origin xyz="0.2 -0.25 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0""#,
            1,
        );
    let (_, v) = parse_vehicle(&text, "t").expect("loads");
    assert!(v.locked_joints.is_empty());
    let warned = |needle: &str| {
        v.warnings
            .iter()
            .find(|w| w.message.contains(needle))
            .unwrap_or_else(|| panic!("no warning with `{needle}`: {:?}", v.warnings))
    };
    let mimic = warned("<mimic");
    assert!(
        mimic.message.contains("`front_left_wheel`")
            && mimic.message.contains("back_left_wheel")
            && mimic.message.contains("multiplier 2")
            && mimic.at.is_some(),
        "{mimic}"
    );
    let fixed = warned("lower = upper");
    assert!(
        fixed.message.contains("`front_right_wheel`") && fixed.at.is_some(),
        "{fixed}"
    );
}

#[test]
fn wheel_radius_overrides_are_bounded_and_far_ones_warned() {
    use crate::{LoadOptions, parse_vehicle_with};
    let text = tricky();
    for bad in [1e9, 1e3, 10.5, f64::INFINITY, f64::NAN, 0.0, -0.1] {
        let opts = LoadOptions {
            wheel_radius_m: Some(bad),
            ..LoadOptions::default()
        };
        match parse_vehicle_with(&text, "big.urdf", None, &opts) {
            Err(e @ UrdfError::Option { .. }) => assert_mentions(
                &e.to_string(),
                &["big.urdf", "--wheel-radius", "at most 10"],
            ),
            other => panic!("{bad}: {other:?}"),
        }
    }
    let far = |r: f64| {
        let opts = LoadOptions {
            wheel_radius_m: Some(r),
            ..LoadOptions::default()
        };
        let (_, v) = parse_vehicle_with(&text, "t", None, &opts).expect("loads");
        v.warnings
            .iter()
            .filter(|w| w.message.contains("more than 2"))
            .count()
    };
    assert_eq!(far(0.25), 4);
    assert_eq!(far(0.04), 4);
    assert_eq!(far(0.15), 0);
}

#[test]
fn a_xacro_file_without_xacro_says_how_to_get_it() {
    let p = std::path::Path::new("robot.urdf.xacro");
    assert!(crate::xacro::is_xacro(p, "<robot/>"));
    assert!(crate::xacro::is_xacro(
        std::path::Path::new("r.urdf"),
        "<robot><xacro:include filename=\"x\"/></robot>"
    ));
    // A plain URDF that only declares the namespace (as the Pioneer 3-AT's does) is not one.
    assert!(!crate::xacro::is_xacro(
        std::path::Path::new("r.urdf"),
        "<robot name=\"r\" xmlns:xacro=\"http://ros.org/wiki/xacro\"/>"
    ));
    let e = crate::xacro::expand_with(None, p, &[], &[], &[]).expect_err("no xacro");
    let m = e.to_string();
    assert!(m.starts_with("robot.urdf.xacro: "), "{m}");
    assert_mentions(
        &m,
        &[
            "pip install xacro",
            "SKIDLAB_XACRO",
            "xacro robot.urdf.xacro > robot.urdf",
        ],
    );
}

#[test]
fn a_xacro_program_that_fails_or_is_missing_is_named() {
    let p = std::path::Path::new("robot.urdf.xacro");
    let gone = std::path::PathBuf::from("/nonexistent/xacro");
    let m = crate::xacro::expand_with(Some(gone), p, &[], &[], &[])
        .expect_err("missing program")
        .to_string();
    assert!(m.contains("cannot run xacro `/nonexistent/xacro`"), "{m}");
    // `false` exits 1 and says nothing.
    let m = crate::xacro::expand_with(Some("false".into()), p, &[], &[], &[])
        .expect_err("failing program")
        .to_string();
    assert!(m.contains("xacro `false` failed (exit status 1)"), "{m}");
}

/// True if the message `m` names every one of `needles`.
fn mentions_all(m: &str, needles: &[&str]) -> bool {
    needles.iter().all(|n| m.contains(n))
}

/// Asserts that the message `m` names every one of `needles`.
fn assert_mentions(m: &str, needles: &[&str]) {
    for n in needles {
        assert!(m.contains(n), "`{n}` missing from: {m}");
    }
}
