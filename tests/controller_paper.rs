//! Issue 3: the paper's output-feedback controllers on the analytic plants.

use skidlab::Overrides;
use skidlab_control::paper::PaperController;
use skidlab_control::{K0_PAPER, Law, PaperConfig, StaConfig, StepByStepSta};
use skidlab_core::{Plant, PoseSample};
use skidlab_models::linearise::output_point;
use skidlab_models::{ReducedModel, ReducedPlant};
use skidlab_sim::{Flow, Observer, PoseSensor, SampleRecord, run};
use skidlab_tests::{repo, run as run_matrix, setup};

const PAPER: &str = "scenarios/paper-circle.toml";

/// With the true (ζ, ζ', ζ'') the linearisation is exact on the reduced plant: the error after
/// convergence is rounding error. Measured: about 1e-11 m after 60 s (spec sec. 9: 1e-11).
#[test]
fn true_states_track_the_circle_to_rounding_error_on_the_reduced_plant() {
    let s = setup(PAPER, &Overrides::default());
    for law in [
        Law::StateFeedback,
        Law::Adaptive {
            gamma: 1.0,
            sigma: 0.05,
            q_diag: [1.0; 3],
        },
    ] {
        let cfg = PaperConfig {
            d0_m: s.d0_m,
            eta1_min_m_s: s.eta1_min_m_s,
            k0: K0_PAPER,
            law,
            nominal: s.terrain,
            eta2_source: skidlab_control::paper::Eta2Source::Acceleration,
        };
        let est = Box::new(StepByStepSta::new(StaConfig::default()));
        let mut ctl = PaperController::new(s.vehicle.params, cfg, s.trajectory.clone(), est, 1e-3)
            .expect("controller");
        let mut plant = ReducedPlant::new(
            ReducedModel {
                params: s.vehicle.params,
                terrain: s.terrain,
                d0_m: s.d0_m,
            },
            s.integrator,
            [0.0, 0.0, 0.0],
        );
        let mut worst_late: f64 = 0.0;
        for k in 0..=100_000u64 {
            let t = k as f64 * 1e-3;
            let truth = plant.truth();
            let (tau, trace) = ctl.control_oracle(t, &truth);
            let zeta = output_point(truth.x_m, truth.y_m, truth.theta_rad, s.d0_m);
            let err = (zeta[0] - trace.zeta_ref_m[0]).hypot(zeta[1] - trace.zeta_ref_m[1]);
            if t >= 60.0 {
                worst_late = worst_late.max(err);
            }
            plant.advance(&tau, 1e-3).expect("finite");
        }
        assert!(
            worst_late < 1e-6,
            "{law:?}: error after convergence {worst_late} m"
        );
    }
}

/// From the pose alone (implicit step-by-step STA), the reduced plant: final error below 1 cm for
/// both controllers (issue 3). Measured: 1.02e-4 m for both (spec sec. 9: about 1e-4).
#[test]
fn pose_only_tracking_on_the_reduced_plant_is_below_one_centimetre() {
    let s = setup(PAPER, &Overrides::default());
    let r = run_matrix(&s, &["reduced"], &["adaptive", "state-feedback"]);
    for run in &r.runs {
        assert!(run.error.is_none(), "{run:?}");
        assert!(
            run.metrics.final_error_m < 0.01,
            "{}: {}",
            run.controller,
            run.metrics.final_error_m
        );
        // And well below: a regression to explicit Euler behaviour (8.5 cm) or a wrong β would
        // show here. 1e-3 is 10x the measured 1.0e-4.
        assert!(
            run.metrics.final_error_m < 1e-3,
            "{}: {}",
            run.controller,
            run.metrics.final_error_m
        );
    }
}

/// The explicit Euler differentiator settles into a limit cycle of several centimetres
/// (spec sec. 9: 7-8 cm); the implicit one is two orders better. Measured: explicit peak 8.5 cm
/// and mean 3.9 cm over the last 10 s (it only dips below 5 cm for good at 97.8 s), implicit
/// 1.0e-4 m.
#[test]
fn explicit_differentiator_limit_cycle_is_reproduced() {
    let mut sc = skidlab_scenario::Scenario::load(&repo(PAPER)).expect("scenario");
    sc.spec.estimator.discretisation = skidlab_core::Discretisation::Explicit;
    let s2 = skidlab::resolve(&sc, &Overrides::default()).expect("setup");
    let r = run_matrix(&s2, &["reduced"], &["state-feedback"]);
    let m = &r.runs[0].metrics;
    assert!(
        m.final_error_m > 0.03 && m.final_error_m < 0.15,
        "explicit final error {}",
        m.final_error_m
    );
    assert!(
        m.final_mean_error_m > 0.02,
        "explicit mean final error {}",
        m.final_mean_error_m
    );
    assert!(
        m.settling_time_s.is_none_or(|t| t > 90.0),
        "explicit settled at {:?}",
        m.settling_time_s
    );
}

