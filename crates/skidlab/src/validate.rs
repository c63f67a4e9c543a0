//! `skidlab validate`: one closed-loop run with the validator attached (spec sec. 8).

use serde::Serialize;
use skidlab_core::{ControllerChoice, PlantKind};
use skidlab_sim::{Flow, Observer, RunOutcome, SampleRecord};
use skidlab_validate::{ValidationReport, Validator};
use skidlab_viz::ValidationLogger;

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
    validate_recorded(setup, plant_kind, controller, None)
}

/// [`validate`], and into `recording` (if any) the run with its recorder and the validator's
/// stream ([`StreamedValidator`]).
pub fn validate_recorded(
    setup: &RunSpec,
    plant_kind: PlantKind,
    controller: &ControllerChoice,
    recording: Option<&skidlab_viz::Recording>,
) -> Result<ValidatedRun, Failure> {
    let mut plant = setup.make_plant(plant_kind)?;
    let name = controller.name();
    let mut v = StreamedValidator::new(
        setup.make_validator(),
        recording.map(|r| ValidationLogger::new(r, plant_kind.name(), &name)),
    );
    if let Some(r) = recording {
        r.send_layout(
            &[(plant_kind.name(), name.as_str())],
            &setup.make_validator().names(),
        )
        .map_err(|e| Failure::Runtime(format!("error: cannot record: {e}")))?;
    }
    let mut recorder = match recording {
        Some(r) => Some(setup.rerun_recorder(
            r,
            plant_kind.name(),
            &name,
            &setup.reference_polyline_m(),
        )?),
        None => None,
    };
    let mut extra: Vec<&mut dyn Observer> = vec![&mut v];
    if let Some(o) = recorder.as_mut() {
        extra.push(o);
    }
    let run = run_single(setup, plant_kind, plant.as_mut(), controller, &mut extra)?;
    let validation = v
        .validator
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

/// The validator as an observer that also streams what it measures into a rerun recording:
/// every assumption's value, threshold and verdict at the recording's pace (and at every
/// verdict change, which also goes to the text log with the values that changed it), x_ICR of
/// the restarted planar model on the ICR plot, and each finished prediction as a ghost path
/// against the physics' one. Without a logger it is the plain [`Validator`]. A logging error
/// stops the stream (reported once on stderr), never the run.
pub struct StreamedValidator {
    /// The validator (its report once the run has finished).
    pub validator: Validator,
    logger: Option<ValidationLogger>,
    /// The assumptions in report order (their lanes in the verdict chart).
    names: Vec<String>,
    /// Per assumption: the raw verdict, since when [s], and the verdict shown.
    shown: Vec<(bool, f64, Option<bool>)>,
}

/// How long a per-sample verdict must persist before the stream shows it changed [s]: the
/// report's own merge gap for violation intervals (`skidlab_validate`, 0.05 s), so that a
/// quantity chattering across its threshold does not fill the log with a line per sample.
pub const VERDICT_DEBOUNCE_S: f64 = 0.05;

impl std::fmt::Debug for StreamedValidator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamedValidator")
            .field("validator", &self.validator)
            .field("streaming", &self.logger.is_some())
            .finish()
    }
}

impl StreamedValidator {
    /// A validator streaming into `logger` (none: not streamed).
    pub fn new(validator: Validator, logger: Option<ValidationLogger>) -> Self {
        let names = validator.names();
        let shown = vec![(true, 0.0, None); names.len()];
        Self {
            validator,
            logger,
            names,
            shown,
        }
    }

    /// Logs the latest checks, the finished predictions and the planar model's x_ICR (the
    /// validator, the logger and the lanes borrowed apart: nothing is copied per sample).
    fn stream(&mut self, t_s: f64) -> Result<(), skidlab_viz::VizError> {
        let Self {
            validator,
            logger,
            names,
            shown,
        } = self;
        let Some(l) = logger.as_mut() else {
            return Ok(());
        };
        for c in validator.checks() {
            let Some(lane) = names.iter().position(|n| *n == c.name) else {
                continue;
            };
            let sparse = names[lane].starts_with("prediction_");
            let holds = debounced(&mut shown[lane], sparse, t_s, c.holds);
            let changed = l.last_holds(&c.name).is_some_and(|h| h != holds);
            if changed || l.due(t_s, &c.name) {
                l.log_validation(t_s, &c.name, c.value, c.threshold, holds)?;
                l.log_verdict_lane(t_s, &c.name, lane, holds)?;
            }
        }
        for g in validator.ghosts() {
            l.log_ghost(t_s, g.model, &g.path_xy_m)?;
        }
        if let Some(s) = validator.last_sample()
            && l.due(t_s, "x_icr_planar_prediction")
        {
            l.log_model_x_icr(t_s, s.x_icr_planar_m)?;
            l.log_ground_tilt(
                t_s,
                s.ground_slope_rad,
                s.ground_pitch_rad,
                s.ground_roll_rad,
            )?;
        }
        Ok(())
    }
}

