"""Where each accelerometer of a test sits on its car body, so the model's acceleration is taken at that point
(results.channels.station_channels; thesis 5.2, 6.2: the accelerometers sat at the CG and on the underframe).

A station is the distance forward of the car body's CG along its axis. It comes from the test description (the
file `<test>.toml` beside the test folder, or `--stations FILE`: a table [stations] of "<channel code>" = x_ft,
code of 16 or 15 characters), else from the channel's ISO/TS 13499 fine location 1: CG at the CG, FR and RE at
the front and rear body bolsters, over that vehicle's truck centres in the scenario's model files
(model.cars.truck_centres: 29.75 ft on the thesis car, sdf/make_cars.py TRUCK_X; 15.5 ft on the packaged
locomotive, 20 ft on the freight car).

An accelerometer's height matters on a pitching or rolling body (alpha x r: a floor-level accelerometer below the
CG reads the pitch's angular acceleration times its depth in X). The description's [mounts] table gives it:
"<channel code>" = { x_ft = ..., z_ft_above_rail = ... }, with `station` (a label) and `car` (the code's test
object) allowed beside them. A mounted station is a Mount (x forward of the CG, height above the rail, m); a
station without a height is a float x on the body's axis, at the CG's height.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import NamedTuple

from drake_railcrash import units as u
from drake_railcrash.errors import InputError

BOLSTER_X_FT = 29.75
FINE1_X_FT = {"CG": 0.0, "FR": BOLSTER_X_FT, "RE": -BOLSTER_X_FT}
MAX_STATION_FT = 60.0
MAX_HEIGHT_FT = 20.0
MOUNT_KEYS = {"x_ft", "z_ft_above_rail", "station", "car"}


class Mount(NamedTuple):
    """An accelerometer's mounting point: x forward of the car body's CG and height above the top of rail (m)."""
    x: float
    height: float


def station_x(station):
    """x (m) forward of the CG of a station (a float or a Mount)."""
    return station.x if isinstance(station, Mount) else float(station)


def _feet(path, field, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(path, field, f"{value!r} is not a finite number of feet")
    return float(value)


def _code(path, field, code):
    if len(code) not in (15, 16) or code[2:6] != "VEHC" or code[12:14] != "AC":
        raise InputError(path, field, "not an ISO/TS 13499 car body acceleration code (e.g. 10VEHCRE0000ACX0)")
    return code[:15]


def _x(path, field, x):
    x = _feet(path, field, x)
    if abs(x) > MAX_STATION_FT:
        raise InputError(path, field, f"{x:g} ft from the CG is off the car body (|x| <= {MAX_STATION_FT:g} ft)")
    return x * u.FT


def description_path(source):
    """The test description beside a test (folder/NAME.mme or folder NAME -> NAME.toml beside the folder), or
    None."""
    if not source or str(source).startswith("<"):
        return None
    p = Path(source)
    options = [p.with_suffix(".toml")] if p.suffix.lower() in (".mme", ".zip", ".csv") else []
    if p.is_dir():
        options.append(p.parent / f"{p.name}.toml")
    elif p.parent.name:
        options.append(p.parent.parent / f"{p.parent.name}.toml")
    return next((q for q in options if q.is_file()), None)


def read_description(path):
    """{code base (15 characters): station} from a test description's [stations] (x_ft) and [mounts] ({x_ft,
    z_ft_above_rail}) tables: a Mount where a height is given, else x_m; InputError naming the file, the field and
    the reason."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, "-", f"cannot read the test description: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(path, "-", f"not valid TOML: {e}") from None
    table = doc.get("stations", {})
    if not isinstance(table, dict):
        raise InputError(path, "stations", "must be a table of \"<channel code>\" = x_ft")
    out = {}
    for code, x in table.items():
        out[_code(path, f"stations.{code}", code)] = _x(path, f"stations.{code}", x)
    mounts = doc.get("mounts", {})
    if not isinstance(mounts, dict):
        raise InputError(path, "mounts", "must be a table of \"<channel code>\" = { x_ft = ..., z_ft_above_rail = "
                         "... }")
    for code, m in mounts.items():
        field = f"mounts.{code}"
        base = _code(path, field, code)
        if not isinstance(m, dict):
            raise InputError(path, field, "must be a table { x_ft = ..., z_ft_above_rail = ... }")
        unknown = sorted(set(m) - MOUNT_KEYS)
        if unknown:
            raise InputError(path, f"{field}.{unknown[0]}", f"unknown key (known: {', '.join(sorted(MOUNT_KEYS))})")
        if "car" in m and (isinstance(m["car"], bool) or m["car"] != (int(base[0]) if base[0].isdigit() else None)):
            raise InputError(path, f"{field}.car", f"{m['car']!r} is not the code's test object {base[0]!r}")
        if "x_ft" in m:
            x = _x(path, f"{field}.x_ft", m["x_ft"])
            if base in out and abs(out[base] - x) > 1e-6 * u.FT:
                raise InputError(path, f"{field}.x_ft", f"{x / u.FT:g} ft differs from stations.{code} = "
                                 f"{out[base] / u.FT:g} ft")
            out[base] = x
        elif base not in out:
            raise InputError(path, f"{field}.x_ft", "missing, and [stations] does not give this code's x_ft")
        if "z_ft_above_rail" in m:
            h = _feet(path, f"{field}.z_ft_above_rail", m["z_ft_above_rail"])
            if not 0.0 < h <= MAX_HEIGHT_FT:
                raise InputError(path, f"{field}.z_ft_above_rail", f"{h:g} ft is not on a car body (0 < z <= "
                                 f"{MAX_HEIGHT_FT:g} ft above the rail)")
            out[base] = Mount(out[base], h * u.FT)
    return out


def stations_of(bases, source, description=None, bolsters=None):
    """{base: station} of every acceleration base in `bases`: the description's (a path, or a dict from
    read_description: x_m, or a Mount where it gives the height) or the fine location 1 code's, FR and RE at the
    vehicle's own truck centres `bolsters` ([(front_m, rear_m)] by vehicle position, model.cars.truck_centres;
    None: the thesis car's); InputError if neither gives it, or (with bolsters) if a code's test object is not one
    of the scenario's vehicles."""
    given = read_description(description) if isinstance(description, (str, Path)) else dict(description or {})
    out = {}
    for b in bases:
        if b[12:14] != "AC":
            continue
        fine1 = b[6:8]
        pos = int(b[0]) if b[0].isdigit() else 0
        if bolsters is not None and not 1 <= pos <= len(bolsters):
            raise InputError(source, b, f"test object {b[0]!r} is not one of the scenario's {len(bolsters)} "
                             "vehicles")
        if b in given:
            out[b] = given[b]
        elif fine1 in ("FR", "RE") and bolsters is not None:
            out[b] = bolsters[pos - 1][0 if fine1 == "FR" else 1]
        elif fine1 in FINE1_X_FT:
            out[b] = FINE1_X_FT[fine1] * u.FT
        else:
            raise InputError(source, b, f"station unknown: fine location 1 {b[6:8]!r} is not FR, CG or RE, and "
                             "no test description ([stations] in <test>.toml or --stations) gives its x_ft")
    return out
