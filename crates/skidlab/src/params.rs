//! `skidlab params URDF`: what the URDF reader understood (the merged tree, the four wheels,
//! the locked joints, every warning) and the model parameters; and the URDF flags shared by
//! `params`, `drive` and `run` (`--package-path`, `--wheel-radius`, `--lock-joint`).

use std::path::{Path, PathBuf};

use serde::Serialize;
use skidlab_urdf::{LoadOptions, LockedJoint, ParamsReport, Vehicle, Warning, wheel_key};

use crate::error::Failure;

/// URDF reading flags shared by `params`, `drive` and `run`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct UrdfArgs {
    /// Folder holding ROS packages (or a package itself) for `package://PKG/...` meshes;
    /// repeatable, searched before ROS_PACKAGE_PATH.
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// Wheel radius [m] to use instead of the one measured from the wheel collision (needed
    /// when a wheel's only collision is a mesh that is not at hand).
    #[arg(long = "wheel-radius", value_name = "R", allow_negative_numbers = true)]
    pub wheel_radius: Option<f64>,
    /// Lock this movable joint at zero (repeatable); a continuous joint named here is never
    /// taken for a wheel. Other non-wheel joints are locked anyway, with a warning.
    #[arg(long = "lock-joint", value_name = "NAME")]
    pub lock_joint: Vec<String>,
    /// Argument of a xacro robot, as `xacro FILE NAME:=VALUE` (repeatable; on top of the
    /// scenario's `[vehicle] xacro_args`).
    #[arg(long = "xacro-arg", value_name = "NAME:=VALUE", value_parser = parse_xacro_arg)]
    pub xacro_arg: Vec<(String, String)>,
}

/// `NAME:=VALUE` of `--xacro-arg`.
fn parse_xacro_arg(s: &str) -> Result<(String, String), String> {
    let Some((name, value)) = s.split_once(":=") else {
        return Err(format!("`{s}` is not NAME:=VALUE"));
    };
    if let Some(why) = skidlab_scenario::xacro_arg_problem(name, value) {
        return Err(format!("`{s}`: {why}"));
    }
    Ok((name.to_string(), value.to_string()))
}

impl UrdfArgs {
    /// The reader options these flags ask for.
    pub fn load_options(&self) -> Result<LoadOptions, Failure> {
        if let Some(r) = self.wheel_radius
            && !(r.is_finite() && r > 0.0 && r <= skidlab_urdf::MAX_WHEEL_RADIUS_M)
        {
            return Err(Failure::Input(format!(
                "error: invalid value `{r}` for `--wheel-radius`: expected a finite number > 0 \
                 and at most {} [m]",
                skidlab_urdf::MAX_WHEEL_RADIUS_M
            )));
        }
        Ok(LoadOptions {
            package_paths: self.package_path.clone(),
            wheel_radius_m: self.wheel_radius,
            lock_joints: self.lock_joint.clone(),
            xacro_args: self.xacro_arg.clone(),
            ..LoadOptions::default()
        })
    }

    /// These flags on top of scenario values: flags win, lists are joined.
    pub fn over(&self, mut base: LoadOptions) -> Result<LoadOptions, Failure> {
        let mine = self.load_options()?;
        base.package_paths.splice(0..0, mine.package_paths);
        base.lock_joints.extend(mine.lock_joints);
        // A flag replaces the scenario's argument of the same name.
        base.xacro_args
            .retain(|(k, _)| !mine.xacro_args.iter().any(|(m, _)| m == k));
        base.xacro_args.extend(mine.xacro_args);
        if mine.wheel_radius_m.is_some() {
            base.wheel_radius_m = mine.wheel_radius_m;
        }
        Ok(base)
    }
}

/// One rigid part of the merged tree.
#[derive(Debug, Clone, Serialize)]
pub struct MergedPart {
    /// `chassis` or the wheel key (`front_left`, ...).
    pub part: String,
    /// The link whose frame the part uses.
    pub frame_link: String,
    /// Links lumped into it (frame link first).
    pub links: Vec<String>,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Number of collision primitives it got.
    pub shapes: usize,
}

