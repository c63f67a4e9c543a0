//! `[physics] side_coupling = "chain"`: the two wheels of a side chained in the rapier plant
//! (docs/physics.md, "Side coupling"). On `scenarios/dem-hillside-chain.toml` the hill unloads a
//! wheel; chained, its spin stays that of the other wheel of its side, the chain passes its
//! torque on, and the run that stops unchained at 13.958 s completes. The thresholds come from
//! the runs measured in docs/physics.md (the numbers are in the comments); each test prints
//! what it measured.

use skidlab::runner::run_single;
use skidlab::{Overrides, RunSpec};
use skidlab_core::{ControllerChoice, ControllerKind, Plant, PlantKind, WheelTorques};
use skidlab_physics::{DriveMode, RapierPlant, SideCoupling};

mod common;

/// What the probe records after every advance.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t_s: f64,
    /// Wheel spin rates relative to the chassis (FL, FR, RL, RR) [rad/s].
    spin_rad_s: [f64; 4],
    /// Normal loads (FL, FR, RL, RR) [N].
    load_n: [f64; 4],
    /// Chain torque on each side's front wheel (left, right) [N m].
    chain_nm: [f64; 2],
    /// The side torques held over the advance (left, right) [N m].
    tau_nm: [f64; 2],
}

/// `robust` on rapier through the runner on `scenario` for `duration_s`, with the probe.
fn probe_run(scenario: &str, duration_s: f64) -> (skidlab::RunRecord, Vec<Sample>, RunSpec) {
    let ov = Overrides {
        duration_s: Some(duration_s),
        ..Overrides::default()
    };
    let spec = RunSpec::load(&common::root().join(scenario), &ov).expect("scenario resolves");
    let inner = spec.make_rapier(DriveMode::Torque).expect("rapier plant");
    // The wheels after every advance.
    let mut probe = common::RecordingPlant::new(inner, |p: &RapierPlant, tau: &WheelTorques| {
        let t = p.truth();
        Sample {
            t_s: t.t_s,
            spin_rad_s: t.wheel_speed_rad_s.unwrap_or([f64::NAN; 4]),
            load_n: t.normal_load_n.unwrap_or([f64::NAN; 4]),
            chain_nm: p.chain_torque_nm().unwrap_or([f64::NAN; 2]),
            tau_nm: [tau.tau_l_nm, tau.tau_r_nm],
        }
    });
    let ctl: ControllerChoice = ControllerKind::Robust.into();
    let rec = run_single(&spec, PlantKind::Rapier, &mut probe, &ctl, &mut []).expect("run");
    (rec, probe.samples, spec)
}

/// Largest |w_front − w_rear| over both sides of the samples in `keep` [rad/s].
fn worst_mismatch(s: &[Sample], keep: impl Fn(&Sample) -> bool) -> f64 {
    s.iter()
        .filter(|x| keep(x))
        .flat_map(|x| [(0, 2), (1, 3)].map(|(f, r)| (x.spin_rad_s[f] - x.spin_rad_s[r]).abs()))
        .fold(0.0, f64::max)
}

