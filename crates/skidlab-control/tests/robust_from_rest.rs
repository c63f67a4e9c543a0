//! Issue 9: `robust` from rest never produces NaN or unbounded torque, and is deterministic.

#[path = "robust_support.rs"]
mod support;

use skidlab_control::{CascadeController, Trajectory};
use skidlab_core::{Controller, PoseSample};
use skidlab_sim::{Flow, Observer, SampleRecord, SensorConfig};
use support::{PlantKind, Robot, TS, asphalt, basis, noisy_sensor, robust_on_circle, run_case};

/// Records the largest raw torque and whether anything the controller returned was
/// non-finite, and a hash of the bits of every torque.
#[derive(Debug, Default)]
struct Watch {
    max_raw_nm: f64,
    non_finite: Option<String>,
    hash: u64,
}

impl Observer for Watch {
    fn on_sample(&mut self, rec: &SampleRecord<'_>) -> Flow {
        let raw = rec.trace.tau_raw;
        let vals = [
            raw.tau_l_nm,
            raw.tau_r_nm,
            rec.tau.tau_l_nm,
            rec.tau.tau_r_nm,
            rec.trace.zeta_hat_m[0],
            rec.trace.zeta_hat_m[1],
            rec.trace.zeta_d1_hat_m_s[0],
            rec.trace.zeta_d1_hat_m_s[1],
            rec.trace.eta1_m_s,
        ];
        // The cascade's v̂_y, ω̂, disturbance and x̂_ICR estimates are named channels.
        let channels_finite = rec.channels.iter().all(|(_, v)| v.is_finite());
        if self.non_finite.is_none()
            && (vals.iter().any(|v| !v.is_finite()) || !channels_finite || rec.channels.len() != 5)
        {
            self.non_finite = Some(format!("t = {} s: {vals:?} {:?}", rec.t_s, rec.channels));
        }
        self.max_raw_nm = self
            .max_raw_nm
            .max(raw.tau_l_nm.abs())
            .max(raw.tau_r_nm.abs());
        for v in [rec.tau.tau_l_nm, rec.tau.tau_r_nm] {
            self.hash = (self.hash ^ v.to_bits()).wrapping_mul(0x100_0000_01b3);
        }
        Flow::Continue
    }
}

/// Torque bounds stated for the start at rest at the centre of the paper circle (2 m away
/// from the reference point): P3-AT 10 N m, Husky 80 N m per side. Measured peaks, over μ
/// beliefs 0.8-1.2 and with or without sensor noise: P3-AT 5.2-6.5 N m, Husky 43.6-51.5 N m
/// (the start: a 2 rad/s yaw-rate command against the full Coulomb turning moment, and the
/// speed loop's acceleration limit of 2 m/s²).
#[test]
fn never_nan_and_torques_bounded_from_rest() {
    let noisy = noisy_sensor();
    for robot in Robot::ALL {
        let bound = match robot {
            Robot::P3at => 10.0,
            Robot::Husky => 80.0,
        };
        for kind in PlantKind::ALL {
            for mu in [0.8, 1.0, 1.2] {
                for sensor in [SensorConfig::default(), noisy] {
                    let mut c = robust_on_circle(robot, mu);
                    let mut w = Watch::default();
                    let m = run_case(robot, kind, &mut c, sensor, 20.0, None, &mut [&mut w]);
                    let case = format!("{} {} mu x{mu} {sensor:?}", robot.label(), kind.label());
                    assert!(m.completed, "{case}: {m:?}");
                    assert!(w.non_finite.is_none(), "{case}: {:?}", w.non_finite);
                    assert!(w.max_raw_nm < bound, "{case}: peak {} N m", w.max_raw_nm);
                }
            }
        }
    }
}

/// A reference that does not move, sitting on the vehicle's output point: the vehicle at rest
/// must stay at rest with finite, small torques (no division by a zero speed anywhere).
/// Measured: torques exactly zero (Δ = 0, w = 0, and the torque law at η = 0, u = 0).
#[test]
fn a_standing_reference_at_rest_is_held_without_nan() {
    for robot in Robot::ALL {
        let d0 = robot.d0_m();
        let still = Trajectory::LaneChange {
            start_m: [d0, 0.0],
            speed_m_s: 0.0,
            offset_m: 0.0,
            t_start_s: 0.0,
            duration_s: 1.0,
        };
        let mut c = CascadeController::robust(basis(robot, asphalt(), still)).expect("robust");
        let mut pose = PoseSample {
            k: 0,
            t_s: 0.0,
            x_m: 0.0,
            y_m: 0.0,
            theta_rad: 0.0,
        };
        for k in 0..5000u64 {
            pose.k = k;
            pose.t_s = k as f64 * TS;
            let (tau, trace) = c.update(&pose);
            assert!(tau.is_finite(), "{k}: {tau:?}");
            assert!(
                tau.tau_l_nm.abs() < 1e-9 && tau.tau_r_nm.abs() < 1e-9,
                "{k}: {tau:?} {trace:?}"
            );
        }
    }
}

/// A non-finite pose (sensor glitch) at the first sample and later never reaches the torques:
/// the observers skip the correction and the controller returns finite torques throughout.
#[test]
fn non_finite_poses_never_give_non_finite_torques() {
    let robot = Robot::P3at;
    let mut c = robust_on_circle(robot, 1.0);
    for k in 0..3000u64 {
        let bad = k == 0 || k % 700 == 3;
        let pose = PoseSample {
            k,
            t_s: k as f64 * TS,
            x_m: if bad { f64::NAN } else { 1e-4 * k as f64 },
            y_m: 0.0,
            theta_rad: if bad { f64::INFINITY } else { 0.0 },
        };
        let (tau, _) = c.update(&pose);
        assert!(tau.is_finite(), "{k}: {tau:?}");
    }
}

/// Two identical runs give bit-identical torques (no hidden state, clock or randomness; the
/// sensor noise is seeded).
#[test]
fn runs_are_deterministic() {
    let noisy = noisy_sensor();
    let mut hashes = Vec::new();
    for _ in 0..2 {
        let robot = Robot::Husky;
        let mut c = robust_on_circle(robot, 1.0);
        let mut w = Watch::default();
        run_case(
            robot,
            PlantKind::Planar,
            &mut c,
            noisy,
            10.0,
            None,
            &mut [&mut w],
        );
        hashes.push(w.hash);
    }
    assert_eq!(hashes[0], hashes[1]);
}
