//! Issue 16: nothing a run writes can destroy, corrupt or be mistaken for another. Output
//! paths that are not regular files are refused (item 1), two runs into one folder do not mix
//! (2), a sweep resumes only from its own rows (3), work is bounded before it starts (4, 6),
//! a closed or full standard output loses no results (5), every output is atomic even on a full
//! disk and no partial file survives (7), special input files are refused without blocking
//! (10). Items 8 and 9 are cases of the bad-input corpus (tests/bad_inputs/).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{root, skidlab};

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("safe-{name}"))
}

fn s(p: &Path) -> String {
    p.to_string_lossy().to_string()
}

/// Says on the real standard error (not the test harness's captured one, so that CI logs show
/// it) that a case was skipped and why.
fn skipped(why: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// Hidden temporary files left in a folder (none may survive a command).
fn partials(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.starts_with('.') && n.contains(".partial"))
                .collect()
        })
        .unwrap_or_default()
}

/// Waits for a child at most `limit`; kills it and returns `None` if it is still running.
fn wait_at_most(child: &mut std::process::Child, limit: Duration) -> Option<i32> {
    let t0 = Instant::now();
    loop {
        if let Ok(Some(st)) = child.try_wait() {
            return Some(st.code().unwrap_or(-1));
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn spawn(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn")
}

/// 100 s of `robust` on the reduced plant (a large output), then `extra`.
fn long_reduced_run(extra: &[&str]) -> (i32, String) {
    skidlab(&common::circle_args("reduced", "robust", "100", extra))
}

/// A quick run: the paper circle, reduced plant, `robust`, 3 s.
fn quick_args() -> Vec<&'static str> {
    common::circle_args("reduced", "robust", "3", &[])
}

fn quick_run(out: &Path, extra: &[&str]) -> (i32, String) {
    let o = s(out);
    let mut args: Vec<&str> = quick_args();
    args.extend_from_slice(&["--out", &o]);
    args.extend_from_slice(extra);
    skidlab(&args)
}

/// Item 1: a symbolic link, a directory, a FIFO or a device at an output path is refused with
/// exit 2 naming the flag, and stays what it was; `--follow-symlinks` writes through a link.
#[test]
fn output_paths_that_are_not_regular_files_are_refused() {
    let d = tmp("targets");
    let real = d.join("real.json");
    std::fs::write(&real, "{\"previous\": true}").expect("seed");
    let link = d.join("link.json");
    std::os::unix::fs::symlink("real.json", &link).expect("symlink");
    let validate = |json: &Path, extra: &[&str]| {
        let j = s(json);
        let mut args = vec![
            "validate",
            "scenarios/circle-asphalt.toml",
            "--duration",
            "0.5",
            "--json",
            &j,
        ];
        args.extend_from_slice(extra);
        skidlab(&args)
    };
    let (code, text) = validate(&link, &[]);
    assert_eq!(code, 2, "{text}");
    assert!(
        text.contains("`--json`") && text.contains("symbolic link"),
        "{text}"
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink()
    );
    assert_eq!(
        std::fs::read_to_string(&real).expect("real"),
        "{\"previous\": true}"
    );
    // Through the link: the file it points to is replaced, the link kept.
    let (code, text) = validate(&link, &["--follow-symlinks"]);
    assert_eq!(code, 0, "{text}");
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink()
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&real).expect("real")).expect("json");
    assert!(
        v.get("validation").is_some() || v.get("run").is_some(),
        "{v}"
    );
    // A FIFO must be refused, not opened (opening it for writing would block).
    let fifo = d.join("fifo.json");
    let st = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(st.success());
    let (code, text) = validate(&fifo, &[]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("FIFO"), "{text}");
    // `run --out D` with D/metrics.json a symlink: refused before the run, nothing replaced.
    let out = d.join("out");
    std::fs::create_dir_all(&out).expect("out");
    std::os::unix::fs::symlink("../real.json", out.join("metrics.json")).expect("symlink");
    let (code, text) = quick_run(&out, &[]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("`--out`"), "{text}");
    assert!(!out.join("timeseries.csv").exists());
    // A character device (made with mknod as root; skipped otherwise).
    if is_root() {
        let dev = d.join("null-dev");
        let st = Command::new("mknod")
            .args([&s(&dev), "c", "1", "3"])
            .status()
            .expect("mknod");
        assert!(st.success());
        let (code, text) = validate(&dev, &[]);
        assert_eq!(code, 2, "{text}");
        assert!(text.contains("character device"), "{text}");
        use std::os::unix::fs::FileTypeExt;
        assert!(
            std::fs::symlink_metadata(&dev)
                .expect("dev")
                .file_type()
                .is_char_device()
        );
    } else {
        skipped("the device case of the output-path test: mknod needs root");
    }
    assert!(partials(&d).is_empty(), "{:?}", partials(&d));
    let _ = std::fs::remove_dir_all(&d);
}

