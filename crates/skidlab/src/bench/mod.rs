//! `skidlab bench`: a quick performance report that runs anywhere in about a minute.
//!
//! It measures, in one process and one run (so that the ratios are meaningful on a noisy,
//! shared machine):
//! - µs per 1 ms physics step of each robot on rapier (imposed wheel speeds 2, 4 rad/s on
//!   asphalt: the `skidlab drive --wheel-speed 2,4` experiment that `bench/peer_mujoco.py`
//!   repeats in MuJoCo);
//! - µs per controller sample (estimator + linearisation + law) of the paper controller and
//!   of `robust`, replayed on the poses of a closed loop;
//! - the real-time factor (simulated s per wall s) of the scenario's closed loop (the 100 s
//!   paper circle) on each plant with the paper controller (`adaptive`) and `robust`;
//! - sweep throughput (cases/s) with 1 and 2 jobs on a small rapier grid, and their ratio;
//! - the cost of recording with rerun (`skidlab_viz`, a `--save` file sink in a temporary
//!   folder, as `skidlab run --save`): extra wall and CPU time, peak memory of the recorded
//!   100 s rapier run;
//! - peak memory (VmHWM of `/proc/self/status`; Linux only).
//!
//! Each target of `docs/performance.md` is reported with pass/fail ([`TargetCheck`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use skidlab_core::{Controller, Material, Plant, PoseSample, TerrainMap, WheelTorques};
use skidlab_models::Integrator;
use skidlab_physics::{DriveMode, PlanarPose, RapierOptions, RapierPlant};
use skidlab_sim::{Flow, Observer, SampleRecord};

use crate::error::Failure;

mod os;
mod table;
mod targets;

use crate::runner::run_single;
use crate::spec::{Overrides, RunSpec, resolve};
use crate::sweep::{GridRange, SweepPlan, grid, sweep};
pub use os::peak_rss_mb;
use os::{cpu_time_s, load_average, reset_peak_rss, thread_sched_s, with_sched_watch};
use skidlab_core::{ControllerChoice, PlantKind};
use skidlab_scenario::Scenario;
use targets::targets;

/// Integrators compared on the analytic plants (name, sub-step [s]), next to the scenario's
/// own: the same closed loop, its speed, and its distance from a reference solution.
pub const BENCH_INTEGRATORS: [(&str, f64); 5] = [
    ("ode3", 1e-4),
    ("ode3", 2e-4),
    ("rk4", 2.5e-4),
    ("rk4", 5e-4),
    ("ros2", 1e-3),
];
/// The reference solution of the integrator comparison: RK4 at 10 µs (its own error,
/// extrapolated from RK4's at 0.25 ms by the 4th power of the step ratio, is below 1e-12 m).
pub const REFERENCE_INTEGRATOR: (&str, f64) = ("rk4", 1e-5);

/// The paper's controller (the scenario's adaptive law).
pub const PAPER_CONTROLLER: &str = "adaptive";
/// Plants of the closed-loop measurement, in report order.
pub const BENCH_PLANTS: [&str; 3] = ["reduced", "planar", "rapier"];
/// Controllers of the closed-loop measurement, in report order.
pub const BENCH_CONTROLLERS: [&str; 2] = [PAPER_CONTROLLER, "robust"];
/// Controller of the recorded run: `robust` completes the 100 s paper circle on rapier (the
/// paper controller leaves the envelope there at t ≈ 16 s).
pub const RECORDING_CONTROLLER: &str = "robust";
/// Robots of the physics step measurement (`ROBOTS_DIR/NAME.urdf`).
pub const BENCH_ROBOTS: [&str; 2] = ["p3at", "husky"];
/// Imposed wheel speeds (left, right) [rad/s] of the physics step measurement.
pub const STEP_WHEEL_SPEEDS_RAD_S: [f64; 2] = [2.0, 4.0];

/// What `bench` measures and how long.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Scenario of the closed loops and the sweep (default `scenarios/paper-circle.toml`).
    pub scenario: PathBuf,
    /// Folder of `p3at.urdf` and `husky.urdf` for the physics step (default `robots`).
    pub robots_dir: PathBuf,
    /// Duration of the closed loops [s]; `None`: the scenario's (100 s for the paper circle).
    pub duration_s: Option<f64>,
    /// Timed physics steps per robot (default 4000, in batches of 200; the fastest batch is
    /// reported, and the median one, after 300 steps to reach the steady turn).
    pub physics_steps: usize,
    /// Cases of the sweep grid (μ = 0.5, 0.6, …; default 4: an even number keeps both jobs
    /// busy).
    pub sweep_cases: usize,
    /// Duration of each sweep case [s] (default 20).
    pub sweep_case_s: f64,
    /// Runs of each closed loop; the fastest is reported (default 2: the machine may be
    /// shared).
    pub repeats: usize,
    /// Only the physics step (what `bench/peer_mujoco.py` asks for).
    pub physics_only: bool,
    /// Skip the sweep.
    pub skip_sweep: bool,
    /// Skip the integrator comparison on the analytic plants.
    pub skip_integrators: bool,
    /// JSON of `bench/peer_mujoco.py` (`mujoco_step_us`), to compare the physics step with.
    pub mujoco_json: Option<PathBuf>,
    /// JSON of `python/bench_py.py --out` (`python_callback_samples_per_s`,
    /// `python_step_steps_per_s`): the Python package's routes, measured by the package.
    pub python_json: Option<PathBuf>,
    /// Measure the cost of recording (default true); false leaves `recording` `null`.
    pub record: bool,
    /// External controller of the pipe measurement (default: the Python PD law on D of
    /// `examples/controllers/pd_d.py`, run with `python3`); `None` skips it.
    pub pipe_controller: Option<String>,
}

