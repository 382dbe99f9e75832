"""Car body flexibility: the model's two-segment elastic car body (model.flexibility) at a fitted first axial mode
and mass split (thesis 5.3, 7.2: 4 in of elastic recovery in the test against 1 in in the rigid-body model; the
accelerometers ring). The mass split (the front segment's share of the body, front_fraction) sets how the mode's
motion divides between the segments and where their boundary lies (results.channels.segment_boundary_x), so an
accelerometer on the rear part of the body moves with the rear segment.

Null (None): the rigid body (scenario.flexibility.enabled false).
"""
from __future__ import annotations

from drake_railcrash.diagnose.effects.base import Effect, Parameter, wall_model


def _overrides(p, sc):
    if p["frequency_hz"] is None:
        return {"flexibility.enabled": False}
    return {"flexibility.enabled": True, "flexibility.frequency_hz": p["frequency_hz"],
            "flexibility.damping_ratio": p["damping_ratio"], "flexibility.front_fraction": p["front_fraction"]}


EFFECT = Effect(
    name="carbody_flexibility",
    description="car body as two elastic segments with an axial mode of given frequency, damping ratio and mass "
                "split",
    parameters=(Parameter("frequency_hz", 5.0, 40.0, None, log=True, doc="first axial mode"),
                Parameter("damping_ratio", 0.02, 0.5, None, log=True),
                Parameter("front_fraction", 0.1, 0.9, None, doc="front segment's share of the body mass",
                          default=0.3)),
    overrides=_overrides,
    changes="flexibility.enabled, flexibility.frequency_hz, flexibility.damping_ratio, flexibility.front_fraction",
    thesis="5.3, 7.2: elastic car body",
    grid=((0.1, 0.3, 0.5, 0.7, 0.9), (0.25, 0.65), (0.25, 0.5, 0.75)),
    shared=lambda p, sc: {"mode_frequency_hz": p["frequency_hz"], "damping_ratio": p["damping_ratio"]},
    applies=wall_model,
)
