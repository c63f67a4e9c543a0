//! Numbers in messages: short and exact (`1e308`, `5e-324`, `0.001`), never 309 digits; and
//! numbers in tables: rounded ([`rounded`]), the full precision staying in JSON and CSV.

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

/// Formats a value for a CSV cell: as `{}` prints it (shortest round-trip digits, plain
/// decimal), except from 1e21 and below 1e-21 in magnitude, where that would be hundreds of
/// digits (a diverging run's 1e300), scientific (`{:e}`). Both read back to the same value.
pub fn csv(v: f64) -> String {
    let a = v.abs();
    if a.is_finite() && a != 0.0 && !(1e-21..1e21).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// [`short`] for each element, in brackets: `[1, 2e20]`.
pub fn short_list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| short(*x)).collect();
    format!("[{}]", parts.join(", "))
}

/// Formats a value for a fixed-width table column or a message: `decimals` places (`{:.N}`) up to 1e9 in
/// magnitude, scientific with three places beyond (a torque of 1e308 N m is `1.000e308`,
/// not 309 digits). NaN and infinities as `{}` prints them.
pub fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() >= 1e9 {
        format!("{v:.3e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// Formats a value for a table or a line meant for people: rounded to `sig` significant
/// digits (at least 1) with trailing zeros dropped, so that floating-point noise does not
/// show (`50.00000000000001` → `50`, `0.4000000000000001` → `0.4`, `-3.0` → `-3`);
/// scientific below 1e-4 and from 1e15 in magnitude; NaN as `n/a`, infinities as `inf`,
/// `-inf`. Tables use this; JSON and CSV keep the full precision.
pub fn rounded(v: f64, sig: usize) -> String {
    let sig = sig.clamp(1, 17);
    if v.is_nan() {
        return "n/a".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e15).contains(&a) {
        let s = format!("{:.*e}", sig - 1, v);
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{e}", trim_zeros(m));
    }
    let mag = a.log10().floor() as i32;
    let decimals = (sig as i32 - 1 - mag).max(0) as usize;
    let s = trim_zeros(&format!("{v:.decimals$}")).to_string();
    if s == "-0" { "0".into() } else { s }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_cells_are_short_and_exact() {
        // As `{}` prints them in the usual range (timeseries.csv stays byte for byte)...
        for v in [
            0.0,
            -0.0,
            1.5,
            1e-7,
            123456.789,
            1e20,
            1e-20,
            f64::NAN,
            f64::INFINITY,
        ] {
            assert_eq!(csv(v), format!("{v}"));
        }
        // ...and scientific where that would be hundreds of digits.
        assert_eq!(csv(1e300), "1e300");
        assert_eq!(csv(-2.5e-300), "-2.5e-300");
        for v in [
            1e300,
            -2.5e-300,
            1e21,
            9.99e-22,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            assert_eq!(csv(v).parse::<f64>(), Ok(v));
        }
    }

    #[test]
    fn fixed_keeps_table_widths() {
        assert_eq!(fixed(12.34567, 3), "12.346");
        assert_eq!(fixed(-999_999_999.0, 1), "-999999999.0");
        assert_eq!(fixed(1e308, 3), "1.000e308");
        assert_eq!(fixed(-2.5e12, 5), "-2.500e12");
        assert_eq!(fixed(f64::NAN, 3), "NaN");
    }

    #[test]
    fn rounded_hides_floating_point_noise() {
        assert_eq!(rounded(50.00000000000001, 6), "50");
        assert_eq!(rounded(0.4000000000000001, 6), "0.4");
        assert_eq!(rounded(0.30000000000000004, 6), "0.3");
        assert_eq!(rounded(-3.0, 6), "-3");
        assert_eq!(rounded(3.5, 6), "3.5");
        assert_eq!(rounded(1234567.0, 3), "1234567");
        assert_eq!(rounded(0.123456789, 4), "0.1235");
        assert_eq!(rounded(-0.00001, 6), "-1e-5");
        assert_eq!(rounded(2.5e-7, 3), "2.5e-7");
        assert_eq!(rounded(f64::NAN, 3), "n/a");
        assert_eq!(rounded(f64::INFINITY, 3), "inf");
        assert_eq!(rounded(0.0, 3), "0");
    }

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
