//! Issue 17, shaped ground: the vehicle is placed and settled on the surface under its start
//! pose (a step's top, a ramp's incline, a tilted height grid), at rest, with its loads summing
//! to the weight; and a grid that leaves the ground is refused.

mod common;

use common::*;
use skidlab_core::{GRAVITY_M_S2, Ground, HeightGrid, Plant, TerrainMap, WheelTorques};
use skidlab_physics::{PlanarPose, RapierOptions, RapierPlant};

/// The P3-AT at `pose` on `ground` (μ 0.8, f_r 0.015), or why it cannot be built.
fn build_on(ground: Ground, pose: PlanarPose) -> Result<RapierPlant, String> {
    let mut t: TerrainMap = uniform(0.8, 0.015);
    t.ground = ground;
    RapierPlant::from_urdf_path(robot("p3at"), t, pose, RapierOptions::default())
        .map_err(|e| e.to_string())
}

fn on(ground: Ground, pose: PlanarPose) -> RapierPlant {
    build_on(ground, pose).expect("plant builds")
}

/// Why a P3-AT at the origin on `ground` is refused.
fn refusal(ground: Ground) -> String {
    build_on(ground, PlanarPose::new(0.0, 0.0, 0.0)).expect_err("refused")
}

/// The CoM height above the surface under it, on the plane.
fn clearance_on_plane() -> f64 {
    let p = on(Ground::Plane, PlanarPose::new(0.0, 0.0, 0.0));
    let a = p.attitude();
    a.com_height_m - a.ground_height_m
}

fn weight_n(p: &RapierPlant) -> f64 {
    p.vehicle().params.m() * GRAVITY_M_S2
}

/// On top of a 5 cm step (started 1 m past its edge): the same clearance as on the plane, level,
/// at rest, the loads carrying the weight. Measured: clearance 3 µm from the plane's (bound
/// 0.1 mm), tilt 0, load sum 1.0007 m g (bound 1 %).
#[test]
fn settles_on_top_of_a_step() {
    let c0 = clearance_on_plane();
    let step = Ground::Step {
        height_m: 0.05,
        edge_m: [-1.0, 0.0],
        direction_rad: 0.0,
    };
    let mut p = on(step, PlanarPose::new(0.0, 0.0, 0.3));
    let a = p.attitude();
    assert_eq!(a.ground_height_m, 0.05);
    assert!(
        (a.com_height_m - a.ground_height_m - c0).abs() < 1e-4,
        "clearance {} vs {c0}",
        a.com_height_m - a.ground_height_m
    );
    assert!(a.tilt_rad.to_degrees() < 0.01, "tilt {}", a.tilt_rad);
    let loads: f64 = p.static_loads_measured().iter().sum();
    eprintln!(
        "step: clearance {:.6} m (plane {c0:.6} m), tilt {:.2e} deg, loads / m g {:.5}",
        a.com_height_m - a.ground_height_m,
        a.tilt_rad.to_degrees(),
        loads / weight_n(&p)
    );
    assert!((loads / weight_n(&p) - 1.0).abs() < 0.01, "loads {loads}");
    // At rest: half a second of zero torque moves it less than a millimetre.
    let t0 = p.truth();
    p.advance(&WheelTorques::default(), 0.5).expect("advance");
    let t1 = p.truth();
    assert!((t1.x_m - t0.x_m).hypot(t1.y_m - t0.y_m) < 1e-3);
}

/// On a 10° ramp (the whole vehicle on the incline, heading uphill): pitched by the ramp's angle.
/// The wheels are free in torque mode, so it rolls back; the attitude is read at t = 0.
/// Measured: pitch 9.997° (bound 0.2°), roll 0.05° (bound 0.1°; it rolls back a little while it
/// settles with friction).
#[test]
fn settles_on_a_ramp_pitched_by_its_angle() {
    let ramp = Ground::Ramp {
        angle_rad: 10f64.to_radians(),
        height_m: 1.0,
        edge_m: [-1.0, 0.0],
        direction_rad: 0.0,
    };
    let p = on(ramp, PlanarPose::new(0.0, 0.0, 0.0));
    let a = p.attitude();
    eprintln!(
        "ramp: pitch {:.4} deg, roll {:.2e} deg",
        a.pitch_rad.to_degrees(),
        a.roll_rad.to_degrees()
    );
    assert!(
        (a.pitch_rad.to_degrees() - 10.0).abs() < 0.2,
        "pitch {}",
        a.pitch_rad.to_degrees()
    );
    assert!(a.roll_rad.abs().to_degrees() < 0.1);
}

