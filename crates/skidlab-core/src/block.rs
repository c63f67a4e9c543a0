//! Block interfaces wired by the simulator loop (Drake's leaf systems, without a port graph).
//!
//! A plant's outputs depend on its state only (no direct feedthrough from the torques), so the
//! order sense → estimate → control → hold → advance is always well posed. The controller sees
//! a [`PoseSample`] and nothing else: pose-only sensing is a property of the types.

use serde::Serialize;

/// Total wheel torques of each side (spec sec. 2: τ = (τ_L, τ_R)), held over a control sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct WheelTorques {
    /// τ_L: sum of both left wheel torques [N m].
    pub tau_l_nm: f64,
    /// τ_R: sum of both right wheel torques [N m].
    pub tau_r_nm: f64,
}

impl WheelTorques {
    /// Builds a torque pair [N m].
    pub fn new(tau_l_nm: f64, tau_r_nm: f64) -> Self {
        Self { tau_l_nm, tau_r_nm }
    }
    /// True if both torques are finite.
    pub fn is_finite(&self) -> bool {
        self.tau_l_nm.is_finite() && self.tau_r_nm.is_finite()
    }
    /// Clamps each side to ±`limit_nm`; returns the clamped torques and whether the limit acted.
    pub fn saturate(&self, limit_nm: f64) -> (Self, bool) {
        let l = self.tau_l_nm.clamp(-limit_nm, limit_nm);
        let r = self.tau_r_nm.clamp(-limit_nm, limit_nm);
        let acted = l != self.tau_l_nm || r != self.tau_r_nm;
        (Self::new(l, r), acted)
    }
}

/// ζ* and its first three time derivatives at one time (spec sec. 7).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RefSample {
    /// ζ* [m].
    pub p_m: [f64; 2],
    /// ζ*' [m/s].
    pub d1_m_s: [f64; 2],
    /// ζ*'' [m/s²].
    pub d2_m_s2: [f64; 2],
    /// ζ*''' [m/s³].
    pub d3_m_s3: [f64; 2],
}

/// The reference block: ζ* and its derivatives as a function of time. The loop evaluates it at
/// every t_k and hands the sample to the observers; it is not plant state.
pub trait Reference {
    /// ζ* and its derivatives at `t_s`.
    fn eval(&self, t_s: f64) -> RefSample;
}

/// One measured pose of `base_link`: the only thing a controller receives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseSample {
    /// Sample index k; t_k = k T_s.
    pub k: u64,
    /// Sample time [s].
    pub t_s: f64,
    /// Measured X of the CoM [m].
    pub x_m: f64,
    /// Measured Y of the CoM [m].
    pub y_m: f64,
    /// Measured heading θ [rad], unwrapped (continuous across ±π).
    pub theta_rad: f64,
}

/// Ground truth of a plant, grouped like `mjData`: pose, then velocities, then physics-only
/// quantities that the analytic plants leave as `None`. Never given to a controller.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PlantTruth {
    /// Plant time [s].
    pub t_s: f64,
    /// X of the CoM in the world [m].
    pub x_m: f64,
    /// Y of the CoM in the world [m].
    pub y_m: f64,
    /// Heading θ [rad], unwrapped.
    pub theta_rad: f64,
    /// v_x: forward speed of the CoM in the body frame [m/s].
    pub vx_m_s: f64,
    /// v_y: leftward speed of the CoM in the body frame [m/s].
    pub vy_m_s: f64,
    /// ω: yaw rate [rad/s].
    pub omega_rad_s: f64,
    /// Wheel spin rates about their axles, positive forward, FL FR RL RR [rad/s] (physics only).
    pub wheel_speed_rad_s: Option<[f64; 4]>,
    /// Normal load of each wheel from contact forces [N] (physics only).
    pub normal_load_n: Option<[f64; 4]>,
    /// Friction force of each wheel's contact in the body frame (longitudinal, lateral) [N]
    /// (physics only).
    pub friction_force_n: Option<[[f64; 2]; 4]>,
    /// Contact point of each wheel in the world [m] (physics only; NaN if not touching).
    pub contact_point_m: Option<[[f64; 3]; 4]>,
}

