"""skidlab in Python: test your own skid-steer trajectory-tracking controller on skidlab's
plants (``reduced``, ``planar``: the analytic Caracciolo models; ``rapier``: rapier3d rigid
bodies on Coulomb contact), with the testbed's metrics, time series and sensor.

- :func:`run` runs a scenario with a built-in controller (``"robust"``) or a Python callable
  ``f(obs) -> (tau_l, tau_r)``; it returns a :class:`RunResult`.
- :class:`Sim` steps a plant one control sample at a time (``reset``, ``step``).
- :func:`handshake` tells what a controller may know of the run (vehicle parameters, d0, the
  torque limit, the reference), as the pipe protocol's handshake line.
- With gymnasium installed, ``gymnasium.make("skidlab/PaperCircle-v0", plant="rapier")``.

The ``obs`` dict a controller gets has the fields of the external-controller protocol's sample
line (``docs/controller-protocol.md``): ``k``, ``t_s``, the measured ``x_m``, ``y_m``,
``theta_rad`` of the CoM, and ``ref`` with ``p_m``, ``d1_m_s``, ``d2_m_s2``, ``d3_m_s3`` of D's
reference at t_k, each ``[x, y]``.
"""

import atexit as _atexit
import json as _json

import numpy as _np

from . import _native
from ._errors import ControllerError, Error, InputError, SimulationError

__version__ = _native.__version__

# The private temporary folder behind builtin_scenario()'s paths goes at exit.
_atexit.register(_native.cleanup)

#: The numeric columns of ``timeseries.csv`` (and of :attr:`RunResult.timeseries`).
TIMESERIES_COLUMNS = tuple(_native.TIMESERIES_COLUMNS)
#: The fields of the array observation of :meth:`Sim.reset_array`, :meth:`Sim.step_array` and
#: the Gymnasium environment.
OBS_FIELDS = tuple(_native.OBS_FIELDS)

#: The stepping interface: ``Sim(scenario, plant="planar", **overrides)``.
Sim = _native.Sim

__all__ = [
    "ControllerError",
    "Error",
    "InputError",
    "OBS_FIELDS",
    "RunResult",
    "Sim",
    "SimulationError",
    "TIMESERIES_COLUMNS",
    "builtin_scenario",
    "builtin_scenarios",
    "handshake",
    "run",
]


def builtin_scenario(name):
    """The path of a scenario shipped with the package (``"paper-circle"``, ...): a copy in a
    private temporary folder (mode 0700, a random name), removed when the interpreter exits.
    ``run``, ``Sim`` and the environment do not need it: they take the name itself."""
    return _native.builtin_scenario(name)


def builtin_scenarios():
    """The names of the scenarios shipped with the package."""
    return list(_native.builtin_scenarios())


def handshake(scenario, **overrides):
    """What a controller may know of a run: the keys of the pipe protocol's handshake line
    (``sample_period_s``, ``vehicle``, ``d0_m``, ``torque_limit_nm``, ``terrain_belief``,
    ``trajectory``, ...)."""
    return _native.handshake(scenario, overrides)


def _array(b):
    return _np.frombuffer(b, dtype=_np.float64)


class RunResult:
    """One run: ``metrics`` (the run's record of ``metrics.json``: plant, controller,
    estimator, d0_m, mu, the metrics, ``completed``, ``error``), ``report`` (the whole
    ``metrics.json`` dict), ``timeseries`` (numpy arrays by ``timeseries.csv``'s column names,
    with ``plant`` and ``controller`` as string arrays) and ``channels`` (a controller's trace
    channels by name, as numpy arrays; NaN where a sample had none)."""

    def __init__(self, raw):
        self.report = _json.loads(raw["report"])
        self.metrics = self.report["runs"][0]
        self.timeseries = {n: _array(b) for n, b in raw["columns"].items()}
        n = len(self.timeseries["t_s"])
        self.timeseries["plant"] = _np.full(n, self.metrics["plant"])
        self.timeseries["controller"] = _np.full(n, self.metrics["controller"])
        self.channels = {n: _array(b) for n, b in raw["channels"].items()}

    @property
    def completed(self):
        """True if the run reached its duration without divergence."""
        return bool(self.metrics["completed"])

    def __repr__(self):
        m = self.metrics
        rms = m["rms_error_m"]
        rms = "None" if rms is None else f"{rms:.6g}"
        return (f"RunResult(plant={m['plant']!r}, controller={m['controller']!r}, "
                f"rms_error_m={rms}, completed={m['completed']})")


