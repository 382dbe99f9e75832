"""Crash-test time histories on disk: ISO-MME (ISO/TS 13499) folders and zips, and CSV.

ISO-MME layout (ISO/TS 13499 clause 6): ``TEST/TEST.mme`` (test information),
``TEST/Channel/TEST.chn`` (channel list) and ``TEST/Channel/TEST.001`` ... (one channel each:
``descriptor :value`` header lines, then one sample per line). Files are written with pyisomme;
channels are read with pyisomme's parsers (``pyisomme.parsing``) over pyisomme's container
sources, with every defect reported as InputError(file, channel or descriptor, reason).

CSV layout: a header row ``time,CODE[ / name],...``, a units row ``s,unit,...``, then one row per
sample; all channels share one time base.

Values are SI in memory (see io/channels.py); files carry the unit in their headers.
"""

from __future__ import annotations

import csv
import io
import lzma
import math
import re
import tempfile
import zipfile
import zlib
from collections.abc import Iterable, Mapping
from datetime import date, datetime
from fnmatch import fnmatchcase
from functools import cache
from pathlib import Path, PurePosixPath

import numpy as np

from drake_railcrash.io.channels import (SI_UNIT, UNITS, Channel, TestData, canonical_unit, check_values,
                                      parse_code, readings_of, unit_factor)
from drake_railcrash.errors import InputError
from drake_railcrash.io.atomic import replace_directory, write_bytes, write_text
from drake_railcrash.units import LBM

DATA_FORMAT_EDITION = "1.6"
MAX_ARCHIVE_BYTES = 4 * 2**30
MAX_TEST_OBJECTS = 99
ACCEL_UNITS = ("g", "m/s^2")

_INFO_DESCRIPTORS = {
    "title": "Title",
    "laboratory": "Laboratory name",
    "test_type": "Type of the test",
    "test_date": "Date of the test",
    "n_test_objects": "Number of test objects",
}
_PER_OBJECT = {"names": "Name of test object {}", "speeds": "Velocity test object {}",
               "masses": "Mass test object {}"}
_INFO_KEYS = set(_INFO_DESCRIPTORS) | set(_PER_OBJECT) | {"impact_speed", "comments", "mme"}
_MASS_UNITS = {"kg": 1.0, "Kg": 1.0, "t": 1e3, "lbm": LBM, "lb": LBM}
_SPEED_UNITS = {u: f for u, (d, f) in UNITS.items() if d == "VE"}
_TEST_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


# ---------------------------------------------------------------- writing


def _pyisomme():
    import pyisomme

    return pyisomme


@cache
def _pinned_info_class():
    Info = _pyisomme().Info

    class PinnedInfo(Info):
        """pyisomme 1.1.0 Channel.write records mean(diff(t)) as 'Sampling interval'; keep the nominal dt."""

        def __init__(self, items, pinned):
            super().__init__(items)
            self.pinned = dict(pinned)

        def update(self, other):
            entries = other.items() if isinstance(other, Mapping) else other
            return super().update([(k, self.pinned.get(k, v)) for k, v in entries])

    return PinnedInfo


def _exact_float(x) -> str:
    return repr(float(x))


def _check_channels(channels, file) -> list[Channel]:
    channels = list(channels)
    if not channels:
        raise InputError(file, "channels", "no channels to write")
    seen = set()
    for ch in channels:
        if not isinstance(ch, Channel):
            raise InputError(file, "channels", f"expected Channel, got {type(ch).__name__}")
        if re.search(r"[\r\n]", ch.name):
            raise InputError(file, ch.code, "channel name contains a line break")
        if ch.code in seen:
            raise InputError(file, ch.code, "duplicate channel")
        seen.add(ch.code)
        check_values(ch, file)
    return channels


