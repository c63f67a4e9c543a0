//! Model-versus-physics validation (spec sec. 8, issue 5). A [`Validator`] observes a closed-loop
//! run and measures, along it, every assumption the controller's model makes:
//!
//! - `icr_admissible`: x_ICR = −v_y/ω inside (−l_r, l_f) (where |ω| ≥ ω_min);
//! - `icr_at_d0`: |x_ICR − d0| within a tolerance (the reduced model's constraint);
//! - `no_longitudinal_slip`: |s_i| of every wheel within a tolerance;
//! - `static_loads`: every wheel's normal load within a relative tolerance of its static value;
//! - `bounded_residual`: ‖f̂‖² = ‖B τ − M q̈ − Q(q̇, θ)‖² within f⁺ (paper eq. 10);
//! - `flat_ground`: the slope of the plane through the wheels' contact points against gravity
//!   within `flat_ground_deg` (issue 17: the planar models assume gravity normal to the ground);
//! - `prediction_{planar,reduced}_{h}s`: pose error of the analytic model restarted from the
//!   physics state and fed the same torques, after h = 0.1, 0.5, 1, 2 s; on a sloped ground also
//!   `prediction_planar_level_{h}s`, the planar model without the slope term (spec sec. 2b); on a
//!   shaped ground (ramp, step, grid) `prediction_planar_local_{h}s`, the planar model on the
//!   slope of the contact plane at each restart.
//!
//! Each assumption gets statistics (mean, p95, max), its threshold, a verdict (`holds` if it is
//! violated on at most `violation_fraction` of the time it was evaluated) and the time intervals
//! where it is violated. Thresholds are documented in `docs/validation.md`.

use serde::Serialize;
use skidlab_core::Plant;
use skidlab_core::{GRAVITY_M_S2, PlantTruth, Slope, TerrainParams, VehicleParams, WheelTorques};
use skidlab_models::planar::PlanarModel;
use skidlab_models::{Integrator, PlanarPlant, ReducedModel, ReducedPlant};
use skidlab_sim::{Flow, Observer, RunOutcome, SampleRecord};

/// Prediction horizons [s] (issue 5).
pub const HORIZONS_S: [f64; 4] = [0.1, 0.5, 1.0, 2.0];

/// Validator thresholds: [`Thresholds::defaults`] from the vehicle and μ, each overridable by
/// the scenario's `[validation]` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Smallest |ω| for x_ICR to be evaluated [rad/s] (default 0.05).
    pub omega_min_rad_s: f64,
    /// Tolerance on |x_ICR − d0| [m] (default: 10 % of the wheelbase).
    pub icr_d0_tol_m: f64,
    /// Tolerance on |longitudinal slip| (default 0.1: the end of the micro-slip range of the
    /// traction curve, beyond which traction is no longer τ/R).
    pub slip_tol: f64,
    /// Relative tolerance on a wheel's normal load (default 0.25).
    pub load_rel_tol: f64,
    /// Bound f⁺ on ‖f̂‖² [N² (mixed with N² m²)] (default (0.25 μ m g)²: unmodelled force up
    /// to a quarter of the friction capacity).
    pub f_plus_n2: f64,
    /// Prediction tolerance: relative part, times the distance driven over the horizon.
    pub prediction_rel: f64,
    /// Prediction tolerance: absolute part [m].
    pub prediction_abs_m: f64,
    /// Fraction of evaluated time an assumption may be violated and still hold (default 0.05).
    pub violation_fraction: f64,
    /// Interval between two restarts of the prediction models [s] (default 0.5).
    pub restart_every_s: f64,
    /// Smallest speed in the slip denominator [m/s] (spec sec. 8 v_min, default 0.05).
    pub v_min_m_s: f64,
    /// Largest slope of the ground under the wheels against gravity for the flat-ground
    /// assumption [deg] (default atan(0.1 μ): the in-plane gravity m g sin φ, which the level
    /// models leave out, up to a tenth of the friction capacity μ m g cos φ; 4.6° at μ = 0.8).
    pub flat_ground_deg: f64,
}

