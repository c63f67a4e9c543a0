"""More edges of the bindings found by the Python probe (2026-12-24, /tmp/probe/py/REPORT.md):
the interpreter lock and Ctrl-C during a run in a worker thread (D3), Sim timestamps and
message numbers (D11), the docs' example (D12), the gym environment's odds (D13), many trace
channels (D14)."""

import copy
import math
import pickle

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
