//! Files like those users bring and skidlab had not seen, from a probe of about 130 URDF
//! variants (2026-12-23): each case is one small robot written here, changed the way real
//! description packages differ, with what the reader must do with it.

use skidlab_urdf::{UrdfError, Vehicle, parse_vehicle_with};

mod common;

use common::{quiet, warning};

/// A wheel link with the given collision (a cylinder of radius 0.1 m along the axle unless
/// replaced).
fn wheel(name: &str, collision: &str, visual: &str) -> String {
    format!(
        r#"  <link name="{name}">
    <inertial><mass value="1"/><inertia ixx="0.0028" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0028"/></inertial>
    {visual}
    {collision}
  </link>
"#
    )
}

const CYLINDER: &str = r#"<collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.06"/></geometry></collision>"#;

/// A four-wheel robot: a 20 kg chassis box (0.5 x 0.36 x 0.12 m, 2 cm above the ground), four
/// 1 kg wheels of r 0.1 m at x ±0.2, y ±0.25, z 0 in `base_link`. `chassis` replaces the
/// chassis's inertial and collision, `wheel_collision` every wheel's collision, `extra` is
/// added before `</robot>`.
fn robot(chassis: &str, wheel_collision: &str, wheel_visual: &str, extra: &str) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"probe\">\n");
    s.push_str(&format!(
        "  <link name=\"base_link\">\n    {chassis}\n  </link>\n"
    ));
    for (n, x, y) in [
        ("fl", 0.2, 0.25),
        ("fr", 0.2, -0.25),
        ("rl", -0.2, 0.25),
        ("rr", -0.2, -0.25),
    ] {
        s.push_str(&wheel(
            &format!("{n}_wheel_link"),
            wheel_collision,
            wheel_visual,
        ));
        s.push_str(&format!(
            "  <joint name=\"{n}_wheel_joint\" type=\"continuous\">\n    <parent link=\"base_link\"/>\n    <child link=\"{n}_wheel_link\"/>\n    <origin xyz=\"{x} {y} 0\"/>\n    <axis xyz=\"0 1 0\"/>\n  </joint>\n"
        ));
    }
    s.push_str(extra);
    s.push_str("</robot>\n");
    s
}

const CHASSIS: &str = r#"<inertial><origin xyz="0 0 0.08"/><mass value="20"/><inertia ixx="0.24" ixy="0" ixz="0" iyy="0.44" iyz="0" izz="0.63"/></inertial>
    <collision><origin xyz="0 0 0.08"/><geometry><box size="0.5 0.36 0.12"/></geometry></collision>"#;

fn plain() -> String {
    robot(CHASSIS, CYLINDER, "", "")
}

fn parse(text: &str) -> Result<Vehicle, Box<UrdfError>> {
    parse_vehicle_with(text, "probe.urdf", None, &quiet())
        .map(|(_, v)| v)
        .map_err(Box::new)
}

/// The six parameters of two vehicles agree to rounding.
fn same_params(a: &Vehicle, b: &Vehicle) {
    for (what, x, y) in common::param_pairs(a, b) {
        assert!((x - y).abs() < 1e-9, "{what}: {x} vs {y}");
    }
}

#[test]
fn a_footprint_box_at_ground_level_is_left_out_of_the_collision() {
    // Old Gazebo habit: a 1 mm box on base_footprint, which sits on the ground. Kept, rapier
    // stood the vehicle on it (probe: wheel loads 0-10 N of 64 N, the vehicle did not move).
    let text = robot(
        CHASSIS,
        CYLINDER,
        "",
        r#"  <link name="base_footprint"><collision><geometry><box size="0.001 0.001 0.001"/></geometry></collision></link>
  <joint name="footprint_joint" type="fixed"><parent link="base_link"/><child link="base_footprint"/><origin xyz="0 0 -0.1"/></joint>
"#,
    );
    let v = parse(&text).expect("loads");
    let w = warning(&v, "base_footprint").expect("warned");
    assert!(
        w.contains("reaches 0.0005 m below the plane of the wheel contacts"),
        "{w}"
    );
    assert_eq!(v.chassis.shapes.len(), 1, "{:?}", v.chassis.shapes);
    assert_eq!(v.chassis.shapes[0].link, "base_link");
    same_params(&v, &parse(&plain()).expect("plain"));
    // A chassis drawn 1 cm lower than its wheels' bottom goes the same way; one 2 cm above
    // the ground stays.
    let low = CHASSIS.replace(
        "xyz=\"0 0 0.08\"/><geometry>",
        "xyz=\"0 0 -0.05\"/><geometry>",
    );
    let v = parse(&robot(&low, CYLINDER, "", "")).expect("loads");
    assert!(v.chassis.shapes.is_empty());
    assert!(
        warning(&v, "reaches 0.01 m below").is_some(),
        "{:?}",
        v.warnings
    );
    assert!(parse(&plain()).expect("plain").warnings.is_empty());
}