impl Thresholds {
    /// Defaults for a vehicle on a terrain of base μ.
    pub fn defaults(p: &VehicleParams, mu: f64) -> Self {
        Self {
            omega_min_rad_s: 0.05,
            icr_d0_tol_m: 0.1 * (p.l_f() + p.l_r()),
            slip_tol: 0.1,
            load_rel_tol: 0.25,
            f_plus_n2: (0.25 * mu * p.m() * GRAVITY_M_S2).powi(2),
            prediction_rel: 0.05,
            prediction_abs_m: 0.01,
            violation_fraction: 0.05,
            restart_every_s: 0.5,
            v_min_m_s: 0.05,
            flat_ground_deg: (0.1 * mu).atan().to_degrees(),
        }
    }
}

/// Verdict of one assumption.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Within its threshold on all but `violation_fraction` of the evaluated time.
    Holds,
    /// Violated more often than that.
    Violated,
    /// Not evaluated (the plant does not provide the quantity, or the run never qualified).
    #[serde(rename = "not-evaluated")]
    NotEvaluated,
}

impl Verdict {
    /// Text used in tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Violated => "violated",
            Verdict::NotEvaluated => "not-evaluated",
        }
    }
}

/// One assumption's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assumption {
    /// Name (`icr_admissible`, ...).
    pub name: String,
    /// What is measured, with unit.
    pub statistic: String,
    /// Mean of the statistic.
    pub mean: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
    /// Smallest value.
    pub min: f64,
    /// Threshold (for `icr_admissible`: the upper bound l_f; the lower is −l_r; for the
    /// predictions: the absolute part, see `threshold_rule`).
    pub threshold: f64,
    /// How a sample is judged when it is not `statistic > threshold` (the predictions:
    /// `error > abs + rel × distance driven over the horizon`).
    pub threshold_rule: Option<String>,
    /// Verdict.
    pub verdict: Verdict,
    /// Fraction of evaluated time violated.
    pub violated_fraction: f64,
    /// Number of evaluated samples.
    pub samples: usize,
    /// Time intervals [t0, t1] where violated [s].
    pub violated_intervals_s: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Default)]
struct Series {
    t: Vec<f64>,
    v: Vec<f64>,
    bad: Vec<bool>,
}

impl Series {
    fn push(&mut self, t: f64, v: f64, bad: bool) {
        self.t.push(t);
        self.v.push(v);
        self.bad.push(bad);
    }

    fn summarise(
        &self,
        name: &str,
        statistic: &str,
        threshold: f64,
        frac_ok: f64,
        gap_s: f64,
    ) -> Assumption {
        let n = self.v.len();
        if n == 0 {
            return Assumption {
                name: name.into(),
                statistic: statistic.into(),
                mean: f64::NAN,
                p95: f64::NAN,
                max: f64::NAN,
                min: f64::NAN,
                threshold,
                threshold_rule: None,
                verdict: Verdict::NotEvaluated,
                violated_fraction: f64::NAN,
                samples: 0,
                violated_intervals_s: vec![],
            };
        }
        let mut sorted = self.v.clone();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let p95 = sorted[((0.95 * (n - 1) as f64).round() as usize).min(n - 1)];
        let nbad = self.bad.iter().filter(|b| **b).count();
        let frac = nbad as f64 / n as f64;
        // Merge violated samples into intervals, bridging gaps up to `gap_s`.
        let mut iv: Vec<[f64; 2]> = Vec::new();
        for (t, b) in self.t.iter().zip(&self.bad) {
            if !*b {
                continue;
            }
            match iv.last_mut() {
                Some(last) if *t - last[1] <= gap_s => last[1] = *t,
                _ => iv.push([*t, *t]),
            }
        }
        Assumption {
            name: name.into(),
            statistic: statistic.into(),
            mean: self.v.iter().sum::<f64>() / n as f64,
            p95,
            max: sorted[n - 1],
            min: sorted[0],
            threshold,
            threshold_rule: None,
            verdict: if frac <= frac_ok {
                Verdict::Holds
            } else {
                Verdict::Violated
            },
            violated_fraction: frac,
            samples: n,
            violated_intervals_s: iv,
        }
    }
}

/// The validation report of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationReport {
    /// Thresholds in force.
    pub thresholds: Thresholds,
    /// d0 [m].
    pub d0_m: f64,
    /// l_f, l_r [m].
    pub l_front_m: f64,
    /// l_r [m].
    pub l_rear_m: f64,
    /// Static loads FL FR RL RR [N].
    pub static_loads_n: [f64; 4],
    /// f⁺ measured: max ‖f̂‖² over the run.
    pub f_plus_measured_n2: f64,
    /// Assumptions, in a fixed order.
    pub assumptions: Vec<Assumption>,
}

