"""The single car into the wall over a range of wall friction coefficients: how the friction law behaves.

    python benchmarks/wall_friction_sweep.py [--values 0 0.02 0.05 0.1 0.2 0.4 0.7] [--set key=value ...]

Per coefficient: the largest tangential force over mu F_n, the sign changes of the vertical friction force while
the coupler touches the wall (a chattering law changes sign nearly every step), the peak vertical friction force,
and how far the coupler sphere's centre moves vertically while it touches (sliding on the wall). Runs on any commit
(it reads only the wall impact's logged diagnostics and the plant state).
"""
from __future__ import annotations

import argparse

import numpy as np

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.model.builder import make_consist_diagram
from drake_railcrash.sim.simulate import simulate


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--values", type=float, nargs="+", default=[0.0, 0.02, 0.05, 0.1, 0.2, 0.4, 0.7])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    extra = {}
    for kv in a.set:
        k, _, v = kv.partition("=")
        extra[k] = float(v) if v.replace(".", "", 1).replace("e-", "", 1).isdigit() else v
    print(f"{'mu':>5} {'max|Ft|/(mu Fn)':>16} {'Fz sign changes':>16} {'peak |Fz| (lbf)':>16} "
          f"{'slide (in)':>11}")
    for mu in a.values:
        m = make_consist_diagram(load_scenario("single-car", {"impact.friction": mu, **extra}))
        log = simulate(m)
        d = log.diagnostics["impact"]
        fn, fy, fz = d["coupler.force_N"], d["coupler.fy_N"], d["coupler.fz_N"]
        on = fn > 1e4
        pts = m.systems["impact"].points
        z = np.array([pts.evaluate(log.x[:, k])[0][0][2] for k in np.flatnonzero(on)])
        ratio = float(np.max(np.hypot(fy[on], fz[on]) / (mu * fn[on]))) if mu else 0.0
        flips = int(np.sum(np.diff(np.sign(fz[on])) != 0)) if mu else 0
        print(f"{mu:5.2f} {ratio:16.3f} {flips:16d} {np.abs(fz).max() / 4.4482216:16.3g} "
              f"{np.ptp(z) / 0.0254:11.3f}", flush=True)


if __name__ == "__main__":
    main()
