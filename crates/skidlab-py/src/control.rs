//! A Python callable as a skidlab [`Controller`]: called once per sample with the measured
//! pose and the reference at t_k (the pipe protocol's sample fields, [`crate::dicts::obs`]),
//! answering `(tau_l, tau_r)` or a dict `{"tau_l_nm", "tau_r_nm", "trace"?, "k"?}` (the pipe's
//! reply). A Python exception or a bad answer stops the run at that sample: the controller
//! answers NaN torques, reports the diagnostic through [`Controller::failure`] (the loop stops
//! there, as for an external process) and keeps the exception in its [`FailureSlot`].

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyTypeError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{
    PyBool, PyByteArray, PyBytes, PyComplex, PyDict, PyFloat, PyFrozenSet, PyInt, PyList, PySet,
    PyString, PyTuple,
};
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

/// Where a [`PyController`] leaves its failure for the caller of the run (`Arc<Mutex>`: the
/// run goes on in a thread without the interpreter lock, the controller being `Send`).
pub type FailureSlot = Arc<Mutex<Option<ControllerFailure>>>;

/// The failure in `slot` (a lock never held across a panic that matters: poisoned is fine).
pub fn failure_of(slot: &FailureSlot) -> MutexGuard<'_, Option<ControllerFailure>> {
    slot.lock().unwrap_or_else(PoisonError::into_inner)
}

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
    /// Position of each channel in `channels` by name (a reply's trace is matched
    /// positionally first, then through this: linear in the number of channels).
    index: HashMap<String, usize>,
    failure: FailureSlot,
}

/// What went wrong in one call.
#[derive(Debug)]
pub enum CallError {
    /// The callable raised, or reading its reply raised something that is not an
    /// `Exception` (KeyboardInterrupt, SystemExit): it propagates as itself.
    Raised(PyErr),
    /// Its answer was not torques.
    BadReply(String),
    /// Reading its answer raised (a `__float__`, an `__iter__`): the message names the
    /// exception, which is kept as the cause.
    BadReplyCaused(String, PyErr),
}

impl CallError {
    /// The error as a Python exception for a direct call (`Sim.step`, the environment's
    /// action): a bad value is a `TypeError` (chained to what its conversion raised).
    pub fn into_pyerr(self, py: Python<'_>) -> PyErr {
        match self {
            CallError::Raised(e) => e,
            CallError::BadReply(m) => PyTypeError::new_err(m),
            CallError::BadReplyCaused(m, cause) => {
                let e = PyTypeError::new_err(m);
                e.set_cause(py, Some(cause));
                e
            }
        }
    }
}

/// `e`, raised while reading `what` of a reply: an `Exception` is a bad reply with `e` as its
/// cause, anything else (KeyboardInterrupt, SystemExit) propagates as itself.
fn raised_reading(py: Python<'_>, e: PyErr, what: impl FnOnce() -> String) -> CallError {
    if e.is_instance_of::<PyException>(py) {
        CallError::BadReplyCaused(format!("{} raised {e}", what()), e)
    } else {
        CallError::Raised(e)
    }
}

/// A torque (or trace value) `v`, called `name` in messages: a real number. Refused: bools
/// (an int subclass would read as 1.0), Python and numpy complex numbers (numpy's `__float__`
/// drops the imaginary part with only a warning), numpy bool scalars and arrays of any shape
/// (even of one element). An exception raised by the value's own `__float__` is kept.
pub fn number(py: Python<'_>, v: &Bound<'_, PyAny>, name: &str) -> Result<f64, CallError> {
    let not = |why: &str| CallError::BadReply(format!("{name} is {why}: {}", shown(v)));
    if v.is_instance_of::<PyBool>() {
        return Err(not("a bool, not a number"));
    }
    // Python floats and their subclasses (numpy.float64): the value itself.
    if let Ok(f) = v.cast::<PyFloat>() {
        return Ok(f.value());
    }
    if v.is_instance_of::<PyComplex>() {
        return Err(not("complex, not a real number"));
    }
    let conv = |e: PyErr| raised_reading(py, e, || format!("{name}: float({})", shown(v)));
    if !v.is_instance_of::<PyInt>() {
        // numpy scalars and arrays: by their dtype and shape.
        if let Some(dt) = v.getattr_opt(intern!(py, "dtype")).map_err(conv)? {
            let kind = dt
                .getattr_opt(intern!(py, "kind"))
                .ok()
                .flatten()
                .and_then(|k| k.extract::<String>().ok());
            match kind.as_deref() {
                Some("b") => return Err(not("a bool, not a number")),
                Some("c") => return Err(not("complex, not a real number")),
                _ => {}
            }
            let ndim = v
                .getattr_opt(intern!(py, "ndim"))
                .ok()
                .flatten()
                .and_then(|n| n.extract::<usize>().ok());
            if ndim.is_some_and(|n| n > 0) {
                return Err(not("an array, not a number"));
            }
        }
    }
    v.extract::<f64>().map_err(|e| {
        let ty = v.get_type();
        let numeric = ty.hasattr(intern!(py, "__float__")).unwrap_or(false)
            || ty.hasattr(intern!(py, "__index__")).unwrap_or(false);
        if e.is_instance_of::<PyTypeError>(py) && !numeric {
            not("not a number")
        } else {
            conv(e)
        }
    })
}

