//! Numbers in messages: short and exact (`1e308`, `5e-324`, `0.001`), never 309 digits.

/// Formats a value for a message: plain decimal between 1e-4 and 1e15 in magnitude (as `{}`
/// prints it), otherwise scientific (`{:e}`); both print the shortest digits that read back
/// to the same value. NaN and infinities print as `NaN`, `inf`, `-inf`.
pub fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// [`short`] for each element, in brackets: `[1, 2e20]`.
pub fn short_list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| short(*x)).collect();
    format!("[{}]", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extremes_are_short_and_round_trip() {
        assert_eq!(short(1e308), "1e308");
        assert_eq!(short(5e-324), "5e-324");
        assert_eq!(short(-1e300), "-1e300");
        assert_eq!(short(0.001), "0.001");
        assert_eq!(short(2.5), "2.5");
        assert_eq!(short(0.0), "0");
        assert_eq!(short(f64::NAN), "NaN");
        assert_eq!(short(f64::NEG_INFINITY), "-inf");
        assert_eq!(short_list(&[1.0, 2e20]), "[1, 2e20]");
        for v in [1e308, 5e-324, 1.234_567_890_123e-7, 123.456, 9.99e14, 1e15] {
            assert_eq!(short(v).parse::<f64>().ok(), Some(v));
        }
    }
}
