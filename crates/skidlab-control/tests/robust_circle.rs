//! Issue 9: `robust` on the paper circle (ρ 2 m, Ω 0.2 rad/s from rest at the centre, 1 ms
//! control, 100 s, RK4 with 0.1 ms sub-steps, asphalt μ 0.8, f_r 0.015, ε 1 mm/s, d0 = l_f/2)
//! on the planar and reduced plants for both robots of the issue.

#[path = "robust_support.rs"]
mod support;

use skidlab_control::{CascadeController, ControlBasis};
use skidlab_sim::{Metrics, SensorConfig};
use support::{
    PlantKind, Robot, asphalt, assert_targets, basis, belief, circle, noisy_sensor, run_case,
    summary,
};

fn run_robust(
    robot: Robot,
    kind: PlantKind,
    mu_scale: f64,
    sensor: SensorConfig,
    torque_limit_nm: Option<f64>,
) -> Metrics {
    let b = ControlBasis {
        torque_limit_nm,
        ..basis(robot, belief(asphalt(), mu_scale), circle())
    };
    let mut c = CascadeController::robust(b).expect("robust");
    let m = run_case(robot, kind, &mut c, sensor, 100.0, torque_limit_nm, &mut []);
    eprintln!(
        "{} {} mu x{mu_scale} {sensor:?} limit {torque_limit_nm:?}: {}",
        robot.label(),
        kind.label(),
        summary(&m)
    );
    m
}

/// Targets of issue 9: final error (max over the last 10 s) below 1 cm, settling (error below
/// 5 cm for good) under 10 s. Measured: final error 3.5e-14 to 5.1e-14 m on every case
/// (rounding error: the body-frame integral and the observers hold constant body-frame biases
/// exactly), settling 4.5 s (Husky, planar) to 5.3 s (P3-AT, reduced), overshoot 7.6-8.5 mm.
/// The second bound, 1e-9 m, catches a regression to a merely "good" residual (the world-frame
/// integral leaves 4.5-9 mm, no integral 1-2 cm on the planar plant).
#[test]
fn robust_meets_the_targets_on_both_plants_and_robots() {
    for robot in Robot::ALL {
        for kind in PlantKind::ALL {
            let m = run_robust(robot, kind, 1.0, SensorConfig::default(), None);
            let case = format!("{} {}: {m:?}", robot.label(), kind.label());
            assert_targets(&m, &case, 0.01, 10.0);
            assert!(m.final_error_m < 1e-9, "{case}");
        }
    }
}

/// With the μ belief 20 % low or high: within twice the targets (2 cm, 20 s). Measured: the
/// same as with the nominal belief (3.0e-14 to 5.5e-14 m, settling 4.5-5.3 s): μ only enters
/// a feedforward at the commanded velocities, whose error the observers cancel; only the peak
/// torque moves (P3-AT 5.2 / 6.5 N m, Husky 43.6 / 51.5 N m at 0.8 / 1.2).
#[test]
fn robust_tolerates_a_twenty_percent_mu_belief_error() {
    for robot in Robot::ALL {
        for kind in PlantKind::ALL {
            for mu in [0.8, 1.2] {
                let m = run_robust(robot, kind, mu, SensorConfig::default(), None);
                let case = format!("{} {} mu x{mu}: {m:?}", robot.label(), kind.label());
                assert_targets(&m, &case, 0.02, 20.0);
                assert!(m.final_error_m < 1e-9, "{case}");
            }
        }
    }
}

/// Sensor noise σ_pos = 1 mm, σ_θ = 1 mrad (seed 1): the error stays within three times σ
/// (3 mm) over the last 10 s. Measured: 0.32-0.57 mm, i.e. the noise is filtered, not passed
/// on; the settling time is unchanged (4.4-5.3 s). With the μ belief off by 20 % the same
/// within 3 %.
#[test]
fn robust_with_sensor_noise_stays_within_three_sigma() {
    let sensor = noisy_sensor();
    for robot in Robot::ALL {
        for kind in PlantKind::ALL {
            for mu in [1.0, 0.8, 1.2] {
                let m = run_robust(robot, kind, mu, sensor, None);
                let case = format!("{} {} mu x{mu}: {m:?}", robot.label(), kind.label());
                assert_targets(&m, &case, 3e-3, 10.0);
            }
        }
    }
}

/// Under a torque limit about 15 % above what the circle needs in steady state (P3-AT 4 N m
/// per side against 3.4 N m; Husky 32 N m against about 28 N m), the same targets hold:
/// steering priority slows the vehicle rather than letting it leave the path, and the
/// observers are told the saturated torques (no wind-up). Measured: final error at rounding
/// level (3.6e-14 to 5.5e-14 m), settling 4.8-6.0 s, |τ| never above the limit.
#[test]
fn robust_under_a_torque_limit_still_meets_the_targets() {
    for robot in Robot::ALL {
        let limit = match robot {
            Robot::P3at => 4.0,
            Robot::Husky => 32.0,
        };
        for kind in PlantKind::ALL {
            let m = run_robust(robot, kind, 1.0, SensorConfig::default(), Some(limit));
            let case = format!("{} {} limit {limit}: {m:?}", robot.label(), kind.label());
            assert_targets(&m, &case, 0.01, 10.0);
            assert!(m.max_abs_torque_nm <= limit + 1e-12, "{case}");
        }
    }
}
