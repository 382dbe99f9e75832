"""Validation uncertainty in the manner of ASME V&V 20-2009: the comparison error E = S - D of the simulation S
against the test D, judged against u_val = sqrt(u_num^2 + u_input^2 + u_D^2), so that a gap within u_val is not
taken for a model error and a candidate effect counts only for what it removes beyond u_val.

  u_num    numerical: the time-step convergence of the baseline, run at the scenario's step h and at h/2; with the
           discrete plant's first-order step (p = 1) the error of the h solution is |S_h - S_h/2| 2^p / (2^p - 1)
           (Richardson; V&V 20 Section 5).
  u_input  input: the standard deviation of S over a Monte Carlo of the stated input uncertainties (each car's
           mass, the impact speed, each crush curve's force scale, normal 1 sigma, truncated at 3 sigma, a fixed
           seed; on the wall also each car body's inertias and CG height, thesis 3.2.4), run as tasks on the Dask
           cluster (V&V 20 Section 6, the sampling method).
  u_D      measurement: the test's pre-impact noise after the same processing (its variance sigma_c^2).

All on the diagnoser's processed signals (0-60 Hz, 1 kHz, the interval of evaluation). Per channel the energies
U_c = n_c mean(u_val^2) are on the scale of the residual energies S_c; per crash phase (compare.crash_phases, from
the test's car 1 longitudinal acceleration) x band (0-5, 5-20, 20-60 Hz, compare.band_split) E and u_val are RMS
values; per derived quantity (peak |a|, velocity change int a dt of a longitudinal acceleration, peak and final
displacement) E and u_val in SI.
"""
from __future__ import annotations

import math

import numpy as np

from drake_railcrash import units as u
from drake_railcrash.diagnose import conditions
from drake_railcrash.diagnose.signals import channel_band_hz

BANDS_HZ = ((0.0, 5.0), (5.0, 20.0), (20.0, 60.0))
ORDER_P = 1
CHANNEL_WORDS = {"AC": "acceleration", "DS": "displacement"}
AXIS_WORDS = {"X": "longitudinal", "Y": "lateral", "Z": "vertical"}
STATION_WORDS = {"CG": "CG", "FR": "front", "RE": "rear"}


def channel_words(code):
    if len(code) != 15 or code[2:6] != "VEHC":
        return code
    return (f"car {code[0]} {STATION_WORDS.get(code[6:8], code[6:8])} {AXIS_WORDS.get(code[14], code[14])} "
            f"{CHANNEL_WORDS.get(code[12:14], code[12:14])} ({code})")


def input_samples(scenario, opts):
    """The Monte Carlo's scenarios: stated speed, each car's mass and each crush curve's force scale drawn
    normal (1 sigma: opts.speed_sd, mass_sd, crush_sd; truncated at 3 sigma) from a fixed seed; on the wall, each
    car body's roll, pitch and yaw inertias scaled together, log-normal (1 sigma of the log: opts.inertia_sd), and
    its CG height shifted (1 sigma: opts.cg_sd_in), from a second stream of the same seed (thesis 3.2.4: the shake
    test put the inertias ~50% above the model's and the CG 0.3 to 7.3 in higher, too uncertain to adopt), and the
    secondary suspension's vertical and lateral stiffness and damping each scaled, log-normal (1 sigma of the log:
    opts.suspension_sd), from a third (thesis 3.2: the suspension values are estimates adapted from the truck's
    data; Section 6.3 could not tune them against the test)."""
    rng = np.random.default_rng(opts.mc_seed)
    body_rng = np.random.default_rng([opts.mc_seed, 1])
    susp_rng = np.random.default_rng([opts.mc_seed, 2])
    n_mass, n_crush = len(conditions.mass_sections(scenario)), len(conditions.crush_keys(scenario))
    wall = not scenario.collision.enabled
    out = []
    for _ in range(opts.mc_samples):
        z = np.clip(rng.standard_normal(6 if wall else 1 + n_mass + n_crush), -3.0, 3.0)
        zm, zc = (z[1:3], z[3:6]) if wall else (z[1:1 + n_mass], z[1 + n_mass:])
        over = {**conditions.speed_overrides(scenario, 1 + opts.speed_sd * z[0]),
                **conditions.mass_overrides(scenario, [1 + opts.mass_sd * x for x in zm[:n_mass]]),
                **conditions.crush_overrides(scenario, [1 + opts.crush_sd * x for x in zc])}
        if wall:
            zb = np.clip(body_rng.standard_normal((n_mass, 2)), -3.0, 3.0)
            over.update(conditions.body_overrides(scenario, np.exp(opts.inertia_sd * zb[:, 0]),
                                                  opts.cg_sd_in * zb[:, 1]))
            if opts.suspension_sd:
                zs = np.clip(susp_rng.standard_normal(len(conditions.SUSPENSION_KEYS)), -3.0, 3.0)
                over.update(conditions.suspension_overrides(scenario, np.exp(opts.suspension_sd * zs)))
        out.append(scenario.with_overrides(over, "validation Monte Carlo"))
    return out


