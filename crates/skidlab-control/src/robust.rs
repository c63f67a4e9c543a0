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

use crate::cascade::{CascadeConfig, CascadeController};
use crate::common::{ControlBasis, RobustError};

impl CascadeController {
    /// The `robust` controller: a [`CascadeController`] named `robust` with
    /// [`CascadeConfig::robust`].
    pub fn robust(basis: ControlBasis) -> Result<Self, RobustError> {
        Ok(Self::new(basis, CascadeConfig::robust())?.with_name("robust"))
    }
}
