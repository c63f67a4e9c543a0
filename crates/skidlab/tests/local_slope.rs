//! Issue 17: on a shaped ground the validator also predicts with the planar model on the local
//! slope (the plane through the wheels' contact points at each restart, held over the horizon,
//! with the quasi-static load transfer; spec sec. 2b), beside the level planar model.

mod common;

/// `validate SCENARIO --duration D --json` (robust on rapier): the report.
fn validate(scenario: &str, duration_s: &str) -> serde_json::Value {
    let json = common::temp_path(&format!("local-slope-{scenario}.json"));
    let path = common::root().join(format!("scenarios/{scenario}.toml"));
    common::validate_json(&path, duration_s, &json)
}

/// Measured (mean position error of the restarted planar model, level / on the local slope):
///
/// | scenario | 0.5 s | 1 s |
/// |---|---|---|
/// | `ramp-climb.toml` (10° ramp, 12 s) | 6.64 cm / 0.76 cm | 27.8 cm / 4.75 cm |
/// | `rough-grass-circle.toml` (1 cm RMS, 20 s) | 1.31 cm / 0.54 cm | 4.89 cm / 2.05 cm |
/// | `curb-crossing.toml` (3 cm step, 10 s) | 2.59 cm / 3.27 cm | 9.78 cm / 8.43 cm |
///
/// The local slope is the term the planar model needs on a ramp (1 s error divided by 5.9) and
/// on rough ground (by 2.4); at a curb, where the ground is a step and not a slope, it does not
/// help. Bounds: the ratios at 1 s at most 0.3 (ramp) and 0.6 (rough), and the level model's
/// errors within a factor 2 of the measured ones (so the comparison is with the same runs).
#[test]
fn the_local_slope_is_what_the_planar_model_needs_on_a_ramp_and_on_rough_ground() {
    // The scenarios' own durations, those of the measurements.
    for (scenario, duration_s, ratio, level_1s) in [
        ("ramp-climb", "12", 0.3, 0.278),
        ("rough-grass-circle", "20", 0.6, 0.0489),
    ] {
        let v = validate(scenario, duration_s);
        let (level, local) = (
            common::mean_of(&v, "prediction_planar_1s"),
            common::mean_of(&v, "prediction_planar_local_1s"),
        );
        assert!(
            local < ratio * level,
            "{scenario}: local {local} m vs level {level} m"
        );
        assert!(
            level > 0.5 * level_1s && level < 2.0 * level_1s,
            "{scenario}: level model {level} m at 1 s (measured {level_1s} m)"
        );
    }
    // Level ground has no local-slope series.
    let flat = validate("paper-circle", "10");
    let names: Vec<&str> = flat["validation"]["assumptions"]
        .as_array()
        .expect("assumptions")
        .iter()
        .filter_map(|a| a["name"].as_str())
        .collect();
    assert!(
        !names
            .iter()
            .any(|n| n.contains("local") || n.contains("level")),
        "{names:?}"
    );
}
