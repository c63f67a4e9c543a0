//! Pose-only control of a skid-steer vehicle (spec secs. 4-7): reference trajectories,
//! differentiators, the paper's output-feedback controllers.

pub mod build;
pub mod estimator;
pub mod lyapunov;
pub mod paper;

pub use build::{AdaptiveGains, ControlContext, EstimatorConfig, build};
pub use estimator::{
    Differentiator, Discretisation, Estimate, LevantConfig, LevantRed, StaConfig, StepByStepSta,
};
pub use paper::{ControlError, K0_PAPER, Law, PaperConfig, PaperController};
pub use skidlab_core::reference::{self, RefSample, Trajectory};

// Issue 9: robust remedies for the free ICR (see docs/robust-control.md).
pub mod cascade;
pub mod common;
pub mod dfl;
pub mod dob;
pub mod eso;
pub mod icr;
pub mod integral;
pub mod robust;

pub use cascade::{
    CascadeConfig, CascadeController, CascadeEstimate, FrictionFeedforward, IntegralFrame,
};
pub use common::{ControlBasis, RobustError, TorqueMap, wrap_angle_rad};
pub use dob::{DobConfig, DobController};
pub use eso::{ChainEso, EsoConfig, EsoError};
pub use icr::{IcrAdaptiveConfig, IcrAdaptiveController};
pub use integral::{IntegralConfig, IntegralController, K_INTEGRAL_DEFAULT};