impl ValidationReport {
    /// The assumption of that name.
    pub fn get(&self, name: &str) -> Option<&Assumption> {
        self.assumptions.iter().find(|a| a.name == name)
    }
}

struct Predictor {
    t0_s: f64,
    planar: PlanarPlant,
    reduced: ReducedPlant,
    /// The extra planar models of [`Validator::extras`], in that order (`None` once one fails
    /// or where it could not start).
    extra: Vec<Option<PlanarPlant>>,
    next: usize,
    dist_m: f64,
    last_xy: [f64; 2],
    /// Positions of the planar and the reduced prediction, one per sample since `t0_s` [m].
    path_m: [Vec<[f64; 2]>; 2],
}

/// One assumption evaluated at one sample: its value against its threshold (for a live view;
/// the report's verdicts summarise these over the run).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// The assumption's name, as in the report (`icr_at_d0`, `prediction_planar_1s`, ...).
    pub name: String,
    /// The measured quantity (its unit is the report's `quantity`).
    pub value: f64,
    /// The threshold in effect at this sample.
    pub threshold: f64,
    /// True where the assumption holds at this sample.
    pub holds: bool,
}

/// A finished prediction: the analytic model restarted from the physics state at `t0_s` and fed
/// the physics' torques, drawn over the longest horizon (a "ghost" beside the physics' path).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ghost {
    /// Restart time [s].
    pub t0_s: f64,
    /// `planar` or `reduced`.
    pub model: &'static str,
    /// The model's CoM positions, one per sample from `t0_s` [m].
    pub path_xy_m: Vec<[f64; 2]>,
}

/// The analytic models of the predictions, in the order of [`Ghost::model`] and the
/// `prediction_{model}_{h}s` names.
pub const PREDICTION_MODELS: [&str; 2] = ["planar", "reduced"];

/// Every assumption's name, in the report's order: the five of the list above, then
/// `prediction_{model}_{h}s` for each model of [`PREDICTION_MODELS`] and horizon of
/// [`HORIZONS_S`].
pub fn assumption_names() -> Vec<String> {
    let mut v: Vec<String> = [
        "icr_admissible",
        "icr_at_d0",
        "no_longitudinal_slip",
        "static_loads",
        "bounded_residual",
        "flat_ground",
    ]
    .map(String::from)
    .to_vec();
    for m in PREDICTION_MODELS {
        for h in HORIZONS_S {
            v.push(format!("prediction_{m}_{h}s"));
        }
    }
    v
}

/// The names of the level planar model's predictions (`prediction_planar_level_{h}s`), reported
/// after [`assumption_names`] when the ground is sloped.
pub fn level_prediction_names() -> Vec<String> {
    extra_names(ExtraModel::LEVEL)
}

/// The names of the local-slope planar model's predictions (`prediction_planar_local_{h}s`),
/// reported after [`assumption_names`] (and the level ones) on a shaped ground.
pub fn local_prediction_names() -> Vec<String> {
    extra_names(ExtraModel::LOCAL)
}

fn extra_names(model: &str) -> Vec<String> {
    HORIZONS_S
        .iter()
        .map(|h| format!("prediction_{model}_{h}s"))
        .collect()
}

/// A planar model predicted beside the scenario's own (issue 17).
#[derive(Debug, Clone, Copy, PartialEq)]
enum ExtraModel {
    /// Without the slope term (`planar_level`), on a sloped ground.
    Level(TerrainParams),
    /// With the slope of the plane through the wheels' contact points at the restart, held
    /// over the horizon, and the quasi-static transfer at the CoM height (`planar_local`), on a
    /// shaped ground (ramp, step, grid).
    Local {
        /// CoM height above the ground [m].
        com_height_m: f64,
    },
}

impl ExtraModel {
    const LEVEL: &'static str = "planar_level";
    const LOCAL: &'static str = "planar_local";

    fn name(&self) -> &'static str {
        match self {
            ExtraModel::Level(_) => Self::LEVEL,
            ExtraModel::Local { .. } => Self::LOCAL,
        }
    }
}

