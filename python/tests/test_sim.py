"""skidlab.Sim: the stepping interface, and the same loop as skidlab.run."""

import numpy as np
import pytest

import skidlab
from skidlab.pd import PdOnD

from conftest import SCENARIO

NOISY = SCENARIO.with_name("paper-circle-noisy.toml")


def test_reset_step_shapes_and_truth():
    sim = skidlab.Sim(str(SCENARIO), plant="planar", duration_s=0.01)
    assert sim.n_samples == 11
    pose = sim.reset()
    assert pose["k"] == 0 and pose["t_s"] == 0.0
    assert set(pose) == {"type", "k", "t_s", "x_m", "y_m", "theta_rad", "ref"}
    pose, info = sim.step(1.0, 1.0)
    assert pose["k"] == 1 and info["k"] == 1
    for key in ("x_m", "y_m", "theta_rad", "vx_m_s", "vy_m_s", "omega_rad_s", "t_s",
                "error_m", "terminated", "truncated", "reason"):
        assert key in info, key
    assert info["vx_m_s"] > 0.0  # both sides pushed forward
    assert not info["terminated"] and not info["truncated"]
    assert info["error_m"] == pytest.approx(
        np.hypot(info["zeta_x_m"] - info["ref_x_m"], info["zeta_y_m"] - info["ref_y_m"]))
    for _ in range(9):
        pose, info = sim.step(1.0, 1.0)
    assert info["truncated"] and info["done"] and sim.k == 10
    with pytest.raises(skidlab.SimulationError, match="call reset"):
        sim.step(0.0, 0.0)
    with pytest.raises(ValueError):
        sim.reset()
        sim.step(float("nan"), 0.0)


def test_step_before_reset():
    sim = skidlab.Sim(str(SCENARIO), plant="reduced")
    with pytest.raises(skidlab.SimulationError, match="reset"):
        sim.step(0.0, 0.0)


def test_seeded_noise_is_deterministic():
    def episode(seed):
        sim = skidlab.Sim(str(NOISY), plant="reduced", duration_s=0.05)
        poses = [sim.reset(seed=seed)]
        for _ in range(20):
            poses.append(sim.step(0.3, 0.4)[0])
        return [(p["x_m"], p["y_m"], p["theta_rad"]) for p in poses]

    assert episode(3) == episode(3)
    assert episode(3) != episode(4)


def test_stepping_equals_run():
    """A PD law stepped by hand gives the truth of skidlab.run with the same callable."""
    n = 300
    r = skidlab.run(str(SCENARIO), plant="planar", controller=PdOnD(trace=False),
                    duration_s=n * 1e-3, timeseries_every=1)
    sim = skidlab.Sim(str(SCENARIO), plant="planar", duration_s=n * 1e-3)
    pd = PdOnD(trace=False)
    pd.start(sim.handshake())
    pose = sim.reset()
    xs = []
    info = sim.info()
    while True:
        xs.append(info["x_m"])
        if sim.done_reason is not None:
            break
        pose, info = sim.step(*pd(pose))
    np.testing.assert_array_equal(np.array(xs), r.timeseries["x_m"])


def test_bad_inputs():
    with pytest.raises(skidlab.InputError, match="unknown plant"):
        skidlab.Sim(str(SCENARIO), plant="nope")
    with pytest.raises(skidlab.InputError, match="unknown option"):
        skidlab.Sim(str(SCENARIO), plant="planar", nope=1)


def test_out_of_range_seeds_and_counts_are_input_errors():
    # A seed is an integer from 0 to 2**64 - 1 and timeseries_every one from 1: anything else
    # is skidlab.InputError naming the argument, not a raw OverflowError or TypeError.
    sim = skidlab.Sim(str(SCENARIO), plant="reduced")
    for bad in (-1, 2**64, 1.5, True):
        with pytest.raises(skidlab.InputError, match="`seed`"):
            sim.reset(seed=bad)
    for bad in (0, -1, 10**30, 2.0):
        with pytest.raises(skidlab.InputError, match="`timeseries_every`"):
            skidlab.run(str(SCENARIO), plant="reduced", controller="robust",
                        duration_s=0.01, timeseries_every=bad)
    assert sim.reset(seed=2**64 - 1) is not None
