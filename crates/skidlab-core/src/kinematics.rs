//! Derived kinematics, in one place (spec secs. 1, 3, 8): the output point ζ and its velocity
//! ζ', the ICR abscissa x_ICR = −v_y/ω, and each wheel's longitudinal slip. Metrics, the CSV,
//! the recorder, the validator and the controllers all call these.

use crate::block::PlantTruth;
use crate::params::{VehicleParams, WheelId};

/// Output point ζ = (X + d0 cos θ, Y + d0 sin θ) [m] (spec sec. 4).
pub fn output_point(x_m: f64, y_m: f64, theta_rad: f64, d0_m: f64) -> [f64; 2] {
    let (s, c) = theta_rad.sin_cos();
    [x_m + d0_m * c, y_m + d0_m * s]
}

/// ICR abscissa x_ICR = −v_y/ω [m] in the body frame (spec sec. 3), or `None` where
/// |ω| < `omega_min_rad_s` (the ICR is then far away and ill-defined) or the state is not finite.
pub fn x_icr_m(vy_m_s: f64, omega_rad_s: f64, omega_min_rad_s: f64) -> Option<f64> {
    let x = -vy_m_s / omega_rad_s;
    (omega_rad_s.abs() >= omega_min_rad_s && x.is_finite()).then_some(x)
}

impl PlantTruth {
    /// The true output point ζ of D at offset `d0_m` [m].
    pub fn output_point(&self, d0_m: f64) -> [f64; 2] {
        output_point(self.x_m, self.y_m, self.theta_rad, d0_m)
    }

    /// The true ζ' = CoM velocity + ω d0 e2 [m/s].
    pub fn output_velocity(&self, d0_m: f64) -> [f64; 2] {
        let (s, c) = self.theta_rad.sin_cos();
        let qd = self.q_dot();
        [
            qd[0] - self.omega_rad_s * d0_m * s,
            qd[1] + self.omega_rad_s * d0_m * c,
        ]
    }

    /// x_ICR = −v_y/ω [m], or `None` where |ω| < `omega_min_rad_s`.
    pub fn x_icr_m(&self, omega_min_rad_s: f64) -> Option<f64> {
        x_icr_m(self.vy_m_s, self.omega_rad_s, omega_min_rad_s)
    }

    /// Longitudinal slip of each wheel, FL FR RL RR: (R w_i − v_ix) / max(|R w_i|, |v_ix|,
    /// `v_min_m_s`), with v_ix = v_x − ω y_i the contact patch's forward speed; `None` for plants
    /// that have no wheel speeds (the analytic ones).
    pub fn wheel_slip(&self, p: &VehicleParams, v_min_m_s: f64) -> Option<[f64; 4]> {
        let w = self.wheel_speed_rad_s?;
        let mut s = [0.0; 4];
        for (i, id) in WheelId::ALL.iter().enumerate() {
            let (_, yi) = p.wheel_xy_m(*id);
            let vix = self.vx_m_s - self.omega_rad_s * yi;
            let rw = p.r() * w[i];
            s[i] = (rw - vix) / rw.abs().max(vix.abs()).max(v_min_m_s);
        }
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_velocity_is_the_derivative_of_the_output_point() {
        // A pure rotation with sideslip: ζ(t) along θ(t) = θ0 + ω t, with the CoM moving at
        // body speed (v_x, v_y). Central difference at h = 1e-6 s: error O(h²) ~ 1e-12.
        let t = PlantTruth {
            x_m: 0.3,
            y_m: -0.2,
            theta_rad: 0.7,
            vx_m_s: 0.4,
            vy_m_s: -0.05,
            omega_rad_s: 0.9,
            ..Default::default()
        };
        let d0 = 0.06;
        let h = 1e-6;
        let at = |dt: f64| {
            let qd = t.q_dot();
            output_point(
                t.x_m + qd[0] * dt,
                t.y_m + qd[1] * dt,
                t.theta_rad + qd[2] * dt,
                d0,
            )
        };
        let (a, b) = (at(h), at(-h));
        let v = t.output_velocity(d0);
        for j in 0..2 {
            assert!(((a[j] - b[j]) / (2.0 * h) - v[j]).abs() < 1e-8);
        }
    }

    #[test]
    fn x_icr_is_none_below_the_rate_floor() {
        let x = x_icr_m(-0.01, 0.2, 0.05).expect("turning");
        assert!((x - 0.05).abs() < 1e-15, "{x}");
        assert_eq!(x_icr_m(-0.01, 0.01, 0.05), None);
        assert_eq!(x_icr_m(f64::NAN, 0.2, 0.05), None);
    }
}
