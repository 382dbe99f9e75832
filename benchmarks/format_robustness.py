"""The same tests written the way another laboratory or simulator might write them: does the diagnosis hold?

Cases of the independent benchmark (synthetic.independent, generated here), each diagnosed blind three times with
the benchmark's settings (`--budget reduced`):

- as written: the generator's ISO-MME test and held-out test;
- lab format: the same records with channels the model does not simulate added (an occupant's head, the car
  body's pitch rate, a strain gauge), car 1's longitudinal accelerometers coded as prefiltered data on the axis of
  the opposite sign convention (ISO/TS 13499 filter class P, direction 1, values negated), and the photometric
  displacements thinned to film at 500 frames/s (io.channels.reading_of, processing.preprocess.apply_filters);
- from contact: every record cut to start at time zero (no pre-impact segment: no noise floor from it, and the
  vertical accelerometers keep gravity's -1 g, processing.preprocess.static_gravity);
- film origin: the photometric displacements read from the film's axes, not the target's rest position: +20 mm
  laterally, -30 mm vertically (processing.preprocess.origin_offset);
- sensor defects: car 1's longitudinal accelerometer with the largest peak saturates, its range half that peak
  (the samples beyond it read the range), and car 1's first vertical accelerometer loses its signal 80 ms after
  time zero (it holds the value it had), as when the crush zone cuts a cable (processing.quality);
- acquisition: another data acquisition chain: every channel resampled to 5 kHz through an anti-aliasing
  polyphase filter (scipy.signal.resample_poly), each accelerometer's calibration off by +/-2% (alternately, in
  code order), the second car's recorder triggered 1 ms late and the film 2 ms late against car 1's recorder
  (their records' times read 1 and 2 ms early: a channel's "Time of first sample" minus the offset);
  `--acquisition-parts resample gain lag` (the default: all three) applies some of them only;
- instrumentation: another laboratory's instrumentation and records: the test description states the speed and
  masses but no mounting (no [stations], [mounts] or [targets]: each accelerometer's station from its channel
  code, at the CG's height, diagnose.stations), the records end 0.25 s after time zero (a shorter recorder memory
  than the 0.3 s the diagnosis evaluates, attribution.record_interval), and no photometric displacements (film not
  delivered); `--instrumentation-parts description short accelerometers` (the default: all three) applies some.

    python benchmarks/format_robustness.py OUT [--cases ind-001 ind-003 ...] [--seeds 3] [--variants ...]
        [--acquisition-parts resample gain lag] [--instrumentation-parts description short accelerometers]

Writes OUT/format_robustness.json and OUT/format_robustness.md (each variant's verdict, primary parameter error
and held-out shrinkage per case; OUT/format_robustness.partial.json as it goes: re-running resumes).

    python benchmarks/format_robustness.py OUT --merge A/format_robustness.json[@COMMIT] B/... ...

writes OUT's files from earlier runs instead (each case's variants from the last run that has them; the runs and
their commits, as recorded by the run or given after @, are listed in the result's `merged` and the table).
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tomllib
from pathlib import Path

import numpy as np

from drake_railcrash.cli.diagnose import budget_options
from drake_railcrash.cluster import start_cluster
from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose.signals import detection_base
from drake_railcrash.io.atomic import write_text
from drake_railcrash.io.isomme import read_test
from drake_railcrash.io.jsonsafe import finite
from drake_railcrash.processing.preprocess import impact_time, pick_channel
from drake_railcrash.synthetic import independent as ind
from drake_railcrash.synthetic.independent_benchmark import _generated, diagnose_case

CASES = ("ind-001", "ind-003", "ind-018", "ind-019", "ind-025", "ind-027", "ind-029", "ind-030", "ind-044",
         "ind-046")
VARIANTS = ("as_written", "lab_format", "from_contact", "film_origin", "sensor_defects", "acquisition",
            "instrumentation")
SATURATION_FRACTION = 0.5
SIGNAL_LOST_S = 0.08
FILM_ORIGIN_M = {"DSY": 0.020, "DSZ": -0.030}
ACQUISITION_RATE_HZ = 5000
GAIN_ERROR = 0.02
TRIGGER_LAG_S = {"car2": 1e-3, "film": 2e-3}
ACQUISITION_PARTS = ("resample", "gain", "lag")
INSTRUMENTATION_PARTS = ("description", "short", "accelerometers")
RECORD_AFTER_ZERO_S = 0.25
STATED_KEYS = ("name", "scenario", "stated_speed_mph", "stated_masses_lbm")
EXTRA = {"11HEAD0000H3ACXA": "g", "10VEHCCG0000AVY0": "rad/s", "10VEHCCG0000STX0": "m/m"}


def _lines(path):
    return path.read_text().splitlines()


def _write_channel(path, head, values):
    path.write_text("\n".join(head + [repr(float(v)) for v in values]) + "\n")


def _split(path):
    lines = _lines(path)
    head = [ln for ln in lines if ":" in ln]
    values = np.array([float(ln) for ln in lines if ":" not in ln and ln.strip()])
    return head, values


def _get(head, key):
    """The text of a channel header's descriptor `key`."""
    return next(ln for ln in head if ln.startswith(key)).split(":", 1)[1].strip()


