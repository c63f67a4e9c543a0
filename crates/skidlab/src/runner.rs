//! Runs the plant × controller matrix of a scenario and collects `metrics.json` records.

use std::io::Write;

use serde::Serialize;
use skidlab_core::{ControllerChoice, Plant, PlantKind};
use skidlab_sim::{Flow, MetricsObserver, Observer, SampleRecord, run};

use crate::error::Failure;
use crate::output::AtomicFile;
use crate::spec::RunSpec;

/// One run of `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    /// Plant name.
    pub plant: String,
    /// Controller name.
    pub controller: String,
    /// Estimator name.
    pub estimator: String,
    /// d0 [m].
    pub d0_m: f64,
    /// η1 floor in α⁻¹ [m/s].
    pub eta1_min_m_s: f64,
    /// Terrain base μ.
    pub mu: f64,
    /// Controller's μ belief.
    pub mu_belief: f64,
    /// Metrics.
    #[serde(flatten)]
    pub metrics: skidlab_sim::Metrics,
    /// Divergence diagnostic, if the run stopped early: the full message with the state.
    pub error: Option<String>,
    /// Why the run stopped early, in one human line (`tilt 60.1° > 60°`); absent when it
    /// completed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
    /// The validator's report (spec sec. 8), for a run that had the validator attached
    /// (`run --validate`, or a rapier run into a recording).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<skidlab_validate::ValidationReport>,
}

impl RunRecord {
    /// Why the run stopped early: its one-line `stop_reason`, else its `error`; `None` for a
    /// run that completed.
    pub fn stop_why(&self) -> Option<&str> {
        self.stop_reason.as_deref().or(self.error.as_deref())
    }
}

/// One human line for a run that stopped early: `rapier / adaptive stopped at 15.9 s: tilt
/// 60.1° > 60°` (its `stop_reason`), without the state dump that `metrics.json` keeps in
/// `error`.
pub fn stop_line(r: &RunRecord) -> String {
    let why = r.stop_why().unwrap_or("completed");
    format!(
        "{} / {} stopped at {:.1} s: {why}",
        r.plant, r.controller, r.metrics.t_end_s
    )
}

/// All runs of a command.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Scenario path.
    pub scenario: String,
    /// Scenario name.
    pub name: Option<String>,
    /// Robot URDF.
    pub robot: String,
    /// The xacro arguments of a xacro robot (absent for a plain URDF or none given).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub xacro_args: std::collections::BTreeMap<String, String>,
    /// Derived vehicle parameters.
    pub params: skidlab_urdf::ParamsReport,
    /// Seed.
    pub seed: u64,
    /// skidlab version.
    pub skidlab_version: String,
    /// Runs, one per plant × controller.
    pub runs: Vec<RunRecord>,
}

/// CSV columns of `timeseries.csv`.
pub const TIMESERIES_HEADER: &[&str] = &[
    "t_s",
    "plant",
    "controller",
    "x_m",
    "y_m",
    "theta_rad",
    "vx_m_s",
    "vy_m_s",
    "omega_rad_s",
    "zeta_x_m",
    "zeta_y_m",
    "ref_x_m",
    "ref_y_m",
    "error_m",
    "zeta_hat_x_m",
    "zeta_hat_y_m",
    "zeta_d1_hat_x_m_s",
    "zeta_d1_hat_y_m_s",
    "zeta_d2_hat_x_m_s2",
    "zeta_d2_hat_y_m_s2",
    "eta1_m_s",
    "eta2_m_s",
    "xi_m_s2",
    "tau_l_nm",
    "tau_r_nm",
    "saturated",
    "k_x_pos",
    "k_x_vel",
    "k_x_acc",
    "k_y_pos",
    "k_y_vel",
    "k_y_acc",
    "ref_d1_x_m_s",
    "ref_d1_y_m_s",
    "ref_d2_x_m_s2",
    "ref_d2_y_m_s2",
    "channels",
];

/// Set by SIGINT / SIGTERM (see [`install_interrupt_handler`]); every run stops at its next
/// sample (a physics plant within a few sub-steps, through [`skidlab_core::stop`]) and writes
/// complete outputs.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// After a first signal, how long the process may take to write its outputs and exit before
/// it is ended without them (a safety net for a wait that cannot be interrupted, e.g. a
/// library call); a second signal ends it at once. Exit code [`FORCED_EXIT_CODE`].
pub const INTERRUPT_GRACE: std::time::Duration = std::time::Duration::from_secs(20);

/// Exit code of a process ended by the safety net of [`INTERRUPT_GRACE`] or by a second
/// signal (128 + SIGINT, as shells report it).
pub const FORCED_EXIT_CODE: i32 = 130;

