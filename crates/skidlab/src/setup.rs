//! Scenario → blocks. The vehicle is read once from the URDF; every plant and controller gets
//! the same `VehicleParams`.

use std::path::{Path, PathBuf};

use skidlab_control::{
    Differentiator, Discretisation, Law, LevantConfig, LevantRed, PaperConfig, PaperController,
    StaConfig, StepByStepSta, Trajectory,
};
use skidlab_core::{Controller, Material, Plant, Region, RegionShape, TerrainMap, TerrainParams};
use skidlab_models::{Integrator, PlanarModel, PlanarPlant, ReducedModel, ReducedPlant};
use skidlab_scenario::{Scenario, TrajectorySpec};
use skidlab_sim::{SensorConfig, SimConfig};
use skidlab_urdf::Vehicle;

use crate::error::Failure;

/// Command-line overrides of scenario values (`--robot`, `--mu`, `--duration`, `--seed`).
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// URDF path (relative to the working directory).
    pub robot: Option<PathBuf>,
    /// Base μ of the terrain.
    pub mu: Option<f64>,
    /// Duration [s].
    pub duration_s: Option<f64>,
    /// Seed.
    pub seed: Option<u64>,
    /// Controller's μ belief factor.
    pub mu_belief_scale: Option<f64>,
    /// Terrain preset replacing the scenario's base material (its μ and f_r).
    pub terrain: Option<String>,
    /// Reference speed [m/s]: a circle's rate becomes speed / radius, a figure-eight's rate is
    /// scaled to this peak speed, a lane change drives at it.
    pub speed_m_s: Option<f64>,
}

/// Every controller name skidlab has, in `all` order.
pub const CONTROLLERS: &[&str] = &[
    "adaptive",
    "state-feedback",
    "robust",
    "cascade",
    "dob",
    "integral",
    "icr-adaptive",
];

/// Everything a run needs, built once from a scenario.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The scenario.
    pub scenario: Scenario,
    /// The URDF path in effect.
    pub robot_path: PathBuf,
    /// The parsed URDF robot (shared with the physics plant).
    pub robot: skidlab_urdf::urdf_rs::Robot,
    /// The vehicle derived from it.
    pub vehicle: Vehicle,
    /// Terrain map (base material and regions).
    pub terrain_map: TerrainMap,
    /// Terrain parameters of the analytic plants (base material, ε).
    pub terrain: TerrainParams,
    /// Controller's belief of the terrain.
    pub nominal: TerrainParams,
    /// d0 [m].
    pub d0_m: f64,
    /// η1 floor [m/s].
    pub eta1_min_m_s: f64,
    /// Clock settings.
    pub sim: SimConfig,
    /// Sensor settings.
    pub sensor: SensorConfig,
    /// Seed.
    pub seed: u64,
    /// Reference.
    pub trajectory: Trajectory,
    /// Analytic plant integrator.
    pub integrator: Integrator,
}

fn check_override(name: &str, v: f64, positive: bool) -> Result<f64, Failure> {
    if v.is_finite() && (v > 0.0 || (!positive && v >= 0.0)) {
        Ok(v)
    } else {
        let want = if positive { "> 0" } else { ">= 0" };
        Err(Failure::Input(format!(
            "error: invalid value `{}` for `{name}`: expected a finite number {want}",
            skidlab_core::num::short(v)
        )))
    }
}

/// The same trajectory at another reference speed [m/s].
pub fn with_speed(t: Trajectory, v: f64) -> Trajectory {
    match t {
        Trajectory::Circle {
            centre_m,
            radius_m,
            omega_rad_s,
            phase_rad,
        } => Trajectory::Circle {
            centre_m,
            radius_m,
            omega_rad_s: omega_rad_s.signum() * v / radius_m,
            phase_rad,
        },
        Trajectory::FigureEight {
            centre_m,
            half_width_m,
            omega_rad_s,
        } => {
            let peak = Trajectory::FigureEight {
                centre_m,
                half_width_m,
                omega_rad_s,
            }
            .max_speed_m_s(2.0 * std::f64::consts::PI / omega_rad_s);
            Trajectory::FigureEight {
                centre_m,
                half_width_m,
                omega_rad_s: omega_rad_s * v / peak,
            }
        }
        Trajectory::LaneChange {
            start_m,
            offset_m,
            t_start_s,
            duration_s,
            ..
        } => Trajectory::LaneChange {
            start_m,
            speed_m_s: v,
            offset_m,
            t_start_s,
            duration_s,
        },
    }
}