def _format_mme(info: Mapping | None, channels: list[Channel], file) -> list[tuple[str, object]]:
    info = dict(info or {})
    unknown = set(info) - _INFO_KEYS
    if unknown:
        raise InputError(file, sorted(unknown)[0], f"unknown info key; expected one of {sorted(_INFO_KEYS)}")
    speeds = list(info.get("speeds") or [])
    if "impact_speed" in info:
        v = float(info["impact_speed"])
        if speeds and speeds[0] is not None and float(speeds[0]) != v:
            raise InputError(file, "impact_speed", "differs from speeds[0]")
        speeds = [v] + speeds[1:] if speeds else [v]
    per_object = {"names": list(info.get("names") or []), "speeds": speeds,
                  "masses": list(info.get("masses") or [])}
    cars = [c.fields.car for c in channels if c.fields.car is not None]
    n = info.get("n_test_objects")
    if n is None:
        n = max([len(v) for v in per_object.values()] + cars + [0])
    n = int(n)
    if any(len(v) > n for v in per_object.values()) or any(c > n for c in cars):
        raise InputError(file, "n_test_objects", f"{n} is fewer than the cars in the channels or info lists")
    items: list[tuple[str, object]] = [("Data format edition number", DATA_FORMAT_EDITION)]
    for key in ("laboratory", "title", "test_type", "test_date"):
        value = info.get(key)
        if isinstance(value, (date, datetime)):
            value = value.isoformat()
        items.append((_INFO_DESCRIPTORS[key], None if value is None else str(value)))
    items.append(("Number of test objects", n))
    for i in range(n):
        for key, template in _PER_OBJECT.items():
            values = per_object[key]
            value = values[i] if i < len(values) else None
            if value is not None and key != "names":
                value = float(value)
                if not math.isfinite(value) or value < 0:
                    raise InputError(file, f"{key}[{i}]", f"{value!r} must be finite and >= 0 (SI)")
            items.append((template.format(i + 1), value))
    for comment in info.get("comments") or []:
        items.append(("Comments", str(comment)))
    for name, value in dict(info.get("mme") or {}).items():
        if any(name == k for k, _ in items):
            raise InputError(file, name, "descriptor given twice (info key and info['mme'])")
        items.append((str(name), value))
    for name, value in items:
        if isinstance(value, str) and re.search(r"[\r\n]", value):
            raise InputError(file, name, "value contains a line break")
    return items


def _pyisomme_channel(ch: Channel, accel_unit: str | None, file):
    pi = _pyisomme()
    import pandas as pd

    dim = ch.dimension
    unit = (accel_unit or ch.unit) if dim == "AC" else SI_UNIT[dim]
    if dim == "AC" and unit not in ACCEL_UNITS:
        raise InputError(file, ch.code, f"acceleration unit {unit!r}: ISO-MME output supports {ACCEL_UNITS}")
    data = ch.values / unit_factor(unit, dim, file, ch.code)
    cfc = ch.fields.cfc
    info = [
        ("Name of the channel", ch.name or None),
        ("Channel code", ch.code),
        ("Channel frequency class", cfc),
        ("Unit", unit),
        ("Reference channel", "implicit"),
        ("Time of first sample", ch.t0),
        ("Sampling interval", ch.dt),
        ("Number of samples", len(ch)),
    ]
    try:
        out = pi.Channel(ch.code, pd.DataFrame(data, index=ch.time), unit=unit)
    except (ValueError, TypeError) as err:
        raise InputError(file, ch.code, f"pyisomme rejected the channel: {err}") from None
    out.info = _pinned_info_class()(info, {"Sampling interval": ch.dt, "Time of first sample": ch.t0})
    return out


