//! Settings of the physics plant. Every default is the value chosen by measurement; the
//! measurement behind each one is in `docs/physics.md`.

/// How the wheel joints enter rapier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Impulse joints: every link is a free rigid body held by joint constraints solved
    /// together with the contacts (default). Rapier's `friction_model` applies to these
    /// contacts.
    Impulse,
    /// Reduced-coordinate multibody. Rapier solves multibody contacts with its generic
    /// constraint, always Coulomb, but with a per-axis (diagonal) effective mass, which
    /// biases the direction of a sliding friction force (see `docs/physics.md`). The default
    /// joint damping of 0.1 on free angular DOFs (including the free root, i.e. yaw) is
    /// removed.
    Multibody,
}

/// Collision geometry of the wheels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WheelGeometry {
    /// The wheel's rolling collision as a cylinder along the axle (a line contact,
    /// up to two points per wheel).
    UrdfCollision,
    /// The URDF collision cylinders, with each wheel's ground contact collapsed to one point
    /// (the mean of the line contact) by the contact hook.
    CylinderOnePoint,
    /// A ball of the URDF wheel radius at the wheel centre (default): one contact point
    /// directly below the axle on flat ground.
    Sphere,
}

/// Inertia given to the wheel bodies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WheelInertia {
    /// The URDF `<inertial>` as it is.
    Urdf,
    /// Isotropic, equal to the URDF inertia about the axle (default). With one contact point
    /// below the wheel centre this makes the contact's 2×2 tangent effective mass a multiple
    /// of the identity, so rapier's coupled friction solve (Δλ = −K⁻¹ s, then clipped to μN)
    /// opposes the slip velocity exactly. The difference to the URDF inertia is added to the
    /// chassis so the vehicle's total inertia tensor is unchanged, where the chassis stays a
    /// rigid body a mass can be (positive principal inertias obeying the triangle inequality).
    /// Else the chassis keeps its own inertia and the vehicle carries the wheels' gain
    /// ([`crate::RapierPlant::inertia_gain_kgm2`]): heavy wheels on a chassis of little
    /// inertia (the Rover Robotics Mega's 41 kg chassis, principal inertias 0.25 to 0.40 kg m²,
    /// on four 15.5 kg wheels) made rapier blow up while the vehicle settled.
    Isotropic,
}

/// Rapier's friction constraint formulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionChoice {
    /// One Coulomb cone (2-D friction impulse clipped to μN) per contact point (default).
    Coulomb,
    /// Rapier's default: one friction constraint per manifold plus a twist constraint that
    /// resists rotation of the contact patch (wrong for a skidding wheel with line contacts;
    /// kept for measurement only). Rapier stores no per-point friction impulse for it, so
    /// the friction readout is approximated from the last substep.
    Simplified,
}

/// How the two wheels of a side are driven relative to each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SideCoupling {
    /// Each wheel takes its own torque (τ_side / 2) and spins freely against its own ground
    /// contact (default): a wheel that unloads can spin up alone.
    #[default]
    Independent,
    /// A chain (or belt) per side: the front and rear wheels of a side are held to the same
    /// spin angle, and so the same spin rate, relative to the chassis by a rapier impulse joint
    /// between the two wheel bodies that locks their relative rotation about the axle. The
    /// joint is solved implicitly with the contacts; its impulse acts equal and opposite on the
    /// two wheels and not on the chassis, so it transfers torque within the side and adds none
    /// to the vehicle. The side torque is still applied as τ_side / 2 per wheel; the chain
    /// redistributes it as the contacts need (docs/physics.md). Needs `JointKind::Impulse`
    /// and parallel axles on each side.
    Chain,
}

/// What the plant's input means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveMode {
    /// `advance` applies τ_L / 2 to each left wheel and τ_R / 2 to each right wheel about the
    /// axle, with the opposite torque on the chassis (default).
    Torque,
    /// Wheel spin rates (FL, FR, RL, RR) [rad/s, positive forward] imposed by velocity motors
    /// on the joints; the torques passed to `advance` are ignored.
    WheelSpeed([f64; 4]),
}

/// Limits outside which `advance` returns `PlantError::Envelope`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Largest speed of the chassis [m/s].
    pub max_speed_m_s: f64,
    /// Largest rim speed R |w| of a wheel relative to the chassis [m/s] (a wheel spun up in
    /// the air by a huge torque reaches 10⁵ rad/s before the chassis tips).
    pub max_rim_speed_m_s: f64,
    /// Largest tilt of the chassis z axis from the vertical [rad].
    pub max_tilt_rad: f64,
    /// Largest change of the chassis height from its settled value [m].
    pub max_height_change_m: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            max_speed_m_s: 50.0,
            max_rim_speed_m_s: 100.0,
            max_tilt_rad: 60f64.to_radians(),
            max_height_change_m: 0.5,
        }
    }
}

