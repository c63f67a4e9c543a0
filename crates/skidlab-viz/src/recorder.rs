//! The observer that records one plant × controller run.

use nalgebra::{UnitQuaternion, Vector3};
use rerun::{
    Arrows3D, LineStrips3D, Points3D, RecordingStream, Scalars, SeriesLines, TextLog, TimeColumn,
    Transform3D,
};
use skidlab_core::{PlantTruth, TerrainMap, WheelId};
use skidlab_sim::{Flow, Observer, RunOutcome, SampleRecord};
use skidlab_urdf::Vehicle;
use skidlab_urdf::urdf_rs;

use crate::VizError;
use crate::args::Recording;
use crate::colors::{rgba, run_color, with_alpha};
use crate::paths::{self, TIMELINE};
use crate::scene;
use crate::series::{SeriesBuffer, log_err};

/// Colours of per-wheel series (FL, FR, RL, RR).
const WHEEL_COLORS: [[u8; 4]; 4] = [
    [214, 39, 40, 255],
    [31, 119, 180, 255],
    [44, 160, 44, 255],
    [148, 103, 189, 255],
];
/// Colours of the six gains (k_x_pos, k_x_vel, k_x_acc, k_y_pos, k_y_vel, k_y_acc).
const GAIN_COLORS: [[u8; 4]; 6] = [
    [214, 39, 40, 255],
    [255, 127, 14, 255],
    [188, 189, 34, 255],
    [31, 119, 180, 255],
    [23, 190, 207, 255],
    [148, 103, 189, 255],
];
/// Simulation time between two points of the trail of D [s] (the last point is always the
/// newest D).
const TRAIL_EVERY_S: f64 = 0.1;
/// Names of the six gains, as in `timeseries.csv`.
const GAIN_NAMES: [&str; 6] = [
    "k_x_pos", "k_x_vel", "k_x_acc", "k_y_pos", "k_y_vel", "k_y_acc",
];

/// The chassis box drawn for a vehicle, in the `base_link` frame [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChassisBox {
    /// Full size (x, y, z) [m].
    pub size_m: [f64; 3],
    /// Centre in the `base_link` frame [m].
    pub center_in_base_m: [f64; 3],
}

impl ChassisBox {
    /// A box fitted between the wheels when the URDF's own box is not at hand: as long as the
    /// wheelbase plus 1.45 R, as wide as the gap between the wheels less 2.5 cm, 1.27 R high,
    /// its bottom 1 cm above the axles (this gives the P3-AT's 0.42 × 0.28 × 0.14 m).
    pub fn from_vehicle(v: &Vehicle) -> Self {
        let r = v.params.r();
        let xs = v.wheels.iter().map(|w| w.origin_in_base_m[0]);
        let (x_min, x_max) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let inner_y = v
            .wheels
            .iter()
            .map(|w| w.origin_in_base_m[1].abs() - 0.5 * w.width_m)
            .fold(f64::INFINITY, f64::min);
        let z_axle = v.wheels.iter().map(|w| w.origin_in_base_m[2]).sum::<f64>() / 4.0;
        let length = (x_max - x_min) + 1.45 * r;
        let width = (2.0 * inner_y - 0.025).max(0.5 * r);
        let height = 1.27 * r;
        Self {
            size_m: [length, width, height],
            center_in_base_m: [0.5 * (x_min + x_max), 0.0, z_axle + 0.01 + 0.5 * height],
        }
    }

    /// The first `<box>` of the link `link`'s collision geometry (else its visual geometry),
    /// with its origin; `None` if the link has no box.
    pub fn from_urdf(robot: &urdf_rs::Robot, link: &str) -> Option<Self> {
        let l = robot.links.iter().find(|l| l.name == link)?;
        let from = |g: &urdf_rs::Geometry, o: &urdf_rs::Pose| match g {
            urdf_rs::Geometry::Box { size } => Some(Self {
                size_m: [size[0], size[1], size[2]],
                center_in_base_m: [o.xyz[0], o.xyz[1], o.xyz[2]],
            }),
            _ => None,
        };
        l.collision
            .iter()
            .find_map(|c| from(&c.geometry, &c.origin))
            .or_else(|| l.visual.iter().find_map(|v| from(&v.geometry, &v.origin)))
    }
}

