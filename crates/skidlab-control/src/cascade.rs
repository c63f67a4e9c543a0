//! Remedy 4 of issue 9, `cascade`: an outer kinematic loop on the output point D commanding
//! forward speed and yaw rate, and inner speed and yaw-rate loops with extended-state
//! disturbance observers, through the spec sec. 3 torque law. Pose only. The same block with
//! [`CascadeConfig::robust`] is the `robust` controller ([`crate::robust`]).
//!
//! **Outer loop.** D should move with the velocity demand
//!
//! ```text
//! w = ζ*' − Kp sat(Δ) − Ki R(θ) I_b,     İ_b = R(θ)ᵀ Δ  (when integrating),   Δ = ζ̂ − ζ*
//! ```
//!
//! a proportional correction of the position error plus an integral of the error kept in the
//! *body* frame. With the ICR free, D has a lateral velocity (d0 − x_ICR) ω that the ICR
//! constraint of spec sec. 3 denies; on a circle it is constant in the body frame and rotates
//! with the vehicle in the world frame, so a world-frame integral sees a sinusoid and leaves a
//! residual (measured on the planar plant: 4.5 mm P3-AT, 9 mm Husky; 1.1 and 2.2 cm without
//! integral), while the body-frame integral holds a constant and removes it (3e-14 m).
//! The demand is realised as a unicycle: the heading is steered onto the direction ψ_w of w,
//! ω* = ψ̇_w + k_ψ wrap(ψ_w − θ), v* = e1·w, the kinematic level of a kinematic/dynamic
//! cascade in the spirit of Kozłowski & Pazderski ("Modeling and control of a 4-wheel
//! skid-steering mobile robot", Int. J. Appl. Math. Comput. Sci. 14(4), 2004), who extend a
//! kinematic tracking law to the dynamic level of the same skid-steer model. No α⁻¹ is
//! needed, so there is no singularity at η1 = 0 and no ζ'' feedback (spec sec. 9 item 2).
//!
//! The ICR offset makes D non-minimum phase for a lateral command: from ω to D's lateral
//! position the transfer is ((d0 − x_ICR) s + v)/s², a right-half-plane zero at
//! v/(x_ICR − d0) (7 rad/s for the P3-AT class, 4 rad/s for the Husky class on the paper
//! circle). That is why the outer loop is kept slow (Kp = 1/s; 1.5/s already gave 6 cm
//! overshoot on the Husky) and why exact inversion of D (the paper's dynamic linearisation,
//! fully cancelled by a fast disturbance observer) fails with the ICR ahead of D.
//!
//! **Inner loops.** Extended-state observers (J. Han, "From PID to active disturbance
//! rejection control", IEEE Trans. Ind. Electron. 56(3), 2009; Gao 2003 bandwidth tuning, see
//! [`crate::eso`]) on the measured X, Y (states p, ṗ, lumped acceleration) and θ (θ, ω,
//! lumped yaw acceleration) give the velocities and the disturbances; speed and yaw rate
//! follow first-order loops whose disturbance is cancelled (active disturbance rejection):
//! u1 = v̇* + k_v (v* − v̂_x) − d̂_x,  ω̇_c = ω̇_ff + k_ω (ω* − ω̂) − d̂_ω,
//! then τ = torque_law(η̂ = (v̂_x, −d0 ω̂), u = (u1, −d0 ω̇_c)). The observers are told the
//! acceleration that the torques actually applied command (after the controller's own
//! saturation), so a saturated loop does not wind up the disturbance estimate. The X, Y
//! disturbance is modelled as constant in the body frame (rotated with the heading).
//!
//! **Options** ([`CascadeConfig`]): where the nominal friction enters
//! ([`FrictionFeedforward`]: at the estimated velocities as the torque law is written, at the
//! commanded velocities, or not at all); an ICR feedforward (x̂_ICR from the estimated
//! velocities, the ICR treated as a slowly varying kinematic parameter as in Martínez et al.,
//! "Approximating kinematics for tracked mobile robots", Int. J. Robotics Research 24(10),
//! 2005; it steers the heading so that v e1 + (d0 − x̂_ICR) ω_ref e2 points along w); the
//! reference's yaw acceleration fed forward (ω̇_ff); steering priority under a torque limit.

use serde::Serialize;
use skidlab_core::{ControlTrace, Controller, PoseSample, TerrainParams, WheelTorques};

