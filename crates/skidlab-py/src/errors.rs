//! skidlab's failures as Python exceptions (classes of `skidlab._errors`), and the panic guard
//! of every entry point.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyType;
use skidlab::Failure;

/// An exception of class `class` of `skidlab._errors` with `msg`; `fallback` if that module
/// cannot be imported (the extension used on its own).
fn of_class(py: Python<'_>, class: &str, msg: String, fallback: fn(String) -> PyErr) -> PyErr {
    let ty = py
        .import("skidlab._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
    match ty {
        Ok(ty) => PyErr::from_type(ty, (msg,)),
        Err(_) => fallback(msg),
    }
}

/// `skidlab.InputError`: bad input (scenario, URDF, option values); the message names the
/// file, line and column where skidlab knows them.
pub fn input(py: Python<'_>, msg: impl Into<String>) -> PyErr {
    of_class(py, "InputError", msg.into(), PyValueError::new_err)
}

/// `skidlab.SimulationError`: a failure while running.
pub fn simulation(py: Python<'_>, msg: impl Into<String>) -> PyErr {
    of_class(py, "SimulationError", msg.into(), PyRuntimeError::new_err)
}

/// `skidlab.ControllerError`: a Python controller raised or answered garbage.
pub fn controller(py: Python<'_>, msg: impl Into<String>) -> PyErr {
    of_class(py, "ControllerError", msg.into(), PyRuntimeError::new_err)
}

/// A skidlab [`Failure`] as its Python exception.
pub fn failure(py: Python<'_>, f: Failure) -> PyErr {
    match f {
        Failure::Input(m) => input(py, m),
        Failure::Runtime(m) => simulation(py, m),
    }
}

/// Runs `f`, turning a panic into `skidlab.SimulationError` (no unwinding into Python).
pub fn guard<T>(py: Python<'_>, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(simulation(
                py,
                format!("internal error: skidlab panicked: {what} (please report it)"),
            ))
        }
    }
}
