//! [`ExecController`]: a controller in another process, spoken to over its stdin and stdout
//! (protocol version 1, `docs/controller-protocol.md`).
//!
//! Threads: the loop's thread writes each sample line and waits for the reply on a channel
//! with `recv_timeout`; a reader thread turns the child's stdout into lines; a second one
//! passes its stderr through, each line prefixed, and keeps a tail for diagnostics; a watchdog
//! kills the child if a write to it blocks longer than the timeout (a child that answers
//! without reading fills the pipe). The child runs in its own process group, so that `sh -c`
//! and whatever it starts are killed together.

use std::collections::VecDeque;
use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use skidlab_control::Trajectory;
use skidlab_core::{ControlTrace, Controller, PoseSample, WheelTorques};

use crate::protocol::{END_LINE, Handshake, Ready, encode_sample, parse_reply};

/// Longest line accepted from the controller's stdout [bytes]; beyond it the run stops.
pub const MAX_LINE_BYTES: usize = 1 << 20;
/// Longest stderr line kept [bytes]; the rest of the line is dropped.
const MAX_STDERR_LINE_BYTES: usize = 8 << 10;
/// Characters of a line quoted in a diagnostic.
const QUOTE_CHARS: usize = 240;

/// Where the child's stderr goes (each line prefixed with [`ExecConfig::stderr_prefix`]).
#[derive(Debug, Clone, Default)]
pub enum StderrSink {
    /// Our own stderr.
    #[default]
    Parent,
    /// A shared buffer of prefixed lines (tests, embedding applications).
    Capture(SharedLines),
    /// Nowhere (the tail is still kept for diagnostics).
    Discard,
}

/// Lines shared between threads (the captured stderr of a child).
#[derive(Debug, Clone, Default)]
pub struct SharedLines(Arc<Mutex<Vec<String>>>);

impl SharedLines {
    /// A copy of the lines so far.
    pub fn lines(&self) -> Vec<String> {
        self.0.lock().map(|l| l.clone()).unwrap_or_default()
    }

    fn push(&self, line: String) {
        if let Ok(mut l) = self.0.lock() {
            l.push(line);
        }
    }
}

/// How to start and talk to an external controller.
#[derive(Debug, Clone)]
pub struct ExecConfig {
    /// Shell command, run as `sh -c COMMAND` (e.g. `python3 ctrl.py --kp 4`).
    pub command: String,
    /// Controller name in outputs (`Controller::name`).
    pub name: String,
    /// Working directory of the child; `None`: ours.
    pub working_dir: Option<PathBuf>,
    /// Longest wait for the ready line after the handshake [s] (interpreter start, imports).
    pub startup_timeout_s: f64,
    /// Longest wait for the reply to one sample [s].
    pub sample_timeout_s: f64,
    /// Longest wait for the child to exit after the end line before it is killed [s].
    pub end_timeout_s: f64,
    /// Prefix of each passed-through stderr line.
    pub stderr_prefix: String,
    /// Where stderr goes.
    pub stderr: StderrSink,
    /// Lines of stderr quoted in a diagnostic.
    pub stderr_tail_lines: usize,
    /// If set, every line sent (`> `) and received (`< `) is written to this file.
    pub transcript: Option<PathBuf>,
}

impl ExecConfig {
    /// A configuration with the defaults: name `exec`, 10 s to start, 2 s per sample, 1 s to
    /// exit, stderr to ours prefixed `[ctrl] `, 20 lines of stderr in diagnostics.
    pub fn new(command: impl Into<String>) -> Self {
        Self {
            command: command.into(),
            name: "exec".into(),
            working_dir: None,
            startup_timeout_s: 10.0,
            sample_timeout_s: 2.0,
            end_timeout_s: 1.0,
            stderr_prefix: "[ctrl] ".into(),
            stderr: StderrSink::Parent,
            stderr_tail_lines: 20,
            transcript: None,
        }
    }