use crate::common::{
    ControlBasis, RobustError, TorqueMap, check_d0, clamp_norm, finite_or_zero, non_negative,
    positive, rotate, rotate_back, saturate, saturate_yaw_priority, wrap_angle_rad,
};
use crate::eso::ChainEso;
use crate::reference::Trajectory;

/// Where the outer loop keeps its integral of the output error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum IntegralFrame {
    /// No integral action.
    Off,
    /// Integral of the world-frame error (leaves a residual on a circle).
    World,
    /// Integral of the body-frame error R(θ)ᵀ Δ, applied as R(θ) I_b.
    Body,
}

/// How the cascade uses the nominal friction of its terrain belief.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FrictionFeedforward {
    /// None: the observers carry all of the friction (the μ belief is not used at all).
    Off,
    /// The torque law's friction at the *estimated* velocities (spec sec. 3 as written). An
    /// over-estimated μ then acts as a relay in positive feedback on the yaw rate and can
    /// sustain a yaw limit cycle when the observers are slow.
    Estimated,
    /// The torque law's friction at the *commanded* velocities (v*, ω*): friction
    /// compensation from the command, not the measurement (Armstrong-Hélouvry, Dupont and
    /// Canudas de Wit, "A survey of models, analysis tools and compensation methods for the
    /// control of machines with friction", Automatica 30(7), 1994), which removes the
    /// stick-slip hunting of integral action against Coulomb friction near ω = 0 without
    /// closing a relay loop through the estimate.
    Commanded,
}

/// Settings of the cascade controller. Defaults: see [`CascadeConfig::default`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CascadeConfig {
    /// Kp: outer proportional gain on the position error of D [1/s].
    pub kp_1_s: f64,
    /// Ki: outer integral gain [1/s²].
    pub ki_1_s2: f64,
    /// Frame of the integral.
    pub integral_frame: IntegralFrame,
    /// Largest proportional correction |Kp Δ| [m/s] (a far start drives at this speed).
    pub v_correction_max_m_s: f64,
    /// The integral runs only while |Δ| is below this [m] (conditional integration).
    pub integral_enable_m: f64,
    /// Largest integrand per axis [m]: the error is clamped to ±this before it is integrated,
    /// so a transient error cannot wind the integral up faster than this rate.
    pub integrand_max_m: f64,
    /// Largest integral correction |Ki I| [m/s] (clamp).
    pub integral_max_m_s: f64,
    /// k_ψ: gain of the heading onto the demand direction [1/s].
    pub k_heading_1_s: f64,
    /// Regularisation speed of the demand direction: ψ̇_w = (w × ẇ) / (|w|² + w_reg²) and the
    /// heading term is scaled by |w|² / (|w|² + w_reg²) [m/s].
    pub w_reg_m_s: f64,
    /// Largest yaw-rate command [rad/s].
    pub omega_max_rad_s: f64,
    /// k_v: inner forward-speed gain [1/s].
    pub k_speed_1_s: f64,
    /// k_ω: inner yaw-rate gain [1/s].
    pub k_yaw_1_s: f64,
    /// Largest feedback forward acceleration |v̇* + k_v (v* − v̂_x)| [m/s²].
    pub accel_max_m_s2: f64,
    /// Weight of the reference's yaw acceleration ω̇_ref fed forward into the yaw loop (0 or
    /// 1): removes the inner loop's lag where the curvature changes.
    pub yaw_accel_feedforward: f64,
    /// Largest feedback yaw acceleration |ω̇_ref + k_ω (ω* − ω̂)| [rad/s²].
    pub yaw_accel_max_rad_s2: f64,
    /// ω_o of the X, Y observer [rad/s].
    pub eso_xy_bandwidth_rad_s: f64,
    /// ω_o of the heading observer [rad/s].
    pub eso_yaw_bandwidth_rad_s: f64,
    /// Model the X, Y disturbance as constant in the body frame (rotate it with the heading).
    pub body_fixed_disturbance: bool,
    /// Use of the nominal friction of the terrain belief in the torque law.
    pub friction_feedforward: FrictionFeedforward,
    /// Feed the ICR offset forward: estimate x̂_ICR = d0 − (ζ̂'·e2)/ω̂ online and steer the
    /// heading so that v e1 + (d0 − x̂_ICR) ω_ref e2 points along the demand, ω_ref being the
    /// reference's own yaw rate (no feedback loop through the estimate). The integral then
    /// only has to remove what is left, which matters where the curvature changes.
    pub icr_feedforward: bool,
    /// Regularisation speed of sgn in the commanded friction feedforward [m/s] (at least the
    /// belief's ε): a larger value under-compensates near zero speed, which the observers
    /// absorb, instead of switching the full Coulomb moment on command noise.
    pub friction_ff_eps_m_s: f64,
    /// Time constant of the x̂_ICR low-pass [s].
    pub icr_time_constant_s: f64,
    /// x̂_ICR is updated only while |ω̂| exceeds this [rad/s].
    pub icr_omega_gate_rad_s: f64,
    /// Under the limit, keep the torque difference (yaw moment) first and give up forward
    /// force (steering priority); otherwise clamp each side like the simulator.
    pub yaw_priority: bool,
}

