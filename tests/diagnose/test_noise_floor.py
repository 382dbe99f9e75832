"""The noise floor of a test record that starts at contact (diagnose.signals.process_data): with no pre-impact
segment to take it from, the white noise is estimated from the record's sample-to-sample differences.

Independent expectation: the same record with a pre-impact segment of the same noise, whose variance is the
floor J211 practice takes."""
import numpy as np
import pytest

from drake_railcrash.diagnose.signals import DiagnoseOptions, process_data
from drake_railcrash.io.channels import Channel, TestData

G0 = 9.80665
DT = 5e-5


def _pulse(t):
    """A crash-like deceleration: 10 g reached 1 ms after contact (the initial crush peak), held as a half-sine
    to 0.12 s, with a decaying 45 Hz ring."""
    on = (t >= 0) & (t <= 0.12)
    rise = np.clip(t / 1e-3, 0.0, 1.0)
    return np.where(on, -10 * G0 * rise * np.cos(np.pi * t / 0.24), 0.0) + np.where(
        t >= 0, 2 * G0 * np.exp(-t / 0.05) * np.sin(2 * np.pi * 45 * t), 0.0)


def _test(pre_s, sigma_g, seed=1):
    t = np.arange(-pre_s, 0.45, DT)
    rng = np.random.default_rng(seed)
    chans = {}
    for code, scale in (("10VEHCCG0000ACX0", 1.0), ("10VEHCCG0000ACY0", 0.0)):
        chans[code] = Channel(code, "", "g", float(t[0]), DT, scale * _pulse(t) + sigma_g * G0 * rng.standard_normal(t.size))
    return TestData("t", "<t>", chans)


@pytest.mark.parametrize("sigma_g", [0.02, 0.1])
def test_a_record_from_contact_gets_the_floor_of_its_pre_impact_twin(sigma_g):
    opts = DiagnoseOptions()
    with_pre = process_data(_test(0.1, sigma_g), opts)
    from_contact = process_data(_test(0.0, sigma_g, seed=2), opts)
    for base, floor in with_pre.noise.items():
        assert floor is not None
        assert from_contact.noise[base] == pytest.approx(floor, rel=0.25), base


def test_a_simulation_has_no_floor():
    p = process_data(_test(0.0, 0.05), DiagnoseOptions(), floors=False)
    assert all(v is None for v in p.noise.values())
