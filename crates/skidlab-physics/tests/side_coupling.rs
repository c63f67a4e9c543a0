//! `SideCoupling::Chain`: the two wheels of a side chained (docs/physics.md, "Side
//! coupling"). On flat low-friction ground, torques that make the lighter front wheels slip on
//! their own are passed to the rear wheels through the chain: the vehicle then accelerates as
//! with no slip, the chain torque closes each wheel's spin balance, and the pitch balance of
//! the chassis holds as without the chain (a net chain torque T on the chassis would move
//! T / (l_f + l_r) of load between the axles). The thresholds are measurements stated in the
//! comments; each test prints what it measured.

use skidlab_core::{GRAVITY_M_S2, Plant, WheelTorques, sgn_reg};
use skidlab_physics::{BuildError, JointKind, RapierOptions, SideCoupling};

mod common;
use common::{plant, robot, uniform};

/// What one 0.6 s run of equal torques from rest measured.
#[derive(Debug)]
struct Accel {
    /// a / a_no_slip − 1.
    accel_rel: f64,
    /// Rear load against the pitch balance, − 1.
    rear_load_rel: f64,
    /// Largest |w_front − w_rear| of a side after 0.1 s [rad/s].
    spin_mismatch_rad_s: f64,
    /// Largest residual of a wheel's spin balance I_w α = τ/2 − F R − f_r N R + T_chain (T_chain
    /// with its sign on the front wheel, the opposite on the rear), over τ/2 [-].
    balance_rel: f64,
    /// Chain torque on the front wheels (left, right) at the end [N m].
    chain_nm: Option<[f64; 2]>,
    /// Smaller |chain torque| of the two sides at the end, over τ/2 [-].
    chain_share: f64,
}

/// `robot` on μ = `mu`, f_r = 0.02, with torques for a drive force of 0.15 m g (as
/// `equal_torques_accelerate_as_traction_minus_rolling_resistance` in tests/straight.rs).
fn accelerate(robot: &str, mu: f64, coupling: SideCoupling) -> Accel {
    let f_r = 0.02;
    let o = RapierOptions {
        side_coupling: coupling,
        ..RapierOptions::default()
    };
    let mut p = plant(robot, uniform(mu, f_r), o);
    let params = p.vehicle().params;
    let (m, r) = (params.m(), params.r());
    let i_wheel: Vec<f64> = p
        .vehicle()
        .wheels
        .iter()
        .map(|w| 0.5 * w.mass_kg * w.radius_m * w.radius_m)
        .collect();
    let i_w: f64 = i_wheel.iter().sum();
    let tau_side = 0.15 * m * GRAVITY_M_S2 * r / 2.0;
    let tau = WheelTorques::new(tau_side, tau_side);
    let expected = (2.0 * tau_side / r - f_r * m * GRAVITY_M_S2) / (m + i_w / (r * r));
    let (mut v, mut mismatch, mut balance) = (Vec::new(), 0.0f64, 0.0f64);
    let mut last_spin = [0.0; 4];
    for k in 0..600 {
        p.advance(&tau, 1e-3).expect("advance");
        let t = p.truth();
        let w = t.wheel_speed_rad_s.expect("spin");
        if k >= 100 {
            mismatch = mismatch.max((w[0] - w[2]).abs()).max((w[1] - w[3]).abs());
            let (n, f) = (
                t.normal_load_n.expect("loads"),
                t.friction_force_n.expect("friction"),
            );
            let chain = p.chain_torque_nm().unwrap_or([0.0; 2]);
            for i in 0..4 {
                let alpha = (w[i] - last_spin[i]) / 1e-3;
                let side = i % 2;
                let t_chain = if i < 2 { chain[side] } else { -chain[side] };
                let rolling = f_r * n[i] * r * sgn_reg(w[i], 0.05);
                let res = i_wheel[i] * alpha - (0.5 * tau_side - f[i][0] * r - rolling + t_chain);
                balance = balance.max(res.abs() / (0.5 * tau_side));
            }
        }
        last_spin = w;
        if k == 99 || k == 599 {
            v.push(t.vx_m_s);
        }
    }
    let a = (v[1] - v[0]) / 0.5;
    let n = p.truth().normal_load_n.expect("loads");
    let h = p.vehicle().com_in_base_m[2] + r - p.vehicle().wheels[0].origin_in_base_m[2];
    let (l_f, l_r) = (params.l_f(), params.l_r());
    let n_r_expected = (m * GRAVITY_M_S2 * l_f + h * m * a + i_w * a / r) / (l_f + l_r);
    Accel {
        accel_rel: a / expected - 1.0,
        rear_load_rel: (n[2] + n[3]) / n_r_expected - 1.0,
        spin_mismatch_rad_s: mismatch,
        balance_rel: balance,
        chain_nm: p.chain_torque_nm(),
        chain_share: p
            .chain_torque_nm()
            .map_or(0.0, |c| c[0].abs().min(c[1].abs()) / (0.5 * tau_side)),
    }
}