/// The slope of the plane through the wheels' contact points against the gravity `g_m_s2`
/// (world frame), as a [`Slope`] with the CoM height for the load transfer; `None` without
/// three contacts or beyond 45°.
fn local_slope(t: &PlantTruth, g_m_s2: [f64; 3], com_height_m: f64) -> Option<Slope> {
    let g = skidlab_core::kinematics::ground_tilt(t.contact_plane_normal()?, g_m_s2, t.theta_rad);
    Slope::new(g.slope_rad, g.uphill_rad)
        .and_then(|s| s.with_com_height(com_height_m))
        .ok()
}

/// Fewest evaluated samples for a verdict of a per-sample assumption (x_ICR, slip, loads,
/// residual, flat ground): 50, i.e. 50 ms at the paper's 1 kHz; fewer are reported with their
/// statistics and `not-evaluated`. The predictions, sampled once per restart, are exempt.
pub const MIN_SAMPLES_FOR_VERDICT: usize = 50;

/// What a validator judges against, fixed for the run (MuJoCo's model beside the
/// [`Validator`]'s data): the vehicle, the analytic models' terrain, d0, the sample period, the
/// integrator of the predictions and the thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidatorModel {
    /// Vehicle parameters.
    pub vehicle: VehicleParams,
    /// The analytic models' terrain (μ, f_r, ε, slope).
    pub terrain: TerrainParams,
    /// d0: the ICR abscissa the reduced model assumes [m].
    pub d0_m: f64,
    /// Control sample period T_s [s].
    pub sample_period_s: f64,
    /// Integrator of the predictions.
    pub integrator: Integrator,
    /// Thresholds of the verdicts.
    pub thresholds: Thresholds,
}

/// The validator observer.
pub struct Validator {
    m: ValidatorModel,
    icr: Series,
    icr_d0: Series,
    slip: Series,
    load: Series,
    fhat: Series,
    flat: Series,
    /// Gravity in the world frame of the ground the physics drives on [m/s²] (the real slope,
    /// whatever the model assumes).
    ground_gravity_m_s2: [f64; 3],
    /// The planar models predicted beside the scenario's own: level on a sloped ground, local
    /// slope on a shaped one.
    extras: Vec<ExtraModel>,
    /// The prediction series, one per horizon, of each model: those of [`PREDICTION_MODELS`],
    /// then the extras.
    pred: Vec<Vec<Series>>,
    predictors: Vec<Predictor>,
    window: std::collections::VecDeque<(f64, PlantTruth, WheelTorques)>,
    next_restart_s: f64,
    f_plus: f64,
    report: Option<ValidationReport>,
    last_sample: Option<ValidationSample>,
    checks: Vec<Check>,
    ghosts: Vec<Ghost>,
}

impl std::fmt::Debug for Validator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Validator")
            .field("thresholds", &self.m.thresholds)
            .finish_non_exhaustive()
    }
}

/// The per-sample validation quantities (for live plots); NaN where not evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValidationSample {
    /// Time [s].
    pub t_s: f64,
    /// x_ICR [m].
    pub x_icr_m: f64,
    /// Slip of each wheel.
    pub slip: [f64; 4],
    /// Normal load of each wheel [N].
    pub normal_load_n: [f64; 4],
    /// ‖f̂‖ (10 ms window) [N].
    pub fhat_norm: f64,
    /// x_ICR of the planar model restarted from the physics state most recently [m] (the
    /// model's own ICR next to the physics' one).
    pub x_icr_planar_m: f64,
    /// The ground under the wheels against gravity (slope, pitch and roll along the body)
    /// [rad]; NaN on the analytic plants.
    pub ground_slope_rad: f64,
    /// Pitch of the ground under the wheels along the heading [rad] (NaN if unknown).
    pub ground_pitch_rad: f64,
    /// Roll of the ground under the wheels, left side up [rad] (NaN if unknown).
    pub ground_roll_rad: f64,
}

/// Window over which q̈ is differenced for f̂ [samples of T_s] (10 ms at 1 ms: the contact
/// solver's impulses chatter at the physics step; one sample alone is noise).
const FHAT_WINDOW: usize = 10;

