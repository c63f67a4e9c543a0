//! A PD law on the output point D from the pose alone: the example law of the external
//! controller protocol, written here once in Rust ([`PdLaw`], [`PdOnD`]) and once in Python
//! (`examples/controllers/pd_d.py`) with the same arithmetic in the same order, so that the
//! two give bit-identical torques (`tests/pd_pipe.rs`).
//!
//! The law (docs/controller-protocol.md, "The example PD law"):
//! 1. ζ = (X + d0 cos θ, Y + d0 sin θ) from the measured pose.
//! 2. ζ̇ and ω by backward differences of the measured ζ and θ, each through a first-order
//!    low-pass with time constant τ_f (gain a = T_s / (T_s + τ_f)); both 0 at k = 0.
//! 3. PD on D at the acceleration level: a = ζ_ref'' + k_p (ζ_ref − ζ) + k_d (ζ_ref' − ζ̇),
//!    its norm clamped to a_max.
//! 4. A simple inverse of the kinematics of D on the ICR constraint (the body-frame velocity
//!    of D is (η1, 0), so ζ̈ = η̇1 e1 + η1 ω e2): η̇1 = a·e1, and the yaw rate that gives the
//!    lateral acceleration, ω_des = (a·e2) / η̄1, with η̄1 = η1 floored in magnitude at
//!    η1_min (sign kept, + at 0) and ω_des clamped to ±ω_max; a first-order yaw-rate loop
//!    ω̇ = k_ω (ω_des − ω), so η̇2 = −d0 ω̇.
//! 5. Torques from the reduced model's torque law (spec sec. 3) with the believed terrain,
//!    evaluated at η = (ζ̇·e1, −d0 ω).

use skidlab_control::{RefSample, Trajectory};
use skidlab_core::{
    ControlTrace, Controller, GRAVITY_M_S2, PoseSample, TerrainParams, VehicleParams, WheelTorques,
};

use crate::protocol::Handshake;

/// Gains and limits of the PD law (the Python example's command-line defaults are the same).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    /// k_p [1/s²].
    pub kp: f64,
    /// k_d [1/s].
    pub kd: f64,
    /// k_ω of the yaw-rate loop [1/s].
    pub k_omega: f64,
    /// τ_f: time constant of the velocity filters [s].
    pub tau_f_s: f64,
    /// Smallest |η1| in ω_des = (a·e2)/η̄1 [m/s].
    pub eta1_min_m_s: f64,
    /// Largest |ω_des| [rad/s].
    pub omega_max_rad_s: f64,
    /// Largest norm of the commanded acceleration of D [m/s²].
    pub accel_max_m_s2: f64,
}

impl Default for PdGains {
    fn default() -> Self {
        Self {
            kp: 4.0,
            kd: 4.0,
            k_omega: 20.0,
            tau_f_s: 0.01,
            eta1_min_m_s: 0.1,
            omega_max_rad_s: 2.0,
            accel_max_m_s2: 2.0,
        }
    }
}

/// The PD law's constants and state (everything but the reference).
#[derive(Debug, Clone, PartialEq)]
pub struct PdLaw {
    gains: PdGains,
    ts: f64,
    d0: f64,
    m: f64,
    inertia: f64,
    l_f: f64,
    l_r: f64,
    c: f64,
    r: f64,
    eps: f64,
    /// f_r (N_front + N_rear): rolling-resistance load of one side [N].
    fr_side: f64,
    /// μ 2 N_front [N].
    mu_front: f64,
    /// μ 2 N_rear [N].
    mu_rear: f64,
    have_prev: bool,
    zx_prev: f64,
    zy_prev: f64,
    th_prev: f64,
    vx_f: f64,
    vy_f: f64,
    w_f: f64,
}

/// What the law computed at one sample, beyond the torques (its trace channels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdStep {
    /// τ_L [N m].
    pub tau_l_nm: f64,
    /// τ_R [N m].
    pub tau_r_nm: f64,
    /// Measured ζ [m].
    pub zeta_m: [f64; 2],
    /// Filtered ζ̇ [m/s].
    pub zeta_d1_m_s: [f64; 2],
    /// Position error ζ_ref − ζ [m].
    pub e_m: [f64; 2],
    /// η1 [m/s].
    pub eta1_m_s: f64,
    /// η2 = −d0 ω [m/s].
    pub eta2_m_s: f64,
    /// ω_des [rad/s].
    pub omega_des_rad_s: f64,
}

