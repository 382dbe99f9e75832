"""What the diagnoser compares: a test or a simulation processed the same way (processing.preprocess, then the
bands below band_hz at 1 kHz over the interval of evaluation), with the noise floor of the test's pre-impact record;
and the simulations behind the fits, cached on disk by their resolved scenario (the module docstring of
diagnose.attribution gives the measures built on them)."""
from __future__ import annotations

import ast
import functools
import hashlib
import io
import json
import math
from dataclasses import asdict, dataclass, field, replace
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np
from scipy.signal import butter, sosfiltfilt

from drake_railcrash.diagnose import effects as fx
from drake_railcrash.errors import InputError
from drake_railcrash.io.atomic import write_bytes
from drake_railcrash.processing.quality import defects
from drake_railcrash.processing.preprocess import (apply_filters, difference_sigma, filter_chain, has_pre_impact,
                                                 impact_time, pick_channel, prepare)

CHANNELS = ("?0VEHC??0000ACX?", "?0VEHC??0000ACY?", "?0VEHC??0000ACZ?", "?0VEHCFR0000DSY?", "?0VEHCFR0000DSZ?")
DETECTION = ("10VEHCCG0000ACX", "10VEHCFR0000ACX", "10VEHCRE0000ACX")
REQUIRED = "10VEHC??0000ACX?"
LEAD_S = 0.05
TAIL_S = 0.03
DEFECT_REACH = 0.01
MIN_VALID_FRACTION = 0.1


@dataclass(frozen=True)
class DiagnoseOptions:
    eval_s: float = 0.3
    sim_margin_s: float = 0.04
    rate_hz: float = 1000.0
    grid_rate_hz: float = 10000.0
    band_hz: float = 60.0
    band_order: int = 4
    channels: tuple = CHANNELS
    threshold_g: float = 0.5
    noise_sigma: float = 5.0
    bic_margin: float = 10.0
    min_shrinkage: float = 0.3
    noise_p: float = 1e-3
    max_nfev: int = 8
    diff_step: float = 0.01
    pair: bool = True
    refine_top: int = 4
    pair_extra_shrinkage: float = 0.3
    pair_min_share: float = 0.1
    nuisance: bool = True
    nuisance_bound: float = 0.03
    nuisance_max_nfev: int = 4
    nuisance_diff_step: float = 0.05
    nuisance_warn_fraction: float = 0.95
    pair_top: int = 3
    pair_grid_levels: int = 4
    pair_refine: int = 2
    validation: bool = True
    interval_level: float = 0.95
    mc_samples: int = 12
    mc_seed: int = 15
    speed_sd: float = 0.01
    mass_sd: float = 0.01
    crush_sd: float = 0.05
    inertia_sd: float = 0.2
    cg_sd_in: float = 2.0
    suspension_sd: float = 0.1
    rigid_band_hz: float = 0.0
    stations: str | None = None
    cache_dir: str | None = None
    report: bool = True
    fit_channels: str = "all"


FIT_CHANNELS = ("all", "acting")

# ------------------------------------------------------------------------------------------------ processing


@dataclass
class ProcessedSignals:
    """One side's processed channels: y[code] on t (s from time zero, rate_hz), noise variance per channel (or
    None without a pre-impact record), time zero in the record's own time. A test's channels with defects
    (processing.quality) within the record processed: defects {base: [Defect]}, reach {base: array} (the defects'
    indicator processed like the signal: how far, as a fraction of its own size, a defect reaches each sample;
    valid_samples), and left_out {base: [Defect]} for those too little of which is left."""
    t: np.ndarray
    y: dict
    noise: dict
    t0: float
    quantities: dict = field(default_factory=dict)
    detect: str = DETECTION[0]
    defects: dict = field(default_factory=dict)
    reach: dict = field(default_factory=dict)
    left_out: dict = field(default_factory=dict)


def valid_samples(p, code):
    """The samples of p.y[code] that no defect reaches by more than DEFECT_REACH of its size (a bool array), or
    None when the channel has no defect."""
    r = p.reach.get(code)
    return None if r is None else np.abs(np.asarray(r)[:len(p.t)]) <= DEFECT_REACH


def _lowpass(x, rate, f, order):
    return sosfiltfilt(butter(order, f, fs=rate, output="sos"), x, padtype=None)


