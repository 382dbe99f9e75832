"""Candidate effects (drake_railcrash.diagnose.effects): every effect's null parameters reproduce the baseline bit for bit;
declarations are consistent (the elastic car body's axial mode: tests/model/test_flexibility.py)."""

import numpy as np
import pytest

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.errors import InputError
from drake_railcrash.pipeline import run
from drake_railcrash.results.summary import summary as run_summary

pytestmark = pytest.mark.slow

REQUIRED = {"coupler_slack", "coupler_damping", "front_face_contact", "carbody_flexibility", "strain_rate_crush",
            "suspension_tuning", "wall_friction", "lateral_offset"}
DUR = 0.12


@pytest.fixture(scope="module")
def baselines():
    out = {}
    for name in ("single-car", "two-car"):
        sc = load_scenario(name, {"simulation.duration_s": DUR})
        res, _ = run(sc)
        out[name] = (sc, res)
    return out


def test_registry_has_the_required_effects_with_units_and_bounds():
    reg = fx.registry()
    assert REQUIRED <= set(reg)
    for e in reg.values():
        assert 1 <= len(e.parameters) <= 3
        for p in e.parameters:
            assert p.lo < p.hi
            assert p.null is None or p.lo <= p.null <= p.hi
            assert abs(p.from_unit(p.to_unit(0.5 * (p.lo + p.hi))) - 0.5 * (p.lo + p.hi)) < 1e-9 * (p.hi - p.lo)
        assert e.changes and e.description


@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_null_parameters_reproduce_the_baseline_bit_for_bit(name, baselines):
    eff = fx.get(name)
    scen = "two-car" if name.startswith("coupler") else "single-car"
    base_sc, base = baselines[scen]
    sc, extra = fx.apply(base_sc, {name: eff.null})
    res, _ = run(sc, hooks=extra)
    assert res.run.x.shape == base.run.x.shape
    assert np.array_equal(res.run.x, base.run.x)
    assert list(res.run.generalized_forces) == list(base.run.generalized_forces)
    for k in base.run.generalized_forces:
        assert np.array_equal(res.run.generalized_forces[k], base.run.generalized_forces[k])
        assert np.array_equal(res.run.diagnostics[k].data, base.run.diagnostics[k].data)


NON_NULL = {"coupler_slack": {"slack_in": 3.0}, "coupler_damping": {"added_damping_lbf_s_per_ft": 2e5},
            "strain_rate_crush": {"rate_coefficient": 0.1}, "lateral_offset": {"lateral_offset_ft": 0.5},
            "suspension_tuning": {"vertical_stiffness_scale": 0.4, "vertical_damping_scale": 2.5},
            "front_face_contact": {"pushback_force_lbf": 3.5e5},
            "carbody_flexibility": {"frequency_hz": 20.0, "damping_ratio": 0.1},
            "wall_friction": {"friction_coefficient": 0.3}}


def test_every_effect_has_a_non_null_case():
    assert set(NON_NULL) == set(fx.registry())


@pytest.fixture(scope="module")
def changed(baselines):
    out = {}
    for name, params in NON_NULL.items():
        scen = "two-car" if name.startswith("coupler") else "single-car"
        sc, extra = fx.apply(baselines[scen][0], {name: params})
        out[name] = run(sc, hooks=extra)
    return out


@pytest.mark.parametrize("name", sorted(NON_NULL))
def test_non_null_parameters_change_the_run(name, changed, baselines):
    scen = "two-car" if name.startswith("coupler") else "single-car"
    base = baselines[scen][1]
    res, _ = changed[name]
    assert not np.array_equal(res.run.x, base.run.x)


def test_effects_change_what_they_model(changed, baselines):
    """Each effect moves the quantity it stands for (thesis 5.3, 6.3, 7.2): face contact the lead end's vertical
    motion, the elastic body the accelerometer's peak (it rings), wall friction the lead end's vertical sliding."""
    def vertical(s):
        return s["cars"][0]["front_end_max_vertical_in"]
    _, base = baselines["single-car"]
    base_s = run_summary(base)
    assert vertical(changed["front_face_contact"][1]) > vertical(base_s) + 1.0
    assert changed["carbody_flexibility"][1]["peak_force_ma_lbf"] > 1.1 * base_s["peak_force_ma_lbf"]
    assert vertical(changed["wall_friction"][1]) < 0.5 * vertical(base_s)


def test_bad_parameters_are_input_errors():
    with pytest.raises(InputError, match="coupler_slack.slack_in"):
        fx.apply(load_scenario("two-car"), {"coupler_slack": {"slack_in": 99.0}})
    with pytest.raises(InputError, match="unknown parameter"):
        fx.apply(load_scenario("two-car"), {"coupler_slack": {"slack_ft": 1.0}})
    with pytest.raises(InputError, match="unknown effect"):
        fx.get("warp_drive")
    assert fx.parse_sets(["coupler_slack.slack_in=2"]) == {"coupler_slack": {"slack_in": 2.0}}
