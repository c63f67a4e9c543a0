//! Wheels found by structure: four continuous joints whose child carries a collision, placed
//! FL/FR/RL/RR by the sign of their position in the chassis frame; the rolling radius from
//! the largest cylinder or sphere about the axle, or from a mesh's vertices.

use skidlab_core::WheelId;
use urdf_rs::{Geometry, JointType};

use crate::UrdfError;
use crate::derive::{Context, LinkLump, View, XYZ, bounds, check_finite};
use crate::frame::{Pose, Vec3, apply, dot, norm, rpy_to_matrix};
use crate::mesh::MeshError;
use crate::tree::Tree;
use crate::vehicle::{RADIUS_TOLERANCE_M, ShapeKind, WheelInfo, wheel_key};

/// See `derive::AXIS_ALIGNMENT_COS`.
const AXIS_ALIGNMENT_COS: f64 = 0.9998;
/// Axle misalignment reported as a warning above this [rad].
const MISALIGNMENT_WARN_RAD: f64 = 1e-5;

/// The child link and its descendants through fixed joints.
fn fixed_subtree(tree: &Tree<'_>, start: usize) -> Vec<usize> {
    let mut out = vec![start];
    let mut k = 0;
    while let Some(&l) = out.get(k) {
        k += 1;
        for &j in tree.child_joints.get(l).map(Vec::as_slice).unwrap_or(&[]) {
            if tree
                .robot
                .joints
                .get(j)
                .is_some_and(|jt| jt.joint_type == JointType::Fixed)
                && let Some(&(_, c)) = tree.ends.get(j)
            {
                out.push(c);
            }
        }
    }
    out
}

fn unit_axis(j: &urdf_rs::Joint) -> Option<Vec3> {
    let a = j.axis.xyz.0;
    let n = norm(a);
    (n.is_finite() && n > 1e-12).then(|| a.map(|v| v / n))
}

/// Whether the joint's child subtree carries a collision; `round` asks for a cylinder along
/// the axis or a sphere in the child link itself (a mesh counts as possibly round).
fn collision_kind(tree: &Tree<'_>, j: usize) -> (bool, bool) {
    let (Some(joint), Some(&(_, child))) = (tree.robot.joints.get(j), tree.ends.get(j)) else {
        return (false, false);
    };
    let links = fixed_subtree(tree, child);
    let any = links.iter().any(|&l| {
        tree.robot
            .links
            .get(l)
            .is_some_and(|k| !k.collision.is_empty())
    });
    let axis = unit_axis(joint).unwrap_or([0.0, 1.0, 0.0]);
    let round = tree.robot.links.get(child).is_some_and(|k| {
        k.collision.iter().any(|c| match c.geometry {
            Geometry::Sphere { .. } | Geometry::Mesh { .. } => true,
            Geometry::Cylinder { .. } => {
                let z = apply(&rpy_to_matrix(c.origin.rpy.0), [0.0, 0.0, 1.0]);
                dot(z, axis).abs() > AXIS_ALIGNMENT_COS
            }
            _ => false,
        })
    });
    (any, round)
}

/// Finds the four wheel joints, in FL, FR, RL, RR order. `base` is the reference link.
pub(crate) fn find_wheel_joints(v: &View<'_, '_>, base: usize) -> Result<[usize; 4], UrdfError> {
    search_wheel_joints(v, base, true)
}

/// Whether locking a set of joints as well lets the wheel search succeed.
type FindsWheels<'f> = &'f dyn Fn(&[String]) -> bool;

