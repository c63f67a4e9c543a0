//! The rapier plant: build from a URDF, step, read the truth.

use std::sync::atomic::{AtomicU32, Ordering};

use rapier3d::prelude::*;
use rapier3d::utils::OrthonormalBasis;
use skidlab_core::{Plant, PlantError, PlantTruth, WheelId, WheelTorques, sgn_reg};

use crate::hooks::TerrainHook;
use crate::options::{
    DriveMode, EDGE_MARGIN_M, FrictionChoice, RapierOptions, START_EDGE_MARGIN_M,
};
use skidlab_urdf::Vehicle;

mod build;
mod ground;
pub use build::chain_axles_error;

/// Why a plant could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The URDF could not be read, parsed or turned into a vehicle (`skidlab_urdf`).
    #[error("cannot load URDF `{source_name}`: {reason}")]
    Urdf {
        /// Path or name of the URDF.
        source_name: String,
        /// Cause, as reported by the loader.
        reason: String,
    },
    /// The URDF is not a four-wheel skid-steer vehicle.
    #[error("URDF `{source_name}` is not a skid-steer vehicle: {reason}")]
    Vehicle {
        /// Path or name of the URDF.
        source_name: String,
        /// Cause.
        reason: String,
    },
    /// An option or the initial pose is out of range.
    #[error("invalid option: {0}")]
    Option(String),
    /// The vehicle did not settle onto the ground (non-finite state or envelope).
    #[error("vehicle did not settle: {0}")]
    Settle(PlantError),
}

/// Planar pose of the combined CoM [m, m, rad].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarPose {
    /// X of the combined CoM [m].
    pub x_m: f64,
    /// Y of the combined CoM [m].
    pub y_m: f64,
    /// Heading θ [rad].
    pub theta_rad: f64,
}

impl PlanarPose {
    /// Builds a pose [m, m, rad].
    pub fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Self {
        Self {
            x_m,
            y_m,
            theta_rad,
        }
    }
}

/// Attitude of the chassis ([`RapierPlant::attitude`]), in the ground plane's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// Roll: the chassis y (left) axis above the horizontal, positive left side up [rad].
    pub roll_rad: f64,
    /// Pitch: the chassis x (forward) axis above the horizontal, positive nose up [rad].
    pub pitch_rad: f64,
    /// Angle of the chassis z axis from the vertical [rad].
    pub tilt_rad: f64,
    /// Surface height under the chassis CoM [m].
    pub ground_height_m: f64,
    /// Height of the chassis body's CoM [m].
    pub com_height_m: f64,
}

/// Per-wheel contact readout of the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelContact {
    /// Normal load: sum of the normal impulses of the wheel's ground contacts over the step,
    /// divided by the step [N].
    pub normal_load_n: f64,
    /// Friction force exerted by the ground on the wheel, world frame [N].
    pub friction_world_n: [f64; 3],
    /// Contact point (normal-impulse weighted mean), world frame [m]; NaN if not touching.
    pub point_m: [f64; 3],
    /// μ of the terrain at the contact point (what the contact hook gave the solver) [-].
    pub mu: f64,
    /// f_r of the terrain at the contact point [-].
    pub f_r: f64,
}

