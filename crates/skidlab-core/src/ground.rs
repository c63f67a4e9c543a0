//! Ground geometry and friction rasters (issue 17): what `[terrain.ground]` and
//! `[terrain.friction_map]` resolve to. Everything is in the ground plane's frame (x, y in the
//! plane of `[terrain.slope]`, z along its normal; level ground: the world frame), so a ramp
//! or a heightfield may also sit on a tilted plane.
//!
//! The physics plant builds its collider from a [`Ground`]; the analytic plants never see it
//! (they are flat models). [`Ground::height_at`] gives the surface height anywhere, the same
//! surface the collider has (grids: the same two triangles per cell).

use std::sync::Arc;

use serde::Serialize;

/// Largest number of nodes of a height grid or cells of a friction raster (4 million: a
/// 2000 × 2000 grid, 32 MB of heights).
pub const MAX_GRID_NODES: usize = 4_000_000;

/// Largest μ of a friction raster (the scenario's limit of every μ).
pub const MAX_RASTER_MU: f64 = 10.0;

/// Why a ground or a raster could not be built. The message names the value; the caller adds
/// the file and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct GroundError(pub String);

fn err<T>(m: String) -> Result<T, GroundError> {
    Err(GroundError(m))
}

/// The layer of a [`FrictionRaster`] that an error is about: the μ layer (which also sets the
/// raster's size and place) or the f_r layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RasterLayer {
    /// μ per cell, and the raster's cell size, origin and cell counts.
    Mu,
    /// f_r per cell.
    FR,
}

/// An error of [`FrictionRaster::new`]: what is wrong, and which layer's file to blame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{error}")]
pub struct RasterError {
    /// The layer the error is about.
    pub layer: RasterLayer,
    /// What is wrong.
    pub error: GroundError,
}

/// Checks the cell size (finite, > 0) and the origin (finite) of a grid or a raster.
fn check_cell_and_origin(cell_m: f64, origin_m: &[f64; 2]) -> Result<(), GroundError> {
    if !(cell_m.is_finite() && cell_m > 0.0) {
        return err(format!(
            "cell size {} m must be a finite number > 0",
            crate::num::short(cell_m)
        ));
    }
    if !origin_m.iter().all(|v| v.is_finite()) {
        return err(format!(
            "origin {} must be finite",
            crate::num::short_list(origin_m)
        ));
    }
    Ok(())
}

/// The first value of `values` (rows of `nx`, index j nx + i) that `ok` refuses, with its
/// (i, j).
fn first_refused(
    values: &[f64],
    nx: usize,
    ok: impl Fn(f64) -> bool,
) -> Option<(f64, usize, usize)> {
    let k = values.iter().position(|v| !ok(*v))?;
    Some((values[k], k % nx, k / nx))
}

/// Where node or cell (i, j), counted from 0 at the south-west corner, stands in a file
/// written as a map (first row north): `(i, j), value c of row r from the north`.
pub fn grid_place(i: usize, j: usize, ny: usize) -> String {
    format!(
        "({i}, {j}) (from 0 at the south-west corner: value {} of row {} from the north, \
         as the file lists them)",
        i + 1,
        ny - j
    )
}

/// Checks a ramp's or a step's height (in (0, 10] m) and its edge and direction (finite);
/// `kind` names it in the message.
fn check_rise(
    kind: &str,
    height_m: f64,
    edge_m: &[f64; 2],
    direction_rad: f64,
) -> Result<(), GroundError> {
    if !(height_m.is_finite() && height_m > 0.0 && height_m <= 10.0) {
        return err(format!(
            "{kind} height {} m must be in (0, 10]",
            crate::num::short(height_m)
        ));
    }
    if !(edge_m.iter().all(|v| v.is_finite()) && direction_rad.is_finite()) {
        return err(format!("{kind} edge and direction must be finite"));
    }
    Ok(())
}

/// Longest run of a ramp from its foot to its plateau [m] (the physics ground is ±500 m).
pub const MAX_RAMP_RUN_M: f64 = 490.0;

