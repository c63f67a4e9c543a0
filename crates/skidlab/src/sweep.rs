//! `skidlab sweep`: a grid over μ × reference speed, run in parallel (rayon), one CSV row per
//! case with every validation statistic and verdict and the final tracking error of each
//! controller. Deterministic shards (`--shard I/N`) for cluster array jobs, a merge step, and
//! resume: rows already in `DIR/sweep.csv` are kept and their cases skipped. The CSV is
//! rewritten atomically after every finished case, so an interrupted sweep keeps its rows.
//!
//! Resume and merge trust rows only from the same sweep: `DIR/sweep.meta.json` holds a
//! fingerprint (SHA-256) of everything that determines a row — the scenario's bytes, the
//! robot's bytes, the grid, the duration, the seed, the plant and controllers, and skidlab's
//! version. A folder of another sweep is refused (`--restart` discards its rows); shards of
//! different sweeps are not merged. The output folder is locked while a sweep writes it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use skidlab_core::{ControllerChoice, PlantKind};
use skidlab_scenario::Scenario;

use crate::error::Failure;
use crate::output::{OutputDir, PendingPath, write_atomic_for, write_json_for};
use crate::runner::run_single;
use crate::spec::{Overrides, RunSpec, resolve};
use crate::validate::validate;

/// Sweep rows by case index.
pub type Rows = BTreeMap<usize, Vec<String>>;

/// An inclusive range `A:B:STEP`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridRange {
    /// First value.
    pub a: f64,
    /// Last value (inclusive, up to rounding).
    pub b: f64,
    /// Step (> 0).
    pub step: f64,
}

impl GridRange {
    /// Parses `A:B:STEP` (or a single value `A`) for the option `flag`.
    pub fn parse(flag: &str, s: &str) -> Result<Self, Failure> {
        let bad = |why: &str| {
            Failure::Input(format!(
                "error: invalid value `{s}` for `{flag}`: {why} (expected A:B:STEP, e.g. 0.1:0.9:0.2)"
            ))
        };
        let parts: Vec<&str> = s.split(':').collect();
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| bad(&format!("`{t}` is not a number")))
        };
        let r = match parts.as_slice() {
            [a] => {
                let a = num(a)?;
                GridRange { a, b: a, step: 1.0 }
            }
            [a, b, st] => GridRange {
                a: num(a)?,
                b: num(b)?,
                step: num(st)?,
            },
            _ => return Err(bad("wrong number of fields")),
        };
        if !(r.a.is_finite() && r.b.is_finite() && r.step.is_finite()) {
            return Err(bad("values must be finite"));
        }
        if r.step <= 0.0 {
            return Err(bad("STEP must be > 0"));
        }
        if r.b < r.a {
            return Err(bad("B must be >= A"));
        }
        if (r.b - r.a) / r.step > 10_000.0 {
            return Err(bad("more than 10000 values"));
        }
        Ok(r)
    }

    /// The values a, a + step, ... ≤ b (computed as a + i step, never accumulated), rounded
    /// to 12 significant digits so that `0.1:0.5:0.1` gives 0.4, not 0.4000000000000001.
    pub fn values(&self) -> Vec<f64> {
        let n = ((self.b - self.a) / self.step + 1e-9).floor() as usize;
        (0..=n)
            .map(|i| round12(self.a + i as f64 * self.step))
            .collect()
    }
}

/// `v` rounded to 12 significant digits (floating-point noise of a + i step removed).
fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// `--shard I/N`: run the cases whose index ≡ I (mod N), I in 0..N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), Failure> {
    let bad = || {
        Failure::Input(format!(
            "error: invalid value `{s}` for `--shard`: expected I/N with 0 <= I < N (e.g. 0/4)"
        ))
    };
    let (i, n): (usize, usize) = crate::bounds::split_two(s, '/').ok_or_else(bad)?;
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// One grid case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Index in the full grid (μ major, the second axis minor).
    pub index: usize,
    /// μ.
    pub mu: f64,
    /// Reference speed [m/s]; `None` keeps the scenario's.
    pub speed_m_s: Option<f64>,
    /// Slope angle [deg] (`--slope`); `None` keeps the scenario's ground plane.
    pub slope_deg: Option<f64>,
    /// RMS height of the rough ground [m] (`--roughness`); `None` keeps the scenario's.
    pub rough_rms_m: Option<f64>,
}