def in_rigid_band(code, opts):
    """Whether a channel is compared in the rigid-body band (opts.rigid_band_hz > 0): the lateral and vertical
    accelerations, whose records carry the car body's elastic vibration above the rigid-body motion the response
    candidates model (thesis 6.3: the lead car's vertical acceleration rang "after the elastic vibration died out";
    Appendix B: filtered "to remove the high-frequency content while retaining the essential rigid body motion")."""
    return 0.0 < opts.rigid_band_hz < opts.band_hz and code[12:14] == "AC" and code[14:15] in ("Y", "Z")


def channel_band_hz(code, opts):
    """The upper edge of the band a channel is compared in (Hz)."""
    return opts.rigid_band_hz if in_rigid_band(code, opts) else opts.band_hz


def rigid_view(p, opts):
    """The processed signals with the rigid-band channels (in_rigid_band) low-passed again at opts.rigid_band_hz
    (zero-phase, opts.band_order poles), their noise variance scaled by the bandwidth ratio (white noise); the
    same signals when the band is off. Applied after the cache, to test and simulation alike."""
    codes = [c for c in p.y if in_rigid_band(c, opts)]
    if not codes:
        return p
    y, noise, reach = dict(p.y), dict(p.noise), dict(p.reach)
    for c in codes:
        y[c] = _lowpass(np.asarray(p.y[c], float), opts.rate_hz, opts.rigid_band_hz, opts.band_order)
        if noise.get(c) is not None:
            noise[c] = noise[c] * opts.rigid_band_hz / opts.band_hz
        if c in reach:
            reach[c] = np.abs(_lowpass(np.asarray(reach[c], float), opts.rate_hz, opts.rigid_band_hz,
                                       opts.band_order))
    return replace(p, y=y, noise=noise, reach=reach)


def detection_base(chans, source=None):
    """Car 1's longitudinal acceleration that fixes time zero: at the CG, else the front, else the rear bolster."""
    for b in DETECTION:
        if pick_channel(chans, b) is not None:
            return b
    raise InputError(source, REQUIRED, "required channel missing (car 1 longitudinal acceleration at CG, FR or RE)")