/// Largest |height| of a grid node [m]: a ground within ±500 m of the origin, in the physics'
/// single precision (1000 m keeps its steps near 0.1 mm).
pub const MAX_GRID_HEIGHT_M: f64 = 1000.0;

/// Height inside a cell of corner heights [(i, j), (i+1, j), (i, j+1), (i+1, j+1)] at the
/// fractions (fu, fv) across it, on the cell's two triangles split along the diagonal from
/// (i+1, j) to (i, j+1) (the physics collider's triangles).
fn on_cell_triangles([a, b, c, d]: [f64; 4], fu: f64, fv: f64) -> f64 {
    if fu + fv <= 1.0 {
        a + fu * (b - a) + fv * (c - a)
    } else {
        d + (1.0 - fu) * (c - d) + (1.0 - fv) * (b - d)
    }
}

/// A regular grid of heights at its nodes, in the plane's frame. Node (i, j) sits at
/// (x0 + i cell, y0 + j cell), i = 0..nx along +x, j = 0..ny along +y; each cell is two
/// triangles split along the diagonal from (i+1, j) to (i, j+1) (the physics collider's
/// triangles). A skirt one cell wide joins the border to z = 0: the grid extended by a ring
/// of nodes at z = 0 one cell outside it, triangulated the same way ([`HeightGrid::surface_m`]);
/// beyond the skirt the ground is z = 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeightGrid {
    /// Position (x0, y0) of node (0, 0), the grid's south-west corner [m].
    pub origin_m: [f64; 2],
    /// Node spacing [m].
    pub cell_m: f64,
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Heights [m], index j nx + i.
    #[serde(skip)]
    heights_m: Arc<[f64]>,
}

impl HeightGrid {
    /// A grid; at least 2 × 2 nodes, at most [`MAX_GRID_NODES`], a finite cell > 0, finite
    /// origin and heights.
    pub fn new(
        origin_m: [f64; 2],
        cell_m: f64,
        nx: usize,
        ny: usize,
        heights_m: Vec<f64>,
    ) -> Result<Self, GroundError> {
        check_cell_and_origin(cell_m, &origin_m)?;
        if nx < 2 || ny < 2 {
            return err(format!("{nx} × {ny} nodes: a grid needs at least 2 × 2"));
        }
        if nx.saturating_mul(ny) > MAX_GRID_NODES {
            return err(format!(
                "{nx} × {ny} nodes is above the limit of {MAX_GRID_NODES} nodes"
            ));
        }
        if heights_m.len() != nx * ny {
            return err(format!("{} heights for {nx} × {ny} nodes", heights_m.len()));
        }
        if let Some((h, i, j)) = first_refused(&heights_m, nx, |h| {
            h.is_finite() && h.abs() <= MAX_GRID_HEIGHT_M
        }) {
            return err(format!(
                "height {} m at node {} must be finite and within ±{} m",
                crate::num::short(h),
                grid_place(i, j, ny),
                crate::num::short(MAX_GRID_HEIGHT_M)
            ));
        }
        Ok(Self {
            origin_m,
            cell_m,
            nx,
            ny,
            heights_m: heights_m.into(),
        })
    }

    /// Heights [m], index j nx + i (node (i, j)).
    pub fn heights_m(&self) -> &[f64] {
        &self.heights_m
    }

    /// Height of node (i, j) [m].
    pub fn node_m(&self, i: usize, j: usize) -> f64 {
        self.heights_m[j * self.nx + i]
    }

    /// Extent (x, y) of the grid [m].
    pub fn size_m(&self) -> [f64; 2] {
        [
            (self.nx - 1) as f64 * self.cell_m,
            (self.ny - 1) as f64 * self.cell_m,
        ]
    }