impl PlantTruth {
    /// The state for a diagnostic, in units: `X = 1 m, Y = 2 m, θ = 0.5 rad, v_x = ... m/s,
    /// v_y = ... m/s, ω = ... rad/s`, then the wheel speeds where the plant has them.
    pub fn state_text(&self) -> String {
        use crate::num::short;
        let mut s = format!(
            "X = {} m, Y = {} m, θ = {} rad, v_x = {} m/s, v_y = {} m/s, ω = {} rad/s",
            short(self.x_m),
            short(self.y_m),
            short(self.theta_rad),
            short(self.vx_m_s),
            short(self.vy_m_s),
            short(self.omega_rad_s)
        );
        if let Some(w) = self.wheel_speed_rad_s {
            s.push_str(&format!(
                ", wheel speeds FL, FR, RL, RR = {} rad/s",
                crate::num::short_list(&w)
            ));
        }
        s
    }

    /// World-frame generalised velocity q̇ = (Ẋ, Ẏ, θ̇) [m/s, m/s, rad/s].
    pub fn q_dot(&self) -> [f64; 3] {
        let (s, c) = self.theta_rad.sin_cos();
        [
            c * self.vx_m_s - s * self.vy_m_s,
            s * self.vx_m_s + c * self.vy_m_s,
            self.omega_rad_s,
        ]
    }

