//! What skidlab derives from a URDF, and the entry points that read one.

use std::path::{Path, PathBuf};

use serde::Serialize;
use skidlab_core::{GRAVITY_M_S2, VehicleParams, WheelId};
use urdf_rs::Robot;

use crate::UrdfError;
use crate::xml::{MAX_FILE_BYTES, Pos, Scan};

/// Two wheel radii closer than this are "the same" [m].
pub const RADIUS_TOLERANCE_M: f64 = 1e-3;

pub use skidlab_core::params::MAX_WHEEL_RADIUS_M;

/// How a URDF is read: where meshes are, and what the file does not say.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Package folders for `package://PKG/...` mesh names, searched before `ROS_PACKAGE_PATH`:
    /// a folder named PKG (the folder itself, or up to three levels down), else, as ROS
    /// finds packages, a `package.xml` whose `<name>` is PKG in the folder or a subfolder up
    /// to four levels down.
    pub package_paths: Vec<PathBuf>,
    /// Also search the folders of `ROS_PACKAGE_PATH` (default true).
    pub use_ros_package_path: bool,
    /// Wheel radius to use instead of the one measured from the collision [m]; finite, > 0
    /// and at most [`MAX_WHEEL_RADIUS_M`] (warned when it is more than a factor of 2 from the
    /// measured one).
    pub wheel_radius_m: Option<f64>,
    /// Movable joints to lock at zero on request (a continuous joint named here is never
    /// taken for a wheel).
    pub lock_joints: Vec<String>,
    /// Arguments `name:=value` of a xacro file (see [`crate::xacro`]); warned about and
    /// ignored for a plain URDF.
    pub xacro_args: Vec<(String, String)>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            package_paths: Vec::new(),
            use_ros_package_path: true,
            wheel_radius_m: None,
            lock_joints: Vec::new(),
            xacro_args: Vec::new(),
        }
    }
}

/// A rigid transform: a point p of the inner frame is `rotation · p + xyz_m` outside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Placement {
    /// Translation [m].
    pub xyz_m: [f64; 3],
    /// Rotation matrix, row-major.
    pub rotation: [[f64; 3]; 3],
}

/// A collision primitive of a rigid part, in the part's frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum ShapeKind {
    /// A box of the given full sizes [m].
    Box {
        /// Sizes along x, y, z [m].
        size_m: [f64; 3],
    },
    /// A cylinder along its local z axis.
    Cylinder {
        /// Radius [m].
        radius_m: f64,
        /// Length [m].
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius [m].
        radius_m: f64,
    },
    /// The bounding box of a mesh that was found and read (a stand-in for the mesh).
    MeshBounds {
        /// Sizes along x, y, z of the mesh frame [m].
        size_m: [f64; 3],
        /// The mesh file name as written in the URDF.
        mesh: String,
    },
}

/// One collision shape of a rigid part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shape {
    /// The URDF link it came from.
    pub link: String,
    /// Its geometry.
    pub kind: ShapeKind,
    /// Its frame (the shape's centre) in the part's frame.
    pub pose: Placement,
}

/// One rigid body after merging: a link and everything fixed (or locked) to it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigidPart {
    /// The link whose frame is the part's frame.
    pub frame_link: String,
    /// Every link merged into the part (the frame link first).
    pub links: Vec<String>,
    /// Total mass [kg].
    pub mass_kg: f64,
    /// Centre of mass in the part's frame [m].
    pub com_m: [f64; 3],
    /// Inertia tensor about the centre of mass, part axes [kg m²].
    pub inertia_kgm2: [[f64; 3]; 3],
    /// The part's frame in the vehicle's reference (base) frame at zero joint angles.
    pub pose_in_base: Placement,
    /// Collision primitives (meshes found on disk as their bounding boxes; meshes not found
    /// are left out with a warning).
    pub shapes: Vec<Shape>,
}

