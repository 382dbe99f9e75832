"""Likelihood-ratio intervals of the verdict's fitted parameters, one-sided where the test does not bound them.

The Gauss-Newton standard deviation (attribution._uncertainty) assumes a likelihood quadratic in the parameters.
Many effects are not: Coulomb friction stops acting more once the wall holds the car's end (beyond that coefficient
the test is the same), and a push-back force above the structure's crush force never lets the coupler push back.
There a "value +/- sd" reads as a two-sided bound the test does not give. So the verdict's candidate is probed along
each of its parameters in turn (the others and the measurement nuisance held at their fitted values: a conditional
interval, narrower than the profile one that re-fits the nuisance at every point), at fit-coordinate offsets
PROBES on either side and at the parameter's fit bounds. The interval at `level` is where D(u) <= chi2_1(level),
D the rise of -2 ln L over its minimum (over the fit and the probes), its ends interpolated between the last point
inside and the first outside linearly in sqrt(D) (exact where the likelihood is Gaussian). An end with no point
outside up to the fit bound is open: the test bounds the parameter on the other side only
("friction_coefficient >= 0.12").

Likelihood. A quantities test's tolerances are a known variance: -2 ln L = sum r^2 (attribution.Target). For time
histories, -2 ln L = sum_c m_c ln S_c, the per-channel Gaussian likelihood with its variance unknown, where m_c is
the effective number of independent samples of the channel's residual at the fit (effective_samples: the record
length over the residual's integrated autocorrelation time, at most 2 B T). The ranking's BIC counts every channel
as 2 B T samples, right for band-limited white noise; a residual left by model-form error can be a slow, smooth
shape with far fewer independent samples, and counting it as white would make the interval as narrow as if it were
noise. (In the independent benchmark the residuals' counts are mostly 20 to 30 of 30 per channel: they are nearly
white in the 0-60 Hz band, and the weighing widened the intervals little.)

What the intervals do not include: the model-form error. A model of the wrong form fits a biased parameter, and no
likelihood of one test measures that bias (in the independent benchmark the truth lies inside the 95% interval in 6
of 21 right verdicts, three of them wall frictions bounded on one side only: benchmarks/independent_benchmark.md).
The intervals say how well this model's parameter is determined by the test, which is what they are for: a flat side
(one-sided interval), an interval much narrower or wider than the Gauss-Newton one.

The interval of a shared-form parameter (Effect.shared: the units both forms of an effect define) is the range of
its values at every parameter's interval ends and at the fit, open on a side whose extreme comes from an open end.
"""
from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from drake_railcrash.diagnose import effects as fx

PROBES = (0.04, 0.12, 0.3)


def effective_samples(r, n_band):
    """Effective number of independent samples of a residual series r (equally spaced): len(r) / tau, with tau
    = 1 + 2 sum_k rho_k the integrated autocorrelation (in samples) summed up to its first non-positive lag,
    capped at n_band (2 B T, the count of band-limited white noise)."""
    r = np.asarray(r, float) - np.mean(r)
    n = r.size
    if n < 3 or not np.any(r):
        return float(min(n_band, max(n, 1)))
    f = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    rho = acf / acf[0]
    stop = np.flatnonzero(rho[1:] <= 0.0)
    k = int(stop[0]) + 1 if stop.size else n
    tau = 1.0 + 2.0 * float(np.sum(rho[1:k]))
    return float(min(n_band, max(n / tau, 1.0)))


def counts_task(scenario, changes, target, opts):
    """{channel: effective samples of the residual} of the model with `changes` at `scenario` (a Dask task;
    None for a quantities target, whose tolerances are a known variance)."""
    if target.p is None:
        return None
    r = target.residuals(target.simulate(scenario, changes, opts))
    return {c: effective_samples(r[c], target.n_eff[c]) for c in target.codes}


def probe_points(u):
    """The fit coordinates probed about u in [0, 1]: u -/+ PROBES and both bounds, without u itself."""
    pts = {round(float(np.clip(u + s, 0.0, 1.0)), 9) for d in PROBES for s in (-d, d)} | {0.0, 1.0}
    return sorted(p for p in pts if abs(p - u) > 1e-6)


def probe_task(scenario, changes, target, opts):
    """Residual energies of the model with `changes` ({effect: parameters}) at `scenario` (a Dask task)."""
    return target.energies(target.simulate(scenario, changes, opts))