/// What a recorder needs to know about its run.
#[derive(Debug, Clone, Copy)]
pub struct RunInfo<'a> {
    /// Plant name (`rapier`, `planar`, `reduced`): the second segment of the entity paths.
    pub plant: &'a str,
    /// Controller name (`adaptive`, `state-feedback`).
    pub controller: &'a str,
    /// The vehicle (geometry, parameters).
    pub vehicle: &'a Vehicle,
    /// d0 [m]: offset of the output point D and the controller's ICR.
    pub d0_m: f64,
    /// The terrain map (drawn as the ground, coloured by μ).
    pub terrain: &'a TerrainMap,
    /// Samples of the reference ζ*(t) over the run [m] (drawn once, static).
    pub reference_xy_m: &'a [[f64; 2]],
}

/// Settings of a recorder; [`Default`] gives the documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecorderOptions {
    /// Simulation time between two recorded samples [s]; `None`: the recording's (0.02 s).
    pub record_every_s: Option<f64>,
    /// Simulation time between two sends of the buffered time series and the trail [s]
    /// (default 5 s; a connected viewer updates at this pace).
    pub flush_every_s: f64,
    /// Chassis box; `None`: [`ChassisBox::from_vehicle`].
    pub chassis: Option<ChassisBox>,
    /// Draw the vehicle as a wireframe ghost; `None`: ghost unless the plant is `rapier`.
    pub ghost: Option<bool>,
    /// v_min of the slip denominator [m/s] (spec sec. 8; default 0.05).
    pub slip_v_min_m_s: f64,
    /// Smallest |ω| for the ICR to be drawn and x_ICR plotted [rad/s] (default 0.05).
    pub icr_omega_min_rad_s: f64,
    /// Length of a force arrow per newton [m/N] (default 0.01).
    pub force_scale_m_per_n: f64,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            record_every_s: None,
            flush_every_s: 5.0,
            chassis: None,
            ghost: None,
            slip_v_min_m_s: 0.05,
            icr_omega_min_rad_s: 0.05,
            force_scale_m_per_n: 0.01,
        }
    }
}

/// Slots of one run's scalar series in its [`SeriesBuffer`].
#[derive(Debug)]
struct Slots {
    error: usize,
    x_icr: usize,
    icr_bounds: usize,
    slip: usize,
    loads: usize,
    static_loads: usize,
    torques: usize,
    gains: usize,
    est_pos: usize,
    est_vel: usize,
}

/// Logs D and the controller's assumed ICR (d0) beside the CoM, in the base_link frame.
fn log_markers(stream: &RecordingStream, run: &RunInfo<'_>) -> Result<(), VizError> {
    let com = run.vehicle.com_in_base_m;
    let path = format!("{}/markers", paths::vehicle(run.plant, run.controller));
    stream
        .log_static(
            path.as_str(),
            &Points3D::new([
                [(com[0] + run.d0_m) as f32, com[1] as f32, 0.0],
                [com[0] as f32, com[1] as f32, 0.0],
            ])
            .with_colors([rgba([200, 30, 200, 255]), rgba([20, 20, 20, 255])])
            .with_radii([0.012])
            .with_labels(["d0", "CoM"])
            .with_show_labels(false),
        )
        .map_err(|e| log_err(&path, e))
}

/// Logs the static styles of a run's 3D entities; their positions come as columns (see
/// `Frames`).
fn log_styles(stream: &RecordingStream, p: &str, c: &str) -> Result<(), VizError> {
    let color = run_color(p, c);
    let root = paths::run_root(p, c);
    let styles: [(String, &dyn rerun::AsComponents); 4] = [
        (
            format!("{root}/point_d"),
            &Points3D::update_fields()
                .with_colors([rgba(color)])
                .with_radii([0.02]),
        ),
        (
            format!("{root}/icr"),
            &Points3D::update_fields()
                .with_colors([rgba(color), rgba([20, 20, 20, 255])])
                .with_radii([0.03, 0.015])
                .with_labels(["ICR", "x_ICR"])
                .with_show_labels(false),
        ),
        (
            format!("{root}/velocity"),
            &Arrows3D::update_fields().with_colors([rgba([20, 20, 20, 255])]),
        ),
        (
            format!("{root}/trail"),
            &LineStrips3D::update_fields()
                .with_colors([rgba(color)])
                .with_radii([rerun::Radius::new_ui_points(1.0)]),
        ),
    ];
    for (path, a) in styles {
        stream
            .log_static(path.as_str(), a)
            .map_err(|e| log_err(&path, e))?;
    }
    Ok(())
}

