//! The validity map of a sweep (`skidlab sweep` → `validity.png`): one panel per assumption and
//! one per controller, μ on the horizontal axis and the reference speed (or, for a sweep over
//! the ground, the slope angle or the roughness) on the vertical, each
//! grid case a coloured cell: where the assumption holds or is violated, where tracking
//! succeeds or fails.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::{ReportError, register_fonts};

/// Size of the validity map [px].
pub const VALIDITY_SIZE: (u32, u32) = (1600, 1000);

/// Assumptions drawn (sweep.csv columns `{name}_verdict`, where the file has them), with their
/// panel titles.
pub const VALIDITY_ASSUMPTIONS: [(&str, &str); 9] = [
    ("icr_admissible", "ICR inside (-l_r, l_f)"),
    ("static_loads", "loads near static"),
    ("no_longitudinal_slip", "no longitudinal slip"),
    ("bounded_residual", "|f_hat|^2 <= f+"),
    ("flat_ground", "flat ground"),
    ("prediction_planar_1s", "planar prediction, 1 s"),
    ("prediction_planar_level_1s", "level planar prediction, 1 s"),
    (
        "prediction_planar_local_1s",
        "local-slope planar prediction, 1 s",
    ),
    ("prediction_reduced_1s", "reduced prediction, 1 s"),
];

/// The vertical axis's column, in order of preference, with its axis title: a sweep over the
/// ground has its geometry column, any other the reference speed.
const Y_AXES: [(&str, &str); 3] = [
    ("slope_deg", "slope [deg]"),
    ("rough_rms_m", "RMS height [m]"),
    ("speed_m_s", "speed [m/s]"),
];

/// Final tracking error below which a controller "tracks" [m].
pub const TRACKS_M: f64 = 0.05;

/// Colour of one grid cell from its CSV row.
type CellColour = Box<dyn Fn(&[String]) -> RGBColor>;

fn pe(e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot(e.to_string())
}

const GREEN: RGBColor = RGBColor(46, 160, 67);
const RED: RGBColor = RGBColor(214, 39, 40);
const ORANGE: RGBColor = RGBColor(255, 160, 40);
const GREY: RGBColor = RGBColor(190, 190, 190);

/// The rows of a `sweep.csv` with the columns the map reads.
struct Sweep {
    /// Column names.
    header: Vec<String>,
    /// Every row, as text.
    rows: Vec<Vec<String>>,
    /// Index of the `mu` column.
    c_mu: usize,
    /// Index of the vertical axis's column (`slope_deg`, `rough_rms_m` or `speed_m_s`).
    c_v: usize,
    /// The vertical axis's title.
    y_desc: &'static str,
}

/// A number of a cell; NaN if it is none.
fn num(s: &str) -> f64 {
    s.parse::<f64>().unwrap_or(f64::NAN)
}

impl Sweep {
    /// Reads `sweep.csv`: its header, the μ and speed columns and at least one row.
    fn read(sweep_csv: &Path) -> Result<Self, ReportError> {
        let parse = |e: csv::Error| ReportError::Parse {
            path: sweep_csv.into(),
            message: e.to_string(),
        };
        let mut r = csv::Reader::from_path(sweep_csv).map_err(parse)?;
        let header: Vec<String> = r
            .headers()
            .map_err(parse)?
            .iter()
            .map(String::from)
            .collect();
        let col = |name: &str| header.iter().position(|h| h == name);
        let y = Y_AXES
            .iter()
            .find_map(|(name, desc)| col(name).map(|i| (i, *desc)));
        let (Some(c_mu), Some((c_v, y_desc))) = (col("mu"), y) else {
            return Err(ReportError::Parse {
                path: sweep_csv.into(),
                message: "no `mu` / `speed_m_s` column".into(),
            });
        };
        let mut rows: Vec<Vec<String>> = Vec::new();
        for rec in r.records() {
            rows.push(rec.map_err(parse)?.iter().map(String::from).collect());
        }
        if rows.is_empty() {
            return Err(ReportError::Empty);
        }
        Ok(Self {
            header,
            rows,
            c_mu,
            c_v,
            y_desc,
        })
    }

