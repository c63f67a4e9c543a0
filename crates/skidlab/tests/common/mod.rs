//! Helpers shared by the integration tests of the `skidlab` binary and library.
// Each test crate uses a part of this module.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "../../../skidlab-urdf/tests/common/real_dir.rs"]
mod real_dir;
#[path = "../../../skidlab-urdf/tests/common/xacro_here.rs"]
mod xacro_here;
// Not every test crate asks for them.
#[allow(unused_imports)]
pub use real_dir::real_dir;
#[allow(unused_imports)]
pub use xacro_here::xacro_available;

/// The workspace root (scenarios, robots and the bad-input corpus are found from it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the `skidlab` binary in the workspace root: exit code (−1 if killed), stdout, stderr.
pub fn skidlab_out(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// [`skidlab_out`] with stdout and stderr joined.
pub fn skidlab(args: &[&str]) -> (i32, String) {
    let (code, out, err) = skidlab_out(args);
    (code, format!("{out}{err}"))
}

/// `skidlab-{name}-{pid}` in the temp folder, removed if it was there (not created).
pub fn temp_path(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("skidlab-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// [`temp_path`], created empty.
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = temp_path(name);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The paper's circle scenario, from the workspace root.
pub const PAPER_CIRCLE: &str = "scenarios/paper-circle.toml";

/// `CMD SCENARIO --plant P --controller C --duration D` and then `extra`: the arguments of a
/// command that runs closed loops.
pub fn plant_args<'a>(
    cmd: &'a str,
    scenario: &'a str,
    plant: &'a str,
    controller: &'a str,
    duration_s: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    with_flags(
        &[cmd, scenario],
        &[
            ("--plant", plant),
            ("--controller", controller),
            ("--duration", duration_s),
        ],
        extra,
    )
}

/// `head`, then `FLAG VALUE` for each of `flags`, then `extra`.
pub fn with_flags<'a>(
    head: &[&'a str],
    flags: &[(&'a str, &'a str)],
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut a = head.to_vec();
    for &(flag, value) in flags {
        a.extend([flag, value]);
    }
    a.extend_from_slice(extra);
    a
}

/// `run scenarios/paper-circle.toml --plant P --controller C --duration D` and then `extra`:
/// the arguments of a run of the paper circle.
pub fn circle_args<'a>(
    plant: &'a str,
    controller: &'a str,
    duration_s: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    plant_args("run", PAPER_CIRCLE, plant, controller, duration_s, extra)
}

/// `compare scenarios/paper-circle.toml --robots robots/p3at.urdf --terrains asphalt --plants P
/// --controllers C --duration D` and then `extra`.
pub fn compare_args<'a>(
    plants: &'a str,
    controllers: &'a str,
    duration_s: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    with_flags(
        &["compare", PAPER_CIRCLE],
        &[
            ("--robots", "robots/p3at.urdf"),
            ("--terrains", "asphalt"),
            ("--plants", plants),
            ("--controllers", controllers),
            ("--duration", duration_s),
        ],
        extra,
    )
}

/// Writes `text` to `path` as an executable script (mode 755).
pub fn write_executable(path: &Path, text: &str) {
    std::fs::write(path, text).expect("script");
    let mut perm = std::fs::metadata(path).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(path, perm).expect("chmod");
}

/// `drive --robot robots/p3at.urdf --terrain asphalt` and then `extra`.
pub fn drive_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    robot_drive_args("robots/p3at.urdf", extra)
}

/// `drive --robot ROBOT --terrain asphalt` and then `extra`.
pub fn robot_drive_args<'a>(robot: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    [
        &["drive", "--robot", robot, "--terrain", "asphalt"][..],
        extra,
    ]
    .concat()
}

/// The example PD law on D (default gains) for a testbed's resolved run.
pub fn pd_for(tb: &skidlab::Testbed) -> skidlab_exec::PdOnD {
    let s = tb.spec();
    skidlab_exec::PdOnD::new(
        &s.vehicle.params,
        &s.nominal,
        s.d0_m,
        s.trajectory.clone(),
        s.sim.sample_period_s,
        skidlab_exec::PdGains::default(),
    )
}

/// A path as an argument.
pub fn arg(p: &Path) -> String {
    p.to_string_lossy().to_string()
}

/// Asserts that the JSON object `v` has every key of `keys` (`what` names it in the message).
pub fn assert_keys(v: &serde_json::Value, keys: &[&str], what: &str) {
    for k in keys {
        assert!(v.get(k).is_some(), "{what}: no key {k} in {v}");
    }
}

/// A JSON file, parsed.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("json")
}

