"""One effect at several parameter values against an independent benchmark test, channel by channel: each
channel's RMS error (test minus simulation, on the diagnoser's processed signals at the stated conditions, no
nuisance fit) and its samples every 20 ms over the first 0.24 s. Shows which channels pull a fitted parameter
away from the truth (docs/diagnosis.md, "Wall friction that sticks", the push-back paragraph).

    python benchmarks/effect_channels.py OUT CASE EFFECT PARAM VALUE [VALUE ...]

OUT is a `railcrash gap-benchmark --generator independent --budget reduced` folder (its cache makes this quick);
the stated model (no effect) is the first column. Accelerations in g, displacements in inches.
"""
import argparse
import math
from pathlib import Path

import numpy as np

from drake_railcrash.cli.diagnose import budget_options
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.synthetic.independent_benchmark import case_target


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("case")
    ap.add_argument("effect", choices=sorted(fx.registry()))
    ap.add_argument("param")
    ap.add_argument("values", type=float, nargs="+")
    a = ap.parse_args(argv)
    out = Path(a.out)
    opts = budget_options(DiagnoseOptions(eval_s=0.25, cache_dir=str(out / "cache"), report=False), "reduced")
    g, sc, T = case_target(out, a.case, opts)
    print(a.case, g["answer"]["effect"], g["answer"].get("parameters"))
    sims = {"stated": T.simulate(sc, {}, opts)}
    for v in a.values:
        s_sc = fx.apply(sc, {a.effect: {a.param: v}})[0]
        sims[f"{v:g}"] = T.simulate(s_sc, {}, opts)
    t = T.p.t
    dt = float(t[1] - t[0])
    for c in T.codes:
        y = T.p.y[c]
        f = 9.80665 if c[12:14] == "AC" else 0.0254
        print(c)
        for k in range(0, 13):
            i = int(round(k * 0.02 / dt))
            if i >= len(y):
                break
            print(f"  t {t[i]:.2f} s: test {y[i] / f:8.2f}   " + "   ".join(
                f"{name} {s.y[c][i] / f:8.2f}" for name, s in sims.items()))
        print("  RMS error: " + "   ".join(
            f"{name} {math.sqrt(float(np.mean((s.y[c][:len(y)] - y) ** 2))) / f:.3f}" for name, s in sims.items()))


if __name__ == "__main__":
    main()
