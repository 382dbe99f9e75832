"""Contact between the ends of coupled cars (anticlimber / buffer contact; thesis 6.3.2).

"Saw-tooth buckling is a term used to describe cars that translate laterally with respect to one another, until the
ends of the cars come into contact" (Section 6.3.2). The coupler alone (model/forces/coupler.py, a rigid pin on draft gears)
lets the pivots' lateral offset grow as far as the pin's rotation allows; the car ends, 0.1 ft apart in this model's
geometry (coupler pivots 39 ft from the body CG, body ends 41.95 ft, a 6 ft pin), have nothing between them. This
system adds it: points across each end face (5 across its width, at the underframe and the roof line; the corners
alone miss two yawed faces crossing within their width) of either car against the other car's end plane, each an ADAMS IMPACT law on the corner's penetration through that
plane (the wall's law: k (pen)^e minus the STEP-ramped damping on the closing rate, never pulling), acting along the
other car's axis, optionally with a regularised Coulomb friction mu F_n on the sliding velocity in the plane. A
corner counts only while it is within the other face's extent (|y| <= half_width, between underframe and roof).
Once the ends bear on each other the compressive load between the cars goes through the ends, the pivots can close
no further, and the pin can rotate no further: the lateral offset stops growing where the ends meet.

The reaction on the other car acts at the same point (its face origin plus the moment of the force about it), so
the pair of forces is an exact action-reaction at the contact.
"""
from __future__ import annotations

import math

import numpy as np

from drake_railcrash.model.forces.adams import impact
from drake_railcrash.model.forces.base import ForceLaw, element_columns
from drake_railcrash.model.kinematics import PointSet

SLIP = 0.01                   # m/s, the friction's regularisation


class EndContacts(ForceLaw):
    """End-to-end contact of every coupled joint.

    Diagnostics per joint 'joint<j>.': force_N (total normal contact force), gap_m (smallest gap between the faces
    over the contact points facing the other face; negative: penetration; while every joint's faces are far apart,
    a lower bound of it). joints: list of (lead car's rear face frame, trailing car's front face frame); corners:
    list of (y, z) offsets (m) of the contact points from the face frame; p: config.parameters.EndContactParams;
    z_lo, z_hi: the face's extent from the frame in z (m); recess (m): each contact face sits this far inside its
    car from the face frame (the lead car's rear face forward, the trailing car's front face back), widening the
    coupled gap by 2 recess.
    """

    def __init__(self, plant, joints, corners, p, z_lo, z_hi, recess=0.0):
        self.n = len(joints)
        super().__init__(plant, element_columns([f"joint{j + 1}" for j in range(self.n)], ("force_N", "gap_m")))
        self.nc = len(corners)
        frames, offsets = [], []
        for rear, front in joints:
            for face, dx in ((rear, recess), (front, -recess)):
                frames += [face] * (self.nc + 1)
                offsets += [(dx, y, z) for y, z in corners] + [(dx, 0.0, 0.0)]
        self.pts = PointSet(plant, frames, offsets)
        # the face origins alone, for a cheap bound: a point (0, y, z) of one face lies at s_o + y (y_A . n_B) +
        # z (z_A . n_B) from the other's plane, so while s_o > hw |y_A . n_B| + hz |z_A . n_B| for both faces no point
        # can touch and the full set is not evaluated
        self.origins = PointSet(plant, [f for j in joints for f in j],
                                [(d, 0.0, 0.0) for _ in joints for d in (recess, -recess)])
        self.hz = max(abs(z) for _, z in corners)
        self._p = (p.stiffness, p.exponent, p.damping, p.penetration, p.friction, p.half_width + 1e-3, z_lo, z_hi,
                   SLIP)

    def values(self, x, context=None):
        """(tau, [force, gap per joint]) as lists for the state x (a list of floats)."""
        k, e, c, d, mu, hw, z_lo, z_hi, slip = self._p
        Po, _, Ro = self.origins.kinematics(x)
        far, rows = True, []
        for j in range(self.n):
            bound = math.inf
            for a, b, sgn in ((2 * j, 2 * j + 1, 1.0), (2 * j + 1, 2 * j, -1.0)):
                ra, rb = Ro[a], Ro[b]
                nx, ny, nz = sgn * rb[0], sgn * rb[3], sgn * rb[6]
                s_o = (Po[a][0] - Po[b][0]) * nx + (Po[a][1] - Po[b][1]) * ny + (Po[a][2] - Po[b][2]) * nz
                reach = hw * abs(ra[1] * nx + ra[4] * ny + ra[7] * nz) + self.hz * abs(ra[2] * nx + ra[5] * ny +
                                                                                  ra[8] * nz)
                bound = min(bound, s_o - reach)
            rows += (0.0, bound)
            far = far and bound > 0.0
        if far:
            return [0.0] * self.nv, rows
        P, V, R = self.pts.kinematics(x)
        nc = self.nc
        block = 2 * (nc + 1)
        F = [(0.0, 0.0, 0.0)] * len(P)
        extra = []                  # (point index of the face origin, moment arm, force) for the reactions
        rows = []
        for j in range(self.n):
            b = j * block
            total, gap_min = 0.0, math.inf
            # the rear face of the lead car (normal -x of that car) and the front face of the trailing car (+x)
            faces = ((b, b + nc, -1.0), (b + nc + 1, b + 2 * nc + 1, 1.0))
            for own, other in ((0, 1), (1, 0)):
                c0, _, _ = faces[own]
                _, o, sgn = faces[other]
                ox, oy, oz = P[o]
                r = R[o]
                nx, ny, nz = sgn * r[0], sgn * r[3], sgn * r[6]        # outward normal of the other face
                yx, yy, yz = r[1], r[4], r[7]
                zx, zy, zz = r[2], r[5], r[8]
                vox, voy, voz = V[o]
                for i in range(c0, c0 + nc):
                    px, py, pz = P[i]
                    dx, dy, dz = px - ox, py - oy, pz - oz
                    s = dx * nx + dy * ny + dz * nz                       # > 0: outside the other face
                    ly = dx * yx + dy * yy + dz * yz
                    lz = dx * zx + dy * zy + dz * zz
                    if abs(ly) > hw or lz < z_lo or lz > z_hi:
                        continue
                    gap_min = min(gap_min, s)
                    if s >= 0.0:
                        continue
                    vx, vy, vz = V[i][0] - vox, V[i][1] - voy, V[i][2] - voz
                    rate = vx * nx + vy * ny + vz * nz
                    fn = impact(s, rate, 0.0, k, e, c, d)
                    if fn <= 0.0:
                        continue
                    fx, fy, fz = fn * nx, fn * ny, fn * nz
                    if mu:
                        tx, ty, tz = vx - rate * nx, vy - rate * ny, vz - rate * nz
                        g = mu * fn / max(math.sqrt(tx * tx + ty * ty + tz * tz), slip)
                        fx, fy, fz = fx - g * tx, fy - g * ty, fz - g * tz
                    a = F[i]
                    F[i] = (a[0] + fx, a[1] + fy, a[2] + fz)
                    extra.append((o, (dx, dy, dz), (-fx, -fy, -fz)))
                    total += fn
            rows += (total, gap_min)
        tau = self.pts.forces(F)
        self.pts.add_offset_forces(tau, extra)
        return tau, rows

    def compute(self, x):
        """(tau (nv,), force (n,), gap (n,)) for the state x."""
        tau, rows = self.values(np.asarray(x, float).tolist())
        r = np.array(rows).reshape(self.n, 2)
        return np.array(tau), r[:, 0], r[:, 1]
