"""The example PD law on the output point D, as a Python callable controller.

The same law, with the same arithmetic in the same order, as the pipe protocol's example
``examples/controllers/pd_d.py`` and ``skidlab_exec::PdOnD`` (docs/controller-protocol.md,
"The example PD law"), so that it gives bit-identical torques through the pipe and through
:func:`skidlab.run`. From the pose alone:

1. ζ = (X + d0 cos θ, Y + d0 sin θ) from the measured pose;
2. ζ' and ω by backward differences of the measured ζ and θ, each through a first-order
   low-pass with time constant τ_f (gain a = T_s / (T_s + τ_f)); 0 at k = 0;
3. PD on D: a = ζ*'' + k_p (ζ* − ζ) + k_d (ζ*' − ζ'), its norm clamped to a_max;
4. a simple inverse of the kinematics of D on the ICR constraint: η1' = a·e1, ω_des =
   (a·e2) / η̄1 (|η̄1| ≥ η1_min, sign kept), clamped to ±ω_max; a yaw-rate loop
   ω' = k_ω (ω_des − ω), so η2' = −d0 ω';
5. torques from the reduced model's torque law with the believed terrain.

Usage::

    import skidlab
    from skidlab.pd import PdOnD
    r = skidlab.run("paper-circle", plant="planar", controller=PdOnD(), duration_s=20)
"""

import math

#: The trace channels of each reply.
TRACE = ["e_x_m", "e_y_m", "omega_des_rad_s", "eta1_m_s"]


class PdOnD:
    """The PD law on D; ``start(handshake)`` reads the vehicle and the belief, ``__call__(obs)``
    answers one sample. Keyword arguments are the pipe script's options."""

    def __init__(self, kp=4.0, kd=4.0, k_omega=20.0, tau_f=0.01, eta1_min=0.1, omega_max=2.0,
                 accel_max=2.0, trace=True):
        self.kp, self.kd, self.k_omega, self.tau_f = kp, kd, k_omega, tau_f
        self.eta1_min, self.omega_max, self.accel_max = eta1_min, omega_max, accel_max
        self.trace = list(TRACE) if trace else []
        self._hs = None

    def start(self, hs):
        """Reads what the controller may know of the run (the handshake dict); resets the
        filters."""
        self._hs = hs
        self.ts = hs["sample_period_s"]
        d0 = self.d0 = hs["d0_m"]
        v = hs["vehicle"]
        m = self.m = v["mass_kg"]
        inertia = v["yaw_inertia_kgm2"]
        self.l_f = v["l_front_m"]
        self.l_r = v["l_rear_m"]
        self.c_half = v["half_track_m"]
        self.r_wheel = v["wheel_radius_m"]
        tb = hs["terrain_belief"]
        self.eps = tb["eps_sgn_m_s"]
        grav = hs["gravity_m_s2"]
        w_load = m * grav / (2.0 * (self.l_f + self.l_r))
        n_front = w_load * self.l_r
        n_rear = w_load * self.l_f
        self.fr_side = tb["f_r"] * (n_front + n_rear)
        self.mu_front = tb["mu"] * (2.0 * n_front)
        self.mu_rear = tb["mu"] * (2.0 * n_rear)
        self.k_ratio = d0 / self.c_half
        self.m_eff = m + inertia / (d0 * d0)
        self.have_prev = False
        self.zx_prev = self.zy_prev = self.th_prev = 0.0
        self.vx_f = self.vy_f = self.w_f = 0.0

    def _sg(self, x):
        eps = self.eps
        if eps > 0.0:
            return x / math.sqrt(x * x + eps * eps)
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)

    def __call__(self, obs):
        if self._hs is None:
            raise RuntimeError("PdOnD: call start(handshake) first (skidlab.run does)")
        ts, d0, tau_f = self.ts, self.d0, self.tau_f
        x = obs["x_m"]
        y = obs["y_m"]
        th = obs["theta_rad"]
        rf = obs["ref"]
        px, py = rf["p_m"]
        d1x, d1y = rf["d1_m_s"]
        d2x, d2y = rf["d2_m_s2"]

        s = math.sin(th)
        c = math.cos(th)
        zx = x + d0 * c
        zy = y + d0 * s
        if self.have_prev:
            a = ts / (ts + tau_f)
            vxr = (zx - self.zx_prev) / ts
            vyr = (zy - self.zy_prev) / ts
            wr = (th - self.th_prev) / ts
            self.vx_f = self.vx_f + a * (vxr - self.vx_f)
            self.vy_f = self.vy_f + a * (vyr - self.vy_f)
            self.w_f = self.w_f + a * (wr - self.w_f)
        self.have_prev = True
        self.zx_prev = zx
        self.zy_prev = zy
        self.th_prev = th
        vx = self.vx_f
        vy = self.vy_f
        w = self.w_f

        ex = px - zx
        ey = py - zy
        ax = d2x + self.kp * ex + self.kd * (d1x - vx)
        ay = d2y + self.kp * ey + self.kd * (d1y - vy)
        an = math.sqrt(ax * ax + ay * ay)
        if an > self.accel_max:
            f = self.accel_max / an
            ax = ax * f
            ay = ay * f
        eta1 = c * vx + s * vy
        a_lon = c * ax + s * ay
        a_lat = -s * ax + c * ay
        eta1_min = self.eta1_min
        if abs(eta1) >= eta1_min:
            eta1_bar = eta1
        elif eta1 >= 0.0:
            eta1_bar = eta1_min
        else:
            eta1_bar = -eta1_min
        w_des = a_lat / eta1_bar
        if w_des < -self.omega_max:
            w_des = -self.omega_max
        elif w_des > self.omega_max:
            w_des = self.omega_max
        w_dot = self.k_omega * (w_des - w)
        u1 = a_lon
        eta2 = -d0 * w
        u2 = -d0 * w_dot

        sg, c_half, l_f, l_r, m = self._sg, self.c_half, self.l_f, self.l_r, self.m
        fxl = self.fr_side * sg(eta1 - w * c_half)
        fxr = self.fr_side * sg(eta1 + w * c_half)
        fyf = self.mu_front * sg(eta2 + w * l_f)
        fyr = self.mu_rear * sg(eta2 - w * l_r)
        f_rx = fxl + fxr
        f_ry = fyf + fyr
        m_r = l_f * fyf - l_r * fyr - c_half * (fxl - fxr)
        a1 = m * u1 + m * eta2 * eta2 / d0 + f_rx
        a2 = self.m_eff * u2 - m * eta1 * eta2 / d0 + f_ry - m_r / d0
        tau_l = 0.5 * self.r_wheel * (a1 + self.k_ratio * a2)
        tau_r = 0.5 * self.r_wheel * (a1 - self.k_ratio * a2)
        if not self.trace:
            return tau_l, tau_r
        return {"k": obs["k"], "tau_l_nm": tau_l, "tau_r_nm": tau_r,
                "trace": {"e_x_m": ex, "e_y_m": ey, "omega_des_rad_s": w_des, "eta1_m_s": eta1}}