def _end(us, ds, u0, thr, step):
    """(fit coordinate of the interval's end on one side of u0, open) from probes (us, ds) sorted by u."""
    side = [(u, d) for u, d in zip(us, ds) if (u - u0) * step > 0]
    side.sort(key=lambda p: (p[0] - u0) * step)
    last_u, last_d = u0, 0.0
    for u, d in side:
        if d > thr:
            a, b = np.sqrt(max(last_d, 0.0)), np.sqrt(d)
            w = (np.sqrt(thr) - a) / (b - a) if b > a else 0.0
            return last_u + w * (u - last_u), False
        last_u, last_d = u, d
    return last_u, True


def plan(cand):
    """[(effect, parameter index, fit coordinate u, probe u, changes)] of every probe of a candidate."""
    out = []
    effs = [fx.get(n) for n in cand.changes]
    for e in effs:
        u0 = e.to_unit(cand.changes[e.name])
        for j, p in enumerate(e.parameters):
            for up in probe_points(u0[j]):
                uu = list(u0)
                uu[j] = up
                ch = {k: dict(v) for k, v in cand.changes.items()}
                ch[e.name] = e.from_unit(uu)
                out.append((e, j, u0[j], up, ch))
    return out


def _loglik(target, counts):
    if counts is None:
        return target.neg2loglik
    return lambda S: float(sum(counts[c] * np.log(max(S[c], 1e-300)) for c in counts))


def intervals(cand, probes, energies, target, scenario, level, counts=None):
    """{'parameters': {key: interval}, 'shared': {key: interval}, 'level', 'probes'} from the probes' residual
    energies; an interval is {'lo', 'hi', 'lo_open', 'hi_open'} in the parameter's units. counts: each channel's
    effective samples of the residual at the fit (counts_task; None: the target's own likelihood)."""
    thr = float(chi2.ppf(level, 1))
    ll = _loglik(target, counts)
    lls = [ll(S) for S in energies]
    ref = min([ll(cand.S)] + lls)
    d_fit = ll(cand.S) - ref
    pair = len(cand.changes) > 1
    params, shared, n_probe = {}, {}, 0
    shared_ends = {}
    for e in {pr[0].name: pr[0] for pr in probes}.values():
        u0 = e.to_unit(cand.changes[e.name])
        for j, p in enumerate(e.parameters):
            rows = [(pr[3], v - ref) for pr, v in zip(probes, lls) if pr[0].name == e.name and pr[1] == j]
            n_probe += len(rows)
            us, ds = [r[0] for r in rows], [r[1] for r in rows]
            ends = []
            for step in (-1, 1):
                ue, is_open = _end(us, ds, u0[j], max(thr, d_fit), step)
                ends.append((ue, is_open))
            vals = [p.from_unit(ue) for ue, _ in ends]
            lo_i, hi_i = (0, 1) if vals[0] <= vals[1] else (1, 0)
            key = f"{e.name}.{p.key}" if pair else p.key
            params[key] = {"lo": vals[lo_i], "hi": vals[hi_i], "lo_open": ends[lo_i][1], "hi_open": ends[hi_i][1],
                           "value": cand.changes[e.name][p.key]}
            for ue, is_open in ends:
                uu = list(u0)
                uu[j] = ue
                at_end = e.from_unit(uu)
                for k, v in (e.shared_parameters(at_end, scenario) if scenario is not None else {}).items():
                    shared_ends.setdefault((e.name, k), []).append((v, is_open))
    for (name, k), vs in shared_ends.items():
        fit_v = fx.get(name).shared_parameters(cand.changes[name], scenario)[k]
        vs = vs + [(fit_v, False)]
        lo, hi = min(vs, key=lambda t: t[0]), max(vs, key=lambda t: t[0])
        shared[f"{name}.{k}" if pair else k] = {"lo": lo[0], "hi": hi[0], "lo_open": lo[1], "hi_open": hi[1],
                                                "value": fit_v}
    method = ("statistical: likelihood ratio, conditional on the fitted nuisance and the other parameters, "
              "without the model-form error")
    if counts is not None:
        method += ", each channel weighed by its residual's effective samples"
    return {"parameters": params, "shared": shared, "level": level, "threshold": thr, "probes": n_probe,
            "method": method, "effective_samples": counts}


def contains(iv, v):
    """Whether value v lies in interval iv (an open end is unbounded)."""
    return bool((iv["lo_open"] or v >= iv["lo"]) and (iv["hi_open"] or v <= iv["hi"]))


def words(key, iv):
    """'0.12 <= friction_coefficient' / 'a <= k <= b' for an interval."""
    lo = None if iv["lo_open"] else f"{iv['lo']:.3g}"
    hi = None if iv["hi_open"] else f"{iv['hi']:.3g}"
    if lo is None and hi is None:
        return f"{key}: not bounded by the test within its fit range"
    if lo is None:
        return f"{key} <= {hi}"
    if hi is None:
        return f"{key} >= {lo}"
    return f"{lo} <= {key} <= {hi}"
