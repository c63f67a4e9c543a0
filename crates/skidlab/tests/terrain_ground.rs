//! Issue 17, shaped ground (`[terrain.ground]`) and friction rasters (`[terrain.friction_map]`):
//! what each of the three ground scenarios shows on rapier, that each runs on every plant, that
//! a flat heightfield file gives the plane's metrics, and that a friction raster gives the
//! same run as the equivalent region. The thresholds come from the runs measured in
//! docs/terrain.md (the numbers are in the comments); each test prints what it measured.

use std::path::{Path, PathBuf};

use skidlab::runner::run_single;
use skidlab::{Overrides, RunSpec};
use skidlab_core::{ControllerChoice, ControllerKind, Plant, PlantKind, WheelTorques};
use skidlab_physics::{DriveMode, RapierPlant};

mod common;

use common::mean_of;

/// One control sample of a rapier run, as the probe saw it after the advance.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t_s: f64,
    x_m: f64,
    pitch_rad: f64,
    roll_rad: f64,
    tilt_rad: f64,
    ground_m: f64,
    com_z_m: f64,
    error_m: f64,
}

/// `robust` on rapier through the runner on a scenario of the project, with the probe as the
/// plant: the run, which must complete, the probe's samples and the CoM height at the start.
fn probe_run(scenario: &str) -> (skidlab::RunRecord, Vec<Sample>, f64) {
    let spec = &RunSpec::load(&common::root().join(scenario), &Overrides::default())
        .expect("scenario resolves");
    let inner = spec.make_rapier(DriveMode::Torque).expect("rapier plant");
    let z0 = inner.attitude().com_height_m;
    // The attitude and the tracking error after every advance (what metrics.json does not
    // hold: the pose stays planar).
    let (reference, d0_m) = (spec.trajectory.clone(), spec.d0_m);
    let mut probe = common::RecordingPlant::new(inner, move |p: &RapierPlant, _: &WheelTorques| {
        let t = p.truth();
        let a = p.attitude();
        let r = reference.eval(t.t_s).p_m;
        let (s, c) = t.theta_rad.sin_cos();
        let d = [t.x_m + d0_m * c, t.y_m + d0_m * s];
        Sample {
            t_s: t.t_s,
            x_m: t.x_m,
            pitch_rad: a.pitch_rad,
            roll_rad: a.roll_rad,
            tilt_rad: a.tilt_rad,
            ground_m: a.ground_height_m,
            com_z_m: a.com_height_m,
            error_m: (d[0] - r[0]).hypot(d[1] - r[1]),
        }
    });
    let ctl: ControllerChoice = ControllerKind::Robust.into();
    let rec = run_single(spec, PlantKind::Rapier, &mut probe, &ctl, &mut []).expect("run");
    assert!(rec.metrics.completed, "{:?}", rec.error);
    (rec, probe.samples, z0)
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("skidlab-ground-{}-{name}", std::process::id()))
}

/// `skidlab run SC --plant P --controller robust --duration D --out O` with O the temp folder
/// `tag`, which must exit 0: its metrics.json, read back (O is removed).
fn run_robust(scenario: &str, plant: &str, duration: &str, tag: &str) -> serde_json::Value {
    let out = tmp(tag);
    let m = run_robust_into(scenario, plant, duration, &out, &[]);
    let _ = std::fs::remove_dir_all(&out);
    m
}

/// [`run_robust`] into the folder `out` (kept), with `extra` flags.
fn run_robust_into(
    scenario: &str,
    plant: &str,
    duration: &str,
    out: &Path,
    extra: &[&str],
) -> serde_json::Value {
    let o = out.to_str().expect("utf-8");
    let flags = [extra, &["--out", o]].concat();
    let args = common::plant_args("run", scenario, plant, "robust", duration, &flags);
    let (code, text) = common::skidlab(&args);
    assert_eq!(code, 0, "{scenario}: {text}");
    common::read_json(&out.join("metrics.json"))
}

