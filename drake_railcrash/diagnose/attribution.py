"""Sim-to-real attribution: which candidate effect (drake_railcrash.diagnose.effects) explains the gap between a test and
the baseline model, with its fitted parameters, their uncertainty and how much of the gap it removes (the thesis's
hand diagnosis of Sections 5.3, 6.3 and 7.2 made objective).

Processing (diagnose.signals, the comparison's processing.preprocess, identical for both sides): time zero at the first exceedance of the
pre-impact noise floor on car 1's X acceleration (processing.preprocess.impact_time); the pre-impact mean removed from
accelerations; accelerations CFC 60, displacements CFC 180; a common 10 kHz time base from time zero; then the
comparison's band split restricted to the bands below `band_hz` (60 Hz: 0-5, 5-20, 20-60 Hz; a zero-phase
Butterworth low-pass), sampled at 1 kHz from 0 to the interval of evaluation (0.3 s).

Gap measures, per channel c: residual energy S_c = n_c mean((sim - test)^2), with n_c = 2 band T the effective
number of independent samples of a band-limited record of length T; the noise floor N_c = n_c sigma_c^2 from the
same processing of the test's pre-impact segment; the test's energy E_c = n_c mean(test^2). The gap of a channel is
its residual energy above the noise floor as a fraction of the test's energy, max(S_c - N_c, 0) / E_c, and the gap
of the test the mean over channels; shrinkage = 1 - gap_after / gap_before.

Fit (per candidate, in parallel on Dask): a coarse grid in the parameters' fit coordinates (simulations cached on
disk by scenario; an effect may add points read from the gap itself, `Effect.data_grid`: the flexibility's at the
gap's ringing frequency, whose likelihood basin is narrower than any affordable grid's spacing), then a bounded Gauss-Newton least-squares refinement (scipy least_squares, trust-region
reflective) from the best grid point on the residual vector weighted per channel by 1 / sqrt(S_c / n_c) at that
point (so that its sum of squares approximates the Gaussian log-likelihood with an unknown variance per channel).
Finite-difference steps: `diff_step` of an effect's fit range, `nuisance_diff_step` (0.05: 0.3% of speed or
mass) of the nuisance's; smaller nuisance steps sit in the simulations' numerical noise and stall the fit.
Uncertainty: the Gauss-Newton covariance (J^T J)^-1 of the final Jacobian, scaled by the residual variance; and
for the verdict, likelihood-ratio intervals along each parameter (diagnose.intervals), one-sided where the test
bounds a parameter on one side only (Coulomb friction once the wall holds the car's end).

Measurement nuisance: a test's impact speed and car masses are measured, typically to about +/-2% (speed traps and
weighing; general knowledge of test uncertainty, not the generator's numbers). Every model, the baseline included, is
therefore fitted with two nuisance scales, speed_scale and mass_scale (every car's mass), each bounded to
+/-`nuisance_bound` (3%): the baseline's are profiled out first (a bounded least-squares fit of the two scales
alone), the coarse grid of every candidate runs at the baseline's scales, and each refinement (single, pair,
held-out) fits the effect's parameters and the two scales jointly. The gap before is the baseline's with its scales
fitted; the uncertainty of the effect's parameters comes from the joint covariance (the nuisance's correlation
included). The baseline is nested in every candidate (effect at its null), so the baseline's point is the best of
its own nuisance fit and of each refined candidate's (and the best pair's) fitted nuisance with the effect at its
null: a candidate must not win by optimising the shared nuisance further than the baseline's shorter fit did. Since
every model carries the same two nuisance parameters, they cancel in every BIC difference and in the noise-floor
test's degrees of freedom (k counts the effect's parameters only).

Rank: BIC = sum_c n_c ln(S_c / n_c) + k ln(sum_c n_c), relative to the baseline (k = 0). Noise-floor test: the
improvement sum_c (S_c,base - S_c,fit) / sigma_c^2 against chi-square with k degrees of freedom (p = 0.001), i.e.
whether the parameters remove more than fitting noise could; with u_val, over the channels whose residual energy
changes by more than U_c (a change within it is not resolved, and a model-form residual far above a tiny noise
floor would otherwise let it outweigh everything). Validation test (ASME V&V 20, diagnose.validation): the
baseline's u_val = sqrt(u_num^2 + u_input^2 + u_D^2) gives per channel U_c = n_c mean(u_val^2); a candidate passes if
in some channel the residual energy it removes exceeds U_c, and its explained shrinkage is the share of the gap it
removes in the channels where it does (a gap no candidate explains elsewhere does not hide a cause; it is reported
as `unexplained`). Confounding (driving_gap): a candidate that does not act on the collision force (changes no
longitudinal (X) channel's residual energy by more than U_c) while some longitudinal channel keeps residual energy
above U_c is not accepted; the collision force drives the vertical and
lateral motion, so a model of the response alone (the suspension, the lateral offset) cannot be credited with a gap
whose driving force is itself unexplained. Verdict: the best candidate by BIC that passes the noise and validation
tests, is not confounded, improves BIC by more than `bic_margin` and has an explained shrinkage of at least
`min_shrinkage`; else `none`.

Pairs (from a joint grid, not from the two best singles): every pair of the `pair_top` best singles and of the best
one's residual partner (the candidate that removes most of what the best leaves beyond u_val, residual_partner) is
evaluated on the product of each effect's `pair_grid_levels` best coarse-grid points and its refined optimum, at the
baseline's nuisance, and the `pair_refine` best pair points (points a longitudinal gap confounds after the others) are
refined jointly with the nuisance (the partner's pairs apart, with as many of their own); each pair optimum projected
onto either of its effects (the other at its null) is a single-effect model too and replaces that single's fit when
its BIC is lower. The best pair not confounded (else the best) becomes the verdict ("a+b") only if it passes every
test a single must, and beats the best single (the accepted one, else the best by BIC: slack and damping together may
each fail alone) by the BIC margin and, counted from S_c,ref = min(S_c,single, S0_c) in each channel (undoing the
single's own loss is no second cause), removes beyond it more than u_val in some channel, at least
`pair_extra_shrinkage` of what it leaves and at least `pair_min_share` (10%) of the baseline gap in the channels it
explains, and net over all m channels more than the validation uncertainty of their sum (sum_c (S_c,ref - S_c,pair) /
U_c > sqrt(m)): a second cause must explain a material share of the gap, as a single one must, not polish a fit that
already removed nearly all of it, nor trade a gain in one channel for losses in others (pair_beyond_single;
`pair_beyond_single` in diagnosis.json).

Decisions near the margin: a refined candidate that meets every other criterion with a Delta BIC within half the
margin of it (near_margin) is refined on from its fit, and the baseline's nuisance with it (_settle_margin), so that
where a budget-limited fit stopped does not decide the verdict.

Near ties: when, of the candidates that meet every criterion but the BIC margin, the best passes the margin and
others lie within the margin of its BIC (near_tie), each of them is searched wider (_break_tie: every parameter
scanned over its fit range, TIE_SCAN_LEVELS levels, one at a time and twice round for two or more, then refined),
so that a narrow valley between the coarse grid's levels (the suspension's) does not leave the ranking to where
each fit stopped (`tie_searched`).

Inside the input uncertainty: a candidate (or a pair's partner) whose every parameter scales an input that u_val's
Monte Carlo draws (validation.INPUT_EFFECTS: the suspension's stiffness and damping, 1 sigma of the log
suspension_sd) and is fitted within INPUT_TOLERANCE_SD (2) sigmas of the stated value is not accepted, with a
warning: a calibration inside the tolerance the validation uncertainty already covers, not an unmodelled effect
(`within_input_uncertainty` in diagnosis.json).

Nuisance at its bound: a fitted speed or mass scale within 5% of its bound is a warning (the nuisance absorbs a
gap that may be model-form error); the candidates' grids and refinements then start from the stated conditions,
not from the baseline's bound. Stations: each accelerometer's simulated channel is taken at its station on the car
body (diagnose.stations, results.channels.station_channels).

Modular fit (opts.fit_channels 'acting', `--fit-channels acting`; default 'all'): an effect that acts through
some directions only (Effect.acts_on: the collision force's effects, strain rate, coupler slack and damping, the
elastic body, act through X) takes its grid start, refinement and likelihood-ratio intervals from the channels of
those directions alone (a pair's projection onto it replaces its fit only if better there), and is ranked and
tested on all channels as before. A model-form error in the other
channels (a vertical response to the force that differs from the test's) then does not steer the parameters: "cut"
feedback from a misspecified module (Liu, Bayarri and Berger, Modularization in Bayesian analysis, with emphasis on
analysis of computer models, Bayesian Analysis 4(1), 2009). Pairs: the union of their effects' directions.

Module check (diagnose.module_conflict): the verdict of an effect that acts through some directions only is refitted
on their channels alone (from its fit, with the nuisance), and the verdict reports that fit (its parameters,
gaps, likelihood-ratio intervals on those channels, held-out test; `fit_channels`): "cut" feedback from the
other channels, whose response to the same force is the part of the model least sure in its form (the lead end's
rise, thesis 4.2; the vertical and lateral accelerometers "measured the elastic vibration of the car body, in
addition to the rigid body motion", 5.3.2; the vertical response that differs between the model and the
independent simulator, docs/diagnosis.md). The decision (ranking, acceptance) stays the all-channel fit's
(`decided_on`). If those channels reject the all-channel parameters (profile likelihood ratio above chi2_k at
interval_level, the validation uncertainty in the variance) and the other channels reject the acting channels'
values in turn, the other channels' response may differ in form from the test's, and a warning says so with both
parameter sets (`module_check` in diagnosis.json). Until 2026-12-25 the acting channels' fit was reported on such
a conflict only (a pre-test estimator, Hausman's specification test, Econometrica 46(6), 1978, in likelihood-ratio
form).

A quantities-only test (published_tests: peak and mean force, crush, recovery, rise, SIVs, ...) is diagnosed the
same way with the residual vector (sim - test) / tolerance of its quantities (a known variance: -2 ln L = sum r^2).
This module never sees how a test was made: synthetic tests come from synth_generator, which it does not import.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2

from drake_railcrash.diagnose import conditions
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose import intervals as iv
from drake_railcrash.diagnose import module_conflict as mc
from drake_railcrash.errors import InputError
from drake_railcrash.processing import preprocess
from drake_railcrash.units import FT

from drake_railcrash.diagnose.signals import (FIT_CHANNELS, DiagnoseOptions, channel_band_hz, process_data,
                                              rigid_view, simulate_processed, valid_samples)
from drake_railcrash.diagnose.stations import Mount, description_path, station_x, stations_of
from drake_railcrash.diagnose.validation import INPUT_TOLERANCE_SD, within_input_uncertainty



class Target:
    """What a fit is measured against: a processed time-history test, or a quantities-only test."""

    def __init__(self, processed=None, quantities=None, opts=None, stations=None):
        self.p = processed
        self.q = quantities
        self.opts = opts
        self.stations = dict(stations or {})
        self.detect = processed.detect if processed is not None else None
        self.U = None
        self.scenario = None
        if processed is not None:
            self.codes = list(processed.y)
            T = processed.t[-1]
            self.valid = {c: valid_samples(processed, c) for c in self.codes}
            share = {c: 1.0 if v is None else float(np.mean(v)) for c, v in self.valid.items()}
            self.n_eff = {c: max(2.0 * channel_band_hz(c, opts) * T * share[c], 1.0) for c in self.codes}
            self.energy = {c: self.n_eff[c] * float(np.mean(self.kept(c, processed.y[c]) ** 2))
                           for c in self.codes}
            self.noise = {c: (self.n_eff[c] * processed.noise[c] if processed.noise.get(c) is not None else None)
                          for c in self.codes}
        else:
            self.codes = [k for k in quantities]
            self.valid = {}
            self.n_eff = {c: 1.0 for c in self.codes}

    def simulate(self, scenario, changes, opts):
        """The simulation processed like this target: its channels, at its stations, its time zero."""
        return rigid_view(simulate_processed(scenario, changes, opts, target_codes(self),
                                             stations=self.stations or None, detect=self.detect), opts)

    def kept(self, c, x):
        """The samples of a series on this target's time base that are compared (valid_samples)."""
        v = self.valid.get(c)
        return x if v is None else x[v]

    def test_where_compared(self, fill):
        """The test's processed channels with the samples not compared (valid_samples) taken from `fill` ({channel:
        samples}, e.g. the baseline's), so that a gap read from them holds nothing of a sensor defect."""
        n = len(self.p.t)
        return {c: (y if self.valid.get(c) is None else np.where(self.valid[c], y, np.asarray(fill[c])[:n]))
                for c, y in self.p.y.items()}

    @property
    def kind(self):
        return "time histories" if self.p is not None else "quantities"

    def residuals(self, sim):
        """{channel: residual vector} (time histories: sim - test at the samples compared, valid_samples;
        quantities: (sim - test)/tol)."""
        if self.p is not None:
            return {c: self.kept(c, sim.y[c][: len(self.p.t)] - self.p.y[c]) for c in self.codes}
        out = {}
        for c, (val, tol) in self.q.items():
            s = sim.quantities.get(c)
            out[c] = np.array([0.0 if s is None else (s - val) / tol])
        return out

    def energies(self, sim):
        """Residual energy per channel S_c (time histories: n_eff mean(r^2); quantities: r^2)."""
        r = self.residuals(sim)
        if self.p is not None:
            return {c: self.n_eff[c] * float(np.mean(r[c] ** 2)) for c in self.codes}
        return {c: float(r[c][0] ** 2) for c in self.codes}

    def gap(self, S):
        """Mean over channels of the residual energy above the noise floor / the test's energy (quantities:
        mean of (sim - test)^2 / tol^2 above 1)."""
        if self.p is None:
            return float(np.mean([max(S[c] - 1.0, 0.0) for c in self.codes]))
        return float(np.mean([max(S[c] - (self.noise[c] or 0.0), 0.0) / max(self.energy[c], 1e-300)
                              for c in self.codes]))

    def gap_by_channel(self, S):
        if self.p is None:
            return {c: max(S[c] - 1.0, 0.0) for c in self.codes}
        return {c: max(S[c] - (self.noise[c] or 0.0), 0.0) / max(self.energy[c], 1e-300) for c in self.codes}

    def neg2loglik(self, S, codes=None):
        """-2 ln L over all channels (or `codes`, a modular fit's: fit_codes)."""
        if self.p is None:
            return float(sum(S.values()))
        return float(sum(self.n_eff[c] * math.log(max(S[c], 1e-300) / self.n_eff[c]) for c in (codes or self.codes)))

    def bic(self, S, k):
        n = sum(self.n_eff.values())
        return self.neg2loglik(S) + k * math.log(n)

    def weighted(self, sim, S_ref, codes=None):
        """The weighted residual vector whose sum of squares is sum_c n_c S_c / S_ref,c (quantities: r), over all
        channels or `codes`."""
        r = self.residuals(sim)
        if self.p is None:
            return np.concatenate([r[c] for c in self.codes])
        parts = []
        for c in codes or self.codes:
            w = math.sqrt(self.n_eff[c] / len(r[c])) / math.sqrt(max(S_ref[c], 1e-300) / self.n_eff[c])
            parts.append(w * r[c])
        return np.concatenate(parts)

    def noise_statistic(self, S_base, S_fit):
        """sum_c (S_base - S_fit) / sigma_c^2: chi-square(k) if the fit only absorbed noise (None: no floor). With
        u_val (self.U), a channel whose residual energy changes by no more than U_c adds nothing: a change within
        the validation uncertainty is not resolved (V&V 20), and in a channel whose residual is model-form error
        thousands of times its noise floor, 1/sigma_c^2 would let such a change outweigh everything else."""
        if self.p is None:
            return float(sum(S_base[c] - S_fit[c] for c in self.codes))
        tot, have = 0.0, False
        for c in self.codes:
            if self.noise[c]:
                have = True
                if self.U is not None and abs(S_base[c] - S_fit[c]) <= self.U[c]:
                    continue
                tot += (S_base[c] - S_fit[c]) / (self.noise[c] / self.n_eff[c])
        return tot if have else None


