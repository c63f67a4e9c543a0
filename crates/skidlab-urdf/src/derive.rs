//! The one kinematic-tree pass: wheels found by structure, every other joint merged (fixed)
//! or locked at zero, mass properties lumped per rigid part, and the skid-steer parameters
//! about the full centre of mass (spec sec. 1).

use std::path::Path;

use skidlab_core::{GRAVITY_M_S2, VehicleParams, WheelId};
use urdf_rs::{Geometry, JointType, Robot};

use crate::UrdfError;
use crate::frame::{
    IDENTITY, Mat3, Pose, Vec3, add, dot, leading_minors, mul, parallel_axis, rotate_tensor,
    rpy_to_matrix, sub,
};
use crate::mesh::{MeshResolver, package_search_paths};
use crate::tree::Tree;
use crate::vehicle::{
    LoadOptions, LockedJoint, MAX_WHEEL_RADIUS_M, Placement, RADIUS_TOLERANCE_M, RigidPart, Shape,
    ShapeKind, TorqueLimit, Vehicle, Warning, WheelInfo, static_loads_n,
};
use crate::xml::{Pos, Scan};

pub(crate) const XYZ: [&str; 3] = ["x", "y", "z"];
pub(crate) const RPY: [&str; 3] = ["roll", "pitch", "yaw"];

pub(crate) fn check_finite(
    values: &[f64],
    item: impl Fn(usize) -> String,
    path: &str,
) -> Result<(), UrdfError> {
    for (k, v) in values.iter().enumerate() {
        if !v.is_finite() {
            return Err(UrdfError::NotFinite {
                path: path.to_owned(),
                item: item(k),
                value: *v,
            });
        }
    }
    Ok(())
}

/// The inertia tensor of a URDF `<inertia>` as a symmetric matrix.
fn tensor(i: &urdf_rs::Inertia) -> Mat3 {
    [
        [i.ixx, i.ixy, i.ixz],
        [i.ixy, i.iyy, i.iyz],
        [i.ixz, i.iyz, i.izz],
    ]
}

fn placement(p: &Pose) -> Placement {
    Placement {
        xyz_m: p.trans,
        rotation: p.rot,
    }
}

/// The state of one derivation.
pub(crate) struct Ctx<'a> {
    robot: &'a Robot,
    tree: Tree<'a>,
    scan: Option<&'a Scan>,
    path: String,
    opts: &'a LoadOptions,
    meshes: MeshResolver,
    warnings: Vec<Warning>,
    /// Every link's own mass properties (link frame), None when it has no `<inertial>`.
    lumps: Vec<Option<Lump>>,
}

/// Mass properties of one link in some frame.
#[derive(Clone, Copy)]
pub(crate) struct Lump {
    pub m: f64,
    pub com: Vec3,
    /// About the link's own CoM, in the outer frame's axes.
    pub inertia: Mat3,
}

fn combine(parts: &[Lump]) -> Lump {
    let m: f64 = parts.iter().map(|p| p.m).sum();
    if m <= 0.0 {
        return Lump {
            m: 0.0,
            com: [0.0; 3],
            inertia: [[0.0; 3]; 3],
        };
    }
    let mut com = [0.0; 3];
    for p in parts {
        for k in 0..3 {
            com[k] += p.m * p.com[k] / m;
        }
    }
    let mut inertia = [[0.0; 3]; 3];
    for p in parts {
        inertia = add(
            &inertia,
            &add(&p.inertia, &parallel_axis(p.m, sub(p.com, com))),
        );
    }
    Lump { m, com, inertia }
}

impl<'a> Ctx<'a> {
    fn at(&self, link: &str) -> String {
        self.link_pos(link)
            .map(|p| format!(":{p}"))
            .unwrap_or_default()
    }

    fn link_pos(&self, link: &str) -> Option<Pos> {
        self.scan
            .and_then(|s| s.links.get(link))
            .and_then(|l| l.pos)
    }

    fn joint_pos(&self, joint: &str) -> Option<Pos> {
        self.scan.and_then(|s| s.joints.get(joint)).copied()
    }

    fn warn(&mut self, at: Option<Pos>, message: String) {
        self.warnings.push(Warning { at, message });
    }

    fn link_name(&self, l: usize) -> &str {
        self.tree.link_name(l)
    }