    /// True if (x, y) lies on the grid (its border included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let [w, h] = self.size_m();
        let (u, v) = (x - self.origin_m[0], y - self.origin_m[1]);
        (0.0..=w).contains(&u) && (0.0..=h).contains(&v)
    }

    /// Height of the triangulated surface at (x, y) [m]; `None` off the grid.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        if !self.contains(x, y) {
            return None;
        }
        let u = (x - self.origin_m[0]) / self.cell_m;
        let v = (y - self.origin_m[1]) / self.cell_m;
        let i = (u.floor() as usize).min(self.nx - 2);
        let j = (v.floor() as usize).min(self.ny - 2);
        let (fu, fv) = (u - i as f64, v - j as f64);
        Some(on_cell_triangles(
            [
                self.node_m(i, j),
                self.node_m(i + 1, j),
                self.node_m(i, j + 1),
                self.node_m(i + 1, j + 1),
            ],
            fu,
            fv,
        ))
    }

    /// Height of node (i, j) of the skirted grid [m]: (nx + 2) × (ny + 2) nodes from
    /// (x0 − cell, y0 − cell), node (i + 1, j + 1) being the grid's (i, j) and the outer ring
    /// z = 0.
    pub fn skirted_node_m(&self, i: usize, j: usize) -> f64 {
        if i == 0 || j == 0 || i > self.nx || j > self.ny {
            0.0
        } else {
            self.node_m(i - 1, j - 1)
        }
    }

    /// Height of the ground at (x, y) [m]: on the grid [`HeightGrid::height_at`], on the skirt
    /// the same triangles over the skirted grid, beyond it z = 0 (the physics mesh's surface).
    pub fn surface_m(&self, x: f64, y: f64) -> f64 {
        if let Some(h) = self.height_at(x, y) {
            return h;
        }
        let u = (x - self.origin_m[0]) / self.cell_m + 1.0;
        let v = (y - self.origin_m[1]) / self.cell_m + 1.0;
        let (umax, vmax) = ((self.nx + 1) as f64, (self.ny + 1) as f64);
        if !((0.0..=umax).contains(&u) && (0.0..=vmax).contains(&v)) {
            return 0.0;
        }
        let i = (u.floor() as usize).min(self.nx);
        let j = (v.floor() as usize).min(self.ny);
        let (fu, fv) = (u - i as f64, v - j as f64);
        on_cell_triangles(
            [
                self.skirted_node_m(i, j),
                self.skirted_node_m(i + 1, j),
                self.skirted_node_m(i, j + 1),
                self.skirted_node_m(i + 1, j + 1),
            ],
            fu,
            fv,
        )
    }

    /// Root mean square of the heights about their mean [m].
    pub fn rms_m(&self) -> f64 {
        let n = self.heights_m.len() as f64;
        let mean = self.heights_m.iter().sum::<f64>() / n;
        (self
            .heights_m
            .iter()
            .map(|h| (h - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    }

    /// Lowest and highest height [m].
    pub fn range_m(&self) -> [f64; 2] {
        self.heights_m
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], h| {
                [lo.min(*h), hi.max(*h)]
            })
    }
}

/// How a [`HeightGrid`] came about (for outputs and messages).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum GridSource {
    /// A seeded random surface ([`rough_grid`]).
    Rough {
        /// RMS height [m].
        rms_height_m: f64,
        /// Correlation length [m].
        correlation_length_m: f64,
        /// Seed.
        seed: u64,
    },
    /// A file (16-bit grayscale PNG or CSV).
    File {
        /// The path as given.
        path: String,
    },
}

/// The ground's shape, in the plane's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub enum Ground {
    /// The plane z = 0 (the default; rapier's ground cuboid of before issue 17).
    #[default]
    Plane,
    /// z = 0 up to a straight edge, then a ramp rising at `angle_rad` to `height_m`, then a
    /// level plateau at `height_m`.
    Ramp {
        /// Rise angle [rad], in (0, π/4].
        angle_rad: f64,
        /// Height of the plateau [m], > 0.
        height_m: f64,
        /// A point of the ramp's foot (the edge) [m].
        edge_m: [f64; 2],
        /// Direction in which the ramp rises, from +x counter-clockwise [rad].
        direction_rad: f64,
    },
    /// z = 0 up to a straight edge, then a vertical step (a curb) up to `height_m`, level
    /// beyond.
    Step {
        /// Height of the step [m], > 0.
        height_m: f64,
        /// A point of the edge [m].
        edge_m: [f64; 2],
        /// Direction that crosses the edge upwards, from +x counter-clockwise [rad].
        direction_rad: f64,
    },
    /// A height grid (rough ground or a heightfield file).
    Grid {
        /// The heights.
        grid: HeightGrid,
        /// Where they came from.
        source: GridSource,
    },
}

