//! Warnings for values that can be simulated but no real robot has: wheel spin inertia above
//! m r², and radii of gyration far beyond a link's size (0.1 kg parts with 1 kg m²).

use urdf_rs::Geometry;

use crate::derive::Context;
use crate::frame::norm;
use crate::vehicle::WheelInfo;

/// A link's inertia below this fraction of m L² (the vehicle's mass and size) cannot matter
/// to its motion: its radius of gyration is not warned about.
const NEGLIGIBLE_INERTIA: f64 = 1e-4;

/// A radius of gyration above this multiple of the link's size draws a warning.
const GYRATION_FACTOR: f64 = 2.0;

/// Mass per footprint area above which a warning asks about grams [kg/m²]: a block of lead
/// 0.5 m high (11 340 kg/m³ × 0.5 m). Field robots carry 50–200 kg/m² (Husky 90, Pioneer
/// 3-AT 110), a car about 200, a main battle tank about 2500.
const MAX_FOOTPRINT_LOAD_KG_M2: f64 = 5670.0;

/// Principal moments a tensor may exceed the sum of the other two by (relative), before the
/// triangle-inequality warning: rounding in a file's printed digits.
const TRIANGLE_TOLERANCE: f64 = 1e-6;

/// Size of a link from its primitive collisions: the largest distance of a shape's far edge
/// from the link origin [m]; None when it has none.
fn link_size_m(link: &urdf_rs::Link) -> Option<f64> {
    let mut size: Option<f64> = None;
    for c in &link.collision {
        let reach = match &c.geometry {
            Geometry::Box { size } => 0.5 * norm(size.0),
            Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => {
                (radius * radius + 0.25 * length * length).sqrt()
            }
            Geometry::Sphere { radius } => *radius,
            Geometry::Mesh { .. } => continue,
        };
        let r = norm(c.origin.xyz.0) + reach;
        if r.is_finite() {
            size = Some(size.map_or(r, |s: f64| s.max(r)));
        }
    }
    size
}

/// Adds the plausibility warnings to the context.
pub(crate) fn check(cx: &mut Context<'_>, wheels: &[WheelInfo; 4], radius_m: f64, mass_kg: f64) {
    let mut out = Vec::new();
    // Vehicle size: the farthest wheel contact from the chassis origin, plus the radius.
    let vehicle_size = wheels
        .iter()
        .map(|w| norm([w.centre_in_base_m[0], w.centre_in_base_m[1], 0.0]))
        .fold(0.0, f64::max)
        + radius_m;
    for w in wheels {
        let p = &w.part;
        let spin = w.spin_inertia_kgm2();
        let ring = p.mass_kg * w.radius_m * w.radius_m;
        if spin > ring * (1.0 + 1e-9) {
            out.push((
                cx.pos_of_link(&w.link_name),
                format!(
                    "wheel link `{}`: spin inertia {spin:.5} kg m^2 is above m r^2 = {ring:.5} \
                     kg m^2 (all of its {} kg on the rim of radius {} m): no real wheel has it; \
                     it is simulated as written",
                    w.link_name,
                    skidlab_core::num::rounded(p.mass_kg, 6),
                    skidlab_core::num::rounded(w.radius_m, 4)
                ),
            ));
        }
    }
    let robot = cx.robot();
    let lumps = cx.link_lumps();
    for (l, link) in robot.links.iter().enumerate() {
        let Some(Some(lump)) = lumps.get(l) else {
            continue;
        };
        let i_max = (0..3).map(|k| lump.inertia[k][k]).fold(0.0, f64::max);
        let k = (i_max / lump.m).sqrt();
        let (size, from) = match link_size_m(link) {
            Some(s) => (s, "its collision"),
            None => (vehicle_size, "the vehicle's wheel footprint"),
        };
        // An inertia too small to matter to the vehicle is not worth a word (the AgileX LIMO's
        // 10 g IMU with 1e-7 kg m^2 on a 1 mm box drew one).
        let negligible = i_max < NEGLIGIBLE_INERTIA * mass_kg * vehicle_size * vehicle_size;
        if k > GYRATION_FACTOR * size && !negligible {
            out.push((
                cx.pos_of_link(&link.name),
                format!(
                    "link `{}`: {} kg with a moment of inertia of {} kg m^2 has a radius \
                     of gyration of {} m, far beyond its size ({size:.3} m, from {from}); \
                     the value is used as written",
                    link.name,
                    skidlab_core::num::rounded(lump.m, 6),
                    skidlab_core::num::rounded(i_max, 6),
                    // Three decimals, as ever; an absurd value (1e100 m) in e notation.
                    if k < 1e15 {
                        format!("{k:.3}")
                    } else {
                        skidlab_core::num::short(k)
                    }
                ),
            ));
        }
    }
    for (l, link) in robot.links.iter().enumerate() {
        let Some(Some(lump)) = lumps.get(l) else {
            continue;
        };
        let t = nalgebra::Matrix3::from_fn(|i, j| lump.inertia[i][j]);
        let mut p: Vec<f64> = t.symmetric_eigenvalues().iter().copied().collect();
        p.sort_by(f64::total_cmp);
        if let [a, b, c] = p[..]
            && c > (a + b) * (1.0 + TRIANGLE_TOLERANCE)
        {
            out.push((
                cx.pos_of_link(&link.name),
                format!(
                    "link `{}`: principal moments of inertia {}, {} and {} kg m^2 break the \
                     triangle inequality (the largest is more than the sum of the other two), \
                     which every rigid body keeps: no body has this tensor; it is used as \
                     written",
                    link.name,
                    skidlab_core::num::rounded(a, 6),
                    skidlab_core::num::rounded(b, 6),
                    skidlab_core::num::rounded(c, 6)
                ),
            ));
        }
    }
    let span = |k| crate::derive::contact_span_m(wheels, k);
    let width_m = wheels.iter().map(|w| w.width_m).fold(0.0, f64::max);
    let area_m2 = (span(0) + 2.0 * radius_m) * (span(1) + width_m);
    if area_m2 > 0.0 && mass_kg / area_m2 > MAX_FOOTPRINT_LOAD_KG_M2 {
        out.push((
            None,
            format!(
                "{} kg on a footprint of {} m^2 is {} kg per m^2, more than a block of lead \
                 0.5 m high: are the masses in grams? (URDF masses are kilograms); the values \
                 are used as written",
                skidlab_core::num::rounded(mass_kg, 6),
                skidlab_core::num::rounded(area_m2, 4),
                skidlab_core::num::rounded(mass_kg / area_m2, 4)
            ),
        ));
    }
    for (at, m) in out {
        cx.push_warning(at, m);
    }
}
