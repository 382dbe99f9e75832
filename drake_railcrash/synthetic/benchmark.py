"""The blind self-benchmark: each candidate effect hidden in the model's own synthetic tests (model_generator), seeds
each, plus no-effect cases, diagnosed blind (only the test file and the scenario name), scored (confusion matrix,
top-1, none-as-none, parameter error, held-out shrinkage) and written as benchmark.json and benchmark.md."""
from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose.intervals import contains
from drake_railcrash.io.atomic import write_text
from drake_railcrash.io.jsonsafe import finite
from drake_railcrash.io.partial import resumed_rows
from drake_railcrash.synthetic.model_generator import (HOLDOUT_SPEED_MPH, HOLDOUT_SPEED_OF, SCENARIO_OF, _rng,
                                                       draw_parameters, write_synthetic)


def benchmark_cases(seeds, effect_names=None, none_cases=None):
    """[(case id, effect or 'none', scenario name, seed)]: every effect x seeds plus max(seeds, 5) none cases
    (alternating single- and two-car when the two-car effects are in the list)."""
    names = [e.name for e in fx.select(effect_names)]
    cases = []
    for name in names:
        for s in range(seeds):
            cases.append((f"{name}-{s}", name, SCENARIO_OF.get(name, "single-car"), s))
    n_none = max(seeds, 5) if none_cases is None else none_cases
    two = any(SCENARIO_OF.get(n) == "two-car" for n in names)
    for s in range(n_none):
        cases.append((f"none-{s}", "none", "two-car" if (two and s % 2) else "single-car", 1000 + s))
    return cases


def _generate_case(case, out_dir, duration_s, overrides=None):
    """Writes a case's test and held-out test (worker task); returns the answers (kept by the benchmark)."""
    from drake_railcrash.config.scenario import load_scenario
    cid, effect, scen, seed = case
    sc = load_scenario(scen, overrides)
    params = draw_parameters(effect, _rng(seed, f"params:{effect}")) if effect != "none" else {}
    d = Path(out_dir) / "tests"
    d.mkdir(parents=True, exist_ok=True)
    p1, a1 = write_synthetic(d, cid, sc, effect, params, seed, duration_s, "test")
    v_hold = HOLDOUT_SPEED_OF.get(effect, HOLDOUT_SPEED_MPH[scen])
    hsc = sc.with_overrides({"consist.speed_mph": v_hold})
    p2, _ = write_synthetic(d, f"{cid}-holdout", hsc, effect, params, seed + 7919, duration_s, "holdout")
    return {"case": cid, "test": str(p1), "holdout": str(p2), "scenario": scen,
            "holdout_speed_mph": v_hold, "answer": a1}


def _primary_error(answer, fitted, scenario, errors):
    """(key, relative error) of the answer's primary parameter: in the effect's shared form where it defines one
    (the form that does not depend on how the effect is parametrised: strain-rate crush's force increase at
    30 ft/s, which its coefficient and exponent trade between them; for every other effect a constant multiple of
    its first parameter, so the same relative error), else its first parameter (errors: _relative_errors's)."""
    eff = fx.get(answer["effect"])
    truth = eff.shared_parameters(eff.check(answer["parameters"]), scenario)
    fit = eff.shared_parameters(fitted, scenario)
    if truth and fit:
        k = next(iter(truth))
        return k, abs(fit[k] - truth[k]) / abs(truth[k])
    k = next(iter(answer["parameters"]), None)
    return k, (errors.get(k) if k else None)


def _in_interval(answer, intervals, key, scenario):
    """Whether the answer's primary parameter (key, in the effect's shared form where it has one) lies in the
    verdict's likelihood-ratio interval (None without one); an open end counts as unbounded."""
    if not intervals or key is None:
        return None
    eff = fx.get(answer["effect"])
    truth = eff.shared_parameters(eff.check(answer["parameters"]), scenario)
    if key in truth and key in intervals["shared"]:
        v, r = truth[key], intervals["shared"][key]
    elif key in answer["parameters"] and key in intervals["parameters"]:
        v, r = answer["parameters"][key], intervals["parameters"][key]
    else:
        return None
    return contains(r, v)