def _write_zip(folder: Path, target: Path) -> None:
    with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(q for q in folder.rglob("*") if q.is_file()):
            zi = zipfile.ZipInfo(p.relative_to(folder).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            zi.compress_type = zipfile.ZIP_DEFLATED
            zi.external_attr = 0o644 << 16
            zf.writestr(zi, p.read_bytes())


def _replace_dir(src: Path, dst: Path) -> None:
    if dst.exists() and not dst.is_dir():
        raise InputError(dst, "out_dir", "exists and is not a folder")
    replace_directory(src, dst)


def write_isomme(out_dir, test_name: str, channels: Iterable[Channel], info: Mapping | None = None,
                 *, accel_unit: str | None = "g", zip: bool = False) -> Path:
    """Write an ISO-MME test ``out_dir/test_name/`` (or ``out_dir/test_name.zip``) atomically.

    Units in the files: accelerations in `accel_unit` ('g', the default, or 'm/s^2'; None keeps
    each channel's own unit), velocity m/s, displacement m, force N (ISO/TS 13499 clause 4.1:
    SI units). Values are written at full float precision (shortest repr). The test is written
    into a temporary folder beside the target and renamed into place.

    `info` keys: title, laboratory, test_type, test_date, n_test_objects, impact_speed (m/s,
    test object 1), speeds (m/s) / masses (kg) / names per test object (car 1 first),
    comments (list), mme (extra raw .mme descriptors).

    Full precision comes from pandas' process-wide 'display.float_format' option, set while
    pyisomme formats the channel files.
    """
    out_dir = Path(out_dir)
    if not isinstance(test_name, str) or not _TEST_NAME.fullmatch(test_name):
        raise InputError(out_dir, "test_name", f"{test_name!r} is not a plain file name")
    if accel_unit is not None and accel_unit not in ACCEL_UNITS:
        raise InputError(out_dir, "accel_unit", f"{accel_unit!r}: expected one of {ACCEL_UNITS} or None")
    target = out_dir / (f"{test_name}.zip" if zip else test_name)
    channels = _check_channels(channels, target)
    pi = _pyisomme()
    import pandas as pd

    iso = pi.Isomme(test_name, test_info=_format_mme(info, channels, target),
                    channels=[_pyisomme_channel(c, accel_unit, target) for c in channels])
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=f".{test_name}.tmp-") as tmp:
        folder = Path(tmp) / test_name
        with pd.option_context("display.float_format", _exact_float):
            iso.write(folder, max_workers=1)
        if zip:
            staged = Path(tmp) / f"{test_name}.zip"
            _write_zip(folder, staged)
            write_bytes(target, staged.read_bytes())
        else:
            _replace_dir(folder, target)
    return target


def write_csv(path, channels: Iterable[Channel]) -> Path:
    """Write channels sharing one time base as CSV (time in s, each channel in its own unit)."""
    path = Path(path)
    channels = _check_channels(channels, path)
    first = channels[0]
    for ch in channels[1:]:
        if (ch.t0, ch.dt, len(ch)) != (first.t0, first.dt, len(first)):
            raise InputError(path, ch.code, f"time base (t0={ch.t0!r}, dt={ch.dt!r}, n={len(ch)}) differs from "
                             f"{first.code} (t0={first.t0!r}, dt={first.dt!r}, n={len(first)})")
    columns = [first.time] + [ch.in_unit() for ch in channels]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["time"] + [f"{c.code} / {c.name}" if c.name else c.code for c in channels])
    writer.writerow(["s"] + [c.unit for c in channels])
    for row in zip(*columns):
        writer.writerow([repr(float(x)) for x in row])
    return write_text(path, buf.getvalue())


# ---------------------------------------------------------------- reading


def _check_bytes(data: bytes, file) -> None:
    if not data.strip():
        raise InputError(file, "-", "empty file")
    head = data[:65536]
    control = sum(head.count(bytes([b])) for b in [*range(0, 9), *range(14, 32)])
    if b"\x00" in head or control > 0.01 * len(head):
        raise InputError(file, "-", "binary data, not a text file")


def _decode(data: bytes, file) -> str:
    _check_bytes(data, file)
    from pyisomme.sources import read_text_with_fallback

    return read_text_with_fallback(data)


def _header_lines(text: str, file) -> None:
    from pyisomme.parsing import HEADER_LINE_PATTERN

    for i, line in enumerate(text.splitlines(), 1):
        if line.strip() and not HEADER_LINE_PATTERN.fullmatch(line.strip()):
            raise InputError(file, f"line {i}", f"not a 'descriptor :value' line: {line[:60]!r}")


