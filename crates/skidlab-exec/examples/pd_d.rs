//! The PD law on D as an external controller written in Rust (the compiled twin of
//! `examples/controllers/pd_d.py`): `cargo build --release -p skidlab-exec --example pd_d`,
//! then `skidlab run SC --controller exec:target/release/examples/pd_d` (add `--binary` for
//! the binary framing).
//!
//! It speaks protocol version 1 on stdin/stdout with the crate's own reader, so it gives the
//! same torques as the Python script and as the in-process `PdOnD`.

use std::io::{BufRead, Read, Write};
use std::process::ExitCode;

use skidlab_exec::protocol::{
    Framing, Handshake, Incoming, Ready, SAMPLE_RECORD_BYTES, SampleMsg, decode_sample_binary,
    encode_reply, encode_reply_binary,
};
use skidlab_exec::{PD_TRACE, PdGains, PdLaw};

fn main() -> ExitCode {
    let binary = std::env::args().skip(1).any(|a| a == "--binary");
    match serve(binary) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pd_d: {e}");
            ExitCode::from(2)
        }
    }
}

fn serve(binary: bool) -> Result<(), String> {
    let io = |e: std::io::Error| e.to_string();
    let stdin = std::io::stdin();
    let mut inp = stdin.lock();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut line = String::new();
    inp.read_line(&mut line).map_err(io)?;
    let hs = Handshake::from_json(line.trim_end()).map_err(|e| format!("handshake: {e}"))?;
    let mut law = PdLaw::from_handshake(&hs, PdGains::default());
    let ready = Ready {
        name: Some("pd_d (Rust)".into()),
        trace: PD_TRACE.iter().map(|s| s.to_string()).collect(),
        framing: if binary {
            Framing::Binary
        } else {
            Framing::Json
        },
    };
    writeln!(out, "{}", ready.to_json()).map_err(io)?;
    out.flush().map_err(io)?;
    let mut reply = String::new();
    let mut record = [0u8; SAMPLE_RECORD_BYTES];
    let mut reply_bin = Vec::new();
    loop {
        let incoming = if binary {
            match inp.read_exact(&mut record) {
                Ok(()) => decode_sample_binary(&record)?,
                Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
                Err(e) => return Err(e.to_string()),
            }
        } else {
            line.clear();
            if inp.read_line(&mut line).map_err(io)? == 0 {
                return Ok(()); // EOF: the run is over.
            }
            SampleMsg::from_json(line.trim_end()).map_err(|e| format!("sample: {e}"))?
        };
        let msg = match incoming {
            Incoming::End => return Ok(()),
            Incoming::Sample(m) => m,
        };
        let p = msg.pose;
        let st = law.step(p.x_m, p.y_m, p.theta_rad, &msg.reference);
        if binary {
            let tr = st.trace().map(|(_, v)| v);
            encode_reply_binary(&mut reply_bin, p.k, st.tau_l_nm, st.tau_r_nm, &tr);
            out.write_all(&reply_bin).map_err(io)?;
        } else {
            encode_reply(&mut reply, p.k, st.tau_l_nm, st.tau_r_nm, &st.trace());
            reply.push('\n');
            out.write_all(reply.as_bytes()).map_err(io)?;
        }
        out.flush().map_err(io)?;
    }
}
