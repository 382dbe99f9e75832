"""Where the held-out gap lies: per channel of each case's held-out test, the gap before and after the verdict's
effect (attribution.Target.gap_by_channel), the test's energy and the baseline's residual energy over the noise
floor, and whether the verdict explained the channel in the fit. The held-out shrinkage of the benchmarks is
1 - sum(after) / sum(before) over all channels; this shows which channels decide it.

    python benchmarks/holdout_channels.py OUT --cases ind-001 ind-046 [--seeds 3]

OUT: a folder of the independent benchmark's cases (generated there if missing; its cache is used and filled),
diagnosed blind at `--budget reduced` as benchmarks/format_robustness.py does. Prints a table per case and writes
OUT/holdout_channels.json.

    python benchmarks/holdout_channels.py --summary benchmarks/holdout_channels.json

prints, per case of such a file, the gaps summed by kind: longitudinal accelerations, vertical accelerations, and
the channels whose test energy is under LOW_ENERGY noise floors (docs/diagnosis.md, "Where the held-out gap lies").
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_railcrash.cli.diagnose import budget_options
from drake_railcrash.cluster import start_cluster
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose.attribution import make_target
from drake_railcrash.io.atomic import write_text
from drake_railcrash.io.isomme import read_test
from drake_railcrash.io.jsonsafe import finite
from drake_railcrash.synthetic import independent as ind
from drake_railcrash.synthetic.independent_benchmark import _generated, diagnose_case, stated_scenario

LOW_ENERGY = 3.0


def channel_rows(row, target):
    """[(channel, gap before, gap after, E/N, S0/N, explained)] of a diagnosed case's held-out test."""
    h = row["holdout"]
    out = []
    for c, v in h["by_channel"].items():
        N = target.noise.get(c) or 0.0
        E = target.energy[c]
        S0 = v["gap_before"] * E + N
        out.append((c, v["gap_before"], v["gap_after"], E / N if N else None, S0 / N if N else None,
                    c in h["explained_channels"]))
    return out


def summary(result):
    """{case: {kind: (sum of gaps before, after, channels)}} of a holdout_channels.json's contents."""
    kinds = {"all channels": lambda c: True,
             "longitudinal accelerations": lambda c: c["channel"][12:15] == "ACX",
             "vertical accelerations": lambda c: c["channel"][12:15] == "ACZ",
             f"test energy under {LOW_ENERGY:g} noise floors":
                 lambda c: c["energy_over_noise"] is not None and c["energy_over_noise"] < LOW_ENERGY}
    out = {}
    for cid, r in result.items():
        out[cid] = {k: (sum(c["gap_before"] for c in r["channels"] if f(c)),
                        sum(c["gap_after"] for c in r["channels"] if f(c)),
                        sum(1 for c in r["channels"] if f(c))) for k, f in kinds.items()}
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?")
    p.add_argument("--cases", nargs="+")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--summary", metavar="JSON", help="print the sums by kind of a holdout_channels.json")
    a = p.parse_args(argv)
    if a.summary:
        result = json.loads(Path(a.summary).read_text())
        for cid, kinds in summary(result).items():
            print(f"{cid} {result[cid]['truth']}: held-out shrinkage {100 * result[cid]['shrinkage']:.0f}%")
            for k, (g0, g1, n) in kinds.items():
                print(f"  {k} ({n} channels): {g0:.3g} -> {g1:.3g}")
        return
    if not a.out or not a.cases:
        p.error("OUT and --cases are needed unless --summary is given")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = {c["id"]: c for c in ind.benchmark_cases(a.seeds)}
    unknown = [c for c in a.cases if c not in cases]
    if unknown:
        sys.exit(f"holdout_channels.py: --cases: {unknown[0]} is not a case of the independent benchmark")
    opts = budget_options(DiagnoseOptions(cache_dir=str(out / "cache"), report=False), "reduced")
    result = {}
    with start_cluster(None, 2, out / ".dask") as cluster:
        for n, cid in enumerate(a.cases, 1):
            g = _generated(out, cases[cid]) or ind.generate_case(cases[cid], out)
            row = diagnose_case(g, opts, cluster.client)
            target = make_target(read_test(g["holdout"]), stated_scenario(g["scenario"], g["holdout_description"]),
                                 opts)
            rows = channel_rows(row, target)
            h = row["holdout"]
            print(f"[{n}/{len(a.cases)}] {cid} truth {row['truth']} verdict {row['verdict']}: held-out shrinkage "
                  f"{100 * h['shrinkage']:.0f}% (explained channels {100 * h['shrinkage_explained_channels']:.0f}%)",
                  flush=True)
            print(f"  {'channel':16s} {'gap before':>10s} {'after':>10s} {'E/N':>10s} {'S0/N':>10s} explained")
            for c, g0, g1, en, sn, x in rows:
                print(f"  {c:16s} {g0:10.3g} {g1:10.3g} {en if en is None else format(en, '10.3g'):>10} "
                      f"{sn if sn is None else format(sn, '10.3g'):>10} {'yes' if x else ''}")
            result[cid] = {"truth": row["truth"], "verdict": row["verdict"], "shrinkage": h["shrinkage"],
                           "shrinkage_explained_channels": h["shrinkage_explained_channels"],
                           "channels": [dict(zip(("channel", "gap_before", "gap_after", "energy_over_noise",
                                                  "baseline_residual_over_noise", "explained"), r)) for r in rows]}
            write_text(out / "holdout_channels.json", json.dumps(finite(result), indent=1))


if __name__ == "__main__":
    main()
