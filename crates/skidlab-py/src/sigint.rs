//! Ctrl-C for runs in threads other than the main one.
//!
//! Python runs its signal handlers in the main thread only, so a run in a worker thread
//! (`threading`, `asyncio.to_thread`, a GUI or notebook helper) never sees a KeyboardInterrupt
//! (probe D3). skidlab therefore counts SIGINTs itself: a C-level handler chained in front of
//! the one Python installed (Python's still runs, and `signal.getsignal` is unchanged) adds one
//! to a counter, and a run in another thread stops at the next sample once the counter moved
//! since the run started. The chain is (re)installed at the start of every run, with the
//! interpreter lock held (so never concurrently with `signal.signal`), and only over a real
//! handler: a SIGINT that is ignored (`SIG_IGN`) or left to the default action is not touched,
//! and `signal.signal(SIGINT, ...)` later replaces the chain (until the next run).

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// SIGINTs received since the chain was first installed.
static COUNT: AtomicU64 = AtomicU64::new(0);

/// The handler found in place when the chain was installed (Python's), and whether it takes
/// `siginfo` (`SA_SIGINFO`): what [`on_sigint`] calls after counting.
#[cfg(unix)]
static PREV_HANDLER: AtomicUsize = AtomicUsize::new(0);
#[cfg(unix)]
static PREV_SIGINFO: AtomicUsize = AtomicUsize::new(0);

/// SIGINTs so far.
pub fn count() -> u64 {
    COUNT.load(Ordering::SeqCst)
}

#[cfg(unix)]
extern "C" fn on_sigint(sig: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
    // Async-signal-safe: atomics and a call of the previous handler.
    COUNT.fetch_add(1, Ordering::SeqCst);
    let prev = PREV_HANDLER.load(Ordering::SeqCst);
    if prev == libc::SIG_DFL || prev == libc::SIG_IGN || prev == 0 {
        return;
    }
    if PREV_SIGINFO.load(Ordering::SeqCst) != 0 {
        // SAFETY: `prev` was installed with SA_SIGINFO, so it has this signature.
        let f: extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) =
            unsafe { std::mem::transmute(prev) };
        f(sig, info, ctx);
    } else {
        // SAFETY: `prev` was installed without SA_SIGINFO: a plain `void (*)(int)`.
        let f: extern "C" fn(libc::c_int) = unsafe { std::mem::transmute(prev) };
        f(sig);
    }
}

/// Puts the counting handler in front of the current SIGINT handler, unless it is there
/// already or SIGINT is ignored or has its default action. Call with the interpreter lock
/// held.
#[cfg(unix)]
pub fn install() {
    let ours = on_sigint as extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void)
        as libc::sighandler_t;
    // SAFETY: sigaction with a zeroed struct to read into, then with a filled one; the handler
    // is async-signal-safe.
    unsafe {
        let mut old: libc::sigaction = std::mem::zeroed();
        if libc::sigaction(libc::SIGINT, std::ptr::null(), &mut old) != 0 {
            return;
        }
        let h = old.sa_sigaction;
        if h == ours || h == libc::SIG_DFL || h == libc::SIG_IGN {
            return;
        }
        PREV_SIGINFO.store(
            usize::from(old.sa_flags & libc::SA_SIGINFO != 0),
            Ordering::SeqCst,
        );
        PREV_HANDLER.store(h, Ordering::SeqCst);
        let mut new: libc::sigaction = std::mem::zeroed();
        new.sa_sigaction = ours;
        new.sa_mask = old.sa_mask;
        // The previous flags (Python's: no SA_RESTART, so that a blocking call returns EINTR
        // and Python runs its handler), taking siginfo.
        new.sa_flags = old.sa_flags | libc::SA_SIGINFO;
        libc::sigaction(libc::SIGINT, &new, std::ptr::null_mut());
    }
}

/// Not on this platform: runs in other threads do not see Ctrl-C.
#[cfg(not(unix))]
pub fn install() {}