/// The grid's second axis, beside μ: one of the reference speed, the slope angle or the
/// roughness (a validity map has two axes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// `--speed` [m/s], column `speed_m_s`.
    Speed,
    /// `--slope` [deg], column `slope_deg`.
    Slope,
    /// `--roughness` [m], column `rough_rms_m`.
    Roughness,
}

impl Axis {
    /// The CSV column of the axis (`speed_m_s` is always written; the others only when swept).
    pub fn column(self) -> &'static str {
        match self {
            Axis::Speed => "speed_m_s",
            Axis::Slope => "slope_deg",
            Axis::Roughness => "rough_rms_m",
        }
    }
}

/// The full grid: μ, then the second axis if any.
pub fn grid(mu: &GridRange, second: Option<(Axis, &GridRange)>) -> Vec<Case> {
    let values: Vec<Option<f64>> = match second {
        Some((_, r)) => r.values().into_iter().map(Some).collect(),
        None => vec![None],
    };
    let axis = second.map(|(a, _)| a);
    let mut out = Vec::new();
    for mu in mu.values() {
        for v in &values {
            let on = |a: Axis| if axis == Some(a) { *v } else { None };
            out.push(Case {
                index: out.len(),
                mu,
                speed_m_s: on(Axis::Speed),
                slope_deg: on(Axis::Slope),
                rough_rms_m: on(Axis::Roughness),
            });
        }
    }
    out
}

/// The geometry column of a grid (`slope_deg` or `rough_rms_m`), if it sweeps one.
pub fn geometry_axis(cases: &[Case]) -> Option<Axis> {
    let first = cases.first()?;
    if first.slope_deg.is_some() {
        Some(Axis::Slope)
    } else if first.rough_rms_m.is_some() {
        Some(Axis::Roughness)
    } else {
        None
    }
}

/// Names of the assumption columns, in CSV order: the validator's report order, with the
/// level planar model's predictions on a sloped ground (`sloped`) and the local-slope planar
/// model's on a shaped one (`shaped`).
pub fn assumption_names(sloped: bool, shaped: bool) -> Vec<String> {
    let mut v = skidlab_validate::assumption_names();
    if sloped {
        v.extend(skidlab_validate::level_prediction_names());
    }
    if shaped {
        v.extend(skidlab_validate::local_prediction_names());
    }
    v
}

/// The CSV header for a list of controllers, with the geometry column of the grid (if it
/// sweeps one) and the level model's predictions on a sloped ground.
pub fn header(
    controllers: &[ControllerChoice],
    geometry: Option<Axis>,
    sloped: bool,
    shaped: bool,
) -> Vec<String> {
    let mut h = vec!["case".to_string(), "mu".into(), "speed_m_s".into()];
    if let Some(a) = geometry {
        h.push(a.column().into());
    }
    h.extend(["validated_with".into(), "completed".into()]);
    for a in assumption_names(sloped, shaped) {
        for s in ["mean", "p95", "max", "verdict"] {
            h.push(format!("{a}_{s}"));
        }
    }
    h.push("f_plus_measured_n2".into());
    for c in controllers {
        h.push(format!("final_error_{c}_m"));
    }
    // Why a run stopped early (`at 15.9 s: tilt 60.1° > 60°`), empty when it completed: last,
    // so that the columns before keep their places.
    h.push("validated_stop_reason".into());
    for c in controllers {
        h.push(format!("stop_reason_{c}"));
    }
    h
}

