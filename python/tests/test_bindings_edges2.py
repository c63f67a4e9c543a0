"""More edges of the bindings found by the Python probe (2026-12-24, /tmp/probe/py/REPORT.md):
the interpreter lock and Ctrl-C during a run in a worker thread (D3), Sim timestamps and
message numbers (D11), the docs' example (D12), the gym environment's odds (D13), many trace
channels (D14)."""

import copy
import math
import pickle
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import skidlab

from conftest import SCENARIO


def reduced_run(controller, duration_s=0.01, **kw):
    return skidlab.run(str(SCENARIO), plant="reduced", controller=controller,
                       duration_s=duration_s, **kw)


# --- D14: trace channels matched by position, else by an index ------------------------------

def test_trace_channels_in_any_order_land_in_their_columns():
    # Probe D14: each reply's channel was looked up by a linear search among the declared
    # ones (and again in the time series' columns), quadratic in their number: 5.9 µs per
    # channel-sample at 4000 channels vs 0.37 µs at 100 (p19_trace_scaling.py; now 0.26 µs
    # at 4000, a benchmark in the commit, not timed here). The result must not change when
    # the keys come in another order than declared, or some are missing.
    names = [f"c{i}" for i in range(300)]

    def ctl(obs):
        k = obs["k"]
        order = names if k % 2 == 0 else names[::-1]
        trace = {n: k + i / 1000 for i, n in ((int(n[1:]), n) for n in order)}
        if k % 3 == 1:
            del trace["c7"]
        return {"tau_l_nm": 0.1, "tau_r_nm": 0.1, "trace": trace}

    r = reduced_run(ctl, duration_s=0.009, timeseries_every=1)
    assert list(r.channels) == names
    k = np.arange(10)
    for i in (0, 7, 150, 299):
        want = k + i / 1000
        if i == 7:
            want = np.where(k % 3 == 1, np.nan, want)
        np.testing.assert_array_equal(r.channels[f"c{i}"], want)


def test_undeclared_channel_message_with_an_empty_declaration():
    class Ctl:
        trace = []

        def __call__(self, obs):
            return {"tau_l_nm": 0.0, "tau_r_nm": 0.0, "trace": {"a": 1.0}}

    with pytest.raises(skidlab.ControllerError, match=r"`a` was not declared \(declared: none\)"):
        reduced_run(Ctl())


# --- D3: a run releases the interpreter lock; Ctrl-C stops a run in a worker thread ----------

def test_a_builtin_run_in_a_worker_lets_the_main_thread_run():
    # Probe D3: the run held the interpreter lock throughout, so the main thread got one
    # switch interval (5 ms) before the run and then nothing until it ended (measured here:
    # the longest pause of the counter loop was the whole 0.55 s run, 60 301 iterations in
    # all; now millions, longest pause well below 10 ms). 300 s of the reduced plant take
    # 0.3-0.6 s here; a pause of 0.1 s leaves room for a loaded machine.
    done = threading.Event()
    err = []

    def work():
        try:
            reduced_run("robust", duration_s=300.0)
        except BaseException as e:  # pragma: no cover - reported below
            err.append(e)
        finally:
            done.set()

    t = threading.Thread(target=work)
    t0 = time.monotonic()
    t.start()
    n, last, longest = 0, time.monotonic(), 0.0
    while not done.is_set():
        now = time.monotonic()
        longest = max(longest, now - last)
        last = now
        n += 1
    t.join()
    elapsed = time.monotonic() - t0
    assert not err, err
    assert elapsed > 0.1, "the run was too short to tell"
    assert longest < 0.1, (n, longest, elapsed)
    assert n > 10_000


