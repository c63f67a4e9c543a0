//! The simulator loop of skidlab (Drake's `Simulator` with a periodic sample event): one loop
//! wires plant, sensor and controller on a sample clock with a zero-order hold on the torques;
//! observers (metrics, CSV, recordings, validators) watch and may stop the run.
//!
//! Time is the integer sample index k: t_k = k T_s is computed, never accumulated.

pub mod metrics;
pub mod sensor;
pub mod sim;

pub use metrics::{Metrics, MetricsObserver};
pub use sensor::{PoseSensor, SensorConfig};
pub use sim::{Flow, Observer, RunOutcome, SampleRecord, SimConfig, SimError, run, run_checked};
