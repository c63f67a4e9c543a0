//! [`ExecController`]: a controller in another process, spoken to over its stdin and stdout
//! (protocol version 1, `docs/controller-protocol.md`).
//!
//! I/O: the loop's thread writes each sample line and reads the reply itself, waiting with
//! `poll(2)` up to the deadline (no thread hop on the hot path: a hop costs a context switch
//! per sample); its end of the child's stdin is non-blocking, so a child that stops reading
//! (a full pipe) times out too. A reader thread passes the child's stderr through, each line
//! prefixed, and keeps a tail for diagnostics. The child runs in its own process group, so
//! that `sh -c` and whatever it starts are killed together.

use std::collections::VecDeque;
use std::fmt;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use skidlab_control::Trajectory;
use skidlab_core::{ControlTrace, Controller, PoseSample, RefSample, WheelTorques};

use crate::protocol::{
    END_LINE, Framing, Handshake, Ready, encode_sample, encode_sample_binary, end_record_binary,
    parse_reply, parse_reply_binary, reply_record_bytes,
};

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
    /// No reply within the timeout [s], and the controller had exited: a process it started
    /// (a background job, a forked child) still holds its stdout open, so no end of file came.
    PipeHeldOpen(f64),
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
            ExecFailure::Timeout(s) => write!(
                f,
                "no reply within {s} s (timeout; a reply written but not flushed never arrives: \
                 flush stdout after each line, e.g. Python's print(..., flush=True))"
            ),
            ExecFailure::PipeHeldOpen(s) => write!(
                f,
                "no reply within {s} s, and it had exited: a process it started (a background \
                 job, a forked child) still holds its stdout open; end it with the controller, \
                 or send its output elsewhere (`cmd >/dev/null &`)"
            ),
            ExecFailure::Protocol(s) => write!(f, "bad reply: {s}"),
            ExecFailure::Io(s) => write!(f, "pipe error: {s}"),
        }
    }
}

/// An external controller's failure, with where it happened and what was on the pipes (the
/// fields are those of [`ExecErrorDetails`], boxed to keep `Result`s small).
#[derive(Debug, Clone, PartialEq)]
pub struct ExecError(Box<ExecErrorDetails>);

impl std::ops::Deref for ExecError {
    type Target = ExecErrorDetails;
    fn deref(&self) -> &ExecErrorDetails {
        &self.0
    }
}

/// What an [`ExecError`] tells.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecErrorDetails {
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

/// One `poll(2)` of `fd` for `events`, waiting at most `ms` milliseconds (0: not at all).
/// Readiness includes hang-up and error: the following read or write reports them.
fn poll_fd(fd: RawFd, events: libc::c_short, ms: i32) -> std::io::Result<bool> {
    let mut p = libc::pollfd {
        fd,
        events,
        revents: 0,
    };
    // SAFETY: `p` is a valid pollfd for the duration of the call and the count is 1.
    let r = unsafe { libc::poll(&mut p, 1, ms) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() == std::io::ErrorKind::Interrupted {
            return Ok(false);
        }
        return Err(e);
    }
    Ok(r > 0)
}

/// Longest single wait in [`wait_fd`] [ms]: a signal's stop request is seen within it, however
/// long the controller's timeout.
const STOP_CHECK_MS: u128 = 50;

/// True if every writer of the pipe `fd` has closed it (POLLHUP now, without waiting).
fn stdout_hung_up(fd: RawFd) -> bool {
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: poll(2) on one valid pollfd for 0 ms; it writes only `p.revents`.
    let n = unsafe { libc::poll(&mut p, 1, 0) };
    n > 0 && p.revents & libc::POLLHUP != 0
}

/// Waits until `fd` is ready for `events` or the deadline passes; `Ok(false)` on timeout. A
/// stop request ([`skidlab_core::stop`], set by SIGINT/SIGTERM) ends the wait within
/// [`STOP_CHECK_MS`] with an `Interrupted` error: a controller that does not answer cannot
/// hold the run past a signal.
fn wait_fd(fd: RawFd, events: libc::c_short, deadline: Instant) -> std::io::Result<bool> {
    loop {
        if skidlab_core::stop::stop_requested() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::Interrupted,
                "stopped waiting: a signal interrupted the run",
            ));
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(false);
        }
        let ms = (deadline - now)
            .as_micros()
            .div_ceil(1000)
            .min(STOP_CHECK_MS) as i32;
        if poll_fd(fd, events, ms)? {
            return Ok(true);
        }
    }
}