def _set(head, key, value):
    return [f"{key:<28s}:{value}" if ln.split(":", 1)[0].strip() == key else ln for ln in head]


def _channels(folder):
    chn = folder / "Channel" / f"{folder.name}.chn"
    out = []
    for ln in _lines(chn):
        if ln.startswith("Name of channel"):
            number = ln.split(":", 1)[0].split()[-1]
            out.append((number, ln.split(":", 1)[1].split("/")[0].strip()))
    return chn, out


def _time_zero(src):
    """(TestData, time zero) of ISO-MME folder src: car 1's longitudinal acceleration's, as the diagnosis finds it."""
    data = read_test(src)
    return data, impact_time(pick_channel(data.channels, detection_base(data.channels, data.source))).t0


def _copy(src, dst):
    """ISO-MME folder src copied to dst, its files renamed to dst's name; (channel list file, [(number, code)])."""
    shutil.copytree(src, dst)
    for p in dst.rglob(f"{src.name}*"):
        p.rename(p.with_name(p.name.replace(src.name, dst.name, 1)))
    return _channels(dst)


def lab_format(src, dst):
    """The lab-format copy of ISO-MME folder src at dst (module docstring)."""
    chn, listed = _copy(src, dst)
    text = chn.read_text().replace(src.name, dst.name)
    for number, code in listed:
        f = dst / "Channel" / f"{dst.name}.{number}"
        head, values = _split(f)
        if code.startswith("10VEHC") and code[12:15] == "ACX":
            new = code[:14] + "1P"
            head = [ln.replace(code, new) for ln in head]
            text = text.replace(code, new)
            values = -values
        elif code[12:14] == "DS":
            dt = float(_get(head, "Sampling interval"))
            k = max(1, int(round(0.002 / dt)))
            values = values[::k]
            head = _set(_set(head, "Sampling interval", repr(dt * k)), "Number of samples", len(values))
        _write_channel(f, head, values)
    n = len(listed)
    proto, _ = _split(dst / "Channel" / f"{dst.name}.{listed[0][0]}")
    for code, unit in EXTRA.items():
        n += 1
        text = text.replace(f"Number of channels          :{n - 1}", f"Number of channels          :{n}")
        text += f"Name of channel {n:03d}         :{code} / not simulated\n"
        head = [ln.replace(listed[0][1], code) if ln.startswith("Channel code") else ln for ln in proto]
        head = _set(head, "Unit", unit)
        _write_channel(dst / "Channel" / f"{dst.name}.{n:03d}", _set(head, "Number of samples", 64), np.zeros(64))
    chn.write_text(text if text.endswith("\n") else text + "\n")
    return dst


def from_contact(src, dst):
    """The copy of src at dst with every record starting at time zero (car 1's longitudinal acceleration)."""
    _, t0 = _time_zero(src)
    chn, listed = _copy(src, dst)
    chn.write_text(chn.read_text().replace(src.name, dst.name))
    for number, _ in listed:
        f = dst / "Channel" / f"{dst.name}.{number}"
        head, values = _split(f)
        first = float(_get(head, "Time of first sample"))
        dt = float(_get(head, "Sampling interval"))
        k = max(0, int(np.floor((t0 - first) / dt)))
        values = values[k:]
        head = _set(_set(head, "Time of first sample", repr(first + k * dt)), "Number of samples", len(values))
        _write_channel(f, head, values)
    return dst


