//! The validator's stream in a recording (issue 18): `validate --save` and `run --plant rapier
//! --save` carry every assumption's value, threshold and verdict, the verdict log, the ghost
//! paths of the restarted analytic models, and a blueprint whose views all point at entities
//! that exist. Recordings are decoded with rerun's own decoder.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    common::fresh_dir(&format!("vstream-{name}"))
}

fn secs(times: &BTreeMap<String, std::collections::BTreeSet<i64>>, path: &str) -> Vec<f64> {
    times
        .get(path)
        .map(|t| t.iter().map(|ns| *ns as f64 * 1e-9).collect())
        .unwrap_or_default()
}

/// Every exact path of the layout's views is an entity of the recording (no view of the
/// blueprint points at a typo), and the first tab is "rapier vs analytic".
fn assert_layout_matches(d: &skidlab_viz::inspect::RrdSummary, runs: &[(&str, &str)]) {
    let tabs = skidlab_viz::layout_for_runs(runs, &skidlab_validate::assumption_names());
    assert!(
        tabs[0].title.starts_with("rapier vs analytic"),
        "first tab: {}",
        tabs[0].title
    );
    assert_eq!(
        tabs.len(),
        1 + runs.len() + 1,
        "rapier tab, one per run, all runs"
    );
    let known = |p: &str| d.times.contains_key(p) || d.statics.contains(p);
    let mut missing = Vec::new();
    for t in &tabs {
        for v in &t.views {
            for c in &v.contents {
                if c.ends_with("/**") {
                    let prefix = c.trim_end_matches("/**");
                    if !d
                        .times
                        .keys()
                        .chain(d.statics.iter())
                        .any(|p| p.starts_with(prefix))
                    {
                        missing.push(format!("{}: {} → {c}", t.title, v.title));
                    }
                } else if !known(c) {
                    missing.push(format!("{}: {} → {c}", t.title, v.title));
                }
            }
        }
    }
    // Views that may legitimately be empty: terrain regions (the paper circle has none), slip
    // and loads of analytic plants (they have no wheels), gains and estimator of controllers without them, x_ICR of the restarted model
    // on analytic plants (the validator runs on rapier only unless --validate).
    missing.retain(|m| {
        let analytic = m.contains("/reduced/") || m.contains("/planar/");
        let optional = m.contains("/world/terrain/**")
            || m.contains("/gains/")
            || m.contains("/estimator/")
            || m.contains("x_icr_planar_prediction")
            || m.contains("/plots/validation/");
        !(optional || (analytic && (m.contains("/slip/") || m.contains("/loads/"))))
    });
    assert!(
        missing.is_empty(),
        "views pointing at no entity:\n{}",
        missing.join("\n")
    );
    assert!(d.has_blueprint, "no blueprint in the recording");
}

/// `validate scenarios/ice-patch-asphalt.toml --save v.rrd` over 12 s (D crosses the ice
/// strip between 6.3 and 9.4 s, the scenario's comment): the validation entities have samples
/// at the recording's pace (20 ms), at least one verdict change is logged inside the strip,
/// and the restarted models' ghosts are drawn once per restart after the first 2 s horizon.
#[test]
fn validate_save_streams_verdicts_log_and_ghosts() {
    let dir = tmp("validate");
    let rrd = dir.join("v.rrd");
    let scenario = std::path::Path::new("scenarios/ice-patch-asphalt.toml");
    common::validate_to(scenario, "12", "--save", &rrd);
    let d = skidlab_viz::inspect::read_rrd(&rrd).expect("the recording decodes");
    // 12 s at 20 ms: 601 points; a verdict change adds one off the grid.
    let slip = secs(
        &d.times,
        "/plots/validation/no_longitudinal_slip/rapier/robust/holds",
    );
    assert!(slip.len() >= 601, "slip verdict samples: {}", slip.len());
    let value = secs(&d.times, "/plots/validation/icr_at_d0/rapier/robust/value");
    assert!(value.len() >= 500, "icr_at_d0 samples: {}", value.len());
    let log = secs(&d.times, "/log/validation");
    assert!(
        log.iter().any(|t| (6.0..=10.0).contains(t)),
        "no verdict change inside the ice strip; log times {log:?}"
    );
    // Restarts every 0.5 s (the default restart_every_s); a ghost ends 2 s after its start,
    // so the restarts at t0 = 0, 0.5, ..., 10 s give 21 ghosts of each model (20 if the last
    // one falls a rounding step past the end).
    for model in ["planar", "reduced"] {
        let g = secs(
            &d.times,
            &format!("/world/rapier/robust/prediction/{model}"),
        );
        assert!((20..=21).contains(&g.len()), "{model} ghosts at {g:?}");
    }
    let pe = secs(
        &d.times,
        "/plots/validation/prediction_planar_1s/rapier/robust/value",
    );
    // One per restart that reached its 1 s horizon: t0 = 0 .. 11 s, 23 of them.
    assert!(pe.len() >= 22, "prediction errors at {pe:?}");
    assert_layout_matches(&d, &[("rapier", "robust")]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `run --plant all --controller robust --save r.rrd --out D` over 4 s: the rapier run carries
/// the validator's stream and its report in metrics.json; the analytic runs do not (no
/// `--validate`), and the blueprint's views all point at recorded entities.
#[test]
fn run_save_on_rapier_carries_the_validation_stream() {
    let dir = tmp("run");
    let rrd = dir.join("r.rrd");
    common::circle_out_save("all", "robust", "4", &dir, &rrd);
    let d = skidlab_viz::inspect::read_rrd(&rrd).expect("the recording decodes");
    assert!(d.points_under("/plots/validation/static_loads/rapier/robust/") >= 201);
    assert_eq!(d.points_under("/plots/validation/static_loads/planar/"), 0);
    assert!(d.points_under("/world/rapier/robust/prediction/planar") >= 2);
    assert!(d.points_under("/plots/icr/x_icr_planar_prediction/rapier/robust") > 0);
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("metrics.json")).expect("metrics.json"),
    )
    .expect("json");
    for r in m["runs"].as_array().expect("runs") {
        let has = r.get("validation").is_some();
        assert_eq!(
            has,
            r["plant"] == "rapier",
            "validation key of {}",
            r["plant"]
        );
    }
    assert_layout_matches(
        &d,
        &[
            ("reduced", "robust"),
            ("planar", "robust"),
            ("rapier", "robust"),
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// On a sloped and shaped ground the validator also predicts with the level and the
/// local-slope planar models: the recording carries those lanes too, as the JSON does (probe,
/// 2026-12-23: the recording had only the 14 base assumptions of the 22 the JSON reported).
#[test]
fn the_level_and_local_predictions_are_recorded_on_sloped_shaped_ground() {
    let dir = tmp("extras");
    let text = std::fs::read_to_string(common::root().join("scenarios/slope-circle.toml"))
        .expect("scenario");
    let text = common::with_absolute_robot(&text).replace(
        "[sim]",
        "[terrain.ground]\nkind = \"step\"\nheight_m = 0.02\nedge_m = [30.0, 0.0]\n\n[sim]",
    );
    let sc = dir.join("sloped-step.toml");
    std::fs::write(&sc, text).expect("write");
    let rrd = dir.join("v.rrd");
    common::validate_to(&sc, "3", "--save", &rrd);
    let d = skidlab_viz::inspect::read_rrd(&rrd).expect("the recording decodes");
    for model in ["planar_level", "planar_local"] {
        let path = format!("/plots/validation/prediction_{model}_0.5s/rapier/robust/value");
        assert!(!secs(&d.times, &path).is_empty(), "{path} missing");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
