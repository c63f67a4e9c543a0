//! The stepping interface: `Sim(scenario, plant, overrides)`, `reset(seed)`, `step(tau_l,
//! tau_r)`. One step is one control sample: the torques are saturated as the loop does, held
//! over T_s (zero-order hold), and the pose of the next sample is measured through the
//! scenario's sensor (noise, delay). The truth comes back separately, for evaluation only.

use pyo3::exceptions::PyValueError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use skidlab::RunSpec;
use skidlab_control::RefSample;
use skidlab_core::{Plant, PlantKind, PlantTruth, PoseSample, WheelTorques};
use skidlab_sim::PoseSensor;

use crate::{args, dicts, errors};

/// The fields of the array observation (`reset_array`, `step_array`, the Gymnasium
/// environment): the measured pose, then the reference at t_k and its derivatives.
pub const OBS_FIELDS: [&str; 11] = [
    "x_m",
    "y_m",
    "theta_rad",
    "ref_x_m",
    "ref_y_m",
    "ref_d1_x_m_s",
    "ref_d1_y_m_s",
    "ref_d2_x_m_s2",
    "ref_d2_y_m_s2",
    "ref_d3_x_m_s3",
    "ref_d3_y_m_s3",
];

/// What `step_array` returns: the observation, the true error of D [m], terminated,
/// truncated, and why the episode ended.
pub type StepArray = ([f64; 11], f64, bool, bool, Option<String>);

// A `Sim` moves between threads (pyo3's `unsendable` marker panicked on any use from a
// thread but the creator's, probe 2026-12-24 D1): every plant is `Send` (`Plant: Send`) and
// the rest of its state is, as checked here at compile time.
const _: fn() = || {
    fn send<T: Send>() {}
    send::<RunSpec>();
    send::<PoseSensor>();
};

/// A plant of a scenario stepped one control sample at a time. Usable from any thread, one
/// call at a time (a concurrent call gets pyo3's "Already borrowed" RuntimeError).
#[pyclass(module = "skidlab._native")]
pub struct Sim {
    spec: RunSpec,
    kind: PlantKind,
    /// The plant, in a `Mutex` for `Sync` (only reached through `&mut self`).
    plant: Option<std::sync::Mutex<Box<dyn Plant>>>,
    sensor: PoseSensor,
    k: u64,
    n: u64,
    /// Why the episode is over, once it is.
    done: Option<String>,
    last: Option<(PlantTruth, PoseSample, RefSample)>,
    tau: WheelTorques,
    saturated: bool,
    terminated: bool,
}

impl std::fmt::Debug for Sim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim")
            .field("plant", &self.kind)
            .field("k", &self.k)
            .field("done", &self.done)
            .finish()
    }
}

/// t = `t_s` as the CLI prints times in messages (6 significant digits: `3.336`, not the
/// plant's summed `3.3359999999997436`).
fn time(t_s: f64) -> String {
    skidlab_core::num::rounded(t_s, 6)
}

/// Why the episode ended at sample time `t_s` (k T_s), if the truth is not sane.
fn diverged(t: &PlantTruth, t_s: f64, max_speed: f64) -> Option<String> {
    let speed = t.vx_m_s.hypot(t.vy_m_s);
    if !t.is_finite() {
        Some(format!("diverged at t = {} s: non-finite state", time(t_s)))
    } else if speed > max_speed {
        Some(format!(
            "diverged at t = {} s: speed {} m/s above {} m/s",
            time(t_s),
            skidlab_core::num::short(speed),
            skidlab_core::num::short(max_speed)
        ))
    } else {
        None
    }
}

/// A plant's failure: its message with the time to 6 significant digits (the plant's summed
/// time steps, 3.3359999999997436, read `3.336` as the CLI prints times). The plants write
/// huge numbers in scientific form themselves ([`skidlab_core::num::fixed`]).
fn plant_failure(e: &skidlab_core::PlantError) -> String {
    use skidlab_core::PlantError as E;
    match e {
        E::Envelope {
            plant,
            t_s,
            reason,
            state,
        } => format!(
            "plant `{plant}` left its envelope at t = {} s: {reason}; state {state}",
            time(*t_s)
        ),
        E::NonFinite { plant, t_s, state } => format!(
            "plant `{plant}` state became non-finite at t = {} s: {state}",
            time(*t_s)
        ),
        other => other.to_string(),
    }
}

