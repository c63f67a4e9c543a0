//! The figures.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::data::{MetricsSummary, Row, Run, reference_derivatives, runs};

/// Height of one row of the legend strip [px].
const LEGEND_ROW_PX: u32 = 22;
/// Width of one column of the legend strip [px].
const LEGEND_COL_PX: u32 = 300;

/// Pixel size of every figure (width, height).
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// Largest number of points drawn per line (longer series are thinned by a stride).
const MAX_POINTS: usize = 4000;
/// Smallest value drawn on a log axis.
const LOG_FLOOR: f64 = 1e-12;

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One polyline of a panel. Labels are not drawn in the panel: the figure has one legend
/// strip below its panels ([`Key`]), so no legend covers data.
struct Line {
    color: RGBColor,
    pts: Vec<(f64, f64)>,
    dashed: bool,
    /// The run stopped early: a cross marks its last point, where it stopped.
    stopped: bool,
}

/// One entry of a figure's legend strip.
struct Key {
    label: String,
    color: RGBColor,
    dashed: bool,
}

/// What every figure draws from: the runs, their summaries and the reference ζ*(t).
pub(crate) struct Figure<'a> {
    rs: Vec<Run<'a>>,
    m: &'a MetricsSummary,
    /// ζ*(t) over the whole scenario: the caller's samples, else those of the longest run.
    reference: Vec<(f64, [f64; 2])>,
}

impl<'a> Figure<'a> {
    /// Groups `rows` into runs; `reference` (t, ζ*) may be empty, and then the reference is
    /// that of the run with the latest last sample, so that it is drawn whole whenever one
    /// run completed.
    pub(crate) fn new(
        rows: &'a [Row],
        m: &'a MetricsSummary,
        reference: &[(f64, [f64; 2])],
    ) -> Self {
        let rs = runs(rows);
        let reference = if reference.is_empty() {
            rs.iter()
                .max_by(|a, b| last_t(a).total_cmp(&last_t(b)))
                .map(|r| r.rows.iter().map(|row| (row.t_s, row.ref_m)).collect())
                .unwrap_or_default()
        } else {
            reference.to_vec()
        };
        Self { rs, m, reference }
    }

    /// The time a run stopped early at (its last sample), `None` if it completed.
    fn stopped_at(&self, r: &Run<'_>) -> Option<f64> {
        self.m
            .run(r.plant, r.controller)
            .filter(|s| s.error.is_some())
            .map(|_| last_t(r))
    }

    /// The solid line of a run, in its colour, marked where it stopped.
    fn run_line(&self, r: &Run<'_>, pts: Vec<(f64, f64)>) -> Line {
        Line {
            color: run_color(r.plant, r.controller),
            pts,
            dashed: false,
            stopped: self.stopped_at(r).is_some(),
        }
    }

    /// The legend entry of a run: `plant / controller`, and where it stopped.
    fn run_key(&self, r: &Run<'_>) -> Key {
        let label = match self.stopped_at(r) {
            Some(t) => format!("{} — stopped at {t:.1} s (×)", run_label(r)),
            None => run_label(r),
        };
        Key {
            label,
            color: run_color(r.plant, r.controller),
            dashed: false,
        }
    }

    /// Legend entries of every run, then the reference if drawn.
    fn keys(&self, with_reference: bool) -> Vec<Key> {
        let mut keys: Vec<Key> = self.rs.iter().map(|r| self.run_key(r)).collect();
        if with_reference {
            keys.push(reference_key());
        }
        keys
    }

