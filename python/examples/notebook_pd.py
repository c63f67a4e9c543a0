"""Notebook-style example: a PD law on D written in Python, run on skidlab's planar plant,
its tracking error plotted against time (matplotlib optional).

    pip install ./python matplotlib
    python python/examples/notebook_pd.py [--plant planar] [--duration 30] [--out pd.png]
"""

import argparse
import math

import skidlab
from skidlab.pd import PdOnD

# %% Run the PD law (skidlab.pd.PdOnD; any callable obs -> (tau_l, tau_r) works).
ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("--plant", default="planar", help="reduced, planar or rapier")
ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds")
ap.add_argument("--out", default="pd_error.png", help="where to save the figure")
g = ap.parse_args()

pd = PdOnD(kp=4.0, kd=4.0)
res = skidlab.run("paper-circle", plant=g.plant, controller=pd, duration_s=g.duration)
robust = skidlab.run("paper-circle", plant=g.plant, controller="robust", duration_s=g.duration)

# %% The metrics (the keys of metrics.json).
for r in (res, robust):
    m = r.metrics
    print(f"{m['controller']:>14}: rms {m['rms_error_m']:.4f} m, final {m['final_error_m']:.4f} m,"
          f" energy {m['control_energy']:.1f} N^2 m^2 s, completed {m['completed']}")

# %% Error of D against time.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: skipping the plot (pip install matplotlib)")
else:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for r in (res, robust):
        ts = r.timeseries
        ax.semilogy(ts["t_s"], [max(e, 1e-6) for e in ts["error_m"]], label=r.metrics["controller"])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|ζ − ζ*| [m]")
    ax.set_title(f"paper-circle on the {g.plant} plant")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(g.out, dpi=120)
    print(f"saved {g.out}")
    assert not math.isnan(ts["error_m"][-1])