impl Default for CascadeConfig {
    /// The structure the reference implementation reported (issue 9), reproduced: Kp 1 /s,
    /// Ki 0.5 /s² in the body frame (integrating within 0.2 m of the reference, an integrand
    /// of at most ±1 cm, a correction of at most 0.2 m/s), |Kp Δ| ≤ 0.5 m/s, k_ψ 3 /s,
    /// w_reg 0.05 m/s, |ω*| ≤ 2 rad/s, k_v = k_ω = 8 /s, |a| ≤ 2 m/s², |ω̇| ≤ 6 rad/s², no ω̇_ref
    /// feedforward, observers at 40 rad/s with a body-fixed X, Y disturbance, the torque law
    /// with the nominal friction at the estimated velocities (spec sec. 3 as written), no ICR
    /// feedforward, a per-side clamp under the basis's torque limit.
    fn default() -> Self {
        Self {
            kp_1_s: 1.0,
            ki_1_s2: 0.5,
            integral_frame: IntegralFrame::Body,
            v_correction_max_m_s: 0.5,
            integral_enable_m: 0.2,
            integrand_max_m: 0.01,
            integral_max_m_s: 0.2,
            k_heading_1_s: 3.0,
            w_reg_m_s: 0.05,
            omega_max_rad_s: 2.0,
            k_speed_1_s: 8.0,
            k_yaw_1_s: 8.0,
            accel_max_m_s2: 2.0,
            yaw_accel_feedforward: 0.0,
            yaw_accel_max_rad_s2: 6.0,
            eso_xy_bandwidth_rad_s: 40.0,
            eso_yaw_bandwidth_rad_s: 40.0,
            body_fixed_disturbance: true,
            friction_feedforward: FrictionFeedforward::Estimated,
            icr_feedforward: false,
            friction_ff_eps_m_s: 5e-3,
            icr_time_constant_s: 1.0,
            icr_omega_gate_rad_s: 0.05,
            yaw_priority: false,
        }
    }
}

impl CascadeConfig {
    /// The settings of the `robust` controller: [`CascadeConfig::default`] with
    /// - the nominal friction fed forward at the *commanded* velocities with sgn regularised
    ///   at 5 mm/s (no relay loop through the estimates; no stick-slip hunting on straight
    ///   lines),
    /// - the ICR offset fed forward (x̂_ICR filtered over 1 s while |ω̂| > 0.05 rad/s),
    /// - the reference's yaw acceleration fed forward into the yaw loop,
    /// - steering priority under a torque limit,
    /// - inner gains k_v = k_ω = 5 /s (tolerates a 100 ms actuator lag; 8 /s does not).
    ///
    /// One setting for every terrain: nothing here depends on μ.
    pub fn robust() -> Self {
        Self {
            k_speed_1_s: 5.0,
            k_yaw_1_s: 5.0,
            yaw_accel_feedforward: 1.0,
            friction_feedforward: FrictionFeedforward::Commanded,
            friction_ff_eps_m_s: 5e-3,
            icr_feedforward: true,
            yaw_priority: true,
            ..Self::default()
        }
    }

