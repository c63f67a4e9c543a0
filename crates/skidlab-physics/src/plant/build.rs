//! Building the rapier world from the vehicle of the one URDF tree pass
//! (`skidlab_urdf::Vehicle`): ground, chassis, wheels, settle. The chassis is one rigid body
//! (every link not on a wheel, fixed and locked joints merged by the URDF crate), each wheel
//! one more, held by a revolute joint about its forward axis.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use rapier3d::prelude::*;
use skidlab_core::{PlantTruth, TerrainMap, WheelTorques};
use skidlab_urdf::{Placement, RigidPart, ShapeKind, Vehicle, urdf_rs, vehicle_from_robot};

use super::{
    BuildError, JointHandle, PlanarPose, RapierPlant, WheelContact, WheelHandles, validate,
    wheel_collider_builder, wrap,
};
use crate::hooks::TerrainHook;
use crate::options::{
    DriveMode, FrictionChoice, JointKind, RapierOptions, SideCoupling, WheelGeometry, WheelInertia,
};

type M3 = [[f64; 3]; 3];

fn vec32(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as Real, v[1] as Real, v[2] as Real)
}

fn mat32(m: &M3) -> Matrix {
    let c = |j: usize| Vector::new(m[0][j] as Real, m[1][j] as Real, m[2][j] as Real);
    Matrix::from_cols(c(0), c(1), c(2))
}

fn pose32(p: &Placement) -> Pose {
    Pose::from_parts(
        vec32(p.xyz_m),
        Rotation::from_mat3(&mat32(&p.rotation)).normalize(),
    )
}

fn quad(a: [f64; 3], m: &M3) -> f64 {
    (0..3)
        .map(|i| (0..3).map(|j| a[i] * m[i][j] * a[j]).sum::<f64>())
        .sum()
}

/// R I Rᵀ.
fn rotate(r: &M3, i: &M3) -> M3 {
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            (0..3)
                .map(|k| (0..3).map(|l| r[a][k] * i[k][l] * r[b][l]).sum::<f64>())
                .sum()
        })
    })
}

/// The mass properties each body gets: the URDF's, or (isotropic wheels) the wheel's axle
/// inertia on all three axes with the difference taken from the chassis so that the
/// vehicle's total inertia tensor is unchanged, where the chassis stays a rigid body a mass
/// can have; else the chassis keeps its own inertia and the vehicle carries the difference.
struct MassSplit {
    chassis: MassProperties,
    wheels: [MassProperties; 4],
    /// Diagonal of the inertia the vehicle has beyond the URDF's, chassis frame [kg m²]:
    /// `None` where the isotropic wheels' difference was taken from the chassis (or the
    /// wheels keep the URDF inertia).
    gain_kgm2: Option<[f64; 3]>,
}

impl MassSplit {
    /// The split `o.wheel_inertia` asks for. Isotropic wheels take their difference to the
    /// URDF inertia from the chassis where the chassis' principal inertias stay positive and
    /// obey the triangle inequality (I_a + I_b ≥ I_c, within 1e-5 of I_c), as a rigid body's
    /// must; else the chassis keeps its own. Measured on 22 robots of real description
    /// packages: those of `robots/` and `../shared/robots-real/`, the Husarion and Robotnik
    /// robots and four Rover Robotics models keep a realizable chassis (triangle slack
    /// 0.005 to 0.32 kg m²). Eight Rover Robotics models do not (slack −0.007 to −0.35 kg m²,
    /// some with a zero principal inertia): of these the Mega and the Max 130 blew up while
    /// they settled and the Max 100 Neo at 5.8 s of the paper circle; with the chassis' own
    /// inertia all eight run. A chassis that the URDF itself gives no realizable tensor (the
    /// reader warns about it) is not the transfer's doing: it gives the difference as before.
    fn new(v: &Vehicle, o: &RapierOptions) -> Self {
        let full = Self::with(v, o.wheel_inertia, true);
        if o.wheel_inertia == WheelInertia::Urdf || realizable(&full.chassis) {
            return full;
        }
        let own = Self::with(v, o.wheel_inertia, false);
        if realizable(&own.chassis) { own } else { full }
    }

