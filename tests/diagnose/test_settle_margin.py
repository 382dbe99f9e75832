"""A decision near the BIC margin is settled by continuing the refinement (diagnose.attribution._settle_margin):
on an analytic test whose optimum is known, a candidate whose fit stopped short of it (Delta BIC within half the
margin of -margin, every other criterion met) is refined on to the optimum and accepted, and the baseline's nuisance
is refined with the same budget; a candidate far from the margin is left as it is. The simulated channel is
s sqrt(m) pulse(t) + mu bump(t) (s, m: the speed and mass scales, a flat valley as in a wall impact; mu: the wall
friction candidate's coefficient), the test the same at s = m = 1, mu = 0.2, with white noise of known variance;
the optimum is the linear least-squares fit of (pulse, bump) to it."""
import math
from dataclasses import replace

import numpy as np

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose.attribution import (Executor, Target, _accept, _candidate, _settle_margin,
                                                  near_margin, nuisance_parameters, nuisance_unit)
from drake_railcrash.diagnose.signals import DiagnoseOptions, ProcessedSignals

RATE = 1000.0
X = "10VEHCCG0000ACX"
MU_TRUE, MU_STOPPED, NOISE_VAR = 0.2, 0.1, 12.85
T = np.arange(1001) / RATE
PULSE = -80.0 * np.sin(np.pi * T / 0.15) * (T < 0.15)
BUMP = 10.0 * np.sin(2 * np.pi * 20.0 * T)


class AnalyticTarget(Target):
    """The test y (default: the pulse and MU_TRUE bumps with white noise of variance noise_var) on channel X; a
    simulation is s sqrt(m) pulse(t) + extra(changes)."""

    def __init__(self, scenario, opts, y=None, noise_var=NOISE_VAR):
        if y is None:
            rng = np.random.default_rng(3)
            y = PULSE + MU_TRUE * BUMP + rng.normal(0.0, math.sqrt(noise_var), T.size)
        super().__init__(processed=ProcessedSignals(T, {X: y}, {X: noise_var}, 0.0, detect=X), opts=opts)
        self.scenario = scenario
        self.speed, self.mass = scenario.consist.speed_mph, scenario.car.total_mass_lbm
        self.runs = 0

    def extra(self, changes):
        return changes.get("wall_friction", {}).get("friction_coefficient", 0.0) * BUMP

    def simulate(self, scenario, changes, opts):
        self.runs += 1
        s, m = scenario.consist.speed_mph / self.speed, scenario.car.total_mass_lbm / self.mass
        return type("Sim", (), {"y": {X: s * math.sqrt(m) * PULSE + self.extra(changes)}})()


def _setup(opts):
    sc = load_scenario("single-car")
    target = AnalyticTarget(sc, opts)
    eff = fx.get("wall_friction")
    nz0 = {p.key: 1.0 for p in nuisance_parameters(opts)}
    S0 = target.energies(target.simulate(sc, {}, opts))
    changes = {"wall_friction": {"friction_coefficient": MU_STOPPED}}
    fit = {"unit": [eff.parameters[0].to_unit(MU_STOPPED)] + nuisance_unit(opts, nz0),
           "S": target.energies(target.simulate(sc, changes, opts)), "changes": changes, "nfev": 5,
           "jac": np.zeros((1, 3)).tolist(), "cost": 1.0, "n_resid": 1, "nuisance": dict(nz0)}
    bic0, gap0 = target.bic(S0, 2), target.gap(S0)
    cand = _candidate("wall_friction", [eff], fit, target, S0, bic0, gap0, opts, 0)
    return sc, target, S0, nz0, cand, {"wall_friction": ([eff], fit, 0)}


def test_a_fit_stopped_near_the_margin_is_refined_on_to_the_optimum():
    opts = DiagnoseOptions(max_nfev=6)
    sc, target, S0, nz0, cand, args = _setup(opts)
    d0 = cand.criterion["delta_vs_baseline"]
    assert -opts.bic_margin < d0 < -opts.bic_margin / 2, d0
    assert near_margin(cand, opts) and not _accept(cand, opts)
    runs = target.runs
    (new,), args2, S1, nz1, rec = _settle_margin(sc, [cand], args, target, opts, Executor(), S0, nz0,
                                                 lambda m: None)
    n = rec["simulations"]
    assert n > 0 and target.runs - runs >= n
    assert rec["candidates"]["wall_friction"] == [d0, new.criterion["delta_vs_baseline"]]
    (a_ls, mu_ls), *_ = np.linalg.lstsq(np.column_stack([PULSE, BUMP]), target.p.y[X], rcond=None)
    mu = new.changes["wall_friction"]["friction_coefficient"]
    assert abs(mu - mu_ls) < 0.005 and abs(mu_ls - MU_TRUE) < 0.05, (mu, mu_ls)
    assert new.criterion["delta_vs_baseline"] < d0 - 2.0
    assert _accept(new, opts)
    assert target.neg2loglik(S1) <= target.neg2loglik(S0)
    s, m = new.nuisance["speed_scale"], new.nuisance["mass_scale"]
    assert abs(s * math.sqrt(m) - a_ls) < 0.002, (s, m, a_ls)
    assert new.nfev == args2["wall_friction"][1]["nfev"] > 5


def test_a_candidate_away_from_the_margin_is_left_as_it_is():
    opts = DiagnoseOptions(max_nfev=6)
    sc, target, S0, nz0, cand, args = _setup(opts)
    far = replace(opts, bic_margin=2.0)
    assert not near_margin(cand, far)
    runs = target.runs
    (same,), _, S1, nz1, rec = _settle_margin(sc, [cand], args, target, far, Executor(), S0, nz0, lambda m: None)
    assert rec == {"candidates": {}, "simulations": 0} and target.runs == runs
    assert same is cand and S1 is S0 and nz1 is nz0
