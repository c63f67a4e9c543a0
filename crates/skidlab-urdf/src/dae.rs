//! The vertices of a COLLADA (`.dae`) mesh as the scene places them: every
//! `<instance_geometry>` (and skinned `<instance_controller>`) of the visual scene, through the
//! transforms of its node and of every node above it, including nodes reached through
//! `<instance_node>` from `<library_nodes>` (as exporters write a part used several times, the
//! Rover Robotics wheels among them), scaled by the `<unit meter>`. mesh-loader, which reads
//! the STL and OBJ files, places each geometry once and ignores `<instance_node>`, so a wheel
//! whose tyre sits in an instanced node came out 26 % too large and 75 % off its axle (probe
//! of 2026-12-24); it is not used for COLLADA.

use std::collections::HashMap;

use nalgebra::{Matrix4, Rotation3, Unit, Vector3};
use quick_xml::events::{BytesStart, Event};

/// Deepest nesting of nodes and instanced nodes followed (a cycle of `<instance_node>`s ends
/// here with an error).
const MAX_NODE_DEPTH: usize = 64;

/// Most vertices placed (a node instanced many times over); 64 MiB of text holds far fewer.
const MAX_PLACED_VERTICES: usize = 20_000_000;

/// One element: its name, the attributes read, its children, and the text of the elements
/// whose text is read (arrays and transforms).
#[derive(Debug, Default)]
struct El {
    name: String,
    id: Option<String>,
    url: Option<String>,
    source: Option<String>,
    semantic: Option<String>,
    stride: Option<String>,
    meter: Option<String>,
    children: Vec<usize>,
    text: String,
}

/// Elements whose text is kept.
const TEXT_OF: [&str; 7] = [
    "float_array",
    "matrix",
    "translate",
    "rotate",
    "scale",
    "skew",
    "lookat",
];

fn attr(e: &BytesStart<'_>, key: &str) -> Option<String> {
    e.try_get_attribute(key)
        .ok()
        .flatten()
        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
}

/// The document as a flat list of elements (index 0 is a root above the document element).
fn parse(text: &str) -> Result<Vec<El>, String> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut els = vec![El::default()];
    let mut stack = vec![0usize];
    loop {
        let event = reader
            .read_event()
            .map_err(|e| format!("malformed XML at byte {}: {e}", reader.error_position()))?;
        match event {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
                let el = El {
                    id: attr(e, "id"),
                    url: attr(e, "url"),
                    source: attr(e, "source"),
                    semantic: attr(e, "semantic"),
                    stride: attr(e, "stride"),
                    meter: attr(e, "meter"),
                    name,
                    ..El::default()
                };
                let k = els.len();
                els.push(el);
                let parent = *stack.last().unwrap_or(&0);
                els[parent].children.push(k);
                if matches!(event, Event::Start(_)) {
                    if stack.len() > 256 {
                        return Err("elements nested deeper than 256 levels".into());
                    }
                    stack.push(k);
                }
            }
            Event::End(_) => {
                stack.pop();
                if stack.is_empty() {
                    return Err("more closing tags than opening ones".into());
                }
            }
            Event::Text(t) => {
                let top = *stack.last().unwrap_or(&0);
                if TEXT_OF.contains(&els[top].name.as_str()) {
                    els[top].text.push_str(&String::from_utf8_lossy(&t));
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(els)
}

fn numbers(text: &str, what: &str) -> Result<Vec<f64>, String> {
    text.split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| format!("`{t}` in a <{what}> is not a number"))
        })
        .collect()
}

/// The document's elements, with look-ups by id.
struct Doc {
    els: Vec<El>,
    by_id: HashMap<String, usize>,
}

impl Doc {
    fn child<'a>(&'a self, k: usize, name: &'a str) -> impl Iterator<Item = usize> + 'a {
        self.els[k]
            .children
            .iter()
            .copied()
            .filter(move |&c| self.els[c].name == name)
    }

    /// The element a `#id` reference names.
    fn target(&self, reference: Option<&String>) -> Option<usize> {
        let r = reference?;
        self.by_id.get(r.strip_prefix('#').unwrap_or(r)).copied()
    }

