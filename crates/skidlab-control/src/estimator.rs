//! Estimators of the output point's derivatives from the measured ζ (spec sec. 5): the paper's
//! step-by-step super-twisting differentiator (implicit or explicit update) and Levant's
//! second-order robust exact differentiator. Both take the controller's jerk command r as the
//! known input of the chain.

use serde::Serialize;
use skidlab_core::sgn;

/// Estimated ζ̂, ζ̂', ζ̂'' of the output point.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Estimate {
    /// ζ̂ [m].
    pub p_m: [f64; 2],
    /// ζ̂' [m/s].
    pub d1_m_s: [f64; 2],
    /// ζ̂'' [m/s²].
    pub d2_m_s2: [f64; 2],
}

/// A differentiator block, updated once per control sample.
pub trait Differentiator: Send + std::fmt::Debug {
    /// Name used in outputs.
    fn name(&self) -> &'static str;
    /// Advances from the previous sample (with the previous jerk command `r_prev` held) to the
    /// sample at `t_s`, corrects with the measured ζ, and returns the estimate.
    fn update(&mut self, t_s: f64, zeta_m: [f64; 2], r_prev_m_s3: [f64; 2]) -> Estimate;
}

pub use skidlab_core::Discretisation;

/// Settings of the step-by-step super-twisting differentiator (spec sec. 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StaConfig {
    /// Paper gains k11, k12, k21, k22 (paper: 3, 2, 3, 2).
    pub k: [f64; 4],
    /// Lipschitz bounds L1 (of ζ'', stage 1) and L2 (of ζ''' − r, stage 2) [m/s³, m/s⁴];
    /// gains are scaled as k11 √L1, k12 L1, k21 √L2, k22 L2 (Levant's rule). L = 1 gives the
    /// paper's gains unchanged.
    pub lipschitz: [f64; 2],
    /// T2*: switch-on time of the second stage [s].
    pub t2_star_s: f64,
    /// Discretisation of each stage.
    pub discretisation: Discretisation,
}

impl Default for StaConfig {
    fn default() -> Self {
        Self {
            k: [3.0, 2.0, 3.0, 2.0],
            lipschitz: [1.0, 1.0],
            t2_star_s: 1.0,
            discretisation: Discretisation::Implicit,
        }
    }
}

/// One super-twisting stage z' = z̃ + k1 |e|^½ sgn e, z̃' = k2 sgn e + input, e = y − z, updated
/// by implicit Euler in closed form: with w = y − z − h (z̃ + h input) and a = h² k2,
/// |w| ≤ a gives e⁺ = 0 (sliding), else √|e⁺| solves s² + h k1 s = |w| − a.
fn stage_implicit(z: &mut f64, zt: &mut f64, y: f64, h: f64, k1: f64, k2: f64, input: f64) {
    let zt_pred = *zt + h * input;
    let w = y - *z - h * zt_pred;
    let a = h * h * k2;
    let (s, e) = if w.abs() <= a {
        (if a > 0.0 { w / a } else { 0.0 }, 0.0)
    } else {
        let m = w.abs() - a;
        let sq = 0.5 * (-h * k1 + (h * h * k1 * k1 + 4.0 * m).sqrt());
        (sgn(w), sgn(w) * sq * sq)
    };
    *zt = zt_pred + h * k2 * s;
    *z = y - e;
}

/// Explicit Euler of the same stage.
fn stage_explicit(z: &mut f64, zt: &mut f64, y: f64, h: f64, k1: f64, k2: f64, input: f64) {
    let e = y - *z;
    *z += h * (*zt + k1 * e.abs().sqrt() * sgn(e));
    *zt += h * (k2 * sgn(e) + input);
}

/// Step-by-step super-twisting differentiator, paper eqs. (29)-(31) as corrected in spec sec. 5,
/// per axis: stage 1 (ẑ1, z̃2) differentiates ζ; stage 2 (ẑ2, z̃3), switched on at T2*,
/// differentiates z̃2 with the known jerk r as input. All initial conditions zero; when stage 2
/// switches on, ẑ2 starts at z̃2 (so ζ̂' does not jump).
#[derive(Debug, Clone)]
pub struct StepByStepSta {
    cfg: StaConfig,
    z1: [f64; 2],
    z2t: [f64; 2],
    z2: [f64; 2],
    z3t: [f64; 2],
    t_prev_s: Option<f64>,
    stage2_on: bool,
}

