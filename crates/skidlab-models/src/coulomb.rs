//! Quasi-static steady state of a skid-steer vehicle on ideal isotropic Coulomb friction with
//! IMPOSED wheel speeds: an independent "third opinion" next to the Caracciolo model (spec
//! sec. 2) and the physics engine.
//!
//! # Model
//!
//! Wheel i sits at body position (x_i, y_i) ([`VehicleParams::wheel_xy_m`]), carries the normal
//! load N_i and turns at the imposed speed w_i, so its surface moves backwards relative to the
//! hub at R w_i. With body velocities (v_x, v_y, ω) at the CoM the contact slip velocity is
//!
//! ```text
//! s_i = (v_x − ω y_i − R w_i,  v_y + ω x_i)
//! ```
//!
//! and isotropic Coulomb friction pushes with F_i = −μ N_i s_i / |s_i| (any force of norm at
//! most μ N_i while s_i = 0). Optional rolling resistance adds −f_r N_i sgn(v_ix) ê_x with
//! v_ix = v_x − ω y_i. At steady state (no acceleration, no other forces) the total force and
//! the yaw moment vanish.
//!
//! # Variational form
//!
//! The steady state minimises the convex dissipation rate
//!
//! ```text
//! D(v_x, v_y, ω) = Σ_i μ N_i |s_i| + f_r N_i |v_ix|
//! ```
//!
//! because ∂s_i/∂(v_x, v_y, ω) = [[1, 0, −y_i], [0, 1, x_i]] gives
//! ∂D/∂v_x = Σ μ N_i s_ix/|s_i| + f_r N_i sgn(v_ix) = −F_x,
//! ∂D/∂v_y = Σ μ N_i s_iy/|s_i| = −F_y,
//! ∂D/∂ω = Σ μ N_i (x_i s_iy − y_i s_ix)/|s_i| − y_i f_r N_i sgn(v_ix) = −M_z,
//! with M_z = Σ (x_i F_iy − y_i F_ix): the gradient is minus the total wrench, so a zero
//! (sub)gradient is exactly force and moment balance. (The tests check this by finite
//! differences.) D is a sum of norms of affine maps, hence convex; with four wheels not on one
//! line it has a unique minimiser.
//!
//! Since D is proportional to μ when f_r = 0, and to the loads when they all scale together, the
//! steady state depends only on the load ratios (and on f_r/μ), not on μ itself.
//!
//! # Solver
//!
//! |s| is smoothed to sqrt(|s|² + δ²) (and |v_ix| likewise); the smoothed D is strictly convex
//! and twice differentiable. Damped Newton (3x3 Hessian, Cholesky, Armijo backtracking) starts
//! from the no-slip kinematic guess and is continued over δ = 1e-3, 1e-4, …, 1e-9 m/s, each stage
//! warm-started from the previous one.

use nalgebra::{Matrix3, Vector3};
use skidlab_core::{VehicleParams, WheelId};

/// Smoothing speeds of the continuation, largest first [m/s].
pub const DELTA_SCHEDULE_M_S: [f64; 7] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];

/// Floor of the slip denominator of spec sec. 8 [m/s].
pub const SLIP_V_MIN_M_S: f64 = 1e-3;

/// Below this |ω| the ICR is undefined and `x_icr_m` is NaN [rad/s].
pub const OMEGA_MIN_RAD_S: f64 = 1e-9;

/// Newton iterations allowed per continuation stage.
const MAX_NEWTON_ITERATIONS: usize = 200;