impl Ground {
    /// True for the plane z = 0.
    pub fn is_plane(&self) -> bool {
        matches!(self, Ground::Plane)
    }

    /// Checks the numbers of a ramp or a step (a grid is checked when it is built): finite,
    /// heights > 0 (at most 10 m), a ramp's angle in (0, π/4].
    pub fn check(&self) -> Result<(), GroundError> {
        match self {
            Ground::Plane | Ground::Grid { .. } => Ok(()),
            Ground::Ramp {
                angle_rad,
                height_m,
                edge_m,
                direction_rad,
            } => {
                if !(angle_rad.is_finite()
                    && *angle_rad > 0.0
                    && *angle_rad <= std::f64::consts::FRAC_PI_4)
                {
                    return err(format!(
                        "ramp angle {} rad must be in (0, pi/4]",
                        crate::num::short(*angle_rad)
                    ));
                }
                // The ramp must reach its plateau within the physics ground (±500 m).
                let run_m = height_m / angle_rad.tan();
                if run_m > MAX_RAMP_RUN_M {
                    return err(format!(
                        "ramp angle {} rad rises {} m over {} m, beyond the ground's {} m: give a steeper ramp or a lower plateau",
                        crate::num::short(*angle_rad),
                        crate::num::short(*height_m),
                        crate::num::rounded(run_m, 4),
                        crate::num::short(MAX_RAMP_RUN_M)
                    ));
                }
                check_rise("ramp", *height_m, edge_m, *direction_rad)
            }
            Ground::Step {
                height_m,
                edge_m,
                direction_rad,
            } => check_rise("step", *height_m, edge_m, *direction_rad),
        }
    }

    /// Surface height at (x, y) [m] (0 on the plane and beyond a grid's skirt).
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        match self {
            Ground::Plane => 0.0,
            Ground::Ramp {
                angle_rad,
                height_m,
                edge_m,
                direction_rad,
            } => {
                let s = along(x, y, edge_m, *direction_rad);
                (s * angle_rad.tan()).clamp(0.0, *height_m)
            }
            Ground::Step {
                height_m,
                edge_m,
                direction_rad,
            } => {
                if along(x, y, edge_m, *direction_rad) >= 0.0 {
                    *height_m
                } else {
                    0.0
                }
            }
            Ground::Grid { grid, .. } => grid.surface_m(x, y),
        }
    }

    /// Local slope of the surface at (x, y) [rad], from central differences over `h_m`.
    pub fn slope_at_rad(&self, x: f64, y: f64, h_m: f64) -> f64 {
        if self.is_plane() {
            return 0.0;
        }
        let gx = (self.height_at(x + h_m, y) - self.height_at(x - h_m, y)) / (2.0 * h_m);
        let gy = (self.height_at(x, y + h_m) - self.height_at(x, y - h_m)) / (2.0 * h_m);
        gx.hypot(gy).atan()
    }

    /// The kind's name as in the scenario (`plane`, `ramp`, `step`, `rough`, `heightfield`).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Ground::Plane => "plane",
            Ground::Ramp { .. } => "ramp",
            Ground::Step { .. } => "step",
            Ground::Grid {
                source: GridSource::Rough { .. },
                ..
            } => "rough",
            Ground::Grid { .. } => "heightfield",
        }
    }
}

/// Signed distance of (x, y) past the edge through `edge_m`, along `direction_rad` [m].
fn along(x: f64, y: f64, edge_m: &[f64; 2], direction_rad: f64) -> f64 {
    let (s, c) = direction_rad.sin_cos();
    (x - edge_m[0]) * c + (y - edge_m[1]) * s
}

