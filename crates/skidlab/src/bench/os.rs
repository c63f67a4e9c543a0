//! What the bench reads of the operating system: peak memory, CPU time and scheduler
//! statistics of this process and its threads, and the load average (procfs; `None` or empty
//! where there is none).

/// Peak resident set size of this process [MB] (VmHWM of `/proc/self/status`); `None` where
/// there is no procfs.
pub fn peak_rss_mb() -> Option<f64> {
    status_kb("VmHWM:").map(|kb| kb / 1024.0)
}

fn status_kb(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    line[key.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// Resets VmHWM to the current RSS (`echo 5 > /proc/self/clear_refs`, Linux ≥ 4.0). Returns
/// false if that is not possible (the peak then includes what came before).
pub(super) fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Process CPU time, all threads including finished ones [s] (utime + stime of
/// `/proc/self/stat`, at the usual 100 ticks/s); `None` without procfs.
pub(super) fn cpu_time_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// This thread's (time on a CPU, time runnable but waiting for one) [s], from
/// `/proc/thread-self/schedstat` (ns resolution); `None` without procfs.
pub(super) fn thread_sched_s() -> Option<(f64, f64)> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let mut f = s.split_whitespace();
    let run: f64 = f.next()?.parse().ok()?;
    let wait: f64 = f.next()?.parse().ok()?;
    Some((run * 1e-9, wait * 1e-9))
}

/// (time on a CPU, time runnable but waiting for one) [s] of every thread of this process,
/// by thread id.
fn task_sched_s() -> std::collections::HashMap<String, (f64, f64)> {
    let mut out = std::collections::HashMap::new();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return out;
    };
    for e in dir.flatten() {
        let Ok(s) = std::fs::read_to_string(e.path().join("schedstat")) else {
            continue;
        };
        let mut f = s.split_whitespace().map(|v| v.parse::<f64>().ok());
        if let (Some(Some(run)), Some(Some(wait))) = (f.next(), f.next()) {
            out.insert(
                e.file_name().to_string_lossy().into_owned(),
                (run * 1e-9, wait * 1e-9),
            );
        }
    }
    out
}

/// Watches the scheduler statistics of every thread of this process while `f` runs (threads
/// that end before `f` returns are seen up to the last 10 ms poll). Returns `f`'s value and the
/// summed (CPU time, time waiting for a CPU) [s] of the threads other than the watcher.
pub(super) fn with_sched_watch<T>(f: impl FnOnce() -> T) -> (T, Option<(f64, f64)>) {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    let base = task_sched_s();
    if base.is_empty() {
        return (f(), None);
    }
    let stop = Arc::new(AtomicBool::new(false));
    let last = Arc::new(Mutex::new(base.clone()));
    let watcher = {
        let (stop, last) = (Arc::clone(&stop), Arc::clone(&last));
        std::thread::spawn(move || {
            let me = std::fs::read_link("/proc/thread-self")
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()));
            loop {
                let now = task_sched_s();
                if let Ok(mut l) = last.lock() {
                    l.extend(now);
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            me
        })
    };
    let v = f();
    stop.store(true, Ordering::Relaxed);
    let me = watcher.join().ok().flatten();
    let Ok(mut l) = last.lock() else {
        return (v, None);
    };
    l.extend(task_sched_s());
    let mut sum = (0.0, 0.0);
    for (tid, (run, wait)) in l.iter() {
        if Some(tid) == me.as_ref() {
            continue;
        }
        let (r0, w0) = base.get(tid).copied().unwrap_or((0.0, 0.0));
        sum.0 += run - r0;
        sum.1 += wait - w0;
    }
    (v, Some(sum))
}

pub(super) fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}
