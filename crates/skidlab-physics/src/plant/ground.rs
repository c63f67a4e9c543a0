//! Shaped ground (issue 17): the fixed ground colliders of a ramp, a step or a height grid,
//! each with the plane's contact hook and read out like it. The plane itself keeps
//! `build::insert_ground`'s cuboid.
//!
//! - Ramp and step: a compound of cuboids (ball–cuboid contacts are analytic, also far from
//!   the origin in f32): the plane's cuboid, the step's block (or the ramp's inclined slab
//!   and its plateau block).
//! - Grid: one triangle mesh with rapier's internal-edge fix: the grid's cells (two triangles
//!   per cell, split as [`skidlab_core::HeightGrid::height_at`] does), a skirt one cell wide
//!   down to z = 0, and around it the plane z = 0 out to the ground's edge as rings of flat
//!   triangles, each ring twice as far from the skirt as the one before ([`ring_rects`]).
//!   One collider, so that nothing changes where a wheel leaves the grid: with the plane as
//!   four cuboids around the mesh, a wheel crossing from one collider to the next touched the
//!   next one's top edge at a normal tilted 4-5° and was kicked (probe, a flat grid
//!   left at 1 m/s: the validator's largest load deviation 12.5 against the plane's 0.315;
//!   one mesh: 0.315).

use rapier3d::prelude::*;
use skidlab_core::{Ground, HeightGrid, TerrainMap};
use skidlab_urdf::Vehicle;

use super::BuildError;
use crate::options::RapierOptions;

/// Thickness of a ramp's inclined slab [m] (its lower part is hidden in the plane's cuboid
/// and under the plateau).
const RAMP_SLAB_M: Real = 0.5;

/// Ratio of the distances of two successive flat rings of a grid's mesh from the skirt
/// ([`ring_rects`]). One ring of long thin triangles out to the ground's edge (ratio ∞) leaves
/// contact normals tilted by up to 6e-4 rad there (the f32 projection onto triangles hundreds
/// of metres long, inside the cone rapier's internal-edge fix lets through): the validator's
/// peak ‖f̂‖² was 14 times the plane's (probe, a 2 × 2 zero grid left at 1 m/s). Doubling keeps
/// the triangles near a wheel about as large as its distance from the grid: 0.99 times the
/// plane's; ratio 1.5 gave 1.15 times.
const RING_GROWTH: f64 = 2.0;

/// A ground collider of `shape`: the base material's μ (combined by multiplying), no
/// restitution, and the terrain contact hook (the plane's settings, for every ground shape).
pub(super) fn ground_collider(shape: ColliderBuilder, terrain: &TerrainMap) -> ColliderBuilder {
    shape
        .friction(terrain.base.mu as Real)
        .friction_combine_rule(CoefficientCombineRule::Multiply)
        .restitution(0.0)
        .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS)
}

/// A cuboid of half extents `h` turned by `yaw` about z, centred at world `c`, in the frame
/// of the ground body at z = −0.5.
fn block(h: [Real; 3], c: [Real; 3], rot: Rotation) -> (Pose, SharedShape) {
    (
        Pose::from_parts(Vector::new(c[0], c[1], c[2] + 0.5), rot),
        SharedShape::cuboid(h[0], h[1], h[2]),
    )
}

/// The point `d` [m] from a ramp's or a step's edge along its direction, at height `z`.
fn from_edge(edge_m: &[f64; 2], direction_rad: f64, d: f64, z: Real) -> [Real; 3] {
    let (s, c) = direction_rad.sin_cos();
    [(edge_m[0] + d * c) as Real, (edge_m[1] + d * s) as Real, z]
}