# ------------------------------------------------------------------------------------------------ fitting


def nuisance_parameters(opts):
    """The measurement nuisance fitted with every model: impact speed and car mass scales, +/-nuisance_bound."""
    if not opts.nuisance:
        return ()
    b = opts.nuisance_bound
    return (fx.Parameter("speed_scale", 1 - b, 1 + b, 1.0, doc="impact speed / the stated speed"),
            fx.Parameter("mass_scale", 1 - b, 1 + b, 1.0, doc="every car's mass / its stated mass"))


def nuisance_values(opts, unit):
    return {p.key: p.from_unit(x) for p, x in zip(nuisance_parameters(opts), unit)}


def nuisance_unit(opts, values=None):
    return [p.to_unit((values or {}).get(p.key, 1.0)) for p in nuisance_parameters(opts)]


def nuisance_scenario(scenario, values):
    """The scenario at the nuisance scales (every stated speed and every vehicle's mass, diagnose.conditions)."""
    s, m = values.get("speed_scale", 1.0), values.get("mass_scale", 1.0)
    if s == 1.0 and m == 1.0:
        return scenario
    return scenario.with_overrides({**conditions.speed_overrides(scenario, s), **conditions.mass_overrides(scenario, [m])},
                                   "nuisance")


def _evaluate(scenario, changes, target, opts, codes):
    sim = target.simulate(scenario, changes, opts)
    return sim, target.energies(sim)


def grid_task(scenario, effect_name, unit, target, opts):
    """One coarse grid point (a Dask task): (unit coordinates, residual energies)."""
    eff = fx.get(effect_name)
    _, S = _evaluate(scenario, {effect_name: eff.from_unit(unit)}, target, opts, target_codes(target))
    return tuple(unit), S


def target_codes(target):
    return target.codes if target.p is not None else None


def _spacing(eff):
    pts = np.array(eff.grid_points())
    out = []
    for j in range(pts.shape[1]):
        lv = np.unique(pts[:, j])
        out.append(float(np.max(np.diff(lv))) if lv.size > 1 else 0.25)
    return np.array(out)


def fit_codes(target, effs, opts):
    """The channels the parameters of a candidate (effects `effs`) are fitted on. All (None) unless
    opts.fit_channels is 'acting' (module docstring, "Modular fit"): then those of the directions the effects act
    through (Effect.acts_on), if every effect names its directions and the test has such channels."""
    if opts.fit_channels != "acting" or target.p is None:
        return None
    dirs = set()
    for e in effs:
        if not e.acts_on:
            return None
        dirs |= set(e.acts_on)
    codes = [c for c in target.codes if c[14:15] in dirs]
    return codes or None


