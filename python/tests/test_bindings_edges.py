"""Edges of the bindings found by the Python probe (2026-12-24, /tmp/probe/py/REPORT.md):
threads, replies that are iterators, interrupts, complex and bool torques, array shapes, the
built-in scenarios' temporary copies, messages."""

import asyncio
import concurrent.futures as cf
import gc
import os
import signal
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


# --- D1: a Sim or env is usable from any thread (one call at a time) ------------------------

def test_sim_used_and_dropped_in_other_threads():
    # Probe D1: every call from a thread but the creator's was a Rust PanicException (a
    # BaseException, not an Exception) with a backtrace; a drop there leaked the Sim. The
    # steps must give the same numbers as in the creator's thread, bit for bit.
    def episode(sim):
        sim.reset()
        return [sim.step(0.1, 0.2)[1]["x_m"] for _ in range(5)]

    here = episode(skidlab.Sim(str(SCENARIO), plant="reduced", duration_s=1.0))
    sim = skidlab.Sim(str(SCENARIO), plant="reduced", duration_s=1.0)
    with cf.ThreadPoolExecutor(1) as ex:
        assert ex.submit(episode, sim).result() == here
        assert ex.submit(lambda: sim.n_samples).result() == 1001
        made = ex.submit(lambda: skidlab.Sim(str(SCENARIO), plant="reduced",
                                             duration_s=1.0)).result()
    assert episode(made) == here

    async def in_worker():
        s = skidlab.Sim(str(SCENARIO), plant="reduced", duration_s=1.0)
        s.reset()
        return (await asyncio.to_thread(s.step, 0.1, 0.2))[1]["x_m"]

    assert asyncio.run(in_worker()) == here[0]
    # Dropped in another thread: no unraisable "is being dropped on another thread".
    seen = []
    old = sys.unraisablehook
    sys.unraisablehook = seen.append
    try:
        holder = [skidlab.Sim(str(SCENARIO), plant="reduced")]
        t = threading.Thread(target=holder.clear)
        t.start()
        t.join()
        gc.collect()
    finally:
        sys.unraisablehook = old
    assert seen == []


def test_env_stepped_in_a_worker_thread():
    gym = pytest.importorskip("gymnasium")
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced", duration_s=1.0)
    env.reset(seed=0)
    with cf.ThreadPoolExecutor(1) as ex:
        obs, reward, *_ = ex.submit(env.step, np.zeros(2)).result()
    assert obs.shape == (len(skidlab.OBS_FIELDS),) and reward <= 0.0
    env.close()


# --- D2: an iterator reply is read for at most 3 items ---------------------------------------

def test_endless_iterator_reply_is_refused_quickly():
    # Probe D2: `while True: yield 0.1` was read to exhaustion (180 MB/s until the OOM
    # killer). Three items tell two from more; the refusal must come at sample 0, at once
    # (5 s is a generous bound for 10 samples).
    def gen(obs):
        while True:
            yield 0.1

    t0 = time.monotonic()
    with pytest.raises(skidlab.ControllerError, match="more than 2"):
        reduced_run(gen)
    assert time.monotonic() - t0 < 5.0
    with pytest.raises(skidlab.ControllerError, match="length 3"):
        reduced_run(lambda o: range(3))


def test_error_inside_an_iterator_reply_is_the_cause():
    # Probe D2: a generator yielding 0.3, 0.4 and then raising was a valid reply (the
    # error was dropped by `.flatten()`).
    class Reply:
        def __iter__(self):
            yield 0.3
            raise RuntimeError("sensor fault")

    with pytest.raises(skidlab.ControllerError, match="RuntimeError: sensor fault") as ei:
        reduced_run(lambda o: Reply())
    assert isinstance(ei.value.__cause__, RuntimeError)


def test_keyboard_interrupt_inside_an_iterator_reply_propagates():
    class Reply:
        def __iter__(self):
            yield 0.3
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reduced_run(lambda o: Reply())


# --- D5 / D8: interrupts in start() and in the reply's conversion; conversion errors ---------

@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_interrupts_in_start_propagate_as_themselves(exc):
    # Probe D5: they became ControllerError("... failed in start(handshake)").
    class C:
        def start(self, hs):
            raise exc("from start")

        def __call__(self, obs):
            return 0.0, 0.0

    with pytest.raises(exc):
        reduced_run(C())


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_interrupts_in_reply_conversion_propagate(exc):
    # Probe D5: raised in __float__ (a lazy tensor fetched under Ctrl-C), they became
    # ControllerError("bad reply") with no __cause__.
    class Lazy:
        def __float__(self):
            raise exc

    for reply in [(Lazy(), 0.0), {"tau_l_nm": 0.0, "tau_r_nm": Lazy()}, np.array([Lazy(), 1.0])]:
        with pytest.raises(exc):
            reduced_run(lambda o, r=reply: r)