def _relative_errors(answer, fitted):
    out = {}
    for k, v in answer["parameters"].items():
        f = fitted.get(k)
        out[k] = None if f is None else abs(f - v) / abs(v)
    return out


def _benchmark_config(seeds, effect_names, none_cases, cases, duration_s, candidates, opts, overrides=None):
    """What a benchmark's results depend on (checked before --resume reuses partial results)."""
    return {"seeds": seeds, "effects": [e.name for e in fx.select(effect_names)],
            "cases": [c[0] for c in cases], "duration_s": duration_s,
            "scenario_overrides": dict(overrides or {}),
            "candidates": list(candidates or effect_names or []) or None,
            "options": {k: v for k, v in opts.__dict__.items() if k != "cache_dir"}}


def run_benchmark(out_dir, seeds=5, effect_names=None, options=None, client=None, none_cases=None,
                  duration_s=0.45, log=print, candidates=None, resume=False, scenario_overrides=None):
    """Generates the cases (each effect in effect_names hidden, seeds each, plus none cases), diagnoses each
    blind (only the test file and the scenario name; candidates: the effects considered, default
    effect_names), scores them and writes benchmark.json and benchmark.md in out_dir. Returns the result.
    Each finished case is kept in out_dir/benchmark.partial.json; resume=True diagnoses only the cases missing
    from it (after checking it was made with the same settings)."""
    from drake_railcrash.diagnose import DiagnoseOptions, Executor, diagnose
    from drake_railcrash.io.isomme import read_test
    from drake_railcrash.config.scenario import load_scenario
    overrides = dict(scenario_overrides or {})
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    opts = options or DiagnoseOptions(cache_dir=str(out / "cache"))
    cases = benchmark_cases(seeds, effect_names, none_cases)
    config = _benchmark_config(seeds, effect_names, none_cases, cases, duration_s, candidates, opts, overrides)
    rows = resumed_rows(out, config) if resume else []
    done = {r["case"] for r in rows}
    if resume:
        log(f"resuming: {len(done)} of {len(cases)} cases already diagnosed")
    t0 = time.perf_counter()
    todo = [c for c in cases if c[0] not in done]
    gen = Executor(client).map(_generate_case, [(c, str(out), duration_s, overrides) for c in todo]) if todo else []
    log(f"generated {len(gen)} cases in {time.perf_counter() - t0:.0f} s")
    for g in gen:
        t1 = time.perf_counter()
        sc = load_scenario(g["scenario"], overrides)
        hsc = sc.with_overrides({"consist.speed_mph": g["holdout_speed_mph"]})
        d = diagnose(read_test(g["test"]), sc, candidates or effect_names, opts, client=client,
                     holdout=read_test(g["holdout"]), holdout_scenario=hsc)
        a = g["answer"]
        best = d.best()
        fitted = best.parameters if best is not None and d.verdict == a["effect"] else {}
        err = _relative_errors(a, fitted) if fitted else {}
        primary_key, primary_error = _primary_error(a, fitted, sc, err) if fitted else (None, None)
        row = {"case": g["case"], "truth": a["effect"], "truth_parameters": a["parameters"],
               "verdict": d.verdict, "correct": d.verdict == a["effect"],
               "fitted": best.parameters if best is not None else {},
               "uncertainty": best.uncertainty if best is not None else {},
               "relative_error": err, "primary_key": primary_key, "primary_error": primary_error,
               "intervals": best.intervals if best is not None else None,
               "primary_in_interval": (_in_interval(a, best.intervals, primary_key, sc) if fitted else None),
               "nuisance_fitted": d.baseline.get("nuisance"),
               "nuisance_true": {"speed_factor": a["nuisance"]["speed_factor"],
                                 "mass_factor": a["nuisance"]["mass_factor"]},
               "ranking": [(c.name, c.criterion["delta_vs_baseline"], c.shrinkage) for c in d.effects],
               "gap_before": d.baseline["gap"], "shrinkage": best.shrinkage if best else 0.0,
               "holdout": d.holdout, "seconds": time.perf_counter() - t1, "simulations": d.timing["simulations"],
               "module_conflict": d.module_check["conflict"] if d.module_check else None,
               "module_check": d.module_check}
        if fitted and d.module_check:
            own = d.module_check["parameters"]
            row["primary_error_acting"] = _primary_error(a, own, sc, _relative_errors(a, own))[1]
            full = d.module_check["all_channel_parameters"]
            row["primary_error_all_channels"] = _primary_error(a, full, sc, _relative_errors(a, full))[1]
        rows.append(row)
        _write_partial(out, config, rows)
        log(f"{g['case']:24s} truth {a['effect']:20s} verdict {d.verdict:20s} "
            f"{'ok ' if row['correct'] else 'BAD'} err {row['primary_error'] if row['primary_error'] is not None else '-'}"
            f" holdout {d.holdout['shrinkage']:.2f} ({row['seconds']:.0f} s)")
    order = {c[0]: i for i, c in enumerate(cases)}
    rows.sort(key=lambda r: order[r["case"]])
    result = score(rows)
    result["seconds"] = time.perf_counter() - t0
    result["seeds"] = seeds
    result["effects"] = [e.name for e in fx.select(effect_names)]
    result["options"] = {k: v for k, v in opts.__dict__.items() if k != "cache_dir"}
    result["rows"] = rows
    write_text(out / "benchmark.json", json.dumps(finite(result), indent=2))
    write_text(out / "benchmark.md", format_markdown(result))
    return result


