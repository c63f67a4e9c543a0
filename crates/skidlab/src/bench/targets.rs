//! The targets of docs/performance.md, judged on a [`BenchReport`].

use super::{BenchReport, PAPER_CONTROLLER, TargetCheck, check};

pub(super) fn targets(r: &BenchReport) -> Vec<TargetCheck> {
    let note = |plant: &str, ctl: &str| {
        r.runs
            .iter()
            .find(|x| x.plant == plant && x.controller == ctl && !x.completed)
            .map(|x| {
                format!(
                    "the run stopped at t = {:.1} s (diverged); the figure covers that part",
                    x.simulated_s
                )
            })
    };
    let mut t = Vec::new();
    let rtf = [
        (
            "rapier",
            PAPER_CONTROLLER,
            r.rtf_rapier_adaptive,
            100.0,
            Some(200.0),
        ),
        ("rapier", "robust", r.rtf_rapier_robust, 100.0, Some(200.0)),
        (
            "reduced",
            PAPER_CONTROLLER,
            r.rtf_reduced_adaptive,
            2000.0,
            None,
        ),
        ("reduced", "robust", r.rtf_reduced_robust, 2000.0, None),
        (
            "planar",
            PAPER_CONTROLLER,
            r.rtf_planar_adaptive,
            2000.0,
            None,
        ),
        ("planar", "robust", r.rtf_planar_robust, 2000.0, None),
    ];
    for (plant, ctl, v, threshold, goal) in rtf {
        let cpu = r
            .runs
            .iter()
            .find(|x| x.plant == plant && x.controller == ctl)
            .and_then(|x| x.rtf_cpu);
        let mut c = check(&format!("rtf_{plant}_{ctl}"), v, true, threshold, goal).with_cpu(cpu);
        c.note = note(plant, ctl);
        t.push(c);
    }
    t.push(
        check(
            "sweep_speedup_2_jobs",
            r.sweep_speedup_2_jobs,
            true,
            1.8,
            None,
        )
        .with_cpu(r.sweep_speedup_2_jobs_idle_estimate),
    );
    let rec = r.recording.as_ref();
    t.push(check(
        "recording.extra_wall_fraction",
        rec.map(|c| c.extra_wall_fraction),
        false,
        0.25,
        None,
    ));
    t.push(check(
        "recording.peak_rss_mb_recorded",
        rec.and_then(|c| c.peak_rss_mb_recorded),
        false,
        150.0,
        None,
    ));
    t.push(check(
        "physics_step_vs_mujoco",
        r.physics_step_vs_mujoco,
        false,
        1.0,
        None,
    ));
    // Issue 15: the pipe protocol at >= 20 000 samples/s (a 100 s run at 1 ms in <= 5 s),
    // judged on the faster framing (the protocol offers both; NDJSON is the default).
    t.push(check(
        "pipe_samples_per_s",
        match (r.pipe_json_samples_per_s, r.pipe_binary_samples_per_s) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        },
        true,
        20_000.0,
        None,
    ));
    // Issue 15: a 100 s run at 1 ms with a Python controller in <= 5 s; stepping from Python.
    t.push(check(
        "python_callback_samples_per_s",
        r.python_callback_samples_per_s,
        true,
        20_000.0,
        None,
    ));
    t.push(check(
        "python_step_steps_per_s",
        r.python_step_steps_per_s,
        true,
        50_000.0,
        None,
    ));
    t
}