/// Names of [`PdStep`]'s trace channels, as the Python example declares them.
pub const PD_TRACE: [&str; 4] = ["e_x_m", "e_y_m", "omega_des_rad_s", "eta1_m_s"];

impl PdStep {
    /// The trace channels, in [`PD_TRACE`] order.
    pub fn trace(&self) -> [(&'static str, f64); 4] {
        [
            (PD_TRACE[0], self.e_m[0]),
            (PD_TRACE[1], self.e_m[1]),
            (PD_TRACE[2], self.omega_des_rad_s),
            (PD_TRACE[3], self.eta1_m_s),
        ]
    }
}

impl PdLaw {
    /// The law for a vehicle, a terrain belief, d0 [m] and T_s [s].
    pub fn new(
        p: &VehicleParams,
        belief: &TerrainParams,
        d0_m: f64,
        sample_period_s: f64,
        gains: PdGains,
    ) -> Self {
        let (m, l_f, l_r) = (p.m(), p.l_f(), p.l_r());
        // Static loads of spec sec. 1, per wheel.
        let w = m * GRAVITY_M_S2 / (2.0 * (l_f + l_r));
        let n_front = w * l_r;
        let n_rear = w * l_f;
        Self {
            gains,
            ts: sample_period_s,
            d0: d0_m,
            m,
            inertia: p.i(),
            l_f,
            l_r,
            c: p.c(),
            r: p.r(),
            eps: belief.eps_sgn_m_s,
            fr_side: belief.f_r * (n_front + n_rear),
            mu_front: belief.mu * (2.0 * n_front),
            mu_rear: belief.mu * (2.0 * n_rear),
            have_prev: false,
            zx_prev: 0.0,
            zy_prev: 0.0,
            th_prev: 0.0,
            vx_f: 0.0,
            vy_f: 0.0,
            w_f: 0.0,
        }
    }

    /// The law for what a handshake tells.
    pub fn from_handshake(h: &Handshake, gains: PdGains) -> Self {
        Self::new(
            &h.params,
            &h.terrain_belief,
            h.d0_m,
            h.sample_period_s,
            gains,
        )
    }

    fn sg(&self, v: f64) -> f64 {
        if self.eps > 0.0 {
            v / (v * v + self.eps * self.eps).sqrt()
        } else if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else {
            0.0
        }
    }

