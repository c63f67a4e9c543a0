//! The scenario schema. Sections: `[vehicle]`, `[terrain]`, `[sim]`, `[trajectory]`,
//! `[controller]`, `[estimator]`, `[sensor]`, `[physics]`, `[validation]`, `[outputs]`.
//! Unknown keys are errors: a misspelt gain that is silently ignored spoils a run.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use skidlab_core::num::{short, short_list};
use skidlab_core::terrain::MAX_F_R;
use skidlab_core::{
    ControllerChoice, ControllerKind, Discretisation, EstimatorKind, Eta2SourceKind,
    IntegratorKind, Material, PlantKind, SideCoupling, Trajectory, WheelContact,
};

use crate::diag::{Diagnostic, ScenarioError};

/// A parsed, checked scenario, with its source kept for later diagnostics.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file it came from.
    pub path: PathBuf,
    /// Its text.
    pub source: String,
    /// The content.
    pub spec: ScenarioSpec,
}

/// The file's content.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Free-text name.
    #[serde(default)]
    pub name: Option<String>,
    /// Free-text description (what the scenario reproduces and why its numbers).
    #[serde(default)]
    pub description: Option<String>,
    /// The vehicle.
    pub vehicle: VehicleSpec,
    /// The ground.
    #[serde(default)]
    pub terrain: TerrainSpec,
    /// Clock, integrator, duration, seed.
    #[serde(default)]
    pub sim: SimSpec,
    /// Reference trajectory of the output point.
    pub trajectory: Trajectory,
    /// Controllers.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// Estimator.
    #[serde(default)]
    pub estimator: EstimatorSpec,
    /// Pose sensor.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Physics engine settings.
    #[serde(default)]
    pub physics: PhysicsSpec,
    /// Validator thresholds.
    #[serde(default)]
    pub validation: ValidationSpec,
    /// Outputs.
    #[serde(default)]
    pub outputs: OutputsSpec,
}

/// `[vehicle]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// URDF path, relative to the scenario file.
    pub robot: String,
    /// Initial pose (X [m], Y [m], θ [rad]) of the CoM, at rest.
    #[serde(default)]
    pub initial_pose: [f64; 3],
    /// Wheel radius [m] instead of the one measured from the URDF's wheel collision (for a
    /// wheel whose only collision is a mesh that is not at hand).
    #[serde(default)]
    pub wheel_radius_m: Option<f64>,
    /// Folders for `package://PKG/...` meshes, relative to the scenario file (searched before
    /// `ROS_PACKAGE_PATH`).
    #[serde(default)]
    pub package_paths: Vec<String>,
    /// Movable joints to lock at zero (a continuous joint named here is never a wheel).
    #[serde(default)]
    pub lock_joints: Vec<String>,
    /// Arguments of a xacro robot (`name = "value"`, as `xacro FILE name:=value`; a number or a
    /// boolean is written as TOML writes it: `0.5`, `true`).
    #[serde(
        default,
        skip_serializing_if = "std::collections::BTreeMap::is_empty",
        deserialize_with = "xacro_values"
    )]
    pub xacro_args: std::collections::BTreeMap<String, String>,
}

/// `[vehicle] xacro_args`: strings, numbers and booleans, each as the text xacro is given.
fn xacro_values<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<std::collections::BTreeMap<String, String>, D::Error> {
    use serde::de::Error as _;
    let raw = std::collections::BTreeMap::<String, toml::Value>::deserialize(d)?;
    raw.into_iter()
        .map(|(k, v)| {
            let text = match v {
                toml::Value::String(s) => s,
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Float(f) => f.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                other => {
                    return Err(D::Error::custom(format!(
                        "vehicle.xacro_args.{k} is {}: expected a string, a number or a boolean",
                        other.type_str()
                    )));
                }
            };
            Ok((k, text))
        })
        .collect()
}

/// Why `name := value` cannot be a xacro argument, if it cannot: an empty name, a name
/// holding white space or `=`, or a value holding `:=` (which xacro would read as another
/// argument).
pub fn xacro_arg_problem(name: &str, value: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("an argument name must not be empty")
    } else if name.chars().any(char::is_whitespace) || name.contains('=') {
        Some("an argument name holds no white space and no `=`")
    } else if value.contains(":=") {
        Some("a value must not hold `:=` (xacro would read it as another argument)")
    } else {
        None
    }
}

/// `[terrain]`: a preset, optional μ / f_r overrides, ε of sgn, and regions.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainSpec {
    /// Preset name: asphalt, wet, gravel, grass, snow, ice.
    #[serde(default = "default_preset")]
    pub preset: String,
    /// μ override [-].
    #[serde(default)]
    pub mu: Option<f64>,
    /// f_r override [-].
    #[serde(default)]
    pub f_r: Option<f64>,
    /// ε of the regularised sgn in the analytic models [m/s] (spec sec. 2).
    #[serde(default = "default_eps")]
    pub eps_sgn_m_s: f64,
    /// Patches with their own material; later ones win.
    #[serde(default)]
    pub regions: Vec<RegionSpec>,
    /// `[terrain.slope]`: the ground plane tilted (issue 17); none: level.
    #[serde(default)]
    pub slope: Option<SlopeSpec>,
    /// `[terrain.ground]`: the ground's shape (issue 17); none: the plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<GroundSpec>,
    /// `[terrain.friction_map]`: a raster of μ (and f_r); none: no raster.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_map: Option<FrictionMapSpec>,
}

/// `[terrain.ground]`, tagged by `kind`: the ground's shape in the plane's frame (on top of
/// `[terrain.slope]` if both are given). Only the physics plant sees it; the analytic plants
/// are flat models. Grids (`rough`, `heightfield`) lie south-west corner at `origin_m`
/// (default: centred on the origin); outside a grid the ground is z = 0.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GroundSpec {
    /// The plane z = 0 (the same as no `[terrain.ground]`). A struct variant with no fields,
    /// so that a key written under it (`angle_deg = 5`) is refused like under the others (a
    /// unit variant let serde ignore them).
    Plane {},
    /// Level up to a straight edge, a ramp rising at `angle_deg` to `height_m`, a level
    /// plateau beyond.
    Ramp {
        /// Rise angle [deg], in (0, 45].
        angle_deg: f64,
        /// Height of the plateau [m], in (0, 10].
        height_m: f64,
        /// A point of the ramp's foot [m] (default the origin).
        #[serde(default)]
        edge_m: [f64; 2],
        /// Direction in which it rises [deg], from +x counter-clockwise (default 0).
        #[serde(default)]
        direction_deg: f64,
    },
    /// Level up to a straight edge, a vertical step (a curb) up to `height_m`, level beyond.
    Step {
        /// Step height [m], in (0, 1].
        height_m: f64,
        /// A point of the edge [m] (default the origin).
        #[serde(default)]
        edge_m: [f64; 2],
        /// Direction that crosses the edge upwards [deg] (default 0).
        #[serde(default)]
        direction_deg: f64,
    },
    /// A seeded random surface: Gaussian-filtered white noise with a Gaussian autocorrelation
    /// exp(−r²/ℓ²), scaled to RMS `rms_height_m` (`skidlab_core::ground::rough_grid`).
    Rough {
        /// RMS height [m], in [0, 1].
        rms_height_m: f64,
        /// Correlation length ℓ [m] (> 0).
        correlation_length_m: f64,
        /// Seed of the surface (default 1; independent of `sim.seed`).
        #[serde(default = "default_ground_seed")]
        seed: u64,
        /// Node spacing [m] (default ℓ / 4).
        #[serde(default)]
        cell_m: Option<f64>,
        /// Extent (x, y) [m] (default 20 × 20).
        #[serde(default = "default_rough_size")]
        size_m: [f64; 2],
        /// South-west corner [m] (default: centred on the origin).
        #[serde(default)]
        origin_m: Option<[f64; 2]>,
    },
    /// Heights from a file: a grayscale PNG (16- or 8-bit; height = value / max × scale +
    /// offset) or a CSV grid of numbers (height = value × scale + offset). Seen from above
    /// like a map: the first row is the north edge (largest y), the first column the west
    /// edge; one value per node.
    Heightfield {
        /// The file, relative to the scenario file ([`DATA_FILE_EXTENSIONS`]).
        file: String,
        /// Node spacing [m] (> 0); default the file's (a GeoTIFF's pixel scale, an ESRI
        /// grid's `cellsize`), required for a `.png` or `.csv` file.
        #[serde(default)]
        cell_m: Option<f64>,
        /// Height of the largest PNG value (or of a plain TIFF's integer samples), or factor
        /// of the values of CSV, GeoTIFF and ESRI grid files [m] (default 1).
        #[serde(default = "one_m")]
        height_scale_m: f64,
        /// Added to every height [m] (default 0).
        #[serde(default)]
        height_offset_m: f64,
        /// South-west corner [m] (default: centred on the origin).
        #[serde(default)]
        origin_m: Option<[f64; 2]>,
    },
}

