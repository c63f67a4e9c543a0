//! Resolve: scenario + command-line overrides → [`RunSpec`], plain and fully resolved data
//! (MuJoCo's model side). Every check is done here, once; no raw scenario is kept. The blocks
//! are built from a `RunSpec` by [`crate::build`].

use std::path::PathBuf;

use skidlab_control::{
    AdaptiveGains, ControlContext, EstimatorConfig, LevantConfig, PaperConfig, StaConfig,
    Trajectory, paper::Eta2Source,
};
use skidlab_core::{
    ControllerChoice, EstimatorKind, Eta2SourceKind, IntegratorKind, Material, PlantKind, Region,
    RegionShape, SideCoupling, TerrainMap, TerrainParams, WheelContact,
};
use skidlab_models::Integrator;
use skidlab_scenario::{Scenario, ScenarioSpec};
use skidlab_sim::{SensorConfig, SimConfig};
use skidlab_urdf::Vehicle;
use skidlab_validate::Thresholds;

use crate::error::Failure;

/// Command-line overrides of scenario values (`--robot`, `--mu`, `--duration`, `--seed`, ...).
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
    /// Plants to run (`--plant`), replacing the scenario's `sim.plants`.
    pub plants: Option<Vec<PlantKind>>,
    /// Controllers to run (`--controller`), replacing the scenario's `controller.names`.
    pub controllers: Option<Vec<ControllerChoice>>,
    /// URDF reading flags (`--package-path`, `--wheel-radius`, `--lock-joint`), on top of the
    /// scenario's `[vehicle]` keys.
    pub urdf: crate::params::UrdfArgs,
    /// Slope angle α [deg] (`sweep --slope`): replaces `[terrain.slope] angle_deg`, or adds a
    /// slope rising along +x with the default model where the scenario has none.
    pub slope_deg: Option<f64>,
    /// RMS height of a rough ground [m] (`sweep --roughness`): replaces `[terrain.ground]
    /// rms_height_m` of a `kind = "rough"` ground (its correlation length, seed and extent stay).
    pub rough_rms_m: Option<f64>,
    /// The vehicle as an earlier resolve of the same scenario, robot and URDF flags read it
    /// ([`RunSpec::loaded_vehicle`]): used as it is, instead of reading `robot` again. The
    /// cases of a sweep or a comparison share one vehicle.
    pub vehicle: Option<std::sync::Arc<LoadedVehicle>>,
}

/// The control settings of a run that are not vehicle, terrain or clock.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlSettings {
    /// K0.
    pub k0: [f64; 3],
    /// Adaptive-law gains.
    pub adaptive: AdaptiveGains,
    /// Source of η2.
    pub eta2_source: Eta2Source,
    /// Estimator of the paper's controllers.
    pub estimator: EstimatorConfig,
    /// `robust`'s traction limit factor (0 disables it).
    pub traction_limit_factor: f64,
    /// External controllers' `ready` timeout [s].
    pub exec_startup_timeout_s: f64,
    /// External controllers' per-sample timeout [s].
    pub exec_sample_timeout_s: f64,
}

/// Everything a run needs, resolved once from a scenario and the overrides.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The scenario file.
    pub scenario_path: PathBuf,
    /// The scenario's name.
    pub scenario_name: Option<String>,
    /// The URDF path in effect.
    pub robot_path: PathBuf,
    /// The URDF text that was read (a xacro file's expansion, which depends on its arguments
    /// and on the files it includes).
    pub urdf_text: std::sync::Arc<str>,
    /// The xacro arguments in effect (empty for a plain URDF).
    pub xacro_args: Vec<(String, String)>,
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
    /// Initial pose (X [m], Y [m], θ [rad]) of the CoM.
    pub initial_pose: [f64; 3],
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
    /// Control settings.
    pub control: ControlSettings,
    /// Rapier plant settings.
    pub physics: skidlab_physics::RapierOptions,
    /// Validator thresholds.
    pub validation: Thresholds,
    /// Every n-th sample goes to timeseries.csv.
    pub timeseries_every: u64,
    /// Plants of the run matrix.
    pub plants: Vec<PlantKind>,
    /// Controllers of the run matrix.
    pub controllers: Vec<ControllerChoice>,
}