def _unsafe_member(name: str) -> bool:
    parts = re.split(r"[\\/]", name)
    return (name.startswith(("/", "\\")) or bool(re.match(r"[A-Za-z]:", name)) or ".." in parts
            or "\x00" in name)


def _zip_source(path: Path):
    from pyisomme.sources import ZipSource

    if not zipfile.is_zipfile(path):
        raise InputError(path, "-", "not a zip archive")
    try:
        with zipfile.ZipFile(path) as zf:
            members = zf.infolist()
    except (zipfile.BadZipFile, OSError, NotImplementedError, ValueError, EOFError) as err:
        raise InputError(path, "-", f"unreadable zip archive: {err}") from None
    folded = set()
    for m in members:
        if _unsafe_member(m.filename):
            raise InputError(path, m.filename, "unsafe member path (absolute or '..'); refusing the archive")
        key = m.filename.casefold()
        if key in folded:
            raise InputError(path, m.filename, "duplicate archive member")
        folded.add(key)
    if sum(m.file_size for m in members) > MAX_ARCHIVE_BYTES:
        raise InputError(path, "-", f"archive expands beyond {MAX_ARCHIVE_BYTES} bytes")
    return ZipSource(path), (lambda member: f"{path}!/{member}")


def _member_bytes(source, name: str, file) -> bytes:
    """A member's bytes; a corrupt archive member (bad CRC, bad deflate stream, unknown method) is an InputError."""
    try:
        return source.read_bytes(name)
    except (OSError, EOFError, RuntimeError, ValueError, zipfile.BadZipFile, zlib.error, lzma.LZMAError) as err:
        raise InputError(file, "-", f"cannot read: {err}") from None


def _find(names, wanted: PurePosixPath) -> str | None:
    key = wanted.as_posix().casefold()
    hits = [n for n in names if n.casefold() == key]
    return hits[0] if hits else None


def _parse_quantity(value, units: dict[str, float], file, field):
    if value is None:
        return None
    if isinstance(value, bool):
        raise InputError(file, field, f"{value!r} is not a number")
    if isinstance(value, (int, float)):
        number, factor = float(value), 1.0
    else:
        m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S+)?\s*", str(value))
        if not m:
            raise InputError(file, field, f"{value!r} is not a number")
        number = float(m.group(1))
        unit = m.group(2)
        if unit is None:
            factor = 1.0
        elif unit in units:
            factor = units[unit]
        else:
            raise InputError(file, field, f"unit {unit!r} unknown here; expected one of {sorted(units)}")
    if not math.isfinite(number):
        raise InputError(file, field, f"{value!r} is not finite")
    return number * factor


def _read_info(mme, file) -> dict:
    raw = {}
    for name, value in mme:
        if name not in raw:
            raw[name] = value.isoformat() if isinstance(value, datetime) else value
    out: dict = {}
    for key, desc in _INFO_DESCRIPTORS.items():
        value = mme.get(desc)
        if value is None:
            continue
        if key == "n_test_objects":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise InputError(file, desc, f"{value!r} is not a count")
            if value > MAX_TEST_OBJECTS:
                raise InputError(file, desc, f"{value} test objects: more than {MAX_TEST_OBJECTS} is not a rail test")
        elif isinstance(value, datetime):
            value = value.date().isoformat() if value.time() == datetime.min.time() else value.isoformat()
        else:
            value = str(value)
        out[key] = value
    n = out.get("n_test_objects", 0)
    for key, template in _PER_OBJECT.items():
        values = []
        for i in range(1, n + 1):
            desc = template.format(i)
            v = mme.get(desc)
            if key == "speeds":
                v = _parse_quantity(v, _SPEED_UNITS, file, desc)
            elif key == "masses":
                v = _parse_quantity(v, _MASS_UNITS, file, desc)
            elif v is not None:
                v = str(v)
            values.append(v)
        if any(v is not None for v in values):
            out[key] = values
    if out.get("speeds") and out["speeds"][0] is not None:
        out["impact_speed"] = out["speeds"][0]
    comments = [str(c) for c in mme.get_all("Comments") if c is not None]
    if comments:
        out["comments"] = comments
    out["mme"] = {name: value for name, value in raw.items() if not _carried(name, n)}
    return out