    fn joint(&self, j: usize) -> Option<&'a urdf_rs::Joint> {
        self.robot.joints.get(j)
    }

    /// Whether the link carries an `<inertial>` (from the scan; else: not all zeros).
    fn has_inertial(&self, l: usize) -> bool {
        let Some(link) = self.robot.links.get(l) else {
            return false;
        };
        if let Some(s) = self.scan {
            return s.links.get(&link.name).is_some_and(|p| p.has_inertial);
        }
        let i = &link.inertial;
        let t = &i.inertia;
        !(i.mass.value == 0.0
            && [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz]
                .iter()
                .all(|v| *v == 0.0))
    }

    /// The fixed joint whose child link `l` is (the link is merged into its parent).
    fn fixed_parent_joint(&self, l: usize) -> Option<&'a urdf_rs::Joint> {
        let j = self.tree.parent_joint.get(l).copied().flatten()?;
        self.joint(j).filter(|j| j.joint_type == JointType::Fixed)
    }

    /// Why link `l` cannot be massless or a point mass: it is the root or moves on its own
    /// joint (`; ...`).
    fn needs_own_inertia(&self, l: usize) -> String {
        let name = self.link_name(l);
        let how = match self.tree.parent_joint.get(l).copied().flatten() {
            Some(j) => {
                let joint = self.joint(j);
                format!(
                    "moves on its own {} joint `{}`",
                    joint
                        .map(|j| format!("{:?}", j.joint_type).to_ascii_lowercase())
                        .unwrap_or_default(),
                    joint.map(|j| j.name.as_str()).unwrap_or("")
                )
            }
            None => "is the root of the tree".to_owned(),
        };
        format!(
            "; link `{name}` {how}, so it is a body of its own and needs a mass > 0 and a \
             positive-definite inertia tensor (only a link fixed to another, merged into it, may \
             be a point mass with a zero tensor, as ROS tools accept)"
        )
    }

    /// Checks a link's `<inertial>` and returns its mass properties in the link frame (None
    /// when the link has no `<inertial>`, or is fixed to another and weighs 0 kg). A link
    /// fixed to another with a zero inertia tensor is a point mass (warned).
    fn link_lump(&mut self, l: usize) -> Result<Option<Lump>, UrdfError> {
        if !self.has_inertial(l) {
            return Ok(None);
        }
        let Some(link) = self.robot.links.get(l) else {
            return Ok(None);
        };
        let inertial = &link.inertial;
        let mass = inertial.mass.value;
        let name = &link.name;
        let i = &inertial.inertia;
        let t = tensor(i);
        let zero = t.iter().flatten().all(|v| *v == 0.0);
        let fixed = self.fixed_parent_joint(l);
        let inertia_at = self
            .scan
            .and_then(|s| s.links.get(name))
            .and_then(|p| p.inertia.or(p.pos));
        if let Some(j) = fixed
            && zero
            && mass == 0.0
        {
            self.warn(
                inertia_at,
                format!(
                    "link `{name}` (fixed to `{}` by joint `{}`) has mass 0 kg and a zero \
                     inertia tensor: it weighs nothing",
                    j.parent.link, j.name
                ),
            );
            return Ok(None);
        }
        if let Some(j) = fixed
            && mass == 0.0
            && t.iter().flatten().all(|v| v.is_finite())
        {
            self.warn(
                inertia_at,
                format!(
                    "link `{name}` (fixed to `{}` by joint `{}`) has mass 0 kg and a non-zero \
                     inertia tensor, which no body without mass has: it is taken as weighing \
                     nothing, as ROS tools do",
                    j.parent.link, j.name
                ),
            );
            return Ok(None);
        }
        if !(mass.is_finite() && mass > 0.0) {
            return Err(UrdfError::NonPositiveMass {
                path: self.path.clone(),
                at: self.at(name),
                link: name.clone(),
                value: mass,
                why: if mass == 0.0 && fixed.is_none() {
                    self.needs_own_inertia(l)
                } else {
                    String::new()
                },
            });
        }
        check_finite(
            &inertial.origin.xyz.0,
            |k| format!("inertial origin {} of link `{name}`", XYZ[k % 3]),
            &self.path,
        )?;
        check_finite(
            &inertial.origin.rpy.0,
            |k| format!("inertial origin {} of link `{name}`", RPY[k % 3]),
            &self.path,
        )?;
        if let Some(j) = fixed
            && zero
        {
            self.warn(
                inertia_at,
                format!(
                    "link `{name}` ({mass} kg, fixed to `{}` by joint `{}`) has a zero inertia \
                     tensor: taken as a point mass at its CoM, as ROS tools do",
                    j.parent.link, j.name
                ),
            );
            return Ok(Some(Lump {
                m: mass,
                com: inertial.origin.xyz.0,
                inertia: [[0.0; 3]; 3],
            }));
        }
        let minors = leading_minors(&t);
        let finite = t.iter().flatten().all(|v| v.is_finite());
        if !(finite && minors.iter().all(|m| *m > 0.0)) {
            return Err(UrdfError::InertiaNotPositiveDefinite {
                path: self.path.clone(),
                at: inertia_at.map(|p| format!(":{p}")).unwrap_or_default(),
                link: name.clone(),
                ixx: i.ixx,
                iyy: i.iyy,
                izz: i.izz,
                ixy: i.ixy,
                ixz: i.ixz,
                iyz: i.iyz,
                minors,
                why: if zero {
                    self.needs_own_inertia(l)
                } else {
                    String::new()
                },
            });
        }
        let r = rpy_to_matrix(inertial.origin.rpy.0);
        Ok(Some(Lump {
            m: mass,
            com: inertial.origin.xyz.0,
            inertia: rotate_tensor(&r, &t),
        }))
    }
}

