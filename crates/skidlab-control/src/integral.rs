//! Remedy 2 of issue 9, `integral`: the paper's dynamic feedback linearisation with integral
//! action on the output error (augmented chain) and anti-windup.
//!
//! Per axis the chain of spec sec. 6 is augmented with the integral I of the position error,
//! (I, Δ, Δ', Δ'') with İ = Δ, and
//!
//! ```text
//! r = ζ*''' + k_I I + K Δ
//! ```
//!
//! places the four poles; the default is the paper's (s + 1)(s² + √2 s + 1) times (s + 0.5).
//! The integral can be kept in the world frame (it rejects constant world-frame biases) or in
//! the body frame (İ_b = R(θ)ᵀ Δ, applied as R(θ) I_b: it rejects biases that turn with the
//! vehicle, such as the ICR offset on a circle). Anti-windup: the integral runs only while the
//! error is small and the torques are not saturated (conditional integration), its integrand is
//! clamped, and its output is clamped. The derivatives come from a linear observer of
//! (ζ, ζ', ζ'') driven by the applied jerk (Gao 2003 bandwidth parameterisation, see
//! [`crate::eso`]).

use serde::Serialize;
use skidlab_core::{ControlTrace, Controller, PoseSample, WheelTorques};

use crate::cascade::IntegralFrame;
use crate::common::{
    ControlBasis, RobustError, clamp_norm, non_negative, positive, rotate, rotate_back,
};
use crate::dfl::DflCore;

/// Gains of (s + 1)(s² + √2 s + 1)(s + 0.5) = s⁴ + 2.9142 s³ + 3.6213 s² + 2.2071 s + 0.5:
/// [k_I, k_pos, k_vel, k_acc].
pub const K_INTEGRAL_DEFAULT: [f64; 4] = [-0.5, -2.2071, -3.6213, -2.9142];

/// Settings of the `integral` controller. Defaults: see [`IntegralConfig::default`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntegralConfig {
    /// [k_I, k_pos, k_vel, k_acc] of r = ζ*''' + k_I I + K Δ.
    pub k: [f64; 4],
    /// Frame of the integral.
    pub frame: IntegralFrame,
    /// The integral runs only while |Δ| is below this [m].
    pub integral_enable_m: f64,
    /// Integrand clamp per axis [m].
    pub integrand_max_m: f64,
    /// Largest |k_I I| [m/s³].
    pub integral_max_m_s3: f64,
    /// ω_o of the observer of (ζ, ζ', ζ'') [rad/s].
    pub eso_bandwidth_rad_s: f64,
    /// η1 floor [m/s]; `None`: [`crate::dfl::default_eta1_min_m_s`].
    pub eta1_min_m_s: Option<f64>,
}

impl Default for IntegralConfig {
    /// [`K_INTEGRAL_DEFAULT`], body frame, integrating within 0.2 m, integrand ±1 cm, |k_I I|
    /// ≤ 1 m/s³, observer at 20 rad/s, default η1 floor.
    fn default() -> Self {
        Self {
            k: K_INTEGRAL_DEFAULT,
            frame: IntegralFrame::Body,
            integral_enable_m: 0.2,
            integrand_max_m: 0.01,
            integral_max_m_s3: 1.0,
            eso_bandwidth_rad_s: 20.0,
            eta1_min_m_s: None,
        }
    }
}

/// The `integral` controller.
#[derive(Debug, Clone)]
pub struct IntegralController {
    cfg: IntegralConfig,
    core: DflCore,
    integral_m_s: [f64; 2],
}

impl IntegralController {
    /// Builds the controller from its basis (vehicle, terrain belief, d0, reference, sample
    /// period) and the settings.
    pub fn new(basis: ControlBasis, cfg: IntegralConfig) -> Result<Self, RobustError> {
        let k3 = [cfg.k[1], cfg.k[2], cfg.k[3]];
        let core = DflCore::new(&basis, k3, cfg.eta1_min_m_s, 3, cfg.eso_bandwidth_rad_s)?;
        non_negative("integral_enable_m", cfg.integral_enable_m)?;
        positive("integrand_max_m", cfg.integrand_max_m)?;
        non_negative("integral_max_m_s3", cfg.integral_max_m_s3)?;
        Ok(Self {
            cfg,
            core,
            integral_m_s: [0.0; 2],
        })
    }

    /// The settings.
    pub fn config(&self) -> &IntegralConfig {
        &self.cfg
    }
}

impl Controller for IntegralController {
    fn name(&self) -> &str {
        "integral"
    }

    fn estimator_name(&self) -> &str {
        "eso-linear"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let cfg = self.cfg;
        let th = pose.theta_rad;
        let smp = self.core.observe(pose, None);
        let mut r = self.core.state_feedback(&smp.refs, &smp.delta);
        let iterm = self.integral_term(th);
        r[0] += iterm[0];
        r[1] += iterm[1];
        let a = self.core.actuate(th, smp.eta1_m_s, smp.eta2_m_s, r);
        let pos_err = [smp.delta[0][0], smp.delta[1][0]];
        if !a.saturated {
            self.integrate(th, pos_err);
        }
        let k3 = [cfg.k[1], cfg.k[2], cfg.k[3]];
        (a.tau, smp.trace(r, a.xi_m_s2, [k3, k3], a.raw))
    }
}

impl IntegralController {
    /// k_I I in the world frame [m/s³].
    fn integral_term(&self, theta_rad: f64) -> [f64; 2] {
        let ki = self.cfg.k[0];
        let i = [ki * self.integral_m_s[0], ki * self.integral_m_s[1]];
        match self.cfg.frame {
            IntegralFrame::Off => [0.0; 2],
            IntegralFrame::World => i,
            IntegralFrame::Body => rotate(theta_rad, i),
        }
    }

    /// Conditional integration of the position error with clamping (anti-windup); called only
    /// while the torques are not saturated.
    fn integrate(&mut self, theta_rad: f64, pos_err: [f64; 2]) {
        let cfg = self.cfg;
        let ki = cfg.k[0];
        let enabled = cfg.frame != IntegralFrame::Off
            && ki != 0.0
            && pos_err[0].hypot(pos_err[1]) < cfg.integral_enable_m;
        if !enabled {
            return;
        }
        let raw = match cfg.frame {
            IntegralFrame::Body => rotate_back(theta_rad, pos_err),
            _ => pos_err,
        };
        let im = cfg.integrand_max_m;
        let h = self.core.sample_period_s;
        let next = [
            self.integral_m_s[0] + h * raw[0].clamp(-im, im),
            self.integral_m_s[1] + h * raw[1].clamp(-im, im),
        ];
        self.integral_m_s = clamp_norm(next, cfg.integral_max_m_s3 / ki.abs());
    }
}
