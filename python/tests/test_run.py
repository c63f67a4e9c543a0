"""skidlab.run: built-in controllers against the CLI, Python callables, errors."""

import csv
import json
import math
import subprocess

import numpy as np
import pytest

import skidlab
from skidlab.pd import PdOnD

from conftest import ROOT, SCENARIO, cli_binary

METRIC_KEYS = {
    "plant", "controller", "estimator", "d0_m", "eta1_min_m_s", "mu", "mu_belief",
    "rms_error_m", "final_error_m", "final_mean_error_m", "overshoot_m", "settling_time_s",
    "control_energy", "max_abs_torque_nm", "estimator_rms_m", "estimator_rms_d1_m_s",
    "saturated_fraction", "x_icr_final_m", "t_end_s", "completed", "error",
}


def same(a, b):
    """Equal numbers, NaN equal to NaN (JSON writes NaN as null)."""
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def test_builtin_matches_cli(tmp_path):
    out = tmp_path / "cli"
    subprocess.run(
        [str(cli_binary()), "run", str(SCENARIO), "--plant", "reduced", "--controller",
         "robust", "--duration", "3", "--out", str(out)],
        check=True, cwd=ROOT, capture_output=True)
    cli = json.loads((out / "metrics.json").read_text())
    r = skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=3)
    assert METRIC_KEYS <= set(r.metrics)
    assert r.completed
    assert len(cli["runs"]) == 1
    for k, v in cli["runs"][0].items():
        assert same(r.metrics[k], v), (k, r.metrics[k], v)
    for k in ("robot", "params", "seed", "skidlab_version"):
        assert r.report[k] == cli[k], k
    # The time series: the CSV's columns and values, bit for bit.
    with open(out / "timeseries.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    ts = r.timeseries
    assert set(skidlab.TIMESERIES_COLUMNS) <= set(ts)
    assert len(ts["t_s"]) == len(rows)
    for col in skidlab.TIMESERIES_COLUMNS:
        want = np.array([float(row[col]) for row in rows])
        np.testing.assert_array_equal(ts[col], want, err_msg=col)
    assert ts["plant"][0] == "reduced" and ts["controller"][0] == "robust"


def test_builtin_scenario_by_name():
    r = skidlab.run("paper-circle", plant="reduced", controller="adaptive", duration_s=0.5)
    assert r.metrics["controller"] == "adaptive"
    assert "paper-circle" in skidlab.builtin_scenarios()


def test_python_pd_callable_is_deterministic():
    a = skidlab.run(str(SCENARIO), plant="planar", controller=PdOnD(), duration_s=4)
    b = skidlab.run(str(SCENARIO), plant="planar", controller=PdOnD(), duration_s=4)
    assert a.completed, a.metrics["error"]
    assert a.metrics["controller"] == "python:PdOnD"
    assert a.metrics["estimator"] == "external"
    assert a.metrics == b.metrics
    for col in skidlab.TIMESERIES_COLUMNS:
        np.testing.assert_array_equal(a.timeseries[col], b.timeseries[col], err_msg=col)
    assert set(a.channels) == {"e_x_m", "e_y_m", "omega_des_rad_s", "eta1_m_s"}
    assert len(a.channels["e_x_m"]) == len(a.timeseries["t_s"])
    # It tracks: the error falls from the 2 m start.
    assert a.timeseries["error_m"][-1] < a.timeseries["error_m"][0]


def test_plain_function_and_tuple_reply():
    hs = skidlab.handshake(str(SCENARIO))
    assert hs["d0_m"] > 0 and hs["vehicle"]["mass_kg"] > 0
    assert hs["trajectory"]["kind"] == "circle"
    seen = []

    def const(obs):
        seen.append(obs)
        return 0.5, 0.6

    r = skidlab.run(str(SCENARIO), plant="reduced", controller=const, duration_s=0.01)
    assert r.completed
    assert [o["k"] for o in seen] == list(range(11))
    o = seen[3]
    assert set(o) == {"type", "k", "t_s", "x_m", "y_m", "theta_rad", "ref"}
    assert set(o["ref"]) == {"p_m", "d1_m_s", "d2_m_s2", "d3_m_s3"}
    assert o["t_s"] == 3 * hs["sample_period_s"]
    np.testing.assert_array_equal(r.timeseries["tau_l_nm"], 0.5)


def test_exception_in_callable():
    def bad(obs):
        if obs["k"] == 5:
            return 1.0 / 0.0
        return 0.0, 0.0

    with pytest.raises(skidlab.ControllerError) as ei:
        skidlab.run(str(SCENARIO), plant="reduced", controller=bad, duration_s=1,
                    timeseries_every=1)
    e = ei.value
    assert "sample k = 5" in str(e) and "t = 0.005 s" in str(e)
    assert "ZeroDivisionError" in str(e)
    assert isinstance(e.__cause__, ZeroDivisionError)
    assert isinstance(e, skidlab.SimulationError) and isinstance(e, RuntimeError)
    # The run so far is complete up to the sample before.
    assert e.result is not None
    assert len(e.result.timeseries["t_s"]) == 5
    assert not e.result.metrics["completed"]
    assert "ZeroDivisionError" in e.result.metrics["error"]


def test_failure_at_the_first_sample_leaves_no_result():
    # As documented: ``result`` is None when nothing ran (probe, 2026-12-23: an empty result
    # with a perfect rms_error_m of 0.0).
    def bad(obs):
        raise ValueError("boom")

    with pytest.raises(skidlab.ControllerError) as ei:
        skidlab.run(str(SCENARIO), plant="reduced", controller=bad, duration_s=1)
    assert ei.value.result is None
    assert "sample k = 0" in str(ei.value)


def test_bad_replies():
    with pytest.raises(skidlab.ControllerError, match="missing key `tau_r_nm`"):
        skidlab.run(str(SCENARIO), plant="reduced", duration_s=0.01,
                    controller=lambda o: {"tau_l_nm": 1.0})
    with pytest.raises(skidlab.ControllerError, match="non-finite torque `tau_l_nm` = NaN"):
        skidlab.run(str(SCENARIO), plant="reduced", duration_s=0.01,
                    controller=lambda o: (float("nan"), 0.0))
    with pytest.raises(skidlab.ControllerError, match="expected \\(tau_l, tau_r\\)"):
        skidlab.run(str(SCENARIO), plant="reduced", duration_s=0.01, controller=lambda o: "x")
    with pytest.raises(TypeError):
        skidlab.run(str(SCENARIO), plant="reduced", duration_s=0.01, controller=3)
    # Bools are not torques in any shape (probe, 2026-12-23: refused in a tuple, taken as
    # 1.0 and 0.0 in a list or an array).
    for reply in [(True, False), [True, False], np.array([True, False])]:
        with pytest.raises(skidlab.ControllerError, match="expected \\(tau_l, tau_r\\)|not a number"):
            skidlab.run(str(SCENARIO), plant="reduced", duration_s=0.01,
                        controller=lambda o, r=reply: r)
    # Two floats in an array are a reply.
    r = skidlab.run(str(SCENARIO), plant="reduced", duration_s=0.01,
                    controller=lambda o: np.array([0.1, 0.2]))
    assert r.completed


def cli_error(path):
    """The CLI's message for a bad scenario (stderr of `skidlab run`, which exits 2)."""
    p = subprocess.run([str(cli_binary()), "run", str(path), "--plant", "reduced", "--out",
                        str(path.with_suffix(".out"))], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    return p.stderr.strip()


def test_bad_inputs(tmp_path):
    with pytest.raises(skidlab.InputError):
        skidlab.run(str(tmp_path / "nope.toml"), plant="reduced", controller="robust")
    text = SCENARIO.read_text().replace('robot = "../robots/p3at.urdf"',
                                        f'robot = "{ROOT / "robots" / "p3at.urdf"}"')
    lines = text.splitlines()
    # A bad value is located at the value (line:col of `"one"`); an unknown key of the
    # trajectory (an enum tagged by `kind`) at its table header, as the CLI does.
    cases = [
        ("seed.toml", text.replace("seed = 1\n", 'seed = "one"\n'),
         f"seed.toml:{lines.index('seed = 1') + 1}:8"),
        ("traj.toml", text.replace('kind = "circle"', 'kind = "circle"\nradius_mm = 3.0'),
         f"traj.toml:{lines.index('[trajectory]') + 1}:1"),
    ]
    for name, bad_text, where in cases:
        bad = tmp_path / name
        bad.write_text(bad_text)
        with pytest.raises(skidlab.InputError) as ei:
            skidlab.run(str(bad), plant="reduced", controller="robust")
        assert str(ei.value) == cli_error(bad)
        assert where in str(ei.value), str(ei.value)
    assert isinstance(ei.value, ValueError)
    with pytest.raises(skidlab.InputError, match="unknown plant"):
        skidlab.run(str(SCENARIO), plant="nope", controller="robust")
    with pytest.raises(skidlab.InputError, match="unknown controller"):
        skidlab.run(str(SCENARIO), plant="reduced", controller="nope")
    with pytest.raises(skidlab.InputError, match="unknown option `mux`"):
        skidlab.run(str(SCENARIO), plant="reduced", controller="robust", mux=0.3)
    with pytest.raises(skidlab.InputError, match="--duration"):
        skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=-1)
    with pytest.raises(skidlab.InputError, match="--terrain"):
        skidlab.run(str(SCENARIO), plant="reduced", controller="robust", terrain="lava")


def test_overrides_apply():
    r = skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=0.2,
                    mu=0.5, mu_belief=1.2, seed=7, terrain="gravel")
    assert r.metrics["mu"] == 0.5
    assert abs(r.metrics["mu_belief"] - 0.6) < 1e-12
    assert r.report["seed"] == 7
    assert r.metrics["t_end_s"] == pytest.approx(0.2)


