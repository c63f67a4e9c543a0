//! Child processes that skidlab starts as process-group leaders (an external controller, the
//! xacro program): stopping one stops whatever it started too.

/// Kills the process group of `pid` with SIGKILL (the child was started as a group leader,
/// `CommandExt::process_group(0)`); nothing happens for a pid of 0 or one out of range.
pub fn kill_group(pid: u32) {
    if let Ok(pid) = i32::try_from(pid)
        && pid > 0
    {
        // SAFETY: kill(2) with a negative pid signals a process group; it takes no pointers
        // and has no memory effects on this process.
        unsafe {
            libc::kill(-pid, libc::SIGKILL);
        }
    }
}

/// Process groups of children still running (external controllers), for
/// [`kill_registered_groups`].
static RUNNING: std::sync::Mutex<Vec<u32>> = std::sync::Mutex::new(Vec::new());

/// Records the group of a child started as a group leader, until [`forget_group`].
pub fn register_group(pid: u32) {
    if let Ok(mut g) = RUNNING.lock() {
        g.push(pid);
    }
}

/// Forgets a group once its leader is reaped (its id may then be reused).
pub fn forget_group(pid: u32) {
    if let Ok(mut g) = RUNNING.lock() {
        g.retain(|&p| p != pid);
    }
}

/// Kills every registered group: for a process about to exit without stopping its runs (a
/// second signal), so that no controller outlives it.
pub fn kill_registered_groups() {
    let groups = RUNNING.lock().map(|g| g.clone()).unwrap_or_default();
    for pid in groups {
        kill_group(pid);
    }
}

/// A child's exit status in words: `exit status 1`, `killed by signal 9`.
pub fn describe_status(s: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        _ => format!("{s}"),
    }
}
