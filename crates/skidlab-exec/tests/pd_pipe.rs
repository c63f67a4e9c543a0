//! The PD law on D over the pipe (Python, the compiled Rust example, the C example) against the same law
//! in process (`PdOnD`): the arithmetic is the same, in the same order, so the torques and the
//! trace channels must be bit-identical, sample by sample, in open and closed loop.

mod common;

use common::*;
use skidlab_core::{Controller, PoseSample};
use skidlab_exec::{PD_TRACE, PdGains, PdOnD, pose_on_reference};

fn bits(v: f64) -> u64 {
    v.to_bits()
}

/// A pose sequence with jumps, both turning directions, reversing and headings past ±π.
fn poses() -> Vec<PoseSample> {
    let h = handshake(10.0);
    (0..400u64)
        .map(|k| {
            let mut p = pose_on_reference(&h, k);
            let f = k as f64;
            p.x_m += 0.3 * (0.05 * f).sin() - 0.1;
            p.y_m -= 0.2 * (0.031 * f).cos();
            p.theta_rad += 4.0 * (0.013 * f).sin();
            if k % 97 == 13 {
                p.x_m -= 0.5; // a jump: saturates the acceleration clamp
            }
            p
        })
        .collect()
}

fn compare_open_loop(command: &str) {
    let h = handshake(10.0);
    let (cfg, _err) = captured(command);
    let mut pipe = spawn(&cfg, &h).expect("spawn");
    assert_eq!(pipe.channel_names(), PD_TRACE.map(String::from).to_vec());
    let mut local = PdOnD::from_handshake(&h, PdGains::default());
    for p in poses() {
        let (a, ta) = pipe.update(&p);
        let (b, tb) = local.update(&p);
        assert!(
            pipe.failure().is_none(),
            "{}",
            pipe.failure().expect("failure")
        );
        assert_eq!(
            (bits(a.tau_l_nm), bits(a.tau_r_nm)),
            (bits(b.tau_l_nm), bits(b.tau_r_nm)),
            "k = {}: pipe {a:?} vs in-process {b:?}",
            p.k
        );
        assert_eq!(ta.zeta_ref_m, tb.zeta_ref_m);
        for ((na, va), (nb, vb)) in pipe.channels().iter().zip(local.channels()) {
            assert_eq!(na, nb);
            assert_eq!(bits(*va), bits(*vb), "k = {}: channel {na}", p.k);
        }
        assert!(a.tau_l_nm != 0.0, "the law must act at k = {}", p.k);
    }
}

#[test]
fn python_pd_gives_the_in_process_torques_bit_for_bit() {
    compare_open_loop(&python_pd());
}

#[test]
fn python_pd_binary_framing_gives_the_in_process_torques_bit_for_bit() {
    compare_open_loop(&format!("{} --binary", python_pd()));
}

#[test]
fn rust_example_binary_framing_gives_the_in_process_torques_bit_for_bit() {
    let cmd = rust_pd().expect("the example pd_d is built next to the test binary");
    compare_open_loop(&format!("{cmd} --binary"));
}

#[test]
fn rust_example_gives_the_in_process_torques_bit_for_bit() {
    let Some(cmd) = rust_pd() else {
        panic!(
            "the example pd_d is not built next to the test binary (cargo builds examples with `cargo test`)"
        );
    };
    compare_open_loop(&cmd);
}

/// A controller in C (`examples/controllers/pd_d.c`, binary framing, compiled here with `cc`).
#[test]
fn c_example_gives_the_in_process_torques_bit_for_bit() {
    compare_open_loop(&c_pd());
}

#[test]
fn closed_loop_over_the_pipe_equals_in_process_on_both_plants() {
    let h = handshake(4.0);
    for kind in [PlantKind::Reduced, PlantKind::Planar] {
        let (cfg, _err) = captured(&python_pd());
        let mut pipe = spawn(&cfg, &h).expect("spawn");
        let probe = pipe.failure_probe();
        let (out_a, rec_a) = run_loop(kind, &mut pipe, 4.0, &|| probe.get());
        let mut local = PdOnD::from_handshake(&h, PdGains::default());
        let (out_b, rec_b) = run_loop(kind, &mut local, 4.0, &|| None);
        assert!(out_a.error.is_none(), "{kind:?}: {:?}", out_a.error);
        assert!(out_b.error.is_none(), "{kind:?}: {:?}", out_b.error);
        assert_eq!(out_a.samples, 4001);
        assert_eq!(rec_a.tau.len(), rec_b.tau.len());
        for (k, (a, b)) in rec_a.tau.iter().zip(&rec_b.tau).enumerate() {
            assert_eq!(
                (bits(a.tau_l_nm), bits(a.tau_r_nm)),
                (bits(b.tau_l_nm), bits(b.tau_r_nm)),
                "{kind:?} k = {k}"
            );
        }
        for (k, (a, b)) in rec_a.err_m.iter().zip(&rec_b.err_m).enumerate() {
            assert_eq!(bits(*a), bits(*b), "{kind:?} error at k = {k}");
        }
        assert_eq!(rec_a.channels, rec_b.channels, "{kind:?}");
        assert_eq!(rec_a.channels[10][0].0, "e_x_m");
    }
}

/// The law tracks: on the paper circle from rest it closes the 2 m initial gap. Thresholds
/// from a measurement (see the assertion messages), with margin: the point is that the example
/// is a working controller, not its quality.
#[test]
fn pd_law_tracks_the_circle_on_both_plants() {
    let h = handshake(40.0);
    for kind in [PlantKind::Reduced, PlantKind::Planar] {
        let mut local = PdOnD::from_handshake(&h, PdGains::default());
        let (out, rec) = run_loop(kind, &mut local, 40.0, &|| None);
        assert!(out.error.is_none(), "{kind:?}: {:?}", out.error);
        let last_10s = &rec.err_m[rec.err_m.len() - 10_000..];
        let worst = last_10s.iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "{kind:?}: initial error {:.3} m, worst over the last 10 s {worst:.4} m",
            rec.err_m[0]
        );
        assert!(rec.err_m[0] > 1.9);
        assert!(
            worst < 0.05,
            "{kind:?}: worst error over the last 10 s {worst} m"
        );
    }
}
