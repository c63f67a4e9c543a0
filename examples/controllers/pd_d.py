#!/usr/bin/env python3
"""A PD law on the output point D, as an external skidlab controller (protocol version 1).

Standard library only. Run it through the testbed, e.g.

    skidlab run scenarios/paper-circle.toml --controller exec:'python3 examples/controllers/pd_d.py'

The law (docs/controller-protocol.md, "The example PD law"), from the pose alone:

1. zeta = (X + d0 cos th, Y + d0 sin th) from the measured pose;
2. zeta' and omega by backward differences of the measured zeta and th, each through a
   first-order low-pass with time constant tau_f (gain a = Ts / (Ts + tau_f)); 0 at k = 0;
3. PD on D: a = ref'' + kp (ref - zeta) + kd (ref' - zeta'), its norm clamped to a_max;
4. simple inverse of the kinematics of D on the ICR constraint (zeta'' = eta1' e1 +
   eta1 omega e2): eta1' = a.e1, omega_des = (a.e2) / eta1_bar (|eta1_bar| >= eta1_min,
   sign kept), clamped to +-omega_max; yaw-rate loop omega' = k_omega (omega_des - omega),
   so eta2' = -d0 omega';
5. torques from the reduced model's torque law (spec sec. 3) with the believed terrain.

Options: the gains (--kp, --kd, --k-omega, --tau-f, --eta1-min, --omega-max, --accel-max),
--no-trace (no trace channels) and --binary (the binary framing of protocol section 6, about
three times faster than JSON in Python).

The arithmetic is written in the same order as `skidlab_exec::PdLaw` (Rust), so that the two
give bit-identical torques: keep them in step when changing either.
"""