/// Measured (P3-AT, Husky; μ = 0.12): independent wheels, the front wheels slip (largest
/// front − rear spin difference 4.32 and 0.62 rad/s) and the vehicle accelerates 3.4 % and
/// 0.54 % short of the no-slip value. Chained, the spin difference is 1.3e-4 and 1.8e-4 rad/s,
/// the acceleration +0.11 % and +0.09 % of the no-slip value (the default's figures on
/// grip, tests/straight.rs), the rear load −0.036 % and +0.012 % off the pitch balance. On the
/// P3-AT the chain carries 5.8 % of τ/2 (the smaller side) from each front wheel to its rear
/// wheel, and with it every wheel's spin balance closes to 0.53 % of τ/2 (left out, the
/// residual would be that 5.8 %). Bounds: the chained values about 3 to 10 times the
/// measured ones; the independent wheels' slip at least about a third to a half of the
/// Husky's measured 0.62 rad/s and −0.54 %.
#[test]
fn a_chain_passes_a_slipping_front_wheels_torque_to_the_rear_wheel() {
    // The Husky's window (front wheels slip alone, a chained side grips) is narrow: at
    // μ = 0.115 a chained side slips too, and at 0.12 the chain carries only 1.1 % of τ/2,
    // too little for the spin balance to tell it from the readout's 0.64 %; its balance is
    // not asserted.
    for (robot, mu, balance) in [("p3at", 0.12, true), ("husky", 0.12, false)] {
        let free = accelerate(robot, mu, SideCoupling::Independent);
        let chained = accelerate(robot, mu, SideCoupling::Chain);
        println!("{robot}, mu {mu}: independent {free:?}\n  chain {chained:?}");
        assert!(free.chain_nm.is_none());
        assert!(free.spin_mismatch_rad_s > 0.3, "{robot}: {free:?}");
        assert!(free.accel_rel < -0.002, "{robot}: {free:?}");
        assert!(chained.spin_mismatch_rad_s < 1e-3, "{robot}: {chained:?}");
        assert!(chained.accel_rel.abs() < 3e-3, "{robot}: {chained:?}");
        // A net chain torque T on the chassis about the axle would move T / (l_f + l_r) of
        // load between the axles; none is seen beyond the unchained run's own 0.3 %.
        assert!(chained.rear_load_rel.abs() < 2e-3, "{robot}: {chained:?}");
        if balance {
            assert!(chained.chain_share > 0.03, "{robot}: {chained:?}");
            assert!(chained.balance_rel < 0.015, "{robot}: {chained:?}");
        }
    }
}

/// A chain needs the wheels as free bodies held by impulse joints: with the multibody
/// joints (kept for measurement) it is refused with a message, not a panic.
#[test]
fn a_chain_on_a_multibody_is_refused() {
    let o = RapierOptions {
        side_coupling: SideCoupling::Chain,
        joints: JointKind::Multibody,
        ..RapierOptions::default()
    };
    let e = skidlab_physics::RapierPlant::from_urdf_path(
        robot("p3at"),
        uniform(0.8, 0.02),
        skidlab_physics::PlanarPose::new(0.0, 0.0, 0.0),
        o,
    )
    .expect_err("refused");
    assert!(
        matches!(&e, BuildError::Option(m) if m.contains("impulse joints")),
        "{e}"
    );
}
