//! Analytic plants of skidlab (spec secs. 2-4): the planar Caracciolo model with regularised
//! Coulomb friction, the reduced model on the ICR constraint, the torque law that makes
//! η̇ = u, the linearisation terms α and β, and the ODE integrators that advance them.

pub mod coulomb;
pub mod heading;
pub mod integrate;
pub mod linearise;
pub mod planar;
pub mod reduced;
pub mod resist;

pub use heading::HeadingRef;
pub use integrate::{Integrator, IntegratorError};
pub use linearise::{alpha, beta};
pub use planar::{PlanarKernel, PlanarModel, PlanarPlant};
pub use reduced::{ReducedKernel, ReducedModel, ReducedPlant, torque_law};
pub use resist::{Resistance, ResistanceModel, resistance};