/// Signals within this time of the first count as that one: GNU `timeout` (and a kill of the
/// process group) delivers one SIGTERM to the process and one to its group, 0.3 ms apart, and
/// that is not a user pressing Ctrl-C twice.
pub const SAME_SIGNAL_WINDOW: std::time::Duration = std::time::Duration::from_millis(500);

static FIRST_SIGNAL: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();

/// Installs the Ctrl-C / SIGTERM handler: the first signal sets [`INTERRUPTED`] and
/// [`skidlab_core::stop::request_stop`] and starts the [`INTERRUPT_GRACE`] safety net; a
/// second one, more than [`SAME_SIGNAL_WINDOW`] after it, exits at once. Either way out kills
/// the external controllers' process groups first. Idempotent in effect: a second install
/// fails quietly.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        let now = std::time::Instant::now();
        let first = *FIRST_SIGNAL.get_or_init(|| now);
        request_interrupt();
        if first == now {
            std::thread::spawn(|| {
                std::thread::sleep(INTERRUPT_GRACE);
                crate::output::print_err(&format!(
                    "error: still not stopped {} s after the signal; exiting without waiting for the remaining outputs\n",
                    INTERRUPT_GRACE.as_secs()
                ));
                skidlab_core::process::kill_registered_groups();
                std::process::exit(FORCED_EXIT_CODE);
            });
        } else if now.duration_since(first) > SAME_SIGNAL_WINDOW {
            crate::output::print_err("error: second signal; exiting at once\n");
            skidlab_core::process::kill_registered_groups();
            std::process::exit(FORCED_EXIT_CODE);
        }
    });
}

/// Does what a first signal does (without the safety net): every run stops soon and writes
/// its outputs.
pub fn request_interrupt() {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
    skidlab_core::stop::request_stop();
}

/// True once a signal asked the runs to stop.
pub fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) || skidlab_core::stop::stop_requested()
}

/// Stops a run when [`INTERRUPTED`] is set.
struct InterruptObserver;

impl Observer for InterruptObserver {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        if interrupted() {
            Flow::Stop(format!(
                "interrupted by a signal at t = {} s",
                skidlab_core::num::rounded(rec.t_s, 6)
            ))
        } else {
            Flow::Continue
        }
    }
}

/// Number of numeric columns of a `timeseries.csv` row after `t_s`, `plant` and `controller`
/// (and before `channels`).
pub const TIMESERIES_NUMBERS: usize = 33;
// t_s, plant, controller, the numbers, channels.
const _: () = assert!(TIMESERIES_HEADER.len() == 4 + TIMESERIES_NUMBERS);

/// The numeric columns of one `timeseries.csv` row, in [`TIMESERIES_HEADER`] order from `x_m`
/// to the reference's second derivative (the CSV and the Python package's arrays both use it).
pub fn timeseries_numbers(rec: &SampleRecord<'_>, d0_m: f64) -> [f64; TIMESERIES_NUMBERS] {
    let t = rec.truth;
    let tr = rec.trace;
    let rf = rec.reference;
    let z = t.output_point(d0_m);
    let err = (z[0] - rf.p_m[0]).hypot(z[1] - rf.p_m[1]);
    [
        t.x_m,
        t.y_m,
        t.theta_rad,
        t.vx_m_s,
        t.vy_m_s,
        t.omega_rad_s,
        z[0],
        z[1],
        rf.p_m[0],
        rf.p_m[1],
        err,
        tr.zeta_hat_m[0],
        tr.zeta_hat_m[1],
        tr.zeta_d1_hat_m_s[0],
        tr.zeta_d1_hat_m_s[1],
        tr.zeta_d2_hat_m_s2[0],
        tr.zeta_d2_hat_m_s2[1],
        tr.eta1_m_s,
        tr.eta2_m_s,
        tr.xi_m_s2,
        rec.tau.tau_l_nm,
        rec.tau.tau_r_nm,
        if rec.saturated { 1.0 } else { 0.0 },
        tr.k_gain[0][0],
        tr.k_gain[0][1],
        tr.k_gain[0][2],
        tr.k_gain[1][0],
        tr.k_gain[1][1],
        tr.k_gain[1][2],
        rf.d1_m_s[0],
        rf.d1_m_s[1],
        rf.d2_m_s2[0],
        rf.d2_m_s2[1],
    ]
}

/// Writes every n-th sample of a run as CSV rows, straight to the output file (constant memory
/// on long runs).
struct CsvObserver<W: Write> {
    w: csv::Writer<W>,
    plant: String,
    controller: String,
    every: u64,
    d0_m: f64,
}

