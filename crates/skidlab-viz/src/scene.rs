//! Static geometry: ground, terrain regions, reference, vehicle parts.

use rerun::components::FillMode;
use rerun::{Boxes3D, Cylinders3D, LineStrips3D, Mesh3D, RecordingStream};
use skidlab_core::{Region, RegionShape, TerrainMap};
use skidlab_urdf::Vehicle;

use crate::VizError;
use crate::colors::{mu_color, rgba, run_color, with_alpha};
use crate::paths;
use crate::recorder::ChassisBox;
use crate::series::log_err;

/// Thickness of the ground slab [m] (its top is z = 0).
const GROUND_THICKNESS_M: f32 = 0.01;
/// Height of terrain patches above the ground so they draw on top of it [m].
const PATCH_Z_M: f32 = 0.002;

/// Axis-aligned bounds (x_min, x_max, y_min, y_max) of a set of points, grown by `margin`.
pub(crate) fn bounds(points: impl IntoIterator<Item = [f64; 2]>, margin: f64) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for [x, y] in points {
        if x.is_finite() && y.is_finite() {
            b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        }
    }
    if !b.iter().all(|v| v.is_finite()) {
        b = [0.0; 4];
    }
    [b[0] - margin, b[1] + margin, b[2] - margin, b[3] + margin]
}

/// Logs the ground, the terrain regions and the reference (all static).
pub(crate) fn log_world(
    rec: &RecordingStream,
    terrain: &TerrainMap,
    reference_xy_m: &[[f64; 2]],
) -> Result<(), VizError> {
    let region_pts = terrain.regions.iter().flat_map(|r| match &r.shape {
        RegionShape::Rect {
            x_min_m,
            x_max_m,
            y_min_m,
            y_max_m,
        } => vec![[*x_min_m, *y_min_m], [*x_max_m, *y_max_m]],
        RegionShape::Polygon { vertices_m } => vertices_m.clone(),
    });
    let b = bounds(
        reference_xy_m
            .iter()
            .copied()
            .chain(region_pts)
            .chain([[0.0, 0.0]]),
        1.5,
    );
    log_ground(rec, terrain, b)?;
    for (i, region) in terrain.regions.iter().enumerate() {
        log_region(rec, i, region)?;
    }
    // 5 mm above the ground under it, so that a ramp or a height grid does not hide it.
    let strip: Vec<[f32; 3]> = reference_xy_m
        .iter()
        .map(|p| {
            let z = terrain.ground.height_at(p[0], p[1]) + 0.005;
            [p[0] as f32, p[1] as f32, z as f32]
        })
        .collect();
    rec.log_static(
        paths::REFERENCE,
        &LineStrips3D::new([strip])
            .with_colors([rgba([200, 30, 200, 255])])
            .with_radii([rerun::Radius::new_ui_points(1.5)])
            .with_labels(["reference ζ*"]),
    )
    .map_err(|e| log_err(paths::REFERENCE, e))
}

/// Largest node spacing of the drawn ground mesh [m] (a curb stays a sharp edge to within it).
const GROUND_MESH_CELL_M: f64 = 0.05;
/// Largest number of nodes per side of the drawn ground mesh (its spacing grows beyond).
const GROUND_MESH_MAX_NODES: usize = 400;

/// Logs the ground over the bounds `b` (x_min, x_max, y_min, y_max): on the plane with no
/// friction raster a slab coloured by the base material's μ; on a shaped ground (ramp, step,
/// grid) or with a friction raster a triangle mesh of the surface's height, each node coloured
/// by the μ there (`TerrainMap::friction_at`: regions, raster, base).
fn log_ground(rec: &RecordingStream, terrain: &TerrainMap, b: [f64; 4]) -> Result<(), VizError> {
    if !terrain.ground.is_plane() || terrain.friction_raster.is_some() {
        return log_ground_mesh(rec, terrain, b);
    }
    let base = &terrain.base;
    rec.log_static(
        paths::GROUND,
        &Boxes3D::from_centers_and_sizes(
            [[
                (0.5 * (b[0] + b[1])) as f32,
                (0.5 * (b[2] + b[3])) as f32,
                -0.5 * GROUND_THICKNESS_M,
            ]],
            [[
                (b[1] - b[0]) as f32,
                (b[3] - b[2]) as f32,
                GROUND_THICKNESS_M,
            ]],
        )
        .with_colors([rgba(mu_color(base.mu))])
        .with_fill_mode(FillMode::Solid)
        .with_labels([format!("{} μ={:.2}", base.name, base.mu)]),
    )
    .map_err(|e| log_err(paths::GROUND, e))
}

