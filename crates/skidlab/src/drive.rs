//! `skidlab drive`: an open-loop experiment on rapier (constant torques or imposed wheel
//! speeds), averaged over the last quarter of the run, next to the planar analytic model's
//! prediction for the same input and, for imposed wheel speeds, the ideal isotropic-Coulomb
//! steady state (the independent third opinion of docs/physics.md).

use std::path::Path;

use serde::Serialize;
use skidlab_core::{
    Material, Plant, PlantTruth, Slope, TerrainMap, TerrainParams, VehicleParams, WheelTorques,
};
use skidlab_models::{Integrator, PlanarModel, PlanarPlant, resistance};
use skidlab_physics::{DriveMode, PlanarPose, RapierOptions, RapierPlant};
use skidlab_urdf::{LoadOptions, PerWheel, Vehicle};

use crate::error::Failure;

/// The open-loop input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum DriveInput {
    /// Constant side torques τ_L, τ_R [N m].
    Torque([f64; 2]),
    /// Imposed wheel speeds of the left and right wheels [rad/s].
    WheelSpeed([f64; 2]),
}

impl std::fmt::Display for DriveInput {
    /// For people: `torques L -3 N m, R 3.5 N m`, `wheel speeds L 5 rad/s, R 5 rad/s`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use skidlab_core::num::rounded;
        let (what, [l, r], unit) = match self {
            DriveInput::Torque(v) => ("torques", v, "N m"),
            DriveInput::WheelSpeed(v) => ("wheel speeds", v, "rad/s"),
        };
        write!(
            f,
            "{what} L {} {unit}, R {} {unit}",
            rounded(*l, 6),
            rounded(*r, 6)
        )
    }
}

/// Beyond this |relative difference| (1000 %) the table prints the ratio rapier / planar
/// instead: the planar value is then close to 0 and a percentage says little.
const RATIO_BEYOND: f64 = 10.0;

/// The "rel diff" cell: a percentage, the ratio `N×` when the two are more than
/// [`RATIO_BEYOND`] apart relative to planar (planar near 0), `n/a` when planar is ~0.
fn rel_cell(rapier: f64, planar: f64, d: f64) -> String {
    if !d.is_finite() {
        "n/a".into()
    } else if d.abs() > RATIO_BEYOND {
        format!("{}×", skidlab_core::num::rounded(rapier / planar, 3))
    } else {
        format!("{:.2}%", 100.0 * d)
    }
}

/// A value cell: 5 decimals, `n/a` for NaN (e.g. x_ICR without rotation).
fn val_cell(v: f64, decimals: usize) -> String {
    if v.is_nan() {
        "n/a".into()
    } else {
        format!("{v:.decimals$}")
    }
}

/// Averages of one plant over the last quarter of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DriveAverages {
    /// Forward speed [m/s].
    pub v_x_m_s: f64,
    /// Lateral speed [m/s].
    pub v_y_m_s: f64,
    /// Yaw rate [rad/s].
    pub omega_rad_s: f64,
    /// −v_y/ω [m] (NaN when |ω| < 1e-3 rad/s).
    pub x_icr_m: f64,
    /// Longitudinal slip per wheel (spec sec. 8); 0 for the planar model (its assumption).
    pub slip: PerWheel,
    /// Normal load per wheel [N]; the static loads for the planar model.
    pub normal_load_n: PerWheel,
}

/// The `drive` report; keys are the `--json` interface.
#[derive(Debug, Clone, Serialize)]
pub struct DriveReport {
    /// Robot URDF.
    pub robot: String,
    /// Terrain material.
    pub terrain: String,
    /// μ.
    pub mu: f64,
    /// f_r.
    pub f_r: f64,
    /// Input.
    pub input: DriveInput,
    /// Duration [s].
    pub duration_s: f64,
    /// rapier, averaged over the last quarter.
    pub rapier: DriveAverages,
    /// The planar Caracciolo model for the same input.
    pub planar: DriveAverages,
    /// (rapier − planar) / |planar| for v_x, v_y, ω, x_ICR (NaN where planar is ~0).
    pub relative_difference: RelDiff,
    /// Ideal isotropic-Coulomb steady state with rapier's measured loads (wheel-speed input);
    /// on a slope the quasi-steady state at each sample's heading with the in-plane gravity as
    /// an external force, averaged like rapier; `null` for torque input and on a slope steeper
    /// than tan α = μ, where no steady state exists.
    pub coulomb: Option<DriveAverages>,
    /// Slope angle of the ground plane [deg] (`--slope`; absent on level ground).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slope_deg: Option<f64>,
    /// Direction of steepest ascent [deg] (`--uphill`; absent on level ground).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uphill_deg: Option<f64>,
}

