//! The link/joint tree of a URDF robot, by index, with every link's pose at zero joint angles.

use std::collections::{HashMap, VecDeque};

use urdf_rs::Robot;

use crate::UrdfError;
use crate::derive::{RPY, XYZ, check_finite};
use crate::frame::Pose;

/// The link/joint tree of a robot, by index.
pub(crate) struct Tree<'a> {
    pub robot: &'a Robot,
    /// Per link: index of the joint whose child it is.
    pub parent_joint: Vec<Option<usize>>,
    /// Per link: indices of its child joints.
    pub child_joints: Vec<Vec<usize>>,
    /// Per joint: (parent link, child link).
    pub ends: Vec<(usize, usize)>,
    /// Per link: pose in the root frame.
    pub pose_root: Vec<Pose>,
    pub root: usize,
}

/// The joints of a tree, by index: per link its parent joint and child joints, per joint its
/// (parent link, child link).
struct Links {
    parent_joint: Vec<Option<usize>>,
    child_joints: Vec<Vec<usize>>,
    ends: Vec<(usize, usize)>,
}

/// The error of a malformed tree.
fn invalid(path: &str, reason: String) -> UrdfError {
    UrdfError::InvalidTree {
        path: path.to_owned(),
        reason,
    }
}

impl<'a> Tree<'a> {
    /// The tree of `robot`: unique link and joint names, every joint between two existing
    /// links, one parent per link, exactly one root, every link reachable from it.
    pub(crate) fn build(robot: &'a Robot, path: &str) -> Result<Self, UrdfError> {
        if robot.links.is_empty() {
            return Err(UrdfError::Parse {
                path: path.to_owned(),
                message: "the document has no <link> element (is its root element <robot>?)".into(),
            });
        }
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if index.insert(l.name.as_str(), i).is_some() {
                return Err(invalid(path, format!("two links are named `{}`", l.name)));
            }
        }
        let links = connect(robot, path, &index)?;
        let root = find_root(robot, path, &links.parent_joint)?;
        let pose_root = poses_from_root(robot, path, &links, root)?;
        Ok(Self {
            robot,
            parent_joint: links.parent_joint,
            child_joints: links.child_joints,
            ends: links.ends,
            pose_root,
            root,
        })
    }

    /// Joint `j` and the joints above it, up to the root (each the parent joint of the link
    /// the previous one hangs from).
    pub(crate) fn joints_to_root(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        std::iter::successors(Some(j), move |&k| {
            let &(parent, _) = self.ends.get(k)?;
            self.parent_joint.get(parent).copied().flatten()
        })
    }

    pub(crate) fn pose_in_root(&self, link: usize) -> Pose {
        self.pose_root.get(link).copied().unwrap_or(Pose::IDENTITY)
    }

    pub(crate) fn link_name(&self, link: usize) -> &str {
        self.robot
            .links
            .get(link)
            .map(|l| l.name.as_str())
            .unwrap_or("")
    }
}

/// Connects the links by the joints: unique joint names, existing links, no joint from a link
/// to itself, one parent joint per link, finite origins.
fn connect(robot: &Robot, path: &str, index: &HashMap<&str, usize>) -> Result<Links, UrdfError> {
    let bad = |reason: String| invalid(path, reason);
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    let n = robot.links.len();
    let mut parent_joint = vec![None; n];
    let mut child_joints = vec![Vec::new(); n];
    let mut ends = Vec::with_capacity(robot.joints.len());
    for (ji, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), ji).is_some() {
            return Err(bad(format!("two joints are named `{}`", j.name)));
        }
        let p = *index.get(j.parent.link.as_str()).ok_or_else(|| {
            bad(format!(
                "joint `{}` names parent link `{}`, which does not exist",
                j.name, j.parent.link
            ))
        })?;
        let c = *index.get(j.child.link.as_str()).ok_or_else(|| {
            bad(format!(
                "joint `{}` names child link `{}`, which does not exist",
                j.name, j.child.link
            ))
        })?;
        if p == c {
            return Err(bad(format!(
                "joint `{}` connects link `{}` to itself",
                j.name, j.parent.link
            )));
        }
        if let Some(other) = parent_joint[c] {
            let other_name = robot
                .joints
                .get(other)
                .map(|o: &urdf_rs::Joint| o.name.clone())
                .unwrap_or_default();
            return Err(bad(format!(
                "link `{}` is the child of two joints, `{}` and `{}`",
                j.child.link, other_name, j.name
            )));
        }
        check_finite(
            &j.origin.xyz.0,
            |k| format!("origin {} of joint `{}`", XYZ[k % 3], j.name),
            path,
        )?;
        check_finite(
            &j.origin.rpy.0,
            |k| format!("origin {} of joint `{}`", RPY[k % 3], j.name),
            path,
        )?;
        parent_joint[c] = Some(ji);
        child_joints[p].push(ji);
        ends.push((p, c));
    }
    Ok(Links {
        parent_joint,
        child_joints,
        ends,
    })
}

/// The one link without a parent joint.
fn find_root(
    robot: &Robot,
    path: &str,
    parent_joint: &[Option<usize>],
) -> Result<usize, UrdfError> {
    let roots: Vec<usize> = (0..parent_joint.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    match roots.as_slice() {
        [r] => Ok(*r),
        [] => Err(invalid(
            path,
            "every link has a parent joint: the joints form a loop".into(),
        )),
        many => {
            let names: Vec<&str> = many
                .iter()
                .filter_map(|&i| robot.links.get(i).map(|l| l.name.as_str()))
                .collect();
            Err(invalid(
                path,
                format!(
                    "{} links have no parent joint (a URDF has exactly one root): {names:?}",
                    many.len()
                ),
            ))
        }
    }
}

/// Every link's pose in the root frame at zero joint angles, breadth first from the root; an
/// error if a link is not reached.
fn poses_from_root(
    robot: &Robot,
    path: &str,
    links: &Links,
    root: usize,
) -> Result<Vec<Pose>, UrdfError> {
    let n = robot.links.len();
    let mut pose_root = vec![Pose::IDENTITY; n];
    let mut seen = vec![false; n];
    seen[root] = true;
    let mut queue = VecDeque::from([root]);
    while let Some(l) = queue.pop_front() {
        for &ji in &links.child_joints[l] {
            let (Some(j), Some(&(_, c))) = (robot.joints.get(ji), links.ends.get(ji)) else {
                continue;
            };
            if seen[c] {
                continue;
            }
            seen[c] = true;
            pose_root[c] =
                pose_root[l].compose(&Pose::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0));
            queue.push_back(c);
        }
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        let name = robot.links.get(i).map(|l| l.name.as_str()).unwrap_or("");
        return Err(invalid(
            path,
            format!(
                "link `{name}` is not connected to the root link `{}` (the joints form a loop)",
                robot.links.get(root).map(|l| l.name.as_str()).unwrap_or("")
            ),
        ));
    }
    Ok(pose_root)
}