/// Item 2: a second run into a folder another run is writing fails at once with exit 2 naming
/// the folder and the holder's pid; the first run's outputs are its own and complete.
#[test]
fn a_second_run_into_a_busy_folder_is_refused_at_once() {
    let d = tmp("lock");
    let o = s(&d);
    // A long first run (μ 0.8, rapier at about 90x real time: 300 s take a few seconds).
    let mut first = spawn(&common::circle_args(
        "rapier",
        "robust",
        "300",
        &["--mu", "0.8", "--out", &o],
    ));
    let lock = d.join(".skidlab.lock");
    let t0 = Instant::now();
    let pid = first.id().to_string();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| t.contains(&pid)) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the lock never appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let t1 = Instant::now();
    let (code, text) = skidlab(&common::circle_args(
        "rapier",
        "robust",
        "300",
        &["--mu", "0.5", "--out", &o],
    ));
    let waited = t1.elapsed();
    let still_running = first.try_wait().expect("try_wait").is_none();
    assert_eq!(code, 2, "{text}");
    assert!(
        text.contains(&o) && text.contains(&format!("pid {pid}")),
        "{text}"
    );
    assert!(
        still_running,
        "the first run ended before the second was refused: no overlap"
    );
    assert!(
        waited < Duration::from_secs(10),
        "refused only after {waited:?}"
    );
    let code = wait_at_most(&mut first, Duration::from_secs(300));
    assert_eq!(code, Some(0));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("metrics.json")).expect("metrics"))
            .expect("json");
    assert_eq!(m["runs"][0]["mu"].as_f64(), Some(0.8));
    let mut r = csv::Reader::from_path(d.join("timeseries.csv")).expect("csv");
    let n = r.headers().expect("header").len();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.expect("row parses")).collect();
    assert!(rows.iter().all(|x| x.len() == n));
    assert_eq!(rows.len(), 30001, "one run's rows, every 10 ms over 300 s");
    assert!(partials(&d).is_empty(), "{:?}", partials(&d));
    let _ = std::fs::remove_dir_all(&d);
}

/// Item 2 for single files: two `validate --json F` at once leave one complete JSON.
#[test]
fn concurrent_writers_of_one_file_leave_one_complete_file() {
    let d = tmp("concurrent-json");
    let j = s(&d.join("v.json"));
    let kids: Vec<_> = ["0.8", "0.5"]
        .iter()
        .map(|mu| {
            spawn(&[
                "validate",
                "scenarios/circle-asphalt.toml",
                "--duration",
                "1",
                "--mu",
                mu,
                "--json",
                &j,
            ])
        })
        .collect();
    for mut k in kids {
        assert_eq!(wait_at_most(&mut k, Duration::from_secs(300)), Some(0));
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&j).expect("json")).expect("complete");
    assert!(v.is_object());
    assert!(partials(&d).is_empty(), "{:?}", partials(&d));
    let _ = std::fs::remove_dir_all(&d);
}

