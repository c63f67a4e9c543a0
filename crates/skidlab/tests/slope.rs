//! Issue 17, a tilted ground plane: the planar model with the slope (in-plane gravity, loads on
//! cos α; spec sec. 2b) predicts rapier on `scenarios/slope-circle.toml` (5°, rising along +y)
//! far better than the level model, and `robust` still tracks there.

mod common;

fn mean_of(v: &serde_json::Value, name: &str) -> f64 {
    v["validation"]["assumptions"]
        .as_array()
        .expect("assumptions")
        .iter()
        .find(|a| a["name"] == name)
        .and_then(|a| a["mean"].as_f64())
        .unwrap_or_else(|| panic!("{name} missing"))
}

fn validate(scenario: &std::path::Path, tag: &str) -> serde_json::Value {
    let json =
        std::env::temp_dir().join(format!("skidlab-slope-{tag}-{}.json", std::process::id()));
    let (code, out) = common::skidlab(&[
        "validate",
        scenario.to_str().expect("utf-8"),
        "--duration",
        "20",
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    assert_eq!(code, 0, "{out}");
    let v = serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    let _ = std::fs::remove_file(&json);
    v
}

/// Measured (20 s, robust on rapier): the mean 1 s prediction error of the planar model is
/// 0.036 m with the slope and 0.287 m with the level model (ratio 0.13); `robust`'s largest
/// error over the last 10 s is 3.9 cm (1.4 cm over the last 10 s of the scenario's 40 s: it
/// assumes level ground, so the slope is a disturbance that turns with the heading, and its
/// integral settles it slowly). The bounds leave a factor of about 2 on each.
#[test]
fn the_slope_model_predicts_rapier_and_the_level_model_does_not() {
    let root = common::root();
    let with = validate(&root.join("scenarios/slope-circle.toml"), "slope");
    // The same scenario with `model = "flat"`, in the temp folder with its robot's absolute path.
    let text = std::fs::read_to_string(root.join("scenarios/slope-circle.toml")).expect("read");
    assert!(text.contains("model = \"slope\"") && text.contains("\"../robots/p3at.urdf\""));
    let robot = root.join("robots/p3at.urdf");
    let flat_text = text
        .replace("model = \"slope\"", "model = \"flat\"")
        .replace(
            "\"../robots/p3at.urdf\"",
            &format!("{:?}", robot.display().to_string()),
        );
    let flat_path =
        std::env::temp_dir().join(format!("skidlab-slope-flat-{}.toml", std::process::id()));
    std::fs::write(&flat_path, flat_text).expect("write the level variant");
    let flat = validate(&flat_path, "flat");
    let _ = std::fs::remove_file(&flat_path);
    let e_slope = mean_of(&with, "prediction_planar_1s");
    let e_flat = mean_of(&flat, "prediction_planar_1s");
    assert!(e_slope < 0.08, "slope model 1 s error {e_slope} m");
    assert!(
        e_slope < 0.3 * e_flat,
        "slope {e_slope} m vs level {e_flat} m"
    );
    let final_error = with["run"]["final_error_m"].as_f64().expect("final error");
    assert!(
        final_error < 0.08,
        "robust ends {final_error} m off on the slope"
    );
}