    /// The configuration of a controller spec `exec:COMMAND` (the CLI's `--controller`
    /// value), or `None` if the spec does not start with `exec:` or the command is empty.
    pub fn from_spec(spec: &str) -> Option<Self> {
        let cmd = spec.strip_prefix("exec:")?.trim();
        (!cmd.is_empty()).then(|| Self::new(cmd))
    }
}

/// What went wrong with an external controller.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ExecFailure {
    /// The configuration is unusable (empty command, non-positive timeout).
    Config(String),
    /// The command could not be started.
    Spawn(String),
    /// The controller closed its stdout or exited.
    Exited,
    /// No reply within the timeout [s].
    Timeout(f64),
    /// The reply is not what the protocol asks for (not JSON, missing keys, non-finite
    /// torques, undeclared trace channels, unsolicited lines).
    Protocol(String),
    /// Reading or writing the pipes failed.
    Io(String),
}

impl fmt::Display for ExecFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExecFailure::Config(s) => write!(f, "bad configuration: {s}"),
            ExecFailure::Spawn(s) => write!(f, "cannot start it: {s}"),
            ExecFailure::Exited => write!(f, "it exited or closed its stdout"),
            ExecFailure::Timeout(s) => write!(f, "no reply within {s} s (timeout)"),
            ExecFailure::Protocol(s) => write!(f, "bad reply: {s}"),
            ExecFailure::Io(s) => write!(f, "pipe error: {s}"),
        }
    }
}

/// An external controller's failure, with where it happened and what was on the pipes.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecError {
    /// The command.
    pub command: String,
    /// Sample k and t_k [s]; `None` during the handshake.
    pub at: Option<(u64, f64)>,
    /// What went wrong.
    pub failure: ExecFailure,
    /// The last line skidlab sent (truncated).
    pub sent: Option<String>,
    /// The line the controller answered (truncated), if any.
    pub received: Option<String>,
    /// The child's exit status, if it exited.
    pub status: Option<String>,
    /// The last lines of its stderr.
    pub stderr_tail: Vec<String>,
}

impl std::error::Error for ExecError {}

impl fmt::Display for ExecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "external controller `{}` failed ", self.command)?;
        match self.at {
            Some((k, t)) => write!(f, "at sample k = {k}, t = {t} s")?,
            None => write!(f, "during the handshake")?,
        }
        write!(f, ": {}", self.failure)?;
        if let Some(s) = &self.status {
            write!(f, "; {s}")?;
        }
        if let Some(s) = &self.sent {
            write!(f, "\n  skidlab sent: {s}")?;
        }
        if let Some(r) = &self.received {
            write!(f, "\n  it answered:  {r}")?;
        }
        if self.stderr_tail.is_empty() {
            write!(f, "\n  its stderr: (empty)")?;
        } else {
            write!(f, "\n  its stderr (last {} lines):", self.stderr_tail.len())?;
            for l in &self.stderr_tail {
                write!(f, "\n    {l}")?;
            }
        }
        Ok(())
    }
}

/// A shared view of an [`ExecController`]'s failure, to hand to the loop
/// (`skidlab_sim::run_checked`) when the controller itself is boxed as `dyn Controller`.
#[derive(Debug, Clone, Default)]
pub struct FailureProbe(Arc<Mutex<Option<String>>>);

impl FailureProbe {
    /// The diagnostic, once the controller has failed.
    pub fn get(&self) -> Option<String> {
        self.0.lock().ok().and_then(|g| g.clone())
    }

    fn set(&self, msg: String) {
        if let Ok(mut g) = self.0.lock() {
            *g = Some(msg);
        }
    }
}

/// Shortens a line for a diagnostic, on a character boundary.
fn quote(line: &str) -> String {
    let line = line.trim_end_matches(['\n', '\r']);
    match line.char_indices().nth(QUOTE_CHARS) {
        Some((i, _)) => format!("{}… ({} bytes)", &line[..i], line.len()),
        None => line.to_string(),
    }
}