impl Setup {
    /// Loads a scenario file and builds the setup.
    pub fn load(path: &Path, ov: &Overrides) -> Result<Self, Failure> {
        let sc = Scenario::load(path)?;
        Self::from_scenario(sc, ov)
    }

    /// Builds the setup from a parsed scenario, running the checks that need the vehicle.
    pub fn from_scenario(sc: Scenario, ov: &Overrides) -> Result<Self, Failure> {
        let s = &sc.spec;
        let robot_path = ov.robot.clone().unwrap_or_else(|| sc.robot_path());
        let (robot, vehicle) = match skidlab_urdf::load_vehicle(&robot_path) {
            Ok(v) => v,
            Err(e) if ov.robot.is_none() => {
                return Err(sc
                    .error_at(&["vehicle", "robot"], format!("vehicle.robot: {e}"))
                    .into());
            }
            Err(e) => return Err(e.into()),
        };
        let p = vehicle.params;
        let mut base = sc.base_material();
        if let Some(t) = &ov.terrain {
            base = Material::preset(t).ok_or_else(|| {
                Failure::Input(format!(
                    "error: invalid value `{t}` for `--terrain`: expected one of {}",
                    Material::preset_names().join(", ")
                ))
            })?;
        }
        if let Some(mu) = ov.mu {
            base.mu = check_override("--mu", mu, false)?;
            base.name = format!("{} (mu {mu})", base.name);
        }
        crate::bounds::check_mu(&sc, base.mu, ov.mu.is_some())?;
        let regions = s
            .terrain
            .regions
            .iter()
            .map(|r| {
                let mut m = r
                    .preset
                    .as_deref()
                    .and_then(Material::preset)
                    .unwrap_or(Material {
                        name: "custom".into(),
                        mu: 0.0,
                        f_r: base.f_r,
                    });
                if let Some(mu) = r.mu {
                    m.mu = mu;
                }
                if let Some(f) = r.f_r {
                    m.f_r = f;
                }
                if let Some(n) = &r.name {
                    m.name = n.clone();
                }
                let shape = match &r.polygon_m {
                    Some(v) => RegionShape::Polygon {
                        vertices_m: v.clone(),
                    },
                    None => RegionShape::Rect {
                        x_min_m: r.x_min_m.unwrap_or(0.0),
                        x_max_m: r.x_max_m.unwrap_or(0.0),
                        y_min_m: r.y_min_m.unwrap_or(0.0),
                        y_max_m: r.y_max_m.unwrap_or(0.0),
                    },
                };
                Region { shape, material: m }
            })
            .collect();
        let terrain_map = TerrainMap {
            base: base.clone(),
            regions,
        };
        let eps = s.terrain.eps_sgn_m_s;
        let terrain = TerrainParams::new(base.mu, base.f_r, eps)
            .map_err(|e| Failure::Input(format!("error: {e}")))?;
        let belief = ov.mu_belief_scale.unwrap_or(s.controller.mu_belief_scale);
        check_override("--mu-belief", belief, true)?;
        let nominal = TerrainParams::new(
            base.mu * belief,
            base.f_r * s.controller.f_r_belief_scale,
            eps,
        )
        .map_err(|e| Failure::Input(format!("error: {e}")))?;
        let d0_m = s.controller.d0_m.unwrap_or(0.5 * p.l_f());
        if !(d0_m > 0.0 && d0_m < p.l_f()) {
            return Err(sc
                .error_at(
                    &["controller", "d0_m"],
                    format!(
                        "controller.d0_m = {d0_m} must lie in (0, l_f) = (0, {:.4}) m (l_f from `{}`)",
                        p.l_f(),
                        robot_path.display()
                    ),
                )
                .into());
        }
        let k0 = s.controller.k0;
        if !skidlab_control::paper::a_k(k0)
            .complex_eigenvalues()
            .iter()
            .all(|l| l.re < 0.0)
        {
            return Err(sc
                .error_at(
                    &["controller", "k0"],
                    format!("controller.k0 = {k0:?}: A + B K0 must be Hurwitz (for example the paper's [-1, -2.4142, -2.4142])"),
                )
                .into());
        }
        let bound = PaperConfig::eta1_stability_bound_m_s(&p, d0_m);
        let eta1_min_m_s = s.controller.eta1_min_m_s.unwrap_or((1.2 * bound).max(0.1));
        let duration_s = match ov.duration_s {
            Some(d) => check_override("--duration", d, true)?,
            None => s.sim.duration_s,
        };
        let sim = SimConfig {
            sample_period_s: s.sim.sample_period_s,
            duration_s,
            torque_limit_nm: s.sim.torque_limit_nm,
            max_speed_m_s: s.sim.max_speed_m_s,
        };
        crate::bounds::check_work(&sc, &sim, ov.duration_s.is_some())?;
        let sensor = SensorConfig {
            sigma_pos_m: s.sensor.sigma_pos_m,
            sigma_theta_rad: s.sensor.sigma_theta_rad,
            delay_samples: s.sensor.delay_samples,
        };
        let trajectory = match s.trajectory.clone() {
            TrajectorySpec::Circle {
                centre_m,
                radius_m,
                omega_rad_s,
                phase_rad,
            } => Trajectory::Circle {
                centre_m,
                radius_m,
                omega_rad_s,
                phase_rad,
            },
            TrajectorySpec::FigureEight {
                centre_m,
                half_width_m,
                omega_rad_s,
            } => Trajectory::FigureEight {
                centre_m,
                half_width_m,
                omega_rad_s,
            },
            TrajectorySpec::LaneChange {
                start_m,
                speed_m_s,
                offset_m,
                t_start_s,
                duration_s,
            } => Trajectory::LaneChange {
                start_m,
                speed_m_s,
                offset_m,
                t_start_s,
                duration_s,
            },
        };
        let trajectory = match ov.speed_m_s {
            None => trajectory,
            Some(v) => with_speed(trajectory, check_override("--speed", v, true)?),
        };
        // A trajectory faster than the vehicle can sanely follow is refused up front.
        let vmax = trajectory.max_speed_m_s(duration_s.min(1000.0));
        if vmax > 0.5 * sim.max_speed_m_s {
            return Err(sc
                .error_at(
                    &["trajectory"],
                    format!(
                        "trajectory: peak reference speed {vmax:.2} m/s is above half of sim.max_speed_m_s = {} m/s; the vehicle cannot follow it",
                        sim.max_speed_m_s
                    ),
                )
                .into());
        }
        let h = s.sim.plant_step_s;
        // The schema admits only the names of `INTEGRATORS`.
        let integrator = if s.sim.integrator == "dopri5" {
            Integrator::Adaptive {
                rtol: s.sim.rtol,
                atol: s.sim.atol,
                h_max_s: h.max(sim.sample_period_s),
            }
        } else {
            Integrator::fixed_step(&s.sim.integrator, h).unwrap_or(Integrator::Rk4 { h_s: h })
        };
        let seed = ov.seed.unwrap_or(s.sim.seed);
        Ok(Self {
            scenario: sc,
            robot_path,
            robot,
            vehicle,
            terrain_map,
            terrain,
            nominal,
            d0_m,
            eta1_min_m_s,
            sim,
            sensor,
            seed,
            trajectory,
            integrator,
        })
    }

