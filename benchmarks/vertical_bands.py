"""Where a test's vertical and lateral gap lies in frequency: for independent benchmark cases, the RMS (g) of each
Y and Z acceleration of the test, of the Drake model at the stated conditions, and of their difference, in the
diagnoser's bands (0-5, 5-20, 20-60 Hz; validation.BANDS_HZ) over the interval of evaluation, processed as the
diagnoser processes them. docs/diagnosis.md, "The suspension in the Monte Carlo".

    python benchmarks/vertical_bands.py OUT CASE [CASE ...]

OUT is a `railcrash gap-benchmark --generator independent --budget reduced` folder (its tests and cache).
"""
import argparse
import math
from pathlib import Path

import numpy as np

from drake_railcrash.cli.diagnose import budget_options
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose.attribution import make_target
from drake_railcrash.diagnose.stations import read_description
from drake_railcrash.diagnose.validation import band_split
from drake_railcrash.io.isomme import read_test
from drake_railcrash.synthetic import independent as ind
from drake_railcrash.synthetic.independent_benchmark import _generated, stated_scenario
from drake_railcrash.units import G0


def _rms_g(bands):
    return " ".join(f"{math.sqrt(float(np.mean(b ** 2))) / G0:6.3f}" for b in bands)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("cases", nargs="+")
    a = ap.parse_args(argv)
    opts = budget_options(DiagnoseOptions(eval_s=0.25, cache_dir=str(a.out / "cache"), report=False), "reduced")
    cases = {c["id"]: c for c in ind.benchmark_cases(3)}
    for cid in a.cases:
        g = _generated(a.out, cases[cid])
        sc = stated_scenario(g["scenario"], g["description"])
        T = make_target(read_test(g["test"]), sc, opts, read_description(g["description"]))
        sim = T.simulate(sc, {}, opts)
        ans = g["answer"]
        print(f"{cid}: hidden {ans['effect']}" + (f" ({ans['hidden_change']})" if ans.get("hidden_change") else "")
              + "; g RMS in 0-5, 5-20, 20-60 Hz")
        for c in T.codes:
            if c[12:14] != "AC" or c[14] == "X":
                continue
            y = T.p.y[c]
            s = sim.y[c][:len(y)]
            print(f"  {c}  test {_rms_g(band_split(y, opts.rate_hz))}   model {_rms_g(band_split(s, opts.rate_hz))}"
                  f"   model - test {_rms_g(band_split(s - y, opts.rate_hz))}")


if __name__ == "__main__":
    main()