/// The default external controller of the pipe measurement: `python3
/// examples/controllers/pd_d.py` from the working directory, else from the source tree this
/// binary was built from ([`crate::project::project_file`]).
pub fn default_pipe_controller() -> String {
    let p = crate::project::project_file("examples/controllers/pd_d.py", "--pipe-controller")
        .unwrap_or_else(|_| PathBuf::from("examples/controllers/pd_d.py"));
    format!("python3 '{}'", p.display())
}

/// Samples exchanged per framing in the pipe measurement (20 s of a 1 ms clock).
pub const PIPE_SAMPLES: u64 = 20_000;

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            scenario: PathBuf::from("scenarios/paper-circle.toml"),
            robots_dir: PathBuf::from("robots"),
            duration_s: None,
            physics_steps: 4000,
            sweep_cases: 4,
            sweep_case_s: 20.0,
            repeats: 2,
            physics_only: false,
            skip_sweep: false,
            skip_integrators: false,
            mujoco_json: None,
            python_json: None,
            record: true,
            pipe_controller: Some(default_pipe_controller()),
        }
    }
}

/// One closed-loop run.
#[derive(Debug, Clone, Serialize)]
pub struct LoopRun {
    /// Plant.
    pub plant: String,
    /// Controller.
    pub controller: String,
    /// Simulated time [s] (the last sample's).
    pub simulated_s: f64,
    /// Wall time [s], from building the plant to the metrics.
    pub wall_s: f64,
    /// Real-time factor: simulated s per wall s.
    pub rtf: f64,
    /// CPU time of the loop's thread [s] (Linux only).
    pub cpu_s: Option<f64>,
    /// Time the loop's thread was ready but another process held the CPU [s] (Linux only):
    /// the part of `wall_s` that the machine's other load added.
    pub cpu_wait_s: Option<f64>,
    /// Simulated s per CPU s: the real-time factor of an idle machine.
    pub rtf_cpu: Option<f64>,
    /// Wall time per control sample [µs].
    pub us_per_sample: f64,
    /// The run completed (no divergence).
    pub completed: bool,
    /// Final tracking error [m] (a sanity check that the loop did what it should).
    pub final_error_m: f64,
}

/// One analytic closed loop (paper controller) with another integrator.
#[derive(Debug, Clone, Serialize)]
pub struct IntegratorRun {
    /// Plant (`reduced` or `planar`).
    pub plant: String,
    /// Integrator name (`ode3`, `rk4`, `ros2`, `dopri5`).
    pub integrator: String,
    /// Sub-step [s] (`null` for `dopri5`).
    pub plant_step_s: Option<f64>,
    /// Right-hand-side evaluations per control sample (fixed-step methods).
    pub evaluations_per_sample: Option<usize>,
    /// The scenario's own setting.
    pub scenario_setting: bool,
    /// Real-time factor (fastest of the repeats).
    pub rtf: f64,
    /// Largest distance of the sampled position from the reference solution's over the run [m].
    pub max_position_deviation_m: f64,
    /// Final tracking error [m].
    pub final_error_m: f64,
}

/// What recording costs, on the scenario's rapier run with [`RECORDING_CONTROLLER`].
#[derive(Debug, Clone, Serialize)]
pub struct RecordingCost {
    /// Sink (`rerun --save FILE`, a temporary file removed afterwards).
    pub sink: String,
    /// Controller of the run.
    pub controller: String,
    /// Simulated time of the recorded run [s].
    pub simulated_s: f64,
    /// The recorded run completed.
    pub completed: bool,
    /// Wall time without recording [s].
    pub wall_s_plain: f64,
    /// Wall time with recording, including opening and flushing the sink [s].
    pub wall_s_recorded: f64,
    /// wall_s_recorded / wall_s_plain − 1.
    pub extra_wall_fraction: f64,
    /// Process CPU time (all threads) without recording [s].
    pub cpu_s_plain: f64,
    /// Process CPU time (all threads) with recording [s].
    pub cpu_s_recorded: f64,
    /// cpu_s_recorded / cpu_s_plain − 1 (recording threads included).
    pub extra_cpu_fraction: f64,
    /// Peak resident memory during the plain run [MB] (VmHWM reset before it; `null` where
    /// not measurable).
    pub peak_rss_mb_plain: Option<f64>,
    /// Peak resident memory during the recorded run [MB].
    pub peak_rss_mb_recorded: Option<f64>,
    /// Size of the recording [bytes].
    pub output_bytes: Option<u64>,
}