def _carried(name: str, n: int) -> bool:
    """Whether the writer (`_format_mme`) derives descriptor `name` from the info keys for a test of n objects:
    such a descriptor is read into its info key, not kept in info['mme'], so that a test read can be written
    back as read."""
    if name in ("Data format edition number", "Comments") or name in _INFO_DESCRIPTORS.values():
        return True
    for template in _PER_OBJECT.values():
        m = re.fullmatch(template.replace("{}", r"(\d+)"), name)
        if m and 1 <= int(m.group(1)) <= n:
            return True
    return False


def _channel_from_file(text: str, listed_code: str, listed_name: str, file, reading) -> Channel:
    from pyisomme.errors import MalformedFileError
    from pyisomme.parsing import HEADER_LINE_PATTERN, parse_xxx

    try:
        with np.errstate(invalid="ignore", over="ignore"):
            pych, _ = parse_xxx(text)
    except MalformedFileError as err:
        if all(HEADER_LINE_PATTERN.fullmatch(s.strip()) for s in text.splitlines() if s.strip()):
            raise InputError(file, listed_code, "no data samples after the header") from None
        raise InputError(file, listed_code, f"garbage in channel data: {err}") from None
    except (ValueError, TypeError) as err:
        raise InputError(file, listed_code, f"bad time axis or data: {err}") from None
    head = pych.info
    code = head.get("Channel code")
    if code != listed_code:
        raise InputError(file, listed_code, f"file holds channel code {code!r}, the channel list says {listed_code!r}")
    fields = parse_code(reading.code, file)
    if head.get("Reference channel") == "explicit" or (head.get("Sampling interval") is None
                                                     and head.get("Reference channel name") is not None):
        raise InputError(file, code, "explicit time channel not supported; need 'Sampling interval'")

    def number(desc, default=None):
        v = head.get(desc, default)
        if v is None:
            raise InputError(file, code, f"header descriptor {desc!r} missing")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(file, code, f"header descriptor {desc!r} = {v!r} is not a finite number")
        return v

    n_header = number("Number of samples")
    data = pych.data.iloc[:, 0].to_numpy(dtype=np.float64)
    if n_header != data.size:
        raise InputError(file, code, f"'Number of samples' is {n_header} but the file holds {data.size} "
                         f"(truncated or padded)")
    dt = float(number("Sampling interval"))
    t0 = float(number("Time of first sample", 0.0))
    unit = head.get("Unit")
    if not isinstance(unit, str):
        raise InputError(file, code, f"header descriptor 'Unit' missing or not text: {unit!r}")
    factor = unit_factor(unit, fields.dimension, file, code)
    bad = np.flatnonzero(~np.isfinite(data))
    if bad.size:
        raise InputError(file, code, f"non-finite value {data[bad[0]]!r} at sample {bad[0]}")
    name = head.get("Name of the channel")
    try:
        ch = Channel(reading.code, listed_name if name is None else str(name), canonical_unit(unit), t0, dt,
                     reading.sign * factor * data)
    except InputError as err:
        raise InputError(file, err.field, err.reason) from None
    check_values(ch, file)
    return ch


