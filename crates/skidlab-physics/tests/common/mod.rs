//! Shared helpers of the physics tests.
#![allow(dead_code)]

use std::path::PathBuf;

use skidlab_core::{Material, Plant, PlantTruth, TerrainMap, VehicleParams, WheelId, WheelTorques};
use skidlab_physics::{DriveMode, PlanarPose, RapierOptions, RapierPlant};

/// Path of a robot of the repository.
pub fn robot(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(format!("{name}.urdf"))
}

/// Uniform terrain with friction μ and rolling resistance f_r.
pub fn uniform(mu: f64, f_r: f64) -> TerrainMap {
    TerrainMap::uniform(Material {
        name: "custom".into(),
        mu,
        f_r,
    })
}

/// Builds a plant at the origin heading +x.
pub fn plant(name: &str, terrain: TerrainMap, options: RapierOptions) -> RapierPlant {
    RapierPlant::from_urdf_path(
        robot(name),
        terrain,
        PlanarPose::new(0.0, 0.0, 0.0),
        options,
    )
    .expect("plant builds")
}

/// Time averages of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Averages {
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
    pub loads: [f64; 4],
    pub spin: [f64; 4],
    pub friction: [[f64; 2]; 4],
}

/// Runs `total_s` in 1 ms steps with wheel speeds imposed and averages over the last `avg_s`.
pub fn run_speeds(p: &mut RapierPlant, speeds: [f64; 4], total_s: f64, avg_s: f64) -> Averages {
    p.set_wheel_speeds(speeds);
    run(p, WheelTorques::default(), total_s, avg_s)
}

/// Runs with the given torques; averages over the last `avg_s`.
pub fn run(p: &mut RapierPlant, tau: WheelTorques, total_s: f64, avg_s: f64) -> Averages {
    let h = 1e-3;
    let n = (total_s / h).round() as usize;
    let n_avg = (avg_s / h).round() as usize;
    let mut a = Averages::default();
    for k in 0..n {
        p.advance(&tau, h).expect("advance");
        if k >= n - n_avg {
            accumulate(&mut a, &p.truth());
        }
    }
    let s = 1.0 / n_avg as f64;
    a.vx *= s;
    a.vy *= s;
    a.omega *= s;
    for i in 0..4 {
        a.loads[i] *= s;
        a.spin[i] *= s;
        a.friction[i][0] *= s;
        a.friction[i][1] *= s;
    }
    a
}

fn accumulate(a: &mut Averages, t: &PlantTruth) {
    a.vx += t.vx_m_s;
    a.vy += t.vy_m_s;
    a.omega += t.omega_rad_s;
    let n = t.normal_load_n.expect("loads");
    let w = t.wheel_speed_rad_s.expect("spin");
    let f = t.friction_force_n.expect("friction");
    for i in 0..4 {
        a.loads[i] += n[i];
        a.spin[i] += w[i];
        a.friction[i][0] += f[i][0];
        a.friction[i][1] += f[i][1];
    }
}

/// Side speeds (left, right) to the four wheels.
pub fn sides(w_l: f64, w_r: f64) -> [f64; 4] {
    WheelId::ALL.map(|id| if id.is_left() { w_l } else { w_r })
}

/// Ideal isotropic Coulomb steady state WITH the centripetal terms of the body-frame
/// equations (m(v̇x − ω vy) = ΣFx, m(v̇y + ω vx) = ΣFy, I ω̇ = ΣM; at steady state the
/// left-hand sides are −m ω vy, m ω vx, 0). Damped Newton on the smoothed problem.
pub fn coulomb_dynamic_steady_state(
    p: &VehicleParams,
    mu: f64,
    loads: [f64; 4],
    speeds: [f64; 4],
    start: [f64; 3],
) -> [f64; 3] {
    let xy = WheelId::ALL.map(|w| p.wheel_xy_m(w));
    let m = p.m();
    let resid = |q: [f64; 3], d: f64| -> [f64; 3] {
        let [vx, vy, om] = q;
        let mut f = [m * om * vy, -m * om * vx, 0.0];
        for i in 0..4 {
            let (x, y) = xy[i];
            let sx = vx - om * y - p.r() * speeds[i];
            let sy = vy + om * x;
            let n = (sx * sx + sy * sy + d * d).sqrt();
            let fx = -mu * loads[i] * sx / n;
            let fy = -mu * loads[i] * sy / n;
            f[0] += fx;
            f[1] += fy;
            f[2] += x * fy - y * fx;
        }
        f
    };
    let mut q = start;
    for d in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7] {
        for _ in 0..100 {
            let r0 = resid(q, d);
            let norm0 = r0.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm0 < 1e-10 {
                break;
            }
            let mut j = [[0.0; 3]; 3];
            for c in 0..3 {
                let mut qp = q;
                let hstep = 1e-9_f64.max(1e-6 * q[c].abs()).min(d * 1e-2);
                qp[c] += hstep;
                let rp = resid(qp, d);
                for r in 0..3 {
                    j[r][c] = (rp[r] - r0[r]) / hstep;
                }
            }
            let dq = solve3(j, r0.map(|v| -v));
            let mut t = 1.0;
            loop {
                let qn = [q[0] + t * dq[0], q[1] + t * dq[1], q[2] + t * dq[2]];
                let rn = resid(qn, d);
                let nn = rn.iter().map(|v| v * v).sum::<f64>().sqrt();
                if nn < norm0 || t < 1e-6 {
                    q = qn;
                    break;
                }
                t *= 0.5;
            }
        }
    }
    q
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        *xc = det(m) / d;
    }
    x
}

/// Options with imposed wheel speeds.
pub fn speed_options() -> RapierOptions {
    RapierOptions {
        drive: DriveMode::WheelSpeed([0.0; 4]),
        ..RapierOptions::default()
    }
}

/// A steady turn measured on rapier and its ideal Coulomb references.
pub struct Turn {
    /// The robot's parameters.
    pub params: VehicleParams,
    /// rapier's averages.
    pub a: Averages,
    /// The quasi-static Coulomb steady state of rapier's loads and wheel spins.
    pub qs: skidlab_models::coulomb::CoulombSteadyState,
    /// The same balance with the centripetal terms: (v_x, v_y, ω).
    pub qd: [f64; 3],
}

/// A rapier run of 2 s at wheel speeds (ω_L, ω_R) on uniform μ (no rolling resistance),
/// averaged over the last 0.5 s, with the ideal Coulomb steady states of its loads and wheel
/// spins: quasi-static, and with the centripetal terms (started from the quasi-static one).
pub fn turning_case(robot: &str, mu: f64, (wl, wr): (f64, f64), opts: RapierOptions) -> Turn {
    let mut p = plant(robot, uniform(mu, 0.0), opts);
    let params = p.vehicle().params;
    let a = run_speeds(&mut p, sides(wl, wr), 2.0, 0.5);
    let qs = skidlab_models::coulomb::coulomb_steady_state(&params, mu, a.loads, a.spin);
    let qd = coulomb_dynamic_steady_state(
        &params,
        mu,
        a.loads,
        a.spin,
        [qs.vx_m_s, qs.vy_m_s, qs.omega_rad_s],
    );
    Turn { params, a, qs, qd }
}
