//! The repository's scenarios and robots, embedded at build time (`build.rs`) and written out,
//! with the repository's layout (`scenarios/`, `robots/`, so that a scenario's relative robot
//! path resolves), into a private temporary folder: a fresh random name created with mode
//! 0700 (never an existing folder or link), the files created new (`O_EXCL`, so never written
//! through a link). A run's copy ([`Materialized`]) is removed as soon as the scenario is
//! read; the copy behind [`builtin_scenario`]'s path stays until the interpreter exits
//! (`cleanup`, registered with `atexit` by the package).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use pyo3::prelude::*;

use crate::errors;

include!(concat!(env!("OUT_DIR"), "/embedded.rs"));

/// A fresh private folder in the temporary directory: a random name, created (not found)
/// with mode 0700.
fn private_dir() -> Result<PathBuf, String> {
    use std::hash::{BuildHasher, Hasher};
    let base = std::env::temp_dir();
    for attempt in 0u32..64 {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u32(std::process::id());
        h.write_u32(attempt);
        if let Ok(t) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            h.write_u128(t.as_nanos());
        }
        let dir = base.join(format!(
            "skidlab-py-{}-{:016x}",
            env!("CARGO_PKG_VERSION"),
            h.finish()
        ));
        let mut b = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut b, 0o700);
        match b.create(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(format!("cannot create {}: {e}", dir.display())),
        }
    }
    Err(format!(
        "cannot create a private folder in {}",
        base.display()
    ))
}

/// Writes the embedded files into `dir` (a fresh [`private_dir`]): every robot, and the
/// scenarios (only `only`, if given).
fn write_into(dir: &Path, only: Option<&str>) -> Result<(), String> {
    for (rel, text) in FILES {
        // With `only`, the other scenario files are left out (data files are written).
        if let Some(name) = only
            && let Some(stem) = rel
                .strip_prefix("scenarios/")
                .and_then(|s| s.strip_suffix(".toml"))
            && stem != name
        {
            continue;
        }
        let p = dir.join(rel);
        if let Some(parent) = p.parent()
            && !parent.is_dir()
        {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&p)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        f.write_all(text)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    Ok(())
}

/// A built-in scenario written out for one load; the folder goes when this is dropped.
#[derive(Debug)]
pub struct Materialized {
    dir: PathBuf,
    /// The scenario's name (`paper-circle`).
    pub name: String,
    /// The scenario file.
    pub path: PathBuf,
}

impl Materialized {
    /// `p` (a path inside this copy) as `builtin:<relative path>`, for the report; `None` if
    /// it is elsewhere.
    pub fn builtin_name(&self, p: &Path) -> Option<PathBuf> {
        let canon = |q: &Path| q.canonicalize().unwrap_or_else(|_| q.to_path_buf());
        let rel = p
            .strip_prefix(&self.dir)
            .ok()
            .map(Path::to_path_buf)
            .or_else(|| {
                canon(p)
                    .strip_prefix(canon(&self.dir))
                    .ok()
                    .map(Path::to_path_buf)
            })?;
        // `scenarios/../robots/p3at.urdf` as `robots/p3at.urdf`.
        let mut parts: Vec<&std::ffi::OsStr> = Vec::new();
        for c in rel.components() {
            match c {
                std::path::Component::ParentDir => {
                    parts.pop();
                }
                std::path::Component::Normal(n) => parts.push(n),
                _ => {}
            }
        }
        let rel: PathBuf = parts.iter().collect();
        Some(PathBuf::from(format!("builtin:{}", rel.display())))
    }
}

impl Drop for Materialized {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Names of the embedded scenarios (file stems), sorted.
pub fn names() -> Vec<&'static str> {
    FILES
        .iter()
        .filter_map(|(rel, _)| rel.strip_prefix("scenarios/")?.strip_suffix(".toml"))
        .collect()
}

/// Embedded scenario `name` written out for one load (removed when the result is dropped);
/// `None` if there is no such scenario.
pub fn materialize(name: &str) -> Option<Result<Materialized, String>> {
    if !names().contains(&name) {
        return None;
    }
    Some(private_dir().and_then(|dir| {
        let m = Materialized {
            name: name.to_string(),
            path: dir.join("scenarios").join(format!("{name}.toml")),
            dir,
        };
        write_into(&m.dir, Some(name))?;
        Ok(m)
    }))
}

/// The folder behind [`builtin_scenario`]'s paths, and the process that made it (a forked
/// child must not remove its parent's).
static KEPT: Mutex<Option<(PathBuf, u32)>> = Mutex::new(None);

/// `builtin_scenario(name) -> str`: the path of a scenario shipped with the package
/// (`paper-circle`, ...), written with its robots to a private temporary folder on first use
/// and removed when the interpreter exits.
#[pyfunction]
pub fn builtin_scenario(py: Python<'_>, name: &str) -> PyResult<String> {
    if !names().contains(&name) {
        return Err(errors::input(
            py,
            format!(
                "error: no built-in scenario `{name}`: expected one of {}",
                names().join(", ")
            ),
        ));
    }
    let mut kept = KEPT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let pid = std::process::id();
    let dir = match &*kept {
        Some((d, p)) if *p == pid && d.is_dir() => d.clone(),
        _ => {
            let d = private_dir().map_err(|e| errors::simulation(py, format!("error: {e}")))?;
            if let Err(e) = write_into(&d, None) {
                let _ = std::fs::remove_dir_all(&d);
                return Err(errors::simulation(py, format!("error: {e}")));
            }
            *kept = Some((d.clone(), pid));
            d
        }
    };
    Ok(dir
        .join("scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string())
}

/// `cleanup()`: removes the folder of [`builtin_scenario`]'s paths, if this process made it
/// (the package calls it at exit).
#[pyfunction]
pub fn cleanup() {
    let mut kept = KEPT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((d, p)) = kept.take()
        && p == std::process::id()
    {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// `builtin_scenarios() -> list[str]`: the names of the scenarios shipped with the package.
#[pyfunction]
pub fn builtin_scenarios() -> Vec<&'static str> {
    names()
}