def _read_isomme(path: Path, select) -> TestData:
    from pyisomme.parsing import parse_chn, parse_mme
    from pyisomme.sources import FolderSource

    if path.is_dir():
        source, label = FolderSource(path), (lambda member: str(path / member))
    elif path.suffix.lower() == ".mme":
        source, label = FolderSource(path.parent), (lambda member: str(path.parent / member))
    else:
        source, label = _zip_source(path)
    with source:
        names = source.names
        if path.suffix.lower() == ".mme":
            mme_name = path.name
        else:
            mmes = [n for n in names if n.casefold().endswith(".mme")]
            if len(mmes) != 1:
                raise InputError(path, ".mme", "no ISO-MME test file (*.mme) found" if not mmes
                                 else f"several test files: {sorted(mmes)}")
            mme_name = mmes[0]
        mme_file = label(mme_name)
        text = _decode(_member_bytes(source, mme_name, mme_file), mme_file)
        _header_lines(text, mme_file)
        mme = parse_mme(text)
        stem = PurePosixPath(mme_name).stem
        root = PurePosixPath(mme_name).parent
        chn_name = _find(names, root / "Channel" / f"{stem}.chn")
        if chn_name is None:
            raise InputError(mme_file, "Channel", f"channel list Channel/{stem}.chn missing")
        chn_file = label(chn_name)
        text = _decode(_member_bytes(source, chn_name, chn_file), chn_file)
        _header_lines(text, chn_file)
        chn = parse_chn(text)
        listed = []
        for key, value in chn:
            m = re.fullmatch(r"Name of channel (\d+)", key)
            if m:
                if not isinstance(value, str) or not value.strip():
                    raise InputError(chn_file, key, f"{value!r} is not a channel code")
                code, _, name = value.partition("/")
                listed.append((m.group(1), code.strip().split()[0] if code.strip() else "", name.strip()))
        declared = chn.get("Number of channels")
        if declared is not None and declared != len(listed):
            raise InputError(chn_file, "Number of channels", f"says {declared}, the list names {len(listed)}")
        if not listed:
            raise InputError(chn_file, "Number of channels", "no channels listed")
        channels: dict[str, Channel] = {}
        first_seen: dict[str, str] = {}
        for number, code, name in listed:
            if code in first_seen:
                raise InputError(chn_file, code, f"duplicate channel (channels {first_seen[code]} and {number})")
            first_seen[code] = number
        readings, unread, recoded = readings_of([code for _, code, _ in listed], chn_file)
        for number, code, name in listed:
            reading = readings.get(code)
            if reading is None or (select is not None and not any(fnmatchcase(reading.code, p) for p in select)):
                continue
            member = _find(names, root / "Channel" / f"{stem}.{number}")
            if member is None:
                raise InputError(chn_file, code, f"channel file Channel/{stem}.{number} missing")
            file = label(member)
            channels[reading.code] = _channel_from_file(_decode(_member_bytes(source, member, file), file), code,
                                                        name, file, reading)
    return TestData(stem, str(path), channels, _read_info(mme, mme_file), unread, recoded)


def _uniform_dt(t: np.ndarray, file) -> float:
    steps = np.diff(t)
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        k = int(bad[0])
        raise InputError(file, "time", f"not strictly increasing at data row {k + 2} "
                         f"({t[k]!r} -> {t[k + 1]!r})")
    n = t.size
    est = (t[-1] - t[0]) / (n - 1)
    k = np.arange(n)
    candidates = {est} | {float(f"{est:.{p}g}") for p in range(1, 18)}
    up = down = est
    for _ in range(8):
        up, down = np.nextafter(up, np.inf), np.nextafter(down, -np.inf)
        candidates |= {float(up), float(down)}
    exact = [c for c in candidates if c > 0 and np.array_equal(t[0] + c * k, t)]
    if exact:
        return min(exact, key=lambda c: (len(repr(c)), abs(c - est)))
    tol = 0.01 * est
    near = [c for c in candidates if c > 0 and np.max(np.abs(t[0] + c * k - t)) <= tol]
    if near:
        return min(near, key=lambda c: (len(repr(c)), abs(c - est)))
    worst = int(np.argmax(np.abs(t[0] + est * k - t)))
    raise InputError(file, "time", f"non-uniform sampling: data row {worst + 1} is "
                     f"{t[worst] - (t[0] + est * worst):.3g} s off t0 + k*dt (dt = {est:.6g} s)")


