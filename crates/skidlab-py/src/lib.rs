//! Python bindings of skidlab: the extension module `skidlab._native`, wrapped by the pure
//! Python package in `python/skidlab` (which adds the result object, the Gymnasium environment
//! and the exception classes).
//!
//! - [`run::run`]: one run of a scenario on one plant with a built-in controller or a Python
//!   callable ([`control::PyController`], called once per sample with the same fields as the
//!   external-controller pipe protocol), returning `metrics.json`'s report and the time series
//!   as numpy arrays.
//! - [`sim::Sim`]: a stepping interface (reset, step one control sample with a zero-order hold).
//! - [`dicts::handshake`]: what a controller may know of the run (the pipe's handshake line).
//!
//! Nothing panics across the boundary: every entry point runs under [`errors::guard`], which
//! turns a panic into `skidlab.SimulationError`; skidlab's failures become
//! `skidlab.InputError` (bad input, with the file:line:col message) or
//! `skidlab.SimulationError`.

use pyo3::prelude::*;

pub mod args;
pub mod control;
pub mod data;
pub mod dicts;
pub mod errors;
pub mod observe;
pub mod run;
pub mod sigint;
pub mod sim;

/// The extension module `skidlab._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(dicts::handshake, m)?)?;
    m.add_function(wrap_pyfunction!(data::builtin_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(data::builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(data::cleanup, m)?)?;
    m.add_function(wrap_pyfunction!(sim::torque_pair, m)?)?;
    m.add_class::<sim::Sim>()?;
    m.add("TIMESERIES_COLUMNS", observe::numeric_columns())?;
    m.add("OBS_FIELDS", sim::OBS_FIELDS.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