/// `skidlab run SC --plant all --controller robust`: exit 0 and three completed runs.
fn runs_on_all_plants(scenario: &str, duration: &str) -> serde_json::Value {
    let m = run_robust(
        scenario,
        "all",
        duration,
        &format!("all-{}", scenario.replace('/', "_")),
    );
    let runs = m["runs"].as_array().expect("runs");
    let plants: Vec<&str> = runs.iter().filter_map(|r| r["plant"].as_str()).collect();
    assert_eq!(plants, ["reduced", "planar", "rapier"], "{scenario}");
    for r in runs {
        assert_eq!(r["completed"], true, "{scenario}: {r}");
    }
    m
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// The ramp (10°, 0.2 m plateau, foot at x = 1 m): rapier's pitch follows the ramp while both
/// axles are on it, the vehicle ends on the plateau, and `robust` (which assumes level ground)
/// keeps tracking.
///
/// Measured (12 s, robust on rapier): mean pitch on the ramp 10.02°, peak 10.05°, |roll| below
/// 0.001°; CoM rise 0.2000 m; largest tracking error on the ramp 8.5 mm; final error 2.05 cm
/// (the flat plants, where the ramp does not exist: 0.69 cm), rms 1.31 cm. The bounds: the
/// pitch within 0.5° of the ramp (what a ramp of 9.5° or 10.5° would fail), the peak below
/// 10.5° (the kinks' roll-over adds 0.05°), the errors within a factor of about 2.
#[test]
fn ramp_climb_pitches_to_the_ramp_angle_and_robust_tracks() {
    let (rec, s, z0) = probe_run("scenarios/ramp-climb.toml");
    // Both axles on the incline: the CoM between the foot + l_r and the top − l_f (with 5 cm
    // for the wheels' roll-over at the kinks).
    let on_ramp: Vec<&Sample> = s
        .iter()
        .filter(|x| x.x_m > 1.0 + 0.14 + 0.05 && x.x_m < 2.134 - 0.12 - 0.05)
        .collect();
    assert!(on_ramp.len() > 500, "{} samples on the ramp", on_ramp.len());
    let mean_pitch = on_ramp.iter().map(|x| x.pitch_rad).sum::<f64>() / on_ramp.len() as f64;
    let peak_pitch = s.iter().map(|x| x.pitch_rad).fold(f64::MIN, f64::max);
    let peak_roll = s.iter().map(|x| x.roll_rad.abs()).fold(0.0, f64::max);
    let climb_err = on_ramp.iter().map(|x| x.error_m).fold(0.0, f64::max);
    let last = s.last().expect("samples");
    let rise = last.com_z_m - z0;
    eprintln!(
        "ramp: mean pitch on the ramp {:.3} deg, peak {:.3} deg, peak |roll| {:.4} deg, \
         peak error on the ramp {:.4} m, final error {:.4} m, rms {:.4} m, CoM rise {:.4} m, \
         ground under CoM at the end {:.3} m, x at the end {:.3} m",
        deg(mean_pitch),
        deg(peak_pitch),
        deg(peak_roll),
        climb_err,
        rec.metrics.final_error_m,
        rec.metrics.rms_error_m,
        rise,
        last.ground_m,
        last.x_m
    );
    assert!(
        (deg(mean_pitch) - 10.0).abs() < 0.5,
        "mean pitch {}",
        deg(mean_pitch)
    );
    assert!(deg(peak_pitch) < 10.5, "peak pitch {}", deg(peak_pitch));
    assert_eq!(last.ground_m, 0.2, "not on the plateau at the end");
    assert!((rise - 0.2).abs() < 0.01, "CoM rose {rise} m");
    assert!(climb_err < 0.02, "robust's error on the ramp {climb_err} m");
    let fin = rec.metrics.final_error_m;
    assert!(fin < 0.04, "final error {fin}");
    runs_on_all_plants("scenarios/ramp-climb.toml", "12");
}

/// The curb (3 cm, below the 0.11 m wheel radius, at x = 1 m): the vehicle climbs it, the tilt
/// peak is reported, and `robust` recovers its tracking after the impact. A 5 cm curb tips the
/// vehicle over backwards, and the stop says so.
///
/// Measured (10 s, robust on rapier): peak tilt 6.66° (pitch, nose up) at t = 2.96 s while the
/// front wheels climb; CoM rise 0.0300 m; largest tracking error 4.07 cm, which is the final
/// error of this reference and controller without the curb as well (the flat plants: 3.99 cm),
/// so a 3 cm curb costs `robust` next to nothing. The bounds: the tilt between 5° and 9° (the
/// geometry: asin(0.03 / 0.26) = 6.6° with both front wheels up and the rear down), the
/// errors within 1.5 times the measurement. The 5 cm curb stops at t = 4.28 s with pitch 60.2°.
#[test]
fn curb_crossing_climbs_a_step_lower_than_the_wheel_radius() {
    let (rec, s, z0) = probe_run("scenarios/curb-crossing.toml");
    let peak = s
        .iter()
        .copied()
        .max_by(|a, b| a.tilt_rad.total_cmp(&b.tilt_rad))
        .expect("samples");
    let peak_pitch = s.iter().map(|x| x.pitch_rad).fold(f64::MIN, f64::max);
    let min_pitch = s.iter().map(|x| x.pitch_rad).fold(f64::MAX, f64::min);
    let peak_err = s.iter().map(|x| x.error_m).fold(0.0, f64::max);
    let last = s.last().expect("samples");
    let rise = last.com_z_m - z0;
    eprintln!(
        "curb: peak tilt {:.3} deg at t = {:.3} s (x = {:.3} m), pitch in [{:.3}, {:.3}] deg, \
         peak error {:.4} m, final error {:.4} m, rms {:.4} m, CoM rise {:.4} m, x at the end {:.3} m",
        deg(peak.tilt_rad),
        peak.t_s,
        peak.x_m,
        deg(min_pitch),
        deg(peak_pitch),
        peak_err,
        rec.metrics.final_error_m,
        rec.metrics.rms_error_m,
        rise,
        last.x_m
    );
    assert_eq!(last.ground_m, 0.03, "not on top of the curb at the end");
    assert!((rise - 0.03).abs() < 0.005, "CoM rose {rise} m");
    assert!(
        deg(peak.tilt_rad) > 5.0 && deg(peak.tilt_rad) < 9.0,
        "peak tilt {}",
        deg(peak.tilt_rad)
    );
    assert!(peak_err < 0.06, "peak error {peak_err}");
    let fin = rec.metrics.final_error_m;
    assert!(fin < 0.06, "final error {fin}");
    runs_on_all_plants("scenarios/curb-crossing.toml", "10");
    // The 5 cm curb: a tip-over, named, with the pitch and the time.
    let high = variant(
        "scenarios/curb-crossing.toml",
        "[terrain.ground]\nkind = \"step\"\nheight_m = 0.05\nedge_m = [1.0, 0.0]\n",
        "curb5",
    );
    let (code, text) = common::skidlab(&[
        "run",
        high.to_str().expect("utf-8"),
        "--plant",
        "rapier",
        "--controller",
        "robust",
    ]);
    let _ = std::fs::remove_file(&high);
    eprintln!("curb 5 cm: {}", text.lines().last().unwrap_or_default());
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("tip-over at t = ") && text.contains("pitch 6"),
        "{text}"
    );
}

