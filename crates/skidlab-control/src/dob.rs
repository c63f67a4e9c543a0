//! Remedy 1 of issue 9, `dob`: the paper's dynamic feedback linearisation (spec secs. 4, 6)
//! with its differentiator extended by one stage that estimates the lumped mismatch in ζ'''
//! and subtracts it from the jerk command.
//!
//! The chain the controller believes in is ζ''' = r. On a plant whose ICR is not at d0 (or
//! whose friction is not the belief) it is ζ''' = r + d, with d the lumped mismatch. An
//! extended-state observer (Han 2009; Gao 2003, bandwidth parameterisation; see
//! [`crate::eso`]) of the chain (ζ, ζ', ζ'', d) per axis, driven by the applied jerk r,
//! estimates it, and
//!
//! ```text
//! r = ζ*''' + K0 Δ − d̂
//! ```
//!
//! cancels it (active disturbance rejection). On the paper circle d is constant in the *body*
//! frame (the ICR offset and the friction bias turn with the vehicle), so the observer's
//! disturbance state is rotated with the measured heading increment: a constant body-frame
//! disturbance is then estimated without lag. The ζ'' feedback and the α⁻¹ of the paper stay,
//! and with them the sampled algebraic loop of spec sec. 9 item 2 (η1 floor).

use serde::Serialize;
use skidlab_core::{ControlTrace, Controller, PoseSample, WheelTorques};

use crate::common::{ControlBasis, RobustError, positive};
use crate::dfl::DflCore;
use crate::paper::K0_PAPER;

/// Settings of the `dob` controller. Defaults: see [`DobConfig::default`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DobConfig {
    /// K0: the chain's state-feedback gain (paper: −1, −2.4142, −2.4142).
    pub k0: [f64; 3],
    /// ω_o of the extended observer of (ζ, ζ', ζ'', d) [rad/s].
    pub eso_bandwidth_rad_s: f64,
    /// Rotate the disturbance estimate with the heading (body-fixed disturbance model).
    pub body_fixed_disturbance: bool,
    /// Largest |d̂| subtracted from r [m/s³].
    pub dist_max_m_s3: f64,
    /// η1 floor in α⁻¹ and in η2 [m/s]; `None`: [`crate::dfl::default_eta1_min_m_s`].
    pub eta1_min_m_s: Option<f64>,
}

impl Default for DobConfig {
    /// Paper K0, observer at 5 rad/s with a body-fixed disturbance, |d̂| ≤ 5 m/s³, default η1
    /// floor. (At 10 rad/s the P3-AT class kept a 0.25 m limit cycle on the
    /// planar plant, at 20 rad/s the Husky class diverged: see docs/robust-control.md.)
    fn default() -> Self {
        Self {
            k0: K0_PAPER,
            eso_bandwidth_rad_s: 5.0,
            body_fixed_disturbance: true,
            dist_max_m_s3: 5.0,
            eta1_min_m_s: None,
        }
    }
}

/// The `dob` controller.
#[derive(Debug, Clone)]
pub struct DobController {
    cfg: DobConfig,
    core: DflCore,
    theta_prev_rad: Option<f64>,
}

impl DobController {
    /// Builds the controller from its basis (vehicle, terrain belief, d0, reference, sample
    /// period) and the settings.
    pub fn new(basis: ControlBasis, cfg: DobConfig) -> Result<Self, RobustError> {
        let core = DflCore::new(&basis, cfg.k0, cfg.eta1_min_m_s, 4, cfg.eso_bandwidth_rad_s)?;
        positive("dist_max_m_s3", cfg.dist_max_m_s3)?;
        Ok(Self {
            cfg,
            core,
            theta_prev_rad: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &DobConfig {
        &self.cfg
    }
}

impl Controller for DobController {
    fn name(&self) -> &str {
        "dob"
    }

    fn estimator_name(&self) -> &str {
        "eso-linear"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let th_prev = self.theta_prev_rad.replace(pose.theta_rad);
        let rot = match (self.cfg.body_fixed_disturbance, th_prev) {
            (true, Some(p)) => Some(pose.theta_rad - p),
            _ => None,
        };
        let smp = self.core.observe(pose, rot);
        let mut r = self.core.state_feedback(&smp.refs, &smp.delta);
        let dm = self.cfg.dist_max_m_s3;
        for j in 0..2 {
            r[j] -= self.core.eso.state(j, 3).clamp(-dm, dm);
        }
        let (eta1, eta2) = (smp.eta1_m_s, smp.eta2_m_s);
        // The observer's next known input is the jerk the applied torques command
        // (cancellation included): ζ''' = r + d.
        let a = self.core.actuate(pose.theta_rad, eta1, eta2, r);
        let k = self.cfg.k0;
        (a.tau, smp.trace(r, a.xi_m_s2, [k, k], a.raw))
    }
}