fn render_status(s: ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        _ => format!("{s}"),
    }
}

/// Kills the child's whole process group (it was started as a group leader).
fn kill_group(pid: u32) {
    if let Ok(pid) = i32::try_from(pid) {
        if pid > 0 {
            // SAFETY: kill(2) with a negative pid signals a process group; it takes no
            // pointers and has no memory effects on this process.
            unsafe {
                libc::kill(-pid, libc::SIGKILL);
            }
        }
    }
}

enum OutMsg {
    Line(Vec<u8>),
    TooLong,
    Eof,
    Err(String),
}

/// Reads lines of at most [`MAX_LINE_BYTES`] from the child's stdout into the channel.
fn stdout_reader(out: impl Read, tx: SyncSender<OutMsg>) {
    let mut r = BufReader::with_capacity(64 << 10, out);
    loop {
        let mut line = Vec::new();
        let msg = loop {
            let buf = match r.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => break OutMsg::Err(e.to_string()),
            };
            if buf.is_empty() {
                break OutMsg::Eof;
            }
            match buf.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    line.extend_from_slice(&buf[..i]);
                    r.consume(i + 1);
                    break OutMsg::Line(std::mem::take(&mut line));
                }
                None => {
                    let n = buf.len();
                    line.extend_from_slice(buf);
                    r.consume(n);
                }
            }
            if line.len() > MAX_LINE_BYTES {
                break OutMsg::TooLong;
            }
        };
        let last = !matches!(msg, OutMsg::Line(_));
        if tx.send(msg).is_err() || last {
            return;
        }
    }
}

/// Passes the child's stderr through line by line and keeps the tail.
fn stderr_reader(
    err: impl Read,
    prefix: String,
    sink: StderrSink,
    tail: Arc<Mutex<VecDeque<String>>>,
    tail_lines: usize,
    done: SyncSender<()>,
) {
    let mut r = BufReader::new(err);
    let mut raw = Vec::new();
    loop {
        raw.clear();
        let n = r
            .by_ref()
            .take(MAX_STDERR_LINE_BYTES as u64)
            .read_until(b'\n', &mut raw)
            .unwrap_or(0);
        if n == 0 {
            break;
        }
        if raw.last() != Some(&b'\n') && raw.len() >= MAX_STDERR_LINE_BYTES {
            // Drop the rest of an overlong line.
            let mut rest = Vec::new();
            let _ = r.read_until(b'\n', &mut rest);
        }
        let text = String::from_utf8_lossy(&raw);
        let line = format!("{prefix}{}", text.trim_end_matches(['\n', '\r']));
        match &sink {
            StderrSink::Parent => {
                let mut e = std::io::stderr().lock();
                let _ = writeln!(e, "{line}");
            }
            StderrSink::Capture(c) => c.push(line.clone()),
            StderrSink::Discard => {}
        }
        if let Ok(mut t) = tail.lock() {
            t.push_back(line);
            while t.len() > tail_lines {
                t.pop_front();
            }
        }
    }
    let _ = done.send(());
}

/// State shared with the write watchdog.
#[derive(Debug)]
struct Watch {
    /// Origin of the deadlines.
    epoch: Instant,
    /// Nanoseconds since `epoch` after which a write in progress is stuck; 0: no write.
    deadline_ns: AtomicU64,
    /// Set when the watchdog killed the child.
    fired: AtomicBool,
    /// Set when the controller is dropped.
    stop: AtomicBool,
}

