"""Data quality of a measured channel: a sensor that saturated or a signal that was lost during the test.

A working transducer's record carries its amplifier's (or the film tracker's) noise from start to end, so
consecutive samples differ. When an accelerometer's range is exceeded the record sits at the range's limit
(SAE J211-1 asks that the full scale be chosen above the expected peak because of this); when its cable is cut or
a film target is lost, the record holds a value. Either way a run of identical samples appears where the noise
was. A channel is judged only where its own pre-impact record shows that noise: a pre-impact segment
(preprocess.pre_impact) whose consecutive samples are equal at most `MAX_EQUAL_FRACTION` of the time. A record
without one (it starts at contact, or it is noise-free, as a simulation is) is not judged: a constant stretch
there may be the quantity itself.

A defect is a run of at least `MIN_RUN_SAMPLES` identical samples, and at least `MIN_RUN_S`, after time zero;
with at most 20% of consecutive samples equal by chance, such a run has a chance below 1e-13 per sample in a
working channel. At the record's largest or smallest value, and left again before the record ends, it is
`saturated`; otherwise (held at any value, or to the record's end) `lost`. The values of the run are not the
quantity measured.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_railcrash.processing.preprocess import pre_impact

MAX_EQUAL_FRACTION = 0.2
MIN_RUN_SAMPLES = 20
MIN_RUN_S = 1e-3


@dataclass(frozen=True)
class Defect:
    """A stretch of a channel's record that is not the quantity: `kind` 'saturated' (at the record's extreme,
    `value`) or 'lost' (held at `value`), from t_start to t_end (s, the record's own time)."""
    code: str
    kind: str
    t_start: float
    t_end: float
    value: float

    def words(self):
        what = ("at the record's extreme (the transducer's range exceeded?)" if self.kind == "saturated"
                else "held at one value (the signal lost?)")
        return (f"{self.code}: {1e3 * (self.t_end - self.t_start):.3g} ms of identical samples from "
                f"{self.t_start:.6g} s, {what}")


def flat_runs(x, min_len):
    """[(i0, i1)]: the runs of identical consecutive values of x at least min_len samples long (i1 exclusive)."""
    x = np.asarray(x)
    if x.size < min_len:
        return []
    change = np.flatnonzero(np.diff(x) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [x.size]])
    keep = ends - starts >= min_len
    return list(zip(starts[keep].tolist(), ends[keep].tolist()))


def shows_noise(ch, t0):
    """Whether the channel's pre-impact record carries noise: it exists (preprocess.pre_impact), is not constant
    and at most MAX_EQUAL_FRACTION of its consecutive samples are equal."""
    pre = pre_impact(ch, t0)
    if pre is None or pre.size < 2:
        return False
    return float(np.mean(np.diff(pre) == 0)) <= MAX_EQUAL_FRACTION


def defects(ch, t0):
    """The channel's defects after time zero t0 (s, the record's time), [] when the record is not judged
    (shows_noise) or has none."""
    if not shows_noise(ch, t0):
        return []
    n_min = max(MIN_RUN_SAMPLES, int(np.ceil(MIN_RUN_S / ch.dt)))
    after = ch.time >= t0
    k0 = int(np.argmax(after)) if after.any() else ch.values.size
    v = ch.values[k0:]
    hi, lo = (float(v.max()), float(v.min())) if v.size else (0.0, 0.0)
    out = []
    for i0, i1 in flat_runs(v, n_min):
        val = float(v[i0])
        kind = "saturated" if val in (hi, lo) and hi != lo and i1 < v.size else "lost"
        out.append(Defect(ch.code, kind, float(ch.time[k0 + i0]), float(ch.time[k0 + i1 - 1]), val))
    return out


def tail_of(found, ch):
    """Of a channel's defects `found` (`defects`), the one after which its record never recovers (`lost` to its
    last sample), or None."""
    return next((d for d in found if d.kind == "lost" and d.t_end >= ch.time[-1]), None)


def lost_tail(ch, t0):
    """The defect after which the channel's record never recovers, or None (`tail_of`)."""
    return tail_of(defects(ch, t0), ch)