/// The `*stop_reason*` cell of a run: when and why it stopped early, empty if it completed.
fn stop_cell(r: &crate::runner::RunRecord) -> String {
    if r.error.is_none() {
        return String::new();
    }
    let why = r.stop_why().unwrap_or("stopped");
    let first = why.lines().next().unwrap_or(why);
    format!("at {:.1} s: {first}", r.metrics.t_end_s)
}

/// What a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// Plant (normally `rapier`).
    pub plant: PlantKind,
    /// Controller whose run is validated.
    pub validate_with: ControllerChoice,
    /// Controllers whose final tracking error is reported.
    pub controllers: Vec<ControllerChoice>,
    /// Threads.
    pub jobs: usize,
    /// Shard (I, N).
    pub shard: Option<(usize, usize)>,
    /// Duration override [s].
    pub duration_s: Option<f64>,
    /// Discard rows of another sweep found in the output folder instead of refusing.
    pub restart: bool,
}

/// Name of the fingerprint file beside `sweep.csv`.
pub const META_FILE: &str = "sweep.meta.json";

/// What determines the rows of a sweep (`sweep.meta.json`): two folders with the same
/// `fingerprint` hold rows of the same sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepMeta {
    /// SHA-256 (hex) of every other field but the two paths.
    pub fingerprint: String,
    /// skidlab version.
    pub skidlab_version: String,
    /// Scenario file (for messages; its bytes are what counts).
    pub scenario: String,
    /// SHA-256 of the scenario's bytes.
    pub scenario_sha256: String,
    /// Robot URDF (for messages).
    pub robot: String,
    /// SHA-256 of the robot's URDF text (a xacro file's expansion).
    pub robot_sha256: String,
    /// Plant.
    pub plant: String,
    /// Controller of the validated run.
    pub validate_with: String,
    /// Controllers whose final error is reported.
    pub controllers: Vec<String>,
    /// Duration of every case [s].
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Number of grid cases.
    pub cases: usize,
    /// SHA-256 of the grid (each case's index, μ and speed, bit for bit).
    pub grid_sha256: String,
    /// The grid's μ range, for messages.
    pub mu_range: String,
    /// The grid's speed range, for messages (`scenario` if the scenario's).
    pub speed_range: String,
    /// The grid's slope range [deg], for messages (only in a sweep over `--slope`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope_range: Option<String>,
    /// The grid's roughness range [m], for messages (only in a sweep over `--roughness`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness_range: Option<String>,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn range_text(v: impl Iterator<Item = f64>) -> String {
    let v: Vec<f64> = v.collect();
    match (v.first(), v.last()) {
        (Some(a), Some(b)) if v.len() > 1 => format!(
            "{}..{} ({} values)",
            skidlab_core::num::short(*a),
            skidlab_core::num::short(*b),
            v.len()
        ),
        (Some(a), _) => skidlab_core::num::short(*a),
        _ => "none".into(),
    }
}

