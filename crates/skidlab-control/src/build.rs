//! Construction of the built-in controllers from their kind and one resolved context: the
//! control crate owns the construction of its own blocks. `robust` is a preset of the cascade's
//! configuration ([`CascadeConfig::robust`]), not a type of its own.

use skidlab_core::{Controller, ControllerKind, GRAVITY_M_S2, TerrainParams, VehicleParams};

use crate::estimator::{Differentiator, LevantConfig, LevantRed, StaConfig, StepByStepSta};
use crate::paper::{Eta2Source, Law, PaperConfig, PaperController};
use crate::reference::Trajectory;
use crate::{
    CascadeConfig, CascadeController, ControlBasis, DobConfig, DobController, IcrAdaptiveConfig,
    IcrAdaptiveController, IntegralConfig, IntegralController,
};

/// The estimator of the paper's controllers, resolved from the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EstimatorConfig {
    /// Step-by-step super-twisting differentiator (spec sec. 5).
    Sta(StaConfig),
    /// Levant's differentiator.
    Levant(LevantConfig),
}

impl EstimatorConfig {
    /// A fresh estimator of this configuration.
    pub fn build(&self) -> Box<dyn Differentiator> {
        match *self {
            EstimatorConfig::Sta(c) => Box::new(StepByStepSta::new(c)),
            EstimatorConfig::Levant(c) => Box::new(LevantRed::new(c)),
        }
    }
}

/// Gains of the paper's adaptive law (spec sec. 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveGains {
    /// γ.
    pub gamma: f64,
    /// σ [1/s].
    pub sigma: f64,
    /// diag Q.
    pub q_diag: [f64; 3],
}

/// Everything a built-in controller is allowed to know, resolved and checked once (d0 in
/// (0, l_f), K0 Hurwitz, the η1 floor) before any controller is built.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlContext {
    /// Vehicle parameters (from the URDF).
    pub params: VehicleParams,
    /// The controller's belief of the terrain.
    pub nominal: TerrainParams,
    /// d0 [m].
    pub d0_m: f64,
    /// η1 floor [m/s].
    pub eta1_min_m_s: f64,
    /// K0.
    pub k0: [f64; 3],
    /// Adaptive-law gains.
    pub adaptive: AdaptiveGains,
    /// Source of η2 in the paper's controllers.
    pub eta2_source: Eta2Source,
    /// Estimator of the paper's controllers.
    pub estimator: EstimatorConfig,
    /// The reference trajectory.
    pub trajectory: Trajectory,
    /// Control sample period T_s [s].
    pub sample_period_s: f64,
    /// The loop's torque limit of each side [N m] (controllers keep steering priority under it).
    pub torque_limit_nm: Option<f64>,
    /// `robust`'s traction limit as a multiple of the believed capacity μ m g R / 2 per side;
    /// 0 disables it.
    pub traction_limit_factor: f64,
}

impl ControlContext {
    /// The basis of the remedy controllers: vehicle, terrain belief, d0, reference, T_s and
    /// the loop's torque limit.
    pub fn basis(&self) -> ControlBasis {
        ControlBasis {
            params: self.params,
            nominal: self.nominal,
            d0_m: self.d0_m,
            reference: self.trajectory.clone(),
            sample_period_s: self.sample_period_s,
            torque_limit_nm: self.torque_limit_nm,
        }
    }

    /// `robust`'s torque limit: the tighter of the loop's limit and its traction limit. A μ
    /// belief of 0 (frictionless ground, a slide test) has no traction to limit to: the loop's
    /// limit alone applies.
    pub fn robust_torque_limit_nm(&self) -> Option<f64> {
        let (p, f) = (&self.params, self.traction_limit_factor);
        let traction = (f > 0.0 && self.nominal.mu > 0.0)
            .then(|| f * self.nominal.mu * p.m() * GRAVITY_M_S2 * p.r() / 2.0);
        match (self.torque_limit_nm, traction) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

fn boxed<C: Controller + 'static, E: std::fmt::Display>(
    c: Result<C, E>,
) -> Result<Box<dyn Controller>, String> {
    c.map(|c| Box::new(c) as Box<dyn Controller>)
        .map_err(|e| e.to_string())
}

/// Builds a built-in controller. The error is the constructor's own message.
pub fn build(kind: ControllerKind, ctx: &ControlContext) -> Result<Box<dyn Controller>, String> {
    let b = ctx.basis();
    match kind {
        ControllerKind::Robust => boxed(CascadeController::robust(ControlBasis {
            torque_limit_nm: ctx.robust_torque_limit_nm(),
            ..b
        })),
        ControllerKind::Cascade => boxed(CascadeController::new(b, CascadeConfig::default())),
        ControllerKind::Dob => boxed(DobController::new(b, DobConfig::default())),
        ControllerKind::Integral => boxed(IntegralController::new(b, IntegralConfig::default())),
        ControllerKind::IcrAdaptive => {
            boxed(IcrAdaptiveController::new(b, IcrAdaptiveConfig::default()))
        }
        ControllerKind::Adaptive | ControllerKind::StateFeedback => paper(kind, ctx),
    }
}

/// Builds one of the paper's controllers (`adaptive` or `state-feedback`).
fn paper(kind: ControllerKind, ctx: &ControlContext) -> Result<Box<dyn Controller>, String> {
    let law = if kind == ControllerKind::Adaptive {
        Law::Adaptive {
            gamma: ctx.adaptive.gamma,
            sigma: ctx.adaptive.sigma,
            q_diag: ctx.adaptive.q_diag,
        }
    } else {
        Law::StateFeedback
    };
    let cfg = PaperConfig {
        d0_m: ctx.d0_m,
        eta1_min_m_s: ctx.eta1_min_m_s,
        k0: ctx.k0,
        law,
        nominal: ctx.nominal,
        eta2_source: ctx.eta2_source,
    };
    let (p, tr, ts) = (ctx.params, ctx.trajectory.clone(), ctx.sample_period_s);
    boxed(PaperController::new(p, cfg, tr, ctx.estimator.build(), ts))
}
