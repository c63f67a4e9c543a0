//! Your own controller in Rust: implement `skidlab_core::Controller` (pose in, torques out) and
//! hand it to a `Testbed`. This one is the PD law on the output point D of
//! docs/controller-protocol.md, the same arithmetic as `examples/controllers/pd_d.py` over the
//! pipe, so the two give the same metrics.json.
//!
//! ```sh
//! cargo run --release --example pd_on_d -- scenarios/paper-circle.toml planar out/pd-rust
//! ```

use skidlab::{Plant, Testbed};
use skidlab_core::{ControlTrace, Controller, PoseSample, Reference, WheelTorques};
use skidlab_exec::{PD_TRACE, PdGains, PdLaw};

/// The PD law with the reference it tracks and its trace channels.
struct PdOnD<R: Reference> {
    law: PdLaw,
    reference: R,
    channels: Vec<(String, f64)>,
}

impl<R: Reference + Send> Controller for PdOnD<R> {
    fn name(&self) -> &str {
        "pd-d"
    }
    fn estimator_name(&self) -> &str {
        "backward-difference"
    }
    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        let rf = self.reference.eval(pose.t_s);
        let step = self.law.step(pose.x_m, pose.y_m, pose.theta_rad, &rf);
        for (slot, (_, v)) in self.channels.iter_mut().zip(step.trace()) {
            slot.1 = v;
        }
        let trace = ControlTrace {
            zeta_m: step.zeta_m,
            zeta_ref_m: rf.p_m,
            ..ControlTrace::default()
        };
        (WheelTorques::new(step.tau_l_nm, step.tau_r_nm), trace)
    }
    fn channels(&self) -> &[(String, f64)] {
        &self.channels
    }
}

fn main() -> Result<(), skidlab::Failure> {
    let mut args = std::env::args().skip(1);
    let scenario = args.next().unwrap_or("scenarios/paper-circle.toml".into());
    let plant: Plant = args
        .next()
        .unwrap_or("planar".into())
        .parse()
        .map_err(|e| skidlab::Failure::Input(format!("error: {e}")))?;
    let out = args.next().unwrap_or("out/pd-rust".into());
    let tb = Testbed::from_scenario(&scenario)?.plant(plant).out(&out);
    let s = tb.spec();
    let law = PdLaw::new(
        &s.vehicle.params,
        &s.nominal,
        s.d0_m,
        s.sim.sample_period_s,
        PdGains::default(),
    );
    let channels = PD_TRACE.iter().map(|n| (n.to_string(), f64::NAN)).collect();
    let reference = s.trajectory.clone();
    let report = tb.run(PdOnD {
        law,
        reference,
        channels,
    })?;
    let m = &report.runs[0].metrics;
    println!(
        "{plant} / pd-d: final error {:.3e} m, rms {:.3e} m; wrote {out}/metrics.json",
        m.final_error_m, m.rms_error_m
    );
    Ok(())
}