impl WheelContact {
    fn none() -> Self {
        Self {
            normal_load_n: 0.0,
            friction_world_n: [0.0; 3],
            point_m: [f64::NAN; 3],
            mu: f64::NAN,
            f_r: 0.0,
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum JointHandle {
    Impulse(ImpulseJointHandle),
    Multibody(MultibodyJointHandle),
}

#[derive(Debug, Clone, Copy)]
struct WheelHandles {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    joint: JointHandle,
    /// Joint axis in the wheel body frame.
    axis_local: Vector,
    /// +1 if a positive joint velocity rolls the wheel forward, −1 otherwise.
    fwd_sign: f32,
}

/// The vehicle of a URDF in rapier3d on a flat ground with terrain-dependent Coulomb friction.
///
/// Pose: the combined CoM (URDF `com_in_base_m` composed with the chassis pose) projected on
/// the ground plane; θ is the chassis yaw, unwrapped. Velocities: the chassis rigid-body
/// velocity evaluated at the combined CoM, in the heading frame (yaw only: x forward, y left,
/// horizontal); ω is the chassis angular velocity about the world z axis.
pub struct RapierPlant {
    world: PhysicsWorld,
    hook: TerrainHook,
    vehicle: Vehicle,
    options: RapierOptions,
    chassis: RigidBodyHandle,
    wheels: [WheelHandles; 4],
    /// The chain joint of each side (left, right), with `SideCoupling::Chain`.
    chains: Option<[ImpulseJointHandle; 2]>,
    /// Diagonal of the inertia beyond the URDF's (chassis frame) where isotropic wheels did
    /// not take their difference from the chassis [kg m²].
    inertia_gain_kgm2: Option<[f64; 3]>,
    steps: u64,
    theta_unwrapped: f64,
    last_yaw: f64,
    settled_height_m: f64,
    /// True while the vehicle settles onto the ground before t = 0, under zero torque.
    settling: bool,
    contacts: [WheelContact; 4],
    truth: PlantTruth,
}

impl std::fmt::Debug for RapierPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierPlant")
            .field("vehicle", &self.vehicle.name)
            .field("options", &self.options)
            .field("steps", &self.steps)
            .field("truth", &self.truth)
            .finish_non_exhaustive()
    }
}

fn v64(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

fn vec32(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as Real, v[1] as Real, v[2] as Real)
}

fn yaw_of(rot: &Rotation) -> f64 {
    let fx = *rot * Vector::X;
    (fx.y as f64).atan2(fx.x as f64)
}

impl RapierPlant {
    /// The vehicle as read from the URDF.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The options the plant was built with (drive mode as last set).
    pub fn options(&self) -> &RapierOptions {
        &self.options
    }

    /// Per-wheel contact readout of the last step (FL, FR, RL, RR).
    pub fn wheel_contacts(&self) -> &[WheelContact; 4] {
        &self.contacts
    }

    /// Normal loads measured from rapier's contact impulses at the last step [N] (FL, FR,
    /// RL, RR); after construction these are the settled static loads.
    pub fn static_loads_measured(&self) -> [f64; 4] {
        self.contacts.map(|c| c.normal_load_n)
    }

    /// Misalignment of each wheel's axle from the chassis y axis [rad] (toe and camber,
    /// components about the chassis z and x axes): the angular error the impulse joints leave.
    /// A toe error ψ makes a wheel rolling at w slip sideways at R w ψ.
    pub fn axle_misalignment_rad(&self) -> [[f64; 2]; 4] {
        let Some(cb) = self.chassis_body() else {
            return [[f64::NAN; 2]; 4];
        };
        let rot = *cb.rotation();
        std::array::from_fn(|k| {
            let a = rot.inverse() * self.forward_axle(k);
            [
                (-a.x as f64).atan2(a.y as f64),
                (a.z as f64).atan2(a.y as f64),
            ]
        })
    }

    /// Diagonal (roll, pitch, yaw axes of the chassis frame) of the inertia the rapier vehicle
    /// has beyond the URDF's [kg m²]: `None` (the URDF's tensor) but where isotropic wheels
    /// taking their difference from the chassis would have left it no rigid body a mass can be
    /// and the chassis kept its own ([`crate::WheelInertia::Isotropic`]).
    pub fn inertia_gain_kgm2(&self) -> Option<[f64; 3]> {
        self.inertia_gain_kgm2
    }

    /// Torque the chain of each side (left, right) put on its front wheel over the last step,
    /// about the forward axle [N m] (the rear wheel got the opposite, the chassis nothing);
    /// `None` without `SideCoupling::Chain`. From the joint's impulse of the last substep, so
    /// it is the torque of the step's end, not its mean.
    pub fn chain_torque_nm(&self) -> Option<[f64; 2]> {
        let chains = self.chains?;
        let per_s = self.options.solver_iterations as f64 / self.options.dt_s;
        Some(chains.map(|h| {
            self.world
                .impulse_joints
                .get(h)
                .map(|j| 0.5 * j.impulses[3] as f64 * per_s)
                .unwrap_or(f64::NAN)
        }))
    }

    /// Switches to imposed wheel speeds (FL, FR, RL, RR) [rad/s, positive forward]; the
    /// torques passed to `advance` are then ignored.
    pub fn set_wheel_speeds(&mut self, speeds_rad_s: [f64; 4]) {
        self.apply_drive_mode(DriveMode::WheelSpeed(speeds_rad_s));
    }

