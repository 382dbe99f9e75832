"""The test conditions a diagnosis scales (diagnose/conditions.py): for a collision every vehicle type's mass, every
end type's crush scale and the moving consist's speed; for the wall model exactly the keys and draws it had before
collisions were accepted (the nuisance fit and the validation Monte Carlo re-implemented here from their stated
forms)."""
import numpy as np
import pytest

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import conditions
from drake_railcrash.diagnose.attribution import nuisance_scenario
from drake_railcrash.diagnose.signals import DiagnoseOptions
from drake_railcrash.diagnose.validation import input_samples


def test_a_collision_scales_every_vehicle_type_end_type_and_the_moving_speed():
    sc = load_scenario("train-to-train-2006-cem")
    assert conditions.mass_sections(sc) == ["cab_car", "coach", "locomotive", "freight_car"]
    ends = {getattr(sc, r).front_end for r in conditions.mass_sections(sc)} | \
        {getattr(sc, r).rear_end for r in conditions.mass_sections(sc)}
    assert {k.split(".")[0] for k in conditions.crush_keys(sc)} == ends
    assert "cem_end.crush_scale" in conditions.crush_keys(sc)
    n = nuisance_scenario(sc, {"speed_scale": 1.02, "mass_scale": 0.97})
    assert n.collision.moving_speed_mph == pytest.approx(31.0 * 1.02)
    assert n.collision.standing_speed_mph == 0.0
    for role in conditions.mass_sections(sc):
        assert getattr(n, role).total_mass_lbm == pytest.approx(0.97 * getattr(sc, role).total_mass_lbm)
    wall = load_scenario("cem-single-car")              # a collision into the wall: the wall is no vehicle
    assert conditions.mass_sections(wall) == ["cab_car"]


def test_a_collisions_monte_carlo_draws_each_condition_within_three_sigma():
    sc = load_scenario("train-to-train-2006-cem")
    opts = DiagnoseOptions(mc_samples=40, speed_sd=0.01, mass_sd=0.02, crush_sd=0.05)
    draws = input_samples(sc, opts)
    speed = np.array([d.collision.moving_speed_mph for d in draws]) / 31.0 - 1.0
    coach = np.array([d.coach.total_mass_lbm for d in draws]) / sc.coach.total_mass_lbm - 1.0
    cem = np.array([d.cem_end.crush_scale for d in draws]) - 1.0
    for x, sd in ((speed, 0.01), (coach, 0.02), (cem, 0.05)):
        assert np.all(np.abs(x) <= 3 * sd + 1e-12) and x.std() > 0.5 * sd
    assert np.corrcoef(coach, cem)[0, 1] ** 2 < 0.25      # drawn apart, not one factor


@pytest.mark.parametrize("name", ["single-car", "two-car"])
def test_the_wall_models_nuisance_and_monte_carlo_are_unchanged(name):
    sc = load_scenario(name)
    n = nuisance_scenario(sc, {"speed_scale": 1.03, "mass_scale": 0.98})
    assert n.consist.speed_mph == pytest.approx(1.03 * sc.consist.speed_mph)
    assert n.car.total_mass_lbm == pytest.approx(0.98 * sc.car.total_mass_lbm)
    if sc.consist.cars > 1:
        assert n.trailing_car.total_mass_lbm == pytest.approx(0.98 * sc.trailing_car.total_mass_lbm)
    if sc.consist.trailing_speed_mph >= 0:
        assert n.consist.trailing_speed_mph == pytest.approx(1.03 * sc.consist.trailing_speed_mph)
    opts = DiagnoseOptions(mc_samples=5, speed_sd=0.01, mass_sd=0.02, crush_sd=0.05)
    rng = np.random.default_rng(opts.mc_seed)
    for d in input_samples(sc, opts):
        z = np.clip(rng.standard_normal(6), -3.0, 3.0)
        assert d.consist.speed_mph == pytest.approx(sc.consist.speed_mph * (1 + 0.01 * z[0]), rel=1e-12)
        assert d.car.total_mass_lbm == pytest.approx(sc.car.total_mass_lbm * (1 + 0.02 * z[1]), rel=1e-12)
        if sc.consist.cars > 1:
            assert d.trailing_car.total_mass_lbm == pytest.approx(sc.trailing_car.total_mass_lbm * (1 + 0.02 * z[2]),
                                                                  rel=1e-12)
        for i, k in enumerate(("draft_sill_scale", "side_sill_scale", "roof_sill_scale")):
            assert getattr(d.crush, k) == pytest.approx(getattr(sc.crush, k) * (1 + 0.05 * z[3 + i]), rel=1e-12)


