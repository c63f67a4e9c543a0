//! Reduced model on the ICR constraint v_y + d0 ω = 0 (spec sec. 3), the model the controller
//! assumes, and the torque law (eq. 19) that makes η̇ = u.

use nalgebra::SVector;
use skidlab_core::{Plant, PlantError, PlantTruth, TerrainParams, VehicleParams, WheelTorques};

use crate::heading::HeadingRef;
use crate::integrate::{AnalyticState, Integrator, PlantKernel};
use crate::resist::{ResistanceModel, resistance};

/// State of the reduced model: (X, Y, θ, η1, η2) [m, m, rad, m/s, m/s], η = (v_x, v_y).
pub type ReducedState = SVector<f64, 5>;

/// The reduced model: parameters and the assumed ICR abscissa d0 [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedModel {
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// Terrain parameters (μ, f_r, ε).
    pub terrain: TerrainParams,
    /// d0: assumed x_ICR and output-point offset [m], 0 < d0 < l_f.
    pub d0_m: f64,
}

impl ReducedModel {
    /// η̇ = (η̇1, η̇2) for torques τ at pseudo-velocities η (spec sec. 3).
    pub fn eta_dot(&self, eta1: f64, eta2: f64, tau: &WheelTorques) -> [f64; 2] {
        ReducedKernel::new(self).eta_dot(eta1, eta2, tau)
    }

    /// State derivative: q̇ = S(θ) η and η̇ from [`ReducedModel::eta_dot`].
    pub fn deriv(&self, x: &ReducedState, tau: &WheelTorques) -> ReducedState {
        ReducedKernel::new(self).deriv(x, tau, &HeadingRef::new(x[2]))
    }
}

/// The reduced model's right-hand side with its constant factors evaluated once: the
/// resistance's loads and the reciprocals of d0, m, R and m + I/d0², so that a derivative
/// evaluation has no division outside the regularised signs (a division's latency is
/// several multiplications', and the sub-steps of a sample evaluate it in sequence).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedKernel {
    res: ResistanceModel,
    /// 1/d0 [1/m].
    inv_d0: f64,
    /// 1/R [1/m].
    inv_r: f64,
    /// m [kg].
    m: f64,
    /// 1/m [1/kg].
    inv_m: f64,
    /// c/(R d0) [-].
    c_over_r_d0: f64,
    /// 1/(m + I/d0²) [1/kg].
    inv_m_eff: f64,
}

impl ReducedKernel {
    /// The kernel of a model.
    pub fn new(model: &ReducedModel) -> Self {
        let p = &model.params;
        let d0 = model.d0_m;
        Self {
            // The reduced model is the controller's: level ground (spec sec. 3).
            res: ResistanceModel::new(p, &model.terrain.flat()),
            inv_d0: 1.0 / d0,
            inv_r: 1.0 / p.r(),
            m: p.m(),
            inv_m: 1.0 / p.m(),
            c_over_r_d0: p.c() / (p.r() * d0),
            inv_m_eff: 1.0 / (p.m() + p.i() / (d0 * d0)),
        }
    }

    /// η̇ of spec sec. 3: m η̇1 = (τ_L + τ_R)/R − m η2²/d0 − F_rx and
    /// (m + I/d0²) η̇2 = c (τ_L − τ_R)/(R d0) + m η1 η2/d0 − F_ry + M_r/d0.
    #[inline]
    pub fn eta_dot(&self, eta1: f64, eta2: f64, tau: &WheelTorques) -> [f64; 2] {
        let res = self.res.at(eta1, eta2, -eta2 * self.inv_d0);
        let e1 = ((tau.tau_l_nm + tau.tau_r_nm) * self.inv_r
            - self.m * eta2 * eta2 * self.inv_d0
            - res.f_rx_n)
            * self.inv_m;
        let e2 = (self.c_over_r_d0 * (tau.tau_l_nm - tau.tau_r_nm)
            + self.m * eta1 * eta2 * self.inv_d0
            - res.f_ry_n
            + res.m_r_nm * self.inv_d0)
            * self.inv_m_eff;
        [e1, e2]
    }
}