impl<W: Write> Observer for CsvObserver<W> {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        if !rec.k.is_multiple_of(self.every) {
            return Flow::Continue;
        }
        let nums = timeseries_numbers(rec, self.d0_m);
        let csv = skidlab_core::num::csv;
        let mut row = vec![csv(rec.t_s), self.plant.clone(), self.controller.clone()];
        row.extend(nums.iter().map(|&v| csv(v)));
        // The controller's named channels, `name=value` joined by `;` (empty if none).
        row.push(
            rec.channels
                .iter()
                .map(|(n, v)| format!("{n}={}", csv(*v)))
                .collect::<Vec<_>>()
                .join(";"),
        );
        match self.w.write_record(&row) {
            Ok(()) => Flow::Continue,
            Err(e) => Flow::Stop(format!("cannot write timeseries row: {e}")),
        }
    }
}

/// Runs one plant × controller with extra observers (validator, recorder) and returns its
/// `metrics.json` record.
pub fn run_single(
    spec: &RunSpec,
    plant_kind: PlantKind,
    plant: &mut dyn Plant,
    controller: &ControllerChoice,
    extra: &mut [&mut dyn Observer],
) -> Result<RunRecord, Failure> {
    let ctl = spec.make_controller(controller)?;
    run_with(spec, plant_kind, plant, ctl, &controller.name(), extra)
}

/// [`run_single`] with a controller already built (a user's `impl Controller`, or an external
/// process), recorded under `ctl_name`.
pub fn run_with(
    spec: &RunSpec,
    plant_kind: PlantKind,
    plant: &mut dyn Plant,
    mut ctl: Box<dyn skidlab_core::Controller>,
    ctl_name: &str,
    extra: &mut [&mut dyn Observer],
) -> Result<RunRecord, Failure> {
    let mut sensor = spec.make_sensor();
    let mut metrics = MetricsObserver::new(
        spec.d0_m,
        spec.sim.sample_period_s,
        spec.trajectory.circle(),
    );
    let mut stop = InterruptObserver;
    let outcome = {
        let mut obs: Vec<&mut dyn Observer> = vec![&mut metrics, &mut stop];
        for o in extra.iter_mut() {
            obs.push(&mut **o);
        }
        run(
            plant,
            &mut sensor,
            ctl.as_mut(),
            &spec.trajectory,
            &spec.sim,
            &mut obs,
        )
    };
    let error = outcome
        .error
        .as_ref()
        .map(|e| e.to_string())
        .or(outcome.stopped.clone());
    let stop_reason = outcome
        .error
        .as_ref()
        .map(|e| e.summary())
        .or(outcome.stopped.clone());
    let metrics = metrics
        .metrics()
        .cloned()
        .ok_or_else(|| Failure::Runtime("metrics missing".into()))?;
    Ok(RunRecord {
        plant: plant_kind.name().to_string(),
        controller: ctl_name.to_string(),
        estimator: ctl.estimator_name().to_string(),
        d0_m: spec.d0_m,
        eta1_min_m_s: spec.eta1_min_m_s,
        mu: spec.terrain.mu,
        mu_belief: spec.nominal.mu,
        metrics,
        error,
        stop_reason,
        validation: None,
    })
}

/// The report header of a run spec with the given runs.
pub fn report(spec: &RunSpec, runs: Vec<RunRecord>) -> RunReport {
    RunReport {
        scenario: spec.scenario_path.display().to_string(),
        name: spec.scenario_name.clone(),
        robot: spec.robot_path.display().to_string(),
        xacro_args: spec.xacro_args.iter().cloned().collect(),
        params: spec.vehicle.report(),
        seed: spec.seed,
        skidlab_version: env!("CARGO_PKG_VERSION").to_string(),
        runs,
    }
}

/// Where the runs of a matrix write: the time series, a rerun recording, both or neither.
#[derive(Debug, Default)]
pub struct MatrixOutputs<'a> {
    /// `timeseries.csv`, written as the runs go.
    pub timeseries: Option<&'a mut AtomicFile>,
    /// A rerun recording; each run gets its own recorder, and its physics runs the validator
    /// streaming into it ([`crate::validate::StreamedValidator`]).
    pub recording: Option<&'a skidlab_viz::Recording>,
    /// Attach the validator to every run (`--validate`): its report goes into the run's
    /// `validation`, and into the recording if there is one.
    pub validate: bool,
}

/// Writes the header of `timeseries.csv`.
pub fn write_timeseries_header(f: &mut AtomicFile) -> Result<(), Failure> {
    writeln!(f.writer(), "{}", TIMESERIES_HEADER.join(",")).map_err(ts_err)
}

fn ts_err(e: std::io::Error) -> Failure {
    Failure::Runtime(format!("error: cannot write timeseries: {e}"))
}

