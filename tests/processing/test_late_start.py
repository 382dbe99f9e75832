"""A film record that starts after time zero (processing.preprocess.late_start, prepare): the camera started on the
contact switch, or the film was analysed from the frame of contact, while time zero comes from the accelerometers.

Independent expectations: an analytic front-end rise from rest (6 in over 0.2 s, about 2 g at most), whose
displacement at the film's first frame is known; the same motion filmed from before contact, processed the same
way; and the crush of a car at 35 mph, which moves 75 mm in the 5 ms a transverse record may be held over."""
import numpy as np
import pytest

from drake_railcrash.diagnose import DiagnoseOptions
from drake_railcrash.diagnose.signals import process_data
from drake_railcrash.errors import InputError
from drake_railcrash.io.channels import Channel, TestData
from drake_railcrash.processing.preprocess import LATE_START_S, late_start, late_start_notes, prepare

G0 = 9.80665
ACX = "10VEHCFR0000ACX0"
DSZ = "10VEHCFR0000DSZ0"
FILM_DT = 1.0 / 500.0
RISE_M = 0.1524


def _rise(t):
    """Front end height change (m): at rest before contact, then 6 in over 0.2 s, a half cosine."""
    s = np.clip(t / 0.2, 0.0, 1.0)
    return RISE_M * 0.5 * (1.0 - np.cos(np.pi * s))


def _pulse(t):
    """A crash pulse (m/s^2, ISO X) from contact at t = 0: 8 g for 0.3 s, its onset over 2 ms."""
    return np.where(t >= 0.0, -8.0 * G0 * np.clip(t / 0.002, 0.0, 1.0), 0.0)


def _test(film_start):
    ta = np.arange(-0.05, 0.4, 1e-4)
    tf = film_start + FILM_DT * np.arange(int((0.4 - film_start) / FILM_DT))
    return TestData("t", "<t>", {ACX: Channel(ACX, "", "g", float(ta[0]), 1e-4, _pulse(ta)),
                                 DSZ: Channel(DSZ, "", "m", float(tf[0]), FILM_DT, -_rise(tf))})


def _processed(film_start):
    opts = DiagnoseOptions(eval_s=0.3, channels=["?0VEHC??0000ACX?", "?0VEHCFR0000DSZ?"])
    return process_data(_test(film_start), opts, floors=False)


@pytest.mark.parametrize("late", [0.0006, 0.002, 0.0049])
def test_a_transverse_film_record_starting_after_time_zero_is_processed_as_one_filmed_from_before(late):
    full, late_p = _processed(-0.05), _processed(late)
    t0 = full.t0
    expected = late - t0 if late - t0 > 0.5 * FILM_DT else 0.0
    assert late_start(_test(late).channels[DSZ], t0) == pytest.approx(expected)
    bound = _rise(np.array([late - t0 + FILM_DT]))[0] + 1e-4
    assert np.max(np.abs(late_p.y[DSZ[:15]] - full.y[DSZ[:15]])) < bound
    assert bound < 1e-3
    np.testing.assert_array_equal(late_p.y[ACX[:15]], full.y[ACX[:15]])


def test_the_note_names_the_held_channel_and_how_late_it_starts():
    data = _test(0.002)
    t0 = _processed(-0.05).t0
    notes = late_start_notes(data, t0)
    assert len(notes) == 1 and notes[0].startswith(f"{DSZ} (") and "held back to time zero" in notes[0]
    assert late_start_notes(_test(-0.05), t0) == []


def test_a_transverse_record_starting_later_than_the_hold_is_refused():
    with pytest.raises(InputError) as err:
        _processed(LATE_START_S + 0.003)
    assert err.value.field == DSZ and "after time zero" in err.value.reason


@pytest.mark.parametrize("code, values", [
    ("10FREN000000DSX0", lambda t: 15.69 * np.maximum(t, 0.0)),
    ("10VEHCFR0000ACX0", lambda t: _pulse(t)),
])
def test_a_longitudinal_displacement_or_an_acceleration_starting_after_time_zero_is_refused(code, values):
    t = 0.001 + 1e-4 * np.arange(3000)
    assert 15.69 * LATE_START_S > 0.07
    with pytest.raises(InputError) as err:
        prepare(Channel(code, "", "m" if "DS" in code else "g", float(t[0]), 1e-4, values(t)), 0.0,
                "AC" in code, 0.05, "<t>")
    assert err.value.field == code and "only a transverse displacement" in err.value.reason