impl PlantKernel<5> for ReducedKernel {
    /// The Rosenbrock solve (I − γh J) k = r of [`crate::Integrator::Ros2`] at state x, with J
    /// the friction's part of ∂η̇/∂η (the stiff block; the pose rows and the centripetal
    /// terms are left to the method's explicit part).
    fn w_solver(
        &self,
        x: &ReducedState,
        gamma_h: f64,
    ) -> impl Fn(&ReducedState) -> ReducedState + use<> {
        let (eta1, eta2) = (x[3], x[4]);
        let jr = self.res.jacobian(eta1, eta2, -eta2 * self.inv_d0);
        // ∂(F_rx, F_ry, M_r)/∂(η1, η2) through (v_x, v_y, ω) = (η1, η2, −η2/d0).
        let d = |row: usize| [jr[(row, 0)], jr[(row, 1)] - jr[(row, 2)] * self.inv_d0];
        let (fx, fy, mr) = (d(0), d(1), d(2));
        let j = [
            [-fx[0] * self.inv_m, -fx[1] * self.inv_m],
            [
                (-fy[0] + mr[0] * self.inv_d0) * self.inv_m_eff,
                (-fy[1] + mr[1] * self.inv_d0) * self.inv_m_eff,
            ],
        ];
        let w = [
            [1.0 - gamma_h * j[0][0], -gamma_h * j[0][1]],
            [-gamma_h * j[1][0], 1.0 - gamma_h * j[1][1]],
        ];
        let det = w[0][0] * w[1][1] - w[0][1] * w[1][0];
        // det > 0 for the dissipative friction block (W = I + γh M⁻¹ ∂F/∂η, ∂F/∂η ≥ 0);
        // anything else falls back to the explicit k = r.
        let inv = if det.is_finite() && det > 0.0 {
            let id = 1.0 / det;
            [[w[1][1] * id, -w[0][1] * id], [-w[1][0] * id, w[0][0] * id]]
        } else {
            [[1.0, 0.0], [0.0, 1.0]]
        };
        move |r: &ReducedState| {
            ReducedState::from([
                r[0],
                r[1],
                r[2],
                inv[0][0] * r[3] + inv[0][1] * r[4],
                inv[1][0] * r[3] + inv[1][1] * r[4],
            ])
        }
    }

    /// State derivative: q̇ = S(θ) η with θ̇ = −η2/d0, and η̇; sin/cos from a nearby heading.
    #[inline]
    fn deriv(&self, x: &ReducedState, tau: &WheelTorques, heading: &HeadingRef) -> ReducedState {
        let (s, c) = heading.sin_cos(x[2]);
        let ed = self.eta_dot(x[3], x[4], tau);
        ReducedState::from([
            c * x[3] - s * x[4],
            s * x[3] + c * x[4],
            -x[4] * self.inv_d0,
            ed[0],
            ed[1],
        ])
    }
}

/// Torque law of spec sec. 3 (paper eq. 19): the torques for which the reduced model with the
/// *nominal* parameters gives η̇ = u. `nominal` is the controller's belief of the terrain.
pub fn torque_law(
    p: &VehicleParams,
    nominal: &TerrainParams,
    d0_m: f64,
    eta: [f64; 2],
    u: [f64; 2],
) -> WheelTorques {
    let [eta1, eta2] = eta;
    let res = resistance(p, nominal, eta1, eta2, -eta2 / d0_m);
    let a1 = p.m() * u[0] + p.m() * eta2 * eta2 / d0_m + res.f_rx_n;
    let a2 = (p.m() + p.i() / (d0_m * d0_m)) * u[1] - p.m() * eta1 * eta2 / d0_m + res.f_ry_n
        - res.m_r_nm / d0_m;
    let k = d0_m / p.c();
    WheelTorques::new(0.5 * p.r() * (a1 + k * a2), 0.5 * p.r() * (a1 - k * a2))
}