impl SweepMeta {
    /// The fingerprint of a sweep of `cases` of `scenario` (resolved as `base`) with `plan`.
    pub fn new(
        scenario: &Scenario,
        base: &RunSpec,
        cases: &[Case],
        plan: &SweepPlan,
    ) -> Result<Self, Failure> {
        let mut grid = Sha256::new();
        for c in cases {
            grid.update((c.index as u64).to_le_bytes());
            grid.update(c.mu.to_bits().to_le_bytes());
            grid.update(
                c.speed_m_s
                    .map(f64::to_bits)
                    .unwrap_or(u64::MAX)
                    .to_le_bytes(),
            );
            // The geometry axes only where swept, so that a μ × speed grid hashes as before.
            for (tag, v) in [(b'a', c.slope_deg), (b'r', c.rough_rms_m)] {
                if let Some(v) = v {
                    grid.update([tag]);
                    grid.update(v.to_bits().to_le_bytes());
                }
            }
        }
        let geometry = |f: fn(&Case) -> Option<f64>| {
            let mut v: Vec<f64> = cases.iter().filter_map(f).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            (!v.is_empty()).then(|| range_text(v.into_iter()))
        };
        let mut mus: Vec<f64> = cases.iter().map(|c| c.mu).collect();
        mus.dedup();
        let mut speeds: Vec<f64> = cases.iter().filter_map(|c| c.speed_m_s).collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        let mut m = SweepMeta {
            fingerprint: String::new(),
            skidlab_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: scenario.path.display().to_string(),
            scenario_sha256: sha256(scenario.source.as_bytes()),
            robot: base.robot_path.display().to_string(),
            // The text that was read: a xacro file's expansion changes with its arguments and
            // the files it includes; a plain URDF's is its bytes, as before.
            robot_sha256: sha256(base.urdf_text.as_bytes()),
            plant: plan.plant.name().to_string(),
            validate_with: plan.validate_with.name(),
            controllers: plan
                .controllers
                .iter()
                .map(ControllerChoice::name)
                .collect(),
            duration_s: plan.duration_s.unwrap_or(base.sim.duration_s),
            seed: base.seed,
            cases: cases.len(),
            grid_sha256: hex(&grid.finalize()),
            mu_range: range_text(mus.into_iter()),
            speed_range: if speeds.is_empty() {
                "scenario".into()
            } else {
                range_text(speeds.into_iter())
            },
            slope_range: geometry(|c| c.slope_deg),
            roughness_range: geometry(|c| c.rough_rms_m),
        };
        m.fingerprint = m.compute_fingerprint();
        Ok(m)
    }

    fn compute_fingerprint(&self) -> String {
        let key = serde_json::json!({
            "skidlab_version": self.skidlab_version,
            "scenario_sha256": self.scenario_sha256,
            "robot_sha256": self.robot_sha256,
            "plant": self.plant,
            "validate_with": self.validate_with,
            "controllers": self.controllers,
            "duration_s_bits": self.duration_s.to_bits(),
            "seed": self.seed,
            "cases": self.cases,
            "grid_sha256": self.grid_sha256,
        });
        sha256(key.to_string().as_bytes())
    }

    /// What differs between two sweeps, in words (`μ grid 0.1..0.9 (5 values) vs 0.5`).
    pub fn differences(&self, other: &SweepMeta) -> Vec<String> {
        let n = skidlab_core::num::short;
        let mut d = Vec::new();
        let pairs = [
            (
                "skidlab version",
                self.skidlab_version.clone(),
                other.skidlab_version.clone(),
            ),
            ("plant", self.plant.clone(), other.plant.clone()),
            (
                "validated with",
                self.validate_with.clone(),
                other.validate_with.clone(),
            ),
            (
                "controllers",
                self.controllers.join(","),
                other.controllers.join(","),
            ),
            (
                "duration",
                format!("{} s", n(self.duration_s)),
                format!("{} s", n(other.duration_s)),
            ),
            ("seed", self.seed.to_string(), other.seed.to_string()),
        ];
        for (what, a, b) in pairs {
            if a != b {
                d.push(format!("{what} {a} vs {b}"));
            }
        }
        if self.scenario_sha256 != other.scenario_sha256 {
            d.push(format!(
                "scenario `{}` vs `{}` (other bytes)",
                self.scenario, other.scenario
            ));
        }
        if self.robot_sha256 != other.robot_sha256 {
            d.push(format!(
                "robot `{}` vs `{}` (other bytes)",
                self.robot, other.robot
            ));
        }
        if self.grid_sha256 != other.grid_sha256 {
            let geometry = |m: &SweepMeta| match (&m.slope_range, &m.roughness_range) {
                (Some(a), _) => format!(" × slope {a}°"),
                (None, Some(r)) => format!(" × roughness {r} m"),
                (None, None) => String::new(),
            };
            d.push(format!(
                "grid μ {} × speed {}{} ({} cases) vs μ {} × speed {}{} ({} cases)",
                self.mu_range,
                self.speed_range,
                geometry(self),
                self.cases,
                other.mu_range,
                other.speed_range,
                geometry(other),
                other.cases
            ));
        }
        if d.is_empty() && self.fingerprint != other.fingerprint {
            d.push("fingerprint".into());
        }
        d
    }
}