/// Options of [`crate::RapierPlant`].
#[derive(Debug, Clone, PartialEq)]
pub struct RapierOptions {
    /// Physics step [s] (default 1e-3). `advance` takes as many steps as fit its interval.
    pub dt_s: f64,
    /// Rapier `num_solver_iterations`: substeps per step [-] (default 4). With sphere wheels
    /// the load split is right from 2 substeps on; the diagonal-pair load split seen at 4 (and
    /// still at 16) belongs to the URDF cylinders' line contacts.
    pub solver_iterations: usize,
    /// Rapier `num_internal_pgs_iterations` per substep [-] (default 1).
    pub pgs_iterations: usize,
    /// Friction formulation (default Coulomb).
    pub friction: FrictionChoice,
    /// Rapier `friction_in_bias_pass` (default false: friction only in the unbiased pass).
    pub friction_in_bias_pass: bool,
    /// Creep speed of a wheel contact at a friction force of μN [m/s] (default 1e-3; 0 turns
    /// it off). Each step the contact hook asks rapier for a relative contact velocity of
    /// −v_creep F/(μN), F the wheel's friction of the previous step. A sliding contact is
    /// unaffected (its direction stays −slip, for |slip| > v_creep); a sticking one creeps
    /// like a slightly compliant tyre, which removes the self-equilibrated lateral friction
    /// that rapier's warm-started solver otherwise accumulates between four rigid wheels (up
    /// to the cone, μN, measured on both robots at rest and in straight driving). The loop is
    /// explicit: stable at 4 substeps up to at least 1e-2 m/s, unstable at 16 substeps with
    /// 1e-3 m/s; with more substeps, lower it (8 substeps: 3e-4 m/s).
    pub stick_creep_m_s: f64,
    /// Rapier `warmstart_joints` (default false).
    pub warmstart_joints: bool,
    /// Rapier `warmstart_coefficient` in [0, 1] (default 1).
    pub warmstart_coefficient: f64,
    /// Impulse joints or multibody (default impulse).
    pub joints: JointKind,
    /// Wheel collision geometry (default sphere).
    pub wheel_geometry: WheelGeometry,
    /// Wheel inertia (default isotropic).
    pub wheel_inertia: WheelInertia,
    /// Input interpretation (default torque).
    pub drive: DriveMode,
    /// Drivetrain coupling of the two wheels of a side (default independent).
    pub side_coupling: SideCoupling,
    /// Damping of the wheel velocity motors in `DriveMode::WheelSpeed` [1/s, rapier's
    /// `MotorModel::AccelerationBased`] (default 1e6: speed tracking error 8e-4; 1e5 gave
    /// 5e-3, 1e4 4e-2, 1e3 0.4).
    pub motor_factor: f64,
    /// Spin-rate regularisation of the rolling-resistance sign [rad/s] (default 0.05):
    /// the axle torque is −f_r N R w / sqrt(w² + ε²).
    pub rolling_eps_rad_s: f64,
    /// Time spent settling onto the ground before t = 0, inputs zero [s] (default 0.3).
    pub settle_s: f64,
    /// Half side of the square ground cuboid [m] (default 500).
    pub ground_half_extent_m: f64,
    /// Safety envelope.
    pub envelope: Envelope,
}

impl Default for RapierOptions {
    fn default() -> Self {
        Self {
            dt_s: 1e-3,
            solver_iterations: 4,
            pgs_iterations: 1,
            friction: FrictionChoice::Coulomb,
            friction_in_bias_pass: false,
            stick_creep_m_s: 1e-3,
            warmstart_joints: false,
            warmstart_coefficient: 1.0,
            joints: JointKind::Impulse,
            wheel_geometry: WheelGeometry::Sphere,
            wheel_inertia: WheelInertia::Isotropic,
            drive: DriveMode::Torque,
            side_coupling: SideCoupling::Independent,
            motor_factor: 1e6,
            rolling_eps_rad_s: 0.05,
            settle_s: 0.3,
            ground_half_extent_m: 500.0,
            envelope: Envelope::default(),
        }
    }
}

/// Distance a start pose keeps from the edge of the ground [m] (`±ground_half_extent_m`).
pub const START_EDGE_MARGIN_M: f64 = 2.0;

/// Distance from the edge of the ground at which the chassis centre stops the run as having
/// reached it [m] (beyond it the vehicle would fall off), and the margin a reference keeps.
pub const EDGE_MARGIN_M: f64 = 1.0;
