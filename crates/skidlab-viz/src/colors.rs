//! Colours: one hue per plant and a shade per controller (`skidlab_style`), and a μ
//! colour map.

/// RGBA colour of a run: [`skidlab_style::run_rgb`], opaque.
pub(crate) fn run_color(plant: &str, controller: &str) -> [u8; 4] {
    let [r, g, b] = skidlab_style::run_rgb(plant, controller);
    [r, g, b, 255]
}

/// The same colour with an alpha.
pub(crate) fn with_alpha(c: [u8; 4], a: u8) -> [u8; 4] {
    [c[0], c[1], c[2], a]
}

/// Packs RGBA into rerun's 0xRRGGBBAA.
pub(crate) fn rgba(c: [u8; 4]) -> u32 {
    u32::from_be_bytes(c)
}

/// Ground colour of a friction coefficient: pale blue (ice, μ ≤ 0.1) through sand to dark
/// asphalt grey (μ ≥ 1).
pub(crate) fn mu_color(mu: f64) -> [u8; 4] {
    let stops: [(f64, [f64; 3]); 3] = [
        (0.1, [190.0, 225.0, 250.0]),
        (0.5, [215.0, 190.0, 140.0]),
        (1.0, [80.0, 80.0, 85.0]),
    ];
    let m = if mu.is_finite() { mu } else { 0.5 };
    let c = if m <= stops[0].0 {
        stops[0].1
    } else if m >= stops[2].0 {
        stops[2].1
    } else {
        let (a, b) = if m <= stops[1].0 {
            (stops[0], stops[1])
        } else {
            (stops[1], stops[2])
        };
        let s = (m - a.0) / (b.0 - a.0);
        [0, 1, 2].map(|k| a.1[k] + s * (b.1[k] - a.1[k]))
    };
    [c[0] as u8, c[1] as u8, c[2] as u8, 255]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mu_map_is_monotone_in_darkness() {
        let l = |mu: f64| mu_color(mu)[..3].iter().map(|&v| u32::from(v)).sum::<u32>();
        assert!(l(0.05) > l(0.5) && l(0.5) > l(1.2));
        assert_eq!(rgba([1, 2, 3, 4]), 0x0102_0304);
        assert_ne!(
            run_color("rapier", "adaptive"),
            run_color("rapier", "state-feedback")
        );
    }
}
