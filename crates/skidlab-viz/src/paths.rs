//! Entity paths of a skidlab recording. Plant and controller names are the ones of
//! `metrics.json` (`rapier`, `planar`, `reduced`; `adaptive`, `state-feedback`).
//!
//! | path | what | when |
//! |---|---|---|
//! | `/world/ground` | ground plane, coloured by the base μ | static |
//! | `/world/terrain/{i}` | terrain region `i`, coloured by its μ, labelled | static |
//! | `/world/reference` | reference trajectory ζ* | static |
//! | `/world/{plant}/{controller}/vehicle` | pose of `base_link` (Transform3D) | every tick |
//! | `…/vehicle/chassis`, `…/vehicle/wheels` | chassis box and wheel cylinders | static |
//! | `/world/{plant}/{controller}/point_d` | output point D | every tick |
//! | `/world/{plant}/{controller}/trail` | trail of D | every flush |
//! | `/world/{plant}/{controller}/icr` | ICR (empty when \|ω\| ≤ 0.05 rad/s) | every tick |
//! | `/world/{plant}/{controller}/velocity` | CoM velocity arrow (1 s long) | every tick |
//! | `/world/{plant}/{controller}/contact/normal` | per-wheel normal force arrows | physics |
//! | `/world/{plant}/{controller}/contact/friction` | per-wheel friction force arrows | physics |
//! | `/plots/tracking/error/{plant}/{controller}` | ‖ζ − ζ*‖ [m] | every tick |
//! | `/plots/icr/x_icr/{plant}/{controller}` | x_ICR = −v_y/ω [m] | \|ω\| > 0.05 |
//! | `/plots/icr/bounds` | d0, l_f, −l_r (three series) [m] | every tick |
//! | `/plots/slip/{plant}/{controller}` | longitudinal slip s_i, series fl, fr, rl, rr [-] | physics |
//! | `/plots/loads/{plant}/{controller}` | normal loads, series fl, fr, rl, rr [N] | physics |
//! | `/plots/loads/static` | static loads N_front, N_rear [N] | physics |
//! | `/plots/torques/{plant}/{controller}` | applied τ_L, τ_R [N m] | every tick |
//! | `/plots/gains/{plant}/{controller}` | K(t): k_x_pos, …, k_y_acc (six series) | where finite |
//! | `/plots/estimator/{plant}/{controller}/position` | ζ̂ − ζ, series x, y [m] | where finite |
//! | `/plots/estimator/{plant}/{controller}/velocity` | ζ̂' − ζ', series x, y [m/s] | where finite |
//! | `/plots/validation/{name}/{plant}/{controller}/{value,threshold,holds}` | validator | on call |
//! | `/world/{plant}/{controller}/prediction/{planar,reduced}` | ghost path of the analytic model restarted from the physics state | each finished prediction |
//! | `/plots/icr/x_icr_planar_prediction/{plant}/{controller}` | x_ICR of the restarted planar model [m] | validator |
//! | `/plots/ground/{plant}/{controller}/{slope,pitch,roll}_deg` | the ground under the wheels against gravity [deg] | validator, physics |
//! | `/plots/verdicts/{plant}/{controller}/{name}` | verdict lane: lane + 0.8 holds, lane violated | validator |
//! | `/log/validation` | text log of verdict changes | on change |

/// Timeline of every temporal entity: simulation time, a duration in seconds.
pub const TIMELINE: &str = "sim_time";

/// Ground plane.
pub const GROUND: &str = "/world/ground";
/// Root of the terrain regions (`/world/terrain/{i}`).
pub const TERRAIN: &str = "/world/terrain";
/// Reference trajectory.
pub const REFERENCE: &str = "/world/reference";
/// Text log of validation verdict changes.
pub const VALIDATION_LOG: &str = "/log/validation";

/// Root of one run's 3D entities: `/world/{plant}/{controller}`.
pub fn run_root(plant: &str, controller: &str) -> String {
    format!("/world/{plant}/{controller}")
}

/// Pose of the vehicle of a run (its children are `chassis` and `wheels`).
pub fn vehicle(plant: &str, controller: &str) -> String {
    format!("{}/vehicle", run_root(plant, controller))
}

/// A plot series of a run: `/plots/{group}/{quantity}/{plant}/{controller}`.
pub fn run_plot(group: &str, quantity: &str, plant: &str, controller: &str) -> String {
    format!("/plots/{group}/{quantity}/{plant}/{controller}")
}

/// A per-run entity of several series: `/plots/{group}/{plant}/{controller}` (`slip`,
/// `loads`, `torques`, `gains`; `estimator` has `/position` and `/velocity` below it).
pub fn run_group(plant: &str, controller: &str, group: &str) -> String {
    format!("/plots/{group}/{plant}/{controller}")
}

/// d0 and the admissible interval of x_ICR: series d0, l_f, −l_r.
pub const ICR_BOUNDS: &str = "/plots/icr/bounds";
/// Static loads: series N_front, N_rear.
pub const STATIC_LOADS: &str = "/plots/loads/static";

/// A validation series: `/plots/validation/{name}/{plant}/{controller}/{series}` with series
/// `value`, `threshold` or `holds`.
pub fn validation(name: &str, plant: &str, controller: &str, series: &str) -> String {
    format!("/plots/validation/{name}/{plant}/{controller}/{series}")
}

/// The newest finished prediction of an analytic model (`planar` or `reduced`) of a run:
/// `/world/{plant}/{controller}/prediction/{model}`.
pub fn prediction(plant: &str, controller: &str, model: &str) -> String {
    format!("{}/prediction/{model}", run_root(plant, controller))
}

/// The verdict lane of an assumption of a run: `/plots/verdicts/{plant}/{controller}/{name}`.
pub fn verdict_lane(plant: &str, controller: &str, name: &str) -> String {
    format!("/plots/verdicts/{plant}/{controller}/{name}")
}
