//! The paper's dynamic-feedback-linearisation core (spec secs. 4 and 6), shared by the remedies
//! `dob`, `integral` and `icr-adaptive` of issue 9: (η1, η2) from the estimates, the jerk
//! command on the chain of integrators, v = α⁻¹ (r − β), the dynamic extension ξ and the
//! torque law. Each remedy changes one piece: the jerk command (`dob`, `integral`) or the
//! torque law's ICR and friction (`icr-adaptive`).

use nalgebra::Vector2;
use skidlab_core::{ControlTrace, PoseSample, VehicleParams, WheelTorques};
use skidlab_models::linearise::{alpha, alpha_inv_apply, beta, output_point, regularise_eta1};

use crate::common::{
    ControlBasis, RobustError, TorqueMap, check_d0, finite_or_zero, positive, saturate,
};
use crate::eso::ChainEso;
use crate::estimator::Estimate;
use crate::paper::{K0_PAPER, PaperConfig};
use crate::reference::{RefSample, Trajectory};

/// The default η1 floor: 1.2 times the spec sec. 9 item 2 stability bound
/// 2.4142 d0 (1 + m d0²/I) scaled by k_acc / 2.4142, and at least 0.1 m/s (as the runner's
/// default for the paper controllers).
pub fn default_eta1_min_m_s(p: &VehicleParams, d0_m: f64, k_acc: f64) -> f64 {
    let bound = PaperConfig::eta1_stability_bound_m_s(p, d0_m) * (k_acc.abs() / -K0_PAPER[2]);
    (1.2 * bound).max(0.1)
}

/// Result of one actuation of the DFL core.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Actuation {
    /// Torques before the controller's saturation [N m].
    pub raw: WheelTorques,
    /// Torques after it [N m].
    pub tau: WheelTorques,
    /// True if the saturation acted.
    pub saturated: bool,
    /// ξ used at this sample [m/s²].
    pub xi_m_s2: f64,
}

/// State and settings of the DFL core: the chain observer of ζ, the jerk the applied torques
/// command (the observer's known input) and the torque law at d0.
#[derive(Debug, Clone)]
pub(crate) struct DflCore {
    pub d0_m: f64,
    pub eta1_min_m_s: f64,
    pub k0: [f64; 3],
    pub reference: Trajectory,
    pub sample_period_s: f64,
    pub torque_limit_nm: Option<f64>,
    /// ξ: dynamic extension state [m/s²].
    pub xi_m_s2: f64,
    /// Chain observer of (ζ, ζ', ζ'', …) per axis.
    pub eso: ChainEso<2>,
    /// The jerk the last applied torques command in the controller's model [m/s³].
    pub r_applied: [f64; 2],
    /// The torque law at d0 with the terrain belief.
    pub map: TorqueMap,
}

impl DflCore {
    /// A core at rest (ξ = 0) after the checks the remedies share: d0 in (0, l_f), a positive
    /// sample period, and a positive η1 floor (`None`: [`default_eta1_min_m_s`] for k0's
    /// acceleration gain); its chain observer has `eso_order` states per axis at
    /// `eso_bandwidth_rad_s`.
    pub fn new(
        basis: &ControlBasis,
        k0: [f64; 3],
        eta1_min_m_s: Option<f64>,
        eso_order: usize,
        eso_bandwidth_rad_s: f64,
    ) -> Result<Self, RobustError> {
        let (params, d0_m, sample_period_s) = (&basis.params, basis.d0_m, basis.sample_period_s);
        check_d0(params, d0_m)?;
        positive("sample_period_s", sample_period_s)?;
        let eta1_min_m_s = match eta1_min_m_s {
            Some(v) => positive("eta1_min_m_s", v)?,
            None => default_eta1_min_m_s(params, d0_m, k0[2]),
        };
        let eso = ChainEso::chain(eso_order, 2, eso_bandwidth_rad_s, sample_period_s)?;
        Ok(Self {
            d0_m,
            eta1_min_m_s,
            k0,
            reference: basis.reference.clone(),
            sample_period_s,
            torque_limit_nm: basis.torque_limit_nm,
            xi_m_s2: 0.0,
            eso,
            r_applied: [0.0; 2],
            map: basis.torque_map(),
        })
    }

