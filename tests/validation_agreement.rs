//! Issue 5: model-versus-physics agreement on rapier, and the validator flagging broken
//! assumptions. Runs use the `robust` controller (it tracks on every preset, so the validator
//! sees the manoeuvre the scenario asks for). The thresholds are the validator's documented
//! defaults (docs/validation.md); each assertion's margin is explained by the measurement.

use skidlab::Overrides;
use skidlab::validate::{ValidatedRun, validate};
use skidlab_tests::setup;
use skidlab_validate::Verdict;

fn run(scenario: &str, ov: &Overrides) -> ValidatedRun {
    let s = setup(scenario, ov);
    validate(
        &s,
        skidlab::Plant::Rapier,
        &skidlab_core::ControllerKind::Robust.into(),
    )
    .expect("validated run")
}

fn verdict(v: &ValidatedRun, name: &str) -> Verdict {
    v.validation
        .get(name)
        .unwrap_or_else(|| panic!("{name} missing"))
        .verdict
}

/// Asphalt at the paper's speed: loads near static, ICR inside (−l_r, l_f), f̂ bounded and the
/// planar model's short-horizon prediction small. Measured: load deviation p95 1.6 %
/// (threshold 25 %), x_ICR p95 0.117 m < l_f = 0.12 m, ‖f̂‖² p95 257 N² against
/// f⁺ = (0.25 μ m g)² = 651 N², planar prediction error p95 1.5 / 2.8 / 14 mm at 0.1 / 0.5 / 1 s
/// (tolerance 1 cm + 5 % of the distance driven).
///
/// Whether x_ICR sits at d0, as measured: it does not (spec sec. 9 item 1). It settles at
/// 0.1166 m = 0.97 l_f, next to the loaded front axle, against d0 = 0.06 m; the test pins it
/// to (0.9 l_f, l_f).
#[test]
fn asphalt_at_the_paper_speed_keeps_the_models_assumptions() {
    let v = run("scenarios/circle-asphalt.toml", &Overrides::default());
    assert!(v.run.error.is_none(), "{:?}", v.run.error);
    for name in [
        "static_loads",
        "icr_admissible",
        "bounded_residual",
        "prediction_planar_0.1s",
        "prediction_planar_0.5s",
        "prediction_planar_1s",
    ] {
        assert_eq!(
            verdict(&v, name),
            Verdict::Holds,
            "{name}: {:?}",
            v.validation.get(name)
        );
    }
    assert_eq!(verdict(&v, "icr_at_d0"), Verdict::Violated);
    let l_f = v.validation.l_front_m;
    let icr = v.run.metrics.x_icr_final_m.expect("turning");
    assert!(
        icr > 0.9 * l_f && icr < l_f,
        "x_ICR {icr}, l_f {l_f}, d0 {}",
        v.validation.d0_m
    );
    assert!(v.validation.f_plus_measured_n2.is_finite());
}

/// On ice the model's assumptions break once the vehicle goes faster than friction can turn it:
/// at 1 m/s on the 2 m circle (centripetal 0.5 m/s² against μ g = 0.78 m/s²) the vehicle
/// slides out. Measured: x_ICR outside (−l_r, l_f) 98 % of the time (p95 1.04 m), |slip| p95
/// 0.57, ‖f̂‖² above f⁺ 11 % of the time. At the paper's 0.4 m/s the same ice keeps most
/// assumptions (the model is homogeneous in μ; only m v ω / (μ m g) matters).
#[test]
fn ice_at_speed_is_flagged_violated() {
    let v = run(
        "scenarios/circle-ice.toml",
        &Overrides {
            speed_m_s: Some(1.0),
            ..Default::default()
        },
    );
    for name in ["icr_admissible", "no_longitudinal_slip", "bounded_residual"] {
        assert_eq!(
            verdict(&v, name),
            Verdict::Violated,
            "{name}: {:?}",
            v.validation.get(name)
        );
    }
}

/// The fast circle on asphalt (1.2 m/s): the wheels slip and the 1 s prediction of both analytic
/// models fails. Measured: slip p95 0.111 (> 0.1), 1 s prediction error p95 0.23 m (planar) and
/// 0.26 m (reduced) against a 7 cm tolerance, while the ICR stays admissible (p95 0.119 m).
#[test]
fn fast_circle_breaks_slip_and_prediction() {
    let v = run("scenarios/circle-fast.toml", &Overrides::default());
    for name in [
        "no_longitudinal_slip",
        "prediction_planar_1s",
        "prediction_reduced_1s",
    ] {
        assert_eq!(
            verdict(&v, name),
            Verdict::Violated,
            "{name}: {:?}",
            v.validation.get(name)
        );
    }
    assert_eq!(verdict(&v, "icr_admissible"), Verdict::Holds);
}

/// An ice strip across asphalt: the verdicts change inside the strip and recover after it.
/// The vehicle's front wheels reach the strip at 6.0 s, D leaves it at 9.4 s. Measured: f̂
/// above f⁺ from 6.0 s, loads off by more than 25 % from 6.3 s, x_ICR inadmissible from 6.0 s,
/// the planar 0.1 s prediction off from 7.5 s; the last violation of any of them ends by
/// 13.5 s and none recurs up to 30 s. On plain asphalt the same four hold.
#[test]
fn ice_patch_changes_the_verdicts_inside_it_and_they_recover() {
    let v = run("scenarios/ice-patch-asphalt.toml", &Overrides::default());
    assert!(v.run.error.is_none(), "{:?}", v.run.error);
    for name in [
        "bounded_residual",
        "static_loads",
        "icr_admissible",
        "prediction_planar_0.1s",
    ] {
        let a = v.validation.get(name).expect("assumption");
        let late: Vec<[f64; 2]> = a
            .violated_intervals_s
            .iter()
            .copied()
            .filter(|iv| iv[1] > 1.0)
            .collect();
        assert!(!late.is_empty(), "{name}: never violated");
        // Inside: the first violation after the start transient begins while crossing.
        assert!(
            late[0][0] >= 5.5 && late[0][0] <= 9.5,
            "{name}: first violation {:?}",
            late[0]
        );
        // Recovered: nothing after 15 s (the last measured violation ends at 13.5 s).
        assert!(
            late.iter().all(|iv| iv[1] < 15.0),
            "{name}: violations {late:?}"
        );
    }
}