def _read_csv(path: Path, select) -> TestData:
    text = _decode(path.read_bytes(), path)
    try:
        rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r and any(c.strip() for c in r)]
    except csv.Error as err:
        raise InputError(path, "-", f"not a readable CSV file: {err}") from None
    if len(rows) < 2:
        raise InputError(path, "header", "need a header row and a units row")
    header, units, body = rows[0], rows[1], rows[2:]
    if header[0].strip().lower() != "time":
        raise InputError(path, "header", f"first column must be 'time', got {header[0]!r}")
    if len(units) != len(header):
        raise InputError(path, "units", f"units row has {len(units)} cells, header has {len(header)}")
    if len(header) < 2:
        raise InputError(path, "header", "no channel columns")
    if len(body) < 2:
        raise InputError(path, "time", f"{len(body)} data rows; need at least 2 to define the sampling interval")
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise InputError(path, f"data row {i + 1}", f"{len(r)} cells, header has {len(header)}")
    try:
        table = np.array(body, dtype=np.float64)
    except ValueError:
        for i, r in enumerate(body):
            for j, cell in enumerate(r):
                try:
                    float(cell)
                except ValueError:
                    col = "time" if j == 0 else header[j].partition("/")[0].strip()
                    raise InputError(path, col, f"data row {i + 1}: {cell!r} is not a number") from None
        raise
    t = table[:, 0] * unit_factor(units[0].strip(), "TI", path, "time")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise InputError(path, "time", f"non-finite time {t[i]!r} at data row {i + 1}")
    dt = _uniform_dt(t, path)
    channels: dict[str, Channel] = {}
    seen = set()
    codes = []
    for j in range(1, len(header)):
        code = header[j].partition("/")[0].strip()
        if code in seen:
            raise InputError(path, code, "duplicate channel")
        seen.add(code)
        codes.append(code)
    readings, unread, recoded = readings_of(codes, path)
    for j in range(1, len(header)):
        code, _, name = header[j].partition("/")
        code = code.strip()
        reading = readings.get(code)
        if reading is None or (select is not None and not any(fnmatchcase(reading.code, p) for p in select)):
            continue
        fields = parse_code(reading.code, path)
        unit = units[j].strip()
        factor = unit_factor(unit, fields.dimension, path, code)
        col = table[:, j]
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise InputError(path, code, f"non-finite value {col[bad[0]]!r} at data row {bad[0] + 1}")
        try:
            ch = Channel(reading.code, name.strip(), canonical_unit(unit), float(t[0]), dt, reading.sign * factor * col)
        except InputError as err:
            raise InputError(path, err.field, err.reason) from None
        check_values(ch, path)
        channels[reading.code] = ch
    return TestData(path.stem, str(path), channels, {}, unread, recoded)


def read_test(path, required: Iterable[str] = (), select: Iterable[str] | None = None) -> TestData:
    """Read a test: ISO-MME folder, .mme file or .zip, or a .csv file; values converted to SI.

    `required`: channel codes or fnmatch patterns ('?' wildcards) that must be present.
    `select`: if given, only channels matching one of these patterns are read (the others' data are
    not checked). A channel of a quantity outside the package's codes (an occupant, a strain, ...) is
    not read and is listed in `TestData.unread` (io.channels.reading_of). Raises InputError(file,
    channel/descriptor, reason) on any defect.
    """
    path = Path(path)
    select = None if select is None else tuple(select)
    if not path.exists():
        raise InputError(path, "path", "no such file or folder")
    if path.is_dir() or path.suffix.lower() in (".mme", ".zip"):
        if path.is_file() and path.stat().st_size == 0:
            raise InputError(path, "-", "empty file")
        data = _read_isomme(path, select)
    elif path.suffix.lower() == ".csv":
        data = _read_csv(path, select)
    else:
        raise InputError(path, "path", "expected an ISO-MME folder, .mme, .zip or .csv")
    for pattern in required:
        if not any(fnmatchcase(code, pattern) for code in data.channels):
            raise InputError(path, pattern, "required channel missing")
    return data