    fn check(&self) -> Result<(), RobustError> {
        positive("kp_1_s", self.kp_1_s)?;
        non_negative("ki_1_s2", self.ki_1_s2)?;
        positive("v_correction_max_m_s", self.v_correction_max_m_s)?;
        non_negative("integral_enable_m", self.integral_enable_m)?;
        positive("integrand_max_m", self.integrand_max_m)?;
        non_negative("integral_max_m_s", self.integral_max_m_s)?;
        positive("k_heading_1_s", self.k_heading_1_s)?;
        positive("w_reg_m_s", self.w_reg_m_s)?;
        positive("omega_max_rad_s", self.omega_max_rad_s)?;
        positive("k_speed_1_s", self.k_speed_1_s)?;
        positive("k_yaw_1_s", self.k_yaw_1_s)?;
        positive("accel_max_m_s2", self.accel_max_m_s2)?;
        positive("yaw_accel_max_rad_s2", self.yaw_accel_max_rad_s2)?;
        non_negative("yaw_accel_feedforward", self.yaw_accel_feedforward)?;
        positive("eso_xy_bandwidth_rad_s", self.eso_xy_bandwidth_rad_s)?;
        positive("eso_yaw_bandwidth_rad_s", self.eso_yaw_bandwidth_rad_s)?;
        positive("icr_time_constant_s", self.icr_time_constant_s)?;
        positive("friction_ff_eps_m_s", self.friction_ff_eps_m_s)?;
        non_negative("icr_omega_gate_rad_s", self.icr_omega_gate_rad_s)?;
        Ok(())
    }
}

/// Velocity and disturbance estimates of the cascade's observers at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CascadeEstimate {
    /// θ̂ [rad].
    pub theta_rad: f64,
    /// ω̂ [rad/s].
    pub omega_rad_s: f64,
    /// v̂_x: forward speed of the CoM [m/s].
    pub vx_m_s: f64,
    /// v̂_y: lateral speed of the CoM [m/s].
    pub vy_m_s: f64,
    /// d̂_x: forward acceleration the model misses [m/s²].
    pub dist_x_m_s2: f64,
    /// d̂_ω: yaw acceleration the model misses [rad/s²].
    pub dist_yaw_rad_s2: f64,
}

/// The cascade controller (name `cascade`, or another name given with
/// [`CascadeController::with_name`]).
#[derive(Debug, Clone)]
pub struct CascadeController {
    name: String,
    cfg: CascadeConfig,
    map: TorqueMap,
    friction_map: TorqueMap,
    frictionless_map: TorqueMap,
    /// x̂_ICR [m].
    x_icr_m: f64,
    l_f_m: f64,
    l_r_m: f64,
    d0_m: f64,
    reference: Trajectory,
    sample_period_s: f64,
    /// The controller's own torque limit per side [N m].
    torque_limit_nm: Option<f64>,
    eso_xy: ChainEso<2>,
    eso_yaw: ChainEso<1>,
    /// Integral state (body or world frame) [m s].
    integral_m_s: [f64; 2],
    /// Accelerations the last applied torques command: forward [m/s²], yaw [rad/s²].
    u_applied: [f64; 2],
    /// Heading (estimate) at the last sample [rad].
    theta_prev_rad: Option<f64>,
    est: CascadeEstimate,
    /// The estimates of the latest sample as named channels (v̂_y is not the paper's η2).
    channels: Vec<(String, f64)>,
}

impl CascadeController {
    /// Builds the controller from its basis (vehicle, terrain belief μ, f_r, ε, d0: output
    /// point and the torque law's ICR, reference, sample period) and the settings.
    pub fn new(basis: ControlBasis, cfg: CascadeConfig) -> Result<Self, RobustError> {
        let ControlBasis {
            params,
            nominal,
            d0_m,
            reference,
            sample_period_s,
            torque_limit_nm,
        } = basis;
        check_d0(&params, d0_m)?;
        positive("sample_period_s", sample_period_s)?;
        cfg.check()?;
        if let Some(l) = torque_limit_nm {
            positive("torque_limit_nm", l)?;
        }
        let frictionless = TerrainParams {
            mu: 0.0,
            f_r: 0.0,
            ..nominal
        };
        let belief = match cfg.friction_feedforward {
            FrictionFeedforward::Estimated => nominal,
            _ => frictionless,
        };
        let eso_xy = ChainEso::chain(3, 1, cfg.eso_xy_bandwidth_rad_s, sample_period_s)?;
        let eso_yaw = ChainEso::chain(3, 1, cfg.eso_yaw_bandwidth_rad_s, sample_period_s)?;
        let channels = [
            "vy_hat_m_s",
            "omega_hat_rad_s",
            "dist_x_hat_m_s2",
            "dist_yaw_hat_rad_s2",
            "x_icr_hat_m",
        ]
        .map(|n| (n.to_string(), f64::NAN))
        .to_vec();
        let ff_terrain = TerrainParams {
            eps_sgn_m_s: nominal.eps_sgn_m_s.max(cfg.friction_ff_eps_m_s),
            ..nominal
        };
        Ok(Self {
            channels,
            name: "cascade".to_string(),
            cfg,
            map: TorqueMap::new(params, belief, d0_m),
            friction_map: TorqueMap::new(params, ff_terrain, d0_m),
            frictionless_map: TorqueMap::new(params, frictionless, d0_m),
            x_icr_m: d0_m,
            l_f_m: params.l_f(),
            l_r_m: params.l_r(),
            d0_m,
            reference,
            sample_period_s,
            torque_limit_nm,
            eso_xy,
            eso_yaw,
            integral_m_s: [0.0; 2],
            u_applied: [0.0; 2],
            theta_prev_rad: None,
            est: CascadeEstimate::default(),
        })
    }

