//! The one exit rule of the commands that run closed loops (docs/exit-codes.md): a run under
//! test that stops early makes `run`, `report`, `validate`, `compare` and `sweep` exit 1 after
//! writing their outputs, with one human line per stopped run (time, plant, controller and
//! the reason, no state dump) on stderr; `--allow-stopped` makes the same commands exit 0 with
//! the same lines. Also: defaults that name project files work from any working directory.
//!
//! The stopped run is the paper's adaptive controller on rapier in the paper scenario: it
//! leaves rapier's envelope (wheel rim speed > 100 m/s) between 10 and 16 s (11.6 s here; the moment is sensitive to the
//! last bits of the contact solution, see the README), so 25 s of simulated time always
//! contain it. Each command runs it once: about 0.5 s of wall time per run here.

mod common;

use common::{root, skidlab_out};

const SC: &str = "scenarios/paper-circle.toml";

fn tmp(name: &str) -> std::path::PathBuf {
    common::fresh_dir(&format!("exit-rule-{name}"))
}

/// `CMD SC --plant rapier --controller adaptive --duration 25` and then `extra`: the run that
/// stops.
fn stopping<'a>(cmd: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    common::plant_args(cmd, SC, "rapier", "adaptive", "25", extra)
}

/// `skidlab ARGS --allow-stopped`: the arguments, exit code, stdout and stderr.
fn allow_stopped<'a>(args: &[&'a str]) -> (Vec<&'a str>, i32, String, String) {
    let allowed = [args, &["--allow-stopped"]].concat();
    let (code, out, err) = skidlab_out(&allowed);
    (allowed, code, out, err)
}

/// Asserts the rule on one command: exit 1 with a human stop line, then exit 0 with
/// `--allow-stopped` and the same line.
fn assert_rule(args: &[&str]) {
    let (code, out, err) = skidlab_out(args);
    assert_eq!(code, 1, "{args:?}\nstdout:\n{out}\nstderr:\n{err}");
    assert!(err.contains("stopped early"), "{args:?}: {err}");
    let line = err
        .lines()
        .find(|l| l.contains("rapier / adaptive stopped at "))
        .unwrap_or_else(|| panic!("{args:?}: no stop line in\n{err}"));
    // The reason, not the state: no struct dump, no `state X = ...`.
    assert!(line.contains('>'), "{args:?}: no reason in `{line}`");
    assert!(!line.contains("state"), "{args:?}: state dump in `{line}`");
    assert!(!err.contains("PlantTruth"), "{args:?}: {err}");
    let (allowed, code, out, err2) = allow_stopped(args);
    assert_eq!(code, 0, "{allowed:?}\nstdout:\n{out}\nstderr:\n{err2}");
    assert!(err2.contains("--allow-stopped"), "{err2}");
    assert!(
        err2.contains(line.trim()),
        "{allowed:?}: `{line}` not in\n{err2}"
    );
}

#[test]
fn run_report_and_validate_exit_1_when_a_run_stops_and_0_with_allow_stopped() {
    let d = tmp("run");
    let run_out = d.join("run").to_string_lossy().to_string();
    assert_rule(&stopping("run", &["--out", &run_out]));
    let m = std::fs::read_to_string(d.join("run/metrics.json")).expect("metrics.json written");
    // The full diagnostic stays in the JSON; the short reason is there too.
    assert!(m.contains("\"stop_reason\""), "{m}");
    assert!(m.contains("state"), "{m}");
    let rep = d.join("report").to_string_lossy().to_string();
    assert_rule(&stopping("report", &["--out", &rep]));
    assert!(d.join("report/plants_compare.png").is_file());
    assert_rule(&stopping("validate", &[]));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn compare_and_sweep_follow_the_same_rule() {
    let d = tmp("compare");
    let md = d.join("compare.md").to_string_lossy().to_string();
    // `compare` also runs μ beliefs ±20 %: each stopped run gets its line.
    assert_rule(&common::compare_args(
        "rapier",
        "adaptive",
        "25",
        &["--jobs", "1", "--out", &md],
    ));
    assert!(
        std::fs::read_to_string(&md)
            .expect("compare.md")
            .contains("diverged")
    );
    let sw = d.join("sweep").to_string_lossy().to_string();
    let args = [
        "sweep",
        SC,
        "--mu",
        "0.9:0.9:0.1",
        "--plant",
        "rapier",
        "--controller",
        "adaptive",
        "--duration",
        "25",
        "--jobs",
        "1",
        "--out",
        &sw,
    ];
    let (code, _, err) = skidlab_out(&args);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("case 0 (μ = 0.9"), "{err}");
    // When and why, from the row's stop_reason column.
    assert!(err.contains("stopped early at "), "{err}");
    let (h, rows) = skidlab::sweep::read_csv(&d.join("sweep/sweep.csv")).expect("sweep.csv");
    let reason = h
        .iter()
        .position(|c| c == "validated_stop_reason")
        .expect("validated_stop_reason column");
    let cell = &rows.values().next().expect("one row")[reason];
    assert!(
        cell.starts_with("at ") && err.contains(cell.as_str()),
        "{cell} / {err}"
    );
    assert!(
        d.join("sweep/validity.png").is_file(),
        "the map is drawn first"
    );
    // A resumed sweep reads the same from its rows: same rule, nothing run again.
    let (_, code, out, err) = allow_stopped(&args);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("already done"), "{out}");
    assert!(
        err.contains("case 0 (μ = 0.9") && err.contains(cell.as_str()),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `skidlab compare SCENARIO ARGS --out MD` run in `dir`: exit code and stderr.
fn compare_in(dir: &std::path::Path, args: &[&str], md: &std::path::Path) -> (Option<i32>, String) {
    let sc = root().join(SC);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .arg("compare")
        .arg(&sc)
        .args(args)
        .arg("--out")
        .arg(md)
        .current_dir(dir)
        .output()
        .expect("binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn project_file_defaults_work_from_another_directory() {
    let d = tmp("cwd");
    let md = d.join("compare.md");
    let (code, err) = compare_in(
        &d,
        &[
            "--terrains",
            "asphalt",
            "--plants",
            "reduced",
            "--controllers",
            "robust",
            "--duration",
            "1",
        ],
        &md,
    );
    assert_eq!(code, Some(0), "{err}");
    let s = std::fs::read_to_string(&md).expect("compare.md");
    assert!(s.contains("p3at.urdf") && s.contains("husky.urdf"), "{s}");
    // A robot that is not there names the flag.
    let (code, err) = compare_in(&d, &["--robots", "nope.urdf"], &md);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`--robots`") && err.contains("nope.urdf"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