@pytest.mark.parametrize("name", ["single-car", "two-car"])
def test_the_wall_monte_carlo_draws_each_car_bodys_inertias_and_cg_height(name):
    """Thesis 3.2.4: the shake test's inertias ~50% above the model's (2 sigma of the log at the default 0.2) and
    its CG 0.3 to 7.3 in above; the three inertias scale together, each car apart."""
    sc = load_scenario(name)
    opts = DiagnoseOptions(mc_samples=60)
    draws = input_samples(sc, opts)
    cars = ["car"] + (["trailing_car"] if sc.consist.cars > 1 else [])
    logs, shifts = {}, {}
    for c in cars:
        base = getattr(sc, c)
        r = np.array([[getattr(getattr(d, c), f"body_{a}_inertia_scale") / getattr(base, f"body_{a}_inertia_scale")
                       for a in ("roll", "pitch", "yaw")] for d in draws])
        assert np.allclose(r, r[:, :1], rtol=1e-12)
        logs[c] = np.log(r[:, 0])
        shifts[c] = np.array([getattr(d, c).body_cg_shift_in - base.body_cg_shift_in for d in draws])
        for x, sd in ((logs[c], opts.inertia_sd), (shifts[c], opts.cg_sd_in)):
            assert np.all(np.abs(x) <= 3 * sd + 1e-12) and 0.7 * sd < x.std() < 1.3 * sd
        assert np.corrcoef(logs[c], shifts[c])[0, 1] ** 2 < 0.25
    if len(cars) > 1:
        assert np.corrcoef(logs["car"], logs["trailing_car"])[0, 1] ** 2 < 0.25
    off = input_samples(sc, DiagnoseOptions(mc_samples=3, inertia_sd=0.0, cg_sd_in=0.0))
    for d in off:
        for c in cars:
            assert getattr(d, c).body_pitch_inertia_scale == getattr(sc, c).body_pitch_inertia_scale
            assert getattr(d, c).body_cg_shift_in == getattr(sc, c).body_cg_shift_in


@pytest.mark.parametrize("name", ["single-car", "two-car"])
def test_the_wall_monte_carlo_draws_the_suspension_apart_from_the_rest(name):
    """Thesis 3.2: the suspension's stiffness and damping are estimates. Each of the four scales is log-normal at
    suspension_sd, uncorrelated with the others; drawn from its own stream, so the speed, mass, crush and body draws
    are those of a Monte Carlo without it, and suspension_sd = 0 leaves the suspension as stated."""
    from drake_railcrash.diagnose.conditions import SUSPENSION_KEYS, _get
    sc = load_scenario(name)
    opts = DiagnoseOptions(mc_samples=60)
    draws = input_samples(sc, opts)
    logs = np.log([[_get(d, k) / _get(sc, k) for k in SUSPENSION_KEYS] for d in draws])
    assert np.all(np.abs(logs) <= 3 * opts.suspension_sd + 1e-12)
    assert np.all((0.7 * opts.suspension_sd < logs.std(axis=0)) & (logs.std(axis=0) < 1.3 * opts.suspension_sd))
    assert np.max(np.abs(np.corrcoef(logs.T) - np.eye(len(SUSPENSION_KEYS)))) < 0.5
    plain = input_samples(sc, DiagnoseOptions(mc_samples=60, suspension_sd=0.0))
    for d, p in zip(draws, plain):
        assert all(_get(p, k) == _get(sc, k) for k in SUSPENSION_KEYS)
        assert p.consist.speed_mph == d.consist.speed_mph and p.car.total_mass_lbm == d.car.total_mass_lbm
        assert p.car.body_pitch_inertia_scale == d.car.body_pitch_inertia_scale
        assert p.crush.side_sill_scale == d.crush.side_sill_scale
