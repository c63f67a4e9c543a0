//! Remedy 3 of issue 9, `icr-adaptive`: the paper's dynamic feedback linearisation with the
//! ICR abscissa and the lateral friction coefficient estimated online and used in the torque
//! law instead of the fixed d0 and the nominal μ.
//!
//! - **ICR.** The ICR abscissa is treated as a slowly varying parameter to be identified, as
//!   Martínez et al. ("Approximating kinematics for tracked mobile robots", Int. J. Robotics
//!   Research 24(10), 2005) do for tracked vehicles. D's velocity is
//!   ζ' = η1 e1 + (d0 − x_ICR) ω e2, so the estimates give
//!   x̂_ICR = d0 − (ζ̂'·e2) / ω̂ wherever |ω̂| is not small (spec sec. 8's x_ICR = −v_y/ω);
//!   it is low-pass filtered and kept inside (0, l_f). The torque law of spec sec. 3 is
//!   evaluated with the ICR at x̂_ICR (η2 = −x̂ ω, η̇2 = −x̂ ω̇), which is exact on the planar
//!   model while the ICR stays put: with v_y = −a ω the lateral balance
//!   m (v̇_y + ω v_x) = −F_ry turns the reduced model's yaw equation at a into I ω̇ = M_z − M_r
//!   (Caracciolo et al. 1999 derive the reduced model for any fixed ICR abscissa).
//! - **Friction.** A heading observer (θ, ω, lumped yaw acceleration; see [`crate::eso`]) driven
//!   by the yaw acceleration the torque law intends measures the residual yaw moment; μ̂ follows
//!   a normalised gradient law with projection on it, μ̂' = γ M_res h / (h² + h0²), with
//!   h = ∂M_z/∂μ of the torque law (the friction enters linearly; P. Ioannou and J. Sun,
//!   *Robust Adaptive Control*, Prentice Hall 1996, ch. 4 and 8).
//!
//! The chain of integrators and its ζ'' feedback are the paper's (state feedback K0); the
//! derivatives of ζ come from a linear observer driven by the applied jerk.

use serde::Serialize;
use skidlab_core::{
    ControlTrace, Controller, PoseSample, TerrainParams, VehicleParams, WheelTorques,
};

use crate::common::{ControlBasis, RobustError, TorqueMap, non_negative, positive};
use crate::dfl::DflCore;
use crate::eso::ChainEso;
use crate::estimator::Estimate;
use crate::paper::K0_PAPER;

/// Settings of the `icr-adaptive` controller. Defaults: see [`IcrAdaptiveConfig::default`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IcrAdaptiveConfig {
    /// K0 of the chain (paper).
    pub k0: [f64; 3],
    /// ω_o of the observer of (ζ, ζ', ζ'') [rad/s].
    pub eso_bandwidth_rad_s: f64,
    /// ω_o of the heading observer (θ, ω, yaw disturbance) [rad/s].
    pub heading_bandwidth_rad_s: f64,
    /// Time constant of the x̂_ICR low-pass [s].
    pub icr_time_constant_s: f64,
    /// x̂_ICR is updated only while |ω̂| exceeds this [rad/s].
    pub omega_gate_rad_s: f64,
    /// x̂_ICR is kept in [lo, hi] × l_f.
    pub icr_bounds_lf: [f64; 2],
    /// γ of the μ̂ law μ̂' = γ M_res h / (h² + h0²) [1/s]; 0 disables it.
    pub mu_gain: f64,
    /// h0 of the normalisation [N m].
    pub mu_norm_nm: f64,
    /// μ̂ is kept in [lo, hi] × the nominal μ.
    pub mu_bounds: [f64; 2],
    /// η1 floor [m/s]; `None`: [`crate::dfl::default_eta1_min_m_s`].
    pub eta1_min_m_s: Option<f64>,
}