fn check_override(name: &str, v: f64, positive: bool) -> Result<f64, Failure> {
    if v.is_finite() && (v > 0.0 || (!positive && v >= 0.0)) {
        Ok(v)
    } else {
        let want = if positive { "> 0" } else { ">= 0" };
        Err(Failure::Input(format!(
            "error: invalid value `{v}` for `{name}`: expected a finite number {want}",
            v = skidlab_core::num::short(v)
        )))
    }
}

/// The same trajectory at another reference speed [m/s].
pub fn with_speed(mut t: Trajectory, v: f64) -> Trajectory {
    // A figure-eight's speed peaks once per lap: scale its rate by v over that peak.
    let lap_peak_m_s = match t {
        Trajectory::FigureEight { omega_rad_s, .. } => {
            t.max_speed_m_s(2.0 * std::f64::consts::PI / omega_rad_s)
        }
        _ => f64::NAN,
    };
    match &mut t {
        Trajectory::Circle {
            radius_m,
            omega_rad_s,
            ..
        } => *omega_rad_s = omega_rad_s.signum() * v / *radius_m,
        Trajectory::FigureEight { omega_rad_s, .. } => {
            *omega_rad_s = *omega_rad_s * v / lap_peak_m_s
        }
        Trajectory::LaneChange { speed_m_s, .. } => *speed_m_s = v,
    }
    t
}

/// Rapier's ground is a square of ±`ground_half_extent_m`: a start off it, or a reference
/// that leaves it within the run, would only end in a fall; both are refused before the run,
/// at their scenario key.
fn check_on_ground(
    sc: &Scenario,
    physics: &skidlab_physics::RapierOptions,
    trajectory: &Trajectory,
    duration_s: f64,
) -> Result<(), Failure> {
    // The margins of the physics plant's own start check and edge stop.
    use skidlab_physics::{EDGE_MARGIN_M, START_EDGE_MARGIN_M};
    let half_m = physics.ground_half_extent_m;
    let off = |p: [f64; 2], margin_m: f64| p[0].abs().max(p[1].abs()) > half_m - margin_m;
    let pose = sc.spec.vehicle.initial_pose;
    if off([pose[0], pose[1]], START_EDGE_MARGIN_M) {
        return Err(sc
            .error_at(
                &["vehicle", "initial_pose"],
                format!(
                    "vehicle.initial_pose = {}: the start is off rapier's ground, which extends ±{} m in x and y (start within ±{} m, or run without the rapier plant)",
                    skidlab_core::num::short_list(&pose),
                    skidlab_core::num::short(half_m),
                    skidlab_core::num::short(half_m - START_EDGE_MARGIN_M)
                ),
            )
            .into());
    }
    // At most 100 000 samples of the reference, at least one per second of the run.
    let n = (duration_s.ceil() as u64).clamp(1, 100_000);
    for k in 0..=n {
        let t = duration_s * k as f64 / n as f64;
        let p = trajectory.eval(t).p_m;
        if off(p, EDGE_MARGIN_M) {
            return Err(sc
                .error_at(
                    &["trajectory"],
                    format!(
                        "trajectory: the reference reaches ({}, {}) m at t = {} s, off rapier's ground, which extends ±{} m in x and y (shorten the run with --duration, or run without the rapier plant)",
                        skidlab_core::num::short(p[0]),
                        skidlab_core::num::short(p[1]),
                        skidlab_core::num::short(t),
                        skidlab_core::num::short(half_m)
                    ),
                )
                .into());
        }
    }
    Ok(())
}

/// The base material (scenario preset and overrides, then `--terrain` and `--mu`) and the
/// regions.
fn resolve_terrain(sc: &Scenario, ov: &Overrides) -> Result<TerrainMap, Failure> {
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
    crate::bounds::check_mu(sc, base.mu, ov.mu.is_some())?;
    let regions = sc
        .spec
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
    Ok(TerrainMap {
        base,
        regions,
        slope: resolve_slope(sc, ov)?,
        ground: crate::ground::resolve_ground(sc, ov.rough_rms_m)?,
        friction_raster: crate::ground::resolve_friction_map(sc)?,
    })
}