/// Sets O_NONBLOCK on our end of a pipe.
fn set_nonblocking(fd: RawFd) -> std::io::Result<()> {
    // SAFETY: fcntl on a file descriptor this process owns; no pointers.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    // SAFETY: as above.
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) } < 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// Why no line could be read.
enum ReadFailure {
    Timeout,
    Eof,
    TooLong,
    Io(String),
}

/// Lines from the child's stdout, read on the caller's thread with a deadline.
struct LineReader {
    out: ChildStdout,
    buf: Vec<u8>,
    /// Start of the unread bytes in `buf`.
    start: usize,
    eof: bool,
}

impl LineReader {
    fn new(out: ChildStdout) -> Self {
        Self {
            out,
            buf: Vec::with_capacity(64 << 10),
            start: 0,
            eof: false,
        }
    }

    /// Takes a complete line out of the buffer, if there is one.
    fn take_line(&mut self, line: &mut Vec<u8>) -> bool {
        match self.buf[self.start..].iter().position(|&b| b == b'\n') {
            Some(i) => {
                line.clear();
                line.extend_from_slice(&self.buf[self.start..self.start + i]);
                self.start += i + 1;
                if self.start == self.buf.len() {
                    self.buf.clear();
                    self.start = 0;
                }
                true
            }
            None => false,
        }
    }

    /// Reads what the pipe has (one read after readiness).
    fn fill(&mut self) -> Result<(), ReadFailure> {
        if self.start > 0 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        if self.buf.len() > MAX_LINE_BYTES {
            return Err(ReadFailure::TooLong);
        }
        let old = self.buf.len();
        self.buf.resize(old + (64 << 10), 0);
        loop {
            match self.out.read(&mut self.buf[old..]) {
                Ok(n) => {
                    self.buf.truncate(old + n);
                    if n == 0 {
                        self.eof = true;
                        return Err(ReadFailure::Eof);
                    }
                    return Ok(());
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    self.buf.truncate(old);
                    return Err(ReadFailure::Io(e.to_string()));
                }
            }
        }
    }

    /// The next line (without its newline) within the deadline.
    fn read_line(&mut self, line: &mut Vec<u8>, deadline: Instant) -> Result<(), ReadFailure> {
        loop {
            if self.take_line(line) {
                return Ok(());
            }
            if self.eof {
                return Err(ReadFailure::Eof);
            }
            match wait_fd(self.out.as_raw_fd(), libc::POLLIN, deadline) {
                Ok(true) => self.fill()?,
                Ok(false) => return Err(ReadFailure::Timeout),
                Err(e) => return Err(ReadFailure::Io(e.to_string())),
            }
        }
    }

    /// Puts a line taken by [`LineReader::unsolicited`] back in front of the buffer.
    fn unread(&mut self, line: &[u8]) {
        let mut v = Vec::with_capacity(line.len() + 1 + self.buf.len() - self.start);
        v.extend_from_slice(line);
        v.push(b'\n');
        v.extend_from_slice(&self.buf[self.start..]);
        self.buf = v;
        self.start = 0;
    }

    /// Takes `n` bytes out of the buffer, if it has them.
    fn take_exact(&mut self, n: usize, out: &mut Vec<u8>) -> bool {
        if self.buf.len() - self.start < n {
            return false;
        }
        out.clear();
        out.extend_from_slice(&self.buf[self.start..self.start + n]);
        self.start += n;
        if self.start == self.buf.len() {
            self.buf.clear();
            self.start = 0;
        }
        true
    }