/// A controller in another process (protocol version 1). Built with [`ExecController::spawn`];
/// kills the child on drop (after sending the end line and waiting
/// [`ExecConfig::end_timeout_s`]).
///
/// `update` never returns non-finite torques unless the controller has failed: then it returns
/// NaN torques (the loop stops at that sample even without a failure check) and the
/// diagnostic is in [`ExecController::failure`] and the [`FailureProbe`].
pub struct ExecController {
    cfg: ExecConfig,
    child: Child,
    pid: u32,
    stdin: Option<ChildStdin>,
    rx: Receiver<OutMsg>,
    stderr_tail: Arc<Mutex<VecDeque<String>>>,
    stderr_done: Receiver<()>,
    watch: Arc<Watch>,
    trajectory: Trajectory,
    d0_m: f64,
    ready: Ready,
    channels: Vec<(String, f64)>,
    line: String,
    reply: String,
    transcript: Option<BufWriter<File>>,
    failure: Option<ExecError>,
    probe: FailureProbe,
    exited: Option<ExitStatus>,
}

impl fmt::Debug for ExecController {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ExecController")
            .field("command", &self.cfg.command)
            .field("pid", &self.pid)
            .field("ready", &self.ready)
            .field("failure", &self.failure)
            .finish_non_exhaustive()
    }
}

fn check_timeout(name: &str, v: f64) -> Result<Duration, String> {
    if v.is_finite() && v > 0.0 && v < 1e9 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(format!("{name} = {v} must be finite and > 0"))
    }
}