/// One target with its verdict.
#[derive(Debug, Clone, Serialize)]
pub struct TargetCheck {
    /// The measured quantity (its JSON key in this report).
    pub name: String,
    /// Measured value; `null` if not measured.
    pub value: Option<f64>,
    /// `>=` or `<=`.
    pub comparison: String,
    /// Threshold that passes.
    pub threshold: f64,
    /// A stretch goal, if any.
    pub goal: Option<f64>,
    /// Verdict; `null` when not measured.
    pub pass: Option<bool>,
    /// Goal reached (`null` without a goal or a value).
    pub goal_met: Option<bool>,
    /// The same quantity measured on CPU time instead of wall time (what an idle machine
    /// would give), where that applies.
    pub value_cpu: Option<f64>,
    /// Verdict of `value_cpu`.
    pub pass_cpu: Option<bool>,
    /// What qualifies the value (e.g. a closed loop that stopped early).
    pub note: Option<String>,
}

/// The report; every key carries its unit.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BenchReport {
    /// skidlab version.
    pub skidlab_version: String,
    /// Scenario of the closed loops.
    pub scenario: String,
    /// Logical CPUs available to this process.
    pub cpus: usize,
    /// 1-minute load average at the start (`/proc/loadavg`; noise context), Linux only.
    pub load_average_start: Option<f64>,
    /// Whole bench wall time [s].
    pub bench_wall_s: f64,
    /// µs per 1 ms physics step, P3-AT, wheel speeds 2, 4 rad/s on asphalt (fastest batch).
    pub physics_step_us_p3at: Option<f64>,
    /// The same for the Husky.
    pub physics_step_us_husky: Option<f64>,
    /// Median batch of the P3-AT step [µs] (what a typical step costs under this load).
    pub physics_step_us_p3at_median: Option<f64>,
    /// Median batch of the Husky step [µs].
    pub physics_step_us_husky_median: Option<f64>,
    /// µs per sample of the paper controller (STA estimator + α⁻¹, β + adaptive law).
    pub controller_us_adaptive: Option<f64>,
    /// µs per sample of `robust`.
    pub controller_us_robust: Option<f64>,
    /// Real-time factor of the closed loop, reduced plant, paper controller.
    pub rtf_reduced_adaptive: Option<f64>,
    /// Reduced plant, `robust`.
    pub rtf_reduced_robust: Option<f64>,
    /// Planar plant, paper controller.
    pub rtf_planar_adaptive: Option<f64>,
    /// Planar plant, `robust`.
    pub rtf_planar_robust: Option<f64>,
    /// Rapier plant, paper controller.
    pub rtf_rapier_adaptive: Option<f64>,
    /// Rapier plant, `robust`.
    pub rtf_rapier_robust: Option<f64>,
    /// Every closed-loop run.
    pub runs: Vec<LoopRun>,
    /// The analytic closed loops with other integrators ([`BENCH_INTEGRATORS`]) against a
    /// reference solution ([`REFERENCE_INTEGRATOR`]): what the speed target costs in accuracy.
    pub integrators: Vec<IntegratorRun>,
    /// Sweep cases (rapier, validated with `robust`).
    pub sweep_cases: Option<usize>,
    /// Simulated time per sweep case [s].
    pub sweep_case_s: Option<f64>,
    /// Sweep throughput with 1 job [cases/s].
    pub sweep_cases_per_s_1_job: Option<f64>,
    /// Sweep throughput with 2 jobs [cases/s].
    pub sweep_cases_per_s_2_jobs: Option<f64>,
    /// Throughput ratio 2 jobs / 1 job.
    pub sweep_speedup_2_jobs: Option<f64>,
    /// CPUs kept busy by the 1-job sweep (process CPU s per wall s; Linux only).
    pub sweep_cpu_busy_1_job: Option<f64>,
    /// CPUs kept busy by the 2-job sweep: below 2 means the threads waited (for a CPU that
    /// other processes held, for a lock, or for the last case).
    pub sweep_cpu_busy_2_jobs: Option<f64>,
    /// CPU time of the 1-job sweep's threads [s].
    pub sweep_cpu_s_1_job: Option<f64>,
    /// CPU time of the 2-job sweep's threads [s]: more than the 1-job figure is work that
    /// running in parallel added (memory bandwidth, cache, allocator).
    pub sweep_cpu_s_2_jobs: Option<f64>,
    /// Time the 1-job sweep's threads were ready to run but other processes held the CPUs [s].
    pub sweep_cpu_wait_s_1_job: Option<f64>,
    /// The same for the 2-job sweep: busy + wait / wall ≈ 2 means the machine's other load,
    /// not the sweep, kept the second job from running.
    pub sweep_cpu_wait_s_2_jobs: Option<f64>,
    /// 2 × sweep_cpu_s_1_job / sweep_cpu_s_2_jobs: the speedup on an idle machine, for an even
    /// number of equal cases.
    pub sweep_speedup_2_jobs_idle_estimate: Option<f64>,
    /// Recording cost; `null` when not measured (see `recording_unavailable`).
    pub recording: Option<RecordingCost>,
    /// Why `recording` is `null`.
    pub recording_unavailable: Option<String>,
    /// µs per MuJoCo step of the P3-AT, from `--mujoco-json`.
    pub mujoco_step_us: Option<f64>,
    /// physics_step_us_p3at / mujoco_step_us.
    pub physics_step_vs_mujoco: Option<f64>,
    /// Samples/s of a 100 s run with a Python callable controller (the PD law on D) through
    /// `skidlab.run`, the slower analytic plant, from `--python-json`.
    pub python_callback_samples_per_s: Option<f64>,
    /// Steps/s of `skidlab.Sim.step` (dict interface, replayed torques), the slower analytic
    /// plant, from `--python-json`.
    pub python_step_steps_per_s: Option<f64>,
    /// Samples/s through the external-controller pipe (protocol v1, NDJSON framing) with the
    /// pipe controller (default the Python PD law on D), [`PIPE_SAMPLES`] samples.
    pub pipe_json_samples_per_s: Option<f64>,
    /// The same with the binary framing (protocol section 6; the controller is given
    /// `--binary`).
    pub pipe_binary_samples_per_s: Option<f64>,
    /// Why the pipe was not measured, if it was not (no python3, `--skip-pipe`).
    pub pipe_note: Option<String>,
    /// Peak resident memory of the whole bench process [MB] (VmHWM; Linux only).
    pub peak_rss_mb: Option<f64>,
    /// Targets with their verdicts.
    pub targets: Vec<TargetCheck>,
}