/// The reduced model as a plant block (name `reduced`).
#[derive(Debug, Clone)]
pub struct ReducedPlant {
    model: ReducedModel,
    run: AnalyticState<5>,
}

impl ReducedPlant {
    /// A plant at pose (x, y, θ) at rest.
    pub fn new(model: ReducedModel, integrator: Integrator, pose: [f64; 3]) -> Self {
        let state = ReducedState::from([pose[0], pose[1], pose[2], 0.0, 0.0]);
        Self {
            model,
            run: AnalyticState::new(integrator, state, 0.0),
        }
    }

    /// A plant started from a truth snapshot: η1 = v_x, and η2 chosen on the constraint from the
    /// measured yaw rate (η2 = −d0 ω), since the reduced model cannot hold an independent v_y.
    pub fn from_truth(model: ReducedModel, integrator: Integrator, t: &PlantTruth) -> Self {
        let state = ReducedState::from([
            t.x_m,
            t.y_m,
            t.theta_rad,
            t.vx_m_s,
            -model.d0_m * t.omega_rad_s,
        ]);
        Self {
            model,
            run: AnalyticState::new(integrator, state, t.t_s),
        }
    }

    /// The model.
    pub fn model(&self) -> &ReducedModel {
        &self.model
    }

    /// The raw state.
    pub fn state(&self) -> &ReducedState {
        &self.run.state
    }
}

impl Plant for ReducedPlant {
    fn name(&self) -> &str {
        "reduced"
    }

    fn truth(&self) -> PlantTruth {
        PlantTruth {
            t_s: self.run.t_s,
            x_m: self.run.state[0],
            y_m: self.run.state[1],
            theta_rad: self.run.state[2],
            vx_m_s: self.run.state[3],
            vy_m_s: self.run.state[4],
            omega_rad_s: -self.run.state[4] / self.model.d0_m,
            ..PlantTruth::default()
        }
    }

