//! Command-line flags and the recording stream.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::VizError;
use crate::blueprint::blueprint;

/// Default URL of `--connect` without a value: a viewer on this machine.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// How long [`Recording::finish`] waits for a sink to drain.
pub const FLUSH_TIMEOUT: Duration = Duration::from_secs(10);

/// How long `--connect` waits for the viewer to answer a new connection ([`probe_viewer`]).
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(5);

/// Granularity of the waits of this module: a signal is seen within this time.
const POLL: Duration = Duration::from_millis(100);

/// The rerun flags of a command: at most one of `--save FILE.rrd`, `--connect [URL]`,
/// `--spawn`. Flatten into a clap parser with `#[command(flatten)] record: RecordArgs`. With
/// none of them nothing is recorded and [`open_stream`] returns `Ok(None)` without touching
/// rerun.
#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct RecordArgs {
    /// Record the run(s) with rerun into FILE.rrd (open it with `rerun FILE.rrd`).
    #[arg(long, value_name = "FILE.rrd", conflicts_with_all = ["connect", "spawn"])]
    pub save: Option<PathBuf>,
    /// Stream the run(s) to a running rerun viewer; URL defaults to
    /// rerun+http://127.0.0.1:9876/proxy.
    #[arg(
        long,
        value_name = "URL",
        num_args = 0..=1,
        default_missing_value = DEFAULT_CONNECT_URL,
        conflicts_with = "spawn"
    )]
    pub connect: Option<String>,
    /// Start a rerun viewer (the `rerun` executable on PATH) and stream the run(s) to it.
    #[arg(long)]
    pub spawn: bool,
    /// Simulation time between two recorded samples [s] (with --save/--connect/--spawn)
    /// [default: 0.02].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub record_every: Option<f64>,
}

/// [`RecordArgs::record_every`] when the flag is not given [s].
pub const DEFAULT_RECORD_EVERY_S: f64 = 0.02;

impl RecordArgs {
    /// True if one of `--save`, `--connect`, `--spawn` was given.
    pub fn is_enabled(&self) -> bool {
        self.save.is_some() || self.connect.is_some() || self.spawn
    }

    /// The recording's sample spacing [s]: the flag's, or [`DEFAULT_RECORD_EVERY_S`].
    pub fn record_every_s(&self) -> f64 {
        self.record_every.unwrap_or(DEFAULT_RECORD_EVERY_S)
    }

    /// The warning for flags that do nothing: `--record-every` without a recording.
    pub fn unused_flags(&self) -> Option<String> {
        (self.record_every.is_some() && !self.is_enabled()).then(|| {
            "--record-every does nothing without --save FILE.rrd, --connect or --spawn (no \
             recording is made)"
                .to_owned()
        })
    }
}

/// An open rerun recording with skidlab's blueprint. Cheap to clone (the stream is shared);
/// every [`crate::RerunRecorder`] of a command logs into the same one.
#[derive(Debug, Clone)]
pub struct Recording {
    rec: RecordingStream,
    record_every_s: f64,
    /// The viewer's URL for `--connect` and `--spawn`: a network sink, whose drop can block
    /// for good on a viewer that does not read. `None` for a file.
    network: Option<String>,
}

/// Opens the recording the flags ask for; `Ok(None)` when none was given.
pub fn open_stream(args: &RecordArgs, app_id: &str) -> Result<Option<Recording>, VizError> {
    let every = args.record_every_s();
    if let Some(path) = &args.save {
        return Recording::save(path, app_id).map(|r| Some(r.with_record_every(every)));
    }
    if let Some(url) = &args.connect {
        probe_viewer(url, ANSWER_TIMEOUT)?;
        let rec = builder(app_id)?
            .connect_grpc_opts(url.clone())
            .map_err(|e| open_err(format!("connect to {url}"), e))?;
        let mut r = Recording::from_stream(rec).with_record_every(every);
        r.network = Some(url.clone());
        return Ok(Some(r));
    }
    if args.spawn {
        let rec = builder(app_id)?
            .spawn()
            .map_err(|e| open_err("spawn a viewer (is `rerun` on PATH?)".into(), e))?;
        let mut r = Recording::from_stream(rec).with_record_every(every);
        // `spawn` starts a viewer listening at the default URL and connects there.
        r.network = Some(DEFAULT_CONNECT_URL.into());
        return Ok(Some(r));
    }
    Ok(None)
}

fn builder(app_id: &str) -> Result<RecordingStreamBuilder, VizError> {
    let id = rerun::ApplicationId::try_new(app_id)
        .map_err(|e| open_err(format!("application id `{app_id}`"), e))?;
    Ok(RecordingStreamBuilder::new(id).with_blueprint(blueprint()))
}

fn open_err(what: String, e: impl std::fmt::Display) -> VizError {
    VizError::Open {
        what,
        message: e.to_string(),
    }
}

impl Recording {
    /// Opens a recording that writes to an `.rrd` file (what `--save` does).
    pub fn save(path: &Path, app_id: &str) -> Result<Self, VizError> {
        let rec = builder(app_id)?
            .save(path)
            .map_err(|e| open_err(format!("save to {}", path.display()), e))?;
        Ok(Self::from_stream(rec))
    }

    /// Wraps an existing stream (its blueprint is the caller's).
    pub fn from_stream(rec: RecordingStream) -> Self {
        Self {
            rec,
            record_every_s: 0.02,
            network: None,
        }
    }

    /// Sets the default decimation of the recorders made from this recording [s of sim time].
    pub fn with_record_every(mut self, every_s: f64) -> Self {
        if every_s.is_finite() && every_s >= 0.0 {
            self.record_every_s = every_s;
        }
        self
    }