def refine_task(scenario, names, start, target, opts, S_ref, spacing, fixed=None):
    """Bounded Gauss-Newton refinement of one effect (or a pair: names of several; or none: the nuisance alone)
    and the measurement nuisance from unit coordinates `start` (effect coordinates, then the nuisance's) (a Dask
    task). fixed: further changes held fixed. Returns a dict with the fitted unit coordinates, residual energies,
    nfev, the final weighted Jacobian and the nuisance values."""
    effs = [fx.get(n) for n in names]
    sizes = [len(e.parameters) for e in effs]
    n_fx = sum(sizes)
    codes = fit_codes(target, effs, opts)
    memo = {}

    def changes_of(u):
        out, k = dict(fixed or {}), 0
        for e, m in zip(effs, sizes):
            out[e.name] = e.from_unit(u[k:k + m])
            k += m
        return out

    def fun(u):
        key = tuple(np.round(np.asarray(u, float), 12))
        if key not in memo:
            sc = nuisance_scenario(scenario, nuisance_values(opts, u[n_fx:]))
            sim = target.simulate(sc, changes_of(u), opts)
            memo[key] = (target.weighted(sim, S_ref, codes), target.energies(sim))
        return memo[key][0]

    x0 = np.asarray(start, float)
    lo = np.clip(x0 - spacing, 0.0, 1.0)
    hi = np.clip(x0 + spacing, 0.0, 1.0)
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    fun(x0)
    steps = np.array([opts.diff_step] * n_fx + [opts.nuisance_diff_step] * (x0.size - n_fx))
    sol = least_squares(fun, x0, bounds=(lo, hi), method="trf", diff_step=steps, x_scale=spacing,
                        max_nfev=opts.max_nfev, xtol=1e-4, ftol=1e-6)
    best = min(memo, key=lambda k: float(np.sum(memo[k][0] ** 2)))
    u = np.array(best)
    return {"unit": u.tolist(), "S": memo[best][1], "changes": changes_of(u), "nfev": len(memo),
            "jac": np.asarray(sol.jac).tolist(), "cost": float(np.sum(memo[best][0] ** 2)),
            "n_resid": int(sol.fun.size), "nuisance": nuisance_values(opts, u[n_fx:])}


def baseline_task(scenario, nuisance, target, opts):
    """The baseline at given nuisance values (a Dask task): (residual energies, nuisance)."""
    sim = target.simulate(nuisance_scenario(scenario, nuisance), {}, opts)
    return target.energies(sim), nuisance


def fit_nuisance(scenario, target, opts, fixed=None, S_ref=None):
    """The measurement nuisance alone fitted (changes `fixed` held): refine_task's dict (without a nuisance,
    opts.nuisance False: the one simulation at the stated conditions)."""
    if not nuisance_parameters(opts):
        S = target.energies(target.simulate(scenario, fixed or {}, opts))
        return {"unit": [], "S": S, "changes": dict(fixed or {}), "nfev": 1, "jac": [], "cost": float("nan"),
                "n_resid": 0, "nuisance": {}}
    if S_ref is None:
        S_ref = target.energies(target.simulate(scenario, fixed or {}, opts))
    n = len(nuisance_parameters(opts))
    return refine_task(scenario, [], nuisance_unit(opts), target, replace(opts, max_nfev=opts.nuisance_max_nfev),
                       S_ref, np.ones(n), fixed)


def _uncertainty(effs, u, jac, cost, n_eff_total, k):
    """Standard deviations (parameter units) from the Gauss-Newton covariance in unit coordinates."""
    J = np.asarray(jac, float)
    out = {}
    try:
        dof = max(n_eff_total - k, 1.0)
        cov = np.linalg.pinv(J.T @ J) * (cost / dof)
        sd_u = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        sd_u = np.full(k, np.nan)
    j = 0
    for e in effs:
        for p in e.parameters:
            h = 1e-6
            a, b = p.from_unit(max(u[j] - h, 0.0)), p.from_unit(min(u[j] + h, 1.0))
            dvdu = (b - a) / (min(u[j] + h, 1.0) - max(u[j] - h, 0.0))
            key = p.key if len(effs) == 1 else f"{e.name}.{p.key}"
            out[key] = float(abs(dvdu) * sd_u[j]) if math.isfinite(sd_u[j]) else None
            j += 1
    return out


class Executor:
    """Runs tasks on a dask Client (map/submit) or, without one, in this process."""

    def __init__(self, client=None):
        self.client = client

    def map(self, fn, arglists):
        if self.client is None:
            return [fn(*a) for a in arglists]
        futs = [self.client.submit(fn, *a, pure=False) for a in arglists]
        return self.client.gather(futs)


@dataclass
class Candidate:
    name: str
    parameters: dict
    uncertainty: dict
    S: dict
    k: int
    bic: float
    criterion: dict
    gap_before: float
    gap_after: float
    shrinkage: float
    noise_statistic: float | None
    noise_threshold: float
    passes_noise: bool
    nfev: int
    fixes: dict = field(default_factory=dict)
    changes: dict = field(default_factory=dict)
    nuisance: dict = field(default_factory=dict)
    shared: dict = field(default_factory=dict)
    removed_over_uval: float | None = None
    passes_uval: bool = True
    warnings: list = field(default_factory=list)
    shrinkage_explained: float = 0.0
    explained_channels: list = field(default_factory=list)
    confounded_by: list = field(default_factory=list)
    intervals: dict | None = None
    fit_channels: list | None = None
    decision: dict | None = None
    within_input: dict = field(default_factory=dict)


def removed_over_u(target, S_from, S_to):
    """Per channel, the residual energy removed, S_from - S_to, over the channel's validation uncertainty U_c
    (None without u_val)."""
    if target.U is None:
        return None
    return [(S_from[c] - S_to[c]) / max(target.U[c], 1e-300) for c in target.codes]


def removal_ratio(target, S_from, S_to):
    """max over channels of removed_over_u (None without u_val)."""
    r = removed_over_u(target, S_from, S_to)
    return None if r is None else max(r)


def net_removal(target, S_from, S_to):
    """sum over channels of removed_over_u (None without u_val): a gain in one channel net of the losses in the
    others, in units of the validation uncertainty. If the U_c are independent one-sigma uncertainties, this sum's
    is sqrt(m) for m channels."""
    r = removed_over_u(target, S_from, S_to)
    return None if r is None else float(sum(r))


def explained_shrinkage(target, S_from, S_to):
    """The share of the gap removed in the channels a model explains: those where the residual energy it removes
    exceeds the validation uncertainty U_c (every channel without u_val). A cause that removes most of the gap where
    it acts is a cause even when a gap no candidate explains remains in other channels (reported as
    `unexplained`); 0 if it explains no channel."""
    codes = target.codes if target.U is None else [c for c in target.codes if S_from[c] - S_to[c] > target.U[c]]
    g0, g1 = target.gap_by_channel(S_from), target.gap_by_channel(S_to)
    before = sum(g0[c] for c in codes)
    return (1.0 - sum(g1[c] for c in codes) / before) if before > 0 else 0.0, codes


def is_longitudinal(code):
    """An ISO-MME channel of the collision's own direction: the car's X (accelerations, displacements)."""
    return len(code) >= 15 and code[14] == "X"


def driving_gap(target, S_from, S_to):
    """The longitudinal channels whose gap confounds a model of the response alone: each has residual energy S_to
    above its U_c while the model does not act on the collision force (changes the residual energy of no
    longitudinal channel by more than U_c, either way). The collision force drives the cars' vertical and lateral
    motion (thesis 3.1, 4.2), so a model that changes only that response cannot be credited with a vertical or
    lateral gap while the force it responds to is itself unexplained: the cause of that force's gap may be the
    cause of the response's too. [] without u_val, for a quantities test, without longitudinal channels, or when
    the model acts on the collision force (whose own fit the BIC and the other criteria judge)."""
    if target.U is None or target.p is None:
        return []
    xs = [c for c in target.codes if is_longitudinal(c)]
    if any(abs(S_from[c] - S_to[c]) > target.U[c] for c in xs):
        return []
    return [c for c in xs if S_to[c] > target.U[c]]


def nuisance_at_bound(nuisance, opts):
    return any(abs(nuisance.get(p.key, 1.0) - 1.0) >= opts.nuisance_warn_fraction * opts.nuisance_bound
               for p in nuisance_parameters(opts))


def nuisance_warnings(nuisance, opts, label):
    """A nuisance scale at its bound: the measurement nuisance is absorbing a gap (model-form error?)."""
    out = []
    for p in nuisance_parameters(opts):
        v = nuisance.get(p.key)
        if v is not None and abs(v - 1.0) >= opts.nuisance_warn_fraction * opts.nuisance_bound:
            out.append(f"{label}: {p.key} = {v:.4f} at its bound (+/-{100 * opts.nuisance_bound:g}%): the measurement "
                       "nuisance absorbs part of the gap, which may be model-form error rather than a measured "
                       "speed or mass")
    return out