impl Validator {
    /// A validator of a run against its model.
    pub fn new(m: ValidatorModel) -> Self {
        Self {
            m,
            icr: Series::default(),
            icr_d0: Series::default(),
            slip: Series::default(),
            load: Series::default(),
            fhat: Series::default(),
            flat: Series::default(),
            ground_gravity_m_s2: m.terrain.slope.gravity_m_s2(),
            extras: Vec::new(),
            pred: vec![vec![Series::default(); HORIZONS_S.len()]; PREDICTION_MODELS.len()],
            predictors: Vec::new(),
            window: std::collections::VecDeque::new(),
            next_restart_s: 0.0,
            f_plus: 0.0,
            report: None,
            last_sample: None,
            checks: Vec::new(),
            ghosts: Vec::new(),
        }
    }

    /// The ground the physics drives on, when it differs from what the model assumes (a
    /// scenario's `model = "flat"`): its slope sets gravity for the flat-ground check. On a
    /// sloped ground the level planar model's predictions are reported too.
    pub fn with_ground_slope(mut self, slope: Slope) -> Self {
        self.ground_gravity_m_s2 = slope.gravity_m_s2();
        if slope.angle_rad != 0.0 {
            self.push_extra(ExtraModel::Level(self.m.terrain.with_slope(Slope::FLAT)));
        }
        self
    }

    /// On a shaped ground (ramp, step, grid): also predict with the planar model on the local
    /// slope under the wheels at each restart (`prediction_planar_local_{h}s`), with the load
    /// transfer at the CoM height `com_height_m` [m].
    pub fn with_shaped_ground(mut self, com_height_m: f64) -> Self {
        self.push_extra(ExtraModel::Local { com_height_m });
        self
    }

    fn push_extra(&mut self, m: ExtraModel) {
        self.extras.retain(|e| e.name() != m.name());
        self.extras.push(m);
        let models = PREDICTION_MODELS.len() + self.extras.len();
        self.pred = vec![vec![Series::default(); HORIZONS_S.len()]; models];
    }

    /// The names of every assumption this validator reports, in the report's order:
    /// [`assumption_names`], then the extra planar models' predictions (level on a sloped
    /// ground, local on a shaped one).
    pub fn names(&self) -> Vec<String> {
        let mut v = assumption_names();
        for e in &self.extras {
            v.extend(extra_names(e.name()));
        }
        v
    }

    /// The report, once the run has finished.
    pub fn report(&self) -> Option<&ValidationReport> {
        self.report.as_ref()
    }

    /// The quantities of the last sample.
    pub fn last_sample(&self) -> Option<&ValidationSample> {
        self.last_sample.as_ref()
    }

    /// The assumptions evaluated at the last sample (a prediction only at the sample where it
    /// reaches a horizon), with value, threshold and verdict.
    pub fn checks(&self) -> &[Check] {
        &self.checks
    }

    /// The predictions that reached their longest horizon at the last sample.
    pub fn ghosts(&self) -> &[Ghost] {
        &self.ghosts
    }

    fn check(&mut self, name: &str, value: f64, threshold: f64, holds: bool) {
        self.checks.push(Check {
            name: name.to_string(),
            value,
            threshold,
            holds,
        });
    }

    fn residual(&self) -> Option<f64> {
        let n = self.window.len();
        if n < FHAT_WINDOW + 1 {
            return None;
        }
        let (t0, a, _) = &self.window[0];
        let (t1, b, _) = &self.window[n - 1];
        let dt = t1 - t0;
        let (qa, qb) = (a.q_dot(), b.q_dot());
        let qdd = [
            (qb[0] - qa[0]) / dt,
            (qb[1] - qa[1]) / dt,
            (qb[2] - qa[2]) / dt,
        ];
        // Torques held over the window, averaged; state at the window's middle.
        let m = &self.window[n / 2].1;
        let mut tl = 0.0;
        let mut tr = 0.0;
        for (_, _, tau) in self.window.iter().take(n - 1) {
            tl += tau.tau_l_nm;
            tr += tau.tau_r_nm;
        }
        let tau = WheelTorques::new(tl / (n - 1) as f64, tr / (n - 1) as f64);
        let model = PlanarModel {
            params: self.m.vehicle,
            terrain: self.m.terrain,
        };
        let qd = m.q_dot();
        let x = skidlab_models::planar::PlanarState::from([
            m.x_m,
            m.y_m,
            m.theta_rad,
            qd[0],
            qd[1],
            qd[2],
        ]);
        let q = model.q_resist(&x);
        let b = model.b_tau(m.theta_rad, &tau);
        // On a slope the in-plane gravity is a known force of the model (spec sec. 2b).
        let g = model.gravity_n();
        let f = [
            b[0] + g[0] - self.m.vehicle.m() * qdd[0] - q[0],
            b[1] + g[1] - self.m.vehicle.m() * qdd[1] - q[1],
            b[2] + g[2] - self.m.vehicle.i() * qdd[2] - q[2],
        ];
        Some(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    }
}

impl Validator {
    /// x_ICR against (−l_r, l_f) and against d0.
    fn observe_icr(&mut self, ts: f64, t: &PlantTruth, sample: &mut ValidationSample) {
        // ICR.
        if let Some(x) = t.x_icr_m(self.m.thresholds.omega_min_rad_s) {
            sample.x_icr_m = x;
            let admissible = x > -self.m.vehicle.l_r() && x < self.m.vehicle.l_f();
            self.icr.push(ts, x, !admissible);
            // The bound that x is nearer to is the one a live view compares it with.
            let bound = if x >= 0.0 {
                self.m.vehicle.l_f()
            } else {
                -self.m.vehicle.l_r()
            };
            self.check("icr_admissible", x, bound, admissible);
            let dev = (x - self.m.d0_m).abs();
            self.icr_d0
                .push(ts, dev, dev > self.m.thresholds.icr_d0_tol_m);
            let tol = self.m.thresholds.icr_d0_tol_m;
            self.check("icr_at_d0", dev, tol, dev <= tol);
        }
    }

