//! sin θ and cos θ near a reference heading by the angle-addition formula.
//!
//! Within one control sample the heading moves by |ω| dt (10⁻³ rad at 1 rad/s), yet every
//! derivative evaluation of an analytic plant needs sin θ and cos θ (15-30 per sample). A
//! [`HeadingRef`] calls `sin_cos` once, at the sample's start, and gives the others as
//! sin(θ₀ + δ) = s₀ cos δ + c₀ sin δ with Taylor polynomials of sin δ and cos δ, whose
//! truncation error is below 3e-17 for |δ| ≤ 0.1 rad; beyond that it calls `sin_cos`.

/// sin/cos of θ₀, for headings θ close to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingRef {
    theta0_rad: f64,
    sin0: f64,
    cos0: f64,
}

// Taylor coefficients of sin and cos: (−1)^k / (2k+1)! and (−1)^k / (2k)!.
const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5040.0;
const S9: f64 = 1.0 / 362_880.0;
const C2: f64 = -0.5;
const C4: f64 = 1.0 / 24.0;
const C6: f64 = -1.0 / 720.0;
const C8: f64 = 1.0 / 40_320.0;
const C10: f64 = -1.0 / 3_628_800.0;

/// Largest |θ − θ₀| [rad] served by the polynomials.
pub const MAX_DELTA_RAD: f64 = 0.1;

impl HeadingRef {
    /// The reference heading θ₀ [rad].
    pub fn new(theta0_rad: f64) -> Self {
        let (sin0, cos0) = theta0_rad.sin_cos();
        Self {
            theta0_rad,
            sin0,
            cos0,
        }
    }

    /// (sin θ, cos θ).
    #[inline]
    pub fn sin_cos(&self, theta_rad: f64) -> (f64, f64) {
        let d = theta_rad - self.theta0_rad;
        if d.abs() > MAX_DELTA_RAD || !d.is_finite() {
            return theta_rad.sin_cos();
        }
        if d == 0.0 {
            return (self.sin0, self.cos0);
        }
        // sin d to d⁹ (next term d¹¹/11! ≤ 2.6e-19 at 0.1), cos d to d¹⁰ (next d¹²/12!), in
        // Horner form with the Taylor coefficients as constants (no divisions).
        let d2 = d * d;
        let sd = d + d * d2 * (S3 + d2 * (S5 + d2 * (S7 + d2 * S9)));
        let cd = 1.0 + d2 * (C2 + d2 * (C4 + d2 * (C6 + d2 * (C8 + d2 * C10))));
        (
            self.sin0 * cd + self.cos0 * sd,
            self.cos0 * cd - self.sin0 * sd,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Agreement with libm within 3 ulps of 1 (two rounded products of the rounded s₀, c₀)
        /// over the served range and beyond it (the fallback).
        #[test]
        fn matches_libm(theta0 in -10.0f64..10.0, d in -0.2f64..0.2) {
            let h = HeadingRef::new(theta0);
            let (s, c) = h.sin_cos(theta0 + d);
            let (s_ref, c_ref) = (theta0 + d).sin_cos();
            prop_assert!((s - s_ref).abs() < 3.0 * f64::EPSILON, "sin {s} vs {s_ref}");
            prop_assert!((c - c_ref).abs() < 3.0 * f64::EPSILON, "cos {c} vs {c_ref}");
        }
    }

    #[test]
    fn far_headings_fall_back_to_libm() {
        let h = HeadingRef::new(0.3);
        assert_eq!(h.sin_cos(2.0), 2.0f64.sin_cos());
        assert_eq!(h.sin_cos(0.3), 0.3f64.sin_cos());
        assert!(h.sin_cos(f64::NAN).0.is_nan());
    }
}