/// Reads `DIR/sweep.meta.json`; `Ok(None)` if there is none.
pub fn read_meta(dir: &Path) -> Result<Option<SweepMeta>, Failure> {
    let p = dir.join(META_FILE);
    if !p.exists() {
        return Ok(None);
    }
    let bytes = skidlab_core::io::read_input(&p, skidlab_core::io::MAX_INPUT_BYTES)
        .map_err(|e| Failure::Input(format!("error: cannot read `{}`: {e}", p.display())))?;
    let m: SweepMeta = serde_json::from_slice(&bytes)
        .map_err(|e| Failure::Input(format!("error: `{}`: {e}", p.display())))?;
    if m.fingerprint != m.compute_fingerprint() {
        return Err(Failure::Input(format!(
            "error: `{}` was edited: its fingerprint does not match its fields",
            p.display()
        )));
    }
    Ok(Some(m))
}

/// Draws `validity.png` from a sweep CSV, through a temporary file renamed into place.
pub fn write_validity_map(csv: &Path, png: &Path) -> Result<PathBuf, Failure> {
    let pending = PendingPath::new_for("--out", png)?;
    skidlab_report::write_validity_map(csv, pending.path())
        .map_err(|e| Failure::Runtime(format!("error: cannot draw the validity map: {e}")))?;
    pending.commit()
}

/// True if the sweep's ground is sloped somewhere (the scenario's `[terrain.slope]` or a sweep
/// over `--slope`): its rows then carry the level planar model's predictions too.
pub fn is_sloped(base: &RunSpec, cases: &[Case]) -> bool {
    base.terrain_map.slope.angle_rad != 0.0 || geometry_axis(cases) == Some(Axis::Slope)
}

/// Runs one case: its validated run and each controller's, one CSV row with the assumption
/// columns `names`.
fn run_case(
    scenario: &Scenario,
    base: &RunSpec,
    plan: &SweepPlan,
    c: &Case,
    names: &[String],
) -> Result<Vec<String>, Failure> {
    let ov = Overrides {
        robot: Some(base.robot_path.clone()),
        mu: Some(c.mu),
        duration_s: plan.duration_s,
        seed: Some(base.seed),
        mu_belief_scale: None,
        speed_m_s: c.speed_m_s,
        slope_deg: c.slope_deg,
        rough_rms_m: c.rough_rms_m,
        vehicle: Some(base.loaded_vehicle()),
        ..Default::default()
    };
    let setup = resolve(scenario, &ov)?;
    let v = validate(&setup, plan.plant, &plan.validate_with)?;
    let mut row = vec![
        c.index.to_string(),
        format!("{}", c.mu),
        // The grid's value where speed is swept (the reference's speed recomputed as ρ Ω
        // carried float noise: 0.20000000000000004); the scenario's own otherwise.
        format!("{}", c.speed_m_s.unwrap_or(v.speed_m_s)),
    ];
    row.extend(c.slope_deg.or(c.rough_rms_m).map(|g| format!("{g}")));
    row.extend([
        plan.validate_with.name(),
        v.run.metrics.completed.to_string(),
    ]);
    for name in names {
        match v.validation.get(name) {
            Some(a) => {
                row.push(format!("{}", a.mean));
                row.push(format!("{}", a.p95));
                row.push(format!("{}", a.max));
                row.push(a.verdict.as_str().to_string());
            }
            None => row.extend(["NaN", "NaN", "NaN", "not-evaluated"].map(String::from)),
        }
    }
    row.push(format!("{}", v.validation.f_plus_measured_n2));
    let mut reasons = vec![stop_cell(&v.run)];
    for ctl in &plan.controllers {
        let own;
        let r = if *ctl == plan.validate_with {
            &v.run
        } else {
            let mut plant = setup.make_plant(plan.plant)?;
            own = run_single(&setup, plan.plant, plant.as_mut(), ctl, &mut [])?;
            &own
        };
        // A run that stopped early (diverged) has no final error: NaN.
        let err = if r.error.is_some() {
            f64::NAN
        } else {
            r.metrics.final_error_m
        };
        row.push(format!("{err}"));
        reasons.push(stop_cell(r));
    }
    row.extend(reasons);
    Ok(row)
}

