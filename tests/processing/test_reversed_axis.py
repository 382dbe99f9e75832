"""A lead car's longitudinal accelerometer whose sign is reversed without a direction code saying so
(processing.preprocess.strike_velocity_change, reversed_x_notes): the car whose front end strikes is slowed, so in
ISO X forward its velocity change at the strike is negative; a positive one is said in the test's notes.

Independent expectations: a crash pulse of 8 g for 0.3 s from contact, whose velocity change over the first 0.1 s
is -8 g x 0.1 s = -7.85 m/s (-17.5 mph) less its 2 ms onset; white noise and a bias of the size accelerometers
have, which integrate to millimetres per second."""
import numpy as np
import pytest

from drake_railcrash.io.channels import Channel, TestData
from drake_railcrash.processing.preprocess import record_notes, strike_velocity_change

G0 = 9.80665
MPH = 0.44704
DT = 1e-4


def _pulse(t):
    return np.where(t >= 0.0, -8.0 * G0 * np.clip(t / 0.002, 0.0, 1.0), 0.0)


def _channel(code, values):
    return Channel(code, "", "g", -0.05, DT, values)


T = -0.05 + DT * np.arange(4500)


def test_a_struck_car_is_slowed_by_its_pulse():
    dv = strike_velocity_change(_channel("10VEHCCG0000ACX0", _pulse(T)), 0.0)
    assert dv == pytest.approx(-8.0 * G0 * (0.1 - 0.001), rel=2e-3)
    data = TestData("t", "<t>", {"10VEHCCG0000ACX0": _channel("10VEHCCG0000ACX0", _pulse(T))})
    assert record_notes(data, 0.0) == []


@pytest.mark.parametrize("code", ["10VEHCCG0000ACX0", "10VEHCFR0000ACXD", "10VEHCRE0000ACX0"])
def test_a_reversed_lead_accelerometer_is_named(code):
    data = TestData("t", "<t>", {code: _channel(code, -_pulse(T))})
    notes = record_notes(data, 0.0)
    assert len(notes) == 1 and notes[0].startswith(f"{code} (+17.") and "sign looks reversed" in notes[0]


def test_other_cars_and_other_axes_are_not_judged():
    chans = {c: _channel(c, -_pulse(T)) for c in ("20VEHCCG0000ACX0", "10VEHCCG0000ACY0", "10VEHCCG0000ACZ0")}
    assert all(strike_velocity_change(ch, 0.0) is None for ch in chans.values())
    assert record_notes(TestData("t", "<t>", chans), 0.0) == []


def test_noise_and_bias_are_far_inside_the_threshold():
    rng = np.random.default_rng(5)
    for s in range(20):
        x = (0.05 + 0.1 * rng.standard_normal(T.size)) * G0
        x[T < -1e-3] -= 0.05 * G0
        assert abs(strike_velocity_change(_channel("10VEHCCG0000ACX0", x), 0.0)) < 0.2 * MPH
