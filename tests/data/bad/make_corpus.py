"""Regenerates the malformed-input corpus beside this file (deterministic; run from anywhere).

Every input is a small mutation of a valid one: the packaged single-car scenario, the draft-sill crush curve,
sdf/impacting_car.sdf and the hand-written ISO-MME fixture tests/data/isomme/HAND01. MANIFEST.toml (written by hand)
says what error each must give; tests/test_bad_inputs.py walks it.

    python tests/data/bad/make_corpus.py
"""
from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
HAND = ROOT / "tests" / "data" / "isomme" / "HAND01"
GOOD_SDF = (ROOT / "sdf" / "impacting_car.sdf").read_text()
BINARY = bytes(range(256)) * 8
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def put(rel, data):
    p = HERE / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))


# ---------------------------------------------------------------- scenarios

SCENARIOS = {
    "empty.toml": "",
    "truncated.toml": 'name = "cut"\n[consist]\ncars = 1\nspeed_mph = 35.1\n[impa',
    "binary.toml": BINARY,
    "utf16.toml": '\ufeffname = "wide"\n'.encode("utf-16"),
    "nan_speed.toml": 'name = "x"\n[consist]\nspeed_mph = nan\n',
    "inf_stiffness.toml": 'name = "x"\n[impact]\nstiffness_lbf_per_ft = inf\n',
    "negative_mass.toml": 'name = "x"\n[car]\ntruck_mass_lbm = -13700.0\n',
    "huge_speed.toml": 'name = "x"\n[consist]\nspeed_mph = 1.0e6\n',
    "wrong_unit_key.toml": 'name = "x"\n[consist]\nspeed_kmh = 56.5\n',
    "unit_in_value.toml": 'name = "x"\n[consist]\nspeed_mph = "35.1 mph"\n',
    "unknown_section.toml": 'name = "x"\n[crash]\nspeed_mph = 35.1\n',
    "section_not_table.toml": 'name = "x"\nconsist = 5\n',
    "bool_as_number.toml": 'name = "x"\n[consist]\ncars = true\n',
    "fractional_cars.toml": 'name = "x"\n[consist]\ncars = 2.5\n',
    "missing_curve.toml": 'name = "x"\n[crush]\ndraft_sill = "no_such_curve.csv"\n',
    "no_body_mass.toml": 'name = "x"\n[car]\ntotal_mass_lbm = 1000.0\n',
    "duplicate_key.toml": 'name = "x"\n[consist]\ncars = 1\ncars = 2\n',
    "bad_integrator.toml": 'name = "x"\n[simulation]\nintegrator = "euler"\n',
    "huge_time_step.toml": 'name = "x"\n[simulation]\ntime_step_s = 1.0\n',
    "log_below_step.toml": 'name = "x"\n[simulation]\ntime_step_s = 1.0e-4\nlog_period_s = 1.0e-5\n',
    "name_not_string.toml": 'name = 42\n',
    "negative_duration.toml": 'name = "x"\n[simulation]\nduration_s = -0.5\n',
}

# ---------------------------------------------------------------- crush curves

GOOD_CURVE = "crush_ft,force_lbf\n0,0\n0.1,2.6e6\n0.5,3.2e5\n0.71,6.7e5\n1.1,5.8e4\n1.6,3.5e5\n"
CURVES = {
    "empty.csv": "",
    "header_only.csv": "crush_ft,force_lbf\n",
    "binary.csv": BINARY,
    "truncated.csv": GOOD_CURVE[:-8] + "\n",
    "nan.csv": GOOD_CURVE.replace("0.5,3.2e5", "0.5,nan"),
    "inf.csv": GOOD_CURVE.replace("0.71,6.7e5", "inf,6.7e5"),
    "wrong_units.csv": GOOD_CURVE.replace("crush_ft,force_lbf", "crush_m,force_kN"),
    "non_increasing.csv": GOOD_CURVE.replace("0.71,6.7e5", "0.4,6.7e5"),
    "repeated_crush.csv": GOOD_CURVE.replace("0.71,6.7e5", "0.5,6.7e5"),
    "negative_force.csv": GOOD_CURVE.replace("1.1,5.8e4", "1.1,-5.8e4"),
    "huge_force.csv": GOOD_CURVE.replace("0.1,2.6e6", "0.1,2.6e12"),
    "huge_crush.csv": GOOD_CURVE + "5000,3.5e5\n",
    "not_from_zero.csv": GOOD_CURVE.replace("0,0\n", "0.05,0\n", 1),
    "text_cell.csv": GOOD_CURVE.replace("0.5,3.2e5", "0.5,lots"),
    "single_point.csv": "crush_ft,force_lbf\n0,0\n",
    "extra_column.csv": GOOD_CURVE.replace("0.5,3.2e5", "0.5,3.2e5,7"),
    "semicolons.csv": GOOD_CURVE.replace(",", ";"),
}