/// splitmix64: a small, fixed generator, so that a seed gives the same surface on every
/// platform and every version of every dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller, one of the pair).
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.unit(), self.unit());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A seeded random surface: Gaussian-filtered white noise. Independent standard normal values
/// at the nodes (splitmix64, Box–Muller; the grid padded by three kernel widths so the border
/// is not smoother than the inside) are convolved with a Gaussian kernel of standard deviation
/// ℓ/2, which gives the surface a Gaussian autocorrelation exp(−r²/ℓ²) (1/e at r = ℓ, the
/// correlation length); then the mean is removed and the heights are scaled to RMS exactly
/// `rms_height_m` over the grid. The same arguments give the same heights, bit for bit.
pub fn rough_grid(
    rms_height_m: f64,
    correlation_length_m: f64,
    cell_m: f64,
    origin_m: [f64; 2],
    size_m: [f64; 2],
    seed: u64,
) -> Result<HeightGrid, GroundError> {
    if !(rms_height_m.is_finite() && rms_height_m >= 0.0) {
        return err(format!(
            "RMS height {} m must be a finite number >= 0",
            crate::num::short(rms_height_m)
        ));
    }
    if !(correlation_length_m.is_finite() && correlation_length_m > 0.0) {
        return err(format!(
            "correlation length {} m must be a finite number > 0",
            crate::num::short(correlation_length_m)
        ));
    }
    if !(cell_m.is_finite() && cell_m > 0.0) {
        return err(format!(
            "cell size {} m must be a finite number > 0",
            crate::num::short(cell_m)
        ));
    }
    if !size_m.iter().all(|s| s.is_finite() && *s > 0.0) {
        return err(format!(
            "size {} m must be finite and > 0",
            crate::num::short_list(&size_m)
        ));
    }
    let nodes = |s: f64| (s / cell_m).round() + 1.0;
    let (fx, fy) = (nodes(size_m[0]), nodes(size_m[1]));
    if fx * fy > MAX_GRID_NODES as f64 {
        return err(format!(
            "{fx} × {fy} nodes (size / cell) is above the limit of {MAX_GRID_NODES} nodes"
        ));
    }
    let (nx, ny) = (fx as usize, fy as usize);
    let sigma_cells = 0.5 * correlation_length_m / cell_m;
    let r = (3.0 * sigma_cells).ceil() as usize;
    if r > 2000 {
        return err(format!(
            "correlation length {} m is more than 4000 cells of {} m",
            crate::num::short(correlation_length_m),
            crate::num::short(cell_m)
        ));
    }
    let (px, py) = (nx + 2 * r, ny + 2 * r);
    let taps = (2 * r + 1) as f64;
    let work = (nx * py + nx * ny) as f64 * taps;
    if (px * py) as f64 > 4.0 * MAX_GRID_NODES as f64 || work > 2e9 {
        return err(format!(
            "a correlation length of {} m over {nx} × {ny} nodes of {} m needs {:.1e} filter \
             operations on {:.1e} noise values: above the limits of 2e9 and {:.0e}; use larger \
             cells or a smaller surface",
            crate::num::short(correlation_length_m),
            crate::num::short(cell_m),
            work,
            (px * py) as f64,
            4.0 * MAX_GRID_NODES as f64
        ));
    }
    let kernel: Vec<f64> = (0..=2 * r)
        .map(|k| {
            let d = k as f64 - r as f64;
            (-0.5 * d * d / (sigma_cells * sigma_cells).max(1e-300)).exp()
        })
        .collect();
    let mut rng = SplitMix64(seed);
    let noise: Vec<f64> = (0..px * py).map(|_| rng.normal()).collect();
    // Separable convolution: along x (padded rows → nx columns), then along y.
    let mut along_x = vec![0.0; nx * py];
    for j in 0..py {
        for i in 0..nx {
            along_x[j * nx + i] = (0..=2 * r).map(|k| kernel[k] * noise[j * px + i + k]).sum();
        }
    }
    let mut h = vec![0.0; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            h[j * nx + i] = (0..=2 * r)
                .map(|k| kernel[k] * along_x[(j + k) * nx + i])
                .sum();
        }
    }
    let n = h.len() as f64;
    let mean = h.iter().sum::<f64>() / n;
    let rms = (h.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let scale = if rms > 0.0 { rms_height_m / rms } else { 0.0 };
    for v in &mut h {
        *v = (*v - mean) * scale;
    }
    HeightGrid::new(origin_m, cell_m, nx, ny, h)
}

