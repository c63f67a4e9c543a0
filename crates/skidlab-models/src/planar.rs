//! Planar dynamic model of Caracciolo et al. (1999), spec sec. 2: M q̈ + Q(q̇, θ) = B(θ) τ with
//! regularised Coulomb friction on static loads and no constraint: the lateral motion and the
//! ICR come out of the friction terms.

use nalgebra::SVector;
use skidlab_core::{Plant, PlantError, PlantTruth, TerrainParams, VehicleParams, WheelTorques};

use crate::heading::HeadingRef;
use crate::integrate::{AnalyticState, Integrator, PlantKernel};
use crate::resist::{ResistanceModel, resistance};

/// State of the planar model: q = (X, Y, θ) and q̇ = (Ẋ, Ẏ, θ̇), world frame [m, rad, m/s, rad/s].
pub type PlanarState = SVector<f64, 6>;

/// The planar model: immutable parameters only; the state is passed in (model/data split).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarModel {
    /// Vehicle parameters (from the URDF).
    pub params: VehicleParams,
    /// Terrain parameters (μ, f_r, ε).
    pub terrain: TerrainParams,
}

impl PlanarModel {
    /// Body velocities (v_x, v_y, ω) of a state.
    pub fn body_velocity(x: &PlanarState) -> (f64, f64, f64) {
        let (s, c) = x[2].sin_cos();
        (c * x[3] + s * x[4], -s * x[3] + c * x[4], x[5])
    }

    /// World-frame Q(q̇, θ) of spec sec. 2 [N, N, N m].
    pub fn q_resist(&self, x: &PlanarState) -> [f64; 3] {
        let (vx, vy, w) = Self::body_velocity(x);
        let r = if self.has_load_transfer() {
            ResistanceModel::at_heading(&self.params, &self.terrain, x[2]).at(vx, vy, w)
        } else {
            resistance(&self.params, &self.terrain, vx, vy, w)
        };
        let (s, c) = x[2].sin_cos();
        [
            r.f_rx_n * c - r.f_ry_n * s,
            r.f_rx_n * s + r.f_ry_n * c,
            r.m_r_nm,
        ]
    }

    /// World-frame B(θ) τ of spec sec. 2 [N, N, N m].
    pub fn b_tau(&self, theta_rad: f64, tau: &WheelTorques) -> [f64; 3] {
        let p = &self.params;
        let (s, c) = theta_rad.sin_cos();
        let sum = (tau.tau_l_nm + tau.tau_r_nm) / p.r();
        [
            c * sum,
            s * sum,
            p.c() * (tau.tau_r_nm - tau.tau_l_nm) / p.r(),
        ]
    }

    /// True when the loads depend on the heading: a slope with a CoM height (spec sec. 2b).
    pub fn has_load_transfer(&self) -> bool {
        let sl = &self.terrain.slope;
        !sl.is_flat() && sl.com_height_m > 0.0
    }

    /// The wheel loads the model carries at heading θ [N] (FL, FR, RL, RR): static, on
    /// cos α, with the quasi-static load transfer of a slope (spec sec. 2b).
    pub fn wheel_loads_n(&self, theta_rad: f64) -> [f64; 4] {
        self.terrain.slope.wheel_loads_n(&self.params, theta_rad)
    }

    /// The in-plane part of gravity m g_plane [N, N, 0] (zero on level ground; spec sec. 2b).
    pub fn gravity_n(&self) -> [f64; 3] {
        let g = self.terrain.slope.gravity_m_s2();
        [self.params.m() * g[0], self.params.m() * g[1], 0.0]
    }

    /// State derivative: q̈ = M⁻¹ (B τ − Q + m g_plane).
    pub fn deriv(&self, x: &PlanarState, tau: &WheelTorques) -> PlanarState {
        PlanarKernel::new(self).deriv(x, tau, &HeadingRef::new(x[2]))
    }

    /// Kinetic energy ½ m (Ẋ² + Ẏ²) + ½ I θ̇² [J].
    pub fn kinetic_energy_j(&self, x: &PlanarState) -> f64 {
        0.5 * self.params.m() * (x[3] * x[3] + x[4] * x[4]) + 0.5 * self.params.i() * x[5] * x[5]
    }

    /// Input power q̇ᵀ B τ [W].
    pub fn input_power_w(&self, x: &PlanarState, tau: &WheelTorques) -> f64 {
        let b = self.b_tau(x[2], tau);
        x[3] * b[0] + x[4] * b[1] + x[5] * b[2]
    }

