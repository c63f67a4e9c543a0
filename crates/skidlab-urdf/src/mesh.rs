//! Mesh file names of URDF collisions: `package://PKG/...` through package folders and
//! `ROS_PACKAGE_PATH`, `file://` and relative paths; the vertices through mesh-loader.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use quick_xml::events::Event;

/// Where mesh files are searched.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct MeshResolver {
    /// Folder of the URDF file (relative mesh paths).
    pub urdf_dir: Option<PathBuf>,
    /// Package folders: each is a package itself or holds packages. A package is found by
    /// its folder's name (the folder itself, or one to three levels down), then, as ROS
    /// does, by the `<name>` of a `package.xml` in the folder or a subfolder up to
    /// [`MANIFEST_DEPTH`] levels down.
    pub package_paths: Vec<PathBuf>,
    /// Per package folder: the packages found by their `package.xml`, built on first use.
    manifests: RefCell<HashMap<PathBuf, Vec<(String, PathBuf)>>>,
}

/// How deep below a package folder a `package.xml` is looked for (`ws/src/repo/group/pkg`).
pub(crate) const MANIFEST_DEPTH: usize = 4;

/// At most this many folders are visited below one package folder.
const MAX_FOLDERS: usize = 20_000;

/// Largest `package.xml` read [bytes].
const MAX_MANIFEST_BYTES: u64 = 1024 * 1024;

/// The mesh's vertices in its own frame, scaled [m].
pub(crate) type Vertices = Vec<[f64; 3]>;

impl MeshResolver {
    /// A resolver for meshes relative to `urdf_dir` and in the package folders
    /// `package_paths` (searched in order).
    pub(crate) fn new(urdf_dir: Option<PathBuf>, package_paths: Vec<PathBuf>) -> Self {
        Self {
            urdf_dir,
            package_paths,
            manifests: RefCell::default(),
        }
    }

    /// The folders of package `pkg` found by their `package.xml` under `dir` (sorted, first
    /// found first).
    fn by_manifest(&self, dir: &Path, pkg: &str) -> Vec<PathBuf> {
        let mut cache = self.manifests.borrow_mut();
        let index = cache
            .entry(dir.to_path_buf())
            .or_insert_with(|| manifest_index(dir));
        index
            .iter()
            .filter(|(name, _)| name == pkg)
            .map(|(_, p)| p.clone())
            .collect()
    }