/// The ground as a mesh of nodes over `b`: heights from the ground's shape, colours from μ.
fn log_ground_mesh(
    rec: &RecordingStream,
    terrain: &TerrainMap,
    b: [f64; 4],
) -> Result<(), VizError> {
    let span = (b[1] - b[0]).max(b[3] - b[2]);
    let cell = GROUND_MESH_CELL_M.max(span / (GROUND_MESH_MAX_NODES - 1) as f64);
    let nx = (((b[1] - b[0]) / cell).ceil() as usize + 1).clamp(2, GROUND_MESH_MAX_NODES);
    let ny = (((b[3] - b[2]) / cell).ceil() as usize + 1).clamp(2, GROUND_MESH_MAX_NODES);
    let mut pos = Vec::with_capacity(nx * ny);
    let mut colors = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        let y = b[2] + (b[3] - b[2]) * j as f64 / (ny - 1) as f64;
        for i in 0..nx {
            let x = b[0] + (b[1] - b[0]) * i as f64 / (nx - 1) as f64;
            // 1 mm below the surface, so that the contact points and the paths draw on top.
            pos.push([
                x as f32,
                y as f32,
                (terrain.ground.height_at(x, y) - 1e-3) as f32,
            ]);
            let shade = relief_shade(&terrain.ground, x, y, 0.5 * cell);
            colors.push(rgba(shaded(mu_color(terrain.friction_at(x, y).0), shade)));
        }
    }
    let mut tris = Vec::with_capacity(2 * (nx - 1) * (ny - 1));
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let k = (j * nx + i) as u32;
            let n = nx as u32;
            tris.push([k, k + 1, k + n + 1]);
            tris.push([k, k + n + 1, k + n]);
        }
    }
    rec.log_static(
        paths::GROUND,
        &Mesh3D::new(pos)
            .with_triangle_indices(tris)
            .with_vertex_colors(colors),
    )
    .map_err(|e| log_err(paths::GROUND, e))
}

/// Light for the relief of a ground mesh: from the south-west, 30° above the horizon.
const RELIEF_LIGHT: [f64; 3] = [-0.612, -0.612, 0.5];

/// Vertical exaggeration of the relief shading (a hillshade's z-factor): a rough ground's
/// slopes of a few degrees would change the brightness by a few per cent only.
const RELIEF_EXAGGERATION: f64 = 4.0;

/// Brightness of the ground at (x, y) under [`RELIEF_LIGHT`] relative to level ground (1 on
/// the level, less on a slope facing away, more facing the light; within [0.5, 1.4]), from
/// the surface normal by central differences over `h_m`, heights exaggerated by
/// [`RELIEF_EXAGGERATION`]: the μ colours alone show no relief.
fn relief_shade(ground: &skidlab_core::Ground, x: f64, y: f64, h_m: f64) -> f64 {
    let k = RELIEF_EXAGGERATION / (2.0 * h_m);
    let dzdx = k * (ground.height_at(x + h_m, y) - ground.height_at(x - h_m, y));
    let dzdy = k * (ground.height_at(x, y + h_m) - ground.height_at(x, y - h_m));
    let n = [-dzdx, -dzdy, 1.0];
    let norm = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
    let l = RELIEF_LIGHT;
    let lit = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / norm;
    let shade = lit / l[2];
    if shade.is_finite() {
        shade.clamp(0.5, 1.4)
    } else {
        1.0
    }
}

