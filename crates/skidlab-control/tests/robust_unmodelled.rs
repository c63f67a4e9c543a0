//! Issue 9: `robust` against what the rapier plant will add and the analytic plants leave out
//! — actuator lag, torque noise — and on manoeuvres other than the circle (varying curvature,
//! straight lines where Coulomb friction sticks the yaw).

#[path = "robust_support.rs"]
mod support;

use skidlab_control::{CascadeController, Trajectory};
use skidlab_core::{Plant, PlantError, PlantTruth, WheelTorques};
use skidlab_sim::{Metrics, MetricsObserver, PoseSensor, SensorConfig, SimConfig, run};
use support::{PlantKind, Robot, TS, asphalt, basis, circle, noisy_sensor, plant};

/// A plant behind a first-order actuator (time constant `tc_s`) that adds uniform torque
/// noise of ±`noise_nm` per side and per sample (deterministic LCG).
struct Actuated {
    inner: Box<dyn Plant>,
    tau: WheelTorques,
    tc_s: f64,
    noise_nm: f64,
    lcg: u64,
}

impl Actuated {
    fn uniform(&mut self) -> f64 {
        self.lcg = self
            .lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.lcg >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

impl Plant for Actuated {
    fn name(&self) -> &str {
        "actuated"
    }
    fn truth(&self) -> PlantTruth {
        self.inner.truth()
    }
    fn advance(&mut self, tau: &WheelTorques, dt_s: f64) -> Result<(), PlantError> {
        let k = if self.tc_s > 0.0 {
            1.0 - (-dt_s / self.tc_s).exp()
        } else {
            1.0
        };
        self.tau.tau_l_nm += k * (tau.tau_l_nm - self.tau.tau_l_nm);
        self.tau.tau_r_nm += k * (tau.tau_r_nm - self.tau.tau_r_nm);
        let (nl, nr) = (self.uniform(), self.uniform());
        let applied = WheelTorques::new(
            self.tau.tau_l_nm + self.noise_nm * nl,
            self.tau.tau_r_nm + self.noise_nm * nr,
        );
        self.inner.advance(&applied, dt_s)
    }
}

fn run_on(
    robot: Robot,
    kind: PlantKind,
    tr: &Trajectory,
    tc_s: f64,
    noise_nm: f64,
    sensor: SensorConfig,
    duration_s: f64,
) -> Metrics {
    let mut c = CascadeController::robust(basis(robot, asphalt(), tr.clone())).expect("robust");
    let mut p = Actuated {
        inner: plant(robot, kind, asphalt()),
        tau: WheelTorques::default(),
        tc_s,
        noise_nm,
        lcg: 7,
    };
    let mut sensor = PoseSensor::new(sensor, 1);
    let cfg = SimConfig {
        sample_period_s: TS,
        duration_s,
        torque_limit_nm: None,
        max_speed_m_s: 5.0,
    };
    let mut metrics = MetricsObserver::new(robot.d0_m(), TS, tr.circle());
    let out = run(&mut p, &mut sensor, &mut c, tr, &cfg, &mut [&mut metrics]);
    let m = metrics.metrics().expect("finished").clone();
    eprintln!(
        "{} {} tc {tc_s} noise {noise_nm}: final {:.3e} m, settle {:?} s, error {:?}",
        robot.label(),
        kind.label(),
        m.final_error_m,
        m.settling_time_s,
        out.error
    );
    m
}

/// Scale of torque noise per robot: P3-AT 1, Husky 8 (their steady torques on the circle are
/// about 3.4 and 28 N m).
fn torque_scale(robot: Robot) -> f64 {
    match robot {
        Robot::P3at => 1.0,
        Robot::Husky => 8.0,
    }
}

/// [`run_on`] on the paper circle for 100 s.
fn on_circle(
    robot: Robot,
    kind: PlantKind,
    tc_s: f64,
    noise_nm: f64,
    sensor: SensorConfig,
) -> Metrics {
    run_on(robot, kind, &circle(), tc_s, noise_nm, sensor, 100.0)
}

/// A 100 ms first-order lag between command and wheel torque, which the controller does not
/// model: still below the 1 cm target. Measured: final error 4.8e-13 m (Husky planar) to
/// 1.8 mm (P3-AT planar), settling 4.6-5.4 s. (With the inner gains of the reproduced cascade,
/// 8 /s, the same lag leaves a 2.7 cm oscillation; at 150 ms lag `robust` too ends in a 5 cm
/// limit cycle.)
#[test]
fn robust_tolerates_a_100_ms_actuator_lag() {
    for robot in Robot::ALL {
        for kind in PlantKind::ALL {
            let m = on_circle(robot, kind, 0.1, 0.0, SensorConfig::default());
            assert!(m.completed, "{m:?}");
            assert!(
                m.final_error_m < 0.01,
                "{} {}: {m:?}",
                robot.label(),
                kind.label()
            );
            assert!(m.settling_time_s.is_some_and(|t| t < 10.0), "{m:?}");
        }
    }
}

/// Uniform torque noise of ±2 N m (P3-AT) / ±16 N m (Husky) per side and sample, about half
/// the steady torque, with sensor noise σ 1 mm / 1 mrad on top: within 5 mm. Measured:
/// 2.3-3.3 mm.
#[test]
fn robust_rejects_torque_noise() {
    let sensor = noisy_sensor();
    for robot in Robot::ALL {
        for kind in PlantKind::ALL {
            let m = on_circle(robot, kind, 0.0, 2.0 * torque_scale(robot), sensor);
            assert!(m.completed, "{m:?}");
            assert!(
                m.final_error_m < 5e-3,
                "{} {}: {m:?}",
                robot.label(),
                kind.label()
            );
        }
    }
}

/// Other manoeuvres, 60 s on the planar plant: a figure-eight (half width 3 m, 0.15 rad/s:
/// the curvature and the sign of ω change, so the ICR offset's effect is no longer constant)
/// and a lane change (0.5 m/s, 1.5 m over 6 s, then a straight line, where Coulomb friction
/// holds the yaw and integral action alone would hunt). Bound 2 cm; measured: eight 3.9 mm
/// (P3-AT) and 14.3 mm (Husky), lane change below 0.1 mm (without the commanded friction
/// feedforward the lane change ended in a 5-6 cm stick-slip yaw cycle).
#[test]
fn robust_on_a_figure_eight_and_a_lane_change() {
    let eight = Trajectory::FigureEight {
        centre_m: [0.0, 0.0],
        half_width_m: 3.0,
        omega_rad_s: 0.15,
    };
    let lane = Trajectory::LaneChange {
        start_m: [0.0, 0.0],
        speed_m_s: 0.5,
        offset_m: 1.5,
        t_start_s: 10.0,
        duration_s: 6.0,
    };
    for robot in Robot::ALL {
        for tr in [&eight, &lane] {
            let m = run_on(
                robot,
                PlantKind::Planar,
                tr,
                0.0,
                0.0,
                SensorConfig::default(),
                60.0,
            );
            assert!(m.completed, "{m:?}");
            assert!(m.final_error_m < 0.02, "{} {tr:?}: {m:?}", robot.label());
        }
    }
}