/// A rigid part whose links are all point masses has no rotational inertia: refused, naming
/// the part's links.
pub(crate) fn check_part_inertia(
    path: &str,
    what: &str,
    part: &RigidPart,
) -> Result<(), UrdfError> {
    let t = &part.inertia_kgm2;
    let minors = leading_minors(t);
    if part.mass_kg <= 0.0 || minors.iter().all(|m| *m > 0.0) {
        return Ok(());
    }
    Err(UrdfError::InertiaNotPositiveDefinite {
        path: path.to_owned(),
        at: String::new(),
        link: part.frame_link.clone(),
        ixx: t[0][0],
        iyy: t[1][1],
        izz: t[2][2],
        ixy: t[0][1],
        ixz: t[0][2],
        iyz: t[1][2],
        minors,
        why: format!(
            "; this is the merged tensor of {what} ({}): its links with a mass are point \
             masses (zero inertia tensors) on one point or line, so the body cannot rotate; give \
             one of them a positive-definite <inertia>",
            part.links.join(", ")
        ),
    })
}

/// Derives the vehicle. `scan` gives positions and which links have an `<inertial>`.
pub(crate) fn derive(
    robot: &Robot,
    source: &str,
    scan: Option<&Scan>,
    urdf_dir: Option<&Path>,
    opts: &LoadOptions,
) -> Result<Vehicle, UrdfError> {
    let path = source.to_owned();
    let tree = Tree::build(robot, &path)?;
    let package_paths =
        package_search_paths(&opts.package_paths, opts.use_ros_package_path, urdf_dir);
    let mut cx = Ctx {
        robot,
        tree,
        scan,
        path: path.clone(),
        opts,
        meshes: MeshResolver::new(urdf_dir.map(Path::to_path_buf), package_paths),
        warnings: Vec::new(),
        lumps: Vec::new(),
    };
    if let Some(s) = scan {
        for (p, m) in s.ignored_text.iter().chain(&s.notes) {
            cx.warn(Some(*p), m.clone());
        }
    }
    // `${...}` or `$(...)` left in a name: a xacro file read without expanding it.
    let names = robot
        .links
        .iter()
        .map(|l| (&l.name, "link"))
        .chain(robot.joints.iter().map(|j| (&j.name, "joint")));
    if let Some((n, what)) = names
        .into_iter()
        .find(|(n, _)| n.contains("${") || n.contains("$("))
    {
        let at = if what == "link" {
            cx.link_pos(n)
        } else {
            cx.joint_pos(n)
        };
        cx.warn(
            at,
            format!(
                "{what} `{n}` holds a xacro expression: the file looks like xacro that was not \
                 expanded (skidlab expands a `.xacro` file, or one with `<xacro:` elements)"
            ),
        );
    }
    if let Some(r) = opts.wheel_radius_m
        && !(r.is_finite() && r > 0.0 && r <= MAX_WHEEL_RADIUS_M)
    {
        return Err(UrdfError::Option {
            path,
            message: format!(
                "wheel radius override {r} m (`--wheel-radius` or scenario key `[vehicle] \
                 wheel_radius_m`) must be finite, > 0 and at most {MAX_WHEEL_RADIUS_M} m"
            ),
        });
    }
    for name in &opts.lock_joints {
        if !robot.joints.iter().any(|j| &j.name == name) {
            return Err(UrdfError::UnknownLockJoint {
                path,
                name: name.clone(),
                known: robot.joints.iter().map(|j| j.name.clone()).collect(),
            });
        }
    }
    // Every link's mass properties are checked, wheel or not.
    let mut lumps = Vec::with_capacity(robot.links.len());
    for l in 0..robot.links.len() {
        lumps.push(cx.link_lump(l)?);
    }
    let all: Vec<usize> = (0..robot.links.len()).collect();
    let base = reference_link(&cx.tree, &all, &lumps);
    let wheel_joints = crate::wheels::find_wheel_joints(&cx_view(&cx), base)?;
    cx.lumps = lumps.clone();
    build_vehicle(cx, &lumps, wheel_joints, base)
}

/// A read-only view for the wheel search.
pub(crate) struct View<'c, 'a> {
    pub robot: &'a Robot,
    pub tree: &'c Tree<'a>,
    pub path: &'c str,
    pub lock: &'c [String],
}

fn cx_view<'c, 'a>(cx: &'c Ctx<'a>) -> View<'c, 'a> {
    View {
        robot: cx.robot,
        tree: &cx.tree,
        path: &cx.path,
        lock: &cx.opts.lock_joints,
    }
}

/// Links of the part rooted at `start`: `start` and its descendants, not crossing wheel
/// joints.
fn part_links(tree: &Tree<'_>, start: usize, wheel_joints: &[usize]) -> Vec<usize> {
    let mut out = vec![start];
    let mut k = 0;
    while let Some(&l) = out.get(k) {
        k += 1;
        for &j in tree.child_joints.get(l).map(Vec::as_slice).unwrap_or(&[]) {
            if wheel_joints.contains(&j) {
                continue;
            }
            if let Some(&(_, c)) = tree.ends.get(j) {
                out.push(c);
            }
        }
    }
    out
}