    /// Initial pose (X, Y, θ).
    pub fn initial_pose(&self) -> [f64; 3] {
        self.scenario.spec.vehicle.initial_pose
    }

    /// Builds a plant by name (`reduced`, `planar`).
    pub fn make_plant(&self, name: &str) -> Result<Box<dyn Plant>, Failure> {
        let p = self.vehicle.params;
        let pose = self.initial_pose();
        match name {
            "reduced" => Ok(Box::new(ReducedPlant::new(
                ReducedModel {
                    params: p,
                    terrain: self.terrain,
                    d0_m: self.d0_m,
                },
                self.integrator,
                pose,
            ))),
            "planar" => Ok(Box::new(PlanarPlant::new(
                PlanarModel {
                    params: p,
                    terrain: self.terrain,
                },
                self.integrator,
                pose,
            ))),
            "rapier" => Ok(Box::new(
                self.make_rapier(skidlab_physics::DriveMode::Torque)?,
            )),
            other => Err(Failure::Input(format!(
                "error: unknown plant `{other}`: expected one of reduced, planar, rapier, all"
            ))),
        }
    }

    /// The rapier options of the scenario's `[physics]` section (defaults otherwise).
    pub fn rapier_options(&self) -> skidlab_physics::RapierOptions {
        let ph = &self.scenario.spec.physics;
        let mut o = skidlab_physics::RapierOptions::default();
        if let Some(dt) = ph.dt_s {
            o.dt_s = dt;
        }
        if let Some(n) = ph.solver_iterations {
            o.solver_iterations = n;
        }
        match ph.wheel_contact.as_deref() {
            Some("cylinder") => o.wheel_geometry = skidlab_physics::WheelGeometry::UrdfCollision,
            Some("cylinder-one-point") => {
                o.wheel_geometry = skidlab_physics::WheelGeometry::CylinderOnePoint
            }
            _ => o.wheel_geometry = skidlab_physics::WheelGeometry::Sphere,
        }
        o.envelope.max_speed_m_s = self.sim.max_speed_m_s.max(1.0) * 2.5;
        o
    }