/// A raster of μ (and optionally f_r) over the ground plane: cell (i, j) covers
/// [x0 + i cell, x0 + (i+1) cell) × [y0 + j cell, y0 + (j+1) cell), i = 0..nx along +x,
/// j = 0..ny along +y. Inside it replaces the base material; regions still override it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrictionRaster {
    /// South-west corner (x0, y0) [m].
    pub origin_m: [f64; 2],
    /// Cell side [m].
    pub cell_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// μ per cell, index j nx + i.
    #[serde(skip)]
    mu: Arc<[f64]>,
    /// f_r per cell, if given.
    #[serde(skip)]
    f_r: Option<Arc<[f64]>>,
    /// Where it came from.
    pub path: String,
}

impl FrictionRaster {
    /// A raster; μ in [0, [`MAX_RASTER_MU`]], f_r in [0, [`crate::terrain::MAX_F_R`]], same size
    /// for both.
    pub fn new(
        origin_m: [f64; 2],
        cell_m: f64,
        nx: usize,
        ny: usize,
        mu: Vec<f64>,
        f_r: Option<Vec<f64>>,
        path: String,
    ) -> Result<Self, RasterError> {
        let mu_max = MAX_RASTER_MU;
        // The μ layer's errors (the raster's geometry too: the μ file sets it) and the f_r
        // layer's.
        let on_mu = |error| RasterError {
            layer: RasterLayer::Mu,
            error,
        };
        let mu_err = |m: String| Err(on_mu(GroundError(m)));
        let f_r_err = |m: String| {
            Err(RasterError {
                layer: RasterLayer::FR,
                error: GroundError(m),
            })
        };
        check_cell_and_origin(cell_m, &origin_m).map_err(on_mu)?;
        if nx == 0 || ny == 0 || nx.saturating_mul(ny) > MAX_GRID_NODES {
            return mu_err(format!(
                "{nx} × {ny} cells: need at least one and at most {MAX_GRID_NODES}"
            ));
        }
        if mu.len() != nx * ny {
            return mu_err(format!("{} values of mu for {nx} × {ny} cells", mu.len()));
        }
        if let Some((m, i, j)) =
            first_refused(&mu, nx, |m| m.is_finite() && (0.0..=mu_max).contains(&m))
        {
            // μ of 2 to 100 is likely a percentage (45 for 0.45).
            let hint = if m > mu_max && m <= 100.0 {
                " (is it a percentage? `mu_scale = 0.01` reads it as one)"
            } else {
                ""
            };
            return mu_err(format!(
                "mu = {} at cell {} must be a friction coefficient in [0, {}]{hint}",
                crate::num::short(m),
                grid_place(i, j, ny),
                crate::num::short(mu_max)
            ));
        }
        if let Some(f) = &f_r {
            if f.len() != nx * ny {
                return f_r_err(format!(
                    "{} values of f_r for {nx} × {ny} cells of mu",
                    f.len()
                ));
            }
            if let Some((v, i, j)) = first_refused(f, nx, |v| v.is_finite() && v >= 0.0) {
                return f_r_err(format!(
                    "f_r = {} at cell {} must be a finite number >= 0",
                    crate::num::short(v),
                    grid_place(i, j, ny)
                ));
            }
            let f_max = crate::terrain::MAX_F_R;
            if let Some((v, i, j)) = first_refused(f, nx, |v| v <= f_max) {
                return f_r_err(format!(
                    "f_r = {} at cell {} is above {}: a rolling resistance larger than \
                     the wheel's load (real grounds are below about 0.3; is it a percentage? \
                     `f_r_scale = 0.01` reads it as one)",
                    crate::num::short(v),
                    grid_place(i, j, ny),
                    crate::num::short(f_max)
                ));
            }
        }
        Ok(Self {
            origin_m,
            cell_m,
            nx,
            ny,
            mu: mu.into(),
            f_r: f_r.map(Into::into),
            path,
        })
    }

