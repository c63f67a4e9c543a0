//! `[terrain.ground]` and `[terrain.friction_map]` → [`Ground`] and [`FrictionRaster`]
//! (issue 17): the rough surface generated, heightfield and raster files read (a grayscale PNG
//! of 8 or 16 bits, or a CSV grid). Every problem is an input error pointing at the key, with
//! the file, the field and the value; nothing here panics on a bad file.

use std::path::Path;

use skidlab_core::ground::{MAX_GRID_NODES, rough_grid};
use skidlab_core::num::short;
use skidlab_core::{FrictionRaster, GridSource, Ground, HeightGrid};
use skidlab_scenario::{GroundSpec, Scenario};

use crate::error::Failure;

/// Largest heightfield or raster file [bytes] (64 MiB: a 2000 × 2000 16-bit PNG is at most
/// 8 MB, its CSV about 30 MB).
pub const MAX_DATA_BYTES: u64 = 64 * 1024 * 1024;

/// Grids and rasters must lie within this distance of the origin [m] (the physics ground is
/// ±500 m by default).
pub const MAX_GRID_REACH_M: f64 = 490.0;

/// Values of a data file, as rows seen from above (row 0 the north edge): PNG values divided
/// by the largest value of their bit depth, CSV values as written.
#[derive(Debug, Clone, PartialEq)]
pub struct DataGrid {
    /// Values per row.
    pub columns: usize,
    /// Rows.
    pub rows: usize,
    /// Values, row after row from the north (index r × columns + c).
    pub values: Vec<f64>,
}

impl DataGrid {
    /// The value at the node (i, j) counted from the south-west (i along x, j along y).
    fn at_south_west(&self, i: usize, j: usize) -> f64 {
        self.values[(self.rows - 1 - j) * self.columns + i]
    }

    /// The values re-ordered from the south-west, index j × columns + i.
    pub fn south_west_values(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.values.len());
        for j in 0..self.rows {
            for i in 0..self.columns {
                v.push(self.at_south_west(i, j));
            }
        }
        v
    }
}

/// Reads a PNG (by its `.png` extension) or CSV grid; the message says what is wrong with it.
pub fn read_data_grid(path: &Path) -> Result<DataGrid, String> {
    let bytes = skidlab_core::io::read_input(path, MAX_DATA_BYTES).map_err(|e| e.to_string())?;
    let png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if png {
        read_png(bytes)
    } else {
        read_csv(&csv_text(&bytes)?)
    }
}

fn read_png(bytes: Vec<u8>) -> Result<DataGrid, String> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    let (color, depth) = (info.color_type, info.bit_depth);
    if color != png::ColorType::Grayscale
        || !matches!(depth, png::BitDepth::Eight | png::BitDepth::Sixteen)
    {
        let kind = match color {
            png::ColorType::Grayscale => "grayscale",
            png::ColorType::Rgb => "RGB",
            png::ColorType::Indexed => "palette (indexed-colour)",
            png::ColorType::GrayscaleAlpha => "grayscale with alpha",
            png::ColorType::Rgba => "RGBA",
        };
        let bits = depth as u8;
        let plural = if bits == 1 { "" } else { "s" };
        return Err(format!(
            "a {kind} PNG with {bits} bit{plural} per sample; expected 8- or 16-bit grayscale (save it as a grayscale PNG)"
        ));
    }
    if w.saturating_mul(h) > MAX_GRID_NODES {
        return Err(format!(
            "{w} × {h} pixels is above the limit of {MAX_GRID_NODES} pixels"
        ));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| format!("{w} × {h} pixels is too large to decode"))?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let data = &buf[..frame.buffer_size()];
    let line = frame.line_size;
    let sixteen = depth == png::BitDepth::Sixteen;
    let mut values = Vec::with_capacity(w * h);
    for r in 0..h {
        let row = data
            .get(r * line..r * line + line)
            .ok_or_else(|| "the PNG's image data is shorter than its size".to_string())?;
        for c in 0..w {
            let v = if sixteen {
                u16::from_be_bytes([row[2 * c], row[2 * c + 1]]) as f64 / 65535.0
            } else {
                row[c] as f64 / 255.0
            };
            values.push(v);
        }
    }
    Ok(DataGrid {
        columns: w,
        rows: h,
        values,
    })
}

