//! `skidlab`: the command-line tool. Exit codes (docs/exit-codes.md, the one place they are
//! written down): 0 success, 1 runtime failure (a run under test stopped early, I/O, a
//! signal), 2 bad input (scenario, URDF, command-line value). `--allow-stopped` makes a run
//! that stopped early exit 0 in every command that runs closed loops.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use skidlab::output::{RunFiles, RunFilesWritten, check_target, viz_failure, write_json_for};
use skidlab::{Failure, MatrixOutputs, Overrides, RunReport, RunSpec, run_matrix};
use skidlab_core::num::{fixed, short};
use skidlab_core::{ControllerChoice, ControllerKind, PlantKind};

/// A list-valued flag: `--plant` (`reduced`, `planar`, `rapier`, `all`, or a comma-separated
/// list) or `--controller` (a name, `both`, `all`, a comma-separated list, or `exec:COMMAND`).
/// A newtype, because clap reads a `Vec` field as repeated flags.
#[derive(Debug, Clone)]
struct List<T>(Vec<T>);

/// The `--plant` value.
type Plants = List<PlantKind>;
/// The `--controller` value.
type Controllers = List<ControllerChoice>;

/// A clap value parser from one of `skidlab_core::kinds`' list parsers.
fn list_arg<T: Clone + Send + Sync + 'static>(
    parse: fn(&str) -> Result<Vec<T>, skidlab_core::kinds::UnknownKind>,
) -> impl Fn(&str) -> Result<List<T>, String> + Clone + Send + Sync + 'static {
    move |s| parse(s).map(List).map_err(|e| e.to_string())
}

fn one_plant_arg(s: &str) -> Result<PlantKind, String> {
    s.parse::<PlantKind>().map_err(|e| e.to_string())
}

fn one_controller_arg(s: &str) -> Result<ControllerChoice, String> {
    s.parse::<ControllerChoice>().map_err(|e| e.to_string())
}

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
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u64).range(1..), allow_negative_numbers = true)]
    max_steps: Option<u64>,
    /// Exit 0 even when a run under test stopped early (diverged, left the envelope): for
    /// sweeps and comparisons that treat a divergence as data. The one-line reasons are
    /// still printed; an interrupted run still exits 1. Applies to run, report, validate,
    /// compare and sweep.
    #[arg(long, global = true)]
    allow_stopped: bool,
}

