//! `robust`: the controller issue 9 asks for — one setting for every terrain, tolerant to a
//! ±20 % error of the μ belief, pose only. It is the [`crate::cascade`] structure (outer
//! kinematic loop on D with a body-frame integral, inner speed and yaw-rate loops with
//! extended-state observers, spec sec. 3 torque law) with the settings of
//! [`CascadeConfig::robust`]: friction compensation from the commanded velocities, the ICR
//! offset estimated online and fed forward (the `icr-adaptive` idea moved to the kinematic
//! level, where it needs no inversion of D), the reference's yaw acceleration fed forward,
//! steering priority under a torque limit and inner gains that tolerate actuator lag.
//!
//! Why this one (measured, see `docs/robust-control.md`): it is the only remedy that reaches
//! rounding error on both the planar and the reduced plant for both robots, whatever the μ
//! belief (the belief only enters a feedforward the observers correct); it keeps D's zero
//! dynamics out of the loop (no α⁻¹, no ζ'' feedback, spec sec. 9 item 2), so nothing is
//! singular at rest; and it stays within a few millimetres under sensor noise, torque noise,
//! actuator lag and sensor delay, the unmodelled effects the rapier plant adds.

use skidlab_core::{
    ControlTrace, Controller, PoseSample, TerrainParams, VehicleParams, WheelTorques,
};

use crate::cascade::{CascadeConfig, CascadeController, CascadeEstimate};
use crate::common::RobustError;
use crate::reference::Trajectory;

/// The `robust` controller: a [`CascadeController`] with [`CascadeConfig::robust`].
#[derive(Debug, Clone)]
pub struct RobustController {
    inner: CascadeController,
}

impl RobustController {
    /// Builds the controller from the vehicle, the controller's terrain belief (μ, f_r, ε;
    /// only used as a feedforward), d0 (output point, 0 < d0 < l_f) [m], the reference of D
    /// and the sample period [s], with [`CascadeConfig::robust`] (no torque limit).
    pub fn new(
        params: VehicleParams,
        nominal: TerrainParams,
        d0_m: f64,
        reference: Trajectory,
        sample_period_s: f64,
    ) -> Result<Self, RobustError> {
        Self::with_config(
            params,
            nominal,
            d0_m,
            reference,
            sample_period_s,
            CascadeConfig::robust(),
        )
    }

    /// The same with other settings (e.g. [`CascadeConfig::robust`] with a torque limit).
    pub fn with_config(
        params: VehicleParams,
        nominal: TerrainParams,
        d0_m: f64,
        reference: Trajectory,
        sample_period_s: f64,
        cfg: CascadeConfig,
    ) -> Result<Self, RobustError> {
        let inner = CascadeController::new(params, nominal, d0_m, reference, sample_period_s, cfg)?
            .with_name("robust");
        Ok(Self { inner })
    }

    /// The settings.
    pub fn config(&self) -> &CascadeConfig {
        self.inner.config()
    }

    /// The observers' estimates at the last sample.
    pub fn estimate(&self) -> &CascadeEstimate {
        self.inner.estimate()
    }

    /// x̂_ICR [m].
    pub fn x_icr_m(&self) -> f64 {
        self.inner.x_icr_m()
    }
}

impl Controller for RobustController {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn estimator_name(&self) -> &str {
        self.inner.estimator_name()
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        self.inner.update(pose)
    }

    fn channels(&self) -> &[(String, f64)] {
        self.inner.channels()
    }
}
