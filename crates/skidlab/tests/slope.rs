//! Issue 17, a tilted ground plane: the planar model with the slope (in-plane gravity, loads on
//! cos α with the quasi-static load transfer; spec sec. 2b) predicts rapier on `scenarios/slope-circle.toml` (5°, rising along +y)
//! far better than the level model, and `robust` still tracks there.

mod common;

use common::mean_of;

fn validate(scenario: &std::path::Path, tag: &str) -> serde_json::Value {
    let json =
        std::env::temp_dir().join(format!("skidlab-slope-{tag}-{}.json", std::process::id()));
    common::validate_json(scenario, "20", &json)
}

/// The scenario with `edit` applied, in the temp folder with its robot's absolute path.
fn variant(tag: &str, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("scenarios/slope-circle.toml")).expect("read");
    assert!(text.contains("model = \"slope\"") && text.contains("\"../robots/p3at.urdf\""));
    let text = common::with_absolute_robot(&edit(&text));
    let path =
        std::env::temp_dir().join(format!("skidlab-slope-{tag}-{}.toml", std::process::id()));
    std::fs::write(&path, text).expect("write the variant");
    path
}

/// Measured (20 s, robust on rapier), mean over the run:
///
/// | planar model | 1 s prediction | static-load deviation | residual ‖f̂‖² |
/// |---|---|---|---|
/// | slope with load transfer (default) | 0.038 m | 2.2 % | 189 N² |
/// | slope, `load_transfer = false` | 0.036 m | 13.9 % | 328 N² |
/// | level (`model = "flat"`) | 0.287 m | 13.9 % | 486 N² |
///
/// The in-plane gravity is what the prediction needs (ratio 0.13 to the level model); the
/// quasi-static load transfer brings the model's wheel loads to rapier's (2.2 % against
/// 13.9 %) and halves the residual, but does not improve the 1 s prediction (0.038 against
/// 0.036 m): what is left there is not the loads. `robust`'s largest error over the last 10 s
/// is 3.9 cm (1.4 cm over the last 10 s of the scenario's 40 s: it assumes level ground, so
/// the slope is a disturbance that turns with the heading, and its integral settles it
/// slowly). The bounds leave a factor of about 2 on each, and the prediction bound between the
/// two slope variants is the 2 mm they differ by, times 2.5.
#[test]
fn the_slope_model_predicts_rapier_and_the_level_model_does_not() {
    let root = common::root();
    let with = validate(&root.join("scenarios/slope-circle.toml"), "slope");
    let flat_path = variant("flat", |t| {
        t.replace("model = \"slope\"", "model = \"flat\"")
    });
    let flat = validate(&flat_path, "flat");
    let _ = std::fs::remove_file(&flat_path);
    let bare_path = variant("bare", |t| {
        t.replace(
            "model = \"slope\"",
            "model = \"slope\"\nload_transfer = false",
        )
    });
    let bare = validate(&bare_path, "bare");
    let _ = std::fs::remove_file(&bare_path);
    let e_slope = mean_of(&with, "prediction_planar_1s");
    let e_flat = mean_of(&flat, "prediction_planar_1s");
    let e_bare = mean_of(&bare, "prediction_planar_1s");
    assert!(e_slope < 0.08, "slope model 1 s error {e_slope} m");
    assert!(
        e_slope < 0.3 * e_flat,
        "slope {e_slope} m vs level {e_flat} m"
    );
    assert!(
        (e_slope - e_bare).abs() < 0.005,
        "the transfer changed the 1 s prediction: {e_slope} m vs {e_bare} m without"
    );
    let (l_slope, l_bare) = (
        mean_of(&with, "static_loads"),
        mean_of(&bare, "static_loads"),
    );
    assert!(
        l_slope < 0.05 && l_bare > 0.1,
        "load deviation with the transfer {l_slope}, without {l_bare}"
    );
    let (r_slope, r_bare) = (
        mean_of(&with, "bounded_residual"),
        mean_of(&bare, "bounded_residual"),
    );
    assert!(r_slope < 0.75 * r_bare, "residual {r_slope} vs {r_bare} N²");
    let final_error = with["run"]["final_error_m"].as_f64().expect("final error");
    assert!(
        final_error < 0.08,
        "robust ends {final_error} m off on the slope"
    );
}
