"""Override metrics of a collision run, and the 49 CFR 238.707 checks (issue 16; docs/collisions.md "Override").

For every interface: the relative elevation of the two underframes (end A's underframe front centre above end B's,
world z, at each sample; its change from t = 0 is what 238.707(a)(2)(i) limits), the climb angle (each end's
nose-up tilt: the angle its vehicle's axis makes with the track, rising toward that end; the relative climb is
their sum, the angle between the two underframes), and whether one underframe has overridden the other (its
centre line has moved past the other's by the sum of their half-depths: one rides on the other's deck). For every
wheelset: the rise of its wheels above the rail (the wheel's contact point above its height at rest; the larger
of its two wheels), which 238.707(a)(2)(ii) limits for the first vehicle of the moving consist.

238.707 as the regulation states it (law.lawstack.com/cfr/49/238.707): (a) colliding equipment, in 238.705(a)'s
scenario, nominal heights and the lead vehicle perturbed laterally and vertically by +/-3 in at the colliding
interface: the relative elevation of the colliding underframes changes by at most 4 in, and no wheel tread of the
first vehicle rises more than 4 in above the rail; (b) connected equipment, one vehicle perturbed by +/-2 in at the
first vehicle-to-vehicle interface of the moving consist: (b)(2)'s criteria were not in the stored text, and are
taken here to mirror (a)(2) (the same 4 in limit on the relative elevation at that interface), marked assumed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_railcrash import units as u


@dataclass
class InterfaceOverride:
    name: str
    kind: str
    elevation: np.ndarray        # (n,) m: end A's underframe above end B's (world z)
    climb_a: np.ndarray          # (n,) rad: end A's nose-up tilt
    climb_b: np.ndarray          # (n,) rad
    depth: float                 # m: r_A + r_B, the elevation change at which one underframe has passed the other

    @property
    def elevation_change(self):
        return self.elevation - self.elevation[0]

    @property
    def max_elevation_change(self):
        return float(np.max(np.abs(self.elevation_change)))

    @property
    def overridden(self):
        return self.depth > 0.0 and self.max_elevation_change >= self.depth

    @property
    def climber(self):
        """'A' if end A's underframe rose over B's, 'B' if B's rose over A's, None without override."""
        if not self.overridden:
            return None
        d = self.elevation_change
        return "A" if d[np.argmax(np.abs(d))] > 0 else "B"

    def summary(self):
        d = self.elevation_change
        k = int(np.argmax(np.abs(d)))
        rel = self.climb_a + self.climb_b
        return {"underframe_elevation_change_in": float(d[k] / u.IN),
                "max_underframe_elevation_change_in": self.max_elevation_change / u.IN,
                "final_underframe_elevation_change_in": float(d[-1] / u.IN),
                "climb_angle_a_deg": float(np.degrees(self.climb_a.max())),
                "climb_angle_b_deg": float(np.degrees(self.climb_b.max())),
                "relative_climb_angle_deg": float(np.degrees(np.max(np.abs(rel)))),
                "override": bool(self.overridden), "climber": self.climber,
                "override_depth_in": self.depth / u.IN}


@dataclass
class WheelsetRise:
    name: str                    # "A1_truck_front_lead"
    vehicle: str
    rise: np.ndarray             # (n,) m, the larger of the two wheels' rise above the rail

    @property
    def max_rise(self):
        return float(self.rise.max())


def check_238_707(colliding, connected, wheelsets_first, limit, wheel_limit):
    """The 238.707 checks from the colliding interface's and the first vehicle-to-vehicle interface's
    InterfaceOverride (connected may be None) and the first vehicle's WheelsetRise list; limits in m. Margins are
    limit - value (negative: failed)."""
    out = {}
    e = colliding.max_elevation_change
    out["underframe_elevation_change_in"] = e / u.IN
    out["underframe_elevation_limit_in"] = limit / u.IN
    out["underframe_elevation_margin_in"] = (limit - e) / u.IN
    out["underframe_elevation_pass"] = bool(e <= limit)
    w = max((s.max_rise for s in wheelsets_first), default=0.0)
    worst = max(wheelsets_first, key=lambda s: s.max_rise).name if wheelsets_first else None
    out["wheel_rise_in"] = w / u.IN
    out["wheel_rise_wheelset"] = worst
    out["wheel_rise_limit_in"] = wheel_limit / u.IN
    out["wheel_rise_margin_in"] = (wheel_limit - w) / u.IN
    out["wheel_rise_pass"] = bool(w <= wheel_limit)
    if connected is not None:
        c = connected.max_elevation_change
        out["connected_interface"] = connected.name
        out["connected_elevation_change_in"] = c / u.IN
        out["connected_elevation_margin_in"] = (limit - c) / u.IN
        out["connected_elevation_pass"] = bool(c <= limit)
        out["connected_criteria"] = "assumed to mirror 238.707(a)(2) (the (b)(2) text was not available)"
    out["pass"] = bool(out["underframe_elevation_pass"] and out["wheel_rise_pass"] and
                       out.get("connected_elevation_pass", True))
    return out


def sawtooth(lateral_offsets, threshold):
    """Saw-tooth buckling of a consist's coupled joints. Thesis 6.3.2: "Saw-tooth buckling is a term used to describe
    cars that translate laterally with respect to one another, until the ends of the cars come into contact."
    lateral_offsets: (n_joints, n) lateral offsets (m) between the coupled ends of consecutive joints from the
    colliding end back. A joint has buckled when its offset's magnitude passes `threshold`; the saw-tooth run is the
    number of consecutive buckled joints from the colliding end (the 2002 test: "the first three coupled
    connections"). The pattern says how the run's joints stepped at their largest: "same side" (every joint's ends
    stepped the same way, the cars yawed alike: a saw's teeth), "alternating" (a zig-zag) or "mixed"; "" for a run
    of fewer than two. Returns {buckled joints (1-based), sawtooth_run, pattern, peak_offsets_in}."""
    peaks, buckled = [], []
    for j, off in enumerate(lateral_offsets):
        k = int(np.argmax(np.abs(off)))
        peaks.append(float(off[k]))
        if abs(off[k]) >= threshold:
            buckled.append(j + 1)
    run = 0
    while run < len(peaks) and abs(peaks[run]) >= threshold:
        run += 1
    signs = np.sign(peaks[:run])
    pattern = ""
    if run >= 2:
        steps = signs[1:] * signs[:-1]
        pattern = "same side" if np.all(steps > 0) else "alternating" if np.all(steps < 0) else "mixed"
    return {"buckled_joints": buckled, "sawtooth_run": run, "pattern": pattern,
            "peak_offsets_in": [p / u.IN for p in peaks]}