    /// Renames the controller (outputs use [`Controller::name`]).
    pub fn with_name(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }

    /// The settings.
    pub fn config(&self) -> &CascadeConfig {
        &self.cfg
    }

    /// The observers' estimates at the last sample.
    pub fn estimate(&self) -> &CascadeEstimate {
        &self.est
    }

    /// x̂_ICR: the estimated ICR abscissa [m] (d0 until the vehicle turns).
    pub fn x_icr_m(&self) -> f64 {
        self.x_icr_m
    }

    fn observe(&mut self, pose: &PoseSample) {
        self.eso_yaw
            .update([pose.theta_rad], [self.u_applied[1]], None);
        let th = if self.eso_yaw.initialised() {
            self.eso_yaw.state(0, 0)
        } else if pose.theta_rad.is_finite() {
            pose.theta_rad
        } else {
            0.0
        };
        let th_prev = self.theta_prev_rad.unwrap_or(th);
        let (s, c) = th_prev.sin_cos();
        let u = [self.u_applied[0] * c, self.u_applied[0] * s];
        let rot = self.cfg.body_fixed_disturbance.then_some(th - th_prev);
        self.eso_xy.update([pose.x_m, pose.y_m], u, rot);
        let omega = self.eso_yaw.state(0, 1);
        let v = [self.eso_xy.state(0, 1), self.eso_xy.state(1, 1)];
        let f = [self.eso_xy.state(0, 2), self.eso_xy.state(1, 2)];
        let vb = rotate_back(th, v);
        let fb = rotate_back(th, f);
        self.est = CascadeEstimate {
            theta_rad: th,
            omega_rad_s: omega,
            vx_m_s: vb[0],
            vy_m_s: vb[1],
            // v̇_x = e1·p̈ + v_y ω.
            dist_x_m_s2: fb[0] + vb[1] * omega,
            dist_yaw_rad_s2: self.eso_yaw.state(0, 2),
        };
        self.theta_prev_rad = Some(th);
    }

    /// x̂_ICR = d0 − (ζ̂'·e2)/ω̂, low-pass filtered, where |ω̂| is not small.
    fn update_icr(&mut self, omega_rad_s: f64, e2: [f64; 2], zeta_d1: [f64; 2]) {
        let cfg = &self.cfg;
        if omega_rad_s.abs() <= cfg.icr_omega_gate_rad_s {
            return;
        }
        let lat = e2[0] * zeta_d1[0] + e2[1] * zeta_d1[1];
        let raw = self.d0_m - lat / omega_rad_s;
        if raw.is_finite() {
            let raw = raw.clamp(-0.99 * self.l_r_m, 0.99 * self.l_f_m);
            let k = self.sample_period_s / (cfg.icr_time_constant_s + self.sample_period_s);
            self.x_icr_m += k * (raw - self.x_icr_m);
        }
    }