/// d0, K0 and the η1 floor, checked once against the vehicle (0 < d0 < l_f, A + B K0 Hurwitz).
fn resolve_output_point(sc: &Scenario, v: &Vehicle, robot: &str) -> Result<(f64, f64), Failure> {
    let c = &sc.spec.controller;
    let p = v.params;
    let d0_m = c.d0_m.unwrap_or(0.5 * p.l_f());
    if !(d0_m > 0.0 && d0_m < p.l_f()) {
        return Err(sc
            .error_at(
                &["controller", "d0_m"],
                format!(
                    "controller.d0_m = {} must lie in (0, l_f) = (0, {:.4}) m (l_f from `{robot}`)",
                    skidlab_core::num::short(d0_m),
                    p.l_f(),
                ),
            )
            .into());
    }
    let hurwitz = skidlab_control::paper::a_k(c.k0)
        .complex_eigenvalues()
        .iter()
        .all(|l| l.re < 0.0);
    if !hurwitz {
        return Err(sc
            .error_at(
                &["controller", "k0"],
                format!("controller.k0 = {}: A + B K0 must be Hurwitz (for example the paper's [-1, -2.4142, -2.4142])", skidlab_core::num::short_list(&c.k0)),
            )
            .into());
    }
    let bound = PaperConfig::eta1_stability_bound_m_s(&p, d0_m);
    let eta1_min_m_s = c.eta1_min_m_s.unwrap_or((1.2 * bound).max(0.1));
    Ok((d0_m, eta1_min_m_s))
}

fn resolve_control(s: &ScenarioSpec) -> ControlSettings {
    let c = &s.controller;
    let e = &s.estimator;
    ControlSettings {
        k0: c.k0,
        adaptive: AdaptiveGains {
            gamma: c.adaptive.gamma,
            sigma: c.adaptive.sigma,
            q_diag: c.adaptive.q_diag,
        },
        eta2_source: match c.eta2_source {
            Eta2SourceKind::Heading => Eta2Source::Heading {
                lipschitz: c.heading_lipschitz,
            },
            Eta2SourceKind::Acceleration => Eta2Source::Acceleration,
        },
        estimator: match e.kind {
            EstimatorKind::Levant => EstimatorConfig::Levant(LevantConfig {
                lambda: e.levant_lambda,
                lipschitz: e.levant_lipschitz,
            }),
            EstimatorKind::Sta => EstimatorConfig::Sta(StaConfig {
                k: e.k,
                lipschitz: e.lipschitz,
                t2_star_s: e.t2_star_s,
                discretisation: e.discretisation,
            }),
        },
        traction_limit_factor: c.traction_limit_factor,
        exec_startup_timeout_s: c.exec.startup_timeout_s,
        exec_sample_timeout_s: c.exec.sample_timeout_s,
    }
}

/// The analytic plants' integrator of `[sim]`.
fn resolve_integrator(s: &ScenarioSpec) -> Integrator {
    let m = &s.sim;
    // Dormand–Prince's largest step is the longer of the sub-step and the sample.
    let h = match m.integrator {
        IntegratorKind::Dopri5 => m.plant_step_s.max(m.sample_period_s),
        _ => m.plant_step_s,
    };
    Integrator::of_kind(m.integrator, h, m.rtol, m.atol)
}