fn encode(header: &[String], rows: &Rows) -> Result<Vec<u8>, Failure> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)
        .map_err(|e| Failure::Runtime(e.to_string()))?;
    for r in rows.values() {
        w.write_record(r)
            .map_err(|e| Failure::Runtime(e.to_string()))?;
    }
    w.into_inner().map_err(|e| Failure::Runtime(e.to_string()))
}

/// Largest `sweep.csv` read back [bytes].
pub const MAX_CSV_BYTES: u64 = 256 * 1024 * 1024;

/// Reads a sweep CSV: its header and rows by case index. Rows with the wrong field count
/// (none are written, but a file edited by hand might have them) are dropped.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Rows), Failure> {
    let bytes = skidlab_core::io::read_input(path, MAX_CSV_BYTES)
        .map_err(|e| Failure::Input(format!("error: cannot read `{}`: {e}", path.display())))?;
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(bytes.as_slice());
    let header: Vec<String> = r
        .headers()
        .map_err(|e| Failure::Input(format!("error: `{}`: {e}", path.display())))?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = BTreeMap::new();
    for rec in r.records().flatten() {
        if rec.len() != header.len() {
            continue;
        }
        if let Ok(i) = rec[0].parse::<usize>() {
            rows.insert(i, rec.iter().map(String::from).collect());
        }
    }
    Ok((header, rows))
}

/// Runs the sweep (or this shard of it) into `out/sweep.csv`, resuming from rows already there.
/// Returns the path and the number of cases run now (fewer than asked when a signal stopped
/// the sweep); [`sweep_counted`] says more.
pub fn sweep(
    scenario: &Scenario,
    base: &RunSpec,
    cases: &[Case],
    plan: &SweepPlan,
    out: &Path,
) -> Result<(PathBuf, usize), Failure> {
    sweep_counted(scenario, base, cases, plan, out).map(|c| (c.path, c.ran))
}

/// What a sweep did: see [`sweep_counted`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCounts {
    /// `sweep.csv`.
    pub path: PathBuf,
    /// Cases of this sweep (or shard).
    pub cases: usize,
    /// Cases found done in the folder (a resumed sweep).
    pub already_done: usize,
    /// Cases run now.
    pub ran: usize,
    /// One human line per run that stopped early, over every case of the file
    /// ([`stopped_lines`]).
    pub stopped: Vec<String>,
}

impl SweepCounts {
    /// Cases neither done before nor now (a signal stopped the sweep).
    pub fn left(&self) -> usize {
        self.cases.saturating_sub(self.already_done + self.ran)
    }
}