/// [`find_wheel_joints`]; with `try_locks`, the joints a caster refusal offers to lock are
/// offered only where the search then finds the wheels (one level deep: the retry offers
/// untried).
fn search_wheel_joints(
    v: &View<'_, '_>,
    base: usize,
    try_locks: bool,
) -> Result<[usize; 4], UrdfError> {
    let tree = v.tree;
    let joints = &v.robot.joints;
    let free = |j: &urdf_rs::Joint| !v.lock.contains(&j.name);
    let of_type = |t: JointType| -> Vec<usize> {
        joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.joint_type == t && free(j))
            .map(|(i, _)| i)
            .collect()
    };
    let continuous = of_type(JointType::Continuous);
    let mut wheels: Vec<usize> = continuous
        .iter()
        .copied()
        .filter(|&j| collision_kind(tree, j).0)
        .collect();
    if wheels.len() > 4 {
        let round: Vec<usize> = wheels
            .iter()
            .copied()
            .filter(|&j| collision_kind(tree, j).1)
            .collect();
        if round.len() == 4 {
            wheels = round;
        }
    }
    if wheels.len() < 4 {
        // Revolute joints with a round collision about their axis (a wheel given limits).
        wheels.extend(
            of_type(JointType::Revolute)
                .into_iter()
                .filter(|&j| collision_kind(tree, j).1),
        );
    }
    let base_inv = tree.pose_in_root(base).inverse();
    let pos = |j: usize| -> Vec3 {
        let c = tree.ends.get(j).map(|e| e.1).unwrap_or(0);
        base_inv.compose(&tree.pose_in_root(c)).trans
    };
    let mut candidates = wheels.clone();
    candidates.extend(continuous.iter().filter(|j| !wheels.contains(j)));
    let finds_wheels = |extra: &[String]| {
        let mut lock = v.lock.to_vec();
        lock.extend_from_slice(extra);
        let retry = View { lock: &lock, ..*v };
        search_wheel_joints(&retry, base, false).is_ok()
    };
    let check: Option<FindsWheels<'_>> = if try_locks { Some(&finds_wheels) } else { None };
    if let Some(e) = casters_or_steering(v, &base_inv, &candidates, check) {
        return Err(e);
    }
    let describe = |list: &[usize]| -> String {
        list.iter()
            .map(|&j| {
                let p = pos(j);
                format!(
                    "`{}` at x = {:.4}, y = {:.4} m",
                    joints.get(j).map(|k| k.name.as_str()).unwrap_or(""),
                    p[0],
                    p[1]
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    if wheels.len() > 4 {
        return Err(UrdfError::NotSkidSteer {
            path: v.path.to_owned(),
            reason: format!(
                "{} continuous joints carry a collision and could be wheels: {}; {}",
                wheels.len(),
                describe(&wheels),
                many_wheels(v, &wheels, &pos)
            ),
        });
    }
    if wheels.len() < 4 {
        return Err(too_few(v, &continuous, &wheels, &pos, &describe));
    }
    classify(v, &wheels, &pos, &describe)
}

fn too_few(
    v: &View<'_, '_>,
    continuous: &[usize],
    wheels: &[usize],
    pos: &dyn Fn(usize) -> Vec3,
    describe: &dyn Fn(&[usize]) -> String,
) -> UrdfError {
    let tree = v.tree;
    let joints = &v.robot.joints;
    if let Some(&j) = continuous.iter().find(|j| !wheels.contains(j)) {
        let child = tree.ends.get(j).map(|e| e.1).unwrap_or(0);
        let visual = fixed_subtree(tree, child).iter().any(|&l| {
            tree.robot
                .links
                .get(l)
                .is_some_and(|k| !k.visual.is_empty())
        });
        let hint = if let Some(t) = tracked(v) {
            format!(
                "; the file looks like a tracked vehicle (`{t}`): skidlab models a vehicle on \
                 four wheels, not on tracks"
            )
        } else if visual {
            "; it has a <visual> but no <collision>: add a <collision> (a copy of the \
             <visual> geometry will do). A continuous joint whose links have no collision is \
             not taken for a wheel, so `--wheel-radius` alone does not help"
                .to_owned()
        } else {
            String::new()
        };
        return UrdfError::MissingCollision {
            path: v.path.to_owned(),
            link: tree.link_name(child).to_owned(),
            hint,
        };
    }
    if let Some(j) = joints.iter().enumerate().find(|(i, j)| {
        j.joint_type != JointType::Continuous
            && !wheels.contains(i)
            && j.name.to_ascii_lowercase().contains("wheel")
            && collision_kind(tree, *i).0
    }) {
        return UrdfError::WheelJointType {
            path: v.path.to_owned(),
            joint: j.1.name.clone(),
            joint_type: format!("{:?}", j.1.joint_type).to_ascii_lowercase(),
        };
    }
    let mut taken = [false; 4];
    for &j in wheels {
        let p = pos(j);
        let k = match (p[0] >= 0.0, p[1] > 0.0) {
            (true, true) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 3,
        };
        taken[k] = true;
    }
    let missing = (0..4).find(|&k| !taken[k]).unwrap_or(0);
    UrdfError::MissingWheel {
        path: v.path.to_owned(),
        wheel: wheel_key(WheelId::ALL[missing]),
        found: if wheels.is_empty() {
            "no wheel was found".into()
        } else {
            let two = if wheels.len() == 2 {
                " (two driven wheels, with casters or skids, make a differential drive, not the \
                 four-wheel skid-steer vehicle skidlab models)"
            } else {
                ""
            };
            format!("found {} wheel(s){two}: {}", wheels.len(), describe(wheels))
        },
        found_joints: joints.iter().map(|j| j.name.clone()).collect(),
    }
}

/// The way out for more than four wheel candidates. With three or more in a row on a side
/// the vehicle runs on more axles (keep the front and rear one a side, and the exact locks are
/// named) or, with five or more, on tracks' road wheels; otherwise some are not wheels.
fn many_wheels(v: &View<'_, '_>, wheels: &[usize], pos: &dyn Fn(usize) -> Vec3) -> String {
    let name = |j: usize| v.robot.joints.get(j).map(|k| k.name.as_str()).unwrap_or("");
    let mut sides: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for &j in wheels {
        sides[usize::from(pos(j)[1] < 0.0)].push(j);
    }
    let most = sides.iter().map(Vec::len).max().unwrap_or(0);
    let lock_generic = "lock the ones that are not with --lock-joint NAME (scenario key [vehicle] \
                        lock_joints)";
    if most >= 5 || (most >= 3 && tracked(v).is_some()) {
        return format!(
            "{} and {} wheels a side look like a tracked vehicle's road wheels: skidlab models \
             a vehicle on four wheels, not on tracks",
            sides[0].len(),
            sides[1].len()
        );
    }
    if most >= 3 && sides.iter().all(|s| s.len() >= 2) {
        // A skid-steer on more axles: keep the front and the rear wheel of each side.
        let mut middle = Vec::new();
        for side in &mut sides {
            side.sort_by(|&a, &b| pos(a)[0].total_cmp(&pos(b)[0]));
            middle.extend(side[1..side.len() - 1].iter().map(|&j| name(j)));
        }
        let locks: Vec<String> = middle.iter().map(|n| format!("--lock-joint {n}")).collect();
        return format!(
            "a skid-steer vehicle on {most} axles; skidlab models four wheels: keep the front and \
             the rear one of each side and lock the middle ones ({}; scenario key [vehicle] \
             lock_joints), or {lock_generic}",
            locks.join(" ")
        );
    }
    lock_generic.to_owned()
}

/// An error if wheel candidates hang below a joint that turns about a vertical axis, or below
/// a continuous joint (a caster's swivel, or a steering joint): the vehicle is a differential
/// drive with casters or a steered one, not a skid-steer. (Without this the swivel, which has no collision, was
/// named a wheel link missing its `<collision>`.) A locked swivel is not one.
/// `finds_wheels`, if given, tells whether locking a set of joints as well lets the wheel
/// search succeed: an offer of locks that does not is left out (probe: the Summit XL with an
/// arm was offered its arm's waist, whose lock ended in a second refusal).
fn casters_or_steering(
    v: &View<'_, '_>,
    base_inv: &Pose,
    wheels: &[usize],
    finds_wheels: Option<FindsWheels<'_>>,
) -> Option<UrdfError> {
    let tree = v.tree;
    let joints = &v.robot.joints;
    let vertical = |j: usize| -> bool {
        let Some(joint) = joints.get(j) else {
            return false;
        };
        let movable = matches!(
            joint.joint_type,
            JointType::Continuous | JointType::Revolute
        );
        let Some(&(_, child)) = tree.ends.get(j) else {
            return false;
        };
        let rot = base_inv.compose(&tree.pose_in_root(child)).rot;
        // A revolute joint limited to one angle does not turn.
        let fixed_range = joint.joint_type == JointType::Revolute
            && (joint.limit.upper - joint.limit.lower).abs() <= 1e-12;
        let axis = unit_axis(joint).map(|a| apply(&rot, a));
        // A vertical axis turns a wheel about the ground's normal: a swivel or a steering
        // joint. A continuous joint above a wheel is a swivel too unless its axis is the
        // wheels' (a pitch pivot: a rocker or bogie), whatever else its axis says (the
        // Pioneer 3-DX's swivel has no <axis>, so URDF's default x).
        let vertical = axis.is_some_and(|a| a[2].abs() > 0.98);
        let pitch = axis.is_some_and(|a| a[1].abs() > 0.98);
        movable
            && !fixed_range
            && !v.lock.contains(&joint.name)
            && (vertical || (joint.joint_type == JointType::Continuous && !pitch))
    };
    // Each wheel candidate's first vertical-axis joint between it and the base, if any.
    let found: Vec<(usize, usize)> = wheels
        .iter()
        .filter_map(|&w| {
            tree.joints_to_root(w)
                .skip(1)
                .find(|&j| vertical(j))
                .map(|j| (w, j))
        })
        .collect();
    if found.is_empty() {
        return None;
    }
    let name = |j: usize| joints.get(j).map(|k| k.name.as_str()).unwrap_or("");
    let pairs: Vec<String> = found
        .iter()
        .map(|&(w, j)| format!("`{}` below `{}`", name(w), name(j)))
        .collect();
    let mut swivels: Vec<String> = Vec::new();
    for &(_, j) in &found {
        let n = name(j).to_owned();
        if !swivels.contains(&n) {
            swivels.push(n);
        }
    }
    // A candidate may be no wheel at all: an arm's or a gripper's continuous joint (probe:
    // the Summit XL with a ViperX arm, whose gripper joint hangs below the arm's waist).
    let candidates: Vec<String> = found.iter().map(|&(w, _)| name(w).to_owned()).collect();
    let flags = |names: &[String]| -> String {
        let f: Vec<String> = names.iter().map(|n| format!("--lock-joint {n}")).collect();
        f.join(" ")
    };
    let offers = [
        ("if those joints do not turn on the real robot", &swivels),
        (
            "if the joints below them are no wheels, as an arm's or a gripper's are not",
            &candidates,
        ),
    ];
    let works: Vec<bool> = offers
        .iter()
        .map(|(_, names)| finds_wheels.is_none_or(|f| f(names)))
        .collect();
    // Every offer when none is known to load the vehicle (the locks may be right with other
    // fixes still to make), else the ones that do.
    let any = works.iter().any(|&w| w);
    let said: Vec<String> = offers
        .iter()
        .zip(&works)
        .filter(|(_, w)| **w || !any)
        .map(|((when, names), _)| format!("{when}: {}", flags(names)))
        .collect();
    Some(UrdfError::NotSkidSteer {
        path: v.path.to_owned(),
        reason: format!(
            "wheels hang below joints that turn about a vertical axis or freely ({}): casters or steered \
             wheels, so the vehicle is a differential drive with casters or a steered vehicle, \
             not the four-wheel skid-steer vehicle skidlab models ({})",
            pairs.join(", "),
            said.join("; ")
        ),
    })
}

/// A link or joint whose name says the vehicle runs on tracks (`left_track`), if any.
fn tracked(v: &View<'_, '_>) -> Option<String> {
    let links = v.robot.links.iter().map(|l| &l.name);
    let joints = v.robot.joints.iter().map(|j| &j.name);
    links
        .chain(joints)
        .find(|n| {
            let n = n.to_ascii_lowercase();
            n.contains("track") && !n.contains("tracker")
        })
        .cloned()
}

/// Quadrant of a wheel from its name, if the name says it.
fn name_quadrant(name: &str) -> (Option<bool>, Option<bool>) {
    let n = name.to_ascii_lowercase();
    let tokens: Vec<&str> = n.split(|c: char| !c.is_ascii_alphanumeric()).collect();
    let has = |w: &str| tokens.contains(&w) || n.contains(w);
    let any = |set: &[&str]| tokens.iter().any(|t| set.contains(t));
    let front = either(
        has("front") || any(&["fl", "fr"]),
        has("rear") || has("back") || any(&["rl", "rr", "bl", "br"]),
    );
    let left = either(
        has("left") || any(&["fl", "rl", "bl", "l"]),
        has("right") || any(&["fr", "rr", "br", "r"]),
    );
    (front, left)
}

/// Some(true) if `yes`, else Some(false) if `no`, else None.
fn either(yes: bool, no: bool) -> Option<bool> {
    if yes {
        Some(true)
    } else if no {
        Some(false)
    } else {
        None
    }
}

fn classify(
    v: &View<'_, '_>,
    wheels: &[usize],
    pos: &dyn Fn(usize) -> Vec3,
    describe: &dyn Fn(&[usize]) -> String,
) -> Result<[usize; 4], UrdfError> {
    let ps: Vec<Vec3> = wheels.iter().map(|&j| pos(j)).collect();
    let mx = ps.iter().map(|p| p[0]).sum::<f64>() / 4.0;
    let my = ps.iter().map(|p| p[1]).sum::<f64>() / 4.0;
    let tol = 1e-6;
    let mut slot: [Option<usize>; 4] = [None; 4];
    let mut ok = true;
    for (k, &j) in wheels.iter().enumerate() {
        let p = ps[k];
        let (nf, nl) = name_quadrant(
            &v.robot
                .joints
                .get(j)
                .map(|x| x.name.clone())
                .unwrap_or_default(),
        );
        let front = if (p[0] - mx).abs() > tol {
            Some(p[0] > mx)
        } else {
            nf
        };
        let left = if (p[1] - my).abs() > tol {
            Some(p[1] > my)
        } else {
            nl
        };
        let (Some(f), Some(l)) = (front, left) else {
            ok = false;
            break;
        };
        let q = match (f, l) {
            (true, true) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 3,
        };
        if slot[q].is_some() {
            ok = false;
            break;
        }
        slot[q] = Some(j);
    }
    match (ok, slot) {
        (true, [Some(a), Some(b), Some(c), Some(d)]) => Ok([a, b, c, d]),
        _ => {
            let casters: Vec<String> = wheels
                .iter()
                .filter_map(|&j| v.robot.joints.get(j))
                .filter(|j| j.name.to_ascii_lowercase().contains("caster"))
                .map(|j| format!("`{}`", j.name))
                .collect();
            let casters = if casters.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} look like casters: driven wheels with casters make a differential \
                     drive, not the four-wheel skid-steer vehicle skidlab models",
                    casters.join(", ")
                )
            };
            Err(UrdfError::NotSkidSteer {
                path: v.path.to_owned(),
                reason: format!(
                    "the four wheels {} do not make one front-left, front-right, rear-left and \
                     rear-right wheel around their centre (x = {mx:.4}, y = {my:.4} m){casters}",
                    describe(wheels)
                ),
            })
        }
    }
}

