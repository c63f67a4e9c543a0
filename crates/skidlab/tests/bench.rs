//! `skidlab bench` on a short run: every figure the report promises is there and plausible,
//! and the integrator comparison ranks the settings as their accuracy says. Timing values are
//! only checked for being finite and positive: speed targets are measured by `skidlab bench`
//! itself, never asserted in a test (the machines are shared).

mod common;
use common::root;

use skidlab::bench::{
    BENCH_CONTROLLERS, BENCH_INTEGRATORS, BENCH_PLANTS, BenchOptions, BenchReport, bench,
};

fn short_report() -> BenchReport {
    let opts = BenchOptions {
        scenario: root().join("scenarios/paper-circle.toml"),
        robots_dir: root().join("robots"),
        duration_s: Some(3.0),
        physics_steps: 400,
        sweep_cases: 2,
        sweep_case_s: 1.0,
        repeats: 1,
        record: false,
        ..BenchOptions::default()
    };
    bench(&opts).expect("bench runs")
}

/// `--python-json`: the figures of `python/bench_py.py --out` become the two Python targets,
/// judged against issue 15's thresholds; a file without them is an input error.
#[test]
fn python_json_feeds_the_python_targets() {
    let dir = std::env::temp_dir().join(format!("skidlab-bench-py-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let good = dir.join("bench_py.json");
    std::fs::write(
        &good,
        r#"{"python_callback_samples_per_s": 30000.0, "python_step_steps_per_s": 40000.0}"#,
    )
    .expect("write");
    let opts = |p: &std::path::Path| BenchOptions {
        robots_dir: root().join("robots"),
        physics_steps: 400,
        physics_only: true,
        python_json: Some(p.to_path_buf()),
        ..BenchOptions::default()
    };
    let r = bench(&opts(&good)).expect("bench runs");
    assert_eq!(r.python_callback_samples_per_s, Some(30000.0));
    let verdict = |name: &str| {
        r.targets
            .iter()
            .find(|t| t.name == name)
            .and_then(|t| t.pass)
    };
    assert_eq!(verdict("python_callback_samples_per_s"), Some(true));
    assert_eq!(verdict("python_step_steps_per_s"), Some(false));

    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"python_callback_samples_per_s": 30000.0}"#).expect("write");
    match bench(&opts(&bad)) {
        Err(skidlab::Failure::Input(m)) => assert!(m.contains("python_step_steps_per_s"), "{m}"),
        other => panic!("expected an input error, got {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn positive(v: Option<f64>, what: &str) -> f64 {
    let v = v.unwrap_or_else(|| panic!("{what} missing"));
    assert!(v.is_finite() && v > 0.0, "{what} = {v}");
    v
}

#[test]
fn short_bench_reports_every_figure() {
    let r = short_report();
    positive(r.physics_step_us_p3at, "physics_step_us_p3at");
    positive(r.physics_step_us_husky, "physics_step_us_husky");
    positive(r.controller_us_adaptive, "controller_us_adaptive");
    positive(r.controller_us_robust, "controller_us_robust");
    positive(r.sweep_speedup_2_jobs, "sweep_speedup_2_jobs");
    // The pipe with the Python PD of examples/controllers/pd_d.py, both framings (issue 15).
    positive(r.pipe_json_samples_per_s, "pipe_json_samples_per_s");
    positive(r.pipe_binary_samples_per_s, "pipe_binary_samples_per_s");
    assert!(
        r.targets
            .iter()
            .any(|t| t.name == "pipe_samples_per_s" && t.pass.is_some()),
        "the pipe target is judged"
    );
    positive(r.peak_rss_mb, "peak_rss_mb");
    assert!(r.recording.is_none() && r.recording_unavailable.is_some());
    // One phrase, not "not measured (not asked for (record: false))".
    let table = r.table();
    assert!(
        table.contains("recording: not measured: --no-record was given"),
        "{table}"
    );
    assert!(!table.contains("(not asked for ("), "{table}");

    // One closed loop per plant and controller, all of them complete over 3 s (the paper
    // controller leaves rapier's envelope only at 15.9 s).
    assert_eq!(r.runs.len(), BENCH_PLANTS.len() * BENCH_CONTROLLERS.len());
    for run in &r.runs {
        assert!(run.rtf.is_finite() && run.rtf > 0.0, "{run:?}");
        assert!((run.simulated_s - 3.0).abs() < 1e-9, "{run:?}");
        assert!(run.completed, "{run:?}");
        assert!(run.final_error_m.is_finite(), "{run:?}");
    }

    // Every target named, each with a verdict (the MuJoCo one needs --mujoco-json).
    let names: Vec<&str> = r.targets.iter().map(|t| t.name.as_str()).collect();
    for want in [
        "rtf_rapier_robust",
        "rtf_reduced_adaptive",
        "rtf_planar_adaptive",
        "sweep_speedup_2_jobs",
        "recording.extra_wall_fraction",
        "physics_step_vs_mujoco",
        "python_callback_samples_per_s",
        "python_step_steps_per_s",
    ] {
        assert!(
            names.contains(&want),
            "target {want} missing from {names:?}"
        );
    }
    for t in &r.targets {
        assert_eq!(t.pass.is_some(), t.value.is_some(), "{t:?}");
    }

    // The integrator comparison: the scenario's setting and the five fixed-step ones, on both
    // analytic plants.
    assert_eq!(r.integrators.len(), 2 * (1 + BENCH_INTEGRATORS.len()));
    for plant in ["reduced", "planar"] {
        let rows: Vec<_> = r.integrators.iter().filter(|x| x.plant == plant).collect();
        let own = rows
            .iter()
            .find(|x| x.scenario_setting)
            .expect("scenario row");
        assert_eq!(own.integrator, "dopri5");
        let by = |name: &str, h: f64| {
            rows.iter()
                .find(|x| x.integrator == name && x.plant_step_s == Some(h))
                .unwrap_or_else(|| panic!("{plant}: {name} {h} missing"))
        };
        let ode3 = by("ode3", 1e-4);
        assert_eq!(ode3.evaluations_per_sample, Some(30));
        assert_eq!(by("rk4", 2.5e-4).evaluations_per_sample, Some(16));
        let ros2 = by("ros2", 1e-3);
        for x in &rows {
            eprintln!(
                "{plant} {} {:?}: max deviation {:e} m",
                x.integrator, x.plant_step_s, x.max_position_deviation_m
            );
        }
        // Measured over these 3 s (reduced / planar): dopri5 3.9e-9 / 4.1e-10 m, ode3 at
        // 0.1 ms 1.7e-7 / 2.7e-7 m, ros2 at 1 ms 1.2e-3 / 5.8e-3 m. The bounds keep a margin of
        // 25 or more, and the order of accuracy must hold.
        assert!(own.max_position_deviation_m < 1e-7, "{own:?}");
        assert!(ode3.max_position_deviation_m < 1e-5, "{ode3:?}");
        assert!(ros2.max_position_deviation_m > 10.0 * ode3.max_position_deviation_m);
        assert!(ode3.max_position_deviation_m > own.max_position_deviation_m);
    }

    // The JSON keys a user's script reads.
    let json = serde_json::to_value(&r).expect("serialises");
    for key in [
        "physics_step_us_p3at",
        "rtf_rapier_robust",
        "rtf_reduced_adaptive",
        "sweep_speedup_2_jobs",
        "integrators",
        "targets",
        "peak_rss_mb",
    ] {
        assert!(json.get(key).is_some(), "JSON key {key} missing");
    }
}
