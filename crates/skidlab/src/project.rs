//! Files of the skidlab project that defaults name (`robots/p3at.urdf`,
//! `scenarios/paper-circle.toml`, `examples/controllers/pd_d.py`): found relative to the
//! working directory when it is a skidlab checkout, else in the checkout this binary was built
//! from, so that a default works from any directory. An error names the flag to pass instead.

use std::path::{Path, PathBuf};

use crate::error::Failure;

/// The checkout this binary was built from (`crates/skidlab/../..`).
pub fn built_from() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The project file `rel` (a path relative to the project's root, as written in a default):
/// `./rel` if it is a file, else `rel` in [`built_from`]. When neither exists the error names
/// `flag`, the places looked in and what to pass.
pub fn project_file(rel: &str, flag: &str) -> Result<PathBuf, Failure> {
    let here = PathBuf::from(rel);
    if here.is_file() {
        return Ok(here);
    }
    let built = built_from().join(rel);
    if built.is_file() {
        // Shorter to read in messages and provenance lines.
        return Ok(std::fs::canonicalize(&built).unwrap_or(built));
    }
    Err(Failure::Input(format!(
        "error: the default of `{flag}` is the project file `{rel}`, found neither in the working directory nor in `{}` (where this skidlab was built); pass `{flag}` with a path",
        built_from().display()
    )))
}
