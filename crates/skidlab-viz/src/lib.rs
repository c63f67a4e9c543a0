//! Rerun recording of skidlab runs. This crate is the only one of skidlab that depends on
//! [rerun](https://rerun.io) (0.36, `default-features = false, features = ["sdk"]`); its public
//! API keeps rerun's types inside except for the [`Recording::stream`] escape hatch.
//!
//! - [`RecordArgs`] gives a command the conventional `--save FILE.rrd | --connect [URL] |
//!   --spawn` flags (flatten it into a clap parser). Unlike `rerun::clap::RerunArgs`, which
//!   always records (it spawns a viewer when no flag is given), nothing is recorded when no flag
//!   is given: [`open_stream`] then returns `Ok(None)`.
//! - [`Recording`] is one open recording stream with skidlab's blueprint (3D view beside the
//!   plots, grouped by what they validate), shared by every run of a command.
//! - [`RerunRecorder`] is a [`skidlab_sim::Observer`] for one plant × controller run: it logs
//!   the 3D scene (ground and terrain regions coloured by μ, the vehicle, the reference, the
//!   trail of the output point D, the ICR, the velocity, per-wheel contact forces) and the time
//!   series of the validation quantities (spec sec. 8) on the `sim_time` timeline [s].
//! - [`ValidationLogger`] is the hook a validator calls to log a validation quantity against
//!   its threshold, with its verdict.
//!
//! Entity paths are listed in `docs/viewer.md` and in [`paths`].

mod args;
mod blueprint;
mod colors;
pub mod inspect;
pub mod paths;
mod recorder;
mod scene;
mod series;

pub use args::{
    ANSWER_TIMEOUT, DEFAULT_CONNECT_URL, FLUSH_TIMEOUT, RecordArgs, Recording, open_stream,
    probe_viewer,
};
pub use blueprint::{BLUEPRINT_GROUPS, TabSpec, ViewKind, ViewSpec, layout_for_runs};
pub use recorder::{ChassisBox, RecorderOptions, RerunRecorder, RunInfo, ValidationLogger};

/// Errors of this crate: opening a sink, logging, flushing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VizError {
    /// The recording stream could not be created (file not writable, viewer not spawned, bad
    /// URL).
    #[error("cannot open the rerun recording ({what}): {message}")]
    Open {
        /// Which sink (`save to FILE`, `connect to URL`, `spawn`).
        what: String,
        /// Rerun's message.
        message: String,
    },
    /// Logging failed (serialisation).
    #[error("cannot log `{entity}` to the rerun recording: {message}")]
    Log {
        /// Entity path.
        entity: String,
        /// Rerun's message.
        message: String,
    },
    /// Flushing the sink failed or timed out.
    #[error("cannot flush the rerun recording: {0}")]
    Flush(String),
    /// `--connect`: something accepts connections at the URL but does not answer (a stalled
    /// or half-started viewer), when connecting or while the recording drains.
    #[error("the viewer at {url} does not answer (no reply within {waited_s:.0} s)")]
    NoAnswer {
        /// The `--connect` URL.
        url: String,
        /// How long it was waited for [s].
        waited_s: f64,
    },
    /// A signal (SIGINT / SIGTERM) stopped the wait for the viewer.
    #[error("interrupted by a signal while waiting for the viewer at {url}")]
    Interrupted {
        /// The `--connect` URL.
        url: String,
    },
}

/// True if the `.rrd` file at `path` ends with rerun's stream footer (`RRF2` `FOOT` and the
/// entry count), which the file sink writes last: a recording cut short by a failed write (a
/// full disk) lacks it.
pub fn rrd_is_complete(path: &std::path::Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let mut tail = [0u8; 12];
    if f.seek(SeekFrom::End(-12)).is_err() || f.read_exact(&mut tail).is_err() {
        return false;
    }
    &tail[..8] == b"RRF2FOOT"
}