/// [`sweep`], returning how many cases were done before, run now and left.
pub fn sweep_counted(
    scenario: &Scenario,
    base: &RunSpec,
    cases: &[Case],
    plan: &SweepPlan,
    out: &Path,
) -> Result<SweepCounts, Failure> {
    let sloped = is_sloped(base, cases);
    let shaped = !base.terrain_map.ground.is_plane();
    let header = header(&plan.controllers, geometry_axis(cases), sloped, shaped);
    let names = assumption_names(sloped, shaped);
    let dir = OutputDir::acquire("--out", out)?;
    let path = dir.join("sweep.csv");
    let meta = SweepMeta::new(scenario, base, cases, plan)?;
    let done = resume_rows(&dir, &path, &header, &meta, plan.restart)?;
    let todo: Vec<Case> = cases
        .iter()
        .filter(|c| plan.shard.is_none_or(|(i, n)| c.index % n == i))
        .filter(|c| !done.contains_key(&c.index))
        .copied()
        .collect();
    let n_todo = todo.len();
    let in_shard = cases
        .iter()
        .filter(|c| plan.shard.is_none_or(|(i, n)| c.index % n == i))
        .count();
    let bar = crate::progress::Progress::new("sweep", "cases", n_todo as u64);
    let ran = std::sync::atomic::AtomicUsize::new(0);
    let state = Mutex::new(done);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(plan.jobs.max(1))
        .build()
        .map_err(|e| Failure::Runtime(format!("error: cannot start {} threads: {e}", plan.jobs)))?;
    let results: Vec<Result<(), Failure>> = pool.install(|| {
        todo.par_iter()
            .map(|c| {
                if crate::runner::interrupted() {
                    return Ok(());
                }
                let row = run_case(scenario, base, plan, c, &names)?;
                if crate::runner::interrupted() {
                    // Its runs may have stopped at the signal: not a finished case, and not
                    // one a resumed sweep may keep.
                    return Ok(());
                }
                let mut rows = state
                    .lock()
                    .map_err(|_| Failure::Runtime("sweep state poisoned".into()))?;
                rows.insert(c.index, row);
                let bytes = encode(&header, &rows)?;
                write_atomic_for("--out", &path, &bytes)?;
                ran.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                bar.inc();
                Ok(())
            })
            .collect()
    });
    bar.finish();
    if let Some(Err(e)) = results.into_iter().find(|r| r.is_err()) {
        return Err(e);
    }
    // Also write the file when nothing was left to run (a resumed, finished sweep).
    let rows = state
        .into_inner()
        .map_err(|_| Failure::Runtime("sweep state poisoned".into()))?;
    write_atomic_for("--out", &path, &encode(&header, &rows)?)?;
    Ok(SweepCounts {
        path,
        cases: in_shard,
        already_done: in_shard - n_todo,
        ran: ran.into_inner(),
        stopped: stopped_lines(&header, &rows),
    })
}

/// One human line per run of a case that stopped early: the validated run (`completed` is
/// `false`) and each controller whose final error is NaN, read off the rows themselves, so that
/// a resumed sweep reports the same as the sweep that ran them.
pub fn stopped_lines(header: &[String], rows: &Rows) -> Vec<String> {
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(mu), Some(speed), Some(done), Some(with)) = (
        col("mu"),
        col("speed_m_s"),
        col("completed"),
        col("validated_with"),
    ) else {
        return Vec::new();
    };
    let finals: Vec<(usize, &str)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| {
            h.strip_prefix("final_error_")
                .and_then(|c| c.strip_suffix("_m"))
                .map(|c| (i, c))
        })
        .collect();
    let geometry = [
        ("slope_deg", "slope", "°"),
        ("rough_rms_m", "roughness", " m"),
    ]
    .into_iter()
    .find_map(|(c, what, unit)| col(c).map(|i| (i, what, unit)));
    let mut out = Vec::new();
    for (case, r) in rows {
        let get = |i: usize| r.get(i).map_or("", String::as_str);
        // Numbers for people: rounded (the CSV keeps them whole).
        let num = |i: usize| {
            get(i)
                .parse::<f64>()
                .map_or_else(|_| get(i).to_string(), |v| skidlab_core::num::rounded(v, 6))
        };
        let at = match geometry {
            Some((i, what, unit)) => format!(", {what} {}{unit}", num(i)),
            None => String::new(),
        };
        let what = format!(
            "case {case} (μ = {}, speed {} m/s{at})",
            num(mu),
            num(speed)
        );
        let validated = get(with);
        // `: at T s: why` where the row keeps the reason (rows of before it was kept: none).
        let why = |name: &str| match col(name).map(get) {
            Some(r) if !r.is_empty() => format!(" {r}"),
            _ => String::new(),
        };
        if get(done) == "false" {
            out.push(format!(
                "{what}: the validated run ({validated}) stopped early{}",
                why("validated_stop_reason")
            ));
        }
        for &(i, c) in &finals {
            if get(i) == "NaN" && !(c == validated && get(done) == "false") {
                out.push(format!(
                    "{what}: {c} stopped early{}",
                    why(&format!("stop_reason_{c}"))
                ));
            }
        }
    }
    out
}

