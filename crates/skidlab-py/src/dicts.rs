//! The dicts a Python controller sees, with the keys, order and units of the external
//! controller protocol (`docs/controller-protocol.md`): the handshake and, once per sample,
//! the measured pose with the reference at t_k.

use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use skidlab::RunSpec;
use skidlab_control::RefSample;
use skidlab_core::PoseSample;

use crate::{args, errors};

/// The sample dict: `{"type": "sample", "k", "t_s", "x_m", "y_m", "theta_rad", "ref": {"p_m",
/// "d1_m_s", "d2_m_s2", "d3_m_s3"}}` (each reference entry `[x, y]`), as the pipe's sample
/// line.
pub fn obs<'py>(py: Python<'py>, pose: &PoseSample, r: &RefSample) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "type"), intern!(py, "sample"))?;
    d.set_item(intern!(py, "k"), pose.k)?;
    d.set_item(intern!(py, "t_s"), pose.t_s)?;
    d.set_item(intern!(py, "x_m"), pose.x_m)?;
    d.set_item(intern!(py, "y_m"), pose.y_m)?;
    d.set_item(intern!(py, "theta_rad"), pose.theta_rad)?;
    let rf = PyDict::new(py);
    rf.set_item(intern!(py, "p_m"), PyList::new(py, r.p_m)?)?;
    rf.set_item(intern!(py, "d1_m_s"), PyList::new(py, r.d1_m_s)?)?;
    rf.set_item(intern!(py, "d2_m_s2"), PyList::new(py, r.d2_m_s2)?)?;
    rf.set_item(intern!(py, "d3_m_s3"), PyList::new(py, r.d3_m_s3)?)?;
    d.set_item(intern!(py, "ref"), rf)?;
    Ok(d)
}

/// Number of samples of a complete run, as the loop counts them.
pub fn n_samples(spec: &RunSpec) -> u64 {
    spec.handshake().n_samples
}

/// The handshake dict of a resolved run: the pipe protocol's handshake line, parsed by
/// Python's `json` (the same keys and the same values, to the bit, as an external controller
/// reads them).
pub fn handshake_of<'py>(py: Python<'py>, spec: &RunSpec) -> PyResult<Bound<'py, PyDict>> {
    let line = spec.handshake().to_json();
    let d = py
        .import(intern!(py, "json"))?
        .call_method1(intern!(py, "loads"), (line,))?;
    Ok(d.cast_into::<PyDict>()?)
}

/// `handshake(scenario, overrides=None) -> dict`: what a controller may know of the run, the
/// same keys and values as the pipe protocol's handshake line (vehicle parameters, d0, the
/// torque limit, the μ belief, the trajectory; never the plant or the true terrain).
#[pyfunction]
#[pyo3(signature = (scenario, overrides=None))]
pub fn handshake<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    errors::guard(py, || {
        let spec = args::load(py, scenario, overrides)?;
        handshake_of(py, &spec)
    })
}
