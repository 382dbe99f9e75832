"""Piecewise-linear force-deflection curves read from CSV files (crush springs, draft gears)."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .errors import InputError


def read_curve(path, what, x_col, x_unit, f_col="force_lbf", x_max=1000.0, f_max=1e9):
    """(x, f) in the file's units from a two-column CSV `x_col,f_col` ('#' comment lines allowed), checked: at least
    two points, starting at (0, 0), x strictly increasing, f >= 0, both within physical ranges. Errors name the file,
    the row or column and the reason."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, what, f"cannot read as text: {e}") from None
    rows = [r for r in csv.reader(line for line in text.splitlines() if line.strip() and not line.startswith("#"))]
    if not rows:
        raise InputError(path, what, "empty file")
    head = [h.strip() for h in rows[0]]
    if head != [x_col, f_col]:
        raise InputError(path, "header", f"expected '{x_col},{f_col}', got {','.join(head)!r}")
    xs, fs = [], []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != 2:
            raise InputError(path, f"row {i}", f"expected 2 values, got {len(r)}")
        try:
            x, fv = float(r[0]), float(r[1])
        except ValueError:
            raise InputError(path, f"row {i}", f"not numbers: {r}") from None
        if not (np.isfinite(x) and np.isfinite(fv)):
            raise InputError(path, f"row {i}", "non-finite value")
        xs.append(x)
        fs.append(fv)
    x, fv = np.array(xs), np.array(fs)
    if len(x) < 2:
        raise InputError(path, x_col, "need at least two points")
    if x[0] != 0.0 or fv[0] != 0.0:
        raise InputError(path, x_col, f"the curve must start at 0 {x_unit}, 0 lbf")
    if np.any(np.diff(x) <= 0):
        i = int(np.argmax(np.diff(x) <= 0)) + 1
        raise InputError(path, x_col, f"abscissae must increase strictly (point {i + 1}: {x[i]} after {x[i - 1]})")
    if np.any(fv < 0):
        raise InputError(path, f_col, f"forces must be >= 0 (a {what} never pulls)")
    if x[-1] > x_max:
        raise InputError(path, x_col, f"{x[-1]:g} {x_unit} is out of any physical range (> {x_max:g} {x_unit})")
    if fv.max() > f_max:
        raise InputError(path, f_col, f"force {fv.max():g} lbf is out of any physical range (> {f_max:g} lbf)")
    return x, fv
