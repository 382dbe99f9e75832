"""Wall time of diagnosing one single-car test with every candidate effect on 2 cores (target: under 5 minutes).

    python benchmarks/diagnose_time.py [--cold]
A synthetic single-car test (hidden effect: front_face_contact, push-back 500,000 lb) is diagnosed on a 2-worker
local Dask cluster with a fresh simulation cache (cold: the coarse grid is simulated too), including the report (comparison maps, overlays).
"""
import os
import sys
import tempfile
import time
from pathlib import Path

from drake_railcrash.compare.compare import load_test
from drake_railcrash.cluster import start_cluster
from drake_railcrash.diagnose import DiagnoseOptions, diagnose, write_diagnosis
from drake_railcrash.diagnose.intervals import words
from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.synthetic.model_generator import write_synthetic

HIDDEN = 5e5


def main():
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sc = load_scenario("single-car")
        path, _ = write_synthetic(tmp, "t", sc, "front_face_contact", {"pushback_force_lbf": HIDDEN}, seed=11)
        t0 = time.perf_counter()
        with start_cluster(workers=2, scratch=tmp / ".dask") as cluster:
            test = load_test(path, sc)
            d = diagnose(test, sc, None, DiagnoseOptions(cache_dir=str(tmp / "cache")), client=cluster.client)
        t_report = time.perf_counter()
        write_diagnosis(tmp / "d", d, test)
        wall = time.perf_counter() - t0
        print(f"verdict {d.verdict}; {d.timing['simulations']} simulations; grid {d.timing['grid_s']:.0f} s, "
              f"fits {d.timing['fit_s']:.0f} s, diagnosis {d.timing['total_s']:.0f} s, report "
              f"{time.perf_counter() - t_report:.0f} s, total with report {wall:.0f} s "
              f"({'under' if wall < 300 else 'OVER'} the 5 min target); load average {os.getloadavg()[0]:.1f} on "
              f"{os.cpu_count()} cores")
        best = d.best()
        if best is not None and best.intervals:
            print("95% intervals: " + "; ".join(words(k, v) for k, v in best.intervals["parameters"].items())
                  + f" (hidden: pushback_force_lbf = {HIDDEN:g})")
        return 0 if wall < 300 else 1


if __name__ == "__main__":
    sys.exit(main())