fn validate_json(scenario: &Path, tag: &str, duration: &str) -> serde_json::Value {
    common::validate_json(scenario, duration, &tmp(&format!("{tag}.json")))
}

/// A scenario's text with the robot's path made absolute and `[terrain.ground]` replaced by
/// `ground` (an empty string removes it), written to the temp folder.
fn variant(scenario: &str, ground: &str, tag: &str) -> PathBuf {
    let root = common::root();
    let text = std::fs::read_to_string(root.join(scenario)).expect("read");
    let mut text = common::with_absolute_robot(&text);
    if let Some(a) = text.find("[terrain.ground]") {
        let b = a + text[a..]
            .find("\n[sim]")
            .expect("[sim] after [terrain.ground]");
        text.replace_range(a..b, ground);
    } else {
        let a = text.find("[sim]").expect("[sim]");
        text.insert_str(a, &format!("{ground}\n"));
    }
    let p = tmp(&format!("{tag}.toml"));
    std::fs::write(&p, text).expect("write the variant");
    p
}

/// Rough grass (1 cm RMS, 3 m correlation): the flat planar model's 1 s prediction of rapier
/// is worse than on the level grass, and `robust` still tracks.
///
/// Measured (10 s, `validate`, robust on rapier): mean 1 s prediction error of the planar
/// model 4.2 cm on the rough grass against 1.5 cm on the level grass (2.8 times), 0.5 s:
/// 1.1 cm against 0.35 cm; robust's final error 5.4 cm (level 5.6 cm: at 10 s it is still
/// converging from the start on either ground). The bounds: at least twice the level error,
/// robust within 8 cm.
#[test]
fn rough_grass_spoils_the_flat_models_prediction() {
    let root = common::root();
    let rough = validate_json(
        &root.join("scenarios/rough-grass-circle.toml"),
        "rough",
        "10",
    );
    let level_path = variant("scenarios/rough-grass-circle.toml", "", "level");
    let level = validate_json(&level_path, "level", "10");
    let _ = std::fs::remove_file(&level_path);
    let e_rough = mean_of(&rough, "prediction_planar_1s");
    let e_level = mean_of(&level, "prediction_planar_1s");
    let e_rough_05 = mean_of(&rough, "prediction_planar_0.5s");
    let e_level_05 = mean_of(&level, "prediction_planar_0.5s");
    let fin = rough["run"]["final_error_m"].as_f64().expect("final error");
    let fin_level = level["run"]["final_error_m"].as_f64().expect("final error");
    eprintln!(
        "rough: planar 1 s prediction {e_rough:.4} m (level grass {e_level:.4} m), 0.5 s \
         {e_rough_05:.4} m (level {e_level_05:.4} m); robust final error {fin:.4} m (level {fin_level:.4} m)"
    );
    assert!(
        e_rough > 2.0 * e_level,
        "rough {e_rough} vs level {e_level}"
    );
    assert!(fin < 0.08, "robust ends {fin} m off on rough grass");
    runs_on_all_plants("scenarios/rough-grass-circle.toml", "5");
}