/// The rapier options of `[physics]` (defaults otherwise).
fn resolve_physics(s: &ScenarioSpec, sim: &SimConfig) -> skidlab_physics::RapierOptions {
    let ph = &s.physics;
    let mut o = skidlab_physics::RapierOptions::default();
    if let Some(dt) = ph.dt_s {
        o.dt_s = dt;
    }
    if let Some(n) = ph.solver_iterations {
        o.solver_iterations = n;
    }
    if let Some(n) = ph.pgs_iterations {
        o.pgs_iterations = n;
    }
    o.wheel_geometry = match ph.wheel_contact.unwrap_or(WheelContact::Sphere) {
        WheelContact::Cylinder => skidlab_physics::WheelGeometry::UrdfCollision,
        WheelContact::CylinderOnePoint => skidlab_physics::WheelGeometry::CylinderOnePoint,
        WheelContact::Sphere => skidlab_physics::WheelGeometry::Sphere,
    };
    o.side_coupling = rapier_side_coupling(ph.side_coupling.unwrap_or(SideCoupling::None));
    o.envelope.max_speed_m_s = sim.max_speed_m_s.max(1.0) * 2.5;
    o
}

/// The rapier plant's side coupling of a scenario's (or `drive --side-coupling`'s) name.
pub fn rapier_side_coupling(c: SideCoupling) -> skidlab_physics::SideCoupling {
    match c {
        SideCoupling::None => skidlab_physics::SideCoupling::Independent,
        SideCoupling::Chain => skidlab_physics::SideCoupling::Chain,
    }
}

/// The validator's thresholds: documented defaults, overridden by `[validation]`.
fn resolve_validation(s: &ScenarioSpec, v: &Vehicle, mu: f64) -> Thresholds {
    let mut th = Thresholds::defaults(&v.params, mu);
    let x = &s.validation;
    for (set, field) in [
        (x.load_rel_tol, &mut th.load_rel_tol),
        (x.slip_tol, &mut th.slip_tol),
        (x.omega_min_rad_s, &mut th.omega_min_rad_s),
        (x.prediction_tol_m, &mut th.prediction_abs_m),
        (x.f_plus_n2, &mut th.f_plus_n2),
        (x.flat_ground_deg, &mut th.flat_ground_deg),
    ] {
        if let Some(v) = set {
            *field = v;
        }
    }
    th
}

/// The reference of `[trajectory]` (at `--speed` if given), refused if the vehicle cannot
/// sanely follow it.
fn resolve_trajectory(
    sc: &Scenario,
    ov: &Overrides,
    sim: &SimConfig,
) -> Result<Trajectory, Failure> {
    let trajectory = sc.spec.trajectory.clone();
    let trajectory = match ov.speed_m_s {
        None => trajectory,
        Some(v) => with_speed(trajectory, check_override("--speed", v, true)?),
    };
    let vmax = trajectory.max_speed_m_s(sim.duration_s.min(1000.0));
    if vmax > 0.5 * sim.max_speed_m_s {
        return Err(sc
            .error_at(
                &["trajectory"],
                format!(
                    "trajectory: peak reference speed {vmax:.2} m/s is above half of sim.max_speed_m_s = {} m/s; the vehicle cannot follow it",
                    skidlab_core::num::short(sim.max_speed_m_s)
                ),
            )
            .into());
    }
    Ok(trajectory)
}

/// `[terrain.slope]` with `--slope` applied: its angle replaced, or, where the scenario has
/// none, a slope rising along +x with the default model and load transfer.
fn slope_spec(sc: &Scenario, ov: &Overrides) -> Option<skidlab_scenario::SlopeSpec> {
    let mut spec = sc.spec.terrain.slope.clone();
    if let Some(a) = ov.slope_deg {
        let s = spec.get_or_insert(skidlab_scenario::SlopeSpec {
            angle_deg: a,
            uphill_deg: 0.0,
            model: skidlab_scenario::SlopeModel::Slope,
            load_transfer: true,
        });
        s.angle_deg = a;
    }
    spec
}

/// The ground plane's slope of `[terrain.slope]` and `--slope` (level without either).
fn resolve_slope(sc: &Scenario, ov: &Overrides) -> Result<skidlab_core::Slope, Failure> {
    if let Some(a) = ov.slope_deg {
        crate::bounds::slope_flag(a)?;
    }
    match slope_spec(sc, ov) {
        None => Ok(skidlab_core::Slope::FLAT),
        Some(s) => skidlab_core::Slope::new(s.angle_deg.to_radians(), s.uphill_deg.to_radians())
            .map_err(|e| {
                sc.error_at(
                    &["terrain", "slope", "angle_deg"],
                    format!("terrain.slope: {e}"),
                )
                .into()
            }),
    }
}

