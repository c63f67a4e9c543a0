//! The one error type of this crate.

use skidlab_core::ParamError;

/// Why a URDF could not be turned into a skid-steer [`Vehicle`](crate::Vehicle).
///
/// Every variant carries `path`: the file (or, for [`vehicle_from_robot`](crate::vehicle_from_robot),
/// the `source` label its caller gave) so that the message alone says which robot is wrong, and
/// names the offending link or joint and value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read.
    #[error("{path}: cannot read the URDF file: {source}")]
    Io {
        /// File or source label.
        path: String,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_FILE_BYTES`](crate::MAX_FILE_BYTES).
    #[error("{path}: the file has {bytes} bytes; a URDF is read only up to {limit_bytes} bytes")]
    TooLarge {
        /// File name.
        path: String,
        /// Its size [bytes].
        bytes: u64,
        /// The limit [bytes].
        limit_bytes: u64,
    },
    /// The path is not a regular file (a directory, a device, a FIFO).
    #[error("{path}: not a regular file ({kind}); give the path of a .urdf or .xacro file")]
    NotRegularFile {
        /// File name.
        path: String,
        /// What it is instead.
        kind: String,
    },
    /// A signal asked skidlab to stop while xacro ran (xacro was stopped).
    #[error("{path}: interrupted by a signal while xacro expanded it")]
    Interrupted {
        /// The xacro file.
        path: String,
    },
    /// A xacro file could not be expanded (no xacro program, or xacro refused it).
    #[error("{path}: {message}")]
    Xacro {
        /// The xacro file.
        path: String,
        /// What went wrong, with xacro's own message.
        message: String,
    },
    /// The positioned XML pass found malformed XML or a malformed URDF element.
    #[error("{path}:{line}:{column}: in <{element}>: {message}")]
    Syntax {
        /// File or source label.
        path: String,
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// The element being read.
        element: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The text is not XML, or not a URDF robot (message from urdf-rs, or ours).
    #[error("{path}: not a valid URDF document: {message}")]
    Parse {
        /// File or source label.
        path: String,
        /// What the parser said.
        message: String,
    },
    /// The links and joints do not form one tree (unknown link, two parents, several roots,
    /// a loop, duplicate names).
    #[error("{path}: the links and joints do not form a tree: {reason}")]
    InvalidTree {
        /// File or source label.
        path: String,
        /// What is wrong, naming the link or joint.
        reason: String,
    },
    /// No joint was found for one of the four wheels.
    #[error(
        "{path}: no {wheel} wheel: a wheel is a continuous joint whose child link carries a \
         collision, placed by the sign of its position in the chassis frame; {found}; joints \
         in the file: {found_joints:?}"
    )]
    MissingWheel {
        /// File or source label.
        path: String,
        /// Which wheel: `front_left`, `front_right`, `rear_left` or `rear_right`.
        wheel: &'static str,
        /// The wheels that were found, with their positions.
        found: String,
        /// Names of all joints in the file.
        found_joints: Vec<String>,
    },
    /// Several joints match one wheel and none of them has the canonical name.
    #[error("{path}: several joints could be the {wheel} wheel: {candidates:?}")]
    AmbiguousWheel {
        /// File or source label.
        path: String,
        /// Which wheel.
        wheel: &'static str,
        /// The matching joint names.
        candidates: Vec<String>,
    },
    /// A wheel joint is not `continuous` or `revolute`.
    #[error("{path}: wheel joint `{joint}` has type {joint_type}; expected continuous or revolute")]
    WheelJointType {
        /// File or source label.
        path: String,
        /// Joint name.
        joint: String,
        /// The type found.
        joint_type: String,
    },
    /// A body that must move (a wheel, or the chassis with everything merged into it) has no
    /// mass: none of its links carries an `<inertial>`.
    #[error(
        "{path}: {what} has no mass: none of its links ({links}) carries an <inertial> with \
         a mass > 0; a simulated body needs a mass and an inertia tensor"
    )]
    MissingInertial {
        /// File or source label.
        path: String,
        /// The body's frame link (the wheel link, or the chassis reference link).
        link: String,
        /// "wheel link `x`" or "the chassis".
        what: String,
        /// The links merged into the body.
        links: String,
    },
    /// A link mass is zero, negative or not finite.
    #[error("{path}{at}: link `{link}` has mass {value} kg; it must be finite and > 0{why}")]
    NonPositiveMass {
        /// File or source label.
        path: String,
        /// `:line:column` of the link, or empty when unknown.
        at: String,
        /// Link name.
        link: String,
        /// The mass found [kg].
        value: f64,
        /// Why this link needs one (`; ...`), or empty.
        why: String,
    },
    /// A link inertia tensor is not symmetric positive definite (or not finite).
    #[error(
        "{path}{at}: inertia tensor of link `{link}` is not positive definite: ixx = {ixx}, \
         iyy = {iyy}, izz = {izz}, ixy = {ixy}, ixz = {ixz}, iyz = {iyz} kg m^2 \
         (leading minors {minors:?}); a body with it cannot be simulated{why}"
    )]
    InertiaNotPositiveDefinite {
        /// File or source label.
        path: String,
        /// `:line:column` of the `<inertia>` element, or empty when unknown.
        at: String,
        /// Link name.
        link: String,
        /// ixx [kg m²].
        ixx: f64,
        /// iyy [kg m²].
        iyy: f64,
        /// izz [kg m²].
        izz: f64,
        /// ixy [kg m²].
        ixy: f64,
        /// ixz [kg m²].
        ixz: f64,
        /// iyz [kg m²].
        iyz: f64,
        /// The three leading principal minors (all must be > 0).
        minors: [f64; 3],
        /// Why a zero tensor (a point mass) is not accepted here (`; ...`), or empty.
        why: String,
    },
    /// A number that enters the derivation (an origin, an axis) is NaN or infinite.
    #[error("{path}: {item} is {value}; it must be finite")]
    NotFinite {
        /// File or source label.
        path: String,
        /// What the number is, naming the link or joint.
        item: String,
        /// The value found.
        value: f64,
    },
    /// A wheel link has no cylinder or sphere collision geometry to read the radius from.
    #[error(
        "{path}: wheel link `{link}` has no <collision> with a cylinder or sphere geometry \
         (needed for the wheel radius){hint}"
    )]
    MissingCollision {
        /// File or source label.
        path: String,
        /// Link name.
        link: String,
        /// The way out, when the file shows one (`; ...`), else empty.
        hint: String,
    },
    /// A wheel collision radius is zero, negative or not finite.
    #[error(
        "{path}: wheel link `{link}` has collision radius {value} m; it must be finite and > 0"
    )]
    WheelRadius {
        /// File or source label.
        path: String,
        /// Link name.
        link: String,
        /// The radius found [m].
        value: f64,
    },
    /// A wheel collision shape does not fit its joint (cylinder not along the joint axis, off
    /// the axis, or with a non-positive width).
    #[error("{path}: wheel link `{link}`: {reason}")]
    WheelGeometry {
        /// File or source label.
        path: String,
        /// Link name.
        link: String,
        /// What is wrong, with values.
        reason: String,
    },
    /// A wheel's only collision is a mesh that could not be read, and no radius was given.
    #[error(
        "{path}: wheel link `{link}` has only a mesh collision, `{mesh}`, which {reason}; \
         its radius cannot be measured: {}give the radius with `--wheel-radius R` (scenario \
         key `[vehicle] wheel_radius_m`)",
        if *package_unresolved { "give the mesh's package folder with `--package-path DIR` (or ROS_PACKAGE_PATH), or " } else { "" }
    )]
    MeshWheel {
        /// File or source label.
        path: String,
        /// Wheel link name.
        link: String,
        /// The mesh file name as written in the URDF.
        mesh: String,
        /// Why it could not be read (not found, where searched; or the loader's message).
        reason: String,
        /// A `package://` mesh whose package was not found: a package folder may resolve it
        /// (false when the file was found but could not be read or measured).
        package_unresolved: bool,
    },
    /// A derived size or weight no vehicle has: a unit mistake (millimetres, grams) or a
    /// number too large to simulate.
    #[error("{path}: {message}")]
    Implausible {
        /// File or source label.
        path: String,
        /// What, with the values and the likely cause.
        message: String,
    },
    /// An option passed with the file is invalid (e.g. a radius override out of range).
    #[error("{path}: {message}")]
    Option {
        /// File or source label.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A joint to lock (`--lock-joint`, scenario `[vehicle] lock_joints`) that the file lacks.
    #[error("{path}: --lock-joint `{name}`: no such joint; joints in the file: {known:?}")]
    UnknownLockJoint {
        /// File or source label.
        path: String,
        /// The joint asked for.
        name: String,
        /// The joints the file has.
        known: Vec<String>,
    },
    /// The four wheel radii differ by more than 1 mm.
    #[error(
        "{path}: wheel radii differ by more than 1 mm: {links:?} have radii {radii_m:?} m; the \
         model has one wheel radius R: `--wheel-radius R` (scenario key `[vehicle] \
         wheel_radius_m`) gives all four that one"
    )]
    RadiusMismatch {
        /// File or source label.
        path: String,
        /// Wheel link names (FL, FR, RL, RR).
        links: Vec<String>,
        /// Their radii [m].
        radii_m: [f64; 4],
    },
    /// The wheels do not make a four-wheel skid-steer vehicle around the CoM.
    #[error("{path}: not a four-wheel skid-steer vehicle: {reason}")]
    NotSkidSteer {
        /// File or source label.
        path: String,
        /// What is wrong, with values.
        reason: String,
    },
    /// The derived parameters were rejected by [`skidlab_core::VehicleParams::new`].
    #[error("{path}: derived vehicle parameters are not physical: {source}")]
    Params {
        /// File or source label.
        path: String,
        /// The parameter error.
        source: ParamError,
    },
}
