//! The command-line interfaces users' scripts rely on: command names, flags and JSON keys.

mod common;
use common::skidlab_out as skidlab;
use common::{root, skidlab_out};

#[test]
fn params_json_has_the_documented_keys() {
    for robot in ["robots/p3at.urdf", "robots/husky.urdf"] {
        let (code, out, err) = skidlab(&["params", robot, "--json"]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        common::assert_keys(
            &v,
            &[
                "mass_kg",
                "yaw_inertia_kgm2",
                "l_front_m",
                "l_rear_m",
                "half_track_m",
                "wheel_radius_m",
                "static_normal_load_n",
            ],
            robot,
        );
        let n = &v["static_normal_load_n"];
        let sum: f64 = ["front_left", "front_right", "rear_left", "rear_right"]
            .iter()
            .map(|k| n[k].as_f64().expect("load"))
            .sum();
        let m = v["mass_kg"].as_f64().expect("mass");
        assert!((sum - m * 9.81).abs() < 1e-9, "{robot}: loads sum {sum}");
    }
}

#[test]
fn run_writes_metrics_and_timeseries_with_the_documented_keys() {
    let dir = std::env::temp_dir().join(format!("skidlab-cli-run-{}", std::process::id()));
    let d = dir.to_string_lossy().to_string();
    let (code, _out, err) = skidlab(&common::circle_args(
        "reduced",
        "both",
        "12",
        &["--out", &d],
    ));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).expect("metrics"))
            .expect("json");
    assert!(v.get("scenario").is_some());
    let runs = v["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 2);
    for r in runs {
        common::assert_keys(
            r,
            &[
                "plant",
                "controller",
                "estimator",
                "rms_error_m",
                "final_error_m",
                "overshoot_m",
                "settling_time_s",
                "control_energy",
                "max_abs_torque_nm",
                "estimator_rms_m",
            ],
            "run",
        );
    }
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries");
    let header = ts.lines().next().expect("header");
    for k in [
        "t_s",
        "plant",
        "controller",
        "x_m",
        "zeta_x_m",
        "ref_x_m",
        "tau_l_nm",
        "k_x_pos",
    ] {
        assert!(header.split(',').any(|h| h == k), "timeseries lacks {k}");
    }
    // 2 runs x (12 s / 10 ms + 1) rows + header.
    assert_eq!(ts.lines().count(), 1 + 2 * 1201);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn drive_json_has_the_documented_keys_and_agrees_with_coulomb() {
    let (code, out, err) = skidlab(&common::drive_args(&[
        "--wheel-speed",
        "2,4",
        "--duration",
        "4",
        "--json",
    ]));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    let keys = [
        "v_x_m_s",
        "v_y_m_s",
        "omega_rad_s",
        "x_icr_m",
        "slip",
        "normal_load_n",
    ];
    for plant in ["rapier", "planar"] {
        common::assert_keys(&v[plant], &keys, plant);
    }
    assert!(v["relative_difference"].get("omega_rad_s").is_some());
    // rapier against the ideal Coulomb steady state: within 5 % (docs/physics.md measures
    // 0.1-0.75 % at steady state; 4 s and the last-quarter average leave a little transient).
    let w = v["rapier"]["omega_rad_s"].as_f64().expect("w");
    let wc = v["coulomb"]["omega_rad_s"].as_f64().expect("wc");
    assert!((w / wc - 1.0).abs() < 0.05, "rapier {w} vs coulomb {wc}");
}

/// `run --out DIR --save FILE.rrd` writes both outputs in full: the recording holds every
/// recorded sample of the run (before the redesign it had none: only the CSV observer reached
/// the loop when both were asked for), and the time series has every `timeseries_every`-th row.
#[test]
fn run_with_out_and_save_records_every_sample() {
    let dir = common::temp_path("out-save");
    let rrd = dir.join("run.rrd");
    common::circle_out_save("reduced", "robust", "2", &dir, &rrd);
    let d = skidlab_viz::inspect::read_rrd(&rrd).expect("the recording decodes");
    // 2 s recorded every 20 ms (the default of --record-every): t = 0, 0.02, ..., 2.0.
    let n = d
        .times
        .get("/world/reduced/robust/vehicle")
        .map_or(0, |t| t.len());
    assert_eq!(n, 101, "entities: {:?}", d.times.keys().collect::<Vec<_>>());
    assert!(d.points_under("/plots") > 0, "no plot samples");
    // 2001 samples at 1 ms, every 10th in the CSV (the scenario's `timeseries_every`).
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries.csv");
    assert_eq!(csv.lines().count(), 1 + 201);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario copied away from the robot it names still runs with `--robot`: the file it
/// names is never read then (probe: the copy was refused, `vehicle.robot`: no such file).
/// Without `--robot` the missing file is named at its key.
#[test]
fn run_with_robot_does_not_need_the_scenarios_own_robot() {
    let dir = common::fresh_dir("robot-override");
    let sc = dir.join("copy.toml");
    std::fs::copy(root().join("scenarios/paper-circle.toml"), &sc).expect("copy");
    let sc = sc.display().to_string();
    let out = dir.join("out").display().to_string();
    let (code, _, err) = skidlab_out(&[
        "run",
        &sc,
        "--robot",
        "robots/husky.urdf",
        "--plant",
        "reduced",
        "--controller",
        "robust",
        "--duration",
        "1",
        "--out",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    let m = common::read_json(&dir.join("out/metrics.json"));
    assert!(
        m["params"]["mass_kg"].as_f64().is_some_and(|kg| kg > 40.0),
        "the Husky's mass: {m}"
    );
    let (code, _, err) = skidlab_out(&["check", &sc]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("vehicle.robot = \"../robots/p3at.urdf\": no such file")
            && err.contains("copy.toml:21:9"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