/// One wheel as `params` shows it.
#[derive(Debug, Clone, Serialize)]
pub struct WheelSummary {
    /// `front_left`, ...
    pub wheel: String,
    /// Joint name.
    pub joint: String,
    /// Wheel link.
    pub link: String,
    /// `left` or `right`.
    pub side: String,
    /// Rolling radius [m].
    pub radius_m: f64,
    /// Where the radius came from.
    pub radius_source: String,
    /// +1 when the file's axis already points along +y, −1 when it was flipped.
    pub axis_sign: f64,
    /// Axle misalignment [rad].
    pub axle_misalignment_rad: f64,
    /// Ground contact at rest, base frame [m].
    pub contact_point_m: [f64; 3],
    /// Wheel mass [kg].
    pub mass_kg: f64,
    /// Joint effort limit [N m], if any.
    pub effort_limit_nm: Option<f64>,
}

/// The `params --json` document: the parameter keys at the top level, then what was understood.
#[derive(Debug, Clone, Serialize)]
pub struct ParamsOutput {
    /// The model parameters (top-level keys).
    #[serde(flatten)]
    pub params: ParamsReport,
    /// The URDF file.
    pub source: String,
    /// Reference link of the base frame.
    pub base_link: String,
    /// The merged tree: the chassis and the four wheels.
    pub tree: Vec<MergedPart>,
    /// The four wheels.
    pub wheels: Vec<WheelSummary>,
    /// Movable joints held at zero.
    pub locked_joints: Vec<LockedJoint>,
    /// Every warning.
    pub warnings: Vec<Warning>,
}

/// What `params` prints for a vehicle.
pub fn params_output(v: &Vehicle) -> ParamsOutput {
    let mut tree = vec![MergedPart {
        part: "chassis".into(),
        frame_link: v.chassis.frame_link.clone(),
        links: v.chassis.links.clone(),
        mass_kg: v.chassis.mass_kg,
        shapes: v.chassis.shapes.len(),
    }];
    let mut wheels = Vec::new();
    for w in &v.wheels {
        tree.push(MergedPart {
            part: wheel_key(w.id).into(),
            frame_link: w.part.frame_link.clone(),
            links: w.part.links.clone(),
            mass_kg: w.part.mass_kg,
            shapes: w.part.shapes.len(),
        });
        wheels.push(WheelSummary {
            wheel: wheel_key(w.id).into(),
            joint: w.joint_name.clone(),
            link: w.link_name.clone(),
            side: if w.id.is_left() { "left" } else { "right" }.into(),
            radius_m: w.radius_m,
            radius_source: w.radius_source.clone(),
            axis_sign: w.axis_sign,
            axle_misalignment_rad: w.axle_misalignment_rad,
            contact_point_m: w.contact_in_base_m,
            mass_kg: w.mass_kg,
            effort_limit_nm: w.effort_limit_nm,
        });
    }
    ParamsOutput {
        params: v.report(),
        source: v.source.clone(),
        base_link: v.base_link.clone(),
        tree,
        wheels,
        locked_joints: v.locked_joints.clone(),
        warnings: v.warnings.clone(),
    }
}

/// `LABEL  FL …  FR …  RL …  RR …   (NOTE)`: a table line of per-wheel loads [N].
fn loads_line(label: &str, n: &skidlab_urdf::PerWheel, note: &str) -> String {
    format!(
        "{label:<19}FL {:.3}  FR {:.3}  RL {:.3}  RR {:.3}   ({note})",
        n.front_left, n.front_right, n.rear_left, n.rear_right
    )
}

