//! Pieces shared by the robust controllers of issue 9: the error type, the affine structure of
//! the spec sec. 3 torque law (so a saturated torque can be mapped back to the acceleration it
//! actually commands), angle wrapping and planar rotations.

use skidlab_core::{TerrainParams, VehicleParams, WheelTorques};
use skidlab_models::torque_law;

use crate::eso::EsoError;
use crate::reference::Trajectory;

/// What every remedy controller is built from: the vehicle, the controller's terrain belief
/// (μ, f_r, ε), d0 (output point, 0 < d0 < l_f) [m], the reference of D and the sample period
/// [s]. Each remedy adds its own settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlBasis {
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// The controller's belief of the terrain.
    pub nominal: TerrainParams,
    /// d0 [m].
    pub d0_m: f64,
    /// The reference of D.
    pub reference: Trajectory,
    /// Control sample period T_s [s].
    pub sample_period_s: f64,
    /// The controller's own torque limit per side [N m] (`None`: none); set it to the loop's
    /// limit, so that the controller tells its observers the torques actually applied.
    pub torque_limit_nm: Option<f64>,
}

impl ControlBasis {
    /// The torque map of the spec sec. 3 law at d0 with the terrain belief.
    pub fn torque_map(&self) -> TorqueMap {
        TorqueMap::new(self.params, self.nominal, self.d0_m)
    }
}

/// A setting that cannot make a robust controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RobustError {
    /// d0 outside (0, l_f).
    #[error("d0_m = {d0_m} must lie in (0, l_f = {l_f_m}) m")]
    D0OutOfRange {
        /// d0 [m].
        d0_m: f64,
        /// l_f [m].
        l_f_m: f64,
    },
    /// A setting that must be finite and positive (or non-negative) is not.
    #[error("setting {name} = {value} is out of range ({expect})")]
    Setting {
        /// Field name, with unit.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What was expected.
        expect: &'static str,
    },
    /// An observer could not be built.
    #[error("observer: {0}")]
    Observer(#[from] EsoError),
}

/// Checks that a setting is finite and > 0.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, RobustError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RobustError::Setting {
            name,
            value,
            expect: "finite and > 0",
        })
    }
}

/// Checks that a setting is finite and ≥ 0.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, RobustError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(RobustError::Setting {
            name,
            value,
            expect: "finite and >= 0",
        })
    }
}

/// Checks 0 < d0 < l_f.
pub(crate) fn check_d0(p: &VehicleParams, d0_m: f64) -> Result<f64, RobustError> {
    if d0_m.is_finite() && d0_m > 0.0 && d0_m < p.l_f() {
        Ok(d0_m)
    } else {
        Err(RobustError::D0OutOfRange {
            d0_m,
            l_f_m: p.l_f(),
        })
    }
}

/// Wraps an angle to (−π, π] [rad].
pub fn wrap_angle_rad(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let w = a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// R(θ) v.
pub(crate) fn rotate(theta_rad: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta_rad.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// R(θ)ᵀ v.
pub(crate) fn rotate_back(theta_rad: f64, v: [f64; 2]) -> [f64; 2] {
    rotate(-theta_rad, v)
}

/// Clamps a vector to a largest norm.
pub(crate) fn clamp_norm(v: [f64; 2], max: f64) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    if n > max && n > 0.0 {
        [v[0] * max / n, v[1] * max / n]
    } else {
        v
    }
}

/// The spec sec. 3 torque law τ = τ0(η) + G u, with its inverse u = G⁻¹ (τ − τ0(η)): the
/// acceleration η̇ that a (possibly saturated) torque pair commands in the controller's model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueMap {
    params: VehicleParams,
    nominal: TerrainParams,
    d0_m: f64,
}

impl TorqueMap {
    /// A torque map with the controller's vehicle, terrain belief and ICR abscissa d0 [m].
    pub fn new(params: VehicleParams, nominal: TerrainParams, d0_m: f64) -> Self {
        Self {
            params,
            nominal,
            d0_m,
        }
    }

    /// The ICR abscissa used [m].
    pub fn d0_m(&self) -> f64 {
        self.d0_m
    }

    /// τ for η = (η1, η2) and desired η̇ = u (spec sec. 3).
    pub fn torques(&self, eta: [f64; 2], u: [f64; 2]) -> WheelTorques {
        torque_law(&self.params, &self.nominal, self.d0_m, eta, u)
    }

