/* A PD law on the output point D, as an external skidlab controller in C (protocol version 1,
 * binary framing: docs/controller-protocol.md section 6). C99 and libm only:
 *
 *     cc -O2 -ffp-contract=off -o pd_d examples/controllers/pd_d.c -lm
 *     skidlab run scenarios/paper-circle.toml --controller exec:./pd_d --out out/pd-c
 *
 * The law is the one of examples/controllers/pd_d.py (see its docstring) with its default
 * gains, written in the same order as `skidlab_exec::PdLaw`, so that the three give
 * bit-identical torques (`-ffp-contract=off`: no fused multiply-adds, which would round
 * differently). The handshake is one JSON line; this file reads the numbers it needs by
 * their keys, which are unique in the handshake (a real controller would use a JSON library).
 * Samples and replies are fixed-size little-endian records (this file assumes a
 * little-endian machine, as x86-64 and AArch64 Linux are).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The number after `"key":` in the handshake line; exits with a message if it is missing. */
static double num(const char *line, const char *key) {
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(line, pat);
    if (!p) {
        fprintf(stderr, "pd_d.c: the handshake has no \"%s\"\n", key);
        exit(2);
    }
    return strtod(p + strlen(pat), NULL);
}

static double sg(double x, double eps) {
    if (eps > 0.0) return x / sqrt(x * x + eps * eps);
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

int main(void) {
    static char line[1 << 20];
    if (!fgets(line, sizeof line, stdin) || !strstr(line, "\"type\":\"handshake\"") ||
        !strstr(line, "\"version\":1")) {
        fprintf(stderr, "pd_d.c: expected a version 1 handshake\n");
        return 2;
    }
    const double ts = num(line, "sample_period_s"), d0 = num(line, "d0_m");
    const double m = num(line, "mass_kg"), inertia = num(line, "yaw_inertia_kgm2");
    const double l_f = num(line, "l_front_m"), l_r = num(line, "l_rear_m");
    const double c_half = num(line, "half_track_m"), r_wheel = num(line, "wheel_radius_m");
    const double mu = num(line, "mu"), f_r = num(line, "f_r"), eps = num(line, "eps_sgn_m_s");
    const double grav = num(line, "gravity_m_s2");
    /* The default gains of pd_d.py and PdGains::default(). */
    const double kp = 4.0, kd = 4.0, k_omega = 20.0, tau_f = 0.01;
    const double eta1_min = 0.1, omega_max = 2.0, accel_max = 2.0;
    /* Static loads of spec sec. 1, per wheel. */
    const double w_load = m * grav / (2.0 * (l_f + l_r));
    const double n_front = w_load * l_r, n_rear = w_load * l_f;
    const double fr_side = f_r * (n_front + n_rear);
    const double mu_front = mu * (2.0 * n_front), mu_rear = mu * (2.0 * n_rear);
    const double k_ratio = d0 / c_half;
    const double m_eff = m + inertia / (d0 * d0);

    printf("{\"type\":\"ready\",\"version\":1,\"name\":\"pd_d.c\",\"framing\":\"binary\","
           "\"trace\":[\"e_x_m\",\"e_y_m\",\"omega_des_rad_s\",\"eta1_m_s\"]}\n");
    fflush(stdout);

    int have_prev = 0;
    double zx_prev = 0.0, zy_prev = 0.0, th_prev = 0.0, vx_f = 0.0, vy_f = 0.0, w_f = 0.0;
    for (;;) {
        /* k (u64), then t, x, y, theta, ref p (2), d1 (2), d2 (2), d3 (2) as f64. */
        unsigned char rec[104];
        if (fread(rec, 1, sizeof rec, stdin) != sizeof rec) break;
        uint64_t k;
        double v[12];
        memcpy(&k, rec, 8);
        memcpy(v, rec + 8, sizeof v);
        if (k == UINT64_MAX) break;
        const double x = v[1], y = v[2], th = v[3], px = v[4], py = v[5];
        const double d1x = v[6], d1y = v[7], d2x = v[8], d2y = v[9];

        const double s = sin(th), c = cos(th);
        const double zx = x + d0 * c, zy = y + d0 * s;
        if (have_prev) {
            const double a = ts / (ts + tau_f);
            const double vxr = (zx - zx_prev) / ts, vyr = (zy - zy_prev) / ts;
            const double wr = (th - th_prev) / ts;
            vx_f = vx_f + a * (vxr - vx_f);
            vy_f = vy_f + a * (vyr - vy_f);
            w_f = w_f + a * (wr - w_f);
        }
        have_prev = 1;
        zx_prev = zx;
        zy_prev = zy;
        th_prev = th;
        const double vx = vx_f, vy = vy_f, w = w_f;

        const double ex = px - zx, ey = py - zy;
        double ax = d2x + kp * ex + kd * (d1x - vx);
        double ay = d2y + kp * ey + kd * (d1y - vy);
        const double an = sqrt(ax * ax + ay * ay);
        if (an > accel_max) {
            const double f = accel_max / an;
            ax = ax * f;
            ay = ay * f;
        }
        const double eta1 = c * vx + s * vy;
        const double a_lon = c * ax + s * ay;
        const double a_lat = -s * ax + c * ay;
        double eta1_bar;
        if (fabs(eta1) >= eta1_min)
            eta1_bar = eta1;
        else if (eta1 >= 0.0)
            eta1_bar = eta1_min;
        else
            eta1_bar = -eta1_min;
        double w_des = a_lat / eta1_bar;
        if (w_des < -omega_max)
            w_des = -omega_max;
        else if (w_des > omega_max)
            w_des = omega_max;
        const double w_dot = k_omega * (w_des - w);
        const double u1 = a_lon, eta2 = -d0 * w, u2 = -d0 * w_dot;

        const double fxl = fr_side * sg(eta1 - w * c_half, eps);
        const double fxr = fr_side * sg(eta1 + w * c_half, eps);
        const double fyf = mu_front * sg(eta2 + w * l_f, eps);
        const double fyr = mu_rear * sg(eta2 - w * l_r, eps);
        const double f_rx = fxl + fxr, f_ry = fyf + fyr;
        const double m_r = l_f * fyf - l_r * fyr - c_half * (fxl - fxr);
        const double a1 = m * u1 + m * eta2 * eta2 / d0 + f_rx;
        const double a2 = m_eff * u2 - m * eta1 * eta2 / d0 + f_ry - m_r / d0;
        const double reply_v[6] = {0.5 * r_wheel * (a1 + k_ratio * a2),
                                   0.5 * r_wheel * (a1 - k_ratio * a2), ex, ey, w_des, eta1};

        unsigned char reply[8 + sizeof reply_v];
        memcpy(reply, &k, 8);
        memcpy(reply + 8, reply_v, sizeof reply_v);
        if (fwrite(reply, 1, sizeof reply, stdout) != sizeof reply) return 1;
        fflush(stdout);
    }
    return 0;
}
