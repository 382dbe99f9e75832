"""A transverse film displacement read from the film's own origin (processing.preprocess.origin_offset, prepare): the
target is at rest before impact, so a constant its record holds then, beyond the film's noise, is where the film's
axes lie, not motion, and is removed; a pre-impact mean within the noise is left as read.

Independent expectations: an analytic front-end rise from rest (6 in over 0.2 s) filmed with its origin 2-3 cm off,
against the same film from the target's own position; white film noise, whose pre-impact mean has a standard error
of sigma / sqrt(n); a crash's longitudinal displacement, which moves before impact (the car runs at 35 mph)."""
import numpy as np
import pytest

from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose.signals import process_data
from drake_railcrash.io.channels import Channel, TestData
from drake_railcrash.processing.preprocess import ORIGIN_SE, origin_offset, prepare, record_notes

G0 = 9.80665
ACX = "10VEHCFR0000ACX0"
DSY = "10VEHCFR0000DSY0"
DSZ = "10VEHCFR0000DSZ0"
FILM_DT = 1.0 / 1000.0


def _rise(t):
    s = np.clip(t / 0.2, 0.0, 1.0)
    return 0.1524 * 0.5 * (1.0 - np.cos(np.pi * s))


def _film(t, seed, noise):
    return np.random.default_rng(seed).standard_normal(t.size) * noise


def _test(origin_y, origin_z, noise=0.0, film_start=-0.05):
    ta = np.arange(-0.05, 0.4, 1e-4)
    tf = film_start + FILM_DT * np.arange(int((0.4 - film_start) / FILM_DT))
    acx = np.where(ta >= 0.0, -8.0 * G0 * np.clip(ta / 0.002, 0.0, 1.0), 0.0)
    return TestData("t", "<t>", {
        ACX: Channel(ACX, "", "g", float(ta[0]), 1e-4, acx),
        DSY: Channel(DSY, "", "m", float(tf[0]), FILM_DT, origin_y + 0.3 * _rise(tf) + _film(tf, 1, noise)),
        DSZ: Channel(DSZ, "", "m", float(tf[0]), FILM_DT, origin_z - _rise(tf) + _film(tf, 2, noise))})


def _processed(data):
    opts = DiagnoseOptions(eval_s=0.3, channels=["?0VEHC??0000ACX?", "?0VEHCFR0000DSY?", "?0VEHCFR0000DSZ?"])
    return process_data(data, opts, floors=True)


@pytest.mark.parametrize("noise", [0.0, 0.003])
def test_a_film_origin_off_the_target_processes_as_the_film_from_the_target(noise):
    at_target, off = _test(0.0, 0.0, noise), _test(0.02, -0.03, noise)
    p0, p1 = _processed(at_target), _processed(off)
    for code in (DSY, DSZ):
        ch = at_target.channels[code]
        noise_mean = float(ch.values[ch.time < p0.t0 - 1e-3].mean())
        assert origin_offset(ch, p0.t0) == 0.0
        np.testing.assert_allclose(p1.y[code[:15]], p0.y[code[:15]] - noise_mean, rtol=0, atol=1e-9)
        assert p1.noise[code[:15]] == pytest.approx(p0.noise[code[:15]], rel=1e-9)
    assert np.max(np.abs(p0.y[DSZ[:15]] + _rise(p0.t))) < (2e-4 if noise == 0 else 3e-3)
    notes = record_notes(off, p1.t0)
    assert len(notes) == 1 and notes[0].startswith(f"{DSY} (+") and f"{DSZ} (-" in notes[0]
    assert "film origin is removed" in notes[0]
    assert record_notes(at_target, p0.t0) == []


def test_film_noise_alone_is_never_taken_for_an_origin():
    t = -0.1 + FILM_DT * np.arange(400)
    hits = [origin_offset(Channel(DSY, "", "m", float(t[0]), FILM_DT, _film(t, s, 0.003)), 0.0) for s in range(300)]
    assert hits.count(0.0) == 300
    se = 0.003 / np.sqrt(np.sum(t < -1e-3))
    offset = 1.5 * ORIGIN_SE * se
    found = [origin_offset(Channel(DSY, "", "m", float(t[0]), FILM_DT, offset + _film(t, s, 0.003)), 0.0)
             for s in range(100)]
    assert sum(f != 0.0 for f in found) >= 90
    assert np.mean([f for f in found if f]) == pytest.approx(offset, rel=0.25)


def test_without_a_pre_impact_segment_the_record_is_kept_as_read():
    t = FILM_DT * np.arange(300)
    _, x = prepare(Channel(DSY, "", "m", 0.0, FILM_DT, 0.02 + _rise(t)), 0.0, False, 0.05, "<t>")
    assert x[-1] == pytest.approx(0.02 + _rise(t)[-1])


def test_a_longitudinal_displacement_keeps_its_values():
    t = -0.05 + 1e-4 * np.arange(4000)
    x = 0.3 + 15.69 * t
    _, y = prepare(Channel("10FREN000000DSX0", "", "m", float(t[0]), 1e-4, x), 0.0, False, 0.05, "<t>")
    np.testing.assert_array_equal(y[-x.size:], x)
