"""Likelihood-ratio intervals (diagnose.intervals) on likelihoods known in closed form: a Gaussian one, whose 95%
interval is the fit +/- 1.96 sigma exactly; one flat beyond a threshold, as Coulomb friction's is once the wall
holds the car's end (the interval is one-sided, open up to the fit bound); a two-parameter effect's shared form."""
import math

import pytest

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose import intervals as iv
from drake_railcrash.diagnose.attribution import Candidate


class Analytic:
    """A target whose -2 ln L is a given function of the parameters (the 'energies' carry the parameters)."""

    def __init__(self, f):
        self.f = f

    def neg2loglik(self, S):
        return self.f(S)


def _candidate(name, params):
    return Candidate(name=name, parameters=params, uncertainty={}, S=dict(params), k=len(params), bic=0.0,
                     criterion={}, gap_before=1.0, gap_after=0.5, shrinkage=0.5, noise_statistic=None,
                     noise_threshold=0.0, passes_noise=True, nfev=0, changes={name: dict(params)})


def _run(cand, f, scenario=None, level=0.95):
    probes = iv.plan(cand)
    energies = [pr[4][cand.name] for pr in probes]
    return iv.intervals(cand, probes, energies, Analytic(f), scenario, level)


def test_gaussian_likelihood_gives_fit_plus_minus_1_96_sigma():
    mu0, sd = 0.3, 0.05
    out = _run(_candidate("wall_friction", {"friction_coefficient": mu0}),
               lambda p: ((p["friction_coefficient"] - mu0) / sd) ** 2)
    r = out["parameters"]["friction_coefficient"]
    z = math.sqrt(3.841458820694124)
    assert r["lo"] == pytest.approx(mu0 - z * sd, rel=1e-6)
    assert r["hi"] == pytest.approx(mu0 + z * sd, rel=1e-6)
    assert not r["lo_open"] and not r["hi_open"]
    assert iv.words("friction_coefficient", r).startswith("0.202 <= friction_coefficient <= 0.398")


def test_flat_likelihood_beyond_sticking_gives_a_lower_bound_only():
    """Beyond mu = 0.15 the end no longer slides: every larger coefficient fits as well."""
    out = _run(_candidate("wall_friction", {"friction_coefficient": 0.2}),
               lambda p: (max(0.15 - p["friction_coefficient"], 0.0) / 0.01) ** 2)
    r = out["parameters"]["friction_coefficient"]
    assert r["hi_open"] and not r["lo_open"]
    assert r["hi"] == pytest.approx(fx.get("wall_friction").parameters[0].hi)
    assert 0.15 - 1.96 * 0.01 - 0.005 < r["lo"] < 0.15
    assert iv.words("friction_coefficient", r) == f"friction_coefficient >= {r['lo']:.3g}"


def test_shared_form_interval_spans_both_parameters():
    """The strain-rate increase at 30 ft/s, c (30/10)^p: its interval covers both parameters' ends."""
    sc = load_scenario("single-car")
    c0, p0 = 0.1, 0.5
    cand = _candidate("strain_rate_crush", {"rate_coefficient": c0, "rate_exponent": p0})
    out = _run(cand, lambda p: ((p["rate_coefficient"] - c0) / 0.01) ** 2 + ((p["rate_exponent"] - p0) / 0.1) ** 2,
               scenario=sc)
    sh = out["shared"]["dynamic_increase_at_30ftps"]
    inc = lambda c, p: fx.get("strain_rate_crush").shared_parameters(
        {"rate_coefficient": c, "rate_exponent": p}, sc)["dynamic_increase_at_30ftps"]
    z = 1.959963984540054
    assert sh["value"] == pytest.approx(inc(c0, p0))
    assert sh["lo"] == pytest.approx(min(inc(c0 - z * 0.01, p0), inc(c0, p0 - z * 0.1)), rel=1e-6)
    assert sh["hi"] == pytest.approx(max(inc(c0 + z * 0.01, p0), inc(c0, p0 + z * 0.1)), rel=1e-6)
    assert out["probes"] == len(iv.plan(cand))


def test_effective_samples_of_white_and_of_smooth_residuals():
    """Band-limited white noise has 2 B T independent samples; a smooth systematic shape (a 3 Hz misfit over
    0.3 s, as a model-form residual) has a handful."""
    import numpy as np
    from scipy.signal import butter, sosfiltfilt
    rate, T, B = 1000.0, 0.3, 60.0
    t = np.arange(0, T, 1 / rate)
    rng = np.random.default_rng(3)
    sos = butter(8, B, fs=rate, output="sos")
    white = [iv.effective_samples(sosfiltfilt(sos, rng.normal(size=20 * t.size))[:t.size * 20], 2 * B * T * 20)
             for _ in range(5)]
    assert np.median(white) == pytest.approx(2 * B * T * 20, rel=0.35)
    smooth = iv.effective_samples(np.sin(2 * np.pi * 3 * t), 2 * B * T)
    assert smooth < 5