/// The readable `params` table.
pub fn params_table(o: &ParamsOutput) -> String {
    let r = &o.params;
    let mut s = String::new();
    let mut line = |t: String| {
        s.push_str(&t);
        s.push('\n');
    };
    line(format!("robot              {} ({})", r.robot, o.source));
    line(format!("mass_kg            {:.4}", r.mass_kg));
    line(format!("yaw_inertia_kgm2   {:.5}", r.yaw_inertia_kgm2));
    line(format!("l_front_m          {:.4}", r.l_front_m));
    line(format!("l_rear_m           {:.4}", r.l_rear_m));
    line(format!("half_track_m       {:.4}", r.half_track_m));
    line(format!("wheel_radius_m     {:.4}", r.wheel_radius_m));
    line(format!("wheelbase_m        {:.4}", r.wheelbase_m));
    line(format!("track_m            {:.4}", r.track_m));
    line(format!(
        "com_in_base_m      x {:.4}  y {:.4}  z {:.4}   (base frame: `{}`)",
        r.com_in_base_m[0], r.com_in_base_m[1], r.com_in_base_m[2], o.base_link
    ));
    line(format!("lateral_offset_m   {:.4}", r.lateral_offset_m));
    line(loads_line(
        "static_load_n",
        &r.static_normal_load_n,
        "full CoM",
    ));
    line(loads_line(
        "model_load_n",
        &r.model_static_normal_load_n,
        "model: CoM on the centre line",
    ));
    line(format!(
        "torque_limit_nm    {:.3} per side ({})",
        r.torque_limit.side_nm, r.torque_limit.source
    ));
    line(format!(
        "wheel_spin         I_w FL {:.5}  FR {:.5}  RL {:.5}  RR {:.5} kg m^2; sum I_w/R^2 = {:.1} % of m \
         (the analytic models leave the wheels' spin out: their straight-line acceleration is \
         {:.3} times rapier's)",
        r.wheel_spin_inertia_kgm2.front_left,
        r.wheel_spin_inertia_kgm2.front_right,
        r.wheel_spin_inertia_kgm2.rear_left,
        r.wheel_spin_inertia_kgm2.rear_right,
        100.0 * r.wheel_spin_mass_ratio,
        1.0 + r.wheel_spin_mass_ratio
    ));
    line("merged tree:".into());
    for p in &o.tree {
        line(format!(
            "  {:<12} {:>9.4} kg  frame `{}`, {} collision shape(s); links: {}",
            p.part,
            p.mass_kg,
            p.frame_link,
            p.shapes,
            p.links.join(", ")
        ));
    }
    line("wheels:".into());
    for w in &o.wheels {
        line(format!(
            "  {:<12} joint `{}` ({} side), r {:.4} m from {}, axis sign {:+}, misalignment {:.2e} rad, contact ({:.4}, {:.4}, {:.4}) m",
            w.wheel,
            w.joint,
            w.side,
            w.radius_m,
            w.radius_source,
            w.axis_sign,
            w.axle_misalignment_rad,
            w.contact_point_m[0],
            w.contact_point_m[1],
            w.contact_point_m[2]
        ));
    }
    if o.locked_joints.is_empty() {
        line("locked joints: none".into());
    } else {
        line("locked joints (held at 0):".into());
        for j in &o.locked_joints {
            line(format!(
                "  {} ({}{}{})",
                j.name,
                j.joint_type,
                j.mimics
                    .as_ref()
                    .map(|m| format!(", mimics {m}"))
                    .unwrap_or_default(),
                if j.on_request { ", on request" } else { "" }
            ));
        }
    }
    line(format!("warnings: {}", o.warnings.len()));
    for w in &o.warnings {
        line(format!("  warning: {w}"));
    }
    s
}

/// The `params` command; `write_urdf`: also write the URDF text that was read (a xacro
/// file's expansion) to that file, before it is parsed, so that an error's line can be read.
pub fn params_command(
    urdf: &Path,
    json: bool,
    args: &UrdfArgs,
    write_urdf: Option<&Path>,
) -> Result<(), Failure> {
    let opts = args.load_options()?;
    let text = skidlab_urdf::read_urdf(urdf, &opts)?;
    if let Some(out) = write_urdf {
        let p = crate::output::write_atomic_for("--write-urdf", out, text.text.as_bytes())?;
        crate::output::print_err(&format!("wrote {}\n", p.display()));
    }
    let (_robot, v) = skidlab_urdf::vehicle_from_text(&text, urdf, &opts)?;
    let o = params_output(&v);
    if json {
        let s = serde_json::to_string_pretty(&o).map_err(|e| Failure::Runtime(e.to_string()))?;
        crate::outln!("{s}");
    } else {
        crate::out!("{}", params_table(&o));
    }
    Ok(())
}

/// Prints the reader's warnings for a vehicle to stderr (for `run` and `drive`).
pub fn print_warnings(v: &Vehicle) {
    for w in &v.warnings {
        eprintln!("warning: {}: {w}", v.source);
    }
}
