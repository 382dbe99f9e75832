"""A test recorded for less than the interval of evaluation (diagnose.attribution.record_interval): the interval is
cut to the record, with a note; a record too short to diagnose is refused naming the file and channel.

Independent expectation: time zero of a step put in by hand (the first sample above 0.5 g) and the record's end."""
import re

import numpy as np
import pytest

from drake_railcrash.diagnose.attribution import MIN_EVAL_S, record_interval
from drake_railcrash.diagnose.signals import DiagnoseOptions
from drake_railcrash.errors import InputError
from drake_railcrash.io.channels import Channel, TestData

G0 = 9.80665
DT = 1e-4
T_IMPACT = 0.05


def _test(after_s, name="t"):
    t = np.arange(int(round((T_IMPACT + after_s) / DT)) + 1) * DT
    a = np.where(t >= T_IMPACT, -5 * G0, 0.0)
    chans = {code: Channel(code, "", "g", 0.0, DT, a) for code in ("10VEHCCG0000ACX0", "20VEHCCG0000ACX0")}
    z = Channel("10VEHCCG0000ACZ0", "", "g", 0.0, DT, a[: int(round((T_IMPACT + after_s / 2) / DT))])
    chans[z.code] = z
    return TestData(name, f"<{name}>", chans)


def test_a_long_record_keeps_the_interval():
    opts = DiagnoseOptions(eval_s=0.3)
    assert record_interval([_test(1.0), None, {"crush": 1.0}], opts) == (opts, [])


def test_a_short_record_cuts_the_interval_to_its_shortest_channel():
    opts, notes = record_interval([_test(1.0, "long"), _test(0.5, "short")], DiagnoseOptions(eval_s=0.3))
    # the vertical channel of "short" ends 0.25 s after impact (less the sample at the step)
    assert opts.eval_s == pytest.approx(0.24)
    assert len(notes) == 1 and "10VEHCCG0000ACZ0 of <short>" in notes[0]
    assert "0.24 s (whole 10 ms), not 0.3 s" in notes[0]
    # the end as stated is never rounded up past the record's (0.2499 s here, not "0.25 s")
    true_end = (int(round((T_IMPACT + 0.25) / DT)) - 1) * DT - T_IMPACT
    stated = float(re.search(r"ends ([0-9.]+) s after", notes[0]).group(1))
    assert true_end - 1e-4 < stated <= true_end + 1e-12


def test_a_record_too_short_to_diagnose_is_refused():
    with pytest.raises(InputError) as err:
        record_interval([_test(2 * MIN_EVAL_S - 0.02)], DiagnoseOptions(eval_s=0.3))
    assert err.value.file == "<t>" and err.value.field == "10VEHCCG0000ACZ0"
    assert f"at least {MIN_EVAL_S:g} s" in err.value.reason