/// Inserts the ground collider of a shaped ground (not the plane): a compound for a ramp or a
/// step, a triangle mesh for a grid (one element, like the plane's).
pub(super) fn insert_shaped_ground(
    world: &mut PhysicsWorld,
    terrain: &TerrainMap,
    o: &RapierOptions,
) -> Result<Vec<ColliderHandle>, BuildError> {
    terrain
        .ground
        .check()
        .map_err(|e| BuildError::Option(format!("ground: {e}")))?;
    let half = o.ground_half_extent_m as Real;
    let plane = || block([half, half, 0.5], [0.0, 0.0, -0.5], Rotation::IDENTITY);
    let (shape, body_z) = match &terrain.ground {
        Ground::Plane => (ColliderBuilder::cuboid(half, half, 0.5), -0.5),
        Ground::Step {
            height_m,
            edge_m,
            direction_rad,
        } => {
            let h = *height_m as Real;
            let at = from_edge(edge_m, *direction_rad, half as f64, 0.5 * h);
            let rot = Rotation::from_rotation_z(*direction_rad as Real);
            let step = block([half, half, 0.5 * h], at, rot);
            (ColliderBuilder::compound(vec![plane(), step]), -0.5)
        }
        Ground::Ramp {
            angle_rad,
            height_m,
            edge_m,
            direction_rad,
        } => {
            let (sa, ca) = angle_rad.sin_cos();
            let h = *height_m;
            let run = h / angle_rad.tan();
            let yaw = Rotation::from_rotation_z(*direction_rad as Real);
            let t = RAMP_SLAB_M as f64;
            // The slab's top face runs from the edge (z = 0) to the plateau's edge (z = h).
            let d_c = 0.5 * run + 0.5 * t * sa;
            let z_c = 0.5 * h - 0.5 * t * ca;
            let slab = block(
                [(0.5 * h / sa) as Real, half, 0.5 * RAMP_SLAB_M],
                from_edge(edge_m, *direction_rad, d_c, z_c as Real),
                yaw * Rotation::from_rotation_y(-*angle_rad as Real),
            );
            let d_p = run + half as f64;
            let plateau = block(
                [half, half, (0.5 * h) as Real],
                from_edge(edge_m, *direction_rad, d_p, (0.5 * h) as Real),
                yaw,
            );
            (
                ColliderBuilder::compound(vec![plane(), slab, plateau]),
                -0.5,
            )
        }
        Ground::Grid { grid, .. } => return insert_grid_ground(world, terrain, grid, half),
    };
    let body = world
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, body_z)));
    Ok(vec![world.colliders.insert_with_parent(
        ground_collider(shape, terrain),
        body,
        &mut world.bodies,
    )])
}

/// A grid's ground: one triangle mesh ([`grid_mesh`]), the skirted grid and the plane z = 0
/// around it out to the ground's edge, with rapier's internal-edge fix across all of it. (The
/// plane as separate cuboids around the mesh kicked the wheels at every seam: a ball over one
/// collider touches the next one's top edge, at a normal tilted 4-5° (probe).)
fn insert_grid_ground(
    world: &mut PhysicsWorld,
    terrain: &TerrainMap,
    grid: &HeightGrid,
    half: Real,
) -> Result<Vec<ColliderHandle>, BuildError> {
    let mesh = grid_mesh(grid, half)?;
    let body = world.bodies.insert(RigidBodyBuilder::fixed());
    Ok(vec![world.colliders.insert_with_parent(
        ground_collider(mesh, terrain),
        body,
        &mut world.bodies,
    )])
}

/// The skirted grid's outer border [x0, y0, x1, y1] [m]: the grid grown by one cell.
fn skirt_rect(g: &HeightGrid) -> [f64; 4] {
    let [w, h] = g.size_m();
    let [x0, y0] = g.origin_m;
    let c = g.cell_m;
    [x0 - c, y0 - c, x0 + w + c, y0 + h + c]
}

