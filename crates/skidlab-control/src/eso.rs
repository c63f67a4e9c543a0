//! Linear extended-state observers (ESO) on chains of integrators, discretised exactly, shared
//! by the robust controllers (issue 9).
//!
//! An ESO treats everything the model leaves out as one more state of the chain and estimates
//! it from the measurement (J. Han, "From PID to active disturbance rejection control", IEEE
//! Trans. Industrial Electronics 56(3), 2009). Its gains follow Gao's bandwidth
//! parameterisation: all observer poles at one place, set by a single bandwidth ω_o (Z. Gao,
//! "Scaling and bandwidth-parameterization based controller tuning", Proc. American Control
//! Conference, 2003). Here the poles are placed for the discrete-time observer directly, at
//! z = exp(−ω_o T_s), so the sampled observer has the bandwidth it is given at any T_s.
//!
//! Model of each axis, n states x_1 … x_n:
//! x_i' = x_{i+1} (i < n), x_n' = 0, and a known input u added to x_{k}' at the input index k.
//! With k = n − 2 the last state is the lumped disturbance ("extended state"); with k = n − 1
//! there is no extended state and the observer is a linear tracking differentiator with a known
//! input. The measured output is x_1.
//!
//! The multi-axis observer shares its gains across axes. For two axes that are the world
//! components of one planar vector, the top state may be declared *body-fixed*: at every
//! prediction it is rotated by the heading increment, so a disturbance that is constant in the
//! body frame (the ICR offset's effect on a circle) is an equilibrium of the observer and is
//! estimated without lag.

use serde::Serialize;

/// Largest chain length supported.
pub const MAX_STATES: usize = 5;

/// A configuration that cannot make an observer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EsoError {
    /// n outside 2..=MAX_STATES or the input index outside 0..n.
    #[error("chain of {n} states with input at index {input_index} is not supported")]
    Shape {
        /// Number of states.
        n: usize,
        /// Input index.
        input_index: usize,
    },
    /// Bandwidth or sample period not finite and positive.
    #[error("bandwidth {bandwidth_rad_s} rad/s and sample period {sample_period_s} s must be > 0")]
    Rate {
        /// ω_o [rad/s].
        bandwidth_rad_s: f64,
        /// T_s [s].
        sample_period_s: f64,
    },
    /// The pole placement failed (observability matrix singular).
    #[error("observer pole placement failed")]
    Placement,
}

/// Settings of a chain observer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EsoConfig {
    /// n: number of states of each axis (2..=5).
    pub n_states: usize,
    /// k: index (0-based) of the state whose derivative receives the known input.
    pub input_index: usize,
    /// ω_o: observer bandwidth [rad/s]; all n poles at z = exp(−ω_o T_s).
    pub bandwidth_rad_s: f64,
}

type Mat = [[f64; MAX_STATES]; MAX_STATES];

/// Discrete linear observer of `AXES` identical chains of integrators (current-estimator form:
/// predict with the model and the held input, then correct with the new measurement).
#[derive(Debug, Clone)]
pub struct ChainEso<const AXES: usize> {
    cfg: EsoConfig,
    sample_period_s: f64,
    phi: Mat,
    gamma: [f64; MAX_STATES],
    gain: [f64; MAX_STATES],
    x: [[f64; MAX_STATES]; AXES],
    initialised: bool,
}

fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

fn mat_mul(a: &Mat, b: &Mat, n: usize) -> Mat {
    let mut c = [[0.0; MAX_STATES]; MAX_STATES];
    for i in 0..n {
        for j in 0..n {
            c[i][j] = (0..n).map(|l| a[i][l] * b[l][j]).sum();
        }
    }
    c
}