WORKER_SIGINT = r"""
import os, signal, subprocess, sys, threading, time
signal.signal(signal.SIGINT, signal.default_int_handler)  # not SIG_IGN from a background shell
import skidlab
ctl = sys.argv[1]
if ctl == "python":
    ctl = lambda o: (0.0, 0.0)  # stands still: never diverges
res, done = {}, threading.Event()
def work():
    try:
        res["r"] = skidlab.run(sys.argv[2], plant="reduced", controller=ctl, duration_s=100000.0)
    except BaseException as e:
        res["e"] = e
    finally:
        res["t"] = time.monotonic()
        done.set()
threading.Thread(target=work, daemon=True).start()
t0 = time.monotonic()
subprocess.Popen(["sh", "-c", f"sleep 1; kill -INT {os.getpid()}"])
t_sig = None
try:
    while not done.is_set():
        time.sleep(0.01)
except KeyboardInterrupt:
    t_sig = time.monotonic()
done.wait(120)
e = res.get("e")
print(t_sig is not None and round(t_sig - t0, 3), round(res["t"] - (t_sig or t0), 3),
      type(e).__name__, e is not None and e.result.metrics["error"])
"""


@pytest.mark.parametrize("ctl", ["robust", "python"])
def test_ctrl_c_stops_a_run_in_a_worker_thread(ctl):
    # Probe D3: SIGINT 2 s into a 10 000 s reduced run in a worker thread took effect 12 s
    # later, when the run ended (the main thread could not run Python's handler), and the
    # worker's run was never stopped. Now the main thread gets its KeyboardInterrupt when the
    # signal comes (1 s in) and the worker's run stops at its next sample (measured 2-5 ms
    # later) with a KeyboardInterrupt keeping the run. 100 000 s take minutes, so 1 s in is
    # mid-run; the bounds (5 s, 2 s) leave room for a loaded machine.
    p = subprocess.run([sys.executable, "-c", WORKER_SIGINT, ctl, str(SCENARIO)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    t_sig, t_stop, name, *err = p.stdout.split()
    assert t_sig != "False" and float(t_sig) < 5.0, p.stdout
    assert name == "KeyboardInterrupt" and float(t_stop) < 2.0, p.stdout
    assert " ".join(err).startswith("interrupted by a signal at t = "), p.stdout


OWN_HANDLER = r"""
import os, signal, subprocess, sys, threading, time
got = []
signal.signal(signal.SIGINT, lambda s, f: got.append(s))  # a handler that carries on
import skidlab
res, done = {}, threading.Event()
def work():
    try:
        res["r"] = skidlab.run(sys.argv[1], plant="reduced", controller="robust", duration_s=3000.0)
    except BaseException as e:
        res["e"] = e
    finally:
        done.set()
threading.Thread(target=work, daemon=True).start()
subprocess.Popen(["sh", "-c", f"sleep 0.5; kill -INT {os.getpid()}"])
while not done.is_set():
    time.sleep(0.01)
print(got, type(res.get("e")).__name__, res["r"].metrics["completed"] if "r" in res else None)
"""


def test_a_users_own_sigint_handler_is_honoured_in_a_worker():
    # Review: with a handler of the user's own that carries on (a shutdown flag), a run in a
    # worker thread still stopped with KeyboardInterrupt, while one in the main thread went on.
    # Now the worker stops on Ctrl-C only under Python's default handler; here the handler runs
    # and the 3000 s run (a few seconds of work, the signal at 0.5 s) completes.
    p = subprocess.run([sys.executable, "-c", OWN_HANDLER, str(SCENARIO)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["[2]", "NoneType", "True"], p.stdout


# --- D13: the environment's odds and the controller's attributes -----------------------------

gym = pytest.importorskip("gymnasium")


@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes")
@pytest.mark.parametrize("mode", ["human", "rgb_array", "bogus"])
def test_unsupported_render_mode_is_refused(mode):
    # Probe D13: accepted (gymnasium only warns), then render() failed in gymnasium's
    # passive checker with "With no render_modes, expects the Env.render_mode to be None".
    with pytest.raises(ValueError, match=r"render_mode='.*' is not supported.*skidlab run --save"):
        gym.make("skidlab/PaperCircle-v0", plant="reduced", render_mode=mode)
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced", render_mode=None)
    env.reset(seed=1)
    assert env.render() is None


def test_env_and_sim_refuse_pickle_and_copy_with_a_reason():
    # Probe D13: "TypeError: cannot pickle 'skidlab._native.Sim' object" from deep inside,
    # for copy.deepcopy(env) too.
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced")
    for f in (pickle.dumps, copy.deepcopy, copy.copy):
        # (A shallow copy of gymnasium's wrapper shares the environment: no copy to refuse.)
        for obj in (env, env.unwrapped) if f is not copy.copy else (env.unwrapped,):
            with pytest.raises(TypeError, match="skidlab environment cannot be pickled or "
                                                "copied.*gymnasium.make"):
                f(obj)
        with pytest.raises(TypeError, match=r"skidlab.Sim cannot be pickled or copied: it "
                                            r"holds a live `reduced` plant"):
            f(skidlab.Sim(str(SCENARIO), plant="reduced"))


def test_env_action_error_does_not_offer_a_dict():
    # The env's action message said "expected (tau_l, tau_r) or a dict", but the env takes
    # no dict.
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced").unwrapped
    env.reset(seed=1)
    with pytest.raises(TypeError) as ei:
        env.step((1.0, 2.0, 3.0))
    assert "expected an action (tau_l, tau_r)" in str(ei.value)
    assert "dict" not in str(ei.value)


def test_start_attribute_that_is_not_callable_is_refused():
    # Probe D13: `start = 5` was silently ignored (the run went on without a start()).
    class Ctl:
        start = 5

        def __call__(self, obs):
            return 0.0, 0.0

    with pytest.raises(skidlab.InputError, match=r"`start` attribute must be a method "
                                                 r"start\(handshake\).*not 5"):
        reduced_run(Ctl())

    class NoStart:
        start = None

        def __call__(self, obs):
            return 0.0, 0.0

    assert reduced_run(NoStart()).completed


def test_raising_trace_property_is_an_input_error_with_its_cause():
    # Probe D13: the property's own exception escaped raw.
    class Ctl:
        @property
        def trace(self):
            raise RuntimeError("boom")

        def __call__(self, obs):
            return 0.0, 0.0

    with pytest.raises(skidlab.InputError, match="`trace` attribute raised RuntimeError: "
                                                 "boom") as ei:
        reduced_run(Ctl())
    assert isinstance(ei.value.__cause__, RuntimeError)


# --- D11: Sim's t_s is k T_s; times and huge numbers in its messages as the CLI prints them --

def test_sim_info_time_is_k_times_the_sample_period():
    # Probe D11: info["t_s"] was the plant's summed time, 0.010000000000000002 after 10
    # steps, while the observation and the run's time series have t_k = k T_s exactly.
    sim = skidlab.Sim(str(SCENARIO), plant="reduced", duration_s=1.0)
    sim.reset()
    for k in range(1, 11):
        _, info = sim.step(0.1, 0.1)
        assert info["k"] == k and info["t_s"] == k * sim.sample_period_s


def test_sim_divergence_reason_reads_like_the_cli():
    # Probe D11: "left its envelope at t = 3.3359999999997436 s" (k = 3336), and a 1e300
    # torque printed the speed as a 300-digit decimal. Times now to 6 significant digits
    # (as the CLI's "interrupted by a signal at t = 113.647 s"); the plants write huge numbers
    # in scientific form themselves (num::fixed), in the CLI's messages as here.
    sim = skidlab.Sim(str(SCENARIO), plant="planar", duration_s=30.0)
    sim.reset()
    while sim.done_reason is None:
        _, info = sim.step(20.0, -20.0)
    assert info["k"] == 3336 and info["t_s"] == 3336 * 1e-3
    assert "left its envelope at t = 3.336 s: " in info["reason"], info["reason"]
    sim = skidlab.Sim(str(SCENARIO), plant="reduced", duration_s=1.0)
    sim.reset()
    _, info = sim.step(1e300, 1e300)
    assert "wheel contact speed 1.399e297 m/s" in info["reason"], info["reason"]
    assert max(map(len, info["reason"].replace(",", " ").split())) <= 24, info["reason"]
