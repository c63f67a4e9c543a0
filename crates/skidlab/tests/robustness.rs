//! Issue 8: divergence stops safely with readable outputs, interruption leaves complete files,
//! sweeps are deterministic across `--jobs`, resume after an interruption, and shards merge to
//! the same result as one run.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;
use common::{root, skidlab};

fn tmp(name: &str) -> PathBuf {
    common::temp_path(name)
}

/// The paper's adaptive controller with the true μ spins the rapier vehicle up (measured: the
/// envelope stops it at 15.9 s, tests/rapier_closed_loop.rs). The run must stop with a
/// diagnostic naming time, plant, state and last torques, exit 1, and leave metrics.json and a
/// complete timeseries.csv that ends where the run stopped.
#[test]
fn divergence_stops_with_a_diagnostic_and_readable_outputs() {
    let dir = tmp("diverge");
    let d = dir.to_string_lossy().to_string();
    let (code, text) = skidlab(&common::circle_args(
        "rapier",
        "adaptive",
        "30",
        &["--out", &d],
    ));
    assert_eq!(code, 1, "{text}");
    // One human line per stopped run on the terminal; the full state is in metrics.json.
    for needle in [
        "rapier / adaptive stopped at ",
        // The reason, as `wheel rim speed 100.4 m/s > 100 m/s` or `tilt 60.6 deg > 60.0 deg`.
        " > ",
        "metrics.json",
    ] {
        assert!(text.contains(needle), "diagnostic lacks `{needle}`: {text}");
    }
    assert!(
        !text.contains("PlantTruth"),
        "debug dump on the terminal: {text}"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).expect("metrics"))
            .expect("valid json");
    let run = &m["runs"][0];
    assert_eq!(run["completed"], serde_json::Value::Bool(false));
    let err = run["error"].as_str().expect("the diagnostic");
    // Time, the state in units and the torques that drove it (no Debug dump).
    for needle in [
        "left its envelope at t = ",
        "state X = ",
        " m/s, ω = ",
        "last torques τ_L = ",
    ] {
        assert!(
            err.contains(needle),
            "metrics.json error lacks `{needle}`: {err}"
        );
    }
    let t_end = run["t_end_s"].as_f64().expect("t_end");
    assert!(t_end > 1.0 && t_end < 30.0, "t_end {t_end}");
    let mut r = csv::Reader::from_path(dir.join("timeseries.csv")).expect("csv");
    let n = r.headers().expect("header").len();
    let mut last_t = 0.0;
    for rec in r.records() {
        let rec = rec.expect("every row parses");
        assert_eq!(rec.len(), n);
        last_t = rec[0].parse::<f64>().expect("time");
    }
    assert!(
        (last_t - t_end).abs() <= 0.011,
        "last row {last_t} vs stop {t_end}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGTERM during a long run: exit 1, and both outputs are complete files (no partial file
/// left in the folder), the previous content replaced only by a complete new one.
#[test]
fn sigterm_leaves_complete_outputs() {
    let dir = tmp("sigterm");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("metrics.json"), "{\"previous\": true}").expect("seed");
    let d = dir.to_string_lossy().to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args([
            "run",
            "scenarios/paper-circle.toml",
            "--plant",
            "planar",
            "--controller",
            "robust",
            "--duration",
            "100000",
            "--out",
            &d,
        ])
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let status = child.wait().expect("wait");
    assert_eq!(status.code(), Some(1));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).expect("metrics"))
            .expect("valid json");
    assert!(
        m["runs"][0]["error"]
            .as_str()
            .expect("error")
            .contains("interrupted")
    );
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).expect("timeseries");
    assert!(ts.ends_with('\n') && ts.lines().count() > 10);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "partial files left: {leftovers:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `skidlab sweep` of the test's 2 × 2 grid into `out`, then `extra`: exit code and output.
fn run_sweep(out: &Path, extra: &[&str]) -> (i32, String) {
    let o = out.to_string_lossy().to_string();
    let mut args = vec![
        "sweep",
        "scenarios/circle-asphalt.toml",
        "--mu",
        "0.3:0.8:0.5",
        "--speed",
        "0.3:0.5:0.2",
        "--duration",
        "6",
        "--controller",
        "robust,adaptive",
        "--out",
        &o,
    ];
    args.extend_from_slice(extra);
    skidlab(&args)
}

/// [`run_sweep`], which must succeed: its sweep.csv.
fn sweep(out: &Path, extra: &[&str]) -> String {
    let (code, text) = run_sweep(out, extra);
    assert_eq!(code, 0, "{text}");
    std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv")
}

/// Same grid with 1 and 2 jobs: byte-identical sweep.csv. Removing rows (as an interrupted
/// sweep leaves them missing) and running again re-runs only those and gives the same file.
/// Two shards merged give the same file as one run.
#[test]
fn sweep_is_deterministic_resumes_and_merges() {
    let a = tmp("sweep-a");
    let b = tmp("sweep-b");
    let one = sweep(&a, &["--jobs", "1"]);
    let two = sweep(&b, &["--jobs", "2"]);
    assert_eq!(one, two, "--jobs changed the result");
    assert_eq!(one.lines().count(), 1 + 4);
    // The speed column holds the grid's values (it held ρ Ω recomputed, with float noise).
    let speeds: Vec<&str> = one
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2))
        .collect();
    assert_eq!(speeds, ["0.3", "0.5", "0.3", "0.5"], "{one}");
    // The validity map is a 1600 x 1000 PNG (width and height from the IHDR chunk).
    let png = std::fs::read(a.join("validity.png")).expect("validity.png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let w = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
    let h = u32::from_be_bytes([png[20], png[21], png[22], png[23]]);
    assert_eq!((w, h), (1600, 1000));
    // Resume: drop two rows and run again.
    let mut lines: Vec<&str> = one.lines().collect();
    lines.remove(2);
    lines.remove(3);
    std::fs::write(b.join("sweep.csv"), lines.join("\n") + "\n").expect("truncate");
    let (code, text) = run_sweep(&b, &["--jobs", "2"]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("ran 2 of 4 cases"), "{text}");
    assert_eq!(
        std::fs::read_to_string(b.join("sweep.csv")).expect("csv"),
        one
    );
    // Shards.
    let s0 = tmp("shard0");
    let s1 = tmp("shard1");
    sweep(&s0, &["--shard", "0/2"]);
    sweep(&s1, &["--shard", "1/2"]);
    let m = tmp("merged");
    let (code, text) = skidlab(&[
        "sweep",
        "--merge",
        &s0.to_string_lossy(),
        &s1.to_string_lossy(),
        "--out",
        &m.to_string_lossy(),
    ]);
    assert_eq!(code, 0, "{text}");
    assert_eq!(
        std::fs::read_to_string(m.join("sweep.csv")).expect("merged"),
        one
    );
    for d in [a, b, s0, s1, m] {
        let _ = std::fs::remove_dir_all(d);
    }
}