    /// True if the pose and velocities are all finite.
    pub fn is_finite(&self) -> bool {
        [
            self.x_m,
            self.y_m,
            self.theta_rad,
            self.vx_m_s,
            self.vy_m_s,
            self.omega_rad_s,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Why a plant could not advance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlantError {
    /// The state became non-finite.
    #[error("plant `{plant}` state became non-finite at t = {t_s} s: {state}")]
    NonFinite {
        /// Plant name.
        plant: String,
        /// Time of detection [s].
        t_s: f64,
        /// Debug rendering of the last state.
        state: String,
    },
    /// The state left the sane envelope (speed, height, tilt).
    #[error("plant `{plant}` left its envelope at t = {t_s} s: {reason}; state {state}")]
    Envelope {
        /// Plant name.
        plant: String,
        /// Time of detection [s].
        t_s: f64,
        /// What was exceeded.
        reason: String,
        /// Debug rendering of the last state.
        state: String,
    },
    /// A signal asked the process to stop ([`crate::stop::request_stop`]) in the middle of an
    /// advance; the state is that of the last completed sub-step. Not a divergence: the
    /// simulator records it as an interrupted run.
    #[error("plant `{plant}` interrupted by a signal at t = {t_s} s")]
    Interrupted {
        /// Plant name.
        plant: String,
        /// Plant time when the advance stopped [s].
        t_s: f64,
    },
    /// An adaptive integrator could not meet its tolerance.
    #[error("plant `{plant}` integrator failed at t = {t_s} s: {reason}")]
    Integrator {
        /// Plant name.
        plant: String,
        /// Time [s].
        t_s: f64,
        /// Cause.
        reason: String,
    },
}

impl PlantError {
    /// The message for people: plant, time and [`PlantError::summary`], without the state dump
    /// of the full message (`plant `rapier` stopped at t = 2.435 s: wheel rim speed 100.04 m/s >
    /// 100 m/s`).
    pub fn headline(&self) -> String {
        let (PlantError::NonFinite { plant, t_s, .. }
        | PlantError::Envelope { plant, t_s, .. }
        | PlantError::Interrupted { plant, t_s }
        | PlantError::Integrator { plant, t_s, .. }) = self;
        format!(
            "plant `{plant}` stopped at t = {} s: {}",
            crate::num::rounded(*t_s, 6),
            self.summary()
        )
    }

    /// What went wrong in one short human line, without the state dump of the full message
    /// (`tilt 60.1° > 60°`, `state became non-finite`).
    pub fn summary(&self) -> String {
        match self {
            PlantError::NonFinite { .. } => "state became non-finite".into(),
            PlantError::Envelope { reason, .. } => reason.clone(),
            PlantError::Interrupted { .. } => "interrupted by a signal".into(),
            PlantError::Integrator { reason, .. } => format!("integrator failed: {reason}"),
        }
    }
}

/// Why `name` cannot be a trace channel's name, if it cannot: empty, or holding `;` or `=`
/// (the separators of `timeseries.csv`'s `channels` column, `name=value;name=value`) or a
/// control character (a newline would split the CSV record).
pub fn channel_name_problem(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("a trace channel's name is empty".into());
    }
    let bad = name
        .chars()
        .find(|c| matches!(c, ';' | '=') || c.is_control())?;
    Some(format!(
        "trace channel `{}` holds {:?}: names may not hold `;`, `=` or control characters \
         (they separate the channels column of timeseries.csv, `name=value;name=value`)",
        name.escape_debug(),
        bad
    ))
}

/// A plant block: torques in, truth out. Implementations sub-step internally. `Send`, so that
/// a plant moves with what owns it (a Python `Sim` used from another thread).
pub trait Plant: Send {
    /// Name used in outputs (`reduced`, `planar`, `rapier`).
    fn name(&self) -> &str;
    /// Current ground truth (outputs depend on the state only).
    fn truth(&self) -> PlantTruth;
    /// Advances by `dt_s` with the torques held constant (zero-order hold).
    fn advance(&mut self, tau: &WheelTorques, dt_s: f64) -> Result<(), PlantError>;
    /// Why the plant cannot start (a physics vehicle that did not settle on its ground before
    /// t = 0): the full diagnostic and its one-line reason. The loop then records no sample and
    /// the run stops with it, so that the run is still reported. `None` for a plant that can.
    fn start_failure(&self) -> Option<(String, String)> {
        None
    }
}

/// What a controller exposes for observers (plots, CSV, validation). Fields a controller does
/// not have stay NaN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlTrace {
    /// Measured output point ζ = (X + d0 cos θ, Y + d0 sin θ) [m].
    pub zeta_m: [f64; 2],
    /// Estimated ζ̂ [m].
    pub zeta_hat_m: [f64; 2],
    /// Estimated ζ̂' [m/s].
    pub zeta_d1_hat_m_s: [f64; 2],
    /// Estimated ζ̂'' [m/s²].
    pub zeta_d2_hat_m_s2: [f64; 2],
    /// Reference ζ* [m].
    pub zeta_ref_m: [f64; 2],
    /// Reference ζ*' [m/s].
    pub zeta_ref_d1_m_s: [f64; 2],
    /// Reference ζ*'' [m/s²].
    pub zeta_ref_d2_m_s2: [f64; 2],
    /// Jerk command r [m/s³].
    pub r_m_s3: [f64; 2],
    /// η1 (forward speed) used by the controller [m/s].
    pub eta1_m_s: f64,
    /// η2 (lateral speed = −d0 ω) used by the controller [m/s].
    pub eta2_m_s: f64,
    /// Dynamic extension state ξ [m/s²].
    pub xi_m_s2: f64,
    /// Feedback gains K(t) per axis (x, y), each [k_pos, k_vel, k_acc].
    pub k_gain: [[f64; 3]; 2],
    /// Torques before saturation [N m].
    pub tau_raw: WheelTorques,
}

impl Default for ControlTrace {
    fn default() -> Self {
        let n = f64::NAN;
        Self {
            zeta_m: [n; 2],
            zeta_hat_m: [n; 2],
            zeta_d1_hat_m_s: [n; 2],
            zeta_d2_hat_m_s2: [n; 2],
            zeta_ref_m: [n; 2],
            zeta_ref_d1_m_s: [n; 2],
            zeta_ref_d2_m_s2: [n; 2],
            r_m_s3: [n; 2],
            eta1_m_s: n,
            eta2_m_s: n,
            xi_m_s2: n,
            k_gain: [[n; 3]; 2],
            tau_raw: WheelTorques::new(n, n),
        }
    }
}

/// A controller block. It owns its estimator (the differentiator needs the controller's own
/// jerk command) and sees only poses. `Send`, like [`Plant`], so that a run can go on in a
/// thread that does not hold Python's interpreter lock (the Python bindings release it
/// during a run).
pub trait Controller: Send {
    /// Name used in outputs (`adaptive`, `state-feedback`, ...).
    fn name(&self) -> &str;
    /// Name of the estimator it uses (`sta-implicit`, ...).
    fn estimator_name(&self) -> &str;
    /// One control sample: pose in, torques and trace out. Never returns non-finite torques.
    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace);
    /// Named trace values of the latest sample (name, value), beyond [`ControlTrace`]: the
    /// same names in the same order at every sample (an external controller's declared
    /// channels, a remedy's internal estimates). None by default.
    fn channels(&self) -> &[(String, f64)] {
        &[]
    }
    /// A failure the controller could not return from `update` (an external process that
    /// exited, hung or wrote garbage): the loop checks it after every update and stops the run
    /// with this diagnostic. `None` by default.
    fn failure(&self) -> Option<String> {
        None
    }
}
