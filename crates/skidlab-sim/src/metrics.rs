//! Tracking metrics of one run (issue 3, item 7). Error = |ζ − ζ*| of the true output point D.

use serde::Serialize;

use crate::sim::{Flow, Observer, RunOutcome, SampleRecord};

/// Metrics of one plant × controller run; keys are the `metrics.json` interface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// RMS of the tracking error over the whole run [m].
    pub rms_error_m: f64,
    /// Largest tracking error over the last 10 s [m].
    pub final_error_m: f64,
    /// Mean tracking error over the last 10 s [m].
    pub final_mean_error_m: f64,
    /// For a circle: largest radial excursion of D outside the reference circle after D first
    /// reaches it (0 if none) [m]; `null` for other trajectories.
    pub overshoot_m: Option<f64>,
    /// First time after which the error stays below 5 cm [s]; `null` if it never does.
    pub settling_time_s: Option<f64>,
    /// ∫ (τ_L² + τ_R²) dt [N² m² s].
    pub control_energy: f64,
    /// Largest |τ_L|, |τ_R| applied [N m].
    pub max_abs_torque_nm: f64,
    /// RMS of |ζ̂ − ζ| (estimate minus true output point) [m].
    pub estimator_rms_m: f64,
    /// RMS of |ζ̂' − ζ'| after the first second [m/s].
    pub estimator_rms_d1_m_s: f64,
    /// Fraction of samples where the torque saturation acted.
    pub saturated_fraction: f64,
    /// Mean x_ICR = −v_y/ω over the last 10 s where |ω| > 0.05 rad/s [m]; `null` if none.
    pub x_icr_final_m: Option<f64>,
    /// Time of the last sample [s].
    pub t_end_s: f64,
    /// `true` if the run completed without divergence.
    pub completed: bool,
}

/// Length of the window at the end of a run over which `final_error_m`,
/// `final_mean_error_m` and `x_icr_final_m` are taken [s].
pub const FINAL_WINDOW_S: f64 = 10.0;

/// Smallest |ω| for the mean x_ICR of the metrics [rad/s].
pub const X_ICR_OMEGA_MIN_RAD_S: f64 = 0.05;

/// Accumulates [`Metrics`] along a run.
#[derive(Debug, Clone)]
pub struct MetricsObserver {
    d0_m: f64,
    sample_period_s: f64,
    circle: Option<([f64; 2], f64)>,
    /// Errors of the last 10 s (constant memory on long runs).
    tail: std::collections::VecDeque<(f64, f64, f64)>,
    /// Time of the last sample with an error of 5 cm or more, and the sample after it.
    last_bad_s: Option<f64>,
    first_good_after_bad_s: Option<f64>,
    sum_sq: f64,
    n: u64,
    /// Whether D started outside the circle (set at the first sample).
    started_outside: Option<bool>,
    reached: bool,
    overshoot: f64,
    energy: f64,
    max_tau: f64,
    est_sq: f64,
    est_d1_sq: f64,
    n_d1: u64,
    n_sat: u64,
    result: Option<Metrics>,
}

impl MetricsObserver {
    /// A metrics observer for output offset d0, sample period and, for a circle, its centre
    /// and radius. (The windows of the final error and x_ICR end where the run ends.)
    pub fn new(d0_m: f64, sample_period_s: f64, circle: Option<([f64; 2], f64)>) -> Self {
        Self {
            d0_m,
            sample_period_s,
            circle,
            tail: std::collections::VecDeque::new(),
            last_bad_s: None,
            first_good_after_bad_s: None,
            sum_sq: 0.0,
            n: 0,
            started_outside: None,
            reached: false,
            overshoot: 0.0,
            energy: 0.0,
            max_tau: 0.0,
            est_sq: 0.0,
            est_d1_sq: 0.0,
            n_d1: 0,
            n_sat: 0,
            result: None,
        }
    }

    /// The metrics, once the run has finished.
    pub fn metrics(&self) -> Option<&Metrics> {
        self.result.as_ref()
    }
}