/// The quasi-static steady state found by [`coulomb_steady_state`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoulombSteadyState {
    /// Forward CoM velocity v_x [m/s].
    pub vx_m_s: f64,
    /// Lateral CoM velocity v_y [m/s].
    pub vy_m_s: f64,
    /// Yaw rate ω [rad/s].
    pub omega_rad_s: f64,
    /// ICR x coordinate in the body frame, −v_y/ω [m]; NaN if |ω| < [`OMEGA_MIN_RAD_S`].
    pub x_icr_m: f64,
    /// Longitudinal slip of each wheel (spec sec. 8), FL FR RL RR:
    /// (R w_i − v_ix) / max(|R w_i|, |v_ix|, [`SLIP_V_MIN_M_S`]).
    pub slip: [f64; 4],
    /// Force and moment balance residual of the final (δ = 1e-9 m/s) friction forces,
    /// sqrt(F_x² + F_y² + (M_z/L)²) / (μ Σ N_i), with L the largest wheel distance from the
    /// CoM. Each smoothed force lies inside its friction cone and equals the Coulomb sliding
    /// force to relative accuracy δ²/|s_i|², so a small residual certifies a Coulomb
    /// equilibrium (a wheel with |s_i| ≈ δ is sticking). 0 for a frictionless problem.
    pub residual: f64,
    /// Dissipation rate D at the solution (unsmoothed) [W].
    pub dissipation_w: f64,
    /// Total Newton iterations over all continuation stages.
    pub iterations: usize,
}

/// The data of one steady-state problem, with loads clamped at zero.
#[derive(Debug, Clone, Copy)]
struct Problem {
    /// (x_i, y_i) per wheel [m].
    xy: [(f64, f64); 4],
    /// μ N_i [N].
    mu_n: [f64; 4],
    /// f_r N_i [N].
    fr_n: [f64; 4],
    /// R w_i [m/s].
    surface: [f64; 4],
    /// An external body-frame wrench (F_x [N], F_y [N], M_z [N m]) that the friction must
    /// balance (the in-plane gravity on a slope); zero without one.
    force: [f64; 3],
}

impl Problem {
    fn new(
        p: &VehicleParams,
        mu: f64,
        f_r: f64,
        normal_loads_n: [f64; 4],
        wheel_speed_rad_s: [f64; 4],
    ) -> Self {
        let loads = normal_loads_n.map(|n| if n > 0.0 { n } else { 0.0 });
        let mu = if mu > 0.0 { mu } else { 0.0 };
        let f_r = if f_r > 0.0 { f_r } else { 0.0 };
        Self {
            xy: WheelId::ALL.map(|w| p.wheel_xy_m(w)),
            mu_n: loads.map(|n| mu * n),
            fr_n: loads.map(|n| f_r * n),
            surface: wheel_speed_rad_s.map(|w| p.r() * w),
            force: [0.0; 3],
        }
    }

    /// The function the solver minimises: D_δ − F·v, whose zero gradient is the balance of
    /// the friction wrench with the external one (D_δ itself without one).
    fn objective(&self, v: &Vector3<f64>, delta: f64) -> f64 {
        let d = self.dissipation(v, delta);
        if self.force == [0.0; 3] {
            d
        } else {
            d - (self.force[0] * v[0] + self.force[1] * v[1] + self.force[2] * v[2])
        }
    }

    /// Slip velocity s_i and hub speed v_ix of wheel i.
    fn slip_velocity(&self, i: usize, v: &Vector3<f64>) -> ([f64; 2], f64) {
        let (x, y) = self.xy[i];
        let vix = v[0] - v[2] * y;
        ([vix - self.surface[i], v[1] + v[2] * x], vix)
    }

    /// Smoothed dissipation D_δ (δ = 0: the exact D).
    fn dissipation(&self, v: &Vector3<f64>, delta: f64) -> f64 {
        let d2 = delta * delta;
        (0..4)
            .map(|i| {
                let (s, vix) = self.slip_velocity(i, v);
                self.mu_n[i] * (s[0] * s[0] + s[1] * s[1] + d2).sqrt()
                    + self.fr_n[i] * (vix * vix + d2).sqrt()
            })
            .sum()
    }

