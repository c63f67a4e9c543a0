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

/// A child's exit status in words: `exit status 1`, `killed by signal 9`.
pub fn describe_status(s: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        _ => format!("{s}"),
    }
}
