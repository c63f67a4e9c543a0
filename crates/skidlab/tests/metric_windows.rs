//! Metrics measured over the part of a run they name (probe of the CLI, 2026-12-24).

mod common;

/// The overshoot of a circle counts from when D first gets to it: a start outside the circle
/// is no overshoot (was: the start's 2 m distance, from "reached" set at the first sample).
#[test]
fn a_start_outside_the_circle_is_no_overshoot() {
    let dir = common::fresh_dir("overshoot-outside");
    let sc = common::paper_circle_with(
        &dir,
        "outside.toml",
        &[(
            "initial_pose = [0.0, 0.0, 0.0]",
            "initial_pose = [4.0, 0.0, 1.5707963267948966]",
        )],
    );
    let out = dir.join("out");
    let args = common::plant_args(
        "run",
        sc.to_str().expect("utf-8"),
        "reduced",
        "robust",
        "20",
        &["--out", out.to_str().expect("utf-8")],
    );
    let (code, text) = common::skidlab(&args);
    assert_eq!(code, 0, "{text}");
    let m = common::read_json(&out.join("metrics.json"));
    let over = m["runs"][0]["overshoot_m"]
        .as_f64()
        .expect("a circle's overshoot");
    // D starts 2.0005 m outside (at (4, d0), heading along +y); after it first gets to the
    // circle, robust on the reduced plant stays within 0.18 mm of it (measured 1.78e-4 m).
    // With the start counted it was 2.0005 m.
    assert!(over < 0.01, "overshoot {over} m: {text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run that stopped early has its final x_ICR over its own last 10 s, as its final error
/// (was: over the planned duration's last 10 s, so a run stopped at 11.6 s of 30 had none).
#[test]
fn a_stopped_run_has_its_final_x_icr_over_its_last_10_s() {
    let dir = common::fresh_dir("x-icr-stopped");
    let out = dir.join("out");
    let args = common::circle_args(
        "rapier",
        "adaptive",
        "30",
        &["--out", out.to_str().expect("utf-8"), "--allow-stopped"],
    );
    let (code, text) = common::skidlab(&args);
    assert_eq!(code, 0, "{text}");
    let m = common::read_json(&out.join("metrics.json"));
    let run = &m["runs"][0];
    // The paper's adaptive law leaves rapier's envelope at 11.6 s (docs/exit-codes.md).
    let t_end = run["t_end_s"].as_f64().expect("t_end");
    assert!(t_end < 20.0, "it stopped early: {t_end} s");
    let x = run["x_icr_final_m"].as_f64();
    assert!(x.is_some_and(f64::is_finite), "x_icr_final_m {x:?}: {text}");
    let _ = std::fs::remove_dir_all(&dir);
}
