//! Nothing waits forever (issue 19): `--connect` to a viewer that accepts the connection but
//! never answers returns in bounded time with its outputs written, and SIGTERM stops a run
//! inside one long physics advance within 2 s.

mod common;

use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(tag: &str) -> PathBuf {
    common::fresh_dir(&format!("nohang-{tag}"))
}

/// A "viewer" on a free local port that accepts every connection, optionally writes `hello`,
/// and then never reads nor writes (the connections are kept open for the test's lifetime).
fn stalled_viewer(hello: &'static [u8]) -> String {
    let l = TcpListener::bind("127.0.0.1:0").expect("test setup");
    let port = l.local_addr().expect("test setup").port();
    std::thread::spawn(move || {
        let mut keep: Vec<TcpStream> = Vec::new();
        for s in l.incoming().flatten() {
            let mut s = s;
            let _ = s.write_all(hello);
            keep.push(s);
        }
    });
    format!("rerun+http://127.0.0.1:{port}/proxy")
}

fn run_connect(url: &str, tag: &str) {
    let dir = tmp(tag);
    let t0 = Instant::now();
    let (code, _out, err) = common::skidlab_out(&common::circle_args(
        "reduced",
        "state-feedback",
        "3",
        &["--connect", url, "--out", dir.to_str().expect("test setup")],
    ));
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("{tag}: returned after {secs:.1} s");
    assert!(secs < 30.0, "took {secs:.1} s");
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("the viewer at {url} does not answer")),
        "{err}"
    );
    let m = std::fs::read_to_string(dir.join("metrics.json")).expect("metrics.json written");
    let v: serde_json::Value = serde_json::from_str(&m).expect("test setup");
    assert_eq!(v["runs"].as_array().expect("test setup").len(), 1);
    assert!(dir.join("timeseries.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn connect_to_a_silent_viewer_gives_up_and_keeps_the_outputs() {
    // Accepts, never reads or writes: caught when connecting.
    run_connect(&stalled_viewer(b""), "silent");
}

#[test]
fn connect_to_a_viewer_that_stops_reading_gives_up_and_keeps_the_outputs() {
    // Answers the HTTP/2 preface with an empty SETTINGS frame, then never reads: the
    // recording streams until flow control stalls it, and draining it at the end times out.
    run_connect(
        &stalled_viewer(&[0, 0, 0, 4, 0, 0, 0, 0, 0]),
        "stops-reading",
    );
}

/// A scenario whose rapier advance takes seconds, written into `dir`: 1e5 physics steps of
/// 10 µs per control sample of 1 s (the settling before t = 0, 3e4 steps, is over by the time
/// the signal comes).
fn tiny_step_scenario(dir: &std::path::Path) -> PathBuf {
    let robot = common::root().join("robots/p3at.urdf");
    let scenario = format!(
        r#"name = "tiny-physics-step"
[vehicle]
robot = "{}"
initial_pose = [0.0, 0.0, 0.0]
[terrain]
preset = "asphalt"
[sim]
duration_s = 10.0
sample_period_s = 1.0
plants = ["rapier"]
[physics]
dt_s = 1e-5
[trajectory]
kind = "circle"
centre_m = [0.0, 0.0]
radius_m = 2.0
omega_rad_s = 0.2
[controller]
names = ["state-feedback"]
"#,
        robot.display().to_string().replace('\\', "/")
    );
    let sc = dir.join("tiny.toml");
    std::fs::write(&sc, scenario).expect("test setup");
    sc
}

/// Starts `skidlab ARGS`, sends SIGTERM after 1.5 s and waits: seconds from the signal to
/// the exit, exit code, stderr.
fn sigterm_after_1_5_s(args: &[&str]) -> (f64, Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(args)
        .current_dir(common::root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("test setup");
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        child.try_wait().expect("test setup").is_none(),
        "the command ended early"
    );
    let t0 = Instant::now();
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("test setup");
    assert!(st.success());
    let (status, secs, err) = exit_after_signal(child, t0, args[0]);
    eprintln!("{}: SIGTERM to exit {secs:.2} s; stderr: {err}", args[0]);
    (secs, status.code(), err)
}

/// Waits for `child`, signalled at `t0`, to exit (killed and a panic naming `what` after 20 s):
/// its status, the seconds from the signal, its stderr.
fn exit_after_signal(
    mut child: std::process::Child,
    t0: Instant,
    what: &str,
) -> (std::process::ExitStatus, f64, String) {
    let status = loop {
        if let Some(s) = child.try_wait().expect("test setup") {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("{what}: still running 20 s after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let secs = t0.elapsed().as_secs_f64();
    let o = child.wait_with_output().expect("test setup");
    (status, secs, String::from_utf8_lossy(&o.stderr).to_string())
}

/// `skidlab CMD SCENARIO EXTRA --out OUT` on a [`tiny_step_scenario`] in a fresh `tmp(tag)`,
/// stopped by SIGTERM after 1.5 s: it must exit 1 within 2 s of the signal. The folder, the
/// `--out` folder and stderr.
fn sigterm_tiny_run(tag: &str, cmd: &str, extra: &[&str]) -> (PathBuf, PathBuf, String) {
    let dir = tmp(tag);
    let sc = tiny_step_scenario(&dir);
    let out = dir.join("out");
    let args = [
        &[cmd, sc.to_str().expect("test setup")][..],
        extra,
        &["--out", out.to_str().expect("test setup")],
    ]
    .concat();
    let (secs, code, err) = sigterm_after_1_5_s(&args);
    assert!(secs < 2.0, "took {secs:.2} s after SIGTERM");
    assert_eq!(code, Some(1), "{err}");
    (dir, out, err)
}

#[test]
fn sigterm_inside_a_long_physics_advance_stops_the_run_within_2_s() {
    let (dir, out, err) = sigterm_tiny_run("sigterm", "run", &[]);
    assert!(err.contains("interrupted by a signal"), "{err}");
    let m = std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json written");
    let v: serde_json::Value = serde_json::from_str(&m).expect("metrics.json is JSON");
    let e = v["runs"][0]["error"].as_str().expect("an error string");
    assert!(e.contains("interrupted by a signal"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep stopped by SIGTERM exits 1 within 2 s, says what is left, and does not record the
/// interrupted case as done (a resumed sweep runs it).
#[test]
fn sigterm_stops_a_sweep_within_2_s_without_recording_the_cut_case() {
    let (dir, out, err) = sigterm_tiny_run(
        "sigterm-sweep",
        "sweep",
        &[
            "--mu",
            "0.5:0.8:0.3",
            "--controller",
            "state-feedback",
            "--jobs",
            "1",
        ],
    );
    assert!(
        err.contains("2 of 2 cases not run") && err.contains("resumes"),
        "{err}"
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv written");
    assert_eq!(csv.lines().count(), 1, "only the header: {csv}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario whose pipe controller (`cases/stuck.py`, written here) answers `answers`
/// samples, writes its pid to `pid`, then never answers again; a sample timeout of an hour.
fn stuck_controller_scenario(dir: &std::path::Path, answers: u64) -> (PathBuf, PathBuf) {
    let pid = dir.join("ctrl.pid");
    let script = dir.join("stuck.py");
    std::fs::write(
        &script,
        format!(
            "import json, os, sys, time\nopen({pid:?}, 'w').write(str(os.getpid()))\nsys.stdin.readline()\nprint(json.dumps({{'type': 'ready', 'version': 1}}), flush=True)\nfor line in sys.stdin:\n    m = json.loads(line)\n    if m.get('k', 0) >= {answers}:\n        while True:\n            time.sleep(1)\n    print(json.dumps({{'k': m['k'], 'tau_l_nm': 0.1, 'tau_r_nm': 0.1}}), flush=True)\n",
            pid = pid.display().to_string()
        ),
    )
    .expect("test setup");
    let robot = common::root().join("robots/p3at.urdf");
    let sc = dir.join("stuck.toml");
    std::fs::write(
        &sc,
        format!(
            "name = \"stuck-controller\"\n[vehicle]\nrobot = {:?}\n[sim]\nduration_s = 100.0\nplants = [\"planar\"]\n[trajectory]\nkind = \"circle\"\nradius_m = 2.0\nomega_rad_s = 0.2\n[controller]\nnames = [\"exec:python3 {}\"]\n[controller.exec]\nsample_timeout_s = 3600.0\n",
            robot.display().to_string(),
            script.display()
        ),
    )
    .expect("test setup");
    (sc, pid)
}

/// True once process `pid` has gone (or is a zombie waiting for init).
fn gone(pid: &str) -> bool {
    for _ in 0..200 {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        if stat.is_empty() || stat.split_whitespace().nth(2) == Some("Z") {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

/// A signal while skidlab waits for a controller that stopped answering (its sample timeout an
/// hour): the wait ends, the run is recorded as interrupted with its outputs, the controller
/// is stopped. Probe (2026-12-23): the safety net ended skidlab 20 s later with exit 130, no
/// metrics.json and the controller still running. The two signals 0.3 ms apart that GNU
/// `timeout` sends count as one (they ended the process at once, without its outputs).
#[test]
fn a_signal_ends_the_wait_for_a_stuck_controller_and_stops_it() {
    for (tag, signals) in [("stuck-1", 1), ("stuck-2", 2)] {
        let dir = tmp(tag);
        let (sc, pid) = stuck_controller_scenario(&dir, 200);
        let out = dir.join("out");
        let child = Command::new(env!("CARGO_BIN_EXE_skidlab"))
            .args([
                "run",
                sc.to_str().expect("path"),
                "--out",
                out.to_str().expect("path"),
            ])
            .current_dir(common::root())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("test setup");
        // Wait until the controller is stuck (it has answered its 200 samples by then).
        std::thread::sleep(Duration::from_millis(2500));
        let ctrl = std::fs::read_to_string(&pid).expect("the controller started");
        let t0 = Instant::now();
        for _ in 0..signals {
            // SAFETY: kill(2) takes no pointers.
            unsafe {
                libc_kill(child.id() as i32, 15);
            }
        }
        let (status, secs, err) = exit_after_signal(child, t0, tag);
        // Measured: 0.05-0.1 s; the bound leaves room for a loaded machine, far below the
        // 20 s safety net.
        assert!(secs < 5.0, "{tag}: {secs:.2} s after SIGTERM");
        assert_eq!(status.code(), Some(1), "{tag}: {err}");
        let m = common::read_json(&out.join("metrics.json"));
        let e = m["runs"][0]["error"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        assert!(
            e.contains("interrupted by a signal") && e.contains("waiting for the controller"),
            "{tag}: {e}"
        );
        assert!(gone(ctrl.trim()), "{tag}: controller {ctrl} still runs");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}