/// One wheel as found in the URDF.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WheelInfo {
    /// Which wheel this is.
    pub id: WheelId,
    /// Name of its joint (continuous).
    pub joint_name: String,
    /// Name of its (child) link.
    pub link_name: String,
    /// Joint origin in the base frame [m].
    pub origin_in_base_m: [f64; 3],
    /// Unit joint axis expressed in the base frame, as written (before sign normalisation).
    pub axis: [f64; 3],
    /// +1 if a positive joint velocity rolls the wheel forward (axis along +y), −1 if the
    /// file's axis points along −y.
    pub axis_sign: f64,
    /// Angle between the joint axis and the chassis y axis [rad] (near-π/2 angles written as
    /// 1.57 leave some).
    pub axle_misalignment_rad: f64,
    /// Unit joint axis in the wheel's own frame, times `axis_sign` (positive spin about it
    /// drives forward).
    pub forward_axis_in_wheel: [f64; 3],
    /// Rolling radius [m].
    pub radius_m: f64,
    /// Where the radius came from: `cylinder`, `sphere`, `mesh bounds`, `override`.
    pub radius_source: String,
    /// Rolling width [m]: cylinder length, sphere diameter, or the mesh's tread width.
    pub width_m: f64,
    /// Centre of the rolling collision in the base frame [m].
    pub centre_in_base_m: [f64; 3],
    /// Centre of the rolling collision in the wheel's frame [m].
    pub centre_in_wheel_m: [f64; 3],
    /// Ground contact point in the base frame at rest: the centre, R below [m].
    pub contact_in_base_m: [f64; 3],
    /// Mass of the wheel link plus any links fixed to it [kg].
    pub mass_kg: f64,
    /// `effort` of the joint's `<limit>` [N m], when the file gives one > 0.
    pub effort_limit_nm: Option<f64>,
    /// The wheel as a rigid part.
    pub part: RigidPart,
}

impl WheelInfo {
    /// The wheel's inertia about its axle [kg m²]: the URDF tensor about its CoM along the
    /// axle, plus m d² for a CoM d off the axle.
    pub fn spin_inertia_kgm2(&self) -> f64 {
        let p = &self.part;
        let a = self.forward_axis_in_wheel;
        let ia: [f64; 3] =
            std::array::from_fn(|r| (0..3).map(|k| p.inertia_kgm2[r][k] * a[k]).sum());
        let i_com: f64 = (0..3).map(|k| a[k] * ia[k]).sum();
        let along: f64 = (0..3).map(|k| p.com_m[k] * a[k]).sum();
        let off2: f64 = (0..3).map(|k| (p.com_m[k] - along * a[k]).powi(2)).sum();
        i_com + p.mass_kg * off2
    }
}

/// A movable joint held at zero.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LockedJoint {
    /// Joint name.
    pub name: String,
    /// Its URDF type.
    pub joint_type: String,
    /// The joint it mimics, if any.
    pub mimics: Option<String>,
    /// True when locked on request (`--lock-joint`), false when locked because it is not a
    /// wheel.
    pub on_request: bool,
}

/// Something suspicious about the file that did not stop the derivation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Warning {
    /// Where in the file, when known.
    pub at: Option<Pos>,
    /// What, naming the link or joint and the values.
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.at {
            Some(p) => write!(f, "line {p}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// The torque limit per side that the file implies [N m].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TorqueLimit {
    /// Limit of each side (two wheels) [N m].
    pub side_nm: f64,
    /// `urdf effort` (twice the smallest wheel-joint `effort`) or `scaled` (m g R: the side
    /// torque that would slide all four wheels at μ = 1).
    pub source: String,
}

/// Everything skidlab derives from a URDF.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Vehicle {
    /// The `<robot name=...>`.
    pub name: String,
    /// The file (or source label) it came from.
    pub source: String,
    /// m, I, l_f, l_r, c, R (spec sec. 1), about the full CoM.
    pub params: VehicleParams,
    /// The four wheels in [`WheelId::ALL`] order: FL, FR, RL, RR.
    pub wheels: [WheelInfo; 4],
    /// Name of the reference link: `base_link` (or `*base_link`) if the chassis has one,
    /// else the root link.
    pub base_link: String,
    /// Combined CoM in the base frame [m].
    pub com_in_base_m: [f64; 3],
    /// Mass of the chassis: every link that is not a wheel [kg].
    pub chassis_mass_kg: f64,
    /// The chassis as a rigid part (every link not on a wheel, fixed and locked joints
    /// merged).
    pub chassis: RigidPart,
    /// Movable joints held at zero.
    pub locked_joints: Vec<LockedJoint>,
    /// Lateral CoM offset from the middle of the left and right wheel contacts [m].
    pub lateral_offset_m: f64,
    /// Static normal loads of FL, FR, RL, RR from the full CoM (x and y) [N].
    pub static_loads_n: [f64; 4],
    /// Torque limit implied by the file.
    pub torque_limit: TorqueLimit,
    /// Every warning.
    pub warnings: Vec<Warning>,
}