    /// The solid lines of the runs that `keep` keeps, each row drawn at `xy(row)`, then the
    /// dashed reference mapped by `reference` (drawn last so it stays visible).
    fn lines_with_reference(
        &self,
        keep: impl Fn(&Run<'_>) -> bool,
        xy: impl Fn(&Row) -> (f64, f64),
        reference: impl Fn(f64, [f64; 2]) -> (f64, f64),
    ) -> Vec<Line> {
        let mut lines = Vec::new();
        for r in self.rs.iter().filter(|r| keep(r)) {
            let pts = points(r.rows.iter().map(|row| xy(row)));
            lines.push(self.run_line(r, pts));
        }
        lines.push(self.reference_line(reference));
        lines
    }

    /// The dashed reference line, mapped by `f` from (t, ζ*).
    fn reference_line(&self, f: impl Fn(f64, [f64; 2]) -> (f64, f64)) -> Line {
        Line {
            color: REF_COLOR,
            pts: points(self.reference.iter().map(|&(t, p)| f(t, p))),
            dashed: true,
            stopped: false,
        }
    }
}

fn last_t(r: &Run<'_>) -> f64 {
    r.rows.last().map_or(f64::NEG_INFINITY, |row| row.t_s)
}

fn reference_key() -> Key {
    Key {
        label: "reference ζ*".into(),
        color: REF_COLOR,
        dashed: true,
    }
}

fn pe(e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot(e.to_string())
}

/// Colour of a run: [`skidlab_style::run_rgb`] (the same as in the rerun recording).
fn run_color(plant: &str, controller: &str) -> RGBColor {
    let [r, g, b] = skidlab_style::run_rgb(plant, controller);
    RGBColor(r, g, b)
}

const REF_COLOR: RGBColor = RGBColor(20, 20, 20);

fn thin(pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if pts.len() <= MAX_POINTS {
        return pts;
    }
    let stride = pts.len().div_ceil(MAX_POINTS);
    let last = pts.last().copied();
    let mut out: Vec<(f64, f64)> = pts.into_iter().step_by(stride).collect();
    if let Some(l) = last
        && out.last() != Some(&l)
    {
        out.push(l);
    }
    out
}

/// Finite (x, y) points, thinned.
fn points(it: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    thin(it.filter(|(x, y)| x.is_finite() && y.is_finite()).collect())
}

/// Number of x tick labels that fit a panel of `width` pixels.
fn x_ticks(width: u32) -> usize {
    (width / 70).clamp(3, 12) as usize
}

fn range(vals: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        let w = if lo.abs() > 1e-12 {
            0.1 * lo.abs()
        } else {
            1.0
        };
        return (lo - w, hi + w);
    }
    let p = pad * (hi - lo);
    (lo - p, hi + p)
}

/// Draws a panel with linear axes. `equal` makes one metre the same length on both axes.
fn linear_panel(
    area: &Area<'_>,
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[Line],
    equal: bool,
) -> Result<(), ReportError> {
    let (mut x0, mut x1) = range(lines.iter().flat_map(|l| l.pts.iter().map(|p| p.0)), 0.04);
    let (mut y0, mut y1) = range(lines.iter().flat_map(|l| l.pts.iter().map(|p| p.1)), 0.06);
    let (w, h) = area.dim_in_pixel();
    let (label_x, label_y) = (45u32, 70u32);
    if equal {
        // Plot area in pixels (caption ≈ 35 px, margins 10 px).
        let pw = f64::from(w.saturating_sub(label_y + 20).max(10));
        let ph = f64::from(h.saturating_sub(label_x + 55).max(10));
        let sx = (x1 - x0) / pw;
        let sy = (y1 - y0) / ph;
        if sx > sy {
            let c = 0.5 * (y0 + y1);
            let half = 0.5 * sx * ph;
            (y0, y1) = (c - half, c + half);
        } else {
            let c = 0.5 * (x0 + x1);
            let half = 0.5 * sy * pw;
            (x0, x1) = (c - half, c + half);
        }
    }
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(10)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_labels(x_ticks(w))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(pe)?;
    for l in lines {
        draw_line(&mut chart, l)?;
    }
    Ok(())
}

