//! The whole 100 s paper scenario (scenarios/paper-circle.toml: 2 m circle, 1 ms control) on
//! each plant, through `skidlab::runner::run_single`, the path `skidlab run` takes (criterion;
//! `cargo bench -p skidlab --bench closed_loop`): the paper controller (`adaptive`) on the
//! analytic plants, `robust` on rapier (the paper controller leaves the envelope there at
//! t = 15.9 s, so its run would not last 100 s). Building the plant is included (for rapier:
//! 0.3 s of settling, 0.3 % of the run).
//!
//! Ten samples of one run each (flat sampling): about 15 s for rapier, 4 s for each analytic
//! plant.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use skidlab::RunSpec;
use skidlab::runner::run_single;

fn closed_loop(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-circle.toml");
    let setup = RunSpec::load(&path, &skidlab::Overrides::default()).expect("paper scenario loads");
    let mut g = c.benchmark_group("closed_loop_100s");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500));
    for (plant, ctl, measure_s) in [
        ("reduced", "adaptive", 3),
        ("planar", "adaptive", 3),
        ("rapier", "robust", 10),
    ] {
        g.measurement_time(Duration::from_secs(measure_s));
        g.bench_function(format!("{plant}/{ctl}"), |b| {
            b.iter(|| {
                let mut p = setup
                    .make_plant(plant.parse().expect("plant name"))
                    .expect("plant");
                let rec = run_single(
                    &setup,
                    plant.parse().expect("plant name"),
                    p.as_mut(),
                    &ctl.parse().expect("controller name"),
                    &mut [],
                )
                .expect("closed loop");
                assert!(rec.metrics.completed, "{plant}/{ctl} stopped early");
                black_box(rec.metrics.final_error_m)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
