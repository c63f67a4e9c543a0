//! Shared pieces of the skidlab-exec tests: the paper vehicle and circle, a handshake, the
//! commands of the example controllers, and a small closed loop over the analytic plants.
#![allow(dead_code)]

use std::path::PathBuf;

use skidlab_control::Trajectory;
use skidlab_core::{Controller, Plant, TerrainParams, VehicleParams, WheelTorques};
use skidlab_exec::{ExecConfig, ExecController, ExecError, Handshake, SharedLines, StderrSink};
use skidlab_models::{Integrator, PlanarModel, PlanarPlant, ReducedModel, ReducedPlant};
use skidlab_sim::{
    Flow, Observer, PoseSensor, RunOutcome, SampleRecord, SensorConfig, SimConfig, run,
};

/// Pioneer 3-AT class: m 13 kg, I 0.3948 kg m², l_f 0.12, l_r 0.14, c 0.20, R 0.11 m.
pub fn p3at() -> VehicleParams {
    VehicleParams::new(13.0, 0.3948, 0.12, 0.14, 0.20, 0.11).expect("valid parameters")
}

/// d0 = l_f / 2 [m].
pub const D0_M: f64 = 0.06;
/// Control sample period [s].
pub const TS: f64 = 1e-3;

/// Dry asphalt of the paper scenario: μ 0.8, f_r 0.015, ε 1 mm/s.
pub fn asphalt() -> TerrainParams {
    TerrainParams::new(0.8, 0.015, 1e-3).expect("valid terrain")
}

/// The controller's belief: μ 0.8 × 0.9.
pub fn belief() -> TerrainParams {
    TerrainParams::new(0.72, 0.015, 1e-3).expect("valid terrain")
}

/// The paper circle: ρ 2 m, Ω 0.2 rad/s about the origin, phase 0.
pub fn circle() -> Trajectory {
    Trajectory::paper_circle()
}

/// The handshake of a run of `duration_s` on the paper circle.
pub fn handshake(duration_s: f64) -> Handshake {
    Handshake {
        scenario: "test-circle".into(),
        sample_period_s: TS,
        duration_s,
        n_samples: Handshake::samples_of(duration_s, TS),
        seed: 7,
        params: p3at(),
        d0_m: D0_M,
        torque_limit_nm: Some(20.0),
        terrain_belief: belief(),
        trajectory: circle(),
    }
}

/// `skidlab-exec-{tag}-{pid}` in the temp folder, created.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skidlab-exec-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Spawns `cfg`'s command for a run of the handshake `h` along its own trajectory.
pub fn spawn(cfg: &ExecConfig, h: &Handshake) -> Result<ExecController, ExecError> {
    ExecController::spawn(cfg, h.clone(), h.trajectory.clone())
}

/// The crate's directory.
pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `python3 examples/controllers/pd_d.py` (absolute path).
pub fn python_pd() -> String {
    let p = crate_dir().join("../../examples/controllers/pd_d.py");
    format!("python3 '{}'", p.display())
}

/// `python3 tests/fixtures/fixture.py ARGS`.
pub fn fixture(args: &str) -> String {
    let p = crate_dir().join("tests/fixtures/fixture.py");
    format!("python3 '{}' {args}", p.display())
}

/// The compiled example `pd_d` (cargo builds examples with the tests, next to `deps/`).
pub fn rust_pd() -> Option<String> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?.parent()?;
    let p = dir.join("examples").join("pd_d");
    p.exists().then(|| format!("'{}'", p.display()))
}