/// The verdict to show for a check at `t_s`, from its lane's (raw verdict, since when [s],
/// verdict shown): a per-sample check's verdict changes once the raw one has persisted
/// [`VERDICT_DEBOUNCE_S`]; a prediction (`sparse`: evaluated once per restart) shows its raw
/// verdict.
fn debounced(lane: &mut (bool, f64, Option<bool>), sparse: bool, t_s: f64, holds: bool) -> bool {
    let (raw, since, shown) = lane;
    if *raw != holds {
        *raw = holds;
        *since = t_s;
    }
    let show = match *shown {
        None => holds,
        Some(_) if sparse => holds,
        Some(prev) if prev != *raw && t_s - *since + 1e-9 >= VERDICT_DEBOUNCE_S => *raw,
        Some(prev) => prev,
    };
    *shown = Some(show);
    show
}

impl Observer for StreamedValidator {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        let flow = self.validator.on_sample(rec);
        if let Err(e) = self.stream(rec.t_s) {
            eprintln!(
                "warning: the validation stream stopped at t = {} s: {e}",
                rec.t_s
            );
            self.logger = None;
        }
        flow
    }

    fn on_finish(&mut self, o: &RunOutcome) {
        self.validator.on_finish(o);
    }
}

/// The readable table of a validated run.
pub fn table(v: &ValidatedRun) -> String {
    let window = skidlab_sim::metrics::FINAL_WINDOW_S;
    let includes_start = if v.run.metrics.t_end_s <= window + 1e-9 {
        format!(
            " (over the whole run: it is not longer than the {} s window, so the start counts)",
            skidlab_core::num::short(window)
        )
    } else {
        String::new()
    };
    let mut s = format!(
        "validation of {} on {} ({} / {}), terrain {}, final tracking error {} m{includes_start}\n",
        v.scenario,
        v.run.plant,
        v.run.controller,
        v.run.estimator,
        v.terrain,
        skidlab_core::num::rounded(v.run.metrics.final_error_m, 4)
    );
    let th = &v.validation.thresholds;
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
            .map(|[t0, t1]| {
                // An instant (one sample, or a few within 5 ms) is one time, to the ms.
                if t1 - t0 < 0.005 {
                    format!("{t0:.3}")
                } else if t1 - t0 < 0.1 {
                    format!("{t0:.3}-{t1:.3}")
                } else {
                    format!("{t0:.2}-{t1:.2}")
                }
            })
            .collect();
        let more = if a.violated_intervals_s.len() > 4 {
            format!(" (+{} more)", a.violated_intervals_s.len() - 4)
        } else {
            String::new()
        };
        // Nothing measured (no sample) prints "-", not NaN.
        let e = |x: f64| {
            if x.is_nan() {
                "-".to_string()
            } else {
                format!("{x:.4e}")
            }
        };
        let few = if a.samples > 0 && a.samples < skidlab_validate::MIN_SAMPLES_FOR_VERDICT {
            format!(" (only {} samples)", a.samples)
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{:<28} {:<26} {:>11} {:>11} {:>11} {:>11}  {:<13} {}{}{}\n",
            a.name,
            a.statistic,
            e(a.mean),
            e(a.p95),
            e(a.max),
            // A prediction is judged against abs + rel × the distance driven (d) over its
            // horizon, not against abs alone: the column says so.
            if a.threshold_rule.is_some() {
                format!(
                    "{}+{}%d",
                    skidlab_core::num::short(a.threshold),
                    skidlab_core::num::rounded(100.0 * th.prediction_rel, 3)
                )
            } else {
                e(a.threshold)
            },
            a.verdict.as_str(),
            iv.join(", "),
            more,
            few
        ));
    }
    s.push_str(&format!(
        "f+ measured (max |f_hat|^2): {:.4e}\n",
        v.validation.f_plus_measured_n2
    ));
    if v.validation
        .assumptions
        .iter()
        .any(|a| a.threshold_rule.is_some())
    {
        s.push_str(
            "predictions: a sample violates when its error exceeds the threshold's metres plus \
             its percentage of the distance d driven over the horizon\n",
        );
    }
    s
}
