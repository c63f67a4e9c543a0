//! The readable table of a [`BenchReport`].

use std::fmt::Write as _;

use super::{BenchReport, PIPE_SAMPLES, REFERENCE_INTEGRATOR};

fn opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) => format!("{x:.prec$}"),
        None => "-".into(),
    }
}

impl BenchReport {
    /// The readable table: the machine and the measured rates, the closed loops, the
    /// integrators, the sweep and recording costs, then each target's verdict.
    pub fn table(&self) -> String {
        let mut s = String::new();
        self.table_rates(&mut s);
        self.table_runs(&mut s);
        self.table_integrators(&mut s);
        self.table_sweep_recording(&mut s);
        self.table_targets(&mut s);
        s
    }

    /// The machine, the physics step, the pipe, Python and controller rates.
    fn table_rates(&self, s: &mut String) {
        let _ = writeln!(
            *s,
            "skidlab bench {} ({} CPUs, load {} at start, {:.1} s)",
            self.scenario,
            self.cpus,
            opt(self.load_average_start, 2),
            self.bench_wall_s
        );
        let _ = writeln!(
            *s,
            "physics step [µs/step, fastest / median batch]: p3at {} / {}, husky {} / {}",
            opt(self.physics_step_us_p3at, 2),
            opt(self.physics_step_us_p3at_median, 2),
            opt(self.physics_step_us_husky, 2),
            opt(self.physics_step_us_husky_median, 2)
        );
        if let Some(m) = self.mujoco_step_us {
            let _ = writeln!(
                *s,
                "mujoco step (p3at) {m:.2} µs; skidlab / mujoco = {}",
                opt(self.physics_step_vs_mujoco, 2)
            );
        }
        match (self.pipe_json_samples_per_s, &self.pipe_note) {
            (Some(_), _) => {
                let _ = writeln!(
                    *s,
                    "pipe (external controller, {PIPE_SAMPLES} samples): NDJSON {} samples/s, binary framing {} samples/s",
                    opt(self.pipe_json_samples_per_s, 0),
                    opt(self.pipe_binary_samples_per_s, 0)
                );
            }
            (None, Some(n)) => {
                let _ = writeln!(*s, "pipe (external controller): {n}");
            }
            (None, None) => {}
        }
        if self.python_callback_samples_per_s.is_some() {
            let _ = writeln!(
                *s,
                "python (bench_py.py): callable controller {} samples/s, Sim.step {} steps/s",
                opt(self.python_callback_samples_per_s, 0),
                opt(self.python_step_steps_per_s, 0)
            );
        }
        if self.controller_us_adaptive.is_some() {
            let _ = writeln!(
                *s,
                "controller [µs/sample]: adaptive {}, robust {}",
                opt(self.controller_us_adaptive, 3),
                opt(self.controller_us_robust, 3)
            );
        }
    }

    /// One row per closed loop.
    fn table_runs(&self, s: &mut String) {
        if !self.runs.is_empty() {
            let _ = writeln!(
                *s,
                "{:<8} {:<10} {:>8} {:>9} {:>8} {:>9} {:>9} {:>10} {:>9} {:>13}",
                "plant",
                "controller",
                "sim [s]",
                "wall [s]",
                "rtf [x]",
                "wait [s]",
                "cpu rtf",
                "µs/sample",
                "complete",
                "final err [m]"
            );
            for x in &self.runs {
                let _ = writeln!(
                    *s,
                    "{:<8} {:<10} {:>8.1} {:>9.3} {:>8.0} {:>9} {:>9} {:>10.2} {:>9} {:>13.2e}",
                    x.plant,
                    x.controller,
                    x.simulated_s,
                    x.wall_s,
                    x.rtf,
                    opt(x.cpu_wait_s, 3),
                    opt(x.rtf_cpu, 0),
                    x.us_per_sample,
                    x.completed,
                    x.final_error_m
                );
            }
        }
    }