impl Default for IcrAdaptiveConfig {
    /// Paper K0, ζ observer 20 rad/s, heading observer 20 rad/s, x̂_ICR filtered over 0.5 s while
    /// |ω̂| > 0.05 rad/s and kept in [0.1, 0.99] l_f, γ = 2, h0 = 1 N m, μ̂ in [0.5, 2] μ,
    /// default η1 floor.
    fn default() -> Self {
        Self {
            k0: K0_PAPER,
            eso_bandwidth_rad_s: 20.0,
            heading_bandwidth_rad_s: 20.0,
            icr_time_constant_s: 0.5,
            omega_gate_rad_s: 0.05,
            icr_bounds_lf: [0.1, 0.99],
            mu_gain: 2.0,
            mu_norm_nm: 1.0,
            mu_bounds: [0.5, 2.0],
            eta1_min_m_s: None,
        }
    }
}

impl IcrAdaptiveConfig {
    /// Checks the settings of the estimators.
    fn check(&self) -> Result<(), RobustError> {
        positive("icr_time_constant_s", self.icr_time_constant_s)?;
        non_negative("omega_gate_rad_s", self.omega_gate_rad_s)?;
        non_negative("mu_gain", self.mu_gain)?;
        positive("mu_norm_nm", self.mu_norm_nm)?;
        positive("icr_bounds_lf[0]", self.icr_bounds_lf[0])?;
        positive("mu_bounds[0]", self.mu_bounds[0])?;
        if self.icr_bounds_lf[1] < self.icr_bounds_lf[0] || self.icr_bounds_lf[1] >= 1.0 {
            return Err(RobustError::Setting {
                name: "icr_bounds_lf[1]",
                value: self.icr_bounds_lf[1],
                expect: "in [icr_bounds_lf[0], 1)",
            });
        }
        if self.mu_bounds[1] < self.mu_bounds[0] {
            return Err(RobustError::Setting {
                name: "mu_bounds[1]",
                value: self.mu_bounds[1],
                expect: ">= mu_bounds[0]",
            });
        }
        Ok(())
    }
}

/// The `icr-adaptive` controller.
#[derive(Debug, Clone)]
pub struct IcrAdaptiveController {
    cfg: IcrAdaptiveConfig,
    params: VehicleParams,
    nominal: TerrainParams,
    core: DflCore,
    heading: ChainEso<1>,
    yaw_accel_applied_rad_s2: f64,
    x_icr_m: f64,
    mu_hat: f64,
}

impl IcrAdaptiveController {
    /// Builds the controller from its basis (vehicle, terrain belief: the start of μ̂, d0:
    /// output point and the start of x̂_ICR, reference, sample period) and the settings.
    pub fn new(basis: ControlBasis, cfg: IcrAdaptiveConfig) -> Result<Self, RobustError> {
        let core = DflCore::new(&basis, cfg.k0, cfg.eta1_min_m_s, 3, cfg.eso_bandwidth_rad_s)?;
        cfg.check()?;
        let ts = basis.sample_period_s;
        let heading = ChainEso::chain(3, 1, cfg.heading_bandwidth_rad_s, ts)?;
        Ok(Self {
            cfg,
            params: basis.params,
            nominal: basis.nominal,
            core,
            heading,
            yaw_accel_applied_rad_s2: 0.0,
            x_icr_m: basis.d0_m,
            mu_hat: basis.nominal.mu,
        })
    }

    /// The settings.
    pub fn config(&self) -> &IcrAdaptiveConfig {
        &self.cfg
    }

    /// x̂_ICR [m].
    pub fn x_icr_m(&self) -> f64 {
        self.x_icr_m
    }

    /// μ̂ [-].
    pub fn mu_hat(&self) -> f64 {
        self.mu_hat
    }

    fn terrain(&self, mu: f64, f_r: f64) -> TerrainParams {
        TerrainParams {
            mu,
            f_r,
            ..self.nominal
        }
    }
}

/// Yaw moment c (τ_R − τ_L) / R of a torque pair [N m].
fn yaw_moment_nm(p: &VehicleParams, tau: &WheelTorques) -> f64 {
    p.c() * (tau.tau_r_nm - tau.tau_l_nm) / p.r()
}

