//! The pieces of one control sample, each on its own (criterion; `cargo bench -p skidlab
//! --bench components`):
//! - `physics_step/{p3at,husky}`: one 1 ms rapier step (4 solver iterations, sphere wheels,
//!   the defaults of docs/physics.md) in a steady turn, wheel speeds 2, 4 rad/s on asphalt
//!   (the experiment of `skidlab drive --wheel-speed 2,4` and `bench/peer_mujoco.py`);
//! - `controller_update/{adaptive,robust}`: one controller sample (the paper controller: STA
//!   estimator + α⁻¹, β linearisation + adaptive law; and `robust`), replayed on the poses of
//!   the 100 s paper closed loop on the reduced plant;
//! - `analytic_step/{reduced,planar}`: one 1 ms sample of an analytic plant with the scenario's
//!   integrator (Dormand–Prince 5(4) at 1e-10), replaying the torques of its own 100 s paper
//!   closed loop.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use skidlab::RunSpec;
use skidlab::runner::run_single;
use skidlab_core::{Material, Plant, PoseSample, TerrainMap, WheelTorques};
use skidlab_physics::{DriveMode, PlanarPose, RapierOptions, RapierPlant};
use skidlab_sim::{Flow, Observer, SampleRecord};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn paper_setup() -> RunSpec {
    RunSpec::load(
        &root().join("scenarios/paper-circle.toml"),
        &skidlab::Overrides::default(),
    )
    .expect("paper scenario loads")
}

/// Keeps the pose and the applied torque of every sample.
#[derive(Default)]
struct Log {
    poses: Vec<PoseSample>,
    torques: Vec<WheelTorques>,
}

impl Observer for Log {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        self.poses.push(*rec.pose);
        self.torques.push(*rec.tau);
        Flow::Continue
    }
}

fn record(setup: &RunSpec, plant: &str, ctl: &str) -> Log {
    let mut log = Log::default();
    let mut p = setup
        .make_plant(plant.parse().expect("plant name"))
        .expect("plant");
    run_single(
        setup,
        plant.parse().expect("plant name"),
        p.as_mut(),
        &ctl.parse().expect("controller name"),
        &mut [&mut log],
    )
    .expect("closed loop");
    log
}

fn physics_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("physics_step");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for robot in ["p3at", "husky"] {
        let path = root().join("robots").join(format!("{robot}.urdf"));
        let terrain = TerrainMap::uniform(Material::preset("asphalt").expect("asphalt preset"));
        let options = RapierOptions {
            drive: DriveMode::WheelSpeed([2.0, 4.0, 2.0, 4.0]),
            ..RapierOptions::default()
        };
        let mut plant = RapierPlant::from_urdf_path(&path, terrain, PlanarPose::default(), options)
            .expect("rapier plant");
        let tau = WheelTorques::default();
        for _ in 0..300 {
            plant.advance(&tau, 1e-3).expect("steady turn");
        }
        g.bench_function(robot, |b| {
            b.iter(|| black_box(plant.advance(black_box(&tau), 1e-3)))
        });
    }
    g.finish();
}

fn controller_update(c: &mut Criterion) {
    let setup = paper_setup();
    let log = record(&setup, "reduced", "adaptive");
    let mut g = c.benchmark_group("controller_update");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for ctl in ["adaptive", "robust"] {
        g.bench_function(ctl, |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                let mut left = iters as usize;
                while left > 0 {
                    // A fresh controller for each pass over the poses (not timed).
                    let mut c = setup
                        .make_controller(&ctl.parse().expect("controller name"))
                        .expect("controller");
                    let n = left.min(log.poses.len());
                    let t0 = Instant::now();
                    for p in &log.poses[..n] {
                        black_box(c.update(black_box(p)));
                    }
                    spent += t0.elapsed();
                    left -= n;
                }
                spent
            })
        });
    }
    g.finish();
}

fn analytic_step(c: &mut Criterion) {
    let setup = paper_setup();
    let dt = setup.sim.sample_period_s;
    let mut g = c.benchmark_group("analytic_step");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for plant in ["reduced", "planar"] {
        let log = record(&setup, plant, "adaptive");
        g.bench_function(plant, |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                let mut left = iters as usize;
                while left > 0 {
                    let mut p: Box<dyn Plant> = setup
                        .make_plant(plant.parse().expect("plant name"))
                        .expect("plant");
                    let n = left.min(log.torques.len());
                    let t0 = Instant::now();
                    for tau in &log.torques[..n] {
                        black_box(p.advance(black_box(tau), dt)).expect("replay");
                    }
                    spent += t0.elapsed();
                    left -= n;
                }
                spent
            })
        });
    }
    g.finish();
}

criterion_group!(benches, physics_step, controller_update, analytic_step);
criterion_main!(benches);