/// The rolling collision found on a wheel, in the wheel frame.
struct Rolling {
    radius_m: f64,
    width_m: f64,
    centre: Vec3,
    source: String,
}

/// The largest cylinder along the axle or sphere on it, among the wheel part's shapes.
fn rolling_primitive(
    shapes: &[crate::vehicle::Shape],
    axis: Vec3,
) -> (Option<Rolling>, Option<String>) {
    let mut best: Option<Rolling> = None;
    let mut rejected = None;
    for s in shapes {
        let c = s.pose.xyz_m;
        let along = dot(c, axis);
        let off = norm([0, 1, 2].map(|k| c[k] - along * axis[k]));
        let (r, w, src) = match s.kind {
            ShapeKind::Cylinder { radius_m, length_m } => {
                let z = apply(&s.pose.rotation, [0.0, 0.0, 1.0]);
                if dot(z, axis).abs() <= AXIS_ALIGNMENT_COS {
                    rejected = Some(format!(
                        "collision cylinder of link `{}` lies along {z:?} (wheel frame), not \
                         along the joint axis {axis:?}; URDF cylinders lie along z, so a wheel \
                         spinning about y needs rpy = \"1.5707963267948966 0 0\"",
                        s.link
                    ));
                    continue;
                }
                (radius_m, length_m, "cylinder")
            }
            ShapeKind::Sphere { radius_m } => (radius_m, 2.0 * radius_m, "sphere"),
            _ => continue,
        };
        if off > RADIUS_TOLERANCE_M {
            rejected = Some(format!(
                "collision {src} of link `{}` at {c:?} m is {off} m off the axle",
                s.link
            ));
            continue;
        }
        if best.as_ref().is_none_or(|b| r > b.radius_m || r.is_nan()) {
            best = Some(Rolling {
                radius_m: r,
                width_m: w,
                centre: c,
                source: src.into(),
            });
        }
    }
    (best, rejected)
}

