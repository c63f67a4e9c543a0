//! Helpers shared by the integration tests of the `skidlab` binary and library.
// Each test crate uses a part of this module.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root (scenarios, robots and the bad-input corpus are found from it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the `skidlab` binary in the workspace root: exit code (−1 if killed), stdout, stderr.
pub fn skidlab_out(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_skidlab"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// [`skidlab_out`] with stdout and stderr joined.
pub fn skidlab(args: &[&str]) -> (i32, String) {
    let (code, out, err) = skidlab_out(args);
    (code, format!("{out}{err}"))
}
