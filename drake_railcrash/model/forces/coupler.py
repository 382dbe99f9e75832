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

Push-back couplers (optional, `pushback` per joint; a CEM end's coupler at a coupled joint, config `coupled_pushback`):
each pivot sits on a rigid-plastic slider in its end, as the colliding coupler head does (model/forces/end_interface.py):
rigid below the end's push-back force F_pb, pushed back into its end at F_pb (the weaker end first), solid past its
stroke, or sheared off (the joint then carries nothing). The pushed-back travel is a discrete state, never
returning; the pivots move back along their cars' axes by it, so the coupled ends close and meet (the coupled
interface's contact then carries the load). The pin's compressive force is held at F_pb while it pushes back: a
push-back coupler exists to cap the coupler's buff load and bring the end frames together.
"""
from __future__ import annotations

import math

import numpy as np

from drake_railcrash.model.forces.base import ForceLaw, SteppedForceLaw, element_columns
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


PUSHBACK_STATE = ("pushback_a_m", "pushback_b_m", "sheared")


def _gear_travel_at(force, k, travel, k_solid, curve=None):
    """Travel past the slack (m) at which one draft gear's spring carries `force` (N), the inverse of
    `draft_gear`'s spring without its damping."""
    if curve is None:
        return force / k if force <= k * travel else travel + (force - k * travel) / k_solid
    lo, hi = 0.0, 1.0
    while curve(hi) < force and hi < 100.0:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if curve(mid) < force else (lo, mid)
    return 0.5 * (lo + hi)


_draft_gear_array = np.vectorize(draft_gear, otypes=[float], excluded={"curve", 8})


def draft_gear_force(u, udot, slack, k, travel, k_solid, c, k_t, curve=None):
    """`draft_gear` on arrays; arguments broadcast."""
    return _draft_gear_array(u, udot, slack, k, travel, k_solid, c, k_t, curve=curve)


class Couplers(SteppedForceLaw):
    """All couplers of a consist.

    Diagnostics per joint 'joint<j>.': force_N (compression +), travel_m (per gear), lateral_offset_m (lead car's
    pivot minus trailing car's, world y), vertical_offset_m, lateral_force_N (on the lead car), carrier_force_N (the
    carriers' vertical force on the lead car, along its z; 0 without carriers); with push-back also pushback_a_m,
    pushback_b_m (the lead and trailing pivots' push-back travel) and sheared (0/1), as they will be stored.
    rest_state: the plant state at which the carriers carry nothing (None: the default context's).
    joints: list of (lead car's rear pivot frame, trailing car's front pivot frame); p:
    config.parameters.CouplerParams; offsets: (2 n, 3) m, the pivots' offsets in their frames (the lead pivots
    first; None: at the frames' origins); pushback: per joint ((F_pb, stroke, shears) of the lead pivot, the same of
    the trailing pivot), N and m, F_pb = 0 for a pivot that does not push back (None: no push-back at all); period:
    the plant step (0: every step), for the push-back state's update.
    """

    def __init__(self, plant, joints, p, offsets=None, rest_state=None, pushback=None, period=0.0):
        self.n = len(joints)
        self._pb = [tuple(tuple(float(v) for v in side) for side in j) for j in pushback] if pushback else None
        self._stepped = bool(self._pb) and any(side[0] > 0.0 for j in self._pb for side in j)
        quantities = ("force_N", "travel_m", "lateral_offset_m", "vertical_offset_m", "lateral_force_N",
                      "carrier_force_N") + (PUSHBACK_STATE if self._stepped else ())
        super().__init__(plant, element_columns([f"joint{j + 1}" for j in range(self.n)], quantities))
        self.pts = PointSet(plant, [j[0] for j in joints] + [j[1] for j in joints], offsets)
        self._p = (p.pin_length, p.slack, p.stiffness, p.travel, p.solid_stiffness, p.damping, p.tension_stiffness,
                   p.curve)
        self._carrier = (p.carrier_stiffness, p.carrier_capacity)
        self._s0 = [0.0] * self.n
        if p.carrier_capacity > 0.0:
            x = plant.GetPositionsAndVelocities(plant.CreateDefaultContext()) if rest_state is None else rest_state
            self._s0 = self._shear(np.asarray(x, float).tolist())
        if self._stepped:
            self.DeclareDiscreteState(len(PUSHBACK_STATE) * self.n)
            if period > 0:
                self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
            else:
                self.DeclarePerStepDiscreteUpdateEvent(self._update)

    def num_discrete_states(self):
        return len(PUSHBACK_STATE) * self.n if self._stepped else 0

    def next_state(self, out):
        diag = out[self.nv:]
        k, w = len(PUSHBACK_STATE), 6 + len(PUSHBACK_STATE)
        return [v for j in range(self.n) for v in diag[j * w + 6:j * w + 6 + k]]

    def values(self, x, context=None):
        """(tau, [f, u, dy, dz, fy, carrier force (, push-back a, b, sheared)] per joint) for the state x."""
        if not self._stepped:
            return self.evaluate(x, None)
        return super().values(x, context)

    def _calc(self, context, output):
        if self._stepped:
            return super()._calc(context, output)
        return ForceLaw._calc(self, context, output)

    def _shear(self, x):
        """Each joint's vertical shear: trailing pivot minus lead pivot along the lead car's z (m)."""
        n = self.n
        P, _, R = self.pts.kinematics(x)
        return [(b[0] - a[0]) * r[2] + (b[1] - a[1]) * r[5] + (b[2] - a[2]) * r[8]
                for a, b, r in zip(P[:n], P[n:], R[:n])]

    def evaluate(self, x, stored):
        """(tau, diagnostics) as lists for the state x (a list of floats) and the stored push-back state (None:
        no push-back)."""
        L0, slack, k, travel, k_solid, c, k_t, curve = self._p
        k_c, cap = self._carrier
        n = self.n
        P, V, R = self.pts.kinematics(x)
        F, rows, extra = [], [], []
        for j, ((ax, ay, az), (bx, by, bz), (uax, uay, uaz), (ubx, uby, ubz), r) in \
                enumerate(zip(P[:n], P[n:], V[:n], V[n:], R[:n])):
            if stored is not None:
                pa, pb_, sheared = stored[3 * j:3 * j + 3]
                rb = R[n + j]
                ea, eb = (r[0], r[3], r[6]), (-rb[0], -rb[3], -rb[6])
                ax, ay, az = ax + pa * ea[0], ay + pa * ea[1], az + pa * ea[2]
                bx, by, bz = bx + pb_ * eb[0], by + pb_ * eb[1], bz + pb_ * eb[2]
            dx, dy, dz = bx - ax, by - ay, bz - az
            L = math.sqrt(dx * dx + dy * dy + dz * dz)
            ex, ey, ez = dx / L, dy / L, dz / L
            u = 0.5 * (L0 - L)
            udot = -0.5 * ((ubx - uax) * ex + (uby - uay) * ey + (ubz - uaz) * ez)
            f = draft_gear(u, udot, slack, k, travel, k_solid, c, k_t, curve)
            if stored is not None:
                if sheared:
                    f = 0.0
                elif f > 0.0:
                    push = [pa, pb_]
                    f, sheared = self._push_back(j, f, u, push, (slack, k, travel, k_solid, curve))
                    shift = (push[0] - pa, push[1] - pb_)
                    if shift[0] or shift[1]:
                        ax, ay, az = ax + shift[0] * ea[0], ay + shift[0] * ea[1], az + shift[0] * ea[2]
                        bx, by, bz = bx + shift[1] * eb[0], by + shift[1] * eb[1], bz + shift[1] * eb[2]
                        dx, dy, dz = bx - ax, by - ay, bz - az
                        L = math.sqrt(dx * dx + dy * dy + dz * dz)
                        ex, ey, ez = dx / L, dy / L, dz / L
                        u = 0.5 * (L0 - L)
                    pa, pb_ = push
                self.pts.shift_arm(j, (ax - P[j][0], ay - P[j][1], az - P[j][2]))
                self.pts.shift_arm(n + j, (bx - P[n + j][0], by - P[n + j][1], bz - P[n + j][2]))
            F.append((-f * ex, -f * ey, -f * ez))
            fc = 0.0
            if cap > 0.0:
                fc = k_c * (dx * r[2] + dy * r[5] + dz * r[8] - self._s0[j])
                fc = cap if fc > cap else -cap if fc < -cap else fc
                g = (fc * r[2], fc * r[5], fc * r[8])
                half = (0.5 * dx, 0.5 * dy, 0.5 * dz)
                extra += [(j, half, g), (n + j, (-half[0], -half[1], -half[2]), (-g[0], -g[1], -g[2]))]
            rows += (f, u, -dy, -dz, -f * ey, fc)
            if stored is not None:
                rows += (pa, pb_, float(sheared))
        F += [(-fx, -fy, -fz) for fx, fy, fz in F]
        tau = self.pts.forces(F)
        if extra:
            self.pts.add_offset_forces(tau, extra)
        return tau, rows

    def _push_back(self, j, f, u, push, gear):
        """Return mapping of joint j's push-back sliders for the gears' trial force f (N) at travel u (m): the
        weaker live slider whose force f exceeds takes the closure past its force's travel (the gears' spring then
        carries the push-back force; while their damping alone lifts f above it, the slider holds f at it). Updates
        `push` (m, lead and trailing pivot) in place; returns (force, sheared)."""
        slack, k, travel, k_solid, curve = gear
        sides = sorted((s for s in (0, 1) if self._pb[j][s][0] > 0.0 and push[s] < self._pb[j][s][1]),
                       key=lambda s: self._pb[j][s][0])
        for s in sides:
            fy, stroke, shears = self._pb[j][s]
            if f <= fy:
                break
            e = _gear_travel_at(fy, k, travel, k_solid, curve)
            du = 2.0 * (u - slack - e)
            if du <= 0.0:
                return fy, 0.0
            if push[s] + du < stroke:
                push[s] += du
                return fy, 0.0
            du_left = stroke - push[s]
            push[s] = stroke
            if shears:
                return 0.0, 1.0
            u -= 0.5 * du_left
            f = draft_gear(u, 0.0, slack, k, travel, k_solid, 0.0, 0.0, curve)
        return f, 0.0

    def compute(self, x):
        """(tau (nv,), f, u, dy, dz, fy (per joint)) for the state x."""
        tau, rows = self.values(np.asarray(x, float).tolist())
        r = np.array(rows).reshape(self.n, -1)
        return (np.array(tau),) + tuple(r.T[:5])
