//! Reading `timeseries.csv` and `metrics.json`.

use std::collections::HashMap;
use std::path::Path;

use serde::Deserialize;

use crate::ReportError;

/// One row of `timeseries.csv`. Columns a file lacks, and empty or `NaN` cells, are NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// t [s].
    pub t_s: f64,
    /// Plant name.
    pub plant: String,
    /// Controller name.
    pub controller: String,
    /// ζ: true output point D (x, y) [m].
    pub zeta_m: [f64; 2],
    /// ζ* (x, y) [m].
    pub ref_m: [f64; 2],
    /// ‖ζ − ζ*‖ [m].
    pub error_m: f64,
    /// ζ̂' (x, y) [m/s].
    pub zeta_d1_hat_m_s: [f64; 2],
    /// ζ̂'' (x, y) [m/s²].
    pub zeta_d2_hat_m_s2: [f64; 2],
    /// ζ*' (x, y) [m/s], if the file has `ref_d1_x_m_s`, `ref_d1_y_m_s`.
    pub ref_d1_m_s: [f64; 2],
    /// ζ*'' (x, y) [m/s²], if the file has `ref_d2_x_m_s2`, `ref_d2_y_m_s2`.
    pub ref_d2_m_s2: [f64; 2],
    /// K(t): k_x_pos, k_x_vel, k_x_acc, k_y_pos, k_y_vel, k_y_acc.
    pub k_gain: [f64; 6],
}

/// What the figures use of `metrics.json`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct MetricsSummary {
    /// Scenario name.
    #[serde(default)]
    pub name: Option<String>,
    /// Scenario path.
    #[serde(default)]
    pub scenario: Option<String>,
    /// One entry per run.
    #[serde(default)]
    pub runs: Vec<RunSummary>,
}

/// One run of `metrics.json`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct RunSummary {
    /// Plant name.
    pub plant: String,
    /// Controller name.
    pub controller: String,
    /// d0 [m].
    #[serde(default)]
    pub d0_m: Option<f64>,
    /// RMS error [m].
    #[serde(default)]
    pub rms_error_m: Option<f64>,
    /// Largest error over the last 10 s [m].
    #[serde(default)]
    pub final_error_m: Option<f64>,
    /// Divergence diagnostic.
    #[serde(default)]
    pub error: Option<String>,
    /// Why the run stopped early, in one human line (`tilt 60.1° > 60°`), if it did.
    #[serde(default)]
    pub stop_reason: Option<String>,
}

impl MetricsSummary {
    /// The run of a plant and controller.
    pub fn run(&self, plant: &str, controller: &str) -> Option<&RunSummary> {
        self.runs
            .iter()
            .find(|r| r.plant == plant && r.controller == controller)
    }

    /// A title: the scenario name, else its path, else `skidlab`.
    pub fn title(&self) -> String {
        self.name
            .clone()
            .or_else(|| self.scenario.clone())
            .unwrap_or_else(|| "skidlab".to_string())
    }
}

/// Reads `metrics.json`.
pub fn read_metrics(path: &Path) -> Result<MetricsSummary, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|e| ReportError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| ReportError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Reads `timeseries.csv` (columns by header name; `t_s`, `plant`, `controller` required).
pub fn read_timeseries(path: &Path) -> Result<Vec<Row>, ReportError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .map_err(|e| ReportError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let parse_err = |message: String| ReportError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let headers = rdr.headers().map_err(|e| parse_err(e.to_string()))?.clone();
    let col: HashMap<&str, usize> = headers.iter().enumerate().map(|(i, h)| (h, i)).collect();
    for required in ["t_s", "plant", "controller"] {
        if !col.contains_key(required) {
            return Err(parse_err(format!("missing column `{required}`")));
        }
    }
    let mut rows = Vec::new();
    for (line, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| parse_err(e.to_string()))?;
        let text = |name: &str| col.get(name).and_then(|&i| rec.get(i)).unwrap_or("");
        let num = |name: &str| text(name).trim().parse::<f64>().unwrap_or(f64::NAN);
        let pair = |x: &str, y: &str| [num(x), num(y)];
        let t_s = num("t_s");
        if !t_s.is_finite() {
            return Err(parse_err(format!(
                "line {}: `t_s` = `{}` is not a number",
                line + 2,
                text("t_s")
            )));
        }
        rows.push(Row {
            t_s,
            plant: text("plant").to_string(),
            controller: text("controller").to_string(),
            zeta_m: pair("zeta_x_m", "zeta_y_m"),
            ref_m: pair("ref_x_m", "ref_y_m"),
            error_m: num("error_m"),
            zeta_d1_hat_m_s: pair("zeta_d1_hat_x_m_s", "zeta_d1_hat_y_m_s"),
            zeta_d2_hat_m_s2: pair("zeta_d2_hat_x_m_s2", "zeta_d2_hat_y_m_s2"),
            ref_d1_m_s: pair("ref_d1_x_m_s", "ref_d1_y_m_s"),
            ref_d2_m_s2: pair("ref_d2_x_m_s2", "ref_d2_y_m_s2"),
            k_gain: [
                num("k_x_pos"),
                num("k_x_vel"),
                num("k_x_acc"),
                num("k_y_pos"),
                num("k_y_vel"),
                num("k_y_acc"),
            ],
        });
    }
    Ok(rows)
}

