//! `skidlab sweep`: a grid over μ × reference speed, run in parallel (rayon), one CSV row per
//! case with every validation statistic and verdict and the final tracking error of each
//! controller. Deterministic shards (`--shard I/N`) for cluster array jobs, a merge step, and
//! resume: rows already in `DIR/sweep.csv` are kept and their cases skipped. The CSV is
//! rewritten atomically after every finished case, so an interrupted sweep keeps its rows.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use skidlab_validate::HORIZONS_S;

use crate::error::Failure;
use crate::output::write_atomic;
use crate::runner::run_single;
use crate::setup::{Overrides, Setup};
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

    /// The values a, a + step, ... ≤ b (computed as a + i step, never accumulated).
    pub fn values(&self) -> Vec<f64> {
        let n = ((self.b - self.a) / self.step + 1e-9).floor() as usize;
        (0..=n).map(|i| self.a + i as f64 * self.step).collect()
    }
}

/// `--shard I/N`: run the cases whose index ≡ I (mod N), I in 0..N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), Failure> {
    let bad = || {
        Failure::Input(format!(
            "error: invalid value `{s}` for `--shard`: expected I/N with 0 <= I < N (e.g. 0/4)"
        ))
    };
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let i: usize = i.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// One grid case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Index in the full grid (μ major, speed minor).
    pub index: usize,
    /// μ.
    pub mu: f64,
    /// Reference speed [m/s]; `None` keeps the scenario's.
    pub speed_m_s: Option<f64>,
}

/// The full grid.
pub fn grid(mu: &GridRange, speed: Option<&GridRange>) -> Vec<Case> {
    let speeds: Vec<Option<f64>> = match speed {
        Some(r) => r.values().into_iter().map(Some).collect(),
        None => vec![None],
    };
    let mut out = Vec::new();
    for mu in mu.values() {
        for s in &speeds {
            out.push(Case {
                index: out.len(),
                mu,
                speed_m_s: *s,
            });
        }
    }
    out
}

/// Names of the assumption columns, in CSV order.
pub fn assumption_names() -> Vec<String> {
    let mut v: Vec<String> = [
        "icr_admissible",
        "icr_at_d0",
        "no_longitudinal_slip",
        "static_loads",
        "bounded_residual",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for m in ["planar", "reduced"] {
        for h in HORIZONS_S {
            v.push(format!("prediction_{m}_{h}s"));
        }
    }
    v
}

/// The CSV header for a list of controllers.
pub fn header(controllers: &[String]) -> Vec<String> {
    let mut h = vec![
        "case".to_string(),
        "mu".into(),
        "speed_m_s".into(),
        "validated_with".into(),
        "completed".into(),
    ];
    for a in assumption_names() {
        for s in ["mean", "p95", "max", "verdict"] {
            h.push(format!("{a}_{s}"));
        }
    }
    h.push("f_plus_measured_n2".into());
    for c in controllers {
        h.push(format!("final_error_{c}_m"));
    }
    h
}

/// What a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// Plant (normally `rapier`).
    pub plant: String,
    /// Controller whose run is validated.
    pub validate_with: String,
    /// Controllers whose final tracking error is reported.
    pub controllers: Vec<String>,
    /// Threads.
    pub jobs: usize,
    /// Shard (I, N).
    pub shard: Option<(usize, usize)>,
    /// Duration override [s].
    pub duration_s: Option<f64>,
}

fn run_case(base: &Setup, plan: &SweepPlan, c: &Case) -> Result<Vec<String>, Failure> {
    let ov = Overrides {
        robot: Some(base.robot_path.clone()),
        mu: Some(c.mu),
        duration_s: plan.duration_s,
        seed: Some(base.seed),
        mu_belief_scale: None,
        speed_m_s: c.speed_m_s,
        terrain: None,
        ..Overrides::default()
    };
    let setup = Setup::from_scenario(base.scenario.clone(), &ov)?;
    let v = validate(&setup, &plan.plant, &plan.validate_with)?;
    let mut row = vec![
        c.index.to_string(),
        format!("{}", c.mu),
        format!("{}", v.speed_m_s),
        plan.validate_with.clone(),
        v.run.metrics.completed.to_string(),
    ];
    for name in assumption_names() {
        match v.validation.get(&name) {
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
    for ctl in &plan.controllers {
        // A run that stopped early (diverged) has no final error: NaN.
        let err = if *ctl == plan.validate_with {
            if v.run.error.is_some() {
                f64::NAN
            } else {
                v.run.metrics.final_error_m
            }
        } else {
            let mut plant = setup.make_plant(&plan.plant)?;
            let r = run_single(&setup, &plan.plant, plant.as_mut(), ctl, &mut [])?;
            if r.error.is_some() {
                f64::NAN
            } else {
                r.metrics.final_error_m
            }
        };
        row.push(format!("{err}"));
    }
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

/// Reads a sweep CSV: its header and rows by case index. Rows with the wrong field count
/// (none are written, but a file edited by hand might have them) are dropped.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Rows), Failure> {
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(|e| Failure::Input(format!("error: cannot read `{}`: {e}", path.display())))?;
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
/// Returns the path and the number of cases run now.
pub fn sweep(
    base: &Setup,
    cases: &[Case],
    plan: &SweepPlan,
    out: &Path,
) -> Result<(PathBuf, usize), Failure> {
    let header = header(&plan.controllers);
    let path = out.join("sweep.csv");
    let mut done = BTreeMap::new();
    if path.exists() {
        let (h, rows) = read_csv(&path)?;
        if h != header {
            return Err(Failure::Input(format!(
                "error: `{}` exists with other columns (another scenario or controller list); use another --out",
                path.display()
            )));
        }
        done = rows;
    }
    let todo: Vec<Case> = cases
        .iter()
        .filter(|c| plan.shard.is_none_or(|(i, n)| c.index % n == i))
        .filter(|c| !done.contains_key(&c.index))
        .copied()
        .collect();
    let n_todo = todo.len();
    let bar = ProgressBar::new(n_todo as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cases, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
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
                let row = run_case(base, plan, c)?;
                let mut rows = state
                    .lock()
                    .map_err(|_| Failure::Runtime("sweep state poisoned".into()))?;
                rows.insert(c.index, row);
                let bytes = encode(&header, &rows)?;
                write_atomic(&path, &bytes)?;
                bar.inc(1);
                Ok(())
            })
            .collect()
    });
    bar.finish_and_clear();
    if let Some(Err(e)) = results.into_iter().find(|r| r.is_err()) {
        return Err(e);
    }
    // Also write the file when nothing was left to run (a resumed, finished sweep).
    let rows = state
        .into_inner()
        .map_err(|_| Failure::Runtime("sweep state poisoned".into()))?;
    write_atomic(&path, &encode(&header, &rows)?)?;
    Ok((path, n_todo))
}

/// Joins the `sweep.csv` of several shard folders into `out/sweep.csv`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(PathBuf, usize), Failure> {
    let mut header: Option<Vec<String>> = None;
    let mut all = BTreeMap::new();
    for d in dirs {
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
    let path = out.join("sweep.csv");
    write_atomic(&path, &encode(&header, &all)?)?;
    Ok((path, all.len()))
}