def film_origin(src, dst):
    """The copy of src at dst with its transverse displacements offset by FILM_ORIGIN_M (module docstring)."""
    chn, listed = _copy(src, dst)
    chn.write_text(chn.read_text().replace(src.name, dst.name))
    for number, code in listed:
        if code[12:15] in FILM_ORIGIN_M:
            f = dst / "Channel" / f"{dst.name}.{number}"
            head, values = _split(f)
            unit = _get(head, "Unit")
            _write_channel(f, head, values + FILM_ORIGIN_M[code[12:15]] * {"m": 1.0, "mm": 1e3}[unit])
    return dst


def sensor_defects(src, dst):
    """The copy of src at dst with a saturated and a lost channel (module docstring)."""
    data, t0 = _time_zero(src)
    chn, listed = _copy(src, dst)
    chn.write_text(chn.read_text().replace(src.name, dst.name))
    files = {code: dst / "Channel" / f"{dst.name}.{number}" for number, code in listed}
    after = {c: int(np.searchsorted(ch.time, t0)) for c, ch in data.channels.items()}
    peak = {c: float(np.max(np.abs(_split(files[c])[1][after[c]:]))) for c in data.channels
            if c.startswith("10VEHC") and c[12:15] == "ACX"}
    clip = max(peak, key=peak.get)
    head, values = _split(files[clip])
    level = SATURATION_FRACTION * peak[clip]
    _write_channel(files[clip], head, np.clip(values, -level, level))
    lost = sorted(c for c in data.channels if c.startswith("10VEHC") and c[12:15] == "ACZ")[0]
    ch = data.channels[lost]
    head, values = _split(files[lost])
    k = int(np.searchsorted(ch.time, t0 + SIGNAL_LOST_S))
    values[k:] = values[k]
    _write_channel(files[lost], head, values)
    return dst


def acquisition(src, dst, parts=ACQUISITION_PARTS):
    """The copy of src at dst recorded by another acquisition chain (module docstring), with `parts` of it."""
    from fractions import Fraction

    from scipy.signal import resample_poly
    chn, listed = _copy(src, dst)
    chn.write_text(chn.read_text().replace(src.name, dst.name))
    accelerometers = sorted(code for _, code in listed if code[12:14] == "AC")
    for number, code in listed:
        f = dst / "Channel" / f"{dst.name}.{number}"
        head, values = _split(f)
        first = float(_get(head, "Time of first sample"))
        dt = float(_get(head, "Sampling interval"))
        ratio = Fraction(ACQUISITION_RATE_HZ * dt).limit_denominator(1000)
        if "resample" in parts and ratio < 1:
            values = resample_poly(values, ratio.numerator, ratio.denominator, padtype="line")
            dt = dt / float(ratio)
        if "gain" in parts and code in accelerometers:
            values = values * (1.0 + GAIN_ERROR * (-1) ** accelerometers.index(code))
        lag = (0.0 if "lag" not in parts else TRIGGER_LAG_S["film"] if code[12:14] == "DS"
               else TRIGGER_LAG_S["car2"] if code[0] == "2" else 0.0)
        head = _set(_set(_set(head, "Time of first sample", repr(first - lag)), "Sampling interval", repr(dt)),
                    "Number of samples", len(values))
        _write_channel(f, head, values)
    return dst


def instrumentation(src, dst, parts=INSTRUMENTATION_PARTS):
    """The copy of src at dst as another laboratory instruments and records it (module docstring), with `parts` of
    it; the test description's stated conditions without its mounting written beside it ("description")."""
    _, t0 = _time_zero(src)
    chn, listed = _copy(src, dst)
    text = chn.read_text().replace(src.name, dst.name)
    keep = [(n, c) for n, c in listed if "accelerometers" not in parts or c[12:14] != "DS"]
    for number, code in listed:
        f = dst / "Channel" / f"{dst.name}.{number}"
        if (number, code) not in keep:
            f.unlink()
            continue
        if "short" in parts:
            head, values = _split(f)
            first = float(_get(head, "Time of first sample"))
            dt = float(_get(head, "Sampling interval"))
            values = values[:int(np.floor((t0 + RECORD_AFTER_ZERO_S - first) / dt)) + 1]
            _write_channel(f, _set(head, "Number of samples", len(values)), values)
    if len(keep) < len(listed):
        lines = [ln for ln in text.splitlines() if not ln.startswith("Name of channel")]
        lines = [f"Number of channels          :{len(keep)}" if ln.startswith("Number of channels") else ln
                 for ln in lines]
        names = {ln.split(":", 1)[0].split()[-1]: ln.split(":", 1)[1] for ln in text.splitlines()
                 if ln.startswith("Name of channel")}
        for k, (number, _) in enumerate(keep, 1):
            f = dst / "Channel" / f"{dst.name}.{number}"
            f.rename(f.with_name(f"{dst.name}.{k:03d}"))
            lines.append(f"Name of channel {k:03d}         :{names[number]}")
        text = "\n".join(lines)
    chn.write_text(text if text.endswith("\n") else text + "\n")
    description = src.parent / f"{src.name}.toml"
    doc = tomllib.loads(description.read_text(encoding="utf-8"))
    if "description" in parts:
        stated = [f"{k} = {json.dumps(doc[k])}" for k in STATED_KEYS if k in doc]
        write_text(dst.parent / f"{dst.name}.toml", "\n".join(stated) + "\n")
    else:
        shutil.copyfile(description, dst.parent / f"{dst.name}.toml")
    return dst