/// The reference link: `base_link`, else the shortest link name ending in `base_link`, else
/// the root, or, where the root is only a frame (`world`, `odom`: no mass, no collision, one
/// joint to one child that is fixed, floating or planar), the first link below such frames
/// that is more than one: the vehicle's body, not the place it was put in the world.
fn reference_link(tree: &Tree<'_>, chassis: &[usize], lumps: &[Option<Lump>]) -> usize {
    let name = |l: usize| tree.link_name(l).to_owned();
    if let Some(&l) = chassis.iter().find(|&&l| name(l) == "base_link") {
        return l;
    }
    if let Some(l) = chassis
        .iter()
        .copied()
        .filter(|&l| name(l).ends_with("base_link"))
        .min_by_key(|&l| (name(l).len(), name(l)))
    {
        return l;
    }
    let mut l = tree.root;
    loop {
        let only_a_frame = matches!(lumps.get(l), Some(None) | None)
            && tree
                .robot
                .links
                .get(l)
                .is_some_and(|k| k.collision.is_empty());
        let below = match tree.child_joints.get(l).map(Vec::as_slice) {
            Some(&[j]) => tree.robot.joints.get(j).and_then(|joint| {
                matches!(
                    joint.joint_type,
                    JointType::Fixed | JointType::Floating | JointType::Planar
                )
                .then(|| tree.ends.get(j).map(|e| e.1))
                .flatten()
            }),
            _ => None,
        };
        match below {
            Some(c) if only_a_frame && chassis.contains(&c) => l = c,
            _ => return l,
        }
    }
}

fn build_vehicle(
    mut cx: Ctx<'_>,
    lumps: &[Option<Lump>],
    wheel_joints: [usize; 4],
    base: usize,
) -> Result<Vehicle, UrdfError> {
    let tree = &cx.tree;
    let chassis_links = part_links(tree, tree.root, &wheel_joints);
    let base = if chassis_links.contains(&base) {
        base
    } else {
        tree.root
    };
    let base_inv = tree.pose_in_root(base).inverse();

    // Locked joints: every movable joint that is not a wheel.
    let mut locked = Vec::new();
    for (j, joint) in cx.robot.joints.iter().enumerate() {
        if joint.joint_type == JointType::Fixed || wheel_joints.contains(&j) {
            continue;
        }
        locked.push(LockedJoint {
            name: joint.name.clone(),
            joint_type: format!("{:?}", joint.joint_type).to_ascii_lowercase(),
            mimics: joint.mimic.as_ref().map(|m| m.joint.clone()),
            on_request: cx.opts.lock_joints.contains(&joint.name),
        });
    }
    for lj in &locked {
        let why = if lj.on_request {
            "on request".to_owned()
        } else {
            "it is not a wheel".to_owned()
        };
        let mimic = lj
            .mimics
            .as_ref()
            .map(|m| format!(", mimics `{m}`"))
            .unwrap_or_default();
        let at = cx.joint_pos(&lj.name);
        cx.warn(
            at,
            format!(
                "{} joint `{}`{mimic} locked at 0 ({why}); the links it moves are merged into \
                 their parent",
                lj.joint_type, lj.name
            ),
        );
    }

    let chassis = rigid_part(&mut cx, lumps, base, &chassis_links, &Pose::IDENTITY)?;
    if chassis.mass_kg <= 0.0 {
        return Err(UrdfError::MissingInertial {
            path: cx.path.clone(),
            link: chassis.frame_link.clone(),
            what: "the chassis".into(),
            links: chassis.links.join(", "),
        });
    }
    check_part_inertia(&cx.path, "the chassis", &chassis)?;
    let mut wheels = Vec::with_capacity(4);
    for (&j, id) in wheel_joints.iter().zip(WheelId::ALL) {
        wheels.push(crate::wheels::wheel_info(
            &mut cx,
            lumps,
            j,
            &wheel_joints,
            (base, &base_inv),
            id,
        )?);
    }
    finish(cx, base, chassis, locked, wheels)
}

/// Lumps the links of one part in the frame of `frame` (whose pose in the base frame is
/// `frame_in_base`), with their collision shapes.
fn rigid_part(
    cx: &mut Ctx<'_>,
    lumps: &[Option<Lump>],
    frame: usize,
    links: &[usize],
    frame_in_base: &Pose,
) -> Result<RigidPart, UrdfError> {
    let frame_inv = cx.tree.pose_in_root(frame).inverse();
    let mut parts = Vec::new();
    let mut shapes = Vec::new();
    let mut ordered: Vec<usize> = vec![frame];
    ordered.extend(links.iter().copied().filter(|&l| l != frame));
    for &l in &ordered {
        let pose = frame_inv.compose(&cx.tree.pose_in_root(l));
        if let Some(Some(lump)) = lumps.get(l) {
            parts.push(Lump {
                m: lump.m,
                com: pose.point(lump.com),
                inertia: rotate_tensor(&pose.rot, &lump.inertia),
            });
        }
        shapes.extend(link_shapes(cx, l, &pose)?);
    }
    let total = combine(&parts);
    Ok(RigidPart {
        frame_link: cx.link_name(frame).to_owned(),
        links: ordered
            .iter()
            .map(|&l| cx.link_name(l).to_owned())
            .collect(),
        mass_kg: total.m,
        com_m: total.com,
        inertia_kgm2: total.inertia,
        pose_in_base: placement(frame_in_base),
        shapes,
    })
}

