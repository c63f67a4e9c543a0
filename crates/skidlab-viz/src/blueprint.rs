//! The blueprint sent with every recording: the 3D view beside the plots, plots grouped by what
//! they validate.

use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial3DView,
    Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

use crate::paths::TIMELINE;

/// The plot groups of the blueprint, in display order: (view title, entity origin).
pub const BLUEPRINT_GROUPS: [(&str, &str); 9] = [
    ("Tracking error ‖ζ − ζ*‖ [m]", "/plots/tracking"),
    ("ICR x_ICR vs d0, (−l_r, l_f) [m]", "/plots/icr"),
    ("Longitudinal slip s_i [-]", "/plots/slip"),
    ("Normal loads vs static [N]", "/plots/loads"),
    ("Wheel torques τ_L, τ_R [N m]", "/plots/torques"),
    ("Adaptive gains K(t)", "/plots/gains"),
    (
        "Estimator errors ζ̂ − ζ [m], ζ̂' − ζ' [m/s]",
        "/plots/estimator",
    ),
    ("Validation (value, threshold, holds)", "/plots/validation"),
    (
        "Ground under the wheels: slope, pitch, roll [deg]",
        "/plots/ground",
    ),
];

/// Builds skidlab's blueprint: the 3D view beside a grid of the plot groups and the
/// validation log; the time panel on `sim_time`, following the newest data (a saved file opens
/// at its end); the blueprint and selection panels collapsed.
pub(crate) fn blueprint() -> Blueprint {
    let plots: Vec<ContainerLike> = BLUEPRINT_GROUPS
        .iter()
        .map(|(name, origin)| TimeSeriesView::new(*name).with_origin(*origin).into())
        .collect();
    let grid = Grid::new(plots).with_grid_columns(2).with_name("Plots");
    let world = Spatial3DView::new("World")
        .with_origin("/world")
        .with_contents(["$origin/**"]);
    let log = TextLogView::new("Validation log").with_origin("/log");
    let right = Vertical::new([grid.into(), log.into()]).with_row_shares([0.88, 0.12]);
    with_panels(Blueprint::new(
        Horizontal::new([world.into(), right.into()]).with_column_shares([0.45, 0.55]),
    ))
}

/// What a view of the per-run layout shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewKind {
    /// The 3D world.
    Spatial3D,
    /// Time series.
    TimeSeries,
}

/// One view of a tab: its title and the entity paths it shows (exact paths, or a prefix ending
/// in `/**`).
#[derive(Debug, Clone, PartialEq)]
pub struct ViewSpec {
    /// Title shown in the viewer.
    pub title: String,
    /// Kind of view.
    pub kind: ViewKind,
    /// Entity path queries (rerun's `+ path` lines).
    pub contents: Vec<String>,
}

/// One tab of the per-run layout: the 3D world (first view) beside its plots, and the
/// validation log.
#[derive(Debug, Clone, PartialEq)]
pub struct TabSpec {
    /// Tab title.
    pub title: String,
    /// The views, the 3D world first.
    pub views: Vec<ViewSpec>,
}

fn view(title: &str, kind: ViewKind, contents: Vec<String>) -> ViewSpec {
    ViewSpec {
        title: title.to_string(),
        kind,
        contents,
    }
}

fn world_of(runs: &[(&str, &str)]) -> ViewSpec {
    let mut c = vec![
        crate::paths::GROUND.to_string(),
        format!("{}/**", crate::paths::TERRAIN),
        crate::paths::REFERENCE.to_string(),
    ];
    c.extend(
        runs.iter()
            .map(|(p, k)| format!("{}/**", crate::paths::run_root(p, k))),
    );
    view("World", ViewKind::Spatial3D, c)
}