    /// u = G⁻¹ (τ − τ0(η)): the η̇ the model predicts for torques τ at η.
    pub fn accel(&self, eta: [f64; 2], tau: &WheelTorques) -> [f64; 2] {
        let p = &self.params;
        let t0 = self.torques(eta, [0.0, 0.0]);
        let d0 = self.d0_m;
        // τ_L + τ_R = R A1, τ_L − τ_R = R (d0/c) A2; A1 = m u1 + ..., A2 = (m + I/d0²) u2 + ...
        let ds = (tau.tau_l_nm + tau.tau_r_nm) - (t0.tau_l_nm + t0.tau_r_nm);
        let dd = (tau.tau_l_nm - tau.tau_r_nm) - (t0.tau_l_nm - t0.tau_r_nm);
        let u1 = ds / (p.r() * p.m());
        let u2 = dd * p.c() / (p.r() * d0) / (p.m() + p.i() / (d0 * d0));
        [u1, u2]
    }
}

/// Clamps each side to ±limit if a limit is given; returns the torques and whether it acted.
pub(crate) fn saturate(tau: WheelTorques, limit_nm: Option<f64>) -> (WheelTorques, bool) {
    match limit_nm {
        Some(l) => tau.saturate(l),
        None => (tau, false),
    }
}

/// Clamps the torques to ±limit per side keeping the *difference* (the yaw moment) first:
/// τ_d = (τ_L − τ_R)/2 is clamped to ±limit, then the common part τ_s = (τ_L + τ_R)/2 to
/// ±(limit − |τ_d|). A saturated vehicle then slows down on its path instead of leaving it
/// (steering priority). Returns the torques and whether the limit acted.
pub(crate) fn saturate_yaw_priority(
    tau: WheelTorques,
    limit_nm: Option<f64>,
) -> (WheelTorques, bool) {
    let Some(l) = limit_nm else {
        return (tau, false);
    };
    if tau.tau_l_nm.abs() <= l && tau.tau_r_nm.abs() <= l {
        return (tau, false);
    }
    let d = (0.5 * (tau.tau_l_nm - tau.tau_r_nm)).clamp(-l, l);
    let room = l - d.abs();
    let s = (0.5 * (tau.tau_l_nm + tau.tau_r_nm)).clamp(-room, room);
    (WheelTorques::new(s + d, s - d), true)
}

/// Replaces non-finite torques by zero (a controller must never return NaN).
pub(crate) fn finite_or_zero(tau: WheelTorques) -> WheelTorques {
    if tau.is_finite() {
        tau
    } else {
        WheelTorques::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_map_inverts_the_torque_law() {
        let p = VehicleParams::new(13.0, 0.3948, 0.12, 0.14, 0.2, 0.11).expect("valid");
        let t = TerrainParams::new(0.8, 0.015, 1e-3).expect("valid");
        let m = TorqueMap::new(p, t, 0.06);
        for (eta, u) in [([0.4, -0.012], [0.3, -0.7]), ([-0.1, 0.02], [-2.0, 1.5])] {
            let tau = m.torques(eta, u);
            let back = m.accel(eta, &tau);
            assert!((back[0] - u[0]).abs() < 1e-12 && (back[1] - u[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn yaw_priority_keeps_the_difference() {
        let (t, acted) = saturate_yaw_priority(WheelTorques::new(5.0, -1.0), Some(4.0));
        assert!(acted);
        assert!((t.tau_l_nm - t.tau_r_nm - 6.0).abs() < 1e-12, "{t:?}");
        assert!(t.tau_l_nm.abs() <= 4.0 && t.tau_r_nm.abs() <= 4.0);
        let (t, acted) = saturate_yaw_priority(WheelTorques::new(1.0, 2.0), Some(4.0));
        assert!(!acted && t == WheelTorques::new(1.0, 2.0));
        let (t, _) = saturate_yaw_priority(WheelTorques::new(10.0, -10.0), Some(4.0));
        assert_eq!(t, WheelTorques::new(4.0, -4.0));
    }

    #[test]
    fn wraps_angles() {
        use std::f64::consts::PI;
        assert!((wrap_angle_rad(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle_rad(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle_rad(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle_rad(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-12);
    }
}