fn runtime(e: impl std::fmt::Display) -> Failure {
    Failure::Runtime(format!("error: {e}"))
}

/// Timings of the rapier step of one robot [µs per step]: (fastest batch, median batch).
pub fn physics_step_us(urdf: &Path, steps: usize) -> Result<(f64, f64), Failure> {
    let asphalt = Material::preset("asphalt")
        .ok_or_else(|| Failure::Runtime("error: no asphalt preset".into()))?;
    let [l, r] = STEP_WHEEL_SPEEDS_RAD_S;
    let opts = RapierOptions {
        drive: DriveMode::WheelSpeed([l, r, l, r]),
        ..RapierOptions::default()
    };
    let mut plant = RapierPlant::from_urdf_path(
        urdf,
        TerrainMap::uniform(asphalt),
        PlanarPose::default(),
        opts,
    )
    .map_err(|e| Failure::Input(format!("error: {e}")))?;
    let tau = WheelTorques::default();
    let dt = 1e-3;
    for _ in 0..300 {
        plant.advance(&tau, dt).map_err(runtime)?;
    }
    let batch = 200usize;
    let n_batches = steps.div_ceil(batch).max(1);
    let mut per_step = Vec::with_capacity(n_batches);
    for _ in 0..n_batches {
        let t0 = Instant::now();
        for _ in 0..batch {
            plant.advance(&tau, dt).map_err(runtime)?;
        }
        per_step.push(t0.elapsed().as_secs_f64() * 1e6 / batch as f64);
    }
    Ok(min_median(&mut per_step))
}

fn min_median(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let min = v.first().copied().unwrap_or(f64::NAN);
    let med = v.get(v.len() / 2).copied().unwrap_or(f64::NAN);
    (min, med)
}

/// Keeps every pose the controller received (to replay them into a fresh controller).
#[derive(Debug, Default)]
struct PoseLog {
    poses: Vec<PoseSample>,
}

impl Observer for PoseLog {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        self.poses.push(*rec.pose);
        Flow::Continue
    }
}

/// One closed loop through [`run_single`]; `extra` observers are attached (their cost is part
/// of the wall time).
fn closed_loop(
    setup: &RunSpec,
    plant_name: &str,
    ctl: &str,
    extra: &mut [&mut dyn Observer],
) -> Result<LoopRun, Failure> {
    let s0 = thread_sched_s();
    let t0 = Instant::now();
    let kind = plant_kind(plant_name)?;
    let mut plant = setup.make_plant(kind)?;
    let rec = run_single(setup, kind, plant.as_mut(), &controller(ctl)?, extra)?;
    let wall = t0.elapsed().as_secs_f64();
    let mut run = loop_run(setup, plant_name, ctl, &rec, wall);
    if let (Some((r0, w0)), Some((r1, w1))) = (s0, thread_sched_s()) {
        run.cpu_s = Some(r1 - r0);
        run.cpu_wait_s = Some(w1 - w0);
        run.rtf_cpu = Some(run.simulated_s / (r1 - r0));
    }
    Ok(run)
}

