"""Records that start at contact, on a folder of tests that have a pre-impact segment (a gap benchmark's OUT/tests):
each record cut at time zero, then (1) whether processing.preprocess.static_gravity finds gravity's -1 g in each
vertical acceleration, and in the same channel with 1 g added (its kinematic reading, which it must not), and (2)
the noise variance from the sample-to-sample differences after time zero (preprocess.difference_sigma) over the
pre-impact variance, per channel kind.

    python benchmarks/contact_records.py TESTS [--first N]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from drake_railcrash import units as u
from drake_railcrash.diagnose.signals import DiagnoseOptions, process_data
from drake_railcrash.io.channels import Channel
from drake_railcrash.io.isomme import read_test
from drake_railcrash.processing.preprocess import difference_sigma, static_gravity


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("tests")
    p.add_argument("--first", type=int, default=30, help="the first N tests (sorted by name; default 30)")
    a = p.parse_args(argv)
    folders = sorted(q for q in Path(a.tests).iterdir() if q.is_dir())[: a.first]
    found = missed = false = 0
    ratios = {}
    for folder in folders:
        data = read_test(folder)
        t0 = process_data(data, DiagnoseOptions()).t0
        for code, ch in data.channels.items():
            k = max(0, int(np.searchsorted(ch.time, t0)) - 1)
            cut = Channel(code, "", ch.unit, ch.time[k], ch.dt, ch.values[k:])
            if code[12:15] == "ACZ":
                hit = static_gravity(cut, t0)
                found, missed = found + hit, missed + (not hit)
                false += static_gravity(Channel(code, "", ch.unit, cut.t0, ch.dt, cut.values + u.G0), t0)
            pre = ch.values[ch.time < t0 - 2e-3]
            ratios.setdefault(code[6:8] + " " + code[12:15], []).append(
                difference_sigma(ch.values[ch.time >= t0]) ** 2 / float(np.var(pre)))
    print(f"{len(folders)} tests: vertical accelerations cut at time zero: gravity found in {found} of "
          f"{found + missed}; in their kinematic versions in {false}")
    print("noise variance from the differences / pre-impact variance:")
    for key, v in sorted(ratios.items()):
        print(f"  {key}: {len(v)} channels, median {np.median(v):.2f}, range {np.min(v):.2f}-{np.max(v):.2f}")


if __name__ == "__main__":
    main()