/// `[terrain.friction_map]`: μ (and optionally f_r) per cell from a grayscale PNG (value /
/// max × scale) or a CSV grid (value × scale), laid out like `[terrain.ground]`'s heightfield
/// (first row north). Inside the raster it replaces the base material; regions override it.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionMapSpec {
    /// The μ raster, relative to the scenario file ([`DATA_FILE_EXTENSIONS`]).
    pub mu_file: String,
    /// μ of the largest PNG value, or factor of the CSV values (default 1).
    #[serde(default = "one_m")]
    pub mu_scale: f64,
    /// An f_r raster of the same size (default: the base material's f_r everywhere).
    #[serde(default)]
    pub f_r_file: Option<String>,
    /// f_r of the largest PNG value, or factor of the CSV values (default 1).
    #[serde(default = "one_m")]
    pub f_r_scale: f64,
    /// Cell side [m] (> 0); default the μ file's (a GeoTIFF's pixel scale, an ESRI grid's
    /// `cellsize`), required for a `.png` or `.csv` file.
    #[serde(default)]
    pub cell_m: Option<f64>,
    /// South-west corner [m] (default: centred on the origin).
    #[serde(default)]
    pub origin_m: Option<[f64; 2]>,
}

/// Largest node spacing of a heightfield [m] (a vehicle must span a few cells).
pub const MAX_HEIGHTFIELD_CELL_M: f64 = 10.0;

/// The endings of heightfield and raster files skidlab reads: PNG and CSV grids, GeoTIFF (and
/// plain TIFF) and ESRI ASCII grids.
pub const DATA_FILE_EXTENSIONS: [&str; 5] = ["png", "csv", "tif", "tiff", "asc"];

/// The data files skidlab reads, as messages name them.
const DATA_FILE_KINDS: &str = "a .png, .csv, .tif (GeoTIFF) or .asc (ESRI ASCII grid) file";

/// True if a data file of this name carries no cell size of its own (`.png`, `.csv`), so
/// that the scenario must give `cell_m`.
pub fn data_file_needs_cell(file: &str) -> bool {
    matches!(data_file_ext(Path::new(file)).as_str(), "png" | "csv")
}

/// A data file's ending, in lower case (`""` without one): what its reader is chosen by.
pub fn data_file_ext(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

fn default_ground_seed() -> u64 {
    1
}
fn default_rough_size() -> [f64; 2] {
    [20.0, 20.0]
}
fn one_m() -> f64 {
    1.0
}

/// `[terrain.slope]`: a plane tilted by `angle_deg` whose steepest ascent points along
/// `uphill_deg` (in the plane's x-y frame, from +x counter-clockwise). Poses, the reference and
/// the regions live in the plane's frame. `model` says what the planar analytic model assumes:
/// `"slope"` (its in-plane gravity and the loads on cos α, spec sec. 2b; the default) or
/// `"flat"` (the level model, to measure what ignoring the slope costs). The reduced model
/// and the controllers always assume level ground.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SlopeSpec {
    /// Slope angle α [deg], in [0, 45].
    pub angle_deg: f64,
    /// Direction of steepest ascent ψ [deg] (default 0: uphill along +x).
    #[serde(default)]
    pub uphill_deg: f64,
    /// What the planar model assumes.
    #[serde(default)]
    pub model: SlopeModel,
    /// With `model = "slope"`: shift load downhill quasi-statically, with the CoM height
    /// from the URDF (spec sec. 2b; default true). `false` carries the static loads on cos α
    /// only, to measure what the transfer adds.
    #[serde(default = "yes")]
    pub load_transfer: bool,
}

fn yes() -> bool {
    true
}

/// What the planar analytic model assumes of a slope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SlopeModel {
    /// In-plane gravity and the loads on cos α (spec sec. 2b).
    #[default]
    Slope,
    /// Level ground (the slope ignored).
    Flat,
}

fn default_preset() -> String {
    "asphalt".into()
}
fn default_eps() -> f64 {
    1e-3
}

impl Default for TerrainSpec {
    fn default() -> Self {
        Self {
            preset: default_preset(),
            mu: None,
            f_r: None,
            eps_sgn_m_s: default_eps(),
            regions: vec![],
            slope: None,
            ground: None,
            friction_map: None,
        }
    }
}

/// `[[terrain.regions]]`: a rectangle (`x_min_m`, `x_max_m`, `y_min_m`, `y_max_m`) or a polygon
/// (`polygon_m`), with a preset and/or μ, f_r.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Name for plots.
    #[serde(default)]
    pub name: Option<String>,
    /// Preset of the patch.
    #[serde(default)]
    pub preset: Option<String>,
    /// μ of the patch.
    #[serde(default)]
    pub mu: Option<f64>,
    /// f_r of the patch.
    #[serde(default)]
    pub f_r: Option<f64>,
    /// Rectangle lower x [m].
    #[serde(default)]
    pub x_min_m: Option<f64>,
    /// Rectangle upper x [m].
    #[serde(default)]
    pub x_max_m: Option<f64>,
    /// Rectangle lower y [m].
    #[serde(default)]
    pub y_min_m: Option<f64>,
    /// Rectangle upper y [m].
    #[serde(default)]
    pub y_max_m: Option<f64>,
    /// Polygon vertices [[x, y], ...] [m].
    #[serde(default)]
    pub polygon_m: Option<Vec<[f64; 2]>>,
}

/// `[sim]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Duration [s].
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// T_s: control sample period [s].
    #[serde(default = "default_ts")]
    pub sample_period_s: f64,
    /// h: analytic plant sub-step [s]; must divide T_s.
    #[serde(default = "default_h")]
    pub plant_step_s: f64,
    /// Analytic plant integrator: `ode3`, `rk4`, `ros2` (Rosenbrock, for the stiff friction) or
    /// `dopri5`.
    #[serde(default = "default_integrator")]
    pub integrator: IntegratorKind,
    /// Relative tolerance of `dopri5`.
    #[serde(default = "default_tol")]
    pub rtol: f64,
    /// Absolute tolerance of `dopri5`.
    #[serde(default = "default_tol")]
    pub atol: f64,
    /// Seed of every random stream.
    #[serde(default)]
    pub seed: u64,
    /// Torque saturation of each side [N m].
    #[serde(default)]
    pub torque_limit_nm: Option<f64>,
    /// Plants `run` uses when `--plant` is not given: `reduced`, `planar`, `rapier`.
    #[serde(default = "default_plants")]
    pub plants: Vec<PlantKind>,
    /// Largest sane speed [m/s]; beyond it the run stops as diverged.
    #[serde(default = "default_max_speed")]
    pub max_speed_m_s: f64,
    /// Budget of integrator / physics steps of one run (samples × sub-steps per sample);
    /// `--max-steps` overrides it. Default: skidlab's (2e9).
    #[serde(default)]
    pub max_steps: Option<u64>,
}

fn default_duration() -> f64 {
    100.0
}
fn default_ts() -> f64 {
    1e-3
}
fn default_h() -> f64 {
    1e-4
}
fn default_integrator() -> IntegratorKind {
    IntegratorKind::Rk4
}
fn default_tol() -> f64 {
    1e-8
}
fn default_plants() -> Vec<PlantKind> {
    vec![PlantKind::Reduced, PlantKind::Planar]
}
fn default_max_speed() -> f64 {
    20.0
}

