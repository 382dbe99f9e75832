"""The self-benchmark (railcrash gap-benchmark --seeds 5) on some hidden effects only, every candidate still
considered: for re-checking the cases a change to one candidate can move without the hour of the full run. The
cases are those of the full run with the same seeds (benchmarks/gap_benchmark.json), so rows compare one to one.

    python benchmarks/gap_benchmark_subset.py OUT EFFECT [EFFECT ...] [--seeds N] [--none-cases N] [--cache DIR]

(`--seeds 0` runs the no-effect cases alone; name a two-car effect so that they alternate between the single- and
two-car scenarios as in the full run.)

Writes OUT/benchmark.json and OUT/benchmark.md (OUT/benchmark.partial.json as it goes: re-running resumes).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from drake_railcrash.cluster import start_cluster
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.synthetic.benchmark import run_benchmark


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("effects", nargs="+", choices=[e.name for e in fx.select(None)])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--none-cases", type=int, default=5)
    p.add_argument("--cache", default=None, help="simulation cache (default OUT/cache)")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    opts = DiagnoseOptions(cache_dir=a.cache or str(out / "cache"), report=False)
    with start_cluster(None, 2, out / ".dask") as cluster:
        res = run_benchmark(out, a.seeds, a.effects, opts, client=cluster.client, none_cases=a.none_cases,
                            candidates=[e.name for e in fx.select(None)], resume=True)
    pct = lambda v: "-" if v is None else f"{v:.0%}"  # noqa: E731
    print(f"top-1 {pct(res['top1_accuracy'])}, none {pct(res['none_as_none'])}: {out / 'benchmark.md'}")


if __name__ == "__main__":
    main()