/// The fastest of `repeats` (at least one) runs of [`closed_loop`] without observers.
fn fastest_loop(
    setup: &RunSpec,
    plant_name: &str,
    ctl: &str,
    repeats: usize,
) -> Result<LoopRun, Failure> {
    let mut run = closed_loop(setup, plant_name, ctl, &mut [])?;
    for _ in 1..repeats.max(1) {
        let again = closed_loop(setup, plant_name, ctl, &mut [])?;
        if again.wall_s < run.wall_s {
            run = again;
        }
    }
    Ok(run)
}

fn loop_run(
    setup: &RunSpec,
    plant: &str,
    ctl: &str,
    rec: &crate::runner::RunRecord,
    wall_s: f64,
) -> LoopRun {
    let sim = rec.metrics.t_end_s;
    let samples = (sim / setup.sim.sample_period_s).round() + 1.0;
    LoopRun {
        plant: plant.to_string(),
        controller: ctl.to_string(),
        simulated_s: sim,
        wall_s,
        rtf: sim / wall_s,
        cpu_s: None,
        cpu_wait_s: None,
        rtf_cpu: None,
        us_per_sample: wall_s * 1e6 / samples,
        completed: rec.metrics.completed,
        final_error_m: rec.metrics.final_error_m,
    }
}

/// A bench plant name as its kind.
fn plant_kind(name: &str) -> Result<PlantKind, Failure> {
    name.parse()
        .map_err(|e: skidlab_core::UnknownKind| Failure::Input(format!("error: {e}")))
}

/// A bench controller name as a choice.
fn controller(name: &str) -> Result<ControllerChoice, Failure> {
    name.parse()
        .map_err(|e: skidlab_core::UnknownKind| Failure::Input(format!("error: {e}")))
}

fn fixed_step(name: &str, h_s: f64) -> Integrator {
    Integrator::fixed_step(name, h_s).unwrap_or(Integrator::Rk4 { h_s })
}

/// The analytic closed loops of the paper controller with each of [`BENCH_INTEGRATORS`] and
/// the scenario's own integrator, each against the reference solution.
fn integrator_runs(setup: &RunSpec, repeats: usize) -> Result<Vec<IntegratorRun>, Failure> {
    let dt = setup.sim.sample_period_s;
    let mut out = Vec::new();
    for plant in ["reduced", "planar"] {
        let mut reference = PoseLog::default();
        let mut s_ref = setup.clone();
        s_ref.integrator = fixed_step(REFERENCE_INTEGRATOR.0, REFERENCE_INTEGRATOR.1);
        closed_loop(&s_ref, plant, PAPER_CONTROLLER, &mut [&mut reference])?;
        let mut settings = vec![(setup.integrator, true)];
        for (name, h) in BENCH_INTEGRATORS {
            let i = fixed_step(name, h);
            if i != setup.integrator {
                settings.push((i, false));
            }
        }
        for (integ, own) in settings {
            let mut s = setup.clone();
            s.integrator = integ;
            let best = fastest_loop(&s, plant, PAPER_CONTROLLER, repeats)?;
            let mut log = PoseLog::default();
            closed_loop(&s, plant, PAPER_CONTROLLER, &mut [&mut log])?;
            let dev = log
                .poses
                .iter()
                .zip(&reference.poses)
                .map(|(a, b)| (a.x_m - b.x_m).hypot(a.y_m - b.y_m))
                .fold(0.0, f64::max);
            out.push(IntegratorRun {
                plant: plant.to_string(),
                integrator: integ.name().to_string(),
                plant_step_s: integ.sub_step_s(),
                evaluations_per_sample: integ.evaluations_per_interval(dt),
                scenario_setting: own,
                rtf: best.rtf,
                max_position_deviation_m: if log.poses.len() == reference.poses.len() {
                    dev
                } else {
                    f64::NAN
                },
                final_error_m: best.final_error_m,
            });
        }
    }
    Ok(out)
}

/// µs per `update` of a fresh controller fed with recorded poses (best of 3 passes).
fn controller_us(setup: &RunSpec, ctl: &str, poses: &[PoseSample]) -> Result<f64, Failure> {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let mut c: Box<dyn Controller> = setup.make_controller(&controller(ctl)?)?;
        let t0 = Instant::now();
        let mut sink = 0.0;
        for p in poses {
            let (tau, _) = c.update(std::hint::black_box(p));
            sink += tau.tau_l_nm;
        }
        let el = t0.elapsed();
        std::hint::black_box(sink);
        best = best.min(el.as_secs_f64() * 1e6 / poses.len().max(1) as f64);
    }
    Ok(best)
}

