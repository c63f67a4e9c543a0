//! External-process controllers of skidlab (issue 15, item 2): a controller written in any
//! language runs as a child process and speaks a lockstep, newline-delimited JSON protocol on
//! its stdin and stdout (`docs/controller-protocol.md`, version 1). [`ExecController`]
//! implements [`skidlab_core::Controller`], so the loop, the metrics and the recordings treat
//! it like a built-in controller; the controller sees the measured pose and the reference,
//! never the plant.
//!
//! Also here: [`PdLaw`] / [`PdOnD`], the example PD law on D that
//! `examples/controllers/pd_d.py` and `examples/pd_d.rs` implement over the pipe, and
//! [`measure_pipe_rate`] for `skidlab bench`. No physics dependency: this crate depends on
//! `skidlab-core` and `skidlab-control` only.

pub mod exec;
pub mod json;
pub mod pd;
pub mod protocol;
pub mod rate;

pub use exec::{
    ExecConfig, ExecController, ExecError, ExecErrorDetails, ExecFailure, FailureProbe,
    SharedLines, StderrSink, external_trace,
};
pub use pd::{PD_TRACE, PdGains, PdLaw, PdOnD, PdStep};
pub use protocol::{Handshake, PROTOCOL_VERSION, Ready, sample_fields};
pub use rate::{PipeRate, measure_pipe_rate, pose_on_reference};
