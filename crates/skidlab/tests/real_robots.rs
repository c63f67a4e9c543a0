//! Every URDF of `../shared/robots-real/` (manufacturers' and communities' files, unchanged)
//! through `params`, `drive` and `run`. Skipped, with a message, when the folder is absent.
//!
//! Thresholds are the targets; the figures measured when they were set are in the
//! comments.

mod common;
use common::{real_dir, skidlab_out as skidlab};

/// (file, extra flags, wheel radius [m] for the drive input).
const ROBOTS: &[(&str, &[&str], f64)] = &[
    ("husky.urdf", &[], 0.1651),
    ("jackal.urdf", &[], 0.098),
    ("pioneer3at.urdf", &[], 0.111),
    ("scout_mini.urdf", &["--wheel-radius", "0.08"], 0.08),
    ("leo_sim.urdf", &[], 0.0625),
];

fn file(dir: &std::path::Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// `skidlab ARGS FLAGS` (a robot's extra flags last), which must exit 0: its stdout (`name`
/// names the robot in a failure).
fn ok_with(name: &str, args: &[&str], flags: &[&str]) -> String {
    let args = [args, flags].concat();
    let (code, out, err) = skidlab(&args);
    assert_eq!(code, 0, "{name}: {out}{err}");
    out
}

/// `check(file name, extra flags, wheel radius, path)` on each of [`ROBOTS`]; nothing when the
/// folder is absent.
fn each_robot(check: impl Fn(&str, &[&str], f64, &str)) {
    let Some(dir) = real_dir() else { return };
    for (name, flags, r) in ROBOTS {
        check(name, flags, *r, &file(&dir, name));
    }
}

/// `run scenarios/paper-circle.toml --robot ROBOT --plant P --controller robust` and then
/// `extra`.
fn circle_robust_args<'a>(robot: &'a str, plant: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let run = [
        "run",
        "scenarios/paper-circle.toml",
        "--robot",
        robot,
        "--plant",
        plant,
        "--controller",
        "robust",
    ];
    [&run[..], extra].concat()
}

#[test]
fn params_shows_tree_wheels_locks_and_warnings() {
    each_robot(|name, flags, _, f| {
        let out = ok_with(name, &["params", f, "--json"], flags);
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        common::assert_keys(
            &v,
            &[
                "mass_kg",
                "tree",
                "wheels",
                "locked_joints",
                "warnings",
                "lateral_offset_m",
            ],
            name,
        );
        let wheels = v["wheels"].as_array().expect("wheels");
        assert_eq!(wheels.len(), 4);
        for w in wheels {
            for k in ["joint", "side", "radius_m", "axis_sign", "contact_point_m"] {
                assert!(w.get(k).is_some(), "{name}: wheel lacks {k}");
            }
        }
        let out = ok_with(name, &["params", f], flags);
        for k in ["merged tree:", "wheels:", "locked joints", "warnings:"] {
            assert!(out.contains(k), "{name}: table lacks {k}:\n{out}");
        }
    });
}

#[test]
fn scout_mini_without_its_mesh_is_a_clear_error() {
    let Some(dir) = real_dir() else { return };
    let f = file(&dir, "scout_mini.urdf");
    for args in [
        vec!["params", f.as_str()],
        circle_robust_args(&f, "rapier", &[]),
    ] {
        let (code, out, err) = skidlab(&args);
        assert_eq!(code, 2, "{out}{err}");
        assert!(
            err.contains("wheel.dae") && err.contains("--wheel-radius"),
            "{err}"
        );
    }
}

/// `drive --wheel-speed` at rim speeds 0.3 and 0.6 m/s (left, right) for 4 s on asphalt:
/// rapier's yaw rate within 5 % of the ideal Coulomb steady state with rapier's loads.
#[test]
fn drive_yaw_rate_agrees_with_coulomb() {
    each_robot(|name, flags, r, f| {
        let speeds = format!("{},{}", 0.3 / r, 0.6 / r);
        let extra: [&str; 5] = ["--wheel-speed", &speeds, "--duration", "4", "--json"];
        let out = ok_with(name, &common::robot_drive_args(f, &extra), flags);
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        let w = v["rapier"]["omega_rad_s"].as_f64().expect("w");
        let wc = v["coulomb"]["omega_rad_s"].as_f64().expect("wc");
        println!(
            "{name}: rapier {w:.5} rad/s, coulomb {wc:.5} rad/s, {:+.2} %",
            100.0 * (w / wc - 1.0)
        );
        assert!(
            (w / wc - 1.0).abs() < 0.05,
            "{name}: rapier {w} vs coulomb {wc}"
        );
    });
}

/// `run scenarios/paper-circle.toml --robot FILE --plant all --controller robust` completes
/// on every robot, and `robust` on rapier ends below 5 cm (asphalt).
#[test]
fn paper_circle_robust_on_every_robot() {
    each_robot(|name, flags, _, f| {
        let out_dir = common::temp_path(&format!("real-{}", name.trim_end_matches(".urdf")));
        let od = out_dir.display().to_string();
        let args = circle_robust_args(f, "all", &["--out", od.as_str()]);
        ok_with(name, &args, flags);
        let m = common::read_json(&out_dir.join("metrics.json"));
        let runs = m["runs"].as_array().expect("runs");
        assert_eq!(runs.len(), 3, "{name}");
        for r in runs {
            let plant = r["plant"].as_str().unwrap_or("");
            let e = r["final_error_m"].as_f64().unwrap_or(f64::NAN);
            println!("{name}: robust on {plant}: final error {e:.4} m");
            if plant == "rapier" {
                assert!(e < 0.05, "{name}: robust on rapier ends {e} m off");
            }
        }
        let _ = std::fs::remove_dir_all(&out_dir);
    });
}