impl StepByStepSta {
    /// A differentiator with all states zero.
    pub fn new(cfg: StaConfig) -> Self {
        Self {
            cfg,
            z1: [0.0; 2],
            z2t: [0.0; 2],
            z2: [0.0; 2],
            z3t: [0.0; 2],
            t_prev_s: None,
            stage2_on: false,
        }
    }

    fn estimate(&self) -> Estimate {
        Estimate {
            p_m: self.z1,
            d1_m_s: if self.stage2_on { self.z2 } else { self.z2t },
            d2_m_s2: self.z3t,
        }
    }
}

impl Differentiator for StepByStepSta {
    fn name(&self) -> &'static str {
        match self.cfg.discretisation {
            Discretisation::Implicit => "sta-implicit",
            Discretisation::Explicit => "sta-explicit",
        }
    }

    fn update(&mut self, t_s: f64, zeta_m: [f64; 2], r_prev: [f64; 2]) -> Estimate {
        let Some(t_prev) = self.t_prev_s.replace(t_s) else {
            return self.estimate();
        };
        let h = t_s - t_prev;
        let [k11, k12, k21, k22] = self.cfg.k;
        let [l1, l2] = self.cfg.lipschitz;
        // φ2 = ½ sgn: the effective discontinuous gain is k/2, scaled by L.
        let (a1, b1) = (k11 * l1.sqrt(), 0.5 * k12 * l1);
        let (a2, b2) = (k21 * l2.sqrt(), 0.5 * k22 * l2);
        let stage = match self.cfg.discretisation {
            Discretisation::Implicit => stage_implicit,
            Discretisation::Explicit => stage_explicit,
        };
        if !self.stage2_on && t_s >= self.cfg.t2_star_s {
            self.stage2_on = true;
            self.z2 = self.z2t;
        }
        for j in 0..2 {
            stage(&mut self.z1[j], &mut self.z2t[j], zeta_m[j], h, a1, b1, 0.0);
            if self.stage2_on {
                stage(
                    &mut self.z2[j],
                    &mut self.z3t[j],
                    self.z2t[j],
                    h,
                    a2,
                    b2,
                    r_prev[j],
                );
            } else {
                self.z3t[j] += h * r_prev[j];
            }
        }
        self.estimate()
    }
}

/// A single super-twisting first-order differentiator (one stage, implicit update): estimates
/// the derivative of one measured signal, e.g. the yaw rate from the measured heading.
/// Gains are Levant's (1.5 √L, 1.1 L) for a derivative of Lipschitz bound L.
#[derive(Debug, Clone)]
pub struct SuperTwisting {
    lipschitz: f64,
    z: f64,
    zt: f64,
    t_prev_s: Option<f64>,
}

impl SuperTwisting {
    /// A differentiator for a signal whose second derivative is bounded by `lipschitz`.
    pub fn new(lipschitz: f64) -> Self {
        Self {
            lipschitz,
            z: 0.0,
            zt: 0.0,
            t_prev_s: None,
        }
    }

    /// Updates with the measurement `y` at `t_s`; returns the derivative estimate. The first
    /// call initialises the state at the measurement.
    pub fn update(&mut self, t_s: f64, y: f64) -> f64 {
        match self.t_prev_s.replace(t_s) {
            None => self.z = y,
            Some(t0) => {
                let l = self.lipschitz;
                stage_implicit(
                    &mut self.z,
                    &mut self.zt,
                    y,
                    t_s - t0,
                    1.5 * l.sqrt(),
                    1.1 * l,
                    0.0,
                );
            }
        }
        self.zt
    }

    /// The current derivative estimate.
    pub fn derivative(&self) -> f64 {
        self.zt
    }
}

/// Settings of Levant's second-order robust exact differentiator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LevantConfig {
    /// λ2, λ1, λ0 of the non-recursive form (Levant 2003: 2, 2.12, 1.1).
    pub lambda: [f64; 3],
    /// Lipschitz bound L of ζ''' − r [m/s³].
    pub lipschitz: f64,
}

impl Default for LevantConfig {
    fn default() -> Self {
        Self {
            lambda: [2.0, 2.12, 1.1],
            lipschitz: 1.0,
        }
    }
}

