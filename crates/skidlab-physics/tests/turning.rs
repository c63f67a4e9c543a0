//! Steady turning with imposed wheel speeds against the ideal isotropic Coulomb steady state
//! (`skidlab_models::coulomb::coulomb_steady_state`, quasi-static) and against the same
//! balance with the centripetal terms m ω v kept (`coulomb_dynamic_steady_state`, tests/common).
//! Both references get rapier's measured normal loads and wheel spins, so that what is compared
//! is the friction law alone.

mod common;

use common::*;
use skidlab_core::{Plant, WheelId};

const PAIRS: [(f64, f64); 4] = [(1.0, 2.0), (0.0, 2.0), (-1.0, 2.0), (-2.0, 2.0)];
const MUS: [f64; 3] = [0.3, 0.5, 0.8];

fn check(robot: &str) {
    println!(
        "| robot | μ | (w_L, w_R) | ω/ω_qs | ω/ω_dyn | v_y rapier / dyn | x_ICR rapier / dyn |"
    );
    for mu in MUS {
        for (wl, wr) in PAIRS {
            let Turn { params, a, qs, qd } = turning_case(robot, mu, (wl, wr), speed_options());
            // Only cases where every wheel slides laterally in the ideal solution count (then
            // the ICR lies strictly between the axles and off them).
            let all_slide = WheelId::ALL.iter().all(|&w| {
                let (x, _) = params.wheel_xy_m(w);
                (qd[1] + qd[2] * x).abs() > 1e-3
            });
            assert!(
                all_slide,
                "{robot} μ={mu} ({wl},{wr}): a wheel sticks laterally"
            );
            let r_qs = a.omega / qs.omega_rad_s;
            let r_dyn = a.omega / qd[2];
            let x_icr = -a.vy / a.omega;
            let x_icr_dyn = -qd[1] / qd[2];
            println!(
                "| {robot} | {mu:.1} | ({wl:+.0}, {wr:+.0}) | {r_qs:.4} | {r_dyn:.4} | {:+.4} / {:+.4} | {x_icr:+.4} / {x_icr_dyn:+.4} |",
                a.vy, qd[1]
            );
            // Target: yaw rate within 5 % of ideal Coulomb. Measured against the quasi-static
            // reference: 0.9985–1.0075 (the deviation is the centripetal term m ω v the
            // quasi-static balance leaves out, largest at μ = 0.3).
            assert!(
                (r_qs - 1.0).abs() < 0.05,
                "{robot} μ={mu} ({wl},{wr}): ω/ω_qs = {r_qs}"
            );
            // Against the balance with centripetal terms: measured 0.9986–0.9990; the residue
            // is the contact sinkage (rolling radius 0.10–0.15 % below R). 0.5 % leaves
            // margin; a friction direction bias (URDF wheel inertia: +13 %) fails.
            assert!(
                (r_dyn - 1.0).abs() < 5e-3,
                "{robot} μ={mu} ({wl},{wr}): ω/ω_dyn = {r_dyn}"
            );
            // Lateral speed and ICR: measured within 0.5 % (and 1e-4 m/s) of the balance with
            // centripetal terms.
            assert!(
                (a.vy - qd[1]).abs() < 0.03 * qd[1].abs() + 2e-4,
                "{robot} μ={mu} ({wl},{wr}): v_y = {} vs {}",
                a.vy,
                qd[1]
            );
            assert!(
                (x_icr - x_icr_dyn).abs() < 0.03 * x_icr_dyn.abs() + 1e-3,
                "{robot} μ={mu} ({wl},{wr}): x_ICR = {x_icr} vs {x_icr_dyn}"
            );
            // The ICR lies between the axles (spec sec. 3), toward the loaded front axle.
            assert!(x_icr > 0.0 && x_icr < params.l_f());
        }
    }
}

#[test]
fn p3at_turning_matches_coulomb() {
    check("p3at");
}

#[test]
fn husky_turning_matches_coulomb() {
    check("husky");
}

/// Spinning in place for more than a turn: θ is unwrapped across ±π.
#[test]
fn heading_is_unwrapped() {
    let mut p = plant("p3at", uniform(0.5, 0.0), speed_options());
    p.set_wheel_speeds(sides(-3.0, 3.0));
    let mut last = p.truth().theta_rad;
    for _ in 0..9000 {
        p.advance(&Default::default(), 1e-3).expect("advance");
        let th = p.truth().theta_rad;
        // One step of ≈1.2 rad/s changes θ by ≈1.2e-3 rad; a wrap would jump by 2π.
        assert!((th - last).abs() < 0.01, "θ jumped from {last} to {th}");
        last = th;
    }
    println!("θ after 9 s: {last}");
    // ω ≈ 1.18 rad/s for 9 s: ≈ 10.6 rad, well past 2π.
    assert!(last > 2.0 * std::f64::consts::PI, "θ = {last}");
}