/// One value per wheel, keyed by wheel name (for reports).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PerWheel {
    /// Front left.
    pub front_left: f64,
    /// Front right.
    pub front_right: f64,
    /// Rear left.
    pub rear_left: f64,
    /// Rear right.
    pub rear_right: f64,
}

impl PerWheel {
    /// From an array in [`WheelId::ALL`] order.
    pub fn from_array(a: [f64; 4]) -> Self {
        let [front_left, front_right, rear_left, rear_right] = a;
        Self {
            front_left,
            front_right,
            rear_left,
            rear_right,
        }
    }
}

/// The derived parameters in a serialisable form (for JSON reports of a run).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamsReport {
    /// Robot name.
    pub robot: String,
    /// m [kg].
    pub mass_kg: f64,
    /// I about the CoM z axis [kg m²].
    pub yaw_inertia_kgm2: f64,
    /// l_f [m].
    pub l_front_m: f64,
    /// l_r [m].
    pub l_rear_m: f64,
    /// c [m].
    pub half_track_m: f64,
    /// R [m].
    pub wheel_radius_m: f64,
    /// Static normal load of each wheel from the full CoM (x and y) [N].
    pub static_normal_load_n: PerWheel,
    /// The model's static loads (spec sec. 1: CoM on the centre line) [N].
    pub model_static_normal_load_n: PerWheel,
    /// Lateral CoM offset from the middle of the wheel contacts [m].
    pub lateral_offset_m: f64,
    /// l_f + l_r [m].
    pub wheelbase_m: f64,
    /// 2 c [m].
    pub track_m: f64,
    /// Combined CoM in the base frame [m].
    pub com_in_base_m: [f64; 3],
    /// Chassis mass [kg].
    pub chassis_mass_kg: f64,
    /// Wheel masses [kg].
    pub wheel_mass_kg: PerWheel,
    /// Torque limit per side and where it comes from.
    pub torque_limit: TorqueLimit,
    /// Each wheel's spin inertia about its axle [kg m²] (from its URDF inertia).
    pub wheel_spin_inertia_kgm2: PerWheel,
    /// Σ I_w / R² over m: the mass the wheels' spin adds to a straight-line acceleration,
    /// relative to m. The analytic models (M = diag(m, m, I)) leave it out, so their
    /// straight-line acceleration is 1 + this times rapier's.
    pub wheel_spin_mass_ratio: f64,
}

impl Vehicle {
    /// h: height of the combined CoM above the wheels' contact plane [m] (the CoM's z in
    /// the base frame minus the mean of each rolling collision's lowest point); clamped at 0.
    pub fn com_height_m(&self) -> f64 {
        let ground = self
            .wheels
            .iter()
            .map(|w| w.centre_in_base_m[2] - w.radius_m)
            .sum::<f64>()
            / 4.0;
        (self.com_in_base_m[2] - ground).max(0.0)
    }

    /// The wheel with the given id.
    pub fn wheel(&self, id: WheelId) -> &WheelInfo {
        match id {
            WheelId::FrontLeft => &self.wheels[0],
            WheelId::FrontRight => &self.wheels[1],
            WheelId::RearLeft => &self.wheels[2],
            WheelId::RearRight => &self.wheels[3],
        }
    }

    /// Wheelbase l_f + l_r [m].
    pub fn wheelbase_m(&self) -> f64 {
        self.params.l_f() + self.params.l_r()
    }