    /// One sample's chain quantities from a pose: ζ at d0, the chain observer updated with it
    /// and the applied jerk (its top state turned by `rotate_top_rad`), and
    /// [`DflCore::sample`] of its estimate.
    pub fn observe(&mut self, pose: &PoseSample, rotate_top_rad: Option<f64>) -> DflSample {
        let zeta = output_point(pose.x_m, pose.y_m, pose.theta_rad, self.d0_m);
        self.eso.update(zeta, self.r_applied, rotate_top_rad);
        let z = chain_estimate(&self.eso);
        self.sample(pose.t_s, pose.theta_rad, zeta, z)
    }

    /// One sample's chain quantities: the measured ζ, the observer's estimate of (ζ, ζ', ζ''),
    /// (η1, η2) from it, the reference and the error Δ.
    pub fn sample(&self, t_s: f64, theta_rad: f64, zeta_m: [f64; 2], z: Estimate) -> DflSample {
        let (eta1_m_s, eta2_m_s) = self.eta(theta_rad, &z);
        let (refs, delta) = self.error(t_s, &z);
        DflSample {
            zeta_m,
            z,
            refs,
            delta,
            eta1_m_s,
            eta2_m_s,
        }
    }

    /// (η1, η2) from an estimate (spec sec. 4): η1 = ζ̂'·e1, η2 = −d0 (ζ̂''·e2) / η̄1.
    pub fn eta(&self, theta_rad: f64, z: &Estimate) -> (f64, f64) {
        let (s, c) = theta_rad.sin_cos();
        let eta1 = c * z.d1_m_s[0] + s * z.d1_m_s[1];
        let e2dd = -s * z.d2_m_s2[0] + c * z.d2_m_s2[1];
        let eta_bar = regularise_eta1(eta1, self.eta1_min_m_s);
        (eta1, -self.d0_m * e2dd / eta_bar)
    }

    /// The reference and the error Δ = (ζ̂ − ζ*, ζ̂' − ζ*', ζ̂'' − ζ*'') per axis.
    pub fn error(&self, t_s: f64, z: &Estimate) -> (RefSample, [[f64; 3]; 2]) {
        chain_error(&self.reference, t_s, z)
    }

    /// r = ζ*''' + K0 Δ per axis (spec sec. 6).
    pub fn state_feedback(&self, refs: &RefSample, delta: &[[f64; 3]; 2]) -> [f64; 2] {
        let mut r = [0.0; 2];
        for j in 0..2 {
            r[j] = refs.d3_m_s3[j]
                + self.k0[0] * delta[j][0]
                + self.k0[1] * delta[j][1]
                + self.k0[2] * delta[j][2];
        }
        r
    }

    /// [`DflCore::actuate_with`] the core's own torque law.
    pub fn actuate(&mut self, theta_rad: f64, eta1: f64, eta2: f64, r: [f64; 2]) -> Actuation {
        let map = self.map;
        self.actuate_with(theta_rad, eta1, eta2, r, &map)
    }