    /// Gradient and Hessian of D_δ (δ > 0).
    fn gradient_hessian(&self, v: &Vector3<f64>, delta: f64) -> (Vector3<f64>, Matrix3<f64>) {
        let d2 = delta * delta;
        let mut g = Vector3::zeros();
        let mut h = Matrix3::zeros();
        for i in 0..4 {
            let (x, y) = self.xy[i];
            let (s, vix) = self.slip_velocity(i, v);
            // Rows of ∂s/∂(v_x, v_y, ω).
            let jx = Vector3::new(1.0, 0.0, -y);
            let jy = Vector3::new(0.0, 1.0, x);
            let phi = (s[0] * s[0] + s[1] * s[1] + d2).sqrt();
            let k = self.mu_n[i];
            g += (jx * s[0] + jy * s[1]) * (k / phi);
            // Hessian of sqrt(|s|² + δ²) in s: I/φ − s sᵀ/φ³.
            let phi3 = phi * phi * phi;
            let hxx = 1.0 / phi - s[0] * s[0] / phi3;
            let hyy = 1.0 / phi - s[1] * s[1] / phi3;
            let hxy = -s[0] * s[1] / phi3;
            h += (jx * jx.transpose() * hxx
                + (jx * jy.transpose() + jy * jx.transpose()) * hxy
                + jy * jy.transpose() * hyy)
                * k;
            let kr = self.fr_n[i];
            if kr > 0.0 {
                let psi = (vix * vix + d2).sqrt();
                g += jx * (kr * vix / psi);
                h += jx * jx.transpose() * (kr * d2 / (psi * psi * psi));
            }
        }
        if self.force != [0.0; 3] {
            g -= Vector3::from(self.force);
        }
        (g, h)
    }

    /// Total wrench (F_x, F_y, M_z) of the friction and rolling forces; δ > 0 smooths the sign
    /// as in D_δ, δ = 0 uses the exact Coulomb law with zero force at zero slip.
    fn wrench(&self, v: &Vector3<f64>, delta: f64) -> [f64; 3] {
        let d2 = delta * delta;
        let mut w = [0.0; 3];
        for i in 0..4 {
            let (x, y) = self.xy[i];
            let (s, vix) = self.slip_velocity(i, v);
            let phi = (s[0] * s[0] + s[1] * s[1] + d2).sqrt();
            let (fx, fy) = if phi > 0.0 {
                (-self.mu_n[i] * s[0] / phi, -self.mu_n[i] * s[1] / phi)
            } else {
                (0.0, 0.0)
            };
            let psi = (vix * vix + d2).sqrt();
            let fr = if psi > 0.0 {
                -self.fr_n[i] * vix / psi
            } else {
                0.0
            };
            let fx = fx + fr;
            w[0] += fx;
            w[1] += fy;
            w[2] += x * fy - y * fx;
        }
        w
    }
}

/// The no-slip kinematic guess: v_x = R (w_L + w_R)/2, ω = R (w_R − w_L)/(2c), v_y = 0, with
/// w_L, w_R the mean speeds of the left and right wheels.
pub fn kinematic_guess(p: &VehicleParams, wheel_speed_rad_s: [f64; 4]) -> [f64; 3] {
    let [fl, fr, rl, rr] = wheel_speed_rad_s;
    let w_l = 0.5 * (fl + rl);
    let w_r = 0.5 * (fr + rr);
    [
        0.5 * p.r() * (w_l + w_r),
        0.0,
        p.r() * (w_r - w_l) / (2.0 * p.c()),
    ]
}

/// Steady state on isotropic Coulomb friction μ without rolling resistance; see the module
/// documentation. Loads below zero count as zero. Never panics; non-finite inputs give NaN
/// velocities.
pub fn coulomb_steady_state(
    p: &VehicleParams,
    mu: f64,
    normal_loads_n: [f64; 4],
    wheel_speed_rad_s: [f64; 4],
) -> CoulombSteadyState {
    coulomb_steady_state_with_rolling(p, mu, 0.0, normal_loads_n, wheel_speed_rad_s)
}

