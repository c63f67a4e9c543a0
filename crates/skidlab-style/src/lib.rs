//! Presentation conventions shared by the rerun recording (`skidlab-viz`) and the figures
//! (`skidlab-report`), so that a run has the same colour in both. Pure presentation: no
//! simulation crate depends on it.

/// RGB colour of a run: one hue per plant (rapier orange, planar blue, reduced green, others
/// grey) and one shade per controller: `adaptive` the plain hue, each other controller of
/// [`CONTROLLER_SHADES`] mixed towards white (positive) or black (negative), so no two
/// controllers on one plant share a colour.
pub fn run_rgb(plant: &str, controller: &str) -> [u8; 3] {
    let base: [u8; 3] = match plant {
        "rapier" => [230, 110, 30],
        "planar" => [40, 110, 220],
        "reduced" => [30, 160, 80],
        _ => [140, 140, 140],
    };
    let mix = CONTROLLER_SHADES
        .iter()
        .find(|(c, _)| *c == controller)
        .map_or(0.6, |(_, m)| *m);
    base.map(|v| {
        let v = f64::from(v);
        let out = if mix >= 0.0 {
            v + mix * (255.0 - v)
        } else {
            v * (1.0 + mix)
        };
        out.round().clamp(0.0, 255.0) as u8
    })
}

/// Shade of each controller: the fraction mixed towards white (> 0) or black (< 0); a
/// controller not listed gets 0.6.
pub const CONTROLLER_SHADES: [(&str, f64); 7] = [
    ("adaptive", 0.0),
    ("state-feedback", 0.5),
    ("robust", -0.45),
    ("cascade", 0.75),
    ("dob", -0.7),
    ("integral", 0.25),
    ("icr-adaptive", -0.25),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controllers_on_one_plant_have_distinct_colours() {
        for plant in ["rapier", "planar", "reduced", "other"] {
            let mut seen: Vec<[u8; 3]> = Vec::new();
            for (c, _) in CONTROLLER_SHADES {
                let rgb = run_rgb(plant, c);
                assert!(!seen.contains(&rgb), "{plant}/{c} repeats {rgb:?}");
                seen.push(rgb);
            }
        }
        assert_eq!(run_rgb("planar", "adaptive"), [40, 110, 220]);
    }
}
