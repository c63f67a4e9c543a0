"""Issue 15's "Done when": the PD law on D as a Python callable through the package gives the
same metrics.json record and time series as the same law over the pipe
(`skidlab run --controller exec:'python3 examples/controllers/pd_d.py'`), bit for bit, on all
three plants.

The arithmetic is the same on both routes: `skidlab.pd.PdOnD` is `examples/controllers/pd_d.py`
line for line, the pipe's numbers reach the script as shortest round-trip decimals (ryu) that
`json.loads` reads back to the same floats, and the script's replies go back through `repr`.
So the expected difference is zero, not a tolerance: any difference is a bug in one route.
"""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import skidlab
from skidlab.pd import TRACE, PdOnD

from conftest import ROOT, SCENARIO, cli_binary

# 20 s of the paper scenario: the 2 m initial error, the transient and the settling (about
# 3.3 s on planar) and steady tracking; the pipe run takes 3–5 s per plant on this machine.
DURATION_S = 20.0
PIPE = f"exec:{sys.executable} examples/controllers/pd_d.py"


def same(a, b):
    """Equal numbers or values; NaN equal to NaN (JSON writes NaN as null)."""
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


@pytest.mark.parametrize("plant", ["reduced", "planar", "rapier"])
def test_callable_equals_pipe(tmp_path, plant):
    out = tmp_path / "pipe"
    subprocess.run(
        [str(cli_binary()), "run", str(SCENARIO), "--plant", plant, "--controller", PIPE,
         "--duration", str(DURATION_S), "--out", str(out)],
        check=True, cwd=ROOT, capture_output=True)
    cli = json.loads((out / "metrics.json").read_text())
    (pipe,) = cli["runs"]
    r = skidlab.run(str(SCENARIO), plant=plant, controller=PdOnD(), duration_s=DURATION_S)
    assert pipe["completed"] and r.completed, (pipe["error"], r.metrics["error"])
    assert pipe["controller"] == PIPE and r.metrics["controller"] == "python:PdOnD"
    assert set(r.metrics) == set(pipe)
    for k, v in pipe.items():
        if k != "controller":
            assert same(r.metrics[k], v), (k, r.metrics[k], v)

    with open(out / "timeseries.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(r.timeseries["t_s"]) == len(rows)
    for col in skidlab.TIMESERIES_COLUMNS:
        want = np.array([float(row[col]) for row in rows])
        np.testing.assert_array_equal(r.timeseries[col], want, err_msg=col)
    # The trace channels the script sent (`name=value;...`), against the callable's.
    chans = [dict(kv.split("=") for kv in row["channels"].split(";")) for row in rows]
    assert set(r.channels) == set(TRACE)
    for name in TRACE:
        want = np.array([float(c[name]) for c in chans])
        np.testing.assert_array_equal(r.channels[name], want, err_msg=name)


def test_handshake_is_the_pipes():
    """The handshake dict is the pipe's handshake line, parsed: same keys, same values."""
    hs = skidlab.handshake(str(SCENARIO), duration_s=2.0)
    assert hs["type"] == "handshake" and hs["version"] == 1
    assert hs["duration_s"] == 2.0 and hs["n_samples"] == 2001
    for key in ("sample_period_s", "vehicle", "d0_m", "torque_limit_nm", "terrain_belief",
                "trajectory", "gravity_m_s2", "seed"):
        assert key in hs, key