    /// Friction power q̇ᵀ Q [W]; never negative (friction never adds energy).
    pub fn friction_power_w(&self, x: &PlanarState) -> f64 {
        let q = self.q_resist(x);
        x[3] * q[0] + x[4] * q[1] + x[5] * q[2]
    }
}

/// The planar model's right-hand side with its constant factors evaluated once (the
/// resistance's loads, 1/m, 1/I, 1/R): no division outside the regularised signs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarKernel {
    res: ResistanceModel,
    /// With a load transfer (spec sec. 2b) the loads depend on θ: the model to rebuild the
    /// resistance from at each evaluation; `None` on level ground or without a CoM height.
    transfer: Option<PlanarModel>,
    /// In-plane gravity acceleration (x, y) [m/s²]; zero on level ground.
    g_plane: [f64; 2],
    inv_m: f64,
    inv_i: f64,
    inv_r: f64,
    c_m: f64,
}

impl PlanarKernel {
    /// The kernel of a model.
    pub fn new(model: &PlanarModel) -> Self {
        let p = &model.params;
        let g = model.terrain.slope.gravity_m_s2();
        Self {
            res: ResistanceModel::new(p, &model.terrain),
            transfer: model.has_load_transfer().then_some(*model),
            g_plane: [g[0], g[1]],
            inv_m: 1.0 / p.m(),
            inv_i: 1.0 / p.i(),
            inv_r: 1.0 / p.r(),
            c_m: p.c(),
        }
    }

    /// The resistance's factors at heading θ: fixed, or rebuilt from the transferred loads.
    #[inline]
    fn res_at(&self, theta_rad: f64) -> ResistanceModel {
        match &self.transfer {
            None => self.res,
            Some(m) => ResistanceModel::at_heading(&m.params, &m.terrain, theta_rad),
        }
    }
}

impl PlantKernel<6> for PlanarKernel {
    /// The Rosenbrock solve (I − γh J) k = r of [`crate::Integrator::Ros2`] at state x, with J
    /// the friction's part of ∂q̈/∂q̇: −M⁻¹ R(θ) ∂(F_rx, F_ry, M_r)/∂(v_x, v_y, ω) R(θ)ᵀ (the
    /// stiff block; the pose rows are left to the method's explicit part).
    fn w_solver(
        &self,
        x: &PlanarState,
        gamma_h: f64,
    ) -> impl Fn(&PlanarState) -> PlanarState + use<> {
        let (s, c) = x[2].sin_cos();
        let rot = nalgebra::Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let vb = rot.transpose() * nalgebra::Vector3::new(x[3], x[4], x[5]);
        let jr = self.res_at(x[2]).jacobian(vb[0], vb[1], vb[2]);
        let minv = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
            self.inv_m, self.inv_m, self.inv_i,
        ));
        // W = I − γh J = I + γh M⁻¹ R Jr Rᵀ.
        let w = nalgebra::Matrix3::identity() + minv * rot * jr * rot.transpose() * gamma_h;
        let inv = w.try_inverse().unwrap_or_else(nalgebra::Matrix3::identity);
        move |r: &PlanarState| {
            let kv = inv * nalgebra::Vector3::new(r[3], r[4], r[5]);
            PlanarState::from([r[0], r[1], r[2], kv[0], kv[1], kv[2]])
        }
    }

    /// q̈ = M⁻¹ (B τ − Q) of spec sec. 2; sin/cos from a nearby heading.
    #[inline]
    fn deriv(&self, x: &PlanarState, tau: &WheelTorques, heading: &HeadingRef) -> PlanarState {
        let (s, c) = heading.sin_cos(x[2]);
        // Body velocities, resistance in the body frame, rotated back: Q of spec sec. 2.
        let vx = c * x[3] + s * x[4];
        let vy = -s * x[3] + c * x[4];
        let r = self.res_at(x[2]).at(vx, vy, x[5]);
        let q = [
            r.f_rx_n * c - r.f_ry_n * s,
            r.f_rx_n * s + r.f_ry_n * c,
            r.m_r_nm,
        ];
        // B τ of spec sec. 2.
        let sum = (tau.tau_l_nm + tau.tau_r_nm) * self.inv_r;
        let b = [
            c * sum,
            s * sum,
            self.c_m * (tau.tau_r_nm - tau.tau_l_nm) * self.inv_r,
        ];
        PlanarState::from([
            x[3],
            x[4],
            x[5],
            (b[0] - q[0]) * self.inv_m + self.g_plane[0],
            (b[1] - q[1]) * self.inv_m + self.g_plane[1],
            (b[2] - q[2]) * self.inv_i,
        ])
    }
}

