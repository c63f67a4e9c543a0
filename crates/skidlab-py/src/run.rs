//! `run(...)`: one run of a scenario on one plant, with a built-in controller (by name) or a
//! Python callable, through the same loop, metrics and report as `skidlab run`.

use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyString, PyTuple};
use skidlab_core::{Controller, ControllerChoice};
use skidlab_sim::Observer;

use crate::control::{FailureSlot, PyController};
use crate::observe::{ArrayObserver, SignalObserver, numeric_columns};
use crate::{args, dicts, errors};

/// The values as a `bytearray` of native-endian f64 (the package reads it with
/// `numpy.frombuffer`, without a copy).
fn f64_bytes<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyByteArray> {
    let mut b = Vec::with_capacity(8 * v.len());
    for x in v {
        b.extend_from_slice(&x.to_ne_bytes());
    }
    PyByteArray::new(py, &b)
}

/// The name a callable is recorded under: `python:` and its `__name__` (or its type's).
fn callable_name(py: Python<'_>, f: &Bound<'_, PyAny>) -> String {
    let n = f
        .getattr(intern!(py, "__name__"))
        .or_else(|_| f.get_type().getattr(intern!(py, "__name__")))
        .and_then(|n| n.extract::<String>())
        .unwrap_or_else(|_| "callable".into());
    format!("python:{n}")
}

/// `run(scenario, plant, controller, overrides=None, name=None, timeseries_every=None) ->
/// dict`: runs `controller` (a built-in name such as `"robust"`, or a callable `f(obs)`) on
/// `plant` and returns `{"report": metrics.json text, "columns": {name: bytearray of
/// f64}, "channels": {name: bytearray of f64}, "failure": None | (message, exception | None)}`. A callable
/// with a `start` method has it called first with the handshake dict. The time series holds
/// every `timeseries_every`-th sample (default: the scenario's `outputs.timeseries_every`).
#[pyfunction]
#[pyo3(signature = (scenario, plant, controller, overrides=None, name=None, timeseries_every=None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    plant: &str,
    controller: &Bound<'py, PyAny>,
    overrides: Option<&Bound<'py, PyDict>>,
    name: Option<String>,
    timeseries_every: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    errors::guard(py, || {
        let timeseries_every = timeseries_every
            .map(|v| args::count(py, "timeseries_every", v))
            .transpose()?;
        let spec = args::load(py, scenario, overrides)?;
        let kind = args::plant(py, plant)?;
        let (ctl, ctl_name, slot): (Box<dyn Controller>, String, Option<FailureSlot>) =
            if controller.is_instance_of::<PyString>() {
                let choice: ControllerChoice = controller
                    .extract::<String>()?
                    .parse()
                    .map_err(|e| errors::input(py, format!("error: {e}")))?;
                let c = spec
                    .make_controller(&choice)
                    .map_err(|f| errors::failure(py, f))?;
                (c, name.unwrap_or_else(|| choice.name()), None)
            } else if controller.is_callable() {
                let n = name.unwrap_or_else(|| callable_name(py, controller));
                let start = controller.getattr_opt(intern!(py, "start"))?;
                if let Some(s) = &start
                    && !s.is_none()
                    && !s.is_callable()
                {
                    // Was silently ignored (probe D13).
                    return Err(errors::input(
                        py,
                        format!(
                            "error: the controller's `start` attribute must be a method \
                             start(handshake) (or absent), not {}",
                            s.repr()
                                .map(|r| r.to_string())
                                .unwrap_or_else(|_| "?".into())
                        ),
                    ));
                }
                if let Some(start) = start
                    && start.is_callable()
                {
                    start
                        .call1((dicts::handshake_of(py, &spec)?,))
                        .map_err(|e| {
                            // KeyboardInterrupt, SystemExit: the user's, not the controller's
                            // failure (as in `__call__`).
                            if !e.is_instance_of::<pyo3::exceptions::PyException>(py) {
                                return e;
                            }
                            let err = errors::controller(
                                py,
                                format!("Python controller `{n}` failed in start(handshake): {e}"),
                            );
                            err.set_cause(py, Some(e));
                            err
                        })?;
                }
                let (c, slot) = PyController::new(
                    py,
                    controller,
                    n.clone(),
                    spec.trajectory.clone(),
                    spec.d0_m,
                )?;
                (Box::new(c) as Box<dyn Controller>, n, Some(slot))
            } else {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "controller must be a built-in controller name or a callable, not {}",
                    controller.get_type().name()?
                )));
            };
        let mut plant_box = spec.make_plant(kind).map_err(|f| errors::failure(py, f))?;
        let every = timeseries_every.unwrap_or(spec.timeseries_every);
        let mut arrays = ArrayObserver::new(every, spec.d0_m);
        // Ctrl-C: Python's handler in the main thread, skidlab's SIGINT count elsewhere.
        crate::sigint::install();
        let threading = py.import(intern!(py, "threading"))?;
        let main = threading
            .call_method0(intern!(py, "current_thread"))?
            .is(&threading.call_method0(intern!(py, "main_thread"))?);
        let signal = py.import(intern!(py, "signal"))?;
        let default_sigint = signal
            .call_method1(
                intern!(py, "getsignal"),
                (signal.getattr(intern!(py, "SIGINT"))?,),
            )?
            .is(&signal.getattr(intern!(py, "default_int_handler"))?);
        let mut signals = SignalObserver::new(main, default_sigint);
        // Without the interpreter lock (probe D3: other threads were frozen for the whole
        // run, and the main thread could not even run its Ctrl-C handler): a Python
        // controller takes it for each call, the signal check every 4096 samples.
        let rec = py
            .detach(|| {
                skidlab::runner::run_with(
                    &spec,
                    kind,
                    plant_box.as_mut(),
                    ctl,
                    &ctl_name,
                    &mut [&mut arrays as &mut dyn Observer, &mut signals],
                )
            })
            .map_err(|f| errors::failure(py, f))?;
        // An interrupt (Ctrl-C) keeps the run so far, as the CLI keeps its outputs: the package
        // raises the exception with the result attached.
        let interrupt = signals.raised.take();
        let failure = slot.and_then(|s| crate::control::failure_of(&s).take());
        let report = skidlab::runner::report(&spec, vec![rec]);
        let text = serde_json::to_string(&report)
            .map_err(|e| errors::simulation(py, format!("error: cannot encode the report: {e}")))?;
        let out = PyDict::new(py);
        out.set_item("report", text)?;
        let cols = PyDict::new(py);
        for (n, v) in numeric_columns().into_iter().zip(arrays.columns) {
            cols.set_item(n, f64_bytes(py, &v))?;
        }
        out.set_item("columns", cols)?;
        let chans = PyDict::new(py);
        for (n, v) in arrays.channels {
            chans.set_item(n, f64_bytes(py, &v))?;
        }
        out.set_item("channels", chans)?;
        match interrupt {
            Some(e) => out.set_item("interrupt", e.into_value(py))?,
            None => out.set_item("interrupt", py.None())?,
        }
        match failure {
            None => out.set_item("failure", py.None())?,
            Some(f) => {
                let cause = match f.cause {
                    Some(e) => e.into_value(py).into_bound(py).into_any(),
                    None => py.None().into_bound(py),
                };
                out.set_item(
                    "failure",
                    PyTuple::new(py, [f.message.into_pyobject(py)?.into_any(), cause])?,
                )?
            }
        }
        Ok(out)
    })
}