    /// Wheel slip and normal loads (physics plants only).
    fn observe_wheels(&mut self, ts: f64, t: &PlantTruth, sample: &mut ValidationSample) {
        // Slip and loads (physics plants only).
        if let Some(s) = t.wheel_slip(&self.m.vehicle, self.m.thresholds.v_min_m_s) {
            sample.slip = s;
            let worst = s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            self.slip
                .push(ts, worst, worst > self.m.thresholds.slip_tol);
            let tol = self.m.thresholds.slip_tol;
            self.check("no_longitudinal_slip", worst, tol, worst <= tol);
        }
        if let Some(n) = t.normal_load_n {
            // The loads the model carries: static on cos α, with the slope model's
            // quasi-static transfer at this heading when it has one (spec sec. 2b).
            let st = self
                .m
                .terrain
                .slope
                .wheel_loads_n(&self.m.vehicle, t.theta_rad);
            let worst = (0..4)
                .map(|i| ((n[i] - st[i]) / st[i]).abs())
                .fold(0.0, f64::max);
            sample.normal_load_n = n;
            self.load
                .push(ts, worst, worst > self.m.thresholds.load_rel_tol);
            let tol = self.m.thresholds.load_rel_tol;
            self.check("static_loads", worst, tol, worst <= tol);
        }
    }

    /// The slope of the ground under the wheels against gravity (physics plants only).
    fn observe_ground(&mut self, ts: f64, t: &PlantTruth, sample: &mut ValidationSample) {
        let Some(n) = t.contact_plane_normal() else {
            return;
        };
        let g = skidlab_core::kinematics::ground_tilt(n, self.ground_gravity_m_s2, t.theta_rad);
        sample.ground_slope_rad = g.slope_rad;
        sample.ground_pitch_rad = g.pitch_rad;
        sample.ground_roll_rad = g.roll_rad;
        let deg = g.slope_rad.to_degrees();
        let tol = self.m.thresholds.flat_ground_deg;
        self.flat.push(ts, deg, deg > tol);
        self.check("flat_ground", deg, tol, deg <= tol);
    }

    /// The residual force f̂ over the window against f⁺.
    fn observe_residual(
        &mut self,
        ts: f64,
        t: &PlantTruth,
        tau: &WheelTorques,
        sample: &mut ValidationSample,
    ) {
        // Residual force.
        self.window.push_back((ts, *t, *tau));
        while self.window.len() > FHAT_WINDOW + 1 {
            self.window.pop_front();
        }
        if let Some(f2) = self.residual() {
            self.f_plus = self.f_plus.max(f2);
            sample.fhat_norm = f2.sqrt();
            let tm = self.window[self.window.len() / 2].0;
            self.fhat.push(tm, f2, f2 > self.m.thresholds.f_plus_n2);
            let tol = self.m.thresholds.f_plus_n2;
            self.check("bounded_residual", f2, tol, f2 <= tol);
        }
    }