impl Default for SimSpec {
    fn default() -> Self {
        Self {
            duration_s: default_duration(),
            sample_period_s: default_ts(),
            plant_step_s: default_h(),
            integrator: default_integrator(),
            rtol: default_tol(),
            atol: default_tol(),
            seed: 0,
            torque_limit_nm: None,
            plants: default_plants(),
            max_speed_m_s: default_max_speed(),
            max_steps: None,
        }
    }
}

/// `[controller]`: which controllers run and their settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Controllers `run` uses when `--controller` is not given.
    #[serde(default = "default_controllers")]
    pub names: Vec<ControllerChoice>,
    /// d0 [m]; default l_f / 2 (spec sec. 9).
    #[serde(default)]
    pub d0_m: Option<f64>,
    /// Smallest |η1| in α⁻¹ [m/s]; default: 1.2 × 2.4142 d0 (1 + m d0²/I), floored at 0.1
    /// (spec sec. 9 item 2).
    #[serde(default)]
    pub eta1_min_m_s: Option<f64>,
    /// K0.
    #[serde(default = "default_k0")]
    pub k0: [f64; 3],
    /// Controller's belief of μ as a factor of the terrain's base μ (1.2 = 20 % high).
    #[serde(default = "one")]
    pub mu_belief_scale: f64,
    /// Controller's belief of f_r as a factor of the terrain's base f_r.
    #[serde(default = "one")]
    pub f_r_belief_scale: f64,
    /// Source of η2 = −d0 ω: `acceleration` (η2 = −d0 (ζ̂''·e2)/η1, the paper's chain) or
    /// `heading` (ω from a super-twisting differentiator of the measured heading).
    #[serde(default = "default_eta2_source")]
    pub eta2_source: Eta2SourceKind,
    /// Lipschitz bound of ω̇ for the heading differentiator [rad/s³].
    #[serde(default = "default_heading_l")]
    pub heading_lipschitz: f64,
    /// Traction limit of the `robust` controller, as a multiple of each side's Coulomb traction
    /// capacity under the believed μ (μ m g R / 2 per side); 0 disables it. A torque above the
    /// capacity only spins the wheels up (measured on rapier snow and ice, docs/robust-control.md).
    #[serde(default = "default_traction")]
    pub traction_limit_factor: f64,
    /// Adaptive law.
    #[serde(default)]
    pub adaptive: AdaptiveSpec,
    /// External controllers (`exec:COMMAND`): their timeouts.
    #[serde(default)]
    pub exec: ExecSpec,
}

/// `[controller.exec]`: how long skidlab waits for an external controller
/// (docs/controller-protocol.md).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExecSpec {
    /// Time allowed for the `ready` line after the hello [s] (default 10).
    #[serde(default = "default_startup_timeout")]
    pub startup_timeout_s: f64,
    /// Time allowed for each sample's reply [s] (default 2).
    #[serde(default = "default_sample_timeout")]
    pub sample_timeout_s: f64,
}

fn default_startup_timeout() -> f64 {
    10.0
}
fn default_sample_timeout() -> f64 {
    2.0
}

impl Default for ExecSpec {
    fn default() -> Self {
        Self {
            startup_timeout_s: default_startup_timeout(),
            sample_timeout_s: default_sample_timeout(),
        }
    }
}

fn default_traction() -> f64 {
    1.5
}

fn default_eta2_source() -> Eta2SourceKind {
    Eta2SourceKind::Acceleration
}
fn default_heading_l() -> f64 {
    20.0
}

fn default_controllers() -> Vec<ControllerChoice> {
    vec![
        ControllerKind::Adaptive.into(),
        ControllerKind::StateFeedback.into(),
    ]
}
fn default_k0() -> [f64; 3] {
    [-1.0, -2.4142, -2.4142]
}
fn one() -> f64 {
    1.0
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            names: default_controllers(),
            d0_m: None,
            eta1_min_m_s: None,
            k0: default_k0(),
            mu_belief_scale: 1.0,
            f_r_belief_scale: 1.0,
            eta2_source: default_eta2_source(),
            heading_lipschitz: default_heading_l(),
            traction_limit_factor: default_traction(),
            adaptive: AdaptiveSpec::default(),
            exec: ExecSpec::default(),
        }
    }
}

/// `[controller.adaptive]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// γ.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// σ [1/s].
    #[serde(default = "default_sigma")]
    pub sigma: f64,
    /// diag Q.
    #[serde(default = "default_q")]
    pub q_diag: [f64; 3],
}

fn default_gamma() -> f64 {
    1.0
}
fn default_sigma() -> f64 {
    0.05
}
fn default_q() -> [f64; 3] {
    [1.0; 3]
}

impl Default for AdaptiveSpec {
    fn default() -> Self {
        Self {
            gamma: default_gamma(),
            sigma: default_sigma(),
            q_diag: default_q(),
        }
    }
}

/// `[estimator]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSpec {
    /// `sta` (step-by-step super-twisting) or `levant`.
    #[serde(default = "default_est")]
    pub kind: EstimatorKind,
    /// `implicit` or `explicit` (sta only).
    #[serde(default = "default_disc")]
    pub discretisation: Discretisation,
    /// k11, k12, k21, k22 (paper: 3, 2, 3, 2).
    #[serde(default = "default_k")]
    pub k: [f64; 4],
    /// Lipschitz bounds L1, L2 scaling the gains.
    #[serde(default = "default_l")]
    pub lipschitz: [f64; 2],
    /// T2* [s].
    #[serde(default = "default_t2")]
    pub t2_star_s: f64,
    /// Levant λ2, λ1, λ0.
    #[serde(default = "default_levant")]
    pub levant_lambda: [f64; 3],
    /// Levant's Lipschitz bound L.
    #[serde(default = "default_levant_l")]
    pub levant_lipschitz: f64,
}

fn default_est() -> EstimatorKind {
    EstimatorKind::Sta
}
fn default_disc() -> Discretisation {
    Discretisation::Implicit
}
fn default_k() -> [f64; 4] {
    [3.0, 2.0, 3.0, 2.0]
}
fn default_l() -> [f64; 2] {
    [1.0, 1.0]
}
fn default_t2() -> f64 {
    1.0
}
fn default_levant() -> [f64; 3] {
    [2.0, 2.12, 1.1]
}
fn default_levant_l() -> f64 {
    1.0
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self {
            kind: default_est(),
            discretisation: default_disc(),
            k: default_k(),
            lipschitz: default_l(),
            t2_star_s: default_t2(),
            levant_lambda: default_levant(),
            levant_lipschitz: default_levant_l(),
        }
    }
}

/// `[sensor]`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// σ of the position noise [m].
    #[serde(default)]
    pub sigma_pos_m: f64,
    /// σ of the heading noise [rad].
    #[serde(default)]
    pub sigma_theta_rad: f64,
    /// Delay [samples].
    #[serde(default)]
    pub delay_samples: usize,
}

/// The allowed `[physics] pgs_iterations` (also `drive --pgs-iterations`).
pub const PGS_ITERATIONS: std::ops::RangeInclusive<usize> = 1..=100;

/// `[physics]`: rapier settings (used by the rapier plant).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// Physics step [s] (default 1 ms); must divide T_s.
    #[serde(default)]
    pub dt_s: Option<f64>,
    /// Solver iterations.
    #[serde(default)]
    pub solver_iterations: Option<usize>,
    /// Rapier's internal PGS iterations per substep (default 1). Heavy wheels on a chassis of
    /// little inertia need more: the Rover Robotics Mega on ice tipped over within 1.4 s with
    /// 1 and ran with 4 (docs/physics.md).
    #[serde(default)]
    pub pgs_iterations: Option<usize>,
    /// Wheel contact geometry: `sphere` (default), `cylinder`, `cylinder-one-point` (see
    /// docs/physics.md).
    #[serde(default)]
    pub wheel_contact: Option<WheelContact>,
    /// Drivetrain coupling of the two wheels of a side: `none` (default: each wheel takes
    /// τ_side / 2 on its own) or `chain` (both wheels of a side held to one spin rate, as the
    /// reduced model assumes; see docs/physics.md).
    #[serde(default)]
    pub side_coupling: Option<SideCoupling>,
}

