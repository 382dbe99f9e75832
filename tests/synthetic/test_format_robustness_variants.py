"""benchmarks/format_robustness.py's writers: each variant's copy of an ISO-MME test holds what its docstring says,
so the committed format-robustness tables measure what README and docs/diagnosis.md say they do.

Independent expectations: a test written here by hand (a pulse starting at a known time, a slow sine, a constant
film record), the stated shift, gain, rate and record end, and the description's keys."""
import importlib.util
import tomllib
from pathlib import Path

import numpy as np
import pytest

from drake_railcrash import units as u
from drake_railcrash.diagnose.stations import read_description
from drake_railcrash.io.channels import Channel
from drake_railcrash.io.isomme import read_test, write_isomme

ROOT = Path(__file__).resolve().parents[2]
DT = 6.25e-5
T_PRE = 0.05
T_END = 0.5
T_HIT = 0.0
PEAK_G = 8.0
T_ZERO = T_HIT + np.arcsin(0.5 / PEAK_G) * 0.1 / np.pi   # the 0.5 g crossing of the pulse (processing.impact_time)


def _module():
    spec = importlib.util.spec_from_file_location("format_robustness", ROOT / "benchmarks" / "format_robustness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fr():
    return _module()


def _channels():
    t = -T_PRE + np.arange(int(round((T_END + T_PRE) / DT)) + 1) * DT
    pulse = np.where(t >= T_HIT, -PEAK_G * u.G0 * np.sin(np.pi * np.clip(t - T_HIT, 0, 0.1) / 0.1), 0.0)
    slow = 0.5 * u.G0 * np.sin(2 * np.pi * 5.0 * t)
    film = np.full(t.size, 0.01)
    return [Channel("10VEHCFR0000ACX0", "car 1 front acceleration x", "m/s^2", t[0], DT, pulse),
            Channel("10VEHCFR0000ACZ0", "car 1 front acceleration z", "m/s^2", t[0], DT, slow),
            Channel("20VEHCFR0000ACX0", "car 2 front acceleration x", "m/s^2", t[0], DT, pulse),
            Channel("10VEHCFR0000DSZ0", "car 1 front displacement z", "m", t[0], DT, film)]


@pytest.fixture()
def src(tmp_path):
    folder = write_isomme(tmp_path / "tests", "case", _channels(), {"n_test_objects": 2})
    (tmp_path / "tests" / "case.toml").write_text(
        'name = "case"\nscenario = "two-car"\nstated_speed_mph = 26.25\nstated_masses_lbm = [75000.0, 75000.0]\n\n'
        '[stations]\n"10VEHCFR0000ACX0" = 29.75\n\n'
        '[mounts]\n"10VEHCFR0000ACZ0" = { x_ft = 29.75, z_ft_above_rail = 3.725 }\n', encoding="utf-8")
    return folder


def test_instrumentation_writes_what_another_laboratory_delivers(fr, src, tmp_path):
    dst = fr.instrumentation(src, tmp_path / "v" / "case-instrumentation")
    data = read_test(dst)
    assert sorted(data.channels) == ["10VEHCFR0000ACX0", "10VEHCFR0000ACZ0", "20VEHCFR0000ACX0"]
    for ch in data.channels.values():
        assert T_ZERO + fr.RECORD_AFTER_ZERO_S - 2 * DT < ch.time[-1] <= T_ZERO + fr.RECORD_AFTER_ZERO_S + 2 * DT
        assert ch.time[0] == pytest.approx(-T_PRE)
    desc = dst.parent / "case-instrumentation.toml"
    doc = tomllib.loads(desc.read_text(encoding="utf-8"))
    assert doc == {"name": "case", "scenario": "two-car", "stated_speed_mph": 26.25,
                   "stated_masses_lbm": [75000.0, 75000.0]}
    assert read_description(desc) == {}


def test_instrumentation_parts_apply_alone(fr, src, tmp_path):
    dst = fr.instrumentation(src, tmp_path / "v" / "case-short", ("short",))
    data = read_test(dst)
    assert "10VEHCFR0000DSZ0" in data.channels
    assert all(ch.time[-1] <= T_ZERO + fr.RECORD_AFTER_ZERO_S + 2 * DT for ch in data.channels.values())
    given = read_description(dst.parent / "case-short.toml")
    assert set(given) == {"10VEHCFR0000ACX", "10VEHCFR0000ACZ"}
    kept = read_test(fr.instrumentation(src, tmp_path / "v" / "case-film", ("description",)))
    assert {c: ch.values.size for c, ch in kept.channels.items()} == {
        c: ch.values.size for c, ch in read_test(src).channels.items()}


def test_acquisition_resamples_scales_and_shifts(fr, src, tmp_path):
    before = read_test(src).channels
    after = read_test(fr.acquisition(src, tmp_path / "v" / "case-acquisition")).channels
    accelerometers = sorted(c for c in before if c[12:14] == "AC")
    for code, ch in after.items():
        assert ch.dt == pytest.approx(1.0 / fr.ACQUISITION_RATE_HZ, rel=1e-9)
        lag = (fr.TRIGGER_LAG_S["film"] if code[12:14] == "DS" else fr.TRIGGER_LAG_S["car2"] if code[0] == "2"
               else 0.0)
        assert ch.time[0] == pytest.approx(before[code].time[0] - lag, abs=1e-12)
    gain = {c: 1.0 + fr.GAIN_ERROR * (-1) ** accelerometers.index(c) for c in accelerometers}
    z0, z1 = before["10VEHCFR0000ACZ0"], after["10VEHCFR0000ACZ0"]
    inner = slice(50, -50)
    expected = gain["10VEHCFR0000ACZ0"] * np.interp(z1.time[inner], z0.time, z0.values)
    np.testing.assert_allclose(z1.values[inner], expected, atol=1e-3 * np.abs(z0.values).max())
    np.testing.assert_allclose(after["10VEHCFR0000DSZ0"].values, 0.01, rtol=1e-4)   # the filter's ripple
