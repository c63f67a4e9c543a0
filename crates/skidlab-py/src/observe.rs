//! Observers of a Python run: the time series as columns (the numeric columns of
//! `timeseries.csv`, with the same values) and a check of Python's signals (Ctrl-C).

use pyo3::prelude::*;
use skidlab_sim::{Flow, Observer, SampleRecord};

/// The numeric columns of `timeseries.csv` (all but `plant`, `controller` and `channels`), in
/// its order.
pub fn numeric_columns() -> Vec<&'static str> {
    skidlab::runner::TIMESERIES_HEADER
        .iter()
        .copied()
        .filter(|c| !matches!(*c, "plant" | "controller" | "channels"))
        .collect()
}

/// Collects every n-th sample as the CSV observer writes it: the same columns and values.
#[derive(Debug)]
pub struct ArrayObserver {
    every: u64,
    d0_m: f64,
    /// One vector per [`numeric_columns`] entry.
    pub columns: Vec<Vec<f64>>,
    /// Trace channels by name, NaN where a sample did not have one.
    pub channels: Vec<(String, Vec<f64>)>,
    /// Position of each channel in `channels` by name.
    index: std::collections::HashMap<String, usize>,
    rows: usize,
}

impl ArrayObserver {
    /// Records every `every`-th sample of a run with output offset `d0_m`.
    pub fn new(every: u64, d0_m: f64) -> Self {
        Self {
            every: every.max(1),
            d0_m,
            columns: vec![Vec::new(); numeric_columns().len()],
            channels: Vec::new(),
            index: std::collections::HashMap::new(),
            rows: 0,
        }
    }
}

impl Observer for ArrayObserver {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        if !rec.k.is_multiple_of(self.every) {
            return Flow::Continue;
        }
        let row = skidlab::runner::timeseries_numbers(rec, self.d0_m);
        let nums = std::iter::once(rec.t_s).chain(row);
        debug_assert_eq!(1 + row.len(), self.columns.len());
        for (c, v) in self.columns.iter_mut().zip(nums) {
            c.push(v);
        }
        for (pos, (name, v)) in rec.channels.iter().enumerate() {
            // The controller's channels come in the same order every sample: one comparison;
            // else the index (a linear search here was quadratic in the number of channels,
            // probe D14).
            let i = match self.channels.get(pos) {
                Some((n, _)) if n == name => Some(pos),
                _ => self.index.get(name).copied(),
            };
            match i {
                Some(i) => self.channels[i].1.push(*v),
                None => {
                    let mut col = vec![f64::NAN; self.rows];
                    col.push(*v);
                    self.index.insert(name.clone(), self.channels.len());
                    self.channels.push((name.clone(), col));
                }
            }
        }
        self.rows += 1;
        for (_, col) in self.channels.iter_mut() {
            col.resize(self.rows, f64::NAN);
        }
        Flow::Continue
    }
}

/// Ctrl-C during a run. In the main thread: runs Python's signal handlers every 4096 samples;
/// a raised exception (KeyboardInterrupt) stops the run and is kept for the caller. In another
/// thread (where Python runs no handler): stops the run at the first sample after a SIGINT
/// reached the process ([`crate::sigint`]), keeping a KeyboardInterrupt for the caller.
#[derive(Debug, Default)]
pub struct SignalObserver {
    /// The exception a signal handler raised.
    pub raised: Option<PyErr>,
    /// In a thread other than the main one: the SIGINT count when the run started.
    pub worker_since: Option<u64>,
}

impl SignalObserver {
    /// For a run in the main thread (`main`), or in another one, started now. `default_sigint`:
    /// Python's SIGINT handler is its own `default_int_handler` (which raises
    /// KeyboardInterrupt); a run in another thread stops on Ctrl-C only then, so that a user's
    /// own handler (one that ignores Ctrl-C, or shuts down in its own way) is honoured there as
    /// in the main thread.
    pub fn new(main: bool, default_sigint: bool) -> Self {
        Self {
            raised: None,
            worker_since: (!main && default_sigint).then(crate::sigint::count),
        }
    }
}

impl Observer for SignalObserver {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        let raised = match self.worker_since {
            // One atomic load per sample, without the interpreter lock.
            Some(since) => (crate::sigint::count() != since).then(|| {
                pyo3::exceptions::PyKeyboardInterrupt::new_err(
                    "SIGINT (Ctrl-C) during a skidlab run in a thread other than the main one",
                )
            }),
            None if rec.k % 4096 == 4095 => Python::attach(|py| py.check_signals()).err(),
            None => None,
        };
        match raised {
            None => Flow::Continue,
            Some(e) => {
                self.raised = Some(e);
                // As the CLI's loop words it.
                Flow::Stop(format!(
                    "interrupted by a signal at t = {} s",
                    skidlab_core::num::rounded(rec.t_s, 6)
                ))
            }
        }
    }
}