/// Writes a 16-bit grayscale PNG of `w` × `h` pixels, all `value`.
fn write_png(path: &Path, w: u32, h: u32, value: u16) {
    let f = std::fs::File::create(path).expect("create png");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    let mut wr = enc.write_header().expect("header");
    let data: Vec<u8> = (0..w * h).flat_map(|_| value.to_be_bytes()).collect();
    wr.write_image_data(&data).expect("data");
}

fn rapier_metrics(scenario: &Path, tag: &str) -> serde_json::Value {
    run_robust(scenario.to_str().expect("utf-8"), "rapier", "5", tag)["runs"][0].clone()
}

/// A flat 16-bit PNG heightfield (121 × 121 nodes of 0.1 m, all zero) under the circle of
/// `rough-grass-circle.toml` (level grass, the vehicle starting on the circle) gives the
/// plane's metrics to rounding.
///
/// Measured (5 s): relative differences 7e-7 (rms error), 2e-6 (final error), 3e-7 (control
/// energy), 1e-9 (largest torque): the triangle mesh's f32 contact points against the box's.
/// The bound, 1e-4, is rounding; a mesh without rapier's internal-edge fix differs by 5e-3 in
/// the errors and 6e-2 in the control energy.
#[test]
fn a_flat_png_heightfield_gives_the_planes_metrics() {
    let png_path = tmp("flat.png");
    write_png(&png_path, 121, 121, 0);
    let ground = format!(
        "[terrain.ground]\nkind = \"heightfield\"\nfile = {:?}\ncell_m = 0.1\nheight_scale_m = 0.5\n",
        png_path.display().to_string()
    );
    let with = variant("scenarios/rough-grass-circle.toml", &ground, "hf");
    let plane = variant("scenarios/rough-grass-circle.toml", "", "plane");
    let a = rapier_metrics(&with, "hf-out");
    let b = rapier_metrics(&plane, "plane-out");
    for p in [&png_path, &with, &plane] {
        let _ = std::fs::remove_file(p);
    }
    let mut worst = 0.0f64;
    for k in [
        "rms_error_m",
        "final_error_m",
        "control_energy",
        "max_abs_torque_nm",
    ] {
        let (x, y) = (
            a[k].as_f64().expect("number"),
            b[k].as_f64().expect("number"),
        );
        let rel = (x - y).abs() / y.abs().max(1e-12);
        eprintln!("heightfield vs plane: {k} {x} vs {y} (relative {rel:.2e})");
        worst = worst.max(rel);
    }
    assert_eq!(a["completed"], true);
    assert!(worst < 1e-4, "largest relative difference {worst}");
}

