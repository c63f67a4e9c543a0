//! `skidlab`: the command-line tool. Exit codes: 0 success, 1 runtime failure (a run diverged,
//! I/O), 2 bad input (scenario, URDF, command-line value).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use skidlab::output::{AtomicFile, OutputDir, check_target, write_json_for};
use skidlab::runner::Matrix;
use skidlab::setup::CONTROLLERS;
use skidlab::{Failure, Overrides, RunReport, Setup, run_matrix};

/// skidlab: does a skid-steer controller still work when lateral skidding comes from contact
/// physics instead of the reduced model?
#[derive(Debug, Parser)]
#[command(name = "skidlab", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// Let an output path that is a symbolic link be written through (the file it points to
    /// is replaced, the link kept); without it such a path is refused.
    #[arg(long, global = true)]
    follow_symlinks: bool,
    /// Budget of integrator / physics steps per run (default 2e9, or the scenario's
    /// `sim.max_steps`); a run that needs more is refused before it starts.
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    max_steps: Option<u64>,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Derive the model parameters (m, I, l_f, l_r, c, R, static loads) from a URDF.
    Params {
        /// URDF file.
        urdf: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Check a scenario file (parse, schema, cross-field rules, URDF) without running it.
    Check {
        /// Scenario file.
        scenario: PathBuf,
    },
    /// Run a scenario closed loop on one or more plants and controllers.
    Run(RunArgs),
    /// Run a scenario closed loop on the physics plant and check the model's assumptions.
    Validate(ValidateArgs),
    /// Run a grid over μ × speed in parallel; one CSV row of validation verdicts per case.
    Sweep(SweepArgs),
    /// Speed and memory report: µs per physics step, real-time factors, sweep scaling,
    /// recording cost, peak memory, each target pass/fail (docs/performance.md).
    Bench(BenchArgs),
    /// The paper's figures as PNGs (plotters): runs the scenario and draws from its outputs.
    Report(ReportArgs),
    /// Every controller × plant × terrain × robot, μ belief nominal and ±20 %: a Markdown table.
    Compare(CompareArgs),
    /// Open-loop experiment on rapier (constant torques or imposed wheel speeds) next to the
    /// planar model's prediction.
    Drive(DriveArgs),
}

#[derive(Debug, clap::Args)]
struct BenchArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Only the physics step.
    #[arg(long)]
    physics_only: bool,
    /// Skip the sweep throughput.
    #[arg(long)]
    skip_sweep: bool,
    /// Skip the integrator comparison on the analytic plants.
    #[arg(long)]
    skip_integrators: bool,
    /// Scenario of the closed loops and the sweep.
    #[arg(long, default_value = "scenarios/paper-circle.toml")]
    scenario: PathBuf,
    /// Skip the recording cost.
    #[arg(long)]
    no_record: bool,
    /// JSON of bench/peer_mujoco.py to compare the physics step with.
    #[arg(long)]
    mujoco_json: Option<PathBuf>,
}