impl Sim {
    fn observe(&mut self, truth: PlantTruth) -> (PoseSample, RefSample) {
        let t = self.k as f64 * self.spec.sim.sample_period_s;
        let pose = self.sensor.sample(&truth, self.k, t);
        let r = self.spec.trajectory.eval(t);
        self.last = Some((truth, pose, r));
        (pose, r)
    }

    fn do_reset(&mut self, py: Python<'_>, seed: Option<u64>) -> PyResult<()> {
        if let Some(s) = seed {
            self.spec.seed = s;
        }
        let plant = self
            .spec
            .make_plant(self.kind)
            .map_err(|f| errors::failure(py, f))?;
        self.sensor = self.spec.make_sensor();
        self.k = 0;
        self.tau = WheelTorques::default();
        self.saturated = false;
        self.terminated = false;
        let truth = plant.truth();
        self.plant = Some(std::sync::Mutex::new(plant));
        self.done = diverged(&truth, 0.0, self.spec.sim.max_speed_m_s);
        self.terminated = self.done.is_some();
        self.observe(truth);
        Ok(())
    }

    fn do_step(&mut self, py: Python<'_>, tau_l: f64, tau_r: f64) -> PyResult<()> {
        if !(tau_l.is_finite() && tau_r.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "torques must be finite, got tau_l = {tau_l}, tau_r = {tau_r}"
            )));
        }
        let Some(plant) = self.plant.as_mut() else {
            return Err(errors::simulation(py, "error: call reset() before step()"));
        };
        if let Some(why) = &self.done {
            return Err(errors::simulation(
                py,
                format!("error: the episode is over ({why}); call reset()"),
            ));
        }
        let raw = WheelTorques::new(tau_l, tau_r);
        let (tau, saturated) = match self.spec.sim.torque_limit_nm {
            Some(l) => raw.saturate(l),
            None => (raw, false),
        };
        self.tau = tau;
        self.saturated = saturated;
        // Never locked (only reached through `&mut self`), so never poisoned.
        let plant = plant
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let ts = self.spec.sim.sample_period_s;
        // Without the interpreter lock: a rapier step lets other Python threads run.
        let res = py.detach(|| plant.advance(&tau, ts));
        let truth = plant.truth();
        self.k += 1;
        let t_k = self.k as f64 * ts;
        self.done = match res {
            Err(e) => Some(plant_failure(&e)),
            Ok(()) => diverged(&truth, t_k, self.spec.sim.max_speed_m_s),
        };
        self.terminated = self.done.is_some();
        if self.done.is_none() && self.k >= self.n {
            self.done = Some(format!(
                "duration {} s reached",
                skidlab_core::num::short(self.spec.sim.duration_s)
            ));
        }
        self.observe(truth);
        Ok(())
    }

    fn pose_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match &self.last {
            Some((_, p, r)) => dicts::obs(py, p, r),
            None => Ok(PyDict::new(py)),
        }
    }

    fn error_m(&self) -> f64 {
        match &self.last {
            Some((t, _, r)) => {
                let z = t.output_point(self.spec.d0_m);
                (z[0] - r.p_m[0]).hypot(z[1] - r.p_m[1])
            }
            None => f64::NAN,
        }
    }

    fn info_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let Some((t, _, r)) = &self.last else {
            return Ok(d);
        };
        let z = t.output_point(self.spec.d0_m);
        d.set_item(intern!(py, "k"), self.k)?;
        // t_k = k T_s, as the observation's and the run's time series' (was the plant's
        // summed time, 3.3359999999997436 for k = 3336, probe D11).
        d.set_item(
            intern!(py, "t_s"),
            self.k as f64 * self.spec.sim.sample_period_s,
        )?;
        d.set_item(intern!(py, "x_m"), t.x_m)?;
        d.set_item(intern!(py, "y_m"), t.y_m)?;
        d.set_item(intern!(py, "theta_rad"), t.theta_rad)?;
        d.set_item(intern!(py, "vx_m_s"), t.vx_m_s)?;
        d.set_item(intern!(py, "vy_m_s"), t.vy_m_s)?;
        d.set_item(intern!(py, "omega_rad_s"), t.omega_rad_s)?;
        d.set_item(intern!(py, "zeta_x_m"), z[0])?;
        d.set_item(intern!(py, "zeta_y_m"), z[1])?;
        d.set_item(intern!(py, "ref_x_m"), r.p_m[0])?;
        d.set_item(intern!(py, "ref_y_m"), r.p_m[1])?;
        d.set_item(intern!(py, "error_m"), self.error_m())?;
        d.set_item(intern!(py, "tau_l_nm"), self.tau.tau_l_nm)?;
        d.set_item(intern!(py, "tau_r_nm"), self.tau.tau_r_nm)?;
        d.set_item(intern!(py, "saturated"), self.saturated)?;
        d.set_item(intern!(py, "terminated"), self.terminated)?;
        d.set_item(
            intern!(py, "truncated"),
            !self.terminated && self.done.is_some(),
        )?;
        d.set_item(intern!(py, "done"), self.done.is_some())?;
        d.set_item(intern!(py, "reason"), self.done.as_deref())?;
        Ok(d)
    }

    fn obs_array(&self) -> [f64; 11] {
        match &self.last {
            Some((_, p, r)) => {
                // The pipe's sample fields without t_s.
                let f = skidlab_exec::sample_fields(p, r);
                std::array::from_fn(|i| f[i + 1])
            }
            None => [f64::NAN; 11],
        }
    }
}

