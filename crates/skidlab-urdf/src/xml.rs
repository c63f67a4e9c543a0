//! The positioned XML pass that runs before urdf-rs: input limits (size, nesting depth), the
//! line and column of every link, joint and `<inertia>`, attribute and child checks that name
//! the element and its position, text that ROS's parser ignores (blanked out, with a warning)
//! and repeated single-valued children (a second shape in `<geometry>`, a second `<limit>`):
//! ROS's urdfdom reads the first and ignores the rest, urdf-rs refuses them, so every one
//! after the first is blanked out, with a warning.
//!
//! urdf-rs reports neither line nor column and parses recursively; this pass uses quick-xml's
//! streaming reader, so a 30 000-deep document is refused here without deep recursion.

use std::collections::HashMap;

use quick_xml::events::{BytesEnd, BytesStart, Event};
use serde::Serialize;

use crate::UrdfError;

/// Largest URDF file read [bytes] (8 MiB; the largest real description seen is under 100 kB).
pub const MAX_FILE_BYTES: u64 = 8 * 1024 * 1024;

/// Deepest element nesting accepted (a URDF needs 5; Gazebo extensions rarely exceed 10).
pub const MAX_DEPTH: usize = 100;

/// A position in the URDF text: 1-based line and column (in characters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Pos {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1, in characters.
    pub column: usize,
}

impl std::fmt::Display for Pos {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// Where the pass found a link, and whether it carries an `<inertial>`.
#[derive(Debug, Clone, Default)]
pub(crate) struct LinkPos {
    pub pos: Option<Pos>,
    pub has_inertial: bool,
    pub inertia: Option<Pos>,
}

/// A `<link>` or `<joint>` under `<robot>`: where it is in the text.
#[derive(Debug, Clone)]
pub(crate) struct TopElement {
    /// `link` or `joint`.
    pub kind: &'static str,
    /// Its `name` attribute.
    pub name: String,
    /// Position of its start tag.
    pub pos: Pos,
    /// Byte range of the whole element (start tag to end tag).
    pub range: (usize, usize),
}

/// What the pass found.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scan {
    /// The text handed to urdf-rs: the input with ignored text and repeated elements blanked
    /// out byte for byte (same length and line structure, so byte offsets stay valid).
    pub cleaned: String,
    pub links: HashMap<String, LinkPos>,
    pub joints: HashMap<String, Pos>,
    /// (position, message) of every ignored piece of text or repeated element, in document
    /// order.
    pub ignored_text: Vec<(Pos, String)>,
    /// Byte range of the `<robot ...>` start tag.
    pub robot_tag: (usize, usize),
    /// Every link and joint under `<robot>`, in document order.
    pub top: Vec<TopElement>,
    /// (position, message) of what the file says about itself outside URDF's elements that
    /// bears on the model: a Gazebo plugin that drives the base as mecanum or omnidirectional.
    pub notes: Vec<(Pos, String)>,
}

/// A `<mu2>` at most this fraction of `<mu>` is a roller's free direction, not tyre tuning.
const ROLLER_MU2_RATIO: f64 = 0.1;

/// Words in a Gazebo `<plugin>`'s `filename` or `name` that say the base is not driven
/// through wheel friction as a skid-steer's is.
const HOLONOMIC_PLUGIN_WORDS: &[&str] = &[
    "mecanum",
    "omni_drive",
    "omnidrive",
    "omnidirectional",
    "omni_wheel",
    "omniwheel",
    "omni_steer",
    "planar_move",
    "force_based_move",
    "holonomic",
];

/// Maps byte offsets to line:column.
struct Lines<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Self { text, starts }
    }

    fn pos(&self, offset: u64) -> Pos {
        let off = usize::try_from(offset)
            .unwrap_or(usize::MAX)
            .min(self.text.len());
        let line = self.starts.partition_point(|&s| s <= off).max(1);
        let start = self.starts.get(line - 1).copied().unwrap_or(0);
        let column = self
            .text
            .get(start..off)
            .map(|s| s.chars().count())
            .unwrap_or(off - start)
            + 1;
        Pos { line, column }
    }
}

/// Elements of the URDF schema (under `<robot>`, outside `<gazebo>` and `<transmission>`);
/// none of them has text content.
const URDF_ELEMENTS: &[&str] = &[
    "robot",
    "link",
    "joint",
    "inertial",
    "visual",
    "collision",
    "geometry",
    "origin",
    "mass",
    "inertia",
    "box",
    "cylinder",
    "sphere",
    "mesh",
    "capsule",
    "material",
    "color",
    "texture",
    "parent",
    "child",
    "axis",
    "limit",
    "dynamics",
    "mimic",
    "calibration",
    "safety_controller",
];

/// Numeric attributes: (element, attribute, number of values).
const NUMERIC: &[(&str, &str, usize)] = &[
    ("origin", "xyz", 3),
    ("origin", "rpy", 3),
    ("axis", "xyz", 3),
    ("mass", "value", 1),
    ("inertia", "ixx", 1),
    ("inertia", "ixy", 1),
    ("inertia", "ixz", 1),
    ("inertia", "iyy", 1),
    ("inertia", "iyz", 1),
    ("inertia", "izz", 1),
    ("box", "size", 3),
    ("cylinder", "radius", 1),
    ("cylinder", "length", 1),
    ("sphere", "radius", 1),
    ("mesh", "scale", 3),
    ("limit", "lower", 1),
    ("limit", "upper", 1),
    ("limit", "effort", 1),
    ("limit", "velocity", 1),
];