#[test]
fn lengths_in_millimetres_are_refused_as_a_unit_mistake() {
    let mm = CYLINDER.replace(
        "radius=\"0.1\" length=\"0.06\"",
        "radius=\"100\" length=\"60\"",
    );
    let e = parse(&robot(CHASSIS, &mm, "", "")).expect_err("millimetres");
    assert!(matches!(*e, UrdfError::Implausible { .. }), "{e:?}");
    let m = e.to_string();
    assert!(
        m.contains("wheel radius 100 m") && m.contains("scale=\"0.001 0.001 0.001\""),
        "{m}"
    );
}

#[test]
fn masses_that_overflow_are_refused_and_grams_are_warned() {
    let huge = CHASSIS.replace("mass value=\"20\"", "mass value=\"1e308\"");
    let e = parse(&robot(&huge, CYLINDER, "", "")).expect_err("1e308 kg");
    assert!(matches!(*e, UrdfError::Implausible { .. }), "{e:?}");
    assert!(e.to_string().contains("1e308 kg"), "{e}");
    // 20 000 kg typed for 20 000 g on a 0.7 m x 0.56 m footprint: 51 000 kg/m^2.
    let grams = CHASSIS.replace("mass value=\"20\"", "mass value=\"20000\"");
    let v = parse(&robot(&grams, CYLINDER, "", "")).expect("loads");
    let w = warning(&v, "are the masses in grams").expect("warned");
    assert!(w.contains("20004 kg"), "{w}");
}

#[test]
fn an_impossible_inertia_tensor_is_warned() {
    // izz > ixx + iyy: positive definite, but no mass distribution has it.
    let bad = CHASSIS.replace("izz=\"0.63\"", "izz=\"5\"");
    let v = parse(&robot(&bad, CYLINDER, "", "")).expect("loads");
    let w = warning(&v, "triangle inequality").expect("warned");
    assert!(
        w.contains("base_link") && w.contains("0.24, 0.44 and 5"),
        "{w}"
    );
}

#[test]
fn a_massless_sensor_with_an_inertia_weighs_nothing() {
    let imu = r#"  <link name="imu_link"><inertial><mass value="0"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="imu_joint" type="fixed"><parent link="base_link"/><child link="imu_link"/><origin xyz="0 0 0.15"/></joint>
"#;
    let v = parse(&robot(CHASSIS, CYLINDER, "", imu)).expect("loads");
    assert!(warning(&v, "imu_link").is_some_and(|w| w.contains("weighing nothing")));
    same_params(&v, &parse(&plain()).expect("plain"));
}

#[test]
fn a_world_root_placed_with_a_yaw_is_not_the_vehicle_frame() {
    // No base_link: the chassis is `chassis`, put at (1, 2) with a yaw of 0.5 rad under a
    // `world` link; the wheels keep their axes along the chassis's y.
    let text = plain()
        .replace("name=\"base_link\"", "name=\"chassis\"")
        .replace("link=\"base_link\"", "link=\"chassis\"")
        .replace(
            "<robot name=\"probe\">\n",
            "<robot name=\"probe\">\n  <link name=\"world\"/>\n  <joint name=\"world_joint\" type=\"floating\"><parent link=\"world\"/><child link=\"chassis\"/><origin xyz=\"1 2 0.1\" rpy=\"0 0 0.5\"/></joint>\n",
        );
    let v = parse(&text).expect("loads");
    assert_eq!(v.base_link, "chassis");
    same_params(&v, &parse(&plain()).expect("plain"));
}

