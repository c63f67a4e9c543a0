//! Heightfield and raster files: the values of a PNG, CSV, GeoTIFF or ESRI ASCII grid as
//! [`DataGrid`] rows seen from above; what is wrong with a file is said in the message.

use std::path::Path;

use skidlab_core::ground::MAX_GRID_NODES;

/// Largest heightfield or raster file [bytes] (128 MiB: a 2000 × 2000 16-bit PNG is at most
/// 8 MB, its CSV about 30 MB, GDAL's ESRI ASCII grid of it with 20 digits a value 102 MB).
pub const MAX_DATA_BYTES: u64 = 128 * 1024 * 1024;

/// Values of a data file, as rows seen from above (row 0 the north edge): PNG values (and a
/// plain TIFF's integer samples) divided by the largest value of their bit depth; CSV,
/// GeoTIFF and ESRI grid values as written.
#[derive(Debug, Clone, PartialEq)]
pub struct DataGrid {
    /// Values per row.
    pub columns: usize,
    /// Rows.
    pub rows: usize,
    /// Values, row after row from the north (index r × columns + c).
    pub values: Vec<f64>,
    /// What the reader assumed about the file that the user should know (printed as a
    /// warning naming the file).
    pub warning: Option<String>,
    /// The node spacing the file gives, if it gives one.
    pub cell: Option<FileCell>,
    /// The (scale, offset) the file's own metadata applied to its values (GDAL's band scale
    /// and offset), if any.
    pub file_scale: Option<(f64, f64)>,
    /// The unit of the heights when the file says they are in feet (`feet (vertical CRS
    /// EPSG:6360)`).
    pub heights_in_feet: Option<String>,
}

/// A node spacing written in a data file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FileCell {
    /// The spacing [m].
    pub cell_m: f64,
    /// Where in the file it is written (`its GeoTIFF pixel scale`, `its cellsize`).
    pub from: &'static str,
}