    /// The file a URDF mesh name points at, or why none was found (naming where it looked).
    pub(crate) fn resolve(&self, filename: &str) -> Result<PathBuf, String> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
            if self.package_paths.is_empty() {
                return Err(format!(
                    "cannot be resolved: no package folder is known for `{pkg}` (neither \
                     --package-path nor ROS_PACKAGE_PATH is set)"
                ));
            }
            // The first folder of the package found, for the message when the file is not
            // in it (a mesh left out of a snapshot, a Git LFS blob not fetched).
            let mut package_root: Option<PathBuf> = None;
            for dir in &self.package_paths {
                // Folder names first (the rule before package.xml was read), then manifests.
                let by_name = package_roots(dir, pkg);
                if let Some(p) = by_name.iter().map(|r| r.join(rel)).find(|p| p.is_file()) {
                    return Ok(p);
                }
                let by_manifest: Vec<PathBuf> = self
                    .by_manifest(dir, pkg)
                    .into_iter()
                    .filter(|r| !by_name.contains(r))
                    .collect();
                if let Some(p) = by_manifest
                    .iter()
                    .map(|r| r.join(rel))
                    .find(|p| p.is_file())
                {
                    return Ok(p);
                }
                if package_root.is_none() {
                    package_root = by_name.into_iter().chain(by_manifest).find(|r| r.is_dir());
                }
            }
            if let Some(root) = package_root {
                return Err(format!(
                    "was not found: package `{pkg}` is at {}, but it has no `{rel}`",
                    root.display()
                ));
            }
            return Err(format!(
                "was not found (package `{pkg}` searched in {})",
                self.package_paths
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        let p = match filename.strip_prefix("file://") {
            Some(abs) => PathBuf::from(abs),
            None => {
                let p = PathBuf::from(filename);
                match (&self.urdf_dir, p.is_relative()) {
                    (Some(d), true) => d.join(p),
                    _ => p,
                }
            }
        };
        if p.is_file() {
            Ok(p)
        } else {
            Err(format!("was not found at {}", p.display()))
        }
    }

    /// Loads the vertices of a mesh, scaled.
    pub(crate) fn load(&self, filename: &str, scale: [f64; 3]) -> Result<Vertices, MeshError> {
        let path = self.resolve(filename).map_err(MeshError::not_found)?;
        let found = |reason: String| MeshError {
            reason,
            found: true,
        };
        let meta = std::fs::metadata(&path).map_err(|e| found(format!("cannot be read: {e}")))?;
        if meta.len() > MAX_MESH_BYTES {
            return Err(found(format!(
                "is {} bytes, above the {MAX_MESH_BYTES} bytes read",
                meta.len()
            )));
        }
        let bytes = std::fs::read(&path)
            .map_err(|e| found(format!("cannot be read from {}: {e}", path.display())))?;
        if bytes.starts_with(b"version https://git-lfs.github.com/spec/") {
            return Err(found(format!(
                "at {} is a Git LFS pointer, not the mesh itself: fetch the meshes with `git \
                 lfs pull` in their repository",
                path.display()
            )));
        }
        let is_dae = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("dae"));
        // Unscaled vertices: COLLADA as its scene places it (`dae.rs`), STL and OBJ through
        // mesh-loader.
        let raw: Vec<[f64; 3]> = if is_dae {
            let text = match skidlab_core::io::utf16_with_bom(&bytes) {
                Some(t) => t.map_err(|e| found(format!("at {}: {e}", path.display())))?,
                None => String::from_utf8_lossy(&bytes).into_owned(),
            };
            crate::dae::vertices(text.trim_start_matches('\u{feff}'))
                .map_err(|e| found(format!("could not be read from {}: {e}", path.display())))?
        } else {
            let scene = mesh_loader::Loader::default()
                .load_from_slice(&bytes, &path)
                .map_err(|e| {
                    found(if e.kind() == std::io::ErrorKind::Unsupported {
                        // mesh-loader's own message prints a `{path:?}` placeholder as it is.
                        format!(
                            "at {} is of a type that is not read (STL, COLLADA .dae and OBJ are)",
                            path.display()
                        )
                    } else {
                        format!("could not be read from {}: {e}", path.display())
                    })
                })?;
            scene
                .meshes
                .iter()
                .flat_map(|m| m.vertices.iter())
                .map(|p| p.map(f64::from))
                .collect()
        };
        let v: Vertices = raw
            .into_iter()
            .map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]])
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .collect();
        if v.is_empty() {
            return Err(found(format!("at {} has no vertices", path.display())));
        }
        Ok(v)
    }
}

/// Why a mesh gave no vertices.
#[derive(Debug, Clone)]
pub(crate) struct MeshError {
    /// What happened, naming the file (`was not found at ...`, `could not be read from ...`).
    pub reason: String,
    /// The file was found: it could not be read, or holds no usable vertices.
    pub found: bool,
}

impl MeshError {
    fn not_found(reason: String) -> Self {
        Self {
            reason,
            found: false,
        }
    }
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.reason)
    }
}

/// Largest mesh file read [bytes].
const MAX_MESH_BYTES: u64 = 64 * 1024 * 1024;

/// Folders that may be package `pkg` under a package-path entry `dir`.
fn package_roots(dir: &Path, pkg: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if dir.file_name().is_some_and(|n| n == pkg) {
        out.push(dir.to_path_buf());
    }
    out.push(dir.join(pkg));
    // Workspaces keep packages a level or two down (src/<repo>/<pkg>).
    let mut level = vec![dir.to_path_buf()];
    for _ in 0..2 {
        let mut next = Vec::new();
        for d in &level {
            if let Ok(rd) = std::fs::read_dir(d) {
                let mut subs: Vec<PathBuf> = rd
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.is_dir())
                    .collect();
                subs.sort();
                for s in subs {
                    let cand = s.join(pkg);
                    if cand.is_dir() {
                        out.push(cand);
                    }
                    next.push(s);
                }
            }
        }
        level = next;
    }
    out
}