/// The ice strip of `scenarios/ice-patch-asphalt.toml` as a μ / f_r raster (CSV, 0.4 m cells
/// whose edges fall on the strip's) gives the same rapier run as the region.
#[test]
fn a_friction_raster_gives_the_same_run_as_the_region() {
    let mu = tmp("mu.csv");
    let fr = tmp("f_r.csv");
    // 5 columns from x = −1.0, 6 rows from y = 0.8; the first row is the north one (y 2.8–3.2).
    let rows_mu = [
        "0.8,0.8,0.8,0.8,0.8",
        "0.8,0.08,0.08,0.08,0.8",
        "0.8,0.08,0.08,0.08,0.8",
        "0.8,0.08,0.08,0.08,0.8",
        "0.8,0.08,0.08,0.08,0.8",
        "0.8,0.8,0.8,0.8,0.8",
    ];
    std::fs::write(&mu, rows_mu.join("\n")).expect("mu");
    std::fs::write(
        &fr,
        rows_mu
            .iter()
            .map(|r| r.replace("0.08", "0.01").replace("0.8", "0.015"))
            .collect::<Vec<_>>()
            .join("\n"),
    )
    .expect("f_r");
    let text = std::fs::read_to_string(common::root().join("scenarios/ice-patch-asphalt.toml"))
        .expect("read");
    let text = common::with_absolute_robot(&text);
    let a = text.find("[[terrain.regions]]").expect("region");
    let b = a + text[a..].find("\n[sim]").expect("[sim]");
    let raster = format!(
        "[terrain.friction_map]\nmu_file = {:?}\nf_r_file = {:?}\ncell_m = 0.4\norigin_m = [-1.0, 0.8]\n",
        mu.display().to_string(),
        fr.display().to_string()
    );
    let mut with_raster = text.clone();
    with_raster.replace_range(a..b, &raster);
    let p_region = tmp("region.toml");
    let p_raster = tmp("raster.toml");
    std::fs::write(&p_region, &text).expect("write");
    std::fs::write(&p_raster, &with_raster).expect("write");
    let out = |p: &Path, tag: &str| {
        let o = tmp(tag);
        let extra = ["--out", o.to_str().expect("utf-8")];
        let scenario = p.to_str().expect("utf-8");
        let args = common::plant_args("run", scenario, "rapier", "robust", "10", &extra);
        let (code, t) = common::skidlab(&args);
        assert_eq!(code, 0, "{t}");
        let m = std::fs::read_to_string(o.join("metrics.json")).expect("metrics");
        let ts = std::fs::read_to_string(o.join("timeseries.csv")).expect("timeseries");
        let _ = std::fs::remove_dir_all(&o);
        (m, ts)
    };
    let (m_region, ts_region) = out(&p_region, "region-out");
    let (m_raster, ts_raster) = out(&p_raster, "raster-out");
    for p in [&mu, &fr, &p_region, &p_raster] {
        let _ = std::fs::remove_file(p);
    }
    // metrics.json names the scenario file; the runs must agree.
    let runs = |m: &str| -> serde_json::Value {
        serde_json::from_str::<serde_json::Value>(m).expect("json")["runs"].clone()
    };
    assert_eq!(runs(&m_region), runs(&m_raster));
    assert_eq!(ts_region, ts_raster);
}

/// A verdict needs at least `MIN_SAMPLES_FOR_VERDICT` samples: on the curb crossing (a
/// straight line) the vehicle turns fast enough for an x_ICR only at an instant of the curb,
/// and that one sample is reported with its statistics but `not-evaluated`, not `holds`.
#[test]
fn an_instant_of_turning_gives_no_icr_verdict() {
    let json = common::temp_path("curb-validate.json");
    let v = common::validate_json_with(
        &common::root().join("scenarios/curb-crossing.toml"),
        "10",
        &[],
        &json,
    );
    let a = v["validation"]["assumptions"]
        .as_array()
        .expect("assumptions")
        .iter()
        .find(|a| a["name"] == "icr_admissible")
        .expect("icr_admissible")
        .clone();
    let n = a["samples"].as_u64().expect("samples") as usize;
    // Measured: 1 sample at the curb.
    assert!(
        n > 0 && n < skidlab_validate::MIN_SAMPLES_FOR_VERDICT,
        "{a}"
    );
    assert_eq!(a["verdict"], "not-evaluated", "{a}");
}