/// Relative differences rapier vs planar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RelDiff {
    /// v_x.
    pub v_x_m_s: f64,
    /// v_y.
    pub v_y_m_s: f64,
    /// ω.
    pub omega_rad_s: f64,
    /// x_ICR.
    pub x_icr_m: f64,
}

fn rel(a: f64, b: f64) -> f64 {
    if b.abs() < 1e-9 {
        f64::NAN
    } else {
        (a - b) / b.abs()
    }
}

#[derive(Default)]
struct Acc {
    n: f64,
    vx: f64,
    vy: f64,
    w: f64,
    slip: [f64; 4],
    load: [f64; 4],
}

impl Acc {
    fn add(&mut self, p: &VehicleParams, t: &PlantTruth) {
        let s = t.wheel_slip(p, 0.05).unwrap_or([0.0; 4]);
        let l = t.normal_load_n.unwrap_or(p.static_loads_n());
        self.add_state([t.vx_m_s, t.vy_m_s, t.omega_rad_s], s, l);
    }

    /// Adds body velocities (v_x, v_y, ω), slips and loads of one sample.
    fn add_state(&mut self, v: [f64; 3], slip: [f64; 4], load: [f64; 4]) {
        self.n += 1.0;
        self.vx += v[0];
        self.vy += v[1];
        self.w += v[2];
        for i in 0..4 {
            self.slip[i] += slip[i];
            self.load[i] += load[i];
        }
    }

    fn done(&self) -> DriveAverages {
        let n = self.n.max(1.0);
        let w = self.w / n;
        let vy = self.vy / n;
        DriveAverages {
            v_x_m_s: self.vx / n,
            v_y_m_s: vy,
            omega_rad_s: w,
            x_icr_m: if w.abs() < 1e-3 { f64::NAN } else { -vy / w },
            slip: PerWheel::from_array(self.slip.map(|v| v / n)),
            normal_load_n: PerWheel::from_array(self.load.map(|v| v / n)),
        }
    }
}