/// Radius and tread centre of a mesh wheel from its vertices (wheel frame).
fn rolling_mesh(vertices: &[[f64; 3]], axis: Vec3, mesh: &str) -> Option<Rolling> {
    let mut r = 0.0f64;
    let tp: Vec<(f64, f64)> = vertices
        .iter()
        .map(|p| {
            let t = dot(*p, axis);
            let perp = norm([0, 1, 2].map(|k| p[k] - t * axis[k]));
            r = r.max(perp);
            (t, perp)
        })
        .collect();
    if r.is_nan() || r <= 0.0 {
        return None;
    }
    // The tread: vertices within 10 % of the largest radius.
    let tread: Vec<[f64; 3]> = tp
        .iter()
        .filter(|(_, perp)| *perp >= 0.9 * r)
        .map(|(t, _)| [*t, 0.0, 0.0])
        .collect();
    let (lo, hi) = bounds(&tread);
    let t_c = 0.5 * (lo[0] + hi[0]);
    Some(Rolling {
        radius_m: r,
        width_m: (hi[0] - lo[0]).max(1e-3),
        centre: axis.map(|a| a * t_c),
        source: format!("mesh bounds ({mesh})"),
    })
}

/// Checks one wheel joint and its link and collects its [`WheelInfo`].
pub(crate) fn wheel_info(
    cx: &mut Context<'_>,
    lumps: &[Option<LinkLump>],
    j: usize,
    wheel_joints: &[usize; 4],
    (base, base_inv): (usize, &Pose),
    id: WheelId,
) -> Result<WheelInfo, UrdfError> {
    let path = cx.path().to_owned();
    let (Some(joint), Some(&(parent, child))) = (cx.joint_at(j).cloned(), cx.tree().ends.get(j))
    else {
        return Err(UrdfError::NotSkidSteer {
            path,
            reason: "internal: wheel joint index out of range".into(),
        });
    };
    let chassis_links = cx.links_of_part(cx.tree().root, wheel_joints);
    if !chassis_links.contains(&parent) {
        return Err(UrdfError::NotSkidSteer {
            path,
            reason: format!(
                "wheel joint `{}` hangs from link `{}`, which is on another wheel",
                joint.name,
                cx.tree().link_name(parent)
            ),
        });
    }
    let link_name = cx.tree().link_name(child).to_owned();
    let frame_in_base = base_inv.compose(&cx.tree().pose_in_root(child));
    let links = cx.links_of_part(child, wheel_joints);
    let part = cx.part(lumps, child, &links, &frame_in_base)?;
    if part.mass_kg <= 0.0 {
        return Err(UrdfError::MissingInertial {
            path,
            link: link_name.clone(),
            what: format!("wheel link `{link_name}`"),
            links: part.links.join(", "),
        });
    }
    crate::derive::check_part_inertia(&path, &format!("wheel link `{link_name}`"), &part)?;
    let geometry_err = |reason: String| UrdfError::WheelGeometry {
        path: path.clone(),
        link: link_name.clone(),
        reason,
    };
    check_finite(
        &joint.axis.xyz.0,
        |k| format!("axis {} of joint `{}`", XYZ[k % 3], joint.name),
        &path,
    )?;
    let a_link = unit_axis(&joint).ok_or_else(|| {
        geometry_err(format!(
            "joint `{}` has a zero axis {:?}",
            joint.name, joint.axis.xyz.0
        ))
    })?;
    let a_base = apply(&frame_in_base.rot, a_link);
    if a_base[1].is_nan() || a_base[1].abs() <= AXIS_ALIGNMENT_COS {
        return Err(UrdfError::NotSkidSteer {
            path,
            reason: format!(
                "axis of wheel joint `{}` in the base frame is {a_base:?}; a skid-steer wheel \
                 spins about the lateral (y) axis",
                joint.name
            ),
        });
    }
    let (axis_sign, misalignment) = axis_sign_and_misalignment(cx, &joint, (j, base), a_base);
    let rolling = rolling_of(cx, &part, child, &a_link, &link_name, &joint.name)?;
    let Rolling {
        radius_m,
        width_m,
        centre,
        source,
    } = rolling;
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return Err(UrdfError::WheelRadius {
            path,
            link: link_name,
            value: radius_m,
        });
    }
    if !(width_m.is_finite() && width_m > 0.0) {
        return Err(geometry_err(format!(
            "collision cylinder length is {width_m} m; it must be finite and > 0"
        )));
    }
    warn_wheel_joint(cx, &joint);
    let centre_in_base = frame_in_base.point(centre);
    let effort = joint.limit.effort;
    Ok(WheelInfo {
        id,
        joint_name: joint.name.clone(),
        link_name,
        origin_in_base_m: frame_in_base.trans,
        axis: a_base,
        axis_sign,
        axle_misalignment_rad: misalignment,
        forward_axis_in_wheel: a_link.map(|v| v * axis_sign),
        radius_m,
        radius_source: source,
        width_m,
        centre_in_base_m: centre_in_base,
        centre_in_wheel_m: centre,
        contact_in_base_m: [
            centre_in_base[0],
            centre_in_base[1],
            centre_in_base[2] - radius_m,
        ],
        mass_kg: part.mass_kg,
        effort_limit_nm: (effort.is_finite() && effort > 0.0).then_some(effort),
        part,
    })
}