impl ExecController {
    /// Starts `sh -c COMMAND`, sends the handshake and waits for the ready line. The
    /// trajectory must be the handshake's: the controller evaluates ζ_ref and its three
    /// derivatives at each t_k from it and sends them with the pose.
    pub fn spawn(
        cfg: &ExecConfig,
        handshake: Handshake,
        trajectory: Trajectory,
    ) -> Result<Self, ExecError> {
        let bare = |failure| ExecError {
            command: cfg.command.clone(),
            at: None,
            failure,
            sent: None,
            received: None,
            status: None,
            stderr_tail: Vec::new(),
        };
        if cfg.command.trim().is_empty() {
            return Err(bare(ExecFailure::Config("the command is empty".into())));
        }
        for (n, v) in [
            ("startup_timeout_s", cfg.startup_timeout_s),
            ("sample_timeout_s", cfg.sample_timeout_s),
            ("end_timeout_s", cfg.end_timeout_s),
        ] {
            check_timeout(n, v).map_err(|e| bare(ExecFailure::Config(e)))?;
        }
        if trajectory != handshake.trajectory {
            return Err(bare(ExecFailure::Config(
                "the trajectory differs from the handshake's".into(),
            )));
        }
        let transcript = match &cfg.transcript {
            Some(p) => Some(BufWriter::new(File::create(p).map_err(|e| {
                bare(ExecFailure::Config(format!(
                    "cannot create transcript {}: {e}",
                    p.display()
                )))
            })?)),
            None => None,
        };
        let mut cmd = Command::new("sh");
        cmd.arg("-c")
            .arg(&cfg.command)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        if let Some(d) = &cfg.working_dir {
            cmd.current_dir(d);
        }
        let mut child = cmd
            .spawn()
            .map_err(|e| bare(ExecFailure::Spawn(format!("sh -c: {e}"))))?;
        let pid = child.id();
        let (Some(stdin), Some(stdout), Some(stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            kill_group(pid);
            let _ = child.wait();
            return Err(bare(ExecFailure::Spawn("pipes not available".into())));
        };
        let (tx, rx) = sync_channel(8);
        let spawn_thread = |name: &str, f: Box<dyn FnOnce() + Send>| {
            thread::Builder::new()
                .name(name.to_string())
                .spawn(f)
                .map(|_| ())
                .map_err(|e| e.to_string())
        };
        let tail = Arc::new(Mutex::new(VecDeque::new()));
        let (done_tx, done_rx) = sync_channel(1);
        let watch = Arc::new(Watch {
            epoch: Instant::now(),
            deadline_ns: AtomicU64::new(0),
            fired: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        });
        let started = spawn_thread("ctrl-stdout", Box::new(move || stdout_reader(stdout, tx)))
            .and_then(|_| {
                let (prefix, sink, tail, n) = (
                    cfg.stderr_prefix.clone(),
                    cfg.stderr.clone(),
                    tail.clone(),
                    cfg.stderr_tail_lines,
                );
                spawn_thread(
                    "ctrl-stderr",
                    Box::new(move || stderr_reader(stderr, prefix, sink, tail, n, done_tx)),
                )
            })
            .and_then(|_| {
                let w = watch.clone();
                spawn_thread("ctrl-watchdog", Box::new(move || watchdog(w, pid)))
            });
        if let Err(e) = started {
            kill_group(pid);
            let _ = child.wait();
            return Err(bare(ExecFailure::Spawn(format!(
                "cannot start a thread: {e}"
            ))));
        }
        let mut c = Self {
            cfg: cfg.clone(),
            child,
            pid,
            stdin: Some(stdin),
            rx,
            stderr_tail: tail,
            stderr_done: done_rx,
            watch,
            d0_m: handshake.d0_m,
            trajectory,
            ready: Ready::default(),
            channels: Vec::new(),
            line: handshake.to_json(),
            reply: String::new(),
            transcript,
            failure: None,
            probe: FailureProbe::default(),
            exited: None,
        };
        let timeout = Duration::from_secs_f64(cfg.startup_timeout_s);
        let ready = c
            .exchange(timeout)
            .and_then(|()| Ready::from_json(&c.reply).map_err(ExecFailure::Protocol));
        match ready {
            Ok(r) => {
                c.channels = r.trace.iter().map(|n| (n.clone(), f64::NAN)).collect();
                c.ready = r;
                Ok(c)
            }
            Err(f) => Err(c.fail(None, f)),
        }
    }

    /// The ready line's content: the controller's own name and its trace channels.
    pub fn ready(&self) -> &Ready {
        &self.ready
    }

    /// The names of the trace channels declared in the ready line, in order (known before
    /// the first sample, for a CSV header).
    pub fn channel_names(&self) -> Vec<String> {
        self.ready.trace.clone()
    }

    /// The failure, once the controller has failed.
    pub fn failure(&self) -> Option<&ExecError> {
        self.failure.as_ref()
    }

    /// A probe that sees the failure after the controller is boxed as `dyn Controller`.
    pub fn failure_probe(&self) -> FailureProbe {
        self.probe.clone()
    }

    /// The child's process id (its process group id too).
    pub fn pid(&self) -> u32 {
        self.pid
    }

    fn stderr_tail(&self) -> Vec<String> {
        self.stderr_tail
            .lock()
            .map(|t| t.iter().cloned().collect())
            .unwrap_or_default()
    }

    /// Writes `self.line` and waits for one reply line into `self.reply`.
    fn exchange(&mut self, timeout: Duration) -> Result<(), ExecFailure> {
        self.reply.clear();
        // In lockstep nothing may arrive before the line is sent.
        match self.rx.try_recv() {
            Ok(OutMsg::Line(l)) => {
                self.reply = String::from_utf8_lossy(&l).into_owned();
                return Err(ExecFailure::Protocol(
                    "a line arrived before the sample was sent (one reply per sample)".into(),
                ));
            }
            Ok(OutMsg::Eof) | Err(TryRecvError::Disconnected) => return Err(ExecFailure::Exited),
            Ok(OutMsg::TooLong) => {
                return Err(ExecFailure::Protocol(format!(
                    "a line longer than {MAX_LINE_BYTES} bytes"
                )));
            }
            Ok(OutMsg::Err(e)) => return Err(ExecFailure::Io(format!("reading its stdout: {e}"))),
            Err(TryRecvError::Empty) => {}
        }
        if let Some(t) = self.transcript.as_mut() {
            let _ = writeln!(t, "> {}", self.line);
        }
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(ExecFailure::Exited);
        };
        self.line.push('\n');
        let deadline = self.watch.epoch.elapsed() + timeout;
        self.watch
            .deadline_ns
            .store(deadline.as_nanos().max(1) as u64, Ordering::SeqCst);
        let wrote = stdin.write_all(self.line.as_bytes());
        self.watch.deadline_ns.store(0, Ordering::SeqCst);
        self.line.pop();
        if let Err(e) = wrote {
            return Err(if self.watch.fired.load(Ordering::SeqCst) {
                ExecFailure::Timeout(timeout.as_secs_f64())
            } else if e.kind() == std::io::ErrorKind::BrokenPipe {
                ExecFailure::Exited
            } else {
                ExecFailure::Io(format!("writing its stdin: {e}"))
            });
        }
        let left = deadline.saturating_sub(self.watch.epoch.elapsed());
        match self.rx.recv_timeout(left) {
            Ok(OutMsg::Line(l)) => {
                self.reply = match String::from_utf8(l) {
                    Ok(s) => s,
                    Err(e) => {
                        self.reply = String::from_utf8_lossy(e.as_bytes()).into_owned();
                        return Err(ExecFailure::Protocol("the reply is not UTF-8".into()));
                    }
                };
                if self.reply.ends_with('\r') {
                    self.reply.pop();
                }
                if let Some(t) = self.transcript.as_mut() {
                    let _ = writeln!(t, "< {}", self.reply);
                }
                Ok(())
            }
            Ok(OutMsg::Eof) | Err(RecvTimeoutError::Disconnected) => Err(ExecFailure::Exited),
            Ok(OutMsg::TooLong) => Err(ExecFailure::Protocol(format!(
                "a line longer than {MAX_LINE_BYTES} bytes"
            ))),
            Ok(OutMsg::Err(e)) => Err(ExecFailure::Io(format!("reading its stdout: {e}"))),
            Err(RecvTimeoutError::Timeout) => Err(ExecFailure::Timeout(timeout.as_secs_f64())),
        }
    }

