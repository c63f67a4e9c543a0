//! `skidlab compare`: every controller × plant × terrain preset × robot on one scenario, with the
//! controller's μ belief nominal, 20 % low and 20 % high; a Markdown table (issue 9 item 3).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use crate::error::Failure;
use crate::runner::run_single;
use crate::spec::{LoadedVehicle, Overrides, load_vehicle, resolve};
use skidlab_core::{ControllerChoice, PlantKind};
use skidlab_scenario::Scenario;

/// One row: a controller on a plant, terrain and robot, at three μ beliefs.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Robot URDF file name.
    pub robot: String,
    /// Terrain preset.
    pub terrain: String,
    /// Plant.
    pub plant: String,
    /// Controller.
    pub controller: String,
    /// Final error with the true μ belief [m] (NaN if the run stopped early).
    pub final_error_m: f64,
    /// Settling time [s] (`null` if never).
    pub settling_time_s: Option<f64>,
    /// Overshoot [m].
    pub overshoot_m: Option<f64>,
    /// Peak torque [N m].
    pub max_abs_torque_nm: f64,
    /// ∫ τ_L² + τ_R² dt.
    pub control_energy: f64,
    /// Final error with μ belief 20 % low [m].
    pub final_error_belief_low_m: f64,
    /// Final error with μ belief 20 % high [m].
    pub final_error_belief_high_m: f64,
    /// How the nominal run stopped, if it did.
    pub error: Option<String>,
    /// One human line per run of this row (nominal, μ belief −20 %, +20 %) that stopped
    /// early: what the exit rule prints.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stopped: Vec<String>,
}

/// What to compare.
#[derive(Debug, Clone)]
pub struct ComparePlan {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Robot URDFs.
    pub robots: Vec<PathBuf>,
    /// URDF reading flags applied to every robot.
    pub urdf: crate::params::UrdfArgs,
    /// Terrain presets.
    pub terrains: Vec<String>,
    /// Plants.
    pub plants: Vec<PlantKind>,
    /// Controllers.
    pub controllers: Vec<ControllerChoice>,
    /// Duration override [s].
    pub duration_s: Option<f64>,
    /// The command line that asked for the comparison (`skidlab compare ...`, arguments
    /// after the program name), written in the table's provenance line; empty: the scenario
    /// and duration only.
    pub command: Vec<String>,
    /// Threads.
    pub jobs: usize,
}

/// One run of a row: the controller on the robot, terrain preset and plant, with the μ belief
/// factor `belief` (`None`: the scenario's own). Returns its metrics (the final error NaN if
/// the run stopped early), how it stopped, and the human line of a stop.
fn one(
    plan: &ComparePlan,
    scenario: &Scenario,
    (robot, vehicle): (&Path, &Arc<LoadedVehicle>),
    terrain: &str,
    plant: PlantKind,
    ctl: &ControllerChoice,
    belief: Option<f64>,
) -> Result<(skidlab_sim::Metrics, Option<String>, Option<String>), Failure> {
    let ov = Overrides {
        robot: Some(robot.to_path_buf()),
        terrain: Some(terrain.to_string()),
        duration_s: plan.duration_s,
        mu_belief_scale: belief,
        vehicle: Some(vehicle.clone()),
        ..Default::default()
    };
    let s = resolve(scenario, &ov)?;
    let mut p = s.make_plant(plant)?;
    let r = run_single(&s, plant, p.as_mut(), ctl, &mut [])?;
    let mut m = r.metrics.clone();
    let stopped = r.error.is_some().then(|| {
        let belief = belief
            .map(|b| format!(" / μ belief {:+.0} %", (b - 1.0) * 100.0))
            .unwrap_or_default();
        format!(
            "{} / {terrain}{belief}: {}",
            robot.display(),
            crate::runner::stop_line(&r)
        )
    });
    if stopped.is_some() {
        m.final_error_m = f64::NAN;
    }
    Ok((m, r.error, stopped))
}

