//! Shared harness of the `robust_*` tests (included with `#[path]`; compiled alone it has no
//! tests): the paper circle on the planar and reduced plants for both robots of issue 9.
#![allow(dead_code)]

use skidlab_control::{CascadeController, ControlBasis, Trajectory};
use skidlab_core::{Controller, Plant, TerrainParams, VehicleParams};
use skidlab_models::{Integrator, PlanarModel, PlanarPlant, ReducedModel, ReducedPlant};
use skidlab_sim::{Metrics, MetricsObserver, Observer, PoseSensor, SensorConfig, SimConfig, run};

/// The two robots of issue 9.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Robot {
    /// Pioneer 3-AT class: m 13 kg, I 0.3948 kg m², l_f 0.12, l_r 0.14, c 0.20, R 0.11 m.
    P3at,
    /// Husky class: m 50 kg, I 4.267 kg m², l_f 0.2307, l_r 0.2813, c 0.2775, R 0.165 m.
    Husky,
}

impl Robot {
    /// Both robots.
    pub const ALL: [Robot; 2] = [Robot::P3at, Robot::Husky];

    /// Label for tables.
    pub fn label(self) -> &'static str {
        match self {
            Robot::P3at => "p3at",
            Robot::Husky => "husky",
        }
    }

    /// Vehicle parameters, typed in from issue 9.
    pub fn params(self) -> VehicleParams {
        match self {
            Robot::P3at => VehicleParams::new(13.0, 0.3948, 0.12, 0.14, 0.20, 0.11),
            Robot::Husky => VehicleParams::new(50.0, 4.267, 0.2307, 0.2813, 0.2775, 0.165),
        }
        .expect("valid parameters")
    }

    /// d0 = l_f / 2 [m].
    pub fn d0_m(self) -> f64 {
        0.5 * self.params().l_f()
    }
}

/// Which analytic plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantKind {
    /// ICR constrained at d0.
    Reduced,
    /// ICR free (Coulomb friction).
    Planar,
}

impl PlantKind {
    /// Both plants.
    pub const ALL: [PlantKind; 2] = [PlantKind::Planar, PlantKind::Reduced];

    /// Label for tables.
    pub fn label(self) -> &'static str {
        match self {
            PlantKind::Reduced => "reduced",
            PlantKind::Planar => "planar",
        }
    }
}

/// Dry asphalt of the paper scenario: μ 0.8, f_r 0.015, ε 1 mm/s.
pub fn asphalt() -> TerrainParams {
    TerrainParams::new(0.8, 0.015, 1e-3).expect("valid terrain")
}

/// The terrain with μ scaled by `mu_scale` (the controller's belief).
pub fn belief(t: TerrainParams, mu_scale: f64) -> TerrainParams {
    TerrainParams::new(t.mu * mu_scale, t.f_r, t.eps_sgn_m_s).expect("valid terrain")
}

/// The paper circle: ρ 2 m, Ω 0.2 rad/s about the origin, phase 0.
pub fn circle() -> Trajectory {
    Trajectory::paper_circle()
}

/// Control sample period [s].
pub const TS: f64 = 1e-3;

/// What a controller of `robot` is built from: its parameters, the terrain belief, d0 = l_f/2,
/// the reference and [`TS`], no torque limit.
pub fn basis(robot: Robot, nominal: TerrainParams, reference: Trajectory) -> ControlBasis {
    ControlBasis {
        params: robot.params(),
        nominal,
        d0_m: robot.d0_m(),
        reference,
        sample_period_s: TS,
        torque_limit_nm: None,
    }
}

/// `robust` (no torque limit of its own) on the paper circle with the μ belief scaled by
/// `mu_scale`.
pub fn robust_on_circle(robot: Robot, mu_scale: f64) -> CascadeController {
    CascadeController::robust(basis(robot, belief(asphalt(), mu_scale), circle())).expect("robust")
}

/// Sensor noise σ_pos = 1 mm, σ_θ = 1 mrad, no delay.
pub fn noisy_sensor() -> SensorConfig {
    SensorConfig {
        sigma_pos_m: 1e-3,
        sigma_theta_rad: 1e-3,
        delay_samples: 0,
    }
}

/// A plant at rest at the origin heading +x, RK4 with 0.1 ms sub-steps.
pub fn plant(robot: Robot, kind: PlantKind, terrain: TerrainParams) -> Box<dyn Plant> {
    let params = robot.params();
    let int = Integrator::Rk4 { h_s: 1e-4 };
    match kind {
        PlantKind::Reduced => Box::new(ReducedPlant::new(
            ReducedModel {
                params,
                terrain,
                d0_m: robot.d0_m(),
            },
            int,
            [0.0, 0.0, 0.0],
        )),
        PlantKind::Planar => Box::new(PlanarPlant::new(
            PlanarModel { params, terrain },
            int,
            [0.0, 0.0, 0.0],
        )),
    }
}

/// One closed-loop run of the paper circle; returns the metrics and whether it completed.
pub fn run_case(
    robot: Robot,
    kind: PlantKind,
    ctl: &mut dyn Controller,
    sensor: SensorConfig,
    duration_s: f64,
    torque_limit_nm: Option<f64>,
    extra: &mut [&mut dyn Observer],
) -> Metrics {
    let mut p = plant(robot, kind, asphalt());
    let mut sensor = PoseSensor::new(sensor, 1);
    let cfg = SimConfig {
        sample_period_s: TS,
        duration_s,
        torque_limit_nm,
        max_speed_m_s: 5.0,
    };
    let mut metrics = MetricsObserver::new(robot.d0_m(), TS, circle().circle());
    let mut obs: Vec<&mut dyn Observer> = vec![&mut metrics];
    for o in extra.iter_mut() {
        obs.push(&mut **o);
    }
    let out = run(p.as_mut(), &mut sensor, ctl, &circle(), &cfg, &mut obs);
    drop(obs);
    let m = metrics.metrics().expect("finished").clone();
    assert!(out.error.is_none() || !m.completed, "{out:?}");
    m
}

/// [`run_case`] of 100 s with a perfect sensor and no torque limit.
pub fn run_plain(robot: Robot, kind: PlantKind, ctl: &mut dyn Controller) -> Metrics {
    run_case(
        robot,
        kind,
        ctl,
        SensorConfig::default(),
        100.0,
        None,
        &mut [],
    )
}

/// Asserts the targets of a case: the run completed, its final error is below `final_m` and it
/// settled before `settle_s`.
pub fn assert_targets(m: &Metrics, case: &str, final_m: f64, settle_s: f64) {
    assert!(m.completed, "{case}");
    assert!(m.final_error_m < final_m, "{case}");
    assert!(m.settling_time_s.is_some_and(|t| t < settle_s), "{case}");
}

/// A one-line summary of a run.
pub fn summary(m: &Metrics) -> String {
    format!(
        "final {:.3e} m, mean {:.3e} m, settle {:?} s, overshoot {:.4} m, peak {:.2} N m, energy {:.0}, x_icr {:?}, completed {}",
        m.final_error_m,
        m.final_mean_error_m,
        m.settling_time_s,
        m.overshoot_m.unwrap_or(f64::NAN),
        m.max_abs_torque_nm,
        m.control_energy,
        m.x_icr_final_m,
        m.completed
    )
}
