//! Resistive forces of the Caracciolo model (spec sec. 2), in the body frame, on static loads.
//!
//! The four wheels sit at (l_f, ±c) and (−l_r, ±c), so the two wheels of a side share their
//! longitudinal contact speed v_ix = v_x − ω y_i and the two wheels of an axle share their
//! lateral one v_iy = v_y + ω x_i: the eight regularised signs of the per-wheel sums take only
//! four distinct values. [`ResistanceModel`] evaluates those four, with the loads summed per
//! side and per axle once, when it is built (the analytic plants call it 15-30 times per
//! control sample; see `docs/performance.md`).

use skidlab_core::{TerrainParams, VehicleParams, sgn_reg};

/// Body-frame resistance: the Q of spec sec. 2 before rotation to the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resistance {
    /// F_rx = Σ f_r N_i sgn(v_ix) [N].
    pub f_rx_n: f64,
    /// F_ry = Σ μ N_i sgn(v_iy) [N].
    pub f_ry_n: f64,
    /// M_r = Σ (x_i μ N_i sgn(v_iy) − y_i f_r N_i sgn(v_ix)) [N m].
    pub m_r_nm: f64,
}

/// The resistance of spec sec. 2 with its constant factors evaluated once: μ N summed per axle,
/// f_r N summed per side, the wheel coordinates and ε.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResistanceModel {
    /// μ (N_FL + N_FR) [N].
    mu_n_front: f64,
    /// μ (N_RL + N_RR) [N].
    mu_n_rear: f64,
    /// f_r (N_FL + N_RL) [N].
    fr_n_left: f64,
    /// f_r (N_FR + N_RR) [N].
    fr_n_right: f64,
    /// x of the front axle, l_f [m].
    x_front_m: f64,
    /// x of the rear axle, −l_r [m].
    x_rear_m: f64,
    /// y of the left side, c [m].
    y_left_m: f64,
    /// ε of the regularised sign [m/s].
    eps_m_s: f64,
}

impl ResistanceModel {
    /// The constant factors for a vehicle on a terrain (static loads of spec sec. 1; on a
    /// slope, carried on cos α: spec sec. 2b).
    pub fn new(p: &VehicleParams, t: &TerrainParams) -> Self {
        Self::with_loads(p, t, p.static_loads_n().map(|n| n * t.slope.normal_scale()))
    }

    /// The constant factors at heading θ: the wheel loads of the slope model with its
    /// quasi-static load transfer ([`skidlab_core::Slope::wheel_loads_n`]; the same as
    /// [`ResistanceModel::new`] when the slope has no CoM height or is level).
    pub fn at_heading(p: &VehicleParams, t: &TerrainParams, theta_rad: f64) -> Self {
        Self::with_loads(p, t, t.slope.wheel_loads_n(p, theta_rad))
    }

    /// The constant factors for given wheel loads N_FL, N_FR, N_RL, N_RR [N].
    pub fn with_loads(p: &VehicleParams, t: &TerrainParams, loads_n: [f64; 4]) -> Self {
        // WheelId::ALL order: FL, FR, RL, RR.
        let [n_fl, n_fr, n_rl, n_rr] = loads_n;
        Self {
            mu_n_front: t.mu * (n_fl + n_fr),
            mu_n_rear: t.mu * (n_rl + n_rr),
            fr_n_left: t.f_r * (n_fl + n_rl),
            fr_n_right: t.f_r * (n_fr + n_rr),
            x_front_m: p.l_f(),
            x_rear_m: -p.l_r(),
            y_left_m: p.c(),
            eps_m_s: t.eps_sgn_m_s,
        }
    }

