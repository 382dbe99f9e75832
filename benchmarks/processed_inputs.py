"""Whether a change moves what the diagnoser is given: every test of a folder processed as the diagnoser does
(diagnose.signals.process_data: the compared signals and their noise floors), saved, and two such files compared
array by array. Run it under each commit (that commit's package on PYTHONPATH), then compare:

    PYTHONPATH=CLONE_A python benchmarks/processed_inputs.py dump A.npz TESTS
    PYTHONPATH=CLONE_B python benchmarks/processed_inputs.py dump B.npz TESTS
    python benchmarks/processed_inputs.py compare A.npz B.npz

TESTS: a folder of ISO-MME tests (a gap benchmark's OUT/tests). Identical inputs and unchanged simulations give
identical diagnoses (the simulations and the Monte Carlo are deterministic).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def dump(target, tests):
    from drake_railcrash.diagnose.signals import DiagnoseOptions, process_data
    from drake_railcrash.io.isomme import read_test
    out = {}
    for p in sorted(q for q in Path(tests).iterdir() if q.is_dir()):
        d = process_data(read_test(p), DiagnoseOptions())
        out[f"{p.name}|t0"] = np.array([d.t0])
        for k, v in d.y.items():
            out[f"{p.name}|{k}|y"] = v
        for k, v in d.noise.items():
            out[f"{p.name}|{k}|noise"] = np.array([np.nan if v is None else v])
    np.savez(target, **out)
    print(f"{len(out)} arrays from {tests}: {target}")


def compare(a_path, b_path):
    a, b = np.load(a_path), np.load(b_path)
    if set(a.files) != set(b.files):
        print(f"different channels: {sorted(set(a.files) ^ set(b.files))[:5]}")
        return 1
    bad = [k for k in a.files if not np.array_equal(a[k], b[k], equal_nan=True)]
    print(f"{len(a.files)} arrays, {len(bad)} differ" + (f": {bad[:5]}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    cmd, *rest = sys.argv[1:] or ["-h"]
    if cmd == "dump" and len(rest) == 2:
        dump(*rest)
    elif cmd == "compare" and len(rest) == 2:
        sys.exit(compare(*rest))
    else:
        sys.exit(__doc__)
