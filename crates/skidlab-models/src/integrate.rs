//! ODE integrators for the analytic plants (issue 2, item 5).
//!
//! - [`Integrator::Ode3`]: fixed-step Bogacki–Shampine 3rd order (Matlab's `ode3`, the paper's
//!   solver), written out here (a few lines).
//! - [`Integrator::Rk4`]: fixed-step classical Runge–Kutta 4.
//! - [`Integrator::Ros2`]: the two-stage Rosenbrock method ROS2 of Verwer et al. (1999),
//!   linearly implicit: L-stable with the exact Jacobian, and of order 2 with *any* Jacobian
//!   (a W-method), so the plants hand it only the stiff block (the friction's dependence on
//!   the velocities) and it takes the 1 ms control sample in one step.
//! - [`Integrator::Adaptive`]: embedded Dormand–Prince 5(4) with error control, from the
//!   `ode_solvers` crate, for the stiff regularised friction when a fixed step is not wanted.
//!
//! Each advances a state over one control sample `dt_s` (the plant is sub-stepped inside the
//! zero-order hold). The fixed-step methods use n = ceil(dt / h) equal sub-steps.

use nalgebra::SVector;
use ode_solvers::dop_shared::OutputType;
use skidlab_core::{PlantError, WheelTorques};

use crate::heading::HeadingRef;

/// How a plant is integrated over one control sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Bogacki–Shampine 3rd order, fixed sub-step `h_s` [s].
    Ode3 {
        /// Sub-step [s].
        h_s: f64,
    },
    /// Classical RK4, fixed sub-step `h_s` [s].
    Rk4 {
        /// Sub-step [s].
        h_s: f64,
    },
    /// Rosenbrock ROS2 (order 2, L-stable), fixed sub-step `h_s` [s].
    Ros2 {
        /// Sub-step [s].
        h_s: f64,
    },
    /// Dormand–Prince 5(4) with relative/absolute tolerances and a largest step [s].
    Adaptive {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step [s].
        h_max_s: f64,
    },
}

/// Integrator failure (adaptive method only).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("adaptive integrator failed at t = {t_s} s: {reason}")]
pub struct IntegratorError {
    /// Time of failure [s].
    pub t_s: f64,
    /// Cause, from `ode_solvers`.
    pub reason: String,
}