/// An ASCII STL of a closed cylinder of radius `r` and width `w` along y, centred at `y0`.
fn tyre_stl(r: f64, w: f64, y0: f64) -> String {
    let n = 24;
    let mut s = String::from("solid tyre\n");
    let p = |k: usize, y: f64| {
        let a = k as f64 * std::f64::consts::TAU / n as f64;
        format!("{} {} {}", r * a.cos(), y, r * a.sin())
    };
    for k in 0..n {
        let (y1, y2) = (y0 - 0.5 * w, y0 + 0.5 * w);
        for tri in [
            [p(k, y1), p(k + 1, y1), p(k, y2)],
            [p(k + 1, y1), p(k + 1, y2), p(k, y2)],
        ] {
            s.push_str("facet normal 0 0 0\nouter loop\n");
            for v in tri {
                s.push_str(&format!("vertex {v}\n"));
            }
            s.push_str("endloop\nendfacet\n");
        }
    }
    s.push_str("endsolid tyre\n");
    s
}

#[test]
fn a_tyre_mesh_on_a_link_fixed_to_the_wheel_gives_the_radius() {
    let dir = std::env::temp_dir().join(format!("skidlab-unseen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("tyre.stl"), tyre_stl(0.1, 0.06, 0.0)).expect("stl");
    // Every wheel link carries only an inertial; its tyre, a fixed child, the mesh.
    let mut text = robot(CHASSIS, "", "", "");
    for n in ["fl", "fr", "rl", "rr"] {
        text = text.replace(
            "</robot>",
            &format!(
                "  <link name=\"{n}_tyre\"><collision><geometry><mesh filename=\"tyre.stl\"/></geometry></collision></link>\n  <joint name=\"{n}_tyre_joint\" type=\"fixed\"><parent link=\"{n}_wheel_link\"/><child link=\"{n}_tyre\"/></joint>\n</robot>"
            ),
        );
    }
    let v = parse_vehicle_with(&text, "probe.urdf", Some(&dir), &quiet())
        .map(|(_, v)| v)
        .expect("loads");
    let r = v.params.r();
    // The mesh's 24-gon reaches r exactly at its vertices.
    assert!((r - 0.1).abs() < 1e-6, "{r}");
    assert!(
        v.wheels[0].radius_source.contains("tyre.stl"),
        "{}",
        v.wheels[0].radius_source
    );
    // A Git LFS pointer in place of the mesh (a clone without `git lfs pull`) says so, and
    // does not ask for a package folder: the file was found.
    std::fs::write(
        dir.join("tyre.stl"),
        "version https://git-lfs.github.com/spec/v1\noid sha256:4d7a\nsize 39185\n",
    )
    .expect("pointer");
    let e = parse_vehicle_with(&text, "probe.urdf", Some(&dir), &quiet())
        .expect_err("an LFS pointer is no mesh");
    assert!(matches!(e, UrdfError::MeshWheel { .. }), "{e:?}");
    let m = e.to_string();
    assert!(
        m.contains("git lfs pull") && !m.contains("--package-path"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn refusals_say_the_way_out() {
    // Wheels drawn but given no collision: --wheel-radius cannot help, a <collision> can.
    let visual = CYLINDER.replace("collision>", "visual>");
    let e = parse(&robot(CHASSIS, "", &visual, "")).expect_err("no collision");
    let m = e.to_string();
    assert!(m.contains("add a <collision>"), "{m}");
    // Two driven wheels: a differential drive, not a skid-steer vehicle.
    let two: String = plain()
        .split("  <link name=\"r")
        .next()
        .map(|s| format!("{s}</robot>\n"))
        .expect("front half");
    let m = parse(&two).expect_err("two wheels").to_string();
    assert!(m.contains("differential drive"), "{m}");
    // Radii that differ: the override that gives one.
    let big = plain().replacen("radius=\"0.1\"", "radius=\"0.12\"", 2);
    let m = parse(&big).expect_err("radii differ").to_string();
    assert!(m.contains("--wheel-radius R"), "{m}");
}

#[test]
fn latin1_and_utf16_files_are_read_as_their_declaration_and_mark_say() {
    let dir = std::env::temp_dir().join(format!("skidlab-enc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let text = plain().replace(
        "<?xml version=\"1.0\"?>",
        "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>",
    );
    let text = text.replace("name=\"probe\"", "name=\"r\u{f6}bot\"");
    // ISO-8859-1: one byte per character.
    let latin1: Vec<u8> = text
        .chars()
        .map(|c| u8::try_from(u32::from(c)).expect("latin-1"))
        .collect();
    let p = dir.join("latin1.urdf");
    std::fs::write(&p, &latin1).expect("write");
    let v = common::load_or_panic(&p, &quiet(), "latin1");
    assert_eq!(v.name, "r\u{f6}bot");
    // UTF-16 LE with its byte-order mark.
    let mut utf16 = vec![0xFF, 0xFE];
    utf16.extend(plain().encode_utf16().flat_map(u16::to_le_bytes));
    let p = dir.join("utf16.urdf");
    std::fs::write(&p, &utf16).expect("write");
    same_params(
        &common::load_or_panic(&p, &quiet(), "utf16"),
        &parse(&plain()).expect("plain"),
    );
    // Undeclared Latin-1: refused with the place of the byte and the way to convert.
    let p = dir.join("undeclared.urdf");
    std::fs::write(&p, b"<?xml version=\"1.0\"?>\n<robot name=\"x\xe4\">\n").expect("write");
    let m = skidlab_urdf::load_vehicle_with(&p, &quiet())
        .expect_err("not UTF-8")
        .to_string();
    assert!(
        m.contains("byte 0xE4 at line 2, column 15") && m.contains("iconv"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wheel_joint_limits_that_ros_would_apply_are_warned() {
    let text = plain().replacen(
        "type=\"continuous\">",
        "type=\"revolute\">\n    <limit lower=\"-3.14\" upper=\"3.14\" effort=\"-5\" velocity=\"10\"/>",
        1,
    );
    let v = parse(&text).expect("loads");
    common::assert_warned(&v, &["limited to [-3.14, 3.14] rad"], true);
    common::assert_warned(&v, &["effort=\"-5\""], true);
}

#[test]
fn leftovers_and_absurd_values_are_said_plainly() {
    // A `${...}` in a name: xacro that was not expanded.
    let text = plain().replace("fl_wheel_link", "${prefix}fl_wheel_link");
    let v = parse(&text).expect("loads");
    assert!(
        warning(&v, "holds a xacro expression").is_some_and(|w| w.contains("${prefix}")),
        "{:?}",
        v.warnings
    );
    // An absurd inertia's radius of gyration in e notation, not 100 digits.
    let absurd = CHASSIS.replace("izz=\"0.63\"", "izz=\"1e200\"");
    let v = parse(&robot(&absurd, CYLINDER, "", "")).expect("loads");
    let w = warning(&v, "radius of gyration").expect("warned");
    assert!(w.contains("e99 m") && w.len() < 400, "{w}");
    // A chassis mesh whose vertices have no extent is no shape: said, and left out.
    let dir = std::env::temp_dir().join(format!("skidlab-degenerate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(
        dir.join("flat.stl"),
        "solid d\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0 0\nvertex 0 0 0\nendloop\nendfacet\nendsolid d\n",
    )
    .expect("stl");
    let text = plain().replace(
        "<collision><origin xyz=\"0 0 0.08\"/><geometry><box size=\"0.5 0.36 0.12\"/></geometry></collision>",
        "<collision><geometry><mesh filename=\"flat.stl\"/></geometry></collision>",
    );
    let (_, v) = parse_vehicle_with(&text, "probe.urdf", Some(&dir), &quiet()).expect("loads");
    assert!(v.chassis.shapes.is_empty(), "{:?}", v.chassis.shapes);
    assert!(warning(&v, "no shape (a truncated or degenerate mesh)").is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A wheel link and its continuous joint under `parent` at (x, y, z), axis y.
fn extra_wheel(name: &str, parent: &str, [x, y, z]: [f64; 3]) -> String {
    wheel(&format!("{name}_link"), CYLINDER, "")
        + &format!(
            "  <joint name=\"{name}\" type=\"continuous\">\n    <parent link=\"{parent}\"/>\n    <child link=\"{name}_link\"/>\n    <origin xyz=\"{x} {y} {z}\"/>\n    <axis xyz=\"0 1 0\"/>\n  </joint>\n"
        )
}

/// Second probe (12 new robots, 2026-12-24): what the file is, when it is not a four-wheel
/// skid-steer, is said with the way out that works.
#[test]
fn casters_axles_and_road_wheels_are_named() {
    // Two driven wheels and a caster whose swivel (no collision, and no <axis>, so URDF's x,
    // as the Pioneer 3-DX's) carries a wheel: was "wheel link `swivel_link` has no
    // <collision>" (add one), now a differential drive with casters.
    let front: String = plain()
        .split("  <link name=\"r")
        .next()
        .expect("front half")
        .to_owned();
    let swivel = "  <link name=\"swivel_link\"><inertial><mass value=\"0.1\"/><inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial></link>\n  <joint name=\"swivel\" type=\"continuous\"><parent link=\"base_link\"/><child link=\"swivel_link\"/><origin xyz=\"-0.2 0 0.05\"/></joint>\n";
    let caster = format!(
        "{front}{swivel}{}</robot>\n",
        extra_wheel("caster_wheel", "swivel_link", [-0.03, 0.0, -0.05])
    );
    let m = parse(&caster).expect_err("caster").to_string();
    assert!(
        m.contains("not a four-wheel skid-steer vehicle")
            && m.contains("`caster_wheel` below `swivel`")
            && m.contains("differential drive with casters")
            && m.contains("--lock-joint swivel"),
        "{m}"
    );
    // A four-wheel vehicle with an arm whose gripper joint (continuous, wheel-like) hangs
    // below the arm's waist (vertical): only the lock that loads the vehicle is offered
    // (recheck of the Summit XL with a ViperX arm: locking the waist, offered first, ended in
    // a second refusal; locking the gripper joint loads it).
    let waist = "  <link name=\"waist_link\"><inertial><mass value=\"0.5\"/><inertia ixx=\"1e-3\" ixy=\"0\" ixz=\"0\" iyy=\"1e-3\" iyz=\"0\" izz=\"1e-3\"/></inertial></link>\n  <joint name=\"waist\" type=\"continuous\"><parent link=\"base_link\"/><child link=\"waist_link\"/><origin xyz=\"0 0 0.2\"/><axis xyz=\"0 0 1\"/></joint>\n";
    let arm = plain().replace(
        "</robot>",
        &format!(
            "{waist}{}</robot>",
            extra_wheel("gripper", "waist_link", [0.1, 0.0, 0.2])
        ),
    );
    let m = parse(&arm).expect_err("an arm's joints").to_string();
    assert!(m.contains("`gripper` below `waist`"), "{m}");
    assert!(m.contains("--lock-joint gripper"), "{m}");
    assert!(!m.contains("--lock-joint waist"), "{m}");
    let opts = skidlab_urdf::LoadOptions {
        lock_joints: vec!["gripper".into()],
        ..quiet()
    };
    parse_vehicle_with(&arm, "arm.urdf", None, &opts).expect("the offered lock loads it");
    // A vertical joint limited to one angle does not turn: no caster (recheck: a Warthog
    // whose suspension joints were given a vertical axis and limits 0..0 was refused).
    let held = plain().replacen(
        "  <joint name=\"fl_wheel_joint\" type=\"continuous\">\n    <parent link=\"base_link\"/>",
        "  <link name=\"mount\"><inertial><mass value=\"0.1\"/><inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial></link>\n  <joint name=\"mount_joint\" type=\"revolute\"><parent link=\"base_link\"/><child link=\"mount\"/><axis xyz=\"0 0 1\"/><limit lower=\"0\" upper=\"0\" effort=\"1\" velocity=\"1\"/></joint>\n  <joint name=\"fl_wheel_joint\" type=\"continuous\">\n    <parent link=\"mount\"/>",
        1,
    );
    assert!(held.contains("mount_joint"), "the mount was added");
    let v = parse(&held).expect("a held vertical joint is no caster");
    assert!((v.params.m() - 24.1).abs() < 1e-9, "{}", v.params.m());
    // Six wheels in two rows of three: a skid-steer on three axles; the locks that keep the
    // front and rear wheel of each side are named, and following them loads the robot.
    let six = robot(
        CHASSIS,
        CYLINDER,
        "",
        &(extra_wheel("ml_wheel_joint", "base_link", [0.0, 0.25, 0.0])
            + &extra_wheel("mr_wheel_joint", "base_link", [0.0, -0.25, 0.0])),
    );
    let m = parse(&six).expect_err("six").to_string();
    assert!(
        m.contains("a skid-steer vehicle on 3 axles")
            && m.contains("--lock-joint ml_wheel_joint --lock-joint mr_wheel_joint"),
        "{m}"
    );
    let opts = skidlab_urdf::LoadOptions {
        lock_joints: vec!["ml_wheel_joint".into(), "mr_wheel_joint".into()],
        ..quiet()
    };
    let (_, v) = parse_vehicle_with(&six, "six.urdf", None, &opts).expect("locked");
    // The locked wheels stay on, merged into the chassis: 20 + 6 × 1 kg.
    assert!((v.params.m() - 26.0).abs() < 1e-9, "{}", v.params.m());
    // Road wheels: five or more in a row on a side (the AgileX Bunker has 8) are a track's.
    let road: String = (0..4)
        .flat_map(|k| {
            let x = -0.1 + 0.066 * k as f64;
            [
                extra_wheel(&format!("l{k}"), "base_link", [x, 0.25, 0.0]),
                extra_wheel(&format!("r{k}"), "base_link", [x, -0.25, 0.0]),
            ]
        })
        .collect();
    let m = parse(&robot(CHASSIS, CYLINDER, "", &road))
        .expect_err("tracked")
        .to_string();
    assert!(
        m.contains("6 and 6 wheels a side look like a tracked vehicle's road wheels"),
        "{m}"
    );
}

/// What ROS or Gazebo would apply and skidlab does not is said: a wheel joint's <dynamics>
/// (the friction and damping Gazebo puts on it), a second <robot> (ROS reads the first).
#[test]
fn joint_dynamics_and_a_second_robot_are_warned() {
    let damped = plain().replacen(
        "<axis xyz=\"0 1 0\"/>",
        "<axis xyz=\"0 1 0\"/><dynamics damping=\"0.5\" friction=\"0.2\"/>",
        1,
    );
    common::assert_warned(
        &parse(&damped).expect("loads"),
        &["wheel joint `fl_wheel_joint` has <dynamics damping=\"0.5\" friction=\"0.2\">: ignored"],
        true,
    );
    // <dynamics damping="0" friction="0"> (xacro defaults) says nothing.
    let zero = plain().replacen(
        "<axis xyz=\"0 1 0\"/>",
        "<axis xyz=\"0 1 0\"/><dynamics damping=\"0\"/>",
        1,
    );
    assert!(warning(&parse(&zero).expect("loads"), "<dynamics").is_none());
    let two = plain() + "<robot name=\"other\"><link name=\"x\"/></robot>\n";
    let v = parse(&two).expect("loads the first");
    assert!(
        warning(&v, "a second <robot> element").is_some(),
        "{:?}",
        v.warnings
    );
    same_params(&v, &parse(&plain()).expect("plain"));
}

/// The wheels' spin inertia, which the analytic models leave out, is reported: each wheel's
/// tensor along its axle (iyy = 0.005 kg m² here), and Σ I_w / R² / m = 4 × 0.005 / 0.01 / 24.
#[test]
fn the_wheels_spin_inertia_is_reported() {
    let r = parse(&plain()).expect("loads").report();
    assert_eq!(r.wheel_spin_inertia_kgm2.front_left, 0.005);
    assert_eq!(r.wheel_spin_inertia_kgm2.rear_right, 0.005);
    assert!(
        (r.wheel_spin_mass_ratio - 2.0 / 24.0).abs() < 1e-12,
        "{}",
        r.wheel_spin_mass_ratio
    );
}

/// A base that Gazebo drives with a mecanum or planar-move plugin (the Clearpath Ridgeback)
/// loads, warned: its geometry is a skid-steer's, its drive is not.
#[test]
fn a_holonomic_gazebo_plugin_is_warned() {
    let plugin = "  <gazebo><plugin filename=\"libridgeback_ros_force_based_move.so\" name=\"move\"/></gazebo>\n";
    let v = parse(&robot(CHASSIS, CYLINDER, "", plugin)).expect("loads");
    assert!(
        warning(
            &v,
            "Gazebo plugin `libridgeback_ros_force_based_move.so` drives this base"
        )
        .is_some(),
        "{:?}",
        v.warnings
    );
    // Nor does a plugin that only has "omni" in its name (a camera).
    let camera =
        "  <gazebo><plugin filename=\"libgazebo_ros_omni_camera.so\" name=\"cam\"/></gazebo>\n";
    let v = parse(&robot(CHASSIS, CYLINDER, "", camera)).expect("loads");
    assert!(warning(&v, "Gazebo plugin").is_none(), "{:?}", v.warnings);
    // A skid-steer plugin says nothing.
    let skid = "  <gazebo><plugin filename=\"libgazebo_ros_skid_steer_drive.so\" name=\"drive\"/></gazebo>\n";
    let v = parse(&robot(CHASSIS, CYLINDER, "", skid)).expect("loads");
    assert!(warning(&v, "Gazebo plugin").is_none(), "{:?}", v.warnings);
}

/// A part too light to matter (a 10 g IMU of 1e-7 kg m² on a 1 mm box, as the AgileX LIMO's)
/// draws no radius-of-gyration warning; a 0.1 kg part with 1 kg m² still does.
#[test]
fn a_negligible_inertia_is_not_warned() {
    let part = |name: &str, m: &str, i: &str, size: &str| {
        format!(
            "  <link name=\"{name}\"><inertial><mass value=\"{m}\"/><inertia ixx=\"{i}\" ixy=\"0\" ixz=\"0\" iyy=\"{i}\" iyz=\"0\" izz=\"{i}\"/></inertial><collision><geometry><box size=\"{size} {size} {size}\"/></geometry></collision></link>\n  <joint name=\"{name}_joint\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"{name}\"/><origin xyz=\"0 0 0.2\"/></joint>\n"
        )
    };
    let imu = robot(CHASSIS, CYLINDER, "", &part("imu", "0.01", "1e-7", "0.001"));
    let v = parse(&imu).expect("loads");
    assert!(
        warning(&v, "radius of gyration").is_none(),
        "{:?}",
        v.warnings
    );
    let heavy = robot(CHASSIS, CYLINDER, "", &part("plate", "0.1", "1.0", "0.05"));
    let v = parse(&heavy).expect("loads");
    assert!(
        warning(&v, "link `plate`: 0.1 kg").is_some(),
        "{:?}",
        v.warnings
    );
}

/// The axle-misalignment warning names the inexact angles that turn the axle in the base
/// frame, where it is measured: the wheel joint's own `rpy="0 0 3.14"` (1.6 mrad off), not a
/// footprint joint above `base_link` whose yaw 3.14 turns the whole vehicle alike.
#[test]
fn a_misaligned_axle_is_blamed_on_joints_below_the_base_link() {
    let text = robot(
        CHASSIS,
        CYLINDER,
        "",
        r#"  <link name="base_footprint"/>
  <joint name="footprint_joint" type="fixed"><parent link="base_footprint"/><child link="base_link"/><origin xyz="0 0 0.1" rpy="0 0 3.14"/></joint>
"#,
    )
    .replace(
        "<origin xyz=\"0.2 0.25 0\"/>\n    <axis xyz=\"0 1 0\"/>",
        "<origin xyz=\"0.2 0.25 0\" rpy=\"0 0 3.14\"/>\n    <axis xyz=\"0 1 0\"/>",
    );
    let v = parse(&text).expect("loads");
    assert_eq!(v.base_link, "base_link");
    let w = warning(&v, "fl_wheel_joint` is").expect("warned");
    assert!(w.contains("`fl_wheel_joint` rpy [0.0, 0.0, 3.14]"), "{w}");
    assert!(!w.contains("footprint_joint"), "{w}");
    // The other wheels are exact in the base frame, whatever the footprint joint's yaw.
    assert_eq!(
        v.warnings
            .iter()
            .filter(|w| w.message.contains("mrad off"))
            .count(),
        1,
        "{:?}",
        v.warnings
    );
}

/// Efforts on some wheel joints but not all: the scaled limit is used, and said, since the
/// efforts written are then not what limits the torque. All four with one, or none: silent.
#[test]
fn efforts_on_only_some_wheels_are_said() {
    let with = |joints: &[&str]| {
        let mut text = plain();
        for j in joints {
            let open = format!("<joint name=\"{j}\" type=\"continuous\">");
            text = text.replace(
                &open,
                &format!("{open}\n    <limit effort=\"7\" velocity=\"10\"/>"),
            );
        }
        parse(&text).expect("loads")
    };
    let v = with(&["fl_wheel_joint", "fr_wheel_joint"]);
    assert_eq!(v.torque_limit.source, "scaled");
    let w = warning(&v, "no effort limit").expect("warned");
    assert!(
        w.contains("wheel joints `rl_wheel_joint`, `rr_wheel_joint` give no effort"),
        "{w}"
    );
    let all = with(&[
        "fl_wheel_joint",
        "fr_wheel_joint",
        "rl_wheel_joint",
        "rr_wheel_joint",
    ]);
    assert_eq!(all.torque_limit.source, "urdf effort");
    assert_eq!(all.torque_limit.side_nm, 14.0);
    assert!(warning(&all, "no effort limit").is_none());
    assert!(warning(&with(&[]), "no effort limit").is_none());
}

/// A COLLADA wheel whose tyre is a part of `<library_nodes>`, placed by `<instance_node>` 5 cm
/// outboard of the joint (as the Rover Robotics wheels are drawn; probe of 2026-12-24: read
/// without that transform, the Mega's radius came out 26 % large and its half track 75 %
/// small, with no warning). The tyre is a 16-sided cylinder of radius 0.1 m and width 0.06 m
/// about its y axis; the right wheels' joints turn it by yaw π so that its offset points
/// outward too: half track 0.25 + 0.05 m.
#[test]
fn a_collada_wheel_placed_through_an_instanced_node_is_measured_where_it_is() {
    let dir = std::env::temp_dir().join(format!("skidlab-dae-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let mut pos = Vec::new();
    for k in 0..16 {
        let a = k as f64 * std::f64::consts::TAU / 16.0;
        for y in [-0.03, 0.03] {
            pos.push(format!("{} {y} {}", 0.1 * a.cos(), 0.1 * a.sin()));
        }
    }
    let dae = format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="tyre" name="tyre"><mesh>
    <source id="tyre-pos"><float_array id="tyre-arr" count="96">{}</float_array>
      <technique_common><accessor source="#tyre-arr" count="32" stride="3"/></technique_common></source>
    <vertices id="tyre-v"><input semantic="POSITION" source="#tyre-pos"/></vertices>
  </mesh></geometry></library_geometries>
  <library_nodes><node id="tyre-part" name="tyre-part">
    <matrix>1 0 0 0 0 1 0 0.05 0 0 1 0 0 0 0 1</matrix><instance_geometry url="#tyre"/>
  </node></library_nodes>
  <library_visual_scenes><visual_scene id="scene">
    <node id="wheel" name="wheel"><instance_node url="#tyre-part"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>"##,
        pos.join(" ")
    );
    std::fs::write(dir.join("wheel.dae"), dae).expect("write dae");
    let mesh = format!(
        "<collision><geometry><mesh filename=\"file://{}\"/></geometry></collision>",
        dir.join("wheel.dae").display()
    );
    let text = robot(CHASSIS, &mesh, "", "")
        .replace("-0.25 0\"/>", "-0.25 0\" rpy=\"0 0 3.141592653589793\"/>");
    let v = parse(&text).expect("loads");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        v.wheels.iter().all(|w| w.radius_source.starts_with("mesh")),
        "{:?}",
        v.wheels
            .iter()
            .map(|w| &w.radius_source)
            .collect::<Vec<_>>()
    );
    // The 16-gon's vertices are at 0.1 m; its flats are at 0.1 cos(π/16) = 0.0981 m.
    let r = v.params.r();
    assert!(r > 0.098 && r < 0.1 + 1e-12, "radius {r}");
    assert!(
        (v.params.c() - 0.30).abs() < 1e-9,
        "half track {}",
        v.params.c()
    );
}