    /// The next `n` bytes within the deadline (binary framing). On EOF, `out` holds the
    /// partial record.
    fn read_exact_by(
        &mut self,
        n: usize,
        out: &mut Vec<u8>,
        deadline: Instant,
    ) -> Result<(), ReadFailure> {
        loop {
            if self.take_exact(n, out) {
                return Ok(());
            }
            if self.eof {
                out.clear();
                out.extend_from_slice(&self.buf[self.start..]);
                return Err(ReadFailure::Eof);
            }
            match wait_fd(self.out.as_raw_fd(), libc::POLLIN, deadline) {
                Ok(true) => {
                    if let Err(f) = self.fill() {
                        if matches!(f, ReadFailure::Eof) {
                            continue;
                        }
                        return Err(f);
                    }
                }
                Ok(false) => {
                    out.clear();
                    out.extend_from_slice(&self.buf[self.start..]);
                    return Err(ReadFailure::Timeout);
                }
                Err(e) => return Err(ReadFailure::Io(e.to_string())),
            }
        }
    }

    /// Any byte that is already there (binary framing), copied into `out`, without waiting.
    fn pending(&mut self, out: &mut Vec<u8>) -> Result<bool, ReadFailure> {
        if self.buf.len() == self.start && !self.eof {
            match poll_fd(self.out.as_raw_fd(), libc::POLLIN, 0) {
                Ok(true) => match self.fill() {
                    Ok(()) | Err(ReadFailure::Eof) => {}
                    Err(f) => return Err(f),
                },
                Ok(false) => {}
                Err(e) => return Err(ReadFailure::Io(e.to_string())),
            }
        }
        if self.buf.len() > self.start {
            out.clear();
            out.extend_from_slice(&self.buf[self.start..]);
            return Ok(true);
        }
        if self.eof {
            return Err(ReadFailure::Eof);
        }
        Ok(false)
    }