    /// Compares the predictions that reached a horizon with the physics state `t`; a
    /// prediction past its last horizon becomes a [`Ghost`].
    fn compare_predictions(&mut self, ts: f64, t: &PlantTruth) {
        // Predictions: compare the models that reached a horizon, then restart new ones.
        let mut keep = Vec::new();
        for mut pr in std::mem::take(&mut self.predictors) {
            let age = ts - pr.t0_s;
            while pr.next < HORIZONS_S.len() && age + 1e-9 >= HORIZONS_S[pr.next] {
                let h = HORIZONS_S[pr.next];
                let tol = self.m.thresholds.prediction_abs_m
                    + self.m.thresholds.prediction_rel * pr.dist_m;
                for (j, plant) in [&pr.planar as &dyn Plant, &pr.reduced as &dyn Plant]
                    .iter()
                    .enumerate()
                {
                    let q = plant.truth();
                    let e = (q.x_m - t.x_m).hypot(q.y_m - t.y_m);
                    self.pred[j][pr.next].push(pr.t0_s, e, e > tol);
                    self.checks.push(Check {
                        name: format!("prediction_{}_{h}s", PREDICTION_MODELS[j]),
                        value: e,
                        threshold: tol,
                        holds: e <= tol,
                    });
                }
                for (j, extra) in pr.extra.iter().enumerate() {
                    let Some(plant) = extra else {
                        continue;
                    };
                    let q = plant.truth();
                    let e = (q.x_m - t.x_m).hypot(q.y_m - t.y_m);
                    self.pred[PREDICTION_MODELS.len() + j][pr.next].push(pr.t0_s, e, e > tol);
                    let name = format!("prediction_{}_{h}s", self.extras[j].name());
                    self.check(&name, e, tol, e <= tol);
                }
                pr.next += 1;
            }
            if pr.next < HORIZONS_S.len() {
                keep.push(pr);
            } else {
                for (model, path_xy_m) in PREDICTION_MODELS.into_iter().zip(pr.path_m) {
                    self.ghosts.push(Ghost {
                        t0_s: pr.t0_s,
                        model,
                        path_xy_m,
                    });
                }
            }
        }
        self.predictors = keep;
    }

    /// Restarts the analytic models from the physics state every `restart_every_s`.
    fn restart_predictions(&mut self, ts: f64, t: &PlantTruth) {
        if ts + 1e-9 >= self.next_restart_s {
            self.next_restart_s += self.m.thresholds.restart_every_s;
            let planar = PlanarPlant::from_truth(
                PlanarModel {
                    params: self.m.vehicle,
                    terrain: self.m.terrain,
                },
                self.m.integrator,
                t,
            );
            let reduced = ReducedPlant::from_truth(
                ReducedModel {
                    params: self.m.vehicle,
                    terrain: self.m.terrain,
                    d0_m: self.m.d0_m,
                },
                self.m.integrator,
                t,
            );
            let extra = self
                .extras
                .iter()
                .map(|m| {
                    let terrain = match m {
                        ExtraModel::Level(terrain) => Some(*terrain),
                        ExtraModel::Local { com_height_m } => {
                            local_slope(t, self.ground_gravity_m_s2, *com_height_m)
                                .map(|s| self.m.terrain.with_slope(s))
                        }
                    }?;
                    Some(PlanarPlant::from_truth(
                        PlanarModel {
                            params: self.m.vehicle,
                            terrain,
                        },
                        self.m.integrator,
                        t,
                    ))
                })
                .collect();
            self.predictors.push(Predictor {
                t0_s: ts,
                planar,
                reduced,
                extra,
                next: 0,
                dist_m: 0.0,
                last_xy: [t.x_m, t.y_m],
                path_m: [vec![[t.x_m, t.y_m]], vec![[t.x_m, t.y_m]]],
            });
        }
    }