/// Every package below `dir` (`dir` itself and subfolders up to [`MANIFEST_DEPTH`] levels
/// down) as (`<name>` of its `package.xml`, folder): breadth first, each level sorted, hidden
/// folders and folders marked `COLCON_IGNORE`, `CATKIN_IGNORE` or `AMENT_IGNORE` skipped, no
/// search inside a package (packages do not nest), each folder visited once (symlink loops
/// end), at most [`MAX_FOLDERS`] folders.
fn manifest_index(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    let mut level = vec![dir.to_path_buf()];
    for depth in 0..=MANIFEST_DEPTH {
        let mut next = Vec::new();
        for d in level {
            let Ok(canonical) = std::fs::canonicalize(&d) else {
                continue;
            };
            if seen.len() >= MAX_FOLDERS || !seen.insert(canonical) {
                continue;
            }
            let manifest = d.join("package.xml");
            if manifest.is_file() {
                if let Some(name) = package_name(&manifest) {
                    out.push((name, d));
                }
                continue;
            }
            let ignored = ["COLCON_IGNORE", "CATKIN_IGNORE", "AMENT_IGNORE"]
                .iter()
                .any(|m| d.join(m).exists());
            if ignored || depth == MANIFEST_DEPTH {
                continue;
            }
            let Ok(rd) = std::fs::read_dir(&d) else {
                continue;
            };
            let mut subs: Vec<PathBuf> = rd
                .flatten()
                .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                .map(|e| e.path())
                .filter(|p| p.is_dir())
                .collect();
            subs.sort();
            next.extend(subs);
        }
        level = next;
    }
    out
}

/// The `<name>` of a `package.xml` (the child of its root `<package>`), if it has one.
fn package_name(manifest: &Path) -> Option<String> {
    let meta = std::fs::metadata(manifest).ok()?;
    if meta.len() > MAX_MANIFEST_BYTES {
        return None;
    }
    let text = std::fs::read_to_string(manifest).ok()?;
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut depth = 0usize;
    let mut in_name = false;
    let mut name = String::new();
    loop {
        match reader.read_event().ok()? {
            Event::Start(e) => {
                depth += 1;
                in_name = depth == 2 && e.local_name().as_ref() == b"name";
            }
            Event::End(_) => {
                if in_name {
                    let n = name.trim();
                    return (!n.is_empty()).then(|| n.to_owned());
                }
                depth = depth.saturating_sub(1);
            }
            Event::Text(t) if in_name => name.push_str(&String::from_utf8_lossy(&t)),
            Event::Eof => return None,
            _ => {}
        }
    }
}

/// Where packages are searched for a file in `urdf_dir`: the folders given, then
/// `ROS_PACKAGE_PATH` (if asked), then the workspace around the file ([`workspace_of`]).
pub(crate) fn package_search_paths(
    given: &[PathBuf],
    use_ros_package_path: bool,
    urdf_dir: Option<&Path>,
) -> Vec<PathBuf> {
    let mut dirs = given.to_vec();
    if use_ros_package_path {
        dirs.extend(ros_package_path());
    }
    if let Some(ws) = urdf_dir.and_then(workspace_of)
        && !dirs.contains(&ws)
    {
        dirs.push(ws);
    }
    dirs
}

/// How many folders up from a file its own `package.xml` is looked for (`pkg/urdf/robots/x`).
pub(crate) const OWN_PACKAGE_LEVELS: usize = 4;

/// The workspace around a file in `dir`: the folder that holds the nearest package at or
/// above `dir` (a folder with a `package.xml`, at most [`OWN_PACKAGE_LEVELS`] up), so that the
/// file's own package and its siblings in the same repository are found without flags.
pub(crate) fn workspace_of(dir: &Path) -> Option<PathBuf> {
    // The folder of a bare file name (`robot.urdf`) is the current one.
    let here = Path::new(".");
    let dir = std::fs::canonicalize(if dir.as_os_str().is_empty() {
        here
    } else {
        dir
    })
    .ok()?;
    dir.ancestors()
        .take(OWN_PACKAGE_LEVELS + 1)
        .find(|d| d.join("package.xml").is_file())
        .and_then(Path::parent)
        .map(Path::to_path_buf)
}