    /// The integrator comparison on the analytic plants.
    fn table_integrators(&self, s: &mut String) {
        if !self.integrators.is_empty() {
            let _ = writeln!(
                *s,
                "integrators on the analytic plants (paper controller; deviation from {} at {} s):",
                REFERENCE_INTEGRATOR.0, REFERENCE_INTEGRATOR.1
            );
            let _ = writeln!(
                *s,
                "{:<8} {:<8} {:>10} {:>10} {:>8} {:>15} {:>13}",
                "plant",
                "method",
                "step [s]",
                "f/sample",
                "rtf [x]",
                "max dev. [m]",
                "final err [m]"
            );
            for x in &self.integrators {
                let _ = writeln!(
                    *s,
                    "{:<8} {:<8} {:>10} {:>10} {:>8.0} {:>15.2e} {:>13.4e}{}",
                    x.plant,
                    x.integrator,
                    x.plant_step_s.map_or("-".into(), |h| format!("{h:.1e}")),
                    x.evaluations_per_sample
                        .map_or("-".into(), |n| n.to_string()),
                    x.rtf,
                    x.max_position_deviation_m,
                    x.final_error_m,
                    if x.scenario_setting {
                        "  (scenario)"
                    } else {
                        ""
                    }
                );
            }
        }
    }

    /// The sweep throughput, the recording cost and the peak memory.
    fn table_sweep_recording(&self, s: &mut String) {
        if let Some(n) = self.sweep_cases {
            let _ = writeln!(
                *s,
                "sweep ({n} cases of {} s, rapier, robust): 1 job {} cases/s, 2 jobs {} cases/s, speedup {}; CPUs busy {} / {}; CPU {} s / {} s, waiting for a CPU {} s / {} s; idle-machine speedup {}",
                opt(self.sweep_case_s, 0),
                opt(self.sweep_cases_per_s_1_job, 3),
                opt(self.sweep_cases_per_s_2_jobs, 3),
                opt(self.sweep_speedup_2_jobs, 2),
                opt(self.sweep_cpu_busy_1_job, 2),
                opt(self.sweep_cpu_busy_2_jobs, 2),
                opt(self.sweep_cpu_s_1_job, 2),
                opt(self.sweep_cpu_s_2_jobs, 2),
                opt(self.sweep_cpu_wait_s_1_job, 2),
                opt(self.sweep_cpu_wait_s_2_jobs, 2),
                opt(self.sweep_speedup_2_jobs_idle_estimate, 2)
            );
        }
        match (&self.recording, &self.recording_unavailable) {
            (Some(c), _) => {
                let _ = writeln!(
                    *s,
                    "recording ({}): wall {:.3} s -> {:.3} s ({:+.1} %), CPU {:.2} s -> {:.2} s ({:+.1} %), peak RSS {} MB -> {} MB, {} bytes",
                    c.sink,
                    c.wall_s_plain,
                    c.wall_s_recorded,
                    100.0 * c.extra_wall_fraction,
                    c.cpu_s_plain,
                    c.cpu_s_recorded,
                    100.0 * c.extra_cpu_fraction,
                    opt(c.peak_rss_mb_plain, 1),
                    opt(c.peak_rss_mb_recorded, 1),
                    c.output_bytes
                        .map(|b| b.to_string())
                        .unwrap_or_else(|| "?".into())
                );
            }
            (None, Some(why)) => {
                let _ = writeln!(*s, "recording: not measured: {why}");
            }
            (None, None) => {}
        }
        let _ = writeln!(*s, "peak RSS of the bench: {} MB", opt(self.peak_rss_mb, 1));
    }

    /// Each target with its verdict.
    fn table_targets(&self, s: &mut String) {
        use skidlab_core::num::rounded;
        let _ = writeln!(*s, "targets:");
        for t in &self.targets {
            let verdict = match t.pass {
                Some(true) => "pass",
                Some(false) => "FAIL",
                None => "n/a",
            };
            let goal = match (t.goal, t.goal_met) {
                (Some(g), Some(m)) => {
                    format!(
                        " (goal {} {}: {})",
                        t.comparison,
                        rounded(g, 6),
                        if m { "met" } else { "not met" }
                    )
                }
                (Some(g), None) => format!(" (goal {} {})", t.comparison, rounded(g, 6)),
                _ => String::new(),
            };
            let cpu = match (t.value_cpu, t.pass_cpu) {
                (Some(v), Some(p)) => {
                    format!(" [on CPU time {v:.3}: {}]", if p { "pass" } else { "FAIL" })
                }
                _ => String::new(),
            };
            let note = t
                .note
                .as_deref()
                .map(|n| format!("; {n}"))
                .unwrap_or_default();
            let _ = writeln!(
                *s,
                "  {verdict:<4} {:<32} {:>10} {} {}{goal}{cpu}{note}",
                t.name,
                opt(t.value, 3),
                t.comparison,
                rounded(t.threshold, 6)
            );
        }
    }
}