/// Draws a panel with a log y axis (values ≤ 0 are dropped).
fn log_panel(
    area: &Area<'_>,
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[Line],
) -> Result<(), ReportError> {
    let lines: Vec<Line> = lines
        .iter()
        .map(|l| Line {
            color: l.color,
            pts: l
                .pts
                .iter()
                .filter(|p| p.1 > 0.0)
                .map(|&(x, y)| (x, y.max(LOG_FLOOR)))
                .collect(),
            dashed: l.dashed,
            stopped: l.stopped,
        })
        .collect();
    let (x0, x1) = range(lines.iter().flat_map(|l| l.pts.iter().map(|p| p.0)), 0.02);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in &lines {
        for p in &l.pts {
            lo = lo.min(p.1);
            hi = hi.max(p.1);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (1e-6, 1.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf((hi.log10() + 1e-9).ceil()).max(lo * 10.0);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_labels(x_ticks(area.dim_in_pixel().0))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(pe)?;
    for l in &lines {
        let style = l.color.stroke_width(2);
        chart
            .draw_series(LineSeries::new(l.pts.iter().copied(), style))
            .map_err(pe)?;
        if let Some(&end) = l.pts.last().filter(|_| l.stopped) {
            chart
                .draw_series(std::iter::once(Cross::new(end, 7, l.color.stroke_width(3))))
                .map_err(pe)?;
        }
    }
    Ok(())
}

fn draw_line<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    l: &Line,
) -> Result<(), ReportError> {
    let style = l.color.stroke_width(2);
    if l.dashed {
        chart
            .draw_series(DashedLineSeries::new(l.pts.iter().copied(), 8, 6, style))
            .map_err(|e| pe(format!("{e:?}")))?;
    } else {
        chart
            .draw_series(LineSeries::new(l.pts.iter().copied(), style))
            .map_err(|e| pe(format!("{e:?}")))?;
    }
    if let Some(&end) = l.pts.last().filter(|_| l.stopped) {
        chart
            .draw_series(std::iter::once(Cross::new(end, 7, l.color.stroke_width(3))))
            .map_err(|e| pe(format!("{e:?}")))?;
    }
    Ok(())
}

/// Columns and rows of a legend strip of `keys` across `width` pixels: a column is as wide as
/// the longest label (about 7 px a character at the legend's 15 px font, plus the line
/// sample), at least [`LEGEND_COL_PX`].
fn legend_grid(keys: &[Key], width: u32) -> (usize, usize) {
    let longest = keys
        .iter()
        .map(|k| k.label.chars().count())
        .max()
        .unwrap_or(0) as u32;
    let col_px = (longest * 7 + 40).max(LEGEND_COL_PX);
    let n = keys.len();
    let cols = ((width / col_px) as usize).clamp(1, n.max(1));
    (cols, n.div_ceil(cols))
}

/// The figure's title, its panel area and, below it, the legend strip with `keys`.
fn new_root<'a>(
    path: &'a Path,
    title: &str,
    keys: &[Key],
) -> Result<(Area<'a>, Area<'a>), ReportError> {
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let inner = root.titled(title, ("sans-serif", 28)).map_err(pe)?;
    if keys.is_empty() {
        return Ok((root, inner));
    }
    let (w, h) = inner.dim_in_pixel();
    let (_, rows) = legend_grid(keys, w);
    let strip = (rows as u32 * LEGEND_ROW_PX + 12).min(h / 3);
    let (panels, legend) = inner.split_vertically(h - strip);
    draw_legend(&legend, keys)?;
    Ok((root, panels))
}

/// A figure of `layout` (rows, columns) panels under `title`, with the legend strip of
/// `keys`: `panel(k, area)` draws the k-th panel, row by row.
fn panel_figure(
    path: &Path,
    title: &str,
    keys: &[Key],
    layout: (usize, usize),
    mut panel: impl FnMut(usize, &Area<'_>) -> Result<(), ReportError>,
) -> Result<(), ReportError> {
    let (root, inner) = new_root(path, title, keys)?;
    for (k, area) in inner.split_evenly(layout).iter().enumerate() {
        panel(k, area)?;
    }
    root.present().map_err(pe)
}

/// Draws `keys` in columns: a short line in the run's colour (dashed for the reference),
/// then the label.
fn draw_legend(area: &Area<'_>, keys: &[Key]) -> Result<(), ReportError> {
    let (w, _) = area.dim_in_pixel();
    let (cols, rows) = legend_grid(keys, w);
    let col_w = (w as usize / cols) as i32;
    area.draw(&PathElement::new(
        vec![(10, 2), (w as i32 - 10, 2)],
        RGBColor(200, 200, 200),
    ))
    .map_err(pe)?;
    for (i, k) in keys.iter().enumerate() {
        let (c, r) = ((i / rows) as i32, (i % rows) as i32);
        let x = 20 + c * col_w;
        let y = 8 + r * LEGEND_ROW_PX as i32 + LEGEND_ROW_PX as i32 / 2;
        let style = k.color.stroke_width(3);
        if k.dashed {
            for s in 0..3 {
                area.draw(&PathElement::new(
                    vec![(x + s * 10, y), (x + s * 10 + 6, y)],
                    style,
                ))
                .map_err(pe)?;
            }
        } else {
            area.draw(&PathElement::new(vec![(x, y), (x + 26, y)], style))
                .map_err(pe)?;
        }
        area.draw(&Text::new(
            k.label.clone(),
            (x + 34, y - 8),
            ("sans-serif", 15).into_font().color(&BLACK),
        ))
        .map_err(pe)?;
    }
    Ok(())
}

fn run_label(r: &Run<'_>) -> String {
    format!("{} / {}", r.plant, r.controller)
}

fn plants<'a>(rs: &[Run<'a>]) -> Vec<&'a str> {
    distinct(rs.iter().map(|r| r.plant))
}