def test_conversion_error_is_kept_and_named():
    # Probe D8: the user's "device-side assert" was dropped for a generic "bad reply".
    class Lazy:
        def __float__(self):
            raise RuntimeError("device-side assert triggered")

    for reply in [(Lazy(), 0.0), {"tau_l_nm": Lazy(), "tau_r_nm": 0.0}]:
        with pytest.raises(skidlab.ControllerError,
                           match="RuntimeError: device-side assert triggered") as ei:
            reduced_run(lambda o, r=reply: r)
        assert isinstance(ei.value.__cause__, RuntimeError)


def test_async_controller_gets_a_clear_message():
    async def ctl(obs):
        return 0.0, 0.0

    import warnings
    with warnings.catch_warnings():
        # The coroutine is closed, not left "never awaited".
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(skidlab.ControllerError, match="async def.*not supported"):
            reduced_run(ctl)
        gc.collect()


# --- D4: Ctrl-C keeps the run ----------------------------------------------------------------

INTERRUPTED = r"""
import os, subprocess, sys, skidlab
ctl = sys.argv[1]
if ctl == "python":
    ctl = lambda o: (0.0, 0.0)  # stands still: never diverges
# From another process: a thread of this one would not run while the built-in holds the GIL.
subprocess.Popen(["sh", "-c", f"sleep 1; kill -INT {os.getpid()}"])
try:
    skidlab.run(sys.argv[2], plant="reduced", controller=ctl, duration_s=100000.0)
    print("not interrupted")
except KeyboardInterrupt as e:
    r = e.result
    m = r.metrics
    print(type(e).__name__, m["completed"], m["error"], m["t_end_s"], len(r.timeseries["t_s"]))
"""


