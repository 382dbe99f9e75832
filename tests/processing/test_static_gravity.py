"""A vertical accelerometer record that starts at contact, without a pre-impact segment to take its zero from
(processing.preprocess.static_gravity, prepare): an accelerometer reads specific force, -1 g in ISO Z at rest.

Independent expectations: an analytic vertical motion whose velocity change over the record is known (so its mean
acceleration is), read once as specific force and once as kinematic acceleration; the same record with a
pre-impact segment, whose mean J211 removes."""
import numpy as np
import pytest

from drake_railcrash.io.channels import Channel, TestData
from drake_railcrash.processing.preprocess import GRAVITY_BAND_G, gravity_notes, prepare, static_gravity

G0 = 9.80665
DT = 1e-4
Z = "10VEHCFR0000ACZ0"


def _bounce(t):
    """A car body bolster's vertical acceleration after impact (ISO Z, m/s^2), the second derivative of a
    displacement that starts at rest: a 4 Hz pitch bounce of 20 mm decaying over 0.2 s and a 40 Hz ring of 0.3 mm
    over 0.05 s, about 3 g at most; its mean over the record is its velocity change over the record's length."""
    def z(s):
        return (0.02 * np.exp(-s / 0.2) * (1 - np.cos(2 * np.pi * 4 * s))
                + 3e-4 * np.exp(-s / 0.05) * (1 - np.cos(2 * np.pi * 40 * s)))
    h = 1e-5
    s = np.maximum(t, 0.0)
    return np.where(t >= 0, (z(s + h) - 2 * z(s) + z(np.maximum(s - h, 0.0))) / h ** 2, 0.0)


def _channel(code, t, values):
    return Channel(code, "", "g", float(t[0]), DT, values)


def test_the_kinematic_motion_has_a_small_mean_and_specific_force_sits_at_minus_one_g():
    t = np.arange(0.0, 0.4, DT)
    mean = float(np.mean(_bounce(t)))
    assert np.max(np.abs(_bounce(t))) > 2 * G0
    assert abs(mean) < 0.05 * G0
    assert static_gravity(_channel(Z, t, _bounce(t) - G0), 0.0)
    assert not static_gravity(_channel(Z, t, _bounce(t)), 0.0)


def test_a_record_from_contact_with_gravity_is_prepared_as_the_kinematic_motion():
    t = np.arange(0.0, 0.4, DT)
    kin = _bounce(t)
    _, x_force = prepare(_channel(Z, t, kin - G0), 0.0, True, 0.05, "<t>")
    _, x_kin = prepare(_channel(Z, t, kin), 0.0, True, 0.05, "<t>")
    np.testing.assert_allclose(x_force, x_kin, atol=1e-9)


def test_a_pre_impact_segment_is_zeroed_by_its_mean_as_before():
    t = np.arange(-0.05, 0.4, DT)
    ch = _channel(Z, t, _bounce(t) - G0 + 0.02 * G0)
    assert not static_gravity(ch, 0.0)
    _, x = prepare(ch, 0.0, True, 0.05, "<t>")
    np.testing.assert_allclose(x, _bounce(t), atol=1e-9)


@pytest.mark.parametrize("code, offset_g", [("10VEHCFR0000ACX0", -1.0), ("10VEHCFR0000ACY0", -1.0),
                                             (Z, -1.0 + 1.2 * GRAVITY_BAND_G), (Z, -0.5), (Z, 1.0)])
def test_other_directions_and_levels_are_not_taken_for_gravity(code, offset_g):
    t = np.arange(0.0, 0.4, DT)
    assert not static_gravity(_channel(code, t, _bounce(t) + offset_g * G0), 0.0)


def test_the_note_names_the_channels():
    t = np.arange(0.0, 0.4, DT)
    data = TestData("t", "<t>", {Z: _channel(Z, t, _bounce(t) - G0),
                                 "10VEHCRE0000ACZ0": _channel("10VEHCRE0000ACZ0", t, _bounce(t))})
    notes = gravity_notes(data, 0.0)
    assert len(notes) == 1 and notes[0].startswith(f"{Z} of <t>:") and "10VEHCRE0000ACZ0" not in notes[0]
