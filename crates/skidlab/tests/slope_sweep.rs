//! Issue 17: `skidlab sweep --slope` over `scenarios/slope-circle.toml` (the paper circle on a
//! plane rising along +y, `robust` on rapier, 20 s per case), and the flags' bad values.

mod common;

/// Measured on asphalt (μ 0.8), the same runs as the 2.5° sweep of docs/terrain.md:
///
/// | slope | ground slope (mean) | `flat_ground` (4.57°) | level model, 0.1 s | slope model, 0.1 s | level, 1 s | slope, 1 s | static loads (slope model) |
/// |---|---|---|---|---|---|---|---|
/// | 0° | 0.005° | holds | not evaluated | 1.6 mm holds | – | 2.3 cm | 2.2 % holds |
/// | 5° | 5.006° | violated | 3.7 mm holds | 1.7 mm holds | 28.7 cm | 3.8 cm | 2.2 % holds |
/// | 10° | 10.011° | violated | 6.6 mm holds | 1.6 mm holds | 56.2 cm | 5.5 cm | 2.4 % holds |
/// | 15° | 15.017° | violated | 9.3 mm **violated** | 1.6 mm holds | 84.1 cm | 7.0 cm | 2.9 % holds |
///
/// The contact plane's slope is the ground's to 0.02° (the tyres' f32 contact points); the
/// level model's short prediction fails between 10° and 15° while the slope model's holds; at
/// 1 s the level model is 7 to 12 times further off. `robust` ends within 4 cm at each angle
/// (6 mm on level ground).
#[test]
fn a_sweep_over_the_slope_finds_where_the_flat_ground_assumption_fails() {
    let root = common::root();
    let out = common::temp_path("slope-sweep");
    let (code, text) = common::skidlab(&[
        "sweep",
        root.join("scenarios/slope-circle.toml")
            .to_str()
            .expect("utf-8"),
        "--mu",
        "0.8:0.8:0.1",
        "--slope",
        "0:15:5",
        "--controller",
        "robust",
        "--duration",
        "20",
        "--jobs",
        "2",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(code, 0, "{text}");
    let (h, rows) = skidlab::sweep::read_csv(&out.join("sweep.csv")).expect("sweep.csv");
    assert_eq!(
        &h[..6],
        [
            "case",
            "mu",
            "speed_m_s",
            "slope_deg",
            "validated_with",
            "completed"
        ]
    );
    let col = |n: &str| {
        h.iter()
            .position(|x| x == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    let (slope, flat, level, model, loads, fe) = (
        col("slope_deg"),
        col("flat_ground_verdict"),
        col("prediction_planar_level_0.1s_verdict"),
        col("prediction_planar_0.1s_verdict"),
        col("static_loads_verdict"),
        col("final_error_robust_m"),
    );
    let ground = col("flat_ground_mean");
    assert_eq!(rows.len(), 4);
    for r in rows.values() {
        let a: f64 = r[slope].parse().expect("slope");
        let g: f64 = r[ground].parse().expect("ground slope");
        assert!((g - a).abs() < 0.05, "contact plane {g}° on a {a}° slope");
        let want_flat = if a < 4.57 { "holds" } else { "violated" };
        assert_eq!(r[flat], want_flat, "flat_ground at {a}°");
        assert_eq!(r[model], "holds", "slope model's 0.1 s prediction at {a}°");
        assert_eq!(r[loads], "holds", "static loads (slope model) at {a}°");
        let want_level = match a {
            0.0 => "not-evaluated",
            x if x < 12.0 => "holds",
            _ => "violated",
        };
        assert_eq!(
            r[level], want_level,
            "level model's 0.1 s prediction at {a}°"
        );
        let e: f64 = r[fe].parse().expect("final error");
        assert!(e < 0.06, "robust's final error {e} m at {a}°");
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.meta.json")).expect("meta"))
            .expect("json");
    assert_eq!(meta["slope_range"], "0..15 (4 values)");
    let png = std::fs::read(out.join("validity.png")).expect("validity.png");
    assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000);
    let _ = std::fs::remove_dir_all(&out);
}

/// A slope beyond 45°, `--roughness` on a scenario without a rough ground, and two second axes
/// at once are input errors (exit 2) that name the flag.
#[test]
fn bad_geometry_flags_name_the_flag() {
    let out = common::temp_path("slope-sweep-bad");
    let o = out.to_str().expect("utf-8");
    for (args, needle) in [
        (vec!["--slope", "0:50:25"], "--slope"),
        (vec!["--roughness", "0:0.01:0.005"], "--roughness"),
        (
            vec!["--slope", "0:10:5", "--speed", "0.2:0.4:0.2"],
            "--speed",
        ),
    ] {
        let mut a = vec![
            "sweep",
            "scenarios/paper-circle.toml",
            "--mu",
            "0.8:0.8:0.1",
            "--out",
            o,
        ];
        a.extend(args);
        let (code, text) = common::skidlab(&a);
        assert_eq!(code, 2, "{a:?}: {text}");
        assert!(text.contains(needle), "{a:?}: {text}");
        assert!(!text.contains("panicked"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// On a 10° slope (asphalt, 20 s, `robust` on rapier), the level model's load and residual
/// verdicts are violated where the slope model's hold. Measured in the per-preset sweeps of
/// docs/terrain.md (1° steps): the level model's static loads first fail at 8°, its residual
/// at 4°; the slope model's at 17° and 18°. Here, at 10°: the level model's loads are off by a
/// mean 0.274 (threshold 0.25; violated 77 % of the time), its ‖f̂‖² 993 N² (f⁺ 651 N²; 73 %);
/// the slope model's 0.024 (1 %) and 135 N² (0.9 %).
#[test]
fn on_a_10_degree_slope_the_level_models_loads_fail_and_the_slope_models_hold() {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("scenarios/slope-circle.toml")).expect("read");
    let verdicts = |model: &str| -> (String, String) {
        let t = common::with_absolute_robot(&text)
            .replace("angle_deg = 5.0", "angle_deg = 10.0")
            .replace("model = \"slope\"", &format!("model = \"{model}\""));
        let path = common::temp_path(&format!("slope10-{model}.toml"));
        std::fs::write(&path, t).expect("write");
        let json = common::temp_path(&format!("slope10-{model}.json"));
        let v = common::validate_json(&path, "20", &json);
        let _ = std::fs::remove_file(&path);
        let verdict = |name: &str| {
            common::assumption(&v, name)["verdict"]
                .as_str()
                .unwrap_or_else(|| panic!("{name}: no verdict"))
                .to_string()
        };
        (verdict("static_loads"), verdict("bounded_residual"))
    };
    assert_eq!(verdicts("slope"), ("holds".into(), "holds".into()));
    assert_eq!(verdicts("flat"), ("violated".into(), "violated".into()));
}

/// `validate --slope` tilts any scenario's ground: the paper circle on 10° (10 s) reads a
/// contact plane of 10.01° (flat ground violated) and reports the level model's predictions
/// (1 s: 0.62 m on average against the slope model's 0.066 m, measured; the bound is a third
/// of that ratio).
#[test]
fn validate_slope_tilts_any_scenario() {
    let json = common::temp_path("validate-slope.json");
    let v = common::validate_json_with(
        &common::root().join("scenarios/paper-circle.toml"),
        "10",
        &["--slope", "10"],
        &json,
    );
    let flat = common::assumption(&v, "flat_ground");
    assert_eq!(flat["verdict"], "violated");
    let g = flat["mean"].as_f64().expect("mean");
    assert!((g - 10.0).abs() < 0.05, "contact plane {g}°");
    let level = common::mean_of(&v, "prediction_planar_level_1s");
    let slope = common::mean_of(&v, "prediction_planar_1s");
    assert!(
        level > 3.0 * slope,
        "level {level} m vs slope model {slope} m"
    );
}
