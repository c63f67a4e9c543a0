//! Progress of the long commands (`sweep`, `compare`): an indicatif bar on a terminal, and
//! plain lines on standard error when it is not one (a cluster job's log, a pipe), so that
//! the log shows the progress before the end: one line every [`LINE_EVERY`] or every 10 % of
//! the work, whichever comes first.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// Longest time between two plain progress lines.
pub const LINE_EVERY: Duration = Duration::from_secs(10);

/// A progress report over `len` items of work, shared by the worker threads.
#[derive(Debug)]
pub struct Progress {
    bar: Option<ProgressBar>,
    plain: Option<Mutex<Plain>>,
    what: String,
    len: u64,
}

#[derive(Debug)]
struct Plain {
    t0: Instant,
    last: Instant,
    done: u64,
    last_tenth: u64,
}

impl Progress {
    /// Progress over `len` items called `what` (e.g. `cases`, `runs`); `label` starts the
    /// plain lines (`sweep`, `compare`).
    pub fn new(label: &str, what: &str, len: u64) -> Self {
        Self::with_terminal(label, what, len, std::io::stderr().is_terminal())
    }

    /// [`Progress::new`] with the terminal test given (tests).
    pub fn with_terminal(label: &str, what: &str, len: u64, terminal: bool) -> Self {
        if terminal {
            let bar = ProgressBar::new(len);
            bar.set_style(
                ProgressStyle::with_template(&format!(
                    "{{spinner}} [{{elapsed_precise}}] {{bar:30}} {{pos}}/{{len}} {what}, ETA {{eta}} {{msg}}"
                ))
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            Self {
                bar: Some(bar),
                plain: None,
                what: what.into(),
                len,
            }
        } else {
            let now = Instant::now();
            Self {
                bar: None,
                plain: Some(Mutex::new(Plain {
                    t0: now,
                    last: now,
                    done: 0,
                    last_tenth: 0,
                })),
                what: format!("{label}: {what}"),
                len,
            }
        }
    }

    /// One more item done.
    pub fn inc(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
        let Some(p) = &self.plain else { return };
        let mut p = match p.lock() {
            Ok(p) => p,
            Err(e) => e.into_inner(),
        };
        p.done += 1;
        let tenth = (p.done * 10).checked_div(self.len).unwrap_or(10);
        let now = Instant::now();
        if tenth > p.last_tenth || now.duration_since(p.last) >= LINE_EVERY {
            p.last_tenth = tenth;
            p.last = now;
            let elapsed = now.duration_since(p.t0).as_secs_f64();
            let pct = if self.len == 0 {
                100.0
            } else {
                100.0 * p.done as f64 / self.len as f64
            };
            let eta = if p.done > 0 && p.done < self.len {
                format!(
                    ", about {:.0} s left",
                    elapsed / p.done as f64 * (self.len - p.done) as f64
                )
            } else {
                String::new()
            };
            crate::output::print_err(&format!(
                "{} {} of {} done ({pct:.0} %) after {elapsed:.1} s{eta}\n",
                self.what, p.done, self.len
            ));
        }
    }

    /// Removes the bar (a terminal); nothing for plain lines.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
