//! The loop: sense → estimate → control → hold → advance, once per sample.

use serde::Serialize;
use skidlab_core::num::short;
use skidlab_core::{
    ControlTrace, Controller, Plant, PlantError, PlantTruth, PoseSample, RefSample, Reference,
    WheelTorques,
};

use crate::sensor::PoseSensor;

/// Clock and actuator settings of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimConfig {
    /// T_s: control sample period [s].
    pub sample_period_s: f64,
    /// Duration [s]; the run has floor(duration / T_s) + 1 samples.
    pub duration_s: f64,
    /// Saturation of each side's torque [N m]; `None` for no limit.
    pub torque_limit_nm: Option<f64>,
    /// Largest speed of a sane state [m/s]: beyond it the run stops as diverged.
    pub max_speed_m_s: f64,
}

/// What observers see at each sample. Borrowed: observers copy what they keep.
#[derive(Debug, Clone, Copy)]
pub struct SampleRecord<'a> {
    /// Sample index k.
    pub k: u64,
    /// t_k = k T_s [s].
    pub t_s: f64,
    /// Plant truth at t_k (never seen by the controller).
    pub truth: &'a PlantTruth,
    /// The pose the controller received.
    pub pose: &'a PoseSample,
    /// The reference block's ζ* and derivatives at t_k.
    pub reference: &'a RefSample,
    /// The controller's trace.
    pub trace: &'a ControlTrace,
    /// The controller's named trace values of this sample ([`Controller::channels`]), the same
    /// names in the same order at every sample.
    pub channels: &'a [(String, f64)],
    /// Torques applied over [t_k, t_k+1) after saturation.
    pub tau: &'a WheelTorques,
    /// True if the saturation acted at this sample.
    pub saturated: bool,
}

/// An observer's verdict after a sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Flow {
    /// Keep going.
    Continue,
    /// Stop the run, with a reason (like Drake's monitor).
    Stop(String),
}

/// A passive block that watches the run.
pub trait Observer {
    /// Called once per sample, after the controller, before the plant advances.
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow;
    /// Called once at the end, whatever the outcome.
    fn on_finish(&mut self, _outcome: &RunOutcome) {}
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
#[non_exhaustive]
pub enum SimError {
    /// The plant failed (non-finite state, envelope, integrator).
    #[error("{message}")]
    Plant {
        /// Time [s].
        t_s: f64,
        /// The plant's message.
        message: String,
        /// The plant's one-line reason ([`PlantError::summary`]).
        summary: String,
        /// Last torques applied.
        last_tau: WheelTorques,
    },
    /// The truth left the sane envelope.
    #[error("diverged at t = {t_s} s on plant `{plant}`: {reason}; state {state}; last torques τ_L = {} N m, τ_R = {} N m", short(last_tau.tau_l_nm), short(last_tau.tau_r_nm))]
    Diverged {
        /// Time [s].
        t_s: f64,
        /// Plant name.
        plant: String,
        /// What was exceeded.
        reason: String,
        /// Rendering of the truth.
        state: String,
        /// Last torques applied.
        last_tau: WheelTorques,
    },
    /// The controller reported a failure of its own (an external process that exited, hung or
    /// wrote garbage); the message names the sample and what went wrong.
    #[error("{message}")]
    ControllerFailed {
        /// Sample index k.
        k: u64,
        /// Time [s].
        t_s: f64,
        /// Controller name.
        controller: String,
        /// The controller's diagnostic.
        message: String,
    },
    /// The controller produced a non-finite torque.
    #[error(
        "controller `{controller}` produced non-finite torques at t = {t_s} s: {tau:?}; pose {pose}"
    )]
    ControllerNonFinite {
        /// Time [s].
        t_s: f64,
        /// Controller name.
        controller: String,
        /// The torques.
        tau: WheelTorques,
        /// Rendering of the pose.
        pose: String,
    },
}

