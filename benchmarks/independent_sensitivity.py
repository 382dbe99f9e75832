"""The independent generator's thesis quantities for one effect parameter at several values (no measurement
nuisance): what a test can and cannot tell about that parameter in the generator's own form.

    python benchmarks/independent_sensitivity.py wall_friction friction_coefficient 0 0.1 0.2 0.4 0.67
    python benchmarks/independent_sensitivity.py front_face_contact pushback_force_lbf 1.8e5 2.9e5 4.7e5 \
        --fixed face_height_ft=7.5 --fixed protrusion_ft=1.0

Each row: the value, then max crush (ft), peak and mean m a force (lbf), lead end rise and drop (in), max lateral
motion (ft) of the single-car (or --scenario two-car) run at the scenario's test speed.
"""
import argparse
import sys

from drake_railcrash.synthetic.independent import effects as E
from drake_railcrash.synthetic.independent import params as P
from drake_railcrash.synthetic.independent.integrate import simulate
from drake_railcrash.synthetic.independent.summary import summarize
from drake_railcrash.synthetic.independent.vehicle import build

KEYS = ("max_crush_ft", "peak_force_ma_lbf", "mean_force_ma_lbf", "front_end_rise_in", "front_end_drop_in",
        "max_lateral_ft")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("effect", choices=sorted(E.EFFECTS))
    ap.add_argument("key", help="the parameter varied (the generator's answer key, e.g. friction_coefficient)")
    ap.add_argument("values", type=float, nargs="+")
    ap.add_argument("--fixed", action="append", default=[], metavar="KEY=VALUE",
                    help="another parameter of the effect held at VALUE")
    ap.add_argument("--scenario", choices=sorted(P.SPEED_MPH), default="single-car")
    a = ap.parse_args(argv)
    fixed = {}
    for item in a.fixed:
        k, sep, v = item.partition("=")
        try:
            fixed[k] = float(v)
        except ValueError:
            sep = ""
        if not sep:
            ap.error(f"--fixed {item!r}: expected KEY=VALUE with a number")
    print(f"{a.key:>14s} " + " ".join(f"{k:>18s}" for k in KEYS), flush=True)
    for v in a.values:
        cs = E.EFFECTS[a.effect].apply(P.consist(a.scenario, P.SPEED_MPH[a.scenario]), {**fixed, a.key: v})
        s = summarize(simulate(build(cs)))
        print(f"{v:14.4g} " + " ".join(f"{s[k]:18.4g}" for k in KEYS), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
