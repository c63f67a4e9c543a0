//! The positioned XML pass that runs before urdf-rs: input limits (size, nesting depth), the
//! line and column of every link, joint and `<inertia>`, attribute checks that name the element
//! and its position, and text that ROS's parser ignores (blanked out, with a warning).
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

/// What the pass found.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scan {
    /// The text handed to urdf-rs: the input with ignored text blanked out (same length and
    /// line structure, so positions stay valid).
    pub cleaned: String,
    pub links: HashMap<String, LinkPos>,
    pub joints: HashMap<String, Pos>,
    /// (position, message) of every ignored piece of text.
    pub ignored_text: Vec<(Pos, String)>,
}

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
];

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
}

/// The state of the pass: open elements, what has been found, text ranges to blank.
struct Scanner<'a> {
    path: &'a str,
    stack: Vec<Frame>,
    out: Scan,
    blank: Vec<(usize, usize)>,
    current_link: Option<String>,
    saw_robot: bool,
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

    /// An opening (or empty) element at `pos`: depth limit, the root must be `<robot>`, the
    /// checks of a URDF element; pushed unless it is empty.
    fn open(&mut self, e: &BytesStart<'_>, is_empty: bool, pos: Pos) -> Result<(), UrdfError> {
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
        if parent.is_none() {
            if name != "robot" {
                return Err(self.err(
                    pos,
                    &name,
                    format!("the root element is <{name}>; a URDF's root is <robot>"),
                ));
            }
            self.saw_robot = true;
        }
        if urdf {
            check_element(
                e,
                &name,
                &parent_name,
                pos,
                &mut self.out,
                &mut self.current_link,
            )
            .map_err(|m| self.err(pos, &name, m))?;
        }
        if !is_empty {
            self.stack.push(Frame { name, urdf, pos });
        } else if name == "link" && parent_name == "robot" {
            self.current_link = None;
        }
        Ok(())
    }

    /// A closing element.
    fn close(&mut self, e: &BytesEnd<'_>) {
        let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        self.stack.pop();
        if name == "link" && self.stack.len() == 1 {
            self.current_link = None;
        }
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
        saw_robot: false,
    };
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
        match event {
            Event::Start(e) => sc.open(&e, false, pos)?,
            Event::Empty(e) => sc.open(&e, true, pos)?,
            Event::End(e) => sc.close(&e),
            Event::Text(t) => {
                if let Some(top) = sc.stack.last()
                    && top.urdf
                {
                    let end = reader.buffer_position();
                    let (blank, out) = (&mut sc.blank, &mut sc.out);
                    ignore_text(&t, &top.name, (start, end), &lines, blank, out);
                }
            }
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
    Ok(out)
}

/// `text` with the byte ranges `blank` replaced by spaces (newlines kept).
fn blanked(text: &str, blank: Vec<(usize, usize)>) -> String {
    let mut cleaned = text.to_owned();
    for (b, e) in blank.into_iter().rev() {
        if let Some(seg) = text.get(b..e) {
            let spaces: String = seg
                .chars()
                .map(|c| if c == '\n' { '\n' } else { ' ' })
                .collect();
            // Replacing characters by single-byte spaces may shorten the text; positions of
            // later elements are taken from the original text, so that does not matter.
            cleaned.replace_range(b..e, &spaces);
        }
    }
    cleaned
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
                return Err(format!(
                    "attribute {key}=\"{v}\" must be {n} number{}",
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
}