def _candidate(name, effs, fit, target, S0, bic0, gap0, opts, nfev_grid):
    k = sum(len(e.parameters) for e in effs)
    S = fit["S"]
    bic = target.bic(S, k + len(nuisance_parameters(opts)))
    gap1 = target.gap(S)
    stat = target.noise_statistic(S0, S)
    thr = float(chi2.ppf(1 - opts.noise_p, k))
    params, shared = fx.labelled({e.name: fit["changes"][e.name] for e in effs}, target.scenario)
    unc = _uncertainty(effs, fit["unit"], fit["jac"], fit["cost"], sum(target.n_eff.values()),
                       k + len(nuisance_parameters(opts)))
    g0c, g1c = target.gap_by_channel(S0), target.gap_by_channel(S)
    fixes = {c: {"gap_before": g0c[c], "gap_after": g1c[c]} for c in target.codes}
    ratio = removal_ratio(target, S0, S)
    shr_x, chans_x = explained_shrinkage(target, S0, S)
    return Candidate(name=name, parameters=params, uncertainty=unc, S=S, k=k, bic=bic,
                     criterion={"name": "BIC", "value": bic, "delta_vs_baseline": bic - bic0,
                                "n_effective": sum(target.n_eff.values()), "k": k,
                                "k_nuisance": len(nuisance_parameters(opts))},
                     gap_before=gap0, gap_after=gap1, shrinkage=(1 - gap1 / gap0) if gap0 > 0 else 0.0,
                     noise_statistic=stat, noise_threshold=thr,
                     passes_noise=(stat is None or stat > thr), nfev=fit["nfev"] + nfev_grid, fixes=fixes,
                     changes=fit["changes"], nuisance=dict(fit.get("nuisance") or {}), shared=shared,
                     removed_over_uval=ratio, passes_uval=(ratio is None or ratio > 1.0),
                     shrinkage_explained=shr_x, explained_channels=chans_x,
                     confounded_by=driving_gap(target, S0, S),
                     within_input=within_input_uncertainty(fit["changes"], target.scenario, opts),
                     warnings=nuisance_warnings(fit.get("nuisance") or {}, opts, name))


def _ranked(args, target, S0, bic0, gap0, opts):
    """The single-effect candidates of args (name -> (effects, fit, grid size)), best BIC first."""
    return sorted((_candidate(n, *a[:2], target, S0, bic0, gap0, opts, a[2]) for n, a in args.items()),
                  key=lambda c: c.bic)


def near_margin(c, opts):
    """Whether candidate c's verdict turns on its BIC alone, and within half the margin of it: it meets every
    other criterion of _accept, and its Delta BIC lies within bic_margin / 2 of -bic_margin."""
    return _meets_besides_bic(c, opts) and abs(c.criterion["delta_vs_baseline"] + opts.bic_margin) < opts.bic_margin / 2


def _settle_margin(scenario, cands, args, target, opts, ex, S0, nz0, say):
    """Refinement continued where a decision depends on it. A fit stops on its evaluation budget (max_nfev), and
    in a flat valley (speed against mass, a mode's frequency against its mass split) where it stops moves with the
    smallest change of the test: a Delta BIC near the margin is then a property of the optimiser, not of the
    test. For each candidate near_margin, its refinement continues from its fit with a fresh budget, and so does
    the baseline's nuisance (both sides of Delta BIC the same budget); each keeps its better point, and the
    candidates are re-ranked against the baseline's. Returns (candidates, args, S0, nz0, record): the record
    {candidate: [Delta BIC before, after]} and the simulations run."""
    near = [c for c in cands if near_margin(c, opts) and args[c.name][1]["nfev"] > 0]
    if not near:
        return cands, args, S0, nz0, {"candidates": {}, "simulations": 0}
    say(f"continuing the refinement of {', '.join(c.name for c in near)} (Delta BIC within "
        f"{opts.bic_margin / 2:g} of the margin) and of the baseline")
    n_nz = len(nuisance_parameters(opts))
    jobs = [(scenario, [], nuisance_unit(opts, nz0), target, opts, S0, np.ones(n_nz))] if n_nz else []
    for c in near:
        (e,), f, _ = args[c.name]
        jobs.append((scenario, [c.name], list(f["unit"]), target, opts, f["S"],
                     np.concatenate([_spacing(e), np.ones(n_nz)])))
    done = ex.map(refine_task, jobs)
    n = sum(f["nfev"] for f in done)
    if n_nz:
        base, done = done[0], done[1:]
        if target.neg2loglik(base["S"]) < target.neg2loglik(S0):
            S0, nz0 = base["S"], base["nuisance"]
    for c, f in zip(near, done):
        effs, old, ng = args[c.name]
        fc = fit_codes(target, effs, opts)
        if target.neg2loglik(f["S"], fc) < target.neg2loglik(old["S"], fc):
            args[c.name] = (effs, {**f, "nfev": old["nfev"] + f["nfev"]}, ng)
    bic0, gap0 = target.bic(S0, n_nz), target.gap(S0)
    cands = _ranked(args, target, S0, bic0, gap0, opts)
    after = {c.name: c.criterion["delta_vs_baseline"] for c in cands}
    return cands, args, S0, nz0, {"candidates": {c.name: [c.criterion["delta_vs_baseline"], after[c.name]]
                                                 for c in near}, "simulations": n}


TIE_SCAN_LEVELS = 33
TIE_SCAN_PASSES = 2


def near_tie(cands, args, opts):
    """The candidates between which the verdict turns on the order a better optimum could reverse: of the refined
    candidates (args: name -> (effects, fit, grid size)) that meet every criterion but the BIC margin (any of them
    could be the verdict), the best by BIC when its Delta BIC passes the margin, with every other whose BIC lies
    within bic_margin of it; [] when there is no such other."""
    able = [c for c in cands if _meets_besides_bic(c, opts) and args[c.name][1]["nfev"] > 0]
    if not able or able[0].criterion["delta_vs_baseline"] >= -opts.bic_margin:
        return []
    tied = [c for c in able if c.bic - able[0].bic < opts.bic_margin]
    return tied if len(tied) >= 2 else []


def _break_tie(scenario, cands, args, target, opts, ex, S0, say):
    """A wider search where the verdict turns on which of near-tied candidates (near_tie) the optimiser placed
    better. A bounded refinement stays within one grid spacing of its start, and a likelihood with narrow valleys
    (the suspension's: on the self-benchmark's suspension_tuning-2 the CG's vertical acceleration residual is 80
    times larger at a stiffness scale of 0.461 than at the truth, 0.492) can hide the best point between the
    coarse grid's levels: two candidates a fraction of the margin apart are then ranked by where each
    fit stopped, not by the test. Each tied candidate is scanned one parameter at a time over TIE_SCAN_LEVELS
    levels of its fit range (the others and the nuisance held at the best point so far), refined from the scan's
    best point with a fresh budget, and keeps the better of that and its fit; the candidates are then re-ranked.
    Returns (candidates, args, record): {candidate: [Delta BIC before, after]} and the simulations run."""
    tied = near_tie(cands, args, opts)
    if not tied:
        return cands, args, {"candidates": {}, "simulations": 0}
    say(f"near tie ({', '.join(c.name for c in tied)}: BICs within {opts.bic_margin:g}): scanning each "
        f"parameter over {TIE_SCAN_LEVELS} levels")
    n_nz = len(nuisance_parameters(opts))
    starts, scanned = [], []
    for c in tied:
        effs, f, _ = args[c.name]
        (e,) = effs
        fc = fit_codes(target, effs, opts)
        k = len(e.parameters)
        u = list(f["unit"][:k])
        sc = nuisance_scenario(scenario, f["nuisance"])
        best_l, best_S = target.neg2loglik(f["S"], fc), f["S"]
        coords = list(range(k)) * (TIE_SCAN_PASSES if k > 1 else 1)
        for j in coords:
            pts = [tuple(u[:j] + [float(v)] + u[j + 1:]) for v in np.linspace(0.0, 1.0, TIE_SCAN_LEVELS)]
            for w, S in ex.map(grid_task, [(sc, e.name, w, target, opts) for w in pts]):
                ll = target.neg2loglik(S, fc)
                if ll < best_l:
                    best_l, best_S, u = ll, S, list(w)
        scanned.append(len(coords) * TIE_SCAN_LEVELS)
        starts.append((scenario, [e.name], u + list(f["unit"][k:]), target, opts, best_S,
                       np.concatenate([_spacing(e), np.ones(n_nz)])))
    done = ex.map(refine_task, starts)
    n = sum(scanned)
    for c, g, m in zip(tied, done, scanned):
        effs, old, ng = args[c.name]
        n += g["nfev"]
        fc = fit_codes(target, effs, opts)
        kept = {**g, "nfev": old["nfev"] + g["nfev"]} if target.neg2loglik(g["S"], fc) < \
            target.neg2loglik(old["S"], fc) else old
        args[c.name] = (effs, kept, ng + m)
    bic0, gap0 = target.bic(S0, n_nz), target.gap(S0)
    before = {c.name: c.criterion["delta_vs_baseline"] for c in tied}
    cands = _ranked(args, target, S0, bic0, gap0, opts)
    after = {c.name: c.criterion["delta_vs_baseline"] for c in cands}
    return cands, args, {"candidates": {k: [v, after[k]] for k, v in before.items()}, "simulations": n}


def meets(c, opts):
    """Whether candidate c meets the verdict's criteria: as decided (on its all-channel fit) when its parameters
    were refitted on the channels it acts through after the decision (module check), else _accept."""
    return c.decision["meets_criteria"] if c.decision else _accept(c, opts)