    /// The index of a column.
    fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The panels: one per assumption (its verdict), then one per controller (its final
    /// tracking error), each with its title and the colour of a row's cell.
    fn panels(&self) -> Vec<(String, CellColour)> {
        let mut specs: Vec<(String, CellColour)> = Vec::new();
        for (name, label) in VALIDITY_ASSUMPTIONS {
            let Some(c) = self.col(&format!("{name}_verdict")) else {
                continue;
            };
            let c = Some(c);
            specs.push((
                label.to_string(),
                Box::new(move |r: &[String]| match c.map(|i| r[i].as_str()) {
                    Some("holds") => GREEN,
                    Some("violated") => RED,
                    _ => GREY,
                }),
            ));
        }
        let controllers = self.header.iter().enumerate().filter_map(|(i, h)| {
            h.strip_prefix("final_error_")
                .and_then(|s| s.strip_suffix("_m"))
                .map(|c| (c.to_string(), i))
        });
        for (ctl, i) in controllers {
            specs.push((
                format!("tracking: {ctl} (final error)"),
                Box::new(move |r: &[String]| {
                    let e = num(&r[i]);
                    if !e.is_finite() {
                        GREY
                    } else if e < TRACKS_M {
                        GREEN
                    } else if e < 10.0 * TRACKS_M {
                        ORANGE
                    } else {
                        RED
                    }
                }),
            ));
        }
        specs
    }
}

/// The grid of a sweep: its distinct μ and speeds and their spacings.
struct Grid {
    mus: Vec<f64>,
    vs: Vec<f64>,
    dmu: f64,
    dv: f64,
}

impl Grid {
    /// The grid of the rows' μ and speed values.
    fn of(sweep: &Sweep) -> Self {
        let mus: Vec<f64> = dedup(sweep.rows.iter().map(|r| num(&r[sweep.c_mu])));
        let vs: Vec<f64> = dedup(sweep.rows.iter().map(|r| num(&r[sweep.c_v])));
        let step = |v: &[f64]| {
            if v.len() > 1 {
                (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64
            } else {
                0.1
            }
        };
        let (dmu, dv) = (step(&mus), step(&vs));
        Self { mus, vs, dmu, dv }
    }
}

/// Draws one panel: a cell per row at its (μ, speed), coloured by `color`.
fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    label: &str,
    color: &CellColour,
    sweep: &Sweep,
    g: &Grid,
) -> Result<(), ReportError> {
    let (mus, vs, dmu, dv) = (&g.mus, &g.vs, g.dmu, g.dv);
    let mut ch = ChartBuilder::on(area)
        .caption(label, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(52)
        .build_cartesian_2d(
            (mus[0] - dmu / 2.0)..(mus[mus.len() - 1] + dmu / 2.0),
            (vs[0] - dv / 2.0)..(vs[vs.len() - 1] + dv / 2.0),
        )
        .map_err(pe)?;
    ch.configure_mesh()
        .disable_mesh()
        .x_desc("μ [-]")
        .y_desc(sweep.y_desc)
        .x_labels(6)
        .y_labels(6)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(pe)?;
    ch.draw_series(sweep.rows.iter().map(|r| {
        let (m, v) = (num(&r[sweep.c_mu]), num(&r[sweep.c_v]));
        Rectangle::new(
            [
                (m - 0.48 * dmu, v - 0.48 * dv),
                (m + 0.48 * dmu, v + 0.48 * dv),
            ],
            color(r).filled(),
        )
    }))
    .map_err(pe)?;
    Ok(())
}

/// Draws the legend of the four colours in a row.
fn draw_legend(
    legend_area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
) -> Result<(), ReportError> {
    let items: [(&str, RGBColor); 5] = [
        ("holds / tracks (< 5 cm)", GREEN),
        ("tracks loosely (5-50 cm)", ORANGE),
        ("violated / fails (> 50 cm)", RED),
        ("not evaluated / diverged", GREY),
        ("", WHITE),
    ];
    let w = legend_area.dim_in_pixel().0 as i32;
    for (k, (text, c)) in items.iter().enumerate().filter(|(_, (t, _))| !t.is_empty()) {
        let x = 40 + k as i32 * (w - 80) / 4;
        legend_area
            .draw(&Rectangle::new([(x, 15), (x + 24, 37)], c.filled()))
            .map_err(pe)?;
        legend_area
            .draw(&Text::new(
                text.to_string(),
                (x + 32, 16),
                ("sans-serif", 18),
            ))
            .map_err(pe)?;
    }
    Ok(())
}

/// Reads `sweep.csv` and writes the map to `out_png`.
pub fn write_validity_map(sweep_csv: &Path, out_png: &Path) -> Result<PathBuf, ReportError> {
    let sweep = Sweep::read(sweep_csv)?;
    let grid = Grid::of(&sweep);
    let specs = sweep.panels();
    register_fonts()?;
    let root = BitMapBackend::new(out_png, VALIDITY_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let (title, body) = root.split_vertically(60);
    title
        .titled(
            &format!("Validity map: where the model's assumptions hold and where tracking fails ({} cases)", sweep.rows.len()),
            ("sans-serif", 26),
        )
        .map_err(pe)?;
    let (panel_area, legend_area) = body.split_vertically(body.dim_in_pixel().1 - 50);
    let ncols = 4usize;
    let nrows = specs.len().div_ceil(ncols);
    let panels = panel_area.split_evenly((nrows, ncols));
    for ((label, color), area) in specs.iter().zip(panels.iter()) {
        draw_panel(area, label, color, &sweep, &grid)?;
    }
    draw_legend(&legend_area)?;
    root.present().map_err(pe)?;
    Ok(out_png.to_path_buf())
}

fn dedup(it: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = it.filter(|x| x.is_finite()).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}