/// A vehicle read from its URDF file (or a xacro file's expansion): what a run keeps of the
/// file. [`Overrides::vehicle`] hands one to later resolves of the same scenario, which then
/// neither read nor expand the file again.
#[derive(Debug, Clone)]
pub struct LoadedVehicle {
    /// The URDF or xacro file.
    pub path: PathBuf,
    /// The text that was read: the file's, or its xacro expansion.
    pub urdf_text: std::sync::Arc<str>,
    /// The xacro arguments of the expansion (empty for a plain URDF).
    pub xacro_args: Vec<(String, String)>,
    /// The parsed file.
    pub robot: skidlab_urdf::urdf_rs::Robot,
    /// What skidlab derived from it.
    pub vehicle: Vehicle,
}

/// Reads the vehicle as [`resolve`] does, for [`Overrides::vehicle`] of later resolves.
pub fn load_vehicle(
    sc: &Scenario,
    ov: &Overrides,
) -> Result<std::sync::Arc<LoadedVehicle>, Failure> {
    resolve_vehicle(sc, ov).map(std::sync::Arc::new)
}

/// Loads the vehicle: [`Overrides::vehicle`] if given, else `--robot`, else the scenario's
/// `vehicle.robot` (its error then points at that key).
fn resolve_vehicle(sc: &Scenario, ov: &Overrides) -> Result<LoadedVehicle, Failure> {
    if let Some(v) = &ov.vehicle {
        return Ok(LoadedVehicle::clone(v));
    }
    if ov.robot.is_none()
        && let Some(e) = sc.robot_file_problem()
    {
        return Err(e.into());
    }
    let robot_path = ov.robot.clone().unwrap_or_else(|| sc.robot_path());
    let s = &sc.spec;
    let urdf_opts = ov.urdf.over(skidlab_urdf::LoadOptions {
        package_paths: sc.package_paths(),
        wheel_radius_m: s.vehicle.wheel_radius_m,
        lock_joints: s.vehicle.lock_joints.clone(),
        xacro_args: s.vehicle.xacro_args.clone().into_iter().collect(),
        ..skidlab_urdf::LoadOptions::default()
    })?;
    let loaded = match skidlab_urdf::read_urdf(&robot_path, &urdf_opts) {
        Ok(t) => skidlab_urdf::vehicle_from_text(&t, &robot_path, &urdf_opts).map(|rv| (t, rv)),
        Err(e) => Err(e),
    };
    match loaded {
        Ok((text, (robot, vehicle))) => Ok(LoadedVehicle {
            xacro_args: if text.expanded {
                urdf_opts.xacro_args.clone()
            } else {
                Vec::new()
            },
            urdf_text: text.text.into(),
            path: robot_path,
            robot,
            vehicle,
        }),
        // A joint to lock that the file lacks, named by the scenario (not by `--lock-joint`):
        // point at `lock_joints` and name that key.
        Err(skidlab_urdf::UrdfError::UnknownLockJoint { path, name, known })
            if s.vehicle.lock_joints.contains(&name) && !ov.urdf.lock_joint.contains(&name) =>
        {
            Err(sc
                .error_at(
                    &["vehicle", "lock_joints"],
                    format!(
                        "{path}: vehicle.lock_joints: `{name}`: no such joint; joints in the file: {known:?}"
                    ),
                )
                .into())
        }
        Err(e @ skidlab_urdf::UrdfError::Interrupted { .. }) => Err(e.into()),
        Err(e) if ov.robot.is_none() => Err(sc
            .error_at(&["vehicle", "robot"], format!("vehicle.robot: {e}"))
            .into()),
        Err(e) => Err(e.into()),
    }
}