def _pair_projection(scenario, e1, e2, f, target, opts, codes):
    """The pair fit with its second effect at its null: a single-effect fit of e1 (the pair's refinement continues
    from the single's optimum, so this is the single model at a point at least as well optimised). Returns a
    refine_task-like dict (its Jacobian: the pair's columns of e1 and the nuisance), or None."""
    k1, k2 = len(e1.parameters), len(e2.parameters)
    ch = {e1.name: f["changes"][e1.name]}
    sim = target.simulate(nuisance_scenario(scenario, f["nuisance"]), ch, opts)
    J = np.asarray(f["jac"], float)
    if J.ndim != 2 or J.shape[1] != k1 + k2 + len(nuisance_parameters(opts)):
        return None
    J1 = np.concatenate([J[:, :k1], J[:, k1 + k2:]], axis=1)
    u = list(f["unit"][:k1]) + list(f["unit"][k1 + k2:])
    return {"unit": u, "S": target.energies(sim), "changes": ch, "nfev": 1, "jac": J1.tolist(),
            "cost": f["cost"], "n_resid": f["n_resid"], "nuisance": f["nuisance"]}


def _meets_besides_bic(c, opts):
    return (c.passes_noise and c.passes_uval and c.shrinkage_explained >= opts.min_shrinkage and not c.confounded_by
            and not c.within_input)


def _accept(c, opts):
    return _meets_besides_bic(c, opts) and c.criterion["delta_vs_baseline"] < -opts.bic_margin


def pair_beyond_single(target, S0, best, pair, opts):
    """The tests a pair that meets a single's criteria must pass beyond the best single `best` (S0: the
    baseline's residual energies): BIC better by the margin; beyond the single, more than U_c removed in some
    channel, at least pair_extra_shrinkage of what the single leaves and pair_min_share of the baseline gap in
    the channels it explains, and, net over all m channels, more than the validation uncertainty of their sum
    (net_removal > sqrt(m)): a second effect that trades a gain in one channel against losses in the others is
    not a second cause. "Beyond the single" is counted from min(S_single,c, S0_c) in each channel: where the
    single made a channel worse than the baseline, undoing that loss explains none of the test's gap (a body
    mode that upsets the vertical channels, "repaired" by a suspension change: ind-032). Returns the values and
    `passes`."""
    ref = {c: min(best.S[c], S0[c]) for c in target.codes}
    r_extra = removal_ratio(target, ref, pair.S)
    net = net_removal(target, ref, pair.S)
    extra, chans = explained_shrinkage(target, ref, pair.S)
    g0c, gbc, gpc = (target.gap_by_channel(S) for S in (S0, ref, pair.S))
    base_x = sum(g0c[c] for c in chans)
    share = (sum(gbc[c] - gpc[c] for c in chans) / base_x) if base_x > 0 else 0.0
    net_min = math.sqrt(len(target.codes))
    passes = (pair.bic < best.bic - opts.bic_margin and extra >= opts.pair_extra_shrinkage
              and share >= opts.pair_min_share and (r_extra is None or r_extra > 1.0)
              and (net is None or net > net_min))
    return {"single": best.name, "bic_gain": best.bic - pair.bic, "extra_shrinkage": extra, "extra_channels": chans,
            "share_of_baseline_gap": share, "removed_over_u_val": r_extra, "net_removed_over_u_val": net,
            "net_threshold": net_min, "passes": bool(passes)}


@dataclass
class Diagnosis:
    verdict: str
    effects: list
    pair: Candidate | None
    baseline: dict
    target: Target
    scenario: object
    options: DiagnoseOptions
    holdout: dict | None = None
    comparison: dict | None = None
    timing: dict = field(default_factory=dict)
    test_source: str = ""
    test_channels: dict = field(default_factory=dict)
    pairs: list = field(default_factory=list)
    validation: dict | None = None
    warnings: list = field(default_factory=list)
    unexplained: dict | None = None
    pair_test: dict | None = None
    module_check: dict | None = None
    refined_near_margin: dict = field(default_factory=dict)
    tie_searched: dict = field(default_factory=dict)

    def best(self):
        if self.verdict == "none":
            return None
        if self.pair is not None and self.verdict == self.pair.name:
            return self.pair
        return next(c for c in self.effects if c.name == self.verdict)

    def replace_verdict(self, c):
        """The verdict's candidate replaced by `c` (the same name: its parameters refitted, module check)."""
        if self.pair is not None and self.pair.name == c.name:
            self.pair = c
            self.pairs = [c if p.name == c.name else p for p in self.pairs]
        else:
            self.effects = [c if e.name == c.name else e for e in self.effects]

    def accepted(self, c):
        """Whether candidate c is the verdict or part of it (a pair is accepted only as the verdict)."""
        return c.name == self.verdict

    def to_dict(self):
        def cand(c):
            return {"name": c.name, "parameters": c.parameters, "shared_parameters": c.shared,
                    "uncertainty": c.uncertainty,
                    "gap_before": c.gap_before, "gap_after": c.gap_after, "shrinkage": c.shrinkage,
                    "shrinkage_explained": c.shrinkage_explained, "explained_channels": c.explained_channels,
                    "criterion": c.criterion, "noise_test": {"statistic": c.noise_statistic,
                                                             "chi2_threshold": c.noise_threshold,
                                                             "p": self.options.noise_p,
                                                             "passes": c.passes_noise},
                    "validation_test": {"removed_over_u_val": c.removed_over_uval, "passes": c.passes_uval},
                    "confounded_by_longitudinal_gap": c.confounded_by,
                    "within_input_uncertainty": {"effects": c.within_input, "sigmas": INPUT_TOLERANCE_SD,
                                                 "passes": not c.within_input},
                    "meets_criteria": meets(c, self.options), "accepted": self.accepted(c),
                    "fit_channels": c.fit_channels or "all", "decided_on": c.decision,
                    "intervals": c.intervals,
                    "simulations": c.nfev, "fixes": c.fixes, "nuisance": c.nuisance, "warnings": c.warnings}
        t = self.target
        return {
            "verdict": self.verdict,
            "test": self.test_source,
            "test_channels": self.test_channels,
            "scenario": {"name": self.scenario.name, "source": self.scenario.source,
                         "simulation": asdict(self.scenario.simulation)},
            "kind": t.kind,
            "effects": [cand(c) for c in self.effects],
            "pair": cand(self.pair) if self.pair else None,
            "pairs": [cand(c) for c in self.pairs],
            "pair_beyond_single": self.pair_test,
            "baseline": self.baseline,
            "holdout": self.holdout,
            "comparison": self.comparison,
            "noise_floor": ({c: t.noise[c] for c in t.codes} if t.p is not None else "quantity tolerances"),
            "channels": t.codes,
            "stations_ft": {c: station_x(x) / FT for c, x in t.stations.items()},
            "mount_heights_ft": {c: x.height / FT for c, x in t.stations.items() if isinstance(x, Mount)},
            "validation": self.validation,
            "unexplained": self.unexplained,
            "module_check": self.module_check,
            "refined_near_margin": self.refined_near_margin,
            "tie_searched": self.tie_searched,
            "warnings": self.warnings,
            "options": {k: v for k, v in asdict(self.options).items() if k != "cache_dir"},
            "timing": self.timing,
            "units": "parameter keys carry their units; gaps are fractions of the test's energy; validation "
                     "values SI (m/s^2, m, m/s)",
        }


MIN_EVAL_S = 0.1


def record_interval(tests, opts):
    """(opts, notes): the interval of evaluation cut to the shortest record after time zero among the compared
    channels of `tests` (TestData; quantity dicts are skipped) when that is shorter than opts.eval_s, to whole
    10 ms, and a note saying so. A test recorded for less than MIN_EVAL_S after time zero is an InputError."""
    from fnmatch import fnmatchcase

    from drake_railcrash.diagnose.signals import detection_base
    from drake_railcrash.processing.preprocess import impact_time, pick_channel
    shortest = None
    for test in tests:
        if test is None or isinstance(test, dict):
            continue
        c1 = pick_channel(test.channels, detection_base(test.channels, test.source))
        t0 = impact_time(c1, threshold_g=opts.threshold_g, noise_sigma=opts.noise_sigma, source=test.source).t0
        for code, ch in test.channels.items():
            if any(fnmatchcase(code, pat) for pat in opts.channels):
                end = float(ch.time[-1] - t0)
                if shortest is None or end < shortest[0]:
                    shortest = (end, test.source, code)
    if shortest is None or shortest[0] >= opts.eval_s - 1e-9:
        return opts, []
    end, source, code = shortest
    if end < MIN_EVAL_S:
        raise InputError(source, code, f"record ends {end:.4g} s after time zero; a diagnosis needs at least "
                         f"{MIN_EVAL_S:g} s of it")
    eval_s = math.floor(end * 100 + 1e-6) / 100
    shown = math.floor(end * 1e4 + 1e-6) / 1e4
    return replace(opts, eval_s=eval_s), [f"{code} of {source} ends {shown:.4f} s after time zero: the interval "
                                          f"of evaluation is {eval_s:g} s (whole 10 ms), not {opts.eval_s:g} s"]


def make_target(test, scenario, opts, stations=None):
    """A Target from a TestData (time histories; each accelerometer's station from `stations` ({base: x_m}),
    else diagnose.stations: the test description or the channel's location code) or a published_tests quantity
    dict."""
    if isinstance(test, dict):
        t = Target(quantities=test, opts=opts)
    else:
        from drake_railcrash.model.cars import truck_centres
        p = rigid_view(process_data(test, opts), opts)
        desc = opts.stations or description_path(test.source)
        st = stations_of(list(p.y) + [c for c in [p.detect] if c not in p.y], test.source,
                         stations if stations is not None else desc, truck_centres(scenario))
        t = Target(processed=p, opts=opts, stations=st)
    t.scenario = scenario
    return t