fn cmd_bench(a: &BenchArgs) -> Result<(), Failure> {
    let opts = skidlab::bench::BenchOptions {
        physics_only: a.physics_only,
        skip_sweep: a.skip_sweep,
        skip_integrators: a.skip_integrators,
        scenario: a.scenario.clone(),
        record: !a.no_record,
        mujoco_json: a.mujoco_json.clone(),
        ..Default::default()
    };
    let r = skidlab::bench::bench(&opts)?;
    if a.json {
        skidlab::outln!(
            "{}",
            serde_json::to_string_pretty(&r).map_err(|e| Failure::Runtime(e.to_string()))?
        );
    } else {
        skidlab::out!("{}", r.table());
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
struct ReportArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Output folder: metrics.json, timeseries.csv and the PNG figures.
    #[arg(long)]
    out: PathBuf,
    /// Plants (default all).
    #[arg(long, default_value = "all")]
    plant: String,
    /// Controllers (default both of the paper's).
    #[arg(long, default_value = "both")]
    controller: String,
    /// Override the duration [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Override the robot URDF.
    #[arg(long)]
    robot: Option<PathBuf>,
}

fn cmd_report(a: &ReportArgs) -> Result<(), Failure> {
    let ov = Overrides {
        robot: a.robot.clone(),
        duration_s: a.duration,
        ..Default::default()
    };
    let setup = Setup::load(&a.scenario, &ov)?;
    let m = Matrix {
        plants: parse_plants(Some(&a.plant), &setup)?,
        controllers: parse_controllers(Some(&a.controller), &setup)?,
    };
    let out = OutputDir::acquire("--out", &a.out)?;
    out.check_files("--out", &["metrics.json", "timeseries.csv"])?;
    let mut ts = AtomicFile::create_for("--out", &out.join("timeseries.csv"))?;
    let report = run_matrix(&setup, &m, Some(&mut ts), |s, name| s.make_plant(name))?;
    print_summary(&report);
    let ts_path = ts.commit()?;
    let metrics = write_json_for("--out", &out.join("metrics.json"), &report)?;
    let figs = skidlab::output::stage_files("--out", out.path(), |dir| {
        skidlab_report::write_report(&ts_path, &metrics, dir)
            .map_err(|e| format!("cannot draw the report: {e}"))
    })?;
    for f in figs {
        skidlab::outln!("wrote {}", f.display());
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
struct CompareArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Robot URDFs (comma-separated).
    #[arg(long, default_value = "robots/p3at.urdf,robots/husky.urdf")]
    robots: String,
    /// Terrain presets (comma-separated, or `all`).
    #[arg(long, default_value = "all")]
    terrains: String,
    /// Plants (comma-separated, or `all`).
    #[arg(long, default_value = "all")]
    plants: String,
    /// Controllers (comma-separated, or `all`).
    #[arg(long, default_value = "all")]
    controllers: String,
    /// Override the duration [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Parallel jobs.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Markdown output file.
    #[arg(long)]
    out: PathBuf,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn cmd_compare(a: &CompareArgs) -> Result<(), Failure> {
    use skidlab::compare::{ComparePlan, compare, markdown};
    let setup = Setup::load(
        &a.scenario,
        &Overrides {
            duration_s: a.duration,
            ..Default::default()
        },
    )?;
    let list = |s: &str| {
        s.split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect::<Vec<_>>()
    };
    let terrains = if a.terrains == "all" {
        skidlab_core::Material::preset_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        list(&a.terrains)
    };
    for t in &terrains {
        if skidlab_core::Material::preset(t).is_none() {
            return Err(Failure::Input(format!(
                "error: invalid value `{t}` for `--terrains`: expected presets {}",
                skidlab_core::Material::preset_names().join(", ")
            )));
        }
    }
    if a.jobs == 0 || a.jobs > 1024 {
        return Err(Failure::Input(format!(
            "error: invalid value `{}` for `--jobs`: expected 1..=1024",
            a.jobs
        )));
    }
    check_target("--out", &a.out)?;
    if let Some(j) = &a.json {
        check_target("--json", j)?;
    }
    let plan = ComparePlan {
        scenario: a.scenario.clone(),
        robots: list(&a.robots).into_iter().map(PathBuf::from).collect(),
        terrains,
        plants: parse_plants(Some(&a.plants), &setup)?,
        controllers: parse_controllers(Some(&a.controllers), &setup)?,
        duration_s: a.duration,
        jobs: a.jobs,
    };
    let rows = compare(&plan)?;
    let p = skidlab::output::write_atomic_for("--out", &a.out, markdown(&plan, &rows).as_bytes())?;
    skidlab::outln!("wrote {} ({} rows)", p.display(), rows.len());
    if let Some(j) = &a.json {
        write_json_for("--json", j, &rows)?;
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
struct DriveArgs {
    /// Robot URDF.
    #[arg(long)]
    robot: PathBuf,
    /// Terrain preset (asphalt, wet, gravel, grass, snow, ice).
    #[arg(long, conflicts_with = "mu", required_unless_present = "mu")]
    terrain: Option<String>,
    /// μ of a custom terrain (f_r of asphalt unless --f-r is given).
    #[arg(long)]
    mu: Option<f64>,
    /// f_r override.
    #[arg(long)]
    f_r: Option<f64>,
    /// Constant side torques τ_L,τ_R [N m].
    #[arg(
        long,
        conflicts_with = "wheel_speed",
        required_unless_present = "wheel_speed",
        allow_hyphen_values = true
    )]
    torque: Option<String>,
    /// Imposed wheel speeds left,right [rad/s].
    #[arg(long, allow_hyphen_values = true)]
    wheel_speed: Option<String>,
    /// Duration [s].
    #[arg(long)]
    duration: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

fn parse_pair(flag: &str, s: &str) -> Result<[f64; 2], Failure> {
    let bad = || {
        Failure::Input(format!(
            "error: invalid value `{s}` for `{flag}`: expected two finite numbers L,R (e.g. 2,4)"
        ))
    };
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    Ok([a, b])
}

fn cmd_drive(a: &DriveArgs) -> Result<(), Failure> {
    use skidlab::drive::{DriveInput, drive, table};
    use skidlab_core::Material;
    let mut m = match (&a.terrain, a.mu) {
        (Some(t), _) => Material::preset(t).ok_or_else(|| {
            Failure::Input(format!(
                "error: invalid value `{t}` for `--terrain`: expected one of {}",
                Material::preset_names().join(", ")
            ))
        })?,
        (None, Some(mu)) => {
            if !(mu.is_finite() && mu >= 0.0) {
                return Err(Failure::Input(format!(
                    "error: invalid value `{mu}` for `--mu`: expected a finite number >= 0"
                )));
            }
            let base = Material::preset("asphalt").map(|m| m.f_r).unwrap_or(0.015);
            Material {
                name: "custom".into(),
                mu,
                f_r: base,
            }
        }
        (None, None) => {
            return Err(Failure::Input(
                "error: give --terrain PRESET or --mu X".into(),
            ));
        }
    };
    if let Some(f) = a.f_r {
        if !(f.is_finite() && f >= 0.0) {
            return Err(Failure::Input(format!(
                "error: invalid value `{f}` for `--f-r`: expected a finite number >= 0"
            )));
        }
        m.f_r = f;
    }
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 1e5) {
        return Err(Failure::Input(format!(
            "error: invalid value `{}` for `--duration`: expected 0 < S <= 1e5",
            a.duration
        )));
    }
    let input = match (&a.torque, &a.wheel_speed) {
        (Some(t), _) => DriveInput::Torque(parse_pair("--torque", t)?),
        (None, Some(w)) => DriveInput::WheelSpeed(parse_pair("--wheel-speed", w)?),
        _ => {
            return Err(Failure::Input(
                "error: give --torque L,R or --wheel-speed L,R".into(),
            ));
        }
    };
    let r = drive(&a.robot, m, input, a.duration, 1e-3)?;
    if a.json {
        skidlab::outln!(
            "{}",
            serde_json::to_string_pretty(&r).map_err(|e| Failure::Runtime(e.to_string()))?
        );
    } else {
        skidlab::out!("{}", table(&r));
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
struct ValidateArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Write the full report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Plant to validate (default rapier).
    #[arg(long, default_value = "rapier")]
    plant: String,
    /// Controller driving the run (default `robust`, which tracks on every preset, so the
    /// validator sees the manoeuvre the scenario asks for).
    #[arg(long)]
    controller: Option<String>,
    /// Override the robot URDF.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Override the terrain's base μ.
    #[arg(long)]
    mu: Option<f64>,
    /// Override the duration [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Override the reference speed [m/s].
    #[arg(long)]
    speed: Option<f64>,
}

#[derive(Debug, clap::Args)]
struct SweepArgs {
    /// Scenario file (not needed with --merge).
    #[arg(required_unless_present = "merge")]
    scenario: Option<PathBuf>,
    /// μ grid A:B:STEP.
    #[arg(long, required_unless_present = "merge")]
    mu: Option<String>,
    /// Reference speed grid A:B:STEP [m/s] (default: the scenario's speed).
    #[arg(long)]
    speed: Option<String>,
    /// Parallel jobs.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Output folder (sweep.csv, validity.png).
    #[arg(long)]
    out: PathBuf,
    /// Run only shard I of N (cases with index ≡ I mod N, 0 <= I < N).
    #[arg(long)]
    shard: Option<String>,
    /// Join the sweep.csv of these shard folders into --out instead of running.
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
    /// Plant (default rapier).
    #[arg(long, default_value = "rapier")]
    plant: String,
    /// Controllers whose final tracking error is reported (comma-separated; default
    /// robust,adaptive,state-feedback).
    #[arg(long, default_value = "robust,adaptive,state-feedback")]
    controller: Option<String>,
    /// Controller of the validated run (default: the first of --controller).
    #[arg(long)]
    validate_with: Option<String>,
    /// Override the duration of every case [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Discard the rows already in `--out` (made with another scenario, grid or settings)
    /// instead of refusing to resume from them.
    #[arg(long)]
    restart: bool,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Plant: reduced, planar, rapier, or all (default: the scenario's `sim.plants`).
    #[arg(long)]
    plant: Option<String>,
    /// Controller(s): adaptive, state-feedback, both, all, or a comma-separated list
    /// (default: the scenario's `controller.names`).
    #[arg(long)]
    controller: Option<String>,
    /// Output folder for metrics.json and timeseries.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scenario's robot URDF.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Override the terrain's base μ.
    #[arg(long)]
    mu: Option<f64>,
    /// Override the duration [s].
    #[arg(long)]
    duration: Option<f64>,
    /// Override the seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Controller's μ belief as a factor of the terrain's μ (e.g. 1.2 = 20 % high).
    #[arg(long)]
    mu_belief: Option<f64>,
    /// Override the reference speed [m/s] (a circle's rate becomes speed / radius).
    #[arg(long)]
    speed: Option<f64>,
    /// Override the terrain with a preset (asphalt, wet, gravel, grass, snow, ice).
    #[arg(long)]
    terrain: Option<String>,
    /// Recording: --save FILE.rrd | --connect [URL] | --spawn (none: nothing is recorded).
    #[command(flatten)]
    record: skidlab_viz::RecordArgs,
}

fn parse_plants(arg: Option<&str>, setup: &Setup) -> Result<Vec<String>, Failure> {
    let list: Vec<String> = match arg {
        None => setup.scenario.spec.sim.plants.clone(),
        Some("all") => vec!["reduced".into(), "planar".into(), "rapier".into()],
        Some(s) => s.split(',').map(|p| p.trim().to_string()).collect(),
    };
    for p in &list {
        if !skidlab_scenario::PLANTS.contains(&p.as_str()) {
            if arg.is_none() {
                let msg = format!(
                    "sim.plants: \"{p}\" is not a plant; expected reduced, planar or rapier"
                );
                return Err(setup.scenario.error_at(&["sim", "plants"], msg).into());
            }
            return Err(Failure::Input(format!(
                "error: invalid value `{p}` for `--plant`: expected reduced, planar, rapier or all"
            )));
        }
    }
    Ok(list)
}

fn parse_controllers(arg: Option<&str>, setup: &Setup) -> Result<Vec<String>, Failure> {
    let list: Vec<String> = match arg {
        None => setup.scenario.spec.controller.names.clone(),
        Some("all") => CONTROLLERS.iter().map(|s| s.to_string()).collect(),
        Some("both") => vec!["adaptive".into(), "state-feedback".into()],
        Some(s) => s.split(',').map(|p| p.trim().to_string()).collect(),
    };
    for c in &list {
        if !CONTROLLERS.contains(&c.as_str()) {
            if arg.is_none() {
                let msg = format!(
                    "controller.names: \"{c}\" is not a controller; expected one of {}",
                    CONTROLLERS.join(", ")
                );
                return Err(setup
                    .scenario
                    .error_at(&["controller", "names"], msg)
                    .into());
            }
            return Err(Failure::Input(format!(
                "error: invalid value `{c}` for `--controller`: expected one of {}, both, all (or a comma-separated list)",
                CONTROLLERS.join(", ")
            )));
        }
    }
    Ok(list)
}

fn print_summary(r: &RunReport) {
    skidlab::outln!(
        "{:<9} {:<15} {:>11} {:>12} {:>11} {:>10} {:>11} {:>9}",
        "plant",
        "controller",
        "rms_err_m",
        "final_err_m",
        "overshoot_m",
        "settle_s",
        "max_tau_Nm",
        "x_icr_m"
    );
    for run in &r.runs {
        let m = &run.metrics;
        let opt = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "-".into());
        skidlab::outln!(
            "{:<9} {:<15} {:>11.5} {:>12.3e} {:>11} {:>10} {:>11.3} {:>9}",
            run.plant,
            run.controller,
            m.rms_error_m,
            m.final_error_m,
            opt(m.overshoot_m),
            opt(m.settling_time_s),
            m.max_abs_torque_nm,
            opt(m.x_icr_final_m)
        );
        if let Some(e) = &run.error {
            skidlab::outln!("  ! {e}");
        }
    }
}

fn cmd_run(a: &RunArgs) -> Result<(), Failure> {
    let ov = Overrides {
        robot: a.robot.clone(),
        mu: a.mu,
        duration_s: a.duration,
        seed: a.seed,
        mu_belief_scale: a.mu_belief,
        speed_m_s: a.speed,
        terrain: a.terrain.clone(),
    };
    let setup = Setup::load(&a.scenario, &ov)?;
    let m = Matrix {
        plants: parse_plants(a.plant.as_deref(), &setup)?,
        controllers: parse_controllers(a.controller.as_deref(), &setup)?,
    };
    let out = a
        .out
        .as_deref()
        .map(|d| OutputDir::acquire("--out", d))
        .transpose()?;
    let mut ts = match &out {
        Some(dir) => {
            dir.check_files("--out", &["metrics.json"])?;
            Some(AtomicFile::create_for(
                "--out",
                &dir.join("timeseries.csv"),
            )?)
        }
        None => None,
    };
    skidlab::bounds::positive_flag("--record-every", a.record.record_every)?;
    // `--save` writes a temporary file beside FILE.rrd, renamed into place once complete.
    let rrd = a
        .record
        .save
        .as_deref()
        .map(|p| skidlab::output::PendingPath::new_for("--save", p))
        .transpose()?;
    let mut record = a.record.clone();
    if let Some(p) = &rrd {
        record.save = Some(p.path().to_path_buf());
    }
    let rec = skidlab_viz::open_stream(&record, "skidlab")
        .map_err(|e| Failure::Input(format!("error: cannot open the recording: {e}")))?;
    // Only a recording draws the reference path.
    let reference = if rec.is_some() {
        setup.reference_polyline_m()
    } else {
        Vec::new()
    };
    let mut extra =
        |plant: &str, ctl: &str| -> Result<Option<Box<dyn skidlab_sim::Observer>>, Failure> {
            let Some(r) = rec.as_ref() else {
                return Ok(None);
            };
            let o = setup.rerun_recorder(r, plant, ctl, &reference)?;
            Ok(Some(Box::new(o)))
        };
    let report = skidlab::runner::run_matrix_observed(
        &setup,
        &m,
        ts.as_mut(),
        |s, name| s.make_plant(name),
        &mut extra,
    )?;
    if let Some(r) = rec {
        r.finish()
            .map_err(|e| Failure::Runtime(format!("error: cannot finish the recording: {e}")))?;
        // The file sink writes the footer when the last handle is dropped.
        drop(r);
        if let Some(p) = rrd {
            if !skidlab_viz::rrd_is_complete(p.path()) {
                return Err(Failure::Runtime(format!(
                    "error: cannot write `{}`: the recording is incomplete (a failed write, e.g. a full disk)",
                    a.record.save.as_deref().unwrap_or(p.path()).display()
                )));
            }
            let p = p.commit()?;
            skidlab::outln!("wrote {}", p.display());
        }
    }
    print_summary(&report);
    if let Some(dir) = &out {
        if let Some(f) = ts {
            f.commit()?;
        }
        let p = write_json_for("--out", &dir.join("metrics.json"), &report)?;
        skidlab::outln!(
            "wrote {} and {}",
            p.display(),
            dir.join("timeseries.csv").display()
        );
    }
    let failed: Vec<String> = report
        .runs
        .iter()
        .filter_map(|r| {
            r.error
                .as_ref()
                .map(|e| format!("{} / {}: {e}", r.plant, r.controller))
        })
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Failure::Runtime(format!(
            "error: {} run(s) stopped early:\n{}",
            failed.len(),
            failed.join("\n")
        )))
    }
}

fn cmd_validate(a: &ValidateArgs) -> Result<(), Failure> {
    let ov = Overrides {
        robot: a.robot.clone(),
        mu: a.mu,
        duration_s: a.duration,
        speed_m_s: a.speed,
        ..Default::default()
    };
    let setup = Setup::load(&a.scenario, &ov)?;
    parse_plants(Some(&a.plant), &setup)?;
    let ctl = match &a.controller {
        Some(c) => parse_controllers(Some(c), &setup)?.remove(0),
        None => "robust".to_string(),
    };
    if let Some(p) = &a.json {
        check_target("--json", p)?;
    }
    let v = skidlab::validate::validate(&setup, &a.plant, &ctl)?;
    skidlab::out!("{}", skidlab::validate::table(&v));
    if let Some(p) = &a.json {
        let p = write_json_for("--json", p, &v)?;
        skidlab::outln!("wrote {}", p.display());
    }
    match &v.run.error {
        None => Ok(()),
        Some(e) => Err(Failure::Runtime(format!(
            "error: the validated run stopped early: {e}"
        ))),
    }
}

fn cmd_sweep(a: &SweepArgs) -> Result<(), Failure> {
    use skidlab::sweep::{GridRange, SweepPlan, grid, merge, parse_shard, sweep};
    if !a.merge.is_empty() {
        let (p, n) = merge(&a.merge, &a.out)?;
        skidlab::outln!(
            "merged {n} cases from {} folders into {}",
            a.merge.len(),
            p.display()
        );
        return Ok(());
    }
    let (Some(scenario), Some(mu)) = (&a.scenario, &a.mu) else {
        return Err(Failure::Input(
            "error: `sweep` needs SCENARIO and --mu (or --merge DIR...)".into(),
        ));
    };
    if a.jobs == 0 || a.jobs > 1024 {
        return Err(Failure::Input(format!(
            "error: invalid value `{}` for `--jobs`: expected 1..=1024",
            a.jobs
        )));
    }
    let mu = GridRange::parse("--mu", mu)?;
    let speed = a
        .speed
        .as_deref()
        .map(|s| GridRange::parse("--speed", s))
        .transpose()?;
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    let setup = Setup::load(
        scenario,
        &Overrides {
            duration_s: a.duration,
            ..Default::default()
        },
    )?;
    parse_plants(Some(&a.plant), &setup)?;
    let controllers = parse_controllers(a.controller.as_deref(), &setup)?;
    let validate_with = match &a.validate_with {
        Some(c) => parse_controllers(Some(c), &setup)?.remove(0),
        None => controllers
            .first()
            .cloned()
            .unwrap_or_else(|| "adaptive".into()),
    };
    let cases = grid(&mu, speed.as_ref());
    let plan = SweepPlan {
        plant: a.plant.clone(),
        validate_with,
        controllers,
        jobs: a.jobs,
        shard,
        duration_s: a.duration,
        restart: a.restart,
    };
    let t0 = std::time::Instant::now();
    let (p, n) = sweep(&setup, &cases, &plan, &a.out)?;
    let secs = t0.elapsed().as_secs_f64();
    let png = skidlab::sweep::write_validity_map(&p, &a.out.join("validity.png"))?;
    skidlab::outln!("wrote {}", png.display());
    skidlab::outln!(
        "ran {n} of {} cases in {secs:.1} s ({:.3} cases/s, {} jobs); wrote {}",
        cases.len(),
        n as f64 / secs.max(1e-9),
        a.jobs,
        p.display()
    );
    Ok(())
}

fn cmd_params(urdf: &std::path::Path, json: bool) -> Result<(), Failure> {
    let (_robot, v) = skidlab_urdf::load_vehicle(urdf)?;
    let r = v.report();
    if json {
        let s = serde_json::to_string_pretty(&r).map_err(|e| Failure::Runtime(e.to_string()))?;
        skidlab::outln!("{s}");
    } else {
        skidlab::outln!("robot              {}", r.robot);
        skidlab::outln!("mass_kg            {:.4}", r.mass_kg);
        skidlab::outln!("yaw_inertia_kgm2   {:.5}", r.yaw_inertia_kgm2);
        skidlab::outln!("l_front_m          {:.4}", r.l_front_m);
        skidlab::outln!("l_rear_m           {:.4}", r.l_rear_m);
        skidlab::outln!("half_track_m       {:.4}", r.half_track_m);
        skidlab::outln!("wheel_radius_m     {:.4}", r.wheel_radius_m);
        let n = r.static_normal_load_n;
        skidlab::outln!(
            "static_load_n      FL {:.3}  FR {:.3}  RL {:.3}  RR {:.3}",
            n.front_left,
            n.front_right,
            n.rear_left,
            n.rear_right
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    skidlab::runner::install_interrupt_handler();
    skidlab::output::set_follow_symlinks(cli.follow_symlinks);
    if let Some(n) = cli.max_steps {
        skidlab::bounds::set_max_steps(n);
    }
    let res = match &cli.cmd {
        Cmd::Params { urdf, json } => cmd_params(urdf, *json),
        Cmd::Check { scenario } => Setup::load(scenario, &Overrides::default()).map(|s| {
            skidlab::outln!(
                "ok: {} ({} with m = {:.3} kg, d0 = {:.4} m, eta1_min = {:.3} m/s)",
                scenario.display(),
                s.vehicle.name,
                s.vehicle.params.m(),
                s.d0_m,
                s.eta1_min_m_s
            )
        }),
        Cmd::Run(a) => cmd_run(a),
        Cmd::Validate(a) => cmd_validate(a),
        Cmd::Sweep(a) => cmd_sweep(a),
        Cmd::Drive(a) => cmd_drive(a),
        Cmd::Compare(a) => cmd_compare(a),
        Cmd::Report(a) => cmd_report(a),
        Cmd::Bench(a) => cmd_bench(a),
    };
    // A closed pipe (`| head`) is not an error; a full standard output is, after the files.
    let res = res.and_then(|()| {
        skidlab::output::finish_stdout()
            .map_err(|e| Failure::Runtime(format!("error: cannot write to standard output: {e}")))
    });
    let _ = skidlab::output::finish_stdout();
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            skidlab::output::print_err(&format!("{e}\n"));
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