    /// ζ̂ and ζ̂' of the output point from the X, Y observer and ω̂ at the estimated heading.
    fn output_estimate(&self, e1: [f64; 2], e2: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let (d0, om) = (self.d0_m, self.est.omega_rad_s);
        let p = [self.eso_xy.state(0, 0), self.eso_xy.state(1, 0)];
        let v = [self.eso_xy.state(0, 1), self.eso_xy.state(1, 1)];
        let zeta_hat = [p[0] + d0 * e1[0], p[1] + d0 * e1[1]];
        let zeta_d1 = [v[0] + d0 * om * e2[0], v[1] + d0 * om * e2[1]];
        (zeta_hat, zeta_d1)
    }

    /// The saturated proportional correction Kp sat(Δ) and its time derivative.
    fn proportional_term(&self, delta: [f64; 2], delta_d1: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let cfg = &self.cfg;
        let kp = cfg.kp_1_s;
        let dn = delta[0].hypot(delta[1]);
        let rmax = cfg.v_correction_max_m_s / kp;
        if dn <= rmax {
            return (
                [kp * delta[0], kp * delta[1]],
                [kp * delta_d1[0], kp * delta_d1[1]],
            );
        }
        let u = [delta[0] / dn, delta[1] / dn];
        let radial = u[0] * delta_d1[0] + u[1] * delta_d1[1];
        let k = cfg.v_correction_max_m_s / dn;
        (
            [
                cfg.v_correction_max_m_s * u[0],
                cfg.v_correction_max_m_s * u[1],
            ],
            [
                k * (delta_d1[0] - radial * u[0]),
                k * (delta_d1[1] - radial * u[1]),
            ],
        )
    }

    /// The integral correction Ki I in the world frame and its time derivative.
    fn integral_term(&self) -> ([f64; 2], [f64; 2]) {
        let (ki, th, om) = (self.cfg.ki_1_s2, self.est.theta_rad, self.est.omega_rad_s);
        match self.cfg.integral_frame {
            IntegralFrame::Off => ([0.0; 2], [0.0; 2]),
            IntegralFrame::World => (
                [ki * self.integral_m_s[0], ki * self.integral_m_s[1]],
                [0.0; 2],
            ),
            IntegralFrame::Body => {
                let ib = [ki * self.integral_m_s[0], ki * self.integral_m_s[1]];
                let iw = rotate(th, ib);
                // d/dt R I = ω S R I (+ R İ, left out: the integrand is small and switched).
                (iw, [-om * iw[1], om * iw[0]])
            }
        }
    }

    /// The unicycle realisation of the velocity demand w (and ẇ): the commanded yaw rate ω*,
    /// forward speed v* and its derivative v̇*; updates x̂_ICR when it is fed forward.
    fn steer(
        &mut self,
        w: [f64; 2],
        w_d1: [f64; 2],
        om_ref: [f64; 2],
        zeta_d1: [f64; 2],
    ) -> Command {
        let cfg = self.cfg;
        let e = self.est;
        let (s, c) = e.theta_rad.sin_cos();
        let (e1, e2) = ([c, s], [-s, c]);
        let w2 = w[0] * w[0] + w[1] * w[1];
        let reg2 = cfg.w_reg_m_s * cfg.w_reg_m_s;
        let psi_w = w[1].atan2(w[0]);
        let psi_w_d1 = (w[0] * w_d1[1] - w[1] * w_d1[0]) / (w2 + reg2);
        // ICR feedforward: D moves with v e1 + (d0 − x̂) ω e2, so the heading should lag the
        // demand by δ = atan2((d0 − x̂) ω_ref, |w|), ω_ref the reference's yaw rate.
        let [om_ref, om_ref_d1] = om_ref;
        let (delta_ff, delta_ff_d1) = if cfg.icr_feedforward {
            self.update_icr(e.omega_rad_s, e2, zeta_d1);
            let wn = (w2 + reg2).sqrt();
            let lever = self.d0_m - self.x_icr_m;
            let b = lever * om_ref;
            let g = 1.0 / (1.0 + (b / wn).powi(2));
            (b.atan2(wn), g * lever * om_ref_d1 / wn)
        } else {
            (0.0, 0.0)
        };
        let phi = wrap_angle_rad(psi_w - delta_ff - e.theta_rad);
        let omega = (psi_w_d1 - delta_ff_d1 + cfg.k_heading_1_s * phi * w2 / (w2 + reg2))
            .clamp(-cfg.omega_max_rad_s, cfg.omega_max_rad_s);
        let v = e1[0] * w[0] + e1[1] * w[1];
        // d/dt (e1·w) = ω e2·w + e1·ẇ.
        let v_d1 =
            e.omega_rad_s * (e2[0] * w[0] + e2[1] * w[1]) + e1[0] * w_d1[0] + e1[1] * w_d1[1];
        Command {
            v_m_s: v,
            v_d1_m_s2: v_d1,
            omega_rad_s: omega,
            omega_ref_d1_rad_s2: om_ref_d1,
        }
    }