/// The planar model as a plant block (name `planar`).
#[derive(Debug, Clone)]
pub struct PlanarPlant {
    model: PlanarModel,
    run: AnalyticState<6>,
}

impl PlanarPlant {
    /// A plant at pose (x, y, θ) at rest.
    pub fn new(model: PlanarModel, integrator: Integrator, pose: [f64; 3]) -> Self {
        let mut state = PlanarState::zeros();
        state[0] = pose[0];
        state[1] = pose[1];
        state[2] = pose[2];
        Self {
            model,
            run: AnalyticState::new(integrator, state, 0.0),
        }
    }

    /// A plant started from a given truth (pose and body velocities), e.g. a physics snapshot.
    pub fn from_truth(model: PlanarModel, integrator: Integrator, t: &PlantTruth) -> Self {
        let qd = t.q_dot();
        let state = PlanarState::from([t.x_m, t.y_m, t.theta_rad, qd[0], qd[1], qd[2]]);
        Self {
            model,
            run: AnalyticState::new(integrator, state, t.t_s),
        }
    }

    /// The model.
    pub fn model(&self) -> &PlanarModel {
        &self.model
    }

    /// The raw state.
    pub fn state(&self) -> &PlanarState {
        &self.run.state
    }
}

impl Plant for PlanarPlant {
    fn name(&self) -> &str {
        "planar"
    }

    fn truth(&self) -> PlantTruth {
        let (vx, vy, w) = PlanarModel::body_velocity(&self.run.state);
        PlantTruth {
            t_s: self.run.t_s,
            x_m: self.run.state[0],
            y_m: self.run.state[1],
            theta_rad: self.run.state[2],
            vx_m_s: vx,
            vy_m_s: vy,
            omega_rad_s: w,
            ..PlantTruth::default()
        }
    }

