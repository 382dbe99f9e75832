"""Crash-test channel preprocessing, the one implementation the comparison and the diagnoser share (SAE J211-1,
thesis Appendix B): choosing a channel among its filter classes, time zero at the first exceedance of the
pre-impact noise floor, the pre-impact mean removed, the first value held back before time zero (a simulation
starts at contact), and the CFC filter chain that never applies a class twice.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import resample_poly

from drake_railcrash import units as u
from drake_railcrash.errors import InputError
from drake_railcrash.io.channels import CFC_OF_FILTER, Channel
from drake_railcrash.processing.cfc import J211_DESIGN_FACTOR, cfc_filter

PREFERENCE = "0ABCD"          # filter letters, least filtered first


@dataclass(frozen=True)
class ImpactTime:
    t0: float
    threshold: float
    floor: float
    rule: str


def pick_channel(channels, base, prefer=PREFERENCE):
    """The channel of `channels` ({code: Channel}) with code base `base` (15 characters) and the first filter
    letter of `prefer` present, or None."""
    hits = {c[15]: ch for c, ch in channels.items() if c[:15] == base}
    for letter in prefer:
        if letter in hits:
            return hits[letter]
    return None


def difference_sigma(x) -> float:
    """Robust standard deviation of a record's white noise from its sample-to-sample differences (1.4826 MAD /
    sqrt 2): blind to a signal smooth at the sample scale, and to the few samples where it is not."""
    d = np.diff(np.asarray(x, dtype=float))
    return 1.4826 * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(2.0)


def _first_run(mask, n):
    """First index from which mask holds for n samples, or None."""
    run = np.convolve(mask.astype(int), np.ones(n, int), "valid") == n
    hits = np.flatnonzero(run)
    return int(hits[0]) if hits.size else None


def impact_time(channel: Channel, *, threshold_g=0.5, noise_sigma=5.0, persist_s=5e-4, source=None) -> ImpactTime:
    """Time zero: the first sample after which |a - floor| stays above the threshold for persist_s, interpolated
    between samples. The pre-impact segment is the record before the first persist_s departure from the median of
    its first 5 ms by more than max(threshold, noise_sigma sigma_d), sigma_d the robust noise of those 5 ms from
    their sample-to-sample differences (1.4826 MAD / sqrt 2, blind to a smooth pulse), less 1 ms; if it is at
    least 5 ms long its mean is the floor and the threshold max(threshold, noise_sigma sigma); otherwise (a
    simulation, which starts at contact) the floor is zero and the threshold `threshold_g`."""
    t, a, dt = channel.time, channel.values, channel.dt
    thr_abs = threshold_g * u.G0
    n_p = max(1, int(round(persist_s / dt)))
    n5 = max(1, int(round(0.005 / dt)))
    m0 = float(np.median(a[:n5]))
    s0 = difference_sigma(a[:n5 + 1])
    k1 = _first_run(np.abs(a - m0) > max(thr_abs, noise_sigma * s0), n_p)
    k_pre = (a.size if k1 is None else k1) - int(round(0.001 / dt))
    if k_pre * dt >= 0.005:
        floor, sd = float(a[:k_pre].mean()), float(a[:k_pre].std())
        thr, rule = max(thr_abs, noise_sigma * sd), (f"first exceedance of max({threshold_g:g} g, "
                                                     f"{noise_sigma:g} sigma) over the pre-impact floor")
    else:
        floor, thr, rule = 0.0, thr_abs, f"first exceedance of {threshold_g:g} g (record starts at contact)"
    k = _first_run(np.abs(a - floor) > thr, n_p)
    if k is None:
        raise InputError(source, channel.code, f"never exceeds the impact threshold {thr / u.G0:.3g} g for "
                         f"{1e3 * persist_s:g} ms; give the time of impact (--t0)")
    if k == 0:
        return ImpactTime(float(t[0]), thr, floor, rule)
    y0, y1 = abs(a[k - 1] - floor), abs(a[k] - floor)
    s = (thr - y0) / (y1 - y0) if y1 != y0 else 1.0
    return ImpactTime(float(t[k - 1] + min(max(s, 0.0), 1.0) * dt), thr, floor, rule)


def pre_impact(ch, t0):
    """The record's values before t0 - 1 ms if they span at least 5 ms (a pre-impact segment to take a mean or
    noise from), else None."""
    pre = ch.time < t0 - 1e-3
    return ch.values[pre] if pre.sum() * ch.dt >= 0.005 else None


def has_pre_impact(ch, t0):
    """Whether the record has a pre-impact segment (`pre_impact`)."""
    return pre_impact(ch, t0) is not None


GRAVITY_BAND_G = 0.25


def static_gravity(ch, t0) -> bool:
    """Whether a vertical acceleration without a pre-impact segment carries gravity: an accelerometer reads
    specific force, -1 g in ISO Z at rest, and over a record the car body's vertical acceleration averages to its
    vertical velocity change over the record's length, a few hundredths of a g; so a mean after time zero within
    GRAVITY_BAND_G of -1 g is the static reading (a simulation's kinematic acceleration averages near 0)."""
    if ch.code[12:15] != "ACZ" or has_pre_impact(ch, t0):
        return False
    after = ch.values[ch.time >= t0]
    return after.size > 0 and abs(float(after.mean()) + u.G0) < GRAVITY_BAND_G * u.G0


def gravity_notes(data, t0):
    """One line naming the channels of a test (TestData) whose static -1 g `prepare` removes, or none."""
    codes = [code for code, ch in data.channels.items() if static_gravity(ch, t0)]
    if not codes:
        return []
    return [(f"{', '.join(codes)} of {data.source}: no pre-impact record, and the mean after time zero is the "
             f"static -1 g of an accelerometer at rest (within {GRAVITY_BAND_G:g} g): that -1 g is removed")]


LATE_START_S = 0.005
TRANSVERSE = ("DSY", "DSZ")


def late_start(ch, t0) -> float:
    """Seconds by which a record starts after time zero (0 for one that starts before it or within half a sample).

    Film is often analysed from the frame of contact, or the camera starts on the contact switch, while time zero
    comes from the accelerometers, a millisecond or two either way. A transverse displacement (Y, Z) of a car
    that ran on level track starts from rest: in LATE_START_S (5 ms) it moves by at most 1/2 a t^2 + v t, about
    0.6 mm at 5 g and 0.25 mm at 5 cm/s, under a photometric target's resolution, so `prepare` holds its first
    value back to time zero. A longitudinal displacement (crush: 75 mm in 5 ms at 35 mph), a velocity or an
    acceleration changes at once at contact and is refused."""
    late = float(ch.time[0]) - t0
    return late if late > 0.5 * ch.dt else 0.0


def late_start_notes(data, t0):
    """One line naming the channels of a test (TestData) that start after time zero and are held back to it."""
    held = [(code, s) for code, ch in data.channels.items()
            if code[12:15] in TRANSVERSE and 0.0 < (s := late_start(ch, t0)) <= LATE_START_S]
    if not held:
        return []
    return [f"{', '.join(f'{c} ({1e3 * s:.3g} ms)' for c, s in held)} of {data.source}: the record starts after "
            f"time zero; its first value is held back to time zero (a transverse displacement from rest moves by "
            f"under 1 mm in {1e3 * LATE_START_S:g} ms)"]


ORIGIN_SE = 4.0


def origin_offset(ch, t0) -> float:
    """The constant a transverse displacement (DSY, DSZ) reads before impact where that is its film's origin, not
    motion (0.0 otherwise): the target is at rest then (a car on level track), so the pre-impact mean (at least
    5 ms of it) is where the film's axes lie once it lies beyond ORIGIN_SE standard errors of the record's noise
    (std / sqrt(n)); a mean within that is the noise itself and the record is kept as read."""
    pre = pre_impact(ch, t0) if ch.code[12:15] in TRANSVERSE else None
    if pre is None or pre.size < 2:
        return 0.0
    mean = float(pre.mean())
    return mean if abs(mean) > ORIGIN_SE * float(pre.std(ddof=1)) / np.sqrt(pre.size) else 0.0


STRIKE_WINDOW_S = 0.1
REVERSED_DV = 1.0 * u.MPH


def strike_velocity_change(ch, t0) -> float | None:
    """Velocity change (m/s) a lead car's longitudinal acceleration (code 10VEHC??0000ACX) integrates to over
    STRIKE_WINDOW_S after time zero, its pre-impact mean removed (None for any other channel). The car whose front
    end strikes (a wall, or a standing train head on) is slowed: in the ISO sign convention (X forward) this is
    negative, several m/s at test speeds; white noise of 0.1 g at 10 kHz moves it by about 3 mm/s and a 0.05 g
    bias by 0.05 m/s."""
    if not (ch.code.startswith("10VEHC") and ch.code[8:15] == "0000ACX"):
        return None
    t, x, pre = ch.time, ch.values, pre_impact(ch, t0)
    if pre is not None:
        x = x - pre.mean()
    w = (t >= t0) & (t <= t0 + STRIKE_WINDOW_S)
    return float(np.sum(x[w]) * ch.dt) if w.any() else None


def reversed_x_notes(data, t0):
    """One line naming a lead car's longitudinal accelerations whose velocity change at the strike is positive
    (`strike_velocity_change` above REVERSED_DV): their sign looks reversed (a mounting, or an axis convention
    without the ISO/TS 13499 direction code 1-3 that says so). Said, not corrected: a test may be of another kind."""
    bad = [(code, dv) for code, ch in data.channels.items()
           if (dv := strike_velocity_change(ch, t0)) is not None and dv > REVERSED_DV]
    if not bad:
        return []
    return [f"{', '.join(f'{c} ({dv / u.MPH:+.3g} mph)' for c, dv in bad)} of {data.source}: velocity change over "
            f"{1e3 * STRIKE_WINDOW_S:g} ms after time zero is positive, while the car whose front end strikes is "
            f"slowed (ISO X forward: negative); the channel's sign looks reversed (mounting, or an axis convention "
            f"without the ISO/TS 13499 direction code 1-3); it is compared as recorded"]


def origin_notes(data, t0):
    """One line naming the transverse displacements of a test (TestData) whose film origin `prepare` removes."""
    origin = [(code, m) for code, ch in data.channels.items() if (m := origin_offset(ch, t0))]
    if not origin:
        return []
    return [f"{', '.join(f'{c} ({1e3 * m:+.3g} mm)' for c, m in origin)} of {data.source}: the record reads a "
            f"constant before impact, beyond its noise ({ORIGIN_SE:g} standard errors), where the target is at "
            f"rest: that film origin is removed"]


def record_notes(data, t0):
    """The lines naming what `prepare` does to a test's (TestData's) records beyond the field's zeroing (a static
    -1 g removed, a late film start held back, a film origin removed) and a lead car's longitudinal acceleration
    whose sign looks reversed."""
    return (gravity_notes(data, t0) + late_start_notes(data, t0) + reversed_x_notes(data, t0)
            + origin_notes(data, t0))


def prepare(ch, t0, remove_mean, lead_s, source):
    """(times, values) of a channel ready to filter: the pre-impact mean removed (if `remove_mean` and the record
    has a pre-impact segment; without one, a vertical acceleration's static -1 g, `static_gravity`; otherwise a
    transverse displacement's film origin, `origin_offset`), the first
    value held back to lead_s before time zero (for a transverse displacement that starts up to LATE_START_S
    after time zero as well, `late_start`; any other record starting after it is an InputError). Times as
    recorded."""
    t, x, dt = ch.time, ch.values, ch.dt
    late = late_start(ch, t0)
    if late and (ch.code[12:15] not in TRANSVERSE or late > LATE_START_S):
        raise InputError(source, ch.code, f"record starts at {t[0]:.6g} s, {1e3 * late:.3g} ms after time zero "
                         f"{t0:.6g} s: only a transverse displacement ({', '.join(TRANSVERSE)}) starting within "
                         f"{1e3 * LATE_START_S:g} ms of time zero is held back to it (late_start)")
    if remove_mean:
        pre = pre_impact(ch, t0)
        if pre is not None:
            x = x - pre.mean()
        elif static_gravity(ch, t0):
            x = x + u.G0
    else:
        x = x - origin_offset(ch, t0)
    n_ext = max(0, int(np.ceil((t[0] - (t0 - lead_s)) / dt)))
    if n_ext:
        x = np.concatenate([np.full(n_ext, x[0]), x])
        t = np.concatenate([t[0] - dt * np.arange(n_ext, 0, -1), t])
    return t, x


def filter_chain(side_letter, test_letter, target):
    """The CFC classes (Hz) to apply, in order, to a channel already at `side_letter` so that it ends where the
    test's channel (at `test_letter`) does after being brought to `target`: the test's own class first (for a
    side not yet at it), then the target if the test's class is above it. No class is applied twice."""
    c_test = CFC_OF_FILTER[test_letter]
    chain = ([c_test] if c_test else []) + ([target] if c_test is None or c_test > target else [])
    c_side = CFC_OF_FILTER[side_letter]
    if side_letter == test_letter:
        return chain[1:] if c_test else chain
    return [c for c in chain if c_side is None or c < c_side]


def apply_filters(x, dt, filters, source=None):
    """The CFC classes `filters` (Hz) applied in turn to samples x at interval dt. A record sampled too slowly
    for a class's digital design (SAE J211-1: the design frequency 2.0775 CFC below the Nyquist frequency; high-speed
    film at 500 frames/s for a CFC 180 displacement) is filtered on its band-limited interpolation at an integer
    multiple of its rate (`upsampling`) and read back at its own samples."""
    for c in filters:
        up = upsampling(dt, c)
        if up == 1:
            x = cfc_filter(x, dt, c, source=source)
        else:
            x = cfc_filter(resample_poly(x, up, 1, padtype="line"), dt / up, c, source=source)[::up]
    return x


def upsampling(dt, cfc):
    """1 if a record at interval dt admits CFC `cfc`'s digital design (processing.cfc), else the integer factor
    that puts the design frequency at a fortieth of the sample rate or below, where the digital filter's response
    is close to a record's at 10 kHz (tests/processing/test_low_rate_filtering.py compares the two)."""
    if J211_DESIGN_FACTOR * cfc * dt < 0.5:
        return 1
    return math.ceil(40.0 * J211_DESIGN_FACTOR * cfc * dt - 1e-9)


def detection_channel(ch, test_letter, lead_s):
    """The channel time zero is detected on: the side's own, or, for an unfiltered simulation channel against a
    filtered test channel, the simulation's after the test's filter (first value held before)."""
    c = CFC_OF_FILTER[test_letter]
    if c is None or ch.code[15] == test_letter:
        return ch
    n = int(np.ceil(lead_s / ch.dt))
    x = cfc_filter(np.concatenate([np.full(n, ch.values[0]), ch.values]), ch.dt, c)[n:]
    return Channel(ch.code[:15] + test_letter, ch.name, ch.unit, ch.t0, ch.dt, x)