/// The planar model's steady state for imposed wheel speeds: without longitudinal slip the
/// wheel speeds fix v_x = R (w_L + w_R)/2 and ω = R (w_R − w_L)/(2c); v_y settles where the
/// lateral friction balances the centripetal force, F_ry(v_y) = −m ω v_x (monotone in v_y,
/// solved by bisection).
pub fn planar_wheel_speed_steady_state(
    p: &VehicleParams,
    t: &TerrainParams,
    w_l: f64,
    w_r: f64,
) -> DriveAverages {
    let vx = p.r() * (w_l + w_r) / 2.0;
    let w = p.r() * (w_r - w_l) / (2.0 * p.c());
    let f = |vy: f64| resistance(p, t, vx, vy, w).f_ry_n + p.m() * w * vx;
    let (mut lo, mut hi) = (-10.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let vy = 0.5 * (lo + hi);
    DriveAverages {
        v_x_m_s: vx,
        v_y_m_s: vy,
        omega_rad_s: w,
        x_icr_m: if w.abs() < 1e-3 { f64::NAN } else { -vy / w },
        slip: PerWheel::from_array([0.0; 4]),
        normal_load_n: PerWheel::from_array(p.static_loads_n()),
    }
}

/// Runs the experiment on a URDF read with the default options.
pub fn drive(
    robot: &Path,
    material: Material,
    input: DriveInput,
    duration_s: f64,
    eps_sgn_m_s: f64,
) -> Result<DriveReport, Failure> {
    drive_with(
        robot,
        &LoadOptions::default(),
        material,
        input,
        duration_s,
        eps_sgn_m_s,
    )
}

/// Runs the experiment on a URDF read with `opts` (mesh folders, radius override, locks).
pub fn drive_with(
    robot: &Path,
    opts: &LoadOptions,
    material: Material,
    input: DriveInput,
    duration_s: f64,
    eps_sgn_m_s: f64,
) -> Result<DriveReport, Failure> {
    let (_, vehicle) = skidlab_urdf::load_vehicle_with(robot, opts)?;
    drive_vehicle(&vehicle, material, input, duration_s, eps_sgn_m_s)
}

/// Runs the experiment on an already derived vehicle.
pub fn drive_vehicle(
    vehicle: &Vehicle,
    material: Material,
    input: DriveInput,
    duration_s: f64,
    eps_sgn_m_s: f64,
) -> Result<DriveReport, Failure> {
    drive_on_slope(
        vehicle,
        material,
        input,
        duration_s,
        eps_sgn_m_s,
        Slope::FLAT,
        &RapierOptions::default(),
    )
}

/// The quasi-steady isotropic-Coulomb state at the heading of `t` on `slope`, with the loads
/// rapier measures (the static ones where it has none) and the in-plane gravity as an external
/// force, added to `acc` like a sample of rapier.
fn add_coulomb_on_slope(
    acc: &mut Acc,
    p: &VehicleParams,
    material: &Material,
    slope: &Slope,
    wheels_rad_s: [f64; 4],
    t: &PlantTruth,
) {
    let [gx, gy] = slope.body_gravity_m_s2(t.theta_rad);
    let force = [p.m() * gx, p.m() * gy, 0.0];
    let loads = t.normal_load_n.unwrap_or(p.static_loads_n());
    let q = skidlab_models::coulomb::coulomb_steady_state_with_force(
        p,
        material.mu,
        material.f_r,
        loads,
        wheels_rad_s,
        force,
    );
    acc.add_state([q.vx_m_s, q.vy_m_s, q.omega_rad_s], q.slip, loads);
}

/// [`drive_vehicle`] on a ground plane tilted by `slope` (issue 17): rapier under the tilted
/// gravity, the planar model with the slope term and the load transfer (spec sec. 2b), and for
/// imposed wheel speeds the isotropic-Coulomb quasi-steady state at each sample's heading with
/// the in-plane gravity as an external force. The vehicle starts at the origin heading +x.
/// Rapier runs with `physics` (side coupling, solver iterations; the drive mode is the
/// input's).
pub fn drive_on_slope(
    vehicle: &Vehicle,
    material: Material,
    input: DriveInput,
    duration_s: f64,
    eps_sgn_m_s: f64,
    slope: Slope,
    physics: &RapierOptions,
) -> Result<DriveReport, Failure> {
    let sloped = slope.angle_rad != 0.0;
    let mode = match input {
        DriveInput::Torque(_) => DriveMode::Torque,
        DriveInput::WheelSpeed([l, r]) => DriveMode::WheelSpeed([l, r, l, r]),
    };
    let opts = RapierOptions {
        drive: mode,
        ..physics.clone()
    };
    let mut map = TerrainMap::uniform(material.clone());
    map.slope = slope;
    // A vehicle that does not settle is a runtime failure (exit 1), as in `run`; a plant that
    // cannot be built from its options is bad input.
    let mut plant = RapierPlant::from_vehicle(vehicle, map, PlanarPose::new(0.0, 0.0, 0.0), opts)
        .map_err(Failure::from)?;
    crate::build::warn_isotropic_wheels(&plant);
    let p = plant.vehicle().params;
    let terrain = TerrainParams::new(material.mu, material.f_r, eps_sgn_m_s)
        .map_err(|e| Failure::Input(format!("error: {e}")))?;
    let terrain = if sloped {
        let s = slope
            .with_com_height(vehicle.com_height_m())
            .map_err(|e| Failure::Input(format!("error: {e}")))?;
        terrain.with_slope(s)
    } else {
        terrain
    };
    let tau = match input {
        DriveInput::Torque([l, r]) => WheelTorques::new(l, r),
        DriveInput::WheelSpeed(_) => WheelTorques::default(),
    };
    let dt = 1e-3;
    let n = (duration_s / dt).round() as usize;
    let mut planar = PlanarPlant::new(
        PlanarModel { params: p, terrain },
        Integrator::Rk4 { h_s: 1e-4 },
        [0.0, 0.0, 0.0],
    );
    let (mut ar, mut ap, mut ac) = (Acc::default(), Acc::default(), Acc::default());
    for k in 0..n {
        plant
            .advance(&tau, dt)
            .map_err(|e| Failure::Runtime(format!("error: {}", e.headline())))?;
        if matches!(input, DriveInput::Torque(_)) {
            planar
                .advance(&tau, dt)
                .map_err(|e| Failure::Runtime(format!("error: {}", e.headline())))?;
        }
        if k >= 3 * n / 4 {
            let t = plant.truth();
            ar.add(&p, &t);
            ap.add(&p, &planar.truth());
            if let (true, DriveInput::WheelSpeed([l, r])) = (sloped, input) {
                add_coulomb_on_slope(&mut ac, &p, &material, &slope, [l, r, l, r], &t);
            }
        }
    }
    let rapier = ar.done();
    let (planar, coulomb) = match input {
        DriveInput::Torque(_) => (ap.done(), None),
        DriveInput::WheelSpeed([l, r]) if sloped => {
            // Past tan α = μ the in-plane gravity exceeds what friction can hold on the slope:
            // there is no steady state (the balance diverges), so none is reported.
            let holds = slope.angle_rad.tan() <= material.mu;
            let c = ac.done();
            (
                planar_wheel_speed_steady_state(&p, &terrain, l, r),
                holds.then_some(c),
            )
        }
        DriveInput::WheelSpeed([l, r]) => {
            let loads = [
                rapier.normal_load_n.front_left,
                rapier.normal_load_n.front_right,
                rapier.normal_load_n.rear_left,
                rapier.normal_load_n.rear_right,
            ];
            let c = skidlab_models::coulomb::coulomb_steady_state_with_rolling(
                &p,
                material.mu,
                material.f_r,
                loads,
                [l, r, l, r],
            );
            let coul = DriveAverages {
                v_x_m_s: c.vx_m_s,
                v_y_m_s: c.vy_m_s,
                omega_rad_s: c.omega_rad_s,
                x_icr_m: c.x_icr_m,
                slip: PerWheel::from_array(c.slip),
                normal_load_n: PerWheel::from_array(loads),
            };
            (
                planar_wheel_speed_steady_state(&p, &terrain, l, r),
                Some(coul),
            )
        }
    };
    Ok(DriveReport {
        robot: vehicle.source.clone(),
        terrain: material.name.clone(),
        mu: material.mu,
        f_r: material.f_r,
        input,
        duration_s,
        relative_difference: RelDiff {
            v_x_m_s: rel(rapier.v_x_m_s, planar.v_x_m_s),
            v_y_m_s: rel(rapier.v_y_m_s, planar.v_y_m_s),
            omega_rad_s: rel(rapier.omega_rad_s, planar.omega_rad_s),
            x_icr_m: rel(rapier.x_icr_m, planar.x_icr_m),
        },
        rapier,
        planar,
        coulomb,
        slope_deg: sloped.then(|| slope.angle_rad.to_degrees()),
        uphill_deg: sloped.then(|| slope.uphill_rad.to_degrees()),
    })
}

/// The readable table.
pub fn table(r: &DriveReport) -> String {
    use skidlab_core::num::rounded;
    let mut s = format!(
        "drive {} on {} (mu {}, f_r {}), input {}, {} s; averages over the last quarter\n",
        r.robot,
        r.terrain,
        rounded(r.mu, 6),
        rounded(r.f_r, 6),
        r.input,
        rounded(r.duration_s, 6)
    );
    if let (Some(a), Some(u)) = (r.slope_deg, r.uphill_deg) {
        s.push_str(&format!(
            "on a {}° slope rising towards {}° (from the start heading); the planar column {}\n",
            rounded(a, 6),
            rounded(u, 6),
            match r.input {
                DriveInput::Torque(_) => "is the planar model with the slope term (spec sec. 2b)",
                DriveInput::WheelSpeed(_) => {
                    "is its level steady state; coulomb is the quasi-steady state with the in-plane gravity at each sample's heading"
                }
            }
        ));
    }
    s.push_str(&format!(
        "{:<16} {:>12} {:>12} {:>10} {:>12}\n",
        "quantity", "rapier", "planar", "rel diff", "coulomb"
    ));
    let c = r.coulomb;
    let d = &r.relative_difference;
    let row = |name: &'static str, q: fn(&DriveAverages) -> f64, rel: f64| {
        (name, q(&r.rapier), q(&r.planar), rel, c.map(|c| q(&c)))
    };
    let rows = [
        row("v_x_m_s", |a| a.v_x_m_s, d.v_x_m_s),
        row("v_y_m_s", |a| a.v_y_m_s, d.v_y_m_s),
        row("omega_rad_s", |a| a.omega_rad_s, d.omega_rad_s),
        row("x_icr_m", |a| a.x_icr_m, d.x_icr_m),
    ];
    let mut ratios = false;
    for (name, a, b, d, cc) in rows {
        let cs = cc.map(|v| val_cell(v, 5)).unwrap_or_else(|| "-".into());
        let rel = rel_cell(a, b, d);
        ratios |= rel.ends_with('×');
        s.push_str(&format!(
            "{name:<16} {:>12} {:>12} {rel:>10} {cs:>12}\n",
            val_cell(a, 5),
            val_cell(b, 5)
        ));
    }
    let w = |p: &PerWheel| [p.front_left, p.front_right, p.rear_left, p.rear_right];
    for (i, lab) in ["FL", "FR", "RL", "RR"].iter().enumerate() {
        s.push_str(&format!(
            "slip {lab:<11} {:>12.4} {:>12.4} {:>10} {}\n",
            w(&r.rapier.slip)[i],
            w(&r.planar.slip)[i],
            "",
            c.map(|c| format!("{:>12.4}", w(&c.slip)[i]))
                .unwrap_or_default()
        ));
    }
    for (i, lab) in ["FL", "FR", "RL", "RR"].iter().enumerate() {
        s.push_str(&format!(
            "normal_load_n {lab:<2} {:>12.3} {:>12.3}\n",
            w(&r.rapier.normal_load_n)[i],
            w(&r.planar.normal_load_n)[i]
        ));
    }
    s.push_str("rel diff = (rapier - planar) / |planar|; n/a where planar is ~0");
    if ratios {
        s.push_str(
            "; N× = rapier / planar, shown where they differ by more than 1000 % (planar near 0)",
        );
    }
    s.push('\n');
    s
}
