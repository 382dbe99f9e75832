"""One parameter of a candidate effect scanned against a benchmark test: at each value, -2 ln L and each channel's
residual energy (the diagnoser's processed signals, the baseline's fitted nuisance held, or with --fit-nuisance
refitted at each value), so a narrow valley between the coarse grid's levels shows, or whether the model at another
simulator's true values fits better than its baseline (docs/diagnosis.md, "Near ties searched wider").

    python benchmarks/likelihood_scan.py OUT CASE EFFECT PARAM VALUE [VALUE ...] [--hold KEY=VALUE ...]
        [--fit-nuisance]

OUT is a `railcrash gap-benchmark` folder (OUT/tests/CASE and CASE.answer.json), or a `railcrash gap-benchmark
--generator independent` one (OUT/answers: its settings, `--budget reduced`); OUT/cache makes it quick. --hold sets
the effect's other parameters (default: their null or default values).
"""
import argparse
import json
from pathlib import Path

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose import attribution as A
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.errors import InputError
from drake_railcrash.io.isomme import read_test


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("case")
    ap.add_argument("effect", choices=sorted(fx.registry()))
    ap.add_argument("param")
    ap.add_argument("values", type=float, nargs="+")
    ap.add_argument("--hold", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--fit-nuisance", action="store_true", help="refit the speed and mass scales at each value")
    a = ap.parse_args(argv)
    out = Path(a.out)
    eff = fx.get(a.effect)
    keys = [p.key for p in eff.parameters]
    if a.param not in keys:
        raise InputError(a.effect, a.param, f"not a parameter of {a.effect}: one of {', '.join(keys)}")
    held = {p.key: (p.default if p.null is None else p.null) for p in eff.parameters}
    for h in a.hold:
        k, _, v = h.partition("=")
        if k not in keys or not v:
            raise InputError("--hold", h, f"KEY=VALUE with KEY one of {', '.join(keys)}")
        held[k] = float(v)
    sc, target, opts, answer = _case(out, a.case)
    base = A.fit_nuisance(sc, target, opts, None, target.energies(target.simulate(sc, {}, opts)))
    scn = A.nuisance_scenario(sc, base["nuisance"])
    print(a.case, answer["effect"], answer["parameters"], "nuisance", base["nuisance"])
    print(f"baseline: -2 ln L {target.neg2loglik(base['S']):.1f}")
    for v in a.values:
        p = {**held, a.param: v}
        if a.fit_nuisance:
            f = A.fit_nuisance(sc, target, opts, {a.effect: p})
            S, note = f["S"], "  nuisance " + ", ".join(f"{k} {x:.4f}" for k, x in f["nuisance"].items())
        else:
            S, note = target.energies(target.simulate(scn, {a.effect: p}, opts)), ""
        print(f"{a.param} {v:g}: -2 ln L {target.neg2loglik(S):.1f}  "
              + "  ".join(f"{c} {S[c]:.4g}" for c in target.codes) + note)


def _case(out, case):
    """(stated scenario, target, options, answer) of a benchmark case in folder `out`."""
    if (out / "answers").is_dir():
        from drake_railcrash.cli.diagnose import budget_options
        from drake_railcrash.synthetic.independent_benchmark import case_target
        opts = budget_options(DiagnoseOptions(cache_dir=str(out / "cache")), "reduced")
        g, sc, target = case_target(out, case, opts)
        return sc, target, opts, g["answer"]
    answer_path = out / "tests" / f"{case}.answer.json"
    if not answer_path.is_file():
        raise InputError(str(answer_path), "case", "no such benchmark case")
    answer = json.loads(answer_path.read_text())
    opts = DiagnoseOptions(cache_dir=str(out / "cache"))
    sc = load_scenario(answer.get("scenario", "single-car"))
    return sc, A.make_target(read_test(str(out / "tests" / case)), sc, opts), opts, answer


if __name__ == "__main__":
    try:
        main()
    except InputError as err:
        raise SystemExit(f"error: {err}")
