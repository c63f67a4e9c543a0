//! Measurements behind the chosen settings (ignored by default; run with
//! `CARGO_TARGET_DIR=/tmp/target-phys cargo test -p skidlab-physics --test sweep -- --ignored --nocapture --test-threads 1`).
//! `docs/physics.md` quotes their output.

mod common;

use common::*;
use skidlab_core::{Plant, WheelTorques};
use skidlab_physics::{
    DriveMode, FrictionChoice, JointKind, RapierOptions, RapierPlant, WheelGeometry, WheelInertia,
};

struct Row {
    ratio_qs: f64,
    ratio_dyn: f64,
    vy: f64,
    vy_dyn: f64,
    xicr: f64,
    xicr_dyn: f64,
    spin_err: f64,
}

/// Steady turn with imposed speeds against the Coulomb references fed with rapier's measured
/// loads and spins.
fn turning(robot: &str, mu: f64, wl: f64, wr: f64, opts: &RapierOptions) -> Row {
    let Turn { a, qs, qd, .. } = turning_case(robot, mu, (wl, wr), opts.clone());
    let speeds = sides(wl, wr);
    let mut spin_err: f64 = 0.0;
    for i in 0..4 {
        if speeds[i] != 0.0 {
            spin_err = spin_err.max(((a.spin[i] - speeds[i]) / speeds[i]).abs());
        }
    }
    Row {
        ratio_qs: a.omega / qs.omega_rad_s,
        ratio_dyn: a.omega / qd[2],
        vy: a.vy,
        vy_dyn: qd[1],
        xicr: -a.vy / a.omega,
        xicr_dyn: -qd[1] / qd[2],
        spin_err,
    }
}

const PAIRS: [(f64, f64); 4] = [(1.0, 2.0), (0.0, 2.0), (-1.0, 2.0), (-2.0, 2.0)];

/// Worst |N_i / N_model,i − 1| of the settled static loads, over both robots.
fn load_error(opts: &RapierOptions) -> f64 {
    let mut worst: f64 = 0.0;
    for robot in ["p3at", "husky"] {
        let p = plant(robot, uniform(0.5, 0.0), opts.clone());
        let n = p.static_loads_measured();
        let m = p.vehicle().params.static_loads_n();
        for i in 0..4 {
            worst = worst.max((n[i] / m[i] - 1.0).abs());
        }
    }
    worst
}

fn max_lateral_ratio(p: &RapierPlant) -> f64 {
    let t = p.truth();
    let (Some(n), Some(f)) = (t.normal_load_n, t.friction_force_n) else {
        return f64::NAN;
    };
    (0..4).map(|i| (f[i][1] / n[i]).abs()).fold(0.0, f64::max)
}

/// Worst |F_lat|/N of a gripping wheel over both robots: at rest after settling, and during
/// 0.6 s of straight acceleration at a drive force of 0.2 m g (torque mode).
fn prestress(opts: &RapierOptions) -> (f64, f64) {
    let mut rest: f64 = 0.0;
    let mut driving: f64 = 0.0;
    for robot in ["p3at", "husky"] {
        let o = RapierOptions {
            drive: DriveMode::Torque,
            ..opts.clone()
        };
        let mut p = plant(robot, uniform(0.8, 0.015), o);
        rest = rest.max(max_lateral_ratio(&p));
        let params = p.vehicle().params;
        let tau_side = 0.1 * params.m() * 9.81 * params.r();
        let tau = WheelTorques::new(tau_side, tau_side);
        for _ in 0..600 {
            if p.advance(&tau, 1e-3).is_err() {
                return (f64::NAN, f64::NAN);
            }
            driving = driving.max(max_lateral_ratio(&p));
        }
    }
    (rest, driving)
}