    /// Advances every prediction with the torque the physics receives over [t_k, t_k+1).
    fn advance_predictions(
        &mut self,
        t: &PlantTruth,
        tau: &WheelTorques,
        sample: &mut ValidationSample,
    ) {
        // Advance every predictor with the torque the physics receives over [t_k, t_k+1).
        let mut alive = Vec::new();
        for mut pr in std::mem::take(&mut self.predictors) {
            pr.dist_m += (t.x_m - pr.last_xy[0]).hypot(t.y_m - pr.last_xy[1]);
            pr.last_xy = [t.x_m, t.y_m];
            let ok = pr.planar.advance(tau, self.m.sample_period_s).is_ok()
                && pr.reduced.advance(tau, self.m.sample_period_s).is_ok();
            // An extra model that fails ends its own series only.
            for e in pr.extra.iter_mut() {
                if e.as_mut()
                    .is_some_and(|l| l.advance(tau, self.m.sample_period_s).is_err())
                {
                    *e = None;
                }
            }
            if ok {
                for (path, q) in pr
                    .path_m
                    .iter_mut()
                    .zip([pr.planar.truth(), pr.reduced.truth()])
                {
                    path.push([q.x_m, q.y_m]);
                }
                alive.push(pr);
            }
        }
        self.predictors = alive;
        if let Some(x) = self
            .predictors
            .last()
            .and_then(|pr| pr.planar.truth().x_icr_m(self.m.thresholds.omega_min_rad_s))
        {
            sample.x_icr_planar_m = x;
        }
    }
}

impl Observer for Validator {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        let t = *rec.truth;
        let ts = rec.t_s;
        let mut sample = ValidationSample {
            t_s: ts,
            x_icr_m: f64::NAN,
            slip: [f64::NAN; 4],
            normal_load_n: [f64::NAN; 4],
            fhat_norm: f64::NAN,
            x_icr_planar_m: f64::NAN,
            ground_slope_rad: f64::NAN,
            ground_pitch_rad: f64::NAN,
            ground_roll_rad: f64::NAN,
        };
        self.checks.clear();
        self.ghosts.clear();
        self.observe_icr(ts, &t, &mut sample);
        self.observe_wheels(ts, &t, &mut sample);
        self.observe_ground(ts, &t, &mut sample);
        self.observe_residual(ts, &t, rec.tau, &mut sample);
        self.compare_predictions(ts, &t);
        self.restart_predictions(ts, &t);
        self.advance_predictions(&t, rec.tau, &mut sample);
        self.last_sample = Some(sample);
        Flow::Continue
    }

    fn on_finish(&mut self, _o: &RunOutcome) {
        let th = self.m.thresholds;
        let f = th.violation_fraction;
        let gap = 0.05;
        let mut a = vec![
            self.icr
                .summarise("icr_admissible", "x_icr_m", self.m.vehicle.l_f(), f, gap),
            self.icr_d0
                .summarise("icr_at_d0", "abs_x_icr_minus_d0_m", th.icr_d0_tol_m, f, gap),
            self.slip
                .summarise("no_longitudinal_slip", "max_abs_slip", th.slip_tol, f, gap),
            self.load.summarise(
                "static_loads",
                "max_rel_load_deviation",
                th.load_rel_tol,
                f,
                gap,
            ),
            self.fhat
                .summarise("bounded_residual", "fhat_norm_sq", th.f_plus_n2, f, gap),
            self.flat.summarise(
                "flat_ground",
                "ground_slope_deg",
                th.flat_ground_deg,
                f,
                gap,
            ),
        ];
        // A per-sample verdict from a handful of samples is one instant (x_ICR on a straight
        // line that turns only over a curb): not evaluated, its statistics kept.
        for x in a.iter_mut() {
            if x.samples > 0 && x.samples < MIN_SAMPLES_FOR_VERDICT {
                x.verdict = Verdict::NotEvaluated;
            }
        }
        let models: Vec<&str> = PREDICTION_MODELS
            .into_iter()
            .chain(self.extras.iter().map(ExtraModel::name))
            .collect();
        for (j, model) in models.iter().enumerate() {
            for (k, h) in HORIZONS_S.iter().enumerate() {
                let mut p = self.pred[j][k].summarise(
                    &format!("prediction_{model}_{h}s"),
                    "position_error_m",
                    th.prediction_abs_m,
                    f,
                    th.restart_every_s + 1e-9,
                );
                p.threshold_rule = Some(format!(
                    "position_error_m > {} m + {} x distance driven over the horizon",
                    th.prediction_abs_m, th.prediction_rel
                ));
                a.push(p);
            }
        }
        self.report = Some(ValidationReport {
            thresholds: th,
            d0_m: self.m.d0_m,
            l_front_m: self.m.vehicle.l_f(),
            l_rear_m: self.m.vehicle.l_r(),
            static_loads_n: self.m.vehicle.static_loads_n(),
            f_plus_measured_n2: self.f_plus,
            assumptions: a,
        });
    }
}