@pytest.mark.parametrize("ctl", ["robust", "python"])
def test_ctrl_c_keeps_the_run(ctl):
    # Probe D4: a bare KeyboardInterrupt, the run thrown away (the CLI keeps metrics.json
    # with `interrupted by a signal at t = ...`). 100 000 s of the reduced plant take minutes,
    # so the signal 1 s in always lands mid-run.
    p = subprocess.run([sys.executable, "-c", INTERRUPTED, ctl, str(SCENARIO)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    name, completed, *err = p.stdout.split()
    assert name == "KeyboardInterrupt" and completed == "False", p.stdout
    assert " ".join(err).startswith("interrupted by a signal at t = "), p.stdout
    t_end, rows = float(err[-2]), int(err[-1])
    assert 0.0 < t_end < 100000.0 and rows > 0


def test_keyboard_interrupt_in_callable_carries_the_run():
    def ctl(obs):
        if obs["k"] == 20:
            raise KeyboardInterrupt
        return 0.1, 0.1

    with pytest.raises(KeyboardInterrupt) as ei:
        reduced_run(ctl, duration_s=1.0, timeseries_every=1)
    assert len(ei.value.result.timeseries["t_s"]) == 20


# --- D6: complex and bool torques are refused everywhere -------------------------------------

COMPLEX = [(0.3 + 5j, 0.4), (np.complex128(0.3 + 5j), 0.4), np.array([0.3 + 5j, 0.4]),
           np.array([0.3, 0.4], dtype=np.complex64)]
BOOLS = [(True, False), np.array([True, False]), (np.bool_(True), 0.0)]


def test_complex_and_bool_replies_are_refused_by_run():
    # Probe D6: numpy complex was taken as its real part (τ = (0.3, 0.4)).
    for reply in COMPLEX + BOOLS:
        with pytest.raises(skidlab.ControllerError, match="not a number|complex|bool"):
            reduced_run(lambda o, r=reply: r)


def test_complex_and_bool_torques_are_refused_by_sim_step():
    # Probe D6: Sim.step took (True, False) as (1.0, 0.0) and numpy complex as its real part.
    sim = skidlab.Sim(str(SCENARIO), plant="reduced")
    sim.reset()
    for a, b in [(True, 0.0), (0.0, np.bool_(False)), (np.complex128(0.3 + 5j), 0.0),
                 (0.3 + 5j, 0.0)]:
        with pytest.raises(TypeError, match="tau_"):
            sim.step(a, b)
        with pytest.raises(TypeError, match="tau_"):
            sim.step_array(a, b)
    sim.step(np.float32(0.1), 1)  # numbers of any real kind


def test_complex_and_bool_actions_are_refused_by_the_env():
    gym = pytest.importorskip("gymnasium")
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced", duration_s=1.0)
    env.reset(seed=0)
    for a in COMPLEX + BOOLS:
        with pytest.raises(TypeError):
            env.step(a)
    env.close()


# --- D9: any array of exactly two elements is a reply, everywhere ----------------------------

TWO = [np.array([[0.3], [0.4]]), np.array([[0.3, 0.4]]), np.array([0.3, 0.4])]


def test_two_element_arrays_of_any_shape():
    # Probe D9: (2, 1) and (1, 2) were refused by run and taken by the env.
    for reply in TWO:
        r = reduced_run(lambda o, u=reply: u)
        np.testing.assert_array_equal(r.timeseries["tau_l_nm"], 0.3)
        np.testing.assert_array_equal(r.timeseries["tau_r_nm"], 0.4)
    with pytest.raises(skidlab.ControllerError, match=r"shape \(3,\)"):
        reduced_run(lambda o: np.zeros(3))
    gym = pytest.importorskip("gymnasium")
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced", duration_s=1.0)
    for a in TWO:
        env.reset(seed=0)
        env.step(a)
        assert env.unwrapped.sim.info()["tau_l_nm"] == 0.3
    for a in [np.zeros(3), np.zeros(1), 0.5]:
        with pytest.raises((TypeError, ValueError)):
            env.step(a)
    env.close()


# --- D7: built-in scenarios from a private temporary folder ----------------------------------

WRITEOUT = r"""
import glob, os, sys, tempfile
victim = sys.argv[1]
d = os.path.join(tempfile.gettempdir(), f"skidlab-py-0.1.0-{os.getpid()}", "scenarios")
os.makedirs(d, exist_ok=True)
link = os.path.join(d, "paper-circle.toml")
os.symlink(victim, link)
import skidlab
p = skidlab.builtin_scenario("paper-circle")
print(oct(os.stat(os.path.dirname(os.path.dirname(p))).st_mode & 0o777))
print(os.path.dirname(os.path.dirname(p)))
r = skidlab.run("paper-circle", plant="reduced", duration_s=0.01)
print(r.report["scenario"], r.report["robot"])
"""


def test_builtin_scenarios_are_written_privately_and_removed(tmp_path):
    # Probe D7: written through a link planted at the predictable
    # $TMPDIR/skidlab-py-<version>-<pid>/, never removed (145 folders after one session),
    # and the report named the transient /tmp path.
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    env = dict(os.environ, TMPDIR=str(tmp_path))
    p = subprocess.run([sys.executable, "-c", WRITEOUT, str(victim)], capture_output=True,
                       text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    mode, folder, report = p.stdout.splitlines()
    assert victim.read_text() == "precious\n"
    assert mode == "0o700"
    assert not os.path.exists(folder), "removed at exit"
    assert report.split() == ["builtin:paper-circle", "builtin:robots/p3at.urdf"]
    # Nothing is left in TMPDIR but the victim and the planted folder.
    left = {x.name for x in tmp_path.iterdir()} - {"victim.txt"}
    assert len(left) == 1 and left.pop().startswith("skidlab-py-0.1.0-"), left


# --- D10: messages name the Python keyword ---------------------------------------------------

def test_messages_name_the_keyword():
    # Probe D10: `duration_s=0` gave "invalid value `0` for `--duration`".
    for kw, flag in [({"duration_s": 0}, "duration_s"), ({"mu": -1}, "mu"),
                     ({"mu_belief": 0}, "mu_belief"), ({"speed_m_s": -1}, "speed_m_s"),
                     ({"terrain": "lava"}, "terrain"), ({"wheel_radius_m": -1.0},
                                                          "wheel_radius_m")]:
        with pytest.raises(skidlab.InputError, match=f"`{flag}`") as ei:
            skidlab.run(str(SCENARIO), plant="reduced", controller="robust", **kw)
        assert "`--" not in str(ei.value).split("(")[0], str(ei.value)
    with pytest.raises(TypeError, match="plant"):
        skidlab.run(str(SCENARIO), plant=None)
    with pytest.raises(TypeError, match="name"):
        skidlab.run(str(SCENARIO), plant="reduced", controller=lambda o: (0, 0), name=5)