/// Runs the comparison; rows in (robot, terrain, plant, controller) order. The scenario is
/// read once and each robot once; every row's runs share them.
pub fn compare(plan: &ComparePlan) -> Result<Vec<CompareRow>, Failure> {
    let scenario = Scenario::load(&plan.scenario)?;
    let mut vehicles = Vec::new();
    let labels = robot_labels(&plan.robots);
    for (r, label) in plan.robots.iter().zip(&labels) {
        let ov = Overrides {
            robot: Some(r.clone()),
            urdf: plan.urdf.clone(),
            ..Default::default()
        };
        let v = load_vehicle(&scenario, &ov)?;
        // As `run` does: what the reader assumed about each robot (a wheel radius the
        // scenario gives every robot, against the one its geometry says).
        for w in &v.vehicle.warnings {
            eprintln!("warning: {label}: {w}");
        }
        vehicles.push((r.as_path(), v));
    }
    // Checked once before the matrix starts (the scenario and the duration, with the first
    // robot compared: not the scenario's own `vehicle.robot`, which compare does not use).
    if let Some((r, v)) = vehicles.first() {
        resolve(
            &scenario,
            &Overrides {
                robot: Some(r.to_path_buf()),
                duration_s: plan.duration_s,
                vehicle: Some(v.clone()),
                ..Default::default()
            },
        )?;
    }
    let mut combos = Vec::new();
    for (r, v) in &vehicles {
        for t in &plan.terrains {
            for p in &plan.plants {
                for c in &plan.controllers {
                    combos.push(((*r, v), t, *p, c));
                }
            }
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(plan.jobs.max(1))
        .build()
        .map_err(|e| Failure::Runtime(format!("error: cannot start threads: {e}")))?;
    let bar = crate::progress::Progress::new("compare", "rows", combos.len() as u64);
    let rows: Vec<Result<CompareRow, Failure>> = pool.install(|| {
        combos
            .par_iter()
            .map(|&(rv, t, p, c)| {
                if crate::runner::interrupted() {
                    return Err(Failure::Runtime("error: interrupted".into()));
                }
                let (m, error, nominal_stop) = one(plan, &scenario, rv, t, p, c, None)?;
                let (low, _, low_stop) = one(plan, &scenario, rv, t, p, c, Some(0.8))?;
                let (high, _, high_stop) = one(plan, &scenario, rv, t, p, c, Some(1.2))?;
                bar.inc();
                let stopped = [nominal_stop, low_stop, high_stop]
                    .into_iter()
                    .flatten()
                    .collect();
                let k = plan.robots.iter().position(|r| r == rv.0).unwrap_or(0);
                Ok(CompareRow {
                    robot: labels.get(k).cloned().unwrap_or_default(),
                    terrain: t.clone(),
                    plant: p.name().to_string(),
                    controller: c.name(),
                    final_error_m: m.final_error_m,
                    settling_time_s: m.settling_time_s,
                    overshoot_m: m.overshoot_m,
                    max_abs_torque_nm: m.max_abs_torque_nm,
                    control_energy: m.control_energy,
                    final_error_belief_low_m: low.final_error_m,
                    final_error_belief_high_m: high.final_error_m,
                    error,
                    stopped,
                })
            })
            .collect()
    });
    bar.finish();
    rows.into_iter().collect()
}

/// The rows' robot names: each file's name, or the path as given where two robots share a
/// file name (`robots/husky.urdf` and `real/husky.urdf` were both "husky.urdf").
fn robot_labels(robots: &[PathBuf]) -> Vec<String> {
    let name = |r: &PathBuf| {
        r.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| r.display().to_string())
    };
    robots
        .iter()
        .map(|r| {
            let n = name(r);
            if robots.iter().filter(|o| name(o) == n).count() > 1 {
                r.display().to_string()
            } else {
                n
            }
        })
        .collect()
}

fn f(v: f64) -> String {
    if v.is_nan() {
        "diverged".into()
    } else {
        format!("{v:.2e}")
    }
}

/// The command of the provenance line: `skidlab` and [`ComparePlan::command`], each argument
/// quoted for a POSIX shell where needed.
fn command_line(plan: &ComparePlan) -> String {
    if plan.command.is_empty() {
        return format!(
            "skidlab compare {}{}",
            plan.scenario.display(),
            plan.duration_s
                .map(|d| format!(" --duration {d}"))
                .unwrap_or_default()
        );
    }
    let mut words = vec!["skidlab".to_string()];
    words.extend(plan.command.iter().map(|a| shell_quote(a)));
    words.join(" ")
}

fn shell_quote(a: &str) -> String {
    let plain = !a.is_empty()
        && a.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c));
    if plain {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', "'\\''"))
    }
}

/// The Markdown table.
pub fn markdown(plan: &ComparePlan, rows: &[CompareRow]) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "# Controller comparison\n\nGenerated by `{}` (skidlab {}). Each row is one closed loop of the scenario; \
final error = largest |ζ − ζ*| over the last 10 s; \"diverged\" = the run left the envelope (the diagnostic is in the JSON). \
The last two columns repeat the run with the controller's μ belief 20 % low and 20 % high.\n\n",
        command_line(plan),
        env!("CARGO_PKG_VERSION")
    ));
    s.push_str("| robot | terrain | plant | controller | final error [m] | settling [s] | overshoot [m] | peak torque [N m] | control energy [N² m² s] | final, μ belief −20 % [m] | final, μ belief +20 % [m] |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.3e} | {} | {} |\n",
            r.robot,
            r.terrain,
            r.plant,
            r.controller,
            f(r.final_error_m),
            r.settling_time_s
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "never".into()),
            r.overshoot_m
                .map(|v| format!("{v:.4}"))
                .unwrap_or_else(|| "-".into()),
            r.max_abs_torque_nm,
            r.control_energy,
            f(r.final_error_belief_low_m),
            f(r.final_error_belief_high_m),
        ));
    }
    s
}
