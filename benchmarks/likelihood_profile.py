"""The diagnoser's likelihood along one effect parameter on one test, channel by channel: what a fit and its
interval see (diagnose.attribution.Target: residual energy S_c per channel against the test's noise floor N_c).

    python benchmarks/likelihood_profile.py TEST --scenario single-car --effect wall_friction \
        --param friction_coefficient --values 0.47 0.48 0.49 0.50 0.51 [--speed-scale 0.986 --mass-scale 0.987]

Per value: -2 ln L = sum_c n_c ln S_c with n_c = 2 B T (the ranking's likelihood, up to a constant), and each
channel's S_c / N_c (a channel at 1 is explained down to its measurement noise). Other parameters of the effect
stay at their null values unless given with --fixed KEY=VALUE. Simulations are cached in --cache (default: a
temporary folder).
"""
import argparse
import math
import sys
import tempfile

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose import effects as fx
from drake_railcrash.diagnose.attribution import make_target, nuisance_scenario
from drake_railcrash.errors import InputError
from drake_railcrash.io.isomme import read_test


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("test", help="ISO-MME test folder")
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--effect", required=True, choices=[e.name for e in fx.select(None)])
    ap.add_argument("--param", required=True)
    ap.add_argument("--values", type=float, nargs="+", required=True)
    ap.add_argument("--fixed", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--speed-scale", type=float, default=1.0)
    ap.add_argument("--mass-scale", type=float, default=1.0)
    ap.add_argument("--cache", default=None)
    a = ap.parse_args(argv)
    eff = fx.get(a.effect)
    keys = [p.key for p in eff.parameters]
    if a.param not in keys:
        ap.error(f"--param {a.param}: not a parameter of {a.effect} ({', '.join(keys)})")
    fixed = {}
    for item in a.fixed:
        k, sep, v = item.partition("=")
        if not sep or k not in keys:
            ap.error(f"--fixed {item}: expected KEY=VALUE with KEY one of {', '.join(keys)}")
        fixed[k] = float(v)
    with tempfile.TemporaryDirectory() as tmp:
        opts = DiagnoseOptions(cache_dir=a.cache or tmp, report=False)
        sc = load_scenario(a.scenario)
        try:
            target = make_target(read_test(a.test), sc, opts)
        except InputError as e:
            ap.error(str(e))
        s2 = nuisance_scenario(sc, {"speed_scale": a.speed_scale, "mass_scale": a.mass_scale})
        base = {p.key: p.null for p in eff.parameters}
        print(f"{a.param:>14s} {'-2 ln L':>10s} " + " ".join(f"{c:>16s}" for c in target.codes), flush=True)
        for v in a.values:
            params = eff.check({**base, **fixed, a.param: v})
            S = target.energies(target.simulate(s2, {a.effect: params}, opts))
            ll = target.neg2loglik(S)
            ratio = [S[c] / target.noise[c] if target.noise.get(c) else math.nan for c in target.codes]
            print(f"{v:14.4g} {ll:10.1f} " + " ".join(f"{r:16.3g}" for r in ratio), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