def _write_partial(out, config, rows):
    write_text(out / "benchmark.partial.json", json.dumps(finite({"config": config, "rows": rows}), indent=2))


def _share(flags):
    """[true, of] over the flags that are not None (None: none)."""
    known = [f for f in flags if f is not None]
    return [sum(known), len(known)] if known else None


def score(rows):
    """Confusion matrix, top-1 accuracy, none-as-none rate, parameter error, held-out shrinkage."""
    labels = sorted({r["truth"] for r in rows} | {r["verdict"] for r in rows}, key=lambda s: (s == "none", s))
    conf = {t: {v: 0 for v in labels} for t in labels}
    for r in rows:
        conf[r["truth"]][r["verdict"]] += 1
    eff = [r for r in rows if r["truth"] != "none"]
    nones = [r for r in rows if r["truth"] == "none"]
    correct = [r for r in eff if r["correct"]]
    within = [r for r in correct if r["primary_error"] is not None and r["primary_error"] <= 0.25]
    all_within = [r for r in correct if r["relative_error"] and all(v is not None and v <= 0.25
                                                                    for v in r["relative_error"].values())]
    hs = [r["holdout"]["shrinkage"] for r in eff if r.get("holdout")]
    hs_ok = [r["holdout"]["shrinkage"] for r in correct if r.get("holdout")]
    return {
        "confusion": conf, "labels": labels,
        "top1_accuracy": len(correct) / len(eff) if eff else None,
        "overall_accuracy": sum(r["correct"] for r in rows) / len(rows) if rows else None,
        "none_as_none": sum(r["correct"] for r in nones) / len(nones) if nones else None,
        "parameter_within_25pct": len(within) / len(correct) if correct else None,
        "all_parameters_within_25pct": len(all_within) / len(correct) if correct else None,
        "median_primary_error": statistics.median([r["primary_error"] for r in correct]) if correct else None,
        "parameter_in_interval": _share([r.get("primary_in_interval") for r in correct]),
        "median_holdout_shrinkage": statistics.median(hs) if hs else None,
        "median_holdout_shrinkage_correct": statistics.median(hs_ok) if hs_ok else None,
        "n_effect_cases": len(eff), "n_none_cases": len(nones),
        "module_conflicts": _share([r.get("module_conflict") for r in rows]),
        "parameter_within_25pct_acting": _share([r["primary_error_acting"] <= 0.25 for r in correct
                                                 if r.get("primary_error_acting") is not None]),
        "parameter_within_25pct_all_channels": _share([r["primary_error_all_channels"] <= 0.25 for r in correct
                                                       if r.get("primary_error_all_channels") is not None]),
    }


