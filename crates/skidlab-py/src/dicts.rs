//! The dicts a Python controller sees, with the keys, order and units of the external
//! controller protocol (`docs/controller-protocol.md`): the handshake and, once per sample,
//! the measured pose with the reference at t_k.

use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use skidlab::RunSpec;
use skidlab_control::{RefSample, Trajectory};
use skidlab_core::{GRAVITY_M_S2, PoseSample};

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

fn trajectory<'py>(py: Python<'py>, t: &Trajectory) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match *t {
        Trajectory::Circle {
            centre_m,
            radius_m,
            omega_rad_s,
            phase_rad,
        } => {
            d.set_item("kind", "circle")?;
            d.set_item("centre_m", centre_m.to_vec())?;
            d.set_item("radius_m", radius_m)?;
            d.set_item("omega_rad_s", omega_rad_s)?;
            d.set_item("phase_rad", phase_rad)?;
        }
        Trajectory::FigureEight {
            centre_m,
            half_width_m,
            omega_rad_s,
        } => {
            d.set_item("kind", "figure-eight")?;
            d.set_item("centre_m", centre_m.to_vec())?;
            d.set_item("half_width_m", half_width_m)?;
            d.set_item("omega_rad_s", omega_rad_s)?;
        }
        Trajectory::LaneChange {
            start_m,
            speed_m_s,
            offset_m,
            t_start_s,
            duration_s,
        } => {
            d.set_item("kind", "lane-change")?;
            d.set_item("start_m", start_m.to_vec())?;
            d.set_item("speed_m_s", speed_m_s)?;
            d.set_item("offset_m", offset_m)?;
            d.set_item("t_start_s", t_start_s)?;
            d.set_item("duration_s", duration_s)?;
        }
    }
    Ok(d)
}

/// Number of samples of a complete run, as the loop counts them.
pub fn n_samples(spec: &RunSpec) -> u64 {
    (spec.sim.duration_s / spec.sim.sample_period_s + 1e-9).floor() as u64 + 1
}

/// The handshake dict of a resolved run: the keys of the pipe protocol's handshake line.
pub fn handshake_of<'py>(py: Python<'py>, spec: &RunSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let name = spec.scenario_name.clone().unwrap_or_else(|| {
        spec.scenario_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    d.set_item("type", "handshake")?;
    d.set_item("protocol", "skidlab-controller")?;
    d.set_item("version", 1)?;
    d.set_item("scenario", name)?;
    d.set_item("sample_period_s", spec.sim.sample_period_s)?;
    d.set_item("duration_s", spec.sim.duration_s)?;
    d.set_item("n_samples", n_samples(spec))?;
    d.set_item("seed", spec.seed)?;
    let p = &spec.vehicle.params;
    let v = PyDict::new(py);
    v.set_item("mass_kg", p.m())?;
    v.set_item("yaw_inertia_kgm2", p.i())?;
    v.set_item("l_front_m", p.l_f())?;
    v.set_item("l_rear_m", p.l_r())?;
    v.set_item("half_track_m", p.c())?;
    v.set_item("wheel_radius_m", p.r())?;
    d.set_item("vehicle", v)?;
    d.set_item("d0_m", spec.d0_m)?;
    d.set_item("torque_limit_nm", spec.sim.torque_limit_nm)?;
    d.set_item("gravity_m_s2", GRAVITY_M_S2)?;
    let tb = PyDict::new(py);
    tb.set_item("mu", spec.nominal.mu)?;
    tb.set_item("f_r", spec.nominal.f_r)?;
    tb.set_item("eps_sgn_m_s", spec.nominal.eps_sgn_m_s)?;
    d.set_item("terrain_belief", tb)?;
    d.set_item("trajectory", trajectory(py, &spec.trajectory)?)?;
    Ok(d)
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
