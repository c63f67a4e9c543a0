//! Reference trajectories of the output point D with analytic derivatives up to the third
//! (spec sec. 7).

use serde::{Deserialize, Serialize};

pub use crate::block::RefSample;

/// A reference trajectory: the scenario's `[trajectory]` table, tagged by `kind`
/// (`circle`, `figure-eight`, `lane-change`), and the loop's reference block.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Trajectory {
    /// Circle ζ* = centre + ρ (cos(Ω t + φ), sin(Ω t + φ)) (paper eq. 2).
    Circle {
        /// Centre [m] (default (0, 0)).
        #[serde(default)]
        centre_m: [f64; 2],
        /// Radius ρ [m].
        radius_m: f64,
        /// Angular rate Ω [rad/s] (positive: counter-clockwise).
        omega_rad_s: f64,
        /// Phase φ at t = 0 [rad] (default 0).
        #[serde(default)]
        phase_rad: f64,
    },
    /// Figure-eight (lemniscate of Gerono): ζ* = centre + (a sin Ω t, (a/2) sin 2Ω t).
    FigureEight {
        /// Centre [m] (default (0, 0)).
        #[serde(default)]
        centre_m: [f64; 2],
        /// Half width a [m].
        half_width_m: f64,
        /// Rate Ω [rad/s]; one lap takes 2π/Ω.
        omega_rad_s: f64,
    },
    /// Straight line along +x at constant speed from `start_m`, with a lane change of
    /// `offset_m` in y that starts at `t_start_s` and lasts `duration_s`, shaped by the
    /// 7th-order smoothstep (continuous jerk).
    LaneChange {
        /// Start point [m] (default (0, 0)).
        #[serde(default)]
        start_m: [f64; 2],
        /// Speed along x [m/s].
        speed_m_s: f64,
        /// Lateral offset of the new lane [m].
        offset_m: f64,
        /// Start time of the change [s].
        t_start_s: f64,
        /// Duration of the change [s].
        duration_s: f64,
    },
}

/// 7th-order smoothstep s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ on [0, 1] and its derivatives in τ.
fn smoothstep7(tau: f64) -> [f64; 4] {
    if tau <= 0.0 {
        return [0.0; 4];
    }
    if tau >= 1.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let t = tau;
    let t2 = t * t;
    let t3 = t2 * t;
    let t4 = t3 * t;
    [
        t4 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3),
        t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3),
    ]
}

impl crate::block::Reference for Trajectory {
    fn eval(&self, t_s: f64) -> RefSample {
        Trajectory::eval(self, t_s)
    }
}

impl Trajectory {
    /// The paper's circle (spec sec. 7): ρ 2 m about the origin at Ω 0.2 rad/s, phase 0.
    pub fn paper_circle() -> Self {
        Trajectory::Circle {
            centre_m: [0.0, 0.0],
            radius_m: 2.0,
            omega_rad_s: 0.2,
            phase_rad: 0.0,
        }
    }

    /// Evaluates ζ* and its derivatives at `t_s`.
    pub fn eval(&self, t_s: f64) -> RefSample {
        match *self {
            Trajectory::Circle {
                centre_m,
                radius_m: r,
                omega_rad_s: w,
                phase_rad,
            } => {
                let (s, c) = (w * t_s + phase_rad).sin_cos();
                RefSample {
                    p_m: [centre_m[0] + r * c, centre_m[1] + r * s],
                    d1_m_s: [-r * w * s, r * w * c],
                    d2_m_s2: [-r * w * w * c, -r * w * w * s],
                    d3_m_s3: [r * w * w * w * s, -r * w * w * w * c],
                }
            }
            Trajectory::FigureEight {
                centre_m,
                half_width_m: a,
                omega_rad_s: w,
            } => {
                let (s1, c1) = (w * t_s).sin_cos();
                let (s2, c2) = (2.0 * w * t_s).sin_cos();
                let b = 0.5 * a;
                let w2 = 2.0 * w;
                RefSample {
                    p_m: [centre_m[0] + a * s1, centre_m[1] + b * s2],
                    d1_m_s: [a * w * c1, b * w2 * c2],
                    d2_m_s2: [-a * w * w * s1, -b * w2 * w2 * s2],
                    d3_m_s3: [-a * w * w * w * c1, -b * w2 * w2 * w2 * c2],
                }
            }
            Trajectory::LaneChange {
                start_m,
                speed_m_s: v,
                offset_m,
                t_start_s,
                duration_s,
            } => {
                let tau = (t_s - t_start_s) / duration_s;
                let s = smoothstep7(tau);
                let d = duration_s;
                RefSample {
                    p_m: [start_m[0] + v * t_s, start_m[1] + offset_m * s[0]],
                    d1_m_s: [v, offset_m * s[1] / d],
                    d2_m_s2: [0.0, offset_m * s[2] / (d * d)],
                    d3_m_s3: [0.0, offset_m * s[3] / (d * d * d)],
                }
            }
        }
    }

    /// Largest speed along the trajectory [m/s] (sampled over `horizon_s`).
    pub fn max_speed_m_s(&self, horizon_s: f64) -> f64 {
        let n = 2000;
        (0..=n)
            .map(|i| {
                let d = self.eval(horizon_s * i as f64 / n as f64).d1_m_s;
                d[0].hypot(d[1])
            })
            .fold(0.0, f64::max)
    }

    /// True for a circle (overshoot is defined for circles only).
    pub fn circle(&self) -> Option<([f64; 2], f64)> {
        match *self {
            Trajectory::Circle {
                centre_m, radius_m, ..
            } => Some((centre_m, radius_m)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_derivatives(tr: &Trajectory) {
        let h = 1e-4;
        for i in 0..50 {
            let t = 0.37 * i as f64;
            let a = tr.eval(t - h);
            let b = tr.eval(t + h);
            let m = tr.eval(t);
            for j in 0..2 {
                let fd1 = (b.p_m[j] - a.p_m[j]) / (2.0 * h);
                let fd2 = (b.d1_m_s[j] - a.d1_m_s[j]) / (2.0 * h);
                let fd3 = (b.d2_m_s2[j] - a.d2_m_s2[j]) / (2.0 * h);
                assert!((fd1 - m.d1_m_s[j]).abs() < 1e-6, "{tr:?} d1 at {t}");
                assert!((fd2 - m.d2_m_s2[j]).abs() < 1e-6, "{tr:?} d2 at {t}");
                assert!((fd3 - m.d3_m_s3[j]).abs() < 1e-5, "{tr:?} d3 at {t}");
            }
        }
    }

    #[test]
    fn analytic_derivatives_match_finite_differences() {
        check_derivatives(&Trajectory::paper_circle());
        check_derivatives(&Trajectory::FigureEight {
            centre_m: [1.0, -1.0],
            half_width_m: 3.0,
            omega_rad_s: 0.15,
        });
        check_derivatives(&Trajectory::LaneChange {
            start_m: [0.0, 0.0],
            speed_m_s: 0.5,
            offset_m: 1.5,
            t_start_s: 5.0,
            duration_s: 6.0,
        });
    }
}