    /// The derived parameters as a serialisable report.
    pub fn report(&self) -> ParamsReport {
        let p = &self.params;
        let spin = self.wheels.clone().map(|w| w.spin_inertia_kgm2());
        let spin_mass: f64 = spin.iter().map(|i| i / (p.r() * p.r())).sum();
        ParamsReport {
            robot: self.name.clone(),
            mass_kg: p.m(),
            yaw_inertia_kgm2: p.i(),
            l_front_m: p.l_f(),
            l_rear_m: p.l_r(),
            half_track_m: p.c(),
            wheel_radius_m: p.r(),
            static_normal_load_n: PerWheel::from_array(self.static_loads_n),
            model_static_normal_load_n: PerWheel::from_array(p.static_loads_n()),
            lateral_offset_m: self.lateral_offset_m,
            wheelbase_m: self.wheelbase_m(),
            track_m: 2.0 * p.c(),
            com_in_base_m: self.com_in_base_m,
            chassis_mass_kg: self.chassis_mass_kg,
            wheel_mass_kg: PerWheel::from_array(self.wheels.clone().map(|w| w.mass_kg)),
            torque_limit: self.torque_limit.clone(),
            wheel_spin_inertia_kgm2: PerWheel::from_array(spin),
            wheel_spin_mass_ratio: spin_mass / p.m(),
        }
    }
}

/// Static loads of FL, FR, RL, RR [N] of a rigid vehicle of mass m whose CoM is at (x, y) in
/// the frame where the front axle is at x_front, the rear at x_rear, the left wheels at y_left
/// and the right ones at y_right: the axle split from the moment about y, the side split from
/// the moment about x (the product form satisfies all three equilibrium equations).
pub fn static_loads_n(
    mass_kg: f64,
    com_xy_m: [f64; 2],
    x_front_m: f64,
    x_rear_m: f64,
    y_left_m: f64,
    y_right_m: f64,
) -> [f64; 4] {
    let w = mass_kg * GRAVITY_M_S2;
    let front = (com_xy_m[0] - x_rear_m) / (x_front_m - x_rear_m);
    let left = (com_xy_m[1] - y_right_m) / (y_left_m - y_right_m);
    WheelId::ALL.map(|id| {
        let a = if id.is_front() { front } else { 1.0 - front };
        let s = if id.is_left() { left } else { 1.0 - left };
        w * a * s
    })
}

/// The key of a wheel in joint names and messages: `front_left`, ...
pub fn wheel_key(id: WheelId) -> &'static str {
    match id {
        WheelId::FrontLeft => "front_left",
        WheelId::FrontRight => "front_right",
        WheelId::RearLeft => "rear_left",
        WheelId::RearRight => "rear_right",
    }
}

/// Reads a URDF file with the default [`LoadOptions`] and derives the vehicle.
///
/// Errors name the file: [`UrdfError::Io`], [`UrdfError::TooLarge`] or
/// [`UrdfError::NotRegularFile`] if it cannot be read, [`UrdfError::Syntax`] (with line and
/// column) or [`UrdfError::Parse`] if it is not a URDF, and any error of the derivation.
pub fn load_vehicle(path: &Path) -> Result<(Robot, Vehicle), UrdfError> {
    load_vehicle_with(path, &LoadOptions::default())
}

/// The URDF text of a file as skidlab reads it: the file itself, or a xacro file's expansion.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfText {
    /// The text.
    pub text: String,
    /// Its name in messages: the path, with ` [xacro expansion]` for an expansion.
    pub label: String,
    /// True if it is a xacro file's expansion.
    pub expanded: bool,
    /// What xacro wrote on its standard error while it succeeded (one line each).
    pub xacro_said: Vec<String>,
}

