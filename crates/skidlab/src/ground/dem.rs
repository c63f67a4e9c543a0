//! Terrain as GIS tools write a digital elevation model: a GeoTIFF (or a plain TIFF) and an
//! ESRI ASCII grid (`.asc`, GDAL's `AAIGrid`). Both give the grid's node spacing, which then
//! need not be in the scenario; neither file's georeference places the grid (a UTM easting of
//! 500 000 m is no place on a ±500 m ground): `origin_m` does, centred by default.
//!
//! The values are taken as written (a DEM's heights in metres), except a plain TIFF's integer
//! samples: with no GeoTIFF tags a TIFF is a picture, read as a PNG is (value over the
//! largest value of its bit depth). Missing cells (the file's nodata value, NaN, or a marker
//! GIS tools write) are refused at their place: the ground has no holes.

use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

use super::files::{DataGrid, FileCell, is_nodata_marker, shown};
use skidlab_core::ground::MAX_GRID_NODES;
use skidlab_core::num::short;

/// GeoKey ids of the GeoTIFF standard (OGC 19-008r4, table of GeoKeys).
const GT_MODEL_TYPE: u16 = 1024;
const GT_CITATION: u16 = 1026;
const PROJ_CITATION: u16 = 3073;
const PROJ_LINEAR_UNITS: u16 = 3076;
const VERTICAL_UNITS: u16 = 4099;
const VERTICAL_CS: u16 = 4096;
const VERTICAL_CITATION: u16 = 4097;
const PROJECTED_CS: u16 = 3072;
/// GDAL's metadata tag (band scale, offset and statistics as XML).
const GDAL_METADATA_TAG: u16 = 42112;
/// GTModelTypeGeoKey: a geographic (latitude, longitude) model.
const MODEL_GEOGRAPHIC: u16 = 2;
/// EPSG's unit code of the metre.
const UNIT_METRE: u16 = 9001;
/// EPSG's unit codes of the foot: international, US survey, Clarke's, Indian, British.
const UNIT_FEET: [u16; 5] = [9002, 9003, 9005, 9080, 9070];

/// The pixel (column, row) of value `k`, counted from 1 from the north-west, as image tools
/// show it.
fn pixel(k: usize, columns: usize) -> String {
    format!(
        "(column {}, row {} from the north)",
        k % columns + 1,
        k / columns + 1
    )
}

/// The end of a message about cells of `a` × `b` that are not square, with the GDAL command
/// that resamples file `input` (`IN.tif`, `IN.asc`) to square cells of the smaller side.
fn not_square(a: f64, b: f64, input: &str) -> String {
    let side = short(a.min(b));
    format!(
        "not square: skidlab's grids have square cells; resample it, e.g. `gdalwarp -tr {side} \
         {side} -r bilinear {input} OUT.tif`"
    )
}

/// The GDAL command that reprojects file `input` to a CRS in metres.
fn warp_to_metres(input: &str) -> String {
    format!(
        "`gdalwarp -t_srs EPSG:<a UTM zone's code, 326ZZ or 327ZZ> -tr 0.5 0.5 -r bilinear \
         {input} OUT.tif`"
    )
}

/// One GeoKey entry whose value is stored in the key directory itself.
#[derive(Debug, Clone, Copy)]
struct GeoKey {
    id: u16,
    location: u16,
    count: u16,
    value: u16,
}

/// The GeoKeys of a `GeoKeyDirectoryTag` (header of four shorts, then four per key).
fn geo_keys(dir: &[u16]) -> Vec<GeoKey> {
    dir.get(4..)
        .unwrap_or(&[])
        .chunks_exact(4)
        .map(|e| GeoKey {
            id: e[0],
            location: e[1],
            count: e[2],
            value: e[3],
        })
        .collect()
}

/// A short-valued GeoKey (stored in the directory: location 0).
fn short_key(keys: &[GeoKey], id: u16) -> Option<u16> {
    keys.iter()
        .find(|k| k.id == id && k.location == 0)
        .map(|k| k.value)
}

/// An ASCII GeoKey (stored in `GeoAsciiParamsTag`, `|`-terminated).
fn ascii_key(keys: &[GeoKey], id: u16, ascii: &str) -> Option<String> {
    let k = keys
        .iter()
        .find(|k| k.id == id && k.location == Tag::GeoAsciiParamsTag.to_u16())?;
    let start = k.value as usize;
    let end = start + (k.count as usize);
    ascii
        .get(start..end.min(ascii.len()))
        .map(|s| s.trim_end_matches(['|', '\0']).to_string())
}

/// A unit's name for a message.
fn unit_name(code: u16) -> String {
    match code {
        9002 => "feet (EPSG unit 9002)".into(),
        9003 => "US survey feet (EPSG unit 9003)".into(),
        c if UNIT_FEET.contains(&c) => format!("feet (EPSG unit {c})"),
        c => format!("EPSG unit {c}"),
    }
}

/// True if a CRS's citation names feet as its unit ("... (ftUS)", "... feet").
fn cites_feet(citation: &str) -> bool {
    let c = citation.to_ascii_lowercase();
    c.contains("(ftus)")
        || c.contains("(ft)")
        || c.contains("feet")
        || c.contains(" foot")
        || c.contains("_ft")
}