INPUT_EFFECTS = {"suspension_tuning": "suspension_sd"}
INPUT_TOLERANCE_SD = 2.0


def within_input_uncertainty(changes, scenario, opts):
    """The effects of `changes` ({effect: {parameter: value}}) that only restate an input's stated uncertainty:
    every parameter a scale on an input the Monte Carlo draws (INPUT_EFFECTS: the candidate and the option holding
    the 1 sigma of the log it draws, input_samples), fitted within INPUT_TOLERANCE_SD sigmas of the stated value.
    Such a change is a calibration inside the tolerance u_val already covers, not an unmodelled effect (a suspension
    0.9 or 1.1 times its estimate, thesis 3.2: "estimates"). {effect: sigma}; {} without the Monte Carlo's draws
    of it (validation off, its sigma 0, no scenario, or a collision scenario, where input_samples does not draw the
    suspension)."""
    if not opts.validation or scenario is None or scenario.collision.enabled:
        return {}
    out = {}
    for name, p in changes.items():
        key = INPUT_EFFECTS.get(name)
        sd = float(getattr(opts, key) or 0.0) if key else 0.0
        values = list((p or {}).values())
        if sd > 0 and values and all(v is not None and v > 0 and abs(math.log(v)) <= INPUT_TOLERANCE_SD * sd
                                     for v in values):
            out[name] = sd
    return out


def half_step(scenario):
    return scenario.with_overrides({"simulation.time_step_s": scenario.simulation.time_step_s / 2},
                                   "time-step convergence")


def band_split(y, rate_hz):
    from drake_railcrash.compare.compare import band_split as split
    return split(np.asarray(y, float), rate_hz, BANDS_HZ)


def phases(target, scenario):
    """The crash phases (compare.crash_phases) of the test's car 1 longitudinal acceleration on the diagnoser's
    time base: [(label, t1, t2)]."""
    from drake_railcrash.compare.compare import crash_phases
    p = target.p
    t = p.t
    a = p.y.get(p.detect)
    if a is None or target.valid.get(p.detect) is not None:
        return [("whole record", 0.0, float(t[-1]))]
    dt = float(t[1] - t[0])
    v0 = conditions.impact_speed_mph(scenario) * u.MPH
    v = v0 + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dt)])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    return [(w.label, w.t1, w.t2) for w in crash_phases(t, a, v, x, float(t[-1]))]


def derived(code, y, dt):
    """{quantity: value} of one processed channel (SI)."""
    if code[12:14] == "AC":
        out = {"peak": float(np.max(np.abs(y)))}
        if code[14] == "X":
            out["delta_v"] = float(np.trapz(y, dx=dt))
        return out
    return {"peak": float(np.max(np.abs(y))), "final": float(y[-1])}


