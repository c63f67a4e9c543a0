//! A Python callable as a skidlab [`Controller`]: called once per sample with the measured
//! pose and the reference at t_k (the pipe protocol's sample fields, [`crate::dicts::obs`]),
//! answering `(tau_l, tau_r)` or a dict `{"tau_l_nm", "tau_r_nm", "trace"?, "k"?}` (the pipe's
//! reply). A Python exception or a bad answer stops the run at that sample: the controller
//! answers NaN torques, reports the diagnostic through [`Controller::failure`] (the loop stops
//! there, as for an external process) and keeps the exception in its [`FailureSlot`].

use std::cell::RefCell;
use std::rc::Rc;

use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use skidlab_control::{RefSample, Trajectory};
use skidlab_core::{ControlTrace, Controller, PoseSample, WheelTorques};

use crate::dicts;

/// Why a Python controller stopped the run.
#[derive(Debug)]
pub struct ControllerFailure {
    /// Sample index.
    pub k: u64,
    /// t_k [s].
    pub t_s: f64,
    /// The diagnostic (`Python controller `f` failed at sample k = 3, t = 0.003 s: ...`).
    pub message: String,
    /// The exception the callable raised, if it raised.
    pub cause: Option<PyErr>,
}

/// Where a [`PyController`] leaves its failure for the caller of the run.
pub type FailureSlot = Rc<RefCell<Option<ControllerFailure>>>;

/// A Python callable run as a controller.
#[derive(Debug)]
pub struct PyController {
    f: Py<PyAny>,
    name: String,
    trajectory: Trajectory,
    d0_m: f64,
    /// Trace channel names: from the callable's `trace` attribute, else from the first
    /// reply's `trace` dict; fixed for the run.
    declared: Option<Vec<String>>,
    channels: Vec<(String, f64)>,
    failure: FailureSlot,
}

/// What went wrong in one call.
enum CallError {
    /// The callable raised.
    Raised(PyErr),
    /// Its answer was not torques.
    BadReply(String),
}

fn number(v: &Bound<'_, PyAny>) -> Option<f64> {
    // Python's bool and numpy's bool_ are not torques (an int subclass would read as 1.0).
    let numpy_bool = v
        .get_type()
        .name()
        .is_ok_and(|n| n.to_cow().is_ok_and(|c| c == "bool_" || c == "bool"));
    if v.is_instance_of::<pyo3::types::PyBool>() || numpy_bool {
        return None;
    }
    v.extract::<f64>().ok()
}

fn shown(v: &Bound<'_, PyAny>) -> String {
    let s = v
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into());
    let mut t: String = s.chars().take(240).collect();
    if t.len() < s.len() {
        t.push('…');
    }
    t
}

impl PyController {
    /// Wraps `f`, named `name` in the outputs, for a run of `trajectory` with offset `d0_m`.
    pub fn new(
        py: Python<'_>,
        f: &Bound<'_, PyAny>,
        name: String,
        trajectory: Trajectory,
        d0_m: f64,
    ) -> PyResult<(Self, FailureSlot)> {
        let declared = match f.getattr_opt(intern!(py, "trace"))? {
            Some(t) if !t.is_none() && !t.is_callable() => {
                // A str is a sequence too: refuse it rather than read one channel per letter.
                let names = if t.is_instance_of::<pyo3::types::PyString>() {
                    None
                } else {
                    t.extract::<Vec<String>>().ok()
                };
                Some(names.ok_or_else(|| {
                    crate::errors::input(
                        py,
                        format!(
                            "error: the controller's `trace` attribute must be a list of channel names (str), not {}",
                            t.repr().map(|r| r.to_string()).unwrap_or_else(|_| "?".into())
                        ),
                    )
                })?)
            }
            _ => None,
        };
        if let Some(why) = declared
            .iter()
            .flatten()
            .find_map(|n| skidlab_core::block::channel_name_problem(n))
        {
            return Err(crate::errors::input(py, format!("error: {why}")));
        }
        let channels = declared
            .iter()
            .flatten()
            .map(|n| (n.clone(), f64::NAN))
            .collect();
        let slot: FailureSlot = Rc::new(RefCell::new(None));
        Ok((
            Self {
                f: f.clone().unbind(),
                name,
                trajectory,
                d0_m,
                declared,
                channels,
                failure: slot.clone(),
            },
            slot,
        ))
    }

    fn torque(d: &Bound<'_, PyDict>, key: &str) -> Result<f64, CallError> {
        match d.get_item(key) {
            Ok(Some(v)) => number(&v).ok_or_else(|| {
                CallError::BadReply(format!("`{key}` is not a number: {}", shown(&v)))
            }),
            _ => Err(CallError::BadReply(format!("missing key `{key}`"))),
        }
    }

