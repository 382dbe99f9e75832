"""CFC classes on records sampled too slowly for their digital design (processing.preprocess.apply_filters):
high-speed film at 400-700 frames/s filtered at CFC 180.

Independent expectations: the exact digital gain of the J211 filter (processing.cfc.gain) at the interpolated rate
for sinusoids, and the same smooth motion recorded at 10 kHz, filtered directly."""
import numpy as np
import pytest

from drake_railcrash.errors import InputError
from drake_railcrash.processing.cfc import cfc_filter, gain
from drake_railcrash.processing.preprocess import apply_filters, upsampling


@pytest.mark.parametrize("fs", [400.0, 500.0, 700.0])
@pytest.mark.parametrize("f", [20.0, 80.0, 150.0])
def test_a_sinusoid_keeps_the_gain_of_the_class(fs, f):
    dt = 1.0 / fs
    with pytest.raises(InputError, match="needs a sample rate above"):
        cfc_filter(np.zeros(100), dt, 180)
    t = np.arange(int(3 * fs)) * dt
    y = apply_filters(np.sin(2 * np.pi * f * t), dt, [180])
    mid = slice(int(fs), int(2 * fs))
    amplitude = np.sqrt(2 * np.mean(y[mid] ** 2))
    assert upsampling(dt, 180) > 1
    assert amplitude == pytest.approx(float(gain(180, dt / upsampling(dt, 180), f)), abs=5e-3)


def test_a_record_the_design_admits_is_filtered_directly():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(2000)
    for dt, cfc in ((1e-4, 60), (5e-4, 180), (1e-3, 180)):
        assert upsampling(dt, cfc) == 1
        np.testing.assert_array_equal(apply_filters(x, dt, [cfc]), cfc_filter(x, dt, cfc))


def test_film_at_500_frames_matches_the_same_motion_at_10_khz():
    """A crush-like displacement (a smooth ramp to 1 m over 0.15 s and 0.1 m of 150 Hz ripple, which CFC 180
    attenuates by 2.5%; nothing above the film's Nyquist frequency) at 500 and 10,000 samples/s, both at CFC 180: the same filtered motion at the film's
    instants, closer than either is to the unfiltered motion."""
    def motion(t):
        s = np.clip(t / 0.15, 0.0, 1.0)
        return (3 * s ** 2 - 2 * s ** 3) + 0.1 * np.sin(2 * np.pi * 150 * t)

    fine_dt, film_dt = 1e-4, 2e-3
    t_fine = np.arange(-0.05, 0.45, fine_dt)
    t_film = t_fine[:: int(round(film_dt / fine_dt))]
    fine = apply_filters(motion(t_fine), fine_dt, [180])[:: int(round(film_dt / fine_dt))]
    film = apply_filters(motion(t_film), film_dt, [180])
    inner = (t_film > 0.0) & (t_film < 0.4)
    assert np.max(np.abs(motion(t_film) - fine)[inner]) > 2e-3
    assert np.max(np.abs(film - fine)[inner]) < 5e-4
