//! Build: a [`RunSpec`] → the blocks of one run (Drake's `DiagramBuilder`): plant, controller,
//! sensor and the observers. Each crate builds its own blocks (`skidlab_models::build_analytic`,
//! `skidlab_physics::RapierPlant::from_vehicle`, `skidlab_control::build`); this module only
//! wires the resolved data into them.

use skidlab_core::{Controller, ControllerChoice, Plant, PlantKind};
use skidlab_sim::PoseSensor;

use crate::error::Failure;
use crate::spec::RunSpec;

impl RunSpec {
    /// Builds a plant of `kind` at the scenario's initial pose.
    pub fn make_plant(&self, kind: PlantKind) -> Result<Box<dyn Plant>, Failure> {
        match skidlab_models::build_analytic(
            kind,
            self.vehicle.params,
            self.terrain,
            self.d0_m,
            self.integrator,
            self.initial_pose,
        ) {
            Some(p) => Ok(p),
            None => match self.build_rapier(skidlab_physics::DriveMode::Torque) {
                Ok(p) => Ok(Box::new(p)),
                // A vehicle that does not settle on its ground is this run's result (reported
                // with its diagnostic, the other runs go on), not the command's failure.
                Err(skidlab_physics::BuildError::Settle(p)) => {
                    // On level ground the vehicle itself is the suspect.
                    let hint = if self.terrain_map.ground.is_plane()
                        && self.terrain_map.slope.angle_rad == 0.0
                    {
                        "on level ground: check the robot's masses, inertias and collisions \
                         (`skidlab params`)"
                    } else {
                        "the ground under its start is steeper, higher or lower than it can \
                         stand on, or the robot's masses, inertias or collisions are off; check \
                         vehicle.initial_pose against the ground's heights and border, and \
                         `skidlab params`"
                    };
                    Ok(Box::new(UnsettledPlant {
                        name: kind.name(),
                        summary: p.summary(),
                        message: skidlab_physics::BuildError::Settle(p).to_string(),
                        hint,
                    }))
                }
                Err(e) => Err(e.into()),
            },
        }
    }

    /// The validator of this run (spec sec. 8): the vehicle, the analytic models' terrain, d0,
    /// the sample period, the integrator and the resolved thresholds.
    pub fn make_validator(&self) -> skidlab_validate::Validator {
        let v = skidlab_validate::Validator::new(skidlab_validate::ValidatorModel {
            vehicle: self.vehicle.params,
            terrain: self.terrain,
            d0_m: self.d0_m,
            sample_period_s: self.sim.sample_period_s,
            integrator: self.integrator,
            thresholds: self.validation,
        })
        .with_ground_slope(self.terrain_map.slope);
        if self.terrain_map.ground.is_plane() {
            v
        } else {
            v.with_shaped_ground(self.vehicle.com_height_m())
        }
    }

    /// Builds the rapier plant from the already parsed URDF robot (one parse for parameters and
    /// physics), on the scenario's terrain map.
    pub fn make_rapier(
        &self,
        drive: skidlab_physics::DriveMode,
    ) -> Result<skidlab_physics::RapierPlant, Failure> {
        self.build_rapier(drive).map_err(Failure::from)
    }

    /// [`Self::make_rapier`] with the plant's own error.
    fn build_rapier(
        &self,
        drive: skidlab_physics::DriveMode,
    ) -> Result<skidlab_physics::RapierPlant, skidlab_physics::BuildError> {
        let mut o = self.physics.clone();
        o.drive = drive;
        let pose = self.initial_pose;
        let plant = skidlab_physics::RapierPlant::from_vehicle(
            &self.vehicle,
            self.terrain_map.clone(),
            skidlab_physics::PlanarPose::new(pose[0], pose[1], pose[2]),
            o,
        )?;
        warn_isotropic_wheels(&plant);
        Ok(plant)
    }

    /// Builds a controller: a built-in one through `skidlab_control::build`, or an external
    /// process.
    pub fn make_controller(&self, c: &ControllerChoice) -> Result<Box<dyn Controller>, Failure> {
        match c {
            ControllerChoice::Builtin(kind) => {
                skidlab_control::build(*kind, &self.control_context())
                    .map_err(|e| Failure::Input(format!("error: controller `{kind}`: {e}")))
            }
            ControllerChoice::Exec(cmd) => {
                let mut cfg = skidlab_exec::ExecConfig::new(cmd.clone());
                cfg.name = c.name();
                cfg.startup_timeout_s = self.control.exec_startup_timeout_s;
                cfg.sample_timeout_s = self.control.exec_sample_timeout_s;
                let c = skidlab_exec::ExecController::spawn(
                    &cfg,
                    self.handshake(),
                    self.trajectory.clone(),
                )
                .map_err(|e| match e.failure {
                    skidlab_exec::ExecFailure::Config(_) => Failure::Input(format!("error: {e}")),
                    _ => Failure::Runtime(format!("error: {e}")),
                })?;
                Ok(Box::new(c))
            }
        }
    }