    /// Resistance at body velocities (v_x, v_y, ω).
    #[inline]
    pub fn at(&self, vx_m_s: f64, vy_m_s: f64, omega_rad_s: f64) -> Resistance {
        // Contact speeds: longitudinal of the left and right sides, lateral of the front and
        // rear axles.
        let v = [
            vx_m_s - omega_rad_s * self.y_left_m,
            vx_m_s + omega_rad_s * self.y_left_m,
            vy_m_s + omega_rad_s * self.x_front_m,
            vy_m_s + omega_rad_s * self.x_rear_m,
        ];
        let [s_left, s_right, s_front, s_rear] = sgn_reg4(v, self.eps_m_s);
        let fx_left = self.fr_n_left * s_left;
        let fx_right = self.fr_n_right * s_right;
        let fy_front = self.mu_n_front * s_front;
        let fy_rear = self.mu_n_rear * s_rear;
        Resistance {
            f_rx_n: fx_left + fx_right,
            f_ry_n: fy_front + fy_rear,
            m_r_nm: self.x_front_m * fy_front + self.x_rear_m * fy_rear
                - self.y_left_m * (fx_left - fx_right),
        }
    }
}

impl ResistanceModel {
    /// Jacobian ∂(F_rx, F_ry, M_r)/∂(v_x, v_y, ω) at body velocities (v_x, v_y, ω): the stiff
    /// part of both analytic models, for the Rosenbrock integrator. Each group k (left, right,
    /// front, rear) contributes g_k b_k a_kᵀ, with a_k the contact speed's gradient, b_k the
    /// force direction, and g_k = d/dv [v / sqrt(v² + ε²)] = ε² / (v² + ε²)^{3/2}.
    pub fn jacobian(&self, vx_m_s: f64, vy_m_s: f64, omega_rad_s: f64) -> nalgebra::Matrix3<f64> {
        let c = self.y_left_m;
        let a = [
            [1.0, 0.0, -c],
            [1.0, 0.0, c],
            [0.0, 1.0, self.x_front_m],
            [0.0, 1.0, self.x_rear_m],
        ];
        let b = [
            [self.fr_n_left, 0.0, -c * self.fr_n_left],
            [self.fr_n_right, 0.0, c * self.fr_n_right],
            [0.0, self.mu_n_front, self.x_front_m * self.mu_n_front],
            [0.0, self.mu_n_rear, self.x_rear_m * self.mu_n_rear],
        ];
        let e2 = self.eps_m_s * self.eps_m_s;
        let mut j = nalgebra::Matrix3::zeros();
        for k in 0..4 {
            let v = a[k][0] * vx_m_s + a[k][1] * vy_m_s + a[k][2] * omega_rad_s;
            let g = if self.eps_m_s > 0.0 {
                let q = v * v + e2;
                e2 / (q * q.sqrt())
            } else {
                0.0
            };
            for r in 0..3 {
                for col in 0..3 {
                    j[(r, col)] += g * b[k][r] * a[k][col];
                }
            }
        }
        j
    }
}

/// Four regularised signs at once (written so that the compiler can pair the square roots
/// and divisions in vector registers).
#[inline]
fn sgn_reg4(v: [f64; 4], eps_m_s: f64) -> [f64; 4] {
    if eps_m_s <= 0.0 {
        return v.map(|vi| sgn_reg(vi, 0.0));
    }
    let e2 = eps_m_s * eps_m_s;
    let mut out = [0.0; 4];
    for k in 0..4 {
        out[k] = v[k] / (v[k] * v[k] + e2).sqrt();
    }
    out
}

