//! `skidlab validate`: one closed-loop run with the validator attached (spec sec. 8).

use serde::Serialize;
use skidlab_core::{ControllerChoice, PlantKind};
use skidlab_validate::{ValidationReport, Validator};

use crate::error::Failure;
use crate::runner::{RunRecord, run_single};
use crate::spec::RunSpec;

/// A validated run: its metrics and the validator's report.
#[derive(Debug, Clone, Serialize)]
pub struct ValidatedRun {
    /// Scenario path.
    pub scenario: String,
    /// Terrain base material.
    pub terrain: String,
    /// Reference speed [m/s] (peak).
    pub speed_m_s: f64,
    /// The run.
    pub run: RunRecord,
    /// The validation.
    pub validation: ValidationReport,
}

/// Runs `plant` × `controller` with the validator.
pub fn validate(
    setup: &RunSpec,
    plant_kind: PlantKind,
    controller: &ControllerChoice,
) -> Result<ValidatedRun, Failure> {
    let mut plant = setup.make_plant(plant_kind)?;
    let mut v = Validator::new(
        setup.vehicle.params,
        setup.terrain,
        setup.d0_m,
        setup.sim.sample_period_s,
        setup.integrator,
        setup.validation,
    );
    let run = run_single(setup, plant_kind, plant.as_mut(), controller, &mut [&mut v])?;
    let validation = v
        .report()
        .cloned()
        .ok_or_else(|| Failure::Runtime("validation report missing".into()))?;
    Ok(ValidatedRun {
        scenario: setup.scenario_path.display().to_string(),
        terrain: setup.terrain_map.base.name.clone(),
        speed_m_s: setup
            .trajectory
            .max_speed_m_s(setup.sim.duration_s.min(200.0)),
        run,
        validation,
    })
}

/// The readable table of a validated run.
pub fn table(v: &ValidatedRun) -> String {
    let mut s = format!(
        "validation of {} on {} ({} / {}), terrain {}, final tracking error {:.4} m\n",
        v.scenario,
        v.run.plant,
        v.run.controller,
        v.run.estimator,
        v.terrain,
        v.run.metrics.final_error_m
    );
    s.push_str(&format!(
        "{:<28} {:<26} {:>11} {:>11} {:>11} {:>11}  {:<13} {}\n",
        "assumption",
        "statistic",
        "mean",
        "p95",
        "max",
        "threshold",
        "verdict",
        "violated during [s]"
    ));
    for a in &v.validation.assumptions {
        let iv: Vec<String> = a
            .violated_intervals_s
            .iter()
            .take(4)
            .map(|[t0, t1]| format!("{t0:.2}-{t1:.2}"))
            .collect();
        let more = if a.violated_intervals_s.len() > 4 {
            format!(" (+{} more)", a.violated_intervals_s.len() - 4)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{:<28} {:<26} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e}  {:<13} {}{}\n",
            a.name,
            a.statistic,
            a.mean,
            a.p95,
            a.max,
            a.threshold,
            a.verdict.as_str(),
            iv.join(", "),
            more
        ));
    }
    s.push_str(&format!(
        "f+ measured (max |f_hat|^2): {:.4e}\n",
        v.validation.f_plus_measured_n2
    ));
    s
}