def left_out_notes(target):
    """The lines naming what of the test's channels is left out of the fit (a sensor saturated or a signal lost
    within the record processed: processing.quality, signals.process_data)."""
    p, out = target.p, []
    for c, ds in p.defects.items():
        v = target.valid[c]
        out.append("; ".join(d.words() for d in ds) + f": {1e3 * (v.size - v.sum()) / target.opts.rate_hz:.0f} ms "
                   f"of the {1e3 * (v.size - 1) / target.opts.rate_hz:.0f} ms compared left out of the fit (the "
                   "samples the defects reach through the filters)")
    return out + ["; ".join(d.words() for d in ds) + ": the channel left out of the fit (too little of it is left)"
                  for ds in p.left_out.values()]


def validation_task(scenario, target, opts):
    """One validation simulation (a Dask task): {code: processed signal} (a quantities target: its quantities)."""
    sim = target.simulate(scenario, {}, opts)
    if target.p is None:
        return dict(sim.quantities)
    return {c: np.asarray(v) for c, v in sim.y.items()}


def _validation(scenario, target, opts, ex):
    """The baseline's validation uncertainty (diagnose.validation) at its fitted nuisance."""
    from drake_railcrash.diagnose.validation import QuantityValidation, Validation, half_step, input_samples
    scs = [scenario, half_step(scenario)] + input_samples(scenario, opts)
    ys = ex.map(validation_task, [(s, target, opts) for s in scs])
    if target.p is None:
        return QuantityValidation(target, ys[0], ys[1], ys[2:], opts)
    return Validation(target, ys[0], ys[1], ys[2:], scenario, opts)


def residual_partner(target, S0, best, others):
    """The candidate among `others` that explains most of the baseline's gap the best single `best` leaves (S0:
    the baseline's residual energies), the forward selection step towards a second cause: with L_c =
    min(S_best,c, S0_c), sum_c min(L_c - S_c, L_c - U_c) / U_c over the channels, each term floored at 0 (where it
    fits better than both, up to what is left beyond u_val). A second cause that acts on other channels (a lateral
    offset beside a vertical one) can rank low by BIC and still explain most of what is left. None without u_val,
    or when no candidate explains more than sqrt(m), the validation uncertainty of a sum of m channels' terms
    (pair_beyond_single's net threshold)."""
    if target.U is None or not others:
        return None
    left = {k: min(best.S[k], S0[k]) for k in target.codes}

    def beyond(c):
        return sum(max(0.0, min(left[k] - c.S[k], left[k] - target.U[k])) / max(target.U[k], 1e-300)
                   for k in target.codes)

    score, i = max((beyond(c), i) for i, c in enumerate(others))
    return others[i] if score > math.sqrt(len(target.codes)) else None


def _pair_levels(eff, grid_pts, single, n):
    """A pair grid's levels of one effect: its n best coarse grid points (by BIC) and its refined single
    optimum (unit coordinates)."""
    pts = [tuple(np.round(u, 9)) for u, _ in sorted(grid_pts, key=lambda p: p[1])[:n]]
    if single is not None:
        pts.append(tuple(np.round(single, 9)))
    return list(dict.fromkeys(pts))


def pair_grid_task(scenario, names, units, target, opts):
    """One joint grid point of a pair (a Dask task): (unit coordinates, residual energies)."""
    ch = {n: fx.get(n).from_unit(uu) for n, uu in zip(names, units)}
    _, S = _evaluate(scenario, ch, target, opts, target_codes(target))
    return units, S


def _fit_pairs(scenario, grid_sc, effs, cands, grid_by, target, opts, ex, nz_unit, S_base):
    """Pairs from a joint grid: every pair of the pair_top best single candidates (the last replaced by the best
    one a longitudinal gap does not confound when it confounds them all) and of the best's residual partner
    (residual_partner, when it is not among them), each on the product of the two effects' pair levels
    (_pair_levels) at the baseline's nuisance; the pair_refine best grid points (by BIC; those a longitudinal gap
    confounds, driving_gap against S_base, the baseline at the grid's nuisance, after the others) refined jointly
    with the nuisance, the pairs with the partner ranked apart with pair_refine of their own (on unrefined grid
    points a partner's pair would otherwise take the place of the best singles' pair). Returns [(effects, refined
    fit, grid size)]."""
    by = {e.name: e for e in effs}
    top = [c for c in cands if c.name in by][:opts.pair_top]
    if len(top) > 1 and all(c.confounded_by for c in top):
        free = next((c for c in cands if c.name in by and not c.confounded_by), None)
        if free is not None:
            top[-1] = free
    partner = None
    if top:
        names = {c.name for c in top}
        partner = residual_partner(target, S_base, top[0], [c for c in cands if c.name in by and c.name not in names])
        if partner is not None:
            top.append(partner)
    jobs, meta = [], []
    for i in range(len(top)):
        for j in range(i + 1, len(top)):
            e1, e2 = sorted((by[top[i].name], by[top[j].name]), key=lambda e: e.name)
            c1, c2 = (next(c for c in top if c.name == e.name) for e in (e1, e2))
            l1 = _pair_levels(e1, grid_by[e1.name], e1.to_unit(c1.changes[e1.name]), opts.pair_grid_levels)
            l2 = _pair_levels(e2, grid_by[e2.name], e2.to_unit(c2.changes[e2.name]), opts.pair_grid_levels)
            for a in l1:
                for b in l2:
                    jobs.append((grid_sc, [e1.name, e2.name], (a, b), target, opts))
                    meta.append((e1, e2))
    if not jobs:
        return []
    res = ex.map(pair_grid_task, jobs)
    best = {}
    for (e1, e2), (units, S) in zip(meta, res):
        key = (e1.name, e2.name)
        b = target.bic(S, len(e1.parameters) + len(e2.parameters) + len(nz_unit))
        f = target.neg2loglik(S, fit_codes(target, [e1, e2], opts))
        n = best.get(key, (None, None, math.inf, 0, math.inf))
        best[key] = (units, S, b, n[3] + 1, f) if f < n[4] else (n[0], n[1], n[2], n[3] + 1, n[4])
    ranked = sorted(best.items(), key=lambda kv: (bool(driving_gap(target, S_base, kv[1][1])), kv[1][2]))
    with_partner = [kv for kv in ranked if partner is not None and partner.name in kv[0]]
    partner_keys = {kv[0] for kv in with_partner}
    ranked = ([kv for kv in ranked if kv[0] not in partner_keys][:opts.pair_refine]
              + with_partner[:opts.pair_refine])
    args, info = [], []
    for (n1, n2), (units, S, _, ng, _) in ranked:
        e1, e2 = by[n1], by[n2]
        u = list(units[0]) + list(units[1]) + list(nz_unit)
        sp = np.concatenate([_spacing(e1), _spacing(e2), np.ones(len(nz_unit))])
        args.append((scenario, [n1, n2], u, target, opts, S, sp))
        info.append(([e1, e2], ng))
    fits = ex.map(refine_task, args)
    return [(es, f, ng) for (es, ng), f in zip(info, fits)]


