"""A verdict between near-tied candidates is not left to where each fit stopped (diagnose.attribution._break_tie):
on an analytic test whose optimum is known, a two-parameter candidate whose likelihood has a narrow valley between
the coarse grid's levels (a ringing whose frequency goes as the square root of a stiffness scale, over many cycles)
is fitted from its coarse grid as the diagnosis fits it, stops at 3 times the true stiffness and ties with another
candidate that explains the ring's first 0.3 s (their Delta BICs within 1 of each other); the tie's coordinate scans
and refinement bring it to the truth, with residuals at the noise. Candidates apart by more than the margin, or with
no verdict at stake, or that could not be the verdict (a candidate explaining less than min_shrinkage of the
gap), are left as they are. The simulated channel is s sqrt(m) pulse(t) + mu bump(t) + ring(k, c)
(s, m: the speed and mass scales; mu: the wall friction candidate's coefficient; k, c: the suspension candidate's
stiffness and damping scales, ring = A exp(-zeta0 c w t) sin(w t), w = 2 pi f0 sqrt(k)); the test the same at
s = m = 1, mu = 0, k = 0.49, c = 0.55 with white noise of known variance."""
import math
from dataclasses import replace

import numpy as np

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose.attribution import (Executor, _break_tie, _candidate, _spacing, grid_task, near_tie,
                                                  nuisance_parameters, nuisance_unit, refine_task)
from drake_railcrash.diagnose.signals import DiagnoseOptions
from tests.diagnose.test_settle_margin import PULSE, T, X, AnalyticTarget

K_TRUE, C_TRUE, NOISE_VAR = 0.49, 0.55, 4.0
F0, ZETA0, AMP = 20.0, 0.01, 10.0


def ring(k, c):
    w = 2 * np.pi * F0 * math.sqrt(k)
    return AMP * np.exp(-ZETA0 * c * w * T) * np.sin(w * T)


BUMP = 1.5 * ring(K_TRUE, C_TRUE) * (T < 0.3)


class RingTarget(AnalyticTarget):
    def __init__(self, scenario, opts):
        rng = np.random.default_rng(5)
        y = PULSE + ring(K_TRUE, C_TRUE) + rng.normal(0.0, math.sqrt(NOISE_VAR), T.size)
        super().__init__(scenario, opts, y, NOISE_VAR)

    def extra(self, changes):
        mu = changes.get("wall_friction", {}).get("friction_coefficient", 0.0)
        su = changes.get("suspension_tuning", {})
        k, c = su.get("vertical_stiffness_scale", 1.0), su.get("vertical_damping_scale", 1.0)
        return mu * BUMP + ring(k, c)


def _fitted(name, sc, target, opts, nz0):
    """The candidate's fit as the diagnosis makes it: its coarse grid's best point, refined within one spacing."""
    eff = fx.get(name)
    grid = [grid_task(sc, name, u, target, opts) for u in eff.grid_points()]
    u, S = min(grid, key=lambda g: target.neg2loglik(g[1]))
    n_nz = len(nuisance_parameters(opts))
    f = refine_task(sc, [name], list(u) + nuisance_unit(opts, nz0), target, opts, S,
                    np.concatenate([_spacing(eff), np.ones(n_nz)]))
    return [eff], f, len(grid)


def _setup(opts):
    sc = load_scenario("single-car")
    target = RingTarget(sc, opts)
    nz0 = {p.key: 1.0 for p in nuisance_parameters(opts)}
    S0 = target.energies(target.simulate(sc, {}, opts))
    args = {n: _fitted(n, sc, target, opts, nz0) for n in ("suspension_tuning", "wall_friction")}
    bic0, gap0 = target.bic(S0, 2), target.gap(S0)
    cands = sorted((_candidate(n, *a[:2], target, S0, bic0, gap0, opts, a[2]) for n, a in args.items()),
                   key=lambda c: c.bic)
    return sc, target, S0, cands, args


def test_a_narrow_valley_missed_by_the_grid_is_found_when_the_candidates_tie():
    sc, target, S0, cands, args = _setup(DiagnoseOptions())
    by = {c.name: c for c in cands}
    k0 = by["suspension_tuning"].changes["suspension_tuning"]["vertical_stiffness_scale"]
    assert abs(k0 / K_TRUE - 1) > 0.1, k0
    d = sorted(c.criterion["delta_vs_baseline"] for c in cands)
    assert d[1] - d[0] < 1.0, d
    margin = (d[1] - d[0]) + 0.5 * (-d[1])
    assert d[1] - d[0] < margin < -d[0], d
    opts = DiagnoseOptions(bic_margin=margin, min_shrinkage=0.2)
    assert [c.name for c in near_tie(cands, args, opts)] == [c.name for c in cands]
    runs = target.runs
    new, args2, rec = _break_tie(sc, cands, args, target, opts, Executor(), S0, lambda m: None)
    assert rec["simulations"] > 0 and target.runs - runs >= rec["simulations"]
    best = new[0]
    assert best.name == "suspension_tuning" and best.criterion["delta_vs_baseline"] < d[0] - 100
    p = best.changes["suspension_tuning"]
    assert abs(p["vertical_stiffness_scale"] / K_TRUE - 1) < 0.02, p
    assert abs(p["vertical_damping_scale"] / C_TRUE - 1) < 0.1, p
    for c in cands:
        after = next(x for x in new if x.name == c.name)
        assert rec["candidates"][c.name] == [c.criterion["delta_vs_baseline"], after.criterion["delta_vs_baseline"]]
        assert after.criterion["delta_vs_baseline"] <= c.criterion["delta_vs_baseline"] + 1e-9
    n = len(fx.get("wall_friction").parameters) + 2 * len(fx.get("suspension_tuning").parameters)
    assert rec["simulations"] >= n * 33
    residual = target.p.y[X] - target.simulate(sc, best.changes, opts).y[X]
    assert abs(np.var(residual) / NOISE_VAR - 1) < 0.15


def test_candidates_apart_by_more_than_the_margin_or_not_eligible_are_left_as_they_are():
    sc, target, S0, cands, args = _setup(DiagnoseOptions())
    d = sorted(c.criterion["delta_vs_baseline"] for c in cands)
    tied = DiagnoseOptions(bic_margin=(d[1] - d[0]) + 0.5 * (-d[1]), min_shrinkage=0.2)
    assert len(near_tie(cands, args, tied)) == 2
    friction = next(c for c in cands if c.name == "wall_friction")
    assert 0.2 < friction.shrinkage_explained < 0.3
    assert near_tie(cands, args, replace(tied, min_shrinkage=0.3)) == []
    opts = DiagnoseOptions(bic_margin=0.5 * (d[1] - d[0]), min_shrinkage=0.2)
    assert near_tie(cands, args, opts) == []
    runs = target.runs
    same, args2, rec = _break_tie(sc, cands, args, target, opts, Executor(), S0, lambda m: None)
    assert rec == {"candidates": {}, "simulations": 0} and target.runs == runs
    assert same is cands and args2 is args
    none_at_stake = replace(opts, bic_margin=-d[0] + 1.0)
    assert near_tie(cands, args, none_at_stake) == []
