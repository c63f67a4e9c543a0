//! Determinism and safety: same inputs give bit-identical truth; bad states and inputs give
//! errors, never panics.

mod common;

use common::*;
use skidlab_core::{Plant, PlantError, PlantTruth, WheelTorques};
use skidlab_physics::{PlanarPose, RapierOptions, RapierPlant};

fn bits(t: &PlantTruth) -> Vec<u64> {
    let mut v = vec![t.t_s, t.x_m, t.y_m, t.theta_rad];
    v.extend([t.vx_m_s, t.vy_m_s, t.omega_rad_s]);
    v.extend(t.wheel_speed_rad_s.expect("spin"));
    v.extend(t.normal_load_n.expect("loads"));
    for f in t.friction_force_n.expect("friction") {
        v.extend(f);
    }
    for c in t.contact_point_m.expect("points") {
        v.extend(c);
    }
    v.iter().map(|x| x.to_bits()).collect()
}

fn run_once() -> Vec<Vec<u64>> {
    let mut p = RapierPlant::from_urdf_path(
        robot("p3at"),
        uniform(0.6, 0.02),
        PlanarPose::new(1.0, -2.0, 0.7),
        RapierOptions::default(),
    )
    .expect("plant");
    let mut out = vec![bits(&p.truth())];
    for k in 0..800 {
        // A varying input: a turn that reverses.
        let s = if k < 400 { 1.0 } else { -1.0 };
        let tau = WheelTorques::new(1.0 - 0.8 * s, 1.0 + 0.8 * s);
        p.advance(&tau, 1e-3).expect("advance");
        out.push(bits(&p.truth()));
    }
    out
}

#[test]
fn same_inputs_give_bit_identical_truth() {
    let a = run_once();
    let b = run_once();
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "truth differs at step {k}");
    }
}

#[test]
fn initial_pose_is_the_combined_com_at_rest() {
    let pose = PlanarPose::new(1.0, -2.0, 3.0);
    let p = RapierPlant::from_urdf_path(
        robot("husky"),
        uniform(0.6, 0.02),
        pose,
        RapierOptions::default(),
    )
    .expect("plant");
    let t = p.truth();
    println!("{t:?}");
    // After 0.3 s of settling: measured drift < 2e-6 m and 2e-5 rad, speeds < 1e-4.
    assert_eq!(t.t_s, 0.0);
    assert!((t.x_m - 1.0).abs() < 1e-3 && (t.y_m + 2.0).abs() < 1e-3);
    assert!((t.theta_rad - 3.0).abs() < 1e-3);
    assert!(t.vx_m_s.abs() < 1e-2 && t.vy_m_s.abs() < 1e-2 && t.omega_rad_s.abs() < 1e-2);
}

/// Four rigid wheels make the lateral friction of sticking contacts statically indeterminate;
/// rapier's warm-started solver lets a self-equilibrated part grow towards the cone (without
/// the contact creep, |F_lat|/N reached 0.35 driving straight at 4 substeps, 0.79 at 16).
/// The creep (`RapierOptions::stick_creep_m_s`) removes it: measured ≤ 0.008.
#[test]
fn no_locked_in_lateral_friction() {
    for robot in ["p3at", "husky"] {
        let mut p = plant(robot, uniform(0.8, 0.015), RapierOptions::default());
        let params = p.vehicle().params;
        let tau_side = 0.1 * params.m() * 9.81 * params.r();
        let tau = WheelTorques::new(tau_side, tau_side);
        let mut worst: f64 = 0.0;
        for k in 0..800 {
            let input = if k < 100 {
                WheelTorques::default()
            } else {
                tau
            };
            p.advance(&input, 1e-3).expect("advance");
            let t = p.truth();
            let n = t.normal_load_n.expect("loads");
            let f = t.friction_force_n.expect("friction");
            for i in 0..4 {
                worst = worst.max((f[i][1] / n[i]).abs());
            }
        }
        println!("{robot}: max |F_lat|/N = {worst:.4}");
        assert!(worst < 0.05, "{robot}: lateral pre-stress {worst}");
    }
}

#[test]
fn non_finite_torque_is_an_error() {
    let mut p = plant("p3at", uniform(0.6, 0.02), RapierOptions::default());
    let e = p.advance(&WheelTorques::new(f64::NAN, 0.0), 1e-3);
    assert!(matches!(e, Err(PlantError::NonFinite { .. })), "{e:?}");
    let e = p.advance(&WheelTorques::default(), f64::INFINITY);
    assert!(e.is_err());
}

#[test]
fn leaving_the_envelope_is_an_error() {
    // A huge torque flips or launches the vehicle: some envelope limit must trip, as an error.
    let mut p = plant("p3at", uniform(0.8, 0.02), RapierOptions::default());
    let tau = WheelTorques::new(5e3, -5e3);
    let mut err = None;
    for _ in 0..5000 {
        if let Err(e) = p.advance(&tau, 1e-3) {
            err = Some(e);
            break;
        }
    }
    println!("{err:?}");
    assert!(
        matches!(
            err,
            Some(PlantError::Envelope { .. }) | Some(PlantError::NonFinite { .. })
        ),
        "{err:?}"
    );
}

#[test]
fn bad_options_are_rejected() {
    let bad = RapierOptions {
        dt_s: 0.0,
        ..RapierOptions::default()
    };
    let r =
        RapierPlant::from_urdf_path(robot("p3at"), uniform(0.5, 0.0), PlanarPose::default(), bad);
    assert!(r.is_err());
    let r = RapierPlant::from_urdf_path(
        robot("does-not-exist"),
        uniform(0.5, 0.0),
        PlanarPose::default(),
        RapierOptions::default(),
    );
    assert!(r.is_err());
}