/// `--allow-stopped`, set once in `main`.
static ALLOW_STOPPED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Derive the model parameters (m, I, l_f, l_r, c, R, static loads) from a URDF.
    Params {
        /// URDF file.
        urdf: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also write the URDF text that was read (a xacro file's expansion) to this file,
        /// before it is parsed: the lines that messages and warnings name.
        #[arg(long = "write-urdf", value_name = "FILE")]
        write_urdf: Option<PathBuf>,
        /// URDF reading flags.
        #[command(flatten)]
        urdf_args: skidlab::params::UrdfArgs,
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
    /// Run a grid over μ × speed (in parallel with --jobs N); one CSV row of validation
    /// verdicts per case.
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
    /// Folder of the benchmark robots `p3at.urdf` and `husky.urdf` [default: the project's
    /// robots/, from the working directory or the checkout skidlab was built from].
    #[arg(long, value_name = "DIR")]
    robots_dir: Option<PathBuf>,
    /// Only the physics step.
    #[arg(long)]
    physics_only: bool,
    /// Skip the sweep throughput.
    #[arg(long)]
    skip_sweep: bool,
    /// Skip the integrator comparison on the analytic plants.
    #[arg(long)]
    skip_integrators: bool,
    /// Scenario of the closed loops and the sweep [default: the project's
    /// scenarios/paper-circle.toml, from the working directory or the checkout skidlab was
    /// built from].
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Skip the recording cost.
    #[arg(long)]
    no_record: bool,
    /// JSON of bench/peer_mujoco.py to compare the physics step with.
    #[arg(long)]
    mujoco_json: Option<PathBuf>,
    /// JSON of python/bench_py.py --out with the Python package's speed.
    #[arg(long)]
    python_json: Option<PathBuf>,
    /// External controller of the pipe measurement (default: python3
    /// examples/controllers/pd_d.py; it must accept --binary for the binary framing).
    #[arg(long)]
    pipe_controller: Option<String>,
    /// Skip the pipe measurement.
    #[arg(long)]
    skip_pipe: bool,
    /// Exit 1 when a measured target fails (after printing the report); targets not
    /// measured do not count.
    #[arg(long)]
    check: bool,
}

fn cmd_bench(a: &BenchArgs) -> Result<(), Failure> {
    let opts = skidlab::bench::BenchOptions {
        physics_only: a.physics_only,
        skip_sweep: a.skip_sweep,
        skip_integrators: a.skip_integrators,
        scenario: match &a.scenario {
            Some(p) => p.clone(),
            None => skidlab::project::project_file("scenarios/paper-circle.toml", "--scenario")?,
        },
        robots_dir: match &a.robots_dir {
            Some(d) => d.clone(),
            None => skidlab::project::project_file("robots/p3at.urdf", "--robots-dir")?
                .parent()
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("robots")),
        },
        record: !a.no_record,
        mujoco_json: a.mujoco_json.clone(),
        python_json: a.python_json.clone(),
        pipe_controller: if a.skip_pipe {
            None
        } else {
            Some(
                a.pipe_controller
                    .clone()
                    .unwrap_or_else(skidlab::bench::default_pipe_controller),
            )
        },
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
    let failed: Vec<&str> = r
        .targets
        .iter()
        .filter(|t| t.pass == Some(false))
        .map(|t| t.name.as_str())
        .collect();
    if a.check && !failed.is_empty() {
        return Err(Failure::Runtime(format!(
            "error: {} bench target(s) failed (--check): {}",
            failed.len(),
            failed.join(", ")
        )));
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
    /// Plants: reduced, planar, rapier, all (default), or a comma-separated list.
    #[arg(long, alias = "plants", default_value = "all", value_parser = list_arg(skidlab_core::kinds::parse_plants))]
    plant: Plants,
    /// Controllers: adaptive, state-feedback, robust, cascade, dob, integral, icr-adaptive,
    /// both (default: the paper's two), all, a comma-separated list, or exec:COMMAND.
    #[arg(long, alias = "controllers", default_value = "both", value_parser = list_arg(skidlab_core::kinds::parse_controllers))]
    controller: Controllers,
    /// Override the duration [s].
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Override the robot URDF.
    #[arg(long)]
    robot: Option<PathBuf>,
}

fn cmd_report(a: &ReportArgs) -> Result<(), Failure> {
    let ov = Overrides {
        robot: a.robot.clone(),
        duration_s: a.duration,
        plants: Some(a.plant.0.clone()),
        controllers: Some(a.controller.0.clone()),
        ..Default::default()
    };
    let spec = RunSpec::load(&a.scenario, &ov)?;
    let mut files = RunFiles::open("--out", &a.out)?;
    let outputs = MatrixOutputs {
        timeseries: Some(&mut files.timeseries),
        recording: None,
        validate: false,
    };
    let (report, failed) = run_matrix(&spec, outputs);
    let failed = keep_finished_runs(&report, failed)?;
    print_summary(&report);
    let RunFilesWritten {
        dir: out,
        metrics,
        timeseries: ts_path,
    } = files.finish(&report)?;
    // The reference over the whole scenario, so that it is drawn whole where runs stopped early.
    let reference: Vec<(f64, [f64; 2])> = {
        let ts = spec.sim.sample_period_s;
        let n = (spec.sim.duration_s / ts).floor() as u64;
        (0..=n)
            .map(|k| {
                let t = k as f64 * ts;
                (t, spec.trajectory.eval(t).p_m)
            })
            .collect()
    };
    let figs = skidlab::output::stage_files("--out", out.path(), |dir| {
        skidlab_report::write_report_with_reference(&ts_path, &metrics, &reference, dir)
            .map_err(|e| format!("cannot draw the report: {e}"))
    })?;
    for f in figs {
        skidlab::outln!("wrote {}", f.display());
    }
    all_of(failed, stopped_early(&report, true))
}

#[derive(Debug, clap::Args)]
struct CompareArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Robot URDFs (comma-separated) [default: the project's robots/p3at.urdf and
    /// robots/husky.urdf, from the working directory or the checkout skidlab was built from].
    #[arg(long, alias = "robot")]
    robots: Option<String>,
    /// Terrain presets (comma-separated, or `all`).
    #[arg(long, alias = "terrain", default_value = "all")]
    terrains: String,
    /// Plants: reduced, planar, rapier, all (default), or a comma-separated list.
    #[arg(long, alias = "plant", default_value = "all", value_parser = list_arg(skidlab_core::kinds::parse_plants))]
    plants: Plants,
    /// Controllers: a name, both, all (default), or a comma-separated list.
    #[arg(long, alias = "controller", default_value = "all", value_parser = list_arg(skidlab_core::kinds::parse_controllers))]
    controllers: Controllers,
    /// Override the duration [s].
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Parallel jobs.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true)]
    jobs: usize,
    /// Markdown output file.
    #[arg(long)]
    out: PathBuf,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// URDF reading flags, for every robot compared (a `--wheel-radius` gives every robot that
    /// radius: compare robots that need different ones in separate runs).
    #[command(flatten)]
    urdf_args: skidlab::params::UrdfArgs,
}