    fn advance(&mut self, tau: &WheelTorques, dt_s: f64) -> Result<(), PlantError> {
        let kernel = PlanarKernel::new(&self.model);
        self.run.advance("planar", &kernel, tau, dt_s)?;
        crate::integrate::check_contact_speed("planar", &self.truth(), self.model.params.c())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_params as p3at;

    /// On a slope (spec sec. 2b), at rest with zero torque (the regularised signs are 0 at
    /// zero speed), q̈ is the in-plane gravity −g sin α (cos ψ, sin ψ) exactly, and level
    /// ground gives zero; a moving vehicle's friction is carried on cos α of the static loads.
    #[test]
    fn slope_adds_in_plane_gravity_and_carries_loads_on_cos_alpha() {
        let flat = PlanarModel {
            params: p3at(),
            terrain: TerrainParams::new(0.8, 0.015, 1e-3).expect("valid"),
        };
        let slope = skidlab_core::Slope::new(10f64.to_radians(), 90f64.to_radians()).expect("ok");
        let tilted = PlanarModel {
            terrain: flat.terrain.with_slope(slope),
            ..flat
        };
        let rest = PlanarState::from([0.0, 0.0, 0.3, 0.0, 0.0, 0.0]);
        let zero = WheelTorques::default();
        let a = tilted.deriv(&rest, &zero);
        let g = skidlab_core::GRAVITY_M_S2 * 10f64.to_radians().sin();
        assert!(a[3].abs() < 1e-15 && (a[4] + g).abs() < 1e-15, "{a:?}");
        assert_eq!(flat.deriv(&rest, &zero)[4], 0.0);
        // Sliding sideways fast (sgn saturated): the lateral friction is μ N cos α.
        let slide = PlanarState::from([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        let q_flat = flat.q_resist(&slide)[1];
        let q_tilt = tilted.q_resist(&slide)[1];
        assert!((q_tilt / q_flat - 10f64.to_radians().cos()).abs() < 1e-12);
    }

    /// The Rosenbrock solve inverts I − γh J_vv with J_vv = ∂q̈/∂q̇ (the friction's block):
    /// check W k = r against J_vv by central differences of `deriv`, at sliding and at
    /// nearly gripping contact speeds (ε = 1 mm/s, differences of 1e-8 m/s).
    #[test]
    fn w_solver_inverts_the_velocity_block() {
        let model = PlanarModel {
            params: p3at(),
            terrain: TerrainParams::new(0.8, 0.015, 1e-3).expect("valid"),
        };
        let kernel = PlanarKernel::new(&model);
        let tau = WheelTorques::new(1.0, 2.0);
        for x in [
            PlanarState::from([0.3, -0.2, 0.7, 0.3, 0.1, 0.4]),
            PlanarState::from([0.0, 0.0, -2.0, 1e-4, -2e-4, 1e-3]),
        ] {
            let gamma_h = 1.7e-3;
            let solve = kernel.w_solver(&x, gamma_h);
            let r = PlanarState::from([1.0, 2.0, 3.0, 0.5, -0.25, 2.0]);
            let k = solve(&r);
            let d = 1e-8;
            let mut wk = [0.0; 3];
            for row in 0..3 {
                let mut jk = 0.0;
                for col in 0..3 {
                    let (mut up, mut dn) = (x, x);
                    up[3 + col] += d;
                    dn[3 + col] -= d;
                    let j = (model.deriv(&up, &tau)[3 + row] - model.deriv(&dn, &tau)[3 + row])
                        / (2.0 * d);
                    jk += j * k[3 + col];
                }
                wk[row] = k[3 + row] - gamma_h * jk;
            }
            for row in 0..3 {
                assert!(
                    (wk[row] - r[3 + row]).abs() < 1e-5,
                    "row {row}: {wk:?} vs {r:?}"
                );
                assert_eq!(k[row], r[row], "pose rows pass through");
            }
        }
    }

    #[test]
    fn power_balance_holds_along_a_run() {
        let model = PlanarModel {
            params: p3at(),
            terrain: TerrainParams::new(0.5, 0.02, 1e-3).expect("valid"),
        };
        let mut x = PlanarState::from([0.0, 0.0, 0.3, 0.2, -0.05, 0.1]);
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * h;
            let tau = WheelTorques::new(2.0 + (3.0 * t).sin(), 4.0 * (1.0 + t).cos());
            // dE/dt along the exact flow equals input power minus friction power; check it
            // pointwise with a centred difference over one RK4 step.
            let x1 =
                crate::integrate::rk4_step(&|_t, s: &PlanarState| model.deriv(s, &tau), t, &x, h);
            let de = (model.kinetic_energy_j(&x1) - model.kinetic_energy_j(&x)) / h;
            let xm = (x + x1) * 0.5;
            let p = model.input_power_w(&xm, &tau) - model.friction_power_w(&xm);
            let scale = model.input_power_w(&xm, &tau).abs() + model.friction_power_w(&xm) + 1.0;
            worst = worst.max((de - p).abs() / scale);
            assert!(
                model.friction_power_w(&x) >= 0.0,
                "friction added energy at step {k}"
            );
            x = x1;
        }
        // Midpoint rule on a smooth stretch: O(h^2) relative error, far below 1e-3; a sign or
        // factor error in Q or B gives O(1).
        assert!(worst < 1e-3, "worst relative power imbalance {worst}");
    }

    #[test]
    fn slow_steady_turn_settles_to_constant_icr() {
        let model = PlanarModel {
            params: p3at(),
            terrain: TerrainParams::new(1.0, 0.02, 1e-3).expect("valid"),
        };
        let mut plant = PlanarPlant::new(model, Integrator::Rk4 { h_s: 1e-4 }, [0.0, 0.0, 0.0]);
        // Slow steady turn: forward speed held at 0.1 m/s and yaw rate at 0.3 rad/s by two
        // proportional loops on the torque sum and difference (the planar model has no other
        // equilibrium: a constant torque difference above the Coulomb turning resistance spins
        // it up without bound). Coulomb friction is rate independent, so the ICR must settle.
        let mut icr = Vec::new();
        for k in 0..30_000 {
            let t = plant.truth();
            let sum = 40.0 * (0.1 - t.vx_m_s);
            let diff = 8.0 + 40.0 * (0.3 - t.omega_rad_s);
            let tau = WheelTorques::new(0.5 * (sum - diff), 0.5 * (sum + diff));
            plant.advance(&tau, 1e-3).expect("finite");
            if k >= 20_000 && k % 500 == 0 {
                assert!(t.omega_rad_s.abs() > 1e-3, "not turning: {t:?}");
                icr.push(-t.vy_m_s / t.omega_rad_s);
            }
        }
        let mean = icr.iter().sum::<f64>() / icr.len() as f64;
        for v in &icr {
            assert!((v - mean).abs() < 1e-3, "ICR not settled: {icr:?}");
        }
        // Spec sec. 9 item 1: with l_f < l_r the front axle is the more loaded one, and lateral
        // balance on static loads needs it to stop sliding: x_ICR sits just behind l_f = 0.12
        // (the reference measured 0.93-0.96 l_f at ε = 1e-3). Measured here: 0.1144 m = 0.953 l_f.
        eprintln!("x_icr = {mean} m = {} l_f", mean / 0.12);
        assert!(mean > 0.9 * 0.12 && mean < 0.12, "x_ICR {mean}");
    }
}
