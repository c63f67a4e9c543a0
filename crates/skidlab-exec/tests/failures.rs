//! Controllers that crash, hang, write garbage or non-finite torques: each stops the run at the
//! sample where it failed, with a diagnostic naming the sample, the lines on the pipe and the
//! controller's stderr; what the observers saw stays complete.

mod common;

use std::time::{Duration, Instant};

use common::*;
use skidlab_exec::{ExecError, ExecFailure};
use skidlab_sim::SimError;

/// Runs `fixture.py MODE 3` in the closed loop on the reduced plant; returns the diagnostic
/// and the elapsed time of the run.
fn failing_run(mode: &str, sample_timeout_s: f64) -> (ExecError, String, Duration) {
    let h = handshake(2.0);
    let (mut cfg, _err) = captured(&fixture(&format!("{mode} 3")));
    cfg.sample_timeout_s = sample_timeout_s;
    let mut ctl = spawn(&cfg, &h).expect("spawn");
    let probe = ctl.failure_probe();
    let t0 = Instant::now();
    let (out, rec) = run_loop(PlantKind::Reduced, &mut ctl, 2.0, &|| probe.get());
    let elapsed = t0.elapsed();
    // The loop stopped at the failing sample with the controller's diagnostic; samples before
    // it were all observed, and the observers were told the outcome.
    let Some(SimError::ControllerFailed {
        k, t_s, message, ..
    }) = out.error.clone()
    else {
        panic!("{mode}: expected ControllerFailed, got {:?}", out.error);
    };
    assert_eq!(rec.tau.len() as u64, k, "{mode}");
    assert_eq!(out.samples, k, "{mode}");
    assert_eq!(t_s, k as f64 * TS);
    assert_eq!(rec.finished.as_ref(), Some(&out), "{mode}");
    let e = ctl.failure().expect("failure recorded").clone();
    assert_eq!(e.to_string(), message);
    assert_eq!(e.at.map(|a| a.0), Some(k));
    (e, message, elapsed)
}

#[test]
fn a_crash_names_the_sample_status_and_stderr() {
    let (e, msg, _) = failing_run("crash", 5.0);
    assert_eq!(e.failure, ExecFailure::Exited);
    assert_eq!(e.at, Some((3, 0.003)));
    assert_eq!(e.status.as_deref(), Some("exit status 3"));
    assert!(msg.contains("at sample k = 3, t = 0.003 s"), "{msg}");
    assert!(msg.contains("\"type\":\"sample\",\"k\":3,"), "{msg}");
    assert!(
        e.stderr_tail
            .iter()
            .any(|l| l == "[ctrl] boom: the controller crashed"),
        "{msg}"
    );
}

#[test]
fn a_hang_times_out_within_the_timeout_and_a_margin() {
    let timeout_s = 0.4;
    let (e, msg, elapsed) = failing_run("hang", timeout_s);
    assert_eq!(e.failure, ExecFailure::Timeout(timeout_s));
    assert!(msg.contains("no reply within 0.4 s"), "{msg}");
    assert!(msg.contains("about to hang"), "{msg}");
    assert_eq!(e.status.as_deref(), Some("skidlab stopped it (SIGKILL)"));
    // Samples 0..2 take milliseconds; the kill, the reap and the stderr drain (bounded at
    // 0.5 s, immediate once the child is dead) a few more. 1.5 s of margin covers a loaded
    // machine; a missing timeout would wait the 600 s sleep.
    assert!(
        elapsed < Duration::from_secs_f64(timeout_s + 1.5),
        "took {elapsed:?}"
    );
    assert!(
        elapsed >= Duration::from_secs_f64(timeout_s),
        "took {elapsed:?}"
    );
}

#[test]
fn garbage_is_quoted() {
    let (e, msg, _) = failing_run("garbage", 5.0);
    assert!(
        matches!(e.failure, ExecFailure::Protocol(ref s) if s.contains("not JSON")),
        "{msg}"
    );
    assert_eq!(e.received.as_deref(), Some("tau_l = 1.0, tau_r = 2.0"));
    assert!(
        msg.contains("it answered:  tau_l = 1.0, tau_r = 2.0"),
        "{msg}"
    );
    assert_eq!(e.status.as_deref(), Some("skidlab stopped it (SIGKILL)"));
}

#[test]
fn non_finite_torques_are_named() {
    let (e, msg, _) = failing_run("nan", 5.0);
    assert!(msg.contains("non-finite torque `tau_l_nm` = NaN"), "{msg}");
    assert_eq!(e.at, Some((3, 0.003)));
}

#[test]
fn missing_keys_and_undeclared_channels_are_named() {
    let (_, msg, _) = failing_run("missing", 5.0);
    assert!(msg.contains("missing key `tau_r_nm`"), "{msg}");
    let (_, msg, _) = failing_run("undeclared", 5.0);
    assert!(
        msg.contains("trace channel `surprise` was not declared"),
        "{msg}"
    );
    assert!(msg.contains("(declared: k_echo)"), "{msg}");
}