/// The two torques of a reply that is not a dict: a tuple or list of two numbers, an array
/// of exactly two elements whatever its shape (`(2,)`, `(2, 1)`, `(1, 2)`, `np.matrix`), or any
/// other sequence or iterable of two numbers. An iterable without a length is read for at
/// most 3 items (to tell two from more), so an endless one is refused at once; an exception
/// it raises is kept (or propagates, if it is not an `Exception`). `expected` says what was
/// wanted in messages ([`REPLY`] for a controller's reply).
pub fn pair(
    py: Python<'_>,
    out: &Bound<'_, PyAny>,
    expected: &str,
) -> Result<(f64, f64), CallError> {
    let bad = |why: String| {
        CallError::BadReply(format!("expected {expected}, got {}: {why}", shown(out)))
    };
    let items: Vec<Bound<'_, PyAny>> = if let Ok(t) = out.cast::<PyTuple>() {
        if t.len() != 2 {
            return Err(bad(format!("a tuple of length {}", t.len())));
        }
        t.iter().collect()
    } else if let Ok(l) = out.cast::<PyList>() {
        if l.len() != 2 {
            return Err(bad(format!("a list of length {}", l.len())));
        }
        l.iter().collect()
    } else if out.hasattr(intern!(py, "__await__")).unwrap_or(false) {
        // An `async def` controller's coroutine: closed, so that Python does not warn that
        // it was never awaited.
        let _ = out.call_method0(intern!(py, "close"));
        return Err(CallError::BadReply(format!(
            "the reply is a coroutine ({}): `async def` controllers are not supported; \
             answer from a plain function (run your coroutine in it with asyncio yourself), \
             or step the plant with skidlab.Sim",
            shown(out)
        )));
    } else if out.is_instance_of::<PyString>()
        || out.is_instance_of::<PyBytes>()
        || out.is_instance_of::<PyByteArray>()
        || out.is_instance_of::<PySet>()
        || out.is_instance_of::<PyFrozenSet>()
    {
        return Err(bad(format!(
            "a {}",
            out.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        )));
    } else if let (Some(size), Some(flat)) = (
        out.getattr_opt(intern!(py, "size"))
            .ok()
            .flatten()
            .and_then(|s| s.extract::<usize>().ok()),
        out.getattr_opt(intern!(py, "flat")).ok().flatten(),
    ) && out.hasattr(intern!(py, "dtype")).unwrap_or(false)
    {
        // A numpy array (or subclass): its elements in C order, whatever its shape.
        let shape = out
            .getattr(intern!(py, "shape"))
            .map(|s| shown(&s))
            .unwrap_or_else(|_| "?".into());
        if size != 2 {
            return Err(bad(format!(
                "an array of shape {shape}; a reply array must have exactly 2 elements"
            )));
        }
        let it = flat
            .try_iter()
            .map_err(|e| raised_reading(py, e, || "iterating the array".into()))?;
        let mut v = Vec::with_capacity(2);
        for x in it.take(2) {
            v.push(x.map_err(|e| raised_reading(py, e, || "iterating the array".into()))?);
        }
        v
    } else {
        let len = match out.len() {
            Ok(n) => Some(n),
            Err(e) if !e.is_instance_of::<PyException>(py) => return Err(CallError::Raised(e)),
            Err(_) => None,
        };
        if let Some(n) = len
            && n != 2
        {
            return Err(bad(format!("a sequence of length {n}")));
        }
        let Ok(it) = out.try_iter() else {
            return Err(bad("not a pair of numbers".into()));
        };
        let mut v = Vec::with_capacity(3);
        for x in it.take(3) {
            v.push(x.map_err(|e| raised_reading(py, e, || "iterating the reply".into()))?);
        }
        match v.len() {
            2 => v,
            3 => return Err(bad("an iterable of more than 2 items".into())),
            n => return Err(bad(format!("an iterable of {n} items"))),
        }
    };
    let (a, b) = (&items[0], &items[1]);
    let l = number(py, a, "tau_l").map_err(|e| with_context(e, &bad))?;
    let r = number(py, b, "tau_r").map_err(|e| with_context(e, &bad))?;
    Ok((l, r))
}

/// What a controller's reply should be, in messages.
pub const REPLY: &str = "(tau_l, tau_r) or a dict with `tau_l_nm`, `tau_r_nm`";

/// A pair item's refusal inside the reply's message.
fn with_context(e: CallError, bad: &dyn Fn(String) -> CallError) -> CallError {
    match e {
        CallError::BadReply(m) => bad(m),
        CallError::BadReplyCaused(m, c) => match bad(m) {
            CallError::BadReply(m) => CallError::BadReplyCaused(m, c),
            other => other,
        },
        raised => raised,
    }
}