/// `[validation]`: thresholds of the validator (documented in docs/validation.md).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationSpec {
    /// Largest relative deviation of a wheel's normal load from its static value.
    #[serde(default)]
    pub load_rel_tol: Option<f64>,
    /// Largest |longitudinal slip|.
    #[serde(default)]
    pub slip_tol: Option<f64>,
    /// Smallest |ω| for x_ICR to be evaluated [rad/s].
    #[serde(default)]
    pub omega_min_rad_s: Option<f64>,
    /// Largest prediction error at 1 s [m].
    #[serde(default)]
    pub prediction_tol_m: Option<f64>,
    /// Bound f⁺ on ‖f̂‖² [N²].
    #[serde(default)]
    pub f_plus_n2: Option<f64>,
    /// Largest slope of the ground under the wheels for the flat-ground assumption [deg].
    #[serde(default)]
    pub flat_ground_deg: Option<f64>,
}

/// `[outputs]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputsSpec {
    /// Write every n-th sample to timeseries.csv.
    #[serde(default = "default_every")]
    pub timeseries_every: usize,
}

fn default_every() -> usize {
    10
}

impl Default for OutputsSpec {
    fn default() -> Self {
        Self {
            timeseries_every: default_every(),
        }
    }
}

/// Largest number of integrator or physics sub-steps per control sample (`sim.sample_period_s`
/// over `sim.plant_step_s` or `physics.dt_s`).
pub const MAX_SUBSTEPS_PER_SAMPLE: f64 = 1e5;
/// Largest friction coefficient of a terrain or region (real ones are below 1.5).
pub const MAX_MU: f64 = 10.0;
/// Largest scenario file [bytes].
pub const MAX_SCENARIO_BYTES: u64 = skidlab_core::io::MAX_INPUT_BYTES;

/// serde loses the place of a wrong value inside an internally tagged table (`[terrain.ground]`
/// with `kind = ...`): its error points at the table's header. Finds the one key of that table
/// whose value is the one the message quotes (`invalid value: integer `-1`, expected u64`,
/// `invalid type: string "10"`) or, for `invalid length N`, the one array of N elements, as
/// its dotted name and the value's span; `None` when it is not exactly one.
fn value_in_table(
    source: &str,
    span: std::ops::Range<usize>,
    message: &str,
) -> Option<(String, std::ops::Range<usize>)> {
    if !source.get(span.clone())?.starts_with('[') {
        return None;
    }
    // What identifies the value: the text serde quotes (`-1`), a string it names
    // (`invalid type: string "10"`), or an array's length (`invalid length 3`).
    let quoted = message.split('`').nth(1).map(str::to_owned).or_else(|| {
        let rest = message.split("string \"").nth(1)?;
        rest.rsplit_once('"').map(|(v, _)| format!("\"{v}\""))
    });
    let length: Option<usize> = message
        .split("invalid length ")
        .nth(1)
        .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok());
    if quoted.is_none() && length.is_none() {
        return None;
    }
    let matches = |v: &toml_edit::Value, text: &str| match (&quoted, length) {
        (Some(q), _) => text.trim() == q,
        (None, Some(n)) => v.as_array().is_some_and(|a| a.len() == n),
        (None, None) => false,
    };
    let doc = toml_edit::Document::parse(source).ok()?;
    let mut found = Vec::new();
    let mut stack: Vec<(String, &toml_edit::Table)> = vec![(String::new(), doc.as_table())];
    while let Some((name, t)) = stack.pop() {
        let at_header = t.span().is_some_and(|s| s.start == span.start);
        for (k, item) in t.iter() {
            let dotted = if name.is_empty() {
                k.to_string()
            } else {
                format!("{name}.{k}")
            };
            if let Some(sub) = item.as_table() {
                stack.push((dotted, sub));
            } else if at_header
                && let Some(v) = item.as_value()
                && let Some(s) = v.span()
                && source.get(s.clone()).is_some_and(|text| matches(v, text))
            {
                found.push((dotted, s));
            }
        }
    }
    (found.len() == 1).then(|| found.remove(0))
}

