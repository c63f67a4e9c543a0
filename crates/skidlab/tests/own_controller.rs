//! Issue 15: a controller skidlab did not write, through the library (`Testbed`) and through
//! the pipe (`--controller exec:...`), gives the same metrics as the same law would anywhere:
//! the PD law on D in Rust (`skidlab_exec::PdOnD`, the law of `examples/pd_on_d.rs`) and in
//! Python (`examples/controllers/pd_d.py`), on each analytic plant.

mod common;

use skidlab::{Overrides, Plant, Testbed};

fn metrics_of(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).expect("metrics.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let mut run = v["runs"][0].clone();
    // Everything but the names and the estimator errors is the run's result (the estimator
    // errors compare the controller's own ζ̂, ζ̂' in its trace with the truth, and an external
    // controller's estimates are its own business: its trace reports none).
    for k in [
        "controller",
        "estimator",
        "estimator_rms_m",
        "estimator_rms_d1_m_s",
    ] {
        run.as_object_mut().expect("run object").remove(k);
    }
    run
}

fn temp(tag: &str) -> std::path::PathBuf {
    common::temp_path(&format!("own-{tag}"))
}

/// The same law in-process (library) and over the pipe (Python) gives the same metrics.json
/// to the bit: the pipe carries shortest round-trip decimals both ways and the two laws do
/// the same arithmetic in the same order (docs/controller-protocol.md).
#[test]
fn pd_law_in_rust_and_over_the_pipe_gives_the_same_metrics() {
    let root = common::root();
    let scenario = root.join("scenarios/paper-circle.toml");
    for plant in [Plant::Reduced, Plant::Planar, Plant::Rapier] {
        let ov = Overrides {
            duration_s: Some(5.0),
            ..Default::default()
        };
        let dir_a = temp(&format!("lib-{plant}"));
        let tb = Testbed::with_overrides(&scenario, &ov)
            .expect("scenario")
            .plant(plant)
            .out(&dir_a);
        let report = tb.run(common::pd_for(&tb)).expect("library run");
        assert!(report.runs[0].metrics.completed, "{:?}", report.runs[0]);

        let dir_b = temp(&format!("pipe-{plant}"));
        let (code, out) = common::skidlab(&common::circle_args(
            plant.name(),
            "exec:python3 examples/controllers/pd_d.py",
            "5",
            &["--out", dir_b.to_str().expect("utf-8")],
        ));
        assert_eq!(code, 0, "{out}");
        // The summary's columns widen to the command's name: header and row end together
        // (they did not: a name past 15 characters pushed its row's numbers right).
        let mut table = out
            .lines()
            .filter(|l| l.starts_with(plant.name()) || l.starts_with("plant "));
        let (head, row) = (table.next().expect("header"), table.next().expect("row"));
        assert!(
            row.contains("exec:python3 examples/controllers/pd_d.py"),
            "{out}"
        );
        assert_eq!(head.chars().count(), row.chars().count(), "{head}\n{row}");
        let a = metrics_of(&dir_a.join("metrics.json"));
        let b = metrics_of(&dir_b.join("metrics.json"));
        assert_eq!(a, b, "{plant}: library and pipe differ");
        // The trace channels the Python law declares reach the time series.
        let ts = std::fs::read_to_string(dir_b.join("timeseries.csv")).expect("csv");
        let row = ts.lines().nth(2).expect("a row");
        assert!(
            row.contains("e_x_m=") && row.contains("omega_des_rad_s="),
            "{row}"
        );
        let _ = std::fs::remove_dir_all(&dir_a);
        let _ = std::fs::remove_dir_all(&dir_b);
    }
}

/// A controller that crashes, hangs or writes garbage stops the run with exit 1 and a
/// diagnostic naming the sample, and the outputs written so far stay complete.
#[test]
fn a_failing_external_controller_stops_the_run_with_a_diagnostic() {
    for (tag, script, want) in [
        (
            "crash",
            "import sys,json; print(json.dumps({'type':'ready'}),flush=True); sys.stdin.readline(); sys.stdin.readline(); sys.exit(3)",
            "exit",
        ),
        (
            "garbage",
            "import sys,json; print(json.dumps({'type':'ready'}),flush=True); sys.stdin.readline(); sys.stdin.readline(); print('hello', flush=True); sys.stdin.readline()",
            "hello",
        ),
    ] {
        let dir = temp(tag);
        std::fs::create_dir_all(&dir).expect("dir");
        let py = dir.join("ctrl.py");
        std::fs::write(&py, script).expect("script");
        let cmd = format!("exec:python3 {}", py.display());
        let out_dir = dir.join("out");
        let (code, out) = common::skidlab(&common::circle_args(
            "reduced",
            &cmd,
            "2",
            &["--out", out_dir.to_str().expect("utf-8")],
        ));
        assert_eq!(code, 1, "{tag}: {out}");
        assert!(out.contains(want), "{tag}: {out}");
        assert!(
            out.contains("k = ") || out.contains("sample"),
            "{tag}: {out}"
        );
        let m = std::fs::read_to_string(out_dir.join("metrics.json")).expect("metrics.json");
        assert!(m.contains("\"completed\": false"), "{tag}: {m}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// `[controller.exec] sample_timeout_s` sets the per-sample timeout: a controller that takes
/// 1.5 s for its first reply passes with the default 2 s and stops the run at sample 0 with
/// 0.3 s.
#[test]
fn the_scenario_sets_the_external_controllers_timeouts() {
    let root = common::root();
    let dir = temp("exec-timeout");
    std::fs::create_dir_all(&dir).expect("dir");
    let py = dir.join("slow.py");
    std::fs::write(
        &py,
        "import sys, json, time\n\
         print(json.dumps({'type': 'ready'}), flush=True)\n\
         sys.stdin.readline()\n\
         for line in sys.stdin:\n\
         \x20   m = json.loads(line)\n\
         \x20   if m['type'] == 'end':\n\
         \x20       break\n\
         \x20   if m['k'] == 0:\n\
         \x20       time.sleep(1.5)\n\
         \x20   print(json.dumps({'k': m['k'], 'tau_l_nm': 0.0, 'tau_r_nm': 0.0}), flush=True)\n",
    )
    .expect("script");
    let base = std::fs::read_to_string(root.join("scenarios/paper-circle.toml")).expect("scenario");
    let robot = root.join("robots/p3at.urdf");
    let base = base.replace(
        "\"../robots/p3at.urdf\"",
        &format!("{:?}", robot.display().to_string()),
    );
    let cmd = format!("exec:python3 {}", py.display());
    for (tag, section, want_code) in [
        ("default", String::new(), 0),
        (
            "short",
            "\n[controller.exec]\nsample_timeout_s = 0.3\n".to_string(),
            1,
        ),
    ] {
        let sc = dir.join(format!("{tag}.toml"));
        std::fs::write(&sc, format!("{base}{section}")).expect("write scenario");
        let out_dir = dir.join(format!("out-{tag}"));
        let (code, out) = common::skidlab(&common::plant_args(
            "run",
            sc.to_str().expect("utf-8"),
            "reduced",
            &cmd,
            "0.01",
            &["--out", out_dir.to_str().expect("utf-8")],
        ));
        assert_eq!(code, want_code, "{tag}: {out}");
        if want_code == 1 {
            assert!(out.contains("no reply within 0.3 s"), "{tag}: {out}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
