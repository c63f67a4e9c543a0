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

/// The local ground under the vehicle, seen against gravity (issue 17): the slope of the plane
/// through the wheels' contact points, the direction it rises, and its pitch and roll along the
/// body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTilt {
    /// Angle between the contact plane's normal and the vertical (−g) [rad].
    pub slope_rad: f64,
    /// Rise of the contact plane along the heading [rad] (positive: nose up).
    pub pitch_rad: f64,
    /// Rise of the contact plane to the left of the heading [rad] (positive: left side up).
    pub roll_rad: f64,
    /// Direction of steepest ascent of the contact plane in the world's x-y plane, from +x
    /// counter-clockwise [rad] (0 on a level plane).
    pub uphill_rad: f64,
}

/// The tilt of the plane with upward unit normal `normal` (world frame) against the gravity
/// `gravity_m_s2` (world frame), for a vehicle heading θ in the world's x-y plane.
pub fn ground_tilt(normal: [f64; 3], gravity_m_s2: [f64; 3], theta_rad: f64) -> GroundTilt {
    let gn = (gravity_m_s2[0].powi(2) + gravity_m_s2[1].powi(2) + gravity_m_s2[2].powi(2)).sqrt();
    let up = gravity_m_s2.map(|g| -g / gn);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (s, c) = theta_rad.sin_cos();
    // The body's forward and left directions projected onto the contact plane.
    let on_plane = |d: [f64; 3]| {
        let k = dot(d, normal);
        let v = [
            d[0] - k * normal[0],
            d[1] - k * normal[1],
            d[2] - k * normal[2],
        ];
        let n = dot(v, v).sqrt();
        v.map(|x| x / n)
    };
    let fwd = on_plane([c, s, 0.0]);
    let left = on_plane([-s, c, 0.0]);
    let k = dot(normal, up);
    // The vertical's part along the plane points uphill.
    let rise = [up[0] - k * normal[0], up[1] - k * normal[1]];
    GroundTilt {
        slope_rad: k.clamp(-1.0, 1.0).acos(),
        pitch_rad: dot(fwd, up).clamp(-1.0, 1.0).asin(),
        roll_rad: dot(left, up).clamp(-1.0, 1.0).asin(),
        uphill_rad: if rise[0].hypot(rise[1]) > 1e-12 {
            rise[1].atan2(rise[0])
        } else {
            0.0
        },
    }
}

impl PlantTruth {
    /// The upward unit normal of the plane through the wheels' contact points (world frame):
    /// with four contacts the cross product of the two diagonals, with three the plane through
    /// them; `None` for the analytic plants or with fewer than three wheels touching.
    pub fn contact_plane_normal(&self) -> Option<[f64; 3]> {
        let pts = self.contact_point_m?;
        let touching: Vec<usize> = (0..4)
            .filter(|&k| pts[k].iter().all(|v| v.is_finite()))
            .collect();
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let (u, v) = match touching.as_slice() {
            // FL FR RL RR: the diagonals FL→RR and FR→RL.
            [0, 1, 2, 3] => (sub(pts[3], pts[0]), sub(pts[2], pts[1])),
            [a, b, c] => (sub(pts[*b], pts[*a]), sub(pts[*c], pts[*a])),
            _ => return None,
        };
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len.is_nan() || len <= 1e-12 {
            return None;
        }
        // Upward: positive z in the world (the ground plane's frame).
        let sign = if n[2] < 0.0 { -1.0 } else { 1.0 };
        Some(n.map(|x| sign * x / len))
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

    #[test]
    fn ground_tilt_of_contact_points_on_a_tilted_plane() {
        // Contact points on the plane z = x tan 10° (rising along +x), a vehicle heading +x,
        // under vertical gravity: slope 10°, pitch +10°, roll 0; heading +y: roll −10°.
        let a = 10f64.to_radians();
        let z = |x: f64| x * a.tan();
        let pts = [
            [0.13, 0.2, z(0.13)],
            [0.13, -0.2, z(0.13)],
            [-0.13, 0.2, z(-0.13)],
            [-0.13, -0.2, z(-0.13)],
        ];
        let t = PlantTruth {
            contact_point_m: Some(pts),
            ..PlantTruth::default()
        };
        let n = t.contact_plane_normal().expect("four contacts");
        let g = [0.0, 0.0, -9.81];
        let along = ground_tilt(n, g, 0.0);
        assert!((along.slope_rad - a).abs() < 1e-12, "{along:?}");
        assert!((along.pitch_rad - a).abs() < 1e-12, "{along:?}");
        assert!(along.roll_rad.abs() < 1e-12, "{along:?}");
        assert!(along.uphill_rad.abs() < 1e-12, "{along:?}");
        let across = ground_tilt(n, g, std::f64::consts::FRAC_PI_2);
        assert!((across.roll_rad + a).abs() < 1e-12, "{across:?}");
        assert!(across.pitch_rad.abs() < 1e-12, "{across:?}");
        // The direction of ascent is the ground's, whatever the heading.
        assert_eq!(across.uphill_rad, along.uphill_rad);
        // Three wheels touching give the same plane; two give none.
        let mut three = pts;
        three[1] = [f64::NAN; 3];
        let t3 = PlantTruth {
            contact_point_m: Some(three),
            ..PlantTruth::default()
        };
        let n3 = t3.contact_plane_normal().expect("three contacts");
        assert!((0..3).all(|k| (n3[k] - n[k]).abs() < 1e-12));
        three[2] = [f64::NAN; 3];
        let t2 = PlantTruth {
            contact_point_m: Some(three),
            ..PlantTruth::default()
        };
        assert!(t2.contact_plane_normal().is_none());
        // A level plane under gravity tilted by a 5° slope frame: the ground is 5° off.
        let s = crate::Slope::new(5f64.to_radians(), 0.0).expect("5° slope");
        let level = ground_tilt([0.0, 0.0, 1.0], s.gravity_m_s2(), 0.0);
        assert!((level.slope_rad - 5f64.to_radians()).abs() < 1e-12);
        assert!(
            (level.pitch_rad - 5f64.to_radians()).abs() < 1e-12,
            "{level:?}"
        );
    }
}