import argparse
import json
import math
import struct
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kp", type=float, default=4.0, help="k_p [1/s^2]")
    ap.add_argument("--kd", type=float, default=4.0, help="k_d [1/s]")
    ap.add_argument("--k-omega", type=float, default=20.0, help="yaw-rate loop gain [1/s]")
    ap.add_argument("--tau-f", type=float, default=0.01, help="velocity filter time constant [s]")
    ap.add_argument("--eta1-min", type=float, default=0.1, help="floor of |eta1| [m/s]")
    ap.add_argument("--omega-max", type=float, default=2.0, help="largest |omega_des| [rad/s]")
    ap.add_argument("--accel-max", type=float, default=2.0, help="largest |a| [m/s^2]")
    ap.add_argument("--no-trace", action="store_true", help="send no trace channels")
    ap.add_argument("--binary", action="store_true",
                    help="binary framing: 104-byte sample records, little-endian replies")
    g = ap.parse_args()

    inp = sys.stdin.buffer
    out = sys.stdout.buffer

    hs = json.loads(inp.readline())
    if hs.get("type") != "handshake" or hs.get("version") != 1:
        print(f"pd_d.py: expected a version 1 handshake, got {hs!r:.200}", file=sys.stderr)
        return 2
    ts = hs["sample_period_s"]
    d0 = hs["d0_m"]
    v = hs["vehicle"]
    m = v["mass_kg"]
    inertia = v["yaw_inertia_kgm2"]
    l_f = v["l_front_m"]
    l_r = v["l_rear_m"]
    c_half = v["half_track_m"]
    r_wheel = v["wheel_radius_m"]
    tb = hs["terrain_belief"]
    eps = tb["eps_sgn_m_s"]
    grav = hs["gravity_m_s2"]
    # Static loads of spec sec. 1, per wheel.
    w_load = m * grav / (2.0 * (l_f + l_r))
    n_front = w_load * l_r
    n_rear = w_load * l_f
    fr_side = tb["f_r"] * (n_front + n_rear)
    mu_front = tb["mu"] * (2.0 * n_front)
    mu_rear = tb["mu"] * (2.0 * n_rear)
    k_ratio = d0 / c_half
    m_eff = m + inertia / (d0 * d0)

    def sg(x):
        if eps > 0.0:
            return x / math.sqrt(x * x + eps * eps)
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)

    names = [] if g.no_trace else ["e_x_m", "e_y_m", "omega_des_rad_s", "eta1_m_s"]
    ready = {"type": "ready", "version": 1, "name": "pd_d.py", "trace": names}
    if g.binary:
        ready["framing"] = "binary"
    out.write((json.dumps(ready, separators=(",", ":")) + "\n").encode())
    out.flush()

    # Locals (attribute look-ups are slow in a loop run 100 000 times).
    kp, kd, k_omega, tau_f = g.kp, g.kd, g.k_omega, g.tau_f
    eta1_min, omega_max, accel_max = g.eta1_min, g.omega_max, g.accel_max
    sin, cos, sqrt, loads = math.sin, math.cos, math.sqrt, json.loads
    write, flush = out.write, out.flush

    have_prev = False
    zx_prev = zy_prev = th_prev = 0.0
    vx_f = vy_f = w_f = 0.0
    if g.binary:
        # k (u64), then t, x, y, theta, ref p (2), d1 (2), d2 (2), d3 (2) as f64.
        rec = struct.Struct("<Q12d")
        reply_rec = struct.Struct("<Q%dd" % (2 + len(names)))
        read = inp.read
    while True:
        if g.binary:
            b = read(rec.size)
            if len(b) < rec.size:
                break
            (k, _t, x, y, th, px, py, d1x, d1y, d2x, d2y, _d3x, _d3y) = rec.unpack(b)
            if k == 0xFFFFFFFFFFFFFFFF:
                break
        else:
            line = inp.readline()
            if not line:
                break
            msg = loads(line)
            if msg["type"] == "end":
                break
            k = msg["k"]
            x = msg["x_m"]
            y = msg["y_m"]
            th = msg["theta_rad"]
            rf = msg["ref"]
            px, py = rf["p_m"]
            d1x, d1y = rf["d1_m_s"]
            d2x, d2y = rf["d2_m_s2"]

        s = sin(th)
        c = cos(th)
        zx = x + d0 * c
        zy = y + d0 * s
        if have_prev:
            a = ts / (ts + tau_f)
            vxr = (zx - zx_prev) / ts
            vyr = (zy - zy_prev) / ts
            wr = (th - th_prev) / ts
            vx_f = vx_f + a * (vxr - vx_f)
            vy_f = vy_f + a * (vyr - vy_f)
            w_f = w_f + a * (wr - w_f)
        have_prev = True
        zx_prev = zx
        zy_prev = zy
        th_prev = th
        vx = vx_f
        vy = vy_f
        w = w_f

        ex = px - zx
        ey = py - zy
        ax = d2x + kp * ex + kd * (d1x - vx)
        ay = d2y + kp * ey + kd * (d1y - vy)
        an = sqrt(ax * ax + ay * ay)
        if an > accel_max:
            f = accel_max / an
            ax = ax * f
            ay = ay * f
        eta1 = c * vx + s * vy
        a_lon = c * ax + s * ay
        a_lat = -s * ax + c * ay
        if abs(eta1) >= eta1_min:
            eta1_bar = eta1
        elif eta1 >= 0.0:
            eta1_bar = eta1_min
        else:
            eta1_bar = -eta1_min
        w_des = a_lat / eta1_bar
        if w_des < -omega_max:
            w_des = -omega_max
        elif w_des > omega_max:
            w_des = omega_max
        w_dot = k_omega * (w_des - w)
        u1 = a_lon
        eta2 = -d0 * w
        u2 = -d0 * w_dot

        fxl = fr_side * sg(eta1 - w * c_half)
        fxr = fr_side * sg(eta1 + w * c_half)
        fyf = mu_front * sg(eta2 + w * l_f)
        fyr = mu_rear * sg(eta2 - w * l_r)
        f_rx = fxl + fxr
        f_ry = fyf + fyr
        m_r = l_f * fyf - l_r * fyr - c_half * (fxl - fxr)
        a1 = m * u1 + m * eta2 * eta2 / d0 + f_rx
        a2 = m_eff * u2 - m * eta1 * eta2 / d0 + f_ry - m_r / d0
        tau_l = 0.5 * r_wheel * (a1 + k_ratio * a2)
        tau_r = 0.5 * r_wheel * (a1 - k_ratio * a2)

        if g.binary:
            if names:
                write(reply_rec.pack(k, tau_l, tau_r, ex, ey, w_des, eta1))
            else:
                write(reply_rec.pack(k, tau_l, tau_r))
            flush()
            continue
        # repr() is the shortest decimal that reads back to the same float.
        if names:
            reply = (f'{{"k":{k},"tau_l_nm":{tau_l!r},"tau_r_nm":{tau_r!r},"trace":{{'
                     f'"e_x_m":{ex!r},"e_y_m":{ey!r},"omega_des_rad_s":{w_des!r},'
                     f'"eta1_m_s":{eta1!r}}}}}\n')
        else:
            reply = f'{{"k":{k},"tau_l_nm":{tau_l!r},"tau_r_nm":{tau_r!r}}}\n'
        write(reply.encode())
        flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