/// `validate SCENARIO --duration D EXTRA...`, which must exit 0.
pub fn validate_with(scenario: &Path, duration_s: &str, extra: &[&str]) {
    let mut args = vec![
        "validate",
        scenario.to_str().expect("utf-8"),
        "--duration",
        duration_s,
    ];
    args.extend(extra);
    let (code, out) = skidlab(&args);
    assert_eq!(code, 0, "{out}");
}

/// `validate SCENARIO --duration D FLAG PATH`, which must exit 0.
pub fn validate_to(scenario: &Path, duration_s: &str, flag: &str, path: &Path) {
    validate_with(scenario, duration_s, &[flag, path.to_str().expect("utf-8")]);
}

/// `validate SCENARIO --duration D --json JSON`, which must exit 0: the report, read back (the
/// file is removed).
pub fn validate_json(scenario: &Path, duration_s: &str, json: &Path) -> serde_json::Value {
    validate_json_with(scenario, duration_s, &[], json)
}

/// [`validate_json`] with more flags (`--slope 10`, ...).
pub fn validate_json_with(
    scenario: &Path,
    duration_s: &str,
    extra: &[&str],
    json: &Path,
) -> serde_json::Value {
    let mut args = extra.to_vec();
    args.extend(["--json", json.to_str().expect("utf-8")]);
    validate_with(scenario, duration_s, &args);
    let v = read_json(json);
    let _ = std::fs::remove_file(json);
    v
}

/// `run` of the paper circle (plant P, controller C, duration D) with `--out DIR --save RRD`,
/// which must exit 0.
pub fn circle_out_save(plant: &str, controller: &str, duration_s: &str, dir: &Path, rrd: &Path) {
    let (d, r) = (arg(dir), arg(rrd));
    let extra = ["--out", &d, "--save", &r];
    let (code, out) = skidlab(&circle_args(plant, controller, duration_s, &extra));
    assert_eq!(code, 0, "{out}");
}

/// The assumption `name` of a validation report (its JSON object).
pub fn assumption<'a>(v: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    v["validation"]["assumptions"]
        .as_array()
        .expect("assumptions")
        .iter()
        .find(|a| a["name"] == name)
        .unwrap_or_else(|| panic!("{name} missing"))
}

/// The mean of the assumption `name` in a validation report.
pub fn mean_of(v: &serde_json::Value, name: &str) -> f64 {
    assumption(v, name)["mean"]
        .as_f64()
        .unwrap_or_else(|| panic!("{name}: no mean"))
}

/// A scenario's text with its robot `"../robots/p3at.urdf"` made absolute (for a copy in
/// the temp folder).
pub fn with_absolute_robot(text: &str) -> String {
    let robot = root().join("robots/p3at.urdf");
    text.replace(
        "\"../robots/p3at.urdf\"",
        &format!("{:?}", robot.display().to_string()),
    )
}

/// `scenarios/paper-circle.toml` with each `(from, to)` replaced (each must be found) and its
/// robot made absolute, written to `dir/name`; its path.
pub fn paper_circle_with(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join(PAPER_CIRCLE)).expect("paper-circle");
    for (from, to) in edits {
        assert!(text.contains(from), "`{from}` is not in paper-circle.toml");
        text = text.replace(from, to);
    }
    let p = dir.join(name);
    std::fs::write(&p, with_absolute_robot(&text)).expect("write the variant");
    p
}

/// A record taken from the rapier plant after an advance, with the torques held over it.
pub type RecordFn<S> =
    Box<dyn FnMut(&skidlab_physics::RapierPlant, &skidlab_core::WheelTorques) -> S + Send>;

/// The rapier plant with a record of what `record` reads from it after every advance: for
/// tests that need what `metrics.json` does not hold (attitude, wheel spins, chain torques).
pub struct RecordingPlant<S> {
    /// The plant.
    pub inner: skidlab_physics::RapierPlant,
    /// One record per advance.
    pub samples: Vec<S>,
    record: RecordFn<S>,
}

impl<S> RecordingPlant<S> {
    /// `inner`, recorded by `record` after every advance.
    pub fn new(
        inner: skidlab_physics::RapierPlant,
        record: impl FnMut(&skidlab_physics::RapierPlant, &skidlab_core::WheelTorques) -> S
        + Send
        + 'static,
    ) -> Self {
        Self {
            inner,
            samples: Vec::new(),
            record: Box::new(record),
        }
    }
}

impl<S: Send> skidlab_core::Plant for RecordingPlant<S> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn truth(&self) -> skidlab_core::PlantTruth {
        self.inner.truth()
    }
    fn advance(
        &mut self,
        tau: &skidlab_core::WheelTorques,
        dt_s: f64,
    ) -> Result<(), skidlab_core::PlantError> {
        let r = self.inner.advance(tau, dt_s);
        let s = (self.record)(&self.inner, tau);
        self.samples.push(s);
        r
    }
}
