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
fn a_bare_file_name_finds_its_own_workspace_and_write_urdf_shows_the_expansion() {
    if !xacro_here() {
        return;
    }
    // From the file's own folder, as `cd pkg/urdf && skidlab params robot.urdf.xacro`.
    let folder = root().join(XACRO).parent().expect("folder").to_path_buf();
    let out = common::fresh_dir("xacro-write").join("expanded.urdf");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["params", "p3at.urdf.xacro", "--json", "--write-urdf"])
        .arg(&out)
        .current_dir(&folder)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).expect("json");
    assert_eq!(v["mass_kg"].as_f64(), Some(13.0), "{v}");
    let text = std::fs::read_to_string(&out).expect("expansion written");
    assert!(
        text.contains("<robot name=\"p3at\"")
            && text.contains("front_left_wheel_joint")
            && !text.contains("xacro:"),
        "{text}"
    );
    assert!(
        err.contains("wrote ") && err.contains("expanded.urdf"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(out.parent().expect("its folder"));
}

/// A signal while xacro runs stops xacro and anything it started (its process group), at once,
/// with exit 1 (as every interrupted command), not after the 20 s safety net.
#[test]
fn a_signal_stops_a_slow_xacro_and_its_children() {
    let dir = common::fresh_dir("xacro-slow");
    let pidfile = dir.join("child.pid");
    let script = dir.join("slow-xacro");
    common::write_executable(
        &script,
        &format!(
            "#!/bin/sh\nsleep 300 &\necho $! > {}\nwait\n",
            pidfile.display()
        ),
    );
    let started = std::time::Instant::now();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(["params", XACRO])
        .env("SKIDLAB_XACRO", &script)
        .current_dir(root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    // Wait until the script's child runs, then signal skidlab.
    let mut sleeper = None;
    for _ in 0..500 {
        if let Some(p) = std::fs::read_to_string(&pidfile)
            .ok()
            .and_then(|s| s.trim().parse::<u32>().ok())
        {
            sleeper = Some(p);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let sleeper = sleeper.expect("the slow xacro started");
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let out = child.wait_with_output().expect("waits");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("interrupted by a signal while xacro expanded it"),
        "{err}"
    );
    // Well inside the 20 s safety net (measured by hand: exit 0.011 s after the signal; the
    // bound leaves room for a loaded machine).
    assert!(
        started.elapsed() < std::time::Duration::from_secs(10),
        "{:?}",
        started.elapsed()
    );
    // The script's own child is gone too (killed with the group; reaped by init).
    let mut gone = false;
    for _ in 0..200 {
        let stat = std::fs::read_to_string(format!("/proc/{sleeper}/stat")).unwrap_or_default();
        // Gone, or a zombie waiting for init.
        if stat.is_empty() || stat.split_whitespace().nth(2) == Some("Z") {
            gone = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(gone, "the slow xacro's child {sleeper} still runs");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_xacro_arg_flag_is_named() {
    for bad in [
        "wheel_mass=1.5",
        ":=1.5",
        "wheel mass:=1",
        "wheel_mass:=1:=2",
    ] {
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
                "robot = {:?}\nxacro_args = {{ wheel_mass = 1.5 }}",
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
    // metrics.json records the arguments, as xacro was given them.
    assert_eq!(
        m["xacro_args"],
        serde_json::json!({ "wheel_mass": "1.5" }),
        "{m}"
    );
    // The argument reached the vehicle: the scenario's resolved mass is 16 kg, not 13.
    let tb = skidlab::Testbed::from_scenario(&sc).expect("resolves");
    let m_kg = tb.spec().vehicle.params.m();
    assert!((m_kg - 16.0).abs() < 1e-12, "{m_kg}");
    // A number is given as TOML writes it; a table is refused naming the key.
    let table = text.replace("wheel_mass = 1.5", "wheel_mass = { a = 1 }");
    std::fs::write(&sc, table).expect("write");
    let (code, _, err) = skidlab_out(&["check", &sc.display().to_string()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(
            "vehicle.xacro_args.wheel_mass is table: expected a string, a number or a boolean"
        ),
        "{err}"
    );
    let bad = text.replace("wheel_mass = 1.5", "\"wheel mass\" = \"1.5\"");
    std::fs::write(&sc, bad).expect("write");
    let (code, _, err) = skidlab_out(&["run", &sc.display().to_string(), "--duration", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("vehicle.xacro_args")
            && err.contains("`wheel mass`")
            && err.contains("xacro.toml:"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep's cases and a comparison's rows share the vehicle their first resolve read: xacro
/// runs once per command, not once per case and run (before: 3 + cases for a sweep, three per
/// row for a comparison; a xacro run costs 0.25–0.6 s).
#[test]
fn a_sweep_and_a_comparison_expand_a_xacro_robot_once() {
    if !xacro_here() {
        return;
    }
    let dir = common::fresh_dir("xacro-once");
    let log = dir.join("calls.log");
    let script = dir.join("counting-xacro");
    let xacro = std::env::var("SKIDLAB_XACRO").unwrap_or_else(|_| "xacro".into());
    common::write_executable(
        &script,
        &format!(
            "#!/bin/sh\necho \"$*\" >> '{}'\nexec '{xacro}' \"$@\"\n",
            log.display()
        ),
    );
    let text = std::fs::read_to_string(root().join("scenarios/paper-circle.toml"))
        .expect("scenario")
        .replace(
            "robot = \"../robots/p3at.urdf\"",
            &format!("robot = {:?}", root().join(XACRO).display().to_string()),
        );
    let sc = dir.join("xacro.toml");
    std::fs::write(&sc, &text).expect("write");
    let calls = || {
        let t = std::fs::read_to_string(&log).unwrap_or_default();
        let _ = std::fs::remove_file(&log);
        (t.lines().count(), t)
    };
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_skidlab"))
            .args(args)
            .env("SKIDLAB_XACRO", &script)
            .current_dir(root())
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    };
    let sc_s = sc.display().to_string();
    let sweep_out = dir.join("sweep").display().to_string();
    // 4 cases.
    run(&[
        "sweep",
        &sc_s,
        "--mu",
        "0.4:0.8:0.4",
        "--speed",
        "0.2:0.4:0.2",
        "--jobs",
        "1",
        "--duration",
        "1",
        "--out",
        &sweep_out,
    ]);
    let (n, t) = calls();
    assert_eq!(n, 1, "sweep: {t}");
    // 2 terrains x 1 plant x 1 controller, three runs a row; the check before the matrix uses
    // the robot compared, read once for it and every row.
    let md = dir.join("cmp.md").display().to_string();
    run(&common::with_flags(
        &["compare", "scenarios/paper-circle.toml"],
        &[
            ("--robots", XACRO),
            ("--terrains", "asphalt,ice"),
            ("--plants", "reduced"),
            ("--controllers", "robust"),
            ("--duration", "1"),
            ("--jobs", "1"),
            ("--out", &md),
        ],
        &[],
    ));
    let (n, t) = calls();
    assert_eq!(n, 1, "compare: {t}");
    let _ = std::fs::remove_dir_all(&dir);
}