    /// Switches back to torque input (wheel motors off).
    pub fn set_torque_mode(&mut self) {
        self.apply_drive_mode(DriveMode::Torque);
    }

    fn apply_drive_mode(&mut self, mode: DriveMode) {
        self.options.drive = mode;
        let factor = self.options.motor_factor as Real;
        for (k, w) in self.wheels.iter().enumerate() {
            let target = match mode {
                DriveMode::Torque => None,
                DriveMode::WheelSpeed(s) => Some(s[k] as Real * w.fwd_sign),
            };
            let data = match w.joint {
                JointHandle::Impulse(h) => self
                    .world
                    .impulse_joints
                    .get_mut(h, true)
                    .map(|j| &mut j.data),
                JointHandle::Multibody(h) => self
                    .world
                    .multibody_joints
                    .get_mut(h)
                    .and_then(|(mb, id)| mb.link_mut(id))
                    .map(|l| &mut l.joint.data),
            };
            if let Some(data) = data {
                match target {
                    Some(t) => {
                        data.set_motor_model(JointAxis::AngX, MotorModel::AccelerationBased);
                        data.set_motor_velocity(JointAxis::AngX, t, factor);
                    }
                    None => {
                        data.motor_axes.remove(JointAxesMask::ANG_X);
                    }
                }
            }
        }
    }

    fn chassis_body(&self) -> Option<&RigidBody> {
        self.world.bodies.get(self.chassis)
    }

    fn chassis_height(&self) -> f64 {
        self.chassis_body()
            .map(|b| b.center_of_mass().z as f64)
            .unwrap_or(f64::NAN)
    }

    /// Surface height under the chassis CoM [m] (0 on the plane, without a lookup).
    fn ground_under_chassis_m(&self) -> f64 {
        let g = &self.hook.terrain.ground;
        if g.is_plane() {
            return 0.0;
        }
        self.chassis_body()
            .map(|b| {
                let c = b.center_of_mass();
                g.height_at(c.x as f64, c.y as f64)
            })
            .unwrap_or(0.0)
    }

    /// The chassis attitude now: roll, pitch and tilt from the vertical, and the surface
    /// height under the CoM (issue 17; the pose stays planar, this is what it leaves out).
    pub fn attitude(&self) -> Attitude {
        let Some(cb) = self.chassis_body() else {
            return Attitude {
                roll_rad: f64::NAN,
                pitch_rad: f64::NAN,
                tilt_rad: f64::NAN,
                ground_height_m: f64::NAN,
                com_height_m: f64::NAN,
            };
        };
        let rot = *cb.rotation();
        let (fwd, left, up) = (rot * Vector::X, rot * Vector::Y, rot * Vector::Z);
        Attitude {
            roll_rad: (left.z as f64).clamp(-1.0, 1.0).asin(),
            pitch_rad: (fwd.z as f64).clamp(-1.0, 1.0).asin(),
            tilt_rad: (up.z as f64).clamp(-1.0, 1.0).acos(),
            ground_height_m: self.ground_under_chassis_m(),
            com_height_m: self.chassis_height(),
        }
    }

    fn chassis_yaw(&self) -> f64 {
        self.chassis_body()
            .map(|b| yaw_of(b.rotation()))
            .unwrap_or(f64::NAN)
    }

    /// World axle direction of wheel k whose positive rotation rolls the wheel forward.
    fn forward_axle(&self, k: usize) -> Vector {
        let w = &self.wheels[k];
        self.world
            .bodies
            .get(w.body)
            .map(|b| (*b.rotation() * w.axis_local) * w.fwd_sign)
            .unwrap_or(Vector::ZERO)
    }

    /// Spin of wheel k relative to the chassis, positive forward [rad/s].
    fn wheel_spin(&self, k: usize) -> f64 {
        let (Some(wb), Some(cb)) = (
            self.world.bodies.get(self.wheels[k].body),
            self.chassis_body(),
        ) else {
            return f64::NAN;
        };
        ((wb.angvel() - cb.angvel()).dot(self.forward_axle(k))) as f64
    }