impl Integrator {
    /// Short name used in outputs.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Ode3 { .. } => "ode3",
            Integrator::Rk4 { .. } => "rk4",
            Integrator::Ros2 { .. } => "ros2",
            Integrator::Adaptive { .. } => "dopri5",
        }
    }

    /// The fixed-step method of a scenario name (`ode3`, `rk4`, `ros2`) at sub-step `h_s` [s];
    /// `None` for any other name.
    pub fn fixed_step(name: &str, h_s: f64) -> Option<Self> {
        match name.parse().ok()? {
            skidlab_core::IntegratorKind::Dopri5 => None,
            kind => Some(Self::of_kind(kind, h_s, f64::NAN, f64::NAN)),
        }
    }

    /// The integrator of a scenario's `sim.integrator`: the fixed-step methods at sub-step
    /// `h_s` [s], Dormand–Prince with tolerances `rtol`, `atol` and largest step `h_s`.
    pub fn of_kind(kind: skidlab_core::IntegratorKind, h_s: f64, rtol: f64, atol: f64) -> Self {
        use skidlab_core::IntegratorKind as K;
        match kind {
            K::Ode3 => Integrator::Ode3 { h_s },
            K::Rk4 => Integrator::Rk4 { h_s },
            K::Ros2 => Integrator::Ros2 { h_s },
            K::Dopri5 => Integrator::Adaptive {
                rtol,
                atol,
                h_max_s: h_s,
            },
        }
    }

    /// Sub-step [s] of a fixed-step method (`None` for the adaptive one).
    pub fn sub_step_s(&self) -> Option<f64> {
        match *self {
            Integrator::Ode3 { h_s } | Integrator::Rk4 { h_s } | Integrator::Ros2 { h_s } => {
                Some(h_s)
            }
            Integrator::Adaptive { .. } => None,
        }
    }

    /// Right-hand-side evaluations per interval `dt_s` of a fixed-step method: its sub-steps
    /// times its stages (ode3 3, RK4 4, ROS2 2); `None` for the adaptive one.
    pub fn evaluations_per_interval(&self, dt_s: f64) -> Option<usize> {
        let stages = match self {
            Integrator::Ode3 { .. } => 3,
            Integrator::Rk4 { .. } => 4,
            Integrator::Ros2 { .. } => 2,
            Integrator::Adaptive { .. } => return None,
        };
        self.sub_step_s().map(|h| sub_steps(dt_s, h).0 * stages)
    }

    /// Advances x' = f(t, x) from (t0, x0) by `dt_s`.
    pub fn advance<const N: usize, F>(
        &self,
        f: F,
        t0_s: f64,
        x0: SVector<f64, N>,
        dt_s: f64,
    ) -> Result<SVector<f64, N>, IntegratorError>
    where
        F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        match *self {
            Integrator::Ode3 { h_s } => Ok(fixed(f, t0_s, x0, dt_s, h_s, ode3_step)),
            Integrator::Rk4 { h_s } => Ok(fixed(f, t0_s, x0, dt_s, h_s, rk4_step)),
            Integrator::Ros2 { h_s } => {
                let w = |x: &SVector<f64, N>, gamma_h: f64| fd_w_solver(&f, t0_s, x, gamma_h);
                Ok(ros2(&f, &w, t0_s, x0, dt_s, h_s))
            }
            Integrator::Adaptive {
                rtol,
                atol,
                h_max_s,
            } => adaptive(f, t0_s, x0, dt_s, rtol, atol, h_max_s),
        }
    }

    /// [`Integrator::advance`] for a plant that supplies the Rosenbrock method's linear
    /// solve: `w(x, γh)` returns a solver of (I − γh J(x)) k = r for the step starting at x,
    /// with J any approximation of ∂f/∂x (the method keeps order 2 whatever J is; J decides
    /// only the stability). The other methods ignore `w`.
    pub fn advance_with<const N: usize, F, W, S>(
        &self,
        f: F,
        w: W,
        t0_s: f64,
        x0: SVector<f64, N>,
        dt_s: f64,
    ) -> Result<SVector<f64, N>, IntegratorError>
    where
        F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
        W: Fn(&SVector<f64, N>, f64) -> S,
        S: Fn(&SVector<f64, N>) -> SVector<f64, N>,
    {
        match *self {
            Integrator::Ros2 { h_s } => Ok(ros2(&f, &w, t0_s, x0, dt_s, h_s)),
            _ => self.advance(f, t0_s, x0, dt_s),
        }
    }
}

/// γ of ROS2: 1 + 1/√2 (L-stability).
pub const ROS2_GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// n = ceil(dt/h) sub-steps with a tolerance so that dt = 10 h gives exactly 10.
fn sub_steps(dt: f64, h: f64) -> (usize, f64) {
    let n = ((dt / h) - 1e-9).ceil().max(1.0) as usize;
    (n, dt / n as f64)
}

fn ros2<const N: usize, F, W, S>(
    f: &F,
    w: &W,
    t0: f64,
    x: SVector<f64, N>,
    dt: f64,
    h: f64,
) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    W: Fn(&SVector<f64, N>, f64) -> S,
    S: Fn(&SVector<f64, N>) -> SVector<f64, N>,
{
    let step = |f: &&F, t: f64, x: &SVector<f64, N>, hs: f64| {
        ros2_step(*f, &w(x, ROS2_GAMMA * hs), t, x, hs)
    };
    fixed(f, t0, x, dt, h, step)
}

