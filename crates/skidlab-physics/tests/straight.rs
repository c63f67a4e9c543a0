//! Straight driving: imposed equal wheel speeds, equal torques, rolling resistance.

mod common;

use common::*;
use skidlab_core::{GRAVITY_M_S2, Plant, WheelTorques};
use skidlab_physics::RapierOptions;

#[test]
fn equal_speeds_drive_straight_at_r_w() {
    for robot in ["p3at", "husky"] {
        let mut p = plant(robot, uniform(0.8, 0.015), speed_options());
        let r = p.vehicle().params.r();
        let w = 3.0;
        let a = run_speeds(&mut p, sides(w, w), 2.0, 0.5);
        let t = p.truth();
        println!(
            "{robot}: vx = {:.5} (R w = {:.5}), vy = {:.2e}, ω = {:.2e}, θ = {:.2e}, y = {:.2e}",
            a.vx,
            r * w,
            a.vy,
            a.omega,
            t.theta_rad,
            t.y_m
        );
        // Measured vx/(R w) − 1 = −1.5e-3 (P3-AT), −1.0e-3 (Husky): the contact sinkage of
        // ≈0.15 mm shortens the rolling radius.
        assert!(
            (a.vx / (r * w) - 1.0).abs() < 5e-3,
            "{robot}: vx = {}",
            a.vx
        );
        // Symmetric vehicle, symmetric input: measured |ω| < 4e-5 rad/s, |θ|, |y| < 4e-5.
        assert!(a.omega.abs() < 1e-3, "{robot}: ω = {}", a.omega);
        assert!(a.vy.abs() < 1e-3, "{robot}: vy = {}", a.vy);
        assert!(t.theta_rad.abs() < 1e-3, "{robot}: θ drift {}", t.theta_rad);
        assert!(t.y_m.abs() < 1e-3, "{robot}: y drift {}", t.y_m);
    }
}

/// Expected acceleration with no wheel slip: each wheel I_w α = τ_i − f_r N_i R − F_i R,
/// m a = Σ F_i, α = a / R ⇒ a = (Σ τ / R − f_r m g) / (m + 4 I_w / R²).
#[test]
fn equal_torques_accelerate_as_traction_minus_rolling_resistance() {
    for robot in ["p3at", "husky"] {
        let f_r = 0.02;
        let mut p = plant(robot, uniform(0.8, f_r), RapierOptions::default());
        let params = p.vehicle().params;
        let (m, r) = (params.m(), params.r());
        // Wheel spin inertia from the URDF (solid cylinders: m_w R² / 2), as `params` reports
        // it: the mass the analytic models leave out.
        let i_w: f64 = p
            .vehicle()
            .wheels
            .iter()
            .map(|w| 0.5 * w.mass_kg * w.radius_m * w.radius_m)
            .sum();
        let reported = p.vehicle().report().wheel_spin_mass_ratio;
        assert!(
            (reported - i_w / (r * r) / m).abs() < 1e-9 * reported,
            "{robot}: reported {reported}, solid cylinders {}",
            i_w / (r * r) / m
        );
        // Per side torque giving a drive force of 0.15 m g.
        let tau_side = 0.15 * m * GRAVITY_M_S2 * r / 2.0;
        let tau = WheelTorques::new(tau_side, tau_side);
        let expected = (2.0 * tau_side / r - f_r * m * GRAVITY_M_S2) / (m + i_w / (r * r));
        let mut v = Vec::new();
        for k in 0..600 {
            p.advance(&tau, 1e-3).expect("advance");
            if k == 99 || k == 599 {
                v.push(p.truth().vx_m_s);
            }
        }
        let a = (v[1] - v[0]) / 0.5;
        let t = p.truth();
        // Pitch balance about the CoM, with the wheels' spin angular momentum 4 I_w w:
        // N_r l_r − N_f l_f = h m a + 4 I_w a / R, h the CoM height. Only holds if each axle
        // torque reacts on the chassis: an unreacted Σ τ would add to the right-hand side.
        let n = t.normal_load_n.expect("loads");
        let h = p.vehicle().com_in_base_m[2] + r - p.vehicle().wheels[0].origin_in_base_m[2];
        let (l_f, l_r) = (params.l_f(), params.l_r());
        let n_r_expected = (m * GRAVITY_M_S2 * l_f + h * m * a + i_w * a / r) / (l_f + l_r);
        let n_r = n[2] + n[3];
        println!(
            "{robot}: rear load {n_r:.3} N, expected {n_r_expected:.3} N (static {:.3} N)",
            m * GRAVITY_M_S2 * l_f / (l_f + l_r)
        );
        // Measured within 0.07 %; without the reaction torque it would be off by Σ τ / L
        // (8 N of 69 N on the P3-AT).
        assert!(
            (n_r / n_r_expected - 1.0).abs() < 0.01,
            "{robot}: rear load {n_r}"
        );
        let f = t.friction_force_n.expect("friction");
        let f_long: f64 = f.iter().map(|w| w[0]).sum();
        println!(
            "{robot}: a = {a:.4} m/s² (expected {expected:.4}), Σ F_long = {f_long:.3} N \
             (m a = {:.3} N), ω = {:.2e}, θ = {:.2e}",
            m * a,
            t.omega_rad_s,
            t.theta_rad
        );
        // Measured a/expected − 1 = +0.11 % (P3-AT), +0.09 % (Husky).
        assert!((a / expected - 1.0).abs() < 0.01, "{robot}: a = {a}");
        // The ground's forward friction is what accelerates the vehicle: measured within
        // 0.05 % of m a.
        assert!(
            (f_long / (m * a) - 1.0).abs() < 0.02,
            "{robot}: Σ F = {f_long}"
        );
        assert!(t.omega_rad_s.abs() < 1e-3 && t.theta_rad.abs() < 1e-3);
    }
}

