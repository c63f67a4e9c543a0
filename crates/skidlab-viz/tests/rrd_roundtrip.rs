//! Writes a recording as `--save` does, reads the .rrd back with rerun's own decoder, and checks
//! the entity paths and their numbers of time points, for an analytic plant and a physics-like
//! one (`rapier`, with the physics-only truth filled in).

#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test

use std::path::{Path, PathBuf};

use clap::Parser;
use skidlab_core::{
    ControlTrace, Material, PlantTruth, PoseSample, Region, RegionShape, TerrainMap, WheelTorques,
};
use skidlab_sim::{Observer, RunOutcome, SampleRecord};
use skidlab_viz::{RecordArgs, Recording, RerunRecorder, RunInfo, open_stream, paths};

fn p3at() -> skidlab_urdf::Vehicle {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/p3at.urdf");
    skidlab_urdf::load_vehicle(&path).unwrap().1
}

fn terrain() -> TerrainMap {
    let mut t = TerrainMap::uniform(Material::preset("asphalt").unwrap());
    t.regions.push(Region {
        shape: RegionShape::Rect {
            x_min_m: 0.5,
            x_max_m: 1.5,
            y_min_m: -1.0,
            y_max_m: 1.0,
        },
        material: Material::preset("ice").unwrap(),
    });
    t.regions.push(Region {
        shape: RegionShape::Polygon {
            vertices_m: vec![
                [-2.0, 0.0],
                [-1.0, 0.0],
                [-1.0, 1.0],
                [-1.5, 0.5],
                [-2.0, 1.0],
            ],
        },
        material: Material::preset("grass").unwrap(),
    });
    t
}

/// Drives a recorder through `n` samples of 1 ms of a vehicle turning on a 2 m circle.
fn drive(rec: &mut RerunRecorder, n: u64, physics: bool) {
    for k in 0..n {
        let t = k as f64 * 1e-3;
        let th = 0.2 * t;
        let truth = PlantTruth {
            t_s: t,
            x_m: 2.0 * th.sin(),
            y_m: 2.0 * (1.0 - th.cos()),
            theta_rad: th,
            vx_m_s: 0.4,
            vy_m_s: -0.02,
            omega_rad_s: 0.2,
            wheel_speed_rad_s: physics.then_some([3.0, 4.0, 3.1, 4.1]),
            normal_load_n: physics.then_some([30.0, 30.0, 34.0, 34.0]),
            friction_force_n: physics.then_some([[1.0, -2.0], [1.0, 2.0], [0.5, -1.0], [0.5, 1.0]]),
            contact_point_m: physics.then_some([
                [0.1, 0.2, 0.0],
                [0.1, -0.2, 0.0],
                [-0.1, 0.2, 0.0],
                [f64::NAN, f64::NAN, f64::NAN],
            ]),
        };
        let pose = PoseSample {
            k,
            t_s: t,
            x_m: truth.x_m,
            y_m: truth.y_m,
            theta_rad: th,
        };
        let trace = ControlTrace {
            zeta_ref_m: [2.0 * th.cos(), 2.0 * th.sin()],
            zeta_hat_m: [truth.x_m, truth.y_m],
            zeta_d1_hat_m_s: [0.4, 0.0],
            k_gain: [[-1.0, -2.4, -2.4], [-1.0, -2.4, -2.4]],
            ..ControlTrace::default()
        };
        let tau = WheelTorques::new(1.0, 1.5);
        let reference = skidlab_core::RefSample {
            p_m: trace.zeta_ref_m,
            ..Default::default()
        };
        let s = SampleRecord {
            k,
            t_s: t,
            truth: &truth,
            pose: &pose,
            reference: &reference,
            trace: &trace,
            tau: &tau,
            saturated: false,
            channels: &[],
        };
        rec.on_sample(&s);
    }
    rec.on_finish(&RunOutcome {
        samples: n,
        t_end_s: (n - 1) as f64 * 1e-3,
        error: None,
        stopped: None,
    });
    assert!(rec.error().is_none(), "{:?}", rec.error());
}

fn decode(path: &Path) -> skidlab_viz::inspect::RrdSummary {
    skidlab_viz::inspect::read_rrd(path).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("skidlab-viz-{name}-{}.rrd", std::process::id()))
}