    /// All elements named `name` below `k`, in document order.
    fn descendants(&self, k: usize, name: &str, out: &mut Vec<usize>) {
        for &c in &self.els[k].children {
            if self.els[c].name == name {
                out.push(c);
            }
            self.descendants(c, name, out);
        }
    }

    /// The POSITION vertices of geometry `g` (its mesh's `<vertices>` input, through the
    /// source's accessor stride).
    fn positions(&self, g: usize) -> Result<Vec<[f64; 3]>, String> {
        let mut out = Vec::new();
        for mesh in self.child(g, "mesh").chain(self.child(g, "convex_mesh")) {
            for v in self.child(mesh, "vertices") {
                for input in self.child(v, "input") {
                    if self.els[input].semantic.as_deref() != Some("POSITION") {
                        continue;
                    }
                    let Some(src) = self.target(self.els[input].source.as_ref()) else {
                        continue;
                    };
                    let Some(arr) = self.child(src, "float_array").next() else {
                        continue;
                    };
                    let values = numbers(&self.els[arr].text, "float_array")?;
                    let stride = self
                        .child(src, "technique_common")
                        .flat_map(|t| self.child(t, "accessor"))
                        .find_map(|a| self.els[a].stride.as_ref()?.parse::<usize>().ok())
                        .unwrap_or(3)
                        .max(3);
                    out.extend(values.chunks_exact(stride).map(|p| [p[0], p[1], p[2]]));
                }
            }
        }
        Ok(out)
    }

    /// The local transform of node `n`: its transform elements multiplied in document order.
    fn local(&self, n: usize) -> Result<Matrix4<f64>, String> {
        let mut m = Matrix4::identity();
        for &c in &self.els[n].children {
            let el = &self.els[c];
            let want = |k: usize| -> Result<Vec<f64>, String> {
                let v = numbers(&el.text, &el.name)?;
                if v.len() == k {
                    Ok(v)
                } else {
                    Err(format!(
                        "a <{}> with {} numbers (expected {k})",
                        el.name,
                        v.len()
                    ))
                }
            };
            let t = match el.name.as_str() {
                "matrix" => Matrix4::from_row_slice(&want(16)?),
                "translate" => {
                    let v = want(3)?;
                    Matrix4::new_translation(&Vector3::new(v[0], v[1], v[2]))
                }
                "rotate" => {
                    let v = want(4)?;
                    let axis = Vector3::new(v[0], v[1], v[2]);
                    if axis.norm() == 0.0 {
                        Matrix4::identity()
                    } else {
                        Rotation3::from_axis_angle(&Unit::new_normalize(axis), v[3].to_radians())
                            .to_homogeneous()
                    }
                }
                "scale" => {
                    let v = want(3)?;
                    Matrix4::new_nonuniform_scaling(&Vector3::new(v[0], v[1], v[2]))
                }
                "skew" | "lookat" => {
                    return Err(format!(
                        "a node's <{}> transform is not read (only matrix, translate, rotate and \
                         scale are)",
                        el.name
                    ));
                }
                _ => continue,
            };
            m *= t;
        }
        Ok(m)
    }