/// Resolves a checked scenario and the overrides into a [`RunSpec`]: the vehicle from its URDF,
/// the terrain, the controllers' settings checked against the vehicle, the clock, the
/// reference, the integrator, the physics and validation settings, and the run matrix.
pub fn resolve(sc: &Scenario, ov: &Overrides) -> Result<RunSpec, Failure> {
    let s = &sc.spec;
    let LoadedVehicle {
        path: robot_path,
        urdf_text,
        xacro_args,
        robot,
        vehicle,
    } = resolve_vehicle(sc, ov)?;
    let terrain_map = resolve_terrain(sc, ov)?;
    let base = &terrain_map.base;
    let eps = s.terrain.eps_sgn_m_s;
    let terrain = TerrainParams::new(base.mu, base.f_r, eps)
        .map_err(|e| Failure::Input(format!("error: {e}")))?;
    // The planar model sees the slope unless the scenario asks for the level model.
    // With the transfer, the in-plane gravity acts at the URDF's CoM height (spec sec. 2b).
    let model_slope =
        match &slope_spec(sc, ov) {
            Some(sl) if sl.model == skidlab_scenario::SlopeModel::Flat => skidlab_core::Slope::FLAT,
            Some(sl) if sl.load_transfer => terrain_map
                .slope
                .with_com_height(vehicle.com_height_m())
                .map_err(|e| Failure::Input(format!("error: {}: {e}", robot_path.display())))?,
            _ => terrain_map.slope,
        };
    let terrain = terrain.with_slope(model_slope);
    let belief = ov.mu_belief_scale.unwrap_or(s.controller.mu_belief_scale);
    check_override("--mu-belief", belief, true)?;
    let nominal = TerrainParams::new(
        base.mu * belief,
        base.f_r * s.controller.f_r_belief_scale,
        eps,
    )
    .map_err(|e| Failure::Input(format!("error: {e}")))?;
    let (d0_m, eta1_min_m_s) =
        resolve_output_point(sc, &vehicle, &robot_path.display().to_string())?;
    let duration_s = match ov.duration_s {
        Some(d) => check_override("--duration", d, true)?,
        None => s.sim.duration_s,
    };
    let sim = SimConfig {
        sample_period_s: s.sim.sample_period_s,
        duration_s,
        // Where the scenario sets none, the URDF wheel joints' effort limits do (the scaled
        // estimate of a file without them is only reported by `params`).
        torque_limit_nm: s
            .sim
            .torque_limit_nm
            .or((vehicle.torque_limit.source == "urdf effort")
                .then_some(vehicle.torque_limit.side_nm)),
        max_speed_m_s: s.sim.max_speed_m_s,
    };
    crate::bounds::check_work(sc, &sim, ov.duration_s.is_some())?;
    let sensor = SensorConfig {
        sigma_pos_m: s.sensor.sigma_pos_m,
        sigma_theta_rad: s.sensor.sigma_theta_rad,
        delay_samples: s.sensor.delay_samples,
    };
    let trajectory = resolve_trajectory(sc, ov, &sim)?;
    let validation = resolve_validation(s, &vehicle, terrain.mu);
    let plants = ov.plants.clone().unwrap_or_else(|| s.sim.plants.clone());
    let physics = resolve_physics(s, &sim);
    if plants.contains(&PlantKind::Rapier) {
        check_on_ground(sc, &physics, &trajectory, sim.duration_s)?;
        if physics.side_coupling == skidlab_physics::SideCoupling::Chain
            && let Some(reason) = skidlab_physics::chain_axles_error(&vehicle)
        {
            return Err(sc
                .error_at(
                    &["physics", "side_coupling"],
                    format!(
                        "physics.side_coupling = \"chain\": {}: {reason}",
                        vehicle.source
                    ),
                )
                .into());
        }
    }
    Ok(RunSpec {
        scenario_path: sc.path.clone(),
        scenario_name: s.name.clone(),
        robot_path,
        urdf_text,
        xacro_args,
        robot,
        vehicle,
        terrain_map,
        terrain,
        nominal,
        initial_pose: s.vehicle.initial_pose,
        d0_m,
        eta1_min_m_s,
        sensor,
        seed: ov.seed.unwrap_or(s.sim.seed),
        trajectory,
        integrator: resolve_integrator(s),
        control: resolve_control(s),
        physics,
        sim,
        validation,
        timeseries_every: s.outputs.timeseries_every as u64,
        plants,
        controllers: ov
            .controllers
            .clone()
            .unwrap_or_else(|| s.controller.names.clone()),
    })
}