/// A world file (`.tfw`, `.tifw`, `.wld` beside a TIFF; GDAL's `TFW=YES`, `PROFILE=BASELINE`):
/// six numbers, the pixel's x size, two rotation terms, its y size (negative: rows run
/// south), and the centre of the first pixel. The cell size [m], or why it is none.
pub fn world_file_cell(text: &str) -> Result<f64, String> {
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| "its world file holds something that is not a number".to_string())?;
    if v.len() != 6 {
        return Err(format!("its world file has {} numbers, not 6", v.len()));
    }
    let (sx, ry, rx, sy) = (v[0], v[1], v[2], v[3]);
    if ry != 0.0 || rx != 0.0 {
        return Err(
            "its world file rotates the grid: skidlab's grids are north-up; resample it \
             north-up with `gdalwarp -r bilinear IN.tif OUT.tif`"
                .into(),
        );
    }
    if !(sx > 0.0 && sy < 0.0) {
        return Err(format!(
            "its world file's pixel size {} × {} is not north-up (x > 0, y < 0): flip it with \
             `gdalwarp IN.tif OUT.tif`",
            short(sx),
            short(sy)
        ));
    }
    if (sx + sy).abs() > 1e-9 * sx {
        return Err(format!(
            "its cells are {} × {} m (world file), {}",
            short(sx),
            short(-sy),
            not_square(sx, -sy, "IN.tif")
        ));
    }
    Ok(sx)
}

/// The scale and offset of band 1 in GDAL's metadata (`GDAL_METADATA`, tag 42112:
/// `<Item name="SCALE" sample="0" role="scale">0.01</Item>`), which GDAL applies as
/// raw × scale + offset; `None` when it gives neither (a missing one is 1, or 0).
fn gdal_scale_offset(xml: &str) -> Option<(f64, f64)> {
    let item = |role: &str| -> Option<f64> {
        xml.split("<Item").skip(1).find_map(|it| {
            let head = it.split('>').next()?;
            let sample0 = !head.contains("sample=") || head.contains("sample=\"0\"");
            (head.contains(&format!("role=\"{role}\"")) && sample0)
                .then(|| it.split('>').nth(1)?.split('<').next()?.trim().parse().ok())
                .flatten()
        })
    };
    match (item("scale"), item("offset")) {
        (None, None) => None,
        (scale, offset) => Some((scale.unwrap_or(1.0), offset.unwrap_or(0.0))),
    }
}

/// The kind of sample a TIFF holds: for the nodata comparison, and whether it is a float.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SampleKind {
    F16,
    F32,
    F64,
    Int,
}

/// The values of a decoded image as f64, the kind of its samples, and the largest value of
/// its unsigned integer samples (None for signed integers and floats).
fn decoded(image: DecodingResult) -> (Vec<f64>, SampleKind, Option<f64>) {
    use SampleKind::Int;
    let ints = |v: Vec<f64>, max: Option<f64>| (v, Int, max);
    match image {
        DecodingResult::U8(v) => ints(v.into_iter().map(f64::from).collect(), Some(255.0)),
        DecodingResult::U16(v) => ints(v.into_iter().map(f64::from).collect(), Some(65535.0)),
        DecodingResult::U32(v) => ints(
            v.into_iter().map(f64::from).collect(),
            Some(f64::from(u32::MAX)),
        ),
        DecodingResult::U64(v) => ints(
            v.into_iter().map(|x| x as f64).collect(),
            Some(u64::MAX as f64),
        ),
        DecodingResult::I8(v) => ints(v.into_iter().map(f64::from).collect(), None),
        DecodingResult::I16(v) => ints(v.into_iter().map(f64::from).collect(), None),
        DecodingResult::I32(v) => ints(v.into_iter().map(f64::from).collect(), None),
        DecodingResult::I64(v) => ints(v.into_iter().map(|x| x as f64).collect(), None),
        DecodingResult::F16(v) => (
            v.into_iter().map(|x| x.to_f64()).collect(),
            SampleKind::F16,
            None,
        ),
        DecodingResult::F32(v) => (
            v.into_iter().map(f64::from).collect(),
            SampleKind::F32,
            None,
        ),
        DecodingResult::F64(v) => (v, SampleKind::F64, None),
    }
}

/// True if sample `v` is the file's nodata value `nodata`: GDAL writes the tag in decimal and
/// compares after casting to the band's type (a float32 band's −999.9 is the f32 nearest the
/// decimal, a float16 band's within half a unit of its 11-bit mantissa, an integer band's
/// nodata is rounded).
fn is_nodata(v: f64, nodata: f64, kind: SampleKind) -> bool {
    match kind {
        SampleKind::F16 => (v - nodata).abs() <= nodata.abs() * 2f64.powi(-11),
        SampleKind::F32 => v == nodata as f32 as f64,
        SampleKind::F64 => v == nodata,
        SampleKind::Int => v == nodata.round(),
    }
}

