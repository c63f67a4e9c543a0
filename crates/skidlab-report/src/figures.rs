//! The figures.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::data::{MetricsSummary, Row, Run, reference_derivatives, runs};

/// Pixel size of every figure (width, height).
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// Largest number of points drawn per line (longer series are thinned by a stride).
const MAX_POINTS: usize = 4000;
/// Smallest value drawn on a log axis.
const LOG_FLOOR: f64 = 1e-12;

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// What drawing a figure gives.
type Drawn = Result<(), ReportError>;

/// One polyline of a panel.
struct Line {
    label: String,
    color: RGBColor,
    pts: Vec<(f64, f64)>,
    dashed: bool,
}

fn pe(e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot(e.to_string())
}

/// Colour of a run: [`skidlab_style::run_rgb`] (the same as in the rerun recording).
fn run_color(plant: &str, controller: &str) -> RGBColor {
    let [r, g, b] = skidlab_style::run_rgb(plant, controller);
    RGBColor(r, g, b)
}

/// The solid line of a run, in its colour.
fn run_line(r: &Run<'_>, label: String, pts: Vec<(f64, f64)>) -> Line {
    Line {
        label,
        color: run_color(r.plant, r.controller),
        pts,
        dashed: false,
    }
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
    legend: SeriesLabelPosition,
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
    if lines.iter().any(|l| !l.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(legend)
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .draw()
            .map_err(pe)?;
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
    legend: SeriesLabelPosition,
) -> Result<(), ReportError> {
    let lines: Vec<Line> = lines
        .iter()
        .map(|l| Line {
            label: l.label.clone(),
            color: l.color,
            pts: l
                .pts
                .iter()
                .filter(|p| p.1 > 0.0)
                .map(|&(x, y)| (x, y.max(LOG_FLOOR)))
                .collect(),
            dashed: l.dashed,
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
            .map_err(pe)?
            .label(l.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    if lines.iter().any(|l| !l.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(legend)
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .draw()
            .map_err(pe)?;
    }
    Ok(())
}

fn draw_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    l: &Line,
) -> Result<(), ReportError> {
    let style = l.color.stroke_width(2);
    let anno = if l.dashed {
        chart
            .draw_series(DashedLineSeries::new(l.pts.iter().copied(), 8, 6, style))
            .map_err(|e| pe(format!("{e:?}")))?
    } else {
        chart
            .draw_series(LineSeries::new(l.pts.iter().copied(), style))
            .map_err(|e| pe(format!("{e:?}")))?
    };
    if !l.label.is_empty() {
        anno.label(l.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    Ok(())
}

/// A white figure at `path` titled `title (the runs' title)`: the whole area and the area
/// below the title.
fn new_root<'a>(
    path: &'a Path,
    title: &str,
    m: &MetricsSummary,
) -> Result<(Area<'a>, Area<'a>), ReportError> {
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let title = format!("{title} ({})", m.title());
    let inner = root.titled(&title, ("sans-serif", 28)).map_err(pe)?;
    Ok((root, inner))
}

/// A figure of `grid` (rows, columns) panels under the title of [`new_root`]: `draw(k, area)`
/// draws panel k (row-major).
fn panels_figure(
    path: &Path,
    title: &str,
    m: &MetricsSummary,
    grid: (usize, usize),
    mut draw: impl FnMut(usize, &Area<'_>) -> Result<(), ReportError>,
) -> Result<(), ReportError> {
    let (root, inner) = new_root(path, title, m)?;
    for (k, area) in inner.split_evenly(grid).iter().enumerate() {
        draw(k, area)?;
    }
    root.present().map_err(pe)
}

fn run_label(r: &Run<'_>) -> String {
    format!("{} / {}", r.plant, r.controller)
}

/// One line per run (its label, a point per row), then the reference of the longest run,
/// drawn last so that it stays visible.
fn tracked_lines(
    runs: &[&Run<'_>],
    label: impl Fn(&Run<'_>) -> String,
    xy: impl Fn(&Row) -> (f64, f64),
    ref_xy: impl Fn(&Row) -> (f64, f64),
) -> Vec<Line> {
    let mut lines: Vec<Line> = runs
        .iter()
        .map(|r| run_line(r, label(r), points(r.rows.iter().map(|row| xy(row)))))
        .collect();
    if let Some(longest) = runs.iter().max_by_key(|r| r.rows.len()) {
        lines.push(reference_line(longest, ref_xy));
    }
    lines
}

fn reference_line(r: &Run<'_>, f: impl Fn(&Row) -> (f64, f64)) -> Line {
    Line {
        label: "reference ζ*".into(),
        color: REF_COLOR,
        pts: points(r.rows.iter().map(|row| f(row))),
        dashed: true,
    }
}

fn plants<'a>(rs: &[Run<'a>]) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for r in rs {
        if !out.contains(&r.plant) {
            out.push(r.plant);
        }
    }
    out
}

/// Fig. 2: D in the plane against the reference, one panel per plant.
pub(crate) fn fig2_xy(rows: &[Row], m: &MetricsSummary, path: &Path) -> Drawn {
    let rs = runs(rows);
    let ps = plants(&rs);
    let title = "Fig. 2 — output point D in the plane against ζ*";
    panels_figure(path, title, m, (1, ps.len().max(1)), |k, area| {
        let Some(plant) = ps.get(k) else {
            return Ok(());
        };
        let mine: Vec<&Run<'_>> = rs.iter().filter(|r| r.plant == *plant).collect();
        let lines = tracked_lines(
            &mine,
            |r| r.controller.to_string(),
            |row| (row.zeta_m[0], row.zeta_m[1]),
            |row| (row.ref_m[0], row.ref_m[1]),
        );
        linear_panel(
            area,
            &format!("{plant} plant"),
            "x [m]",
            "y [m]",
            &lines,
            true,
            SeriesLabelPosition::LowerRight,
        )
    })
}

/// Fig. 3: x and y of D against time.
pub(crate) fn fig3_x_y_time(rows: &[Row], m: &MetricsSummary, path: &Path) -> Drawn {
    let rs = runs(rows);
    let all: Vec<&Run<'_>> = rs.iter().collect();
    let title = "Fig. 3 — coordinates of D against time";
    panels_figure(path, title, m, (2, 1), |j, area| {
        let axis = ["x", "y"][j];
        let lines = tracked_lines(
            &all,
            run_label,
            |row| (row.t_s, row.zeta_m[j]),
            |row| (row.t_s, row.ref_m[j]),
        );
        linear_panel(
            area,
            &format!("{axis} of D and of ζ*"),
            "t [s]",
            &format!("{axis} [m]"),
            &lines,
            false,
            SeriesLabelPosition::UpperRight,
        )
    })
}

/// Fig. 4: errors of position and of its two estimated derivatives, log scale.
pub(crate) fn fig4_errors_log(rows: &[Row], m: &MetricsSummary, path: &Path) -> Drawn {
    let rs = runs(rows);
    let titles = [
        ("|ζ − ζ*| (true D)", "[m]"),
        ("|ζ' estimated − ζ*'|", "[m/s]"),
        ("|ζ'' estimated − ζ*''|", "[m/s²]"),
    ];
    let title = "Fig. 4 — tracking errors, log scale";
    panels_figure(path, title, m, (3, 1), |k, area| {
        let mut lines = Vec::new();
        for r in &rs {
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
            lines.push(run_line(r, run_label(r), points(pts)));
        }
        log_panel(
            area,
            titles[k].0,
            "t [s]",
            titles[k].1,
            &lines,
            SeriesLabelPosition::UpperRight,
        )
    })
}

/// Fig. 5: adaptive gains K(t), one panel per gain.
pub(crate) fn fig5_gains(rows: &[Row], m: &MetricsSummary, path: &Path) -> Drawn {
    let rs = runs(rows);
    let names = ["k_pos", "k_vel", "k_acc"];
    let title = "Fig. 5 — feedback gains K(t) per axis";
    panels_figure(path, title, m, (2, 3), |g, area| {
        let (axis, j) = (["x", "y"][g / 3], g % 3);
        let mut lines = Vec::new();
        for r in &rs {
            let pts = points(r.rows.iter().map(|row| (row.t_s, row.k_gain[g])));
            if pts.is_empty() {
                continue;
            }
            lines.push(run_line(r, run_label(r), pts));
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
            SeriesLabelPosition::LowerRight,
        )
    })
}

/// Plants compared: D in the plane and the error against time, every run.
pub(crate) fn plants_compare(rows: &[Row], m: &MetricsSummary, path: &Path) -> Drawn {
    let rs = runs(rows);
    let (root, inner) = new_root(path, "Plants compared: rapier vs planar vs reduced", m)?;
    let (left, right) = inner.split_horizontally(FIGURE_SIZE.0 * 9 / 20);
    let mut xy = Vec::new();
    let mut err = Vec::new();
    for r in &rs {
        let pts = points(r.rows.iter().map(|row| (row.zeta_m[0], row.zeta_m[1])));
        xy.push(run_line(r, run_label(r), pts));
        let fin = m
            .run(r.plant, r.controller)
            .and_then(|s| s.final_error_m)
            .map(|v| format!(" (final {v:.2e} m)"))
            .unwrap_or_default();
        let pts = points(r.rows.iter().map(|row| (row.t_s, row.error_m)));
        err.push(run_line(r, format!("{}{fin}", run_label(r)), pts));
    }
    if let Some(longest) = rs.iter().max_by_key(|r| r.rows.len()) {
        xy.push(reference_line(longest, |r| (r.ref_m[0], r.ref_m[1])));
    }
    linear_panel(
        &left,
        "D in the plane",
        "x [m]",
        "y [m]",
        &xy,
        true,
        SeriesLabelPosition::LowerRight,
    )?;
    log_panel(
        &right,
        "tracking error ‖ζ − ζ*‖",
        "t [s]",
        "‖ζ − ζ*‖ [m]",
        &err,
        SeriesLabelPosition::UpperRight,
    )?;
    root.present().map_err(pe)
}
