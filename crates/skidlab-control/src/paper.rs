//! The paper's output-feedback controllers (spec secs. 4-6): estimator → (η1, η2) → chain-of-
//! integrators law (state feedback or adaptive) → v = α⁻¹ (r − β) with the dynamic extension
//! ξ → torque law with the nominal friction.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;
use skidlab_core::{
    ControlTrace, Controller, PoseSample, TerrainParams, VehicleParams, WheelTorques,
};
use skidlab_models::linearise::{alpha_inv_apply, beta, output_point, regularise_eta1};
use skidlab_models::torque_law;

use crate::dfl::{DflSample, chain_error};
use crate::estimator::{Differentiator, Estimate};
use crate::lyapunov::solve_lyapunov;
use crate::reference::Trajectory;

/// The paper's state-feedback gain K0 (closed loop (s+1)(s² + √2 s + 1)).
pub const K0_PAPER: [f64; 3] = [-1.0, -2.4142, -2.4142];

/// The control law on the chain of integrators (spec sec. 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Law {
    /// r = ζ*''' + K0 Δ.
    StateFeedback,
    /// r = ζ*''' + K(t) Δ, K' = −γ (Bᵀ P Δ) Δᵀ − σ (K − K0), P A_K + A_Kᵀ P = −Q.
    Adaptive {
        /// γ: adaptation gain.
        gamma: f64,
        /// σ: leakage towards K0 [1/s].
        sigma: f64,
        /// Diagonal of Q.
        q_diag: [f64; 3],
    },
}

/// Settings of the paper controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperConfig {
    /// d0: output point offset and assumed x_ICR [m], 0 < d0 < l_f.
    pub d0_m: f64,
    /// Smallest |η1| used in α⁻¹ and in η2 = −d0 (ζ̂''·e2)/η1 [m/s] (spec sec. 9 item 2).
    pub eta1_min_m_s: f64,
    /// K0 (state-feedback gain, also the adaptive law's nominal gain).
    pub k0: [f64; 3],
    /// Control law.
    pub law: Law,
    /// The controller's belief of the terrain (μ, f_r, ε) in the torque law.
    pub nominal: TerrainParams,
    /// Where η2 = −d0 ω comes from (spec sec. 4).
    pub eta2_source: Eta2Source,
}

/// Source of η2 = −d0 ω in the controller (spec sec. 4 offers both).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Eta2Source {
    /// η2 = −d0 (ζ̂''·e2) / η̄1 from the output's estimated acceleration (the paper's chain).
    Acceleration,
    /// ω from a super-twisting differentiator of the measured heading, with the Lipschitz bound
    /// of ω̇ [rad/s³]; stays observable at η1 = 0, where ζ'' carries no yaw information.
    Heading {
        /// Lipschitz bound of ω̇ [rad/s³].
        lipschitz: f64,
    },
}

impl PaperConfig {
    /// The η1 floor below which the sampled loop through ζ'' is unstable on a plant with a free
    /// ICR (spec sec. 9 item 2): 2.4142 d0 (1 + m d0² / I).
    pub fn eta1_stability_bound_m_s(p: &VehicleParams, d0_m: f64) -> f64 {
        2.4142 * d0_m * (1.0 + p.m() * d0_m * d0_m / p.i())
    }
}

/// The paper's controller with its own estimator.
#[derive(Debug)]
pub struct PaperController {
    name: String,
    params: VehicleParams,
    cfg: PaperConfig,
    reference: Trajectory,
    est: Box<dyn Differentiator>,
    sample_period_s: f64,
    /// ξ: dynamic extension state [m/s²].
    xi_m_s2: f64,
    /// K(t) per axis.
    k: [Vector3<f64>; 2],
    p: Matrix3<f64>,
    r_prev: [f64; 2],
    heading: Option<crate::estimator::SuperTwisting>,
}

/// A configuration that cannot make a controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// d0 outside (0, l_f).
    #[error("d0_m = {d0_m} must lie in (0, l_f = {l_f_m}) m")]
    D0OutOfRange {
        /// d0 [m].
        d0_m: f64,
        /// l_f [m].
        l_f_m: f64,
    },
    /// A_K = A + B K0 is not Hurwitz, or Q not positive definite: no P.
    #[error(
        "no Lyapunov solution for K0 = {k0:?}: A + B K0 must be Hurwitz and Q positive definite"
    )]
    NoLyapunov {
        /// K0.
        k0: [f64; 3],
    },
}

/// The closed-loop matrix A_K = A + B K0 of one axis.
pub fn a_k(k0: [f64; 3]) -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, k0[0], k0[1], k0[2])
}

impl PaperController {
    /// Builds the controller; solves the Lyapunov equation for the adaptive law.
    pub fn new(
        params: VehicleParams,
        cfg: PaperConfig,
        reference: Trajectory,
        est: Box<dyn Differentiator>,
        sample_period_s: f64,
    ) -> Result<Self, ControlError> {
        if !(cfg.d0_m > 0.0 && cfg.d0_m < params.l_f()) {
            return Err(ControlError::D0OutOfRange {
                d0_m: cfg.d0_m,
                l_f_m: params.l_f(),
            });
        }
        let ak = a_k(cfg.k0);
        let hurwitz = ak.complex_eigenvalues().iter().all(|l| l.re < 0.0);
        let p = match cfg.law {
            Law::StateFeedback => Matrix3::identity(),
            Law::Adaptive { q_diag, .. } => {
                let q = Matrix3::from_diagonal(&Vector3::from(q_diag));
                let p =
                    solve_lyapunov(&ak, &q).filter(|_| hurwitz && q_diag.iter().all(|v| *v > 0.0));
                p.ok_or(ControlError::NoLyapunov { k0: cfg.k0 })?
            }
        };
        let name = match cfg.law {
            Law::StateFeedback => "state-feedback",
            Law::Adaptive { .. } => "adaptive",
        }
        .to_string();
        let k0 = Vector3::from(cfg.k0);
        Ok(Self {
            name,
            params,
            cfg,
            reference,
            est,
            sample_period_s,
            xi_m_s2: 0.0,
            k: [k0, k0],
            p,
            r_prev: [0.0; 2],
            heading: match cfg.eta2_source {
                Eta2Source::Acceleration => None,
                Eta2Source::Heading { lipschitz } => {
                    Some(crate::estimator::SuperTwisting::new(lipschitz))
                }
            },
        })
    }

