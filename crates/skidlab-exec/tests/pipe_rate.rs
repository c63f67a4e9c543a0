//! Speed of the pipe with the Python PD (issue 15: ≥ 20 000 samples/s, a 100 s run at 1 ms in
//! ≤ 5 s), in both framings. A measurement, not a check of the suite (speed is measured by
//! benchmarks, never by timed tests on a shared machine): run it with
//! `cargo test --release -p skidlab-exec --test pipe_rate -- --ignored --nocapture`.

mod common;

use common::*;
use skidlab_exec::measure_pipe_rate;

#[test]
#[ignore = "speed measurement; run with --ignored --nocapture"]
fn pipe_rate_with_the_python_pd() {
    let h = handshake(100.0);
    let mut rates = Vec::new();
    for (label, cmd) in [
        ("json", python_pd()),
        ("binary", format!("{} --binary", python_pd())),
    ] {
        let (cfg, _) = captured(&cmd);
        let r = measure_pipe_rate(&cfg, &h, 20_000).expect("pipe");
        eprintln!(
            "pipe rate (python3 pd_d.py, {label}): {:.0} samples/s over {} samples ({:.3} s), startup {:.3} s, this side's JSON {:.2} µs/sample",
            r.samples_per_s, r.samples, r.wall_s, r.startup_s, r.codec_us_per_sample
        );
        rates.push(r);
    }
    // Floors far below the measurements of docs/controller-protocol.md ("Speed": 6 800 and
    // 19 700 samples/s with the machine's 2 cores loaded 3.5 times over), so that a loaded
    // machine does not fail them, while a regression by an order of magnitude (a sleep, a
    // flush per byte, a thread hop per byte) does.
    assert!(rates[0].samples_per_s > 1_000.0, "{:?}", rates[0]);
    assert!(rates[1].samples_per_s > 2_000.0, "{:?}", rates[1]);
    // The binary framing removes the Python side's JSON (measured 2.9× faster); 1.2× keeps
    // clear of the noise of a shared machine.
    assert!(
        rates[1].samples_per_s > 1.2 * rates[0].samples_per_s,
        "binary {:?} vs json {:?}",
        rates[1],
        rates[0]
    );
    assert!(rates[0].codec_us_per_sample < 50.0, "{:?}", rates[0]);
}