/// On the planar plant the ICR is free: both controllers run the paper scenario without
/// divergence, with a decimetre error (spec sec. 9: 0.1-0.75 m). Measured: 0.30 m (adaptive
/// with gamma 1, sigma 0.05: 0.25 m), x_ICR = 0.111 m = 0.93 l_f instead of d0 = 0.06 m. The
/// bound 0.5 m is the measured value plus two thirds; spec sec. 9's E-term estimate of the
/// over-compensated turning resistance (P3-AT, d0 = l_f/2) gives 0.57 m as an upper figure.
#[test]
fn planar_plant_runs_with_decimetre_error_and_icr_near_the_loaded_axle() {
    let s = setup(PAPER, &Overrides::default());
    let r = run_matrix(&s, &["planar"], &["adaptive", "state-feedback"]);
    let l_f = s.vehicle.params.l_f();
    for run in &r.runs {
        let m = &run.metrics;
        assert!(run.error.is_none() && m.completed, "{run:?}");
        assert!(
            m.final_error_m < 0.5,
            "{}: final error {}",
            run.controller,
            m.final_error_m
        );
        // The error is a real, reproducible decimetre error, not a convergence to the circle.
        assert!(
            m.final_error_m > 0.05,
            "{}: final error {}",
            run.controller,
            m.final_error_m
        );
        let icr = m.x_icr_final_m.expect("turning");
        assert!(
            icr > 0.85 * l_f && icr < l_f,
            "{}: x_ICR {icr} vs l_f {l_f}",
            run.controller
        );
    }
}

/// The paper's claim "no overshoot with the adaptive law", measured on the reduced plant:
/// the adaptive law reduces the overshoot but does not remove it. Measured: state feedback
/// 11.3 mm, adaptive (gamma 1, sigma 0.05) 6.2 mm.
#[test]
fn adaptive_law_reduces_but_does_not_remove_the_overshoot() {
    let s = setup(PAPER, &Overrides::default());
    let r = run_matrix(&s, &["reduced"], &["adaptive", "state-feedback"]);
    let ov = |name: &str| {
        r.runs
            .iter()
            .find(|x| x.controller == name)
            .and_then(|x| x.metrics.overshoot_m)
            .expect("circle")
    };
    let (ad, sf) = (ov("adaptive"), ov("state-feedback"));
    assert!(ad < sf, "adaptive {ad} vs state-feedback {sf}");
    assert!(
        ad > 1e-3,
        "adaptive overshoot {ad}: the paper's claim would hold"
    );
}

struct FiniteCheck {
    bad: Option<String>,
}

impl Observer for FiniteCheck {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        let t = rec.trace;
        let vals = [
            t.zeta_hat_m[0],
            t.zeta_hat_m[1],
            t.zeta_d1_hat_m_s[0],
            t.zeta_d1_hat_m_s[1],
            t.zeta_d2_hat_m_s2[0],
            t.zeta_d2_hat_m_s2[1],
            t.r_m_s3[0],
            t.r_m_s3[1],
            t.eta1_m_s,
            t.eta2_m_s,
            t.xi_m_s2,
            rec.tau.tau_l_nm,
            rec.tau.tau_r_nm,
        ];
        if vals.iter().any(|v| !v.is_finite()) && self.bad.is_none() {
            self.bad = Some(format!("t = {}: {vals:?}", rec.t_s));
        }
        Flow::Continue
    }
}

/// No NaN anywhere from a start at rest, for either controller and every estimator, on both
/// analytic plants (20 s covers the start transient and T2*).
#[test]
fn no_nan_from_rest_for_any_controller_and_estimator() {
    use skidlab_core::{Discretisation, EstimatorKind};
    for (kind, disc) in [
        (EstimatorKind::Sta, Discretisation::Implicit),
        (EstimatorKind::Sta, Discretisation::Explicit),
        (EstimatorKind::Levant, Discretisation::Implicit),
    ] {
        let mut sc = skidlab_scenario::Scenario::load(&repo(PAPER)).expect("scenario");
        sc.spec.estimator.kind = kind;
        sc.spec.estimator.discretisation = disc;
        let s = skidlab::resolve(
            &sc,
            &Overrides {
                duration_s: Some(20.0),
                ..Default::default()
            },
        )
        .expect("setup");
        for plant_name in ["reduced", "planar"] {
            for ctl_name in ["adaptive", "state-feedback"] {
                let mut plant = s
                    .make_plant(plant_name.parse().expect("plant"))
                    .expect("plant");
                let mut ctl = s
                    .make_controller(&ctl_name.parse().expect("controller"))
                    .expect("controller");
                let mut sensor = PoseSensor::new(s.sensor, s.seed);
                let mut chk = FiniteCheck { bad: None };
                let out = run(
                    plant.as_mut(),
                    &mut sensor,
                    ctl.as_mut(),
                    &s.trajectory,
                    &s.sim,
                    &mut [&mut chk],
                );
                assert!(
                    out.error.is_none(),
                    "{kind}/{disc} {plant_name} {ctl_name}: {:?}",
                    out.error
                );
                assert!(
                    chk.bad.is_none(),
                    "{kind}/{disc} {plant_name} {ctl_name}: {:?}",
                    chk.bad
                );
            }
        }
    }
    // The controller never sees anything but a pose: the type of its only input.
    let _only_input: fn(&mut dyn skidlab_core::Controller, &PoseSample) = |c, p| {
        let _ = c.update(p);
    };
}
