//! The repository's scenarios and robots, embedded at build time (`build.rs`) and written out
//! once per process into a temporary folder with the repository's layout (`scenarios/`,
//! `robots/`), so that a scenario's relative robot path resolves.

use std::path::PathBuf;
use std::sync::OnceLock;

use pyo3::prelude::*;

use crate::errors;

include!(concat!(env!("OUT_DIR"), "/embedded.rs"));

static DIR: OnceLock<Result<PathBuf, String>> = OnceLock::new();

fn write_out() -> Result<PathBuf, String> {
    let dir = std::env::temp_dir().join(format!(
        "skidlab-py-{}-{}",
        env!("CARGO_PKG_VERSION"),
        std::process::id()
    ));
    for (rel, text) in FILES {
        let p = dir.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        std::fs::write(&p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    Ok(dir)
}

/// Names of the embedded scenarios (file stems), sorted.
pub fn names() -> Vec<&'static str> {
    FILES
        .iter()
        .filter_map(|(rel, _)| rel.strip_prefix("scenarios/")?.strip_suffix(".toml"))
        .collect()
}

/// The path of embedded scenario `name`, written out on first use; `None` if there is no
/// such scenario.
pub fn path_of(name: &str) -> Option<Result<PathBuf, String>> {
    if !names().contains(&name) {
        return None;
    }
    Some(
        DIR.get_or_init(write_out)
            .clone()
            .map(|d| d.join("scenarios").join(format!("{name}.toml"))),
    )
}

/// `builtin_scenario(name) -> str`: the path of a scenario shipped with the package
/// (`paper-circle`, ...), written to a temporary folder with its robot on first use.
#[pyfunction]
pub fn builtin_scenario(py: Python<'_>, name: &str) -> PyResult<String> {
    match path_of(name) {
        Some(Ok(p)) => Ok(p.display().to_string()),
        Some(Err(e)) => Err(errors::simulation(py, format!("error: {e}"))),
        None => Err(errors::input(
            py,
            format!(
                "error: no built-in scenario `{name}`: expected one of {}",
                names().join(", ")
            ),
        )),
    }
}

/// `builtin_scenarios() -> list[str]`: the names of the scenarios shipped with the package.
#[pyfunction]
pub fn builtin_scenarios() -> Vec<&'static str> {
    names()
}
