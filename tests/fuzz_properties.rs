//! Issue 8: property tests over the scenario parser, the URDF reader and the controller math.
//! Nothing may panic on any input; finite poses give finite, bounded torques.

use proptest::prelude::*;
use skidlab::Overrides;
use skidlab_core::PoseSample;
use skidlab_tests::{repo, setup};

fn paper_text() -> String {
    std::fs::read_to_string(repo("scenarios/paper-circle.toml")).expect("scenario")
}

fn p3at_text() -> String {
    std::fs::read_to_string(repo("robots/p3at.urdf")).expect("urdf")
}

/// Applies byte-level edits (delete, insert, replace) at positions given as fractions.
fn mutate(src: &str, edits: &[(u8, f64, char)]) -> String {
    let mut s: Vec<char> = src.chars().collect();
    for (kind, at, c) in edits {
        if s.is_empty() {
            s.push(*c);
            continue;
        }
        let i = ((*at * s.len() as f64) as usize).min(s.len() - 1);
        match kind % 3 {
            0 => {
                s.remove(i);
            }
            1 => s.insert(i, *c),
            _ => s[i] = *c,
        }
    }
    s.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Any mutation of a valid scenario parses or gives an error; never a panic. The error
    /// names the file.
    #[test]
    fn scenario_parser_never_panics(edits in proptest::collection::vec((0u8..3, 0.0f64..1.0, proptest::char::any()), 1..12)) {
        let text = mutate(&paper_text(), &edits);
        let path = repo("scenarios/fuzzed.toml");
        if let Err(e) = skidlab_scenario::Scenario::parse(&path, text) {
            prop_assert!(e.to_string().contains("fuzzed.toml"), "{e}");
        }
    }

    /// Numbers anywhere in the scenario (including NaN, inf, negative) parse or give an error.
    #[test]
    fn scenario_numbers_never_panic(v in proptest::num::f64::ANY, key in 0usize..8) {
        // Every key is a line of the paper scenario (a key that is not would test nothing).
        let keys = ["duration_s", "sample_period_s", "rtol", "radius_m", "omega_rad_s", "gamma", "t2_star_s", "eps_sgn_m_s"];
        let text = paper_text();
        let k = keys[key];
        let line = text.lines().find(|l| l.starts_with(&format!("{k} ="))).map(String::from);
        prop_assert!(line.is_some(), "`{k}` is not a line of the paper scenario");
        if let Some(line) = line {
            let lit = if v.is_nan() { "nan".to_string() } else if v.is_infinite() { if v > 0.0 { "inf".into() } else { "-inf".into() } } else { format!("{v:?}") };
            let text = text.replace(&line, &format!("{k} = {lit}"));
            if let Err(e) = skidlab_scenario::Scenario::parse(&repo("scenarios/x.toml"), text) {
                prop_assert!(e.to_string().contains("x.toml"), "{e}");
            }
        }
    }

    /// Numbers in the ground's keys of the terrain scenarios (issue 17: slope angle and
    /// direction, ramp and step geometry, the rough surface) resolve to a run or give an error
    /// naming the file, through the whole resolve (the rough surface is generated, the ramp
    /// checked); never a panic.
    #[test]
    fn ground_numbers_never_panic(v in prop_oneof![proptest::num::f64::ANY, -2.0f64..60.0, 0.0f64..0.05], which in 0usize..10) {
        let cases = [
            ("slope-circle", "angle_deg"),
            ("slope-circle", "uphill_deg"),
            ("ramp-climb", "angle_deg"),
            ("ramp-climb", "height_m"),
            ("ramp-climb", "direction_deg"),
            ("curb-crossing", "height_m"),
            ("rough-grass-circle", "rms_height_m"),
            ("rough-grass-circle", "correlation_length_m"),
            ("rough-grass-circle", "cell_m"),
            ("curb-crossing", "direction_deg"),
        ];
        let (sc, k) = cases[which];
        let text = std::fs::read_to_string(repo(&format!("scenarios/{sc}.toml"))).expect("scenario");
        let line = text.lines().find(|l| l.starts_with(&format!("{k} ="))).map(String::from);
        prop_assert!(line.is_some(), "`{k}` is not a line of {sc}.toml");
        if let Some(line) = line {
            let lit = if v.is_nan() { "nan".to_string() } else if v.is_infinite() { if v > 0.0 { "inf".into() } else { "-inf".into() } } else { format!("{v:?}") };
            let text = text.replacen(&line, &format!("{k} = {lit}"), 1);
            let path = repo("scenarios/fuzzed-ground.toml");
            match skidlab_scenario::Scenario::parse(&path, text) {
                Err(e) => prop_assert!(e.to_string().contains("fuzzed-ground.toml"), "{e}"),
                Ok(scenario) => {
                    if let Err(e) = skidlab::resolve(&scenario, &Overrides::default()) {
                        let m = e.to_string();
                        prop_assert!(m.contains("fuzzed-ground.toml") || m.contains(k), "{m}");
                    }
                }
            }
        }
    }

    /// Any mutation of a valid URDF gives a vehicle or an error naming the source; never a panic.
    #[test]
    fn urdf_reader_never_panics(edits in proptest::collection::vec((0u8..3, 0.0f64..1.0, proptest::char::any()), 1..12)) {
        let text = mutate(&p3at_text(), &edits);
        if let Err(e) = skidlab_urdf::parse_vehicle(&text, "fuzzed.urdf") {
            prop_assert!(e.to_string().contains("fuzzed.urdf"), "{e}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Bounded, finite pose sequences (a random walk within ±10 m, headings within ±4π) give
    /// finite torques for every controller, bounded by 1e4 N m (the P3-AT's own peak is below
    /// 10 N m on the paper circle; 1e4 only excludes blow-ups).
    #[test]
    fn finite_poses_give_finite_bounded_torques(
        steps in proptest::collection::vec((-0.01f64..0.01, -0.01f64..0.01, -0.05f64..0.05), 200..600),
        ctl in 0usize..7,
    ) {
        let s = setup("scenarios/paper-circle.toml", &Overrides::default());
        let name = skidlab_core::ControllerKind::ALL[ctl];
        let mut c = s.make_controller(&name.into()).expect("controller");
        let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
        for (k, (dx, dy, dth)) in steps.iter().enumerate() {
            x = (x + dx).clamp(-10.0, 10.0);
            y = (y + dy).clamp(-10.0, 10.0);
            th = (th + dth).clamp(-4.0 * std::f64::consts::PI, 4.0 * std::f64::consts::PI);
            let pose = PoseSample { k: k as u64, t_s: k as f64 * 1e-3, x_m: x, y_m: y, theta_rad: th };
            let (tau, _) = c.update(&pose);
            prop_assert!(tau.is_finite(), "{name} at k = {k}: {tau:?}");
            prop_assert!(tau.tau_l_nm.abs() < 1e4 && tau.tau_r_nm.abs() < 1e4, "{name} at k = {k}: {tau:?}");
        }
    }
}