/// Required attributes: (element, parent element, attribute).
const REQUIRED: &[(&str, &str, &str)] = &[
    ("link", "robot", "name"),
    ("joint", "robot", "name"),
    ("joint", "robot", "type"),
    ("parent", "joint", "link"),
    ("child", "joint", "link"),
    ("mass", "inertial", "value"),
    ("box", "geometry", "size"),
    ("cylinder", "geometry", "radius"),
    ("cylinder", "geometry", "length"),
    ("sphere", "geometry", "radius"),
    ("mesh", "geometry", "filename"),
    // urdf-rs refuses these without the attribute (ROS's urdfdom too).
    ("inertia", "inertial", "ixx"),
    ("inertia", "inertial", "ixy"),
    ("inertia", "inertial", "ixz"),
    ("inertia", "inertial", "iyy"),
    ("inertia", "inertial", "iyz"),
    ("inertia", "inertial", "izz"),
    ("axis", "joint", "xyz"),
    ("limit", "joint", "velocity"),
    ("mimic", "joint", "joint"),
    ("safety_controller", "joint", "k_velocity"),
    ("capsule", "geometry", "radius"),
    ("capsule", "geometry", "length"),
    ("material", "visual", "name"),
    ("material", "robot", "name"),
    ("color", "material", "rgba"),
    ("texture", "material", "filename"),
];

/// Required children: (element, child); a shape is any of [`SHAPES`].
const REQUIRED_CHILDREN: &[(&str, &str)] = &[
    ("joint", "parent"),
    ("joint", "child"),
    ("inertial", "mass"),
    ("inertial", "inertia"),
    ("visual", "geometry"),
    ("collision", "geometry"),
    ("geometry", "shape"),
];

/// The shapes of `<geometry>`: exactly one is read.
const SHAPES: &[&str] = &["box", "cylinder", "sphere", "mesh", "capsule"];

/// Children of which ROS's urdfdom reads only the first (`FirstChildElement`) and urdf-rs
/// refuses a second (`duplicate field`, or for a second shape `Expected token EndElement`):
/// (parent, child). A shape counts as the child `shape`.
const SINGLE: &[(&str, &str)] = &[
    ("link", "inertial"),
    ("inertial", "origin"),
    ("inertial", "mass"),
    ("inertial", "inertia"),
    ("visual", "origin"),
    ("visual", "geometry"),
    ("visual", "material"),
    ("collision", "origin"),
    ("collision", "geometry"),
    ("geometry", "shape"),
    ("material", "color"),
    ("material", "texture"),
    ("joint", "origin"),
    ("joint", "parent"),
    ("joint", "child"),
    ("joint", "axis"),
    ("joint", "limit"),
    ("joint", "calibration"),
    ("joint", "dynamics"),
    ("joint", "mimic"),
    ("joint", "safety_controller"),
];

/// The key of `child` in the single-valued table under `parent` (`shape` for a shape).
fn child_key<'n>(parent: &str, child: &'n str) -> &'n str {
    if parent == "geometry" && SHAPES.contains(&child) {
        "shape"
    } else {
        child
    }
}

