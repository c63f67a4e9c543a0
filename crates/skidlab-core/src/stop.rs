//! A process-wide "stop requested" flag: set by the command-line tool's SIGINT / SIGTERM
//! handler, polled (one relaxed atomic load) by long loops such as a physics plant's
//! sub-steps, so that a signal is honoured within a bounded time even inside one long advance.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Asks every long loop of the process to stop at its next check.
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// True once [`request_stop`] was called.
#[inline]
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// How many physics / integrator sub-steps a plant may take between two checks of
/// [`stop_requested`] (a check costs one atomic load; this keeps it out of the profile).
pub const STOP_CHECK_EVERY: u64 = 64;
