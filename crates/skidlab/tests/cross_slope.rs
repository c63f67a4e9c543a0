//! Issue 17: the yaw rate of a steady turn on a slope, rapier against the planar model with the
//! slope term (spec sec. 2b) and the level planar model. `robust` drives rapier round the
//! circle of `slope-circle.toml` (a steady 0.2 rad/s turn that crosses the slope twice a lap);
//! every 0.5 s the two planar models restart from rapier's state and get rapier's torques for
//! 1 s, and their mean yaw rate over the window is compared with rapier's.
//!
//! A second test imposes the wheel speeds instead (the motors of `skidlab drive
//! --wheel-speed`) and compares rapier's steady turn on the slope with the quasi-steady
//! isotropic-Coulomb model with and without the slope term.
//!
//! Constant torques in open loop are no test of this: the vehicle either sticks (yaw rate
//! 0.002 rad/s at τ = (−2, 2) N m) or its wheels spin up (rim speed past 100 m/s within 2 s at
//! (−4, 4)), with nothing steady between (measured on asphalt, 0° to 15°).

use skidlab::{Overrides, RunSpec};
use skidlab_core::{
    ControllerChoice, ControllerKind, Plant, PlantKind, PlantTruth, Slope, WheelTorques,
};
use skidlab_models::PlanarPlant;
use skidlab_models::planar::PlanarModel;
use skidlab_sim::{Flow, Observer, SampleRecord};

/// Every sample's truth and held torques.
#[derive(Default)]
struct Tape(Vec<(PlantTruth, WheelTorques)>);

impl Observer for Tape {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        self.0.push((*rec.truth, *rec.tau));
        Flow::Continue
    }
}

/// `robust` on rapier round the circle on the slope; then, every 0.5 s from 5 s, the planar
/// model (with the slope, and level) restarted from rapier's state and fed rapier's torques for
/// `h_s`: the mean relative error of its mean yaw rate over the window against rapier's.
fn yaw_rate_errors(spec: &RunSpec, h_s: f64) -> (f64, f64, f64) {
    let mut plant = spec.make_plant(PlantKind::Rapier).expect("rapier");
    let mut tape = Tape::default();
    let r = skidlab::runner::run_single(
        spec,
        PlantKind::Rapier,
        plant.as_mut(),
        &ControllerChoice::Builtin(ControllerKind::Robust),
        &mut [&mut tape],
    )
    .expect("run");
    assert!(r.error.is_none(), "{:?}", r.error);
    let ts = spec.sim.sample_period_s;
    let n = (h_s / ts).round() as usize;
    let step = (0.5 / ts).round() as usize;
    let mut errs = [Vec::new(), Vec::new()];
    let mut omega_rapier = Vec::new();
    let mut k0 = (5.0 / ts).round() as usize;
    while k0 + n < tape.0.len() {
        let w_ref: f64 = tape.0[k0 + 1..=k0 + n]
            .iter()
            .map(|(t, _)| t.omega_rad_s)
            .sum::<f64>()
            / n as f64;
        omega_rapier.push(w_ref);
        for (j, terrain) in [spec.terrain, spec.terrain.with_slope(Slope::FLAT)]
            .into_iter()
            .enumerate()
        {
            let mut p = PlanarPlant::from_truth(
                PlanarModel {
                    params: spec.vehicle.params,
                    terrain,
                },
                spec.integrator,
                &tape.0[k0].0,
            );
            let mut sum = 0.0;
            for k in k0..k0 + n {
                p.advance(&tape.0[k].1, ts).expect("planar");
                sum += p.truth().omega_rad_s;
            }
            errs[j].push((sum / n as f64 - w_ref).abs() / w_ref.abs());
        }
        k0 += step;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    (mean(&errs[0]), mean(&errs[1]), mean(&omega_rapier))
}

mod common;

/// `slope-circle.toml` at `angle_deg` with `model`, from rest heading +x across a slope rising
/// along +y, in the temp folder.
fn cross_slope(tag: &str, angle_deg: f64, model: &str) -> RunSpec {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("scenarios/slope-circle.toml")).expect("read");
    assert!(text.contains("angle_deg = 5.0") && text.contains("uphill_deg = 90.0"));
    let text = common::with_absolute_robot(
        &text
            .replace("angle_deg = 5.0", &format!("angle_deg = {angle_deg:?}"))
            .replace("model = \"slope\"", &format!("model = \"{model}\"")),
    );
    let path = std::env::temp_dir().join(format!(
        "skidlab-cross-slope-{tag}-{}.toml",
        std::process::id()
    ));
    std::fs::write(&path, text).expect("write");
    let spec = RunSpec::load(&path, &Overrides::default()).expect("resolve");
    let _ = std::fs::remove_file(&path);
    spec
}

