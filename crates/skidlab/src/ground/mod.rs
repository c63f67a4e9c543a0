//! `[terrain.ground]` and `[terrain.friction_map]` → [`Ground`] and [`FrictionRaster`]
//! (issue 17): the rough surface generated, heightfield and raster files read (a grayscale
//! PNG in any of the forms image tools save one in, a CSV grid, a GeoTIFF or an ESRI ASCII
//! grid as GIS tools write a DEM: [`files`], [`dem`]). Every problem is an input error
//! pointing at the key, with the file, the field and the value; nothing here panics on a bad
//! file.

pub mod dem;
pub mod files;

pub use files::{DataGrid, FileCell, MAX_DATA_BYTES, read_data_grid};

use skidlab_core::ground::RasterLayer;
use skidlab_core::ground::rough_grid;
use skidlab_core::num::short;
use skidlab_core::{FrictionRaster, GridSource, Ground, HeightGrid};
use skidlab_scenario::{GroundSpec, Scenario};

use crate::error::Failure;

/// The foot [m].
const FOOT_M: f64 = 0.3048;

/// Grids and rasters must lie within this distance of the origin [m] (the physics ground is
/// ±500 m by default).
pub const MAX_GRID_REACH_M: f64 = 490.0;

/// The node spacing of a data file [m]: the scenario's `cell_m`, or the file's (GeoTIFF,
/// ESRI grid); where both are given they must agree. `table` names the scenario table, the
/// key of the file and the file; `max_m` is the largest spacing the table allows.
fn data_cell(
    sc: &Scenario,
    (table, file_key, file): (&str, &'static str, &str),
    given: Option<f64>,
    data: &DataGrid,
    max_m: Option<f64>,
) -> Result<f64, Failure> {
    let at = |k: &'static str| -> Vec<&str> { table.split('.').chain([k]).collect() };
    match (given, data.cell) {
        (Some(g), Some(fc)) if !fc.agrees(g) => Err(sc
            .error_at(
                &at("cell_m"),
                format!(
                    "{table}.cell_m = {}, but \"{file}\" gives {} m ({}): leave cell_m out to \
                     use the file's, or resample the file",
                    short(g),
                    short(fc.cell_m),
                    fc.from
                ),
            )
            .into()),
        (Some(g), _) => Ok(g),
        (None, Some(fc)) => match max_m {
            Some(max) if fc.cell_m > max => Err(sc
                .error_at(
                    &at(file_key),
                    format!(
                        "{table}.{file_key} = \"{file}\": cells of {} m ({}), above the {} m a \
                         heightfield's cell may be (a vehicle spans a few cells): resample it \
                         finer, e.g. `gdalwarp -tr 0.5 0.5 -r cubic IN OUT.tif`",
                        short(fc.cell_m),
                        fc.from,
                        short(max)
                    ),
                )
                .into()),
            _ => Ok(fc.cell_m),
        },
        (None, None) => Err(sc
            .error_at(
                &at(file_key),
                format!(
                    "{table}.cell_m is missing: \"{file}\" gives no node spacing (a TIFF \
                     without GeoTIFF tags); give it in metres"
                ),
            )
            .into()),
    }
}

/// The grid's south-west corner: given, or centred on the origin.
fn corner(origin_m: Option<[f64; 2]>, size_m: [f64; 2]) -> [f64; 2] {
    origin_m.unwrap_or([-0.5 * size_m[0], -0.5 * size_m[1]])
}

/// A grid's extent must stay on the physics ground.
fn check_reach(
    sc: &Scenario,
    key: &[&str],
    what: &str,
    origin: [f64; 2],
    size: [f64; 2],
) -> Result<(), Failure> {
    let far = [
        origin[0].abs(),
        origin[1].abs(),
        (origin[0] + size[0]).abs(),
        (origin[1] + size[1]).abs(),
    ]
    .iter()
    .fold(0.0f64, |m, v| m.max(*v));
    if far > MAX_GRID_REACH_M {
        return Err(sc
            .error_at(
                key,
                format!(
                    "{what} spans x in [{}, {}] m, y in [{}, {}] m: it must stay within ±{} m of the origin",
                    short(origin[0]),
                    short(origin[0] + size[0]),
                    short(origin[1]),
                    short(origin[1] + size[1]),
                    short(MAX_GRID_REACH_M)
                ),
            )
            .into());
    }
    Ok(())
}

/// The ground's shape of `[terrain.ground]` (the plane without it).
pub fn resolve_ground(sc: &Scenario, rough_rms_m: Option<f64>) -> Result<Ground, Failure> {
    let mut spec = sc.spec.terrain.ground.clone();
    if let Some(rms) = rough_rms_m {
        match &mut spec {
            Some(GroundSpec::Rough { rms_height_m, .. }) => {
                if !(0.0..=1.0).contains(&rms) {
                    return Err(Failure::Input(format!(
                        "error: invalid value `{}` for `--roughness`: the RMS height must lie in [0, 1] m",
                        skidlab_core::num::short(rms)
                    )));
                }
                *rms_height_m = rms;
            }
            _ => {
                return Err(Failure::Input(format!(
                    "error: `--roughness` needs a scenario with `[terrain.ground] kind = \"rough\"` \
                     (its correlation length, seed and extent); `{}` has none",
                    sc.path.display()
                )));
            }
        }
    }
    let Some(g) = &spec else {
        return Ok(Ground::Plane);
    };
    Ok(match g {
        GroundSpec::Plane {} => Ground::Plane,
        GroundSpec::Ramp {
            angle_deg,
            height_m,
            edge_m,
            direction_deg,
        } => Ground::Ramp {
            angle_rad: angle_deg.to_radians(),
            height_m: *height_m,
            edge_m: *edge_m,
            direction_rad: direction_deg.to_radians(),
        },
        GroundSpec::Step {
            height_m,
            edge_m,
            direction_deg,
        } => Ground::Step {
            height_m: *height_m,
            edge_m: *edge_m,
            direction_rad: direction_deg.to_radians(),
        },
        GroundSpec::Rough {
            rms_height_m,
            correlation_length_m,
            seed,
            cell_m,
            size_m,
            origin_m,
        } => rough_ground(
            sc,
            *rms_height_m,
            *correlation_length_m,
            *seed,
            *cell_m,
            *size_m,
            *origin_m,
        )?,
        GroundSpec::Heightfield {
            file,
            cell_m,
            height_scale_m,
            height_offset_m,
            origin_m,
        } => heightfield_ground(
            sc,
            file,
            *cell_m,
            *height_scale_m,
            *height_offset_m,
            *origin_m,
        )?,
    })
}

/// A heightfield's border mean further from z = 0 than this draws a warning [m].
const BORDER_WARN_M: f64 = 0.5;

/// Warns when a heightfield's border stands far from the ground around it (z = 0), as the
/// absolute elevations of a DEM do: the one-cell skirt is then a cliff, and far from z = 0
/// rapier's f32 contacts are coarser (probe: a flat grid raised 10 m already changed the
/// static-load verdict, at 100 m the control energy was 79 % higher).
fn warn_far_border(file: &str, heights: &[f64], offset_m: f64, [nx, ny]: [usize; 2]) {
    let at = |i: usize, j: usize| heights.get(j * nx + i).copied().unwrap_or(0.0);
    let mut border = Vec::with_capacity(2 * (nx + ny));
    for i in 0..nx {
        border.push(at(i, 0));
        border.push(at(i, ny - 1));
    }
    for j in 1..ny.saturating_sub(1) {
        border.push(at(0, j));
        border.push(at(nx - 1, j));
    }
    let mean = border.iter().sum::<f64>() / border.len().max(1) as f64;
    let all = heights.iter().sum::<f64>() / heights.len().max(1) as f64;
    if mean.abs() > BORDER_WARN_M {
        crate::output::warn_once(&format!(
            "terrain.ground.file = \"{file}\": the grid's border averages {} m, far from the \
             ground around it (z = 0): its one-cell skirt is a cliff, and far from z = 0 \
             rapier's contacts lose precision (f32). Heights relative to their surroundings \
             behave as the ground they describe: for absolute elevations (a DEM) subtract \
             their mean with `height_offset_m = {}`",
            skidlab_core::num::rounded(mean, 4),
            skidlab_core::num::rounded(offset_m - all, 4)
        ));
    }
}

/// `kind = "rough"`: the seeded rough grid (cell a quarter of the correlation length unless
/// given), checked to lie on the physics ground.
fn rough_ground(
    sc: &Scenario,
    rms_height_m: f64,
    correlation_length_m: f64,
    seed: u64,
    cell_m: Option<f64>,
    size_m: [f64; 2],
    origin_m: Option<[f64; 2]>,
) -> Result<Ground, Failure> {
    let key = ["terrain", "ground"];
    let cell = cell_m.unwrap_or(0.25 * correlation_length_m);
    let origin = corner(origin_m, size_m);
    check_reach(sc, &key, "terrain.ground (rough)", origin, size_m)?;
    let grid = rough_grid(
        rms_height_m,
        correlation_length_m,
        cell,
        origin,
        size_m,
        seed,
    )
    .map_err(|e| Failure::from(sc.error_at(&key, format!("terrain.ground (rough): {e}"))))?;
    Ok(Ground::Grid {
        grid,
        source: GridSource::Rough {
            rms_height_m,
            correlation_length_m,
            seed,
        },
    })
}

/// `kind = "heightfield"`: the grid of a data file ([`read_data_grid`]), scaled and offset,
/// its node spacing from the scenario or the file, checked to lie on the physics ground.
fn heightfield_ground(
    sc: &Scenario,
    file: &str,
    cell_m: Option<f64>,
    height_scale_m: f64,
    height_offset_m: f64,
    origin_m: Option<[f64; 2]>,
) -> Result<Ground, Failure> {
    let fkey = ["terrain", "ground", "file"];
    let path = sc.data_path(file);
    let bad = |m: String| -> Failure {
        sc.error_at(
            &fkey,
            format!(
                "terrain.ground.file = \"{file}\"{}: {m}",
                resolved(file, &path)
            ),
        )
        .into()
    };
    let data = read_data_grid(&path).map_err(bad)?;
    if let Some(w) = &data.warning {
        crate::output::warn_once(&format!("terrain.ground.file = \"{file}\": {w}"));
    }
    // Heights in feet: said, unless height_scale_m converts them (1 ft = 0.3048 m).
    if let Some(unit) = &data.heights_in_feet
        && (height_scale_m - FOOT_M).abs() > 1e-9
    {
        crate::output::warn_once(&format!(
            "terrain.ground.file = \"{file}\": its heights are in {unit} and are taken as \
             written, times height_scale_m = {} (height_scale_m = {FOOT_M} reads feet as \
             metres)",
            short(height_scale_m)
        ));
    }
    // The file scaled its values already: a height_scale_m written to convert its raw units
    // (as before the file's scale was read) would apply the conversion twice.
    if let Some((s, _)) = data.file_scale
        && height_scale_m != 1.0
    {
        crate::output::warn_once(&format!(
            "terrain.ground.height_scale_m = {}: \"{file}\" already scales its values by {} \
             (GDAL's band scale); both are applied, giving raw × {}. If height_scale_m was set \
             to convert the raw units, leave it out",
            short(height_scale_m),
            short(s),
            short(s * height_scale_m)
        ));
    }
    if data.columns < 2 || data.rows < 2 {
        return Err(bad(format!(
            "{} × {} values: a heightfield needs at least 2 × 2",
            data.columns, data.rows
        )));
    }
    let cell_m = data_cell(
        sc,
        ("terrain.ground", "file", file),
        cell_m,
        &data,
        Some(skidlab_scenario::MAX_HEIGHTFIELD_CELL_M),
    )?;
    let raw = data.south_west_values();
    let heights: Vec<f64> = raw
        .iter()
        .map(|v| v * height_scale_m + height_offset_m)
        .collect();
    let size = [
        (data.columns - 1) as f64 * cell_m,
        (data.rows - 1) as f64 * cell_m,
    ];
    let origin = corner(origin_m, size);
    check_reach(
        sc,
        &fkey,
        &format!("terrain.ground.file = \"{file}\""),
        origin,
        size,
    )?;
    warn_far_border(file, &heights, height_offset_m, [data.columns, data.rows]);
    // A height beyond the limit that the scale or the offset made so is theirs to answer for.
    let limit = skidlab_core::ground::MAX_GRID_HEIGHT_M;
    if let Some(k) = heights.iter().position(|h| h.is_nan() || h.abs() > limit)
        && raw[k].abs() <= limit
        && (height_scale_m != 1.0 || height_offset_m != 0.0)
    {
        let (i, j) = (k % data.columns, k / data.columns);
        // The scale when it alone takes the value past the limit, else the offset.
        let field = if height_scale_m != 1.0 && (raw[k] * height_scale_m).abs() > limit {
            "height_scale_m"
        } else {
            "height_offset_m"
        };
        return Err(sc
            .error_at(
                &["terrain", "ground", field],
                format!(
                    "terrain.ground.{field}: the value {} of \"{file}\" at node {} becomes a height \
                     of {} m (× height_scale_m = {} + height_offset_m = {}), beyond ±{} m",
                    short(raw[k]),
                    skidlab_core::ground::grid_place(i, j, data.rows),
                    short(heights[k]),
                    short(height_scale_m),
                    short(height_offset_m),
                    short(limit)
                ),
            )
            .into());
    }
    let grid = HeightGrid::new(origin, cell_m, data.columns, data.rows, heights)
        .map_err(|e| bad(e.to_string()))?;
    Ok(Ground::Grid {
        grid,
        source: GridSource::File {
            path: file.to_string(),
        },
    })
}

/// The friction raster of `[terrain.friction_map]` (none without it); without `f_r_file` the
/// base material's f_r holds on it.
pub fn resolve_friction_map(sc: &Scenario) -> Result<Option<FrictionRaster>, Failure> {
    let Some(fm) = &sc.spec.terrain.friction_map else {
        return Ok(None);
    };
    let read = |field: &str, file: &str, scale: f64| -> Result<DataGrid, Failure> {
        let path = sc.data_path(file);
        let mut g = read_data_grid(&path).map_err(|m| {
            Failure::from(sc.error_at(
                &["terrain", "friction_map", field],
                format!(
                    "terrain.friction_map.{field} = \"{file}\"{}: {m}",
                    resolved(file, &path)
                ),
            ))
        })?;
        if let Some(w) = &g.warning {
            let message = format!("terrain.friction_map.{field} = \"{file}\": {w}");
            crate::output::warn_once(&message);
        }
        for v in &mut g.values {
            *v *= scale;
        }
        Ok(g)
    };
    let mu = read("mu_file", &fm.mu_file, fm.mu_scale)?;
    let cell_m = data_cell(
        sc,
        ("terrain.friction_map", "mu_file", &fm.mu_file),
        fm.cell_m,
        &mu,
        None,
    )?;
    let f_r = match &fm.f_r_file {
        Some(f) => {
            let g = read("f_r_file", f, fm.f_r_scale)?;
            if (g.columns, g.rows) != (mu.columns, mu.rows) {
                return Err(sc
                    .error_at(
                        &["terrain", "friction_map", "f_r_file"],
                        format!(
                            "terrain.friction_map.f_r_file = \"{f}\": {} × {} cells, but mu_file has {} × {}",
                            g.columns, g.rows, mu.columns, mu.rows
                        ),
                    )
                    .into());
            }
            if let Some(fc) = g.cell
                && !fc.agrees(cell_m)
            {
                return Err(sc
                    .error_at(
                        &["terrain", "friction_map", "f_r_file"],
                        format!(
                            "terrain.friction_map.f_r_file = \"{f}\": cells of {} m ({}), but \
                             the μ raster's are {} m",
                            short(fc.cell_m),
                            fc.from,
                            short(cell_m)
                        ),
                    )
                    .into());
            }
            Some(g.south_west_values())
        }
        None => None,
    };
    let size = [mu.columns as f64 * cell_m, mu.rows as f64 * cell_m];
    let origin = corner(fm.origin_m, size);
    let key = ["terrain", "friction_map", "mu_file"];
    check_reach(sc, &key, "terrain.friction_map", origin, size)?;
    FrictionRaster::new(
        origin,
        cell_m,
        mu.columns,
        mu.rows,
        mu.south_west_values(),
        f_r,
        fm.mu_file.clone(),
    )
    .map(Some)
    .map_err(|e| {
        let (field, file) = match (e.layer, &fm.f_r_file) {
            (RasterLayer::FR, Some(f)) => ("f_r_file", f),
            _ => ("mu_file", &fm.mu_file),
        };
        sc.error_at(
            &["terrain", "friction_map", field],
            format!("terrain.friction_map.{field} = \"{file}\": {e}"),
        )
        .into()
    })
}

/// ` (`PATH`)`: where a data file's path resolved to, when that differs from what the
/// scenario wrote (a path relative to the scenario's folder); empty otherwise.
fn resolved(file: &str, path: &std::path::Path) -> String {
    if std::path::Path::new(file) == path {
        String::new()
    } else {
        format!(" (`{}`)", path.display())
    }
}