    /// The cell index under (x, y), if on the raster.
    fn cell(&self, x: f64, y: f64) -> Option<usize> {
        let u = ((x - self.origin_m[0]) / self.cell_m).floor();
        let v = ((y - self.origin_m[1]) / self.cell_m).floor();
        (u >= 0.0 && v >= 0.0 && u < self.nx as f64 && v < self.ny as f64)
            .then(|| v as usize * self.nx + u as usize)
    }

    /// (μ, f_r) at (x, y), f_r from `base_f_r` where the raster has none; `None` off the raster.
    pub fn at(&self, x: f64, y: f64, base_f_r: f64) -> Option<(f64, f64)> {
        self.cell(x, y).map(|k| {
            (
                self.mu[k],
                self.f_r.as_ref().map(|f| f[k]).unwrap_or(base_f_r),
            )
        })
    }

    /// μ per cell, index j nx + i.
    pub fn mu(&self) -> &[f64] {
        &self.mu
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_skirt_joins_the_border_to_zero_within_one_cell() {
        // A flat grid at 0.3 m: 0.3 on it, halfway down half a cell out, 0 beyond one cell.
        let g = HeightGrid::new([10.0, 10.0], 0.5, 3, 3, vec![0.3; 9]).expect("grid");
        assert_eq!(g.surface_m(10.5, 10.5), 0.3);
        assert!((g.surface_m(9.75, 10.5) - 0.15).abs() < 1e-12);
        assert!((g.surface_m(11.25, 10.5) - 0.15).abs() < 1e-12);
        assert_eq!(g.surface_m(9.4, 10.5), 0.0);
        assert_eq!(g.surface_m(0.0, 0.0), 0.0);
        assert_eq!(g.surface_m(-100.0, 300.0), 0.0);
        let ground = Ground::Grid {
            grid: g,
            source: GridSource::File { path: "t".into() },
        };
        assert_eq!(ground.height_at(0.0, 0.0), 0.0);
    }

    #[test]
    fn grid_interpolates_on_its_triangles() {
        // A tilted plane z = 0.1 x + 0.2 y is reproduced exactly by either triangle.
        let (nx, ny) = (4, 3);
        let h: Vec<f64> = (0..nx * ny)
            .map(|k| 0.1 * (k % nx) as f64 * 0.5 + 0.2 * (k / nx) as f64 * 0.5)
            .collect();
        let g = HeightGrid::new([1.0, -1.0], 0.5, nx, ny, h).expect("grid");
        for (x, y) in [(1.1, -0.9), (1.4, -0.6), (2.4, -0.01), (2.5, 0.0)] {
            let want = 0.1 * (x - 1.0) + 0.2 * (y + 1.0);
            let got = g.height_at(x, y).expect("on the grid");
            assert!((got - want).abs() < 1e-12, "({x}, {y}): {got} vs {want}");
        }
        assert!(g.height_at(0.9, 0.0).is_none());
        assert!(HeightGrid::new([0.0; 2], 0.0, 2, 2, vec![0.0; 4]).is_err());
        assert!(HeightGrid::new([0.0; 2], 1.0, 2, 2, vec![0.0, f64::NAN, 0.0, 0.0]).is_err());
    }

    #[test]
    fn rough_grid_is_seeded_and_has_its_rms() {
        let a = rough_grid(0.02, 0.4, 0.05, [-2.0, -2.0], [4.0, 4.0], 7).expect("a");
        let b = rough_grid(0.02, 0.4, 0.05, [-2.0, -2.0], [4.0, 4.0], 7).expect("b");
        let c = rough_grid(0.02, 0.4, 0.05, [-2.0, -2.0], [4.0, 4.0], 8).expect("c");
        assert_eq!(a.heights_m(), b.heights_m());
        assert_ne!(a.heights_m(), c.heights_m());
        assert!((a.rms_m() - 0.02).abs() < 1e-12);
        assert_eq!((a.nx, a.ny), (81, 81));
        // Correlation: neighbours one cell apart are close to exp(−(0.05/0.4)²) = 0.985.
        let mut num = 0.0;
        for j in 0..a.ny {
            for i in 0..a.nx - 1 {
                num += a.node_m(i, j) * a.node_m(i + 1, j);
            }
        }
        let rho = num / ((a.ny * (a.nx - 1)) as f64 * 0.02 * 0.02);
        assert!(rho > 0.95 && rho < 1.0, "rho {rho}");
        // Too much filtering work is an error, not a minute of computing.
        let e = rough_grid(0.01, 50.0, 0.1, [0.0; 2], [100.0, 100.0], 1).expect_err("work");
        assert!(e.0.contains("filter operations"), "{e}");
        assert!(rough_grid(0.01, 1.0, 0.25, [0.0; 2], [0.01, 0.01], 1).is_err());
    }

    #[test]
    fn ramp_and_step_heights() {
        let ramp = Ground::Ramp {
            angle_rad: 10f64.to_radians(),
            height_m: 0.2,
            edge_m: [1.0, 0.0],
            direction_rad: 0.0,
        };
        assert_eq!(ramp.height_at(0.5, 3.0), 0.0);
        assert!((ramp.height_at(1.5, 0.0) - 0.5 * 10f64.to_radians().tan()).abs() < 1e-12);
        assert_eq!(ramp.height_at(9.0, 0.0), 0.2);
        let step = Ground::Step {
            height_m: 0.05,
            edge_m: [0.0, 2.0],
            direction_rad: std::f64::consts::FRAC_PI_2,
        };
        assert_eq!(step.height_at(0.0, 1.9), 0.0);
        assert_eq!(step.height_at(5.0, 2.1), 0.05);
    }

    #[test]
    fn raster_lookup() {
        let r = FrictionRaster::new([0.0, 0.0], 1.0, 2, 1, vec![0.8, 0.1], None, "m.csv".into())
            .expect("raster");
        assert_eq!(r.at(0.5, 0.5, 0.02), Some((0.8, 0.02)));
        assert_eq!(r.at(1.5, 0.5, 0.02), Some((0.1, 0.02)));
        assert_eq!(r.at(2.5, 0.5, 0.02), None);
        assert_eq!(r.at(-0.1, 0.5, 0.02), None);
    }

    #[test]
    fn raster_errors_name_their_layer() {
        let new = |cell_m: f64, mu: Vec<f64>, f_r: Option<Vec<f64>>| {
            FrictionRaster::new([0.0, 0.0], cell_m, 2, 1, mu, f_r, "m.csv".into())
                .expect_err("refused")
        };
        // The μ layer's own values, and the raster's geometry, which the μ file sets.
        let e = new(1.0, vec![0.8, -0.1], Some(vec![0.01, 0.02]));
        assert_eq!(e.layer, RasterLayer::Mu, "{e}");
        assert!(e.to_string().starts_with("mu = -0.1"), "{e}");
        assert_eq!(new(0.0, vec![0.8, 0.1], None).layer, RasterLayer::Mu);
        assert_eq!(new(1.0, vec![0.8], None).layer, RasterLayer::Mu);
        // The f_r layer: its count, a negative value, a percentage.
        for f_r in [vec![0.01], vec![0.01, -0.5], vec![0.01, 2.0]] {
            let e = new(1.0, vec![0.8, 0.1], Some(f_r));
            assert_eq!(e.layer, RasterLayer::FR, "{e}");
        }
    }
}
