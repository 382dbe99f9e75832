"""The velocity change of every lead-car longitudinal acceleration over the strike (processing.preprocess.
strike_velocity_change) on a folder of tests, and how many of them reversed_x_notes names: the range the
threshold (REVERSED_DV) is set against.

    python benchmarks/strike_sign.py TESTS
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from drake_railcrash import units as u
from drake_railcrash.diagnose.signals import DiagnoseOptions, process_data
from drake_railcrash.io.isomme import read_test
from drake_railcrash.processing.preprocess import reversed_x_notes, strike_velocity_change


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("tests")
    a = p.parse_args(argv)
    dvs, named, n = [], 0, 0
    for folder in sorted(q for q in Path(a.tests).iterdir() if q.is_dir()):
        data = read_test(folder)
        t0 = process_data(data, DiagnoseOptions(), floors=False).t0
        dvs += [v for ch in data.channels.values() if (v := strike_velocity_change(ch, t0)) is not None]
        named += len(reversed_x_notes(data, t0))
        n += 1
    dvs = np.array(dvs) / u.MPH
    print(f"{n} tests, {dvs.size} lead-car longitudinal accelerations: velocity change over the strike "
          f"{dvs.min():.3g} to {dvs.max():.3g} mph (median {np.median(dvs):.3g}); tests named as reversed: {named}")


if __name__ == "__main__":
    main()