/// Reads a GeoTIFF DEM or a plain TIFF: one band of any sample type, any compression the
/// `tiff` crate decodes (LZW, Deflate, ZSTD, PackBits, with predictors), in strips or tiles. The
/// node spacing comes from the GeoTIFF pixel scale (or a north-up model transformation, or a
/// world file `world`: the text of a `.tfw` beside it): square cells in metres; a geographic
/// CRS (degrees), a unit other than the metre, rotated or non-square cells are refused with
/// the GDAL command that makes the file one skidlab reads. GDAL's band scale and offset are
/// applied. A TIFF with neither GeoTIFF tags nor a world file is a picture: unsigned integer
/// samples are divided by their largest value, as a PNG's (said in a warning).
pub fn read_tiff(bytes: Vec<u8>, world: Option<&str>) -> Result<DataGrid, String> {
    let unreadable = |e: tiff::TiffError| {
        let text = e.to_string();
        let hint = if text.contains("RGBPalette") {
            " (a palette image: expand it to its values, `gdal_translate -expand gray IN.tif \
             OUT.tif`)"
        } else if matches!(e, tiff::TiffError::UnsupportedError(_)) {
            " (a compression, such as LERC (34887), or a layout the Rust tiff \
             decoder does not read: rewrite it with `gdal_translate -co COMPRESS=DEFLATE \
             IN.tif OUT.tif`)"
        } else if text.contains("fill whole buffer")
            || text.contains("end code")
            || text.contains("unexpected end")
            || text.contains("UnexpectedEof")
        {
            " (the file ends before its image data does: truncated in a copy or a download?)"
        } else {
            ""
        };
        format!("not a TIFF file skidlab can read: {text}{hint}")
    };
    let mut d = Decoder::new(std::io::Cursor::new(bytes)).map_err(unreadable)?;
    // The 4-million-node limit is checked from the header, before anything is decoded;
    // 4 million f64 are 32 MB, inside the decoder's default limit of 256 MiB.
    let (w, h) = d.dimensions().map_err(unreadable)?;
    let (columns, rows) = (w as usize, h as usize);
    if columns.saturating_mul(rows) > MAX_GRID_NODES {
        return Err(format!(
            "{columns} × {rows} pixels: more than {MAX_GRID_NODES} nodes (crop or resample it, \
             e.g. `gdal_translate -outsize 50% 50%`)"
        ));
    }
    let color = d.colortype().map_err(unreadable)?;
    match color {
        tiff::ColorType::Gray(_) | tiff::ColorType::Multiband { num_samples: 1, .. } => {}
        other => {
            let bands = match other {
                tiff::ColorType::Multiband { num_samples, .. } => num_samples.to_string(),
                tiff::ColorType::RGB(_) | tiff::ColorType::YCbCr(_) | tiff::ColorType::Lab(_) => {
                    "3".into()
                }
                tiff::ColorType::GrayA(_) => "2".into(),
                tiff::ColorType::RGBA(_) | tiff::ColorType::CMYK(_) => "4".into(),
                _ => "several".into(),
            };
            return Err(format!(
                "{bands} bands per pixel ({other:?}): a heightfield or raster is one band of \
                 values; take the band that holds them, e.g. `gdal_translate -b 1 IN.tif OUT.tif`"
            ));
        }
    }
    let geo = GeoTags::read(&mut d).map_err(unreadable)?;
    let mut warnings: Vec<String> = Vec::new();
    let (cell, georeferenced) = match (geo.cell()?, world) {
        (Some(c), _) => (
            Some(FileCell {
                cell_m: c,
                from: "its GeoTIFF pixel scale",
            }),
            true,
        ),
        (None, Some(w)) => (
            Some(FileCell {
                cell_m: world_file_cell(w)?,
                from: "its world file",
            }),
            true,
        ),
        (None, None) => (None, !geo.is_plain()),
    };
    // Heights in feet are said by the heightfield's resolver, which knows whether
    // height_scale_m converts them (`DataGrid::heights_in_feet`).
    let heights_in_feet = geo.vertical_feet();
    if heights_in_feet.is_none()
        && let Some(v) = geo.vertical_units.filter(|&v| v != UNIT_METRE)
    {
        warnings.push(format!(
            "its heights are in {} and are taken as written",
            unit_name(v)
        ));
    }
    if geo.is_web_mercator() {
        warnings.push(
            "its CRS is Web Mercator (EPSG:3857), whose metres are not ground metres (a cell \
             is cos(latitude) times smaller on the ground: 0.67 at 48°); reproject it to UTM, \
             e.g. `gdalwarp -t_srs EPSG:326ZZ IN.tif OUT.tif`"
                .into(),
        );
    }
    let (mut values, kind, unsigned_max) = decoded(d.read_image().map_err(unreadable)?);
    let float = kind != SampleKind::Int;
    if values.len() != columns * rows {
        return Err(format!(
            "{} values decoded for {columns} × {rows} pixels",
            values.len()
        ));
    }
    let file_scale = geo.gdal_metadata.as_deref().and_then(gdal_scale_offset);
    let nodata = geo
        .nodata
        .as_deref()
        .map(str::trim)
        .filter(|s| !s.is_empty());
    let nodata_value = nodata.and_then(|s| s.parse::<f64>().ok());
    // The markers GIS tools write are taken as missing only in a georeferenced file with no
    // nodata value and no scale of its own (a scaled −9999 may be a height).
    let markers = georeferenced && nodata.is_none() && file_scale.is_none();
    for (k, &v) in values.iter().enumerate() {
        let missing = if v.is_nan() {
            Some("NaN".to_string())
        } else if nodata_value.is_some_and(|n| is_nodata(v, n, kind)) {
            Some(format!("{} (its GDAL nodata value)", short(v)))
        } else if float && !v.is_finite() {
            return Err(format!(
                "pixel {}: {} is not a finite number",
                pixel(k, columns),
                short(v)
            ));
        } else if markers && is_nodata_marker(v) {
            Some(format!("{} (a nodata marker)", short(v)))
        } else {
            None
        };
        if let Some(what) = missing {
            return Err(format!(
                "pixel {} is {what}, a missing value: a heightfield or raster has no holes; \
                 fill them (`gdal_fillnodata.py IN.tif OUT.tif`) or crop them away \
                 (`gdal_translate -srcwin`)",
                pixel(k, columns)
            ));
        }
    }
    if let Some((s, o)) = file_scale {
        for v in &mut values {
            *v = *v * s + o;
        }
        warnings.push(format!(
            "GDAL's band scale and offset are applied: value = raw × {} + {}",
            short(s),
            short(o)
        ));
    }
    if !georeferenced && unsigned_max.is_none() && !float {
        warnings.push(
            "a TIFF without GeoTIFF tags or a world file holding signed integers: taken as \
             written, in metres (if they are centimetres, `height_scale_m = 0.01`)"
                .into(),
        );
    }
    if !georeferenced && let Some(max) = unsigned_max {
        // A picture, as a PNG is: value over the largest value of the sample type.
        for v in &mut values {
            *v /= max;
        }
        warnings.push(format!(
            "a TIFF without GeoTIFF tags or a world file is read as a picture: value / {} × \
             height_scale_m (so height_scale_m is the height of the largest value); a DEM of \
             unsigned integers written without georeference is read so too",
            short(max)
        ));
    }
    Ok(DataGrid {
        columns,
        rows,
        values,
        warning: (!warnings.is_empty()).then(|| warnings.join("; ")),
        cell,
        file_scale,
        heights_in_feet,
    })
}