fn sweep_args<'a>(out: &'a str, mu: &'a str, duration: &'a str) -> Vec<&'a str> {
    vec![
        "sweep",
        "scenarios/circle-asphalt.toml",
        "--mu",
        mu,
        "--duration",
        duration,
        "--controller",
        "robust",
        "--out",
        out,
    ]
}

/// Item 3: a sweep folder resumes only rows of the same sweep: another μ grid, duration or
/// scenario is refused (exit 2, what differs, `--restart`); `--restart` runs afresh; shards of
/// different sweeps are not merged; a folder without a fingerprint is refused.
#[test]
fn sweep_resume_and_merge_need_the_same_fingerprint() {
    let a = tmp("fp-a");
    let oa = s(&a);
    let (code, text) = skidlab(&sweep_args(&oa, "0.5:0.6:0.1", "1"));
    assert_eq!(code, 0, "{text}");
    assert!(a.join("sweep.meta.json").exists());
    // Same sweep again: nothing to run.
    let (code, text) = skidlab(&sweep_args(&oa, "0.5:0.6:0.1", "1"));
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("2 of 2 cases already done"), "{text}");
    let before = std::fs::read_to_string(a.join("sweep.csv")).expect("csv");
    // Another grid, another duration, another scenario: refused, rows kept.
    for (args, what) in [
        (sweep_args(&oa, "0.5", "1"), "grid"),
        (sweep_args(&oa, "0.5:0.6:0.1", "2"), "duration"),
    ] {
        let (code, text) = skidlab(&args);
        assert_eq!(code, 2, "{text}");
        assert!(
            text.contains("another sweep") && text.contains(what) && text.contains("--restart"),
            "{text}"
        );
    }
    let mut ice = sweep_args(&oa, "0.5:0.6:0.1", "1");
    ice[1] = "scenarios/circle-ice.toml";
    let (code, text) = skidlab(&ice);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("scenario"), "{text}");
    assert_eq!(
        std::fs::read_to_string(a.join("sweep.csv")).expect("csv"),
        before
    );
    // --restart discards the rows and runs the new grid.
    let mut restart = sweep_args(&oa, "0.5", "1");
    restart.push("--restart");
    let (code, text) = skidlab(&restart);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("ran 1 of 1"), "{text}");
    let csv = std::fs::read_to_string(a.join("sweep.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 2, "{csv}");
    // Merge: shards of different sweeps are refused.
    let b = tmp("fp-b");
    let ob = s(&b);
    let (code, text) = skidlab(&sweep_args(&ob, "0.6", "1"));
    assert_eq!(code, 0, "{text}");
    let m = tmp("fp-merged");
    let (code, text) = skidlab(&["sweep", "--merge", &oa, &ob, "--out", &s(&m)]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("different sweeps"), "{text}");
    // A folder with rows but no fingerprint (an older skidlab, or by hand) is refused.
    std::fs::remove_file(b.join("sweep.meta.json")).expect("rm meta");
    let (code, text) = skidlab(&sweep_args(&ob, "0.6", "1"));
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("sweep.meta.json"), "{text}");
    for d in [a, b, m] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Items 4 and 6: work beyond the bounds is refused before it starts, fast and without a large
/// allocation (`--duration 1e9` used to abort allocating 320 GB).
#[test]
fn unbounded_work_is_refused_before_it_starts() {
    let never = common::temp_path("never.rrd");
    let never_s = s(&never);
    for args in [
        &["run", "scenarios/paper-circle.toml", "--duration", "1e9"][..],
        &["run", "scenarios/paper-circle.toml", "--duration", "1e308"][..],
        &["run", "scenarios/paper-circle.toml", "--duration", "1e7"][..],
        &[
            "run",
            "scenarios/paper-circle.toml",
            "--duration",
            "1e5",
            "--max-steps",
            "1000000",
            "--save",
            &never_s,
        ][..],
    ] {
        let t0 = Instant::now();
        let (code, text) = skidlab(args);
        assert_eq!(code, 2, "{args:?}: {text}");
        assert!(!text.contains("panicked"), "{text}");
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
    assert!(!never.exists());
}

/// Item 4: the recording's reference path is bounded, whatever the duration.
#[test]
fn the_reference_polyline_is_bounded() {
    let ov = skidlab::Overrides {
        duration_s: Some(1e5),
        ..Default::default()
    };
    let spec =
        skidlab::RunSpec::load(&root().join("scenarios/paper-circle.toml"), &ov).expect("spec");
    // 1e5 s at the recording's 0.05 s would be 2e6 points; the cap is 100 000 intervals.
    let n = spec.reference_polyline_m().len();
    assert!(n <= 100_001, "{n} points");
    // A short run keeps the 0.05 s spacing: 100 s → 2000 intervals.
    let ov = skidlab::Overrides {
        duration_s: Some(100.0),
        ..Default::default()
    };
    let spec =
        skidlab::RunSpec::load(&root().join("scenarios/paper-circle.toml"), &ov).expect("spec");
    assert_eq!(spec.reference_polyline_m().len(), 2001);
}

/// Item 5: `| head -1` (a closed pipe) is not an error and loses no result; a full standard
/// output (`>/dev/full`) exits 1 with a message, after writing the files completely.
#[test]
fn a_closed_or_full_stdout_loses_no_results() {
    let d = tmp("stdout");
    let o = s(&d);
    let mut args: Vec<&str> = quick_args();
    args.extend_from_slice(&["--out", &o]);
    // `| head -1`: read one line, then close the pipe. The summary is printed after the run, so
    // the reader is gone before most of it.
    let mut child = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(&args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let stdout = child.stdout.take().expect("stdout");
    let mut first = String::new();
    BufReader::new(stdout).read_line(&mut first).expect("line");
    // The reader (and the pipe) are dropped here.
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!first.is_empty());
    let check_outputs = |d: &Path| {
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join("metrics.json")).expect("metrics"),
        )
        .expect("json");
        assert_eq!(m["runs"].as_array().map(|r| r.len()), Some(1));
        let ts = std::fs::read_to_string(d.join("timeseries.csv")).expect("ts");
        assert_eq!(ts.lines().count(), 1 + 301);
        assert!(partials(d).is_empty(), "{:?}", partials(d));
    };
    check_outputs(&d);
    // Closed before anything is printed: `params` and `check` too.
    for a in [
        &["params", "robots/p3at.urdf"][..],
        &["check", "scenarios/paper-circle.toml"][..],
    ] {
        let mut c = Command::new(env!("CARGO_BIN_EXE_skidlab"))
            .args(a)
            .current_dir(root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        drop(c.stdout.take());
        let out = c.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{a:?}: {err}");
    }
    // >/dev/full.
    let d2 = tmp("stdout-full");
    let o2 = s(&d2);
    let mut args: Vec<&str> = quick_args();
    args.extend_from_slice(&["--out", &o2]);
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    let out = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(&args)
        .current_dir(root())
        .stdout(Stdio::from(full))
        .stderr(Stdio::piped())
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    check_outputs(&d2);
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_dir_all(&d2);
}

/// Item 7: a stale partial of a killed run is removed by the next run into the folder; a
/// kill -9 leaves no partial under a final name.
#[test]
fn stale_partials_are_cleaned_by_the_next_run() {
    let d = tmp("stale");
    std::fs::write(d.join(".timeseries.csv.partial"), "old format").expect("seed");
    std::fs::write(d.join(".metrics.json.Ab12Cd.partial"), "stale").expect("seed");
    let o = s(&d);
    // kill -9 in the middle of a long run.
    let mut child = spawn(&common::circle_args(
        "planar",
        "robust",
        "100000",
        &["--out", &o],
    ));
    std::thread::sleep(Duration::from_millis(1000));
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        !d.join("timeseries.csv").exists(),
        "a killed run published a file"
    );
    assert!(!d.join("metrics.json").exists());
    let (code, text) = quick_run(&d, &[]);
    assert_eq!(code, 0, "{text}");
    assert!(partials(&d).is_empty(), "left: {:?}", partials(&d));
    assert!(d.join("metrics.json").exists() && d.join("timeseries.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A small tmpfs mounted at a fresh folder; unmounted and removed when dropped, also when an
/// assertion fails halfway.
struct SmallDisk(PathBuf);

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Mounts a tmpfs of `size` at a fresh folder (root only); `None` with a printed reason.
fn small_disk(name: &str, size: &str) -> Option<SmallDisk> {
    if !is_root() {
        skipped("the full-disk test: mounting a tmpfs needs root");
        return None;
    }
    let d = tmp(name);
    let st = Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            &format!("size={size}"),
            "tmpfs",
            &s(&d),
        ])
        .status();
    if !st.is_ok_and(|s| s.success()) {
        skipped("the full-disk test: cannot mount a tmpfs here (no CAP_SYS_ADMIN?)");
        let _ = std::fs::remove_dir_all(&d);
        return None;
    }
    Some(SmallDisk(d))
}

/// Item 7: on a full disk every command exits 1 and leaves no truncated file under a final
/// name and no partial: `run --out` (timeseries), `run --save` (.rrd), `sweep` (validity.png).
#[test]
fn a_full_disk_leaves_no_truncated_output_and_no_partial() {
    let Some(mounted) = small_disk("full", "256k") else {
        return;
    };
    let disk = mounted.0.clone();
    // run --out: 100 s of timeseries is ~12 MB.
    let out = disk.join("run");
    let (code, text) = long_reduced_run(&["--out", &s(&out)]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("No space left"), "{text}");
    assert!(!out.join("timeseries.csv").exists());
    assert!(!out.join("metrics.json").exists());
    assert!(partials(&out).is_empty(), "{:?}", partials(&out));
    // run --save: the recording does not fit either.
    let rrd = disk.join("x.rrd");
    let (code, text) = long_reduced_run(&["--save", &s(&rrd)]);
    assert_eq!(code, 1, "{text}");
    assert!(!rrd.exists(), "a truncated recording under its final name");
    assert!(partials(&disk).is_empty(), "{:?}", partials(&disk));
    // sweep: the CSV fits, the PNG does not once the disk is filled up.
    let sw = disk.join("sweep");
    std::fs::create_dir_all(&sw).expect("dir");
    // Fill the disk, then free 24 kB: room for the CSV and its fingerprint, not the PNG.
    let filler = disk.join("filler");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&filler).expect("filler");
        while f.write_all(&[0u8; 4096]).is_ok() {}
        let _ = f.flush();
        let len = f.metadata().expect("len").len();
        f.set_len(len.saturating_sub(24 * 1024))
            .expect("free 24 kB");
    }
    let (code, text) = skidlab(&sweep_args(&s(&sw), "0.5", "0.5"));
    assert_eq!(code, 1, "{text}");
    assert!(!sw.join("validity.png").exists(), "a truncated PNG");
    assert!(partials(&sw).is_empty(), "{:?}", partials(&sw));
    drop(mounted);
}