/// Warns about a wheel joint that ROS would not spin freely: one with `<mimic>` (driven as a
/// wheel of its own here, not locked) and a revolute one without range (lower = upper).
fn warn_wheel_joint(cx: &mut Context<'_>, joint: &urdf_rs::Joint) {
    let at = cx.pos_of_joint(&joint.name);
    if let Some(m) = &joint.mimic {
        cx.push_warning(
            at,
            format!(
                "wheel joint `{}` carries <mimic joint=\"{}\"> (multiplier {}, offset {}): in ROS \
                 it follows `{}`; skidlab drives it as a wheel of its own, like the other three \
                 (the mimic is ignored, the joint is not locked)",
                joint.name,
                m.joint,
                m.multiplier.unwrap_or(1.0),
                m.offset.unwrap_or(0.0),
                m.joint
            ),
        );
    }
    if let Some(d) = &joint.dynamics
        && (d.damping != 0.0 || d.friction != 0.0)
    {
        cx.push_warning(
            at,
            format!(
                "wheel joint `{}` has <dynamics damping=\"{}\" friction=\"{}\">: ignored, \
                 skidlab's wheels turn without joint damping or friction (Gazebo applies them, \
                 so there a torque loses {} N m s/rad × ω and {} N m to the joint)",
                joint.name, d.damping, d.friction, d.damping, d.friction
            ),
        );
    }
    let l = &joint.limit;
    if !(l.effort.is_finite() && l.effort >= 0.0) {
        cx.push_warning(
            at,
            format!(
                "wheel joint `{}` has <limit effort=\"{}\">, which is no torque limit: \
                 ignored (the torque limit is then the scaled one unless every wheel has an \
                 effort > 0)",
                joint.name, l.effort
            ),
        );
    }
    if joint.joint_type == JointType::Revolute
        && l.lower < l.upper
        && (l.upper - l.lower) < 100.0 * std::f64::consts::TAU
    {
        cx.push_warning(
            at,
            format!(
                "revolute wheel joint `{}` is limited to [{}, {}] rad ({:.2} turns): in ROS it \
                 stops there; skidlab spins it freely as a wheel",
                joint.name,
                l.lower,
                l.upper,
                (l.upper - l.lower) / std::f64::consts::TAU
            ),
        );
    }
    if joint.joint_type == JointType::Revolute && l.lower == l.upper {
        cx.push_warning(
            at,
            format!(
                "revolute wheel joint `{}` has lower = upper = {} rad (no range: in ROS it \
                 cannot turn); skidlab spins it freely as a wheel",
                joint.name, l.lower
            ),
        );
    }
}

