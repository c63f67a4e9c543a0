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
use skidlab_core::{
    ControlTrace, Controller, PoseSample, TerrainParams, VehicleParams, WheelTorques,
};
use skidlab_models::linearise::output_point;

use crate::cascade::IntegralFrame;
use crate::common::{
    RobustError, TorqueMap, clamp_norm, non_negative, positive, rotate, rotate_back,
};
use crate::dfl::DflCore;
use crate::eso::{ChainEso, EsoConfig};
use crate::estimator::Estimate;
use crate::reference::Trajectory;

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
    /// The controller's own torque limit per side [N m].
    pub torque_limit_nm: Option<f64>,
}

impl Default for IntegralConfig {
    /// [`K_INTEGRAL_DEFAULT`], body frame, integrating within 0.2 m, integrand ±1 cm, |k_I I|
    /// ≤ 1 m/s³, observer at 20 rad/s, default η1 floor, no torque limit.
    fn default() -> Self {
        Self {
            k: K_INTEGRAL_DEFAULT,
            frame: IntegralFrame::Body,
            integral_enable_m: 0.2,
            integrand_max_m: 0.01,
            integral_max_m_s3: 1.0,
            eso_bandwidth_rad_s: 20.0,
            eta1_min_m_s: None,
            torque_limit_nm: None,
        }
    }
}

/// The `integral` controller.
#[derive(Debug, Clone)]
pub struct IntegralController {
    cfg: IntegralConfig,
    core: DflCore,
    map: TorqueMap,
    eso: ChainEso<2>,
    r_applied: [f64; 2],
    integral_m_s: [f64; 2],
}

impl IntegralController {
    /// Builds the controller from the vehicle, the controller's terrain belief, d0 [m], the
    /// reference of D, the sample period [s] and the settings.
    pub fn new(
        params: VehicleParams,
        nominal: TerrainParams,
        d0_m: f64,
        reference: Trajectory,
        sample_period_s: f64,
        cfg: IntegralConfig,
    ) -> Result<Self, RobustError> {
        let core = DflCore::new(
            &params,
            d0_m,
            [cfg.k[1], cfg.k[2], cfg.k[3]],
            reference,
            sample_period_s,
            cfg.eta1_min_m_s,
            cfg.torque_limit_nm,
        )?;
        non_negative("integral_enable_m", cfg.integral_enable_m)?;
        positive("integrand_max_m", cfg.integrand_max_m)?;
        non_negative("integral_max_m_s3", cfg.integral_max_m_s3)?;
        let eso = ChainEso::new(
            EsoConfig {
                n_states: 3,
                input_index: 2,
                bandwidth_rad_s: cfg.eso_bandwidth_rad_s,
            },
            sample_period_s,
        )?;
        Ok(Self {
            cfg,
            core,
            map: TorqueMap::new(params, nominal, d0_m),
            eso,
            r_applied: [0.0; 2],
            integral_m_s: [0.0; 2],
        })
    }

    /// The default settings ([`IntegralConfig::default`]).
    pub fn with_defaults(
        params: VehicleParams,
        nominal: TerrainParams,
        d0_m: f64,
        reference: Trajectory,
        sample_period_s: f64,
    ) -> Result<Self, RobustError> {
        Self::new(
            params,
            nominal,
            d0_m,
            reference,
            sample_period_s,
            IntegralConfig::default(),
        )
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
        let d0 = self.core.d0_m;
        let zeta = output_point(pose.x_m, pose.y_m, th, d0);
        self.eso.update(zeta, self.r_applied, None);
        let z = Estimate {
            p_m: [self.eso.state(0, 0), self.eso.state(1, 0)],
            d1_m_s: [self.eso.state(0, 1), self.eso.state(1, 1)],
            d2_m_s2: [self.eso.state(0, 2), self.eso.state(1, 2)],
        };
        let (eta1, eta2) = self.core.eta(th, &z);
        let (refs, delta) = self.core.error(pose.t_s, &z);
        let mut r = self.core.state_feedback(&refs, &delta);
        let ki = cfg.k[0];
        let iterm = match cfg.frame {
            IntegralFrame::Off => [0.0; 2],
            IntegralFrame::World => [ki * self.integral_m_s[0], ki * self.integral_m_s[1]],
            IntegralFrame::Body => {
                rotate(th, [ki * self.integral_m_s[0], ki * self.integral_m_s[1]])
            }
        };
        r[0] += iterm[0];
        r[1] += iterm[1];
        let a = self.core.actuate(th, eta1, eta2, r, &self.map);
        self.r_applied = a.r_applied;
        let pos_err = [delta[0][0], delta[1][0]];
        if cfg.frame != IntegralFrame::Off
            && ki != 0.0
            && !a.saturated
            && pos_err[0].hypot(pos_err[1]) < cfg.integral_enable_m
        {
            let raw = match cfg.frame {
                IntegralFrame::Body => rotate_back(th, pos_err),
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
        let k3 = [cfg.k[1], cfg.k[2], cfg.k[3]];
        let trace = ControlTrace {
            zeta_m: zeta,
            zeta_hat_m: z.p_m,
            zeta_d1_hat_m_s: z.d1_m_s,
            zeta_d2_hat_m_s2: z.d2_m_s2,
            zeta_ref_m: refs.p_m,
            zeta_ref_d1_m_s: refs.d1_m_s,
            zeta_ref_d2_m_s2: refs.d2_m_s2,
            r_m_s3: r,
            eta1_m_s: eta1,
            eta2_m_s: eta2,
            xi_m_s2: a.xi_m_s2,
            k_gain: [k3, k3],
            tau_raw: a.raw,
        };
        (a.tau, trace)
    }
}