    fn with(v: &Vehicle, wheel_inertia: WheelInertia, from_chassis: bool) -> Self {
        // Σ over the wheels of (URDF − isotropic) inertia, chassis frame: what the wheels lose
        // (negative where they gain).
        let mut moved_sum = [[0.0; 3]; 3];
        let wheels = std::array::from_fn(|k| {
            let w = &v.wheels[k];
            let p = &w.part;
            let com = vec32(p.com_m);
            match wheel_inertia {
                WheelInertia::Urdf => MassProperties::with_inertia_matrix(
                    com,
                    p.mass_kg as Real,
                    mat32(&p.inertia_kgm2),
                ),
                WheelInertia::Isotropic => {
                    let i_axle = quad(w.forward_axis_in_wheel, &p.inertia_kgm2);
                    let mut rest = p.inertia_kgm2;
                    for (d, row) in rest.iter_mut().enumerate() {
                        row[d] -= i_axle;
                    }
                    let moved = rotate(&p.pose_in_base.rotation, &rest);
                    for a in 0..3 {
                        for b in 0..3 {
                            moved_sum[a][b] += moved[a][b];
                        }
                    }
                    MassProperties::new(com, p.mass_kg as Real, Vector::splat(i_axle as Real))
                }
            }
        });
        let c = &v.chassis;
        let mut i = c.inertia_kgm2;
        let mut gain_kgm2 = None;
        if from_chassis {
            for a in 0..3 {
                for b in 0..3 {
                    i[a][b] += moved_sum[a][b];
                }
            }
        } else {
            gain_kgm2 = Some([0, 1, 2].map(|d| -moved_sum[d][d]));
        }
        Self {
            chassis: MassProperties::with_inertia_matrix(
                vec32(c.com_m),
                c.mass_kg as Real,
                mat32(&i),
            ),
            wheels,
            gain_kgm2,
        }
    }
}

/// True if a body's principal inertias are positive and obey the triangle inequality
/// I_a + I_b ≥ I_c, as every mass distribution's do, to 1e-5 of I_c: rapier's principal
/// inertias are f32, and a thin plate (the Mega's chassis link: 0.0545 + 0.1473 = 0.2018) is
/// on the bound.
fn realizable(m: &MassProperties) -> bool {
    let p = m.principal_inertia();
    let mut i = [p.x as f64, p.y as f64, p.z as f64];
    i.sort_by(f64::total_cmp);
    i[0] > 0.0 && i[0] + i[1] >= i[2] * (1.0 - 1e-5)
}

/// A collider builder for one shape of a part (URDF cylinders lie along z, rapier's along y).
fn shape_collider(kind: &ShapeKind) -> Option<(ColliderBuilder, bool)> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    match kind {
        ShapeKind::Box { size_m } | ShapeKind::MeshBounds { size_m, .. } => {
            size_m.iter().all(|s| positive(*s)).then(|| {
                let h = size_m.map(|s| (0.5 * s) as Real);
                (ColliderBuilder::cuboid(h[0], h[1], h[2]), false)
            })
        }
        ShapeKind::Cylinder { radius_m, length_m } => (positive(*radius_m) && positive(*length_m))
            .then(|| {
                (
                    ColliderBuilder::cylinder((0.5 * length_m) as Real, *radius_m as Real),
                    true,
                )
            }),
        ShapeKind::Sphere { radius_m } => {
            positive(*radius_m).then(|| (ColliderBuilder::ball(*radius_m as Real), false))
        }
    }
}

/// The chassis pose that puts the combined CoM at `pose` and the lowest wheel on the ground.
fn placement(v: &Vehicle, pose: &PlanarPose) -> Pose {
    let lowest = v
        .wheels
        .iter()
        .map(|w| w.centre_in_base_m[2] - w.radius_m)
        .fold(f64::INFINITY, f64::min);
    let (s, c) = pose.theta_rad.sin_cos();
    let com = v.com_in_base_m;
    Pose::from_parts(
        Vector::new(
            (pose.x_m - (c * com[0] - s * com[1])) as Real,
            (pose.y_m - (s * com[0] + c * com[1])) as Real,
            (-lowest) as Real,
        ),
        Rotation::from_rotation_z(pose.theta_rad as Real),
    )
}