const JOINT_TYPES: &[&str] = &[
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

struct Frame {
    name: String,
    urdf: bool,
    pos: Pos,
    /// Byte offset of its start tag.
    start: usize,
    /// The URDF children read so far: (key, element name, position).
    children: Vec<(String, String, Pos)>,
    /// A repeated single-valued element (or inside one): blanked out whole, not checked.
    dropped: bool,
}

/// The state of the pass: open elements, what has been found, text ranges to blank.
struct Scanner<'a> {
    path: &'a str,
    stack: Vec<Frame>,
    out: Scan,
    blank: Vec<(usize, usize)>,
    current_link: Option<String>,
    /// The link or joint being read: (kind, name).
    current_top: Option<(&'static str, String)>,
    /// The `type` of the joint being read.
    joint_type: Option<String>,
    saw_robot: bool,
    /// The `<gazebo>` element of the robot being read, if one is open.
    gazebo: Option<GazeboText>,
    /// What the robot's `<gazebo>` elements said, in document order.
    gazebo_notes: Vec<(Pos, GazeboNote)>,
}

/// An open `<gazebo>` element under `<robot>`: its depth, `reference` and place, and the
/// friction it gives (`<mu>`/`<mu1>`, `<mu2>`, `<fdir1>`, in the old or the SDF form).
#[derive(Debug)]
struct GazeboText {
    depth: usize,
    reference: String,
    pos: Pos,
    mu: Option<f64>,
    mu2: Option<f64>,
    fdir: Option<String>,
}

/// A note from a `<gazebo>` element.
#[derive(Debug)]
enum GazeboNote {
    /// Friction much lower along one direction: a roller's (probe: the ROSbot's `<mu>1</mu>
    /// <mu2>0</mu2><fdir1>1 -1 0</fdir1>`).
    Friction(String),
    /// A holonomic word in a plugin's parameters (`mecanum_drive_controller.yaml`).
    Holonomic(String),
}

impl GazeboText {
    /// The text of element `element` inside it.
    fn text(&mut self, element: &str, v: &str, notes: &mut Vec<(Pos, GazeboNote)>) {
        match element {
            "mu" | "mu1" => self.mu = v.parse().ok(),
            "mu2" => self.mu2 = v.parse().ok(),
            "fdir1" => self.fdir = Some(v.to_owned()),
            _ => {}
        }
        let lower = v.to_ascii_lowercase();
        if let Some(w) = HOLONOMIC_PLUGIN_WORDS.iter().find(|w| lower.contains(*w)) {
            let shown = if v.chars().count() > 80 {
                format!("{}…", v.chars().take(80).collect::<String>())
            } else {
                v.to_owned()
            };
            notes.push((
                self.pos,
                GazeboNote::Holonomic(format!(
                    "a <gazebo> element names `{shown}` (\"{w}\"): the base is driven as a \
                     mecanum or omnidirectional one; skidlab simulates its wheels as plain \
                     skid-steer wheels (Coulomb friction in every direction), so its results \
                     are those of a skid-steer vehicle of this geometry, not of this robot"
                )),
            ));
        }
    }

    /// The note of the element's friction, when it closes: rollers slide almost freely
    /// (mecanum set-ups write mu2 0); a mu2 of a third of mu is friction tuning of plain tyres
    /// (the Leo rover's 3 and 1).
    fn friction_note(&self) -> Option<(Pos, GazeboNote)> {
        let (m1, m2) = (self.mu?, self.mu2?);
        if m2 > ROLLER_MU2_RATIO * m1 {
            return None;
        }
        let along = self
            .fdir
            .as_deref()
            .map(|f| format!(", fdir1 {f}"))
            .unwrap_or_default();
        Some((
            self.pos,
            GazeboNote::Friction(format!(
                "Gazebo lets link `{}` slide almost freely along one direction (mu {m1}, mu2 \
                 {m2}{along}), as it models the rollers of mecanum or omni wheels; skidlab's \
                 contact is isotropic Coulomb friction with the terrain's μ in every \
                 direction, so here the wheel behaves as a plain wheel, unlike in Gazebo",
                self.reference
            )),
        ))
    }
}

impl Scanner<'_> {
    /// A syntax error at `pos` in `element`.
    fn err(&self, pos: Pos, element: &str, message: String) -> UrdfError {
        UrdfError::Syntax {
            path: self.path.to_owned(),
            line: pos.line,
            column: pos.column,
            element: element.to_owned(),
            message,
        }
    }

    /// An opening (or empty) element at `pos`, whose text spans `range`: depth limit, the
    /// root must be `<robot>`, the checks of a URDF element, repeated single-valued children;
    /// pushed unless it is empty.
    fn open(
        &mut self,
        e: &BytesStart<'_>,
        is_empty: bool,
        pos: Pos,
        range: (usize, usize),
    ) -> Result<(), UrdfError> {
        let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        if self.stack.len() + 1 > MAX_DEPTH {
            return Err(self.err(
                pos,
                &name,
                format!("elements nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        let parent = self.stack.last();
        let parent_name = parent.map(|f| f.name.clone()).unwrap_or_default();
        let urdf = match parent {
            None => true,
            Some(p) => p.urdf && URDF_ELEMENTS.contains(&name.as_str()),
        };
        let mut dropped = parent.is_some_and(|p| p.dropped);
        if parent.is_none() {
            if name != "robot" {
                return Err(self.err(
                    pos,
                    &name,
                    format!("the root element is <{name}>; a URDF's root is <robot>"),
                ));
            }
            if self.saw_robot {
                // ROS's parser reads the first <robot> of the document, and so does urdf-rs.
                dropped = true;
                self.out.ignored_text.push((
                    pos,
                    "a second <robot> element: ignored with all it holds, as ROS reads the \
                     first"
                        .into(),
                ));
                if is_empty {
                    self.blank.push(range);
                }
            } else {
                self.out.robot_tag = range;
            }
            self.saw_robot = true;
        }
        // A plugin inside an ignored element (a second <robot>) says nothing of this robot.
        if name == "plugin" && !dropped {
            let said = ["filename", "name"]
                .iter()
                .filter_map(|k| attr(e, k).ok().flatten())
                .find(|v| {
                    let v = v.to_ascii_lowercase();
                    HOLONOMIC_PLUGIN_WORDS.iter().any(|w| v.contains(w))
                });
            if let Some(v) = said {
                self.out.notes.push((
                    pos,
                    format!(
                        "Gazebo plugin `{v}` drives this base as a mecanum or omnidirectional one; \
                         skidlab simulates its wheels as plain skid-steer wheels (Coulomb \
                         friction in every direction), so its results are those of a skid-steer \
                         vehicle of this geometry, not of this robot"
                    ),
                ));
            }
        }
        if urdf && !dropped {
            let key = child_key(&parent_name, &name).to_owned();
            let first = self.stack.last().and_then(|p| {
                SINGLE
                    .contains(&(p.name.as_str(), key.as_str()))
                    .then(|| p.children.iter().find(|c| c.0 == key))
                    .flatten()
                    .cloned()
            });
            if let Some((_, first_name, first_pos)) = first {
                dropped = true;
                let msg = self.repeated_message(&name, &parent_name, &first_name, first_pos);
                self.out.ignored_text.push((pos, msg));
                if is_empty {
                    self.blank.push(range);
                }
            } else if let Some(msg) = self.unread_axis(e, &name, &parent_name) {
                // ROS reads no <axis> on a fixed or floating joint: one it could not read
                // (no or a malformed `xyz`, as the Pioneer 3-DX's `<axis xzy=...>`) is dropped.
                dropped = true;
                self.out.ignored_text.push((pos, msg));
                if is_empty {
                    self.blank.push(range);
                }
            } else {
                if let Some(p) = self.stack.last_mut() {
                    p.children.push((key, name.clone(), pos));
                }
                check_element(
                    e,
                    &name,
                    &parent_name,
                    pos,
                    &mut self.out,
                    &mut self.current_link,
                )
                .map_err(|m| self.err(pos, &name, self.owned(&name, m)))?;
                if parent_name == "robot" && name == "joint" {
                    self.joint_type = attr(e, "type").ok().flatten();
                }
                if parent_name == "robot" && (name == "link" || name == "joint") {
                    let kind = if name == "link" { "link" } else { "joint" };
                    let n = attr(e, "name").ok().flatten().unwrap_or_default();
                    self.current_top = Some((kind, n.clone()));
                    self.out.top.push(TopElement {
                        kind,
                        name: n,
                        pos,
                        range,
                    });
                }
                if is_empty {
                    self.check_children(&name, &[], pos)?;
                }
            }
        }
        if !is_empty && !dropped && name == "gazebo" && parent_name == "robot" {
            self.gazebo = Some(GazeboText {
                depth: self.stack.len() + 1,
                reference: attr(e, "reference").ok().flatten().unwrap_or_default(),
                pos,
                mu: None,
                mu2: None,
                fdir: None,
            });
        }
        if !is_empty {
            self.stack.push(Frame {
                name,
                urdf,
                pos,
                start: range.0,
                children: Vec::new(),
                dropped,
            });
        } else if name == "link" && parent_name == "robot" {
            self.current_link = None;
        }
        Ok(())
    }

    /// `message` about `<name>`, with the link or joint it belongs to after the element's
    /// name (`<axis> of joint `j` has no ...`).
    fn owned(&self, name: &str, message: String) -> String {
        let tag = format!("<{name}>");
        match &self.current_top {
            Some((kind, n)) if name != *kind && message.starts_with(&tag) => {
                format!("{tag} of {kind} `{n}`{}", &message[tag.len()..])
            }
            _ => message,
        }
    }

    /// The warning for an `<axis>` of a fixed or floating joint whose `xyz` is missing or not
    /// three numbers (ROS never reads it; urdf-rs would refuse it); `None` for any other
    /// element.
    fn unread_axis(&self, e: &BytesStart<'_>, name: &str, parent: &str) -> Option<String> {
        let kind = self.joint_type.as_deref()?;
        if name != "axis" || parent != "joint" || !matches!(kind, "fixed" | "floating") {
            return None;
        }
        let xyz = attr(e, "xyz").ok()?;
        let readable = xyz.as_deref().is_some_and(|v| {
            let parts: Vec<&str> = v.split_whitespace().collect();
            parts.len() == 3 && parts.iter().all(|p| p.parse::<f64>().is_ok())
        });
        if readable {
            return None;
        }
        let joint = self
            .current_top
            .as_ref()
            .map(|t| t.1.as_str())
            .unwrap_or("");
        let what = match xyz {
            Some(v) => format!("xyz=\"{v}\" is not three numbers"),
            None => "no `xyz`".to_owned(),
        };
        Some(format!(
            "<axis> of {kind} joint `{joint}` has {what}: ignored, as ROS reads no axis on a \
             {kind} joint"
        ))
    }

    /// The warning for a repeated `<name>` in `<parent>` whose first is `<first>` at `at`.
    fn repeated_message(&self, name: &str, parent: &str, first: &str, at: Pos) -> String {
        let owner = match &self.current_top {
            Some((kind, n)) if parent != *kind => format!(" of {kind} `{n}`"),
            Some((_, n)) => format!(" `{n}`"),
            None => String::new(),
        };
        if parent == "geometry" {
            format!(
                "<geometry>{owner} has a second shape <{name}>: used the first, <{first}> at \
                 line {at}, as ROS does; <{name}> ignored"
            )
        } else {
            format!(
                "<{parent}>{owner} has a second <{name}>: used the first, at line {at}, as ROS \
                 does; this one ignored"
            )
        }
    }

    /// The children a URDF element must have (urdf-rs and urdfdom refuse it without them).
    fn check_children(
        &self,
        name: &str,
        children: &[(String, String, Pos)],
        pos: Pos,
    ) -> Result<(), UrdfError> {
        for (el, child) in REQUIRED_CHILDREN {
            if *el == name && !children.iter().any(|c| c.0 == *child) {
                let owner = match &self.current_top {
                    Some((kind, n)) if name != *kind => format!(" of {kind} `{n}`"),
                    Some((_, n)) => format!(" `{n}`"),
                    None => String::new(),
                };
                let what = if *child == "shape" {
                    format!("a shape ({})", SHAPES.join(", "))
                } else {
                    format!("a <{child}>")
                };
                return Err(self.err(
                    pos,
                    name,
                    format!("<{name}>{owner} has no {what}; ROS's parser requires it too"),
                ));
            }
        }
        Ok(())
    }

    /// A closing element ending at byte `end`.
    fn close(&mut self, e: &BytesEnd<'_>, end: usize) -> Result<(), UrdfError> {
        let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        let depth = self.stack.len();
        let Some(frame) = self.stack.pop() else {
            return Ok(());
        };
        if self.gazebo.as_ref().is_some_and(|g| g.depth == depth)
            && let Some(g) = self.gazebo.take()
            && let Some(note) = g.friction_note()
        {
            self.gazebo_notes.push(note);
        }
        let parent_dropped = self.stack.last().is_some_and(|p| p.dropped);
        if frame.dropped && !parent_dropped {
            self.blank.push((frame.start, end));
        }
        if frame.urdf && !frame.dropped {
            self.check_children(&frame.name, &frame.children, frame.pos)?;
            if self.stack.len() == 1
                && let Some(t) = self.out.top.last_mut()
                && t.range.0 == frame.start
            {
                t.range.1 = end;
            }
        }
        if name == "link" && self.stack.len() == 1 {
            self.current_link = None;
        }
        if self.stack.len() == 1 {
            self.current_top = None;
        }
        Ok(())
    }
}

/// Runs the pass over `text`; `path` labels errors.
pub(crate) fn scan(text: &str, path: &str) -> Result<Scan, UrdfError> {
    let lines = Lines::new(text);
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let mut sc = Scanner {
        path,
        stack: Vec::new(),
        out: Scan::default(),
        blank: Vec::new(),
        current_link: None,
        current_top: None,
        joint_type: None,
        saw_robot: false,
        gazebo: None,
        gazebo_notes: Vec::new(),
    };
    // Text inside a URDF element, as one run: quick-xml splits `--&gt;` into a text, an entity
    // reference and a text event (byte range in `text`, and the element it is in).
    let mut pending: Option<(u64, u64, String)> = None;
    loop {
        let start = reader.buffer_position();
        let event = match reader.read_event() {
            Ok(e) => e,
            Err(e) => {
                let pos = lines.pos(reader.error_position());
                let element = sc
                    .stack
                    .last()
                    .map(|f| f.name.as_str())
                    .unwrap_or("document");
                return Err(sc.err(pos, element, format!("malformed XML: {e}")));
            }
        };
        let pos = lines.pos(start);
        let range = (offset(start), offset(reader.buffer_position()));
        let is_text = matches!(
            event,
            Event::Text(_) | Event::GeneralRef(_) | Event::CData(_)
        );
        if is_text {
            if let (Event::Text(t), Some(g), Some(top)) = (&event, &mut sc.gazebo, sc.stack.last())
            {
                let v = String::from_utf8_lossy(t);
                g.text(&top.name, v.trim(), &mut sc.gazebo_notes);
            }
            if let Some(top) = sc.stack.last()
                && top.urdf
                && !top.dropped
            {
                let end = reader.buffer_position();
                match &mut pending {
                    Some((_, e, _)) => *e = end,
                    None => pending = Some((start, end, top.name.clone())),
                }
            }
            continue;
        }
        if let Some((b, e, element)) = pending.take() {
            let raw = text.get(offset(b)..offset(e)).unwrap_or_default();
            let (blank, out) = (&mut sc.blank, &mut sc.out);
            ignore_text(raw.as_bytes(), &element, (b, e), &lines, blank, out);
        }
        match event {
            Event::Start(e) => sc.open(&e, false, pos, range)?,
            Event::Empty(e) => sc.open(&e, true, pos, range)?,
            Event::End(e) => sc.close(&e, range.1)?,
            Event::Eof => {
                if let Some(open) = sc.stack.last() {
                    return Err(sc.err(
                        lines.pos(text.len() as u64),
                        &open.name,
                        format!(
                            "the file ends inside <{}> opened at line {} (truncated?)",
                            open.name, open.pos
                        ),
                    ));
                }
                break;
            }
            _ => {}
        }
    }
    if !sc.saw_robot {
        return Err(UrdfError::Parse {
            path: path.to_owned(),
            message: "the document is empty or has no <robot> element".into(),
        });
    }
    let mut out = sc.out;
    out.cleaned = blanked(text, sc.blank);
    // After the plugin names' notes, in document order: the friction notes, and the first
    // holonomic word of a plugin's parameters unless a plugin's name already said one.
    let said_by_name = !out.notes.is_empty();
    let mut said_by_text = false;
    for (pos, note) in sc.gazebo_notes {
        match note {
            GazeboNote::Friction(m) => out.notes.push((pos, m)),
            GazeboNote::Holonomic(m) if !said_by_name && !said_by_text => {
                said_by_text = true;
                out.notes.push((pos, m));
            }
            GazeboNote::Holonomic(_) => {}
        }
    }
    Ok(out)
}

/// A reader offset as a byte index.
fn offset(o: u64) -> usize {
    usize::try_from(o).unwrap_or(usize::MAX)
}

/// `text` with the byte ranges `blank` replaced by spaces byte for byte (newlines kept), so
/// that byte offsets of the original text are valid in the result.
fn blanked(text: &str, blank: Vec<(usize, usize)>) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for (b, e) in blank {
        if let Some(seg) = bytes.get_mut(b..e.min(text.len())) {
            for c in seg.iter_mut().filter(|c| **c != b'\n') {
                *c = b' ';
            }
        }
    }
    // Ranges start and end at markup (`<`, `>`), so no character is cut; lossy anyway.
    String::from_utf8(bytes).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// Records non-blank text inside a URDF element: blanked in the cleaned text, warned.
fn ignore_text(
    t: &[u8],
    element: &str,
    (start, end): (u64, u64),
    lines: &Lines<'_>,
    blank: &mut Vec<(usize, usize)>,
    out: &mut Scan,
) {
    let raw = String::from_utf8_lossy(t);
    if raw.trim().is_empty() {
        return;
    }
    blank.push((
        usize::try_from(start).unwrap_or(0),
        usize::try_from(end).unwrap_or(0),
    ));
    let at = raw.find(|c: char| !c.is_whitespace()).unwrap_or(0);
    out.ignored_text.push((
        lines.pos(start + at as u64),
        format!(
            "text `{}` inside <{element}> ignored (URDF elements carry no text; ROS's parser \
             ignores it too)",
            raw.trim().chars().take(40).collect::<String>()
        ),
    ));
}

fn attr(e: &BytesStart<'_>, key: &str) -> Result<Option<String>, String> {
    match e.try_get_attribute(key) {
        Ok(Some(a)) => a
            .unescape_value()
            .map(|v| Some(v.into_owned()))
            .map_err(|er| format!("attribute `{key}`: {er}")),
        Ok(None) => Ok(None),
        Err(er) => Err(format!("bad attributes: {er}")),
    }
}

/// Checks one URDF element and records links, joints and inertia positions.
fn check_element(
    e: &BytesStart<'_>,
    name: &str,
    parent: &str,
    pos: Pos,
    out: &mut Scan,
    current_link: &mut Option<String>,
) -> Result<(), String> {
    // Every attribute must be well formed.
    for a in e.attributes() {
        a.map_err(|er| format!("bad attribute: {er}"))?;
    }
    for (el, par, key) in REQUIRED {
        if *el == name && *par == parent && attr(e, key)?.is_none() {
            return Err(format!("<{name}> has no `{key}` attribute"));
        }
    }
    for (el, key, n) in NUMERIC {
        if *el != name {
            continue;
        }
        if let Some(v) = attr(e, key)? {
            let parts: Vec<&str> = v.split_whitespace().collect();
            if parts.len() != *n || parts.iter().any(|p| p.parse::<f64>().is_err()) {
                // `${...}` and `$(...)` are xacro: the file was not expanded.
                let hint = if v.contains("${") || v.contains("$(") {
                    " (it is a xacro expression: name the file .xacro, or expand it with xacro)"
                } else {
                    ""
                };
                return Err(format!(
                    "attribute {key}=\"{v}\" must be {n} number{}{hint}",
                    if *n == 1 { "" } else { "s" }
                ));
            }
        }
    }
    match (name, parent) {
        ("link", "robot") => {
            let n = attr(e, "name")?.unwrap_or_default();
            out.links.insert(
                n.clone(),
                LinkPos {
                    pos: Some(pos),
                    ..LinkPos::default()
                },
            );
            *current_link = Some(n);
        }
        ("joint", "robot") => {
            let n = attr(e, "name")?.unwrap_or_default();
            let t = attr(e, "type")?.unwrap_or_default();
            if !JOINT_TYPES.contains(&t.as_str()) {
                return Err(format!(
                    "joint `{n}` has type=\"{t}\"; expected one of {}",
                    JOINT_TYPES.join(", ")
                ));
            }
            out.joints.insert(n, pos);
        }
        ("inertial", "link") => {
            if let Some(l) = current_link.as_ref().and_then(|l| out.links.get_mut(l)) {
                l.has_inertial = true;
            }
        }
        ("inertia", "inertial") => {
            if let Some(l) = current_link.as_ref().and_then(|l| out.links.get_mut(l)) {
                l.inertia = Some(pos);
            }
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_one_based_lines_and_columns() {
        let l = Lines::new("ab\ncdé\nf");
        assert_eq!(l.pos(0), Pos { line: 1, column: 1 });
        assert_eq!(l.pos(3), Pos { line: 2, column: 1 });
        assert_eq!(l.pos(7), Pos { line: 2, column: 4 });
        assert_eq!(l.pos(8), Pos { line: 3, column: 1 });
    }

    #[test]
    fn deep_nesting_is_refused_without_recursion() {
        let n = 30_000;
        let text = format!("<robot>{}{}</robot>", "<a>".repeat(n), "</a>".repeat(n));
        match scan(&text, "deep.urdf") {
            Err(UrdfError::Syntax { message, .. }) => assert!(message.contains("nested")),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn stray_text_is_blanked_with_its_position() {
        let text = "<robot name=\"r\">\n <link name=\"a\"><collision><geometry>0\n<box size=\"1 1 1\"/></geometry></collision></link></robot>";
        let s = scan(text, "t").expect("scan");
        assert_eq!(s.ignored_text.len(), 1);
        assert_eq!(
            s.ignored_text[0].0,
            Pos {
                line: 2,
                column: 38
            }
        );
        assert!(!s.cleaned.contains(">0"));
        assert_eq!(s.links["a"].pos, Some(Pos { line: 2, column: 2 }));
    }

    /// A second root element <robot> is said and left out (urdf-rs and ROS read the first).
    #[test]
    fn a_second_robot_is_left_out() {
        let text = "<robot name=\"a\"><link name=\"x\"/></robot>\n<robot name=\"b\"><link name=\"y\"/></robot>";
        let s = scan(text, "t").expect("scan");
        assert_eq!(s.ignored_text.len(), 1);
        assert_eq!(s.ignored_text[0].0, Pos { line: 2, column: 1 });
        assert!(s.ignored_text[0].1.contains("a second <robot>"));
        assert!(!s.cleaned.contains("\"b\"") && s.cleaned.len() == text.len());
        assert!(!s.links.contains_key("y"), "{:?}", s.links.keys());
        // A holonomic plugin is a note about the robot only in the robot ROS reads.
        let plugin =
            "<gazebo><plugin name=\"m\" filename=\"libgazebo_ros_planar_move.so\"/></gazebo>";
        let second = format!(
            "<robot name=\"a\"><link name=\"x\"/></robot>\n<robot name=\"b\">{plugin}</robot>"
        );
        assert!(scan(&second, "t").expect("scan").notes.is_empty());
        let first = format!("<robot name=\"a\"><link name=\"x\"/>{plugin}</robot>");
        assert_eq!(scan(&first, "t").expect("scan").notes.len(), 1);
    }

    /// Mecanum rollers as Gazebo models them (the ROSbot's wheels: mu 1, mu2 0 along a 45°
    /// fdir1) and a mecanum controller named in a plugin's parameters are noted; isotropic
    /// friction is not.
    #[test]
    fn anisotropic_gazebo_friction_is_noted() {
        let robot = |gz: &str| format!("<robot name=\"r\"><link name=\"w\"/>{gz}</robot>");
        let roller =
            "<gazebo reference=\"w\"><mu1>1.0</mu1><mu2>0.0</mu2><fdir1>1 -1 0</fdir1></gazebo>";
        let s = scan(&robot(roller), "t").expect("scan");
        assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
        assert!(s.notes[0].1.contains(
            "link `w` slide almost freely along one direction (mu 1, mu2 0, fdir1 1 -1 0)"
        ));
        let sdf = "<gazebo reference=\"w\"><collision><surface><friction><ode><mu>0.9</mu><mu2>0.05</mu2></ode></friction></surface></collision></gazebo>";
        assert_eq!(scan(&robot(sdf), "t").expect("scan").notes.len(), 1);
        let same = "<gazebo reference=\"w\"><mu1>0.8</mu1><mu2>0.8</mu2></gazebo>";
        assert!(scan(&robot(same), "t").expect("scan").notes.is_empty());
        // The Leo rover's tyre tuning (mu 3, mu2 1 along fdir1 1 0 0) is no roller.
        let leo = "<gazebo reference=\"w\"><mu1>3</mu1><mu2>1</mu2><fdir1>1 0 0</fdir1></gazebo>";
        assert!(scan(&robot(leo), "t").expect("scan").notes.is_empty());
        let params = "<gazebo><plugin filename=\"libign_ros2_control-system.so\" name=\"c\"><parameters>/x/config/mecanum_drive_controller.yaml</parameters></plugin></gazebo>";
        let s = scan(&robot(params), "t").expect("scan");
        assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
        assert!(s.notes[0].1.contains("mecanum_drive_controller.yaml"));
    }

    /// Text with entity or character references, or CDATA, is one piece of text: blanked
    /// whole and warned about once (a stray `-->` that xacro wrote as `--&gt;` in the AgileX
    /// Tracer reached urdf-rs as `>`: "unknown variant `>`").
    #[test]
    fn stray_text_with_references_is_one_piece() {
        for piece in ["--&gt;", "a &amp; b", "&#62;x", "<![CDATA[y]]>", "&lt;&lt;"] {
            let text = format!(
                "<robot name=\"r\">\n <link name=\"a\"><collision><geometry>{piece}\n<box size=\"1 1 1\"/></geometry></collision></link></robot>"
            );
            let s = scan(&text, "t").expect("scan");
            assert_eq!(s.ignored_text.len(), 1, "{piece}: {:?}", s.ignored_text);
            assert_eq!(
                s.ignored_text[0].0,
                Pos {
                    line: 2,
                    column: 38
                },
                "{piece}"
            );
            assert!(
                s.ignored_text[0].1.contains(&format!("`{piece}`")),
                "{:?}",
                s.ignored_text
            );
            assert!(!s.cleaned.contains(piece), "{piece}: {}", s.cleaned);
            assert_eq!(s.cleaned.len(), text.len());
        }
    }

    /// An `<axis>` ROS never reads (on a fixed or floating joint) may be malformed: dropped
    /// with a warning naming the joint (the Pioneer 3-DX's `<axis xzy="0 0 1"/>` on its fixed
    /// `base_top_joint` was refused). On a movable joint it is an error naming the joint.
    #[test]
    fn an_axis_ros_never_reads_is_dropped() {
        let joint = |kind: &str, axis: &str| {
            format!(
                "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>\n<joint name=\"j\" type=\"{kind}\"><parent link=\"a\"/><child link=\"b\"/>{axis}</joint></robot>"
            )
        };
        for axis in [
            "<axis xzy=\"0 0 1\"/>",
            "<axis xyz=\"0 1\"/>",
            "<axis></axis>",
        ] {
            let text = joint("fixed", axis);
            let s = scan(&text, "t").expect("fixed joint");
            assert_eq!(s.ignored_text.len(), 1, "{axis}");
            let (pos, m) = &s.ignored_text[0];
            assert_eq!(pos.line, 2, "{m}");
            assert!(m.starts_with("<axis> of fixed joint `j` has "), "{m}");
            assert!(!s.cleaned.contains("axis"), "{}", s.cleaned);
        }
        // A readable axis stays, whatever the joint.
        let s = scan(&joint("fixed", "<axis xyz=\"0 0 1\"/>"), "t").expect("fine");
        assert!(s.ignored_text.is_empty() && s.cleaned.contains("<axis"));
        let e = scan(&joint("continuous", "<axis xzy=\"0 1 0\"/>"), "t").expect_err("movable");
        assert!(
            e.to_string()
                .contains("<axis> of joint `j` has no `xyz` attribute"),
            "{e}"
        );
    }

    #[test]
    fn bad_numbers_name_element_and_position() {
        let text = "<robot name=\"r\">\n<link name=\"a\">\n  <inertial><mass value=\"heavy\"/></inertial></link></robot>";
        match scan(text, "t.urdf") {
            Err(e @ UrdfError::Syntax { .. }) => {
                let m = e.to_string();
                assert!(
                    m.contains("t.urdf:3:13") && m.contains("<mass>") && m.contains("heavy"),
                    "{m}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    /// A robot with every single-valued child once (distinct values, so each snippet is
    /// unique in the text).
    const FULL: &str = r#"<robot name="r"><link name="a"><inertial><origin xyz="0 0 1"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial><visual><origin xyz="0 0 2"/><geometry><box size="1 1 2"/></geometry><material name="m"><color rgba="1 1 1 1"/><texture filename="t.png"/></material></visual><collision><origin xyz="0 0 3"/><geometry><box size="1 1 3"/></geometry></collision></link><link name="b"/><joint name="j" type="revolute"><origin xyz="0 0 4"/><parent link="a"/><child link="b"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/><calibration rising="0"/><dynamics damping="0"/><mimic joint="k"/><safety_controller k_velocity="1"/></joint></robot>"#;

    /// (parent, child, snippet in [`FULL`]) of every single-valued child.
    const SINGLE_CASES: &[(&str, &str, &str)] = &[
        ("link", "inertial", "<inertial>"),
        ("inertial", "origin", r#"<origin xyz="0 0 1"/>"#),
        ("inertial", "mass", r#"<mass value="1"/>"#),
        (
            "inertial",
            "inertia",
            r#"<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>"#,
        ),
        ("visual", "origin", r#"<origin xyz="0 0 2"/>"#),
        (
            "visual",
            "geometry",
            r#"<geometry><box size="1 1 2"/></geometry>"#,
        ),
        (
            "visual",
            "material",
            r#"<material name="m"><color rgba="1 1 1 1"/><texture filename="t.png"/></material>"#,
        ),
        ("collision", "origin", r#"<origin xyz="0 0 3"/>"#),
        (
            "collision",
            "geometry",
            r#"<geometry><box size="1 1 3"/></geometry>"#,
        ),
        ("geometry", "box", r#"<box size="1 1 3"/>"#),
        ("material", "color", r#"<color rgba="1 1 1 1"/>"#),
        ("material", "texture", r#"<texture filename="t.png"/>"#),
        ("joint", "origin", r#"<origin xyz="0 0 4"/>"#),
        ("joint", "parent", r#"<parent link="a"/>"#),
        ("joint", "child", r#"<child link="b"/>"#),
        ("joint", "axis", r#"<axis xyz="0 1 0"/>"#),
        (
            "joint",
            "limit",
            r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
        ),
        ("joint", "calibration", r#"<calibration rising="0"/>"#),
        ("joint", "dynamics", r#"<dynamics damping="0"/>"#),
        ("joint", "mimic", r#"<mimic joint="k"/>"#),
        (
            "joint",
            "safety_controller",
            r#"<safety_controller k_velocity="1"/>"#,
        ),
    ];

    #[test]
    fn repeated_single_children_are_refused_by_urdf_rs_and_dropped_here() {
        urdf_rs::read_from_string(FULL).expect("the full robot parses");
        for (parent, child, snippet) in SINGLE_CASES {
            let twice = if *snippet == "<inertial>" {
                let whole = FULL
                    .split_once("<inertial>")
                    .and_then(|(_, r)| r.split_once("</inertial>"))
                    .map(|(inner, _)| format!("<inertial>{inner}</inertial>"))
                    .expect("inertial");
                FULL.replacen(&whole, &format!("{whole}\n{whole}"), 1)
            } else if *parent == "geometry" {
                FULL.replacen(
                    snippet,
                    &format!("{snippet}\n<cylinder radius=\"1\" length=\"1\"/>"),
                    1,
                )
            } else {
                FULL.replacen(snippet, &format!("{snippet}\n{snippet}"), 1)
            };
            assert_ne!(twice, FULL, "{parent}/{child}");
            assert!(
                urdf_rs::read_from_string(&twice).is_err(),
                "urdf-rs accepts a repeated <{child}> in <{parent}>"
            );
            let s = scan(&twice, "dup.urdf").unwrap_or_else(|e| panic!("{parent}/{child}: {e}"));
            assert_eq!(s.cleaned.len(), twice.len());
            urdf_rs::read_from_string(&s.cleaned)
                .unwrap_or_else(|e| panic!("{parent}/{child}: cleaned text refused: {e}"));
            assert_eq!(
                s.ignored_text.len(),
                1,
                "{parent}/{child}: {:?}",
                s.ignored_text
            );
            let (pos, m) = &s.ignored_text[0];
            assert_eq!(pos.line, 2, "{parent}/{child}");
            assert!(
                m.contains(&format!("<{parent}>"))
                    && m.contains("used the first")
                    && m.contains("as ROS does"),
                "{m}"
            );
        }
    }

    #[test]
    fn the_first_of_repeated_children_is_kept() {
        let text = "<robot name=\"r\"><link name=\"a\"><collision><geometry>\n  <cylinder radius=\"0.1\" length=\"0.2\"/>\n  <box size=\"1 2 3\"/></geometry></collision></link>\n<link name=\"b\"/><joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>\n<limit effort=\"5\" velocity=\"1\"/>\n<limit effort=\"7\" velocity=\"2\"/></joint></robot>";
        let s = scan(text, "t.urdf").expect("scan");
        let r = urdf_rs::read_from_string(&s.cleaned).expect("cleaned parses");
        assert!(matches!(
            r.links[0].collision[0].geometry,
            urdf_rs::Geometry::Cylinder { radius, .. } if radius == 0.1
        ));
        assert_eq!(r.joints[0].limit.effort, 5.0);
        let m: Vec<String> = s
            .ignored_text
            .iter()
            .map(|(p, m)| format!("{p} {m}"))
            .collect();
        assert!(
            m[0].starts_with("3:3 <geometry> of link `a` has a second shape <box>"),
            "{m:?}"
        );
        assert!(m[0].contains("<cylinder> at line 2:3"), "{m:?}");
        assert!(
            m[1].starts_with("6:1 <joint> `j` has a second <limit>: used the first, at line 5:1"),
            "{m:?}"
        );
    }

    #[test]
    fn attributes_and_children_urdf_rs_needs_are_checked_with_their_position() {
        for (from, to) in [
            (r#" ixz="0""#, ""),
            (r#" velocity="1""#, ""),
            (r#"<axis xyz="0 1 0"/>"#, "<axis/>"),
            (r#"<mimic joint="k"/>"#, "<mimic/>"),
            (r#" k_velocity="1""#, ""),
            (r#"<material name="m">"#, "<material>"),
            (r#" rgba="1 1 1 1""#, ""),
            (r#" filename="t.png""#, ""),
            (r#"<parent link="a"/>"#, ""),
            (r#"<mass value="1"/>"#, ""),
            (
                r#"<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>"#,
                "",
            ),
            (r#"<box size="1 1 3"/>"#, ""),
            (r#"<geometry><box size="1 1 2"/></geometry>"#, ""),
        ] {
            let text = FULL.replacen(from, to, 1);
            assert_ne!(text, FULL, "{from}");
            assert!(
                urdf_rs::read_from_string(&text).is_err(),
                "urdf-rs accepts it without {from}"
            );
            match scan(&text, "t.urdf") {
                Err(e @ UrdfError::Syntax { .. }) => {
                    let m = e.to_string();
                    assert!(m.starts_with("t.urdf:1:"), "{m}");
                }
                other => panic!("without {from}: {other:?}"),
            }
        }
    }
}
