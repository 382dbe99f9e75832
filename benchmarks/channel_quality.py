"""The channels of a folder of tests that processing.quality judges, and the defects it finds there (a
saturated sensor, a lost signal): on tests with none, the count of false alarms.

    python benchmarks/channel_quality.py TESTS
    python benchmarks/channel_quality.py OUT/tests --generate-self 5
    python benchmarks/channel_quality.py TESTS --variant lab_format DIR

The second first writes the self-benchmark's tests and held-out tests (synthetic.benchmark, `railcrash
gap-benchmark`'s cases at 5 seeds) into OUT. The third writes each test of TESTS into DIR as
benchmarks/format_robustness.py's variant (lab_format, from_contact, film_origin, sensor_defects) writes it,
and scans DIR.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from drake_railcrash.diagnose.signals import DiagnoseOptions, process_data
from drake_railcrash.io.isomme import read_test
from drake_railcrash.processing.quality import defects, shows_noise


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("tests")
    p.add_argument("--generate-self", type=int, metavar="SEEDS",
                   help="first write the self-benchmark's cases at SEEDS seeds into TESTS's parent folder")
    p.add_argument("--variant", nargs=2, metavar=("NAME", "DIR"),
                   help="write TESTS as format_robustness.py's variant NAME into DIR and scan DIR")
    a = p.parse_args(argv)
    if a.variant:
        import format_robustness as fr
        name, into = a.variant[0], Path(a.variant[1])
        if name not in fr.WRITERS:
            p.error(f"--variant: {name!r} is not one of {', '.join(fr.WRITERS)}")
        make = fr.WRITERS[name]
        into.mkdir(parents=True, exist_ok=True)
        for src in sorted(q for q in Path(a.tests).iterdir() if q.is_dir()):
            if not (into / src.name).is_dir():
                make(src, into / src.name)
        a.tests = str(into)
    if a.generate_self:
        from drake_railcrash.synthetic.benchmark import _generate_case, benchmark_cases
        cases = benchmark_cases(a.generate_self)
        for n, case in enumerate(cases, 1):
            _generate_case(case, Path(a.tests).parent, 0.45)
            print(f"[{n}/{len(cases)}] {case[0]} written", flush=True)
    n = judged = channels = 0
    found = []
    for folder in sorted(q for q in Path(a.tests).iterdir() if q.is_dir()):
        data = read_test(folder)
        t0 = process_data(data, DiagnoseOptions(), floors=False).t0
        for ch in data.channels.values():
            channels += 1
            if shows_noise(ch, t0):
                judged += 1
                found += [f"{folder.name} {d.words()}" for d in defects(ch, t0)]
        n += 1
    print(f"{n} tests, {channels} channels, {judged} judged (a pre-impact record with noise), "
          f"{len(found)} defects")
    for line in found:
        print("  " + line)


if __name__ == "__main__":
    main()