    /// Default decimation of the recorders [s of sim time] (0.02 s unless set).
    pub fn record_every_s(&self) -> f64 {
        self.record_every_s
    }

    /// The underlying rerun stream, for logging beyond what this crate offers.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Replaces the recording's blueprint by the per-run layout of
    /// [`crate::blueprint::layout_for_runs`] ("rapier vs analytic" first, then one tab per run,
    /// then all runs), made active and default; returns the layout sent.
    pub fn send_layout(
        &self,
        runs: &[(&str, &str)],
        validation_names: &[String],
    ) -> Result<Vec<crate::TabSpec>, VizError> {
        let tabs = crate::blueprint::layout_for_runs(runs, validation_names);
        crate::blueprint::blueprint_for_runs(&tabs)
            .send(
                &self.rec,
                rerun::blueprint::BlueprintActivation {
                    make_active: true,
                    make_default: true,
                },
            )
            .map_err(|e| crate::series::log_err("blueprint", e))?;
        Ok(tabs)
    }

    /// Flushes everything logged so far to the sink, waiting at most [`FLUSH_TIMEOUT`] and
    /// less when a signal arrives ([`skidlab_core::stop::stop_requested`]). Dropping the last
    /// clone also flushes, without reporting errors.
    ///
    /// A network sink that does not drain in time (a viewer that stopped reading) is given up:
    /// the stream is leaked so that dropping the last clone does not block for good (rerun's
    /// gRPC client waits without a timeout on drop), and [`VizError::NoAnswer`] is returned.
    pub fn finish(&self) -> Result<(), VizError> {
        let t0 = Instant::now();
        loop {
            match self.rec.flush_with_timeout(POLL) {
                Ok(()) => return Ok(()),
                Err(rerun::sink::SinkFlushError::Timeout) => {}
                Err(e) => {
                    // E.g. nothing listening at the URL: rerun's client has given up already
                    // and its drop returns; leak anyway, a second drop wait is not worth it.
                    self.abandon();
                    return Err(VizError::Flush(e.to_string()));
                }
            }
            let interrupted = skidlab_core::stop::stop_requested();
            if !interrupted && t0.elapsed() < FLUSH_TIMEOUT {
                continue;
            }
            let Some(url) = &self.network else {
                // A file sink: its drop finishes writing; report the timeout.
                return Err(VizError::Flush(if interrupted {
                    "interrupted by a signal".into()
                } else {
                    format!("timed out after {} s", FLUSH_TIMEOUT.as_secs())
                }));
            };
            self.abandon();
            return Err(if interrupted {
                VizError::Interrupted { url: url.clone() }
            } else {
                VizError::NoAnswer {
                    url: url.clone(),
                    waited_s: t0.elapsed().as_secs_f64(),
                }
            });
        }
    }

    /// Leaks one handle of a network stream, so that dropping the others never runs rerun's
    /// unbounded shutdown flush. Nothing more reaches the sink; the OS closes the socket at
    /// exit.
    fn abandon(&self) {
        if self.network.is_some() {
            std::mem::forget(self.rec.clone());
        }
    }
}

/// Checks that something at a `rerun+http://HOST:PORT/...` URL answers: connects, sends the
/// HTTP/2 connection preface and an empty SETTINGS frame (what a gRPC client sends first) and
/// waits up to `timeout` for any reply byte or a close. A viewer answers at once with its own
/// SETTINGS; a stalled process that accepts connections and never reads nor writes does not,
/// and gets [`VizError::NoAnswer`] before the run instead of a hang after it. A refused
/// connection (no viewer yet) is left to rerun, which retries for a few seconds and then
/// reports it; `https` URLs are not probed. A signal stops the wait
/// ([`VizError::Interrupted`]).
pub fn probe_viewer(url: &str, timeout: Duration) -> Result<(), VizError> {
    use std::io::{Read, Write};
    use std::net::{TcpStream, ToSocketAddrs};
    let Some(rest) = url
        .strip_prefix("rerun+http://")
        .or_else(|| url.strip_prefix("http://"))
    else {
        return Ok(());
    };
    let authority = rest.split('/').next().unwrap_or(rest);
    let authority = if authority.contains(':') {
        authority.to_string()
    } else {
        format!("{authority}:80")
    };
    let Ok(addrs) = authority.to_socket_addrs() else {
        return Ok(()); // rerun reports a bad host itself
    };
    let t0 = Instant::now();
    let mut stream = None;
    for a in addrs {
        if let Ok(s) = TcpStream::connect_timeout(&a, timeout.min(Duration::from_secs(2))) {
            stream = Some(s);
            break;
        }
    }
    let Some(mut s) = stream else {
        return Ok(());
    };
    // Preface, then a SETTINGS frame: length 0, type 4, flags 0, stream 0.
    let mut hello = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n".to_vec();
    hello.extend_from_slice(&[0, 0, 0, 4, 0, 0, 0, 0, 0]);
    let _ = s.set_write_timeout(Some(timeout));
    if s.write_all(&hello).is_err() {
        return Ok(()); // reset: rerun reports it
    }
    let _ = s.set_read_timeout(Some(POLL));
    let mut b = [0u8; 1];
    loop {
        match s.read(&mut b) {
            Ok(_) => return Ok(()), // a byte, or a close: it answered
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(_) => return Ok(()),
        }
        if skidlab_core::stop::stop_requested() {
            return Err(VizError::Interrupted { url: url.into() });
        }
        if t0.elapsed() >= timeout {
            return Err(VizError::NoAnswer {
                url: url.into(),
                waited_s: t0.elapsed().as_secs_f64(),
            });
        }
    }
}