    /// One sample: the measured pose (x, y, θ) and the reference at t_k.
    pub fn step(&mut self, x_m: f64, y_m: f64, theta_rad: f64, rf: &RefSample) -> PdStep {
        let g = self.gains;
        let ts = self.ts;
        let d0 = self.d0;
        let s = theta_rad.sin();
        let c = theta_rad.cos();
        let zx = x_m + d0 * c;
        let zy = y_m + d0 * s;
        if self.have_prev {
            let a = ts / (ts + g.tau_f_s);
            let vxr = (zx - self.zx_prev) / ts;
            let vyr = (zy - self.zy_prev) / ts;
            let wr = (theta_rad - self.th_prev) / ts;
            self.vx_f += a * (vxr - self.vx_f);
            self.vy_f += a * (vyr - self.vy_f);
            self.w_f += a * (wr - self.w_f);
        }
        self.have_prev = true;
        self.zx_prev = zx;
        self.zy_prev = zy;
        self.th_prev = theta_rad;
        let (vx, vy, w) = (self.vx_f, self.vy_f, self.w_f);

        let ex = rf.p_m[0] - zx;
        let ey = rf.p_m[1] - zy;
        let mut ax = rf.d2_m_s2[0] + g.kp * ex + g.kd * (rf.d1_m_s[0] - vx);
        let mut ay = rf.d2_m_s2[1] + g.kp * ey + g.kd * (rf.d1_m_s[1] - vy);
        let an = (ax * ax + ay * ay).sqrt();
        if an > g.accel_max_m_s2 {
            let f = g.accel_max_m_s2 / an;
            ax *= f;
            ay *= f;
        }
        let eta1 = c * vx + s * vy;
        let a_lon = c * ax + s * ay;
        let a_lat = -s * ax + c * ay;
        let eta1_bar = if eta1.abs() >= g.eta1_min_m_s {
            eta1
        } else if eta1 >= 0.0 {
            g.eta1_min_m_s
        } else {
            -g.eta1_min_m_s
        };
        let w_des = (a_lat / eta1_bar).clamp(-g.omega_max_rad_s, g.omega_max_rad_s);
        let w_dot = g.k_omega * (w_des - w);
        let u1 = a_lon;
        let eta2 = -d0 * w;
        let u2 = -d0 * w_dot;

        // Torque law of spec sec. 3 at (v_x, v_y, ω) = (η1, η2, ω).
        let fxl = self.fr_side * self.sg(eta1 - w * self.c);
        let fxr = self.fr_side * self.sg(eta1 + w * self.c);
        let fyf = self.mu_front * self.sg(eta2 + w * self.l_f);
        let fyr = self.mu_rear * self.sg(eta2 - w * self.l_r);
        let f_rx = fxl + fxr;
        let f_ry = fyf + fyr;
        let m_r = self.l_f * fyf - self.l_r * fyr - self.c * (fxl - fxr);
        let m = self.m;
        let a1 = m * u1 + m * eta2 * eta2 / d0 + f_rx;
        let a2 = (m + self.inertia / (d0 * d0)) * u2 - m * eta1 * eta2 / d0 + f_ry - m_r / d0;
        let k = d0 / self.c;
        let tau_l = 0.5 * self.r * (a1 + k * a2);
        let tau_r = 0.5 * self.r * (a1 - k * a2);
        PdStep {
            tau_l_nm: tau_l,
            tau_r_nm: tau_r,
            zeta_m: [zx, zy],
            zeta_d1_m_s: [vx, vy],
            e_m: [ex, ey],
            eta1_m_s: eta1,
            eta2_m_s: eta2,
            omega_des_rad_s: w_des,
        }
    }
}

/// [`PdLaw`] as an in-process controller (name `pd-d`), with the reference evaluated from the
/// trajectory: the twin of `examples/controllers/pd_d.py` over the pipe.
#[derive(Debug, Clone)]
pub struct PdOnD {
    law: PdLaw,
    trajectory: Trajectory,
    channels: Vec<(String, f64)>,
}

impl PdOnD {
    /// The controller for a vehicle, terrain belief, d0 [m], reference and T_s [s].
    pub fn new(
        p: &VehicleParams,
        belief: &TerrainParams,
        d0_m: f64,
        trajectory: Trajectory,
        sample_period_s: f64,
        gains: PdGains,
    ) -> Self {
        Self {
            law: PdLaw::new(p, belief, d0_m, sample_period_s, gains),
            trajectory,
            channels: PD_TRACE.iter().map(|n| (n.to_string(), f64::NAN)).collect(),
        }
    }

    /// The controller for what a handshake tells (the same numbers as the pipe's twin).
    pub fn from_handshake(h: &Handshake, gains: PdGains) -> Self {
        Self::new(
            &h.params,
            &h.terrain_belief,
            h.d0_m,
            h.trajectory.clone(),
            h.sample_period_s,
            gains,
        )
    }
}

impl Controller for PdOnD {
    fn name(&self) -> &str {
        "pd-d"
    }

    fn estimator_name(&self) -> &str {
        "backward-difference"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let rf = self.trajectory.eval(pose.t_s);
        let st = self.law.step(pose.x_m, pose.y_m, pose.theta_rad, &rf);
        for (slot, (_, v)) in self.channels.iter_mut().zip(st.trace()) {
            slot.1 = v;
        }
        let raw = WheelTorques::new(st.tau_l_nm, st.tau_r_nm);
        // The law divides only by constants and by η̄1 (|η̄1| ≥ η1_min > 0): a non-finite
        // torque comes from a non-finite pose, which the loop reports itself.
        let tau = if raw.is_finite() {
            raw
        } else {
            WheelTorques::default()
        };
        let trace = ControlTrace {
            zeta_m: st.zeta_m,
            zeta_hat_m: st.zeta_m,
            zeta_d1_hat_m_s: st.zeta_d1_m_s,
            zeta_ref_m: rf.p_m,
            zeta_ref_d1_m_s: rf.d1_m_s,
            zeta_ref_d2_m_s2: rf.d2_m_s2,
            eta1_m_s: st.eta1_m_s,
            eta2_m_s: st.eta2_m_s,
            tau_raw: raw,
            ..ControlTrace::default()
        };
        (tau, trace)
    }

    fn channels(&self) -> &[(String, f64)] {
        &self.channels
    }
}