    /// Places the geometry instances of node `n` (world transform `parent` above it) into
    /// `out`.
    fn place(
        &self,
        n: usize,
        parent: &Matrix4<f64>,
        depth: usize,
        out: &mut Vec<[f64; 3]>,
    ) -> Result<(), String> {
        if depth > MAX_NODE_DEPTH {
            return Err(format!(
                "nodes nested (or instanced in a cycle) deeper than {MAX_NODE_DEPTH} levels"
            ));
        }
        let world = parent * self.local(n)?;
        for &c in &self.els[n].children {
            let el = &self.els[c];
            let geometry = match el.name.as_str() {
                "instance_geometry" => self.target(el.url.as_ref()),
                // A skinned mesh: the geometry its skin deforms, at rest.
                "instance_controller" => self
                    .target(el.url.as_ref())
                    .and_then(|ctl| self.child(ctl, "skin").next())
                    .and_then(|skin| self.target(self.els[skin].source.as_ref())),
                "instance_node" => {
                    if let Some(target) = self.target(el.url.as_ref()) {
                        self.place(target, &world, depth + 1, out)?;
                    }
                    None
                }
                "node" => {
                    self.place(c, &world, depth + 1, out)?;
                    None
                }
                _ => None,
            };
            if let Some(g) = geometry {
                for p in self.positions(g)? {
                    let q = world.transform_point(&nalgebra::Point3::new(p[0], p[1], p[2]));
                    out.push([q.x, q.y, q.z]);
                }
                if out.len() > MAX_PLACED_VERTICES {
                    return Err(format!(
                        "more than {MAX_PLACED_VERTICES} vertices once its nodes are placed"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The placed vertices of a COLLADA document, in metres of its `<unit meter>` (the mesh's
/// own units when it gives none). A document without a visual scene gives its geometries
/// where they are defined.
pub(crate) fn vertices(text: &str) -> Result<Vec<[f64; 3]>, String> {
    let els = parse(text)?;
    let mut by_id = HashMap::new();
    for (k, e) in els.iter().enumerate() {
        if let Some(id) = &e.id {
            by_id.entry(id.clone()).or_insert(k);
        }
    }
    let doc = Doc { els, by_id };
    let mut units = Vec::new();
    doc.descendants(0, "unit", &mut units);
    let meter = units
        .first()
        .and_then(|&u| doc.els[u].meter.as_ref()?.trim().parse::<f64>().ok())
        .filter(|m| m.is_finite() && *m > 0.0)
        .unwrap_or(1.0);
    let mut scenes = Vec::new();
    doc.descendants(0, "instance_visual_scene", &mut scenes);
    let scene = scenes
        .first()
        .and_then(|&s| doc.target(doc.els[s].url.as_ref()))
        .or_else(|| {
            let mut all = Vec::new();
            doc.descendants(0, "visual_scene", &mut all);
            all.first().copied()
        });
    let mut out = Vec::new();
    match scene {
        Some(s) => {
            for n in doc.child(s, "node") {
                doc.place(n, &Matrix4::identity(), 0, &mut out)?;
            }
        }
        None => {
            let mut geometries = Vec::new();
            doc.descendants(0, "geometry", &mut geometries);
            for g in geometries {
                out.extend(doc.positions(g)?);
            }
        }
    }
    for p in &mut out {
        for c in p.iter_mut() {
            *c *= meter;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube of side 2 (geometry `g`) placed by a library node `n` with a translation of
    /// (0, 0.3, 0) inside a scene node rotated 90° about x and scaled by the unit 0.5.
    const INSTANCED: &str = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="half" meter="0.5"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="g-pos"><float_array id="g-arr" count="6">-1 -1 -1 1 1 1</float_array>
      <technique_common><accessor source="#g-arr" count="2" stride="3"/></technique_common></source>
    <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
  </mesh></geometry></library_geometries>
  <library_nodes><node id="n"><translate>0 0.3 0</translate><instance_geometry url="#g"/></node></library_nodes>
  <library_visual_scenes><visual_scene id="s">
    <node id="top"><rotate>1 0 0 90</rotate><instance_node url="#n"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"##;

    #[test]
    fn instanced_nodes_are_placed_through_every_transform() {
        let v = vertices(INSTANCED).expect("reads");
        // (x, y + 0.3, z) rotated 90° about x: (x, −z, y + 0.3), then × 0.5.
        let want = [[-0.5, 0.5, -0.35], [0.5, -0.5, 0.65]];
        assert_eq!(v.len(), 2);
        for (got, w) in v.iter().zip(want) {
            for k in 0..3 {
                assert!((got[k] - w[k]).abs() < 1e-12, "{v:?}");
            }
        }
    }

    #[test]
    fn bad_documents_are_errors() {
        let cycle = INSTANCED.replace(
            "<instance_geometry url=\"#g\"/>",
            "<instance_node url=\"#n\"/>",
        );
        assert!(vertices(&cycle).expect_err("cycle").contains("deeper than"));
        let skew = INSTANCED.replace("<rotate>1 0 0 90</rotate>", "<skew>45 0 1 0 1 0 0</skew>");
        assert!(vertices(&skew).expect_err("skew").contains("<skew>"));
        let bad = INSTANCED.replace("0 0.3 0", "0 zero 0");
        assert!(vertices(&bad).expect_err("text").contains("`zero`"));
        assert!(vertices("<COLLADA><asset>").is_ok_and(|v| v.is_empty()));
        assert!(vertices("<a></b>").is_err());
    }
}