/// A CSV file's text: UTF-8 (a byte that is not, in a comment, is replaced and harms
/// nothing; in a number it fails to parse, with its line), or UTF-16 with its byte-order mark.
fn csv_text(bytes: &[u8]) -> Result<String, String> {
    skidlab_core::io::utf16_with_bom(bytes)
        .unwrap_or_else(|| Ok(String::from_utf8_lossy(bytes).into_owned()))
}

/// The cells of one CSV line: separated by commas; in a line without a comma, by semicolons;
/// in a line with neither, by tabs or spaces (numpy's `savetxt`). A trailing separator and
/// quotes around a value are ignored.
fn csv_cells(t: &str) -> Vec<&str> {
    let mut cells: Vec<&str> = if t.contains(',') {
        t.split(',').map(str::trim).collect()
    } else if t.contains(';') {
        t.split(';').map(str::trim).collect()
    } else {
        t.split_whitespace().collect()
    };
    if cells.len() > 1 && cells.last().is_some_and(|c| c.is_empty()) {
        cells.pop();
    }
    cells
        .into_iter()
        .map(|c| {
            c.strip_prefix('"')
                .and_then(|c| c.strip_suffix('"'))
                .unwrap_or(c)
        })
        .collect()
}

fn read_csv(text: &str) -> Result<DataGrid, String> {
    // Spreadsheets' "CSV UTF-8" starts with a byte-order mark: not part of the first value.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // Classic Mac OS and Excel for Mac end lines with a lone CR.
    let text = text.replace("\r\n", "\n").replace('\r', "\n");
    let mut values = Vec::new();
    let mut columns = 0usize;
    let mut first_line = 0usize;
    let mut rows = 0usize;
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let cells = csv_cells(t);
        if rows == 0 {
            columns = cells.len();
            first_line = line_no;
        } else if cells.len() != columns {
            return Err(format!(
                "line {line_no} has {} values, line {first_line} has {columns}: every row needs the same number",
                cells.len()
            ));
        }
        for (c, cell) in cells.iter().enumerate() {
            let v: f64 = cell.parse().map_err(|_| {
                // Name the likely cause: another separator, or an empty cell.
                let hint = if cell.is_empty() {
                    " (an empty cell: a doubled separator?)"
                } else if cell.contains('#') {
                    " (a comment is a line of its own, starting with `#`)"
                } else if cell.contains([';', ',']) {
                    " (a decimal comma? numbers are written with a decimal point: 0.5, not 0,5)"
                } else if rows == 0 && cell.chars().any(char::is_alphabetic) {
                    " (a header row? start it with `#`, as a comment)"
                } else if cell.split_whitespace().nth(1).is_some() {
                    " (one separator per file: commas, semicolons, or tabs and spaces)"
                } else {
                    ""
                };
                format!(
                    "line {line_no}, column {}: `{}` is not a number{hint}",
                    c + 1,
                    cell.chars().take(40).collect::<String>().escape_debug()
                )
            })?;
            if !v.is_finite() {
                return Err(format!(
                    "line {line_no}, column {}: `{}` is not a finite number",
                    c + 1,
                    cell.chars().take(40).collect::<String>().escape_debug()
                ));
            }
            values.push(v);
        }
        rows += 1;
        if values.len() > MAX_GRID_NODES {
            return Err(format!(
                "more than {MAX_GRID_NODES} values (at line {line_no})"
            ));
        }
    }
    if rows == 0 {
        return Err("no values (an empty grid)".into());
    }
    Ok(DataGrid {
        columns,
        rows,
        values,
    })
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

