//! A xacro robot on the command line and in a scenario (the fixture workspace of skidlab-urdf:
//! `p3at.urdf.xacro` expands to robots/p3at.urdf, its wheel mass an argument). Without xacro on
//! the machine these tests check the error that says how to get it, unless
//! `SKIDLAB_REQUIRE_XACRO` is set (as `.ci/run` does): then a missing xacro fails them.

mod common;

use common::{root, skidlab_out};

const XACRO: &str =
    "crates/skidlab-urdf/tests/fixtures/xacro_ws/p3at_description/urdf/p3at.urdf.xacro";

/// True if xacro can run here; false (after checking the error that says so) if it cannot and
/// it is not required.
fn xacro_here() -> bool {
    if common::xacro_available() {
        return true;
    }
    let (code, _, err) = skidlab_out(&["params", XACRO]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pip install xacro"), "{err}");
    false
}

fn mass_kg(args: &[&str]) -> f64 {
    let (code, out, err) = skidlab_out(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    v["mass_kg"].as_f64().expect("mass_kg")
}

#[test]
fn params_reads_a_xacro_file_and_its_arguments() {
    if !xacro_here() {
        return;
    }
    let plain = mass_kg(&["params", "robots/p3at.urdf", "--json"]);
    assert!((mass_kg(&["params", XACRO, "--json"]) - plain).abs() < 1e-12);
    let heavy = mass_kg(&["params", XACRO, "--json", "--xacro-arg", "wheel_mass:=1.5"]);
    assert!((heavy - 16.0).abs() < 1e-12, "{heavy}");
}

#[test]
fn a_bad_xacro_arg_flag_is_named() {
    for bad in ["wheel_mass=1.5", ":=1.5", "wheel mass:=1"] {
        let (code, _, err) = skidlab_out(&["params", XACRO, "--xacro-arg", bad]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(
            err.contains("--xacro-arg") && err.contains(bad),
            "{bad}: {err}"
        );
    }
}

#[test]
fn a_scenario_runs_a_xacro_robot_with_its_arguments() {
    if !xacro_here() {
        return;
    }
    let dir = common::fresh_dir("xacro-scenario");
    let robot = root().join(XACRO);
    let text = std::fs::read_to_string(root().join("scenarios/paper-circle.toml"))
        .expect("scenario")
        .replace(
            "robot = \"../robots/p3at.urdf\"",
            &format!(
                "robot = {:?}\nxacro_args = {{ wheel_mass = \"1.5\" }}",
                robot.display().to_string()
            ),
        );
    let sc = dir.join("xacro.toml");
    std::fs::write(&sc, &text).expect("write");
    let out = dir.join("out");
    let (code, _, err) = skidlab_out(&[
        "run",
        &sc.display().to_string(),
        "--plant",
        "planar",
        "--controller",
        "robust",
        "--duration",
        "3",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}");
    let m = common::read_json(&out.join("metrics.json"));
    assert_eq!(m["runs"].as_array().map(Vec::len), Some(1), "{m}");
    // The argument reached the vehicle: the scenario's resolved mass is 16 kg, not 13.
    let tb = skidlab::Testbed::from_scenario(&sc).expect("resolves");
    let m_kg = tb.spec().vehicle.params.m();
    assert!((m_kg - 16.0).abs() < 1e-12, "{m_kg}");
    let bad = text.replace("wheel_mass = \"1.5\"", "\"wheel mass\" = \"1.5\"");
    std::fs::write(&sc, bad).expect("write");
    let (code, _, err) = skidlab_out(&["run", &sc.display().to_string(), "--duration", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("vehicle.xacro_args")
            && err.contains("`wheel mass`")
            && err.contains("xacro.toml:"),
        "{err}"
    );
}