impl Slots {
    /// Registers the scalar series of run (p, c) in `series`, each named `p/c <series>`.
    fn register(series: &mut SeriesBuffer, p: &str, c: &str) -> Self {
        let color = run_color(p, c);
        let run_name = format!("{p}/{c}");
        let names = |list: &[&str]| -> Vec<String> {
            list.iter().map(|n| format!("{run_name} {n}")).collect()
        };
        let wheel_names = names(&WheelId::ALL.map(|w| w.label()));
        let wheel_refs: Vec<&str> = wheel_names.iter().map(String::as_str).collect();
        let gain_names = names(&GAIN_NAMES);
        let gain_refs: Vec<&str> = gain_names.iter().map(String::as_str).collect();
        let tau_names = names(&["τ_L", "τ_R"]);
        let tau_refs: Vec<&str> = tau_names.iter().map(String::as_str).collect();
        let pos_names = names(&["x", "y"]);
        let pos_refs: Vec<&str> = pos_names.iter().map(String::as_str).collect();
        let xy_colors = [GAIN_COLORS[0], GAIN_COLORS[3]];
        let group = |g: &str| paths::run_group(p, c, g);
        Self {
            error: series.slot(
                paths::run_plot("tracking", "error", p, c),
                &[&run_name],
                &[color],
            ),
            x_icr: series.slot(
                paths::run_plot("icr", "x_icr", p, c),
                &[&run_name],
                &[color],
            ),
            icr_bounds: series.slot(
                paths::ICR_BOUNDS.into(),
                &["d0", "l_f", "−l_r"],
                &[[200, 30, 200, 255], [90, 90, 90, 255], [90, 90, 90, 255]],
            ),
            slip: series.slot(group("slip"), &wheel_refs, &WHEEL_COLORS),
            loads: series.slot(group("loads"), &wheel_refs, &WHEEL_COLORS),
            static_loads: series.slot(
                paths::STATIC_LOADS.into(),
                &["static N_front", "static N_rear"],
                &[[60, 60, 60, 255], [150, 150, 150, 255]],
            ),
            torques: series.slot(
                group("torques"),
                &tau_refs,
                &[color, with_alpha(color, 140)],
            ),
            gains: series.slot(group("gains"), &gain_refs, &GAIN_COLORS),
            est_pos: series.slot(
                format!("{}/position", group("estimator")),
                &pos_refs,
                &xy_colors,
            ),
            est_vel: series.slot(
                format!("{}/velocity", group("estimator")),
                &pos_refs,
                &xy_colors,
            ),
        }
    }
}

/// Buffered 3D columns of one run: one row per recorded sample, sent with the series.
#[derive(Debug, Default)]
struct Frames {
    t_s: Vec<f64>,
    base: Vec<[f32; 3]>,
    /// The chassis' rotation per frame, quaternion (x, y, z, w).
    quat: Vec<[f32; 4]>,
    d: Vec<[f32; 3]>,
    icr: Vec<[f32; 3]>,
    icr_len: Vec<usize>,
    vel_origin: Vec<[f32; 3]>,
    vel: Vec<[f32; 3]>,
    contact_origin: Vec<[f32; 3]>,
    contact_color: Vec<u32>,
    contact_len: Vec<usize>,
    normal: Vec<[f32; 3]>,
    friction: Vec<[f32; 3]>,
    has_normal: bool,
    has_friction: bool,
}

/// Sends one entity's columns (skipped when `lens` has no instance).
fn send(
    rec: &RecordingStream,
    path: &str,
    t_s: &[f64],
    cols: rerun::SerializationResult<impl Iterator<Item = rerun::SerializedComponentColumn>>,
) -> Result<(), VizError> {
    let cols = cols.map_err(|e| log_err(path, e))?;
    rec.send_columns(
        path,
        [TimeColumn::new_duration_secs(TIMELINE, t_s.iter().copied())],
        cols,
    )
    .map_err(|e| log_err(path, e))
}

/// A [`skidlab_sim::Observer`] that records one plant × controller run into a shared
/// [`Recording`] (entity paths in [`crate::paths`]). Logging errors never stop the run: the
/// first one is kept ([`RerunRecorder::error`]) and recording stops.
#[derive(Debug)]
pub struct RerunRecorder {
    rec: RecordingStream,
    plant: String,
    controller: String,
    vehicle: Vehicle,
    d0_m: f64,
    opts: RecorderOptions,
    every_s: f64,
    next_t_s: f64,
    next_flush_t_s: f64,
    base_z_m: f64,
    series: SeriesBuffer,
    slots: Slots,
    frames: Frames,
    trail: Vec<[f32; 3]>,
    trail_every_s: f64,
    next_trail_t_s: f64,
    last_d: Option<[f32; 3]>,
    ticks: u64,
    error: Option<VizError>,
}

impl RerunRecorder {
    /// A recorder with [`RecorderOptions::default`]. Logs the static scene (ground, terrain,
    /// reference, this run's vehicle geometry) at once.
    pub fn new(rec: &Recording, run: RunInfo<'_>) -> Result<Self, VizError> {
        Self::with_options(rec, run, RecorderOptions::default())
    }