/// The sign that makes the axis point along +y in the base frame, and the angle between them
/// (warned above [`MISALIGNMENT_WARN_RAD`]).
fn axis_sign_and_misalignment(
    cx: &mut Context<'_>,
    joint: &urdf_rs::Joint,
    (j, base): (usize, usize),
    a_base: Vec3,
) -> (f64, f64) {
    let axis_sign = if a_base[1] > 0.0 { 1.0 } else { -1.0 };
    let misalignment = a_base[1].abs().min(1.0).acos();
    if misalignment > MISALIGNMENT_WARN_RAD {
        let at = cx.pos_of_joint(&joint.name);
        // Name the joints whose angles are near but not at a multiple of π/2; the wheel
        // joint's own are exact when the cause is up the chain.
        // Only when there is something to warn about.
        let inexact = inexact_angles(cx.tree(), j, base);
        let cause = if inexact.is_empty() {
            format!(
                "origin rpy {:?}, axis {:?}: near-π/2 or near-π angles are not exact",
                joint.origin.rpy.0, joint.axis.xyz.0
            )
        } else {
            format!(
                "near-π/2 or near-π angles that are not exact: {}",
                inexact.join(", ")
            )
        };
        cx.push_warning(
            at,
            format!(
                "axle of wheel joint `{}` is {:.3} mrad off the chassis y axis ({cause}); the \
                 wheel is simulated with it",
                joint.name,
                1e3 * misalignment,
            ),
        );
    }
    (axis_sign, misalignment)
}