    /// Waits up to `d` for the child to exit; returns its status if it did.
    fn wait_exit(&mut self, d: Duration) -> Option<ExitStatus> {
        if let Some(s) = self.exited {
            return Some(s);
        }
        let t0 = Instant::now();
        loop {
            match self.child.try_wait() {
                Ok(Some(s)) => {
                    self.exited = Some(s);
                    return Some(s);
                }
                Ok(None) if t0.elapsed() < d => thread::sleep(Duration::from_millis(1)),
                _ => return None,
            }
        }
    }

    /// Kills the child's process group (if not reaped yet) and reaps it.
    fn kill(&mut self) {
        if self.exited.is_none() {
            kill_group(self.pid);
            if let Ok(s) = self.child.wait() {
                self.exited = Some(s);
            }
        }
    }

    /// Records a failure: stops the child, collects its status and stderr tail.
    fn fail(&mut self, at: Option<(u64, f64)>, failure: ExecFailure) -> ExecError {
        // A child that exited is given a moment to be reaped, so that its status is known;
        // any other failure kills it.
        if failure == ExecFailure::Exited {
            self.wait_exit(Duration::from_millis(500));
        }
        self.kill();
        self.stdin = None;
        // Let the stderr reader drain what the child wrote before it died.
        let _ = self.stderr_done.recv_timeout(Duration::from_millis(500));
        let e = ExecError {
            command: self.cfg.command.clone(),
            at,
            failure,
            sent: Some(quote(&self.line)),
            received: (!self.reply.is_empty()).then(|| quote(&self.reply)),
            status: self.exited.map(render_status),
            stderr_tail: self.stderr_tail(),
        };
        self.probe.set(e.to_string());
        self.failure = Some(e.clone());
        e
    }