def format_markdown(result):
    """The benchmark table (benchmark.md / benchmarks/gap_benchmark.md)."""
    def pct(x):
        return "-" if x is None else f"{100 * x:.0f}%"
    lines = [f"Cases: {result['n_effect_cases']} with a hidden effect ({result['seeds']} seeds each), "
             f"{result['n_none_cases']} with none; wall time {result.get('seconds', 0) / 60:.1f} min.", "",
             "| measure | result | target |", "|---|---|---|",
             f"| top-1 accuracy (effect cases) | {pct(result['top1_accuracy'])} | >= 90% |",
             f"| no-effect cases answered `none` | {pct(result['none_as_none'])} | >= 80% |",
             f"| fitted (primary) parameter within 25% (correct cases) | {pct(result['parameter_within_25pct'])} "
             "| >= 80% |",
             f"| all fitted parameters within 25% (correct cases) | {pct(result['all_parameters_within_25pct'])} "
             "| |",
             ("| true primary parameter inside the verdict's 95% likelihood-ratio interval (correct cases) | "
              + (f"{result['parameter_in_interval'][0]} of {result['parameter_in_interval'][1]}"
                 if result.get("parameter_in_interval") else "-") + " | |"),
             f"| median held-out gap shrinkage (effect cases) | {pct(result['median_holdout_shrinkage'])} | >= 70% |",
             f"| median held-out gap shrinkage (correct cases) | "
             f"{pct(result['median_holdout_shrinkage_correct'])} | |",
             *([(f"| verdicts whose acting channels reject the all-channel fit (module check) | "
                 f"{result['module_conflicts'][0]} of {result['module_conflicts'][1]} | |")]
               if result.get("module_conflicts") else []),
             *([(f"| primary parameter within 25%, all-channel fit (checked correct cases) | "
                 f"{result['parameter_within_25pct_all_channels'][0]} of "
                 f"{result['parameter_within_25pct_all_channels'][1]} | |")]
               if result.get("parameter_within_25pct_all_channels") else []),
             *([(f"| primary parameter within 25%, refitted on the acting channels (checked correct cases) | "
                 f"{result['parameter_within_25pct_acting'][0]} of {result['parameter_within_25pct_acting'][1]} | |")]
               if result.get("parameter_within_25pct_acting") else []), "",
             "Confusion matrix (rows: hidden effect, columns: verdict):", ""]
    labels = result["labels"]
    lines.append("| hidden \\ verdict | " + " | ".join(labels) + " |")
    lines.append("|---|" + "---|" * len(labels))
    for t in labels:
        if any(result["confusion"][t].values()):
            lines.append(f"| {t} | " + " | ".join(str(result["confusion"][t][v]) for v in labels) + " |")
    lines += ["", "| case | hidden | hidden parameters | verdict | fitted | rel. error | held-out shrinkage |",
              "|---|---|---|---|---|---|---|"]
    for r in result.get("rows", []):
        def fmt(d):
            return ", ".join(f"{k}={v:.4g}" for k, v in d.items() if v is not None) or "-"
        err = "-" if r["primary_error"] is None else f"{100 * r['primary_error']:.1f}%"
        hs = "-" if not r.get("holdout") else f"{100 * r['holdout']['shrinkage']:.0f}%"
        lines.append(f"| {r['case']} | {r['truth']} | {fmt(r['truth_parameters'])} | {r['verdict']} | "
                     f"{fmt(r['fitted'])} | {err} | {hs} |")
    return "\n".join(lines) + "\n"
