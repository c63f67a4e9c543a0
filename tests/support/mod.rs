//! Shared helpers of the workspace-level integration tests.

use std::path::PathBuf;

use skidlab::{MatrixOutputs, Overrides, RunReport, RunSpec};

/// A path inside the repository.
pub fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Loads a scenario of `scenarios/` with overrides.
pub fn setup(scenario: &str, ov: &Overrides) -> RunSpec {
    RunSpec::load(&repo(scenario), ov).unwrap_or_else(|e| panic!("{scenario}: {e}"))
}

/// Runs plants × controllers (by name) of a run spec, with no outputs.
pub fn run(spec: &RunSpec, plants: &[&str], controllers: &[&str]) -> RunReport {
    let mut spec = spec.clone();
    spec.plants = plants
        .iter()
        .map(|s| s.parse().expect("plant name"))
        .collect();
    spec.controllers = controllers
        .iter()
        .map(|s| s.parse().expect("controller name"))
        .collect();
    match skidlab::run_matrix(&spec, MatrixOutputs::default()) {
        (report, None) => report,
        (_, Some(e)) => panic!("run: {e}"),
    }
}