/// The GeoTIFF tags of a TIFF's first image.
#[derive(Debug, Default)]
struct GeoTags {
    pixel_scale: Option<Vec<f64>>,
    transformation: Option<Vec<f64>>,
    tiepoint: bool,
    model_type: Option<u16>,
    projected_cs: Option<u16>,
    linear_units: Option<u16>,
    vertical_cs: Option<u16>,
    vertical_units: Option<u16>,
    /// The horizontal CRS's citation (the part before " + " of a compound one).
    citation: String,
    /// The vertical CRS's citation (VerticalCitationGeoKey, or the part after " + ").
    vertical_citation: String,
    nodata: Option<String>,
    gdal_metadata: Option<String>,
}

impl GeoTags {
    fn read<R: std::io::Read + std::io::Seek>(d: &mut Decoder<R>) -> Result<Self, tiff::TiffError> {
        let f64s = |v: Option<tiff::decoder::ifd::Value>| v.and_then(|v| v.into_f64_vec().ok());
        let pixel_scale = f64s(d.find_tag(Tag::ModelPixelScaleTag)?);
        let transformation = f64s(d.find_tag(Tag::ModelTransformationTag)?);
        let tiepoint = d.find_tag(Tag::ModelTiepointTag)?.is_some();
        let nodata = d
            .find_tag(Tag::GdalNodata)?
            .and_then(|v| v.into_string().ok());
        let gdal_metadata = d
            .find_tag(Tag::Unknown(GDAL_METADATA_TAG))?
            .and_then(|v| v.into_string().ok());
        let dir = d
            .find_tag(Tag::GeoKeyDirectoryTag)?
            .and_then(|v| v.into_u16_vec().ok())
            .unwrap_or_default();
        let ascii = d
            .find_tag(Tag::GeoAsciiParamsTag)?
            .and_then(|v| v.into_string().ok())
            .unwrap_or_default();
        let keys = geo_keys(&dir);
        let full = [GT_CITATION, PROJ_CITATION]
            .iter()
            .filter_map(|&id| ascii_key(&keys, id, &ascii))
            .collect::<Vec<_>>()
            .join("; ");
        let (citation, compound_vertical) = match full.split_once(" + ") {
            Some((h, v)) => (h.to_string(), v.to_string()),
            None => (full, String::new()),
        };
        let vertical_citation = ascii_key(&keys, VERTICAL_CITATION, &ascii)
            .map(|v| format!("{v} {compound_vertical}"))
            .unwrap_or(compound_vertical);
        Ok(Self {
            pixel_scale,
            transformation,
            tiepoint,
            model_type: short_key(&keys, GT_MODEL_TYPE),
            projected_cs: short_key(&keys, PROJECTED_CS),
            linear_units: short_key(&keys, PROJ_LINEAR_UNITS),
            vertical_cs: short_key(&keys, VERTICAL_CS),
            vertical_units: short_key(&keys, VERTICAL_UNITS),
            citation,
            vertical_citation,
            nodata,
            gdal_metadata,
        })
    }

    /// No GeoTIFF tag at all: a picture.
    fn is_plain(&self) -> bool {
        self.pixel_scale.is_none()
            && self.transformation.is_none()
            && !self.tiepoint
            && self.model_type.is_none()
            && self.nodata.is_none()
    }

    /// Web Mercator, by its EPSG codes or its name.
    fn is_web_mercator(&self) -> bool {
        self.projected_cs
            .is_some_and(|c| c == 3857 || c == 3785 || c == 3587)
            || self
                .citation
                .to_ascii_lowercase()
                .contains("pseudo-mercator")
    }