/// One run of `controller` (already built, named `ctl_name`) on a fresh plant of `plant_kind`,
/// with the outputs' observers attached: CSV rows into `timeseries` (after its header) and a
/// recorder into `recording` (drawing `reference_xy_m`).
pub fn run_one(
    spec: &RunSpec,
    plant_kind: PlantKind,
    controller: Box<dyn skidlab_core::Controller>,
    ctl_name: &str,
    out: &mut MatrixOutputs<'_>,
    reference_xy_m: &[[f64; 2]],
) -> Result<RunRecord, Failure> {
    let mut plant = spec.make_plant(plant_kind)?;
    let mut recorder = match out.recording {
        Some(r) => Some(spec.rerun_recorder(r, plant_kind.name(), ctl_name, reference_xy_m)?),
        None => None,
    };
    let mut csv_obs = out.timeseries.as_deref_mut().map(|f| CsvObserver {
        w: csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(f.writer()),
        plant: plant_kind.name().to_string(),
        controller: ctl_name.to_string(),
        every: spec.timeseries_every,
        d0_m: spec.d0_m,
    });
    let physics = plant_kind == PlantKind::Rapier;
    let mut validator = (out.validate || (physics && out.recording.is_some())).then(|| {
        crate::validate::StreamedValidator::new(
            spec.make_validator(),
            out.recording
                .map(|r| skidlab_viz::ValidationLogger::new(r, plant_kind.name(), ctl_name)),
        )
    });
    let mut extra: Vec<&mut dyn Observer> = Vec::new();
    if let Some(o) = csv_obs.as_mut() {
        extra.push(o);
    }
    if let Some(o) = recorder.as_mut() {
        extra.push(o);
    }
    if let Some(o) = validator.as_mut() {
        extra.push(o);
    }
    let mut rec = run_with(
        spec,
        plant_kind,
        plant.as_mut(),
        controller,
        ctl_name,
        &mut extra,
    )?;
    if let Some(mut o) = csv_obs {
        o.w.flush().map_err(ts_err)?;
    }
    rec.validation = validator.and_then(|v| v.validator.report().cloned());
    Ok(rec)
}

/// Runs every plant × controller of the spec's matrix into the outputs. Runs are independent:
/// a diverging run is recorded with its diagnostic and the others still run. A signal stops
/// the current run and skips the rest. A run that cannot be built or written (a vehicle that
/// does not settle on its ground, a controller that cannot start, a full disk) ends the
/// matrix: the report of the runs before it comes back with the failure, so that they can
/// still be written.
pub fn run_matrix(spec: &RunSpec, out: MatrixOutputs<'_>) -> (RunReport, Option<Failure>) {
    let mut runs = Vec::new();
    let failure = run_matrix_into(spec, out, &mut runs).err();
    (report(spec, runs), failure)
}

fn run_matrix_into(
    spec: &RunSpec,
    mut out: MatrixOutputs<'_>,
    runs: &mut Vec<RunRecord>,
) -> Result<(), Failure> {
    if let Some(f) = out.timeseries.as_deref_mut() {
        write_timeseries_header(f)?;
    }
    let reference = match out.recording {
        Some(_) => spec.reference_polyline_m(),
        None => Vec::new(),
    };
    if let Some(r) = out.recording {
        let names: Vec<(&str, String)> = spec
            .plants
            .iter()
            .flat_map(|p| spec.controllers.iter().map(move |c| (p.name(), c.name())))
            .collect();
        let runs: Vec<(&str, &str)> = names.iter().map(|(p, c)| (*p, c.as_str())).collect();
        r.send_layout(&runs, &spec.make_validator().names())
            .map_err(|e| Failure::Runtime(format!("error: cannot record: {e}")))?;
    }
    for &plant_kind in &spec.plants {
        for ctl in &spec.controllers {
            // Name the run whose controller could not be built (every plant starts its own).
            let c = spec.make_controller(ctl).map_err(|f| {
                let on = format!(" (for the {} / {} run)", plant_kind.name(), ctl.name());
                // After the first line: a diagnostic goes on with what was sent and stderr.
                let name = |m: String| match m.split_once('\n') {
                    Some((first, rest)) => format!("{first}{on}\n{rest}"),
                    None => m + &on,
                };
                match f {
                    Failure::Input(m) => Failure::Input(name(m)),
                    Failure::Runtime(m) => Failure::Runtime(name(m)),
                }
            })?;
            runs.push(run_one(
                spec,
                plant_kind,
                c,
                &ctl.name(),
                &mut out,
                &reference,
            )?);
            if interrupted() {
                return Ok(());
            }
        }
    }
    Ok(())
}