/// The controllers of the runs, each once, in order of first appearance.
fn controllers<'a>(rs: &[Run<'a>]) -> Vec<&'a str> {
    distinct(rs.iter().map(|r| r.controller))
}

fn distinct<'a>(names: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for n in names {
        if !out.contains(&n) {
            out.push(n);
        }
    }
    out
}

/// Fig. 2: D in the plane against the reference, one panel per plant.
pub(crate) fn fig2_xy(f: &Figure<'_>, path: &Path) -> Result<(), ReportError> {
    let ps = plants(&f.rs);
    let title = format!(
        "Fig. 2 — output point D in the plane against ζ* ({})",
        f.m.title()
    );
    panel_figure(
        path,
        &title,
        &f.keys(true),
        (1, ps.len().max(1)),
        |k, area| {
            // No run: one empty panel.
            let Some(plant) = ps.get(k) else {
                return Ok(());
            };
            let lines = f.lines_with_reference(
                |r| r.plant == *plant,
                |row| (row.zeta_m[0], row.zeta_m[1]),
                |_, p| (p[0], p[1]),
            );
            linear_panel(
                area,
                &format!("{plant} plant"),
                "x [m]",
                "y [m]",
                &lines,
                true,
            )
        },
    )
}

/// Fig. 3: x and y of D against time.
pub(crate) fn fig3_x_y_time(f: &Figure<'_>, path: &Path) -> Result<(), ReportError> {
    let title = format!("Fig. 3 — coordinates of D against time ({})", f.m.title());
    panel_figure(path, &title, &f.keys(true), (2, 1), |j, area| {
        let axis = ["x", "y"][j];
        let lines =
            f.lines_with_reference(|_| true, |row| (row.t_s, row.zeta_m[j]), |t, p| (t, p[j]));
        linear_panel(
            area,
            &format!("{axis} of D and of ζ*"),
            "t [s]",
            &format!("{axis} [m]"),
            &lines,
            false,
        )
    })
}

/// Fig. 4: errors of position and of its two estimated derivatives, log scale.
pub(crate) fn fig4_errors_log(f: &Figure<'_>, path: &Path) -> Result<(), ReportError> {
    let title = format!("Fig. 4 — tracking errors, log scale ({})", f.m.title());
    let titles = [
        ("|ζ − ζ*| (true D)", "[m]"),
        ("|ζ' estimated − ζ*'|", "[m/s]"),
        ("|ζ'' estimated − ζ*''|", "[m/s²]"),
    ];
    panel_figure(path, &title, &f.keys(false), (3, 1), |k, area| {
        let mut lines = Vec::new();
        for r in &f.rs {
            let (d1, d2) = reference_derivatives(&r.rows);
            let pts = r.rows.iter().enumerate().map(|(i, row)| {
                let v = match k {
                    0 => row.error_m,
                    1 => {
                        (row.zeta_d1_hat_m_s[0] - d1[i][0]).hypot(row.zeta_d1_hat_m_s[1] - d1[i][1])
                    }
                    _ => (row.zeta_d2_hat_m_s2[0] - d2[i][0])
                        .hypot(row.zeta_d2_hat_m_s2[1] - d2[i][1]),
                };
                (row.t_s, v)
            });
            lines.push(f.run_line(r, points(pts)));
        }
        log_panel(area, titles[k].0, "t [s]", titles[k].1, &lines)
    })
}

