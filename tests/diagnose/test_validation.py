"""The validation uncertainty (diagnose.validation, ASME V&V 20) on signals whose uncertainties are known by
construction: a Richardson estimate from two step sizes of a first-order error, a Monte Carlo spread of a known
standard deviation, white measurement noise; and the acceptance rule that a candidate counts only for what it
removes beyond u_val."""
import math

import numpy as np
import pytest

from drake_railcrash.diagnose.attribution import Target, removal_ratio
from drake_railcrash.diagnose.signals import DiagnoseOptions, ProcessedSignals
from drake_railcrash.diagnose.validation import Validation, derived, where_unexplained

RATE = 1000.0
CODE = "10VEHCCG0000ACX"


def _target(y, noise_var):
    t = np.arange(y.size) / RATE
    p = ProcessedSignals(t, {CODE: y}, {CODE: noise_var}, 0.0, detect=CODE)
    return Target(processed=p, opts=DiagnoseOptions())


class _Scenario:
    class consist:
        speed_mph = 15.0

    class collision:
        enabled = False


def _signals():
    t = np.arange(301) / RATE
    exact = -80.0 * np.sin(np.pi * t / 0.15) * (t < 0.15)
    return t, exact


def test_numerical_part_is_the_richardson_error_of_a_first_order_step():
    t, exact = _signals()
    c = 50.0
    s_h, s_h2 = exact + c * 2e-4 * np.cos(40 * t), exact + c * 1e-4 * np.cos(40 * t)
    tgt = _target(exact, 0.0)
    v = Validation(tgt, {CODE: s_h}, {CODE: s_h2}, [], _Scenario, DiagnoseOptions())
    assert np.allclose(v.u_num[CODE], np.abs(s_h - exact), atol=1e-12)


def test_input_part_is_the_monte_carlo_spread_and_measurement_the_noise():
    t, exact = _signals()
    rng = np.random.default_rng(1)
    samples = [{CODE: exact * (1 + 0.05 * z)} for z in rng.standard_normal(400)]
    tgt = _target(exact, 0.3 ** 2)
    v = Validation(tgt, {CODE: exact}, {CODE: exact}, samples, _Scenario, DiagnoseOptions())
    k = np.argmax(np.abs(exact))
    assert v.u_input[CODE][k] == pytest.approx(0.05 * abs(exact[k]), rel=0.1)
    assert v.u_d[CODE] == pytest.approx(0.3)
    U = v.energy()[CODE]
    n = tgt.n_eff[CODE]
    assert U["measurement"] == pytest.approx(n * 0.09)
    assert U["total"] == pytest.approx(U["numerical"] + U["input"] + U["measurement"])
    rows = {r["quantity"]: r for r in v.derived_table({CODE: exact})}
    assert rows["peak"]["u_input"] == pytest.approx(0.05 * 80.0, rel=0.12)
    assert rows["peak"]["E"] == 0.0
    dv = float(np.trapz(exact, dx=1 / RATE))
    assert derived(CODE, exact, 1 / RATE)["delta_v"] == pytest.approx(dv)
    assert dv == pytest.approx(-80 * 2 * 0.15 / math.pi, rel=0.01)


def test_phase_band_cells_locate_a_gap_and_the_acceptance_rule():
    t, exact = _signals()
    tgt = _target(exact, 0.01)
    rng = np.random.default_rng(2)
    samples = [{CODE: exact * (1 + 0.01 * z)} for z in rng.standard_normal(30)]
    v = Validation(tgt, {CODE: exact}, {CODE: exact}, samples, _Scenario, DiagnoseOptions())
    ring = exact + 8.0 * np.sin(2 * np.pi * 40 * t) * (t > 0.2)
    d = v.to_dict({"baseline": {CODE: ring}})
    where = where_unexplained(d)
    top = where[0]
    assert top["kind"] == "phase x band" and top["band_hz"] == [20.0, 60.0]
    assert top["phase"] == "unloading and rebound"
    assert top["ratio"] > 3
    assert "40" not in top["channel"]
    tgt.U = {CODE: v.energy()[CODE]["total"]}
    S_base = {CODE: tgt.n_eff[CODE] * float(np.mean((ring - exact) ** 2))}
    small = {CODE: S_base[CODE] - 0.5 * tgt.U[CODE]}
    large = {CODE: S_base[CODE] - 2.0 * tgt.U[CODE]}
    assert removal_ratio(tgt, S_base, small) == pytest.approx(0.5)
    assert removal_ratio(tgt, S_base, large) == pytest.approx(2.0)
