//! PNG figures of a skidlab run directory (`timeseries.csv` + `metrics.json`), drawn with
//! plotters' bitmap backend. Every figure is [`FIGURE_SIZE`] = 1200 × 800 pixels, with a
//! title, axes with units and a legend:
//!
//! | file | what |
//! |---|---|
//! | `fig2_xy.png` | D in the plane against the reference ζ*, one panel per plant, one line per controller |
//! | `fig3_x_y_time.png` | x and y of D against time, every run, with ζ* |
//! | `fig4_errors_log.png` | \|ζ − ζ*\|, \|ζ̂' − ζ*'\|, \|ζ̂'' − ζ*''\| against time, log scale |
//! | `fig5_gains.png` | the six gains K(t) (k_pos, k_vel, k_acc per axis) |
//! | `plants_compare.png` | every plant and controller: D in the plane, and the error against time (log) |
//!
//! No legend is drawn over data: each figure has one legend strip below its panels. A run that
//! stopped early (its `metrics.json` entry has an `error`) ends in a cross (×) where it stopped,
//! and its legend entry says when (and, in `plants_compare.png`, why). The reference ζ* is drawn
//! over the whole scenario: from the samples the caller passes
//! ([`write_report_with_reference`]), else from the run with the latest last sample.
//!
//! ζ*' and ζ*'' come from the CSV columns `ref_d1_{x,y}_m_s` and `ref_d2_{x,y}_m_s2` when the
//! file has them, else from central differences of the sampled reference.
//!
//! Text is drawn with plotters' `ab_glyph` feature and DejaVu Sans embedded from the `dejavu`
//! crate, so no system font or fontconfig is needed.

mod data;
mod figures;
pub mod validity;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub use data::{MetricsSummary, Row, RunSummary, read_metrics, read_timeseries};
pub use figures::FIGURE_SIZE;
pub use validity::{VALIDITY_SIZE, write_validity_map};

/// File names of the figures, in the order [`write_report`] returns them.
pub const FIGURES: [&str; 5] = [
    "fig2_xy.png",
    "fig3_x_y_time.png",
    "fig4_errors_log.png",
    "fig5_gains.png",
    "plants_compare.png",
];

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An input file is malformed.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The time series has no row.
    #[error("no rows to plot")]
    Empty,
    /// The embedded font could not be loaded.
    #[error("cannot load the embedded font")]
    Font,
    /// Drawing or encoding failed.
    #[error("cannot draw the figure: {0}")]
    Plot(String),
}

impl ReportError {
    fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Registers DejaVu Sans as plotters' `sans-serif` (once per process).
fn register_fonts() -> Result<(), ReportError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        use plotters::style::FontStyle;
        let r = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        )
        .and_then(|()| {
            plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
        });
        r.is_ok()
    });
    if ok { Ok(()) } else { Err(ReportError::Font) }
}

/// Reads `timeseries_csv` and `metrics_json` and writes the figures of [`FIGURES`] into
/// `out_dir` (created if missing). Returns the paths written, in [`FIGURES`] order.
pub fn write_report(
    timeseries_csv: &Path,
    metrics_json: &Path,
    out_dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    write_report_with_reference(timeseries_csv, metrics_json, &[], out_dir)
}

/// [`write_report`] with the reference ζ* sampled over the whole scenario as (t [s], ζ* [m]),
/// so that it is drawn whole even where every run stopped early.
pub fn write_report_with_reference(
    timeseries_csv: &Path,
    metrics_json: &Path,
    reference: &[(f64, [f64; 2])],
    out_dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let rows = read_timeseries(timeseries_csv)?;
    let metrics = read_metrics(metrics_json)?;
    draw_all(&rows, &metrics, reference, out_dir)
}

/// Writes the figures from rows already in memory.
pub fn write_report_rows(
    rows: &[Row],
    metrics: &MetricsSummary,
    out_dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    draw_all(rows, metrics, &[], out_dir)
}

fn draw_all(
    rows: &[Row],
    metrics: &MetricsSummary,
    reference: &[(f64, [f64; 2])],
    out_dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    if rows.is_empty() {
        return Err(ReportError::Empty);
    }
    register_fonts()?;
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    let figure = figures::Figure::new(rows, metrics, reference);
    type Fig = fn(&figures::Figure<'_>, &Path) -> Result<(), ReportError>;
    let figs: [Fig; 5] = [
        figures::fig2_xy,
        figures::fig3_x_y_time,
        figures::fig4_errors_log,
        figures::fig5_gains,
        figures::plants_compare,
    ];
    let mut out = Vec::with_capacity(figs.len());
    for (name, fig) in FIGURES.iter().zip(figs) {
        let path = out_dir.join(name);
        fig(&figure, &path)?;
        out.push(path);
    }
    Ok(out)
}