/// Every package found by its `package.xml` under the folders, in their order (name, folder).
pub(crate) fn packages_in(dirs: &[PathBuf]) -> Vec<(String, PathBuf)> {
    dirs.iter().flat_map(|d| manifest_index(d)).collect()
}

/// Package folders from `ROS_PACKAGE_PATH` (colon-separated), in order.
pub(crate) fn ros_package_path() -> Vec<PathBuf> {
    std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_urls_resolve_through_package_folders() {
        let dir = std::env::temp_dir().join(format!("skidlab-mesh-{}", std::process::id()));
        let pkg = dir.join("ws").join("src").join("my_robot_description");
        std::fs::create_dir_all(pkg.join("meshes")).expect("mkdir");
        std::fs::write(pkg.join("meshes").join("w.stl"), "solid w\nendsolid w\n").expect("write");
        let r = MeshResolver::new(None, vec![dir.join("ws")]);
        let p = r
            .resolve("package://my_robot_description/meshes/w.stl")
            .expect("found");
        assert!(p.ends_with("meshes/w.stl"));
        let missing = r
            .resolve("package://other_pkg/meshes/w.stl")
            .expect_err("missing");
        assert!(missing.contains("other_pkg"), "{missing}");
        let none = MeshResolver::default()
            .resolve("package://p/m.dae")
            .expect_err("no paths");
        assert!(none.contains("ROS_PACKAGE_PATH"), "{none}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn packages_are_found_by_the_name_in_their_package_xml() {
        let dir = std::env::temp_dir().join(format!("skidlab-manifest-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let manifest = |folder: &Path, name: &str| {
            std::fs::create_dir_all(folder.join("meshes")).expect("mkdir");
            std::fs::write(
                folder.join("package.xml"),
                format!("<?xml version=\"1.0\"?>\n<package format=\"3\">\n  <name> {name} </name>\n  <version>1.0.0</version>\n</package>\n"),
            )
            .expect("write");
        };
        // A clone named after its branch, the package itself given as the folder.
        let clone = dir.join("robotnik_sensors-humble-devel");
        manifest(&clone, "robotnik_sensors");
        std::fs::write(clone.join("meshes/a.stl"), "solid a\nendsolid a\n").expect("write");
        // A workspace four levels deep, a hidden copy and an ignored copy that must not win,
        // a symlink loop that must end.
        let ws = dir.join("ws");
        let deep = ws.join("src/group/repo-main/my_pkg_ros2");
        manifest(&deep, "my_pkg");
        std::fs::write(deep.join("meshes/b.stl"), "solid b\nendsolid b\n").expect("write");
        manifest(&ws.join("src/.hidden/copy"), "my_pkg");
        std::fs::write(ws.join("src/.hidden/copy/meshes/b.stl"), "x").expect("write");
        #[cfg(unix)]
        let _ = std::os::unix::fs::symlink(&ws, ws.join("src/group/loop"));
        let too_deep = dir.join("deep/a/b/c/d/e");
        manifest(&too_deep, "buried");
        std::fs::write(too_deep.join("meshes/c.stl"), "x").expect("write");

        let r = MeshResolver::new(None, vec![clone.clone(), ws.clone(), dir.join("deep")]);
        let p = r
            .resolve("package://robotnik_sensors/meshes/a.stl")
            .expect("clone");
        assert_eq!(p, clone.join("meshes/a.stl"));
        let p = r
            .resolve("package://my_pkg/meshes/b.stl")
            .expect("workspace");
        assert_eq!(p, deep.join("meshes/b.stl"));
        let missing = r
            .resolve("package://buried/meshes/c.stl")
            .expect_err("too deep");
        assert!(
            missing.contains("package `buried` searched in")
                && missing.contains("robotnik_sensors-humble-devel"),
            "{missing}"
        );
        // The package found, the file not: said so, with the package's folder.
        let absent = r
            .resolve("package://robotnik_sensors/meshes/axis_p5514.stl")
            .expect_err("no such file");
        assert!(
            absent.contains("package `robotnik_sensors` is at")
                && absent.contains("but it has no `meshes/axis_p5514.stl`"),
            "{absent}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