/// A fresh folder under the system temporary directory.
fn temp_dir(tag: &str) -> Result<PathBuf, Failure> {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let d = std::env::temp_dir().join(format!(
        "skidlab-bench-{tag}-{}-{nanos}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d)
        .map_err(|e| runtime(format!("cannot create `{}`: {e}", d.display())))?;
    Ok(d)
}

/// One timed sweep.
struct SweepRate {
    cases_per_s: f64,
    cpu_busy: Option<f64>,
    cpu_s: Option<f64>,
    cpu_wait_s: Option<f64>,
}

/// Sweep throughput with `jobs` threads on a fresh output folder.
fn sweep_rate(
    scenario: &Scenario,
    setup: &RunSpec,
    n_cases: usize,
    case_s: f64,
    jobs: usize,
) -> Result<SweepRate, Failure> {
    let n = n_cases.max(1);
    let mu = GridRange {
        a: 0.5,
        b: 0.5 + 0.1 * (n - 1) as f64,
        step: 0.1,
    };
    let cases = grid(&mu, None);
    let plan = SweepPlan {
        plant: PlantKind::Rapier,
        validate_with: skidlab_core::ControllerKind::Robust.into(),
        controllers: vec![skidlab_core::ControllerKind::Robust.into()],
        jobs,
        shard: None,
        duration_s: Some(case_s),
        restart: false,
    };
    let dir = temp_dir(&format!("sweep{jobs}"))?;
    let t0 = Instant::now();
    let (result, sched) = with_sched_watch(|| sweep(scenario, setup, &cases, &plan, &dir));
    let wall = t0.elapsed().as_secs_f64();
    // Best effort: the folder is scratch.
    let _ = std::fs::remove_dir_all(&dir);
    let (_, ran) = result?;
    Ok(SweepRate {
        cases_per_s: ran as f64 / wall,
        cpu_busy: sched.map(|(c, _)| c / wall),
        cpu_s: sched.map(|(c, _)| c),
        cpu_wait_s: sched.map(|(_, w)| w),
    })
}

fn recording_cost(setup: &RunSpec, plain: &LoopRun) -> Result<RecordingCost, Failure> {
    let ctl = RECORDING_CONTROLLER;
    let dir = temp_dir("rrd")?;
    let path = dir.join("bench.rrd");
    let result = recording_cost_into(setup, plain, ctl, &path);
    // Best effort: the folder is scratch.
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn recording_cost_into(
    setup: &RunSpec,
    plain: &LoopRun,
    ctl: &str,
    path: &Path,
) -> Result<RecordingCost, Failure> {
    // The plain run again, with its own memory peak and CPU time, right before the recorded
    // one.
    let can_reset = reset_peak_rss();
    let cpu0 = cpu_time_s();
    let plain_again = closed_loop(setup, "rapier", ctl, &mut [])?;
    let cpu_plain = cpu_time_s().zip(cpu0).map(|(a, b)| a - b);
    let peak_plain = if can_reset { peak_rss_mb() } else { None };

    let can_reset = reset_peak_rss();
    let cpu0 = cpu_time_s();
    let t0 = Instant::now();
    let rec = skidlab_viz::Recording::save(path, "skidlab")
        .map_err(|e| runtime(format!("cannot open the recording: {e}")))?;
    let mut obs = setup.rerun_recorder(&rec, "rapier", ctl, &setup.reference_polyline_m())?;
    let mut plant = setup.make_plant(PlantKind::Rapier)?;
    let run = run_single(
        setup,
        PlantKind::Rapier,
        plant.as_mut(),
        &controller(ctl)?,
        &mut [&mut obs],
    )?;
    drop(obs);
    rec.finish()
        .map_err(|e| runtime(format!("cannot finish the recording: {e}")))?;
    drop(rec);
    let wall_rec = t0.elapsed().as_secs_f64();
    let cpu_rec = cpu_time_s().zip(cpu0).map(|(a, b)| a - b);
    let peak_rec = if can_reset { peak_rss_mb() } else { None };
    // The plain figure is the faster of the two plain runs (less noise from other load).
    let wall_plain = plain.wall_s.min(plain_again.wall_s);
    let (cpu_plain, cpu_rec) = (cpu_plain.unwrap_or(f64::NAN), cpu_rec.unwrap_or(f64::NAN));
    Ok(RecordingCost {
        sink: format!("rerun --save {}", path.display()),
        controller: ctl.to_string(),
        simulated_s: run.metrics.t_end_s,
        completed: run.metrics.completed,
        wall_s_plain: wall_plain,
        wall_s_recorded: wall_rec,
        extra_wall_fraction: wall_rec / wall_plain - 1.0,
        cpu_s_plain: cpu_plain,
        cpu_s_recorded: cpu_rec,
        extra_cpu_fraction: cpu_rec / cpu_plain - 1.0,
        peak_rss_mb_plain: peak_plain,
        peak_rss_mb_recorded: peak_rec,
        output_bytes: std::fs::metadata(path).ok().map(|m| m.len()),
    })
}

fn read_mujoco(path: &Path) -> Result<f64, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Input(format!("error: cannot read `{}`: {e}", path.display())))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Failure::Input(format!("error: `{}`: {e}", path.display())))?;
    v.get("mujoco_step_us")
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| {
            Failure::Input(format!(
                "error: `{}` has no number `mujoco_step_us` (write it with bench/peer_mujoco.py)",
                path.display()
            ))
        })
}