/// One ROS2 step (Verwer, Spee, Blom, Hundsdorfer 1999; Hundsdorfer & Verwer 2003, IV.5):
/// W k1 = f(t, x), W k2 = f(t + h, x + h k1) − 2 k1, x⁺ = x + h (3/2 k1 + 1/2 k2),
/// with W = I − γ h J and `solve` applying W⁻¹.
pub fn ros2_step<const N: usize, F, S>(
    f: &F,
    solve: &S,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    S: Fn(&SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = solve(&f(t, x));
    let k2 = solve(&(f(t + h, &(x + k1 * h)) - k1 * 2.0));
    x + (k1 * 1.5 + k2 * 0.5) * h
}

/// The generic W solver: J by forward differences, W = I − γh J by LU. For systems without
/// an analytic Jacobian (N + 1 evaluations of f per step); the plants supply their own.
fn fd_w_solver<const N: usize, F>(
    f: &F,
    t: f64,
    x: &SVector<f64, N>,
    gamma_h: f64,
) -> impl Fn(&SVector<f64, N>) -> SVector<f64, N> + use<N, F>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let f0 = f(t, x);
    let mut j = nalgebra::SMatrix::<f64, N, N>::zeros();
    for c in 0..N {
        let d = 1e-7 * (1.0 + x[c].abs());
        let mut xp = *x;
        xp[c] += d;
        j.set_column(c, &((f(t, &xp) - f0) / d));
    }
    let w = nalgebra::SMatrix::<f64, N, N>::identity() - j * gamma_h;
    // A dynamically sized LU (nalgebra's fixed-size one needs a typenum dimension).
    let lu = nalgebra::DMatrix::from_fn(N, N, |r, c| w[(r, c)]).lu();
    move |r: &SVector<f64, N>| {
        lu.solve(&nalgebra::DVector::from_column_slice(r.as_slice()))
            .map(|k| SVector::<f64, N>::from_column_slice(k.as_slice()))
            .unwrap_or(*r)
    }
}

fn fixed<const N: usize, F, S>(
    f: F,
    t0: f64,
    mut x: SVector<f64, N>,
    dt: f64,
    h: f64,
    step: S,
) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    S: Fn(&F, f64, &SVector<f64, N>, f64) -> SVector<f64, N>,
{
    let (n, hs) = sub_steps(dt, h);
    for i in 0..n {
        x = step(&f, t0 + i as f64 * hs, &x, hs);
    }
    x
}

/// One Bogacki–Shampine step (3rd order; the 2nd-order embedded estimate is not used).
pub fn ode3_step<const N: usize, F>(f: &F, t: f64, x: &SVector<f64, N>, h: f64) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = f(t + 0.75 * h, &(x + k2 * (0.75 * h)));
    x + (k1 * (2.0 / 9.0) + k2 * (1.0 / 3.0) + k3 * (4.0 / 9.0)) * h
}

/// One classical RK4 step.
pub fn rk4_step<const N: usize, F>(f: &F, t: f64, x: &SVector<f64, N>, h: f64) -> SVector<f64, N>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

struct Sys<F>(F);

impl<const N: usize, F> ode_solvers::System<f64, SVector<f64, N>> for Sys<F>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    fn system(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
        *dy = (self.0)(t, y);
    }
}

fn adaptive<const N: usize, F>(
    f: F,
    t0: f64,
    x0: SVector<f64, N>,
    dt: f64,
    rtol: f64,
    atol: f64,
    h_max: f64,
) -> Result<SVector<f64, N>, IntegratorError>
where
    F: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let mut solver = ode_solvers::Dopri5::from_param(
        Sys(f),
        t0,
        t0 + dt,
        dt,
        x0,
        rtol,
        atol,
        0.9,
        0.04,
        0.2,
        10.0,
        h_max.min(dt),
        // First trial step: the whole interval (the error control shrinks it where needed).
        // The crate's automatic initial step costs two more evaluations per control sample.
        h_max.min(dt),
        1_000_000,
        u32::MAX,
        OutputType::Sparse,
    );
    solver.integrate().map_err(|e| IntegratorError {
        t_s: t0,
        reason: e.to_string(),
    })?;
    solver
        .y_out()
        .last()
        .copied()
        .ok_or_else(|| IntegratorError {
            t_s: t0,
            reason: "no output".into(),
        })
}