    fn advance(&mut self, tau: &WheelTorques, dt_s: f64) -> Result<(), PlantError> {
        let kernel = ReducedKernel::new(&self.model);
        self.run.advance("reduced", &kernel, tau, dt_s)?;
        crate::integrate::check_contact_speed("reduced", &self.truth(), self.model.params.c())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::PlanarModel;
    use crate::test_params as p3at;
    use proptest::prelude::*;

    /// The Rosenbrock solve inverts I − γh J with J the friction's part of ∂η̇/∂η: check
    /// W k = r against ∂η̇/∂η by central differences minus the centripetal terms
    /// (∂/∂η of −η2²/d0 and η1η2 m/(d0 (m + I/d0²))), which the solve leaves out.
    #[test]
    fn w_solver_inverts_the_friction_block() {
        let p = p3at();
        let model = ReducedModel {
            params: p,
            terrain: TerrainParams::new(0.8, 0.015, 1e-3).expect("valid"),
            d0_m: 0.06,
        };
        let kernel = ReducedKernel::new(&model);
        let tau = WheelTorques::new(1.0, 2.0);
        let m_eff = p.m() + p.i() / (0.06 * 0.06);
        for (eta1, eta2) in [(0.4, -0.02), (1e-4, 2e-5)] {
            let x = ReducedState::from([0.1, 0.2, 0.3, eta1, eta2]);
            let gamma_h = 1.7e-3;
            let r = ReducedState::from([1.0, 2.0, 3.0, 0.5, -0.25]);
            let k = kernel.w_solver(&x, gamma_h)(&r);
            let d = 1e-9;
            let jac = |row: usize, col: usize| {
                let (mut up, mut dn) = (x, x);
                up[3 + col] += d;
                dn[3 + col] -= d;
                let fd =
                    (model.deriv(&up, &tau)[3 + row] - model.deriv(&dn, &tau)[3 + row]) / (2.0 * d);
                let centripetal = match (row, col) {
                    (0, 1) => -2.0 * eta2 / 0.06,
                    (1, 0) => p.m() * eta2 / 0.06 / m_eff,
                    (1, 1) => p.m() * eta1 / 0.06 / m_eff,
                    _ => 0.0,
                };
                fd - centripetal
            };
            for row in 0..2 {
                let wk = k[3 + row] - gamma_h * (jac(row, 0) * k[3] + jac(row, 1) * k[4]);
                assert!(
                    (wk - r[3 + row]).abs() < 1e-5,
                    "row {row}: {wk} vs {}",
                    r[3 + row]
                );
            }
            assert_eq!([k[0], k[1], k[2]], [r[0], r[1], r[2]]);
        }
    }

    proptest! {
        /// Reduced model + torque law gives η̇ = u to rounding error (spec sec. 3, eq. 19).
        #[test]
        fn torque_law_gives_eta_dot_equal_u(
            eta1 in -2.0f64..2.0, eta2 in -1.0f64..1.0,
            u1 in -5.0f64..5.0, u2 in -5.0f64..5.0,
            mu in 0.05f64..1.0, d0_frac in 0.1f64..0.9,
        ) {
            let p = p3at();
            let t = TerrainParams::new(mu, 0.02, 1e-3).expect("valid");
            let m = ReducedModel { params: p, terrain: t, d0_m: d0_frac * p.l_f() };
            let tau = torque_law(&p, &t, m.d0_m, [eta1, eta2], [u1, u2]);
            let ed = m.eta_dot(eta1, eta2, &tau);
            let scale = 1.0 + u1.abs() + u2.abs() + mu * 100.0;
            prop_assert!((ed[0] - u1).abs() < 1e-12 * scale, "{} vs {}", ed[0], u1);
            prop_assert!((ed[1] - u2).abs() < 1e-12 * scale, "{} vs {}", ed[1], u2);
        }

        /// The reduced model is the planar model projected on the ICR constraint:
        /// Sᵀ (M q̈ + Q − B τ) = 0 with q̈ = S η̇ + Ṡ η (spec sec. 3, *derived*).
        #[test]
        fn reduced_equals_projected_planar(
            th in -3.0f64..3.0, eta1 in -2.0f64..2.0, eta2 in -1.0f64..1.0,
            tl in -10.0f64..10.0, tr in -10.0f64..10.0,
        ) {
            let p = p3at();
            let terr = TerrainParams::new(0.6, 0.02, 1e-3).expect("valid");
            let d0 = 0.06;
            let red = ReducedModel { params: p, terrain: terr, d0_m: d0 };
            let tau = WheelTorques::new(tl, tr);
            let ed = red.eta_dot(eta1, eta2, &tau);
            let (s, c) = th.sin_cos();
            let thd = -eta2 / d0;
            // q̈ = S η̇ + Ṡ η
            let qdd = [
                c * ed[0] - s * ed[1] + thd * (-s * eta1 - c * eta2),
                s * ed[0] + c * ed[1] + thd * (c * eta1 - s * eta2),
                -ed[1] / d0,
            ];
            let pl = PlanarModel { params: p, terrain: terr };
            let x = crate::planar::PlanarState::from([0.0, 0.0, th,
                c * eta1 - s * eta2, s * eta1 + c * eta2, thd]);
            let q = pl.q_resist(&x);
            let b = pl.b_tau(th, &tau);
            let g = [p.m() * qdd[0] + q[0] - b[0], p.m() * qdd[1] + q[1] - b[1],
                     p.i() * qdd[2] + q[2] - b[2]];
            let r1 = c * g[0] + s * g[1];
            let r2 = -s * g[0] + c * g[1] - g[2] / d0;
            prop_assert!(r1.abs() < 1e-9 && r2.abs() < 1e-9, "{r1} {r2}");
        }
    }
}