#[test]
fn saved_recording_has_the_expected_entities() {
    let path = tmp("roundtrip");
    let vehicle = p3at();
    let terrain = terrain();
    let reference: Vec<[f64; 2]> = (0..=100)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 100.0;
            [2.0 * a.cos(), 2.0 * a.sin()]
        })
        .collect();
    {
        let args = Cli::try_parse_from(["x", "--save", path.to_str().unwrap()])
            .unwrap()
            .record;
        let recording = open_stream(&args, "skidlab-test").unwrap().unwrap();
        for (plant, physics) in [("planar", false), ("rapier", true)] {
            let mut rec = RerunRecorder::new(
                &recording,
                RunInfo {
                    plant,
                    controller: "adaptive",
                    vehicle: &vehicle,
                    d0_m: 0.06,
                    terrain: &terrain,
                    reference_xy_m: &reference,
                },
            )
            .unwrap();
            // 2 s at 1 ms, recorded every 20 ms: t = 0, 0.02, ..., 1.98 → 100 points.
            drive(&mut rec, 2000, physics);
            assert_eq!(rec.ticks(), 100);
            let mut v = rec.validation_logger();
            v.log_validation(1.0, "bounded_residual", 3.0, 2.0, false)
                .unwrap();
            v.log_validation(1.5, "bounded_residual", 1.0, 2.0, true)
                .unwrap();
        }
        recording.finish().unwrap();
    }
    let d = decode(&path);
    assert!(d.has_blueprint, "no blueprint in the recording");
    for p in [
        paths::GROUND,
        "/world/terrain/0",
        "/world/terrain/1",
        "/world/terrain/1/outline",
        paths::REFERENCE,
        "/world/planar/adaptive/vehicle/chassis",
        "/world/planar/adaptive/vehicle/wheels",
        "/world/rapier/adaptive/vehicle/chassis",
        "/world/rapier/adaptive/vehicle/wheels",
    ] {
        assert!(
            d.statics.contains(p),
            "static {p} missing; have {:?}",
            d.statics
        );
    }
    let count = |p: &str| d.times.get(p).map_or(0, |s| s.len());
    for plant in ["planar", "rapier"] {
        for e in ["vehicle", "point_d", "icr", "velocity"] {
            assert_eq!(
                count(&format!("/world/{plant}/adaptive/{e}")),
                100,
                "{plant} {e}"
            );
        }
        // Sent at each flush (every 5 s) with at least two points, and at the end.
        assert_eq!(count(&format!("/world/{plant}/adaptive/trail")), 1);
        for q in [
            paths::run_plot("tracking", "error", plant, "adaptive"),
            paths::run_plot("icr", "x_icr", plant, "adaptive"),
            paths::ICR_BOUNDS.to_string(),
            paths::run_group(plant, "adaptive", "torques"),
            paths::run_group(plant, "adaptive", "gains"),
            format!(
                "{}/velocity",
                paths::run_group(plant, "adaptive", "estimator")
            ),
            format!(
                "{}/position",
                paths::run_group(plant, "adaptive", "estimator")
            ),
        ] {
            assert_eq!(count(&q), 100, "{q}");
        }
        assert_eq!(
            count(&paths::validation(
                "bounded_residual",
                plant,
                "adaptive",
                "value"
            )),
            2
        );
    }
    // Physics-only quantities exist for rapier only.
    for q in [
        "/world/rapier/adaptive/contact/normal",
        "/world/rapier/adaptive/contact/friction",
        "/plots/slip/rapier/adaptive",
        "/plots/loads/rapier/adaptive",
        paths::STATIC_LOADS,
    ] {
        assert_eq!(count(q), 100, "{q}");
    }
    for q in [
        "/world/planar/adaptive/contact/normal",
        "/plots/slip/planar/adaptive",
        "/plots/loads/planar/adaptive",
    ] {
        assert_eq!(count(q), 0, "{q} should not exist");
        assert!(!d.statics.contains(q), "{q} should not exist");
    }
    // Two verdict changes per run: violated at 1.0 s, holds again at 1.5 s.
    assert_eq!(count(paths::VALIDATION_LOG), 2);
    if let Ok(keep) = std::env::var("SKIDLAB_VIZ_KEEP") {
        let _ = std::fs::copy(&path, keep);
    }
    let _ = std::fs::remove_file(&path);
}

#[derive(Debug, Parser)]
struct Cli {
    #[command(flatten)]
    record: RecordArgs,
}

#[test]
fn flags_follow_rerun_conventions_and_default_to_no_recording() {
    let none = Cli::try_parse_from(["x"]).unwrap().record;
    assert!(!none.is_enabled());
    assert!(open_stream(&none, "skidlab-test").unwrap().is_none());
    let c = Cli::try_parse_from(["x", "--connect"]).unwrap().record;
    assert_eq!(c.connect.as_deref(), Some(skidlab_viz::DEFAULT_CONNECT_URL));
    let c = Cli::try_parse_from(["x", "--connect", "rerun+http://127.0.0.1:9999/proxy"])
        .unwrap()
        .record;
    assert_eq!(
        c.connect.as_deref(),
        Some("rerun+http://127.0.0.1:9999/proxy")
    );
    assert!(Cli::try_parse_from(["x", "--spawn"]).unwrap().record.spawn);
    assert!(Cli::try_parse_from(["x", "--save", "a.rrd", "--spawn"]).is_err());
    assert!(Cli::try_parse_from(["x", "--save", "a.rrd", "--connect"]).is_err());
    let e = Cli::try_parse_from(["x", "--save", "a.rrd", "--record-every", "0.1"])
        .unwrap()
        .record;
    assert_eq!(e.record_every, Some(0.1));
    assert_eq!(e.unused_flags(), None);
    // Without a recording the flag does nothing, and says so (was: silently accepted).
    let r = Cli::try_parse_from(["x", "--record-every", "0.1"])
        .unwrap()
        .record;
    assert!(
        r.unused_flags()
            .is_some_and(|w| w.contains("does nothing without --save"))
    );
    assert_eq!(r.record_every_s(), 0.1);
    let d = Cli::try_parse_from(["x"]).unwrap().record;
    assert_eq!((d.unused_flags(), d.record_every_s()), (None, 0.02));
}

#[test]
fn unwritable_save_path_is_an_error() {
    let e = Recording::save(Path::new("/nonexistent-dir/x.rrd"), "skidlab-test");
    assert!(e.is_err());
}