/// Samples/s of the pipe with `cmd` as the external controller, NDJSON then binary framing
/// (`cmd --binary`), on the handshake of `spec`.
fn pipe_rates(spec: &crate::spec::RunSpec, cmd: &str) -> Result<(f64, f64), String> {
    let h = spec.handshake();
    let mut out = [0.0; 2];
    for (i, c) in [cmd.to_string(), format!("{cmd} --binary")]
        .iter()
        .enumerate()
    {
        let mut cfg = skidlab_exec::ExecConfig::new(c);
        cfg.stderr = skidlab_exec::StderrSink::Capture(Default::default());
        let rate =
            skidlab_exec::measure_pipe_rate(&cfg, &h, PIPE_SAMPLES).map_err(|e| e.to_string())?;
        out[i] = rate.samples_per_s;
    }
    Ok((out[0], out[1]))
}

/// The two figures of `python/bench_py.py --out`: (callback samples/s, stepping steps/s).
fn read_python(path: &Path) -> Result<(f64, f64), Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Input(format!("error: cannot read `{}`: {e}", path.display())))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Failure::Input(format!("error: `{}`: {e}", path.display())))?;
    let num =
        |key: &str| {
            v.get(key).and_then(serde_json::Value::as_f64).ok_or_else(|| {
            Failure::Input(format!(
                "error: `{}` has no number `{key}` (write it with python/bench_py.py --out)",
                path.display()
            ))
        })
        };
    Ok((
        num("python_callback_samples_per_s")?,
        num("python_step_steps_per_s")?,
    ))
}

fn check(
    name: &str,
    value: Option<f64>,
    ge: bool,
    threshold: f64,
    goal: Option<f64>,
) -> TargetCheck {
    let ok = |v: f64, t: f64| if ge { v >= t } else { v <= t };
    TargetCheck {
        name: name.to_string(),
        value,
        comparison: if ge { ">=" } else { "<=" }.into(),
        threshold,
        goal,
        pass: value.map(|v| ok(v, threshold)),
        goal_met: value.zip(goal).map(|(v, g)| ok(v, g)),
        value_cpu: None,
        pass_cpu: None,
        note: None,
    }
}

impl TargetCheck {
    fn with_cpu(mut self, v: Option<f64>) -> Self {
        let ge = self.comparison == ">=";
        self.value_cpu = v;
        self.pass_cpu = v.map(|v| {
            if ge {
                v >= self.threshold
            } else {
                v <= self.threshold
            }
        });
        self
    }
}

/// Runs the quick performance report (about a minute on a 2-core machine; seconds with
/// `physics_only`).
pub fn bench(opts: &BenchOptions) -> Result<BenchReport, Failure> {
    let t_start = Instant::now();
    let mut r = BenchReport {
        skidlab_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: opts.scenario.display().to_string(),
        cpus: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        load_average_start: load_average(),
        ..Default::default()
    };
    measure_physics(&mut r, opts)?;
    if !opts.physics_only {
        let ov = Overrides {
            duration_s: opts.duration_s,
            ..Overrides::default()
        };
        let scenario = Scenario::load(&opts.scenario)?;
        let setup = resolve(&scenario, &ov)?;
        match &opts.pipe_controller {
            Some(cmd) => match pipe_rates(&setup, cmd) {
                Ok((json, binary)) => {
                    r.pipe_json_samples_per_s = Some(json);
                    r.pipe_binary_samples_per_s = Some(binary);
                }
                Err(e) => r.pipe_note = Some(format!("not measured: {e}")),
            },
            None => r.pipe_note = Some("skipped (--skip-pipe)".into()),
        }
        measure_loops(&mut r, &setup, opts)?;
        if !opts.skip_sweep {
            measure_sweep(&mut r, &scenario, &setup, opts)?;
        }
        if opts.record {
            let plain = r
                .runs
                .iter()
                .find(|x| x.plant == "rapier" && x.controller == RECORDING_CONTROLLER)
                .cloned()
                .ok_or_else(|| runtime("the rapier run is missing"))?;
            r.recording = Some(recording_cost(&setup, &plain)?);
        } else {
            r.recording_unavailable = Some("--no-record was given".into());
        }
    }
    r.peak_rss_mb = peak_rss_mb();
    r.bench_wall_s = t_start.elapsed().as_secs_f64();
    r.targets = targets(&r);
    Ok(r)
}