fn new_world(o: &RapierOptions, slope: &skidlab_core::Slope) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    // Gravity in the ground plane's frame: a slope tilts it (issue 17); level, −g z.
    let g = slope.gravity_m_s2();
    world.gravity = Vector::new(g[0] as Real, g[1] as Real, g[2] as Real);
    let ip = &mut world.integration_parameters;
    ip.dt = o.dt_s as Real;
    ip.num_solver_iterations = o.solver_iterations;
    ip.num_internal_pgs_iterations = o.pgs_iterations;
    ip.friction_in_bias_pass = o.friction_in_bias_pass;
    ip.warmstart_joints = o.warmstart_joints;
    ip.warmstart_coefficient = o.warmstart_coefficient as Real;
    ip.friction_model = match o.friction {
        FrictionChoice::Coulomb => FrictionModel::Coulomb,
        FrictionChoice::Simplified => FrictionModel::Simplified,
    };
    world
}

/// Ground: a fixed cuboid whose top face is z = 0.
fn insert_ground(
    world: &mut PhysicsWorld,
    terrain: &TerrainMap,
    o: &RapierOptions,
) -> ColliderHandle {
    let body = world
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)));
    let h = o.ground_half_extent_m as Real;
    world.colliders.insert_with_parent(
        super::ground::ground_collider(ColliderBuilder::cuboid(h, h, 0.5), terrain),
        body,
        &mut world.bodies,
    )
}

/// The chassis body with its primitive collision shapes.
fn insert_chassis(
    world: &mut PhysicsWorld,
    chassis: &RigidPart,
    at: &Pose,
    mass: MassProperties,
) -> RigidBodyHandle {
    let body = RigidBodyBuilder::dynamic()
        .can_sleep(false)
        .pose(*at * pose32(&chassis.pose_in_base))
        .additional_mass_properties(mass);
    let handle = world.bodies.insert(body);
    for s in &chassis.shapes {
        let Some((b, along_z)) = shape_collider(&s.kind) else {
            continue;
        };
        let mut p = pose32(&s.pose);
        if along_z {
            p *= Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
        }
        world.colliders.insert_with_parent(
            wheel_collider_builder(b).position(p),
            handle,
            &mut world.bodies,
        );
    }
    handle
}

/// The four wheel bodies, their rolling colliders and joints.
fn insert_wheels(
    world: &mut PhysicsWorld,
    v: &Vehicle,
    at: &Pose,
    chassis: RigidBodyHandle,
    masses: &MassSplit,
    o: &RapierOptions,
) -> Result<[WheelHandles; 4], BuildError> {
    let mut out = Vec::with_capacity(4);
    for (k, w) in v.wheels.iter().enumerate() {
        let in_chassis = pose32(&w.part.pose_in_base);
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .can_sleep(false)
                .allow_fast_rotation(true)
                .pose(*at * in_chassis)
                .additional_mass_properties(masses.wheels[k]),
        );
        let axis = vec32(w.forward_axis_in_wheel).normalize_or_zero();
        let centre = vec32(w.centre_in_wheel_m);
        let r = w.radius_m as Real;
        let shape = match o.wheel_geometry {
            WheelGeometry::Sphere => ColliderBuilder::ball(r).translation(centre),
            WheelGeometry::UrdfCollision | WheelGeometry::CylinderOnePoint => {
                ColliderBuilder::cylinder((0.5 * w.width_m) as Real, r).position(Pose::from_parts(
                    centre,
                    Rotation::from_rotation_arc(Vector::Y, axis),
                ))
            }
        };
        let collider = world.colliders.insert_with_parent(
            wheel_collider_builder(shape),
            body,
            &mut world.bodies,
        );
        let basis = Pose::from_rotation(GenericJoint::complete_ang_frame(axis));
        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_frame1(in_chassis * basis)
            .local_frame2(basis)
            .contacts_enabled(false)
            .build();
        let joint = match o.joints {
            JointKind::Impulse => {
                JointHandle::Impulse(world.impulse_joints.insert(chassis, body, joint, true))
            }
            JointKind::Multibody => {
                let h = world
                    .multibody_joints
                    .insert(chassis, body, joint, true)
                    .ok_or_else(|| BuildError::Vehicle {
                        source_name: v.source.clone(),
                        reason: format!("rapier refused the multibody joint of `{}`", w.joint_name),
                    })?;
                // Rapier gives every free angular DOF (wheel spin, and the free root's roll,
                // pitch and yaw) a default damping of 0.1; remove it.
                if let Some((mb, _)) = world.multibody_joints.get_mut(h) {
                    mb.damping_mut().fill(0.0);
                }
                JointHandle::Multibody(h)
            }
        };
        out.push(WheelHandles {
            body,
            collider,
            joint,
            axis_local: axis,
            fwd_sign: 1.0,
        });
    }
    out.try_into().map_err(|_| BuildError::Vehicle {
        source_name: v.source.clone(),
        reason: "need four wheels".into(),
    })
}