    /// What an external controller is told at the start (docs/controller-protocol.md): the
    /// clock, the vehicle as its designer may know it, d0, the torque limit, the believed
    /// terrain and the reference.
    pub fn handshake(&self) -> skidlab_exec::Handshake {
        let (ts, dur) = (self.sim.sample_period_s, self.sim.duration_s);
        skidlab_exec::Handshake {
            scenario: self
                .scenario_name
                .clone()
                .unwrap_or_else(|| self.scenario_path.display().to_string()),
            sample_period_s: ts,
            duration_s: dur,
            n_samples: skidlab_exec::Handshake::samples_of(dur, ts),
            seed: self.seed,
            params: self.vehicle.params,
            d0_m: self.d0_m,
            torque_limit_nm: self.sim.torque_limit_nm,
            terrain_belief: self.nominal,
            trajectory: self.trajectory.clone(),
        }
    }

    /// The pose sensor of the run, seeded.
    pub fn make_sensor(&self) -> PoseSensor {
        PoseSensor::new(self.sensor, self.seed)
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

    /// The rerun recorder of one run into `rec`, with the reference path from
    /// [`RunSpec::reference_polyline_m`].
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
}

/// The physics plant of a vehicle that did not settle on its ground before t = 0: it cannot
/// start ([`Plant::start_failure`]), so its run records no sample and stops with the settling
/// diagnostic.
struct UnsettledPlant {
    name: &'static str,
    /// The settling diagnostic (`vehicle did not settle: plant ... state ...`).
    message: String,
    /// Its one-line reason (`height change 35 m beyond ±0.5 m`).
    summary: String,
    /// Where to look: the ground under the start, or (on level ground) the robot.
    hint: &'static str,
}

impl Plant for UnsettledPlant {
    fn name(&self) -> &str {
        self.name
    }

    fn truth(&self) -> skidlab_core::PlantTruth {
        skidlab_core::PlantTruth::default()
    }

    fn advance(
        &mut self,
        _tau: &skidlab_core::WheelTorques,
        _dt_s: f64,
    ) -> Result<(), skidlab_core::PlantError> {
        Ok(())
    }

    fn start_failure(&self) -> Option<(String, String)> {
        Some((
            format!(
                "{} (while the vehicle was placed on the ground before t = 0: {})",
                self.message, self.hint
            ),
            format!(
                "the vehicle did not settle on its ground before t = 0: {}",
                self.summary
            ),
        ))
    }
}

/// Warns (once) where rapier's isotropic wheels left the chassis its own inertia and the
/// vehicle carries their gain ([`skidlab_physics::RapierPlant::inertia_gain_kgm2`]).
pub(crate) fn warn_isotropic_wheels(plant: &skidlab_physics::RapierPlant) {
    if let Some(gain) = plant.inertia_gain_kgm2() {
        crate::output::warn_once(&isotropic_wheels_note(plant.vehicle(), gain));
    }
}

/// What rapier's isotropic wheels do to a vehicle whose chassis could not give them their
/// difference: the chassis keeps its inertia and the vehicle gains `gain_kgm2` (roll, pitch,
/// yaw).
fn isotropic_wheels_note(v: &skidlab_physics::Vehicle, gain_kgm2: [f64; 3]) -> String {
    use skidlab_core::num::rounded;
    let c = &v.chassis.inertia_kgm2;
    let list = |x: [f64; 3]| -> String {
        let parts: Vec<String> = x.iter().map(|v| rounded(*v, 3)).collect();
        parts.join(", ")
    };
    format!(
        "{}: rapier: each wheel body gets its axle inertia about every axis (so that a sliding \
         wheel's friction opposes its slip), the difference to its URDF inertia taken from the \
         chassis, but here that would leave the chassis ({} kg, diagonal ixx, iyy, izz = [{}] \
         kg m^2, little against wheels of up to {} kg) no rigid body a mass can be (rapier \
         blew up on such chassis), so the chassis keeps its own inertia and the rapier vehicle \
         has [{}] kg m^2 more about its roll, pitch and yaw axes than the URDF: yaw +{} % of \
         the reduced and planar models' I = {} kg m^2. Where its wheels slide (ice, snow), such \
         a vehicle may need `[physics] pgs_iterations = 4` (the Rover Robotics Mega tipped \
         over within a second with rapier's 1 and tracked with 4)",
        v.source,
        rounded(v.chassis_mass_kg, 4),
        list([0, 1, 2].map(|a| c[a][a])),
        rounded(
            v.wheels.iter().map(|w| w.part.mass_kg).fold(0.0, f64::max),
            4
        ),
        list(gain_kgm2),
        rounded(100.0 * gain_kgm2[2] / v.params.i(), 2),
        rounded(v.params.i(), 4),
    )
}
