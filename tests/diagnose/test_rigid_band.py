"""The rigid-body band (signals.rigid_view): the lateral and vertical accelerations compared below
rigid_band_hz, the rest as processed; test and simulation alike, after the cache."""
import numpy as np
import pytest

from drake_railcrash.diagnose.attribution import Target
from drake_railcrash.diagnose.signals import (
    DiagnoseOptions,
    ProcessedSignals,
    in_rigid_band,
    rigid_view,
)

RATE = 1000.0


def _signals():
    t = np.arange(300) / RATE
    slow, ring = np.sin(2 * np.pi * 2.0 * t), 0.8 * np.sin(2 * np.pi * 40.0 * t)
    y = {"10VEHCCG0000ACZ": slow + ring, "10VEHCCG0000ACX": slow + ring, "10VEHCFR0000DSZ": slow + ring}
    return t, slow, ProcessedSignals(t, y, {c: 1e-4 for c in y}, 0.0)


def test_only_lateral_and_vertical_accelerations_are_in_the_band():
    on = DiagnoseOptions(rigid_band_hz=20.0)
    assert in_rigid_band("10VEHCCG0000ACZ", on) and in_rigid_band("20VEHCRE0000ACY", on)
    assert not in_rigid_band("10VEHCCG0000ACX", on) and not in_rigid_band("10VEHCFR0000DSZ", on)
    assert not in_rigid_band("10VEHCCG0000ACZ", DiagnoseOptions())
    assert not in_rigid_band("10VEHCCG0000ACZ", DiagnoseOptions(rigid_band_hz=60.0))


def test_the_band_removes_a_ringing_mode_and_keeps_the_rigid_body_motion():
    """4 poles at 20 Hz, zero-phase: a 40 Hz ringing falls to (1 + 2^8)^-1 = 0.4% of its amplitude, a 2 Hz
    motion passes; white noise's variance scales by the bandwidth, 20/60."""
    _, slow, p = _signals()
    opts = DiagnoseOptions(rigid_band_hz=20.0)
    v = rigid_view(p, opts)
    mid = slice(60, 240)
    z = v.y["10VEHCCG0000ACZ"]
    assert np.max(np.abs(z[mid] - slow[mid])) < 0.02
    assert np.max(np.abs(p.y["10VEHCCG0000ACZ"][mid] - slow[mid])) > 0.7
    for c in ("10VEHCCG0000ACX", "10VEHCFR0000DSZ"):
        assert v.y[c] is p.y[c] and v.noise[c] == p.noise[c]
    assert v.noise["10VEHCCG0000ACZ"] == pytest.approx(1e-4 / 3.0)
    assert rigid_view(p, DiagnoseOptions()) is p


def test_a_channel_in_the_band_counts_its_own_independent_samples():
    _, _, p = _signals()
    opts = DiagnoseOptions(rigid_band_hz=20.0)
    T = Target(processed=rigid_view(p, opts), opts=opts)
    span = p.t[-1]
    assert T.n_eff["10VEHCCG0000ACZ"] == pytest.approx(2 * 20.0 * span)
    assert T.n_eff["10VEHCCG0000ACX"] == pytest.approx(2 * opts.band_hz * span)