/// The collision shapes of link `l`, placed by `pose` (link frame in the part frame). Meshes
/// are read for their bounding box; a mesh that cannot be read is left out with a warning.
pub(crate) fn link_shapes(
    cx: &mut Ctx<'_>,
    l: usize,
    pose: &Pose,
) -> Result<Vec<Shape>, UrdfError> {
    let robot = cx.robot;
    let Some(link) = robot.links.get(l) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for c in &link.collision {
        let o = &c.origin;
        check_finite(
            &o.xyz.0,
            |k| format!("collision origin {} of link `{}`", XYZ[k % 3], link.name),
            &cx.path,
        )?;
        check_finite(
            &o.rpy.0,
            |k| format!("collision origin {} of link `{}`", RPY[k % 3], link.name),
            &cx.path,
        )?;
        let local = pose.compose(&Pose::from_xyz_rpy(o.xyz.0, o.rpy.0));
        let kind = match &c.geometry {
            Geometry::Box { size } => ShapeKind::Box { size_m: size.0 },
            Geometry::Cylinder { radius, length } => ShapeKind::Cylinder {
                radius_m: *radius,
                length_m: *length,
            },
            Geometry::Capsule { radius, length } => ShapeKind::Cylinder {
                radius_m: *radius,
                length_m: *length + 2.0 * radius,
            },
            Geometry::Sphere { radius } => ShapeKind::Sphere { radius_m: *radius },
            Geometry::Mesh { filename, scale } => {
                let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                match cx.meshes.load(filename, scale) {
                    Ok(v) => {
                        let (lo, hi) = bounds(&v);
                        let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
                        let size = [0, 1, 2].map(|k| hi[k] - lo[k]);
                        // A mesh with no extent in two directions (a truncated file, points
                        // on a line) is no shape: said, and left out.
                        if size.iter().filter(|&&d| d <= 0.0).count() >= 2 {
                            let at = cx.link_pos(&link.name);
                            cx.warn(
                                at,
                                format!(
                                    "collision mesh `{filename}` of link `{}` was read, but its \
                                     {} vertices span {} m: no shape (a truncated or degenerate \
                                     mesh); the link gets no collision shape for it",
                                    link.name,
                                    v.len(),
                                    skidlab_core::num::short_list(&size)
                                ),
                            );
                            continue;
                        }
                        out.push(Shape {
                            link: link.name.clone(),
                            kind: ShapeKind::MeshBounds {
                                size_m: size,
                                mesh: filename.clone(),
                            },
                            pose: placement(&local.compose(&Pose {
                                rot: IDENTITY,
                                trans: centre,
                            })),
                        });
                    }
                    Err(reason) => {
                        let at = cx.link_pos(&link.name);
                        cx.warn(
                            at,
                            format!(
                                "collision mesh `{filename}` of link `{}` {reason}: the link \
                                 gets no collision shape for it",
                                link.name
                            ),
                        );
                    }
                }
                continue;
            }
        };
        out.push(Shape {
            link: link.name.clone(),
            kind,
            pose: placement(&local),
        });
    }
    Ok(out)
}