/// The first rapier row of a run's `timeseries.csv`: (x, y, v_x, v_y).
fn first_rapier_row(out: &Path) -> [f64; 4] {
    let text = std::fs::read_to_string(out.join("timeseries.csv")).expect("timeseries.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
    let row: Vec<&str> = lines
        .find(|l| l.split(',').nth(1) == Some("rapier"))
        .expect("a rapier row")
        .split(',')
        .collect();
    ["x_m", "y_m", "vx_m_s", "vy_m_s"].map(|n| row[col(n)].parse().expect("number"))
}

/// A vehicle that starts on the ramp itself (its foot behind the start) starts at rest where
/// it was put, as on `[terrain.slope]`: the wheels are held while it settles and it is placed
/// on the local slope. Probe (2026-12-23): it rolled free for the 0.3 s of settling and began
/// 6.2 cm downhill at 0.43 m/s (a ramp across the path: 3 cm sideways, tipping onto it).
///
/// Measured after the fix (this test): 0.05 mm and 0.3 mm/s along the ramp, 1.0 mm and
/// 0.2 mm/s across it (what the 1 mm drop onto the surface leaves); `[terrain.slope]` gives
/// 1e-6 m. The bound, 5 mm and 5 mm/s, is a tenth of what the free roll gave.
#[test]
fn a_vehicle_put_on_a_ramp_starts_at_rest_where_it_was_put() {
    for (tag, direction) in [("along", 0.0), ("across", 90.0)] {
        let ground = format!(
            "[terrain.ground]\nkind = \"ramp\"\nangle_deg = 10.0\nheight_m = 0.5\nedge_m = [-1.0, -1.0]\ndirection_deg = {direction}\n"
        );
        let sc = variant(
            "scenarios/ramp-climb.toml",
            &ground,
            &format!("start-{tag}"),
        );
        let out = tmp(&format!("start-{tag}-out"));
        run_robust_into(sc.to_str().expect("utf-8"), "rapier", "1", &out, &[]);
        let [x, y, vx, vy] = first_rapier_row(&out);
        eprintln!("{tag}: start x {x} y {y} v ({vx}, {vy})");
        // The lane change starts at (0.06, 0) with the CoM at the initial pose (0, 0).
        assert!(x.abs() < 5e-3 && y.abs() < 5e-3, "{tag}: ({x}, {y})");
        assert!(vx.abs() < 5e-3 && vy.abs() < 5e-3, "{tag}: ({vx}, {vy})");
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_file(&sc);
    }
}

/// A vehicle that cannot settle on its ground (a grid with a node of -9990 × 0.05, a 500 m
/// pit under its start, as a GIS nodata value would dig were it not refused) is that run's result, not the command's end: it is in
/// metrics.json with `completed: false`, no measured error and the settling diagnostic, the
/// other plants' runs are kept, a sweep writes its rows, and the exit is 1 (the runtime rule).
/// Probe: the rapier run was missing from metrics.json (an older file stayed in place),
/// `validate --json` wrote nothing and a sweep stopped with only its header.
#[test]
fn a_vehicle_that_does_not_settle_is_a_recorded_run() {
    let dir = tmp("unsettled");
    std::fs::create_dir_all(&dir).expect("dir");
    let csv = dir.join("pit.csv");
    let mut rows = Vec::new();
    for j in 0..9 {
        let row: Vec<&str> = (0..9)
            .map(|i| if (i, j) == (4, 4) { "-9990" } else { "0" })
            .collect();
        rows.push(row.join(","));
    }
    std::fs::write(&csv, rows.join("\n") + "\n").expect("csv");
    let ground = format!(
        "[terrain.ground]\nkind = \"heightfield\"\nfile = {:?}\ncell_m = 0.1\nheight_scale_m = 0.05\n",
        csv.display().to_string()
    );
    let sc = variant("scenarios/paper-circle.toml", &ground, "unsettled");
    let sc_s = sc.to_str().expect("utf-8");
    let out = dir.join("out");
    let args = common::plant_args(
        "run",
        sc_s,
        "all",
        "robust",
        "2",
        &["--out", out.to_str().expect("utf-8")],
    );
    let (code, text) = common::skidlab(&args);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("did not settle on its ground before t = 0"),
        "{text}"
    );
    let m = common::read_json(&out.join("metrics.json"));
    let runs = m["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 3, "{m}");
    let r = &runs[2];
    assert_eq!(r["plant"], "rapier");
    assert_eq!(r["completed"], false);
    assert!(
        r["rms_error_m"].is_null() && r["settling_time_s"].is_null(),
        "{r}"
    );
    assert!(
        r["error"]
            .as_str()
            .is_some_and(|e| e.contains("initial_pose")),
        "{r}"
    );
    assert_eq!(runs[0]["completed"], true);
    let sweep = dir.join("sweep");
    let (code, text) = common::skidlab(&[
        "sweep",
        sc_s,
        "--mu",
        "0.5:0.8:0.3",
        "--duration",
        "1",
        "--jobs",
        "1",
        "--controller",
        "robust",
        "--allow-stopped",
        "--out",
        sweep.to_str().expect("utf-8"),
    ]);
    assert_eq!(code, 0, "{text}");
    let rows = std::fs::read_to_string(sweep.join("sweep.csv")).expect("sweep.csv");
    assert_eq!(rows.lines().count(), 3, "{rows}");
    assert!(
        rows.lines().skip(1).all(|l| l.contains(",false,")),
        "{rows}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&sc);
}

/// `[terrain.ground] kind = "plane"` refuses a key it does not have, as every other kind
/// does (probe: `angle_deg = 5` under it was ignored without a word).
#[test]
fn a_key_under_a_plane_ground_is_refused() {
    let sc = variant(
        "scenarios/paper-circle.toml",
        "[terrain.ground]\nkind = \"plane\"\nangle_deg = 5.0\n",
        "plane-key",
    );
    let (code, text) = common::skidlab(&["check", sc.to_str().expect("utf-8")]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("angle_deg"), "{text}");
    let _ = std::fs::remove_file(&sc);
}

/// μ = 0 (a frictionless slide test) runs with `robust`, whose traction limit needs a μ
/// belief above 0 (probe: refused with "setting torque_limit_nm = 0 is out of range", a
/// setting the user never wrote).
#[test]
fn robust_runs_on_frictionless_ground() {
    let out = tmp("mu0");
    let m = run_robust_into(
        "scenarios/paper-circle.toml",
        "planar",
        "1",
        &out,
        &["--mu", "0"],
    );
    assert_eq!(m["runs"][0]["completed"], true, "{m}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A heightfield whose border stands far from the ground around it (absolute elevations, as a
/// DEM gives them) is warned about, with the offset that puts it around z = 0; one near z = 0
/// is not. Probe: a flat grid raised 100 m passed `check` silently and changed the run.
#[test]
fn a_heightfield_far_from_z0_is_warned_with_the_offset_that_fixes_it() {
    let dir = tmp("far-border");
    std::fs::create_dir_all(&dir).expect("dir");
    let csv = dir.join("flat.csv");
    std::fs::write(&csv, "0,0,0\n0,0,0\n0,0,0\n").expect("csv");
    for (offset, warned) in [(100.0, true), (0.2, false)] {
        let ground = format!(
            "[terrain.ground]\nkind = \"heightfield\"\nfile = {:?}\ncell_m = 0.5\nheight_offset_m = {offset}\norigin_m = [10.0, 10.0]\n",
            csv.display().to_string()
        );
        let sc = variant(
            "scenarios/paper-circle.toml",
            &ground,
            &format!("far-{offset}"),
        );
        let (code, text) = common::skidlab(&["check", sc.to_str().expect("utf-8")]);
        assert_eq!(code, 0, "{text}");
        assert_eq!(
            text.contains("border averages") && text.contains("`height_offset_m = 0`"),
            warned,
            "offset {offset}: {text}"
        );
        let _ = std::fs::remove_file(&sc);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A DEM as GIS tools write it (GDAL 3.10.3, `tests/fixtures/dem/make.py`): the same 40 × 30
/// grid of 0.5 m cells (heights 0 to 0.97 m, 2 % and 4 % slopes) as a float32 GeoTIFF in LZW
/// with the floating-point predictor and tiles, as one in Deflate strips, and as GDAL's ESRI
/// ASCII grid, each with its cell size from the file (no `cell_m`), gives the same rapier run
/// to the byte; and a `cell_m` that agrees with the file's changes nothing.
#[test]
fn a_geotiff_and_an_esri_grid_of_one_dem_give_one_run() {
    let dem = common::root().join("crates/skidlab/tests/fixtures/dem");
    let run = |file: &str, cell: &str, tag: &str| {
        let ground = format!(
            "[terrain.ground]\nkind = \"heightfield\"\nfile = {:?}\n{cell}",
            dem.join(file).display().to_string()
        );
        let sc = variant("scenarios/rough-grass-circle.toml", &ground, tag);
        let o = tmp(&format!("{tag}-out"));
        let extra = ["--out", o.to_str().expect("utf-8")];
        let args = common::plant_args(
            "run",
            sc.to_str().expect("utf-8"),
            "rapier",
            "robust",
            "5",
            &extra,
        );
        let (code, t) = common::skidlab(&args);
        assert_eq!(code, 0, "{file}: {t}");
        let m: serde_json::Value = common::read_json(&o.join("metrics.json"));
        let ts = std::fs::read_to_string(o.join("timeseries.csv")).expect("timeseries");
        let _ = std::fs::remove_dir_all(&o);
        let _ = std::fs::remove_file(&sc);
        assert_eq!(m["runs"][0]["completed"], true, "{file}: {m}");
        (m["runs"].clone(), ts)
    };
    let tiled = run("dem_f32_lzw_tiled.tif", "", "dem-tiled");
    assert_eq!(run("dem_f32_deflate_strips.tif", "", "dem-strips"), tiled);
    assert_eq!(run("dem.asc", "", "dem-asc"), tiled);
    assert_eq!(run("dem.asc", "cell_m = 0.5\n", "dem-asc-cell"), tiled);
}

/// `scenarios/dem-hillside.toml` (a GDAL GeoTIFF, the cell from its pixel scale) runs on every
/// plant up to the hill; over it, robust on rapier stops on the unloaded front-right wheel's
/// spin-up, as the scenario's header says.
///
/// Measured (20 s): planar rms error 0.0117 m (reduced 0.0116); rapier stops at 13.958 s with `wheel rim speed
/// 100.01 m/s > 100 m/s (FR wheel spun up ...)`. The bounds: the planar rms within 2 cm, the
/// rapier stop between 12 and 16 s and named a rim-speed stop. A change that keeps the wheel
/// on the ground or its speed bounded (side coupling, a motor model) makes this test fail, and
/// the scenario's header and this test are then to be rewritten with the new measurement.
#[test]
fn the_dem_hillside_scenario_runs_up_to_the_hill_and_stops_on_it() {
    runs_on_all_plants("scenarios/dem-hillside.toml", "5");
    let out = tmp("hill-20");
    let o = out.to_str().expect("utf-8");
    let args = common::plant_args(
        "run",
        "scenarios/dem-hillside.toml",
        "all",
        "robust",
        "20",
        &["--out", o],
    );
    let (code, text) = common::skidlab(&args);
    let m = common::read_json(&out.join("metrics.json"));
    let _ = std::fs::remove_dir_all(&out);
    assert_eq!(code, 1, "a run stopped early: {text}");
    let runs = m["runs"].as_array().expect("runs");
    let run = |plant: &str| {
        runs.iter()
            .find(|r| r["plant"] == plant)
            .unwrap_or_else(|| panic!("no {plant} run: {m}"))
    };
    let planar = run("planar");
    assert_eq!(planar["completed"], true, "{planar}");
    let rms = planar["rms_error_m"].as_f64().expect("rms");
    assert!(rms < 0.02, "planar rms {rms}");
    let rapier = run("rapier");
    assert_eq!(rapier["completed"], false, "{rapier}");
    let error = rapier["error"].as_str().unwrap_or_default();
    assert!(error.contains("wheel rim speed"), "{error}");
    let t = rapier["t_end_s"].as_f64().unwrap_or(f64::NAN);
    assert!((12.0..16.0).contains(&t), "stopped at {t} s: {error}");
}

/// Heights in feet (a compound CRS's NAVD88 ftUS, GDAL-written) are said, unless
/// `height_scale_m = 0.3048` converts them (the recheck of 2026-12-24: the warning stayed after
/// the fix it names was applied).
#[test]
fn heights_in_feet_are_said_until_the_scale_converts_them() {
    let file =
        common::root().join("crates/skidlab/tests/fixtures/dem/probe/compound_vert_ftus.tif");
    let check = |scale: &str, tag: &str| {
        let ground = format!(
            "[terrain.ground]\nkind = \"heightfield\"\nfile = {:?}\n{scale}",
            file.display().to_string()
        );
        let sc = variant("scenarios/rough-grass-circle.toml", &ground, tag);
        let (code, text) = common::skidlab(&["check", sc.to_str().expect("utf-8")]);
        let _ = std::fs::remove_file(&sc);
        assert_eq!(code, 0, "{text}");
        text
    };
    let plain = check("", "feet-plain");
    assert!(
        plain.contains("its heights are in feet (vertical CRS EPSG:6360)"),
        "{plain}"
    );
    let converted = check("height_scale_m = 0.3048\n", "feet-converted");
    assert!(!converted.contains("heights are in feet"), "{converted}");
}
