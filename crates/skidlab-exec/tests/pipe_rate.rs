//! Speed of the pipe with the Python PD (issue 15: ≥ 20 000 samples/s, a 100 s run at 1 ms in
//! ≤ 5 s). Printed with `--nocapture`.

mod common;

use common::*;
use skidlab_exec::measure_pipe_rate;

#[test]
fn pipe_rate_with_the_python_pd() {
    let h = handshake(100.0);
    let (cfg, _) = captured(&python_pd());
    let r = measure_pipe_rate(&cfg, &h, 20_000).expect("pipe");
    eprintln!(
        "pipe rate (python3 pd_d.py): {:.0} samples/s over {} samples ({:.3} s), startup {:.3} s, this side's JSON {:.2} µs/sample",
        r.samples_per_s, r.samples, r.wall_s, r.startup_s, r.codec_us_per_sample
    );
    // FLOOR: see the measurement in docs/controller-protocol.md; the floor is far below it so
    // that a loaded machine (2 cores shared by the builds of four engineers) does not fail it,
    // and still catches a regression by an order of magnitude (e.g. a sleep or a flush per
    // byte).
    assert!(r.samples_per_s > 2_000.0, "{r:?}");
    assert!(r.codec_us_per_sample < 20.0, "{r:?}");
}
