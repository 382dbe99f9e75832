"""The flexibility candidate's start from the gap's ringing (diagnose.effects.carbody_flexibility.ringing_frequency):
the peak of the longitudinal accelerometers' gap spectra, checked on gaps of known frequency."""
import numpy as np
import pytest

from drake_railcrash.diagnose.effects.carbody_flexibility import (
    EFFECT,
    ringing_frequency,
)


def _gaps(f, zeta=0.08, dt=1e-3, T=0.25, seed=3):
    """A test and a baseline whose longitudinal channels differ by a decaying ring at f Hz (in antiphase at the
    two bolsters), over a common pulse; a vertical channel that differs by a 50 Hz tone."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T, dt)
    pulse = -30.0 * np.sin(np.pi * t / T)
    ring = 8.0 * np.exp(-zeta * 2 * np.pi * f * t) * np.sin(2 * np.pi * f * np.sqrt(1 - zeta ** 2) * t)
    base = {"10VEHCFR0000ACX": pulse, "10VEHCRE0000ACX": pulse, "10VEHCCG0000ACZ": np.zeros_like(t)}
    test = {"10VEHCFR0000ACX": pulse + ring + 0.2 * rng.standard_normal(t.size),
            "10VEHCRE0000ACX": pulse - 0.7 * ring + 0.2 * rng.standard_normal(t.size),
            "10VEHCCG0000ACZ": 5.0 * np.sin(2 * np.pi * 50.0 * t)}
    return test, base, dt


@pytest.mark.parametrize("f", [7.0, 13.3, 18.2, 27.5, 36.0])
def test_the_gap_rings_at_the_found_frequency(f):
    test, base, dt = _gaps(f)
    assert ringing_frequency(test, base, dt) == pytest.approx(f, rel=0.05)


def test_no_longitudinal_accelerometer_no_start():
    test, base, dt = _gaps(18.0)
    only_z = {"10VEHCCG0000ACZ": test["10VEHCCG0000ACZ"]}
    assert ringing_frequency(only_z, base, dt) is None
    assert EFFECT.gap_points(only_z, base, dt) == []


def test_the_start_points_bracket_that_frequency():
    test, base, dt = _gaps(18.2)
    f = ringing_frequency(test, base, dt)
    pts = [EFFECT.from_unit(u) for u in EFFECT.gap_points(test, base, dt)]
    assert len(pts) == 27
    assert sorted({round(p["frequency_hz"], 6) for p in pts}) == pytest.approx([0.92 * f, f, 1.08 * f], rel=1e-9)
    assert len({round(p["damping_ratio"], 6) for p in pts}) == 3
    assert all(EFFECT.parameters[2].lo <= p["front_fraction"] <= EFFECT.parameters[2].hi for p in pts)
