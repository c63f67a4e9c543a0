//! Bounds on the work a run asks for, checked before it starts: at least one control step,
//! at most [`MAX_SAMPLES`] control samples, and at most a budget of integrator / physics steps
//! per run ([`DEFAULT_MAX_STEPS`], raised with `--max-steps N` or the scenario's
//! `sim.max_steps`). A scenario whose duration or steps would run for hours is refused with a
//! message saying how much work it asks for and how to allow it. Sub-steps per sample are
//! bounded by the scenario checks (`skidlab_scenario::MAX_SUBSTEPS_PER_SAMPLE`).

use std::sync::atomic::{AtomicU64, Ordering};

use skidlab_core::IntegratorKind;
use skidlab_core::num::short;
use skidlab_scenario::Scenario;
use skidlab_sim::SimConfig;

use crate::error::Failure;

/// Largest number of control samples of one run.
pub const MAX_SAMPLES: f64 = 1e9;

/// Default budget of integrator / physics steps of one run (samples × sub-steps per sample of
/// the finest plant the scenario configures): 2e9, about 3 hours of rapier steps or a few
/// minutes of an analytic plant.
pub const DEFAULT_MAX_STEPS: u64 = 2_000_000_000;

pub use skidlab_scenario::MAX_MU;

/// `--max-steps` of this process (0: not given).
static MAX_STEPS_FLAG: AtomicU64 = AtomicU64::new(0);

/// Sets the step budget of every run of this process (`--max-steps N`); it takes precedence
/// over the scenario's `sim.max_steps`.
pub fn set_max_steps(n: u64) {
    MAX_STEPS_FLAG.store(n, Ordering::SeqCst);
}

/// The step budget in effect: `--max-steps`, else the scenario's `sim.max_steps`, else
/// [`DEFAULT_MAX_STEPS`].
pub fn max_steps(sc: &Scenario) -> u64 {
    match MAX_STEPS_FLAG.load(Ordering::SeqCst) {
        0 => sc.spec.sim.max_steps.unwrap_or(DEFAULT_MAX_STEPS),
        n => n,
    }
}

/// Checks a value of a command-line flag that must be a finite number > 0.
pub fn positive_flag(flag: &str, v: f64) -> Result<f64, Failure> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Failure::Input(format!(
            "error: invalid value `{}` for `{flag}`: expected a finite number > 0",
            short(v)
        )))
    }
}

/// Checks a `--slope` angle [deg]: in [0, 45], the range of `[terrain.slope] angle_deg`.
pub fn slope_flag(v: f64) -> Result<f64, Failure> {
    if (0.0..=45.0).contains(&v) {
        Ok(v)
    } else {
        Err(Failure::Input(format!(
            "error: invalid value `{}` for `--slope`: expected an angle in [0, 45] degrees",
            short(v)
        )))
    }
}

/// Sub-steps per control sample of the finest plant the scenario configures (the analytic
/// plants' fixed step, rapier's `physics.dt_s`; 1 for the adaptive `dopri5`, whose steps are
/// not known in advance).
pub fn substeps_per_sample(sc: &Scenario) -> f64 {
    let m = &sc.spec.sim;
    let analytic = if m.integrator == IntegratorKind::Dopri5 {
        1.0
    } else {
        (m.sample_period_s / m.plant_step_s).round().max(1.0)
    };
    let dt = sc.spec.physics.dt_s.unwrap_or(1e-3);
    let rapier = (m.sample_period_s / dt).round().max(1.0);
    analytic.max(rapier)
}

/// Checks the work of a run with clock `sim` (the scenario's, with `--duration` applied when
/// `duration_flag` is set) against the bounds; errors point at the scenario key or name the
/// flag.
pub fn check_work(sc: &Scenario, sim: &SimConfig, duration_flag: bool) -> Result<(), Failure> {
    let ts = sim.sample_period_s;
    let d = sim.duration_s;
    let at_duration = |msg: String| -> Failure {
        if duration_flag {
            Failure::Input(format!(
                "error: invalid value `{}` for `--duration`: {msg}",
                short(d)
            ))
        } else {
            sc.error_at(
                &["sim", "duration_s"],
                format!("sim.duration_s = {}: {msg}", short(d)),
            )
            .into()
        }
    };
    let samples = (d / ts + 1e-9).floor();
    if samples < 1.0 {
        return Err(at_duration(format!(
            "shorter than one control sample (sim.sample_period_s = {} s): the run would make no step",
            short(ts)
        )));
    }
    if samples > MAX_SAMPLES {
        return Err(at_duration(format!(
            "{} control samples of {} s, above the limit of {}",
            short(samples),
            short(ts),
            short(MAX_SAMPLES)
        )));
    }
    let sub = substeps_per_sample(sc);
    let steps = samples * sub;
    let budget = max_steps(sc);
    // A budget the user set is the value to blame (was: `--duration`, for a `--max-steps`
    // too small); the default budget is the duration's.
    // dopri5 picks its own steps: one a sample is its least.
    let adaptive = sc.spec.sim.integrator == IntegratorKind::Dopri5 && sub == 1.0;
    let needs = format!(
        "the run needs {}{} steps ({} samples × {} sub-step{}{})",
        if adaptive { "at least " } else { "" },
        short(steps),
        short(samples),
        short(sub),
        if sub == 1.0 { "" } else { "s" },
        if adaptive {
            ", dopri5 choosing its own"
        } else {
            ""
        }
    );
    if steps > budget as f64 && MAX_STEPS_FLAG.load(Ordering::SeqCst) != 0 {
        return Err(Failure::Input(format!(
            "error: invalid value `{budget}` for `--max-steps`: {needs}; give at least that, or shorten the run"
        )));
    }
    if steps > budget as f64 && sc.spec.sim.max_steps.is_some() {
        return Err(sc
            .error_at(
                &["sim", "max_steps"],
                format!(
                    "sim.max_steps = {budget}: {needs}; give at least that, or shorten the run"
                ),
            )
            .into());
    }
    if steps > budget as f64 {
        return Err(at_duration(format!(
            "{needs}, above the budget of {budget} steps per run; raise it with `--max-steps N` \
             or `sim.max_steps`, or shorten the run"
        )));
    }
    Ok(())
}

/// Checks the terrain μ in effect (scenario or `--mu`) against [`MAX_MU`].
pub fn check_mu(sc: &Scenario, mu: f64, mu_flag: bool) -> Result<(), Failure> {
    if mu <= MAX_MU {
        return Ok(());
    }
    let msg = format!(
        "μ = {} is above {}: not a friction coefficient",
        short(mu),
        short(MAX_MU)
    );
    if mu_flag {
        Err(Failure::Input(format!(
            "error: invalid value `{}` for `--mu`: {msg}",
            short(mu)
        )))
    } else {
        Err(sc
            .error_at(&["terrain", "mu"], format!("terrain.mu: {msg}"))
            .into())
    }
}

/// `A SEP B` with both halves parsed (white space around them allowed): the shape of
/// `--wheel-speed L,R` and `--shard I/N`; `None` if either half does not parse.
pub fn split_two<T: std::str::FromStr>(s: &str, sep: char) -> Option<(T, T)> {
    let (a, b) = s.split_once(sep)?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}