/// The joints from link `base` down to wheel joint `j` (itself included) whose origin rpy has
/// an angle within 0.01 rad of a multiple of π/2 but not on it (`rpy="-1.57 0 0"`), as
/// "`name` rpy [..]", base first. Joints above the base link do not turn the axle in the
/// base frame, in which the misalignment is measured.
fn inexact_angles(tree: &Tree<'_>, j: usize, base: usize) -> Vec<String> {
    let near = |a: f64| {
        let q = a / std::f64::consts::FRAC_PI_2;
        let off = (q - q.round()).abs() * std::f64::consts::FRAC_PI_2;
        off > 1e-9 && off < 0.01
    };
    let mut out: Vec<String> = tree
        .joints_to_root(j)
        .take_while(|&k| tree.ends.get(k).is_some_and(|&(_, child)| child != base))
        .filter_map(|k| tree.robot.joints.get(k))
        .filter(|jt| jt.origin.rpy.0.iter().any(|&a| near(a)))
        .map(|jt| format!("`{}` rpy {:?}", jt.name, jt.origin.rpy.0))
        .collect();
    out.reverse();
    out
}

/// The rolling radius, width and centre of one wheel (wheel frame).
fn rolling_of(
    cx: &mut Context<'_>,
    part: &crate::vehicle::RigidPart,
    child: usize,
    axis: &Vec3,
    link_name: &str,
    joint_name: &str,
) -> Result<Rolling, UrdfError> {
    let path = cx.path().to_owned();
    let (prim, rejected) = rolling_primitive(&part.shapes, *axis);
    // Mesh collisions of the wheel link and of the links fixed to it (a tyre on its own
    // link), in the wheel link's frame.
    let tree = cx.tree();
    let wheel_inv = tree.pose_in_root(child).inverse();
    let mut meshes: Vec<(String, [f64; 3], Pose)> = Vec::new();
    for (l, link) in tree.robot.links.iter().enumerate() {
        if !part.links.contains(&link.name) {
            continue;
        }
        let link_in_wheel = wheel_inv.compose(&tree.pose_in_root(l));
        for c in &link.collision {
            if let Geometry::Mesh { filename, scale } = &c.geometry {
                let origin = Pose::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0);
                let entry = (
                    filename.clone(),
                    scale.map(|s| s.0).unwrap_or([1.0; 3]),
                    link_in_wheel.compose(&origin),
                );
                // The wheel link's own meshes first.
                if l == child {
                    meshes.insert(0, entry);
                } else {
                    meshes.push(entry);
                }
            }
        }
    }
    // The first mesh that measures as a rolling surface; else why the first unreadable one
    // could not be read.
    let from_mesh = || -> Result<Option<Rolling>, (String, MeshError)> {
        let mut unreadable = None;
        for (file, scale, pose) in &meshes {
            match cx.meshes().load(file, *scale) {
                Ok(v) => {
                    let v: Vec<[f64; 3]> = v.iter().map(|p| pose.point(*p)).collect();
                    if let Some(r) = rolling_mesh(&v, *axis, file) {
                        return Ok(Some(r));
                    }
                    unreadable.get_or_insert((
                        file.clone(),
                        MeshError {
                            reason: format!(
                                "was read, but its {} vertices have no extent around the wheel \
                                 axle (a degenerate or truncated mesh)",
                                v.len()
                            ),
                            found: true,
                        },
                    ));
                }
                Err(e) => {
                    unreadable.get_or_insert((file.clone(), e));
                }
            }
        }
        unreadable.map_or(Ok(None), Err)
    };
    let measured = match prim {
        Some(p) => Some(p),
        None => match from_mesh() {
            Ok(m) => m,
            Err((mesh, e)) => {
                if cx.override_radius().is_none() {
                    return Err(UrdfError::MeshWheel {
                        path,
                        link: link_name.to_owned(),
                        package_unresolved: !e.found && mesh.starts_with("package://"),
                        mesh,
                        reason: e.reason,
                    });
                }
                None
            }
        },
    };
    let at = cx.pos_of_link(link_name);
    match (cx.override_radius(), measured) {
        (Some(r), Some(m)) => {
            if (m.radius_m - r).abs() > RADIUS_TOLERANCE_M {
                let ratio = (r / m.radius_m).max(m.radius_m / r);
                let far = if ratio > 2.0 {
                    format!(
                        " (a factor of {ratio:.1} apart, more than 2: check the value and its \
                         unit, metres)"
                    )
                } else {
                    String::new()
                };
                cx.push_warning(
                    at,
                    format!(
                        "wheel `{joint_name}`: radius {r} m given, the {} says {} m; using {r} \
                         m{far}",
                        m.source, m.radius_m
                    ),
                );
            }
            Ok(Rolling {
                radius_m: r,
                source: "override".into(),
                ..m
            })
        }
        (Some(r), None) => {
            cx.push_warning(
                at,
                format!(
                    "wheel `{joint_name}`: radius {r} m given; its collision could not be \
                     measured, so its contact is taken below the joint origin (track and \
                     wheelbase from the joint origins)"
                ),
            );
            Ok(Rolling {
                radius_m: r,
                width_m: 2.0 * r,
                centre: [0.0; 3],
                source: "override".into(),
            })
        }
        (None, Some(m)) => Ok(m),
        (None, None) => Err(match rejected {
            Some(reason) => UrdfError::WheelGeometry {
                path,
                link: link_name.to_owned(),
                reason,
            },
            None => UrdfError::MissingCollision {
                path,
                link: link_name.to_owned(),
                hint: "; give the radius with `--wheel-radius R` (scenario key `[vehicle] \
                       wheel_radius_m`)"
                    .into(),
            },
        }),
    }
}