/// Reads the URDF text of `path`: a xacro file ([`crate::xacro::is_xacro`]) is expanded by the
/// `xacro` program with the options' arguments and packages.
pub fn read_urdf(path: &Path, opts: &LoadOptions) -> Result<UrdfText, UrdfError> {
    let text = read_limited(path)?;
    if !crate::xacro::is_xacro(path, &text) {
        return Ok(UrdfText {
            text,
            label: path.display().to_string(),
            expanded: false,
            xacro_said: Vec::new(),
        });
    }
    // Absolute folders: xacro resolves a relative include against the including file.
    let dirs: Vec<PathBuf> = crate::mesh::package_search_paths(
        &opts.package_paths,
        opts.use_ros_package_path,
        path.parent(),
    )
    .into_iter()
    .map(|d| std::path::absolute(&d).unwrap_or(d))
    .collect();
    let packages = crate::mesh::packages_in(&dirs);
    let (text, xacro_said) = crate::xacro::expand(path, &opts.xacro_args, &packages, &dirs)?;
    Ok(UrdfText {
        text,
        label: format!("{} [xacro expansion]", path.display()),
        expanded: true,
        xacro_said,
    })
}

/// Reads a URDF file and derives the vehicle with the given options. A xacro file
/// ([`crate::xacro::is_xacro`]) is expanded by the `xacro` program first ([`read_urdf`]);
/// errors in the expansion are then located in xacro's output, labelled
/// `FILE [xacro expansion]`, and what xacro said is kept as warnings.
pub fn load_vehicle_with(path: &Path, opts: &LoadOptions) -> Result<(Robot, Vehicle), UrdfError> {
    vehicle_from_text(&read_urdf(path, opts)?, path, opts)
}

/// The vehicle of the text [`read_urdf`] gave for `path`, with what xacro said as warnings.
pub fn vehicle_from_text(
    t: &UrdfText,
    path: &Path,
    opts: &LoadOptions,
) -> Result<(Robot, Vehicle), UrdfError> {
    let (robot, mut vehicle) = parse_vehicle_with(&t.text, &t.label, path.parent(), opts)?;
    for said in &t.xacro_said {
        vehicle.warnings.push(Warning {
            at: None,
            message: format!("xacro: {said}"),
        });
    }
    if !t.expanded && !opts.xacro_args.is_empty() {
        let names: Vec<&str> = opts.xacro_args.iter().map(|(k, _)| k.as_str()).collect();
        vehicle.warnings.push(Warning {
            at: None,
            message: format!(
                "xacro arguments {names:?} ignored: the file is a plain URDF, not a xacro file"
            ),
        });
    }
    Ok((robot, vehicle))
}

/// Reads a text file of at most [`MAX_FILE_BYTES`], refusing anything but a regular file.
pub fn read_limited(path: &Path) -> Result<String, UrdfError> {
    let label = path.display().to_string();
    let io = |source| UrdfError::Io {
        path: label.clone(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "a device, socket or FIFO"
        };
        return Err(UrdfError::NotRegularFile {
            path: label,
            kind: kind.into(),
        });
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(UrdfError::TooLarge {
            path: label,
            bytes: meta.len(),
            limit_bytes: MAX_FILE_BYTES,
        });
    }
    use std::io::Read;
    let mut buf = Vec::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut buf)
        .map_err(io)?;
    decode_text(buf).map_err(|message| UrdfError::Parse {
        path: label.clone(),
        message,
    })
}

/// The text of a URDF file's bytes: UTF-8 (a BOM allowed); UTF-16 with its byte-order mark
/// (Windows editors write it); or the ISO-8859-1 / Windows-1252 that its XML declaration
/// names. Anything else is refused with the line, column and byte, and how to convert it.
fn decode_text(buf: Vec<u8>) -> Result<String, String> {
    if let Some(text) = skidlab_core::io::utf16_with_bom(&buf) {
        return text;
    }
    let bad = match String::from_utf8(buf) {
        Ok(t) => return Ok(t),
        Err(e) => e,
    };
    let at = bad.utf8_error().valid_up_to();
    let buf = bad.into_bytes();
    // The declaration is ASCII in every encoding this reads: `<?xml ... encoding="..."?>`.
    let head = String::from_utf8_lossy(&buf[..buf.len().min(200)]).to_ascii_lowercase();
    let declared = head
        .strip_prefix("<?xml")
        .and_then(|d| d.split("?>").next())
        .and_then(|d| d.split("encoding").nth(1))
        .and_then(|d| d.split(['"', '\'']).nth(1))
        .map(str::to_owned);
    match declared.as_deref() {
        Some("iso-8859-1" | "iso8859-1" | "latin1" | "latin-1" | "l1") => {
            return Ok(buf.iter().map(|&b| char::from(b)).collect());
        }
        Some("windows-1252" | "cp1252") => {
            return Ok(buf.iter().map(|&b| windows_1252(b)).collect());
        }
        _ => {}
    }
    let (line, col) = skidlab_core::io::utf8_place(&buf, at);
    let enc = declared.unwrap_or_else(|| "ISO-8859-1".into());
    Err(format!(
        "the file is not UTF-8 text (byte 0x{:02X} at line {line}, column {col}); if it is in \
         another encoding, convert it: `iconv -f {enc} -t UTF-8 FILE > FILE.utf8`",
        buf[at]
    ))
}