/// The right-hand side of an analytic plant with its constant factors evaluated once, and the
/// Rosenbrock solve of its stiff block: all that the analytic plants differ in when they
/// advance (see [`AnalyticState::advance`]).
pub trait PlantKernel<const N: usize> {
    /// State derivative under torques τ; sin/cos of the heading x[2] from a nearby heading.
    fn deriv(
        &self,
        x: &SVector<f64, N>,
        tau: &WheelTorques,
        heading: &HeadingRef,
    ) -> SVector<f64, N>;

    /// The Rosenbrock solve (I − γh J) k = r of [`Integrator::Ros2`] at state x, with J the
    /// stiff block of ∂f/∂x (see [`Integrator::advance_with`]).
    fn w_solver(
        &self,
        x: &SVector<f64, N>,
        gamma_h: f64,
    ) -> impl Fn(&SVector<f64, N>) -> SVector<f64, N> + use<Self, N>;
}

/// Largest ground speed of a wheel contact of an analytic plant, |v_x| + c |ω| [m/s]: the
/// physics plant's envelope on a wheel's rim speed (`RapierOptions::max_rim_speed_m_s`), so
/// that a vehicle spun up to absurd speeds stops there too. Probe (2026-12-23): ±20 N m on
/// the planar plant "completed" at ω ≈ 1500 rad/s (300 m/s at the wheels).
pub const MAX_CONTACT_SPEED_M_S: f64 = 100.0;

/// The envelope of [`MAX_CONTACT_SPEED_M_S`] on an analytic plant's truth, c the half track.
pub(crate) fn check_contact_speed(
    plant: &str,
    truth: &skidlab_core::PlantTruth,
    half_track_m: f64,
) -> Result<(), PlantError> {
    let s = truth.vx_m_s.abs() + half_track_m * truth.omega_rad_s.abs();
    if s > MAX_CONTACT_SPEED_M_S {
        return Err(PlantError::Envelope {
            plant: plant.into(),
            t_s: truth.t_s,
            reason: format!(
                "wheel contact speed {} m/s > {MAX_CONTACT_SPEED_M_S} m/s (|v_x| + c |ω|)",
                skidlab_core::num::fixed(s, 1)
            ),
            state: truth.state_text(),
        });
    }
    Ok(())
}

/// What an analytic plant steps: its state (heading θ = x[2]) at time `t_s` and the
/// integrator that advances it.
#[derive(Debug, Clone)]
pub(crate) struct AnalyticState<const N: usize> {
    pub(crate) integrator: Integrator,
    pub(crate) state: SVector<f64, N>,
    pub(crate) t_s: f64,
}

impl<const N: usize> AnalyticState<N> {
    /// State `state` at time `t_s`, advanced by `integrator`.
    pub(crate) fn new(integrator: Integrator, state: SVector<f64, N>, t_s: f64) -> Self {
        Self {
            integrator,
            state,
            t_s,
        }
    }

