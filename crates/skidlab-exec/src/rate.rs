//! Speed of the pipe: samples per second of a lockstep exchange with an external controller,
//! and the share of it spent formatting and parsing JSON in this process.

use std::time::Instant;

use skidlab_core::{Controller, PoseSample};

use crate::exec::{ExecConfig, ExecController, ExecError};
use crate::protocol::{Handshake, encode_sample, parse_reply};

/// What [`measure_pipe_rate`] measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipeRate {
    /// Samples exchanged.
    pub samples: u64,
    /// Wall time of the exchanges, spawn and handshake excluded [s].
    pub wall_s: f64,
    /// samples / wall_s [1/s].
    pub samples_per_s: f64,
    /// Time from spawn to the ready line [s].
    pub startup_s: f64,
    /// This side's JSON work per sample (format the sample line, parse the reply) [µs],
    /// measured separately on the same lines.
    pub codec_us_per_sample: f64,
}

/// The pose of a vehicle whose output point D sits on the reference at `t_s`, heading along
/// the reference's velocity (a plausible pose stream that needs no plant).
pub fn pose_on_reference(h: &Handshake, k: u64) -> PoseSample {
    let t_s = k as f64 * h.sample_period_s;
    let r = h.trajectory.eval(t_s);
    let th = r.d1_m_s[1].atan2(r.d1_m_s[0]);
    PoseSample {
        k,
        t_s,
        x_m: r.p_m[0] - h.d0_m * th.cos(),
        y_m: r.p_m[1] - h.d0_m * th.sin(),
        theta_rad: th,
    }
}

/// Spawns the controller of `cfg`, exchanges `samples` samples of [`pose_on_reference`] with
/// it, and measures the rate (for `skidlab bench`). The controller's torques are not used.
pub fn measure_pipe_rate(
    cfg: &ExecConfig,
    handshake: &Handshake,
    samples: u64,
) -> Result<PipeRate, ExecError> {
    let t0 = Instant::now();
    let mut ctl = ExecController::spawn(cfg, handshake.clone(), handshake.trajectory.clone())?;
    let startup_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    for k in 0..samples {
        ctl.update(&pose_on_reference(handshake, k));
        if let Some(e) = ctl.failure() {
            return Err(e.clone());
        }
    }
    let wall_s = t1.elapsed().as_secs_f64();
    drop(ctl);

    // The same lines through this side's codec alone; the reply is a typical one with four
    // trace channels.
    let reply = r#"{"k":12345,"tau_l_nm":1.2345678901234567,"tau_r_nm":-0.12345678901234568,"trace":{"e_x_m":0.0012345678901234567,"e_y_m":-0.0023456789012345678,"omega_des_rad_s":0.2000000000000001,"eta1_m_s":0.39999999999999997}}"#;
    let mut channels: Vec<(String, f64)> = ["e_x_m", "e_y_m", "omega_des_rad_s", "eta1_m_s"]
        .iter()
        .map(|n| (n.to_string(), 0.0))
        .collect();
    let n_codec = samples.clamp(1, 20_000);
    let mut line = String::new();
    let mut sink = 0.0;
    let t2 = Instant::now();
    for k in 0..n_codec {
        let p = pose_on_reference(handshake, k);
        encode_sample(&mut line, &p, &handshake.trajectory.eval(p.t_s));
        if let Ok(r) = parse_reply(reply, &mut channels) {
            sink += r.tau_l_nm + line.len() as f64;
        }
    }
    let codec_s = t2.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    Ok(PipeRate {
        samples,
        wall_s,
        samples_per_s: samples as f64 / wall_s.max(1e-12),
        startup_s,
        codec_us_per_sample: 1e6 * codec_s / n_codec as f64,
    })
}
