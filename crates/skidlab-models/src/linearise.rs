//! Output, dynamic extension and linearisation terms (spec sec. 4):
//! ζ''' = α(θ, η) v + β(θ, η, ξ) for the output point D = (X + d0 cos θ, Y + d0 sin θ).

use nalgebra::{Matrix2, Vector2};

pub use skidlab_core::kinematics::output_point;

/// Decoupling matrix α = [[cos θ, (η1/d0) sin θ], [sin θ, −(η1/d0) cos θ]], det α = −η1/d0.
pub fn alpha(theta_rad: f64, eta1_m_s: f64, d0_m: f64) -> Matrix2<f64> {
    let (s, c) = theta_rad.sin_cos();
    let k = eta1_m_s / d0_m;
    Matrix2::new(c, k * s, s, -k * c)
}

/// β = −(η1 η2² / d0²) e1 − (2 ξ η2 / d0) e2 (spec sec. 4; the paper's eq. 24 has the d0 powers
/// and the factor 2 on the wrong terms).
pub fn beta(theta_rad: f64, eta1_m_s: f64, eta2_m_s: f64, xi_m_s2: f64, d0_m: f64) -> Vector2<f64> {
    let (s, c) = theta_rad.sin_cos();
    let a = -eta1_m_s * eta2_m_s * eta2_m_s / (d0_m * d0_m);
    let b = -2.0 * xi_m_s2 * eta2_m_s / d0_m;
    Vector2::new(a * c - b * s, a * s + b * c)
}

/// Regularised α⁻¹ (r − β): v1 = e1·w, v2 = −(d0/η̄1) e2·w with w = r − β and η̄1 = η1 pushed
/// away from zero to at least `eta1_min_m_s` in magnitude (sign kept, η1 = 0 counts as
/// forward). Exact wherever |η1| ≥ `eta1_min_m_s`; never NaN for finite inputs.
pub fn alpha_inv_apply(
    theta_rad: f64,
    eta1_m_s: f64,
    d0_m: f64,
    eta1_min_m_s: f64,
    w: Vector2<f64>,
) -> Vector2<f64> {
    let (s, c) = theta_rad.sin_cos();
    let e1w = c * w[0] + s * w[1];
    let e2w = -s * w[0] + c * w[1];
    let eta_bar = regularise_eta1(eta1_m_s, eta1_min_m_s);
    Vector2::new(e1w, -d0_m / eta_bar * e2w)
}

/// η1 kept at least `eta1_min_m_s` away from zero, sign kept (0 and NaN count as forward).
pub fn regularise_eta1(eta1_m_s: f64, eta1_min_m_s: f64) -> f64 {
    if eta1_m_s < 0.0 {
        eta1_m_s.min(-eta1_min_m_s)
    } else if eta1_m_s >= 0.0 {
        eta1_m_s.max(eta1_min_m_s)
    } else {
        eta1_min_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reduced::{ReducedModel, ReducedState, torque_law};
    use skidlab_core::TerrainParams;

    #[test]
    fn alpha_inverse_is_exact_away_from_zero() {
        let a = alpha(0.7, 0.4, 0.06);
        assert!((a.determinant() + 0.4 / 0.06).abs() < 1e-12);
        let w = Vector2::new(0.3, -1.2);
        let v = alpha_inv_apply(0.7, 0.4, 0.06, 0.1, w);
        assert!((a * v - w).norm() < 1e-12);
        let v0 = alpha_inv_apply(0.7, 0.0, 0.06, 0.1, w);
        assert!(v0.iter().all(|x| x.is_finite()));
    }

    /// ζ''' = α v + β by finite differences along trajectories of the reduced model driven
    /// through the torque law with the dynamic extension u1 = ξ, ξ̇ = v1, u2 = v2.
    #[test]
    fn alpha_beta_match_finite_differences() {
        let p = crate::test_params();
        let terr = TerrainParams::new(0.6, 0.02, 1e-2).expect("valid");
        let d0 = 0.06;
        let m = ReducedModel {
            params: p,
            terrain: terr,
            d0_m: d0,
        };
        let v = Vector2::new(0.4, -0.7);
        // Augmented state: reduced state + ξ.
        let f = |x: &nalgebra::SVector<f64, 6>| {
            let tau = torque_law(&p, &terr, d0, [x[3], x[4]], [x[5], v[1]]);
            let r = ReducedState::from([x[0], x[1], x[2], x[3], x[4]]);
            let d = m.deriv(&r, &tau);
            nalgebra::SVector::<f64, 6>::from([d[0], d[1], d[2], d[3], d[4], v[0]])
        };
        for start in [[0.5, 0.1, 0.3], [0.3, -0.2, -0.4], [-0.6, 0.05, 0.8]] {
            // start = (η1, η2, ξ)
            let x0 =
                nalgebra::SVector::<f64, 6>::from([0.0, 0.0, 0.2, start[0], start[1], start[2]]);
            let h = 1e-3;
            let mut traj = vec![x0];
            let mut x = x0;
            for _ in 0..4 {
                x = crate::integrate::rk4_step(
                    &|_t, s: &nalgebra::SVector<f64, 6>| f(s),
                    0.0,
                    &x,
                    h,
                );
                traj.push(x);
            }
            let z: Vec<[f64; 2]> = traj
                .iter()
                .map(|s| output_point(s[0], s[1], s[2], d0))
                .collect();
            let c = &traj[2];
            for j in 0..2 {
                // Central third difference at the middle point, O(h²).
                let fd = (z[4][j] - 2.0 * z[3][j] + 2.0 * z[1][j] - z[0][j]) / (2.0 * h * h * h);
                let model = (alpha(c[2], c[3], d0) * v + beta(c[2], c[3], c[4], c[5], d0))[j];
                // O(h²) truncation with h = 1 ms on jerks of order 1 m/s³: about 1e-5; the
                // paper's printed β differs by O(0.1) here.
                assert!((fd - model).abs() < 1e-4, "axis {j}: fd {fd} vs {model}");
            }
        }
    }
}