    fn step_once(&mut self, tau: &WheelTorques) -> Result<(), PlantError> {
        // Axle torques: drive (torque mode) plus rolling resistance, reacting on the chassis.
        let mut torques = [Vector::ZERO; 4];
        for (k, t) in torques.iter_mut().enumerate() {
            let id = WheelId::ALL[k];
            let drive = match self.options.drive {
                DriveMode::Torque => {
                    0.5 * if id.is_left() {
                        tau.tau_l_nm
                    } else {
                        tau.tau_r_nm
                    }
                }
                DriveMode::WheelSpeed(_) => 0.0,
            };
            let c = &self.contacts[k];
            let spin = self.wheel_spin(k);
            let rolling = if c.normal_load_n > 0.0 && spin.is_finite() {
                -c.f_r
                    * c.normal_load_n
                    * self.vehicle.params.r()
                    * sgn_reg(spin, self.options.rolling_eps_rad_s)
            } else {
                0.0
            };
            *t = self.forward_axle(k) * ((drive + rolling) as Real);
        }
        let mut on_chassis = Vector::ZERO;
        for (k, t) in torques.iter().enumerate() {
            if let Some(b) = self.world.bodies.get_mut(self.wheels[k].body) {
                b.reset_torques(false);
                b.add_torque(*t, true);
            }
            on_chassis -= *t;
        }
        if let Some(b) = self.world.bodies.get_mut(self.chassis) {
            b.reset_torques(false);
            b.add_torque(on_chassis, true);
        }

        self.world.step_with_events(&self.hook, &());
        self.steps += 1;
        self.read_contacts();
        self.update_creep();

        let yaw = self.chassis_yaw();
        self.theta_unwrapped += wrap(yaw - self.last_yaw);
        self.last_yaw = yaw;
        self.truth = self.compute_truth();
        self.check()
    }

    fn read_contacts(&mut self) {
        let inv_dt = 1.0 / self.options.dt_s;
        let ground = &self.hook.ground;
        let simplified = self.options.friction == FrictionChoice::Simplified;
        let substeps = self.options.solver_iterations as Real;
        for k in 0..4 {
            let col = self.wheels[k].collider;
            let mut out = WheelContact::none();
            let mut n_sum = 0.0f64;
            let mut f = [0.0f64; 3];
            let mut p = [0.0f64; 3];
            // Summed over the ground's colliders (there is one for every ground).
            for pair in ground
                .iter()
                .filter_map(|&g| self.world.narrow_phase.contact_pair(col, g))
            {
                let wheel_first = pair.collider1 == col;
                for m in pair.solver_manifolds() {
                    // Rapier's tangent basis (contact_constraint::compute_tangent_contact_
                    // directions): dir1 = −normal, t1 = dir1.orthonormal_vector(),
                    // t2 = dir1 × t1; impulses act on body 1 along dir1 and t1, t2.
                    let dir1 = -m.data.normal;
                    let t1 = dir1.orthonormal_vector();
                    let t2 = dir1.cross(t1);
                    let sign: Real = if wheel_first { 1.0 } else { -1.0 };
                    for (j, sc) in m.data.solver_contacts.iter().enumerate() {
                        let cid = (sc.contact_id[0] & !NEW_CONTACT_BIT) as usize;
                        let Some(pt) = m.points.get(cid) else {
                            continue;
                        };
                        let ni = pt.data.impulse as f64;
                        let fw = if simplified {
                            // The twist model keeps one friction impulse per manifold and
                            // stores only its last-substep value (world frame) on every
                            // point: approximate the step's impulse by substeps × that.
                            if j == 0 {
                                pt.data.warmstart_tangent_world * (substeps * sign)
                            } else {
                                Vector::ZERO
                            }
                        } else {
                            let ti = pt.data.tangent_impulse;
                            (t1 * ti[0] + t2 * ti[1]) * sign
                        };
                        let (w1, w2) = m.data.solver_contact_world_points(sc, &self.world.bodies);
                        let mid = v64((w1 + w2) * 0.5);
                        n_sum += ni;
                        for j in 0..3 {
                            f[j] += fw[j] as f64;
                            p[j] += ni * mid[j];
                        }
                    }
                }
            }
            if n_sum > 0.0 {
                out.normal_load_n = n_sum * inv_dt;
                out.friction_world_n = f.map(|v| v * inv_dt);
                out.point_m = p.map(|v| v / n_sum);
                let (mu, f_r) = self
                    .hook
                    .terrain
                    .friction_at(out.point_m[0], out.point_m[1]);
                out.mu = mu;
                out.f_r = f_r;
            }
            self.contacts[k] = out;
        }
    }