class Validation:
    """u_val of a diagnosis's baseline: from the baseline signals y ({code: array}), the half-step run's and
    the Monte Carlo's, and the test's noise variances."""

    def __init__(self, target, base, half, samples, scenario, opts):
        self.target, self.opts = target, opts
        self.codes = target.codes
        self.base, self.half, self.samples = base, half, samples
        self.rate = opts.rate_hz
        self.dt = 1.0 / opts.rate_hz
        self.n = len(target.p.t)
        self.phases = phases(target, scenario)
        f = 2 ** ORDER_P / (2 ** ORDER_P - 1)
        self.u_num = {c: f * np.abs(base[c][:self.n] - half[c][:self.n]) for c in self.codes}
        self.u_input = {c: (np.std(np.array([s[c][:self.n] for s in samples]), axis=0, ddof=1)
                            if len(samples) > 1 else np.zeros(self.n)) for c in self.codes}
        self.u_d = {c: math.sqrt(target.p.noise.get(c) or 0.0) for c in self.codes}

    def energy(self):
        """U_c = n_c mean(u_num^2 + u_input^2 + u_D^2): the validation uncertainty on the residual energies'
        scale, with its three parts."""
        out = {}
        for c in self.codes:
            n, kept = self.target.n_eff[c], self.target.kept
            parts = {"numerical": n * float(np.mean(kept(c, self.u_num[c]) ** 2)),
                     "input": n * float(np.mean(kept(c, self.u_input[c]) ** 2)), "measurement": n * self.u_d[c] ** 2}
            out[c] = {"total": sum(parts.values()), **parts}
        return out

    def cells(self, sim):
        """Per channel, crash phase and band: E (RMS of band(S - D) over the phase) and u_val (RMS)."""
        out = {}
        for c in self.codes:
            r = sim[c][:self.n] - self.target.p.y[c]
            rb = band_split(r, self.rate)
            nb = band_split(self.base[c][:self.n] - self.half[c][:self.n], self.rate) * (2 ** ORDER_P / (2 ** ORDER_P - 1))
            sb = np.array([band_split(s[c][:self.n], self.rate) for s in self.samples]) if len(self.samples) > 1 \
                else np.zeros((1,) + rb.shape)
            ib = np.std(sb, axis=0, ddof=1) if len(self.samples) > 1 else np.zeros_like(rb)
            rows = []
            t = self.target.p.t
            top = channel_band_hz(c, self.opts)
            kept = self.target.valid.get(c)
            for label, t1, t2 in self.phases:
                m = (t >= t1) & (t < t2 + 1e-12) & (True if kept is None else kept)
                if not m.any():
                    continue
                for j, (lo, hi) in enumerate(BANDS_HZ):
                    e = math.sqrt(float(np.mean(rb[j][m] ** 2)))
                    ud2 = self.u_d[c] ** 2 * max(min(hi, top) - lo, 0.0) / top
                    uv = math.sqrt(float(np.mean(nb[j][m] ** 2 + ib[j][m] ** 2)) + ud2)
                    rows.append({"phase": label, "t1_s": t1, "t2_s": t2, "band_hz": [lo, hi], "E_rms": e,
                                 "u_val_rms": uv, "ratio": e / uv if uv > 0 else None})
            out[c] = rows
        return out

    def derived_table(self, sim):
        """Per channel and derived quantity: S, D, E = S - D and u_val (u_num, u_input, u_D), SI; none of a
        channel with defects (Target.valid), whose peak or final value is not the quantity measured."""
        T = (self.n - 1) * self.dt
        out = []
        for c in self.codes:
            if self.target.valid.get(c) is not None:
                continue
            qs, qd, qh = (derived(c, y[c][:self.n], self.dt) for y in (sim, self.target.p.y, self.half))
            qb = derived(c, self.base[c][:self.n], self.dt)
            qm = [derived(c, s[c][:self.n], self.dt) for s in self.samples]
            for k in qs:
                un = 2 ** ORDER_P / (2 ** ORDER_P - 1) * abs(qb[k] - qh[k])
                ui = float(np.std([q[k] for q in qm], ddof=1)) if len(qm) > 1 else 0.0
                ud = self.u_d[c] * (math.sqrt(T / (2 * self.opts.band_hz)) if k == "delta_v" else 1.0)
                uv = math.sqrt(un ** 2 + ui ** 2 + ud ** 2)
                e = qs[k] - qd[k]
                out.append({"channel": c, "quantity": k, "S": qs[k], "D": qd[k], "E": e, "u_num": un,
                            "u_input": ui, "u_D": ud, "u_val": uv, "ratio": abs(e) / uv if uv > 0 else None})
        return out

    def to_dict(self, sims):
        """{label: {cells, derived}} for each simulation in sims ({label: {code: array}}), with the channels'
        U_c."""
        return {"method": "ASME V&V 20: u_val = sqrt(u_num^2 + u_input^2 + u_D^2); E = S - D",
                "monte_carlo": {"samples": len(self.samples), "speed_sd": self.opts.speed_sd,
                                "mass_sd": self.opts.mass_sd, "crush_sd": self.opts.crush_sd,
                                "inertia_sd": self.opts.inertia_sd, "cg_sd_in": self.opts.cg_sd_in,
                                "suspension_sd": self.opts.suspension_sd,
                                "seed": self.opts.mc_seed},
                "numerical": {"order": ORDER_P, "steps_s": "h and h/2"},
                "bands_hz": [list(b) for b in BANDS_HZ], "phases": [list(p) for p in self.phases],
                "channel_energy": self.energy(),
                "models": {k: {"cells": self.cells(y), "derived": self.derived_table(y)} for k, y in sims.items()}}


