"""Speed of the Python routes: a Python callable through skidlab.run, and the stepping
interface (Sim.step with dicts, Sim.step_array with tuples), on the analytic plants.

    python3 python/bench_py.py [--duration 100] [--plants reduced,planar] [--out FILE]

Prints one JSON object (and writes it to FILE): samples (or steps) per second for each route
and plant, with the built-in `robust` controller's rate through the same run() for the
overhead, and the two figures of issue 15's targets, each the slower analytic plant's:
`python_callback_samples_per_s` (a run with the PD law on D as a Python callable, dict
replies with trace; target >= 20 000) and `python_step_steps_per_s` (`Sim.step`, dicts, the
PD loop's torques replayed; target >= 50 000). `skidlab bench --python-json FILE` judges them.
"""

import argparse
import json
import os
import sys
import time

# The installed package, not the source folder beside this script (it has no `_native`).
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]

import skidlab  # noqa: E402
from skidlab.pd import PdOnD  # noqa: E402


def rate(n, f):
    t0 = time.perf_counter()
    f()
    return n / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=100.0, help="simulated seconds per run")
    ap.add_argument("--plants", default="reduced,planar")
    ap.add_argument("--scenario", default="paper-circle")
    ap.add_argument("--out", help="also write the JSON to this file")
    g = ap.parse_args()
    out = {"scenario": g.scenario, "duration_s": g.duration}
    sc = g.scenario
    for plant in g.plants.split(","):
        sim = skidlab.Sim(sc, plant=plant, duration_s=g.duration)
        n = sim.n_samples
        res = {"samples": n}
        res["builtin_robust_samples_per_s"] = rate(n, lambda: skidlab.run(
            sc, plant=plant, controller="robust", duration_s=g.duration))
        res["callable_const_samples_per_s"] = rate(n, lambda: skidlab.run(
            sc, plant=plant, controller=lambda o: (0.0, 0.0), duration_s=g.duration))
        res["callable_pd_samples_per_s"] = rate(n, lambda: skidlab.run(
            sc, plant=plant, controller=PdOnD(), duration_s=g.duration))
        res["callable_pd_tuple_samples_per_s"] = rate(n, lambda: skidlab.run(
            sc, plant=plant, controller=PdOnD(trace=False), duration_s=g.duration))

        # The stepping routes replay the torques of the PD law's closed loop, so that the plant
        # does the work of a real run (constant torques would diverge on a long run) and the
        # Python side does nothing but step.
        rec = skidlab.run(sc, plant=plant, controller=PdOnD(trace=False),
                          duration_s=g.duration, timeseries_every=1)
        taus = list(zip(rec.timeseries["tau_l_nm"].tolist(),
                        rec.timeseries["tau_r_nm"].tolist()))[: n - 1]

        def steps_dict():
            sim.reset()
            step = sim.step
            for tl, tr in taus:
                step(tl, tr)

        def steps_array():
            sim.reset_array()
            step = sim.step_array
            for tl, tr in taus:
                step(tl, tr)

        def steps_pd():
            pd = PdOnD(trace=False)
            pd.start(sim.handshake())
            pose = sim.reset()
            step = sim.step
            for _ in range(n - 1):
                pose, _info = step(*pd(pose))

        res["step_dict_steps_per_s"] = rate(len(taus), steps_dict)
        res["step_array_steps_per_s"] = rate(len(taus), steps_array)
        res["step_pd_steps_per_s"] = rate(n - 1, steps_pd)
        out[plant] = {k: (round(v) if isinstance(v, float) else v) for k, v in res.items()}
    analytic = [out[p] for p in ("reduced", "planar") if p in out]
    if analytic:
        out["python_callback_samples_per_s"] = min(x["callable_pd_samples_per_s"] for x in analytic)
        out["python_step_steps_per_s"] = min(x["step_dict_steps_per_s"] for x in analytic)
    text = json.dumps(out, indent=2)
    print(text)
    if g.out:
        os.makedirs(os.path.dirname(os.path.abspath(g.out)), exist_ok=True)
        with open(g.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