/// A colour with its RGB scaled by `shade` (alpha kept).
fn shaded(c: [u8; 4], shade: f64) -> [u8; 4] {
    let s = |v: u8| (f64::from(v) * shade).round().clamp(0.0, 255.0) as u8;
    [s(c[0]), s(c[1]), s(c[2]), c[3]]
}

/// Logs terrain region `i`: a patch just above the ground, coloured by its μ (a rectangle as
/// a box, a polygon as a triangulated mesh with an outline).
fn log_region(rec: &RecordingStream, i: usize, region: &Region) -> Result<(), VizError> {
    let path = format!("{}/{i}", paths::TERRAIN);
    let label = format!("{} μ={:.2}", region.material.name, region.material.mu);
    let color = rgba(mu_color(region.material.mu));
    match &region.shape {
        RegionShape::Rect {
            x_min_m,
            x_max_m,
            y_min_m,
            y_max_m,
        } => rec.log_static(
            path.as_str(),
            &Boxes3D::from_centers_and_sizes(
                [[
                    (0.5 * (x_min_m + x_max_m)) as f32,
                    (0.5 * (y_min_m + y_max_m)) as f32,
                    0.5 * PATCH_Z_M,
                ]],
                [[
                    (x_max_m - x_min_m) as f32,
                    (y_max_m - y_min_m) as f32,
                    PATCH_Z_M,
                ]],
            )
            .with_colors([color])
            .with_fill_mode(FillMode::Solid)
            .with_labels([label]),
        ),
        RegionShape::Polygon { vertices_m } => {
            let pos: Vec<[f32; 3]> = vertices_m
                .iter()
                .map(|v| [v[0] as f32, v[1] as f32, PATCH_Z_M])
                .collect();
            let tris = triangulate(vertices_m);
            rec.log_static(
                path.as_str(),
                &Mesh3D::new(pos.clone())
                    .with_triangle_indices(tris)
                    .with_albedo_factor(color),
            )
            .and_then(|()| {
                let mut outline = pos;
                if let Some(first) = outline.first().copied() {
                    outline.push(first);
                }
                rec.log_static(
                    format!("{path}/outline"),
                    &LineStrips3D::new([outline])
                        .with_colors([rgba([60, 60, 60, 255])])
                        .with_labels([label]),
                )
            })
        }
    }
    .map_err(|e| log_err(&path, e))
}

/// Logs the chassis box and the wheel cylinders of one run's vehicle (static, in the
/// `base_link` frame). Physics plants are drawn solid, analytic ones as wireframe ghosts.
pub(crate) fn log_vehicle(
    rec: &RecordingStream,
    plant: &str,
    controller: &str,
    vehicle: &Vehicle,
    chassis: &ChassisBox,
    ghost: bool,
) -> Result<(), VizError> {
    let root = paths::vehicle(plant, controller);
    let color = run_color(plant, controller);
    let (fill, alpha) = if ghost {
        (FillMode::MajorWireframe, 160)
    } else {
        (FillMode::Solid, 255)
    };
    let path = format!("{root}/chassis");
    rec.log_static(
        path.as_str(),
        &Boxes3D::from_centers_and_sizes(
            [chassis.center_in_base_m.map(|v| v as f32)],
            [chassis.size_m.map(|v| v as f32)],
        )
        .with_colors([rgba(with_alpha(color, alpha))])
        .with_fill_mode(fill)
        .with_labels([format!("{plant}/{controller}")]),
    )
    .map_err(|e| log_err(&path, e))?;

    let path = format!("{root}/wheels");
    // Cylinders are along +z by default: turn them by 90° about x so their axis is body y.
    let quarter = std::f32::consts::FRAC_1_SQRT_2;
    rec.log_static(
        path.as_str(),
        &Cylinders3D::from_lengths_and_radii(
            vehicle.wheels.iter().map(|w| w.width_m as f32),
            vehicle.wheels.iter().map(|w| w.radius_m as f32),
        )
        .with_centers(
            vehicle
                .wheels
                .iter()
                .map(|w| w.origin_in_base_m.map(|v| v as f32)),
        )
        .with_quaternions(
            vehicle
                .wheels
                .iter()
                .map(|_| rerun::Quaternion::from_xyzw([quarter, 0.0, 0.0, quarter])),
        )
        .with_colors([rgba(with_alpha([40, 40, 40, 255], alpha))])
        .with_fill_mode(if ghost {
            FillMode::MajorWireframe
        } else {
            FillMode::Solid
        }),
    )
    .map_err(|e| log_err(&path, e))
}