/// Steady state on isotropic Coulomb friction μ plus rolling resistance f_r N_i sgn(v_ix)
/// (spec sec. 2). With f_r < μ, straight driving keeps v_x = R w (the wheels stick).
pub fn coulomb_steady_state_with_rolling(
    p: &VehicleParams,
    mu: f64,
    f_r: f64,
    normal_loads_n: [f64; 4],
    wheel_speed_rad_s: [f64; 4],
) -> CoulombSteadyState {
    coulomb_steady_state_with_force(p, mu, f_r, normal_loads_n, wheel_speed_rad_s, [0.0; 3])
}

/// [`coulomb_steady_state_with_rolling`] with an external body-frame wrench `force_n` =
/// (F_x [N], F_y [N], M_z [N m]) that the friction balances: on a slope the in-plane gravity
/// m R(θ)ᵀ g_plane (issue 17), a quasi-steady state at the heading θ. It exists while the
/// wrench is within the friction capacity (|F| < μ Σ N_i for a force alone); beyond it the
/// vehicle slides off and the velocities come back large or NaN.
pub fn coulomb_steady_state_with_force(
    p: &VehicleParams,
    mu: f64,
    f_r: f64,
    normal_loads_n: [f64; 4],
    wheel_speed_rad_s: [f64; 4],
    force_n: [f64; 3],
) -> CoulombSteadyState {
    let mut prob = Problem::new(p, mu, f_r, normal_loads_n, wheel_speed_rad_s);
    prob.force = force_n;
    let finite = force_n.iter().all(|f| f.is_finite())
        && mu.is_finite()
        && f_r.is_finite()
        && normal_loads_n.iter().all(|n| n.is_finite())
        && wheel_speed_rad_s.iter().all(|w| w.is_finite());
    let mut v = Vector3::from(kinematic_guess(p, wheel_speed_rad_s));
    let total_load: f64 = prob.mu_n.iter().sum::<f64>() + prob.fr_n.iter().sum::<f64>();
    let mut iterations = 0;
    if !finite {
        v = Vector3::repeat(f64::NAN);
    } else if total_load > 0.0 {
        for &delta in &DELTA_SCHEDULE_M_S {
            iterations += newton(&prob, &mut v, delta, total_load);
        }
    }
    finish(p, &prob, v, mu, normal_loads_n, iterations)
}