/// `examples/controllers/pd_d.c` compiled with the machine's C compiler (`cc`, which the
/// build needs anyway) into a folder of this test process: the path, quoted.
pub fn c_pd() -> String {
    let src = crate_dir().join("../../examples/controllers/pd_d.c");
    let dir = std::env::temp_dir().join(format!("skidlab-c-pd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let exe = dir.join("pd_d");
    let out = std::process::Command::new("cc")
        .args([
            "-O2",
            "-std=c99",
            "-Wall",
            "-Werror",
            "-ffp-contract=off",
            "-o",
        ])
        .arg(&exe)
        .arg(&src)
        .arg("-lm")
        .output()
        .expect("run cc");
    assert!(
        out.status.success(),
        "cc {}: {}",
        src.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    format!("'{}'", exe.display())
}

/// A configuration whose stderr is captured.
pub fn captured(command: &str) -> (ExecConfig, SharedLines) {
    let lines = SharedLines::default();
    let mut cfg = ExecConfig::new(command);
    cfg.stderr = StderrSink::Capture(lines.clone());
    cfg.sample_timeout_s = 5.0;
    (cfg, lines)
}

/// Which analytic plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantKind {
    /// ICR constrained at d0.
    Reduced,
    /// ICR free (Coulomb friction).
    Planar,
}

/// A plant at rest at the origin heading +x on asphalt, RK4 with 0.1 ms sub-steps.
pub fn plant(kind: PlantKind) -> Box<dyn Plant> {
    let int = Integrator::Rk4 { h_s: 1e-4 };
    match kind {
        PlantKind::Reduced => Box::new(ReducedPlant::new(
            ReducedModel {
                params: p3at(),
                terrain: asphalt(),
                d0_m: D0_M,
            },
            int,
            [0.0, 0.0, 0.0],
        )),
        PlantKind::Planar => Box::new(PlanarPlant::new(
            PlanarModel {
                params: p3at(),
                terrain: asphalt(),
            },
            int,
            [0.0, 0.0, 0.0],
        )),
    }
}

/// What a run recorded, sample by sample.
#[derive(Debug, Default, Clone)]
pub struct Recorded {
    /// Applied torques.
    pub tau: Vec<WheelTorques>,
    /// Tracking error |ζ − ζ_ref| of the true D [m].
    pub err_m: Vec<f64>,
    /// The controller's channels (names, values per sample).
    pub channels: Vec<Vec<(String, f64)>>,
    /// The outcome passed to `on_finish`.
    pub finished: Option<RunOutcome>,
}

struct Rec<'a> {
    out: &'a mut Recorded,
    channels: &'a dyn Fn() -> Vec<(String, f64)>,
}

impl Observer for Rec<'_> {
    fn on_sample(&mut self, r: &SampleRecord<'_>) -> Flow {
        self.out.tau.push(*r.tau);
        let (s, c) = r.truth.theta_rad.sin_cos();
        let z = [r.truth.x_m + D0_M * c, r.truth.y_m + D0_M * s];
        let e = [z[0] - r.trace.zeta_ref_m[0], z[1] - r.trace.zeta_ref_m[1]];
        self.out.err_m.push((e[0] * e[0] + e[1] * e[1]).sqrt());
        // The loop passes the channels with the sample; the wrapper's copy must agree.
        let bits = |c: &[(String, f64)]| -> Vec<(String, u64)> {
            c.iter().map(|(n, v)| (n.clone(), v.to_bits())).collect()
        };
        assert_eq!(bits(r.channels), bits(&(self.channels)()));
        self.out.channels.push(r.channels.to_vec());
        Flow::Continue
    }

    fn on_finish(&mut self, o: &RunOutcome) {
        self.out.finished = Some(o.clone());
    }
}

/// Runs the closed loop for `duration_s` on `kind` with `ctl` (no sensor noise, 20 N m
/// limit), checking `failure` after each update as the CLI does.
pub fn run_loop(
    kind: PlantKind,
    ctl: &mut dyn Controller,
    duration_s: f64,
    failure: &(dyn Fn() -> Option<String> + Sync),
) -> (RunOutcome, Recorded) {
    let mut p = plant(kind);
    let mut sensor = PoseSensor::new(SensorConfig::default(), 7);
    let cfg = SimConfig {
        sample_period_s: TS,
        duration_s,
        torque_limit_nm: Some(20.0),
        max_speed_m_s: 5.0,
    };
    let mut rec = Recorded::default();
    // The loop holds `ctl` mutably, so the observer reads a copy of its channels that a
    // wrapper takes after each update.
    let snapshot = std::sync::Mutex::new(Vec::new());
    let out = {
        let ch = || snapshot.lock().expect("snapshot").clone();
        let mut obs = Rec {
            out: &mut rec,
            channels: &ch,
        };
        let mut wrapped = Snap {
            inner: ctl,
            snap: &snapshot,
            check: failure,
        };
        run(
            p.as_mut(),
            &mut sensor,
            &mut wrapped,
            &circle(),
            &cfg,
            &mut [&mut obs],
        )
    };
    (out, rec)
}

/// Copies the controller's channels after each update (what the CLI's recorder will do).
struct Snap<'a> {
    inner: &'a mut dyn Controller,
    snap: &'a std::sync::Mutex<Vec<(String, f64)>>,
    /// An extra failure check (a probe), besides the controller's own `failure()`.
    check: &'a (dyn Fn() -> Option<String> + Sync),
}

impl Controller for Snap<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn estimator_name(&self) -> &str {
        self.inner.estimator_name()
    }
    fn update(
        &mut self,
        pose: &skidlab_core::PoseSample,
    ) -> (WheelTorques, skidlab_core::ControlTrace) {
        let r = self.inner.update(pose);
        *self.snap.lock().expect("snapshot") = self.inner.channels().to_vec();
        r
    }
    fn channels(&self) -> &[(String, f64)] {
        self.inner.channels()
    }
    fn failure(&self) -> Option<String> {
        self.inner.failure().or_else(|| (self.check)())
    }
}