impl Controller for IcrAdaptiveController {
    fn name(&self) -> &str {
        "icr-adaptive"
    }

    fn estimator_name(&self) -> &str {
        "eso-linear"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let th = pose.theta_rad;
        let d0 = self.core.d0_m;
        let mut smp = self.core.observe(pose, None);
        self.heading
            .update([th], [self.yaw_accel_applied_rad_s2], None);
        let omega = self.heading.state(0, 1);
        let yaw_dist = self.heading.state(0, 2);
        self.update_icr(th, omega, &smp.z);
        let a_icr = self.x_icr_m;
        let map = TorqueMap::new(
            self.params,
            self.terrain(self.mu_hat, self.nominal.f_r),
            a_icr,
        );
        // The DFL's η2 at d0 from the measured yaw rate: η2 = −d0 ω.
        smp.eta2_m_s = -d0 * omega;
        let eta1 = smp.eta1_m_s;
        let r = self.core.state_feedback(&smp.refs, &smp.delta);
        let a = self.core.actuate_with(th, eta1, smp.eta2_m_s, r, &map);
        // Yaw acceleration the applied torques intend in the model at a: η̇2 = −a ω̇.
        let eta_map = [eta1, -a_icr * omega];
        let ua = map.accel(eta_map, &a.tau);
        self.yaw_accel_applied_rad_s2 = if ua[1].is_finite() {
            -ua[1] / a_icr
        } else {
            0.0
        };
        self.update_mu(eta_map, [a.xi_m_s2, ua[1]], yaw_dist);
        let k = self.cfg.k0;
        (a.tau, smp.trace(r, a.xi_m_s2, [k, k], a.raw))
    }
}

impl IcrAdaptiveController {
    /// x̂_ICR = d0 − (ζ̂'·e2) / ω̂, filtered, where the yaw rate is not small.
    fn update_icr(&mut self, theta_rad: f64, omega: f64, z: &Estimate) {
        let cfg = &self.cfg;
        let (s, c) = theta_rad.sin_cos();
        let lat = -s * z.d1_m_s[0] + c * z.d1_m_s[1];
        let raw = self.core.d0_m - lat / omega;
        if omega.abs() > cfg.omega_gate_rad_s && raw.is_finite() {
            let lo = cfg.icr_bounds_lf[0] * self.params.l_f();
            let hi = cfg.icr_bounds_lf[1] * self.params.l_f();
            let ts = self.core.sample_period_s;
            let k = ts / (cfg.icr_time_constant_s + ts);
            self.x_icr_m += k * (raw.clamp(lo, hi) - self.x_icr_m);
        }
    }

    /// The μ̂ law on the residual yaw moment, at (η, u) of the torque law at x̂_ICR.
    fn update_mu(&mut self, eta_map: [f64; 2], u: [f64; 2], yaw_dist: f64) {
        let cfg = self.cfg;
        if !cfg.mu_gain.is_finite() || cfg.mu_gain <= 0.0 {
            return;
        }
        let (p, a_icr) = (self.params, self.x_icr_m);
        let m1 = TorqueMap::new(p, self.terrain(1.0, 0.0), a_icr);
        let m0 = TorqueMap::new(p, self.terrain(0.0, 0.0), a_icr);
        let h =
            yaw_moment_nm(&p, &m1.torques(eta_map, u)) - yaw_moment_nm(&p, &m0.torques(eta_map, u));
        let m_res = -(p.i() + p.m() * a_icr * a_icr) * yaw_dist;
        let step = cfg.mu_gain * m_res * h / (h * h + cfg.mu_norm_nm * cfg.mu_norm_nm);
        if step.is_finite() {
            let lo = cfg.mu_bounds[0] * self.nominal.mu;
            let hi = cfg.mu_bounds[1] * self.nominal.mu;
            self.mu_hat = (self.mu_hat + self.core.sample_period_s * step).clamp(lo, hi);
        }
    }
}