    /// The settings.
    pub fn config(&self) -> &PaperConfig {
        &self.cfg
    }

    /// (η1, η2) from an estimate (spec sec. 4): η1 = ζ̂'·e1, η2 = −d0 (ζ̂''·e2) / η̄1.
    pub fn eta_from_estimate(&self, theta_rad: f64, z: &Estimate) -> (f64, f64) {
        let (s, c) = theta_rad.sin_cos();
        let eta1 = c * z.d1_m_s[0] + s * z.d1_m_s[1];
        let e2dd = -s * z.d2_m_s2[0] + c * z.d2_m_s2[1];
        let eta_bar = regularise_eta1(eta1, self.cfg.eta1_min_m_s);
        (eta1, -self.cfg.d0_m * e2dd / eta_bar)
    }

    /// The true (ζ, ζ', ζ'') of a reduced-model truth, with the controller's own ξ as η̇1
    /// (exact on the reduced plant driven by the torque law). For diagnosis only.
    #[cfg(feature = "test-support")]
    pub fn oracle_estimate(&self, truth: &skidlab_core::PlantTruth) -> (Estimate, f64, f64) {
        let d0 = self.cfg.d0_m;
        let (s, c) = truth.theta_rad.sin_cos();
        let eta1 = truth.vx_m_s;
        let eta2 = truth.vy_m_s;
        let p = output_point(truth.x_m, truth.y_m, truth.theta_rad, d0);
        let d1 = [eta1 * c, eta1 * s];
        let k = eta1 * eta2 / d0;
        let d2 = [self.xi_m_s2 * c + k * s, self.xi_m_s2 * s - k * c];
        (
            Estimate {
                p_m: p,
                d1_m_s: d1,
                d2_m_s2: d2,
            },
            eta1,
            eta2,
        )
    }

    /// One control sample on the true state of a reduced-model truth at t [s] (the oracle
    /// tests): [`PaperController::oracle_estimate`] in place of the estimator.
    #[cfg(feature = "test-support")]
    pub fn control_oracle(
        &mut self,
        t_s: f64,
        truth: &skidlab_core::PlantTruth,
    ) -> (WheelTorques, ControlTrace) {
        let zeta = output_point(truth.x_m, truth.y_m, truth.theta_rad, self.cfg.d0_m);
        let (z, eta1, eta2) = self.oracle_estimate(truth);
        self.control(t_s, truth.theta_rad, zeta, &z, eta1, eta2)
    }

    /// The control law from (θ, ζ estimate, η1, η2) at time t: returns the torques and trace and
    /// advances ξ and K by one sample.
    fn control(
        &mut self,
        t_s: f64,
        theta_rad: f64,
        zeta_meas: [f64; 2],
        z: &Estimate,
        eta1: f64,
        eta2: f64,
    ) -> (WheelTorques, ControlTrace) {
        let ts = self.sample_period_s;
        let d0 = self.cfg.d0_m;
        let (refs, delta) = chain_error(&self.reference, t_s, z);
        let mut r = [0.0; 2];
        let k0 = Vector3::from(self.cfg.k0);
        for j in 0..2 {
            let delta = Vector3::from(delta[j]);
            r[j] = refs.d3_m_s3[j] + self.k[j].dot(&delta);
            if let Law::Adaptive { gamma, sigma, .. } = self.cfg.law {
                let bpd = (self.p * delta)[2];
                let kdot = -gamma * bpd * delta - sigma * (self.k[j] - k0);
                self.k[j] += kdot * ts;
            }
        }
        let w = Vector2::new(r[0], r[1]) - beta(theta_rad, eta1, eta2, self.xi_m_s2, d0);
        let v = alpha_inv_apply(theta_rad, eta1, d0, self.cfg.eta1_min_m_s, w);
        let tau = torque_law(
            &self.params,
            &self.cfg.nominal,
            d0,
            [eta1, eta2],
            [self.xi_m_s2, v[1]],
        );
        let sample = DflSample {
            zeta_m: zeta_meas,
            z: *z,
            refs,
            delta,
            eta1_m_s: eta1,
            eta2_m_s: eta2,
        };
        let k_gain = [self.k[0].into(), self.k[1].into()];
        let trace = sample.trace(r, self.xi_m_s2, k_gain, tau);
        self.xi_m_s2 += ts * v[0];
        self.r_prev = r;
        (tau, trace)
    }
}

impl Controller for PaperController {
    fn name(&self) -> &str {
        &self.name
    }

    fn estimator_name(&self) -> &str {
        self.est.name()
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let zeta = output_point(pose.x_m, pose.y_m, pose.theta_rad, self.cfg.d0_m);
        let z = self.est.update(pose.t_s, zeta, self.r_prev);
        let (eta1, mut eta2) = self.eta_from_estimate(pose.theta_rad, &z);
        if let Some(h) = self.heading.as_mut() {
            eta2 = -self.cfg.d0_m * h.update(pose.t_s, pose.theta_rad);
        }
        self.control(pose.t_s, pose.theta_rad, zeta, &z, eta1, eta2)
    }
}