    /// A recorder with explicit options.
    pub fn with_options(
        rec: &Recording,
        run: RunInfo<'_>,
        opts: RecorderOptions,
    ) -> Result<Self, VizError> {
        let stream = rec.stream().clone();
        let (p, c) = (run.plant, run.controller);
        let v = run.vehicle;
        scene::log_world(&stream, run.terrain, run.reference_xy_m)?;
        let chassis = opts.chassis.unwrap_or_else(|| ChassisBox::from_vehicle(v));
        let ghost = opts.ghost.unwrap_or(p != "rapier");
        scene::log_vehicle(&stream, p, c, v, &chassis, ghost)?;
        log_markers(&stream, &run)?;
        log_styles(&stream, p, c)?;
        let mut series = SeriesBuffer::default();
        let slots = Slots::register(&mut series, p, c);
        let z_axle = v.wheels.iter().map(|w| w.origin_in_base_m[2]).sum::<f64>() / 4.0;
        let every_s = opts.record_every_s.unwrap_or(rec.record_every_s()).max(0.0);
        Ok(Self {
            rec: stream,
            plant: p.to_string(),
            controller: c.to_string(),
            vehicle: v.clone(),
            d0_m: run.d0_m,
            opts,
            every_s,
            next_t_s: f64::NEG_INFINITY,
            next_flush_t_s: f64::NEG_INFINITY,
            base_z_m: v.params.r() - z_axle,
            series,
            slots,
            frames: Frames::default(),
            trail: Vec::new(),
            trail_every_s: TRAIL_EVERY_S.max(every_s),
            next_trail_t_s: f64::NEG_INFINITY,
            last_d: None,
            ticks: 0,
            error: None,
        })
    }

    /// Number of samples recorded so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The first logging error, if any (recording stopped there; the run went on).
    pub fn error(&self) -> Option<&VizError> {
        self.error.as_ref()
    }

    /// A handle for a validator to log validation quantities of this run.
    pub fn validation_logger(&self) -> ValidationLogger {
        ValidationLogger::new(
            &Recording::from_stream(self.rec.clone()),
            &self.plant,
            &self.controller,
        )
    }

    /// Sends the buffered series, the 3D columns and the trail.
    fn flush(&mut self, t_s: f64) -> Result<(), VizError> {
        self.series.flush(&self.rec)?;
        let f = std::mem::take(&mut self.frames);
        let (pl, ct) = (self.plant.as_str(), self.controller.as_str());
        let root = paths::run_root(pl, ct);
        if !f.t_s.is_empty() {
            let t = &f.t_s;
            let quats = f.quat.iter().map(|q| rerun::Quaternion::from_xyzw(*q));
            send(
                &self.rec,
                &paths::vehicle(pl, ct),
                t,
                Transform3D::new()
                    .with_many_translation(f.base)
                    .with_many_quaternion(quats)
                    .columns_of_unit_batches(),
            )?;
            send(
                &self.rec,
                &format!("{root}/point_d"),
                t,
                Points3D::new(f.d).columns_of_unit_batches(),
            )?;
            send(
                &self.rec,
                &format!("{root}/icr"),
                t,
                Points3D::new(f.icr).columns(f.icr_len),
            )?;
            send(
                &self.rec,
                &format!("{root}/velocity"),
                t,
                Arrows3D::from_vectors(f.vel)
                    .with_origins(f.vel_origin)
                    .columns_of_unit_batches(),
            )?;
            // The contact forces, normal then friction, at the contact points.
            for (on, name, vectors) in [
                (f.has_normal, "normal", f.normal),
                (f.has_friction, "friction", f.friction),
            ] {
                if on {
                    send(
                        &self.rec,
                        &format!("{root}/contact/{name}"),
                        t,
                        Arrows3D::from_vectors(vectors)
                            .with_origins(f.contact_origin.clone())
                            .with_colors(f.contact_color.clone())
                            .columns(f.contact_len.clone()),
                    )?;
                }
            }
        }
        let mut strip = self.trail.clone();
        if let Some(d) = self.last_d
            && strip.last() != Some(&d)
        {
            strip.push(d);
        }
        if strip.len() >= 2 {
            self.rec.set_duration_secs(TIMELINE, t_s);
            let path = format!("{root}/trail");
            self.rec
                .log(
                    path.as_str(),
                    &LineStrips3D::update_fields().with_strips([strip]),
                )
                .map_err(|e| log_err(&path, e))?;
        }
        Ok(())
    }