/// Resistance at body velocities (v_x, v_y, ω) with static loads and sgn regularised by the
/// terrain's ε (spec sec. 2). v_ix = v_x − ω y_i, v_iy = v_y + ω x_i. Builds a
/// [`ResistanceModel`] per call; hot loops keep one.
pub fn resistance(
    p: &VehicleParams,
    t: &TerrainParams,
    vx_m_s: f64,
    vy_m_s: f64,
    omega_rad_s: f64,
) -> Resistance {
    ResistanceModel::new(p, t).at(vx_m_s, vy_m_s, omega_rad_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use skidlab_core::WheelId;

    /// The per-wheel sums of spec sec. 2 written out literally, wheel by wheel.
    fn per_wheel(p: &VehicleParams, t: &TerrainParams, vx: f64, vy: f64, w: f64) -> Resistance {
        let mut r = Resistance {
            f_rx_n: 0.0,
            f_ry_n: 0.0,
            m_r_nm: 0.0,
        };
        for (id, n) in WheelId::ALL.iter().zip(p.static_loads_n()) {
            let n = n * t.slope.normal_scale();
            let (xi, yi) = p.wheel_xy_m(*id);
            let sx = sgn_reg(vx - w * yi, t.eps_sgn_m_s);
            let sy = sgn_reg(vy + w * xi, t.eps_sgn_m_s);
            r.f_rx_n += t.f_r * n * sx;
            r.f_ry_n += t.mu * n * sy;
            r.m_r_nm += xi * t.mu * n * sy - yi * t.f_r * n * sx;
        }
        r
    }

    proptest! {
        /// The analytic Jacobian against central differences (h = 1e-7 m/s, well inside the
        /// ε ≥ 1e-3 m/s over which the signs bend): agreement to 1e-5 of its largest entry.
        #[test]
        fn jacobian_matches_central_differences(
            vx in -1.0f64..1.0, vy in -0.05f64..0.05, w in -1.0f64..1.0,
            eps in 1e-3f64..1e-1,
        ) {
            let p = VehicleParams::new(13.0, 0.39475, 0.12, 0.14, 0.2, 0.11).expect("valid");
            let t = TerrainParams::new(0.8, 0.015, eps).expect("valid");
            let m = ResistanceModel::new(&p, &t);
            let j = m.jacobian(vx, vy, w);
            let h = 1e-7;
            let f = |v: [f64; 3]| {
                let r = m.at(v[0], v[1], v[2]);
                [r.f_rx_n, r.f_ry_n, r.m_r_nm]
            };
            let scale = j.amax().max(1.0);
            for col in 0..3 {
                let mut up = [vx, vy, w];
                let mut dn = up;
                up[col] += h;
                dn[col] -= h;
                let (fu, fd) = (f(up), f(dn));
                for row in 0..3 {
                    let fd_j = (fu[row] - fd[row]) / (2.0 * h);
                    prop_assert!((j[(row, col)] - fd_j).abs() < 1e-5 * scale,
                        "J[{row},{col}] = {} vs {fd_j}", j[(row, col)]);
                }
            }
        }

        /// Grouping the wheels by side and axle changes only the order of the sums: agreement
        /// to a few ulps of the largest term (μ m g, up to 590 N here).
        #[test]
        fn grouped_equals_per_wheel_sum(
            vx in -2.0f64..2.0, vy in -0.5f64..0.5, w in -3.0f64..3.0,
            mu in 0.05f64..1.2, eps in 1e-4f64..1e-1,
            husky in any::<bool>(),
        ) {
            let p = if husky {
                VehicleParams::new(50.0, 4.2671, 0.2307, 0.2813, 0.2775, 0.165).expect("valid")
            } else {
                VehicleParams::new(13.0, 0.39475, 0.12, 0.14, 0.2, 0.11).expect("valid")
            };
            let t = TerrainParams::new(mu, 0.015, eps).expect("valid");
            let a = resistance(&p, &t, vx, vy, w);
            let b = per_wheel(&p, &t, vx, vy, w);
            let tol = 1e-12 * p.m() * 9.81 * (1.0 + mu);
            prop_assert!((a.f_rx_n - b.f_rx_n).abs() < tol, "{a:?} {b:?}");
            prop_assert!((a.f_ry_n - b.f_ry_n).abs() < tol, "{a:?} {b:?}");
            prop_assert!((a.m_r_nm - b.m_r_nm).abs() < tol, "{a:?} {b:?}");
        }
    }
}