impl Observer for MetricsObserver {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        let t = rec.truth;
        let d = t.output_point(self.d0_m);
        let zr = rec.reference.p_m;
        let err = (d[0] - zr[0]).hypot(d[1] - zr[1]);
        // x_ICR where it is defined (NaN where ω is too small), for its mean over the run's
        // last 10 s.
        let x_icr = t.x_icr_m(X_ICR_OMEGA_MIN_RAD_S).unwrap_or(f64::NAN);
        self.tail.push_back((rec.t_s, err, x_icr));
        while self
            .tail
            .front()
            .is_some_and(|(t, _, _)| *t < rec.t_s - FINAL_WINDOW_S - 1e-9)
        {
            self.tail.pop_front();
        }
        if err >= 0.05 {
            self.last_bad_s = Some(rec.t_s);
            self.first_good_after_bad_s = None;
        } else if self.last_bad_s.is_some() && self.first_good_after_bad_s.is_none() {
            self.first_good_after_bad_s = Some(rec.t_s);
        }
        self.sum_sq += err * err;
        self.n += 1;
        if let Some((centre, rho)) = self.circle {
            let rad = (d[0] - centre[0]).hypot(d[1] - centre[1]);
            // D reaches the circle when it first gets to it from the side it started on
            // (from inside, as the paper's start at the centre; from outside, inwards: the
            // start's own distance is no overshoot).
            let outside = *self.started_outside.get_or_insert(rad > rho);
            if (outside && rad <= rho) || (!outside && rad >= rho) {
                self.reached = true;
            }
            if self.reached {
                self.overshoot = self.overshoot.max(rad - rho);
            }
        }
        let tau = rec.tau;
        self.energy += (tau.tau_l_nm.powi(2) + tau.tau_r_nm.powi(2)) * self.sample_period_s;
        self.max_tau = self.max_tau.max(tau.tau_l_nm.abs()).max(tau.tau_r_nm.abs());
        let zh = rec.trace.zeta_hat_m;
        if zh[0].is_finite() {
            self.est_sq += (zh[0] - d[0]).powi(2) + (zh[1] - d[1]).powi(2);
        }
        let d1 = t.output_velocity(self.d0_m);
        let zh1 = rec.trace.zeta_d1_hat_m_s;
        if rec.t_s >= 1.0 && zh1[0].is_finite() {
            self.est_d1_sq += (zh1[0] - d1[0]).powi(2) + (zh1[1] - d1[1]).powi(2);
            self.n_d1 += 1;
        }
        if rec.saturated {
            self.n_sat += 1;
        }
        Flow::Continue
    }

    fn on_finish(&mut self, outcome: &RunOutcome) {
        let t_end = outcome.t_end_s;
        let last: Vec<&(f64, f64, f64)> = self
            .tail
            .iter()
            .filter(|(t, _, _)| *t >= t_end - FINAL_WINDOW_S)
            .collect();
        let tail: Vec<f64> = last.iter().map(|e| e.1).collect();
        // Over the run's last 10 s, as the final error (was: the planned duration's, so a run
        // that stopped early had x_ICR from no sample or from a few).
        let icr: Vec<f64> = last.iter().map(|e| e.2).filter(|x| x.is_finite()).collect();
        let final_error_m = tail.iter().copied().fold(0.0, f64::max);
        let final_mean_error_m = if tail.is_empty() {
            f64::NAN
        } else {
            tail.iter().sum::<f64>() / tail.len() as f64
        };
        // Settled at the first sample after the last one at or above 5 cm; never if the last
        // sample itself is off; at 0 if no sample ever was.
        let settling_time_s = match self.last_bad_s {
            None => Some(0.0),
            Some(_) => self.first_good_after_bad_s,
        };
        // A run that recorded no sample (its plant could not start, its controller failed at
        // the first sample) has no errors to measure: NaN and `null`, not a perfect 0.
        let none = self.n == 0;
        let n = self.n.max(1) as f64;
        let measured = |v: f64| if none { f64::NAN } else { v };
        self.result = Some(Metrics {
            rms_error_m: measured((self.sum_sq / n).sqrt()),
            final_error_m: measured(final_error_m),
            final_mean_error_m,
            overshoot_m: self.circle.filter(|_| !none).map(|_| self.overshoot),
            settling_time_s: settling_time_s.filter(|_| !none),
            control_energy: self.energy,
            max_abs_torque_nm: self.max_tau,
            estimator_rms_m: measured((self.est_sq / n).sqrt()),
            estimator_rms_d1_m_s: (self.est_d1_sq / self.n_d1.max(1) as f64).sqrt(),
            saturated_fraction: measured(self.n_sat as f64 / n),
            x_icr_final_m: (!icr.is_empty()).then(|| icr.iter().sum::<f64>() / icr.len() as f64),
            t_end_s: t_end,
            completed: outcome.error.is_none() && outcome.stopped.is_none(),
        });
    }
}