def process_data(data, opts: DiagnoseOptions, codes=None, detect=None, floors=True):
    """Processes a TestData (test or simulation) as the module docstring says. codes: channel bases (15
    characters) to keep (default: every base matching opts.channels); detect: the base fixing time zero (default
    detection_base); floors: estimate each channel's noise floor (a test; a simulation has none): the variance of
    its pre-impact record, or, for a record that starts at contact, the white noise estimated from the
    sample-to-sample differences after time zero (preprocess.difference_sigma), through the same processing. A
    test channel whose sensor saturated or whose signal was lost (processing.quality.defects) before the end of the
    record processed (the interval of evaluation and TAIL_S beyond it) has the samples its defects reach through
    the same processing by more than DEFECT_REACH left out of the comparison (valid_samples), and is left out
    whole if under MIN_VALID_FRACTION of its samples remain."""
    chans = data.channels
    detect = detect or detection_base(chans, data.source)
    c1 = pick_channel(chans, detect)
    if c1 is None:
        raise InputError(data.source, detect, "required channel missing")
    t0 = impact_time(c1, threshold_g=opts.threshold_g, noise_sigma=opts.noise_sigma, source=data.source).t0
    if codes is None:
        codes = []
        for code in chans:
            if any(fnmatchcase(code, p) for p in opts.channels) and code[:15] not in codes:
                codes.append(code[:15])
    rate, T = opts.grid_rate_hz, opts.eval_s
    step = int(round(rate / opts.rate_hz))
    out_y, noise, found, reach, left_out = {}, {}, {}, {}, {}
    n_out = int(np.floor(T * opts.rate_hz + 1e-6)) + 1
    for base in codes:
        ch = pick_channel(chans, base)
        if ch is None:
            continue
        bad = [d for d in defects(ch, t0) if d.t_start < t0 + T + TAIL_S] if floors else []
        dt = ch.dt
        if ch.time[-1] - t0 < T - 1e-9:
            raise InputError(data.source, ch.code, f"record ends {ch.time[-1] - t0:.4g} s after time zero; the "
                             f"interval of evaluation needs {T:g} s")
        dim = base[12:14]
        has_pre = has_pre_impact(ch, t0)
        t, x = prepare(ch, t0, dim in ("AC", "FO"), LEAD_S, data.source)
        chain = filter_chain(ch.code[15], ch.code[15], 60 if dim == "AC" else 180)
        x = apply_filters(x, dt, chain, data.source)
        t_start = max(t[0], t0 - 0.2)
        t_stop = min(t[-1], t0 + T + TAIL_S)
        tb = t0 + np.arange(int(np.floor((t_start - t0) * rate)), int(np.floor((t_stop - t0) * rate + 1e-6)) + 1) / rate
        z = _lowpass(np.interp(tb, t, x), rate, opts.band_hz, opts.band_order)
        k0 = int(np.argmin(np.abs(tb - t0)))
        if bad:
            hit = np.zeros(ch.values.size)
            for d in bad:
                hit[(ch.time >= d.t_start) & (ch.time <= d.t_end)] = 1.0
            h = apply_filters(np.interp(t, ch.time, hit, left=0.0, right=hit[-1]), dt, chain, data.source)
            r = np.abs(_lowpass(np.interp(tb, t, h), rate, opts.band_hz, opts.band_order))[k0::step][:n_out]
            if np.mean(r <= DEFECT_REACH) < MIN_VALID_FRACTION:
                left_out[base] = bad
                continue
            found[base], reach[base] = bad, r
        out_y[base] = z[k0::step][:n_out]
        noise[base] = None
        raw_pre = ch.values[ch.time < t0 - 2e-3]
        if has_pre and raw_pre.size >= 50:
            var = float(np.var(raw_pre))
        else:
            after = ch.values[ch.time >= t0]
            var = difference_sigma(after) ** 2 if floors and after.size >= 50 else None
        if floors and var is not None:
            w = np.random.default_rng(0).standard_normal(t.size)
            w = apply_filters(w, dt, chain)
            zw = _lowpass(np.interp(tb, t, w), rate, opts.band_hz, opts.band_order)
            gain = float(np.var(zw[k0:]))
            noise[base] = var * gain
    if not out_y:
        raise InputError(data.source, REQUIRED, "no channel left to compare: "
                         + "; ".join(d.words() for ds in left_out.values() for d in ds))
    n = min(len(v) for v in out_y.values())
    return ProcessedSignals(np.arange(n) / opts.rate_hz, {k: v[:n] for k, v in out_y.items()}, noise, float(t0),
                            detect=detect, defects=found, reach=reach, left_out=left_out)


# ------------------------------------------------------------------------------------------------ simulation


def _model_digest():
    """Hash of the car models and packaged curves, so a cached simulation is never reused across model changes."""
    from drake_railcrash.config.scenario import DATA_DIR
    from drake_railcrash.model.cars import sdf_digest_files
    h = hashlib.sha1()
    for p in sorted(sdf_digest_files(), key=lambda r: r.name) + sorted(DATA_DIR.glob("*.csv")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


CODE_DIRS = ("model", "sim", "processing", "results", "config", "diagnose/effects")
CODE_FILES = ("pipeline.py", "diagnose/signals.py")


@functools.lru_cache(maxsize=1)
def _code_digest():
    """Hash of the code a cached simulation comes from (the force laws, the simulation, the processing, the
    channels, the effects' changes): each module's syntax tree without its docstrings, so a change to a law
    invalidates every cached run and an edit of its prose does not."""
    root = Path(__file__).resolve().parents[1]
    files = {p for d in CODE_DIRS for p in (root / d).rglob("*.py")} | {root / f for f in CODE_FILES}
    return source_digest(root, files)


def source_digest(root, files):
    """Hash of Python files (paths relative to root, and their syntax trees with docstrings removed)."""
    h = hashlib.sha1()
    for p in sorted(files):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                    and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]
        h.update(p.relative_to(root).as_posix().encode())
        h.update(ast.dump(tree).encode())
    return h.hexdigest()