# ---------------------------------------------------------------- car models (replace sdf/impacting_car.sdf)


def _drop(pattern):
    out, n = re.subn(pattern, "", GOOD_SDF, count=1, flags=re.S)
    assert n == 1, pattern
    return out


def _sub(old, new):
    assert GOOD_SDF.count(old) >= 1, old
    return GOOD_SDF.replace(old, new, 1)


SDFS = {
    "empty.sdf": "",
    "truncated.sdf": GOOD_SDF[: len(GOOD_SDF) // 2],
    "binary.sdf": BINARY,
    "not_sdf.sdf": "<html><body>not a model</body></html>\n",
    "no_end_plate.sdf": _drop(r'<link name="end_plate">.*?</link>'),
    "no_crush_slide.sdf": _drop(r'<joint name="crush_slide".*?</joint>'),
    "no_coupler_sphere.sdf": _drop(r'<frame name="coupler_sphere".*?</frame>'),
    "no_truck_pin.sdf": _drop(r'<frame name="truck_front_pin_body".*?</frame>'),
    "negative_mass.sdf": _sub("<mass>6214.215469</mass>", "<mass>-6214.215469</mass>"),
    "zero_mass.sdf": _sub("<mass>16138.362932</mass>", "<mass>0</mass>"),
    "nan_mass.sdf": _sub("<mass>16138.362932</mass>", "<mass>nan</mass>"),
    "negative_inertia.sdf": _sub("<ixx>40749.486461</ixx>", "<ixx>-40749.486461</ixx>"),
    "nan_pose.sdf": _sub("<pose>0 0 1.761744 0 0 0</pose>", "<pose>0 0 nan 0 0 0</pose>"),
    "welded_body.sdf": _sub("</model>", '<joint name="pin_to_world" type="fixed"><parent>world</parent>'
                                        "<child>car_body</child></joint>\n  </model>"),
    "actuated.sdf": _sub("<effort>0</effort>", "<effort>100</effort>"),
}

# ---------------------------------------------------------------- tests: ISO-MME folders and zips, CSV


def _hand_files():
    """HAND01 as {relative posix path: text}."""
    return {p.relative_to(HAND).as_posix(): p.read_text() for p in sorted(HAND.rglob("*")) if p.is_file()}


def _iso(name, edit):
    """HAND01 renamed to `name`, then edited: edit(files) mutates {relative path: text or bytes or None}."""
    files = {k.replace("HAND01", name): v for k, v in _hand_files().items()}
    edit(files, name)
    return {k: v for k, v in files.items() if v is not None}


def _set(rel, old, new, count=1):
    def edit(files, name):
        key = rel.replace("NAME", name)
        assert files[key].count(old) >= 1, (rel, old)
        files[key] = files[key].replace(old, new, count)
    return edit


def _assign(rel, value):
    def edit(files, name):
        files[rel.replace("NAME", name)] = value
    return edit


def _drop_channel_5(files, name):
    """Removes the car-2 channel, so the test matches the one-car scenario it is compared with."""
    chn = f"Channel/{name}.chn"
    n = 4 if f"Channel/{name}.001" in files and "Name of channel 001" in files[chn] else 3
    files[chn] = files[chn].replace("Name of channel 005         :20VEHCCG0000ACZD / trailing car vertical accel CFC 60\n", "")
    files[chn] = re.sub(r"Number of channels          :\d", f"Number of channels          :{n}", files[chn])
    files[f"Channel/{name}.005"] = None
    _set("NAME.mme", "Number of test objects      :2", "Number of test objects      :1")(files, name)


CH1 = "Channel/NAME.001"
ISO_FOLDERS = {
    "ISO_TRUNCATED": _set(CH1, "-10\n-38.25\n2\n", "-10\n"),
    "ISO_NAN": _set(CH1, "-10\n", "NaN\n"),
    "ISO_WRONG_UNIT": _set(CH1, "Unit                        :g", "Unit                        :kg"),
    "ISO_SPEED_UNIT_ON_ACCEL": _set(CH1, "Unit                        :g", "Unit                        :km/h"),
    "ISO_UNKNOWN_CODE": lambda files, name: (
        _set("Channel/NAME.chn", "10VEHCCG0000ACX0", "10QQQQCG0000ACX0")(files, name),
        _set(CH1, "10VEHCCG0000ACX0", "10QQQQCG0000ACX0")(files, name)),
    "ISO_CODE_MISMATCH": _set(CH1, "10VEHCCG0000ACX0", "10VEHCCG0000ACY0"),
    "ISO_HUGE": _set(CH1, "-38.25\n", "-3.8e7\n"),
    "ISO_NEGATIVE_DT": _set(CH1, "Sampling interval           :0.0005", "Sampling interval           :-0.0005"),
    "ISO_ZERO_DT": _set(CH1, "Sampling interval           :0.0005", "Sampling interval           :0"),
    "ISO_NO_CHN": _assign("Channel/NAME.chn", None),
    "ISO_NO_CHANNEL_FILE": _assign("Channel/NAME.003", None),
    "ISO_BINARY_CHANNEL": _assign("Channel/NAME.002", BINARY),
    "ISO_EMPTY_MME": _assign("NAME.mme", ""),
    "ISO_COUNT_MISMATCH": _set("Channel/NAME.chn", "Number of channels          :5", "Number of channels          :6"),
    "ISO_GARBAGE_DATA": _set(CH1, "-1.5\n", "-1.5 rubbish\n"),
    "ISO_BAD_SPEED": _set("NAME.mme", "Velocity test object 1      :15.69", "Velocity test object 1      :fast"),
    "ISO_NO_MME": _assign("NAME.mme", None),
    "ISO_SPEED_CONTRADICTS": lambda files, name: (
        _set("NAME.mme", "Velocity test object 1      :15.69", "Velocity test object 1      :25.0")(files, name),
        _drop_channel_5(files, name)),
    "ISO_NO_ACCEL": lambda files, name: (
        _set("Channel/NAME.chn", "Name of channel 001         :10VEHCCG0000ACX0 / lead car CG accel\n", "")(files, name),
        _set("Channel/NAME.chn", "Number of channels          :5", "Number of channels          :4")(files, name),
        _assign(CH1, None)(files, name), _drop_channel_5(files, name)),
}


def _zip(rel, members):
    """members: list of (archive name, bytes)."""
    p = HERE / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(p, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in members:
            zi = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            zi.compress_type = zipfile.ZIP_DEFLATED
            zi.external_attr = 0o644 << 16
            zf.writestr(zi, data)


def _members(name, edit=lambda files, name: None, prefix=""):
    files = _iso(name, edit)
    return [(prefix + k, v if isinstance(v, bytes) else v.encode()) for k, v in sorted(files.items())]


def make_zips():
    good = _members("ZIPGOOD")
    _zip("test/zip_absolute.zip", [("/" + n, d) if n.endswith(".mme") else (n, d) for n, d in good])
    _zip("test/zip_dotdot.zip", good + [("../../evil.txt", b"outside the archive\n")])
    _zip("test/zip_drive_letter.zip", [("C:/tests/" + n, d) for n, d in good])
    _zip("test/zip_nan.zip", _members("ZIPNAN", ISO_FOLDERS["ISO_NAN"]))
    _zip("test/zip_truncated_channel.zip", _members("ZIPCUT", ISO_FOLDERS["ISO_TRUNCATED"]))
    _zip("test/zip_no_mme.zip", [(n, d) for n, d in good if not n.endswith(".mme")])
    _zip("test/zip_unknown_code.zip", _members("ZIPCODE", ISO_FOLDERS["ISO_UNKNOWN_CODE"]))
    put("test/zip_not_a_zip.zip", "this is text, not a zip archive\n")
    put("test/zip_empty.zip", b"")
    whole = HERE / "test" / "zip_nan.zip"
    put("test/zip_truncated_archive.zip", whole.read_bytes()[: whole.stat().st_size // 2])


CSV_GOOD = ("time,10VEHCCG0000ACX0 / lead car CG accel,10VEHCCG0000VEX0 / lead car CG velocity\n"
            "s,g,m/s\n"
            "0.0000,0.0,15.69\n0.0005,-1.5,15.68\n0.0010,-10.0,15.64\n0.0015,-38.25,15.50\n0.0020,2.0,15.40\n")
CSVS = {
    "csv_empty.csv": "",
    "csv_binary.csv": BINARY,
    "csv_truncated.csv": CSV_GOOD[: CSV_GOOD.rindex(",")] + "\n",
    "csv_nan.csv": CSV_GOOD.replace("-10.0", "nan"),
    "csv_inf.csv": CSV_GOOD.replace("15.50", "inf"),
    "csv_wrong_unit.csv": CSV_GOOD.replace("s,g,m/s", "s,kg,m/s"),
    "csv_wrong_dimension.csv": CSV_GOOD.replace("s,g,m/s", "s,m/s,m/s"),
    "csv_time_unit.csv": CSV_GOOD.replace("s,g,m/s", "m,g,m/s"),
    "csv_unknown_code.csv": CSV_GOOD.replace("10VEHCCG0000ACX0", "10VEHCCG0000XXX0"),
    "csv_bad_code.csv": CSV_GOOD.replace("10VEHCCG0000ACX0", "lead_accel"),
    "csv_non_increasing_time.csv": CSV_GOOD.replace("0.0015,", "0.0005,"),
    "csv_decreasing_time.csv": CSV_GOOD.replace("0.0005,", "-0.0005,").replace("0.0010,", "-0.0010,")
                                       .replace("0.0015,", "-0.0015,").replace("0.0020,", "-0.0020,"),
    "csv_non_uniform_time.csv": CSV_GOOD.replace("0.0015,", "0.0019,"),
    "csv_huge.csv": CSV_GOOD.replace("-38.25", "-3.8e7"),
    "csv_huge_velocity.csv": CSV_GOOD.replace("15.50", "1.5e9"),
    "csv_header_only.csv": CSV_GOOD.split("\n")[0] + "\n",
    "csv_no_units_row.csv": CSV_GOOD.replace("s,g,m/s\n", ""),
    "csv_text_cell.csv": CSV_GOOD.replace("-1.5", "minus1.5"),
    "csv_duplicate_channel.csv": CSV_GOOD.replace("10VEHCCG0000VEX0 / lead car CG velocity",
                                                  "10VEHCCG0000ACX0 / again"),
    "csv_no_time_column.csv": CSV_GOOD.replace("time,", "t_ms,", 1),
}


def main():
    for sub in ("scenario", "curve", "sdf", "test"):
        shutil.rmtree(HERE / sub, ignore_errors=True)
    for name, data in SCENARIOS.items():
        put(f"scenario/{name}", data)
    for name, data in CURVES.items():
        put(f"curve/{name}", data)
    for name, data in SDFS.items():
        put(f"sdf/{name}", data)
    for name, edit in ISO_FOLDERS.items():
        for rel, data in _iso(name, edit).items():
            put(f"test/{name}/{rel}", data)
    make_zips()
    for name, data in CSVS.items():
        put(f"test/{name}", data)


if __name__ == "__main__":
    main()