    /// Builds the rapier plant from the already parsed URDF robot (one parse for parameters and
    /// physics), on the scenario's terrain map.
    pub fn make_rapier(
        &self,
        drive: skidlab_physics::DriveMode,
    ) -> Result<skidlab_physics::RapierPlant, Failure> {
        let mut o = self.rapier_options();
        o.drive = drive;
        let pose = self.initial_pose();
        let mesh_dir = self
            .robot_path
            .parent()
            .unwrap_or(Path::new("."))
            .to_path_buf();
        skidlab_physics::RapierPlant::from_robot(
            &self.robot,
            &self.robot_path.display().to_string(),
            &mesh_dir,
            self.terrain_map.clone(),
            skidlab_physics::PlanarPose::new(pose[0], pose[1], pose[2]),
            o,
        )
        .map_err(|e| match e {
            skidlab_physics::BuildError::Settle(_) => Failure::Runtime(format!("error: {e}")),
            _ => Failure::Input(format!("error: {e}")),
        })
    }

    /// Builds the scenario's estimator.
    pub fn make_estimator(&self) -> Box<dyn Differentiator> {
        let e = &self.scenario.spec.estimator;
        if e.kind == "levant" {
            Box::new(LevantRed::new(LevantConfig {
                lambda: e.levant_lambda,
                lipschitz: e.levant_lipschitz,
            }))
        } else {
            Box::new(StepByStepSta::new(StaConfig {
                k: e.k,
                lipschitz: e.lipschitz,
                t2_star_s: e.t2_star_s,
                discretisation: if e.discretisation == "explicit" {
                    Discretisation::Explicit
                } else {
                    Discretisation::Implicit
                },
            }))
        }
    }

    /// The reference path of D sampled every 0.05 s over the run, as the recording draws it
    /// (at most 100 000 points: a longer run is sampled more coarsely).
    pub fn reference_polyline_m(&self) -> Vec<[f64; 2]> {
        let step = (self.sim.duration_s / 100_000.0).max(0.05);
        let n = (self.sim.duration_s / step).ceil().min(100_000.0) as usize;
        (0..=n)
            .map(|i| self.trajectory.eval(i as f64 * step).p_m)
            .collect()
    }

    /// The rerun recorder of one run into `rec` (the observer of `skidlab run --save`), with
    /// the reference path from [`Setup::reference_polyline_m`].
    pub fn rerun_recorder(
        &self,
        rec: &skidlab_viz::Recording,
        plant: &str,
        controller: &str,
        reference_xy_m: &[[f64; 2]],
    ) -> Result<skidlab_viz::RerunRecorder, Failure> {
        let info = skidlab_viz::RunInfo {
            plant,
            controller,
            vehicle: &self.vehicle,
            d0_m: self.d0_m,
            terrain: &self.terrain_map,
            reference_xy_m,
        };
        let opts = skidlab_viz::RecorderOptions {
            chassis: skidlab_viz::ChassisBox::from_urdf(&self.robot, &self.vehicle.base_link),
            ..Default::default()
        };
        skidlab_viz::RerunRecorder::with_options(rec, info, opts)
            .map_err(|e| Failure::Runtime(format!("error: cannot record: {e}")))
    }