/// Fig. 5: adaptive gains K(t), one panel per gain.
pub(crate) fn fig5_gains(f: &Figure<'_>, path: &Path) -> Result<(), ReportError> {
    let has_gains = |r: &Run<'_>| {
        r.rows
            .iter()
            .any(|row| row.k_gain.iter().any(|g| g.is_finite()))
    };
    let keys: Vec<Key> =
        f.rs.iter()
            .filter(|r| has_gains(r))
            .map(|r| f.run_key(r))
            .collect();
    let title = if keys.is_empty() {
        // `robust`, the remedies and external controllers log no gains: say so once.
        format!(
            "Fig. 5 — no gains K(t) logged by {} (adaptive and state-feedback log them)",
            controllers(&f.rs).join(", ")
        )
    } else {
        format!("Fig. 5 — feedback gains K(t) per axis ({})", f.m.title())
    };
    let names = ["k_pos", "k_vel", "k_acc"];
    panel_figure(path, &title, &keys, (2, 3), |g, area| {
        let (axis, j) = (["x", "y"][g / 3], g % 3);
        let mut lines = Vec::new();
        for r in &f.rs {
            let pts = points(r.rows.iter().map(|row| (row.t_s, row.k_gain[g])));
            if pts.is_empty() {
                continue;
            }
            lines.push(f.run_line(r, pts));
        }
        let caption = if lines.is_empty() {
            format!("{} ({axis} axis): no gain logged", names[j])
        } else {
            format!("{} ({axis} axis)", names[j])
        };
        linear_panel(
            area,
            &caption,
            "t [s]",
            &format!("{} [-]", names[j]),
            &lines,
            false,
        )
    })
}

/// Plants compared: D in the plane and the error against time, every run; the legend gives
/// each run's final error, or where it stopped.
pub(crate) fn plants_compare(f: &Figure<'_>, path: &Path) -> Result<(), ReportError> {
    // A stopped run keeps `run_key`'s "stopped at" label (its reason is in metrics.json's
    // `stop_reason` and on stderr).
    let mut keys: Vec<Key> =
        f.rs.iter()
            .map(|r| {
                let mut k = f.run_key(r);
                let fin = f.m.run(r.plant, r.controller).and_then(|s| s.final_error_m);
                if let (None, Some(v)) = (f.stopped_at(r), fin) {
                    k.label = format!("{} (final {v:.2e} m)", run_label(r));
                }
                k
            })
            .collect();
    keys.push(reference_key());
    let (root, inner) = new_root(
        path,
        &format!(
            "Plants compared: {} ({})",
            plants(&f.rs).join(" vs "),
            f.m.title()
        ),
        &keys,
    )?;
    let (left, right) = inner.split_horizontally(FIGURE_SIZE.0 * 9 / 20);
    let mut xy = Vec::new();
    let mut err = Vec::new();
    for r in &f.rs {
        let pts = points(r.rows.iter().map(|row| (row.zeta_m[0], row.zeta_m[1])));
        xy.push(f.run_line(r, pts));
        let pts = points(r.rows.iter().map(|row| (row.t_s, row.error_m)));
        err.push(f.run_line(r, pts));
    }
    xy.push(f.reference_line(|_, p| (p[0], p[1])));
    linear_panel(&left, "D in the plane", "x [m]", "y [m]", &xy, true)?;
    log_panel(
        &right,
        "tracking error ‖ζ − ζ*‖",
        "t [s]",
        "‖ζ − ζ*‖ [m]",
        &err,
    )?;
    root.present().map_err(pe)
}