impl RunSpec {
    /// The vehicle as it was read, for [`Overrides::vehicle`].
    pub fn loaded_vehicle(&self) -> std::sync::Arc<LoadedVehicle> {
        std::sync::Arc::new(LoadedVehicle {
            path: self.robot_path.clone(),
            urdf_text: self.urdf_text.clone(),
            xacro_args: self.xacro_args.clone(),
            robot: self.robot.clone(),
            vehicle: self.vehicle.clone(),
        })
    }

    /// What the user should know about this run before it starts, beyond the vehicle's own
    /// warnings: a reference slower than the η1 floor of the controllers that clamp η1 in
    /// α⁻¹ (the paper's and the DFL remedies) for much of the run (probe: at 0.1 m/s on a
    /// 0.194 m/s floor, adaptive diverged and state-feedback cycled up to 0.88 m on the exact
    /// reduced plant).
    pub fn advisories(&self) -> Vec<String> {
        self.advisories_for(&self.controllers)
    }

    /// [`RunSpec::advisories`] for the controllers that will run (`validate` runs its
    /// `--controller`, not the scenario's list).
    pub fn advisories_for(&self, controllers: &[ControllerChoice]) -> Vec<String> {
        use skidlab_core::kinds::{ControllerChoice as C, ControllerKind as K};
        let clamped: Vec<String> = controllers
            .iter()
            .filter(|c| {
                matches!(
                    c,
                    C::Builtin(
                        K::Adaptive | K::StateFeedback | K::Dob | K::Integral | K::IcrAdaptive
                    )
                )
            })
            .map(C::name)
            .collect();
        if clamped.is_empty() {
            return Vec::new();
        }
        let n = 2000;
        let speeds: Vec<f64> = (0..=n)
            .map(|i| {
                let d = self
                    .trajectory
                    .eval(self.sim.duration_s * i as f64 / n as f64)
                    .d1_m_s;
                d[0].hypot(d[1])
            })
            .collect();
        let slow =
            speeds.iter().filter(|&&v| v < self.eta1_min_m_s).count() as f64 / speeds.len() as f64;
        if slow < 0.1 {
            return Vec::new();
        }
        let (lo, hi) = speeds
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        vec![format!(
            "the reference moves slower than the η1 floor eta1_min = {} m/s for {} % of the run \
             (its speed {} to {} m/s): {} hold η1 at that floor in α⁻¹, so they cannot follow it \
             as the paper's analysis assumes; give a faster reference, or a lower \
             controller.eta1_min_m_s (the default is 1.2 × the stability bound 2.4142 d0 (1 + m d0² / I) of spec sec. 9 item 2: below the bound the loop through ζ'' is unstable)",
            skidlab_core::num::rounded(self.eta1_min_m_s, 3),
            skidlab_core::num::rounded(100.0 * slow, 3),
            skidlab_core::num::rounded(lo, 3),
            skidlab_core::num::rounded(hi, 3),
            clamped.join(", ")
        )]
    }

    /// Reads and checks a scenario file, then resolves it with the overrides.
    pub fn load(path: &std::path::Path, ov: &Overrides) -> Result<Self, Failure> {
        resolve(&Scenario::load(path)?, ov)
    }

    /// The context every built-in controller is built from.
    pub fn control_context(&self) -> ControlContext {
        ControlContext {
            params: self.vehicle.params,
            nominal: self.nominal,
            d0_m: self.d0_m,
            eta1_min_m_s: self.eta1_min_m_s,
            k0: self.control.k0,
            adaptive: self.control.adaptive,
            eta2_source: self.control.eta2_source,
            estimator: self.control.estimator,
            trajectory: self.trajectory.clone(),
            sample_period_s: self.sim.sample_period_s,
            torque_limit_nm: self.sim.torque_limit_nm,
            traction_limit_factor: self.control.traction_limit_factor,
        }
    }
}