/// A torque argument of `step`: a real number by the rules of a controller's reply (no bool,
/// no complex, no array), else `TypeError` naming it.
fn torque_arg(py: Python<'_>, v: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    crate::control::number(py, v, &format!("`{name}`")).map_err(|e| e.into_pyerr(py))
}

/// `torque_pair(action) -> (tau_l, tau_r)`: the Gymnasium environment's action read as
/// `skidlab.run` reads a controller's reply (a tuple, list or array of exactly two real
/// numbers, whatever the array's shape), else `TypeError`.
#[pyfunction]
pub fn torque_pair(py: Python<'_>, action: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    crate::control::pair(
        py,
        action,
        "an action (tau_l, tau_r) of two real numbers (a tuple, list or array)",
    )
    .map_err(|e| e.into_pyerr(py))
}

#[pymethods]
impl Sim {
    /// `Sim(scenario, plant="planar", **overrides)`: resolves the scenario (a path or a
    /// built-in name) with the keyword overrides of `skidlab.run`; call `reset()` before the
    /// first `step`.
    #[new]
    #[pyo3(signature = (scenario, plant="planar", **overrides))]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        plant: &str,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        errors::guard(py, || {
            let spec = args::load(py, scenario, overrides)?;
            let kind = args::plant(py, plant)?;
            Ok(Self {
                sensor: spec.make_sensor(),
                n: dicts::n_samples(&spec) - 1,
                spec,
                kind,
                plant: None,
                k: 0,
                done: None,
                last: None,
                tau: WheelTorques::default(),
                saturated: false,
                terminated: false,
            })
        })
    }

    /// `reset(seed=None) -> pose`: a fresh plant at the initial pose, the sensor seeded with
    /// `seed` (kept for later resets; default the scenario's), and the pose dict of sample 0.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        errors::guard(py, || {
            let seed = seed.map(|v| crate::args::seed(py, "seed", v)).transpose()?;
            self.do_reset(py, seed)?;
            self.pose_dict(py)
        })
    }

    /// `step(tau_l, tau_r) -> (pose, info)`: holds the torques [N m] (saturated at the
    /// scenario's limit) for one sample period; `pose` is the measured pose and reference of
    /// the next sample (the pipe's sample fields), `info` the truth for evaluation (`x_m`,
    /// `y_m`, `theta_rad`, `vx_m_s`, `vy_m_s`, `omega_rad_s`, `t_s`, `zeta_*`, `error_m`, the
    /// applied torques, `terminated`, `truncated`, `done`, `reason`).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        tau_l: &Bound<'py, PyAny>,
        tau_r: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        errors::guard(py, || {
            let (tau_l, tau_r) = (
                torque_arg(py, tau_l, "tau_l")?,
                torque_arg(py, tau_r, "tau_r")?,
            );
            self.do_step(py, tau_l, tau_r)?;
            Ok((self.pose_dict(py)?, self.info_dict(py)?))
        })
    }

    /// `reset_array(seed=None) -> tuple`: `reset` with the observation as a tuple of the 11
    /// `OBS_FIELDS`.
    #[pyo3(signature = (seed=None))]
    fn reset_array(
        &mut self,
        py: Python<'_>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<[f64; 11]> {
        errors::guard(py, || {
            let seed = seed.map(|v| crate::args::seed(py, "seed", v)).transpose()?;
            self.do_reset(py, seed)?;
            Ok(self.obs_array())
        })
    }

    /// `step_array(tau_l, tau_r) -> (obs, error_m, terminated, truncated, reason)`: `step`
    /// without dicts (for learning loops): the observation as a tuple of `OBS_FIELDS`, the
    /// true tracking error of D [m], and why the episode ended (`None` while it goes on).
    fn step_array(
        &mut self,
        py: Python<'_>,
        tau_l: &Bound<'_, PyAny>,
        tau_r: &Bound<'_, PyAny>,
    ) -> PyResult<StepArray> {
        errors::guard(py, || {
            let (tau_l, tau_r) = (
                torque_arg(py, tau_l, "tau_l")?,
                torque_arg(py, tau_r, "tau_r")?,
            );
            self.do_step(py, tau_l, tau_r)?;
            Ok((
                self.obs_array(),
                self.error_m(),
                self.terminated,
                !self.terminated && self.done.is_some(),
                self.done.clone(),
            ))
        })
    }

    /// The truth of the current sample (the `info` dict of `step`).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.info_dict(py)
    }

    /// The handshake dict of the run (what a controller may know).
    fn handshake<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        dicts::handshake_of(py, &self.spec)
    }

    /// T_s [s].
    #[getter]
    fn sample_period_s(&self) -> f64 {
        self.spec.sim.sample_period_s
    }

    /// The run's duration [s]; an episode has `n_samples` samples, `n_samples - 1` steps.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.spec.sim.duration_s
    }

    /// Samples of a complete episode, floor(duration / T_s) + 1.
    #[getter]
    fn n_samples(&self) -> u64 {
        self.n + 1
    }

    /// The saturation of each side's torque [N m], or `None`.
    #[getter]
    fn torque_limit_nm(&self) -> Option<f64> {
        self.spec.sim.torque_limit_nm
    }

    /// The current sample index k.
    #[getter]
    fn k(&self) -> u64 {
        self.k
    }

    /// The plant's name.
    #[getter]
    fn plant(&self) -> &'static str {
        self.kind.name()
    }

    /// The seed of the sensor's noise stream.
    #[getter]
    fn seed(&self) -> u64 {
        self.spec.seed
    }

    /// Why the episode ended, or `None`.
    #[getter]
    fn done_reason(&self) -> Option<String> {
        self.done.clone()
    }

    /// Refused (pickle, `copy.copy`, `copy.deepcopy`): a `Sim` holds a live plant (a rapier
    /// world, an integrator's state) that cannot be saved or duplicated.
    fn __reduce__(&self) -> PyResult<()> {
        Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "a skidlab.Sim cannot be pickled or copied: it holds a live `{}` plant (its \
             bodies or integrator state are not saved); make a new Sim(...) with the same \
             arguments where you need one (a vector environment pickles the factory, not the \
             environment)",
            self.kind.name()
        )))
    }

    fn __repr__(&self) -> String {
        format!(
            "Sim(scenario={:?}, plant={:?}, k={})",
            self.spec.scenario_path.display().to_string(),
            self.kind.name(),
            self.k
        )
    }
}