fn cmd_compare(a: &CompareArgs) -> Result<(), Failure> {
    use skidlab::compare::{ComparePlan, compare, markdown};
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
    let robots: Vec<PathBuf> = match &a.robots {
        Some(r) => {
            let robots: Vec<PathBuf> = list(r).into_iter().map(PathBuf::from).collect();
            if robots.is_empty() {
                return Err(Failure::Input(
                    "error: invalid value `` for `--robots`: expected one or more URDF files"
                        .into(),
                ));
            }
            if let Some((p, why)) = robots
                .iter()
                .find_map(|p| skidlab_core::io::not_a_file(p).map(|w| (p, w)))
            {
                return Err(Failure::Input(format!(
                    "error: invalid value `{}` for `--robots`: {why}",
                    p.display()
                )));
            }
            robots
        }
        None => ["robots/p3at.urdf", "robots/husky.urdf"]
            .iter()
            .map(|r| skidlab::project::project_file(r, "--robots"))
            .collect::<Result<_, _>>()?,
    };
    let plan = ComparePlan {
        scenario: a.scenario.clone(),
        robots,
        urdf: a.urdf_args.clone(),
        terrains,
        plants: a.plants.0.clone(),
        controllers: a.controllers.0.clone(),
        duration_s: a.duration,
        jobs: a.jobs,
        command: std::env::args_os()
            .skip(1)
            .map(|a| a.to_string_lossy().into_owned())
            .collect(),
    };
    let rows = compare(&plan)?;
    let p = skidlab::output::write_atomic_for("--out", &a.out, markdown(&plan, &rows).as_bytes())?;
    skidlab::outln!("wrote {} ({} rows)", p.display(), rows.len());
    if let Some(j) = &a.json {
        let j = write_json_for("--json", j, &rows)?;
        skidlab::outln!("wrote {}", j.display());
    }
    let stopped: Vec<String> = rows
        .iter()
        .flat_map(|r| r.stopped.iter().cloned())
        .collect();
    exit_rule(
        &stopped,
        if a.json.is_some() {
            "the full diagnostics are in the JSON"
        } else {
            "add --json FILE for the full diagnostics"
        },
    )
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
    #[arg(long, allow_negative_numbers = true)]
    mu: Option<f64>,
    /// f_r override.
    #[arg(long, allow_negative_numbers = true)]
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
    #[arg(long, allow_negative_numbers = true)]
    duration: f64,
    /// Tilt the ground plane by this angle [deg], 0 to 45 (issue 17; docs/terrain.md).
    #[arg(long, allow_negative_numbers = true)]
    slope: Option<f64>,
    /// With --slope: the direction of steepest ascent [deg] from the start heading (default
    /// 90: the vehicle starts across the slope, uphill to its left).
    #[arg(long, allow_negative_numbers = true, requires = "slope")]
    uphill: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Drivetrain of rapier's vehicle: `none` (each wheel on its own, default) or `chain` (the
    /// two wheels of a side chained), as the scenario key `[physics] side_coupling`.
    #[arg(long)]
    side_coupling: Option<skidlab_core::SideCoupling>,
    /// Rapier's internal PGS iterations per substep, 1 to 100 (default 1), as the scenario key
    /// `[physics] pgs_iterations`.
    #[arg(long)]
    pgs_iterations: Option<usize>,
    /// URDF reading flags.
    #[command(flatten)]
    urdf_args: skidlab::params::UrdfArgs,
}

fn parse_pair(flag: &str, s: &str) -> Result<[f64; 2], Failure> {
    let bad = || {
        Failure::Input(format!(
            "error: invalid value `{s}` for `{flag}`: expected two finite numbers L,R (e.g. 2,4)"
        ))
    };
    let (a, b): (f64, f64) = skidlab::bounds::split_two(s, ',').ok_or_else(bad)?;
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    Ok([a, b])
}