def diagnose(test, scenario, effect_names=None, options: DiagnoseOptions | None = None, client=None,
             holdout=None, holdout_scenario=None, log=None, stations=None, source=None, holdout_source=None):
    """Diagnoses `test` (TestData or quantities dict) against `scenario`; see the module docstring.
    holdout: (TestData or quantities) diagnosed with the verdict's fitted parameters under holdout_scenario.
    stations: {code base: x_m} of the test's accelerometers (default: its description or location codes);
    source, holdout_source: the test's and the held-out test's files, for the report (default: the TestData's)."""
    opts = options or DiagnoseOptions()
    if opts.fit_channels not in FIT_CHANNELS:
        raise InputError("options", "fit_channels", f"{opts.fit_channels!r}: one of {', '.join(FIT_CHANNELS)}")
    say = log or (lambda m: None)
    if isinstance(test, dict):
        opts = replace(opts, eval_s=max(opts.eval_s, scenario.simulation.duration_s - opts.sim_margin_s))
    opts, record_notes = record_interval([test, holdout], opts)
    for note in record_notes:
        say(note)
    t_start = time.perf_counter()
    ex = Executor(client)
    target = make_target(test, scenario, opts, stations)
    if target.p is not None:
        record_notes += preprocess.record_notes(test, target.p.t0) + left_out_notes(target)
    codes = target_codes(target)
    effs = fx.applicable(effect_names, scenario)
    S_nom = target.energies(target.simulate(scenario, {}, opts))
    say("baseline: fitting the measurement nuisance")
    base_fit = ex.map(fit_nuisance, [(scenario, target, opts, None, S_nom)])[0]
    S0, nz0 = base_fit["S"], base_fit["nuisance"]
    val_sc = nuisance_scenario(scenario, nz0)
    if nuisance_at_bound(nz0, opts):
        say("the baseline's nuisance sits at its bound: candidates start from the stated conditions")
        nz_start = {}
    else:
        nz_start = nz0
    u_nz0 = nuisance_unit(opts, nz_start)
    n_nz = len(u_nz0)
    grid_sc = nuisance_scenario(scenario, nz_start)
    S_grid0 = S0 if nz_start else S_nom
    val = None
    if opts.validation:
        say(f"validation uncertainty: time-step convergence and {opts.mc_samples} Monte Carlo runs")
        val = _validation(val_sc, target, opts, ex)
        target.U = {c: v["total"] for c, v in val.energy().items()}
    jobs = [(grid_sc, e.name, u, target, opts) for e in effs for u in e.grid_points()]
    if target.p is not None and any(e.data_grid is not None for e in effs):
        y0 = target.simulate(grid_sc, {}, opts).y
        dt = float(target.p.t[1] - target.p.t[0])
        jobs += [(grid_sc, e.name, u, target, opts) for e in effs
                 for u in e.gap_points(target.test_where_compared(y0), y0, dt)]
    say(f"coarse grids: {len(jobs)} simulations over {len(effs)} candidates")
    grid = ex.map(grid_task, jobs)
    t_grid = time.perf_counter() - t_start
    starts, refs, n_grid, grid_by = [], [], {}, {}
    for e in effs:
        pts = [(u, S) for (name, _), (u, S) in zip([(j[1], j[2]) for j in jobs], grid) if name == e.name]
        n_grid[e.name] = len(pts)
        grid_by[e.name] = [(u, target.bic(S, len(e.parameters) + n_nz)) for u, S in pts]
        fc = fit_codes(target, [e], opts)
        u, S = min(pts, key=lambda p: target.neg2loglik(p[1], fc))
        starts.append(u)
        refs.append(S)
    order = sorted(range(len(effs)), key=lambda i: target.bic(refs[i], len(effs[i].parameters) + n_nz))
    top = set(order[:opts.refine_top])
    todo = [i for i in range(len(effs)) if i in top]
    say(f"refining the {len(todo)} best candidates")
    done = ex.map(refine_task, [(scenario, [effs[i].name], list(starts[i]) + u_nz0, target, opts, refs[i],
                                 np.concatenate([_spacing(effs[i]), np.ones(n_nz)])) for i in todo])
    for S_b, nz in ex.map(baseline_task, [(scenario, done[j]["nuisance"], target, opts) for j in range(len(todo))]):
        if target.neg2loglik(S_b) < target.neg2loglik(S0):
            S0, nz0 = S_b, nz
    bic0, gap0 = target.bic(S0, n_nz), target.gap(S0)
    fits = []
    for i, e in enumerate(effs):
        if i in top:
            fits.append(done[todo.index(i)])
        else:
            k = len(e.parameters)
            fits.append({"unit": list(starts[i]) + u_nz0, "S": refs[i], "changes": {e.name: e.from_unit(starts[i])},
                         "nfev": 0, "jac": np.full((1, k + n_nz), np.nan).tolist(), "cost": float("nan"),
                         "n_resid": 1, "nuisance": nuisance_values(opts, u_nz0)})
    args = {e.name: ([e], f, n_grid[e.name]) for e, f in zip(effs, fits)}
    cands = _ranked(args, target, S0, bic0, gap0, opts)
    cands, args, S0, nz0, settled = _settle_margin(scenario, cands, args, target, opts, ex, S0, nz0, say)
    cands, args, tie = _break_tie(scenario, cands, args, target, opts, ex, S0, say)
    bic0, gap0 = target.bic(S0, n_nz), target.gap(S0)
    t_fit = time.perf_counter() - t_start
    pair, pairs, n_pair_sims = None, [], 0
    if opts.pair and len(cands) >= 2:
        say("pairs: joint grid of the best candidates")
        pf = _fit_pairs(scenario, grid_sc, effs, cands, grid_by, target, opts, ex, u_nz0, S_grid0)
        for S_b, nz in ex.map(baseline_task, [(scenario, f["nuisance"], target, opts) for _, f, _ in pf]):
            if target.neg2loglik(S_b) < target.neg2loglik(S0):
                S0, nz0 = S_b, nz
        bic0, gap0 = target.bic(S0, n_nz), target.gap(S0)
        for es, f, ng in pf:
            n_pair_sims += ng + f["nfev"]
            for a, b in ((es[0], es[1]), (es[1], es[0])):
                single = _pair_projection(scenario, a, b, _reorder(f, es, a, b), target, opts, codes)
                fc = fit_codes(target, [a], opts)
                if single is not None and target.neg2loglik(single["S"], fc) < \
                        target.neg2loglik(args[a.name][1]["S"], fc):
                    args[a.name] = ([a], single, args[a.name][2] + ng + f["nfev"])
        cands = _ranked(args, target, S0, bic0, gap0, opts)
        pairs = sorted((_candidate(f"{es[0].name}+{es[1].name}", es, f, target, S0, bic0, gap0, opts, ng)
                        for es, f, ng in pf), key=lambda c: c.bic)
        pair = next((c for c in pairs if not c.confounded_by and not c.within_input), pairs[0] if pairs else None)
    accepted = [c for c in cands if _accept(c, opts)]
    verdict = accepted[0].name if accepted else "none"
    pair_test = None
    if pair is not None and _accept(pair, opts):
        pair_test = pair_beyond_single(target, S0, accepted[0] if accepted else cands[0], pair, opts)
        if pair_test["passes"]:
            verdict = pair.name
    warnings = record_notes + nuisance_warnings(nz0, opts, "baseline")
    warnings += confounding_warnings(cands + ([pair] if pair is not None else []), opts, target)
    single = accepted[0] if accepted else cands[0] if cands else None
    held = [c for c in pairs if c.within_input and not c.confounded_by and (pair is None or c.bic < pair.bic)
            and pair_beyond_single(target, S0, single, replace(c, within_input={}), opts)["passes"]]
    warnings += input_uncertainty_warnings(cands + held, opts)
    d = Diagnosis(verdict=verdict, effects=cands, pair=pair, pairs=pairs,
                  baseline={"gap": gap0, "bic": bic0, "by_channel": target.gap_by_channel(S0), "nuisance": nz0,
                            "gap_at_stated_conditions": target.gap(S_nom), "S": S0,
                            "within_u_val": ({c: S0[c] <= target.U[c] for c in target.codes}
                                             if target.U is not None else None)},
                  target=target, scenario=scenario, options=opts, pair_test=pair_test,
                  test_source=str(source) if source else _source_of(test),
                  test_channels={"not_read": dict(getattr(test, "unread", {})),
                                 "recoded": dict(getattr(test, "recoded", {}))},
                  refined_near_margin=settled["candidates"], tie_searched=tie["candidates"])
    n_probe = 0
    d.warnings = warnings
    if d.best() is not None:
        warnings += d.best().warnings
        counts = None
        if opts.interval_level > 0:
            best = d.best()
            counts = ex.map(iv.counts_task, [(nuisance_scenario(scenario, best.nuisance), best.changes, target,
                                              opts)])[0]
            n_probe += 1
        fc, counts, n = _module_check(d, scenario, target, opts, ex, counts, S0, bic0, gap0, say)
        n_probe += n
        if opts.interval_level > 0:
            say(f"the verdict's {100 * opts.interval_level:g}% likelihood-ratio intervals")
            best = d.best()
            probes = iv.plan(best)
            sc_best = nuisance_scenario(scenario, best.nuisance)
            energies = ex.map(iv.probe_task, [(sc_best, pr[4], target, opts) for pr in probes])
            if fc:
                counts = {c: counts[c] for c in fc}
            best.intervals = iv.intervals(best, probes, energies, target, target.scenario, opts.interval_level,
                                          counts)
            n_probe += len(probes)
    if val is not None:
        sims = {"baseline": val.base}
        if d.best() is not None:
            sim = target.simulate(nuisance_scenario(scenario, d.best().nuisance), d.best().changes, opts)
            sims[d.verdict] = (dict(sim.quantities) if target.p is None else
                               {c: np.asarray(v) for c, v in sim.y.items()})
        d.validation = val.to_dict(sims)
        d.validation["baseline_nuisance"] = nz0
        d.unexplained = explain_gap(d)
    if holdout is not None:
        say("held-out test")
        d.holdout = evaluate_holdout(d, holdout, holdout_scenario or scenario, client, holdout_source)
        d.warnings += d.holdout["notes"]
    d.timing = {"grid_s": t_grid, "fit_s": t_fit - t_grid, "total_s": time.perf_counter() - t_start,
                "simulations": 1 + base_fit["nfev"] + len(jobs) + sum(f["nfev"] for f in fits) + n_pair_sims
                + settled["simulations"] + tie["simulations"]
                + (2 + opts.mc_samples if val is not None else 0) + n_probe}
    return d