    /// Creep velocity asked of each wheel contact at the next step (see
    /// `RapierOptions::stick_creep_m_s`): tangential, −v_creep F / (μ N).
    fn update_creep(&mut self) {
        let v_creep = self.options.stick_creep_m_s;
        for (k, c) in self.contacts.iter().enumerate() {
            let cap = c.mu * c.normal_load_n;
            let v = if v_creep > 0.0 && cap > 0.0 && cap.is_finite() {
                c.friction_world_n.map(|f| (-v_creep * f / cap) as f32)
            } else {
                [0.0; 3]
            };
            let store: &[AtomicU32; 3] = &self.hook.creep[k];
            for i in 0..3 {
                store[i].store(v[i].to_bits(), Ordering::Relaxed);
            }
        }
    }

    fn compute_truth(&self) -> PlantTruth {
        let t_s = self.steps as f64 * self.options.dt_s;
        let Some(cb) = self.chassis_body() else {
            return PlantTruth {
                t_s,
                x_m: f64::NAN,
                ..PlantTruth::default()
            };
        };
        let pose = cb.position();
        let p_cm = pose.transform_point(vec32(self.vehicle.com_in_base_m));
        let v_cm = cb.velocity_at_point(p_cm);
        let theta = self.theta_unwrapped;
        let (s, c) = theta.sin_cos();
        let (vxw, vyw) = (v_cm.x as f64, v_cm.y as f64);
        let to_body = |x: f64, y: f64| [c * x + s * y, -s * x + c * y];
        let vb = to_body(vxw, vyw);
        let mut wheel_speed = [0.0; 4];
        for (k, w) in wheel_speed.iter_mut().enumerate() {
            *w = self.wheel_spin(k);
        }
        let friction = self.contacts.map(|ct| {
            let fb = to_body(ct.friction_world_n[0], ct.friction_world_n[1]);
            [fb[0], fb[1]]
        });
        PlantTruth {
            t_s,
            x_m: p_cm.x as f64,
            y_m: p_cm.y as f64,
            theta_rad: theta,
            vx_m_s: vb[0],
            vy_m_s: vb[1],
            omega_rad_s: cb.angvel().z as f64,
            wheel_speed_rad_s: Some(wheel_speed),
            normal_load_n: Some(self.contacts.map(|ct| ct.normal_load_n)),
            friction_force_n: Some(friction),
            contact_point_m: Some(self.contacts.map(|ct| ct.point_m)),
        }
    }

    fn state_string(&self) -> String {
        self.truth.state_text()
    }