fn cmd_drive(a: &DriveArgs) -> Result<(), Failure> {
    use skidlab::drive::{DriveInput, table};
    use skidlab_core::Material;
    let mut m = match (&a.terrain, a.mu) {
        (Some(t), _) => Material::preset(t).ok_or_else(|| {
            Failure::Input(format!(
                "error: invalid value `{t}` for `--terrain`: expected one of {}",
                Material::preset_names().join(", ")
            ))
        })?,
        (None, Some(mu)) => {
            if !(mu.is_finite() && (0.0..=skidlab::bounds::MAX_MU).contains(&mu)) {
                return Err(Failure::Input(format!(
                    "error: invalid value `{}` for `--mu`: expected a friction coefficient in [0, 10]",
                    short(mu)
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
        let f_max = skidlab_core::terrain::MAX_F_R;
        if !(f.is_finite() && (0.0..=f_max).contains(&f)) {
            return Err(Failure::Input(format!(
                "error: invalid value `{}` for `--f-r`: expected a rolling-resistance coefficient in [0, {}] (real grounds are below about 0.3)",
                short(f),
                short(f_max)
            )));
        }
        m.f_r = f;
    }
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 1e5) {
        return Err(Failure::Input(format!(
            "error: invalid value `{}` for `--duration`: expected 0 < S <= 1e5",
            short(a.duration)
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
    let (_, vehicle) = skidlab_urdf::load_vehicle_with(&a.robot, &a.urdf_args.load_options()?)?;
    skidlab::params::print_warnings(&vehicle);
    let slope = match a.slope {
        None => skidlab_core::Slope::FLAT,
        Some(angle) => {
            let angle = skidlab::bounds::slope_flag(angle)?;
            let uphill = a.uphill.unwrap_or(90.0);
            if !uphill.is_finite() {
                return Err(Failure::Input(format!(
                    "error: invalid value `{}` for `--uphill`: expected a finite angle in degrees",
                    short(uphill)
                )));
            }
            skidlab_core::Slope::new(angle.to_radians(), uphill.to_radians())
                .map_err(|e| Failure::Input(format!("error: --slope: {e}")))?
        }
    };
    let mut physics = skidlab_physics::RapierOptions::default();
    if let Some(c) = a.side_coupling {
        physics.side_coupling = skidlab::spec::rapier_side_coupling(c);
    }
    if let Some(n) = a.pgs_iterations {
        let range = skidlab_scenario::PGS_ITERATIONS;
        if !range.contains(&n) {
            return Err(Failure::Input(format!(
                "error: invalid value `{n}` for `--pgs-iterations`: expected {} to {}",
                range.start(),
                range.end()
            )));
        }
        physics.pgs_iterations = n;
    }
    let r = skidlab::drive::drive_on_slope(&vehicle, m, input, a.duration, 1e-3, slope, &physics)?;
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

/// The scenario overrides that `run` and `validate` share.
#[derive(Debug, clap::Args)]
struct ScenarioOverrides {
    /// Override the scenario's robot URDF.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Override the terrain's base μ.
    #[arg(long, allow_negative_numbers = true)]
    mu: Option<f64>,
    /// Override the duration [s].
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Tilt the ground plane by this angle [deg], 0 to 45: `[terrain.slope] angle_deg`, or a
    /// slope rising along +x with the slope model where the scenario has none.
    #[arg(long, allow_negative_numbers = true)]
    slope: Option<f64>,
}

impl ScenarioOverrides {
    /// These four as [`Overrides`], the rest left unset.
    fn overrides(&self) -> Overrides {
        Overrides {
            robot: self.robot.clone(),
            mu: self.mu,
            duration_s: self.duration,
            slope_deg: self.slope,
            ..Default::default()
        }
    }
}

#[derive(Debug, clap::Args)]
struct ValidateArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Write the full report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Plant to validate: rapier (default), planar or reduced.
    #[arg(long, default_value = "rapier", value_parser = one_plant_arg)]
    plant: PlantKind,
    /// Controller driving the run (default `robust`, which tracks on every preset, so the
    /// validator sees the manoeuvre the scenario asks for); any name of `run --controller`
    /// but the lists.
    #[arg(long, value_parser = one_controller_arg)]
    controller: Option<ControllerChoice>,
    /// --robot, --mu, --duration, --slope.
    #[command(flatten)]
    over: ScenarioOverrides,
    /// Override the reference speed [m/s].
    #[arg(long, allow_negative_numbers = true)]
    speed: Option<f64>,
    /// Recording of the validated run with the validator's stream: --save FILE.rrd |
    /// --connect [URL] | --spawn.
    #[command(flatten)]
    record: skidlab_viz::RecordArgs,
    /// URDF reading flags.
    #[command(flatten)]
    urdf_args: skidlab::params::UrdfArgs,
}

#[derive(Debug, clap::Args)]
struct SweepArgs {
    /// Scenario file (not needed with --merge).
    #[arg(required_unless_present = "merge")]
    scenario: Option<PathBuf>,
    /// μ grid A:B:STEP.
    #[arg(long, required_unless_present = "merge", allow_hyphen_values = true)]
    mu: Option<String>,
    /// Reference speed grid A:B:STEP [m/s] (default: the scenario's speed).
    #[arg(long, conflicts_with_all = ["slope", "roughness"], allow_hyphen_values = true)]
    speed: Option<String>,
    /// Slope angle grid A:B:STEP [deg], 0 to 45: `[terrain.slope] angle_deg` of every case
    /// (a slope rising along +x where the scenario has none); the map's vertical axis.
    #[arg(long, conflicts_with = "roughness", allow_hyphen_values = true)]
    slope: Option<String>,
    /// RMS height grid A:B:STEP [m] of the scenario's rough ground (`[terrain.ground] kind =
    /// "rough"`: its correlation length, seed and extent stay); the map's vertical axis.
    #[arg(long, allow_hyphen_values = true)]
    roughness: Option<String>,
    /// Parallel jobs.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    jobs: usize,
    /// Output folder (sweep.csv, validity.png).
    #[arg(long)]
    out: PathBuf,
    /// Run only shard I of N (cases with index ≡ I mod N, 0 <= I < N).
    #[arg(long, allow_hyphen_values = true)]
    shard: Option<String>,
    /// Join the sweep.csv of these shard folders into --out instead of running.
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
    /// Plant: rapier (default), planar or reduced.
    #[arg(long, default_value = "rapier", value_parser = one_plant_arg)]
    plant: PlantKind,
    /// Controllers whose final tracking error is reported (comma-separated; default
    /// robust,adaptive,state-feedback).
    #[arg(long, alias = "controllers", default_value = "robust,adaptive,state-feedback", value_parser = list_arg(skidlab_core::kinds::parse_controllers))]
    controller: Controllers,
    /// Controller of the validated run (default: the first of --controller).
    #[arg(long, value_parser = one_controller_arg)]
    validate_with: Option<ControllerChoice>,
    /// Override the duration of every case [s].
    #[arg(long, allow_negative_numbers = true)]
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
    /// Plant(s): reduced, planar, rapier, all, or a comma-separated list (default: the
    /// scenario's `sim.plants`).
    #[arg(long, alias = "plants", value_parser = list_arg(skidlab_core::kinds::parse_plants))]
    plant: Option<Plants>,
    /// Controller(s): adaptive, state-feedback, robust, cascade, dob, integral, icr-adaptive,
    /// both, all, a comma-separated list, or exec:COMMAND (an external process speaking
    /// docs/controller-protocol.md); default: the scenario's `controller.names`.
    #[arg(long, alias = "controllers", value_parser = list_arg(skidlab_core::kinds::parse_controllers))]
    controller: Option<Controllers>,
    /// Output folder for metrics.json and timeseries.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// --robot, --mu, --duration, --slope.
    #[command(flatten)]
    over: ScenarioOverrides,
    /// Override the seed (a whole number from 0 to 2^64 − 1).
    #[arg(long, allow_negative_numbers = true, value_parser = seed_arg)]
    seed: Option<u64>,
    /// Controller's μ belief as a factor of the terrain's μ (e.g. 1.2 = 20 % high).
    #[arg(long, allow_negative_numbers = true)]
    mu_belief: Option<f64>,
    /// Override the reference speed [m/s] (a circle's rate becomes speed / radius).
    #[arg(long, allow_negative_numbers = true)]
    speed: Option<f64>,
    /// Override the terrain with a preset (asphalt, wet, gravel, grass, snow, ice).
    #[arg(long)]
    terrain: Option<String>,
    /// Recording: --save FILE.rrd | --connect [URL] | --spawn (none: nothing is recorded). The
    /// rapier runs of a recording carry the validator's stream (verdicts, predictions).
    #[command(flatten)]
    record: skidlab_viz::RecordArgs,
    /// Attach the validator (spec sec. 8) to every run, analytic plants too: each run's
    /// verdicts go into metrics.json (`validation`) and into the recording if there is one.
    #[arg(long)]
    validate: bool,
    /// URDF reading flags.
    #[command(flatten)]
    urdf_args: skidlab::params::UrdfArgs,
}

/// `--seed`: a u64, with the range said when it is not one (clap's own "invalid digit found
/// in string" for `-1`).
fn seed_arg(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("a seed is a whole number from 0 to {}", u64::MAX))
}

fn print_summary(r: &RunReport) {
    print_table(r);
    let window = skidlab_sim::metrics::FINAL_WINDOW_S;
    if r.runs.iter().any(|x| x.metrics.t_end_s <= window + 1e-9) {
        skidlab::outln!(
            "note: final_err_m is the largest error over the last {} s; a run of {} s or less includes its start",
            short(window),
            short(window)
        );
    }
}

fn print_table(r: &RunReport) {
    // Columns as wide as the longest name (an external controller's command can be long).
    let width = |min: usize, name: fn(&skidlab::runner::RunRecord) -> &str| {
        r.runs
            .iter()
            .map(|x| name(x).chars().count())
            .fold(min, usize::max)
    };
    let wp = width(9, |x| x.plant.as_str());
    let wc = width(15, |x| x.controller.as_str());
    skidlab::outln!(
        "{:<wp$} {:<wc$} {:>11} {:>12} {:>11} {:>10} {:>11} {:>9}",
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
        let opt = |v: Option<f64>| v.map(|x| fixed(x, 4)).unwrap_or_else(|| "-".into());
        skidlab::outln!(
            "{:<wp$} {:<wc$} {:>11} {:>12.3e} {:>11} {:>10} {:>11} {:>9}",
            run.plant,
            run.controller,
            fixed(m.rms_error_m, 5),
            m.final_error_m,
            opt(m.overshoot_m),
            opt(m.settling_time_s),
            fixed(m.max_abs_torque_nm, 3),
            opt(m.x_icr_final_m)
        );
        if run.error.is_some() {
            skidlab::outln!("  ! {}", skidlab::runner::stop_line(run));
            // An external controller's diagnostic goes on past its first line (the line sent,
            // the reply, its stderr): shown here once, indented; the list at the end keeps one
            // line per run.
            if let (Some(e), Some(first)) = (&run.error, &run.stop_reason)
                && let Some(rest) = e.strip_prefix(first.as_str())
            {
                for l in rest.lines().filter(|l| !l.trim().is_empty()) {
                    skidlab::outln!("    {l}");
                }
            }
        }
    }
}

fn cmd_run(a: &RunArgs) -> Result<(), Failure> {
    // clap → overrides → resolve → build and run (in `run_matrix`) → outputs.
    let ov = Overrides {
        seed: a.seed,
        mu_belief_scale: a.mu_belief,
        speed_m_s: a.speed,
        terrain: a.terrain.clone(),
        plants: a.plant.as_ref().map(|p| p.0.clone()),
        controllers: a.controller.as_ref().map(|c| c.0.clone()),
        urdf: a.urdf_args.clone(),
        ..a.over.overrides()
    };
    skidlab::bounds::positive_flag("--record-every", a.record.record_every_s())?;
    if let Some(w) = a.record.unused_flags() {
        skidlab::output::warn_once(&w);
    }
    let spec = RunSpec::load(&a.scenario, &ov)?;
    skidlab::params::print_warnings(&spec.vehicle);
    for w in spec.advisories() {
        skidlab::output::warn_once(&w);
    }
    let mut files = a
        .out
        .as_deref()
        .map(|d| RunFiles::open("--out", d))
        .transpose()?;
    let (rec, rrd, no_viewer) = open_recording(&a.record)?;
    let outputs = MatrixOutputs {
        timeseries: files.as_mut().map(|f| &mut f.timeseries),
        recording: rec.as_ref(),
        validate: a.validate,
    };
    let (report, failed) = run_matrix(&spec, outputs);
    let failed = keep_finished_runs(&report, failed)?;
    // A viewer that does not answer must not cost the run's own outputs: they are written
    // first, its error is returned after them.
    let recorded = no_viewer
        .map_or(Ok(()), Err)
        .and(finish_recording(rec, rrd))
        .and(failed);
    print_summary(&report);
    if let Some(f) = files {
        let w = f.finish(&report)?;
        skidlab::outln!(
            "wrote {} and {}",
            w.metrics.display(),
            w.timeseries.display()
        );
    }
    all_of(recorded, stopped_early(&report, a.out.is_some()))
}

/// What to do when the run matrix ended on a failure: with no run finished there is nothing to
/// keep (the failure returns at once and no file is written); else the finished runs are
/// written first and the failure comes after them, saying so.
fn keep_finished_runs(
    report: &RunReport,
    failed: Option<Failure>,
) -> Result<Result<(), Failure>, Failure> {
    match failed {
        None => Ok(Ok(())),
        Some(f) if report.runs.is_empty() => Err(f),
        Some(f) => {
            let note = format!(
                "\n(the {} run(s) before it are written and kept)",
                report.runs.len()
            );
            Ok(Err(match f {
                Failure::Input(m) => Failure::Input(m + &note),
                Failure::Runtime(m) => Failure::Runtime(m + &note),
            }))
        }
    }
}

/// Both results: the first error, with the second's message appended when both failed.
fn all_of(a: Result<(), Failure>, b: Result<(), Failure>) -> Result<(), Failure> {
    match (a, b) {
        (Err(Failure::Runtime(x)), Err(y)) => Err(Failure::Runtime(format!("{x}\n{y}"))),
        (Err(x), _) => Err(x),
        (Ok(()), b) => b,
    }
}

/// What [`open_recording`] gives: the recording, the pending `--save` file, and the error of a
/// `--connect` viewer that does not answer (returned after the outputs).
type OpenedRecording = (
    Option<skidlab_viz::Recording>,
    Option<skidlab::output::PendingPath>,
    Option<Failure>,
);

/// Opens the recording of `--save/--connect/--spawn`. `--save` writes a temporary file beside
/// FILE.rrd, renamed into place by [`finish_recording`] once complete. A `--connect` viewer
/// that does not answer ([`skidlab_viz::probe_viewer`]) is left out: the command runs without
/// it and returns the third value, its error (exit 1), after writing its other outputs.
fn open_recording(args: &skidlab_viz::RecordArgs) -> Result<OpenedRecording, Failure> {
    let rrd = args
        .save
        .as_deref()
        .map(|p| skidlab::output::PendingPath::new_for("--save", p))
        .transpose()?;
    let mut record = args.clone();
    if let Some(p) = &rrd {
        record.save = Some(p.path().to_path_buf());
    }
    let mut no_viewer = None;
    if let Some(url) = &args.connect
        && let Err(e) = skidlab_viz::probe_viewer(url, skidlab_viz::ANSWER_TIMEOUT)
    {
        skidlab::output::print_err(&format!(
            "warning: {e}; running without it (exit 1 at the end)\n"
        ));
        no_viewer = Some(viz_failure(e));
        record.connect = None;
    }
    if skidlab::runner::interrupted() {
        return Err(Failure::Runtime("error: interrupted by a signal".into()));
    }
    let rec = skidlab_viz::open_stream(&record, "skidlab").map_err(viz_failure)?;
    Ok((rec, rrd, no_viewer))
}

/// [`skidlab::output::finish_recording`], saying the file it wrote.
fn finish_recording(
    rec: Option<skidlab_viz::Recording>,
    rrd: Option<skidlab::output::PendingPath>,
) -> Result<(), Failure> {
    if let Some(p) = skidlab::output::finish_recording(rec, rrd)? {
        skidlab::outln!("wrote {}", p.display());
    }
    Ok(())
}

/// The exit rule of every command that runs closed loops (`run`, `report`, `validate`,
/// `compare`, `sweep`; docs/exit-codes.md): exit 1 when a run under test stopped early
/// (diverged or interrupted), after every output is written, with one human line per such
/// run on stderr; the full diagnostic (state, last torques) is in metrics.json or the JSON.
/// `--allow-stopped` turns a divergence (not an interruption) into exit 0, lines kept.
fn exit_rule(lines: &[String], where_: &str) -> Result<(), Failure> {
    if lines.is_empty() {
        return Ok(());
    }
    const SHOWN: usize = 12;
    let mut text = lines
        .iter()
        .take(SHOWN)
        .map(|l| format!("  {}", l.replace('\n', "\n    ")))
        .collect::<Vec<_>>()
        .join("\n");
    if lines.len() > SHOWN {
        text.push_str(&format!("\n  ... and {} more", lines.len() - SHOWN));
    }
    let head = format!("{} run(s) stopped early ({where_})", lines.len());
    if ALLOW_STOPPED.load(std::sync::atomic::Ordering::Relaxed) && !skidlab::runner::interrupted() {
        skidlab::output::print_err(&format!(
            "note: {head}; exit 0 because of --allow-stopped:\n{text}\n"
        ));
        return Ok(());
    }
    Err(Failure::Runtime(format!("error: {head}:\n{text}")))
}

/// [`exit_rule`] for the runs of a report.
fn stopped_early(report: &RunReport, wrote_metrics: bool) -> Result<(), Failure> {
    let failed: Vec<String> = report
        .runs
        .iter()
        .filter(|r| r.error.is_some())
        .map(skidlab::runner::stop_line)
        .collect();
    let where_ = if wrote_metrics {
        "the full diagnostics are in metrics.json"
    } else {
        "add --out DIR for the full diagnostics in DIR/metrics.json"
    };
    exit_rule(&failed, where_)
}

fn cmd_validate(a: &ValidateArgs) -> Result<(), Failure> {
    let ov = Overrides {
        speed_m_s: a.speed,
        urdf: a.urdf_args.clone(),
        ..a.over.overrides()
    };
    let spec = RunSpec::load(&a.scenario, &ov)?;
    skidlab::params::print_warnings(&spec.vehicle);
    let ctl = a
        .controller
        .clone()
        .unwrap_or(ControllerKind::Robust.into());
    // About the controller validate runs, not the scenario's list.
    for w in spec.advisories_for(std::slice::from_ref(&ctl)) {
        skidlab::output::warn_once(&w);
    }
    if let Some(p) = &a.json {
        check_target("--json", p)?;
    }
    skidlab::bounds::positive_flag("--record-every", a.record.record_every_s())?;
    if let Some(w) = a.record.unused_flags() {
        skidlab::output::warn_once(&w);
    }
    let (rec, rrd, no_viewer) = open_recording(&a.record)?;
    let v = skidlab::validate::validate_recorded(&spec, a.plant, &ctl, rec.as_ref())?;
    let recorded = no_viewer
        .map_or(Ok(()), Err)
        .and(finish_recording(rec, rrd));
    skidlab::out!("{}", skidlab::validate::table(&v));
    if let Some(p) = &a.json {
        let p = write_json_for("--json", p, &v)?;
        skidlab::outln!("wrote {}", p.display());
    }
    let stopped = match &v.run.error {
        None => Ok(()),
        Some(_) => exit_rule(
            &[skidlab::runner::stop_line(&v.run)],
            if a.json.is_some() {
                "the validated run; the full diagnostic is in the JSON"
            } else {
                "the validated run; add --json FILE for the full diagnostic"
            },
        ),
    };
    all_of(recorded, stopped)
}

fn cmd_sweep(a: &SweepArgs) -> Result<(), Failure> {
    use skidlab::sweep::{Axis, GridRange, SweepPlan, grid, merge, parse_shard, sweep_counted};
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
    let second = [
        (Axis::Speed, "--speed", &a.speed),
        (Axis::Slope, "--slope", &a.slope),
        (Axis::Roughness, "--roughness", &a.roughness),
    ]
    .into_iter()
    .find_map(|(axis, flag, v)| v.as_deref().map(|v| (axis, flag, v)))
    .map(|(axis, flag, v)| GridRange::parse(flag, v).map(|r| (axis, r)))
    .transpose()?;
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    let sc = skidlab_scenario::Scenario::load(scenario)?;
    let spec = skidlab::resolve(
        &sc,
        &Overrides {
            duration_s: a.duration,
            ..Default::default()
        },
    )?;
    let controllers = a.controller.0.clone();
    let validate_with = match &a.validate_with {
        Some(c) => c.clone(),
        None => controllers[0].clone(),
    };
    let cases = grid(&mu, second.as_ref().map(|(axis, r)| (*axis, r)));
    // The grid's ends through the same checks as a run (μ, angle range, a rough ground to
    // scale) before any case runs.
    for c in [cases.first(), cases.last()].into_iter().flatten() {
        skidlab::resolve(
            &sc,
            &Overrides {
                duration_s: a.duration,
                mu: Some(c.mu),
                slope_deg: c.slope_deg,
                rough_rms_m: c.rough_rms_m,
                vehicle: Some(spec.loaded_vehicle()),
                ..Default::default()
            },
        )?;
    }
    let plan = SweepPlan {
        plant: a.plant,
        validate_with,
        controllers,
        jobs: a.jobs,
        shard,
        duration_s: a.duration,
        restart: a.restart,
    };
    let t0 = std::time::Instant::now();
    let c = sweep_counted(&sc, &spec, &cases, &plan, &a.out)?;
    let secs = t0.elapsed().as_secs_f64();
    // A sweep stopped by a signal before its first case has nothing to draw.
    if c.left() == 0 || c.already_done + c.ran > 0 {
        let png = skidlab::sweep::write_validity_map(&c.path, &a.out.join("validity.png"))?;
        skidlab::outln!("wrote {}", png.display());
    }
    let of = if c.cases == cases.len() {
        format!("{} cases", c.cases)
    } else {
        format!("{} cases (shard of {})", c.cases, cases.len())
    };
    if c.ran == 0 && c.left() == 0 {
        skidlab::outln!(
            "{} of {of} already done, nothing to run; wrote {}",
            c.already_done,
            c.path.display()
        );
    } else {
        let before = if c.already_done > 0 {
            format!(" ({} already done)", c.already_done)
        } else {
            String::new()
        };
        skidlab::outln!(
            "ran {} of {of}{before} in {secs:.1} s ({:.3} cases/s, {} jobs); wrote {}",
            c.ran,
            c.ran as f64 / secs.max(1e-9),
            a.jobs,
            c.path.display()
        );
    }
    if c.left() > 0 {
        return Err(Failure::Runtime(format!(
            "error: interrupted by a signal: {} of {of} not run; the same command resumes the sweep",
            c.left()
        )));
    }
    exit_rule(
        &c.stopped,
        "their rows have completed = false or a NaN final error; `skidlab validate SCENARIO --mu M --controller NAME` (with the case's --speed or --slope) gives one case's diagnostic",
    )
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
    ALLOW_STOPPED.store(cli.allow_stopped, std::sync::atomic::Ordering::Relaxed);
    skidlab::output::set_follow_symlinks(cli.follow_symlinks);
    if let Some(n) = cli.max_steps {
        skidlab::bounds::set_max_steps(n);
    }
    let res = match &cli.cmd {
        Cmd::Params {
            urdf,
            json,
            write_urdf,
            urdf_args,
        } => skidlab::params::params_command(urdf, *json, urdf_args, write_urdf.as_deref()),
        Cmd::Check { scenario } => RunSpec::load(scenario, &Overrides::default()).map(|s| {
            for w in s.advisories() {
                skidlab::output::warn_once(&w);
            }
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