/// The layout of a recording of `runs` (plant, controller), tab by tab, in display order:
///
/// 1. for each controller run on `rapier`, **"rapier vs analytic"** (the analytic models are
///    the validator's, restarted from rapier's state, and the analytic plants of the same
///    controller if they ran): the 3D world of that controller's runs, the tracking error of each plant, x_ICR of
///    rapier, of each analytic plant and of the planar model restarted from rapier's state
///    beside d0 and (−l_r, l_f), rapier's loads against the static loads, the restarted
///    models' prediction errors and the verdicts (1 holds, 0 violated);
/// 2. one tab per run, `{plant} / {controller}`, with every plot group of that run only;
/// 3. **"All runs"**, every plot group of every run.
///
/// `validation_names` are the validator's assumption names (`icr_at_d0`, ...,
/// `prediction_planar_1s`): rerun's entity queries have no wildcard inside a path, so the
/// validation views list them.
pub fn layout_for_runs(runs: &[(&str, &str)], validation_names: &[String]) -> Vec<TabSpec> {
    use crate::paths::{ICR_BOUNDS, STATIC_LOADS, run_group, run_plot, validation};
    let mut tabs = Vec::new();
    let mut controllers: Vec<&str> = Vec::new();
    for (_, c) in runs {
        if !controllers.contains(c) {
            controllers.push(c);
        }
    }
    for c in &controllers {
        let mine: Vec<(&str, &str)> = runs.iter().copied().filter(|(_, k)| k == c).collect();
        let has_rapier = mine.iter().any(|(p, _)| *p == "rapier");
        if !has_rapier {
            continue;
        }
        let per_plant = |group: &str, q: &str| -> Vec<String> {
            mine.iter().map(|(p, k)| run_plot(group, q, p, k)).collect()
        };
        let mut icr = per_plant("icr", "x_icr");
        icr.push(run_plot("icr", "x_icr_planar_prediction", "rapier", c));
        icr.push(ICR_BOUNDS.to_string());
        let predictions: Vec<String> = validation_names
            .iter()
            .filter(|n| n.starts_with("prediction_"))
            .map(|n| validation(n, "rapier", c, "value"))
            .collect();
        let verdicts: Vec<String> = validation_names
            .iter()
            .map(|n| crate::paths::verdict_lane("rapier", c, n))
            .collect();
        tabs.push(TabSpec {
            title: format!("rapier vs analytic: {c}"),
            views: vec![
                world_of(&mine),
                view(
                    "Tracking error ‖ζ − ζ*‖ [m]",
                    ViewKind::TimeSeries,
                    per_plant("tracking", "error"),
                ),
                view(
                    "x_ICR: rapier, the models, d0 and (−l_r, l_f) [m]",
                    ViewKind::TimeSeries,
                    icr,
                ),
                view(
                    "Normal loads: rapier vs static [N]",
                    ViewKind::TimeSeries,
                    vec![run_group("rapier", c, "loads"), STATIC_LOADS.to_string()],
                ),
                view(
                    "Prediction error of the models restarted from rapier [m]",
                    ViewKind::TimeSeries,
                    predictions,
                ),
                view(
                    "Verdicts on rapier, one lane each (up: holds, down: violated)",
                    ViewKind::TimeSeries,
                    verdicts,
                ),
            ],
        });
    }
    for (p, c) in runs {
        tabs.push(run_tab(p, c, validation_names));
    }
    let mut all = vec![view(
        "World",
        ViewKind::Spatial3D,
        vec!["/world/**".to_string()],
    )];
    for (title, origin) in BLUEPRINT_GROUPS {
        all.push(view(
            title,
            ViewKind::TimeSeries,
            vec![format!("{origin}/**")],
        ));
    }
    tabs.push(TabSpec {
        title: "All runs".to_string(),
        views: all,
    });
    tabs
}