/// A height grid tilted 2° about x (rising along +y): the vehicle heading +x rolls by 2°, sits
/// at the grid's height with the plane's clearance (measured along the surface normal: cos 2°).
/// Measured: roll 2.003° (bound 0.05°), pitch 0.011° (bound 0.05°), vertical clearance 8 µm from
/// c0 / cos 2° (bound 0.1 mm).
#[test]
fn settles_on_a_tilted_grid() {
    let c0 = clearance_on_plane();
    let slope = 2f64.to_radians().tan();
    let (nx, ny, cell) = (41, 41, 0.1);
    let h: Vec<f64> = (0..nx * ny)
        .map(|k| 0.1 + slope * ((k / nx) as f64 * cell - 2.0))
        .collect();
    let grid = HeightGrid::new([-2.0, -2.0], cell, nx, ny, h).expect("grid");
    let g = Ground::Grid {
        grid,
        source: skidlab_core::GridSource::File {
            path: "test".into(),
        },
    };
    let p = on(g, PlanarPose::new(0.0, 0.0, 0.0));
    let a = p.attitude();
    eprintln!(
        "grid: roll {:.4} deg, pitch {:.2e} deg, vertical clearance {:.6} m (plane {c0:.6} m)",
        a.roll_rad.to_degrees(),
        a.pitch_rad.to_degrees(),
        a.com_height_m - a.ground_height_m
    );
    assert!(
        (a.roll_rad.to_degrees() - 2.0).abs() < 0.05,
        "roll {}",
        a.roll_rad.to_degrees()
    );
    assert!(a.pitch_rad.to_degrees().abs() < 0.05);
    // The CoM sits above the surface point under it by about c0 / cos 2° (vertical clearance).
    let dz = a.com_height_m - a.ground_height_m;
    assert!(
        (dz - c0 / 2f64.to_radians().cos()).abs() < 1e-4,
        "{dz} vs {c0}"
    );
}

/// A grid reaching beyond the physics ground is refused with a message, not a panic.
#[test]
fn a_grid_beyond_the_ground_is_refused() {
    let grid = HeightGrid::new([495.0, 0.0], 1.0, 10, 10, vec![0.0; 100]).expect("grid");
    let e = refusal(Ground::Grid {
        grid,
        source: skidlab_core::GridSource::File {
            path: "test".into(),
        },
    });
    assert!(e.contains("beyond the ground"), "{e}");
}

/// A ramp of angle 0 (its run would be infinite) is refused, not built.
#[test]
fn a_flat_ramp_is_refused() {
    let e = refusal(Ground::Ramp {
        angle_rad: 0.0,
        height_m: 0.2,
        edge_m: [1.0, 0.0],
        direction_rad: 0.0,
    });
    assert!(e.contains("ramp angle 0 rad"), "{e}");
}

/// Largest normal load of each wheel over its static load, and the largest friction force
/// [N], of the P3-AT driven straight along +x from the origin on `ground`: wheel speeds for
/// 1 m/s, ramped up over 0.5 s (so the start does not jolt the loads), then held, 2 s in all
/// (the vehicle ends near x = 1.75 m).
fn peaks_driving_straight(ground: Ground) -> (f64, f64) {
    let mut p = on(ground, PlanarPose::new(0.0, 0.0, 0.0));
    let statics = p.static_loads_measured();
    let r = p.vehicle().params.r();
    let (mut load, mut friction) = (0.0f64, 0.0f64);
    for k in 1..=2000 {
        let v = (k as f64 * 1e-3 / 0.5).min(1.0);
        p.set_wheel_speeds([v / r; 4]);
        p.advance(&WheelTorques::default(), 1e-3).expect("advance");
        for (c, s) in p.wheel_contacts().iter().zip(statics) {
            load = load.max(c.normal_load_n / s);
            let f = c.friction_world_n;
            friction = friction.max(f[0].hypot(f[1]));
        }
    }
    (load, friction)
}

/// Flat ground is flat across a grid's border: a 2 × 2 grid of zeros (0.1 m cells) at
/// (1.0, 0.15) m, whose skirt (x 0.9 to 1.2 m) the left wheels cross and the right wheels pass
/// beside, gives the plane's peak wheel loads and friction.
///
/// Measured (peak load / static load, over the four wheels; peak friction force): plane 1.3387,
/// 12.84 N (the ramp-up's pitch); the grid as one mesh out to the ground's edge 1.3378,
/// 12.85 N (−0.07 %, +0.09 %). With the plane as four cuboids around the mesh (before the fix):
/// 11.05, 84.1 N, a ball over one collider touching the next one's top edge at a normal tilted
/// 4-5° and stopped by it at each seam. The bound, 5 % above the plane's, is fifty times the
/// difference measured; the cuboids exceed it 6 to 8 times.
#[test]
fn a_flat_grid_drives_like_the_plane_across_its_border() {
    let grid = HeightGrid::new([1.0, 0.15], 0.1, 2, 2, vec![0.0; 4]).expect("grid");
    let g = Ground::Grid {
        grid,
        source: skidlab_core::GridSource::File {
            path: "test".into(),
        },
    };
    let (load0, f0) = peaks_driving_straight(Ground::Plane);
    let (load, f) = peaks_driving_straight(g);
    eprintln!(
        "peak load / static: plane {load0:.4}, flat grid {load:.4}; peak friction: plane {f0:.3} N, flat grid {f:.3} N"
    );
    assert!(
        load < 1.05 * load0,
        "peak load ratio {load} vs the plane's {load0}"
    );
    assert!(f < 1.05 * f0, "peak friction {f} N vs the plane's {f0} N");
}