/// Ear-clipping triangulation of a simple polygon (either orientation). Returns vertex index
/// triples; degenerate input gives what it can.
pub(crate) fn triangulate(v: &[[f64; 2]]) -> Vec<[u32; 3]> {
    let n = v.len();
    if n < 3 {
        return Vec::new();
    }
    let area2: f64 = (0..n)
        .map(|i| {
            let [x0, y0] = v[i];
            let [x1, y1] = v[(i + 1) % n];
            x0 * y1 - x1 * y0
        })
        .sum();
    let orient = if area2 >= 0.0 { 1.0 } else { -1.0 };
    let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut idx: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * n {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for k in 0..m {
            let (ia, ib, ic) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (a, b, c) = (v[ia], v[ib], v[ic]);
            if orient * cross(a, b, c) <= 0.0 {
                continue;
            }
            let inside = idx.iter().any(|&j| {
                j != ia
                    && j != ib
                    && j != ic
                    && orient * cross(a, b, v[j]) >= 0.0
                    && orient * cross(b, c, v[j]) >= 0.0
                    && orient * cross(c, a, v[j]) >= 0.0
            });
            if !inside {
                out.push([ia as u32, ib as u32, ic as u32]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 {
        out.push([idx[0] as u32, idx[1] as u32, idx[2] as u32]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relief_shades_slopes_and_keeps_level_ground() {
        let ramp = |direction_rad: f64| skidlab_core::Ground::Ramp {
            angle_rad: 0.3,
            height_m: 1.0,
            edge_m: [0.0, 0.0],
            direction_rad,
        };
        let toward = std::f64::consts::FRAC_PI_4; // rising to the north-east: faces the light
        let away = toward + std::f64::consts::PI;
        let on_slope = |g: &skidlab_core::Ground, d: f64| {
            // A point half way up the ramp's incline.
            let s = 0.5 / 0.3f64.tan();
            relief_shade(g, s * d.cos(), s * d.sin(), 0.01)
        };
        assert_eq!(
            relief_shade(&skidlab_core::Ground::Plane, 3.0, -2.0, 0.01),
            1.0
        );
        // Level plateau far up the ramp.
        assert!((relief_shade(&ramp(toward), 50.0, 50.0, 0.01) - 1.0).abs() < 1e-12);
        let (lit, dark) = (on_slope(&ramp(toward), toward), on_slope(&ramp(away), away));
        assert!(lit > 1.0 && dark < 1.0, "lit {lit}, dark {dark}");
        assert_eq!(shaded([100, 200, 250, 7], 1.2), [120, 240, 255, 7]);
    }

    #[test]
    fn triangulates_a_concave_polygon() {
        // An L shape: 6 vertices, 4 triangles, total area 3.
        let l = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        let t = triangulate(&l);
        assert_eq!(t.len(), 4);
        let area: f64 = t
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) = (l[a as usize], l[b as usize], l[c as usize]);
                0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs()
            })
            .sum();
        assert!((area - 3.0).abs() < 1e-12);
    }

    #[test]
    fn bounds_grow_by_the_margin() {
        assert_eq!(
            bounds([[1.0, 2.0], [-1.0, 0.0]], 0.5),
            [-1.5, 1.5, -0.5, 2.5]
        );
        assert_eq!(bounds([], 1.0), [-1.0, 1.0, -1.0, 1.0]);
    }
}