    /// Ends the run: sends the end line, closes the child's stdin and waits up to
    /// [`ExecConfig::end_timeout_s`] for it to exit (then kills it). Returns its exit status.
    /// Called by `drop` if not called before.
    pub fn finish(&mut self) -> Option<ExitStatus> {
        if self.exited.is_none() {
            if let Some(mut stdin) = self.stdin.take() {
                if let Some(t) = self.transcript.as_mut() {
                    let _ = writeln!(t, "> {END_LINE}");
                }
                let end = Duration::from_secs_f64(self.cfg.end_timeout_s);
                let deadline = self.watch.epoch.elapsed() + end;
                self.watch
                    .deadline_ns
                    .store(deadline.as_nanos().max(1) as u64, Ordering::SeqCst);
                let _ = stdin.write_all(format!("{END_LINE}\n").as_bytes());
                self.watch.deadline_ns.store(0, Ordering::SeqCst);
            }
            if self
                .wait_exit(Duration::from_secs_f64(self.cfg.end_timeout_s))
                .is_some()
            {
                // Whatever the controller started and left behind goes with it.
                kill_group(self.pid);
            } else {
                self.kill();
            }
        }
        if let Some(t) = self.transcript.as_mut() {
            let _ = t.flush();
        }
        self.exited
    }
}

fn watchdog(w: Arc<Watch>, pid: u32) {
    while !w.stop.load(Ordering::SeqCst) {
        thread::sleep(Duration::from_millis(20));
        let d = w.deadline_ns.load(Ordering::SeqCst);
        if d != 0 && w.epoch.elapsed().as_nanos() as u64 > d {
            w.fired.store(true, Ordering::SeqCst);
            kill_group(pid);
            return;
        }
    }
}

impl Drop for ExecController {
    fn drop(&mut self) {
        self.finish();
        self.watch.stop.store(true, Ordering::SeqCst);
    }
}

impl Controller for ExecController {
    fn name(&self) -> &str {
        &self.cfg.name
    }

    fn estimator_name(&self) -> &str {
        "external"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let r = self.trajectory.eval(pose.t_s);
        let (s, c) = pose.theta_rad.sin_cos();
        let trace = ControlTrace {
            zeta_m: [pose.x_m + self.d0_m * c, pose.y_m + self.d0_m * s],
            zeta_ref_m: r.p_m,
            zeta_ref_d1_m_s: r.d1_m_s,
            zeta_ref_d2_m_s2: r.d2_m_s2,
            ..ControlTrace::default()
        };
        let nan = WheelTorques::new(f64::NAN, f64::NAN);
        if self.failure.is_some() {
            return (nan, trace);
        }
        encode_sample(&mut self.line, pose, &r);
        let timeout = Duration::from_secs_f64(self.cfg.sample_timeout_s);
        let res = self.exchange(timeout).and_then(|()| {
            let r = parse_reply(&self.reply, &mut self.channels).map_err(ExecFailure::Protocol)?;
            match r.k {
                Some(k) if k != pose.k => Err(ExecFailure::Protocol(format!(
                    "the reply is to sample k = {k}, not {} (one reply per sample)",
                    pose.k
                ))),
                _ => Ok(r),
            }
        });
        match res {
            Ok(r) => {
                let tau = WheelTorques::new(r.tau_l_nm, r.tau_r_nm);
                (
                    tau,
                    ControlTrace {
                        tau_raw: tau,
                        ..trace
                    },
                )
            }
            Err(f) => {
                self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN);
                self.fail(Some((pose.k, pose.t_s)), f);
                (nan, trace)
            }
        }
    }

    fn channels(&self) -> &[(String, f64)] {
        &self.channels
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_and_quotes() {
        assert_eq!(
            ExecConfig::from_spec("exec: python3 ctrl.py").map(|c| c.command),
            Some("python3 ctrl.py".to_string())
        );
        assert!(ExecConfig::from_spec("exec:  ").is_none());
        assert!(ExecConfig::from_spec("adaptive").is_none());
        let long = "é".repeat(300);
        let q = quote(&long);
        assert!(
            q.starts_with(&"é".repeat(QUOTE_CHARS)) && q.ends_with("(600 bytes)"),
            "{q}"
        );
        assert_eq!(quote("short\r\n"), "short");
    }
}
