//! The PD law on D as an external controller written in Rust (the compiled twin of
//! `examples/controllers/pd_d.py`): `cargo build --release -p skidlab-exec --example pd_d`,
//! then `skidlab run SC --controller exec:target/release/examples/pd_d`.
//!
//! It speaks protocol version 1 on stdin/stdout with the crate's own reader, so it gives the
//! same torques as the Python script and as the in-process `PdOnD`.

use std::io::{BufRead, Write};
use std::process::ExitCode;

use skidlab_exec::protocol::{Handshake, Incoming, Ready, SampleMsg, encode_reply};
use skidlab_exec::{PD_TRACE, PdGains, PdLaw};

fn main() -> ExitCode {
    match serve() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pd_d: {e}");
            ExitCode::from(2)
        }
    }
}

fn serve() -> Result<(), String> {
    let stdin = std::io::stdin();
    let mut inp = stdin.lock();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut line = String::new();
    inp.read_line(&mut line).map_err(|e| e.to_string())?;
    let hs = Handshake::from_json(line.trim_end()).map_err(|e| format!("handshake: {e}"))?;
    let mut law = PdLaw::from_handshake(&hs, PdGains::default());
    let ready = Ready {
        name: Some("pd_d (Rust)".into()),
        trace: PD_TRACE.iter().map(|s| s.to_string()).collect(),
    };
    writeln!(out, "{}", ready.to_json()).map_err(|e| e.to_string())?;
    out.flush().map_err(|e| e.to_string())?;
    let mut reply = String::new();
    loop {
        line.clear();
        if inp.read_line(&mut line).map_err(|e| e.to_string())? == 0 {
            return Ok(()); // EOF: the run is over.
        }
        let msg = match SampleMsg::from_json(line.trim_end()).map_err(|e| format!("sample: {e}"))? {
            Incoming::End => return Ok(()),
            Incoming::Sample(m) => m,
        };
        let p = msg.pose;
        let st = law.step(p.x_m, p.y_m, p.theta_rad, &msg.reference);
        encode_reply(&mut reply, p.k, st.tau_l_nm, st.tau_r_nm, &st.trace());
        reply.push('\n');
        out.write_all(reply.as_bytes()).map_err(|e| e.to_string())?;
        out.flush().map_err(|e| e.to_string())?;
    }
}