/// The tab of one run: its 3D world and every plot group of that run only.
fn run_tab(p: &str, c: &str, validation_names: &[String]) -> TabSpec {
    use crate::paths::{ICR_BOUNDS, STATIC_LOADS, run_group, run_plot, validation};
    let one = [(p, c)];
    let mut views = vec![world_of(&one)];
    let validations: Vec<String> = validation_names
        .iter()
        .flat_map(|n| ["value", "threshold", "holds"].map(|s| validation(n, p, c, s)))
        .collect();
    let mut groups: Vec<(&str, Vec<String>)> = vec![
        (
            BLUEPRINT_GROUPS[0].0,
            vec![run_plot("tracking", "error", p, c)],
        ),
        (
            BLUEPRINT_GROUPS[1].0,
            vec![
                run_plot("icr", "x_icr", p, c),
                run_plot("icr", "x_icr_planar_prediction", p, c),
                ICR_BOUNDS.to_string(),
            ],
        ),
        (BLUEPRINT_GROUPS[2].0, vec![run_group(p, c, "slip")]),
        (
            BLUEPRINT_GROUPS[3].0,
            vec![run_group(p, c, "loads"), STATIC_LOADS.to_string()],
        ),
        (BLUEPRINT_GROUPS[4].0, vec![run_group(p, c, "torques")]),
        (BLUEPRINT_GROUPS[5].0, vec![run_group(p, c, "gains")]),
        (
            BLUEPRINT_GROUPS[6].0,
            vec![format!("{}/**", run_group(p, c, "estimator"))],
        ),
        (BLUEPRINT_GROUPS[7].0, validations),
    ];
    // The ground under the wheels comes from the contact points: physics plants only.
    if p == "rapier" {
        groups.push((
            BLUEPRINT_GROUPS[8].0,
            vec![format!("{}/**", run_group(p, c, "ground"))],
        ));
    }
    for (title, contents) in groups {
        views.push(view(title, ViewKind::TimeSeries, contents));
    }
    TabSpec {
        title: format!("{p} / {c}"),
        views,
    }
}

/// The rerun blueprint of [`layout_for_runs`]: one tab per entry, each the 3D world beside a
/// two-column grid of its plots over the validation log; the first tab is the one shown on
/// first open.
pub(crate) fn blueprint_for_runs(tabs: &[TabSpec]) -> Blueprint {
    let tab_containers: Vec<ContainerLike> = tabs
        .iter()
        .map(|t| {
            let mut world: Option<ContainerLike> = None;
            let mut plots: Vec<ContainerLike> = Vec::new();
            for v in &t.views {
                let q: Vec<String> = v.contents.iter().map(|c| format!("+ {c}")).collect();
                match v.kind {
                    ViewKind::Spatial3D => {
                        world = Some(
                            Spatial3DView::new(v.title.as_str())
                                .with_origin("/world")
                                .with_contents(q)
                                .into(),
                        );
                    }
                    ViewKind::TimeSeries => plots.push(
                        TimeSeriesView::new(v.title.as_str())
                            .with_origin("/")
                            .with_contents(q)
                            .into(),
                    ),
                }
            }
            let grid = Grid::new(plots).with_grid_columns(2).with_name("Plots");
            let log = TextLogView::new("Validation log").with_origin("/log");
            let right = Vertical::new([grid.into(), log.into()]).with_row_shares([0.85, 0.15]);
            let mut row: Vec<ContainerLike> = Vec::new();
            if let Some(w) = world {
                row.push(w);
            }
            row.push(right.into());
            Horizontal::new(row)
                .with_column_shares([0.4, 0.6])
                .with_name(t.title.as_str())
                .into()
        })
        .collect();
    with_panels(Blueprint::new(Tabs::new(tab_containers)))
}

/// The panels of every skidlab blueprint: the time panel on `sim_time` following the newest
/// data, the blueprint and selection panels collapsed, no automatic views or layout.
fn with_panels(bp: Blueprint) -> Blueprint {
    bp.with_time_panel(
        TimePanel::new()
            .with_timeline(TIMELINE)
            .with_play_state(PlayState::Following),
    )
    .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
    .with_auto_views(false)
    .with_auto_layout(false)
}