/// The rows of one run, in file order.
#[derive(Debug, Clone)]
pub(crate) struct Run<'a> {
    pub plant: &'a str,
    pub controller: &'a str,
    pub rows: Vec<&'a Row>,
}

/// Groups rows by (plant, controller) in order of first appearance.
pub(crate) fn runs(rows: &[Row]) -> Vec<Run<'_>> {
    let mut out: Vec<Run<'_>> = Vec::new();
    for r in rows {
        match out
            .iter_mut()
            .find(|g| g.plant == r.plant && g.controller == r.controller)
        {
            Some(g) => g.rows.push(r),
            None => out.push(Run {
                plant: &r.plant,
                controller: &r.controller,
                rows: vec![r],
            }),
        }
    }
    out
}

/// ζ*' and ζ*'' of a run: from the file's columns when present, else by finite differences
/// of the sampled reference positions (second order; one-sided at the ends).
pub(crate) fn reference_derivatives(rows: &[&Row]) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let n = rows.len();
    let has =
        |f: &dyn Fn(&Row) -> [f64; 2]| rows.iter().all(|r| f(r).iter().all(|v| v.is_finite()));
    // Second order everywhere: central inside, three-point one-sided at the ends.
    let diff = |vals: &[[f64; 2]]| -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                if n < 2 {
                    return [f64::NAN; 2];
                }
                if n == 2 {
                    let dt = rows[1].t_s - rows[0].t_s;
                    return [0, 1].map(|j| (vals[1][j] - vals[0][j]) / dt);
                }
                let (a, b, c, sign) = if i == 0 {
                    (0, 1, 2, 1.0)
                } else if i == n - 1 {
                    (n - 1, n - 2, n - 3, -1.0)
                } else {
                    (i - 1, i, i + 1, 0.0)
                };
                if sign == 0.0 {
                    let dt = rows[c].t_s - rows[a].t_s;
                    return [0, 1].map(|j| (vals[c][j] - vals[a][j]) / dt);
                }
                let h = 0.5 * (rows[c].t_s - rows[a].t_s);
                [0, 1].map(|j| (-3.0 * vals[a][j] + 4.0 * vals[b][j] - vals[c][j]) / (2.0 * h))
            })
            .collect()
    };
    let d1 = if n > 0 && has(&|r| r.ref_d1_m_s) {
        rows.iter().map(|r| r.ref_d1_m_s).collect()
    } else {
        let p: Vec<[f64; 2]> = rows.iter().map(|r| r.ref_m).collect();
        diff(&p)
    };
    // Second differences of the positions: central inside, four-point one-sided at the ends
    // (second order; uniform sampling assumed locally).
    let p: Vec<[f64; 2]> = rows.iter().map(|r| r.ref_m).collect();
    let diff2 = |i: usize| -> [f64; 2] {
        if n < 4 {
            return [f64::NAN; 2];
        }
        let (idx, c): ([usize; 4], [f64; 4]) = if i == 0 {
            ([0, 1, 2, 3], [2.0, -5.0, 4.0, -1.0])
        } else if i == n - 1 {
            ([n - 1, n - 2, n - 3, n - 4], [2.0, -5.0, 4.0, -1.0])
        } else {
            ([i - 1, i, i + 1, i], [1.0, -2.0, 1.0, 0.0])
        };
        let h = (rows[idx[2]].t_s - rows[idx[0]].t_s).abs() / 2.0;
        [0, 1].map(|j| (0..4).map(|k| c[k] * p[idx[k]][j]).sum::<f64>() / (h * h))
    };
    let d2 = if n > 0 && has(&|r| r.ref_d2_m_s2) {
        rows.iter().map(|r| r.ref_d2_m_s2).collect()
    } else {
        (0..n).map(diff2).collect()
    };
    (d1, d2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, p: [f64; 2]) -> Row {
        Row {
            t_s: t,
            plant: "reduced".into(),
            controller: "adaptive".into(),
            zeta_m: p,
            ref_m: p,
            error_m: 0.0,
            zeta_d1_hat_m_s: [f64::NAN; 2],
            zeta_d2_hat_m_s2: [f64::NAN; 2],
            ref_d1_m_s: [f64::NAN; 2],
            ref_d2_m_s2: [f64::NAN; 2],
            k_gain: [f64::NAN; 6],
        }
    }

    #[test]
    fn reference_derivatives_of_a_sampled_circle() {
        let (r, w) = (2.0, 0.2);
        let rows: Vec<Row> = (0..=1000)
            .map(|k| {
                let t = k as f64 * 0.01;
                row(t, [r * (w * t).cos(), r * (w * t).sin()])
            })
            .collect();
        let refs: Vec<&Row> = rows.iter().collect();
        let (d1, d2) = reference_derivatives(&refs);
        for (i, rw) in rows.iter().enumerate() {
            let t = rw.t_s;
            let e1 = [-r * w * (w * t).sin(), r * w * (w * t).cos()];
            let e2 = [-r * w * w * (w * t).cos(), -r * w * w * (w * t).sin()];
            for j in 0..2 {
                assert!((d1[i][j] - e1[j]).abs() < 1e-5, "d1 at {t}");
                assert!((d2[i][j] - e2[j]).abs() < 1e-5, "d2 at {t}");
            }
        }
        let g = runs(&rows);
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].rows.len(), rows.len());
    }
}