def _module_check(d, scenario, target, opts, ex, counts, S0, bic0, gap0, say):
    """The verdict refitted on the channels it acts through (diagnose.module_conflict; module docstring, "Module
    check"): d.module_check, the verdict's candidate replaced by the refit's (decided as before), and on a
    conflict a warning. Returns the channels of the verdict's intervals (None: all), the effective samples there
    at its fit and the simulations run."""
    best = d.best()
    fc = fit_codes(target, [fx.get(n) for n in best.changes], opts)
    codes_x = mc.applies(best, target, opts, fit_codes)
    if not codes_x:
        return fc, counts, 0
    say("the verdict refitted on the channels it acts through")
    refit, *prof = ex.map(refine_task, mc.refit_args(best, scenario, target, opts, _spacing, nuisance_unit))
    d.module_check = mc.conflict(best, refit, prof[0] if prof else None, codes_x, target,
                                 opts.interval_level or 0.95, counts)
    d.module_check["words"] = mc.words(d.verdict, d.module_check)
    n = d.module_check["simulations"]
    used = _candidate(best.name, [fx.get(k) for k in best.changes], refit, target, S0, bic0, gap0, opts,
                      best.nfev + n)
    used.decision = {"fit_channels": "all", "delta_bic": best.criterion["delta_vs_baseline"],
                     "shrinkage": best.shrinkage, "shrinkage_explained": best.shrinkage_explained,
                     "meets_criteria": True}
    used.fit_channels = list(codes_x)
    d.replace_verdict(used)
    d.warnings += ([d.module_check["words"]] if d.module_check["conflict"] else []) + \
        [w for w in used.warnings if w not in d.warnings]
    if counts is not None:
        counts = ex.map(iv.counts_task, [(nuisance_scenario(scenario, used.nuisance), used.changes, target, opts)])[0]
        n += 1
    return list(codes_x), counts, n


def input_uncertainty_warnings(cands, opts):
    """A candidate that would meet every criterion but changes only inputs within their stated uncertainty
    (within_input_uncertainty): it is not accepted, and the warning says which and by how much."""
    out = []
    for c in cands:
        if c.within_input and _accept(replace(c, within_input={}), opts):
            what = "; ".join(f"{e}: " + ", ".join(f"{k} x{v:.3g}" for k, v in c.changes[e].items())
                             + f" (1 sigma {100 * sd:g}% of the log)" for e, sd in c.within_input.items())
            out.append(f"{c.name} would explain the gap, but not accepted: {what} lies within "
                       f"{INPUT_TOLERANCE_SD:g} sigma of the stated input uncertainty that u_val's Monte Carlo draws, "
                       "a calibration inside the tolerance rather than an unmodelled effect")
    return out


def confounding_warnings(cands, opts, target):
    """A candidate that would meet every criterion but is confounded by an unexplained longitudinal gap
    (driving_gap): it is not accepted, and the warning says where the gap that decides it lies."""
    out = []
    for c in cands:
        if c.confounded_by and _accept(replace(c, confounded_by=[]), opts):
            ratio, worst = max((c.S[x] / max(target.U[x], 1e-300), x) for x in c.confounded_by)
            out.append(f"{c.name} would explain the {', '.join(c.explained_channels) or 'response'} gap, but not "
                       f"accepted: the longitudinal channels it responds to keep a gap it does not change "
                       f"({worst}: residual energy {ratio:.1f} x u_val's), "
                       "so the cause of that gap may cause the rest")
    return out


def _reorder(f, es, a, b):
    """A pair fit's dict with its effects in the order (a, b) (unit coordinates and Jacobian columns)."""
    if es[0] is a:
        return f
    k1, k2 = len(es[0].parameters), len(es[1].parameters)
    u = list(f["unit"])
    J = np.asarray(f["jac"], float)
    out = dict(f)
    out["unit"] = u[k1:k1 + k2] + u[:k1] + u[k1 + k2:]
    if J.ndim == 2 and J.shape[1] >= k1 + k2:
        out["jac"] = np.concatenate([J[:, k1:k1 + k2], J[:, :k1], J[:, k1 + k2:]], axis=1).tolist()
    return out


def _source_of(test):
    """The test's file (a quantities file's path when it carries one)."""
    if isinstance(test, dict):
        return str(getattr(test, "source", None) or "<published quantities>")
    return getattr(test, "source", "<test>")


def explain_gap(d):
    """Where the gap the verdict leaves lies against u_val, in words: the baseline's when the verdict is `none`
    (and the verdict's model's otherwise), channels whose residual energy exceeds U_c, then the phase x band
    cells and derived quantities with the largest E / u_val (diagnose.validation.where_unexplained)."""
    from drake_railcrash.diagnose.validation import channel_words, where_unexplained
    t = d.target
    label = "baseline" if d.verdict == "none" else d.verdict
    S = d.best().S if d.best() is not None else d.baseline["S"]
    e = d.validation["channel_energy"]
    chans = [{"channel": c, "residual_over_u_val_energy": (S[c] / e[c]["total"] if e[c]["total"] > 0 else None),
              "words": channel_words(c)} for c in t.codes]
    chans.sort(key=lambda r: -(r["residual_over_u_val_energy"] or 0))
    where = where_unexplained(d.validation, label)
    above = [r for r in chans if (r["residual_over_u_val_energy"] or 0) > 1]
    if not above:
        text = (f"The gap left by {'the baseline' if label == 'baseline' else label} is within the validation "
                "uncertainty in every channel (residual energy <= u_val energy).")
    else:
        lead = "; ".join(f"{r['words']} {r['residual_over_u_val_energy']:.1f} x" for r in above[:3])
        text = (f"Unexplained by {'any candidate' if label == 'baseline' else label}: residual energy above the "
                f"validation uncertainty in {lead} (of u_val's energy). Largest: "
                + "; ".join(w["words"] for w in where[:4]) + ".")
    return {"model": label, "channels": chans, "largest": where, "words": text}


def evaluate_holdout(d, test, scenario, client=None, source=None):
    """The verdict's effect and fitted parameters applied to a test not used in the fit: gap before and after,
    each with the held-out test's own measurement nuisance fitted (the effect's parameters held); notes: what its
    processing did that a reader must know (gravity removed, a late film record held back, a film origin removed)."""
    opts = d.options
    if isinstance(test, dict):
        opts = replace(opts, eval_s=max(opts.eval_s, scenario.simulation.duration_s - opts.sim_margin_s))
    target = make_target(test, scenario, opts)
    notes = preprocess.record_notes(test, target.p.t0) + left_out_notes(target) if target.p is not None else []
    best = d.best()
    changes = best.changes if best else {}
    jobs = [(scenario, target, opts, None)] + ([(scenario, target, opts, changes)] if best else [])
    fits = Executor(client).map(fit_nuisance, jobs)
    S0 = fits[0]["S"]
    S1 = fits[-1]["S"]
    g0, g1 = target.gap(S0), target.gap(S1)
    chans = [c for c in (best.explained_channels if best else []) if c in target.codes]
    gc0, gc1 = target.gap_by_channel(S0), target.gap_by_channel(S1)
    x0 = sum(gc0[c] for c in chans)
    shr_x = (1 - sum(gc1[c] for c in chans) / x0) if x0 > 0 else 0.0
    h = {"shrinkage_explained_channels": shr_x, "explained_channels": chans,
         "test": str(source) if source else _source_of(test),
         "scenario": scenario.name, "effect": d.verdict, "changes": changes, "notes": notes,
         "gap_before": g0, "gap_after": g1, "shrinkage": (1 - g1 / g0) if g0 > 0 else 0.0,
         "nuisance_before": fits[0]["nuisance"], "nuisance_after": fits[-1]["nuisance"],
         "by_channel": {c: {"gap_before": gc0[c], "gap_after": gc1[c]} for c in gc0}}
    h["worse"] = holdout_worse(h)
    h["words"] = holdout_words(h, target.kind)
    return h


HOLDOUT_WORSE_GAP = 0.02
HOLDOUT_WORSE_SHARE = 0.1


def holdout_worse(h):
    """The held-out channels the verdict's change makes worse: the gap rises by at least HOLDOUT_WORSE_GAP (of the
    test's energy; a quantity's: of its squared error in tolerances) and HOLDOUT_WORSE_SHARE of its own gap before;
    largest rise first."""
    rows = [(c, v["gap_before"], v["gap_after"]) for c, v in h["by_channel"].items()
            if v["gap_after"] - v["gap_before"] >= max(HOLDOUT_WORSE_GAP, HOLDOUT_WORSE_SHARE * v["gap_before"])]
    rows.sort(key=lambda r: r[1] - r[2])
    return [{"channel": c, "gap_before": a, "gap_after": b} for c, a, b in rows]


def holdout_words(h, kind="time histories"):
    """What the held-out test says of the verdict, in words: the gap removed where the fit explained it and overall,
    and where the fitted change adds gap (a response of the model to that change that the test does not show)."""
    from drake_railcrash.diagnose.validation import channel_words
    if h["effect"] == "none":
        return "Held-out test: the verdict is none, so nothing is applied to it."
    def share(x):
        return f"removes {100 * x:.0f}%" if x >= 0 else f"adds {-100 * x:.0f}%"
    text = f"Held-out test: the fitted {h['effect']} {share(h['shrinkage'])} of its gap over all channels"
    if h["explained_channels"] and kind == "time histories":
        text += (f" and {share(h['shrinkage_explained_channels'])} in the {len(h['explained_channels'])} "
                 "channel(s) it explained in the fit")
    text += "."
    if h["worse"]:
        shown = h["worse"][:3]
        per = ("of the test's energy" if kind == "time histories"
               else "squared error in tolerances beyond 1")
        text += (" It adds gap in " + "; ".join(f"{channel_words(w['channel'])}, {w['gap_before']:.2f} -> "
                                                 f"{w['gap_after']:.2f} {per}" for w in shown)
                 + (f" and {len(h['worse']) - len(shown)} more channel(s)" if len(h["worse"]) > len(shown) else "")
                 + ": there the model's response to the fitted change differs from the test's (a difference of "
                 "model form, or a cause the candidates lack).")
    return text


# ------------------------------------------------------------------------------------------------ report