/// Over the hill of `scenarios/dem-hillside-chain.toml` wheels leave the ground (the FR
/// wheel in 1407 of the 30000 samples, between 13.0 and 19.8 s; RL and RR too); chained, each
/// keeps the spin of the other wheel of its side, and the chain passes its torque on.
///
/// Measured (robust, 30 s): completed; front − rear spin difference of a side at most
/// 0.059 rad/s (at 13.434 s, the RL wheel off the ground; 1.4 % of the side's spin), rms 9.4e-4,
/// 99th percentile 1.9e-3 rad/s. While the FR wheel is off the ground its chain torque is
/// −τ_R/2 within 1.4 % on average (the wheel's drive goes to the RR wheel). Unchained
/// (dem-hillside.toml, the same controller) the run stops at 13.958 s (its last sample; the plant left its envelope at 13.959 s) with the FR wheel 906
/// rad/s faster than the RR wheel (499 rad/s by 13 s). Bounds: 0.2 rad/s and 5 % for the
/// chained run, 50 rad/s by 13 s for the unchained one.
#[test]
fn chained_wheels_keep_one_spin_over_the_hill_and_the_run_completes() {
    let (rec, s, spec) = probe_run("scenarios/dem-hillside-chain.toml", 30.0);
    assert_eq!(spec.physics.side_coupling, SideCoupling::Chain);
    assert!(rec.metrics.completed, "{:?}", rec.error);
    let off: Vec<&Sample> = s.iter().filter(|x| x.load_n[1] == 0.0).collect();
    let worst = worst_mismatch(&s, |_| true);
    let worst_off = worst_mismatch(&s, |x| x.load_n.contains(&0.0));
    let chain_rel = off
        .iter()
        .map(|x| (x.chain_nm[1] / (-0.5 * x.tau_nm[1]) - 1.0).abs())
        .sum::<f64>()
        / off.len().max(1) as f64;
    let (first, last) = (
        off.first().map_or(f64::NAN, |x| x.t_s),
        off.last().map_or(f64::NAN, |x| x.t_s),
    );
    println!(
        "chained: rms {:.5} m, largest spin mismatch {worst:.3e} rad/s ({worst_off:.3e} with a \
         wheel off the ground); FR off the ground in {} samples, {first:.3}..{last:.3} s, chain \
         torque / (−τ_R/2) − 1 mean |.| {chain_rel:.3e}",
        rec.metrics.rms_error_m,
        off.len()
    );
    assert!(
        off.len() > 500,
        "the hill unloads the FR wheel: {} samples",
        off.len()
    );
    assert!(worst < 0.2, "spin mismatch {worst} rad/s");
    assert!(
        chain_rel < 0.05,
        "chain torque against -tau_R/2: {chain_rel}"
    );

    let (free, s_free, _) = probe_run("scenarios/dem-hillside.toml", 30.0);
    let free_worst = worst_mismatch(&s_free, |x| x.t_s <= 13.0);
    println!(
        "unchained: completed {}, last sample {:?} s, spin mismatch by 13 s {free_worst:.1} rad/s",
        free.metrics.completed,
        s_free.last().map(|x| x.t_s)
    );
    assert!(!free.metrics.completed);
    assert!(free_worst > 50.0, "unchained mismatch {free_worst}");
}

/// `skidlab run scenarios/dem-hillside-chain.toml` exits 0 with every plant's run completed.
///
/// Measured (30 s): rapier rms error 0.01173 m, largest error over the last 10 s 8.05 mm,
/// settled below 5 cm at 0.679 s, peak torque 3.954 N m; planar rms 0.00952 m, reduced
/// 0.00944 m (as dem-hillside.toml: the analytic plants have no wheels to chain). Bounds:
/// rapier rms within 1.5 cm and final error within 2 cm.
#[test]
fn the_dem_hillside_chain_scenario_runs_to_its_end() {
    let out = common::fresh_dir("side-coupling-hill");
    let o = out.to_str().expect("utf-8");
    let (code, text) = common::skidlab(&[
        "run",
        "scenarios/dem-hillside-chain.toml",
        "--controller",
        "robust",
        "--out",
        o,
    ]);
    assert_eq!(code, 0, "{text}");
    let m = common::read_json(&out.join("metrics.json"));
    let _ = std::fs::remove_dir_all(&out);
    let runs = m["runs"].as_array().expect("runs");
    let plants: Vec<&str> = runs.iter().filter_map(|r| r["plant"].as_str()).collect();
    assert_eq!(plants, ["reduced", "planar", "rapier"]);
    for r in runs {
        assert_eq!(r["completed"], true, "{r}");
        assert_eq!(r["t_end_s"].as_f64(), Some(30.0), "{r}");
    }
    let rapier = &runs[2];
    let rms = rapier["rms_error_m"].as_f64().expect("rms");
    let fin = rapier["final_error_m"].as_f64().expect("final");
    println!("rapier rms {rms} m, final {fin} m");
    assert!(rms < 0.015, "rapier rms {rms}");
    assert!(fin < 0.02, "rapier final error {fin}");
}