    /// The inner speed and yaw-rate loops with disturbance cancellation through the torque law
    /// (plus the commanded friction feedforward), the controller's saturation, and the
    /// accelerations the applied torques command (told to the observers). Returns the torques
    /// before and after the saturation and whether it acted.
    fn inner_loops(&mut self, cmd: &Command) -> (WheelTorques, WheelTorques, bool) {
        let cfg = self.cfg;
        let e = self.est;
        let d0 = self.d0_m;
        let a_fb = (cmd.v_d1_m_s2 + cfg.k_speed_1_s * (cmd.v_m_s - e.vx_m_s))
            .clamp(-cfg.accel_max_m_s2, cfg.accel_max_m_s2);
        let alpha_fb = (cfg.yaw_accel_feedforward * cmd.omega_ref_d1_rad_s2
            + cfg.k_yaw_1_s * (cmd.omega_rad_s - e.omega_rad_s))
            .clamp(-cfg.yaw_accel_max_rad_s2, cfg.yaw_accel_max_rad_s2);
        let u1 = a_fb - e.dist_x_m_s2;
        let alpha = alpha_fb - e.dist_yaw_rad_s2;
        let eta = [e.vx_m_s, -d0 * e.omega_rad_s];
        let ff = self.friction_feedforward(cmd);
        let base = self.map.torques(eta, [u1, -d0 * alpha]);
        let raw = finite_or_zero(WheelTorques::new(
            base.tau_l_nm + ff.tau_l_nm,
            base.tau_r_nm + ff.tau_r_nm,
        ));
        let (tau, saturated) = if cfg.yaw_priority {
            saturate_yaw_priority(raw, self.torque_limit_nm)
        } else {
            saturate(raw, self.torque_limit_nm)
        };
        let ua = self.map.accel(
            eta,
            &WheelTorques::new(tau.tau_l_nm - ff.tau_l_nm, tau.tau_r_nm - ff.tau_r_nm),
        );
        self.u_applied = if ua.iter().all(|x| x.is_finite()) {
            [ua[0], -ua[1] / d0]
        } else {
            [0.0; 2]
        };
        (raw, tau, saturated)
    }

    /// The nominal friction at the commanded velocities (v*, ω*) with the regularised sgn, if
    /// [`FrictionFeedforward::Commanded`]; zero otherwise.
    fn friction_feedforward(&self, cmd: &Command) -> WheelTorques {
        if self.cfg.friction_feedforward != FrictionFeedforward::Commanded {
            return WheelTorques::default();
        }
        let eta_cmd = [cmd.v_m_s, -self.d0_m * cmd.omega_rad_s];
        let a = self.friction_map.torques(eta_cmd, [0.0, 0.0]);
        let b = self.frictionless_map.torques(eta_cmd, [0.0, 0.0]);
        finite_or_zero(WheelTorques::new(
            a.tau_l_nm - b.tau_l_nm,
            a.tau_r_nm - b.tau_r_nm,
        ))
    }

    /// Conditional integration of the error Δ with clamping (anti-windup): only while the
    /// torques are not saturated and |Δ| is below the enable radius.
    fn integrate(&mut self, delta: [f64; 2], saturated: bool) {
        let cfg = self.cfg;
        let ki = cfg.ki_1_s2;
        let dn = delta[0].hypot(delta[1]);
        let enabled = cfg.integral_frame != IntegralFrame::Off
            && ki > 0.0
            && !saturated
            && dn < cfg.integral_enable_m;
        if !enabled {
            return;
        }
        let raw = match cfg.integral_frame {
            IntegralFrame::Body => rotate_back(self.est.theta_rad, delta),
            _ => delta,
        };
        let im = cfg.integrand_max_m;
        let integrand = [raw[0].clamp(-im, im), raw[1].clamp(-im, im)];
        let imax = cfg.integral_max_m_s / ki;
        let next = [
            self.integral_m_s[0] + self.sample_period_s * integrand[0],
            self.integral_m_s[1] + self.sample_period_s * integrand[1],
        ];
        self.integral_m_s = clamp_norm(next, imax);
    }