def run(scenario, plant="rapier", controller="robust", *, name=None, timeseries_every=None,
        **overrides):
    """Runs ``controller`` on ``plant`` for the scenario and returns a :class:`RunResult`.

    ``scenario``: a scenario file, or the name of a built-in scenario (``"paper-circle"``).
    ``plant``: ``"reduced"``, ``"planar"`` or ``"rapier"``.
    ``controller``: a built-in controller's name (``"robust"``, ``"adaptive"``, ...) or a
    callable ``f(obs)`` answering ``(tau_l, tau_r)`` [N m] (total torque of each side) or a
    dict ``{"tau_l_nm": .., "tau_r_nm": .., "trace": {name: value}}``. It is called once per
    sample. An object with a ``start(handshake)`` method has it called first; a ``trace``
    attribute (list of names) declares the trace channels (else the first reply's do).
    ``overrides``: ``duration_s``, ``mu``, ``seed``, ``robot``, ``terrain``, ``mu_belief``,
    ``speed_m_s``, and the URDF flags ``package_path`` (a folder or a list), ``wheel_radius_m``,
    ``lock_joint`` (a name or a list), ``xacro_args`` (a dict of a xacro robot's arguments,
    as ``--xacro-arg NAME:=VALUE``), as ``skidlab run``'s options.

    Raises :class:`InputError` for bad input, :class:`SimulationError` for runtime
    failures, and :class:`ControllerError` (with ``result``, the run so far, and the
    controller's exception as ``__cause__``) when the callable raises or answers garbage. A
    KeyboardInterrupt or SystemExit (Ctrl-C during the run, or raised by the controller or
    while its reply is read) propagates as itself, with ``.result``, the run so far (or None
    before the first sample). A divergence of the plant is not an exception: the result has ``completed`` false and the
    diagnostic in ``metrics["error"]``.
    """
    if not isinstance(plant, str):
        raise TypeError(f"plant must be a str (\"reduced\", \"planar\", \"rapier\"), not "
                        f"{type(plant).__name__}")
    if name is not None and not isinstance(name, str):
        raise TypeError(f"name must be a str or None, not {type(name).__name__}")
    raw = _native.run(scenario, plant, controller, overrides, name, timeseries_every)
    result = RunResult(raw)
    interrupt = raw["interrupt"]
    if interrupt is not None:
        # Ctrl-C (or another signal handler's exception) between samples: the run so far is
        # kept, ``metrics["error"]`` = "interrupted by a signal at t = ... s", as the CLI
        # keeps metrics.json.
        _attach(interrupt, result)
        raise interrupt
    failure = raw["failure"]
    if failure is not None:
        message, cause = failure
        # A controller that failed at the first sample leaves no run: ``result`` is None.
        kept = result if len(result.timeseries["t_s"]) else None
        if isinstance(cause, BaseException) and not isinstance(cause, Exception):
            # KeyboardInterrupt (Ctrl-C inside the callable), SystemExit: not the
            # controller's failure, so they propagate as themselves, with the run so far.
            _attach(cause, kept)
            raise cause
        err = ControllerError(message, kept)
        if cause is not None:
            raise err from cause
        raise err
    return result


def _attach(exc, result):
    """Sets ``exc.result`` (the run so far) where the exception takes attributes."""
    try:
        exc.result = result
    except (AttributeError, TypeError):  # pragma: no cover - an exception with __slots__
        pass


try:  # The Gymnasium environment, if gymnasium is installed.
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - gymnasium is optional
    _gymnasium = None
if _gymnasium is not None:
    from . import env as _env

    _env.register()
