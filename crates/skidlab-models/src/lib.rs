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
pub use integrate::{Integrator, IntegratorError, PlantKernel};
pub use linearise::{alpha, beta};
pub use planar::{PlanarKernel, PlanarModel, PlanarPlant};
pub use reduced::{ReducedKernel, ReducedModel, ReducedPlant, torque_law};
pub use resist::{Resistance, ResistanceModel, resistance};

/// Builds an analytic plant of `kind` at rest at `pose` (X [m], Y [m], θ [rad]); `None` for
/// `rapier`, which the physics crate builds.
pub fn build_analytic(
    kind: skidlab_core::PlantKind,
    params: skidlab_core::VehicleParams,
    terrain: skidlab_core::TerrainParams,
    d0_m: f64,
    integrator: Integrator,
    pose: [f64; 3],
) -> Option<Box<dyn skidlab_core::Plant>> {
    use skidlab_core::PlantKind;
    match kind {
        PlantKind::Reduced => Some(Box::new(ReducedPlant::new(
            ReducedModel {
                params,
                terrain,
                d0_m,
            },
            integrator,
            pose,
        ))),
        PlantKind::Planar => Some(Box::new(PlanarPlant::new(
            PlanarModel { params, terrain },
            integrator,
            pose,
        ))),
        PlantKind::Rapier => None,
    }
}

/// The P3-AT-like parameters of the unit tests (m 13 kg, I 0.35 kg m², l_f 0.12 m,
/// l_r 0.14 m, c 0.2 m, R 0.11 m).
#[cfg(test)]
pub(crate) fn test_params() -> skidlab_core::VehicleParams {
    skidlab_core::VehicleParams::new(13.0, 0.35, 0.12, 0.14, 0.2, 0.11).expect("valid")
}