    /// Builds a controller by name (`adaptive`, `state-feedback`).
    pub fn make_controller(&self, name: &str) -> Result<Box<dyn Controller>, Failure> {
        use skidlab_control::{
            CascadeConfig, CascadeController, DobConfig, DobController, IcrAdaptiveConfig,
            IcrAdaptiveController, IntegralConfig, IntegralController, RobustController,
            RobustError,
        };
        let (p, n, d0, tr, ts) = (
            self.vehicle.params,
            self.nominal,
            self.d0_m,
            self.trajectory.clone(),
            self.sim.sample_period_s,
        );
        // The controller must know the limit the loop applies (it keeps steering priority).
        let limit = self.sim.torque_limit_nm;
        // `robust` also limits each side to a multiple of its believed traction capacity
        // μ m g R / 2 (tighter of that and the loop's own limit).
        let f = self.scenario.spec.controller.traction_limit_factor;
        let traction =
            (f > 0.0).then(|| f * n.mu * p.m() * skidlab_core::GRAVITY_M_S2 * p.r() / 2.0);
        let robust_limit = match (limit, traction) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        fn boxed<C: Controller + 'static>(
            c: Result<C, RobustError>,
        ) -> Result<Option<Box<dyn Controller>>, Failure> {
            c.map(|c| Some(Box::new(c) as Box<dyn Controller>))
                .map_err(|e| Failure::Input(format!("error: {e}")))
        }
        let remedy = match name {
            "robust" => {
                let cfg = CascadeConfig {
                    torque_limit_nm: robust_limit,
                    ..CascadeConfig::robust()
                };
                boxed(RobustController::with_config(p, n, d0, tr, ts, cfg))?
            }
            "cascade" => {
                let cfg = CascadeConfig {
                    torque_limit_nm: limit,
                    ..CascadeConfig::default()
                };
                boxed(CascadeController::new(p, n, d0, tr, ts, cfg))?
            }
            "dob" => {
                let cfg = DobConfig {
                    torque_limit_nm: limit,
                    ..DobConfig::default()
                };
                boxed(DobController::new(p, n, d0, tr, ts, cfg))?
            }
            "integral" => {
                let cfg = IntegralConfig {
                    torque_limit_nm: limit,
                    ..IntegralConfig::default()
                };
                boxed(IntegralController::new(p, n, d0, tr, ts, cfg))?
            }
            "icr-adaptive" => {
                let cfg = IcrAdaptiveConfig {
                    torque_limit_nm: limit,
                    ..IcrAdaptiveConfig::default()
                };
                boxed(IcrAdaptiveController::new(p, n, d0, tr, ts, cfg))?
            }
            _ => None,
        };
        if let Some(c) = remedy {
            return Ok(c);
        }
        let c = &self.scenario.spec.controller;
        let law = match name {
            "state-feedback" => Law::StateFeedback,
            "adaptive" => Law::Adaptive {
                gamma: c.adaptive.gamma,
                sigma: c.adaptive.sigma,
                q_diag: c.adaptive.q_diag,
            },
            other => {
                return Err(Failure::Input(format!(
                    "error: unknown controller `{other}`: expected one of {}, both, all",
                    CONTROLLERS.join(", ")
                )));
            }
        };
        let cfg = PaperConfig {
            d0_m: self.d0_m,
            eta1_min_m_s: self.eta1_min_m_s,
            k0: c.k0,
            law,
            nominal: self.nominal,
            eta2_source: if c.eta2_source == "heading" {
                skidlab_control::paper::Eta2Source::Heading {
                    lipschitz: c.heading_lipschitz,
                }
            } else {
                skidlab_control::paper::Eta2Source::Acceleration
            },
        };
        let ctl = PaperController::new(
            self.vehicle.params,
            cfg,
            self.trajectory.clone(),
            self.make_estimator(),
            self.sim.sample_period_s,
        )
        .map_err(|e| Failure::Input(format!("error: {e}")))?;
        Ok(Box::new(ctl))
    }
}