/// Measured (20 s on asphalt, windows from 5 s; mean relative error of the window's mean yaw
/// rate, rapier's mean yaw rate in brackets):
///
/// | slope | 0.5 s windows, slope / level model | 1 s windows | 2 s windows |
/// |---|---|---|---|
/// | 0° (0.2021 rad/s) | 89.8 % / 89.8 % | 92.5 % / 92.5 % | 93.8 % / 93.8 % |
/// | 5° (0.2033 rad/s) | 89.1 % / 91.3 % | 92.1 % / 93.3 % | 93.6 % / 94.3 % |
/// | 10° (0.2068 rad/s) | 88.7 % / 93.7 % | 92.1 % / 95.1 % | 93.6 % / 95.8 % |
///
/// Neither model comes near 5 %, on level ground either: with rapier's torques the planar
/// model nearly stops turning (0.019 rad/s against rapier's 0.254 in the window at 5 s, level).
/// Its lateral friction is μ N sgn(v_y) at full strength whatever the wheel's longitudinal
/// slip (spec sec. 2), while rapier's Coulomb cone shares one μ N between both directions; the
/// wheels slip longitudinally (`no_longitudinal_slip` is violated, mean 18 %, on this run), so
/// rapier's turning resistance is lower and `robust`'s torque difference turns it. The slope
/// term makes the model slightly better (5 points at 10°), the level model slightly worse with
/// the angle. The bounds: more than 80 % off for both (measured ≥ 88 %), and the slope model
/// better than the level one at 10° by at least 1.5 points (measured 3.0).
#[test]
fn neither_planar_model_gets_the_yaw_rate_of_a_turn_on_a_slope() {
    for angle in [0.0, 10.0] {
        let spec = cross_slope("loop", angle, "slope");
        let (e_slope, e_flat, w) = yaw_rate_errors(&spec, 1.0);
        assert!(
            (w - 0.2).abs() < 0.02,
            "rapier's mean yaw rate {w} rad/s at {angle}°"
        );
        assert!(
            e_slope > 0.8 && e_flat > 0.8,
            "{angle}°: slope model {e_slope}, level {e_flat}"
        );
        if angle > 0.0 {
            assert!(
                e_slope + 0.015 < e_flat,
                "{angle}°: slope model {e_slope}, level {e_flat}"
            );
        } else {
            assert_eq!(e_slope, e_flat, "level ground: the two models are the same");
        }
    }
}

/// rapier on the slope with imposed wheel speeds `[l, r]` [rad/s] for 20 s; from 3 s, every
/// 10 ms, the quasi-steady isotropic-Coulomb state at rapier's heading: with the slope (the
/// in-plane gravity m R(θ)ᵀ g_plane as an external force, the slope model's loads with the
/// transfer) and level (static loads, no force). The mean |ω_model − ω_rapier| over the mean
/// |ω_rapier|, for each, and rapier's mean yaw rate.
fn imposed_speed_errors(spec: &RunSpec, l: f64, r: f64) -> (f64, f64, f64) {
    use skidlab_models::coulomb::coulomb_steady_state_with_force;
    let mut plant = spec
        .make_rapier(skidlab_physics::DriveMode::WheelSpeed([l, r, l, r]))
        .expect("rapier");
    let p = spec.vehicle.params;
    let slope = spec.terrain.slope;

    let (mu, f_r) = (spec.terrain.mu, spec.terrain.f_r);
    let (mut e_slope, mut e_level, mut w_sum, mut n) = (0.0, 0.0, 0.0, 0);
    let dt = 1e-3;
    for k in 0..20_000 {
        plant
            .advance(&WheelTorques::default(), dt)
            .expect("rapier advance");
        if k < 3000 || k % 10 != 0 {
            continue;
        }
        let t = plant.truth();
        let [gx, gy] = slope.body_gravity_m_s2(t.theta_rad);
        let force = [p.m() * gx, p.m() * gy, 0.0];
        let with = coulomb_steady_state_with_force(
            &p,
            mu,
            f_r,
            slope.wheel_loads_n(&p, t.theta_rad),
            [l, r, l, r],
            force,
        );
        let level = coulomb_steady_state_with_force(
            &p,
            mu,
            f_r,
            p.static_loads_n(),
            [l, r, l, r],
            [0.0; 3],
        );
        e_slope += (with.omega_rad_s - t.omega_rad_s).abs();
        e_level += (level.omega_rad_s - t.omega_rad_s).abs();
        w_sum += t.omega_rad_s.abs();
        n += 1;
    }
    (e_slope / w_sum, e_level / w_sum, w_sum / n as f64)
}