    /// Advances the state by `dt_s` under torques τ, with sin/cos from the heading at the
    /// start of the sample, and checks it stays finite: the shared step of the analytic
    /// plants, `plant` naming the one in an error (the state is kept on an error).
    pub(crate) fn advance(
        &mut self,
        plant: &str,
        kernel: &impl PlantKernel<N>,
        tau: &WheelTorques,
        dt_s: f64,
    ) -> Result<(), PlantError> {
        let (t_s, state) = (self.t_s, self.state);
        let heading = HeadingRef::new(state[2]);
        let next = self
            .integrator
            .advance_with(
                |_t, x| kernel.deriv(x, tau, &heading),
                |x, gamma_h| kernel.w_solver(x, gamma_h),
                t_s,
                state,
                dt_s,
            )
            .map_err(|e| PlantError::Integrator {
                plant: plant.into(),
                t_s: e.t_s,
                reason: e.reason,
            })?;
        if !next.iter().all(|v| v.is_finite()) {
            return Err(PlantError::NonFinite {
                plant: plant.into(),
                t_s,
                state: format!("{:?}", state.as_slice()),
            });
        }
        self.state = next;
        self.t_s += dt_s;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Opposite torques of 20 N m spin the P3-AT class up on the planar plant until a wheel's
    /// contact speed passes the physics plant's rim-speed envelope: an error naming it, not a
    /// run that "completes" at ω ≈ 1500 rad/s (measured before: 10 s, exit 0). (The reduced
    /// model turns the same torques into 42 m/s forward at ω = 2.2 rad/s, which the
    /// simulator's 20 m/s speed envelope stops.)
    #[test]
    fn a_spun_up_vehicle_leaves_the_contact_speed_envelope() {
        use skidlab_core::{PlantKind, TerrainParams, WheelTorques};
        let mut p = crate::build_analytic(
            PlantKind::Planar,
            crate::test_params(),
            TerrainParams::new(0.8, 0.015, 1e-3).expect("valid"),
            0.05,
            Integrator::Rk4 { h_s: 1e-3 },
            [0.0; 3],
        )
        .expect("analytic");
        let tau = WheelTorques::new(-20.0, 20.0);
        let err = (0..100_000)
            .find_map(|_| p.advance(&tau, 1e-3).err())
            .unwrap_or_else(|| panic!("still inside after 100 s: {:?}", p.truth()));
        let m = err.to_string();
        assert!(
            m.contains("wheel contact speed") && m.contains("> 100 m/s"),
            "{m}"
        );
        let t = p.truth();
        let s = t.vx_m_s.abs() + 0.2 * t.omega_rad_s.abs();
        assert!(
            s > MAX_CONTACT_SPEED_M_S && s < 1.1 * MAX_CONTACT_SPEED_M_S,
            "{s}"
        );
    }

    /// x' = -x + sin t, x(0) = 1: x(t) = 1.5 e^{-t} + (sin t - cos t)/2.
    fn exact(t: f64) -> f64 {
        1.5 * (-t).exp() + 0.5 * (t.sin() - t.cos())
    }

    fn err_at(integ: Integrator) -> f64 {
        let f = |t: f64, x: &SVector<f64, 1>| SVector::<f64, 1>::new(-x[0] + t.sin());
        let mut x = SVector::<f64, 1>::new(1.0);
        // 20 control samples of 0.1 s each.
        for k in 0..20 {
            x = integ
                .advance(f, k as f64 * 0.1, x, 0.1)
                .expect("fixed step never fails");
        }
        (x[0] - exact(2.0)).abs()
    }

    fn order(make: fn(f64) -> Integrator) -> f64 {
        let e1 = err_at(make(0.02));
        let e2 = err_at(make(0.01));
        (e1 / e2).log2()
    }

    /// Each fixed-step method halves its step and its error falls by 2^order: ode3 3, RK4 4,
    /// ROS2 2 (with the finite-difference Jacobian of `advance`).
    #[test]
    fn fixed_step_methods_converge_at_their_order() {
        type Make = fn(f64) -> Integrator;
        let methods: [(&str, Make, f64); 3] = [
            ("ode3", |h| Integrator::Ode3 { h_s: h }, 3.0),
            ("rk4", |h| Integrator::Rk4 { h_s: h }, 4.0),
            ("ros2", |h| Integrator::Ros2 { h_s: h }, 2.0),
        ];
        for (name, make, expected) in methods {
            let p = order(make);
            assert!((p - expected).abs() < 0.15, "{name}: measured order {p}");
        }
    }

    /// A stiff system: x1' = λ (x1 − x2), x2' = −x2 with λ = −1e4, so x2 = e^{−t} and x1
    /// follows λ/(λ+1) e^{−t} after a 0.1 ms transient. Stepped at h = 0.01 (hλ = −100, far
    /// outside every explicit method's stability region), ROS2 stays on the slow solution,
    /// while RK4 at the same step blows up. With the exact (finite-difference, linear)
    /// Jacobian, x2 after 200 steps is R(−h)^200 with R(z) = (1 + (1−2γ)z + (γ²−2γ+½)z²) /
    /// (1−γz)², ROS2's stability function (3.6e-5 above e^{−2}: its second-order error); the
    /// stiff x1 must sit on the slow manifold λ/(λ+1) x2 (measured 7e-14 off; an
    /// A-stable but not L-stable method, or an explicit one, would leave the transient).
    #[test]
    fn ros2_is_stable_on_a_stiff_problem() {
        let lam = -1e4;
        let f =
            move |_t: f64, x: &SVector<f64, 2>| SVector::<f64, 2>::new(lam * (x[0] - x[1]), -x[1]);
        let run = |integ: Integrator| {
            let mut x = SVector::<f64, 2>::new(2.0, 1.0);
            for k in 0..20 {
                x = integ
                    .advance(f, k as f64 * 0.1, x, 0.1)
                    .expect("fixed step");
            }
            x
        };
        let ros = run(Integrator::Ros2 { h_s: 0.01 });
        let (g, z) = (ROS2_GAMMA, -0.01);
        let r =
            (1.0 + (1.0 - 2.0 * g) * z + (g * g - 2.0 * g + 0.5) * z * z) / (1.0 - g * z).powi(2);
        let x2 = r.powi(200);
        assert!((ros[1] - x2).abs() < 1e-12, "ros2 x2 {} vs {x2}", ros[1]);
        assert!(
            (ros[1] - (-2.0f64).exp()).abs() < 4e-5,
            "ros2 x2 {}",
            ros[1]
        );
        let lag = ros[0] - lam / (lam + 1.0) * ros[1];
        eprintln!("x1 off the slow manifold by {lag:e}");
        assert!(lag.abs() < 1e-5, "ros2 x1 {}", ros[0]);
        let rk = run(Integrator::Rk4 { h_s: 0.01 });
        assert!(!rk[0].is_finite() || rk[0].abs() > 1e6, "rk4 {}", rk[0]);
    }

    #[test]
    fn adaptive_meets_its_tolerance() {
        for tol in [1e-6, 1e-9] {
            let e = err_at(Integrator::Adaptive {
                rtol: tol,
                atol: tol,
                h_max_s: 1.0,
            });
            // Global error over 2 s of a contracting ODE stays within a few times the local
            // tolerance; 10x is a generous bound that a broken error control would exceed.
            assert!(e < 10.0 * tol, "tol {tol}: error {e}");
            assert!(e > 0.0);
        }
    }

    #[test]
    fn sub_step_count_is_exact() {
        // dt = 10 h must give 10 steps of h: compare with 10 explicit steps.
        let f = |_t: f64, x: &SVector<f64, 1>| SVector::<f64, 1>::new(-x[0]);
        let a = Integrator::Rk4 { h_s: 1e-4 }
            .advance(f, 0.0, SVector::<f64, 1>::new(1.0), 1e-3)
            .expect("ok");
        let mut b = SVector::<f64, 1>::new(1.0);
        for i in 0..10 {
            b = rk4_step(&f, i as f64 * 1e-4, &b, 1e-4);
        }
        assert_eq!(a[0].to_bits(), b[0].to_bits());
    }
}