    fn check(&self) -> Result<(), PlantError> {
        let t_s = self.truth.t_s;
        let non_finite = |what: &str| PlantError::NonFinite {
            plant: "rapier".into(),
            t_s,
            state: format!("{what}; {}", self.state_string()),
        };
        if !self.world.quarantine().is_empty() {
            return Err(non_finite(
                "rapier quarantined a body with a non-finite state",
            ));
        }
        let Some(cb) = self.chassis_body() else {
            return Err(non_finite("chassis body missing"));
        };
        let pos_ok = cb.position().is_finite();
        let vel_ok = cb.linvel().is_finite() && cb.angvel().is_finite();
        let wheels_ok = self.wheels.iter().all(|w| {
            self.world.bodies.get(w.body).is_some_and(|b| {
                b.position().is_finite() && b.linvel().is_finite() && b.angvel().is_finite()
            })
        });
        if !(pos_ok && vel_ok && wheels_ok && self.truth.is_finite()) {
            return Err(non_finite("non-finite pose or velocity"));
        }
        let env = &self.options.envelope;
        // Unbounded values to a fixed number of places, a diverging 1e300 in short form.
        let fixed = skidlab_core::num::fixed;
        let envelope = |reason: String| PlantError::Envelope {
            plant: "rapier".into(),
            t_s,
            reason,
            state: self.state_string(),
        };
        // The ground ends at ±ground_half_extent_m: a chassis past it falls, which the tilt
        // check would report as a tip-over; name the cause instead.
        let half_m = self.options.ground_half_extent_m;
        let (x_m, y_m) = (cb.translation().x as f64, cb.translation().y as f64);
        if x_m.abs().max(y_m.abs()) > half_m - EDGE_MARGIN_M {
            return Err(envelope(format!(
                "reached the edge of the ground at ({}, {}) m (it extends ±{half_m} m in x and y)",
                fixed(x_m, 1),
                fixed(y_m, 1)
            )));
        }
        let speed = cb.linvel().length() as f64;
        if speed > env.max_speed_m_s {
            return Err(envelope(format!(
                "speed {} m/s > {} m/s",
                fixed(speed, 3),
                env.max_speed_m_s
            )));
        }
        if let Some(w) = self.truth.wheel_speed_rad_s {
            let (k, fastest) = w.iter().enumerate().fold((0, 0.0f64), |(k, m), (i, v)| {
                if v.abs() > m { (i, v.abs()) } else { (k, m) }
            });
            let rim = fastest * self.vehicle.params.r();
            if rim > env.max_rim_speed_m_s {
                // Two decimals: just past the limit read "100.0 m/s > 100 m/s".
                let mut wheel = skidlab_core::WheelId::ALL[k].label().to_uppercase();
                if self.chains.is_some() {
                    // Chained, the other wheel of its side spins alike.
                    let other = (k + 2) % 4;
                    let other = skidlab_core::WheelId::ALL[other].label().to_uppercase();
                    wheel = format!("{wheel} and its chained {other}");
                }
                if self.settling {
                    // No torque acts while settling: the integration itself has gone unstable.
                    return Err(envelope(format!(
                        "wheel rim speed {} m/s > {} m/s ({wheel} wheel spun up with no \
                         torque applied, while the vehicle settled: the rigid-body simulation of \
                         this vehicle is unstable. A common cause is a body whose inertia is far below what its \
                         mass and size give (here a chassis of {} kg with ixx, iyy, izz = {} kg m^2) \
                         against heavy wheels: check the <inertia> of the chassis and \
                         the wheels)",
                        fixed(rim, 2),
                        env.max_rim_speed_m_s,
                        skidlab_core::num::short(self.vehicle.chassis_mass_kg),
                        skidlab_core::num::short_list(
                            &[0, 1, 2].map(|a| self.vehicle.chassis.inertia_kgm2[a][a])
                        ),
                    )));
                }
                return Err(envelope(format!(
                    "wheel rim speed {} m/s > {} m/s ({wheel} wheel spun up: more torque than \
                     its ground contact passes on, μ N R, or off the ground)",
                    fixed(rim, 2),
                    env.max_rim_speed_m_s,
                )));
            }
        }
        let up = *cb.rotation() * Vector::Z;
        let tilt = (up.z as f64).clamp(-1.0, 1.0).acos();
        if tilt > env.max_tilt_rad {
            // On a shaped ground (issue 17) the stop is named a tip-over, with the attitude.
            // On the plane the message stays the one that existing outputs hold.
            if self.hook.terrain.ground.is_plane() {
                return Err(envelope(format!(
                    "tilt {:.1} deg > {:.1} deg",
                    tilt.to_degrees(),
                    env.max_tilt_rad.to_degrees()
                )));
            }
            let a = self.attitude();
            return Err(envelope(format!(
                "tip-over at t = {t_s:.3} s: roll {:.1} deg, pitch {:.1} deg (tilt {:.1} deg > {:.1} deg)",
                a.roll_rad.to_degrees(),
                a.pitch_rad.to_degrees(),
                tilt.to_degrees(),
                env.max_tilt_rad.to_degrees()
            )));
        }
        let dz = self.chassis_height() - self.ground_under_chassis_m() - self.settled_height_m;
        if dz.abs() > env.max_height_change_m {
            return Err(envelope(format!(
                "height change {} m beyond ±{} m",
                fixed(dz, 3),
                env.max_height_change_m
            )));
        }
        Ok(())
    }
}

impl Plant for RapierPlant {
    fn name(&self) -> &str {
        "rapier"
    }

    fn truth(&self) -> PlantTruth {
        self.truth
    }