    /// The heights' unit if it is a foot: VerticalUnitsGeoKey, else a vertical CRS in feet by
    /// its EPSG code (NAVD88 height in US survey feet 6360, in feet 8228) or its citation.
    fn vertical_feet(&self) -> Option<String> {
        if let Some(u) = self.vertical_units {
            return UNIT_FEET.contains(&u).then(|| unit_name(u));
        }
        if let Some(c) = self.vertical_cs.filter(|c| [6360, 8228, 6358].contains(c)) {
            return Some(format!("feet (vertical CRS EPSG:{c})"));
        }
        cites_feet(&self.vertical_citation)
            .then(|| format!("feet (\"{}\")", self.vertical_citation.trim()))
    }
    /// The node spacing [m], if the file gives one; an error for one skidlab cannot use.
    fn cell(&self) -> Result<Option<f64>, String> {
        let warp = warp_to_metres("IN.tif");
        let (sx, sy) = match (&self.pixel_scale, &self.transformation) {
            (Some(s), _) if s.len() >= 2 => (s[0], s[1]),
            (_, Some(m)) if m.len() >= 16 => {
                // A north-up transformation: [sx 0 0 x0; 0 -sy 0 y0; ...].
                if m[1] != 0.0 || m[4] != 0.0 {
                    return Err(format!(
                        "its model transformation rotates or shears the grid ({:.4}, {:.4} off \
                         the diagonal): skidlab's grids are north-up; resample it north-up with \
                         `gdalwarp -r bilinear IN.tif OUT.tif`",
                        m[1], m[4]
                    ));
                }
                if m[5] > 0.0 {
                    return Err(
                        "its rows run from the south (a positive y scale): skidlab reads the \
                         first row as the north edge; flip it north-up with `gdalwarp IN.tif \
                         OUT.tif`"
                            .into(),
                    );
                }
                (m[0], -m[5])
            }
            _ => return Ok(None),
        };
        if self.model_type == Some(MODEL_GEOGRAPHIC) {
            return Err(format!(
                "its cells are {} × {} degrees (a geographic CRS, latitude and longitude): \
                 reproject it to one in metres with {warp}",
                short(sx),
                short(sy)
            ));
        }
        if let Some(u) = self.linear_units.filter(|&u| u != UNIT_METRE) {
            return Err(format!(
                "its cells are {} × {} {}, not metres: reproject it to a CRS in metres with {warp}",
                short(sx),
                short(sy),
                unit_name(u)
            ));
        }
        // No unit key: a citation naming feet (the horizontal part of a compound CRS's).
        if self.linear_units.is_none() && cites_feet(&self.citation) {
            return Err(format!(
                "its cells are {} × {} in the units of \"{}\", which are feet, not metres: \
                 reproject it to a CRS in metres with {warp}",
                short(sx),
                short(sy),
                self.citation
            ));
        }
        if sx < 0.0 && sy.is_finite() {
            return Err(format!(
                "its columns run from the east (a negative x pixel scale, {}): skidlab reads \
                 the first column as the west edge; flip it with `gdalwarp IN.tif OUT.tif`",
                short(sx)
            ));
        }
        if !(sx.is_finite() && sx > 0.0 && sy.is_finite() && sy > 0.0) {
            return Err(format!(
                "its pixel scale {} × {} is no cell size",
                short(sx),
                short(sy)
            ));
        }
        if (sx - sy).abs() > 1e-9 * sx.max(sy) {
            return Err(format!(
                "its cells are {} × {} m, {}",
                short(sx),
                short(sy),
                not_square(sx, sy, "IN.tif")
            ));
        }
        Ok(Some(sx))
    }
}

/// The keys of an ESRI ASCII grid's header.
const ASC_KEYS: [&str; 10] = [
    "ncols",
    "nrows",
    "xllcorner",
    "xllcenter",
    "yllcorner",
    "yllcenter",
    "cellsize",
    "dx",
    "dy",
    "nodata_value",
];

/// The CRS of an ESRI grid's `.prj` (ESRI WKT, as GDAL writes it): a geographic one (cells in
/// degrees) or a projected one in another unit than the metre (its last `UNIT`, the linear
/// unit) is refused, as for a GeoTIFF.
fn check_prj(prj: &str) -> Result<(), String> {
    let t = prj.trim_start().to_ascii_uppercase();
    let warp = warp_to_metres("IN.asc");
    if t.starts_with("GEOGCS") || t.starts_with("GEOGCRS") {
        return Err(format!(
            "its .prj gives a geographic CRS (cells in degrees): reproject it to one in metres \
             with {warp}"
        ));
    }
    if (t.starts_with("PROJCS") || t.starts_with("PROJCRS"))
        && let Some(i) = prj.to_ascii_uppercase().rfind("UNIT[")
    {
        let unit = &prj[i + 5..];
        let mut parts = unit.splitn(2, ',');
        let name = parts.next().unwrap_or("").trim().trim_matches('"');
        let factor: Option<f64> = parts
            .next()
            .and_then(|f| f.split([']', ',']).next())
            .and_then(|f| f.trim().parse().ok());
        if let Some(f) = factor
            && (f - 1.0).abs() > 1e-9
        {
            return Err(format!(
                "its .prj gives the linear unit \"{name}\" ({} m), not the metre: reproject it \
                 to a CRS in metres with {warp}",
                short(f)
            ));
        }
    }
    Ok(())
}