#[test]
fn two_replies_to_one_sample_are_caught() {
    let (e, msg, _) = failing_run("double", 5.0);
    // The extra line is seen before sample 4 is sent, or (if it has not reached the pipe by
    // then) taken as sample 4's reply, whose echoed k = 3 gives it away.
    assert_eq!(e.at, Some((4, 0.004)), "{msg}");
    assert!(
        msg.contains("a line arrived before the sample was sent")
            || msg.contains("the reply is to sample k = 3, not 4"),
        "{msg}"
    );
}

#[test]
fn handshake_failures_are_diagnosed() {
    let h = handshake(1.0);
    let spawn_err = |cmd: &str, startup_s: f64| {
        let (mut cfg, _) = captured(cmd);
        cfg.startup_timeout_s = startup_s;
        spawn(&cfg, &h).expect_err(cmd)
    };
    let e = spawn_err("definitely-not-a-command-skidlab", 5.0);
    assert_eq!(e.failure, ExecFailure::Exited);
    assert_eq!(e.at, None);
    assert_eq!(e.status.as_deref(), Some("exit status 127"));
    assert!(e.stderr_tail.iter().any(|l| l.contains("not found")), "{e}");
    assert!(e.to_string().contains("during the handshake"), "{e}");

    let t0 = Instant::now();
    let e = spawn_err(&fixture("noready"), 0.5);
    assert_eq!(e.failure, ExecFailure::Timeout(0.5));
    assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", t0.elapsed());

    let e = spawn_err(&fixture("badversion"), 5.0);
    assert!(e.to_string().contains("protocol version 2"), "{e}");

    let e = spawn_err("echo hello; cat > /dev/null", 5.0);
    assert!(
        e.to_string()
            .contains("not JSON: expected a value, found `h` at column 1"),
        "{e}"
    );
    assert_eq!(e.received.as_deref(), Some("hello"));

    let e = spawn_err(
        "echo '{\"tau_l_nm\":0,\"tau_r_nm\":0}'; cat > /dev/null",
        5.0,
    );
    assert!(
        e.to_string().contains("expected {\"type\":\"ready\""),
        "{e}"
    );

    let (mut cfg, _) = captured("cat");
    cfg.sample_timeout_s = 0.0;
    let e = spawn(&cfg, &h).expect_err("timeout 0");
    assert!(matches!(e.failure, ExecFailure::Config(_)), "{e}");
}

/// A child that does not read its stdin blocks a write once the pipe is full (64 KiB on
/// Linux): the non-blocking write times out at the deadline and the child is killed. A 200 kB
/// handshake fills the pipe.
#[test]
fn a_child_that_never_reads_times_out() {
    let mut h = handshake(1.0);
    h.scenario = "x".repeat(200_000);
    let (mut cfg, _) = captured("exec sleep 600");
    cfg.startup_timeout_s = 0.3;
    let t0 = Instant::now();
    let e = spawn(&cfg, &h).expect_err("blocked");
    assert_eq!(e.failure, ExecFailure::Timeout(0.3), "{e}");
    assert_eq!(e.status.as_deref(), Some("skidlab stopped it (SIGKILL)"));
    // poll(2) wakes at the deadline; the kill and reap take milliseconds.
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
    assert!(
        e.sent.as_deref().is_some_and(|s| s.len() < 1000),
        "quoted in full"
    );
}

/// Runs `fixture.py MODE` for 10 ms on the reduced plant with stderr captured under `prefix`;
/// returns the captured lines once `want` of them came (or after 2 s).
fn stderr_lines(mode: &str, prefix: &str, want: usize) -> Vec<String> {
    let h = handshake(0.01);
    let (mut cfg, lines) = captured(&fixture(mode));
    cfg.stderr_prefix = prefix.into();
    let mut ctl = spawn(&cfg, &h).expect("spawn");
    let probe = ctl.failure_probe();
    let (out, _) = run_loop(PlantKind::Reduced, &mut ctl, 0.01, &|| probe.get());
    assert!(out.error.is_none(), "{:?}", out.error);
    ctl.finish();
    drop(ctl);
    // The stderr reader may still be draining right after the exit.
    let t0 = Instant::now();
    while lines.lines().len() < want && t0.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(5));
    }
    lines.lines()
}

#[test]
fn stderr_is_passed_through_prefixed() {
    let mut want = vec![
        "[my-ctrl] hello from the controller".to_string(),
        "[my-ctrl] second line".to_string(),
    ];
    want.extend((0..=10).map(|k| format!("[my-ctrl] sample {k}")));
    assert_eq!(stderr_lines("stderr", "[my-ctrl] ", want.len()), want);
}

/// A stderr line over 8 KiB is cut there with a note of what was dropped; the next line
/// comes through whole.
#[test]
fn an_overlong_stderr_line_is_cut_with_a_note() {
    let got = stderr_lines("longline", "[ctrl] ", 2);
    assert_eq!(
        got.len(),
        2,
        "{:?}",
        got.iter().map(|l| l.len()).collect::<Vec<_>>()
    );
    // 8192 bytes kept (the prefix is added after), 20000 − 8192 = 11808 dropped.
    assert!(
        got[0].starts_with(&format!("[ctrl] {}", "x".repeat(8192))),
        "kept part"
    );
    assert!(
        got[0].ends_with(" [… line cut at 8 KiB: 11808 more bytes not shown]"),
        "{}",
        &got[0][got[0].len() - 80..]
    );
    assert_eq!(got[1], "[ctrl] after the long line");
}

fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // A zombie waiting for init to reap it is dead.
        Ok(s) => !s
            .rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z'),
        Err(_) => false,
    }
}

#[test]
fn drop_kills_the_child_and_what_it_started() {
    let dir = temp_dir("drop");
    let pidfile = dir.join("sleep.pid");
    let h = handshake(1.0);
    let cmd = format!(
        "sleep 600 & echo $! > '{}'; {}",
        pidfile.display(),
        fixture("hang 0")
    );
    let (mut cfg, _) = captured(&cmd);
    cfg.end_timeout_s = 0.2;
    let ctl = spawn(&cfg, &h).expect("spawn");
    let pid = ctl.pid();
    let sleep_pid: u32 = std::fs::read_to_string(&pidfile)
        .expect("pid file")
        .trim()
        .parse()
        .expect("pid");
    assert!(alive(pid) && alive(sleep_pid));
    let t0 = Instant::now();
    drop(ctl);
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
    let t0 = Instant::now();
    while (alive(pid) || alive(sleep_pid)) && t0.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(!alive(pid), "the shell survived");
    assert!(!alive(sleep_pid), "its background sleep survived");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn binary_framing_failures_are_diagnosed() {
    let (e, msg, _) = failing_run("binary-nan", 5.0);
    assert!(msg.contains("non-finite torque `tau_l_nm` = NaN"), "{msg}");
    assert!(
        msg.contains("skidlab sent: (as a binary record) {\"type\":\"sample\",\"k\":3,"),
        "{msg}"
    );
    assert!(
        e.received
            .as_deref()
            .is_some_and(|r| r.starts_with("32 bytes 0300000000000000")),
        "{msg}"
    );
    // Part of a record and then nothing: how much came and how long a record is (was: a bare
    // timeout).
    let (e, msg, _) = failing_run("binary-partial", 0.3);
    let ExecFailure::Protocol(p) = &e.failure else {
        panic!("expected a protocol failure: {msg}");
    };
    assert!(
        p.starts_with("10 of the reply's 32 bytes arrived within 0.3 s")
            && p.contains("(1 declared)"),
        "{msg}"
    );
    let (e, msg, _) = failing_run("binary-short", 5.0);
    assert_eq!(e.failure, ExecFailure::Exited, "{msg}");
    assert_eq!(e.status.as_deref(), Some("exit status 4"));
    assert_eq!(
        e.received.as_deref(),
        Some("10 bytes 30313233343536373839"),
        "{msg}"
    );
}

/// A controller that exits while a child it started holds its stdout open: no end of file
/// arrives, so the wait ends by the timeout, but the diagnostic says why (was: "no reply
/// within 0.3 s (timeout ...)", exit status 0, as if it had hung), and the child is ended.
#[test]
fn an_exited_controller_whose_child_holds_the_pipe_is_named() {
    let (e, msg, _) = failing_run("fork-hold", 0.3);
    assert_eq!(e.failure, ExecFailure::PipeHeldOpen(0.3), "{msg}");
    assert!(msg.contains("still holds its stdout open"), "{msg}");
    assert_eq!(e.status.as_deref(), Some("exit status 0"), "{msg}");
    let pid: u32 = e
        .stderr_tail
        .iter()
        .find_map(|l| l.split("child ").nth(1)?.trim().parse().ok())
        .unwrap_or_else(|| panic!("the child's pid on stderr: {msg} {:?}", e.stderr_tail));
    // Killed with the controller's process group: gone (or a zombie awaiting init) at once.
    let t0 = Instant::now();
    let alive = || {
        std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
            s.rsplit(')')
                .next()
                .is_some_and(|r| !r.trim_start().starts_with('Z'))
        })
    };
    while alive() && t0.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(!alive(), "the child {pid} still runs");
}

/// The non-blocking write waits for a slow reader: a 200 kB handshake (three pipe buffers) to
/// a child that starts reading after 0.3 s gets through within the startup timeout.
#[test]
fn a_large_handshake_reaches_a_slow_reader() {
    let mut h = handshake(0.01);
    h.scenario = "y".repeat(200_000);
    let (mut cfg, _) = captured(&format!("sleep 0.3; {}", fixture("zeros")));
    cfg.startup_timeout_s = 10.0;
    let mut ctl = spawn(&cfg, &h).expect("spawn");
    let probe = ctl.failure_probe();
    let (out, rec) = run_loop(PlantKind::Reduced, &mut ctl, 0.01, &|| probe.get());
    assert!(out.error.is_none(), "{:?}", out.error);
    assert_eq!(rec.tau.len(), 11);
    assert_eq!(rec.channels[10], vec![("k_echo".to_string(), 10.0)]);
}