    /// Takes round((t + dt_s) / h) − k steps of h = `options.dt_s` (the plant clock stays on
    /// the grid k h).
    fn advance(&mut self, tau: &WheelTorques, dt_s: f64) -> Result<(), PlantError> {
        let t_s = self.truth.t_s;
        if !tau.is_finite() {
            return Err(PlantError::NonFinite {
                plant: "rapier".into(),
                t_s,
                state: format!("input torques {tau:?}"),
            });
        }
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(PlantError::Integrator {
                plant: "rapier".into(),
                t_s,
                reason: format!("invalid interval dt = {dt_s} s"),
            });
        }
        let h = self.options.dt_s;
        let target = ((t_s + dt_s) / h).round() as u64;
        let mut taken = 0u64;
        while self.steps < target {
            // A tiny `physics.dt_s` makes one advance thousands of steps: look at the stop
            // flag every few of them so that a signal stops the run within a bounded time.
            if taken.is_multiple_of(skidlab_core::stop::STOP_CHECK_EVERY)
                && taken > 0
                && skidlab_core::stop::stop_requested()
            {
                return Err(PlantError::Interrupted {
                    plant: "rapier".into(),
                    t_s: self.truth.t_s,
                });
            }
            self.step_once(tau)?;
            taken += 1;
        }
        Ok(())
    }
}

fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

fn wheel_collider_builder(b: ColliderBuilder) -> ColliderBuilder {
    b.density(0.0)
        .friction(1.0)
        .friction_combine_rule(CoefficientCombineRule::Multiply)
        .restitution(0.0)
        .collision_groups(VEHICLE_GROUPS)
}

/// The vehicle's colliders (chassis and wheels) touch the ground but not each other, as in
/// Gazebo (`self_collide` false): a chassis–wheel pair is also joined by a joint without
/// contacts, but two wheels are not, and wheels drawn overlapping (the Seekur Jr's front and
/// rear tyres overlap by 13 cm at zero joint angles) jammed each other.
const VEHICLE_GROUPS: InteractionGroups = InteractionGroups::new(
    Group::GROUP_2,
    Group::GROUP_2.complement(),
    InteractionTestMode::And,
);

fn validate(o: &RapierOptions, pose: &PlanarPose) -> Result<(), BuildError> {
    let bad = |m: String| Err(BuildError::Option(m));
    if !(o.dt_s.is_finite() && o.dt_s > 0.0 && o.dt_s <= 0.05) {
        return bad(format!("dt_s = {} must be in (0, 0.05]", o.dt_s));
    }
    if o.solver_iterations == 0 || o.pgs_iterations == 0 {
        return bad("solver and PGS iterations must be >= 1".into());
    }
    if !(0.0..=1.0).contains(&o.warmstart_coefficient) {
        return bad(format!(
            "warmstart_coefficient = {} must be in [0, 1]",
            o.warmstart_coefficient
        ));
    }
    if !(o.stick_creep_m_s.is_finite() && o.stick_creep_m_s >= 0.0) {
        return bad(format!(
            "stick_creep_m_s = {} must be >= 0",
            o.stick_creep_m_s
        ));
    }
    if !(o.motor_factor.is_finite() && o.motor_factor > 0.0) {
        return bad(format!("motor_factor = {} must be > 0", o.motor_factor));
    }
    if !(o.rolling_eps_rad_s.is_finite() && o.rolling_eps_rad_s > 0.0) {
        return bad(format!(
            "rolling_eps_rad_s = {} must be > 0",
            o.rolling_eps_rad_s
        ));
    }
    if !(o.settle_s.is_finite() && o.settle_s >= 0.0) {
        return bad(format!("settle_s = {} must be >= 0", o.settle_s));
    }
    if !(o.ground_half_extent_m.is_finite() && o.ground_half_extent_m > 1.0) {
        return bad("ground_half_extent_m must be > 1".into());
    }
    if let DriveMode::WheelSpeed(s) = o.drive
        && !s.iter().all(|v| v.is_finite())
    {
        return bad("wheel speeds must be finite".into());
    }
    let p = [pose.x_m, pose.y_m, pose.theta_rad];
    if !p.iter().all(|v| v.is_finite()) {
        return bad("initial pose must be finite".into());
    }
    if pose.x_m.abs().max(pose.y_m.abs()) > o.ground_half_extent_m - START_EDGE_MARGIN_M {
        return bad("initial pose outside the ground".into());
    }
    Ok(())
}