impl FileCell {
    /// True if `cell_m` is this spacing, to a millionth (a file prints its cell in decimal).
    pub fn agrees(&self, cell_m: f64) -> bool {
        (cell_m - self.cell_m).abs() <= 1e-6 * self.cell_m
    }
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

/// Reads a data file by its ending: `.png`, `.tif`/`.tiff` (GeoTIFF or plain TIFF), `.asc`
/// (ESRI ASCII grid), else CSV; the message says what is wrong with it.
pub fn read_data_grid(path: &Path) -> Result<DataGrid, String> {
    let bytes = skidlab_core::io::read_input(path, MAX_DATA_BYTES).map_err(|e| {
        let m = e.to_string();
        if m.contains("above the limit") {
            format!(
                "{m}: crop or resample it (a grid of at most {MAX_GRID_NODES} nodes), or write \
                 its values with fewer digits (`gdal_translate -of AAIGrid -co \
                 DECIMAL_PRECISION=4`) or as a GeoTIFF"
            )
        } else {
            m
        }
    })?;
    if bytes.starts_with(&[0x1f, 0x8b]) {
        return Err("a gzip-compressed file: decompress it first (`gunzip -k FILE`)".into());
    }
    if bytes.starts_with(b"PK\x03\x04") {
        return Err("a zip archive: extract the grid from it first (`unzip FILE`)".into());
    }
    match skidlab_scenario::data_file_ext(path).as_str() {
        "png" => read_png(bytes),
        "tif" | "tiff" => {
            let world = sidecar(path, &["tfw", "tifw", "wld"]);
            super::dem::read_tiff(bytes, world.as_deref())
        }
        "asc" => super::dem::read_asc(&csv_text(&bytes)?, sidecar(path, &["prj"]).as_deref()),
        _ => read_csv(&csv_text(&bytes)?),
    }
}

/// The text of the first file beside `path` with its stem and one of the endings `exts` (in
/// lower or upper case): a world file, a `.prj`. Unreadable or oversized sidecars count as
/// absent (64 KiB is far more than either holds).
fn sidecar(path: &Path, exts: &[&str]) -> Option<String> {
    exts.iter()
        .flat_map(|e| [e.to_string(), e.to_ascii_uppercase()])
        .map(|e| path.with_extension(e))
        .find(|p| p.is_file())
        .and_then(|p| skidlab_core::io::read_input(&p, 64 * 1024).ok())
        .map(|b| String::from_utf8_lossy(&b).into_owned())
}

/// Reads a PNG heightfield or raster: grayscale of 1 to 16 bits, and the forms image tools
/// save a grayscale picture in: with an alpha channel (every pixel opaque), as a palette, or as
/// RGB with R = G = B. Values are divided by the largest value of their bit depth, except
/// where an `sBIT` chunk says fewer bits are significant and no value uses the bits above
/// them: a DEM written unshifted (a 12-bit value 0..4095 in a 16-bit sample), read as
/// value / (2ⁿ − 1) with a warning.
fn read_png(bytes: Vec<u8>) -> Result<DataGrid, String> {
    use png::ColorType;
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    // EXPAND: palette to RGB(A), 1-, 2- and 4-bit grayscale to 8 bits (scaled), tRNS to alpha.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    let (color, bits) = (info.color_type, info.bit_depth as u8);
    // An alpha channel of the file (or a palette's transparency) may mark missing data; the
    // tRNS colour of a grayscale or RGB file was ignored before EXPAND and still is.
    let alpha_matters = matches!(
        color,
        ColorType::GrayscaleAlpha | ColorType::Rgba | ColorType::Indexed
    );
    let significant = match color {
        ColorType::Grayscale | ColorType::GrayscaleAlpha => {
            info.sbit.as_deref().and_then(|b| b.first().copied())
        }
        _ => None,
    };
    if w.saturating_mul(h) > MAX_GRID_NODES {
        return Err(format!(
            "{w} × {h} pixels is above the limit of {MAX_GRID_NODES} pixels"
        ));
    }
    let (out_color, out_depth) = reader.output_color_type();
    let channels = out_color.samples();
    let sixteen = out_depth == png::BitDepth::Sixteen;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| format!("{w} × {h} pixels is too large to decode"))?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let data = &buf[..frame.buffer_size()];
    let line = frame.line_size;
    let full: u32 = if sixteen { 65535 } else { 255 };
    let mut raw = Vec::with_capacity(w * h);
    for r in 0..h {
        let row = data
            .get(r * line..r * line + line)
            .ok_or_else(|| "the PNG's image data is shorter than its size".to_string())?;
        let sample = |k: usize| -> u32 {
            if sixteen {
                u16::from_be_bytes([row[2 * k], row[2 * k + 1]]) as u32
            } else {
                row[k] as u32
            }
        };
        for c in 0..w {
            // At most four channels (RGBA): no allocation per pixel.
            let mut s = [0u32; 4];
            for (k, v) in s.iter_mut().enumerate().take(channels) {
                *v = sample(c * channels + k);
            }
            if channels >= 3 && (s[1] != s[0] || s[2] != s[0]) {
                return Err(format!(
                    "a colour PNG: pixel (column {}, row {}) has R, G, B = {}, {}, {}; \
                     expected grayscale (R = G = B; save it as a grayscale PNG)",
                    c + 1,
                    r + 1,
                    s[0],
                    s[1],
                    s[2]
                ));
            }
            if alpha_matters && channels % 2 == 0 && s[channels - 1] != full {
                return Err(format!(
                    "pixel (column {}, row {}) is not opaque (alpha {} of {full}): a \
                     heightfield or raster has no missing values; fill the transparent pixels \
                     (or save without alpha)",
                    c + 1,
                    r + 1,
                    s[channels - 1]
                ));
            }
            raw.push(s[0]);
        }
    }
    let mut scale = full as f64;
    let mut warning = None;
    // Only a 16-bit sample can hold an unshifted value of fewer bits (1-, 2- and 4-bit ones were
    // scaled to 8 bits by EXPAND); an all-zero image says nothing either way.
    if let Some(n) = significant.filter(|&n| n >= 1 && n < bits && bits == 16) {
        let top = (1u32 << n) - 1;
        if raw.iter().all(|&v| v <= top) && raw.iter().any(|&v| v > 0) {
            scale = top as f64;
            warning = Some(format!(
                "its sBIT chunk says {n} of its {bits} bits are significant and no value \
                 exceeds {top}: read as {n}-bit values written unshifted (value / {top}), not \
                 as {bits}-bit ones (value / {full}, {}× lower)",
                skidlab_core::num::rounded(full as f64 / top as f64, 3)
            ));
        }
    }
    Ok(DataGrid {
        columns: w,
        rows: h,
        values: raw.iter().map(|&v| v as f64 / scale).collect(),
        warning,
        cell: None,
        file_scale: None,
        heights_in_feet: None,
    })
}