    /// Records one sample.
    fn record(&mut self, s: &SampleRecord<'_>) -> Result<(), VizError> {
        let t = s.t_s;
        let tr = s.truth;
        let p = &self.vehicle.params;
        let (sin, cos) = tr.theta_rad.sin_cos();
        let rot = |x: f64, y: f64| [cos * x - sin * y, sin * x + cos * y];
        let com = self.vehicle.com_in_base_m;
        let off = rot(com[0], com[1]);
        let level = [tr.x_m - off[0], tr.y_m - off[1], self.base_z_m];
        // On a physics plant the chassis is drawn on the plane of its wheels' contacts (its
        // roll, pitch and height on a shaped ground); the analytic plants stay level.
        let (base, quat) = on_contact_plane(tr, level);
        let z_com = f64::from(base[2]) + com[2];
        let d = tr.output_point(self.d0_m);
        let f = &mut self.frames;
        f.t_s.push(t);
        f.base.push(base);
        f.quat.push(quat);
        let d3 = [d[0] as f32, d[1] as f32, 0.01];
        f.d.push(d3);
        if t + 1e-9 >= self.next_trail_t_s {
            self.next_trail_t_s = t + self.trail_every_s;
            self.trail.push(d3);
        }
        self.last_d = Some(d3);

        let omega = tr.omega_rad_s;
        let x_icr = tr.x_icr_m(self.opts.icr_omega_min_rad_s);
        if let Some(x_icr) = x_icr {
            let y_icr = tr.vx_m_s / omega;
            let a = rot(x_icr, y_icr);
            let b = rot(x_icr, 0.0);
            f.icr
                .push([(tr.x_m + a[0]) as f32, (tr.y_m + a[1]) as f32, 0.01]);
            f.icr
                .push([(tr.x_m + b[0]) as f32, (tr.y_m + b[1]) as f32, z_com as f32]);
            f.icr_len.push(2);
        } else {
            f.icr_len.push(0);
        }
        let q = tr.q_dot();
        f.vel.push([q[0] as f32, q[1] as f32, 0.0]);
        f.vel_origin
            .push([tr.x_m as f32, tr.y_m as f32, (z_com + 0.1) as f32]);

        // Contact forces (physics plants only), at the wheels that touch the ground.
        let k = self.opts.force_scale_m_per_n;
        let cp = tr.contact_point_m.unwrap_or([[f64::NAN; 3]; 4]);
        let mut n_touch = 0;
        for i in 0..4 {
            if !cp[i].iter().all(|v| v.is_finite()) {
                continue;
            }
            n_touch += 1;
            f.contact_origin.push(cp[i].map(|v| v as f32));
            f.contact_color.push(rgba(WHEEL_COLORS[i]));
            let n = tr.normal_load_n.map_or(0.0, |n| n[i]);
            f.normal.push([0.0, 0.0, (k * n) as f32]);
            let w = tr
                .friction_force_n
                .map_or([0.0, 0.0], |fr| rot(fr[i][0], fr[i][1]));
            f.friction.push([(k * w[0]) as f32, (k * w[1]) as f32, 0.0]);
        }
        f.contact_len.push(n_touch);
        f.has_normal |= n_touch > 0 && tr.normal_load_n.is_some();
        f.has_friction |= n_touch > 0 && tr.friction_force_n.is_some();

        // Time series.
        let sl = &self.slots;
        let b = &mut self.series;
        let zr = s.reference.p_m;
        b.push(sl.error, t, &[(d[0] - zr[0]).hypot(d[1] - zr[1])]);
        if let Some(x) = x_icr {
            b.push(sl.x_icr, t, &[x]);
        }
        b.push(sl.icr_bounds, t, &[self.d0_m, p.l_f(), -p.l_r()]);
        if let Some(slip) = tr.wheel_slip(p, self.opts.slip_v_min_m_s) {
            b.push(sl.slip, t, &slip);
        }
        if let Some(n) = tr.normal_load_n {
            b.push(sl.loads, t, &n);
            let st = p.static_loads_n();
            b.push(sl.static_loads, t, &[st[0], st[2]]);
        }
        b.push(sl.torques, t, &[s.tau.tau_l_nm, s.tau.tau_r_nm]);
        let k = s.trace.k_gain;
        b.push(
            sl.gains,
            t,
            &[k[0][0], k[0][1], k[0][2], k[1][0], k[1][1], k[1][2]],
        );
        let dz = tr.output_velocity(self.d0_m);
        let zh = s.trace.zeta_hat_m;
        let zh1 = s.trace.zeta_d1_hat_m_s;
        b.push(sl.est_pos, t, &[zh[0] - d[0], zh[1] - d[1]]);
        b.push(sl.est_vel, t, &[zh1[0] - dz[0], zh1[1] - dz[1]]);
        Ok(())
    }
}