WRITERS = {"lab_format": lab_format, "from_contact": from_contact, "film_origin": film_origin,
           "sensor_defects": sensor_defects, "acquisition": acquisition, "instrumentation": instrumentation}
PARTS = {"acquisition": ACQUISITION_PARTS, "instrumentation": INSTRUMENTATION_PARTS}


def _variant(g, name, root, parts=None):
    """The generated record g with its test and held-out test replaced by variant `name`'s copies (written under
    root unless there); `parts` {variant: the parts to apply} for a variant that has parts."""
    if name == "as_written":
        return g
    make = WRITERS[name]
    chosen = tuple((parts or {}).get(name, PARTS.get(name, ())))
    folder = name if chosen == PARTS.get(name, ()) else f"{name}-{'-'.join(chosen)}"
    out = dict(g)
    for key, desc in (("test", "description"), ("holdout", "holdout_description")):
        src = Path(g[key])
        dst = root / folder / f"{src.name}-{name.replace('_', '')}"
        if not dst.is_dir() and name in PARTS:
            make(src, dst, chosen)
        elif not dst.is_dir():
            make(src, dst)
        out[key] = str(dst)
        if name == "instrumentation":
            out[desc] = str(dst.parent / f"{dst.name}.toml")
    return out


def _summary(row):
    h = row.get("holdout") or {}
    return {"verdict": row["verdict"], "correct": row["correct"], "primary_error": row.get("primary_error"),
            "holdout_shrinkage": h.get("shrinkage"), "warnings": row.get("warnings", []),
            "seconds": row.get("seconds")}


def format_markdown(result):
    variants = result["summary"]["variants"]
    lines = ["| case | truth | " + " | ".join(variants) + " |", "|---|---|" + "---|" * len(variants)]

    def cell(s):
        err = "" if s["primary_error"] is None else f", {100 * s['primary_error']:.0f}% off"
        h = "" if s["holdout_shrinkage"] is None else f", held-out {100 * s['holdout_shrinkage']:.0f}%"
        return f"{s['verdict']}{' (wrong)' if not s['correct'] else ''}{err}{h}"

    for r in result["rows"]:
        lines.append(f"| {r['case']} | {r['truth']} | " + " | ".join(cell(r[v]) for v in variants) + " |")
    s = result["summary"]
    lines += ["", "Right verdicts: " + ", ".join(f"{v} {s[v]['correct']} of {s['cases']}" for v in variants) + "."]
    for m in result.get("merged", []):
        lines.append(f"- {', '.join(m['variants'])} of {', '.join(m['cases'])}: {m['file']} "
                     f"(commit {m['commit'] or 'not recorded'})")
    if result.get("commit"):
        lines.append(f"- run at commit {result['commit']}")
    for name, default in PARTS.items():
        chosen = result.get(f"{name}_parts")
        if chosen and tuple(chosen) != default:
            lines.append(f"- {name} variant: {', '.join(chosen)} only")
    kept = [f"{v} {s[v]['same_verdict']} of {s['cases']}" for v in variants
            if v != "as_written" and s[v]["same_verdict"] is not None]
    if kept:
        lines += ["", "Verdict as written kept: " + ", ".join(kept) + "."]
    return "\n".join(lines) + "\n"


