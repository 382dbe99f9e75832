"""Why a candidate was accepted or not, channel by channel: independent benchmark cases re-diagnosed (no held-out
test) and, for the two best singles and the best pair, each channel's residual energy over its U_c before and
after, and its term of the noise-floor statistic (0 when the change is within U_c; beside it the term
without that rule); then the pair's tests beyond its
single (attribution.pair_beyond_single). docs/diagnosis.md, "Acceptance read against u_val".

    python benchmarks/acceptance_detail.py OUT CASE [CASE ...] [--u-parts] [--inertia-sd S] [--cg-sd-in S]
        [--suspension-sd S] [--rigid-band-hz F]

--u-parts adds each channel's U_c and its numerical, input and measurement parts (validation.Validation.energy);
--inertia-sd and --cg-sd-in set the Monte Carlo's car body draws (0 0: the Monte Carlo before 79f2e44),
--suspension-sd its suspension draws (0: before them); --rigid-band-hz the lateral and vertical
accelerations' band (signals.in_rigid_band; 0: off).

OUT is a `railcrash gap-benchmark --generator independent --budget reduced` folder; its cache makes this quick.
"""
import argparse
from dataclasses import replace
from pathlib import Path

from drake_railcrash.cli.diagnose import budget_options
from drake_railcrash.diagnose import DiagnoseOptions, diagnose
from drake_railcrash.diagnose.attribution import _accept, pair_beyond_single
from drake_railcrash.diagnose.stations import read_description
from drake_railcrash.io.isomme import read_test
from drake_railcrash.synthetic import independent as ind
from drake_railcrash.synthetic.independent_benchmark import _generated, stated_scenario


def _channels(T, S0, c):
    print(f"  {c.name}: dBIC {c.criterion['delta_vs_baseline']:.1f}, noise statistic {c.noise_statistic:.4g} "
          f"(threshold {c.noise_threshold:.3g}), removes / u_val {c.removed_over_uval:.3g}, explained shrinkage "
          f"{c.shrinkage_explained:.3f}; parameters {c.parameters}")
    for k in T.codes:
        var = T.noise[k] / T.n_eff[k] if T.noise[k] else None
        d = S0[k] - c.S[k]
        term = "-" if var is None else f"{(0.0 if abs(d) <= T.U[k] else d / var):.4g} (without u_val {d / var:.4g})"
        print(f"    {k}  S/U {S0[k] / T.U[k]:9.2f} -> {c.S[k] / T.U[k]:9.2f}  noise term {term}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--u-parts", action="store_true")
    ap.add_argument("--inertia-sd", type=float, default=DiagnoseOptions.inertia_sd)
    ap.add_argument("--cg-sd-in", type=float, default=DiagnoseOptions.cg_sd_in)
    ap.add_argument("--suspension-sd", type=float, default=DiagnoseOptions.suspension_sd)
    ap.add_argument("--rigid-band-hz", type=float, default=DiagnoseOptions.rigid_band_hz)
    a = ap.parse_args(argv)
    opts = budget_options(DiagnoseOptions(eval_s=0.25, cache_dir=str(a.out / "cache"), report=False), "reduced")
    opts = replace(opts, inertia_sd=a.inertia_sd, cg_sd_in=a.cg_sd_in, suspension_sd=a.suspension_sd,
                   rigid_band_hz=a.rigid_band_hz)
    cases = {c["id"]: c for c in ind.benchmark_cases(3)}
    for cid in a.cases:
        g = _generated(a.out, cases[cid])
        sc = stated_scenario(g["scenario"], g["description"])
        d = diagnose(read_test(g["test"]), sc, None, opts, stations=read_description(g["description"]),
                     source=g["test"])
        T, S0 = d.target, d.baseline["S"]
        print(f"{cid}: hidden {g['answer']['effect']}, verdict {d.verdict}")
        if a.u_parts:
            for k, e in d.validation["channel_energy"].items():
                print(f"    {k}  U {e['total']:.4g} = numerical {e['numerical']:.3g} + input {e['input']:.3g} + "
                      f"measurement {e['measurement']:.3g};  baseline S/U {S0[k] / e['total']:.2f}")
        for c in d.effects[:2]:
            _channels(T, S0, c)
        if d.pair is not None:
            _channels(T, S0, d.pair)
            single = next((c for c in d.effects if _accept(c, opts)), d.effects[0])
            print("  beyond the single:", d.pair_test or pair_beyond_single(T, S0, single, d.pair, opts))


if __name__ == "__main__":
    main()