/// Largest angle between the two axles of a side that a chain joins [rad] (0.5°): the lock
/// holds the wheels' relative rotation about the front axle, which is their spin difference
/// only while the axles are parallel.
const CHAIN_AXLE_TOLERANCE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The front and rear wheel of each side (left, right) in [`skidlab_core::WheelId::ALL`]
/// order (FL, FR, RL, RR).
pub(super) const SIDE_PAIRS: [(usize, usize); 2] = [(0, 2), (1, 3)];

/// The chain of each side ([`SideCoupling::Chain`]): an impulse joint from the front wheel to
/// the rear wheel that locks only their relative rotation about the axle (`ANG_X` of a frame
/// whose x axis is the front wheel's forward axle, the same frame seen from the rear wheel).
/// Every other relative motion is free (the wheel joints to the chassis hold those), and the
/// chassis is not part of the joint, so its impulse is ±J on the two wheels only.
fn insert_chains(
    world: &mut PhysicsWorld,
    v: &Vehicle,
    wheels: &[WheelHandles; 4],
    o: &RapierOptions,
) -> Result<Option<[ImpulseJointHandle; 2]>, BuildError> {
    if o.side_coupling == SideCoupling::Independent {
        return Ok(None);
    }
    if o.joints != JointKind::Impulse {
        return Err(BuildError::Option(
            "side coupling `chain` needs impulse joints (JointKind::Impulse), not a multibody"
                .into(),
        ));
    }
    // An option this vehicle cannot take, not a fault of its URDF (it runs unchained).
    if let Some(reason) = chain_axles_error(v) {
        return Err(BuildError::Option(format!(
            "side coupling `chain` on `{}`: {reason}",
            v.source
        )));
    }
    let mut out = [ImpulseJointHandle::invalid(); 2];
    for (side, &(f, r)) in SIDE_PAIRS.iter().enumerate() {
        let rot_f = pose32(&v.wheels[f].part.pose_in_base).rotation;
        let rot_r = pose32(&v.wheels[r].part.pose_in_base).rotation;
        let frame_f = GenericJoint::complete_ang_frame(wheels[f].axis_local);
        // The same frame in the rear wheel's body: both coincide at the build pose.
        let frame_r = (rot_r.inverse() * rot_f * frame_f).normalize();
        let joint = GenericJointBuilder::new(JointAxesMask::ANG_X)
            .local_frame1(Pose::from_rotation(frame_f))
            .local_frame2(Pose::from_rotation(frame_r))
            .contacts_enabled(false)
            .build();
        out[side] = world
            .impulse_joints
            .insert(wheels[f].body, wheels[r].body, joint, true);
    }
    Ok(Some(out))
}