    fn read_trace(&mut self, t: &Bound<'_, PyAny>) -> Result<(), CallError> {
        let t = t
            .cast::<PyDict>()
            .map_err(|_| CallError::BadReply(format!("`trace` is not a dict: {}", shown(t))))?;
        if self.declared.is_none() {
            let mut names = Vec::new();
            for k in t.keys() {
                let n: String = k.extract().map_err(|_| {
                    CallError::BadReply(format!("trace channel name {} is not a string", shown(&k)))
                })?;
                if let Some(why) = skidlab_core::block::channel_name_problem(&n) {
                    return Err(CallError::BadReply(why));
                }
                names.push(n);
            }
            self.channels = names.iter().map(|n| (n.clone(), f64::NAN)).collect();
            self.declared = Some(names);
        }
        self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN);
        for (k, v) in t.iter() {
            let n: String = k.extract().map_err(|_| {
                CallError::BadReply(format!("trace channel name {} is not a string", shown(&k)))
            })?;
            let Some(slot) = self.channels.iter_mut().find(|(c, _)| *c == n) else {
                return Err(CallError::BadReply(format!(
                    "trace channel `{n}` was not declared (declared: {})",
                    self.declared.as_deref().unwrap_or_default().join(", ")
                )));
            };
            if !v.is_none() {
                slot.1 = number(&v).ok_or_else(|| {
                    CallError::BadReply(format!(
                        "trace channel `{n}` is not a number: {}",
                        shown(&v)
                    ))
                })?;
            }
        }
        Ok(())
    }

    fn reply(&mut self, out: &Bound<'_, PyAny>, k: u64) -> Result<WheelTorques, CallError> {
        let tau = if let Ok(d) = out.cast::<PyDict>() {
            if let Ok(Some(kv)) = d.get_item("k") {
                match kv.extract::<u64>() {
                    Ok(kk) if kk == k => {}
                    _ => {
                        return Err(CallError::BadReply(format!(
                            "the reply is to sample k = {}, not {k}",
                            shown(&kv)
                        )));
                    }
                }
            }
            let l = Self::torque(d, "tau_l_nm")?;
            let r = Self::torque(d, "tau_r_nm")?;
            match d.get_item("trace") {
                Ok(Some(t)) if !t.is_none() => self.read_trace(&t)?,
                _ => self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN),
            }
            WheelTorques::new(l, r)
        } else {
            let pair = if let Ok(t) = out.cast::<PyTuple>() {
                (t.len() == 2).then(|| (t.get_item(0), t.get_item(1)))
            } else if let Ok(l) = out.cast::<PyList>() {
                (l.len() == 2).then(|| (l.get_item(0), l.get_item(1)))
            } else {
                None
            };
            let paired = pair.is_some();
            let two = match pair {
                Some((Ok(a), Ok(b))) => number(&a).zip(number(&b)),
                _ => None,
            };
            // Any other sequence of two numbers (a numpy array, ...), read item by item so
            // that the same values are refused as in a tuple (bools).
            let two = two.or_else(|| {
                if paired {
                    return None;
                }
                let items: Vec<Bound<'_, PyAny>> = out.try_iter().ok()?.flatten().collect();
                match items.as_slice() {
                    [a, b] => number(a).zip(number(b)),
                    _ => None,
                }
            });
            let Some((l, r)) = two else {
                return Err(CallError::BadReply(format!(
                    "expected (tau_l, tau_r) or a dict with `tau_l_nm`, `tau_r_nm`, got {}",
                    shown(out)
                )));
            };
            self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN);
            WheelTorques::new(l, r)
        };
        for (key, v) in [("tau_l_nm", tau.tau_l_nm), ("tau_r_nm", tau.tau_r_nm)] {
            if !v.is_finite() {
                return Err(CallError::BadReply(format!(
                    "non-finite torque `{key}` = {v}"
                )));
            }
        }
        Ok(tau)
    }

    fn call(
        &mut self,
        py: Python<'_>,
        pose: &PoseSample,
        r: &RefSample,
    ) -> Result<WheelTorques, CallError> {
        let obs = dicts::obs(py, pose, r).map_err(CallError::Raised)?;
        let out = self.f.bind(py).call1((obs,)).map_err(CallError::Raised)?;
        self.reply(&out, pose.k)
    }
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn estimator_name(&self) -> &str {
        "external"
    }

    fn update(&mut self, pose: &PoseSample) -> (WheelTorques, ControlTrace) {
        // The trace of an external controller (as the pipe's): the measured D and the
        // reference; its torques before saturation.
        let r = self.trajectory.eval(pose.t_s);
        let trace = skidlab_exec::external_trace(pose, &r, self.d0_m);
        let nan = WheelTorques::new(f64::NAN, f64::NAN);
        if self.failure.borrow().is_some() {
            return (nan, trace);
        }
        match Python::attach(|py| self.call(py, pose, &r)) {
            Ok(tau) => (
                tau,
                ControlTrace {
                    tau_raw: tau,
                    ..trace
                },
            ),
            Err(e) => {
                let (what, cause) = match e {
                    CallError::Raised(err) => (err.to_string(), Some(err)),
                    CallError::BadReply(m) => (format!("bad reply: {m}"), None),
                };
                self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN);
                *self.failure.borrow_mut() = Some(ControllerFailure {
                    k: pose.k,
                    t_s: pose.t_s,
                    message: format!(
                        "Python controller `{}` failed at sample k = {}, t = {} s: {what}",
                        self.name, pose.k, pose.t_s
                    ),
                    cause,
                });
                (nan, trace)
            }
        }
    }

    fn channels(&self) -> &[(String, f64)] {
        &self.channels
    }

    fn failure(&self) -> Option<String> {
        self.failure.borrow().as_ref().map(|f| f.message.clone())
    }
}