/// Wheels of a side whose axles are not parallel cannot be chained: the scenario's key is
/// refused before anything runs, at its line (exit 2), naming the joints and the angle
/// (probe: `check` passed it and `run --plant all` ran the analytic plants first, then refused
/// it as "not a skid-steer vehicle"). The same robot runs unchained.
#[test]
fn a_chain_on_axles_that_are_not_parallel_is_refused_at_its_key() {
    let dir = common::fresh_dir("chain-toe");
    let urdf = std::fs::read_to_string(common::root().join("robots/p3at.urdf")).expect("p3at");
    // The rear left wheel toed in by 1° (0.01745 rad; the URDF reader takes a wheel axle
    // within 1.15° of the lateral axis, the chain within 0.5° of its side's other axle).
    let toed = urdf.replace(
        "<origin xyz=\"-0.13 0.2 0\" rpy=\"0 0 0\"/>",
        "<origin xyz=\"-0.13 0.2 0\" rpy=\"0 0 0.01745\"/>",
    );
    assert_ne!(toed, urdf, "the rear left joint was toed");
    let robot = dir.join("toed.urdf");
    std::fs::write(&robot, toed).expect("write");
    let robot_line = format!("robot = \"{}\"", robot.display());
    let sc = common::paper_circle_with(
        &dir,
        "chain.toml",
        &[
            ("robot = \"../robots/p3at.urdf\"", robot_line.as_str()),
            (
                "plants = [\"reduced\", \"planar\"]",
                "plants = [\"rapier\"]",
            ),
        ],
    );
    let text = std::fs::read_to_string(&sc).expect("scenario")
        + "\n[physics]\nside_coupling = \"chain\"\n";
    std::fs::write(&sc, text).expect("write");
    let path = sc.to_str().expect("utf-8");
    let (code, out) = common::skidlab(&["check", path]);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("physics.side_coupling = \"chain\"")
            && out.contains(
                "`front_left_wheel_joint` and `rear_left_wheel_joint` are 1.00 deg apart"
            )
            && out.contains("chain.toml:"),
        "{out}"
    );
    let out_dir = dir.join("out");
    let out_arg = out_dir.to_str().expect("utf-8");
    let args = common::plant_args("run", path, "all", "robust", "1", &["--out", out_arg]);
    let (code, out) = common::skidlab(&args);
    assert_eq!(code, 2, "{out}");
    assert!(!out_dir.join("metrics.json").exists(), "nothing ran: {out}");
    // `drive`, which reads no scenario, is refused by the plant: an option the vehicle cannot
    // take, not a URDF that is no skid-steer vehicle.
    let (code, out) = common::skidlab(&[
        "drive",
        "--robot",
        robot.to_str().expect("utf-8"),
        "--terrain",
        "asphalt",
        "--torque",
        "1,1",
        "--duration",
        "1",
        "--side-coupling",
        "chain",
    ]);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("invalid option: side coupling `chain` on")
            && out.contains("are 1.00 deg apart")
            && !out.contains("not a skid-steer"),
        "{out}"
    );
    // Unchained, the same robot runs.
    let unchained = std::fs::read_to_string(&sc)
        .expect("scenario")
        .replace("side_coupling = \"chain\"", "side_coupling = \"none\"");
    std::fs::write(&sc, unchained).expect("write");
    let (code, out) = common::skidlab(&["check", path]);
    assert_eq!(code, 0, "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[physics] pgs_iterations` reaches the rapier options (default 1, rapier's); the heavy-wheel
/// warning points to it (docs/physics.md: the Rover Robotics Mega on ice needed 4).
#[test]
fn pgs_iterations_reach_the_rapier_options() {
    let dir = common::fresh_dir("pgs");
    let sc = common::paper_circle_with(&dir, "pgs.toml", &[]);
    let ov = Overrides::default();
    let spec = RunSpec::load(&sc, &ov).expect("resolves");
    assert_eq!(spec.physics.pgs_iterations, 1);
    let text =
        std::fs::read_to_string(&sc).expect("scenario") + "\n[physics]\npgs_iterations = 4\n";
    std::fs::write(&sc, text).expect("write");
    let spec = RunSpec::load(&sc, &ov).expect("resolves");
    assert_eq!(spec.physics.pgs_iterations, 4);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `drive` takes the physics keys as flags: `--side-coupling chain` runs the chained plant
/// (its table is rapier's against the planar model, as unchained); `--pgs-iterations` and
/// `--side-coupling` values are checked, an unknown name with the valid ones.
#[test]
fn drive_takes_the_side_coupling_and_pgs_flags() {
    let args = |extra: &[&'static str]| -> Vec<&'static str> {
        let flags = [
            ("--robot", "robots/p3at.urdf"),
            ("--terrain", "asphalt"),
            ("--torque", "1,1.5"),
            ("--duration", "1"),
        ];
        common::with_flags(&["drive", "--json"], &flags, extra)
    };
    let (code, out, err) = common::skidlab_out(&args(&["--side-coupling", "chain"]));
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert!(
        v["rapier"]["v_x_m_s"].as_f64().is_some_and(|x| x > 0.0),
        "{out}"
    );
    let (code, _, err) = common::skidlab_out(&args(&["--pgs-iterations", "0"]));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("`--pgs-iterations`: expected 1 to 100"),
        "{err}"
    );
    let (code, _, err) = common::skidlab_out(&args(&["--side-coupling", "belt"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("none, chain"), "{err}");
}