def where_unexplained(val_dict, label="baseline", n=3):
    """Where the gap of `label` exceeds u_val most (phase x band cells and derived quantities, by E / u_val),
    and a sentence for each: [{kind, channel, ..., ratio, words}]."""
    m = val_dict["models"][label]
    cells = [(c, r) for c, rows in m["cells"].items() for r in rows if r["ratio"] is not None and r["ratio"] > 1]
    cells.sort(key=lambda cr: -(cr[1]["E_rms"] ** 2 - cr[1]["u_val_rms"] ** 2))
    unit = {"AC": ("g", 1 / u.G0), "DS": ("in", 1 / u.IN)}
    out = []
    for c, r in cells[:n]:
        name, f = unit.get(c[12:14], ("SI", 1.0))
        out.append({"kind": "phase x band", "channel": c, "phase": r["phase"], "band_hz": r["band_hz"],
                    "E_rms": r["E_rms"], "u_val_rms": r["u_val_rms"], "ratio": r["ratio"],
                    "words": f"{channel_words(c)}, {r['phase']} ({r['t1_s']:.3f}-{r['t2_s']:.3f} s), "
                             f"{r['band_hz'][0]:g}-{r['band_hz'][1]:g} Hz: E = {r['E_rms'] * f:.3g} {name} RMS "
                             f"against u_val = {r['u_val_rms'] * f:.3g} {name} ({r['ratio']:.1f} u_val)"})
    der = [r for r in m["derived"] if r["ratio"] is not None and r["ratio"] > 1]
    der.sort(key=lambda r: -r["ratio"])
    qunit = {"peak": None, "delta_v": ("mph", 1 / u.MPH), "final": None}
    for r in der[:n]:
        c = r["channel"]
        if r["quantity"] == c:
            out.append({"kind": "derived quantity", "channel": c, "quantity": c, "E": r["E"], "u_val": r["u_val"],
                        "ratio": r["ratio"], "words": f"{c}: simulation {r['S']:.4g}, test {r['D']:.4g}, E = "
                        f"{r['E']:+.3g} against u_val = {r['u_val']:.3g} ({r['ratio']:.1f} u_val)"})
            continue
        name, f = qunit.get(r["quantity"]) or unit.get(c[12:14], ("SI", 1.0))
        out.append({"kind": "derived quantity", "channel": c, "quantity": r["quantity"], "E": r["E"],
                    "u_val": r["u_val"], "ratio": r["ratio"],
                    "words": f"{r['quantity']} of {channel_words(c)}: simulation {r['S'] * f:.3g} {name}, test "
                             f"{r['D'] * f:.3g} {name}, E = {r['E'] * f:+.3g} {name} against u_val = "
                             f"{r['u_val'] * f:.3g} {name} ({r['ratio']:.1f} u_val)"})
    return out


class QuantityValidation:
    """u_val of a quantities-only test (published_tests): per quantity u_num and u_input as for signals, u_D the
    published tolerance; on the residual scale r = (S - D) / tol the validation energy is
    U = (u_num^2 + u_input^2 + tol^2) / tol^2."""

    def __init__(self, target, base, half, samples, opts):
        self.target, self.opts = target, opts
        self.codes = target.codes
        self.base, self.half, self.samples = base, half, samples

    def _parts(self, k):
        b, h = self.base.get(k), self.half.get(k)
        un = 2 ** ORDER_P / (2 ** ORDER_P - 1) * abs(b - h) if b is not None and h is not None else 0.0
        vals = [s.get(k) for s in self.samples if s.get(k) is not None]
        ui = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
        return un, ui, self.target.q[k][1]

    def energy(self):
        out = {}
        for k in self.codes:
            un, ui, tol = self._parts(k)
            out[k] = {"total": (un ** 2 + ui ** 2 + tol ** 2) / tol ** 2, "numerical": un ** 2 / tol ** 2,
                      "input": ui ** 2 / tol ** 2, "measurement": 1.0}
        return out

    def derived_table(self, sim):
        out = []
        for k in self.codes:
            s, (d, _) = sim.get(k), self.target.q[k]
            if s is None:
                continue
            un, ui, ud = self._parts(k)
            uv = math.sqrt(un ** 2 + ui ** 2 + ud ** 2)
            out.append({"channel": k, "quantity": k, "S": s, "D": d, "E": s - d, "u_num": un, "u_input": ui,
                        "u_D": ud, "u_val": uv, "ratio": abs(s - d) / uv})
        return out

    def to_dict(self, sims):
        return {"method": "ASME V&V 20: u_val = sqrt(u_num^2 + u_input^2 + u_D^2); E = S - D; u_D the published "
                          "tolerance",
                "monte_carlo": {"samples": len(self.samples), "speed_sd": self.opts.speed_sd,
                                "mass_sd": self.opts.mass_sd, "crush_sd": self.opts.crush_sd,
                                "inertia_sd": self.opts.inertia_sd, "cg_sd_in": self.opts.cg_sd_in,
                                "suspension_sd": self.opts.suspension_sd,
                                "seed": self.opts.mc_seed},
                "numerical": {"order": ORDER_P, "steps_s": "h and h/2"}, "bands_hz": [], "phases": [],
                "channel_energy": self.energy(),
                "models": {k: {"cells": {}, "derived": self.derived_table(q)} for k, q in sims.items()}}