impl Observer for RerunRecorder {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        if self.error.is_some() || rec.t_s + 1e-9 < self.next_t_s {
            return Flow::Continue;
        }
        self.next_t_s = if self.next_t_s.is_finite() {
            self.next_t_s + self.every_s
        } else {
            rec.t_s + self.every_s
        };
        let mut r = self.record(rec);
        self.ticks += 1;
        if r.is_ok() && rec.t_s + 1e-9 >= self.next_flush_t_s {
            self.next_flush_t_s = rec.t_s + self.opts.flush_every_s;
            r = self.flush(rec.t_s);
        }
        if let Err(e) = r {
            self.error = Some(e);
        }
        Flow::Continue
    }

    fn on_finish(&mut self, outcome: &RunOutcome) {
        if self.error.is_some() {
            return;
        }
        let mut r = self.flush(outcome.t_end_s);
        if r.is_ok()
            && let Some(why) = outcome
                .error
                .as_ref()
                .map(|e| e.to_string())
                .or(outcome.stopped.clone())
        {
            self.rec.set_duration_secs(TIMELINE, outcome.t_end_s);
            let path = paths::VALIDATION_LOG;
            r = self
                .rec
                .log(
                    path,
                    &TextLog::new(format!(
                        "{}/{} stopped at t = {} s: {why}",
                        self.plant, self.controller, outcome.t_end_s
                    ))
                    .with_level(rerun::TextLogLevel::ERROR),
                )
                .map_err(|e| log_err(path, e));
        }
        if let Err(e) = r {
            self.error = Some(e);
        }
    }
}

/// The hook a validator calls to log validation quantities (‖f̂‖² against f⁺, x_ICR against
/// its interval, verdicts) of one run, under
/// `/plots/validation/{name}/{plant}/{controller}/{value,threshold,holds}`; a verdict change
/// also goes to the text log `/log/validation`. Logs directly (not buffered): call it at the
/// recording's pace (see [`ValidationLogger::due`]) or once per verdict.
#[derive(Debug, Clone)]
pub struct ValidationLogger {
    rec: RecordingStream,
    plant: String,
    controller: String,
    every_s: f64,
    last: Vec<(String, f64, bool)>,
    lanes: Vec<String>,
}

impl ValidationLogger {
    /// A logger for one run of a recording.
    pub fn new(rec: &Recording, plant: &str, controller: &str) -> Self {
        Self {
            rec: rec.stream().clone(),
            plant: plant.to_string(),
            controller: controller.to_string(),
            every_s: rec.record_every_s(),
            last: Vec::new(),
            lanes: Vec::new(),
        }
    }

    /// Names the series of `name` once (static), so that legends read `icr_at_d0` and
    /// `icr_at_d0 threshold` rather than the entity paths.
    fn name_series(&self, name: &str) -> Result<(), VizError> {
        for (series, label) in [
            ("value", name.to_string()),
            ("threshold", format!("{name} threshold")),
            ("holds", name.to_string()),
        ] {
            let path = paths::validation(name, &self.plant, &self.controller, series);
            self.rec
                .log_static(path.as_str(), &SeriesLines::new().with_names([label]))
                .map_err(|e| log_err(&path, e))?;
        }
        Ok(())
    }

    /// Logs the verdict of `name` in its own lane of the verdict chart
    /// (`/plots/verdicts/{plant}/{controller}/{name}`): `lane + 0.8` where it holds, `lane`
    /// where it is violated, so that every assumption's verdict over time is one step line
    /// that overlaps no other. The series is named `name` (static, on first use).
    pub fn log_verdict_lane(
        &mut self,
        t_s: f64,
        name: &str,
        lane: usize,
        holds: bool,
    ) -> Result<(), VizError> {
        let path = paths::verdict_lane(&self.plant, &self.controller, name);
        if !self.lanes.iter().any(|n| n == name) {
            self.lanes.push(name.to_string());
            self.rec
                .log_static(path.as_str(), &SeriesLines::new().with_names([name]))
                .map_err(|e| log_err(&path, e))?;
        }
        let v = lane as f64 + if holds { 0.8 } else { 0.0 };
        self.rec.set_duration_secs(TIMELINE, t_s);
        self.rec
            .log(path.as_str(), &Scalars::single(v))
            .map_err(|e| log_err(&path, e))
    }