/// Item 10: a FIFO as scenario is refused at once (it used to block forever); a file above
/// the size limit is refused with the limit.
#[test]
fn special_and_huge_input_files_are_refused_without_blocking() {
    let d = tmp("inputs");
    let fifo = d.join("s.toml");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .expect("mkfifo")
            .success()
    );
    for cmd in ["check", "run"] {
        let mut c = spawn(&[cmd, &s(&fifo)]);
        let code = wait_at_most(&mut c, Duration::from_secs(10));
        assert_eq!(code, Some(2), "{cmd} on a FIFO");
        let out = c.wait_with_output().expect("out");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("FIFO"), "{err}");
    }
    let big = d.join("big.toml");
    std::fs::write(&big, vec![b'#'; 5 * 1024 * 1024]).expect("big");
    let (code, text) = skidlab(&["check", &s(&big)]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("above the limit"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Items 1 and 2 through the library: `Testbed::out` takes the folder lock like `run --out`
/// (a folder held by another writer is refused at once, exit 2, nothing written) and
/// `Testbed::save` refuses a symbolic link like `--save`.
#[test]
fn the_testbed_outputs_are_locked_and_refuse_links() {
    use skidlab::{Overrides, Plant, Testbed};
    let d = tmp("testbed");
    let ov = Overrides {
        duration_s: Some(1.0),
        ..Default::default()
    };
    let scenario = root().join("scenarios/paper-circle.toml");
    let out = d.join("out");
    let held = skidlab::output::OutputDir::acquire("--out", &out).expect("hold the folder");
    let reduced = || {
        Testbed::with_overrides(&scenario, &ov)
            .expect("scenario")
            .plant(Plant::Reduced)
    };
    // The message of a run refused with exit 2.
    let refused = |tb: &Testbed, why: &str| {
        let e = tb.run(common::pd_for(tb)).expect_err(why);
        assert_eq!(e.exit_code(), 2, "{e}");
        e.to_string()
    };
    let tb = reduced().out(&out);
    let e = refused(&tb, "a held folder");
    assert!(e.contains("in use by another skidlab run"), "{e}");
    assert!(!out.join("metrics.json").exists() && !out.join("timeseries.csv").exists());
    drop(held);
    let r = tb
        .run(common::pd_for(&tb))
        .expect("the folder is free again");
    assert_eq!(r.runs.len(), 1);
    assert!(out.join("metrics.json").exists() && out.join("timeseries.csv").exists());
    // `.save` onto a symbolic link: refused, the link and its file untouched.
    let real = d.join("real.rrd");
    std::fs::write(&real, "previous").expect("seed");
    let link = d.join("link.rrd");
    std::os::unix::fs::symlink("real.rrd", &link).expect("symlink");
    let tb = reduced().save(&link);
    let e = refused(&tb, "a symbolic link");
    assert!(e.contains("symbolic link"), "{e}");
    assert_eq!(std::fs::read_to_string(&real).expect("real"), "previous");
    assert!(partials(&d).is_empty() && partials(&out).is_empty());
    let _ = std::fs::remove_dir_all(&d);
}

/// Outputs get the mode of any file the user creates (0666 less the umask), not the temporary
/// file's owner-only 0600: `metrics.json` and `timeseries.csv` must be readable by whoever
/// may read a file `File::create` makes in the same folder.
#[cfg(unix)]
#[test]
fn outputs_have_the_mode_of_a_created_file() {
    use std::os::unix::fs::PermissionsExt;
    let out = tmp("mode");
    let (code, err) = quick_run(&out, &[]);
    assert_eq!(code, 0, "{err}");
    let reference = out.join("reference-file");
    std::fs::File::create(&reference).expect("create");
    let mode = |p: &Path| std::fs::metadata(p).expect("stat").permissions().mode() & 0o777;
    let want = mode(&reference);
    for f in ["metrics.json", "timeseries.csv"] {
        assert_eq!(
            mode(&out.join(f)),
            want,
            "{f}: mode {:o}, a created file gets {want:o}",
            mode(&out.join(f))
        );
    }
}

/// A run of the matrix that cannot even start (here an external controller whose command does
/// not exist) ends the command with exit 1, but the runs finished before it are written:
/// `metrics.json` holds the first run and the error says they were kept.
#[test]
fn a_run_that_cannot_start_keeps_the_runs_before_it() {
    let out = tmp("keep-finished");
    let o = s(&out);
    let args = common::circle_args(
        "reduced",
        "robust,exec:no_such_command_for_skidlab_tests",
        "1",
        &["--out", &o],
    );
    let (code, text) = common::skidlab(&args);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("the 1 run(s) before it are written and kept"),
        "{text}"
    );
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json written"),
    )
    .expect("valid json");
    let runs = m["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 1, "{m}");
    assert_eq!(runs[0]["controller"], "robust");
    assert!(out.join("timeseries.csv").exists());
    assert!(partials(&out).is_empty(), "{:?}", partials(&out));
}
