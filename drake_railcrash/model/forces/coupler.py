"""Coupler between consecutive cars (thesis 3.2.4, 6.3.2, 7.2).

A rigid pin joined to each car by a spherical joint at its pivot (the draft gear pocket); each pivot travels
longitudinally in its car through a draft gear. Both gears are massless and identical, in series, so each takes half
the closure delta = L0 - |P2 - P1| of the pivot-to-pivot distance. A rigid pin with spherical ends is a two-force
member: its force acts along the line P1 -> P2, so a lateral or vertical offset between the car ends turns a
compressive coupler force into a lateral or vertical force on both cars, the mechanism of saw-tooth buckling.

Draft gear law per gear, travel u (compression +): zero inside the free slack |u| <= slack; beyond it a stiffness
k (compression) or k_t (draft, pulling) on the travel past the slack, a solid stiffness past the gear travel, and a
damping c on the travel rate, applied only while engaged (the force is zero inside the slack). In compression a
force-deflection curve (`DraftGearCurve`, travel past the slack -> force) may replace k and the gear travel; past its
last point the solid stiffness continues it.

Coupler carriers (optional, `carrier_capacity` > 0; 49 CFR 238.207): a pin free to swing vertically is unstable in
compression, so any vertical offset between coupled ends grows (a vertical saw tooth). Real couplers ride on carriers
that hold the shank vertically; here a vertical shear between the two pivots, measured in the lead car's z from its
value at rest, s, is resisted by f = k_c s up to the carriers' capacity (constant beyond it, no permanent set kept),
applied to both cars, equal and opposite, at the pin's middle (the coupled heads). Laterally the pin stays free
(curving, the thesis's saw-tooth mechanism).
"""
from __future__ import annotations

import math

import numpy as np

from drake_railcrash.model.forces.base import ForceLaw, element_columns
from drake_railcrash.model.kinematics import PointSet


def draft_gear(u, udot, slack, k, travel, k_solid, c, k_t, curve=None):
    """Force (N, compression +) of one draft gear at travel u (m) and rate udot (m/s), floats; `curve` (a
    DraftGearCurve or None) replaces k and travel in compression."""
    e = abs(u) - slack
    if not e > 0.0:
        return 0.0
    if u > 0.0:
        spring = curve(e) if curve is not None else k * min(e, travel) + k_solid * max(e - travel, 0.0)
        return max(spring + c * udot, 0.0)
    return min(-k_t * e + c * udot, 0.0)


_draft_gear_array = np.vectorize(draft_gear, otypes=[float], excluded={"curve", 8})


def draft_gear_force(u, udot, slack, k, travel, k_solid, c, k_t, curve=None):
    """`draft_gear` on arrays; arguments broadcast."""
    return _draft_gear_array(u, udot, slack, k, travel, k_solid, c, k_t, curve=curve)


class Couplers(ForceLaw):
    """All couplers of a consist.

    Diagnostics per joint 'joint<j>.': force_N (compression +), travel_m (per gear), lateral_offset_m (lead car's
    pivot minus trailing car's, world y), vertical_offset_m, lateral_force_N (on the lead car), carrier_force_N (the
    carriers' vertical force on the lead car, along its z; 0 without carriers).
    rest_state: the plant state at which the carriers carry nothing (None: the default context's).
    joints: list of (lead car's rear pivot frame, trailing car's front pivot frame); p:
    config.parameters.CouplerParams; offsets: (2 n, 3) m, the pivots' offsets in their frames (the lead pivots
    first; None: at the frames' origins).
    """

    def __init__(self, plant, joints, p, offsets=None, rest_state=None):
        self.n = len(joints)
        super().__init__(plant, element_columns([f"joint{j + 1}" for j in range(self.n)],
                                                ("force_N", "travel_m", "lateral_offset_m", "vertical_offset_m",
                                                 "lateral_force_N", "carrier_force_N")))
        self.pts = PointSet(plant, [j[0] for j in joints] + [j[1] for j in joints], offsets)
        self._p = (p.pin_length, p.slack, p.stiffness, p.travel, p.solid_stiffness, p.damping, p.tension_stiffness,
                   p.curve)
        self._carrier = (p.carrier_stiffness, p.carrier_capacity)
        self._s0 = [0.0] * self.n
        if p.carrier_capacity > 0.0:
            x = plant.GetPositionsAndVelocities(plant.CreateDefaultContext()) if rest_state is None else rest_state
            self._s0 = self._shear(np.asarray(x, float).tolist())

    def _shear(self, x):
        """Each joint's vertical shear: trailing pivot minus lead pivot along the lead car's z (m)."""
        n = self.n
        P, _, R = self.pts.kinematics(x)
        return [(b[0] - a[0]) * r[2] + (b[1] - a[1]) * r[5] + (b[2] - a[2]) * r[8]
                for a, b, r in zip(P[:n], P[n:], R[:n])]

    def values(self, x, context=None):
        """(tau, [f, u, dy, dz, fy, carrier force per joint]) as lists for the state x (a list of floats)."""
        L0, slack, k, travel, k_solid, c, k_t, curve = self._p
        k_c, cap = self._carrier
        n = self.n
        P, V, R = self.pts.kinematics(x)
        F, rows, extra = [], [], []
        for j, ((ax, ay, az), (bx, by, bz), (uax, uay, uaz), (ubx, uby, ubz), r) in \
                enumerate(zip(P[:n], P[n:], V[:n], V[n:], R[:n])):
            dx, dy, dz = bx - ax, by - ay, bz - az
            L = math.sqrt(dx * dx + dy * dy + dz * dz)
            ex, ey, ez = dx / L, dy / L, dz / L
            u = 0.5 * (L0 - L)
            udot = -0.5 * ((ubx - uax) * ex + (uby - uay) * ey + (ubz - uaz) * ez)
            f = draft_gear(u, udot, slack, k, travel, k_solid, c, k_t, curve)
            F.append((-f * ex, -f * ey, -f * ez))
            fc = 0.0
            if cap > 0.0:
                fc = k_c * (dx * r[2] + dy * r[5] + dz * r[8] - self._s0[j])
                fc = cap if fc > cap else -cap if fc < -cap else fc
                g = (fc * r[2], fc * r[5], fc * r[8])
                half = (0.5 * dx, 0.5 * dy, 0.5 * dz)
                extra += [(j, half, g), (n + j, (-half[0], -half[1], -half[2]), (-g[0], -g[1], -g[2]))]
            rows += (f, u, -dy, -dz, -f * ey, fc)
        F += [(-fx, -fy, -fz) for fx, fy, fz in F]
        tau = self.pts.forces(F)
        if extra:
            self.pts.add_offset_forces(tau, extra)
        return tau, rows

    def compute(self, x):
        """(tau (nv,), f, u, dy, dz, fy (per joint)) for the state x."""
        tau, rows = self.values(np.asarray(x, float).tolist())
        r = np.array(rows).reshape(self.n, 6)
        return (np.array(tau),) + tuple(r.T[:5])