/// The rows of `sweep.csv` a sweep with fingerprint `meta` may keep; refuses rows of another
/// sweep unless `restart`. Leaves the folder with `meta` and a CSV of only those rows, in an
/// order that an interruption cannot turn into trusted rows of another sweep.
fn resume_rows(
    dir: &OutputDir,
    path: &Path,
    header: &[String],
    meta: &SweepMeta,
    restart: bool,
) -> Result<Rows, Failure> {
    let old = read_meta(dir.path())?;
    let has_csv = path.exists();
    let same = old
        .as_ref()
        .is_some_and(|m| m.fingerprint == meta.fingerprint);
    if has_csv && !same && !restart {
        let why = match &old {
            Some(m) => format!(
                "it holds rows of another sweep ({})",
                m.differences(meta).join("; ")
            ),
            None => format!("it has no {META_FILE} (made by an older skidlab, or by hand)"),
        };
        return Err(Failure::Input(format!(
            "error: cannot resume from `{}`: {why}; pass --restart to discard its rows, or use another --out",
            path.display()
        )));
    }
    let mut rows = Rows::new();
    if has_csv && same {
        let (h, r) = read_csv(path)?;
        if h != header {
            return Err(Failure::Input(format!(
                "error: `{}` has other columns than this sweep's; pass --restart to discard its rows, or use another --out",
                path.display()
            )));
        }
        rows = r.into_iter().filter(|(i, _)| *i < meta.cases).collect();
    }
    if !same {
        // First the rows go (header only), then the new fingerprint is written.
        write_atomic_for("--out", path, &encode(header, &Rows::new())?)?;
        write_json_for("--out", &dir.join(META_FILE), meta)?;
    }
    Ok(rows)
}

/// Joins the `sweep.csv` of several shard folders into `out/sweep.csv`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(PathBuf, usize), Failure> {
    let mut header: Option<Vec<String>> = None;
    let mut first: Option<(PathBuf, SweepMeta)> = None;
    let mut all = BTreeMap::new();
    for d in dirs {
        let m = read_meta(d)?.ok_or_else(|| {
            Failure::Input(format!(
                "error: cannot merge `{}`: it has no {META_FILE} (not a sweep folder, or made by an older skidlab)",
                d.display()
            ))
        })?;
        if let Some((d0, m0)) = &first
            && m0.fingerprint != m.fingerprint
        {
            return Err(Failure::Input(format!(
                "error: cannot merge `{}` with `{}`: they are shards of different sweeps ({})",
                d.display(),
                d0.display(),
                m0.differences(&m).join("; ")
            )));
        }
        if first.is_none() {
            first = Some((d.clone(), m));
        }
        let p = d.join("sweep.csv");
        let (h, rows) = read_csv(&p)?;
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => {
                return Err(Failure::Input(format!(
                    "error: `{}` has other columns than the first shard",
                    p.display()
                )));
            }
            _ => {}
        }
        all.extend(rows);
    }
    let header = header
        .ok_or_else(|| Failure::Input("error: `--merge` needs at least one folder".into()))?;
    let dir = OutputDir::acquire("--out", out)?;
    let path = dir.join("sweep.csv");
    if let Some((_, m)) = &first {
        // The rows first, then the fingerprint (see `resume_rows`).
        write_atomic_for("--out", &path, &encode(&header, &Rows::new())?)?;
        write_json_for("--out", &dir.join(META_FILE), m)?;
    }
    write_atomic_for("--out", &path, &encode(&header, &all)?)?;
    Ok((path, all.len()))
}