/// Why the wheels of a side cannot be chained, if they cannot: their axles (in the base
/// frame) more than [`CHAIN_AXLE_TOLERANCE_RAD`] apart. Checked before a run with the chain
/// as well as when the plant is built.
pub fn chain_axles_error(v: &Vehicle) -> Option<String> {
    SIDE_PAIRS.iter().find_map(|&(f, r)| {
        let (wf, wr) = (&v.wheels[f], &v.wheels[r]);
        let axle = |w: &skidlab_urdf::WheelInfo| {
            let m = &w.part.pose_in_base.rotation;
            let a = w.forward_axis_in_wheel;
            [0, 1, 2].map(|i| (0..3).map(|k| m[i][k] * a[k]).sum::<f64>())
        };
        let (a_f, a_r) = (axle(wf), axle(wr));
        let dot: f64 = (0..3).map(|i| a_f[i] * a_r[i]).sum();
        let angle = dot.clamp(-1.0, 1.0).acos();
        (!(angle.is_finite() && angle <= CHAIN_AXLE_TOLERANCE_RAD)).then(|| {
            format!(
                "the axles of `{}` and `{}` are {:.2} deg apart (a chain needs parallel axles \
                 on a side, within {} deg)",
                wf.joint_name,
                wr.joint_name,
                angle.to_degrees(),
                CHAIN_AXLE_TOLERANCE_RAD.to_degrees()
            )
        })
    })
}