    /// The verdict of `name` when it was last logged (none: never logged).
    pub fn last_holds(&self, name: &str) -> Option<bool> {
        self.last.iter().find(|(n, _, _)| n == name).map(|e| e.2)
    }

    /// True if `name` was not logged within the recording's decimation before `t_s`: a
    /// validator that evaluates every sample can skip the others.
    pub fn due(&self, t_s: f64, name: &str) -> bool {
        self.last
            .iter()
            .find(|(n, _, _)| n == name)
            .is_none_or(|(_, t, _)| t_s + 1e-9 >= t + self.every_s)
    }

    /// Draws a finished prediction of the analytic `model` (`planar` or `reduced`), restarted
    /// from the physics state at `t0_s`, as a short ghost path of the CoM at height 0.02 m
    /// under `/world/{plant}/{controller}/prediction/{model}`, logged at `t_s` (the time it
    /// reached its last horizon; the newest ghost replaces the previous one). At most 200
    /// points of `path_xy_m` are drawn.
    pub fn log_ghost(&self, t_s: f64, model: &str, path_xy_m: &[[f64; 2]]) -> Result<(), VizError> {
        if path_xy_m.len() < 2 {
            return Ok(());
        }
        let step = path_xy_m.len().div_ceil(200).max(1);
        let mut strip: Vec<[f32; 3]> = path_xy_m
            .iter()
            .step_by(step)
            .map(|p| [p[0] as f32, p[1] as f32, 0.02])
            .collect();
        if let Some(last) = path_xy_m.last() {
            strip.push([last[0] as f32, last[1] as f32, 0.02]);
        }
        let color = match model {
            "planar" => [255, 127, 14, 200],
            _ => [148, 103, 189, 200],
        };
        let path = paths::prediction(&self.plant, &self.controller, model);
        self.rec.set_duration_secs(TIMELINE, t_s);
        self.rec
            .log(
                path.as_str(),
                &LineStrips3D::new([strip])
                    .with_colors([rgba(color)])
                    .with_radii([rerun::Radius::new_ui_points(2.0)]),
            )
            .map_err(|e| log_err(&path, e))
    }

    /// Logs x_ICR of the planar model restarted from the physics state at `t_s` [s] on the ICR
    /// plot, beside the physics' own x_ICR and d0
    /// (`/plots/icr/x_icr_planar_prediction/{plant}/{controller}`); non-finite values are
    /// skipped.
    pub fn log_model_x_icr(&self, t_s: f64, x_icr_m: f64) -> Result<(), VizError> {
        if !x_icr_m.is_finite() {
            return Ok(());
        }
        let path = paths::run_plot(
            "icr",
            "x_icr_planar_prediction",
            &self.plant,
            &self.controller,
        );
        self.rec.set_duration_secs(TIMELINE, t_s);
        self.rec
            .log(path.as_str(), &Scalars::single(x_icr_m))
            .map_err(|e| log_err(&path, e))
    }

    /// Logs the ground under the wheels against gravity (the validator's flat-ground
    /// quantity, issue 17): slope, pitch along the heading and roll, in degrees, at
    /// `/plots/ground/{plant}/{controller}/{slope,pitch,roll}_deg`; nothing where they are not
    /// finite (the analytic plants, a wheel in the air).
    pub fn log_ground_tilt(
        &self,
        t_s: f64,
        slope_rad: f64,
        pitch_rad: f64,
        roll_rad: f64,
    ) -> Result<(), VizError> {
        if !(slope_rad.is_finite() && pitch_rad.is_finite() && roll_rad.is_finite()) {
            return Ok(());
        }
        self.rec.set_duration_secs(TIMELINE, t_s);
        let group = paths::run_group(&self.plant, &self.controller, "ground");
        for (name, v) in [
            ("slope_deg", slope_rad),
            ("pitch_deg", pitch_rad),
            ("roll_deg", roll_rad),
        ] {
            let path = format!("{group}/{name}");
            self.rec
                .log(path.as_str(), &Scalars::single(v.to_degrees()))
                .map_err(|e| log_err(&path, e))?;
        }
        Ok(())
    }