/// A text grid's text (CSV, ESRI ASCII grid): UTF-8 (a byte that is not, in a comment, is
/// replaced and harms nothing; in a number it fails to parse, with its line), or UTF-16 with
/// its byte-order mark; without a leading byte-order mark (spreadsheets' "CSV UTF-8" starts
/// with one: not part of the first value), and with every line ended by LF (classic Mac OS
/// and Excel for Mac end lines with a lone CR).
pub(super) fn csv_text(bytes: &[u8]) -> Result<String, String> {
    let text = skidlab_core::io::utf16_with_bom(bytes)
        .unwrap_or_else(|| Ok(String::from_utf8_lossy(bytes).into_owned()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    Ok(text.replace("\r\n", "\n").replace('\r', "\n"))
}

/// A value of a file as a message quotes it: its first 40 characters, escaped (a binary file
/// read as text shows as escapes, not as raw bytes).
pub(super) fn shown(value: &str) -> String {
    value
        .chars()
        .take(40)
        .collect::<String>()
        .escape_debug()
        .to_string()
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

/// A CSV grid of [`csv_text`]'s text.
fn read_csv(text: &str) -> Result<DataGrid, String> {
    let mut values = Vec::new();
    let mut columns = 0usize;
    let mut first_line = 0usize;
    let mut rows = 0usize;
    let mut said_grid = false;
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            // `# grid` says a three-column file is a grid, not an x, y, z list.
            said_grid |= t
                .trim_start_matches('#')
                .trim()
                .eq_ignore_ascii_case("grid");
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
                    shown(cell)
                )
            })?;
            if !v.is_finite() {
                return Err(format!(
                    "line {line_no}, column {}: `{}` is not a finite number",
                    c + 1,
                    shown(cell)
                ));
            }
            if is_nodata_marker(v) {
                return Err(format!(
                    "line {line_no}, column {}: `{cell}` is a nodata marker (as GIS exports \
                     write a missing cell): a heightfield or raster has no missing values; \
                     fill those cells (e.g. with their neighbours' mean) or crop them away",
                    c + 1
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
    if let Some(message) = point_list(columns, rows, &values).filter(|_| !said_grid) {
        return Err(message);
    }
    Ok(DataGrid {
        columns,
        rows,
        values,
        warning: None,
        cell: None,
        file_scale: None,
        heights_in_feet: None,
    })
}

/// Values GIS tools write for a missing cell: ESRI's and GDAL's −9999, the 16-bit
/// −32768 / −32767, and the most negative f32.
const NODATA_MARKERS: [f64; 4] = [-9999.0, -32768.0, -32767.0, -3.402_823_466_385_288_6e38];

/// A value GIS tools write for a missing cell ([`NODATA_MARKERS`]; the f32 one as exports
/// print it, -3.4028235e38 or -3.40282e+38: within 1e-5).
pub(super) fn is_nodata_marker(v: f64) -> bool {
    NODATA_MARKERS.contains(&v) || (v / f32::MIN as f64 - 1.0).abs() < 1e-5
}

/// The message for an x, y, z point list (three values per row whose first two form a
/// lattice, each point once, in rows or columns), which would otherwise read as a grid three
/// nodes wide.
fn point_list(columns: usize, rows: usize, values: &[f64]) -> Option<String> {
    if columns != 3 || rows < 4 {
        return None;
    }
    let col = |k: usize| -> Vec<f64> { values.iter().skip(k).step_by(3).copied().collect() };
    let (xs, ys) = (col(0), col(1));
    let distinct = |c: &[f64]| {
        let mut v = c.to_vec();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    let (nx, ny) = (distinct(&xs), distinct(&ys));
    let mut xy: Vec<(u64, u64)> = values
        .chunks_exact(3)
        .map(|p| (p[0].to_bits(), p[1].to_bits()))
        .collect();
    xy.sort_unstable();
    xy.dedup();
    // In the order exports write them: one coordinate constant over runs of the other's count.
    let runs = |c: &[f64], n: usize| c.chunks(n).all(|run| run.iter().all(|&v| v == run[0]));
    let lattice = nx >= 2 && ny >= 2 && nx * ny == rows && xy.len() == rows;
    (lattice && (runs(&ys, nx) || runs(&xs, ny))).then(|| {
        format!(
            "{rows} rows of 3 values whose first two form a {nx} × {ny} lattice: an x, y, z \
             point list? A heightfield CSV is the grid itself, one row per y (north first), \
             one value per x. Convert it with numpy: \
             `python3 -c \"import numpy as n,sys; d=n.loadtxt(sys.argv[1],delimiter=','); \
             x,y=n.unique(d[:,0]),n.unique(d[:,1]); g=n.zeros((len(y),len(x))); \
             g[n.searchsorted(y,d[:,1]),n.searchsorted(x,d[:,0])]=d[:,2]; \
             n.savetxt(sys.argv[2],g[::-1],delimiter=',')\" IN.csv OUT.csv` \
             and set cell_m to the spacing of x (if it is a grid three nodes wide, a line \
             `# grid` in the file says so)"
        )
    })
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
            let g = csv_text(text.as_bytes())
                .and_then(|t| read_csv(&t))
                .unwrap_or_else(|e| panic!("{text:?}: {e}"));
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
        let g = read_csv(&csv_text("\u{feff}1,2\n3,4\n".as_bytes()).expect("text")).expect("BOM");
        assert_eq!(g.values, vec![1.0, 2.0, 3.0, 4.0]);
    }

    /// A w × h PNG of `color` and `depth` with raw sample bytes `data`, an optional palette
    /// and an optional sBIT chunk.
    fn png_bytes(
        (w, h): (u32, u32),
        color: png::ColorType,
        depth: png::BitDepth,
        data: &[u8],
        palette: Option<Vec<u8>>,
        sbit: Option<&[u8]>,
    ) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut e = png::Encoder::new(&mut out, w, h);
            e.set_color(color);
            e.set_depth(depth);
            if let Some(p) = palette {
                e.set_palette(p);
            }
            let mut wr = e.write_header().expect("header");
            if let Some(b) = sbit {
                wr.write_chunk(png::chunk::sBIT, b).expect("sBIT");
            }
            wr.write_image_data(data).expect("data");
        }
        out
    }

    #[test]
    fn png_forms_of_a_grayscale_picture() {
        use png::{BitDepth as D, ColorType as C};
        let gray = [0u8, 51, 204, 255];
        let want: Vec<f64> = gray.iter().map(|&v| v as f64 / 255.0).collect();
        let read = |b: Vec<u8>| read_png(b).map(|g| (g.values, g.warning));
        let plain = read(png_bytes((2, 2), C::Grayscale, D::Eight, &gray, None, None));
        assert_eq!(plain, Ok((want.clone(), None)));
        // Gray + alpha, every pixel opaque (GIMP's default export): the same values.
        let ga: Vec<u8> = gray.iter().flat_map(|&v| [v, 255]).collect();
        let b = png_bytes((2, 2), C::GrayscaleAlpha, D::Eight, &ga, None, None);
        assert_eq!(read(b), Ok((want.clone(), None)));
        // RGB with R = G = B, and a gray palette: the same values.
        let rgb: Vec<u8> = gray.iter().flat_map(|&v| [v, v, v]).collect();
        let b = png_bytes((2, 2), C::Rgb, D::Eight, &rgb, None, None);
        assert_eq!(read(b), Ok((want.clone(), None)));
        let pal: Vec<u8> = (0..=255u8).flat_map(|k| [k, k, k]).collect();
        let b = png_bytes((2, 2), C::Indexed, D::Eight, &gray, Some(pal), None);
        assert_eq!(read(b), Ok((want.clone(), None)));
        // 4-bit grayscale: 0, 5, 10, 15 of 15 (two pixels per byte).
        let b = png_bytes((2, 2), C::Grayscale, D::Four, &[0x05, 0xAF], None, None);
        let v4: Vec<f64> = [0.0, 5.0, 10.0, 15.0].iter().map(|v| v / 15.0).collect();
        assert_eq!(read(b), Ok((v4, None)));
        // A transparent pixel, and a colour one, are refused with their place.
        let mut ga_t = ga.clone();
        ga_t[5] = 0;
        let b = png_bytes((2, 2), C::GrayscaleAlpha, D::Eight, &ga_t, None, None);
        let e = read(b).expect_err("transparent");
        assert!(e.contains("pixel (column 1, row 2) is not opaque"), "{e}");
        let mut rgb_c = rgb.clone();
        rgb_c[10] = 7;
        let e = read(png_bytes((2, 2), C::Rgb, D::Eight, &rgb_c, None, None)).expect_err("colour");
        assert!(
            e.contains("pixel (column 2, row 2) has R, G, B = 255, 7, 255"),
            "{e}"
        );
    }

    #[test]
    fn png_sbit_of_an_unshifted_dem() {
        use png::{BitDepth as D, ColorType as C};
        let be = |v: &[u16]| -> Vec<u8> { v.iter().flat_map(|x| x.to_be_bytes()).collect() };
        // 12-bit values 0..4095 written as they are in 16-bit samples, sBIT 12: value / 4095.
        let raw = [0u16, 1000, 2000, 4095];
        let b = png_bytes(
            (2, 2),
            C::Grayscale,
            D::Sixteen,
            &be(&raw),
            None,
            Some(&[12]),
        );
        let g = read_png(b).expect("12-bit");
        let want: Vec<f64> = raw.iter().map(|&v| v as f64 / 4095.0).collect();
        assert_eq!(g.values, want);
        let w = g.warning.expect("said");
        assert!(
            w.contains("12 of its 16 bits") && w.contains("value / 4095"),
            "{w}"
        );
        // Shifted as the PNG standard says (values use the top bits): value / 65535, silently.
        let shifted = [0u16, 16000, 32000, 65535];
        let b = png_bytes(
            (2, 2),
            C::Grayscale,
            D::Sixteen,
            &be(&shifted),
            None,
            Some(&[12]),
        );
        let g = read_png(b).expect("shifted");
        let want: Vec<f64> = shifted.iter().map(|&v| v as f64 / 65535.0).collect();
        assert_eq!((g.values, g.warning), (want, None));
        // An all-zero image says nothing either way: no warning.
        let b = png_bytes(
            (2, 2),
            C::Grayscale,
            D::Sixteen,
            &be(&[0; 4]),
            None,
            Some(&[12]),
        );
        assert_eq!(read_png(b).expect("zeros").warning, None);
    }

    #[test]
    fn csv_point_lists_and_nodata_are_named() {
        // x varies fastest within rows of constant y, as exports write it.
        let mut xyz = String::new();
        for j in 0..3 {
            for i in 0..4 {
                xyz.push_str(&format!(
                    "{},{},{}\n",
                    0.5 * i as f64,
                    0.5 * j as f64,
                    0.1 * i as f64
                ));
            }
        }
        let e = read_csv(&xyz).expect_err("point list");
        assert!(
            e.contains("12 rows of 3 values") && e.contains("4 × 3 lattice"),
            "{e}"
        );
        // A real 3-wide grid whose first two columns repeat is still a grid.
        let g = read_csv("0,0,1\n0,1,2\n1,0,3\n1,1,4\n0,0,5\n").expect("grid");
        assert_eq!((g.columns, g.rows), (3, 5));
        // One that looks like a list is a grid when the file says so.
        let g = read_csv(&format!("# grid\n{xyz}")).expect("said to be a grid");
        assert_eq!((g.columns, g.rows), (3, 12));
        let e = read_csv("1,2\n3,-9999\n").expect_err("nodata");
        assert!(
            e.starts_with("line 2, column 2: `-9999` is a nodata marker"),
            "{e}"
        );
        // The most negative f32 as exports print it, to 6 digits.
        let e = read_csv("1,-3.40282e+38\n3,4\n").expect_err("f32 nodata");
        assert!(e.contains("is a nodata marker"), "{e}");
    }

    #[test]
    fn png_that_is_not_png() {
        let e = read_png(b"not a png at all".to_vec()).expect_err("garbage");
        assert!(e.contains("not a readable PNG"), "{e}");
    }
}