def _result(cases, seeds, variants, rows, **extra):
    order = {c: i for i, c in enumerate(cases)}
    rows = sorted((r for r in rows if r["case"] in order), key=lambda r: order[r["case"]])
    summary = {"cases": len(rows), "variants": variants}
    for v in variants:
        hs = [r[v]["holdout_shrinkage"] for r in rows if r[v]["holdout_shrinkage"] is not None
              and r["kind"] == "effect"]
        summary[v] = {"correct": sum(r[v]["correct"] for r in rows),
                      "same_verdict": (sum(r[v]["verdict"] == r["as_written"]["verdict"] for r in rows)
                                       if "as_written" in variants else None),
                      "median_holdout_shrinkage_single": statistics.median(hs) if hs else None}
    return {"cases": list(cases), "seeds": seeds, "budget": "reduced", "summary": summary, "rows": rows, **extra}


def _write(out, result):
    write_text(out / "format_robustness.json", json.dumps(finite(result), indent=1))
    write_text(out / "format_robustness.md", format_markdown(result))
    print(f"format robustness: {out / 'format_robustness.md'}")


def merge(out, files):
    """OUT's result from earlier runs' format_robustness.json: each case's variants from the last that has them."""
    rows, cases, merged = {}, [], []
    for spec in files:
        f, _, commit = str(spec).partition("@")
        res = json.loads(Path(f).read_text())
        merged.append({"file": f, "variants": res["summary"].get("variants", list(VARIANTS)),
                       "cases": res["cases"], "commit": commit or res.get("commit")})
        for r in res["rows"]:
            row = rows.setdefault(r["case"], {k: r[k] for k in ("case", "truth", "kind")})
            row.update({v: r[v] for v in VARIANTS if v in r})
            if r["case"] not in cases:
                cases.append(r["case"])
    variants = [v for v in VARIANTS if all(v in r for r in rows.values())]
    _write(out, _result(cases, None, variants, list(rows.values()), merged=merged))


def _commit():
    import subprocess
    try:
        return subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--merge", nargs="+", metavar="JSON", help="write OUT from earlier runs' results")
    p.add_argument("--cases", nargs="+", default=list(CASES))
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS),
                   help="the variants to diagnose (default all; e.g. one variant under an earlier commit's code)")
    p.add_argument("--acquisition-parts", nargs="+", choices=ACQUISITION_PARTS, default=list(ACQUISITION_PARTS),
                   help="the parts of the acquisition variant to apply (default all)")
    p.add_argument("--instrumentation-parts", nargs="+", choices=INSTRUMENTATION_PARTS,
                   default=list(INSTRUMENTATION_PARTS),
                   help="the parts of the instrumentation variant to apply (default all)")
    a = p.parse_args(argv)
    variants = [v for v in VARIANTS if v in a.variants]
    parts = {"acquisition": tuple(x for x in ACQUISITION_PARTS if x in a.acquisition_parts),
             "instrumentation": tuple(x for x in INSTRUMENTATION_PARTS if x in a.instrumentation_parts)}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.merge:
        return merge(out, a.merge)
    opts = budget_options(DiagnoseOptions(cache_dir=str(out / "cache"), report=False), "reduced")
    cases = {c["id"]: c for c in ind.benchmark_cases(a.seeds)}
    unknown = [c for c in a.cases if c not in cases]
    if unknown:
        sys.exit(f"format_robustness.py: --cases: {unknown[0]} is not a case of the independent benchmark")
    partial = out / "format_robustness.partial.json"
    rows = json.loads(partial.read_text())["rows"] if partial.is_file() else []
    done = {r["case"] for r in rows}
    with start_cluster(None, 2, out / ".dask") as cluster:
        for n, cid in enumerate(a.cases, 1):
            if cid in done:
                continue
            g = _generated(out, cases[cid]) or ind.generate_case(cases[cid], out)
            row = {"case": cid, "truth": g["answer"]["effect"], "kind": g["answer"]["kind"]}
            for v in variants:
                row[v] = _summary(diagnose_case(_variant(g, v, out, parts), opts, cluster.client))
                print(f"[{n}/{len(a.cases)}] {cid} {v:12s} {row[v]['verdict']:36s} "
                      f"{'ok ' if row[v]['correct'] else 'BAD'} ({row[v]['seconds']:.0f} s)", flush=True)
            rows.append(row)
            write_text(partial, json.dumps(finite({"rows": rows}), indent=1))
    extra = {f"{name}_parts": list(parts[name]) for name in PARTS if name in variants}
    _write(out, _result(a.cases, a.seeds, variants, rows, commit=_commit(), **extra))


if __name__ == "__main__":
    main()
