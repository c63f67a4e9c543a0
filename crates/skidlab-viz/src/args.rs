//! Command-line flags and the recording stream.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::VizError;
use crate::blueprint::blueprint;

/// Default URL of `--connect` without a value: a viewer on this machine.
pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// How long [`Recording::finish`] waits for a network sink to drain.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(10);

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
    /// Simulation time between two recorded samples [s] (with --save/--connect/--spawn).
    #[arg(long, value_name = "S", default_value_t = 0.02)]
    pub record_every: f64,
}

impl RecordArgs {
    /// True if one of `--save`, `--connect`, `--spawn` was given.
    pub fn is_enabled(&self) -> bool {
        self.save.is_some() || self.connect.is_some() || self.spawn
    }
}

/// An open rerun recording with skidlab's blueprint. Cheap to clone (the stream is shared);
/// every [`crate::RerunRecorder`] of a command logs into the same one.
#[derive(Debug, Clone)]
pub struct Recording {
    rec: RecordingStream,
    record_every_s: f64,
}

/// Opens the recording the flags ask for; `Ok(None)` when none was given.
pub fn open_stream(args: &RecordArgs, app_id: &str) -> Result<Option<Recording>, VizError> {
    let every = args.record_every;
    if let Some(path) = &args.save {
        return Recording::save(path, app_id).map(|r| Some(r.with_record_every(every)));
    }
    if let Some(url) = &args.connect {
        let rec = builder(app_id)?
            .connect_grpc_opts(url.clone())
            .map_err(|e| open_err(format!("connect to {url}"), e))?;
        return Ok(Some(Recording::from_stream(rec).with_record_every(every)));
    }
    if args.spawn {
        let rec = builder(app_id)?
            .spawn()
            .map_err(|e| open_err("spawn a viewer (is `rerun` on PATH?)".into(), e))?;
        return Ok(Some(Recording::from_stream(rec).with_record_every(every)));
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

    /// Logs a static text document (e.g. the scenario file) at `/scenario`.
    pub fn log_scenario_text(&self, title: &str, text: &str) -> Result<(), VizError> {
        let body = format!("# {title}\n\n```toml\n{text}\n```\n");
        self.rec
            .log_static(
                "/scenario",
                &rerun::TextDocument::new(body).with_media_type(rerun::MediaType::markdown()),
            )
            .map_err(|e| crate::series::log_err("/scenario", e))
    }

    /// Flushes everything logged so far to the sink (waits at most 10 s for a network sink).
    /// Dropping the last clone also flushes, without reporting errors.
    pub fn finish(&self) -> Result<(), VizError> {
        self.rec
            .flush_with_timeout(FLUSH_TIMEOUT)
            .map_err(|e| VizError::Flush(e.to_string()))
    }
}