    /// One control sample on the observers' estimates: outer loop (demand w), heading and
    /// speed commands, inner loops, integral; the trace and the channels.
    fn control(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let d0 = self.d0_m;
        let (s, c) = self.est.theta_rad.sin_cos();
        let (zeta_hat, zeta_d1) = self.output_estimate([c, s], [-s, c]);
        let refs = self.reference.eval(pose.t_s);
        let delta = [zeta_hat[0] - refs.p_m[0], zeta_hat[1] - refs.p_m[1]];
        let delta_d1 = [zeta_d1[0] - refs.d1_m_s[0], zeta_d1[1] - refs.d1_m_s[1]];
        let (pterm, pterm_d1) = self.proportional_term(delta, delta_d1);
        let (iterm, iterm_d1) = self.integral_term();
        let w = [
            refs.d1_m_s[0] - pterm[0] - iterm[0],
            refs.d1_m_s[1] - pterm[1] - iterm[1],
        ];
        let w_d1 = [
            refs.d2_m_s2[0] - pterm_d1[0] - iterm_d1[0],
            refs.d2_m_s2[1] - pterm_d1[1] - iterm_d1[1],
        ];
        let (om_ref, om_ref_d1) = reference_yaw_rate(&refs, self.cfg.w_reg_m_s);
        let cmd = self.steer(w, w_d1, [om_ref, om_ref_d1], zeta_d1);
        let (raw, tau, saturated) = self.inner_loops(&cmd);
        self.integrate(delta, saturated);
        let zeta_m = [
            pose.x_m + d0 * pose.theta_rad.cos(),
            pose.y_m + d0 * pose.theta_rad.sin(),
        ];
        // η1 = v_x is the paper's forward speed; v̂_y is the body lateral speed, which equals
        // η2 = −d0 ω only where the ICR sits at d0, so it goes to a channel of its own.
        let trace = ControlTrace {
            zeta_m,
            zeta_hat_m: zeta_hat,
            zeta_d1_hat_m_s: zeta_d1,
            zeta_ref_m: refs.p_m,
            zeta_ref_d1_m_s: refs.d1_m_s,
            zeta_ref_d2_m_s2: refs.d2_m_s2,
            eta1_m_s: self.est.vx_m_s,
            tau_raw: raw,
            ..ControlTrace::default()
        };
        let e = self.est;
        for (slot, v) in self.channels.iter_mut().zip([
            e.vy_m_s,
            e.omega_rad_s,
            e.dist_x_m_s2,
            e.dist_yaw_rad_s2,
            self.x_icr_m,
        ]) {
            slot.1 = v;
        }
        (tau, trace)
    }
}

/// The unicycle command of the outer loop at one sample.
#[derive(Debug, Clone, Copy)]
struct Command {
    /// v* [m/s].
    v_m_s: f64,
    /// v̇* [m/s²].
    v_d1_m_s2: f64,
    /// ω* [rad/s].
    omega_rad_s: f64,
    /// The reference's yaw acceleration ω̇_ref [rad/s²].
    omega_ref_d1_rad_s2: f64,
}

/// The reference's own yaw rate ω_ref = (ζ*' × ζ*'') / |ζ*'|² and its derivative, with |ζ*'|²
/// regularised by `reg_m_s`² [rad/s, rad/s²].
fn reference_yaw_rate(refs: &crate::reference::RefSample, reg_m_s: f64) -> (f64, f64) {
    let [x1, y1] = refs.d1_m_s;
    let [x2, y2] = refs.d2_m_s2;
    let [x3, y3] = refs.d3_m_s3;
    let n = x1 * x1 + y1 * y1 + reg_m_s * reg_m_s;
    let cross = x1 * y2 - y1 * x2;
    let om = cross / n;
    let om_d1 = (x1 * y3 - y1 * x3) / n - 2.0 * cross * (x1 * x2 + y1 * y2) / (n * n);
    (om, om_d1)
}

impl Controller for CascadeController {
    fn name(&self) -> &str {
        &self.name
    }

    fn estimator_name(&self) -> &str {
        "eso-linear"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        self.observe(pose);
        self.control(pose)
    }

    fn channels(&self) -> &[(String, f64)] {
        &self.channels
    }
}