impl Scenario {
    /// Reads, parses and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let shown = path.display().to_string();
        let source = skidlab_core::io::read_input_text(path, MAX_SCENARIO_BYTES).map_err(|e| {
            ScenarioError::plain(&shown, format!("cannot read scenario file `{shown}`: {e}"))
        })?;
        Self::parse(path, source)
    }

    /// Parses and checks scenario text that came from `path`.
    pub fn parse(path: &Path, source: String) -> Result<Self, ScenarioError> {
        let shown = path.display().to_string();
        let spec: ScenarioSpec = match toml::from_str(&source) {
            Ok(s) => s,
            Err(e) => {
                let message = e.message().trim().to_string();
                let d = match e.span().and_then(|s| value_in_table(&source, s, &message)) {
                    Some((key, span)) => Diagnostic {
                        message: format!("{key}: {message}"),
                        span: Some(span),
                    },
                    None => {
                        // toml's own words name neither the key nor the rule.
                        let key = e
                            .span()
                            .and_then(|s| source.get(s))
                            .map(|k| k.trim().trim_matches(['[', ']']).trim().to_owned())
                            .filter(|k| !k.is_empty() && !k.contains('\n'));
                        let message = match key {
                            Some(k) if message == "duplicate key" => format!(
                                "duplicate key `{k}`: a key or table may appear once (merge the \
                                 two)"
                            ),
                            _ => message,
                        };
                        Diagnostic {
                            message,
                            span: e.span(),
                        }
                    }
                };
                return Err(ScenarioError::new(&shown, &source, vec![d]));
            }
        };
        let sc = Scenario {
            path: path.to_path_buf(),
            source,
            spec,
        };
        let diags = sc.check();
        if diags.is_empty() {
            Ok(sc)
        } else {
            Err(ScenarioError::new(&shown, &sc.source, diags))
        }
    }

    /// Byte span of a dotted key path (`["controller", "d0_m"]`), or of the nearest existing
    /// parent table.
    pub fn span_of(&self, key: &[&str]) -> Option<std::ops::Range<usize>> {
        let doc = toml_edit::Document::parse(self.source.as_str()).ok()?;
        let mut item = doc.as_item();
        let mut best = None;
        for k in key {
            let next = match k.parse::<usize>() {
                Ok(i) => item.get(i),
                Err(_) => item.get(*k),
            };
            match next {
                Some(n) => {
                    item = n;
                    if let Some(s) = item.span() {
                        best = Some(s);
                    } else if let Some(t) = item
                        .as_table_like()
                        .and_then(|_| item.as_table())
                        .and_then(|t| t.span())
                    {
                        best = Some(t);
                    }
                }
                None => break,
            }
        }
        best
    }

    /// A diagnostic pointing at a key.
    pub fn diag_at(&self, key: &[&str], message: String) -> Diagnostic {
        Diagnostic {
            message,
            span: self.span_of(key),
        }
    }

    /// An error pointing at a key (for checks made by the caller, e.g. d0 < l_f from the URDF).
    pub fn error_at(&self, key: &[&str], message: String) -> ScenarioError {
        ScenarioError::new(
            &self.path.display().to_string(),
            &self.source,
            vec![self.diag_at(key, message)],
        )
    }

    /// Several errors at once.
    pub fn errors(&self, diags: Vec<Diagnostic>) -> ScenarioError {
        ScenarioError::new(&self.path.display().to_string(), &self.source, diags)
    }

    /// The robot URDF path, resolved against the scenario's folder.
    pub fn robot_path(&self) -> PathBuf {
        let r = Path::new(&self.spec.vehicle.robot);
        if r.is_absolute() {
            r.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(r)
        }
    }

    /// Why `vehicle.robot` names no regular file, pointing at the key; `None` if it does. Not
    /// part of the scenario's own checks: a run given another robot (`--robot`) never reads
    /// this one, so the runner asks only when it is about to.
    pub fn robot_file_problem(&self) -> Option<ScenarioError> {
        let v = &self.spec.vehicle;
        let why = skidlab_core::io::not_a_file(&self.robot_path())?;
        Some(self.error_at(
            &["vehicle", "robot"],
            format!(
                "vehicle.robot = \"{}\": {why} `{}` (paths are relative to the scenario file)",
                v.robot,
                self.robot_path().display()
            ),
        ))
    }

    /// The `[vehicle]` package folders, resolved against the scenario's folder.
    pub fn package_paths(&self) -> Vec<PathBuf> {
        let dir = self.path.parent().unwrap_or(Path::new("."));
        self.spec
            .vehicle
            .package_paths
            .iter()
            .map(|p| {
                let p = Path::new(p);
                if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    dir.join(p)
                }
            })
            .collect()
    }

    /// The base material of the terrain (preset with overrides).
    pub fn base_material(&self) -> Material {
        let t = &self.spec.terrain;
        let mut m = Material::preset(&t.preset).unwrap_or(Material {
            name: t.preset.clone(),
            mu: 0.0,
            f_r: 0.0,
        });
        if let Some(mu) = t.mu {
            m.mu = mu;
            if t.f_r.is_none() && Material::preset(&t.preset).is_none() {
                m.name = "custom".into();
            }
        }
        if let Some(f) = t.f_r {
            m.f_r = f;
        }
        m
    }

    /// Cross-field checks that need nothing but the file: one function per section, every
    /// problem found reported at once.
    fn check(&self) -> Vec<Diagnostic> {
        let mut d = Vec::new();
        self.check_array_lengths(&mut d);
        self.check_vehicle(&mut d);
        self.check_terrain(&mut d);
        self.check_regions(&mut d);
        self.check_ground(&mut d);
        self.check_sim(&mut d);
        self.check_trajectory(&mut d);
        self.check_controller(&mut d);
        self.check_estimator(&mut d);
        self.check_sensor(&mut d);
        self.check_physics(&mut d);
        self.check_validation_and_outputs(&mut d);
        d
    }

    /// A diagnostic at `key` unless `ok`: "`name` = v must be `what`", named after the key.
    fn require(
        &self,
        d: &mut Vec<Diagnostic>,
        key: &[&str],
        name: &str,
        v: f64,
        ok: bool,
        what: &str,
    ) {
        if !ok {
            d.push(self.diag_at(key, format!("{name} = {} must be {what}", short(v))));
        }
    }

    /// A list of kinds (plants, controllers) that must name at least one and none twice.
    fn kind_list<T: PartialEq + std::fmt::Display>(
        &self,
        d: &mut Vec<Diagnostic>,
        key: &[&str],
        list: &[T],
        valid: &[&str],
        what: &str,
    ) {
        let name = key_name(key);
        if list.is_empty() {
            let valid = valid.join(", ");
            let message = format!("{name} is empty: expected one or more of {valid}");
            d.push(self.diag_at(key, message));
        }
        if let Some(k) = repeated(list) {
            let message = format!("{name} lists `{k}` more than once: each {what} runs once");
            d.push(self.diag_at(key, message));
        }
    }

    /// A value that must be a finite number > 0.
    fn pos(&self, d: &mut Vec<Diagnostic>, key: &[&str], v: f64) {
        let ok = v.is_finite() && v > 0.0;
        self.require(d, key, &key_name(key), v, ok, "a finite number > 0");
    }

    /// Every entry of an array that must be finite and > 0 (named "`key` entry").
    fn pos_each(&self, d: &mut Vec<Diagnostic>, key: &[&str], vs: &[f64]) {
        let name = format!("{} entry", key_name(key));
        for &v in vs {
            let ok = v.is_finite() && v > 0.0;
            self.require(d, key, &name, v, ok, "a finite number > 0");
        }
    }

    /// A value that must be a finite number >= 0.
    fn nonneg(&self, d: &mut Vec<Diagnostic>, key: &[&str], v: f64) {
        let ok = v.is_finite() && v >= 0.0;
        self.require(d, key, &key_name(key), v, ok, "a finite number >= 0");
    }

    /// A rolling-resistance coefficient: finite, >= 0 and at most [`MAX_F_R`].
    fn f_r(&self, d: &mut Vec<Diagnostic>, key: &[&str], v: f64) {
        self.nonneg(d, key, v);
        if v.is_finite() && v > MAX_F_R {
            let what = format!(
                "at most {} (a resistance as large as the wheel's load; real grounds are below \
                 about 0.3: is it a percentage?)",
                short(MAX_F_R)
            );
            self.require(d, key, &key_name(key), v, false, &what);
        }
    }

    /// A friction coefficient: finite, >= 0 and at most [`MAX_MU`].
    fn mu(&self, d: &mut Vec<Diagnostic>, key: &[&str], v: f64) {
        let ok = v.is_finite() && (0.0..=MAX_MU).contains(&v);
        let what = format!("a friction coefficient in [0, {}]", short(MAX_MU));
        self.require(d, key, &key_name(key), v, ok, &what);
    }

    /// Fixed-size arrays must have exactly their size (serde reads the first N entries of a
    /// longer array and drops the rest without a word).
    fn check_array_lengths(&self, d: &mut Vec<Diagnostic>) {
        let Ok(doc) = toml_edit::Document::parse(self.source.as_str()) else {
            return;
        };
        let item_at = |key: &[&str]| -> Option<&toml_edit::Item> {
            let mut item = doc.as_item();
            for k in key {
                item = match k.parse::<usize>() {
                    Ok(i) => item.get(i)?,
                    Err(_) => item.get(*k)?,
                };
            }
            Some(item)
        };
        let mut want = |key: &[&str], name: &str, n: usize| {
            if let Some(a) = item_at(key).and_then(|i| i.as_array())
                && a.len() != n
            {
                d.push(self.diag_at(
                    key,
                    format!("{name} has {} entries, expected exactly {n}", a.len()),
                ));
            }
        };
        for (key, n) in [
            (&["vehicle", "initial_pose"][..], 3),
            (&["trajectory", "centre_m"][..], 2),
            (&["trajectory", "start_m"][..], 2),
            (&["controller", "k0"][..], 3),
            (&["controller", "adaptive", "q_diag"][..], 3),
            (&["estimator", "k"][..], 4),
            (&["estimator", "lipschitz"][..], 2),
            (&["estimator", "levant_lambda"][..], 3),
            (&["terrain", "ground", "edge_m"][..], 2),
            (&["terrain", "ground", "size_m"][..], 2),
            (&["terrain", "ground", "origin_m"][..], 2),
            (&["terrain", "friction_map", "origin_m"][..], 2),
        ] {
            want(key, &key.join("."), n);
        }
        for (i, r) in self.spec.terrain.regions.iter().enumerate() {
            let n = r.polygon_m.as_ref().map(|p| p.len()).unwrap_or(0);
            let idx = i.to_string();
            for j in 0..n {
                let jdx = j.to_string();
                let name = format!("terrain.regions[{i}].polygon_m[{j}]");
                want(&["terrain", "regions", &idx, "polygon_m", &jdx], &name, 2);
            }
        }
    }

    fn check_vehicle(&self, d: &mut Vec<Diagnostic>) {
        let v = &self.spec.vehicle;
        if v.robot.trim().is_empty() {
            d.push(self.diag_at(
                &["vehicle", "robot"],
                "vehicle.robot is empty: expected a URDF path".into(),
            ));
        }
        for (name, value) in &v.xacro_args {
            if let Some(why) = xacro_arg_problem(name, value) {
                d.push(self.diag_at(
                    &["vehicle", "xacro_args"],
                    format!("vehicle.xacro_args: `{name}`: {why}"),
                ));
            }
        }
        if let Some(r) = v.wheel_radius_m {
            self.pos(d, &["vehicle", "wheel_radius_m"], r);
            let max = skidlab_core::params::MAX_WHEEL_RADIUS_M;
            if r.is_finite() && r > max {
                d.push(self.diag_at(
                    &["vehicle", "wheel_radius_m"],
                    format!(
                        "vehicle.wheel_radius_m = {} m must be at most {} m",
                        short(r),
                        short(max)
                    ),
                ));
            }
        }
        if v.initial_pose.iter().any(|x| !x.is_finite()) {
            d.push(self.diag_at(
                &["vehicle", "initial_pose"],
                format!(
                    "vehicle.initial_pose = {} must be finite",
                    short_list(&v.initial_pose)
                ),
            ));
        } else if v.initial_pose[2].abs() > std::f64::consts::TAU {
            // A heading: beyond a turn or two it only loses precision (at 1e20 rad the
            // heading can no longer change by a sample's rotation).
            d.push(self.diag_at(
                &["vehicle", "initial_pose"],
                format!(
                    "vehicle.initial_pose: heading θ = {} rad must be within ±2π rad",
                    short(v.initial_pose[2])
                ),
            ));
        }
    }

    fn check_terrain(&self, d: &mut Vec<Diagnostic>) {
        let t = &self.spec.terrain;
        if Material::preset(&t.preset).is_none() && t.mu.is_none() {
            d.push(self.diag_at(
                &["terrain", "preset"],
                format!("terrain.preset = \"{}\" is not a preset; expected one of {:?} (or give terrain.mu)", t.preset, Material::preset_names()),
            ));
        }
        if let Some(mu) = t.mu {
            self.mu(d, &["terrain", "mu"], mu);
        }
        if let Some(f) = t.f_r {
            self.f_r(d, &["terrain", "f_r"], f);
        }
        self.pos(d, &["terrain", "eps_sgn_m_s"], t.eps_sgn_m_s);
        if let Some(sl) = &t.slope {
            if !(sl.angle_deg.is_finite() && (0.0..=45.0).contains(&sl.angle_deg)) {
                d.push(self.diag_at(
                    &["terrain", "slope", "angle_deg"],
                    format!(
                        "terrain.slope.angle_deg = {}: must be a number of degrees in [0, 45]",
                        skidlab_core::num::short(sl.angle_deg)
                    ),
                ));
            }
            if !sl.uphill_deg.is_finite() {
                d.push(self.diag_at(
                    &["terrain", "slope", "uphill_deg"],
                    format!(
                        "terrain.slope.uphill_deg = {}: must be a finite number of degrees",
                        skidlab_core::num::short(sl.uphill_deg)
                    ),
                ));
            }
        }
    }

    /// `[terrain.ground]` and `[terrain.friction_map]`: the numbers and that the files exist
    /// (their content is read and checked by the runner's resolve).
    fn check_ground(&self, d: &mut Vec<Diagnostic>) {
        let t = &self.spec.terrain;
        match &t.ground {
            None | Some(GroundSpec::Plane {}) => {}
            Some(GroundSpec::Ramp {
                angle_deg,
                height_m,
                edge_m,
                direction_deg,
            }) => {
                self.ground_in_range(d, "angle_deg", *angle_deg, 0.0, 45.0, true);
                self.ground_in_range(d, "height_m", *height_m, 0.0, 10.0, true);
                self.check_ground_edge(d, edge_m, *direction_deg);
                // A very shallow ramp never reaches its plateau on the physics ground.
                let run_m = height_m / angle_deg.to_radians().tan();
                let max = skidlab_core::ground::MAX_RAMP_RUN_M;
                if *angle_deg > 0.0 && *height_m > 0.0 && run_m > max {
                    d.push(self.diag_at(
                        &["terrain", "ground", "angle_deg"],
                        format!(
                            "terrain.ground.angle_deg = {}: the ramp rises {} m over {} m, beyond the ground's {} m (give a steeper ramp or a lower height_m)",
                            short(*angle_deg),
                            short(*height_m),
                            skidlab_core::num::rounded(run_m, 4),
                            short(max)
                        ),
                    ));
                }
            }
            Some(GroundSpec::Step {
                height_m,
                edge_m,
                direction_deg,
            }) => {
                self.ground_in_range(d, "height_m", *height_m, 0.0, 1.0, true);
                self.check_ground_edge(d, edge_m, *direction_deg);
            }
            Some(GroundSpec::Rough {
                rms_height_m,
                correlation_length_m,
                cell_m,
                size_m,
                origin_m,
                ..
            }) => self.check_rough_ground(
                d,
                *rms_height_m,
                *correlation_length_m,
                *cell_m,
                size_m,
                origin_m.as_ref(),
            ),
            Some(GroundSpec::Heightfield {
                file,
                cell_m,
                height_scale_m,
                height_offset_m,
                origin_m,
            }) => {
                self.check_input_file(d, &Self::ground_key("file"), "terrain.ground.file", file);
                match cell_m {
                    Some(c) => {
                        self.ground_in_range(d, "cell_m", *c, 0.0, MAX_HEIGHTFIELD_CELL_M, true)
                    }
                    None if data_file_needs_cell(file) => d.push(self.diag_at(
                        &Self::ground_key("file"),
                        format!(
                            "terrain.ground.cell_m is missing: \"{file}\" carries no node \
                             spacing (a GeoTIFF or an ESRI .asc grid does); give it in metres"
                        ),
                    )),
                    None => {}
                }
                self.ground_finite(d, "height_scale_m", *height_scale_m);
                self.ground_finite(d, "height_offset_m", *height_offset_m);
                if let Some(o) = origin_m {
                    self.ground_finite2(d, "origin_m", o);
                }
            }
        }
        if let Some(fm) = &t.friction_map {
            self.check_friction_map(d, fm);
        }
    }

    /// The key of `terrain.ground.F`.
    fn ground_key(f: &'static str) -> [&'static str; 3] {
        ["terrain", "ground", f]
    }

    /// `terrain.ground.F` must be a number in (lo, hi] (`open_lo`) or [lo, hi].
    fn ground_in_range(
        &self,
        d: &mut Vec<Diagnostic>,
        f: &'static str,
        v: f64,
        lo: f64,
        hi: f64,
        open_lo: bool,
    ) {
        let ok = v.is_finite() && v <= hi && (v > lo || (!open_lo && v == lo));
        if !ok {
            let l = if open_lo { "(" } else { "[" };
            d.push(self.diag_at(
                &Self::ground_key(f),
                format!(
                    "terrain.ground.{f} = {}: must be a number in {l}{}, {}]",
                    short(v),
                    short(lo),
                    short(hi)
                ),
            ));
        }
    }

    /// `terrain.ground.F` (a pair) must be finite.
    fn ground_finite2(&self, d: &mut Vec<Diagnostic>, f: &'static str, v: &[f64; 2]) {
        if !v.iter().all(|x| x.is_finite()) {
            d.push(self.diag_at(
                &Self::ground_key(f),
                format!("terrain.ground.{f} = {} must be finite", short_list(v)),
            ));
        }
    }

    /// `terrain.ground.F` must be finite.
    fn ground_finite(&self, d: &mut Vec<Diagnostic>, f: &'static str, v: f64) {
        if !v.is_finite() {
            d.push(self.diag_at(
                &Self::ground_key(f),
                format!("terrain.ground.{f} = {} must be finite", short(v)),
            ));
        }
    }

    /// A ramp's or a step's `edge_m` and `direction_deg` must be finite.
    fn check_ground_edge(&self, d: &mut Vec<Diagnostic>, edge_m: &[f64; 2], direction_deg: f64) {
        self.ground_finite2(d, "edge_m", edge_m);
        self.ground_finite(d, "direction_deg", direction_deg);
    }

    /// The numbers of a `rough` ground.
    fn check_rough_ground(
        &self,
        d: &mut Vec<Diagnostic>,
        rms_height_m: f64,
        correlation_length_m: f64,
        cell_m: Option<f64>,
        size_m: &[f64; 2],
        origin_m: Option<&[f64; 2]>,
    ) {
        self.ground_in_range(d, "rms_height_m", rms_height_m, 0.0, 1.0, false);
        self.ground_in_range(
            d,
            "correlation_length_m",
            correlation_length_m,
            0.0,
            100.0,
            true,
        );
        if let Some(c) = cell_m {
            self.ground_in_range(d, "cell_m", c, 0.0, 10.0, true);
        }
        if !size_m
            .iter()
            .all(|s| s.is_finite() && *s > 0.0 && *s <= 900.0)
        {
            d.push(self.diag_at(
                &Self::ground_key("size_m"),
                format!(
                    "terrain.ground.size_m = {}: both must be numbers in (0, 900] m",
                    short_list(size_m)
                ),
            ));
        }
        if let Some(o) = origin_m {
            self.ground_finite2(d, "origin_m", o);
        }
    }

    /// `[terrain.friction_map]`: its files, cell size, scales and origin.
    fn check_friction_map(&self, d: &mut Vec<Diagnostic>, fm: &FrictionMapSpec) {
        let k = |f: &'static str| ["terrain", "friction_map", f];
        self.check_input_file(
            d,
            &k("mu_file"),
            "terrain.friction_map.mu_file",
            &fm.mu_file,
        );
        if let Some(f) = &fm.f_r_file {
            self.check_input_file(d, &k("f_r_file"), "terrain.friction_map.f_r_file", f);
        }
        if fm.cell_m.is_none() && data_file_needs_cell(&fm.mu_file) {
            d.push(self.diag_at(
                &k("mu_file"),
                format!(
                    "terrain.friction_map.cell_m is missing: \"{}\" carries no cell size (a \
                     GeoTIFF or an ESRI .asc grid does); give it in metres",
                    fm.mu_file
                ),
            ));
        }
        // cell_m when given (without it, the file's: checked where the file is read).
        let given_cell = fm.cell_m.map(|c| ("cell_m", c));
        for (f, v) in given_cell
            .into_iter()
            .chain([("mu_scale", fm.mu_scale), ("f_r_scale", fm.f_r_scale)])
        {
            let ok = v.is_finite() && if f == "cell_m" { v > 0.0 } else { v >= 0.0 };
            if !ok {
                let want = if f == "cell_m" { "> 0" } else { ">= 0" };
                d.push(self.diag_at(
                    &k(f),
                    format!(
                        "terrain.friction_map.{f} = {} must be a finite number {want}",
                        short(v)
                    ),
                ));
            }
        }
        if let Some(o) = &fm.origin_m
            && !o.iter().all(|x| x.is_finite())
        {
            d.push(self.diag_at(
                &k("origin_m"),
                format!(
                    "terrain.friction_map.origin_m = {} must be finite",
                    short_list(o)
                ),
            ));
        }
    }

    /// A data file named by `key` must exist (relative to the scenario file) and end in one of
    /// [`DATA_FILE_EXTENSIONS`].
    fn check_input_file(&self, d: &mut Vec<Diagnostic>, key: &[&str], name: &str, file: &str) {
        let p = self.data_path(file);
        let ext = data_file_ext(&p);
        if file.trim().is_empty() {
            d.push(self.diag_at(key, format!("{name} is empty: expected {DATA_FILE_KINDS}")));
        } else if !DATA_FILE_EXTENSIONS.contains(&ext.as_str()) {
            d.push(self.diag_at(
                key,
                format!("{name} = \"{file}\": expected {DATA_FILE_KINDS}"),
            ));
        } else if let Some(why) = skidlab_core::io::not_a_file(&p) {
            d.push(self.diag_at(
                key,
                format!(
                    "{name} = \"{file}\": {why} `{}` (paths are relative to the scenario file)",
                    p.display()
                ),
            ));
        }
    }

    /// A data file's path (heightfield, friction map), resolved against the scenario's folder.
    pub fn data_path(&self, file: &str) -> PathBuf {
        let r = Path::new(file);
        if r.is_absolute() {
            r.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(r)
        }
    }

    fn check_regions(&self, d: &mut Vec<Diagnostic>) {
        for (i, r) in self.spec.terrain.regions.iter().enumerate() {
            let idx = i.to_string();
            let key = |k: &'static str| -> Vec<String> {
                vec!["terrain".into(), "regions".into(), idx.clone(), k.into()]
            };
            let here = key("preset");
            if let Some(p) = &r.preset {
                if Material::preset(p).is_none() {
                    d.push(self.diag_at(&keyref(&here), format!("terrain.regions[{i}].preset = \"{p}\" is not a preset; expected one of {:?}", Material::preset_names())));
                }
            } else if r.mu.is_none() {
                d.push(self.diag_at(
                    &keyref(&here),
                    format!("terrain.regions[{i}] needs a preset or mu"),
                ));
            }
            if let Some(mu) = r.mu {
                self.mu(d, &keyref(&key("mu")), mu);
            }
            if let Some(f) = r.f_r {
                self.f_r(d, &keyref(&key("f_r")), f);
            }
            let rect = [r.x_min_m, r.x_max_m, r.y_min_m, r.y_max_m];
            match (&r.polygon_m, rect.iter().all(|v| v.is_some()), rect.iter().any(|v| v.is_some())) {
                (Some(poly), _, false) => {
                    if poly.len() < 3 || poly.iter().flatten().any(|v| !v.is_finite()) {
                        d.push(self.diag_at(&keyref(&key("polygon_m")), format!("terrain.regions[{i}].polygon_m needs at least 3 finite vertices, got {}", poly.len())));
                    }
                }
                (None, true, _) => {
                    let [a, b, c, e] = rect.map(|v| v.unwrap_or(f64::NAN));
                    if !(a < b && c < e) {
                        d.push(self.diag_at(&keyref(&key("x_min_m")), format!("terrain.regions[{i}]: need x_min_m < x_max_m and y_min_m < y_max_m, got x [{}, {}], y [{}, {}]", short(a), short(b), short(c), short(e))));
                    }
                }
                _ => d.push(self.diag_at(&keyref(&here), format!("terrain.regions[{i}] needs either all of x_min_m, x_max_m, y_min_m, y_max_m or polygon_m"))),
            }
        }
    }

    /// `n = T_s / step` sub-steps per sample: a whole number in 1..=MAX_SUBSTEPS_PER_SAMPLE.
    fn check_substeps(&self, d: &mut Vec<Diagnostic>, key: &[&str], step: f64) {
        let name = key_name(key);
        let ts = self.spec.sim.sample_period_s;
        if !(step > 0.0 && step.is_finite() && ts > 0.0 && ts.is_finite()) {
            return;
        }
        let n = ts / step;
        if n > MAX_SUBSTEPS_PER_SAMPLE {
            d.push(self.diag_at(
                key,
                format!(
                    "{name} = {} makes {} sub-steps per control sample of {} s, above the limit of {}",
                    short(step),
                    short(n.round()),
                    short(ts),
                    short(MAX_SUBSTEPS_PER_SAMPLE)
                ),
            ));
        } else if (n - n.round()).abs() > 1e-6 || n.round() < 1.0 {
            d.push(self.diag_at(
                key,
                format!(
                    "{name} = {} must divide sim.sample_period_s = {} into a whole number of sub-steps",
                    short(step),
                    short(ts)
                ),
            ));
        }
    }

    fn check_sim(&self, d: &mut Vec<Diagnostic>) {
        let m = &self.spec.sim;
        self.pos(d, &["sim", "duration_s"], m.duration_s);
        self.pos(d, &["sim", "sample_period_s"], m.sample_period_s);
        self.pos(d, &["sim", "plant_step_s"], m.plant_step_s);
        self.pos(d, &["sim", "max_speed_m_s"], m.max_speed_m_s);
        self.check_substeps(d, &["sim", "plant_step_s"], m.plant_step_s);
        let (dur, ts) = (m.duration_s, m.sample_period_s);
        if dur.is_finite() && dur > 0.0 && ts.is_finite() && ts > 0.0 {
            if dur / ts + 1e-9 < 1.0 {
                d.push(self.diag_at(
                    &["sim", "duration_s"],
                    format!(
                        "sim.duration_s = {} is shorter than one control sample (sim.sample_period_s = {} s): the run would make no step",
                        short(dur),
                        short(ts)
                    ),
                ));
            } else if dur / ts > 1e9 {
                d.push(self.diag_at(
                    &["sim", "duration_s"],
                    format!(
                        "sim.duration_s = {} is more than 1e9 samples of {} s",
                        short(dur),
                        short(ts)
                    ),
                ));
            }
        }
        if m.max_steps == Some(0) {
            d.push(self.diag_at(
                &["sim", "max_steps"],
                "sim.max_steps = 0 must be >= 1".into(),
            ));
        }
        if m.integrator == IntegratorKind::Dopri5 {
            self.pos(d, &["sim", "rtol"], m.rtol);
            self.pos(d, &["sim", "atol"], m.atol);
        }
        if let Some(l) = m.torque_limit_nm {
            self.pos(d, &["sim", "torque_limit_nm"], l);
        }
        self.kind_list(d, &["sim", "plants"], &m.plants, PlantKind::NAMES, "plant");
    }

    fn check_trajectory(&self, d: &mut Vec<Diagnostic>) {
        match &self.spec.trajectory {
            Trajectory::Circle {
                centre_m,
                radius_m,
                omega_rad_s,
                phase_rad,
            } => {
                self.pos(d, &["trajectory", "radius_m"], *radius_m);
                if !omega_rad_s.is_finite() || *omega_rad_s == 0.0 {
                    d.push(self.diag_at(
                        &["trajectory", "omega_rad_s"],
                        format!(
                            "trajectory.omega_rad_s = {} must be finite and non-zero",
                            short(*omega_rad_s)
                        ),
                    ));
                }
                if centre_m.iter().chain([phase_rad]).any(|v| !v.is_finite()) {
                    let key = if phase_rad.is_finite() {
                        "centre_m"
                    } else {
                        "phase_rad"
                    };
                    d.push(self.diag_at(
                        &["trajectory", key],
                        "trajectory: centre_m and phase_rad must be finite".into(),
                    ));
                }
            }
            Trajectory::FigureEight {
                centre_m,
                half_width_m,
                omega_rad_s,
            } => {
                self.pos(d, &["trajectory", "half_width_m"], *half_width_m);
                self.pos(d, &["trajectory", "omega_rad_s"], *omega_rad_s);
                if centre_m.iter().any(|v| !v.is_finite()) {
                    d.push(self.diag_at(
                        &["trajectory", "centre_m"],
                        "trajectory.centre_m must be finite".into(),
                    ));
                }
            }
            Trajectory::LaneChange {
                start_m,
                speed_m_s,
                offset_m,
                t_start_s,
                duration_s,
            } => {
                self.pos(d, &["trajectory", "speed_m_s"], *speed_m_s);
                self.pos(d, &["trajectory", "duration_s"], *duration_s);
                if start_m
                    .iter()
                    .chain([offset_m, t_start_s])
                    .any(|v| !v.is_finite())
                {
                    d.push(self.diag_at(
                        &["trajectory"],
                        "trajectory: start_m, offset_m and t_start_s must be finite".into(),
                    ));
                }
            }
        }
    }

    fn check_controller(&self, d: &mut Vec<Diagnostic>) {
        let c = &self.spec.controller;
        let names = ControllerKind::NAMES;
        self.kind_list(d, &["controller", "names"], &c.names, names, "controller");
        if let Some(d0) = c.d0_m {
            self.pos(d, &["controller", "d0_m"], d0);
        }
        for (key, v) in [
            ("startup_timeout_s", c.exec.startup_timeout_s),
            ("sample_timeout_s", c.exec.sample_timeout_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                d.push(self.diag_at(
                    &["controller", "exec", key],
                    format!(
                        "controller.exec.{key} = {} must be in (0, 3600] s",
                        short(v)
                    ),
                ));
            }
        }
        if let Some(e) = c.eta1_min_m_s {
            self.pos(d, &["controller", "eta1_min_m_s"], e);
        }
        if c.k0.iter().any(|v| !v.is_finite()) {
            d.push(self.diag_at(
                &["controller", "k0"],
                format!("controller.k0 = {} must be finite", short_list(&c.k0)),
            ));
        }
        for (k, v) in [
            ("mu_belief_scale", c.mu_belief_scale),
            ("f_r_belief_scale", c.f_r_belief_scale),
            ("heading_lipschitz", c.heading_lipschitz),
        ] {
            self.pos(d, &["controller", k], v);
        }
        // 0 disables the limit; NaN or a negative factor must not silently do the same.
        self.nonneg(
            d,
            &["controller", "traction_limit_factor"],
            c.traction_limit_factor,
        );
        let a = &c.adaptive;
        let key = |k| ["controller", "adaptive", k];
        self.pos(d, &key("gamma"), a.gamma);
        self.nonneg(d, &key("sigma"), a.sigma);
        self.pos_each(d, &key("q_diag"), &a.q_diag);
    }

    fn check_estimator(&self, d: &mut Vec<Diagnostic>) {
        let e = &self.spec.estimator;
        self.pos_each(d, &["estimator", "k"], &e.k);
        self.pos_each(d, &["estimator", "lipschitz"], &e.lipschitz);
        self.nonneg(d, &["estimator", "t2_star_s"], e.t2_star_s);
        self.pos_each(d, &["estimator", "levant_lambda"], &e.levant_lambda);
        self.pos(d, &["estimator", "levant_lipschitz"], e.levant_lipschitz);
    }

    fn check_sensor(&self, d: &mut Vec<Diagnostic>) {
        let s = &self.spec.sensor;
        self.nonneg(d, &["sensor", "sigma_pos_m"], s.sigma_pos_m);
        self.nonneg(d, &["sensor", "sigma_theta_rad"], s.sigma_theta_rad);
        if s.delay_samples > 100_000 {
            d.push(self.diag_at(
                &["sensor", "delay_samples"],
                format!("sensor.delay_samples = {} is above 100000", s.delay_samples),
            ));
        }
    }

    fn check_physics(&self, d: &mut Vec<Diagnostic>) {
        let p = &self.spec.physics;
        if let Some(dt) = p.dt_s {
            self.pos(d, &["physics", "dt_s"], dt);
            self.check_substeps(d, &["physics", "dt_s"], dt);
        }
        if let Some(n) = p.solver_iterations
            && !(1..=1000).contains(&n)
        {
            d.push(self.diag_at(
                &["physics", "solver_iterations"],
                format!("physics.solver_iterations = {n} must be in 1..=1000"),
            ));
        }
        if let Some(n) = p.pgs_iterations
            && !PGS_ITERATIONS.contains(&n)
        {
            d.push(self.diag_at(
                &["physics", "pgs_iterations"],
                format!("physics.pgs_iterations = {n} must be in {PGS_ITERATIONS:?}"),
            ));
        }
    }

    fn check_validation_and_outputs(&self, d: &mut Vec<Diagnostic>) {
        let v = &self.spec.validation;
        for (k, val) in [
            ("load_rel_tol", v.load_rel_tol),
            ("slip_tol", v.slip_tol),
            ("omega_min_rad_s", v.omega_min_rad_s),
            ("prediction_tol_m", v.prediction_tol_m),
            ("f_plus_n2", v.f_plus_n2),
            ("flat_ground_deg", v.flat_ground_deg),
        ] {
            if let Some(x) = val {
                self.pos(d, &["validation", k], x);
            }
        }
        if self.spec.outputs.timeseries_every == 0 {
            d.push(self.diag_at(
                &["outputs", "timeseries_every"],
                "outputs.timeseries_every = 0 must be >= 1".into(),
            ));
        }
    }
}

/// The first entry of `v` that an earlier one repeats.
fn repeated<T: PartialEq>(v: &[T]) -> Option<&T> {
    v.iter()
        .enumerate()
        .find(|(i, x)| v[..*i].contains(x))
        .map(|(_, x)| x)
}

/// A key path as the messages write it: `terrain.regions[0].mu` for
/// `["terrain", "regions", "0", "mu"]`.
fn key_name(key: &[&str]) -> String {
    let mut out = String::new();
    for k in key {
        if k.parse::<usize>().is_ok() {
            out.push_str(&format!("[{k}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(k);
        }
    }
    out
}

fn keyref(v: &[String]) -> Vec<&str> {
    v.iter().map(|s| s.as_str()).collect()
}