    /// A complete line that is already there (in the buffer or the pipe), without waiting.
    fn unsolicited(&mut self, line: &mut Vec<u8>) -> Result<bool, ReadFailure> {
        if self.take_line(line) {
            return Ok(true);
        }
        if self.eof {
            return Err(ReadFailure::Eof);
        }
        match poll_fd(self.out.as_raw_fd(), libc::POLLIN, 0) {
            Ok(true) => {
                self.fill()?;
                Ok(self.take_line(line))
            }
            Ok(false) => Ok(false),
            Err(e) => Err(ReadFailure::Io(e.to_string())),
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
    // Our own stderr is written by a thread of its own through a bounded queue: a slow
    // stderr (a pipe read late, `| less`) must not block the reader, or the controller would
    // block on its full stderr pipe and be blamed for a timeout. Lines that do not fit are
    // counted and said.
    let forward = match &sink {
        StderrSink::Parent => Some(StderrForwarder::start()),
        _ => None,
    };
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
        let mut cut_bytes = 0usize;
        if raw.last() != Some(&b'\n') && raw.len() >= MAX_STDERR_LINE_BYTES {
            // Skip the rest of an overlong line without holding it, counting what is dropped.
            loop {
                let buf = match r.fill_buf() {
                    Ok(b) if !b.is_empty() => b,
                    _ => break,
                };
                match buf.iter().position(|&c| c == b'\n') {
                    Some(i) => {
                        cut_bytes += i;
                        r.consume(i + 1);
                        break;
                    }
                    None => {
                        let n = buf.len();
                        cut_bytes += n;
                        r.consume(n);
                    }
                }
            }
        }
        let text = String::from_utf8_lossy(&raw);
        let mut line = format!("{prefix}{}", text.trim_end_matches(['\n', '\r']));
        if cut_bytes > 0 {
            line.push_str(&format!(
                " [… line cut at {} KiB: {cut_bytes} more bytes not shown]",
                MAX_STDERR_LINE_BYTES >> 10
            ));
        }
        match &sink {
            StderrSink::Parent => {
                if let Some(f) = &forward {
                    f.send(&prefix, line.clone());
                }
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
    if let Some(f) = forward {
        f.finish();
    }
    let _ = done.send(());
}

/// How long the end of a run waits for a controller's stderr to reach ours.
const STDERR_DRAIN: Duration = Duration::from_secs(2);

/// Lines of a controller's stderr that the queue to our stderr holds at most.
const STDERR_QUEUE_LINES: usize = 4096;

/// Writes a controller's stderr lines to our stderr on a thread of its own (see
/// [`stderr_reader`]); the queue is dropped with it, and the thread ends once it is drained.
struct StderrForwarder {
    tx: Option<SyncSender<String>>,
    thread: Option<thread::JoinHandle<()>>,
    dropped: std::cell::Cell<u64>,
}

impl StderrForwarder {
    fn start() -> Self {
        let (tx, rx) = sync_channel::<String>(STDERR_QUEUE_LINES);
        let started = thread::Builder::new()
            .name("ctrl-stderr-out".into())
            .spawn(move || {
                for line in rx {
                    let mut e = std::io::stderr().lock();
                    let _ = writeln!(e, "{line}");
                }
            });
        match started {
            Ok(h) => Self {
                tx: Some(tx),
                thread: Some(h),
                dropped: std::cell::Cell::new(0),
            },
            Err(_) => Self {
                tx: None,
                thread: None,
                dropped: std::cell::Cell::new(0),
            },
        }
    }

    /// Closes the queue and waits until what it held is written (the child's stderr ended).
    fn finish(mut self) {
        self.tx = None;
        if let Some(h) = self.thread.take() {
            let _ = h.join();
        }
    }

    /// Queues a line; one that does not fit is counted, and the count is said before the next
    /// line that does.
    fn send(&self, prefix: &str, line: String) {
        let Some(tx) = &self.tx else {
            return;
        };
        let n = self.dropped.get();
        if n > 0
            && tx
                .try_send(format!(
                    "{prefix}[… {n} line(s) not shown: skidlab's stderr did not keep up]"
                ))
                .is_err()
        {
            self.dropped.set(n + 1);
            return;
        }
        self.dropped.set(0);
        if tx.try_send(line).is_err() {
            self.dropped.set(self.dropped.get() + 1);
        }
    }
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
    stdout: LineReader,
    stderr_tail: Arc<Mutex<VecDeque<String>>>,
    stderr_done: Receiver<()>,
    trajectory: Trajectory,
    d0_m: f64,
    ready: Ready,
    channels: Vec<(String, f64)>,
    line: String,
    reply: String,
    reply_raw: Vec<u8>,
    bin_out: Vec<u8>,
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

/// A started child: its pipes and the thread that forwards its stderr.
struct Started {
    child: Child,
    pid: u32,
    stdin: ChildStdin,
    stdout: ChildStdout,
    stderr_tail: Arc<Mutex<VecDeque<String>>>,
    stderr_done: Receiver<()>,
}

/// Checks what [`ExecController::spawn`] is given: a command, finite positive timeouts, the
/// handshake's trajectory.
fn check_config(
    cfg: &ExecConfig,
    handshake: &Handshake,
    trajectory: &Trajectory,
) -> Result<(), ExecFailure> {
    if cfg.command.trim().is_empty() {
        return Err(ExecFailure::Config("the command is empty".into()));
    }
    for (n, v) in [
        ("startup_timeout_s", cfg.startup_timeout_s),
        ("sample_timeout_s", cfg.sample_timeout_s),
        ("end_timeout_s", cfg.end_timeout_s),
    ] {
        check_timeout(n, v).map_err(ExecFailure::Config)?;
    }
    if *trajectory != handshake.trajectory {
        return Err(ExecFailure::Config(
            "the trajectory differs from the handshake's".into(),
        ));
    }
    Ok(())
}

/// Creates the transcript file, if one is asked for.
fn open_transcript(cfg: &ExecConfig) -> Result<Option<BufWriter<File>>, ExecFailure> {
    let Some(p) = &cfg.transcript else {
        return Ok(None);
    };
    let f = File::create(p).map_err(|e| {
        ExecFailure::Config(format!("cannot create transcript {}: {e}", p.display()))
    })?;
    Ok(Some(BufWriter::new(f)))
}

/// The line `sh -c` runs: a simple command (a program and its arguments, quotes and `$VAR`
/// allowed) as `exec COMMAND`, so that the shell becomes the program and the controller's own
/// exit status, signal and closed stdout are what skidlab sees; anything else (`cd d && ...`,
/// pipes, redirections, `VAR=x prog`, shell keywords) as written.
fn shell_line(command: &str) -> String {
    let first = command.split_whitespace().next().unwrap_or("");
    let compound = command.chars().any(|c| {
        matches!(
            c,
            ';' | '&' | '|' | '<' | '>' | '(' | ')' | '`' | '\n' | '#'
        )
    }) || first.contains('=')
        || matches!(
            first,
            "cd" | "exec"
                | "export"
                | "if"
                | "for"
                | "while"
                | "until"
                | "case"
                | "set"
                | "eval"
                | "."
                | "source"
                | "{"
                | "!"
                | "time"
                | "ulimit"
                | "umask"
        );
    if compound {
        command.to_owned()
    } else {
        format!("exec {command}")
    }
}

/// Starts `sh -c COMMAND` in a process group of its own with piped stdio, its stdin
/// non-blocking and a thread forwarding its stderr; kills it again if any of that fails.
fn start_child(cfg: &ExecConfig) -> Result<Started, ExecFailure> {
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(shell_line(&cfg.command))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    // SAFETY: the closure runs in the child between fork and exec and calls only prctl(2),
    // which is async-signal-safe; it allocates nothing and touches no lock.
    unsafe {
        cmd.pre_exec(|| {
            // The controller dies with skidlab, even when skidlab is killed with SIGKILL and
            // cannot stop it (the signal goes when the thread that started it ends).
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Ok(())
        });
    }
    if let Some(d) = &cfg.working_dir {
        cmd.current_dir(d);
    }
    let mut child = cmd
        .spawn()
        .map_err(|e| ExecFailure::Spawn(format!("sh -c: {e}")))?;
    let pid = child.id();
    skidlab_core::process::register_group(pid);
    let (Some(stdin), Some(stdout), Some(stderr)) =
        (child.stdin.take(), child.stdout.take(), child.stderr.take())
    else {
        skidlab_core::process::kill_group(pid);
        let _ = child.wait();
        skidlab_core::process::forget_group(pid);
        return Err(ExecFailure::Spawn("pipes not available".into()));
    };
    let tail = Arc::new(Mutex::new(VecDeque::new()));
    let (done_tx, done_rx) = sync_channel(1);
    let started = set_nonblocking(stdin.as_raw_fd())
        .map_err(|e| format!("cannot make its stdin non-blocking: {e}"))
        .and_then(|()| {
            let (prefix, sink, tail, n) = (
                cfg.stderr_prefix.clone(),
                cfg.stderr.clone(),
                tail.clone(),
                cfg.stderr_tail_lines,
            );
            thread::Builder::new()
                .name("ctrl-stderr".into())
                .spawn(move || stderr_reader(stderr, prefix, sink, tail, n, done_tx))
                .map(|_| ())
                .map_err(|e| format!("cannot start a thread: {e}"))
        });
    if let Err(e) = started {
        skidlab_core::process::kill_group(pid);
        let _ = child.wait();
        skidlab_core::process::forget_group(pid);
        return Err(ExecFailure::Spawn(e));
    }
    Ok(Started {
        child,
        pid,
        stdin,
        stdout,
        stderr_tail: tail,
        stderr_done: done_rx,
    })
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
        let bare = |failure| {
            ExecError(Box::new(ExecErrorDetails {
                command: cfg.command.clone(),
                at: None,
                failure,
                sent: None,
                received: None,
                status: None,
                stderr_tail: Vec::new(),
            }))
        };
        check_config(cfg, &handshake, &trajectory).map_err(bare)?;
        let transcript = open_transcript(cfg).map_err(bare)?;
        let s = start_child(cfg).map_err(bare)?;
        let mut c = Self {
            cfg: cfg.clone(),
            child: s.child,
            pid: s.pid,
            stdin: Some(s.stdin),
            stdout: LineReader::new(s.stdout),
            stderr_tail: s.stderr_tail,
            stderr_done: s.stderr_done,
            d0_m: handshake.d0_m,
            trajectory,
            ready: Ready::default(),
            channels: Vec::new(),
            line: handshake.to_json(),
            reply: String::new(),
            reply_raw: Vec::new(),
            bin_out: Vec::new(),
            transcript,
            failure: None,
            probe: FailureProbe::default(),
            exited: None,
        };
        let timeout = Duration::from_secs_f64(cfg.startup_timeout_s);
        let ready = c
            .exchange(timeout, false)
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

    /// Writes `self.line` and waits for one reply line into `self.reply`, all within
    /// `timeout`. `lockstep`: a line already waiting is an error (not so for the handshake:
    /// a controller may write its ready line before it reads the handshake).
    fn exchange(&mut self, timeout: Duration, lockstep: bool) -> Result<(), ExecFailure> {
        let deadline = Instant::now() + timeout;
        let read_failure = |f: ReadFailure| match f {
            ReadFailure::Timeout => ExecFailure::Timeout(timeout.as_secs_f64()),
            ReadFailure::Eof => ExecFailure::Exited,
            ReadFailure::TooLong => {
                ExecFailure::Protocol(format!("a line longer than {MAX_LINE_BYTES} bytes"))
            }
            ReadFailure::Io(e) => ExecFailure::Io(format!("reading its stdout: {e}")),
        };
        self.reply.clear();
        // In lockstep nothing may arrive before the line is sent.
        match self.stdout.unsolicited(&mut self.reply_raw) {
            Ok(false) => {}
            Ok(true) if !lockstep => {
                self.stdout.unread(&self.reply_raw);
            }
            Ok(true) => {
                self.reply = String::from_utf8_lossy(&self.reply_raw).into_owned();
                return Err(ExecFailure::Protocol(
                    "a line arrived before the sample was sent (one reply per sample)".into(),
                ));
            }
            Err(f) => return Err(read_failure(f)),
        }
        if let Some(t) = self.transcript.as_mut() {
            let _ = writeln!(t, "> {}", self.line);
        }
        self.line.push('\n');
        let wrote = match self.stdin.as_mut() {
            Some(stdin) => write_all_by(stdin, self.line.as_bytes(), deadline),
            None => Err(ExecFailure::Exited),
        };
        self.line.pop();
        wrote.map_err(|f| match f {
            ExecFailure::Timeout(_) => ExecFailure::Timeout(timeout.as_secs_f64()),
            other => other,
        })?;
        self.stdout
            .read_line(&mut self.reply_raw, deadline)
            .map_err(read_failure)?;
        if self.reply_raw.last() == Some(&b'\r') {
            self.reply_raw.pop();
        }
        match std::str::from_utf8(&self.reply_raw) {
            Ok(s) => self.reply.push_str(s),
            Err(_) => {
                self.reply = String::from_utf8_lossy(&self.reply_raw).into_owned();
                return Err(ExecFailure::Protocol("the reply is not UTF-8".into()));
            }
        }
        if let Some(t) = self.transcript.as_mut() {
            let _ = writeln!(t, "< {}", self.reply);
        }
        Ok(())
    }

    /// Writes `self.bin_out` and waits for one binary reply of `n` bytes into
    /// `self.reply_raw`, all within `timeout`.
    fn exchange_binary(&mut self, timeout: Duration, n: usize) -> Result<(), ExecFailure> {
        let deadline = Instant::now() + timeout;
        let read_failure = |f: ReadFailure| match f {
            ReadFailure::Timeout => ExecFailure::Timeout(timeout.as_secs_f64()),
            ReadFailure::Eof => ExecFailure::Exited,
            ReadFailure::TooLong => ExecFailure::Protocol("a record too long".into()),
            ReadFailure::Io(e) => ExecFailure::Io(format!("reading its stdout: {e}")),
        };
        self.reply.clear();
        self.reply_raw.clear();
        match self.stdout.pending(&mut self.reply_raw) {
            Ok(false) => {}
            Ok(true) => {
                return Err(ExecFailure::Protocol(
                    "bytes arrived before the sample was sent (one reply per sample)".into(),
                ));
            }
            Err(f) => return Err(read_failure(f)),
        }
        if let Some(t) = self.transcript.as_mut() {
            let _ = writeln!(t, "> {}", hex(&self.bin_out));
        }
        match self.stdin.as_mut() {
            Some(stdin) => write_all_by(stdin, &self.bin_out, deadline),
            None => Err(ExecFailure::Exited),
        }
        .map_err(|f| match f {
            ExecFailure::Timeout(_) => ExecFailure::Timeout(timeout.as_secs_f64()),
            other => other,
        })?;
        match self.stdout.read_exact_by(n, &mut self.reply_raw, deadline) {
            Ok(()) => {}
            // Part of a record: say how much, and how long a record is.
            Err(ReadFailure::Timeout) if !self.reply_raw.is_empty() => {
                return Err(ExecFailure::Protocol(format!(
                    "{} of the reply's {n} bytes arrived within {} s: a binary reply is k \
                     (u64), τ_L, τ_R and one f64 per declared trace channel ({} declared), \
                     written whole and flushed",
                    self.reply_raw.len(),
                    timeout.as_secs_f64(),
                    (n - 24) / 8
                )));
            }
            Err(f) => return Err(read_failure(f)),
        }
        if let Some(t) = self.transcript.as_mut() {
            let _ = writeln!(t, "< {}", hex(&self.reply_raw));
        }
        Ok(())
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
                    skidlab_core::process::forget_group(self.pid);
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
            skidlab_core::process::kill_group(self.pid);
            if let Ok(s) = self.child.wait() {
                self.exited = Some(s);
                skidlab_core::process::forget_group(self.pid);
            }
        }
    }

    /// Records a failure: stops the child, collects its status and stderr tail.
    fn fail(&mut self, at: Option<(u64, f64)>, mut failure: ExecFailure) -> ExecError {
        // A child that exited is given a moment to be reaped, so that its status is known;
        // any other failure kills it.
        if failure == ExecFailure::Exited {
            self.wait_exit(Duration::from_millis(500));
        }
        // No reply, no end of file, and yet the controller has exited: something it started
        // holds its stdout open.
        if let ExecFailure::Timeout(s) = failure
            && self.wait_exit(Duration::ZERO).is_some()
        {
            if stdout_hung_up(self.stdout.out.as_raw_fd()) {
                // It just exited late, and nothing else holds its stdout.
                failure = ExecFailure::Exited;
            } else {
                failure = ExecFailure::PipeHeldOpen(s);
                // What holds the pipe is in its process group: end it too.
                skidlab_core::process::kill_group(self.pid);
            }
        }
        // Killed here: its status is skidlab's SIGKILL, not something it did.
        let killed_here = self.exited.is_none();
        self.kill();
        self.stdin = None;
        // Let the stderr reader drain what the child wrote before it died.
        let _ = self.stderr_done.recv_timeout(Duration::from_millis(500));
        let e = ExecError(Box::new(ExecErrorDetails {
            command: self.cfg.command.clone(),
            at,
            failure,
            sent: Some(quote(&self.line)),
            received: if self.ready.framing == Framing::Binary && at.is_some() {
                (!self.reply_raw.is_empty()).then(|| describe_binary_reply(&self.reply_raw))
            } else {
                (!self.reply.is_empty()).then(|| quote(&self.reply))
            },
            status: if killed_here {
                Some("skidlab stopped it (SIGKILL)".into())
            } else {
                self.exited.map(skidlab_core::process::describe_status)
            },
            stderr_tail: self.stderr_tail(),
        }));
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
                let bytes = match self.ready.framing {
                    Framing::Json => format!("{END_LINE}\n").into_bytes(),
                    Framing::Binary => end_record_binary(),
                };
                let _ = write_all_by(&mut stdin, &bytes, Instant::now() + end);
            }
            if self
                .wait_exit(Duration::from_secs_f64(self.cfg.end_timeout_s))
                .is_some()
            {
                // Whatever the controller started and left behind goes with it.
                skidlab_core::process::kill_group(self.pid);
            } else {
                self.kill();
            }
        }
        // What the controller wrote to its stderr is forwarded to ours before the run ends
        // (bounded: a process outside its group may hold the pipe open).
        let _ = self.stderr_done.recv_timeout(STDERR_DRAIN);
        if let Some(t) = self.transcript.as_mut() {
            let _ = t.flush();
        }
        self.exited
    }
}

/// Lower-case hex of bytes.
fn hex(b: &[u8]) -> String {
    let mut s = String::with_capacity(2 * b.len());
    for x in b {
        let _ = write!(s, "{x:02x}");
    }
    s
}

/// A binary reply for a diagnostic: its values if it has the size of one, and its bytes.
fn describe_binary_reply(b: &[u8]) -> String {
    let shown = &b[..b.len().min(64)];
    let more = if b.len() > shown.len() { "…" } else { "" };
    let mut s = format!("{} bytes {}{more}", b.len(), hex(shown));
    if b.len() >= 24 && b.len().is_multiple_of(8) {
        let f = |i: usize| {
            let mut a = [0; 8];
            a.copy_from_slice(&b[8 * i..8 * i + 8]);
            a
        };
        let _ = write!(
            s,
            " (k = {}, tau_l_nm = {}, tau_r_nm = {})",
            u64::from_le_bytes(f(0)),
            f64::from_le_bytes(f(1)),
            f64::from_le_bytes(f(2))
        );
    }
    s
}

/// Writes all of `bytes` to the non-blocking pipe by the deadline.
fn write_all_by(
    stdin: &mut ChildStdin,
    bytes: &[u8],
    deadline: Instant,
) -> Result<(), ExecFailure> {
    let mut off = 0;
    while off < bytes.len() {
        match stdin.write(&bytes[off..]) {
            Ok(0) => return Err(ExecFailure::Exited),
            Ok(n) => off += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                match wait_fd(stdin.as_raw_fd(), libc::POLLOUT, deadline) {
                    Ok(true) => {}
                    // The timeout's value is filled in by the caller.
                    Ok(false) => return Err(ExecFailure::Timeout(0.0)),
                    Err(e) => return Err(ExecFailure::Io(format!("waiting on its stdin: {e}"))),
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
                return Err(ExecFailure::Exited);
            }
            Err(e) => return Err(ExecFailure::Io(format!("writing its stdin: {e}"))),
        }
    }
    Ok(())
}

/// The trace of an external controller (the pipe's, a Python callable's): the measured D at
/// d0 [m] and the reference; everything else unknown (NaN).
pub fn external_trace(pose: &PoseSample, r: &RefSample, d0_m: f64) -> ControlTrace {
    let (s, c) = pose.theta_rad.sin_cos();
    ControlTrace {
        zeta_m: [pose.x_m + d0_m * c, pose.y_m + d0_m * s],
        zeta_ref_m: r.p_m,
        zeta_ref_d1_m_s: r.d1_m_s,
        zeta_ref_d2_m_s2: r.d2_m_s2,
        ..ControlTrace::default()
    }
}

impl Drop for ExecController {
    fn drop(&mut self) {
        self.finish();
    }
}

impl Controller for ExecController {
    fn name(&self) -> &str {
        &self.cfg.name
    }

    fn failure(&self) -> Option<String> {
        self.failure.as_ref().map(|e| e.to_string())
    }

    fn estimator_name(&self) -> &str {
        "external"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let r = self.trajectory.eval(pose.t_s);
        let trace = external_trace(pose, &r, self.d0_m);
        let nan = WheelTorques::new(f64::NAN, f64::NAN);
        if self.failure.is_some() {
            return (nan, trace);
        }
        let timeout = Duration::from_secs_f64(self.cfg.sample_timeout_s);
        let res = if self.ready.framing == Framing::Binary {
            encode_sample_binary(&mut self.bin_out, pose, &r);
            let n = reply_record_bytes(self.channels.len());
            self.exchange_binary(timeout, n).and_then(|()| {
                parse_reply_binary(&self.reply_raw, &mut self.channels)
                    .map_err(ExecFailure::Protocol)
            })
        } else {
            encode_sample(&mut self.line, pose, &r);
            self.exchange(timeout, true).and_then(|()| {
                parse_reply(&self.reply, &mut self.channels).map_err(ExecFailure::Protocol)
            })
        }
        .and_then(|r| match r.k {
            Some(k) if k != pose.k => Err(ExecFailure::Protocol(format!(
                "the reply is to sample k = {k}, not {} (one reply per sample)",
                pose.k
            ))),
            _ => Ok(r),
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
                if self.ready.framing == Framing::Binary {
                    encode_sample(&mut self.line, pose, &r);
                    self.line.insert_str(0, "(as a binary record) ");
                }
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
    fn simple_commands_are_execed_and_compound_ones_kept() {
        assert_eq!(
            shell_line("python3 ctrl.py --gain 2"),
            "exec python3 ctrl.py --gain 2"
        );
        assert_eq!(
            shell_line("'my ctrl' \"a b\" $HOME"),
            "exec 'my ctrl' \"a b\" $HOME"
        );
        for compound in [
            "cd d && python3 c.py",
            "python3 c.py 2>/dev/null",
            "a | b",
            "GAIN=2 python3 c.py",
            "exec python3 c.py",
            "if true; then c; fi",
            "(c)",
        ] {
            assert_eq!(shell_line(compound), compound);
        }
    }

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