fn summary(label: &str, opts: &RapierOptions, mus: &[f64], table: bool) {
    let (mut sum_qs, mut max_qs, mut sum_dyn, mut max_dyn, mut spin, mut n) =
        (0.0, 0.0f64, 0.0, 0.0f64, 0.0f64, 0.0);
    for robot in ["p3at", "husky"] {
        for &mu in mus {
            for (wl, wr) in PAIRS {
                let r = turning(robot, mu, wl, wr, opts);
                sum_qs += r.ratio_qs - 1.0;
                max_qs = max_qs.max((r.ratio_qs - 1.0).abs());
                sum_dyn += r.ratio_dyn - 1.0;
                max_dyn = max_dyn.max((r.ratio_dyn - 1.0).abs());
                spin = spin.max(r.spin_err);
                n += 1.0;
                if table {
                    println!(
                        "| {robot} | {mu:.1} | ({wl:+.0}, {wr:+.0}) | {:.4} | {:.4} | {:+.4} / {:+.4} | {:+.4} / {:+.4} | {:.1e} |",
                        r.ratio_qs, r.ratio_dyn, r.vy, r.vy_dyn, r.xicr, r.xicr_dyn, r.spin_err
                    );
                }
            }
        }
    }
    let loads = load_error(opts);
    let (rest, driving) = prestress(opts);
    println!(
        "| {label} | {:+.4} / {:.4} | {:+.4} / {:.4} | {spin:.1e} | {loads:.3} | {rest:.3} / {driving:.3} |",
        sum_qs / n,
        max_qs,
        sum_dyn / n,
        max_dyn
    );
}

#[test]
#[ignore]
fn settings_sweep() {
    let base = speed_options();
    let mus = [0.3, 0.8];
    let with = |f: &dyn Fn(&mut RapierOptions)| {
        let mut o = base.clone();
        f(&mut o);
        o
    };
    let cases: Vec<(&str, RapierOptions)> = vec![
        ("default", base.clone()),
        (
            "URDF wheel inertia",
            with(&|o| o.wheel_inertia = WheelInertia::Urdf),
        ),
        (
            "URDF cylinders",
            with(&|o| o.wheel_geometry = WheelGeometry::UrdfCollision),
        ),
        (
            "URDF cylinders, URDF inertia",
            with(&|o| {
                o.wheel_geometry = WheelGeometry::UrdfCollision;
                o.wheel_inertia = WheelInertia::Urdf;
            }),
        ),
        (
            "URDF cylinders, simplified friction",
            with(&|o| {
                o.wheel_geometry = WheelGeometry::UrdfCollision;
                o.friction = FrictionChoice::Simplified;
            }),
        ),
        (
            "cylinders collapsed to one point",
            with(&|o| o.wheel_geometry = WheelGeometry::CylinderOnePoint),
        ),
        ("multibody", with(&|o| o.joints = JointKind::Multibody)),
        (
            "simplified friction",
            with(&|o| o.friction = FrictionChoice::Simplified),
        ),
        (
            "friction in bias pass",
            with(&|o| o.friction_in_bias_pass = true),
        ),
        ("no contact creep", with(&|o| o.stick_creep_m_s = 0.0)),
        (
            "contact creep 3e-4 m/s",
            with(&|o| o.stick_creep_m_s = 3e-4),
        ),
        (
            "contact creep 3e-3 m/s",
            with(&|o| o.stick_creep_m_s = 3e-3),
        ),
        (
            "contact creep 1e-2 m/s",
            with(&|o| o.stick_creep_m_s = 1e-2),
        ),
        (
            "no creep, warm-start coefficient 0.9",
            with(&|o| (o.stick_creep_m_s, o.warmstart_coefficient) = (0.0, 0.9)),
        ),
        ("2 solver iterations", with(&|o| o.solver_iterations = 2)),
        ("8 solver iterations", with(&|o| o.solver_iterations = 8)),
        (
            "8 solver iterations, creep 3e-4 m/s",
            with(&|o| (o.solver_iterations, o.stick_creep_m_s) = (8, 3e-4)),
        ),
        ("16 solver iterations", with(&|o| o.solver_iterations = 16)),
        (
            "16 solver iterations, no creep",
            with(&|o| (o.solver_iterations, o.stick_creep_m_s) = (16, 0.0)),
        ),
        ("motor factor 1e3", with(&|o| o.motor_factor = 1e3)),
        ("motor factor 1e4", with(&|o| o.motor_factor = 1e4)),
        ("motor factor 1e5", with(&|o| o.motor_factor = 1e5)),
        ("motor factor 1e7", with(&|o| o.motor_factor = 1e7)),
    ];
    println!(
        "| setting | ω/ω_qs − 1 mean / max | ω/ω_dyn − 1 mean / max | spin err | load err | |F_lat|/N rest / driving |"
    );
    println!("|---|---|---|---|---|---|");
    for (label, o) in &cases {
        summary(label, o, &mus, false);
    }
}

#[test]
#[ignore]
fn default_table() {
    println!(
        "| robot | μ | (w_L, w_R) rad/s | ω/ω_qs | ω/ω_dyn | v_y rapier / dyn [m/s] | x_ICR rapier / dyn [m] | spin err |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    summary("default", &speed_options(), &[0.3, 0.5, 0.8], true);
}