/// The position of each channel by name.
fn index_of(channels: &[(String, f64)]) -> HashMap<String, usize> {
    channels
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (n.clone(), i))
        .collect()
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
        // A `trace` property that raises: an InputError naming it, the exception as the cause
        // (was the raw exception, probe D13); KeyboardInterrupt, SystemExit as themselves.
        let trace = f.getattr_opt(intern!(py, "trace")).map_err(|e| {
            if !e.is_instance_of::<PyException>(py) {
                return e;
            }
            let err = crate::errors::input(
                py,
                format!("error: reading the controller's `trace` attribute raised {e}"),
            );
            err.set_cause(py, Some(e));
            err
        })?;
        let declared = match trace {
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
        let channels: Vec<(String, f64)> = declared
            .iter()
            .flatten()
            .map(|n| (n.clone(), f64::NAN))
            .collect();
        let index = index_of(&channels);
        let slot: FailureSlot = Arc::new(Mutex::new(None));
        Ok((
            Self {
                f: f.clone().unbind(),
                name,
                trajectory,
                d0_m,
                declared,
                channels,
                index,
                failure: slot.clone(),
            },
            slot,
        ))
    }

    fn torque(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> Result<f64, CallError> {
        match d.get_item(key) {
            Ok(Some(v)) => number(py, &v, &format!("`{key}`")),
            _ => Err(CallError::BadReply(format!("missing key `{key}`"))),
        }
    }

    fn read_trace(&mut self, py: Python<'_>, t: &Bound<'_, PyAny>) -> Result<(), CallError> {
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
            self.index = index_of(&self.channels);
            self.declared = Some(names);
        }
        self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN);
        for (pos, (k, v)) in t.iter().enumerate() {
            let n = k.cast::<PyString>().map_err(|_| {
                CallError::BadReply(format!("trace channel name {} is not a string", shown(&k)))
            })?;
            let n = n.to_cow().map_err(|_| {
                CallError::BadReply(format!("trace channel name {} is not a string", shown(&k)))
            })?;
            // The reply's keys usually come in the declared order: one comparison; else the
            // index (the linear search here was quadratic in the number of channels, probe
            // D14).
            let i = match self.channels.get(pos) {
                Some((c, _)) if *c == *n => Some(pos),
                _ => self.index.get(n.as_ref()).copied(),
            };
            let Some(i) = i else {
                let declared = self.declared.as_deref().unwrap_or_default();
                return Err(CallError::BadReply(format!(
                    "trace channel `{n}` was not declared (declared: {})",
                    if declared.is_empty() {
                        "none".to_string()
                    } else {
                        declared.join(", ")
                    }
                )));
            };
            if !v.is_none() {
                self.channels[i].1 = number(py, &v, &format!("trace channel `{n}`"))?;
            }
        }
        Ok(())
    }

    fn reply(
        &mut self,
        py: Python<'_>,
        out: &Bound<'_, PyAny>,
        k: u64,
    ) -> Result<WheelTorques, CallError> {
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
            let l = Self::torque(py, d, "tau_l_nm")?;
            let r = Self::torque(py, d, "tau_r_nm")?;
            match d.get_item("trace") {
                Ok(Some(t)) if !t.is_none() => self.read_trace(py, &t)?,
                _ => self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN),
            }
            WheelTorques::new(l, r)
        } else {
            let (l, r) = pair(py, out, REPLY)?;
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
        self.reply(py, &out, pose.k)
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
        if failure_of(&self.failure).is_some() {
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
                let interrupted = matches!(&e, CallError::Raised(err)
                    if Python::attach(|py| err.is_instance_of::<PyKeyboardInterrupt>(py)));
                let (what, cause) = match e {
                    CallError::Raised(err) => (err.to_string(), Some(err)),
                    CallError::BadReply(m) => (format!("bad reply: {m}"), None),
                    CallError::BadReplyCaused(m, err) => (format!("bad reply: {m}"), Some(err)),
                };
                self.channels.iter_mut().for_each(|(_, v)| *v = f64::NAN);
                *failure_of(&self.failure) = Some(ControllerFailure {
                    k: pose.k,
                    t_s: pose.t_s,
                    // Ctrl-C while the callable ran: worded as the CLI words an interrupt.
                    message: if interrupted {
                        format!(
                            "interrupted by a signal at t = {} s (KeyboardInterrupt in Python \
                             controller `{}` at sample k = {})",
                            skidlab_core::num::rounded(pose.t_s, 6),
                            self.name,
                            pose.k
                        )
                    } else {
                        format!(
                            "Python controller `{}` failed at sample k = {}, t = {} s: {what}",
                            self.name, pose.k, pose.t_s
                        )
                    },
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
        failure_of(&self.failure)
            .as_ref()
            .map(|f| f.message.clone())
    }
}