pub(crate) fn bounds(v: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in v {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Geometry about the CoM, parameters, loads, plausibility.
fn finish(
    mut cx: Ctx<'_>,
    base: usize,
    chassis: RigidPart,
    locked: Vec<LockedJoint>,
    wheels: Vec<WheelInfo>,
) -> Result<Vehicle, UrdfError> {
    let path = cx.path.clone();
    let wheels: [WheelInfo; 4] = wheels.try_into().map_err(|_| UrdfError::NotSkidSteer {
        path: path.clone(),
        reason: "internal: expected four wheels".into(),
    })?;
    // Full CoM and yaw inertia in the base frame.
    let mut lumps = vec![in_base(&chassis)];
    lumps.extend(wheels.iter().map(|w| in_base(&w.part)));
    let total = combine(&lumps);
    let (m, com) = (total.m, total.com);
    let yaw_inertia = total.inertia[2][2];
    let radius = common_radius(&path, &wheels)?;
    check_units(&path, &wheels, radius)?;
    check_sides(&path, &wheels, com)?;
    let axles = Axles::of(&path, &wheels, com)?;
    let params = VehicleParams::new(m, yaw_inertia, axles.l_f, axles.l_r, axles.c, radius)
        .map_err(|source| UrdfError::Params {
            path: path.clone(),
            source,
        })?;
    let (y_left, y_right) = (axles.y_left, axles.y_right);
    let lateral_offset_m = com[1] - 0.5 * (y_left + y_right);
    let loads = static_loads_n(
        m,
        [com[0], com[1]],
        axles.x_front,
        axles.x_rear,
        y_left,
        y_right,
    );
    warn_lateral_offset(&mut cx, &params, lateral_offset_m, y_left - y_right, &loads);
    let torque_limit = torque_limit(&wheels, m, radius);
    warn_partial_efforts(&mut cx, &wheels, &torque_limit);
    let weight_n = m * GRAVITY_M_S2;
    if !(weight_n.is_finite()
        && yaw_inertia.is_finite()
        && loads.iter().all(|l| l.is_finite())
        && torque_limit.side_nm.is_finite())
    {
        return Err(UrdfError::Implausible {
            path,
            message: format!(
                "a total mass of {m:e} kg and a yaw inertia of {yaw_inertia:e} kg m^2 give a \
                 weight, loads or torques that are not finite numbers: check the <mass> and \
                 <inertia> values (kilograms and kg m^2)"
            ),
        });
    }
    let chassis = drop_grounded_shapes(&mut cx, chassis, &wheels);
    crate::plausible::check(&mut cx, &wheels, radius, m);
    Ok(Vehicle {
        name: cx.robot.name.clone(),
        source: path,
        params,
        base_link: cx.link_name(base).to_owned(),
        com_in_base_m: com,
        chassis_mass_kg: chassis.mass_kg,
        chassis,
        wheels,
        locked_joints: locked,
        lateral_offset_m,
        static_loads_n: loads,
        torque_limit,
        warnings: cx.warnings,
    })
}

/// Largest wheelbase or track accepted [m] (the largest field robots are a few metres long;
/// a bigger value is a unit mistake).
const MAX_VEHICLE_SIZE_M: f64 = 100.0;

/// A wheel radius above [`MAX_WHEEL_RADIUS_M`] or a vehicle above [`MAX_VEHICLE_SIZE_M`] is
/// refused as a unit mistake (a mesh or a file in millimetres), naming where the value came
/// from.
fn check_units(path: &str, wheels: &[WheelInfo; 4], radius_m: f64) -> Result<(), UrdfError> {
    let hint = "a URDF's lengths are metres: a mesh drawn in millimetres needs \
                `scale=\"0.001 0.001 0.001\"` on its <mesh>, and a file exported in millimetres \
                needs its lengths divided by 1000";
    if radius_m > MAX_WHEEL_RADIUS_M {
        let w = &wheels[0];
        return Err(UrdfError::Implausible {
            path: path.to_owned(),
            message: format!(
                "wheel radius {} m (wheel link `{}`, from its {}) is over {MAX_WHEEL_RADIUS_M} \
                 m: {hint}",
                skidlab_core::num::rounded(radius_m, 4),
                w.link_name,
                w.radius_source
            ),
        });
    }
    let (length, width) = (contact_span_m(wheels, 0), contact_span_m(wheels, 1));
    if length.max(width) > MAX_VEHICLE_SIZE_M {
        return Err(UrdfError::Implausible {
            path: path.to_owned(),
            message: format!(
                "the wheels span {} m x {} m (wheelbase x track), over {MAX_VEHICLE_SIZE_M} m: \
                 {hint}",
                skidlab_core::num::rounded(length, 4),
                skidlab_core::num::rounded(width, 4)
            ),
        });
    }
    Ok(())
}

/// How far the wheels' contact points spread along base axis `k` (0: x, the wheelbase; 1: y,
/// the track) [m].
pub(crate) fn contact_span_m(wheels: &[WheelInfo; 4], k: usize) -> f64 {
    let v = wheels.iter().map(|w| w.contact_in_base_m[k]);
    v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
}

/// How far above the wheels' contact plane a chassis shape must stay [m]: closer, it is taken
/// to stand on the ground.
const GROUND_CLEARANCE_MIN_M: f64 = 1e-3;

/// Leaves out of the chassis the collision shapes that reach within
/// [`GROUND_CLEARANCE_MIN_M`] of the plane of the wheel contacts (or below it), with a warning
/// each: a footprint's 1 mm box at ground level, a locked extra wheel, a chassis drawn lower
/// than its wheels. Kept, rapier would rest the vehicle on them instead of on its four wheels.
fn drop_grounded_shapes(
    cx: &mut Ctx<'_>,
    mut chassis: RigidPart,
    wheels: &[WheelInfo; 4],
) -> RigidPart {
    let contact_z = wheels.iter().map(|w| w.contact_in_base_m[2]).sum::<f64>() / 4.0;
    let part = &chassis.pose_in_base;
    let mut kept = Vec::with_capacity(chassis.shapes.len());
    for shape in std::mem::take(&mut chassis.shapes) {
        let rot = mul(&part.rotation, &shape.pose.rotation);
        let centre_z = dot(part.rotation[2], shape.pose.xyz_m) + part.xyz_m[2];
        let down = |half: [f64; 3]| (0..3).map(|k| rot[2][k].abs() * half[k]).sum::<f64>();
        let (reach, what) = match &shape.kind {
            ShapeKind::Box { size_m } => (down(size_m.map(|s| 0.5 * s)), "box".to_owned()),
            ShapeKind::MeshBounds { size_m, mesh } => {
                (down(size_m.map(|s| 0.5 * s)), format!("mesh `{mesh}`"))
            }
            ShapeKind::Cylinder { radius_m, length_m } => {
                let az = rot[2][2].abs().min(1.0);
                (
                    az * 0.5 * length_m + radius_m * (1.0 - az * az).sqrt(),
                    "cylinder".to_owned(),
                )
            }
            ShapeKind::Sphere { radius_m } => (*radius_m, "sphere".to_owned()),
        };
        let clearance = centre_z - reach - contact_z;
        if clearance < GROUND_CLEARANCE_MIN_M {
            let at = cx.link_pos(&shape.link);
            let locked = cx
                .robot
                .joints
                .iter()
                .find(|j| j.child.link == shape.link && j.joint_type != JointType::Fixed)
                .map(|j| format!(" (it hangs from joint `{}`, locked)", j.name))
                .unwrap_or_default();
            cx.warn(
                at,
                format!(
                    "collision {what} of link `{}`{locked} {} the plane of the wheel contacts: \
                     the vehicle would stand on it instead of on its four wheels, so it is left \
                     out of the chassis's collision (the link's mass stays)",
                    shape.link,
                    if clearance < -1e-9 {
                        format!(
                            "reaches {} m below",
                            skidlab_core::num::rounded(-clearance, 4)
                        )
                    } else if clearance > 1e-9 {
                        format!(
                            "comes within {} m of",
                            skidlab_core::num::rounded(clearance, 4)
                        )
                    } else {
                        "touches".to_owned()
                    }
                ),
            );
        } else {
            kept.push(shape);
        }
    }
    chassis.shapes = kept;
    chassis
}

/// The wheel radius R: the mean of the four, which must agree within
/// [`RADIUS_TOLERANCE_M`].
fn common_radius(path: &str, wheels: &[WheelInfo; 4]) -> Result<f64, UrdfError> {
    let radii = wheels.clone().map(|w| w.radius_m);
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let r_max = radii.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if r_max - r_min > RADIUS_TOLERANCE_M {
        return Err(UrdfError::RadiusMismatch {
            path: path.to_owned(),
            links: wheels.iter().map(|w| w.link_name.clone()).collect(),
            radii_m: radii,
        });
    }
    Ok(radii.iter().sum::<f64>() / 4.0)
}

/// Checks that each axle has its left wheel at +y and its right wheel at −y of the CoM.
fn check_sides(path: &str, wheels: &[WheelInfo; 4], com: [f64; 3]) -> Result<(), UrdfError> {
    let [fl, fr, rl, rr] = wheels;
    let y = |w: &WheelInfo| w.centre_in_base_m[1];
    for (left, right) in [(fl, fr), (rl, rr)] {
        if !(y(left) > com[1] && y(right) < com[1]) {
            return Err(UrdfError::NotSkidSteer {
                path: path.to_owned(),
                reason: format!(
                    "wheels are not on both sides of the CoM (y_com = {} m): joint `{}` at \
                     y = {} m should be left (+y) of it, joint `{}` at y = {} m right (-y)",
                    com[1],
                    left.joint_name,
                    y(left),
                    right.joint_name,
                    y(right)
                ),
            });
        }
    }
    Ok(())
}

/// The axles' positions in the base frame and the arms of the CoM.
struct Axles {
    /// x of the front and rear axles [m].
    x_front: f64,
    x_rear: f64,
    /// y of the left and right wheel lines [m].
    y_left: f64,
    y_right: f64,
    /// l_f, l_r: the CoM's distances to the front and rear axles [m] (both > 0).
    l_f: f64,
    l_r: f64,
    /// c: half the track [m].
    c: f64,
}

impl Axles {
    /// The axles of the four wheels; an error if the CoM is not between them.
    fn of(path: &str, wheels: &[WheelInfo; 4], com: [f64; 3]) -> Result<Self, UrdfError> {
        let [fl, fr, rl, rr] = wheels;
        let x = |w: &WheelInfo| w.centre_in_base_m[0];
        let y = |w: &WheelInfo| w.centre_in_base_m[1];
        let x_front = 0.5 * (x(fl) + x(fr));
        let x_rear = 0.5 * (x(rl) + x(rr));
        let l_f = x_front - com[0];
        let l_r = com[0] - x_rear;
        for (l, what, xa, a, b) in [
            ("l_f", "behind the front", x_front, fl, fr),
            ("l_r", "ahead of the rear", x_rear, rl, rr),
        ] {
            let v = if l == "l_f" { l_f } else { l_r };
            if v.is_nan() || v <= 0.0 {
                return Err(UrdfError::NotSkidSteer {
                    path: path.to_owned(),
                    reason: format!(
                        "the CoM (x = {} m) is not {what} axle (x = {xa} m from joints `{}`, \
                         `{}`): {l} = {v} m must be > 0",
                        com[0], a.joint_name, b.joint_name
                    ),
                });
            }
        }
        Ok(Self {
            x_front,
            x_rear,
            y_left: 0.5 * (y(fl) + y(rl)),
            y_right: 0.5 * (y(fr) + y(rr)),
            l_f,
            l_r,
            c: 0.25 * ((y(fl) - y(fr)) + (y(rl) - y(rr))),
        })
    }
}

/// Warns when the CoM is more than 1 % of the track off the middle of the wheels: the static
/// loads include the offset, the Caracciolo model does not.
fn warn_lateral_offset(
    cx: &mut Ctx<'_>,
    params: &VehicleParams,
    lateral_offset_m: f64,
    track: f64,
    loads: &[f64; 4],
) {
    if lateral_offset_m.abs() <= 0.01 * track {
        return;
    }
    let model = params.static_loads_n();
    let worst = (0..4)
        .map(|k| (loads[k] - model[k]).abs())
        .fold(0.0, f64::max);
    cx.warn(
        None,
        format!(
            "the CoM is {:.4} m {} of the middle of the wheels ({:.1} % of the track {:.4} m, \
             above 1 %): the static loads below include it (left {:.1} N, right {:.1} N), \
             the Caracciolo model assumes the CoM on the centre line (its static loads \
             differ by up to {worst:.1} N per wheel)",
            lateral_offset_m.abs(),
            if lateral_offset_m > 0.0 {
                "left"
            } else {
                "right"
            },
            100.0 * lateral_offset_m.abs() / track,
            track,
            loads[0] + loads[2],
            loads[1] + loads[3],
        ),
    );
}

/// Some wheel joints give an effort limit and others do not (no `<limit>`, or `effort="0"`):
/// the efforts given are then not used, which a user who wrote them would not expect.
fn warn_partial_efforts(cx: &mut Ctx<'_>, wheels: &[WheelInfo; 4], limit: &TorqueLimit) {
    let without: Vec<&str> = wheels
        .iter()
        .filter(|w| w.effort_limit_nm.is_none())
        .map(|w| w.joint_name.as_str())
        .collect();
    if without.is_empty() || without.len() == wheels.len() {
        return;
    }
    let at = cx.joint_pos(without[0]);
    cx.warn(
        at,
        format!(
            "wheel joint{} {} give{} no effort limit > 0 (no <limit>, or effort=\"0\") while the \
             other wheels do: the torque limit is the scaled m g R = {} N m a side, not twice \
             the smallest effort; give all four an effort, or set the scenario's sim.torque_limit_nm",
            if without.len() > 1 { "s" } else { "" },
            without
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
            if without.len() > 1 { "" } else { "s" },
            skidlab_core::num::short(limit.side_nm),
        ),
    );
}

/// Twice the smallest wheel-joint effort per side when all four give one, else m g R.
fn torque_limit(wheels: &[WheelInfo; 4], mass_kg: f64, radius_m: f64) -> TorqueLimit {
    let efforts: Vec<f64> = wheels.iter().filter_map(|w| w.effort_limit_nm).collect();
    if efforts.len() == 4 {
        TorqueLimit {
            side_nm: 2.0 * efforts.iter().copied().fold(f64::INFINITY, f64::min),
            source: "urdf effort".into(),
        }
    } else {
        TorqueLimit {
            side_nm: mass_kg * GRAVITY_M_S2 * radius_m,
            source: "scaled".into(),
        }
    }
}

/// A part's mass properties in the base frame.
fn in_base(p: &RigidPart) -> Lump {
    let pose = Pose {
        rot: p.pose_in_base.rotation,
        trans: p.pose_in_base.xyz_m,
    };
    Lump {
        m: p.mass_kg,
        com: pose.point(p.com_m),
        inertia: rotate_tensor(&pose.rot, &p.inertia_kgm2),
    }
}

pub(crate) use self::Ctx as Context;
pub(crate) use self::Lump as LinkLump;

impl Ctx<'_> {
    pub(crate) fn tree(&self) -> &Tree<'_> {
        &self.tree
    }
    pub(crate) fn path(&self) -> &str {
        &self.path
    }
    pub(crate) fn override_radius(&self) -> Option<f64> {
        self.opts.wheel_radius_m
    }
    pub(crate) fn meshes(&self) -> &MeshResolver {
        &self.meshes
    }
    pub(crate) fn push_warning(&mut self, at: Option<Pos>, message: String) {
        self.warn(at, message);
    }
    pub(crate) fn pos_of_link(&self, link: &str) -> Option<Pos> {
        self.link_pos(link)
    }
    pub(crate) fn pos_of_joint(&self, joint: &str) -> Option<Pos> {
        self.joint_pos(joint)
    }
    pub(crate) fn joint_at(&self, j: usize) -> Option<&urdf_rs::Joint> {
        self.joint(j)
    }
    pub(crate) fn part(
        &mut self,
        lumps: &[Option<Lump>],
        frame: usize,
        links: &[usize],
        frame_in_base: &Pose,
    ) -> Result<RigidPart, UrdfError> {
        rigid_part(self, lumps, frame, links, frame_in_base)
    }
    pub(crate) fn link_lumps(&self) -> &[Option<Lump>] {
        &self.lumps
    }
    pub(crate) fn robot(&self) -> &Robot {
        self.robot
    }
    pub(crate) fn links_of_part(&self, start: usize, wheel_joints: &[usize]) -> Vec<usize> {
        part_links(&self.tree, start, wheel_joints)
    }
}