/// Reads an ESRI ASCII grid (`.asc`; its text as [`super::files::csv_text`] gives it): a header of `key value` lines (`ncols`, `nrows`,
/// `xllcorner` or `xllcenter`, `yllcorner` or `yllcenter`, `cellsize` or `dx` and `dy`,
/// optionally `nodata_value`; keys in any case), then `nrows` × `ncols` values separated by
/// white space, the first row north. The corner is not used (see the module's note). `prj`,
/// the text of the `.prj` beside it, is checked for a CRS in metres ([`check_prj`]).
pub fn read_asc(text: &str, prj: Option<&str>) -> Result<DataGrid, String> {
    if let Some(p) = prj {
        check_prj(p)?;
    }
    let mut header: Vec<(String, f64, usize)> = Vec::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some(&(n, line)) = lines.peek() {
        let mut it = line.split_whitespace();
        let Some(key) = it.next() else {
            lines.next();
            continue;
        };
        // The first value (also one with a decimal comma, `0,5`, whose error is the data's).
        let numeric =
            key.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+' || c == '.');
        if numeric || key.parse::<f64>().is_ok() || key.eq_ignore_ascii_case("nan") {
            break;
        }
        let lower = key.to_ascii_lowercase();
        if !ASC_KEYS.contains(&lower.as_str()) {
            return Err(format!(
                "line {}: `{}` is not a key of an ESRI ASCII grid's header (ncols, nrows, \
                 xllcorner, yllcorner, cellsize, nodata_value)",
                n + 1,
                shown(key)
            ));
        }
        let value = it
            .next()
            .ok_or_else(|| format!("line {}: header key `{key}` has no value", n + 1))?;
        let v: f64 = value.parse().map_err(|_| {
            let hint = if value.contains(',') {
                " (a decimal comma? write 0.5, not 0,5)"
            } else {
                ""
            };
            format!(
                "line {}: `{key} {}`: the value is not a number{hint}",
                n + 1,
                shown(value)
            )
        })?;
        if let Some(extra) = it.next() {
            return Err(format!(
                "line {}: `{key}` has more than one value (`{}` after {})",
                n + 1,
                shown(extra),
                shown(value)
            ));
        }
        if let Some((_, _, first)) = header.iter().find(|h| h.0 == lower) {
            return Err(format!(
                "line {}: `{key}` is given twice (first at line {first})",
                n + 1
            ));
        }
        header.push((lower, v, n + 1));
        lines.next();
    }
    let get = |k: &str| header.iter().find(|h| h.0 == k).map(|h| (h.1, h.2));
    let count = |k: &str| -> Result<usize, String> {
        let (v, line) = get(k).ok_or_else(|| {
            format!(
                "the header has no `{k}`: not an ESRI ASCII grid (ncols, nrows, cellsize first)"
            )
        })?;
        if v.fract() != 0.0 || !(1.0..=1e9).contains(&v) {
            return Err(format!(
                "line {line}: {k} = {} must be a whole number >= 1",
                short(v)
            ));
        }
        Ok(v as usize)
    };
    let (columns, rows) = (count("ncols")?, count("nrows")?);
    if columns.saturating_mul(rows) > MAX_GRID_NODES {
        return Err(format!(
            "{columns} × {rows} values: more than {MAX_GRID_NODES} nodes"
        ));
    }
    let cell_m = match (get("cellsize"), get("dx"), get("dy")) {
        (Some((c, line)), _, _) => {
            if !(c.is_finite() && c > 0.0) {
                return Err(format!("line {line}: cellsize {} must be > 0", short(c)));
            }
            c
        }
        (None, Some((dx, line)), Some((dy, _))) => {
            if (dx - dy).abs() > 1e-9 * dx.abs().max(dy.abs()) || dx <= 0.0 {
                return Err(format!(
                    "line {line}: cells of dx = {} by dy = {}, {}",
                    short(dx),
                    short(dy),
                    not_square(dx, dy, "IN.asc")
                ));
            }
            dx
        }
        _ => return Err("the header has no `cellsize` (nor `dx` and `dy`)".into()),
    };
    let nodata = get("nodata_value").map(|h| h.0);
    let mut values = Vec::with_capacity(columns * rows);
    for (n, line) in lines {
        for token in line.split_whitespace() {
            let k = values.len();
            let v: f64 = token.parse().map_err(|_| {
                let hint = if token.contains(',') {
                    " (a decimal comma? write 0.5, not 0,5)"
                } else {
                    ""
                };
                format!("line {}: `{}` is not a number{hint}", n + 1, shown(token))
            })?;
            let place = || format!("line {} (value {} {})", n + 1, k + 1, pixel(k, columns));
            if nodata == Some(v) || v.is_nan() || is_nodata_marker(v) {
                return Err(format!(
                    "{}: `{token}` is a missing value (nodata): a heightfield or raster has no \
                     holes; fill them (`gdal_fillnodata.py IN.asc OUT.tif`) or crop them away",
                    place()
                ));
            }
            if !v.is_finite() {
                return Err(format!("{}: `{token}` is not a finite number", place()));
            }
            if k == columns * rows {
                return Err(format!(
                    "line {}: more values than ncols × nrows = {columns} × {rows}",
                    n + 1
                ));
            }
            values.push(v);
        }
    }
    if values.len() != columns * rows {
        return Err(format!(
            "{} values for ncols × nrows = {columns} × {rows}",
            values.len()
        ));
    }
    Ok(DataGrid {
        columns,
        rows,
        values,
        warning: None,
        cell: Some(FileCell {
            cell_m,
            from: "its cellsize",
        }),
        file_scale: None,
        heights_in_feet: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GDAL-written files (GDAL 3.10.3 through rasterio 1.4.4; `tests/fixtures/dem/make.py`,
    /// and `probe/gen_*.py` for those of the probe of 2026-12-24).
    fn path(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/dem")
            .join(name)
    }

    /// Read as `skidlab` reads it: by its ending, with its sidecars (.prj, .tfw).
    fn tif(name: &str) -> Result<DataGrid, String> {
        super::super::files::read_data_grid(&path(name))
    }

    fn asc(name: &str) -> Result<DataGrid, String> {
        super::super::files::read_data_grid(&path(name))
    }

    /// `scenarios/data/hillside.tif`'s heights (float32), row by row from the north.
    fn hillside() -> Vec<f64> {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios/data/hillside.tif");
        super::super::files::read_data_grid(&p)
            .expect("hillside")
            .values
    }

    /// The fixtures' heights: z = 0.01 c + 0.02 r at column c, row r from the north, as f32.
    fn heights_f32() -> Vec<f64> {
        (0..30)
            .flat_map(|r| (0..40).map(move |c| (0.01 * c as f64 + 0.02 * r as f64) as f32 as f64))
            .collect()
    }

    #[test]
    fn a_geotiff_dem_is_read_as_written_with_its_cell() {
        let g = tif("dem_f32_lzw_tiled.tif").expect("LZW, float predictor, 16 × 16 tiles");
        assert_eq!((g.columns, g.rows), (40, 30));
        assert_eq!(g.values, heights_f32());
        assert_eq!(
            g.cell,
            Some(FileCell {
                cell_m: 0.5,
                from: "its GeoTIFF pixel scale"
            })
        );
        assert_eq!(g.warning, None);
        // Row 0 is the north edge: the south-west node is the last row's first value.
        assert_eq!(g.south_west_values()[0], (0.02f64 * 29.0) as f32 as f64);
        // Deflate in strips of 8 rows (the last of 6), and the ESRI grid GDAL wrote of the same
        // values (20 digits of each f32): the same grid to the bit.
        let strips = tif("dem_f32_deflate_strips.tif").expect("deflate strips");
        assert_eq!(strips.values, g.values);
        // GDAL's COMPRESS=ZSTD (with the floating-point predictor, in tiles) likewise.
        let zstd = tif("dem_f32_zstd_tiled.tif").expect("ZSTD tiles");
        assert_eq!((zstd.columns, zstd.rows), (40, 30));
        assert_eq!(zstd.values, g.values);
        let a = asc("dem.asc").expect("ESRI grid");
        assert_eq!((a.columns, a.rows, a.values.clone()), (40, 30, g.values));
        assert_eq!(
            a.cell.map(|c| (c.cell_m, c.from)),
            Some((0.5, "its cellsize"))
        );
        // Big-endian f64 of the exact decimal heights.
        let be = tif("dem_f64_big_endian.tif").expect("big-endian f64");
        for (k, v) in be.values.iter().enumerate() {
            let (r, c) = ((k / 40) as f64, (k % 40) as f64);
            assert!((v - (0.01 * c + 0.02 * r)).abs() < 1e-12, "{k}: {v}");
        }
    }

    #[test]
    fn missing_cells_are_refused_at_their_pixel() {
        let e = tif("dem_i16_nodata.tif").expect_err("nodata -9999");
        assert!(
            e.contains("pixel (column 6, row 4 from the north) is -9999 (its GDAL nodata value)"),
            "{e}"
        );
        let e = tif("dem_f32_nan_nodata.tif").expect_err("NaN");
        assert!(
            e.contains("pixel (column 8, row 3 from the north) is NaN"),
            "{e}"
        );
        // GDAL's integer ESRI grid: 6 header lines, so row 4 is line 10.
        let e = asc("dem_nodata.asc").expect_err("nodata");
        assert!(
            e.contains(
                "line 10 (value 126 (column 6, row 4 from the north)): `-9999` is a missing value"
            ),
            "{e}"
        );
    }

    #[test]
    fn grids_skidlab_cannot_place_say_how_to_make_them_so() {
        for (name, needle) in [
            ("dem_geographic.tif", "a geographic CRS"),
            (
                "dem_feet.tif",
                "US survey feet (EPSG unit 9003), not metres",
            ),
            ("dem_nonsquare.tif", "its cells are 0.5 × 1 m, not square"),
            ("dem_rotated.tif", "rotates or shears the grid"),
            ("dem_rgb.tif", "3 bands per pixel"),
        ] {
            let e = tif(name).expect_err(name);
            assert!(e.contains(needle), "{name}: {e}");
            assert!(e.contains("gdal"), "{name} names no GDAL command: {e}");
        }
        let e = asc("dem_dxdy.asc").expect_err("dx, dy");
        assert!(e.contains("dx = 0.5 by dy = 1, not square"), "{e}");
        let e = read_tiff(b"II*\0garbage".to_vec(), None).expect_err("garbage");
        assert!(e.starts_with("not a TIFF file skidlab can read"), "{e}");
    }

    /// A TIFF without GeoTIFF tags is a picture: 16-bit values over 65535, no cell size.
    #[test]
    fn a_plain_tiff_is_read_as_a_picture() {
        let g = tif("plain_u16.tif").expect("plain");
        assert_eq!(g.cell, None);
        let w = g.warning.as_deref().unwrap_or_default();
        assert!(w.contains("read as a picture: value / 65535"), "{w}");
        assert_eq!(g.values[0], 0.0);
        assert_eq!(g.values[39], 1.0);
        assert!((g.values[20] - (20.0f64 * 65535.0 / 39.0).round() / 65535.0).abs() < 1e-15);
    }

    /// The probe of 2026-12-24 (GDAL-written): a float32 nodata of −999.9, GDAL's band scale
    /// and offset, a compound CRS with heights in US feet, a world file, Web Mercator, an
    /// east-to-west grid, and `.prj` files in feet and degrees.
    #[test]
    fn gdal_metadata_and_sidecars_are_read_as_gdal_reads_them() {
        // −999.9 is stored as the nearest f32; GDAL casts its tag so before comparing.
        let e = tif("probe/nodata_m999_9_onpath.tif").expect_err("nodata");
        assert!(
            e.contains("pixel (column 59, row 31 from the north) is -999.9000244140625 (its GDAL nodata value)"),
            "{e}"
        );
        // int16 centimetres with scale 0.01 (and offset 100): the heights of the hillside.
        let hill = hillside();
        for f in ["probe/i16_cm_scale001.tif", "probe/i16_scale001_off100.tif"] {
            let g = tif(f).expect(f);
            let worst = g
                .values
                .iter()
                .zip(&hill)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 0.005 + 1e-9, "{f}: {worst}");
            let w = g.warning.as_deref().unwrap_or_default();
            assert!(
                w.contains("band scale and offset are applied: value = raw × 0.01"),
                "{w}"
            );
        }
        // Heights in US feet of a compound CRS: the cells are metres, the heights are said.
        let g = tif("probe/compound_vert_ftus.tif").expect("compound");
        assert_eq!(g.cell.map(|c| c.cell_m), Some(0.1));
        assert_eq!(
            g.heights_in_feet.as_deref(),
            Some("feet (vertical CRS EPSG:6360)")
        );
        // PROFILE=BASELINE with TFW=YES (1 m cells, int16 decimetres around 3500): the cell
        // from the world file, the decimetres as written, not divided as a picture's.
        let g = tif("probe/baseline_i16_dm.tif").expect("world file");
        assert_eq!(
            g.cell.map(|c| (c.cell_m, c.from)),
            Some((1.0, "its world file"))
        );
        assert!(
            g.values
                .iter()
                .all(|v| v.fract() == 0.0 && (3400.0..3600.0).contains(v))
        );
        // A plain int16 TIFF holds heights as written, whatever their sign, and says so.
        let g = tif("probe/plain_i16_cm_neg.tif").expect("plain signed");
        assert!(g.values.iter().any(|&v| v < 0.0) && g.values.iter().any(|&v| v > 1.0));
        let w = g.warning.as_deref().unwrap_or_default();
        assert!(w.contains("signed integers: taken as written"), "{w}");
        assert_eq!(g.file_scale, None);
        assert_eq!(
            tif("probe/i16_scale001_off100.tif")
                .expect("scaled")
                .file_scale,
            Some((0.01, 100.0))
        );
        // Compressed files are named as such, whatever their ending.
        let dir = std::env::temp_dir().join(format!("skidlab-gz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp");
        std::fs::write(dir.join("g.asc"), [0x1f, 0x8b, 8, 0, 0, 0]).expect("write");
        let e = super::super::files::read_data_grid(&dir.join("g.asc")).expect_err("gzip");
        assert!(e.starts_with("a gzip-compressed file"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
        let g = tif("probe/epsg3857.tif").expect("web mercator");
        assert!(
            g.warning
                .as_deref()
                .unwrap_or_default()
                .contains("Web Mercator")
        );
        let e = tif("probe/xflip.tif").expect_err("east to west");
        assert!(e.contains("its columns run from the east"), "{e}");
        // An ESRI grid with GDAL's .prj: UTM metres read, feet and degrees refused.
        assert!(asc("dem.asc").is_ok());
        let dir = std::env::temp_dir().join(format!("skidlab-prj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp");
        for (prj, needle) in [
            ("gdal_feet.prj", "linear unit \"US survey foot\""),
            ("gdal_geographic.prj", "geographic CRS"),
        ] {
            std::fs::copy(path("dem.asc"), dir.join("g.asc")).expect("copy");
            std::fs::copy(path(&format!("probe/{prj}")), dir.join("g.prj")).expect("copy");
            let e = super::super::files::read_data_grid(&dir.join("g.asc")).expect_err(prj);
            assert!(e.contains(needle), "{prj}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn esri_headers_are_checked() {
        let grid = |h: &str| read_asc(&format!("{h}\n1 2\n3 4\n"), None);
        let ok = grid("NCOLS 2\nNROWS 2\nXLLCENTER 0\nYLLCENTER 0\nCELLSIZE 0.25").expect("ok");
        assert_eq!(ok.values, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(ok.cell.map(|c| c.cell_m), Some(0.25));
        let e = grid("ncols 2\nnrows 2\ncellsize 0").expect_err("zero cell");
        assert!(e.contains("cellsize 0 must be > 0"), "{e}");
        let e = grid("ncols 2\nnrows 3\ncellsize 1").expect_err("short");
        assert!(e.contains("4 values for ncols × nrows = 2 × 3"), "{e}");
        let e = grid("ncols 2.5\nnrows 2\ncellsize 1").expect_err("fraction");
        assert!(e.contains("ncols = 2.5 must be a whole number"), "{e}");
        let e = grid("ncols 2\nnrows 2\ncellsize 1\nprojection utm").expect_err("key");
        assert!(e.contains("`projection` is not a key"), "{e}");
        let e = grid("ncols 2\nnrows 2\ncellsize 0,5").expect_err("comma");
        assert!(e.contains("a decimal comma?"), "{e}");
        let e = grid("ncols 2 3\nnrows 2\ncellsize 1").expect_err("extra");
        assert!(e.contains("`ncols` has more than one value"), "{e}");
        let e = grid("ncols 2\nnrows 2\nncols 3\ncellsize 1").expect_err("twice");
        assert!(
            e.contains("`ncols` is given twice (first at line 1)"),
            "{e}"
        );
        let e = grid("\u{1f}\u{8b}\u{8}gz 2\nnrows 2").expect_err("binary");
        assert!(e.contains("`\\u{1f}"), "escaped: {e}");
        let e = read_asc("ncols 2\nnrows 1\ncellsize 1\n0,5 1,5\n", None).expect_err("comma");
        assert!(
            e.contains("line 4: `0,5` is not a number (a decimal comma?"),
            "{e}"
        );
        let cr = super::super::files::csv_text(b"ncols 2\rnrows 2\rcellsize 1\r1 2\r3 4\r");
        let lone_cr = read_asc(&cr.expect("text"), None).expect("CR");
        assert_eq!(lone_cr.values, [1.0, 2.0, 3.0, 4.0]);
        let e = grid("ncols 2\nnrows 2\ncellsize 1\nunits 3").expect_err("key");
        assert!(e.contains("`units` is not a key"), "{e}");
        let e = grid("nrows 2\ncellsize 1").expect_err("no ncols");
        assert!(e.contains("no `ncols`"), "{e}");
        let e = read_asc("ncols 2\nnrows 1\ncellsize 1\n1 2 3\n", None).expect_err("long");
        assert!(e.contains("more values than"), "{e}");
    }
}