    /// v = α⁻¹ (r − β), torques through `map` (whose ICR abscissa may differ from d0: the
    /// controller's η2 and η̇2 are rescaled by a / d0 so that ω and ω̇ are kept), the
    /// controller's saturation, ξ advanced by one sample, and the jerk the applied torques
    /// command kept as the observer's next known input.
    pub fn actuate_with(
        &mut self,
        theta_rad: f64,
        eta1: f64,
        eta2: f64,
        r: [f64; 2],
        map: &TorqueMap,
    ) -> Actuation {
        let d0 = self.d0_m;
        let b = beta(theta_rad, eta1, eta2, self.xi_m_s2, d0);
        let w = Vector2::new(r[0], r[1]) - b;
        let v = alpha_inv_apply(theta_rad, eta1, d0, self.eta1_min_m_s, w);
        let k = map.d0_m() / d0;
        let eta_map = [eta1, k * eta2];
        let raw = finite_or_zero(map.torques(eta_map, [self.xi_m_s2, k * v[1]]));
        let (tau, saturated) = saturate(raw, self.torque_limit_nm);
        let ua = map.accel(eta_map, &tau);
        let v2a = if ua[1].is_finite() { ua[1] / k } else { v[1] };
        let eta_bar = regularise_eta1(eta1, self.eta1_min_m_s);
        let ra = alpha(theta_rad, eta_bar, d0) * Vector2::new(v[0], v2a) + b;
        let xi = self.xi_m_s2;
        if v[0].is_finite() {
            self.xi_m_s2 += self.sample_period_s * v[0];
        }
        self.r_applied = if ra.iter().all(|x| x.is_finite()) {
            [ra[0], ra[1]]
        } else {
            r
        };
        Actuation {
            raw,
            tau,
            saturated,
            xi_m_s2: xi,
        }
    }
}

/// The reference at t and the error Δ = (ζ̂ − ζ*, ζ̂' − ζ*', ζ̂'' − ζ*'') per axis.
pub(crate) fn chain_error(
    reference: &Trajectory,
    t_s: f64,
    z: &Estimate,
) -> (RefSample, [[f64; 3]; 2]) {
    let refs = reference.eval(t_s);
    let mut d = [[0.0; 3]; 2];
    for j in 0..2 {
        d[j] = [
            z.p_m[j] - refs.p_m[j],
            z.d1_m_s[j] - refs.d1_m_s[j],
            z.d2_m_s2[j] - refs.d2_m_s2[j],
        ];
    }
    (refs, d)
}

/// The (ζ, ζ', ζ'') estimate of a two-axis chain observer (its first three states).
pub(crate) fn chain_estimate(eso: &ChainEso<2>) -> Estimate {
    Estimate {
        p_m: [eso.state(0, 0), eso.state(1, 0)],
        d1_m_s: [eso.state(0, 1), eso.state(1, 1)],
        d2_m_s2: [eso.state(0, 2), eso.state(1, 2)],
    }
}

/// The chain quantities of one control sample of a DFL controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DflSample {
    /// Measured ζ [m].
    pub zeta_m: [f64; 2],
    /// Estimate of (ζ, ζ', ζ'').
    pub z: Estimate,
    /// Reference at this sample.
    pub refs: RefSample,
    /// Error Δ per axis.
    pub delta: [[f64; 3]; 2],
    /// η1 used [m/s].
    pub eta1_m_s: f64,
    /// η2 used [m/s].
    pub eta2_m_s: f64,
}

impl DflSample {
    /// The trace of this sample with the jerk command r, ξ, the gains per axis and the torques
    /// before saturation.
    pub fn trace(
        &self,
        r_m_s3: [f64; 2],
        xi_m_s2: f64,
        k_gain: [[f64; 3]; 2],
        tau_raw: WheelTorques,
    ) -> ControlTrace {
        ControlTrace {
            zeta_m: self.zeta_m,
            zeta_hat_m: self.z.p_m,
            zeta_d1_hat_m_s: self.z.d1_m_s,
            zeta_d2_hat_m_s2: self.z.d2_m_s2,
            zeta_ref_m: self.refs.p_m,
            zeta_ref_d1_m_s: self.refs.d1_m_s,
            zeta_ref_d2_m_s2: self.refs.d2_m_s2,
            r_m_s3,
            eta1_m_s: self.eta1_m_s,
            eta2_m_s: self.eta2_m_s,
            xi_m_s2,
            k_gain,
            tau_raw,
        }
    }
}