/// Damped Newton on D_δ from `v`; returns the iterations used.
fn newton(prob: &Problem, v: &mut Vector3<f64>, delta: f64, scale: f64) -> usize {
    let mut it = 0;
    while it < MAX_NEWTON_ITERATIONS {
        it += 1;
        let (g, h) = prob.gradient_hessian(v, delta);
        let gn = g.norm();
        if gn.is_nan() || gn <= 1e-14 * scale {
            // Converged (or NaN, which the caller reports).
            break;
        }
        let Some(step) = newton_step(&g, &h) else {
            break;
        };
        let d0 = prob.objective(v, delta);
        let slope = g.dot(&step);
        if slope.is_nan() || slope >= 0.0 {
            break;
        }
        let mut t = 1.0;
        let mut accepted = false;
        if -slope < 1e3 * f64::EPSILON * d0.abs() {
            // The predicted decrease is below the round-off of D (near a sticking wheel the
            // Hessian is of order μN/δ): judge the full step by the gradient norm instead.
            let trial = *v + step;
            if prob.gradient_hessian(&trial, delta).0.norm() < g.norm() {
                *v = trial;
                continue;
            }
            break;
        }
        while t > 1e-14 {
            let trial = *v + step * t;
            if prob.objective(&trial, delta) <= d0 + 1e-4 * t * slope {
                *v = trial;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted || (step * t).norm() < 1e-16 * (1.0 + v.norm()) {
            break;
        }
    }
    it
}

/// Solves H d = −g by Cholesky, adding a growing multiple of the identity if H is not
/// numerically positive definite (e.g. all load on one wheel).
fn newton_step(g: &Vector3<f64>, h: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let trace = h.trace().abs().max(f64::MIN_POSITIVE);
    let mut lambda = 0.0;
    for _ in 0..40 {
        let m = h + Matrix3::identity() * lambda;
        if let Some(ch) = m.cholesky() {
            let d = ch.solve(&(-g));
            if d.iter().all(|x| x.is_finite()) {
                return Some(d);
            }
        }
        lambda = if lambda == 0.0 {
            1e-12 * trace
        } else {
            lambda * 10.0
        };
    }
    None
}

fn finish(
    p: &VehicleParams,
    prob: &Problem,
    v: Vector3<f64>,
    mu: f64,
    normal_loads_n: [f64; 4],
    iterations: usize,
) -> CoulombSteadyState {
    let delta = DELTA_SCHEDULE_M_S[DELTA_SCHEDULE_M_S.len() - 1];
    let f = prob.wrench(&v, delta);
    let w = [
        f[0] + prob.force[0],
        f[1] + prob.force[1],
        f[2] + prob.force[2],
    ];
    let length = p.l_f().max(p.l_r()).hypot(p.c());
    let mu_load = mu.max(0.0) * normal_loads_n.iter().map(|n| n.max(0.0)).sum::<f64>();
    let residual = if mu_load > 0.0 {
        (w[0] * w[0] + w[1] * w[1] + (w[2] / length).powi(2)).sqrt() / mu_load
    } else if v.iter().all(|x| x.is_finite()) {
        0.0
    } else {
        f64::NAN
    };
    let slip = std::array::from_fn(|i| {
        let (_, vix) = prob.slip_velocity(i, &v);
        let rw = prob.surface[i];
        (rw - vix) / rw.abs().max(vix.abs()).max(SLIP_V_MIN_M_S)
    });
    let x_icr_m = if v[2].abs() < OMEGA_MIN_RAD_S || !v[2].is_finite() {
        f64::NAN
    } else {
        -v[1] / v[2]
    };
    CoulombSteadyState {
        vx_m_s: v[0],
        vy_m_s: v[1],
        omega_rad_s: v[2],
        x_icr_m,
        slip,
        residual,
        dissipation_w: prob.dissipation(&v, 0.0),
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact (unsmoothed) dissipation rate D [W] and Coulomb wrench (F_x [N], F_y [N],
    /// M_z [N m]) of a problem at body velocities `v` = (v_x, v_y, ω) (zero force from a wheel
    /// whose slip is exactly zero; the wrench equals −∇D wherever D is smooth).
    fn exact(prob: &Problem, v: [f64; 3]) -> (f64, [f64; 3]) {
        let v = Vector3::from(v);
        (prob.dissipation(&v, 0.0), prob.wrench(&v, 0.0))
    }

    /// P3-AT class vehicle of `robots/p3at.urdf` (m, I, l_f, l_r, c, R).
    fn p3at() -> VehicleParams {
        VehicleParams::new(13.0, 0.39475425, 0.12, 0.14, 0.2, 0.11).expect("valid")
    }

    /// The same with the CoM in the middle of the wheelbase.
    fn symmetric() -> VehicleParams {
        VehicleParams::new(13.0, 0.39, 0.13, 0.13, 0.2, 0.11).expect("valid")
    }

    fn lr(l: f64, r: f64) -> [f64; 4] {
        [l, r, l, r]
    }

    #[test]
    fn straight_driving_has_no_slip() {
        for p in [p3at(), symmetric()] {
            let n = p.static_loads_n();
            let s = coulomb_steady_state(&p, 0.6, n, lr(3.0, 3.0));
            assert!((s.vx_m_s - p.r() * 3.0).abs() < 1e-12, "{s:?}");
            assert!(
                s.vy_m_s.abs() < 1e-12 && s.omega_rad_s.abs() < 1e-12,
                "{s:?}"
            );
            assert!(s.x_icr_m.is_nan());
            assert!(s.slip.iter().all(|x| x.abs() < 1e-9));
            assert!(s.residual < 1e-12);
            // Rolling resistance below μ does not change it: the wheels stick.
            let s = coulomb_steady_state_with_rolling(&p, 0.6, 0.05, n, lr(3.0, 3.0));
            assert!((s.vx_m_s - p.r() * 3.0).abs() < 1e-8, "{s:?}");
            assert!(s.omega_rad_s.abs() < 1e-12 && s.vy_m_s.abs() < 1e-12);
            assert!(s.residual < 1e-6, "{s:?}");
        }
    }

    #[test]
    fn spin_in_place_symmetric_matches_closed_form() {
        // l_f = l_r = l, equal loads: by symmetry v = 0, and each wheel's moment term
        // −c (R W − ω c) + l (ω l) vanishes at ω = R W c / (c² + l²).
        let p = symmetric();
        let n = p.static_loads_n();
        let w = 3.0;
        let s = coulomb_steady_state(&p, 0.6, n, lr(-w, w));
        let (c, l, r) = (p.c(), p.l_f(), p.r());
        let expected = r * w * c / (c * c + l * l);
        assert!(s.vx_m_s.abs() < 1e-9 && s.vy_m_s.abs() < 1e-9, "{s:?}");
        assert!(
            (s.omega_rad_s - expected).abs() < 1e-9,
            "{s:?} vs {expected}"
        );
        assert!(s.omega_rad_s > 0.0 && s.omega_rad_s < r * w / c);
        assert!(s.residual < 1e-6);
    }

    #[test]
    fn icr_moves_towards_the_loaded_front_axle() {
        let p = p3at();
        let n = p.static_loads_n();
        assert!(n[0] > n[2], "front axle is the more loaded one");
        for speeds in [lr(2.0, 4.0), lr(-3.0, 3.0), lr(4.0, 2.0), lr(-1.0, 2.5)] {
            let s = coulomb_steady_state(&p, 0.6, n, speeds);
            assert!(
                s.x_icr_m > 0.0 && s.x_icr_m < p.l_f(),
                "{speeds:?}: x_icr = {} not in (0, l_f)",
                s.x_icr_m
            );
            assert!(s.residual < 1e-6, "{speeds:?}: residual {}", s.residual);
        }
        // Symmetric vehicle with equal loads: ICR at the CoM for a spin in place.
        let q = symmetric();
        let s = coulomb_steady_state(&q, 0.6, q.static_loads_n(), lr(-3.0, 3.0));
        assert!(s.x_icr_m.abs() < 1e-9);
    }

    #[test]
    fn mu_and_load_scale_cancel() {
        let p = p3at();
        let n = p.static_loads_n();
        let a = coulomb_steady_state(&p, 0.6, n, lr(2.0, 4.0));
        let b = coulomb_steady_state(&p, 0.15, n, lr(2.0, 4.0));
        let c = coulomb_steady_state(&p, 0.9, n.map(|x| 3.0 * x), lr(2.0, 4.0));
        for s in [b, c] {
            assert!((s.vx_m_s - a.vx_m_s).abs() < 1e-9);
            assert!((s.vy_m_s - a.vy_m_s).abs() < 1e-9);
            assert!((s.omega_rad_s - a.omega_rad_s).abs() < 1e-9);
        }
    }

    #[test]
    fn gradient_of_dissipation_is_minus_the_wrench() {
        let p = p3at();
        let n = p.static_loads_n();
        let speeds = [1.0, 3.5, 2.0, 4.0];
        for f_r in [0.0, 0.04] {
            for v in [[0.3, 0.05, 0.7], [-0.1, -0.2, -1.3], [0.25, 0.01, 0.2]] {
                let w = exact(&Problem::new(&p, 0.6, f_r, n, speeds), v).1;
                for k in 0..3 {
                    let h = 1e-6;
                    let mut a = v;
                    let mut b = v;
                    a[k] += h;
                    b[k] -= h;
                    let fd = (exact(&Problem::new(&p, 0.6, f_r, n, speeds), a).0
                        - exact(&Problem::new(&p, 0.6, f_r, n, speeds), b).0)
                        / (2.0 * h);
                    assert!(
                        (fd + w[k]).abs() < 1e-6,
                        "k = {k}: dD = {fd}, wrench {}",
                        w[k]
                    );
                }
            }
        }
    }

    /// Brute force: zooming grid search on the exact D of `prob` (vehicle `p`, wheel speeds
    /// `w`), independent of the Newton solver.
    fn grid_minimum(p: &VehicleParams, prob: &Problem, w: [f64; 4]) -> ([f64; 3], f64) {
        let wmax = w.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let mut centre = [0.0; 3];
        let mut half = [
            p.r() * wmax + 0.1,
            p.r() * wmax + 0.1,
            2.0 * p.r() * wmax / p.c() + 0.1,
        ];
        let k = 12_i32; // 2k + 1 = 25 points per axis
        let mut best = (centre, f64::INFINITY);
        while half.iter().any(|h| *h > 1e-8) {
            let step = half.map(|h| h / f64::from(k));
            best = (centre, f64::INFINITY);
            for i in -k..=k {
                for j in -k..=k {
                    for l in -k..=k {
                        let v = [
                            centre[0] + f64::from(i) * step[0],
                            centre[1] + f64::from(j) * step[1],
                            centre[2] + f64::from(l) * step[2],
                        ];
                        let d = exact(prob, v).0;
                        if d < best.1 {
                            best = (v, d);
                        }
                    }
                }
            }
            centre = best.0;
            half = step.map(|s| 3.0 * s);
        }
        best
    }

    #[test]
    fn matches_brute_force_grid_minimum() {
        let p = p3at();
        let n = p.static_loads_n();
        // The last case loads the front-left wheel so much that it sticks (s ≈ 0): the
        // minimum sits on a kink of D.
        for (w, f_r, n) in [
            (lr(2.0, 4.0), 0.0, n),
            (lr(-3.0, 3.0), 0.0, n),
            ([1.0, 3.5, 2.0, 4.0], 0.0, n),
            (lr(2.0, 4.0), 0.05, n),
            (lr(2.0, 4.0), 0.0, [100.0, 10.0, 10.0, 10.0]),
        ] {
            let s = coulomb_steady_state_with_rolling(&p, 0.6, f_r, n, w);
            let (g, dg) = grid_minimum(&p, &Problem::new(&p, 0.6, f_r, n, w), w);
            let v = [s.vx_m_s, s.vy_m_s, s.omega_rad_s];
            for k in 0..3 {
                assert!((v[k] - g[k]).abs() < 1e-4, "{w:?}: newton {v:?} grid {g:?}");
            }
            // Smoothing bound: D(v_δ) − min D ≤ D_δ(v*) − D(v*) ≤ Σ μ N_i δ.
            let bound = 0.6 * n.iter().sum::<f64>() * DELTA_SCHEDULE_M_S[6];
            assert!(
                s.dissipation_w <= dg + bound,
                "{w:?}: D {} > grid {dg} + {bound}",
                s.dissipation_w
            );
            assert!(s.residual < 1e-6);
        }
    }

    #[test]
    fn sliding_wheels_balance_with_the_exact_coulomb_law() {
        // All four wheels slide here, so the exact (unsmoothed) wrench must vanish too.
        let p = p3at();
        let n = p.static_loads_n();
        for w in [lr(2.0, 4.0), lr(-3.0, 3.0)] {
            let s = coulomb_steady_state(&p, 0.6, n, w);
            let f = exact(
                &Problem::new(&p, 0.6, 0.0, n, w),
                [s.vx_m_s, s.vy_m_s, s.omega_rad_s],
            )
            .1;
            let scale = 0.6 * n.iter().sum::<f64>();
            assert!(
                f[0].abs() / scale < 1e-9 && f[1].abs() / scale < 1e-9,
                "{f:?}"
            );
            assert!(f[2].abs() / scale < 1e-9, "{f:?}");
        }
    }

    /// An external wrench is balanced by the friction (residual at the solver's precision),
    /// moves the steady state against it, and zero is the problem without one, bit for bit.
    #[test]
    fn an_external_force_is_balanced_by_the_friction() {
        let p = p3at();
        let n = p.static_loads_n();
        let none = coulomb_steady_state_with_rolling(&p, 0.8, 0.015, n, lr(2.0, 4.0));
        let zero = coulomb_steady_state_with_force(&p, 0.8, 0.015, n, lr(2.0, 4.0), [0.0; 3]);
        assert_eq!(none, zero);
        // 10° of in-plane gravity on 13 kg, pushing to the right of the body.
        let f = -13.0 * 9.81 * 10f64.to_radians().sin();
        let with = coulomb_steady_state_with_force(&p, 0.8, 0.015, n, lr(2.0, 4.0), [0.0, f, 0.0]);
        assert!(with.residual < 1e-6, "{with:?}");
        assert!(with.vy_m_s < none.vy_m_s - 1e-3, "{with:?} vs {none:?}");
        // Beyond the friction capacity there is no steady state, and no panic.
        let off =
            coulomb_steady_state_with_force(&p, 0.8, 0.0, n, lr(2.0, 4.0), [0.0, -200.0, 0.0]);
        assert!(off.residual > 1e-3 || !off.vy_m_s.is_finite(), "{off:?}");
    }

    #[test]
    fn mirror_symmetry() {
        let p = p3at();
        let n = p.static_loads_n();
        let a = coulomb_steady_state(&p, 0.6, n, lr(2.0, 4.0));
        let b = coulomb_steady_state(&p, 0.6, n, lr(4.0, 2.0));
        assert!((a.vx_m_s - b.vx_m_s).abs() < 1e-9);
        assert!((a.vy_m_s + b.vy_m_s).abs() < 1e-9);
        assert!((a.omega_rad_s + b.omega_rad_s).abs() < 1e-9);
        assert!((a.x_icr_m - b.x_icr_m).abs() < 1e-9);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let p = p3at();
        let n = p.static_loads_n();
        let s = coulomb_steady_state(&p, 0.0, n, lr(2.0, 4.0));
        let g = kinematic_guess(&p, lr(2.0, 4.0));
        assert_eq!([s.vx_m_s, s.vy_m_s, s.omega_rad_s], g);
        assert_eq!(s.residual, 0.0);
        let s = coulomb_steady_state(&p, 0.6, [0.0; 4], lr(2.0, 4.0));
        assert_eq!(s.residual, 0.0);
        let s = coulomb_steady_state(&p, f64::NAN, n, lr(2.0, 4.0));
        assert!(s.vx_m_s.is_nan() && s.residual.is_nan());
        // All load on one wheel: D is not strictly convex; the solver must still return.
        let s = coulomb_steady_state(&p, 0.6, [50.0, 0.0, 0.0, 0.0], lr(2.0, 4.0));
        assert!(s.vx_m_s.is_finite() && s.omega_rad_s.is_finite(), "{s:?}");
        // Negative loads count as zero.
        let s = coulomb_steady_state(&p, 0.6, [-1.0, 30.0, 30.0, 30.0], lr(2.0, 4.0));
        assert!(s.residual < 1e-6, "{s:?}");
    }
}