/// One Windows-1252 byte as its character (ISO-8859-1 but for 0x80–0x9F).
fn windows_1252(b: u8) -> char {
    const HIGH: [char; 32] = [
        '€', '\u{81}', '‚', 'ƒ', '„', '…', '†', '‡', 'ˆ', '‰', 'Š', '‹', 'Œ', '\u{8D}', 'Ž',
        '\u{8F}', '\u{90}', '‘', '’', '“', '”', '•', '–', '—', '˜', '™', 'š', '›', 'œ', '\u{9D}',
        'ž', 'Ÿ',
    ];
    match b {
        0x80..=0x9F => HIGH[usize::from(b - 0x80)],
        _ => char::from(b),
    }
}

/// Parses URDF text with the default options; `source` names the text in error messages and
/// meshes are looked up relative to the working directory.
pub fn parse_vehicle(text: &str, source: &str) -> Result<(Robot, Vehicle), UrdfError> {
    parse_vehicle_with(text, source, None, &LoadOptions::default())
}

/// Parses URDF text and derives the vehicle; `source` names the text in error messages,
/// `urdf_dir` is where relative mesh paths start.
pub fn parse_vehicle_with(
    text: &str,
    source: &str,
    urdf_dir: Option<&Path>,
    opts: &LoadOptions,
) -> Result<(Robot, Vehicle), UrdfError> {
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(UrdfError::TooLarge {
            path: source.to_owned(),
            bytes: text.len() as u64,
            limit_bytes: MAX_FILE_BYTES,
        });
    }
    let scan = crate::xml::scan(text, source)?;
    let robot = urdf_rs::read_from_string(&scan.cleaned)
        .map_err(|e| urdf_rs_error(&scan, source, &e.to_string()))?;
    let vehicle = crate::derive::derive(&robot, source, Some(&scan), urdf_dir, opts)?;
    Ok((robot, vehicle))
}

/// The error of urdf-rs on the cleaned text, with the line and column of the first link or
/// joint that urdf-rs refuses on its own (each is parsed alone under the file's own
/// `<robot>` tag); without a position when none is refused alone.
fn urdf_rs_error(scan: &Scan, source: &str, message: &str) -> UrdfError {
    let head = scan.cleaned.get(..scan.robot_tag.1).unwrap_or("");
    if !head.trim_end().ends_with("/>") {
        for t in &scan.top {
            let Some(body) = scan.cleaned.get(t.range.0..t.range.1) else {
                continue;
            };
            if let Err(e) = urdf_rs::read_from_string(&format!("{head}{body}</robot>")) {
                return UrdfError::Syntax {
                    path: source.to_owned(),
                    line: t.pos.line,
                    column: t.pos.column,
                    element: t.kind.to_owned(),
                    message: format!("{} `{}`: urdf-rs: {e}", t.kind, t.name),
                };
            }
        }
    }
    UrdfError::Parse {
        path: source.to_owned(),
        message: format!("urdf-rs: {message}"),
    }
}

/// Derives the skid-steer vehicle from an already parsed robot with the default options
/// (no positions in messages; a link whose `<inertial>` is all zeros counts as massless).
pub fn vehicle_from_robot(robot: &Robot, source: &str) -> Result<Vehicle, UrdfError> {
    crate::derive::derive(robot, source, None::<&Scan>, None, &LoadOptions::default())
}