/// Solves the n×n system m x = b by Gaussian elimination with partial pivoting.
fn solve(mut m: Mat, mut b: [f64; MAX_STATES], n: usize) -> Option<[f64; MAX_STATES]> {
    for col in 0..n {
        let piv = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[piv][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..n {
            let f = m[row][col] / m[col][col];
            for k in col..n {
                m[row][k] -= f * m[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; MAX_STATES];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| m[i][k] * x[k]).sum();
        x[i] = (b[i] - s) / m[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

impl<const AXES: usize> ChainEso<AXES> {
    /// Builds the observer for sample period T_s; the gains place all poles of the error map
    /// e⁺ = (I − L C) Φ e at exp(−ω_o T_s) (Ackermann's formula on the pair (Φ, C Φ)).
    pub fn new(cfg: EsoConfig, sample_period_s: f64) -> Result<Self, EsoError> {
        let n = cfg.n_states;
        if !(2..=MAX_STATES).contains(&n) || cfg.input_index >= n {
            return Err(EsoError::Shape {
                n,
                input_index: cfg.input_index,
            });
        }
        let t = sample_period_s;
        if !(cfg.bandwidth_rad_s.is_finite()
            && cfg.bandwidth_rad_s > 0.0
            && t.is_finite()
            && t > 0.0)
        {
            return Err(EsoError::Rate {
                bandwidth_rad_s: cfg.bandwidth_rad_s,
                sample_period_s,
            });
        }
        // Φ = exp(A T) of the chain: Φ_ij = T^(j−i) / (j−i)!, j ≥ i.
        let mut phi = [[0.0; MAX_STATES]; MAX_STATES];
        for i in 0..n {
            for j in i..n {
                phi[i][j] = t.powi((j - i) as i32) / factorial(j - i);
            }
        }
        // Γ = ∫0^T exp(A s) e_k ds: Γ_i = T^(k+1−i) / (k+1−i)!, i ≤ k.
        let mut gamma = [0.0; MAX_STATES];
        for (i, g) in gamma.iter_mut().enumerate().take(cfg.input_index + 1) {
            let p = cfg.input_index + 1 - i;
            *g = t.powi(p as i32) / factorial(p);
        }
        // Observability matrix of (Φ, C Φ): rows C Φ^(i+1).
        let mut o = [[0.0; MAX_STATES]; MAX_STATES];
        let mut pw = phi;
        for row in o.iter_mut().take(n) {
            row[..n].copy_from_slice(&pw[0][..n]);
            pw = mat_mul(&pw, &phi, n);
        }
        // q(Φ) = (Φ − p I)^n.
        let p = (-cfg.bandwidth_rad_s * t).exp();
        let mut shifted = phi;
        for (i, row) in shifted.iter_mut().enumerate().take(n) {
            row[i] -= p;
        }
        let mut q = [[0.0; MAX_STATES]; MAX_STATES];
        for (i, row) in q.iter_mut().enumerate().take(n) {
            row[i] = 1.0;
        }
        for _ in 0..n {
            q = mat_mul(&q, &shifted, n);
        }
        let mut en = [0.0; MAX_STATES];
        en[n - 1] = 1.0;
        let y = solve(o, en, n).ok_or(EsoError::Placement)?;
        let mut gain = [0.0; MAX_STATES];
        for (i, g) in gain.iter_mut().enumerate().take(n) {
            *g = (0..n).map(|j| q[i][j] * y[j]).sum();
        }
        if !gain.iter().all(|g| g.is_finite()) {
            return Err(EsoError::Placement);
        }
        Ok(Self {
            cfg,
            sample_period_s,
            phi,
            gamma,
            gain,
            x: [[0.0; MAX_STATES]; AXES],
            initialised: false,
        })
    }

    /// [`ChainEso::new`] of a chain of `n_states` with the input at `input_index`.
    pub fn chain(
        n_states: usize,
        input_index: usize,
        bandwidth_rad_s: f64,
        sample_period_s: f64,
    ) -> Result<Self, EsoError> {
        let cfg = EsoConfig {
            n_states,
            input_index,
            bandwidth_rad_s,
        };
        Self::new(cfg, sample_period_s)
    }

    /// The settings.
    pub fn config(&self) -> &EsoConfig {
        &self.cfg
    }

    /// The correction gains L (discrete, per sample).
    pub fn gains(&self) -> &[f64; MAX_STATES] {
        &self.gain
    }

    /// Sample period [s].
    pub fn sample_period_s(&self) -> f64 {
        self.sample_period_s
    }

    /// State i of axis a (x_1 is index 0).
    pub fn state(&self, axis: usize, i: usize) -> f64 {
        self.x[axis][i]
    }

    /// True once the first measurement has been seen.
    pub fn initialised(&self) -> bool {
        self.initialised
    }

    /// One sample: predict over T_s with the input `u` held (per axis), rotate the top state by
    /// `rotate_top_rad` if given (two-axis observers only; ignored otherwise), then correct
    /// with the measurements `y`. The first call with finite measurements only sets x_1 = y (a
    /// start at rest). A non-finite measurement or input is skipped (the observer predicts
    /// without correcting, or with zero input), so a sensor glitch never poisons the state.
    pub fn update(&mut self, y: [f64; AXES], u: [f64; AXES], rotate_top_rad: Option<f64>) {
        let n = self.cfg.n_states;
        if !self.initialised {
            if !y.iter().all(|v| v.is_finite()) {
                return;
            }
            for a in 0..AXES {
                self.x[a] = [0.0; MAX_STATES];
                self.x[a][0] = y[a];
            }
            self.initialised = true;
            return;
        }
        for a in 0..AXES {
            let x = self.x[a];
            let mut xp = [0.0; MAX_STATES];
            for i in 0..n {
                let ua = if u[a].is_finite() { u[a] } else { 0.0 };
                xp[i] = (i..n).map(|j| self.phi[i][j] * x[j]).sum::<f64>() + self.gamma[i] * ua;
            }
            self.x[a] = xp;
        }
        if let (Some(dth), 2) = (rotate_top_rad.filter(|v| v.is_finite()), AXES) {
            let (s, c) = dth.sin_cos();
            let (x0, x1) = (self.x[0][n - 1], self.x[1][n - 1]);
            self.x[0][n - 1] = c * x0 - s * x1;
            self.x[1][n - 1] = s * x0 + c * x1;
        }
        for a in 0..AXES {
            let e = y[a] - self.x[a][0];
            if e.is_finite() {
                for i in 0..n {
                    self.x[a][i] += self.gain[i] * e;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The discrete error map has all its poles at exp(−ω_o T): its characteristic polynomial
    /// equals (z − p)^n, checked through the trace and the determinant.
    #[test]
    fn poles_are_placed() {
        for (n, k) in [(3, 1), (4, 2), (3, 2), (2, 0)] {
            let t = 1e-3;
            let w = 30.0;
            let eso = ChainEso::<1>::new(
                EsoConfig {
                    n_states: n,
                    input_index: k,
                    bandwidth_rad_s: w,
                },
                t,
            )
            .expect("eso");
            let p = (-w * t).exp();
            // M = (I − L C) Φ.
            let mut m = [[0.0; MAX_STATES]; MAX_STATES];
            for i in 0..n {
                for j in 0..n {
                    m[i][j] = eso.phi[i][j] - eso.gain[i] * eso.phi[0][j];
                }
            }
            let tr: f64 = (0..n).map(|i| m[i][i]).sum();
            assert!((tr - n as f64 * p).abs() < 1e-9, "n {n}: trace {tr}");
            // Power iteration-free check: (M − p I)^n = 0 (nilpotent shift).
            let mut s = m;
            for i in 0..n {
                s[i][i] -= p;
            }
            let mut q = s;
            for _ in 1..n {
                q = mat_mul(&q, &s, n);
            }
            let worst = q.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(worst < 1e-9, "n {n}: residual {worst}");
        }
    }

    /// A constant disturbance on a double integrator is estimated exactly after convergence,
    /// and a body-fixed disturbance of a rotating pair is estimated without lag.
    #[test]
    fn estimates_constant_and_rotating_disturbances() {
        let t = 1e-3;
        let cfg = EsoConfig {
            n_states: 3,
            input_index: 1,
            bandwidth_rad_s: 20.0,
        };
        let mut eso = ChainEso::<2>::new(cfg, t).expect("eso");
        let mut plain = ChainEso::<2>::new(cfg, t).expect("eso");
        // Plant: p'' = u + R(θ) d_b, θ = 0.2 t, d_b = (0.3, −0.1), u = sin t.
        let (mut p, mut v) = ([0.0f64; 2], [0.0f64; 2]);
        let h = 1e-5;
        let mut worst = (0.0f64, 0.0f64);
        let mut u_prev = [0.0; 2];
        for k in 0..20_000 {
            let tk = k as f64 * t;
            // The observers see the input held over the sample that just ended.
            eso.update(p, u_prev, Some(0.2 * t));
            plain.update(p, u_prev, None);
            if tk > 10.0 {
                // The disturbance the plant applied over the last sample (θ at its start).
                let (s, c) = (0.2 * (tk - t)).sin_cos();
                let d = [0.3 * c + 0.1 * s, 0.3 * s - 0.1 * c];
                worst.0 = worst.0.max((eso.state(0, 2) - d[0]).abs());
                worst.1 = worst.1.max((plain.state(0, 2) - d[0]).abs());
            }
            let u = [tk.sin(), (0.5 * tk).cos()];
            let (s, c) = (0.2 * tk).sin_cos();
            let d = [0.3 * c + 0.1 * s, 0.3 * s - 0.1 * c];
            for _ in 0..100 {
                for j in 0..2 {
                    v[j] += h * (u[j] + d[j]);
                    p[j] += h * v[j];
                }
            }
            u_prev = u;
        }
        eprintln!(
            "rotating-state error {:.2e}, constant-state error {:.2e}",
            worst.0, worst.1
        );
        // Measured: 6.8e-5 with the rotating state (the plant's own Euler sub-steps), 9.4e-3
        // without: the lag of a constant-disturbance model behind a rotating disturbance.
        assert!(worst.0 < 2e-4, "{worst:?}");
        assert!(worst.1 > 10.0 * worst.0, "{worst:?}");
    }
}