/// The ground of a grid as one mesh: the skirted grid's triangles
/// ([`HeightGrid::skirted_node_m`]: the grid and a ring of nodes at z = 0 one cell outside it),
/// split as [`HeightGrid::height_at`] does, and rings of flat triangles at z = 0 from the
/// skirt's border out to the ground's edge ±`half` ([`ring_rects`]); all counter-clockwise
/// seen from above so every normal points up.
fn grid_mesh(g: &HeightGrid, half: Real) -> Result<ColliderBuilder, BuildError> {
    let [xa, ya, xb, yb] = skirt_rect(g);
    let f = half as f64 - 1.0;
    if xa <= -f || ya <= -f || xb >= f || yb >= f {
        return Err(BuildError::Option(format!(
            "the height grid and its one-cell skirt [{xa}, {xb}] × [{ya}, {yb}] m reach beyond the ground (±{f} m)"
        )));
    }
    let (sx, sy) = (g.nx + 2, g.ny + 2);
    let [x0, y0] = g.origin_m;
    let mut v: Vec<Vector> = Vec::with_capacity(sx * sy);
    for j in 0..sy {
        for i in 0..sx {
            v.push(Vector::new(
                (x0 + (i as f64 - 1.0) * g.cell_m) as Real,
                (y0 + (j as f64 - 1.0) * g.cell_m) as Real,
                g.skirted_node_m(i, j) as Real,
            ));
        }
    }
    let id = |i: usize, j: usize| (j * sx + i) as u32;
    let mut t: Vec<[u32; 3]> = Vec::with_capacity(2 * (sx - 1) * (sy - 1));
    for j in 0..sy - 1 {
        for i in 0..sx - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i, j + 1), id(i + 1, j + 1));
            t.push([a, b, c]);
            t.push([b, d, c]);
        }
    }
    // The skirt's border, counter-clockwise from its south-west corner: node (i, j) of it sits
    // at the fractions (i / (sx − 1), j / (sy − 1)) of the rectangle, and so does its copy on
    // every ring's rectangle.
    let border: Vec<(usize, usize)> = (0..sx - 1)
        .map(|i| (i, 0))
        .chain((0..sy - 1).map(|j| (sx - 1, j)))
        .chain((1..sx).rev().map(|i| (i, sy - 1)))
        .chain((1..sy).rev().map(|j| (0, j)))
        .collect();
    let n = border.len();
    let mut inner: Vec<u32> = border.iter().map(|&(i, j)| id(i, j)).collect();
    for [rx0, ry0, rx1, ry1] in ring_rects([xa, ya, xb, yb], half as f64, g.cell_m) {
        let outer: Vec<u32> = border
            .iter()
            .map(|&(i, j)| {
                let u = i as f64 / (sx - 1) as f64;
                let w = j as f64 / (sy - 1) as f64;
                v.push(Vector::new(
                    (rx0 + u * (rx1 - rx0)) as Real,
                    (ry0 + w * (ry1 - ry0)) as Real,
                    0.0,
                ));
                (v.len() - 1) as u32
            })
            .collect();
        for k in 0..n {
            let (a, b) = (inner[k], inner[(k + 1) % n]);
            let (c, d) = (outer[k], outer[(k + 1) % n]);
            // The trapezoid a, c, d, b (counter-clockwise), cut along its shorter diagonal.
            let len = |p: u32, q: u32| (v[p as usize] - v[q as usize]).length();
            if len(a, d) <= len(c, b) {
                t.push([a, c, d]);
                t.push([a, d, b]);
            } else {
                t.push([a, c, b]);
                t.push([c, d, b]);
            }
        }
        inner = outer;
    }
    ColliderBuilder::trimesh_with_flags(v, t, TriMeshFlags::FIX_INTERNAL_EDGES)
        .map_err(|e| BuildError::Option(format!("the height grid's triangle mesh: {e}")))
}

/// The rectangles [x0, y0, x1, y1] [m] of the flat rings around the skirt's border `r`, the
/// last one the ground's edge ±`half`: each is `r` moved towards the edge by a fraction of the
/// way, the first `cell_m` on the side nearest the edge, each next one [`RING_GROWTH`] times
/// as far (the triangles near the skirt are about a cell in size, growing with the distance
/// from it).
fn ring_rects(r: [f64; 4], half: f64, cell_m: f64) -> Vec<[f64; 4]> {
    let edge = [-half, -half, half, half];
    let reach = (0..4)
        .map(|k| (edge[k] - r[k]).abs())
        .fold(f64::INFINITY, f64::min);
    let mut out = Vec::new();
    let mut d = cell_m;
    while d < 0.75 * reach {
        let s = d / reach;
        out.push(std::array::from_fn(|k| r[k] + s * (edge[k] - r[k])));
        d *= RING_GROWTH;
    }
    out.push(edge);
    out
}

/// Surface heights within a wheel radius of each wheel centre (the centre and 16 points on
/// the circle), for the wheels of the vehicle at `at`.
fn heights_under_wheels(v: &Vehicle, at: &Pose, ground: &Ground) -> Vec<f64> {
    let mut out = Vec::with_capacity(4 * 17);
    for w in &v.wheels {
        let c = at.transform_point(Vector::new(
            w.centre_in_base_m[0] as Real,
            w.centre_in_base_m[1] as Real,
            w.centre_in_base_m[2] as Real,
        ));
        let r = w.radius_m;
        for k in 0..=16 {
            let (dx, dy) = if k == 16 {
                (0.0, 0.0)
            } else {
                let a = k as f64 * std::f64::consts::TAU / 16.0;
                (r * a.cos(), r * a.sin())
            };
            out.push(ground.height_at(c.x as f64 + dx, c.y as f64 + dy));
        }
    }
    out
}