/// `kind = "heightfield"`: the grid of a PNG or CSV file, scaled and offset, checked to lie on
/// the physics ground.
fn heightfield_ground(
    sc: &Scenario,
    file: &str,
    cell_m: f64,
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
    if data.columns < 2 || data.rows < 2 {
        return Err(bad(format!(
            "{} × {} values: a heightfield needs at least 2 × 2",
            data.columns, data.rows
        )));
    }
    let heights: Vec<f64> = data
        .south_west_values()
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
        for v in &mut g.values {
            *v *= scale;
        }
        Ok(g)
    };
    let mu = read("mu_file", &fm.mu_file, fm.mu_scale)?;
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
            Some(g.south_west_values())
        }
        None => None,
    };
    let size = [mu.columns as f64 * fm.cell_m, mu.rows as f64 * fm.cell_m];
    let origin = corner(fm.origin_m, size);
    let key = ["terrain", "friction_map", "mu_file"];
    check_reach(sc, &key, "terrain.friction_map", origin, size)?;
    FrictionRaster::new(
        origin,
        fm.cell_m,
        mu.columns,
        mu.rows,
        mu.south_west_values(),
        f_r,
        fm.mu_file.clone(),
    )
    .map(Some)
    .map_err(|e| {
        sc.error_at(
            &key,
            format!("terrain.friction_map.mu_file = \"{}\": {e}", fm.mu_file),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_and_errors() {
        let g = read_csv("# heights\n1, 2, 3\n4,5,6\n\n").expect("grid");
        assert_eq!((g.columns, g.rows), (3, 2));
        // Row 0 is the north edge: the south-west node is the first value of the last row.
        assert_eq!(g.south_west_values(), vec![4.0, 5.0, 6.0, 1.0, 2.0, 3.0]);
        // (input, what its error names)
        let refused = [
            ("1,2\n3\n", "line 2 has 1 values"),
            ("1,nan\n", "line 1, column 2: `nan` is not a finite"),
            ("1,x\n", "`x` is not a number"),
            ("1,1e400\n", "`1e400` is not a finite number"),
            // The likely cause is named: a header row, a doubled separator, two separators.
            ("x,y\n1,2\n", "a header row? start it with `#`"),
            ("1,,2\n", "an empty cell"),
            ("1,2 3\n", "one separator per file"),
            ("0,5;1,5\n", "a decimal comma?"),
            ("1,2 # row\n", "a comment is a line of its own"),
            // A control character is shown escaped, not echoed.
            ("1,\u{7}\n", "`\\u{7}` is not a number"),
        ];
        for (text, names) in refused {
            let e = read_csv(text).expect_err(text);
            assert!(e.contains(names), "{text:?}: {e}");
        }
        // What exports write: semicolons, tabs, numpy's spaces, a trailing comma, quotes,
        // lone-CR (classic Mac) and CRLF line ends all read as the plain file does.
        for text in [
            "1;2\n3;4\n",
            "1\t2\n3\t4\n",
            "1 2\n3 4\n",
            "1,2,\n3,4,\n",
            "\"1\",\"2\"\n\"3\",\"4\"\n",
            "1,2\r3,4\r",
            "1,2\r\n3,4\r\n",
        ] {
            let g = read_csv(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
            assert_eq!(
                (g.columns, g.rows, &g.values[..]),
                (2, 2, &[1.0, 2.0, 3.0, 4.0][..]),
                "{text:?}"
            );
        }
        // UTF-16 with its byte-order mark; a stray Latin-1 byte in a comment harms nothing.
        let mut utf16 = vec![0xFF, 0xFE];
        utf16.extend("1,2\n3,4\n".encode_utf16().flat_map(u16::to_le_bytes));
        let g = read_csv(&csv_text(&utf16).expect("utf-16")).expect("grid");
        assert_eq!(g.values, vec![1.0, 2.0, 3.0, 4.0]);
        let g = read_csv(&csv_text(b"# caf\xe9\n1,2\n").expect("text")).expect("grid");
        assert_eq!(g.values, vec![1.0, 2.0]);
        assert!(read_csv("\n# only a comment\n").is_err());
        // A spreadsheet's byte-order mark is dropped.
        let g = read_csv("\u{feff}1,2\n3,4\n").expect("BOM");
        assert_eq!(g.values, vec![1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn png_that_is_not_png() {
        let e = read_png(b"not a png at all".to_vec()).expect_err("garbage");
        assert!(e.contains("not a readable PNG"), "{e}");
    }
}
