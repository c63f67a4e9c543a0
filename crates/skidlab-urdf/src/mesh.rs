//! Mesh file names of URDF collisions: `package://PKG/...` through package folders and
//! `ROS_PACKAGE_PATH`, `file://` and relative paths; the vertices through mesh-loader.

use std::path::{Path, PathBuf};

/// Where mesh files are searched.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct MeshResolver {
    /// Folder of the URDF file (relative mesh paths).
    pub urdf_dir: Option<PathBuf>,
    /// Package folders: each is a package itself (its name is the folder's name) or holds
    /// packages (one or two levels down).
    pub package_paths: Vec<PathBuf>,
}

/// The mesh's vertices in its own frame, scaled [m].
pub(crate) type Vertices = Vec<[f64; 3]>;

impl MeshResolver {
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
            let mut tried = Vec::new();
            for dir in &self.package_paths {
                for root in package_roots(dir, pkg) {
                    let p = root.join(rel);
                    if p.is_file() {
                        return Ok(p);
                    }
                    tried.push(p.display().to_string());
                }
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
    pub(crate) fn load(&self, filename: &str, scale: [f64; 3]) -> Result<Vertices, String> {
        let path = self.resolve(filename)?;
        let meta = std::fs::metadata(&path).map_err(|e| format!("cannot be read: {e}"))?;
        if meta.len() > MAX_MESH_BYTES {
            return Err(format!(
                "is {} bytes, above the {MAX_MESH_BYTES} bytes read",
                meta.len()
            ));
        }
        let scene = mesh_loader::Loader::default()
            .load(&path)
            .map_err(|e| format!("could not be read from {}: {e}", path.display()))?;
        let v: Vertices = scene
            .meshes
            .iter()
            .flat_map(|m| m.vertices.iter())
            .map(|p| {
                [
                    f64::from(p[0]) * scale[0],
                    f64::from(p[1]) * scale[1],
                    f64::from(p[2]) * scale[2],
                ]
            })
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .collect();
        if v.is_empty() {
            return Err(format!("at {} has no vertices", path.display()));
        }
        Ok(v)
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
        let r = MeshResolver {
            urdf_dir: None,
            package_paths: vec![dir.join("ws")],
        };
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
}