impl SimError {
    /// Why the run stopped, for people, without the state dump that the full message
    /// (`Display`) keeps: `tilt 60.1° > 60°`, `speed 12.000 m/s > 10 m/s`; an external
    /// controller's failure keeps its whole diagnostic (sample, line sent, reply, stderr).
    pub fn summary(&self) -> String {
        match self {
            SimError::Plant { summary, .. } => summary.clone(),
            SimError::Diverged { reason, .. } => reason.clone(),
            // The first line of the controller's own diagnostic; the whole of it (line sent,
            // reply, stderr tail) is printed when it fails and kept in the full message.
            SimError::ControllerFailed { message, .. } => {
                message.lines().next().unwrap_or_default().to_string()
            }
            SimError::ControllerNonFinite { .. } => {
                "the controller produced non-finite torques".into()
            }
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunOutcome {
    /// Samples processed.
    pub samples: u64,
    /// Time of the last processed sample [s].
    pub t_end_s: f64,
    /// `None` if the run completed.
    pub error: Option<SimError>,
    /// Reason if an observer stopped it.
    pub stopped: Option<String>,
}

fn check_truth(
    plant: &str,
    t: &PlantTruth,
    max_speed: f64,
    last: WheelTorques,
) -> Result<(), SimError> {
    let speed = t.vx_m_s.hypot(t.vy_m_s);
    let reason = if !t.is_finite() {
        Some("non-finite state".to_string())
    } else if speed > max_speed {
        Some(format!(
            "speed {} m/s above {max_speed} m/s",
            skidlab_core::num::fixed(speed, 3)
        ))
    } else {
        None
    };
    match reason {
        None => Ok(()),
        Some(reason) => Err(SimError::Diverged {
            t_s: t.t_s,
            plant: plant.to_string(),
            reason,
            state: t.state_text(),
            last_tau: last,
        }),
    }
}

/// Runs one closed loop. The reference block is evaluated at every t_k and carried in the
/// [`SampleRecord`]. Observers are told every sample and always get `on_finish`, so what they
/// wrote stays complete even when the run diverges.
pub fn run(
    plant: &mut dyn Plant,
    sensor: &mut PoseSensor,
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    cfg: &SimConfig,
    observers: &mut [&mut dyn Observer],
) -> RunOutcome {
    let ts = cfg.sample_period_s;
    let n = (cfg.duration_s / ts + 1e-9).floor() as u64;
    let mut last = WheelTorques::default();
    let mut outcome = RunOutcome {
        samples: 0,
        t_end_s: 0.0,
        error: None,
        stopped: None,
    };
    for k in 0..=n {
        let t_k = k as f64 * ts;
        if k == 0
            && let Some((message, summary)) = plant.start_failure()
        {
            outcome.error = Some(SimError::Plant {
                t_s: 0.0,
                message,
                summary,
                last_tau: last,
            });
            break;
        }
        let truth = plant.truth();
        if let Err(e) = check_truth(plant.name(), &truth, cfg.max_speed_m_s, last) {
            outcome.error = Some(e);
            break;
        }
        let pose = sensor.sample(&truth, k, t_k);
        let (raw, trace) = controller.update(&pose);
        // A controller that can fail without a `Result` from `update` (an external process
        // that exited, hung or wrote garbage) says so here; the sample is not recorded.
        if let Some(message) = controller.failure() {
            // A wait for the controller cut short by a signal is the run's interruption, not
            // the controller's failure.
            if skidlab_core::stop::stop_requested() {
                outcome.stopped = Some(format!(
                    "interrupted by a signal at t = {} s (while waiting for the controller)",
                    skidlab_core::num::rounded(t_k, 6)
                ));
            } else {
                outcome.error = Some(SimError::ControllerFailed {
                    k,
                    t_s: t_k,
                    controller: controller.name().to_string(),
                    message,
                });
            }
            break;
        }
        if !raw.is_finite() {
            outcome.error = Some(SimError::ControllerNonFinite {
                t_s: t_k,
                controller: controller.name().to_string(),
                tau: raw,
                pose: format!("{pose:?}"),
            });
            break;
        }
        let (tau, saturated) = match cfg.torque_limit_nm {
            Some(l) => raw.saturate(l),
            None => (raw, false),
        };
        let reference = reference.eval(t_k);
        let rec = SampleRecord {
            k,
            t_s: t_k,
            truth: &truth,
            pose: &pose,
            reference: &reference,
            trace: &trace,
            channels: controller.channels(),
            tau: &tau,
            saturated,
        };
        outcome.samples = k + 1;
        outcome.t_end_s = t_k;
        let mut stop = None;
        for o in observers.iter_mut() {
            if let Flow::Stop(r) = o.on_sample(&rec) {
                stop = Some(r);
            }
        }
        if stop.is_some() {
            outcome.stopped = stop;
            break;
        }
        if k == n {
            break;
        }
        match plant.advance(&tau, ts) {
            Ok(()) => {}
            // A signal in the middle of a long advance: an interrupted run, not a divergence.
            Err(PlantError::Interrupted { t_s, .. }) => {
                outcome.stopped = Some(format!(
                    "interrupted by a signal at t = {} s",
                    skidlab_core::num::rounded(t_s, 6)
                ));
                break;
            }
            Err(e) => {
                outcome.error = Some(plant_error(e, t_k, tau));
                break;
            }
        }
        last = tau;
    }
    for o in observers.iter_mut() {
        o.on_finish(&outcome);
    }
    outcome
}

fn plant_error(e: PlantError, t_s: f64, last_tau: WheelTorques) -> SimError {
    SimError::Plant {
        t_s,
        // The diagnostic of a divergence names the torques that drove it (as `Diverged` does).
        message: format!(
            "{e}; last torques τ_L = {} N m, τ_R = {} N m",
            short(last_tau.tau_l_nm),
            short(last_tau.tau_r_nm)
        ),
        summary: e.summary(),
        last_tau,
    }
}