/// Below the rolling-resistance threshold the regularised sign lets the vehicle creep at
/// w = ε s / sqrt(1 − s²), s = Σ τ / (f_r R m g): the speed settles where the drive torque
/// balances rolling resistance.
#[test]
fn sub_threshold_torque_creeps_at_the_regularised_balance() {
    let f_r = 0.05;
    let opts = RapierOptions::default();
    let eps = opts.rolling_eps_rad_s;
    let mut p = plant("p3at", uniform(0.8, f_r), opts);
    let params = p.vehicle().params;
    let s = 0.5;
    let tau_side = 0.5 * s * f_r * params.r() * params.m() * GRAVITY_M_S2;
    let a = run(&mut p, WheelTorques::new(tau_side, tau_side), 1.0, 0.3);
    let w_expected = eps * s / (1.0 - s * s).sqrt();
    let w = a.spin.iter().sum::<f64>() / 4.0;
    println!(
        "creep: spin {w:.5} rad/s (expected {w_expected:.5}), vx {:.5} m/s",
        a.vx
    );
    // Measured within 0.01 % (the rolling torque uses the previous step's normal loads).
    assert!((w / w_expected - 1.0).abs() < 0.03, "spin {w}");
    assert!((a.vx / (params.r() * w) - 1.0).abs() < 0.03, "vx {}", a.vx);
}

/// Driving off rapier's finite ground is named as such, not as the tip-over it turns into:
/// on a ground of ±6 m, straight at R ω = 0.11 × 15 = 1.65 m/s, the chassis passes 5 m (1 m
/// from the edge) after about 3 s and the plant stops there, before it can fall.
#[test]
fn reaching_the_edge_of_the_ground_is_named() {
    let options = RapierOptions {
        ground_half_extent_m: 6.0,
        ..speed_options()
    };
    let mut p = plant("p3at", uniform(0.8, 0.015), options);
    p.set_wheel_speeds(sides(15.0, 15.0));
    let err = (0..10_000)
        .find_map(|_| p.advance(&WheelTorques::default(), 1e-3).err())
        .expect("the vehicle reaches the edge within 10 s");
    let text = err.to_string();
    assert!(text.contains("reached the edge of the ground"), "{text}");
    assert!(text.contains("±6 m"), "{text}");
    let t = p.truth();
    assert!(t.x_m > 4.9 && t.x_m < 5.2, "stopped at x = {} m", t.x_m);
}

/// Wheels drawn overlapping do not touch each other: the vehicle's colliders collide with the
/// ground only, as in Gazebo. The P3-AT with its axles 0.16 m apart (tyres 0.22 m across, so
/// front and rear overlap by 6 cm, as the Seekur Jr's do by 13 cm in its upstream URDF) drives
/// like the P3-AT. Before the vehicle's collision groups, its wheels jammed: v = 0 under any
/// torque.
#[test]
fn overlapping_wheels_do_not_jam_each_other() {
    let text = std::fs::read_to_string(robot("p3at")).expect("p3at");
    let close = text
        .replace("xyz=\"0.13 ", "xyz=\"0.08 ")
        .replace("xyz=\"-0.13 ", "xyz=\"-0.08 ");
    assert_eq!(
        close.matches("xyz=\"0.08 ").count(),
        2,
        "two front wheel joints moved"
    );
    let path = std::env::temp_dir().join(format!("skidlab-overlap-{}.urdf", std::process::id()));
    std::fs::write(&path, close).expect("write");
    let pose = skidlab_physics::PlanarPose::new(0.0, 0.0, 0.0);
    let build = |p: &std::path::Path| {
        skidlab_physics::RapierPlant::from_urdf_path(
            p,
            uniform(0.8, 0.015),
            pose,
            RapierOptions::default(),
        )
        .expect("plant builds")
    };
    let mut near = build(&path);
    let mut nominal = build(&robot("p3at"));
    let _ = std::fs::remove_file(&path);
    let m = nominal.vehicle().params.m();
    let r = nominal.vehicle().params.r();
    let tau_side = 0.15 * m * GRAVITY_M_S2 * r / 2.0;
    let tau = WheelTorques::new(tau_side, tau_side);
    let a = run(&mut near, tau, 0.5, 0.1);
    let b = run(&mut nominal, tau, 0.5, 0.1);
    println!(
        "overlapping wheels: vx {:.5} m/s, nominal {:.5} m/s",
        a.vx, b.vx
    );
    // Straight acceleration does not depend on the wheelbase (only the loads' split does):
    // measured 0.53600 against 0.53605 m/s (0.01 %, 0.5 s at 0.15 g); jammed, vx was 0.
    assert!((a.vx / b.vx - 1.0).abs() < 0.01, "vx {} vs {}", a.vx, b.vx);
}
