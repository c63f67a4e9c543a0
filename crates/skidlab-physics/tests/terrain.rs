//! Terrain regions: the friction of each wheel follows the material under its contact point.

mod common;

use common::*;
use skidlab_core::{GRAVITY_M_S2, Material, Plant, Region, RegionShape, TerrainMap, WheelTorques};
use skidlab_physics::{PlanarPose, RapierOptions, RapierPlant};

/// Equal torques asking for a traction of 0.2 m g: on asphalt (μ = 0.8) the wheels grip and
/// |F|/N stays near 0.2; on an ice strip (μ = 0.08) wider than the wheelbase every wheel spins
/// up and its friction saturates at μ_ice N. A wheel on ice never exceeds μ_ice, also while the
/// other axle is still on asphalt: the cone follows each wheel's own contact point.
#[test]
fn wheels_feel_an_ice_strip() {
    let asphalt = Material::preset("asphalt").expect("preset");
    let ice = Material::preset("ice").expect("preset");
    let (x0, x1) = (0.6, 1.6);
    let terrain = TerrainMap {
        base: asphalt.clone(),
        regions: vec![Region {
            shape: RegionShape::Rect {
                x_min_m: x0,
                x_max_m: x1,
                y_min_m: -5.0,
                y_max_m: 5.0,
            },
            material: ice.clone(),
        }],
        slope: skidlab_core::Slope::FLAT,
        ground: skidlab_core::Ground::Plane,
        friction_raster: None,
    };
    let mut p = RapierPlant::from_urdf_path(
        robot("p3at"),
        terrain,
        PlanarPose::new(0.0, 0.0, 0.0),
        RapierOptions::default(),
    )
    .expect("plant");
    let params = p.vehicle().params;
    let tau_side = 0.2 * params.m() * GRAVITY_M_S2 * params.r() / 2.0;
    let tau = WheelTorques::new(tau_side, tau_side);
    let mut on_ice = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut off_ice = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut slip_on = 0.0f64;
    let mut slip_off = 0.0f64;
    let mut x_end = 0.0;
    for k in 0..2500 {
        p.advance(&tau, 1e-3).expect("advance");
        let t = p.truth();
        x_end = t.x_m;
        if k < 100 || t.x_m > x1 + 0.5 {
            continue; // start-up transient; far past the strip
        }
        let n = t.normal_load_n.expect("loads");
        let f = t.friction_force_n.expect("friction");
        let c = t.contact_point_m.expect("points");
        let w = t.wheel_speed_rad_s.expect("spin");
        // Clear of the strip edges by 3 cm (the contact point moves ≤ 3 mm per step here).
        let inside = |x: f64| x > x0 + 0.03 && x < x1 - 0.03;
        let before = |x: f64| x < x0 - 0.03;
        let all_in = (0..4).all(|i| inside(c[i][0]));
        let all_before = (0..4).all(|i| before(c[i][0]));
        for i in 0..4 {
            let ratio = f[i][0].hypot(f[i][1]) / n[i];
            let slip = params.r() * w[i] - t.vx_m_s;
            if all_in {
                on_ice[i].push(ratio);
                slip_on = slip_on.max(slip);
            } else if all_before {
                off_ice[i].push(ratio);
                slip_off = slip_off.max(slip.abs());
            }
            if inside(c[i][0]) {
                // Measured max 0.0800: the Coulomb cone of that wheel is μ_ice N.
                assert!(ratio < ice.mu * 1.01, "wheel {i} on ice: |F|/N = {ratio}");
            }
        }
    }
    assert!(
        x_end > x1 + 0.3,
        "vehicle did not cross the strip: x = {x_end}"
    );
    println!(
        "max slip speed R w − v_x: before the strip {slip_off:.2e} m/s, on ice {slip_on:.3} m/s"
    );
    for i in 0..4 {
        let mean = |v: &Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
        let (a, b) = (mean(&off_ice[i]), mean(&on_ice[i]));
        println!(
            "wheel {i}: |F|/N before the strip {a:.4} ({} samples), on ice {b:.4} ({} samples)",
            off_ice[i].len(),
            on_ice[i].len()
        );
        assert!(on_ice[i].len() > 50 && off_ice[i].len() > 50);
        // Asphalt: the wheels grip; each carries ≈ its torque / R on the load shifted rearwards
        // by the acceleration: measured 0.200 front, 0.141 rear. Far inside the cone (0.8),
        // far above ice (0.08).
        assert!(a > 0.1 && a < 0.3, "wheel {i}: before the strip {a}");
        // Ice: sliding, saturated. Measured 0.0800.
        assert!((b / ice.mu - 1.0).abs() < 0.02, "wheel {i}: on ice {b}");
    }
    // Gripping on asphalt, spinning on ice.
    assert!(slip_off < 0.01 && slip_on > 0.1);
}