impl RapierPlant {
    /// Loads the URDF at `path` (default [`skidlab_urdf::LoadOptions`]: meshes through
    /// `ROS_PACKAGE_PATH`), places the vehicle with its combined CoM at `pose` on the ground,
    /// lets it settle for `options.settle_s` and sets t = 0.
    pub fn from_urdf_path(
        path: impl AsRef<Path>,
        terrain: TerrainMap,
        pose: PlanarPose,
        options: RapierOptions,
    ) -> Result<Self, BuildError> {
        let path = path.as_ref();
        let (_, vehicle) = skidlab_urdf::load_vehicle(path).map_err(|e| BuildError::Urdf {
            source_name: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_vehicle(&vehicle, terrain, pose, options)
    }

    /// Like [`Self::from_urdf_path`] for an already parsed robot; `source` names it in
    /// errors. `_mesh_dir` is no longer used (meshes are read by the URDF crate); prefer
    /// [`Self::from_vehicle`].
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        source: &str,
        _mesh_dir: &Path,
        terrain: TerrainMap,
        pose: PlanarPose,
        options: RapierOptions,
    ) -> Result<Self, BuildError> {
        let vehicle = vehicle_from_robot(robot, source).map_err(|e| BuildError::Vehicle {
            source_name: source.to_string(),
            reason: e.to_string(),
        })?;
        Self::from_vehicle(&vehicle, terrain, pose, options)
    }

    /// Builds the plant from the vehicle of the URDF tree pass (the same parts, masses and
    /// wheels that give the model's parameters).
    pub fn from_vehicle(
        vehicle: &Vehicle,
        terrain: TerrainMap,
        pose: PlanarPose,
        options: RapierOptions,
    ) -> Result<Self, BuildError> {
        validate(&options, &pose)?;
        let mut world = new_world(&options, &terrain.slope);
        let ground = if terrain.ground.is_plane() {
            vec![insert_ground(&mut world, &terrain, &options)]
        } else {
            super::ground::insert_shaped_ground(&mut world, &terrain, &options)?
        };
        let mut at = placement(vehicle, &pose);
        let level_start = super::ground::level_under_wheels(vehicle, &at, &terrain.ground);
        if level_start {
            // On a shaped ground the vehicle starts 1 mm above the surface under its wheels
            // (raised, or lowered onto a grid below z = 0) and settles onto it.
            let lift = super::ground::lift_m(vehicle, &at, &terrain.ground);
            if lift != 0.0 {
                at.translation.z += lift as Real;
            }
        } else {
            at = super::ground::on_local_slope(vehicle, &at, pose.theta_rad, &terrain.ground);
        }
        let masses = MassSplit::new(vehicle, &options);
        let chassis = insert_chassis(&mut world, &vehicle.chassis, &at, masses.chassis);
        let wheels = insert_wheels(&mut world, vehicle, &at, chassis, &masses, &options)?;
        let chains = insert_chains(&mut world, vehicle, &wheels, &options)?;
        let hook = TerrainHook {
            terrain,
            frictionless: AtomicBool::new(false),
            creep: Default::default(),
            ground,
            wheels: wheels.map(|w| w.collider),
            collapse_wheel_contacts: options.wheel_geometry == WheelGeometry::CylinderOnePoint,
        };
        let mut plant = Self {
            world,
            hook,
            vehicle: vehicle.clone(),
            options,
            chassis,
            wheels,
            chains,
            inertia_gain_kgm2: masses.gain_kgm2,
            steps: 0,
            theta_unwrapped: pose.theta_rad,
            last_yaw: pose.theta_rad,
            settled_height_m: 0.0,
            settling: false,
            contacts: [WheelContact::none(); 4],
            truth: PlantTruth::default(),
        };
        plant.settle(pose.theta_rad, level_start)?;
        Ok(plant)
    }

    /// Settles with zero inputs (wheel speeds held at zero in speed mode and, off level ground,
    /// in torque mode), frictionless for
    /// the first two thirds, so that the drop onto four rigid wheels locks no
    /// self-equilibrated lateral friction into the contacts (what is left, the contact creep
    /// of `RapierOptions::stick_creep_m_s` relaxes); then sets t = 0.
    /// Frictionless settling needs `level` ground under the wheels (else the vehicle would
    /// slide down the local slope): off level ground it settles with friction throughout.
    fn settle(&mut self, theta_rad: f64, level: bool) -> Result<(), BuildError> {
        let drive = self.options.drive;
        self.apply_drive_mode(drive);
        self.settled_height_m = self.chassis_height() - self.ground_under_chassis_m();
        // On a slope the vehicle settles under the normal part of gravity only, so that it
        // starts at rest at its pose at t = 0; the in-plane part is switched on after.
        let full_gravity = self.world.gravity;
        let g = self.hook.terrain.slope.gravity_m_s2();
        self.world.gravity = Vector::new(0.0, 0.0, g[2] as Real);
        if self.options.settle_s > 0.0 {
            // Wheel speeds are held at zero in speed mode, and off level ground in torque
            // mode too (brakes): free wheels would roll down the local slope while the
            // vehicle settles, and the run would start displaced and moving (probe: 6 cm and
            // 0.43 m/s down a 10° ramp). On level ground torque mode settles on free wheels,
            // as before.
            if matches!(drive, DriveMode::WheelSpeed(_)) || !level {
                self.apply_drive_mode(DriveMode::WheelSpeed([0.0; 4]));
            }
            let n = (self.options.settle_s / self.options.dt_s).round() as u64;
            let zero = WheelTorques::default();
            self.hook.frictionless.store(level, Ordering::Relaxed);
            self.settling = true;
            for k in 0..n {
                // A signal cuts the settling short (the run then stops at its first sample).
                if k.is_multiple_of(skidlab_core::stop::STOP_CHECK_EVERY)
                    && k > 0
                    && skidlab_core::stop::stop_requested()
                {
                    break;
                }
                if 3 * k >= 2 * n {
                    self.hook.frictionless.store(false, Ordering::Relaxed);
                }
                self.step_once(&zero).map_err(BuildError::Settle)?;
            }
            self.settling = false;
            self.hook.frictionless.store(false, Ordering::Relaxed);
            self.apply_drive_mode(drive);
        }
        self.world.gravity = full_gravity;
        self.steps = 0;
        self.settled_height_m = self.chassis_height() - self.ground_under_chassis_m();
        let yaw = self.chassis_yaw();
        self.theta_unwrapped = theta_rad + wrap(yaw - theta_rad);
        self.last_yaw = yaw;
        self.truth = self.compute_truth();
        Ok(())
    }
}