/// Levant's second-order robust exact differentiator (A. Levant, "Higher-order sliding modes,
/// differentiation and output-feedback control", Int. J. Control 76(9-10), 2003), with the known
/// jerk r added to the last equation, explicit Euler with the Taylor terms of the chain:
/// z0' = −λ2 L^⅓ |e|^⅔ sgn e + z1, z1' = −λ1 L^⅔ |e|^⅓ sgn e + z2, z2' = −λ0 L sgn e + r.
#[derive(Debug, Clone)]
pub struct LevantRed {
    cfg: LevantConfig,
    z: [[f64; 3]; 2],
    t_prev_s: Option<f64>,
}

impl LevantRed {
    /// A differentiator with all states zero.
    pub fn new(cfg: LevantConfig) -> Self {
        Self {
            cfg,
            z: [[0.0; 3]; 2],
            t_prev_s: None,
        }
    }
}

impl Differentiator for LevantRed {
    fn name(&self) -> &'static str {
        "levant"
    }

    fn update(&mut self, t_s: f64, zeta_m: [f64; 2], r_prev: [f64; 2]) -> Estimate {
        if let Some(t_prev) = self.t_prev_s.replace(t_s) {
            let h = t_s - t_prev;
            let l = self.cfg.lipschitz;
            let [l2, l1, l0] = self.cfg.lambda;
            for j in 0..2 {
                let [z0, z1, z2] = self.z[j];
                let e = z0 - zeta_m[j];
                let s = sgn(e);
                let v0 = -l2 * l.cbrt() * e.abs().powf(2.0 / 3.0) * s + z1;
                let v1 = -l1 * l.powf(2.0 / 3.0) * e.abs().cbrt() * s + z2;
                let v2 = -l0 * l * s + r_prev[j];
                self.z[j] = [z0 + h * v0 + 0.5 * h * h * z2, z1 + h * v1, z2 + h * v2];
            }
        }
        Estimate {
            p_m: [self.z[0][0], self.z[1][0]],
            d1_m_s: [self.z[0][1], self.z[1][1]],
            d2_m_s2: [self.z[0][2], self.z[1][2]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth signal with known derivatives: ζ = (sin 0.7t + 0.3 t, 0.5 cos 1.1 t).
    fn signal(t: f64) -> ([f64; 2], [f64; 2], [f64; 2], [f64; 2]) {
        (
            [(0.7 * t).sin() + 0.3 * t, 0.5 * (1.1 * t).cos()],
            [0.7 * (0.7 * t).cos() + 0.3, -0.55 * (1.1 * t).sin()],
            [-0.49 * (0.7 * t).sin(), -0.605 * (1.1 * t).cos()],
            [-0.343 * (0.7 * t).cos(), 0.6655 * (1.1 * t).sin()],
        )
    }

    /// Runs a differentiator over 20 s with noise `sigma` (deterministic pseudo-noise) and
    /// returns the worst errors of (ζ̂', ζ̂'') over the last 10 s. `known_jerk` feeds the
    /// true ζ''' as the chain input, as the closed loop does with r.
    fn run(d: &mut dyn Differentiator, h: f64, sigma: f64, known_jerk: bool) -> (f64, f64) {
        let n = (20.0 / h) as usize;
        let mut worst = (0.0f64, 0.0f64);
        let mut r_prev = [0.0; 2];
        let mut lcg: u64 = 12345;
        for k in 0..=n {
            let t = k as f64 * h;
            let (p, d1, d2, d3) = signal(t);
            let mut noisy = p;
            for v in noisy.iter_mut() {
                lcg = lcg
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (lcg >> 11) as f64 / (1u64 << 53) as f64;
                *v += sigma * (2.0 * u - 1.0);
            }
            let e = d.update(t, noisy, r_prev);
            r_prev = if known_jerk { d3 } else { [0.0; 2] };
            if t > 10.0 {
                for j in 0..2 {
                    worst.0 = worst.0.max((e.d1_m_s[j] - d1[j]).abs());
                    worst.1 = worst.1.max((e.d2_m_s2[j] - d2[j]).abs());
                }
            }
        }
        worst
    }

    #[test]
    fn implicit_sta_is_accurate_and_beats_explicit() {
        let cfg = StaConfig {
            lipschitz: [1.0, 1.0],
            ..StaConfig::default()
        };
        let imp = run(&mut StepByStepSta::new(cfg), 1e-3, 0.0, true);
        let exp = run(
            &mut StepByStepSta::new(StaConfig {
                discretisation: Discretisation::Explicit,
                ..cfg
            }),
            1e-3,
            0.0,
            true,
        );
        // Measured at 1 ms: implicit ζ̂' error 3.0e-4, ζ̂'' 6.7e-4; explicit Euler 1.5e-3 and
        // 1.8e-2 (spec sec. 9: the cascade amplifies the chattering).
        assert!(imp.0 < 1e-3 && imp.1 < 2e-2, "implicit {imp:?}");
        assert!(exp.1 > imp.1, "explicit {exp:?} vs implicit {imp:?}");
    }

    /// The implicit STA's derivative error is a first-order lag in the sample step: measured
    /// 1.5e-4, 3.0e-4, 6.0e-4, 1.2e-3 m/s at h = 0.5, 1, 2, 4 ms (ratio 2.0 per doubling).
    /// Explicit Euler's ζ̂'' chatters 15-40x worse at every step (1.2e-2 to 2.8e-2).
    #[test]
    fn error_scales_with_the_sample_step() {
        let mut prev = None;
        for h in [5e-4, 1e-3, 2e-3, 4e-3] {
            let imp = run(&mut StepByStepSta::new(StaConfig::default()), h, 0.0, true);
            let exp = run(
                &mut StepByStepSta::new(StaConfig {
                    discretisation: Discretisation::Explicit,
                    ..StaConfig::default()
                }),
                h,
                0.0,
                true,
            );
            assert!(
                exp.1 > 5.0 * imp.1,
                "h {h}: explicit {exp:?} implicit {imp:?}"
            );
            if let Some(p) = prev {
                let ratio = imp.0 / p;
                assert!((1.7..2.3).contains(&ratio), "h {h}: ratio {ratio}");
            }
            prev = Some(imp.0);
        }
    }

    /// Measurement noise ε bounds the accuracy like ε^½ for the first derivative (Levant):
    /// measured 1.08e-3 at σ = 1e-6 and 1.86e-2 at σ = 1e-4, a ratio of 17 for 100x noise
    /// (ε^½ gives 10, ε^1 would give 100).
    #[test]
    fn error_grows_like_the_square_root_of_the_noise() {
        let lo = run(
            &mut StepByStepSta::new(StaConfig::default()),
            1e-3,
            1e-6,
            true,
        );
        let hi = run(
            &mut StepByStepSta::new(StaConfig::default()),
            1e-3,
            1e-4,
            true,
        );
        let ratio = hi.0 / lo.0;
        assert!((5.0..40.0).contains(&ratio), "ratio {ratio}: {lo:?} {hi:?}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
        /// For any sinusoid whose second derivative stays within the Lipschitz bound L1 = 1 of the
        /// first stage (with a 20 % margin: the stage tracks only while |ζ''| < L1), the implicit STA's ζ̂' error after convergence stays within 2 h max|ζ''| + 1e-6 (the
        /// first-order lag measured above is 0.6 h max|ζ''|).
        #[test]
        fn implicit_sta_tracks_any_admissible_sinusoid(a in 0.1f64..2.0, w in 0.1f64..0.8, ph in 0.0f64..6.0) {
            proptest::prop_assume!(a * w * w <= 0.8);
            let h = 1e-3;
            let mut d = StepByStepSta::new(StaConfig::default());
            let mut worst = 0.0f64;
            let mut r_prev = [0.0; 2];
            for k in 0..=20_000 {
                let t = k as f64 * h;
                let p = a * (w * t + ph).sin();
                let e = d.update(t, [p, -p], r_prev);
                let j = -a * w * w * w * (w * t + ph).cos();
                r_prev = [j, -j];
                if t > 10.0 {
                    worst = worst.max((e.d1_m_s[0] - a * w * (w * t + ph).cos()).abs());
                }
                proptest::prop_assert!(e.d1_m_s[0].is_finite() && e.d2_m_s2[0].is_finite());
            }
            proptest::prop_assert!(worst <= 2.0 * h * a * w * w + 1e-6, "worst {worst}");
        }
    }

    #[test]
    fn levant_estimates_derivatives() {
        let e = run(
            &mut LevantRed::new(LevantConfig {
                lipschitz: 2.0,
                ..Default::default()
            }),
            1e-3,
            0.0,
            false,
        );
        // Levant's accuracy ~ λ L h^{3-i}: with L = 2, h = 1 ms, a few 1e-3 on ζ'' at most.
        assert!(e.0 < 1e-2 && e.1 < 5e-2, "{e:?}");
    }
}