/// The physics step of each robot, and the figures read from `--mujoco-json` and
/// `--python-json`.
fn measure_physics(r: &mut BenchReport, opts: &BenchOptions) -> Result<(), Failure> {
    for robot in BENCH_ROBOTS {
        let path = opts.robots_dir.join(format!("{robot}.urdf"));
        let (min, med) = physics_step_us(&path, opts.physics_steps)?;
        if robot == "p3at" {
            r.physics_step_us_p3at = Some(min);
            r.physics_step_us_p3at_median = Some(med);
        } else {
            r.physics_step_us_husky = Some(min);
            r.physics_step_us_husky_median = Some(med);
        }
    }
    if let Some(p) = &opts.mujoco_json {
        let m = read_mujoco(p)?;
        r.mujoco_step_us = Some(m);
        r.physics_step_vs_mujoco = r.physics_step_us_p3at.map(|s| s / m);
    }
    if let Some(p) = &opts.python_json {
        let (cb, st) = read_python(p)?;
        r.python_callback_samples_per_s = Some(cb);
        r.python_step_steps_per_s = Some(st);
    }
    Ok(())
}

/// The closed loops of every bench plant × controller (rows of `runs`, and their `rtf_*`
/// fields), the integrator comparison, and the controllers' cost per sample replayed on the
/// poses of the reduced plant's paper loop.
fn measure_loops(r: &mut BenchReport, setup: &RunSpec, opts: &BenchOptions) -> Result<(), Failure> {
    let mut poses = PoseLog::default();
    for plant in BENCH_PLANTS {
        for ctl in BENCH_CONTROLLERS {
            let run = fastest_loop(setup, plant, ctl, opts.repeats)?;
            if plant == "reduced" && ctl == PAPER_CONTROLLER {
                // The poses of this loop feed the controller timing below.
                poses
                    .poses
                    .reserve((setup.sim.duration_s / setup.sim.sample_period_s) as usize + 2);
                closed_loop(setup, plant, ctl, &mut [&mut poses])?;
            }
            r.runs.push(run);
        }
    }
    let rtf = |plant: &str, ctl: &str| {
        r.runs
            .iter()
            .find(|x| x.plant == plant && x.controller == ctl)
            .map(|x| x.rtf)
    };
    r.rtf_reduced_adaptive = rtf("reduced", PAPER_CONTROLLER);
    r.rtf_reduced_robust = rtf("reduced", "robust");
    r.rtf_planar_adaptive = rtf("planar", PAPER_CONTROLLER);
    r.rtf_planar_robust = rtf("planar", "robust");
    r.rtf_rapier_adaptive = rtf("rapier", PAPER_CONTROLLER);
    r.rtf_rapier_robust = rtf("rapier", "robust");
    if !opts.skip_integrators {
        r.integrators = integrator_runs(setup, opts.repeats)?;
    }
    r.controller_us_adaptive = Some(controller_us(setup, PAPER_CONTROLLER, &poses.poses)?);
    r.controller_us_robust = Some(controller_us(setup, "robust", &poses.poses)?);
    Ok(())
}

/// Sweep throughput with 1 and 2 jobs, with the CPU and scheduler figures that explain it.
fn measure_sweep(
    r: &mut BenchReport,
    scenario: &Scenario,
    setup: &RunSpec,
    opts: &BenchOptions,
) -> Result<(), Failure> {
    let a = sweep_rate(scenario, setup, opts.sweep_cases, opts.sweep_case_s, 1)?;
    let b = sweep_rate(scenario, setup, opts.sweep_cases, opts.sweep_case_s, 2)?;
    let (one, two, cpu1, cpu2) = (a.cases_per_s, b.cases_per_s, a.cpu_s, b.cpu_s);
    r.sweep_cpu_busy_1_job = a.cpu_busy;
    r.sweep_cpu_busy_2_jobs = b.cpu_busy;
    r.sweep_cpu_s_1_job = cpu1;
    r.sweep_cpu_s_2_jobs = cpu2;
    r.sweep_cpu_wait_s_1_job = a.cpu_wait_s;
    r.sweep_cpu_wait_s_2_jobs = b.cpu_wait_s;
    // With an even number of equal cases, an idle machine gives 2 × the CPU work ratio.
    r.sweep_speedup_2_jobs_idle_estimate = cpu1.zip(cpu2).map(|(a, b)| 2.0 * a / b);
    r.sweep_cases = Some(opts.sweep_cases.max(1));
    r.sweep_case_s = Some(opts.sweep_case_s);
    r.sweep_cases_per_s_1_job = Some(one);
    r.sweep_cases_per_s_2_jobs = Some(two);
    r.sweep_speedup_2_jobs = Some(two / one);
    Ok(())
}