/// How far to raise the vehicle placed for the plane so that it starts 1 mm above the highest
/// point of the surface within a wheel radius of a wheel centre. On a ramp or a step that is
/// nothing where the surface under every wheel is z = 0; a grid may lie below z = 0 (a DEM
/// with its mean removed), and the vehicle is lowered onto it rather than dropped.
pub(super) fn lift_m(v: &Vehicle, at: &Pose, ground: &Ground) -> f64 {
    if ground.is_plane() {
        return 0.0;
    }
    let top = heights_under_wheels(v, at, ground)
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    if top > 0.0 || matches!(ground, Ground::Grid { .. }) {
        top + 1e-3
    } else {
        0.0
    }
}

/// The vehicle placed on a local slope (a ramp, a tilted or rough grid under its start):
/// pitched and rolled to the plane fitted (least squares) through the surface heights under
/// its four wheel centres, its combined CoM kept over the pose's (x, y), and raised so that
/// the lowest point of every wheel (a cylinder about the tilted axle) is 1 mm above the
/// highest surface within a wheel radius of it. Placed level instead, it tipped onto the slope
/// while settling and started centimetres off its pose (probe: 3-5 cm on a 10° ramp).
pub(super) fn on_local_slope(v: &Vehicle, level: &Pose, yaw_rad: f64, ground: &Ground) -> Pose {
    // Surface height under each wheel centre, by body coordinates (u, w) of the centre.
    let pts: Vec<(f64, f64, f64)> = v
        .wheels
        .iter()
        .map(|wh| {
            let c = wh.centre_in_base_m;
            let p = level.transform_point(Vector::new(c[0] as Real, c[1] as Real, c[2] as Real));
            (c[0], c[1], ground.height_at(p.x as f64, p.y as f64))
        })
        .collect();
    let (a, b) = plane_slopes(&pts);
    let rot = Rotation::from_rotation_z(yaw_rad as Real)
        * Rotation::from_rotation_y(-(a.atan()) as Real)
        * Rotation::from_rotation_x(b.atan() as Real);
    let com = v.com_in_base_m;
    let com_w = rot * Vector::new(com[0] as Real, com[1] as Real, com[2] as Real);
    let centre = level.transform_point(Vector::new(com[0] as Real, com[1] as Real, com[2] as Real));
    let mut at = Pose::from_parts(
        Vector::new(centre.x - com_w.x, centre.y - com_w.y, 0.0),
        rot,
    );
    let axle = rot * Vector::new(0.0, 1.0, 0.0);
    let az = (axle.z as f64).abs().min(1.0);
    let heights = heights_under_wheels(v, &at, ground);
    let gap = v
        .wheels
        .iter()
        .zip(heights.chunks(17))
        .map(|(wh, h)| {
            let c = wh.centre_in_base_m;
            let cw = at.transform_point(Vector::new(c[0] as Real, c[1] as Real, c[2] as Real));
            let bottom = cw.z as f64 - wh.radius_m * (1.0 - az * az).sqrt() - 0.5 * wh.width_m * az;
            bottom - h.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        })
        .fold(f64::INFINITY, f64::min);
    at.translation.z += (1e-3 - gap) as Real;
    at
}

/// Slopes (∂h/∂u, ∂h/∂w) of the least-squares plane h = h0 + a u + b w through the points.
fn plane_slopes(pts: &[(f64, f64, f64)]) -> (f64, f64) {
    let n = pts.len() as f64;
    let mean = |f: &dyn Fn(&(f64, f64, f64)) -> f64| pts.iter().map(f).sum::<f64>() / n;
    let (mu, mw, mh) = (mean(&|p| p.0), mean(&|p| p.1), mean(&|p| p.2));
    let (mut suu, mut sww, mut suw, mut suh, mut swh) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (u, w, h) in pts {
        let (u, w, h) = (u - mu, w - mw, h - mh);
        suu += u * u;
        sww += w * w;
        suw += u * w;
        suh += u * h;
        swh += w * h;
    }
    let det = suu * sww - suw * suw;
    if det.abs() < 1e-12 {
        return (0.0, 0.0);
    }
    ((suh * sww - swh * suw) / det, (swh * suu - suh * suw) / det)
}

/// True if the surface is level (one height) within a wheel radius of every wheel centre:
/// then the vehicle settles as on the plane (frictionless first); on a local slope it would
/// slide, so it settles with friction.
pub(super) fn level_under_wheels(v: &Vehicle, at: &Pose, ground: &Ground) -> bool {
    if ground.is_plane() {
        return true;
    }
    let h = heights_under_wheels(v, at, ground);
    h.iter().all(|x| *x == h[0])
}