/// Measured (P3-AT on asphalt, 20 s, from 3 s; mean |ω_model − ω_rapier| / mean |ω_rapier|):
///
/// | slope | wheels (2, 4) rad/s: slope / level model | (1, 3) | (−2, 2) |
/// |---|---|---|---|
/// | 0° (ω 0.398) | 0.79 % / 0.79 % | 0.45 % / 0.45 % | 0.92 % / 0.92 % |
/// | 5° (ω 0.413) | 1.01 % / 6.58 % | 0.52 % / 6.21 % | 0.99 % / 5.00 % |
/// | 10° (ω 0.441) | 0.96 % / 11.17 % | 0.81 % / 11.17 % | 1.43 % / 12.05 % |
/// | 15° (ω 0.460) | 1.31 % / 14.49 % | 1.35 % / 14.51 % | 1.64 % / 16.51 % |
///
/// With the wheel speeds imposed (the drive's motors, as `skidlab drive --wheel-speed`), the
/// steady turn on the slope is what the isotropic-Coulomb model with the slope term predicts,
/// to 1–1.6 %: the in-plane gravity and the load transfer of spec sec. 2b are the right
/// extension. The level model misses rapier's faster turn on the slope (+11 % at 10°). What
/// fails in the torque-driven loop above is the planar model's anisotropic friction, not the
/// slope term. Bounds: the 5 % for the slope model (measured ≤ 1.43 %), the level
/// model more than 8 % off at 10° (measured 11.2 and 12.1 %), equal on level ground.
#[test]
fn the_slope_model_gets_the_yaw_rate_of_a_steady_turn_with_imposed_wheel_speeds() {
    for angle in [0.0, 10.0] {
        let spec = cross_slope("imposed", angle, "slope");
        for (l, r) in [(2.0, 4.0), (-2.0, 2.0)] {
            let (e_slope, e_level, w) = imposed_speed_errors(&spec, l, r);
            assert!(w > 0.3, "rapier's yaw rate {w} rad/s at {angle}°");
            assert!(
                e_slope < 0.05,
                "{angle}°, ({l}, {r}): slope model {e_slope}, level {e_level}"
            );
            if angle > 0.0 {
                assert!(
                    e_level > 0.08,
                    "{angle}°, ({l}, {r}): slope model {e_slope}, level {e_level}"
                );
            } else {
                assert_eq!(e_slope, e_level, "level ground: the same model");
            }
        }
    }
}

/// `skidlab drive --slope`: the same comparison from the command line. Measured (8 s, wheels
/// (2, 4) rad/s, asphalt, 10° rising to the vehicle's left at the start, last quarter):
/// rapier ω 0.4180 rad/s, the Coulomb quasi-steady state with the in-plane gravity 0.4228
/// (+1.2 %), the level planar steady state 0.55. Level ground keeps its JSON (no slope keys).
#[test]
fn drive_on_a_slope_compares_with_the_coulomb_model_with_gravity() {
    let json = |extra: &[&str]| -> serde_json::Value {
        let mut a = vec![
            "drive",
            "--robot",
            "robots/p3at.urdf",
            "--terrain",
            "asphalt",
            "--wheel-speed",
            "2,4",
            "--duration",
            "8",
            "--json",
        ];
        a.extend(extra);
        let (code, out, err) = common::skidlab_out(&a);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).expect("json")
    };
    let on = json(&["--slope", "10"]);
    assert_eq!(on["slope_deg"].as_f64(), Some(10.0));
    assert_eq!(on["uphill_deg"].as_f64(), Some(90.0));
    let w_rapier = on["rapier"]["omega_rad_s"].as_f64().expect("rapier ω");
    let w_coulomb = on["coulomb"]["omega_rad_s"].as_f64().expect("coulomb ω");
    let e = (w_coulomb - w_rapier).abs() / w_rapier.abs();
    assert!(e < 0.05, "rapier {w_rapier}, coulomb {w_coulomb} rad/s");
    let flat = json(&[]);
    assert!(flat.get("slope_deg").is_none() && flat.get("uphill_deg").is_none());
    // The slope turns the vehicle faster than on level ground (0.418 against 0.398 rad/s).
    let w_flat = flat["rapier"]["omega_rad_s"].as_f64().expect("flat ω");
    assert!(w_rapier > w_flat + 0.01, "{w_rapier} vs {w_flat}");
}
