//! Measures the pipe's rate with an external controller on the paper circle:
//! `cargo run --release -p skidlab-exec --example pipe_rate -- 'python3 examples/controllers/pd_d.py' 100000`.

use std::process::ExitCode;

use skidlab_control::Trajectory;
use skidlab_core::{TerrainParams, VehicleParams};
use skidlab_exec::{ExecConfig, Handshake, measure_pipe_rate};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let command = args
        .next()
        .unwrap_or_else(|| "python3 examples/controllers/pd_d.py".into());
    let samples: u64 = match args.next().map(|s| s.parse()) {
        None => 100_000,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("pipe_rate: bad sample count: {e}");
            return ExitCode::from(2);
        }
    };
    let (Ok(params), Ok(belief)) = (
        VehicleParams::new(13.0, 0.3948, 0.12, 0.14, 0.20, 0.11),
        TerrainParams::new(0.72, 0.015, 1e-3),
    ) else {
        return ExitCode::from(2);
    };
    let duration_s = samples as f64 * 1e-3;
    let h = Handshake {
        scenario: "pipe-rate".into(),
        sample_period_s: 1e-3,
        duration_s,
        n_samples: Handshake::samples_of(duration_s, 1e-3),
        seed: 1,
        params,
        d0_m: 0.06,
        torque_limit_nm: Some(20.0),
        terrain_belief: belief,
        trajectory: Trajectory::paper_circle(),
    };
    match measure_pipe_rate(&ExecConfig::new(command.clone()), &h, samples) {
        Ok(r) => {
            println!(
                "{command}: {:.0} samples/s ({} samples in {:.3} s; startup {:.3} s; this side's JSON {:.2} µs/sample)",
                r.samples_per_s, r.samples, r.wall_s, r.startup_s, r.codec_us_per_sample
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}