def test_keyboard_interrupt_in_callable_propagates():
    """Ctrl-C inside a callable is the user's interrupt, not a controller failure."""
    def interrupted(obs):
        if obs["k"] == 3:
            raise KeyboardInterrupt
        return 0.0, 0.0

    with pytest.raises(KeyboardInterrupt):
        skidlab.run(str(SCENARIO), plant="reduced", controller=interrupted, duration_s=0.1)


def test_urdf_overrides_as_the_cli(tmp_path):
    r = skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=0.1,
                    wheel_radius_m=0.2, lock_joint=[], package_path=str(ROOT / "robots"))
    assert r.report["params"]["wheel_radius_m"] == 0.2
    p = subprocess.run([str(cli_binary()), "run", str(SCENARIO), "--plant", "reduced",
                        "--lock-joint", "nope", "--duration", "0.1", "--out",
                        str(tmp_path / "out")],
                       cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2
    with pytest.raises(skidlab.InputError) as ei:
        skidlab.run(str(SCENARIO), plant="reduced", controller="robust", lock_joint="nope")
    assert str(ei.value) == p.stderr.strip()
    assert "--lock-joint `nope`: no such joint" in str(ei.value)
    with pytest.raises(skidlab.InputError, match="--wheel-radius"):
        skidlab.run(str(SCENARIO), plant="reduced", controller="robust", wheel_radius_m=-1.0)
    with pytest.raises(skidlab.InputError, match="`lock_joint`"):
        skidlab.run(str(SCENARIO), plant="reduced", controller="robust", lock_joint=3)


def test_every_builtin_scenario_resolves():
    """The scenarios embedded in the extension resolve from their written-out copies (their
    robots are embedded beside them)."""
    names = skidlab.builtin_scenarios()
    assert len(names) == len(list((ROOT / "scenarios").glob("*.toml")))
    for n in names:
        sim = skidlab.Sim(n, plant="reduced")
        assert sim.n_samples > 1, n


def test_a_trace_attribute_that_is_not_a_list_of_names_is_an_input_error():
    class Bad:
        def __init__(self, trace):
            self.trace = trace

        def __call__(self, obs):
            return (0.0, 0.0)

    for bad in (5, "abc", [1, 2]):
        with pytest.raises(skidlab.InputError, match="`trace` attribute must be a list"):
            skidlab.run(str(SCENARIO), plant="reduced", controller=Bad(bad), duration_s=0.01)


XACRO = ROOT / "crates/skidlab-urdf/tests/fixtures/xacro_ws/p3at_description/urdf/p3at.urdf.xacro"


def test_xacro_args_as_the_cli():
    # Refused before xacro runs: not a dict, a name with a space, a value holding `:=`.
    for bad, what in [(["wheel_mass"], "a dict"), ({"wheel mass": 1}, "white space"),
                      ({"wheel_mass": "1:=2"}, ":=")]:
        with pytest.raises(skidlab.InputError, match=what):
            skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=0.1,
                        robot=str(XACRO), xacro_args=bad)
    import os
    import shutil
    if not os.environ.get("SKIDLAB_XACRO") and shutil.which("xacro") is None:
        # .ci/run installs xacro (and sets SKIDLAB_REQUIRE_XACRO); elsewhere the error says how.
        assert os.environ.get("SKIDLAB_REQUIRE_XACRO") is None, "xacro is required here"
        with pytest.raises(skidlab.InputError, match="pip install xacro"):
            skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=0.1,
                        robot=str(XACRO))
        return
    # A number reaches the expansion: chassis 10 kg and four wheels of 1.5 kg.
    r = skidlab.run(str(SCENARIO), plant="reduced", controller="robust", duration_s=0.1,
                    robot=str(XACRO), xacro_args={"wheel_mass": 1.5})
    assert abs(r.report["params"]["mass_kg"] - 16.0) < 1e-12