    /// Logs `value` and `threshold` (non-finite ones are skipped) and `holds` as 1/0 at
    /// `t_s` [s]; writes a text-log line when the verdict of `name` changes.
    pub fn log_validation(
        &mut self,
        t_s: f64,
        name: &str,
        value: f64,
        threshold: f64,
        holds: bool,
    ) -> Result<(), VizError> {
        self.rec.set_duration_secs(TIMELINE, t_s);
        for (series, v) in [
            ("value", value),
            ("threshold", threshold),
            ("holds", if holds { 1.0 } else { 0.0 }),
        ] {
            if !v.is_finite() {
                continue;
            }
            let path = paths::validation(name, &self.plant, &self.controller, series);
            self.rec
                .log(path.as_str(), &Scalars::single(v))
                .map_err(|e| log_err(&path, e))?;
        }
        if self.last.iter().all(|(n, _, _)| n != name) {
            self.name_series(name)?;
        }
        let changed = match self.last.iter_mut().find(|(n, _, _)| n == name) {
            Some(entry) => {
                let changed = entry.2 != holds;
                entry.1 = t_s;
                entry.2 = holds;
                changed
            }
            None => {
                self.last.push((name.to_string(), t_s, holds));
                !holds
            }
        };
        if changed {
            let (level, verdict) = if holds {
                (rerun::TextLogLevel::INFO, "holds again")
            } else {
                (rerun::TextLogLevel::WARN, "violated")
            };
            self.rec
                .log(
                    paths::VALIDATION_LOG,
                    &TextLog::new(format!(
                        "{}/{}: {name} {verdict} at t = {t_s:.3} s (value {value:.4e}, threshold {threshold:.4e})",
                        self.plant, self.controller
                    ))
                    .with_level(level),
                )
                .map_err(|e| log_err(paths::VALIDATION_LOG, e))?;
        }
        Ok(())
    }
}

/// The base_link pose of a sample drawn on the plane through the wheels' contact points: the
/// level pose `level` (yaw only, wheels on z = 0) tilted about the CoM's point on that plane so
/// that the chassis' up axis is the plane's normal and lifted to the plane's height there.
/// Without contacts (the analytic plants, a wheel in the air) the level pose.
fn on_contact_plane(tr: &PlantTruth, level: [f64; 3]) -> ([f32; 3], [f32; 4]) {
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), tr.theta_rad);
    let plane = tr.contact_plane_normal().and_then(|n| {
        let cp = tr.contact_point_m?;
        let touching: Vec<&[f64; 3]> = cp
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .collect();
        let k = touching.len() as f64;
        let mean = touching.iter().fold([0.0; 3], |a, p| {
            [a[0] + p[0] / k, a[1] + p[1] / k, a[2] + p[2] / k]
        });
        Some((n, mean))
    });
    let Some((n, mean)) = plane else {
        let q = yaw.into_inner().coords;
        return (
            level.map(|v| v as f32),
            [q[0], q[1], q[2], q[3]].map(|v| v as f32),
        );
    };
    // Height of the contact plane under the CoM.
    let h = mean[2] - (n[0] * (tr.x_m - mean[0]) + n[1] * (tr.y_m - mean[1])) / n[2];
    // The shortest rotation taking z to the plane's (upward) normal, after the yaw.
    let tilt = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::from(n))
        .unwrap_or_else(UnitQuaternion::identity);
    let r = tilt * Vector3::new(level[0] - tr.x_m, level[1] - tr.y_m, level[2]);
    let base = [tr.x_m + r[0], tr.y_m + r[1], h + r[2]];
    let q = (tilt * yaw).into_inner().coords;
    (
        base.map(|v| v as f32),
        [q[0], q[1], q[2], q[3]].map(|v| v as f32),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Level contacts leave the level pose; contacts on a plane rising 10° along +x tilt the
    /// chassis' up axis onto that plane's normal and keep the yaw about it.
    #[test]
    fn the_chassis_sits_on_its_contact_plane() {
        let level = [0.1, 0.0, 0.05];
        let mut tr = PlantTruth {
            theta_rad: 0.3,
            contact_point_m: Some([
                [0.13, 0.2, 0.0],
                [0.13, -0.2, 0.0],
                [-0.13, 0.2, 0.0],
                [-0.13, -0.2, 0.0],
            ]),
            ..PlantTruth::default()
        };
        let (base, q) = on_contact_plane(&tr, level);
        assert_eq!(base, level.map(|v| v as f32));
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
        let c = yaw.into_inner().coords;
        assert!((0..4).all(|k| (q[k] - c[k] as f32).abs() < 1e-6), "{q:?}");
        let a = 10f64.to_radians();
        tr.contact_point_m = tr
            .contact_point_m
            .map(|p| p.map(|[x, y, _]| [x, y, x * a.tan()]));
        let (_, q) = on_contact_plane(&tr, level);
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            f64::from(q[3]),
            f64::from(q[0]),
            f64::from(q[1]),
            f64::from(q[2]),
        ));
        let up = rot * Vector3::z();
        let n = Vector3::new(-a.sin(), 0.0, a.cos());
        assert!((up - n).norm() < 1e-6, "{up:?}");
    }
}