def _cache_key(scenario, opts, codes, stations=None, detect=None):
    """The cache key of one simulation: the resolved scenario, the processing, the model files and the code it
    runs (_code_digest)."""
    d = scenario.to_dict()
    d.pop("name", None)
    d.pop("description", None)
    proc = {k: v for k, v in asdict(opts).items() if k in ("eval_s", "sim_margin_s", "rate_hz", "grid_rate_hz",
                                                            "band_hz", "band_order", "threshold_g")}
    curves = hashlib.sha1(b"".join(p.read_bytes() for p in scenario.input_files())).hexdigest()
    blob = json.dumps({"scenario": d, "proc": proc, "codes": sorted(codes or []), "v": 5, "code": _code_digest(),
                       "stations": sorted((stations or {}).items()), "detect": detect, "model": _model_digest(),
                       "curves": curves}, sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()


def _sim_quantities(s):
    """Published-test quantities from a run's summary (keys as in published_tests)."""
    q = {k: s.get(k) for k in ("max_crush_ft", "permanent_crush_ft", "elastic_recovery_cg_in", "peak_force_ma_lbf",
                               "mean_force_ma_lbf", "front_end_rise_in", "siv_commuter_mph", "siv_intercity_mph",
                               "max_lateral_ft", "peak_accel_g")}
    for c in s.get("cars", [])[1:]:
        q[f"car{c['position']}_peak_accel_g"] = c["peak_accel_g"]
        q[f"car{c['position']}_siv_commuter_mph"] = c["siv_commuter_mph"]
        q[f"car{c['position']}_siv_intercity_mph"] = c["siv_intercity_mph"]
    for j in s.get("couplers", []):
        q[f"coupler{j['joint']}_max_lateral_offset_in"] = j["max_lateral_offset_in"]
        q[f"coupler{j['joint']}_final_lateral_offset_in"] = j["final_lateral_offset_in"]
    return {k: (float(v) if v is not None and math.isfinite(v) else None) for k, v in q.items()}


def _time_zero(data, opts, detect=None):
    """process_data's time zero of a TestData (s; 0 when its detection channel is missing, which process_data
    reports)."""
    detect = detect or detection_base(data.channels, data.source)
    c1 = pick_channel(data.channels, detect)
    if c1 is None:
        return 0.0
    return impact_time(c1, threshold_g=opts.threshold_g, noise_sigma=opts.noise_sigma, source=data.source).t0


def simulate_processed(scenario, changes, opts: DiagnoseOptions, codes=None, duration_s=None, stations=None,
                       detect=None):
    """Runs scenario + changes ({effect: params}) for the interval of evaluation and processes it like a test,
    its accelerations taken at the test's stations ({base: x_m}, diagnose.stations) and time zero from the test's
    detection channel; cached on disk (opts.cache_dir) by the resolved scenario. A run whose time zero comes so late
    (a collision's soft first contact) that the interval of evaluation would pass its end is run again, longer.
    Returns a ProcessedSignals (with summary quantities)."""
    from drake_railcrash.model.builder import release_model
    from drake_railcrash.pipeline import run
    from drake_railcrash.results.channels import simulation_data
    sc, extra = fx.apply(scenario, changes)
    sc = sc.with_overrides({"simulation.duration_s": duration_s or opts.eval_s + opts.sim_margin_s})
    key = _cache_key(sc, opts, codes, stations, detect)
    path = Path(opts.cache_dir) / f"{key}.npz" if opts.cache_dir else None
    if path is not None and path.is_file():
        try:
            z = np.load(path, allow_pickle=False)
            meta = json.loads(str(z["meta"]))
            return ProcessedSignals(z["t"], {k: z[f"y_{k}"] for k in meta["codes"]}, {}, meta["t0"], meta["quantities"],
                                    detect=meta.get("detect") or DETECTION[0])
        except (OSError, ValueError, KeyError):
            pass
    res, s = run(sc, hooks=extra)
    data = simulation_data(res, stations=stations)
    short = _time_zero(data, opts, detect) + opts.eval_s - float(res.t[-1])
    if short > 0.0:
        model = res.run.model
        del res
        release_model(model)
        sc = sc.with_overrides({"simulation.duration_s": sc.simulation.duration_s + short + opts.sim_margin_s})
        res, s = run(sc, hooks=extra)
        data = simulation_data(res, stations=stations)
    p = process_data(data, opts, codes, detect, floors=False)
    p.quantities = _sim_quantities(s)
    model = res.run.model
    del res
    release_model(model)
    if path is not None:
        buf = io.BytesIO()
        meta = {"codes": list(p.y), "t0": p.t0, "quantities": p.quantities, "detect": p.detect}
        np.savez(buf, t=p.t, meta=json.dumps(meta), **{f"y_{k}": v for k, v in p.y.items()})
        write_bytes(path, buf.getvalue())
    return p


# ------------------------------------------------------------------------------------------------ residuals
