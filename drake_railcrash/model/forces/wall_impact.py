"""Wall impact: the ADAMS IMPACT sphere-to-sphere contact law (thesis 3.2.1, Appendix F F_impact).

For centre distance x and its rate xdot, with x1 = R_wall + R_sphere:
    F = k (x1 - x)^e - STEP(x, x1 - d, c_max, x1, 0) xdot   for x < x1, else 0, and never pulling,
where STEP is ADAMS's cubic step: the damping grows from zero at first contact to c_max at penetration d. The force
acts along the line of centres. A car may carry several spheres (the coupler sphere on the end plate; a front-face
sphere on the end plate, near the middle of the end face), each against its own wall sphere.

Wall friction (coefficient mu, off in the thesis model, 4.2): Coulomb friction that sticks. While a sphere touches
the wall, its centre is held to an anchor in the wall plane (world y, z) by a stiff damped bond, F_t = -K s - C s'
for the displacement s from the anchor, capped at mu F_n; past the cap the anchor slides so that the bond carries
mu F_n (a return mapping, like the push-back travel below). The bond is a penalty stand-in for the rigid stick:
K = w^2 L and C = 2 w L, with L the sphere's apparent mass in the wall plane at rest ((J M^-1 J^T)^-1) and
w = BOND_W / dt for the plant step dt (the continuous integrators' maximum step), so that it is critically damped
at about 400 Hz at the 2e-4 s step, above every band the toolkit reads (CFC 60), and stable in the explicit step.
A sphere leaving the wall forgets its anchor. A stuck end holds at any coefficient above what holding it takes.
(A velocity-regularised law, mu F_n v / max(|v|, v_s), is a damper of mu F_n / v_s below v_s, which the explicit
step cannot carry once it exceeds about twice the end's mass over the step: at mu 0.4 the single car's end
chattered between +/- mu F_n.)

Coupler push-back (a sphere with `pushback`; thesis 3.2.2, 4.2, 5.3, 7.2): the coupler sphere is not welded to the
end plate but rides on a massless rigid-plastic slider along the car's x axis: it stays put on the plate while the
contact force is below the push-back force F_pb, and once the force would exceed it the coupler is pushed back
(travel u, never returning) so that the contact force is F_pb, until the slider's travel is used up (then it is solid
and the contact force is whatever the contact law gives). Per step this is a return mapping: with u the stored travel,
the trial contact force f0 = IMPACT(dist(P - u e_x)); if f0 > F_pb the travel grows by the excess penetration over
the penetration (F_pb / k)^(1/e) that carries F_pb (divided by the cosine between the line of centres and e_x),
capped at the travel. The travel is a discrete state updated every plant step, like the crush springs' running
maximum. The slider dissipates F_pb du, which the energy balance sees as this law's work. So the coupler carries at
most F_pb while it pushes back, and the front-face sphere (its front `protrusion` behind the coupler sphere's)
reaches the wall once the coupler has pushed back by the protrusion: from then on the face force goes into the end
plate and through the crush springs, as the coupler's does.
"""
from __future__ import annotations

import math

import numpy as np

from drake_railcrash.model.forces.adams import impact
from drake_railcrash.model.forces.base import ForceLaw, element_columns
from drake_railcrash.model.kinematics import PointSet

QUANTITIES = ("force_N", "penetration_m", "fx_N", "fy_N", "fz_N", "pushback_m")


class WallImpact(ForceLaw):
    """IMPACT contact between spheres on the car and fixed wall spheres.

    Diagnostics per sphere '<name>.<q>': force magnitude (N), penetration (m), force on the car Fx, Fy, Fz (N,
    world), push-back travel (m, 0 for a sphere without a slider). spheres: config.parameters.ContactSphere; frames:
    the Drake frame of each; wall_centres (m, world): one wall sphere centre per sphere; period: the plant step of
    the update of the push-back travels and friction anchors (0: every step). Discrete state: the push-back travel
    of each sphere, then (with friction on any sphere) each sphere's anchor (x, y, z world, m) and whether it is set.
    tangential_masses: each sphere's apparent mass in the wall plane (2 x 2, kg, world y and z), needed with friction;
    bond_step: the step the friction bond must be stable in (s).
    """

    BOND_W = 0.5

    def __init__(self, plant, spheres, frames, wall_centres, period=0.0, tangential_masses=None, bond_step=0.0):
        self.names = [s.name for s in spheres]
        super().__init__(plant, element_columns(self.names, QUANTITIES))
        self.spheres = tuple(spheres)
        self.points = PointSet(plant, frames, [s.offset for s in spheres])
        self.n = len(spheres)
        self.wall = np.asarray(wall_centres, float).reshape(self.n, 3)
        self._rows = [(*self.wall[i].tolist(), s.contact_distance, s.stiffness, s.exponent, s.damping, s.penetration,
                       s.friction, s.pushback) for i, s in enumerate(spheres)]
        self.has_pushback = any(s.pushback is not None for s in spheres)
        self.has_friction = any(s.friction for s in spheres)
        self._bonds = [None] * self.n
        if self.has_friction:
            if tangential_masses is None or bond_step <= 0:
                raise ValueError("wall friction needs the spheres' tangential masses and a positive bond step")
            w = self.BOND_W / bond_step
            for j, L in enumerate(tangential_masses):
                K = w * w * np.asarray(L, float)
                Ki = np.linalg.inv(K)
                C = 2.0 * w * np.asarray(L, float)
                self._bonds[j] = (*K.ravel().tolist(), *C.ravel().tolist(), *Ki.ravel().tolist())
        if self.has_pushback or self.has_friction:
            self.DeclareDiscreteState(self.num_states())
            if period > 0:
                self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
            else:
                self.DeclarePerStepDiscreteUpdateEvent(self._update)

    def num_states(self):
        return self.n * (5 if self.has_friction else 1)

    def contact(self, x, stored=None):
        """(tau, [fn, pen, Fx, Fy, Fz, u] per sphere, the discrete state to store) as lists for the state x (a list
        of floats) and the stored discrete state (None: its initial value; a list of the n push-back travels is
        enough without friction)."""
        P, V, R = self.points.kinematics(x)
        rows, F, us = [], [], []
        stored = list(stored) if stored is not None else [0.0] * self.num_states()
        travel = stored[:self.n]
        anchors = stored[self.n:] + [0.0] * (4 * self.n - len(stored[self.n:])) if self.has_friction else None
        for j, ((px, py, pz), (vx, vy, vz), (cx, cy, cz, x1, k, e, c, d, mu, pb)) in enumerate(zip(P, V, self._rows)):
            u = 0.0
            if pb is not None:
                r = R[j]
                ex, ey, ez = r[0], r[3], r[6]          # the car's x axis in the world
                u = travel[j]
                px, py, pz = px - u * ex, py - u * ey, pz - u * ez
            rx, ry, rz = px - cx, py - cy, pz - cz
            dist = math.sqrt(rx * rx + ry * ry + rz * rz)
            nx, ny, nz = rx / dist, ry / dist, rz / dist
            rate = vx * nx + vy * ny + vz * nz
            fn = impact(dist, rate, x1, k, e, c, d)
            if pb is not None:
                f_pb, u_max = pb
                if fn > f_pb and u < u_max:
                    cos = -(nx * ex + ny * ey + nz * ez)       # the normal points from the wall to the car
                    pen_y = (f_pb / k) ** (1.0 / e)
                    du = ((x1 - dist) - pen_y) / max(cos, 1e-3)
                    u_new = min(u + max(du, 0.0), u_max)
                    dpx, dpy, dpz = (u_new - u) * ex, (u_new - u) * ey, (u_new - u) * ez
                    px, py, pz = px - dpx, py - dpy, pz - dpz
                    rx, ry, rz = px - cx, py - cy, pz - cz
                    dist = math.sqrt(rx * rx + ry * ry + rz * rz)
                    nx, ny, nz = rx / dist, ry / dist, rz / dist
                    u = u_new
                    fn = f_pb if u < u_max else impact(dist, vx * nx + vy * ny + vz * nz, x1, k, e, c, d)
            us.append(u)
            f = (fn * nx, fn * ny, fn * nz)
            if anchors is not None:
                fy, fz, anchors[4 * j:4 * j + 4] = self._friction(anchors[4 * j:4 * j + 4], (px, py, pz),
                                                                  (vy, vz), mu * fn, self._bonds[j])
                f = (f[0], f[1] + fy, f[2] + fz)
            F.append(f)
            rows += (fn, max(x1 - dist, 0.0), *f, u)
        if self.has_pushback:
            arms = self.points._arms            # the force acts at the pushed-back sphere: shift its lever arm
            for j, u in enumerate(us):
                if u:
                    r = R[j]
                    ux, uy, uz, aw = arms[j]
                    arms[j] = (ux - u * r[0], uy - u * r[3], uz - u * r[6], aw)
        return self.points.forces(F), rows, us + (anchors or [])

    @staticmethod
    def _friction(anchor, p, v, cap, bond):
        """(Fy, Fz) on the sphere (world, N) and its next anchor [x, y, z, set]: the bond of the module docstring,
        for the sphere centre p, its velocity v (y, z), the cap mu F_n and bond = (K, C, K^-1), row-major 2 x 2."""
        if cap <= 0.0:
            return 0.0, 0.0, [0.0, 0.0, 0.0, 0.0]
        if not anchor[3]:
            return 0.0, 0.0, [p[0], p[1], p[2], 1.0]
        k00, k01, k10, k11, c00, c01, c10, c11, i00, i01, i10, i11 = bond
        sy, sz = p[1] - anchor[1], p[2] - anchor[2]
        fy = -(k00 * sy + k01 * sz) - (c00 * v[0] + c01 * v[1])
        fz = -(k10 * sy + k11 * sz) - (c10 * v[0] + c11 * v[1])
        mag = math.sqrt(fy * fy + fz * fz)
        if mag <= cap:
            return fy, fz, list(anchor)
        g = cap / mag
        fy, fz = fy * g, fz * g
        return fy, fz, [p[0], p[1] + i00 * fy + i01 * fz, p[2] + i10 * fy + i11 * fz, 1.0]

    def _stored(self, context):
        if not (self.has_pushback or self.has_friction) or context is None:
            return None
        return context.get_discrete_state_vector().CopyToVector().tolist()

    def values(self, x, context=None):
        tau, rows, _ = self.contact(x, self._stored(context))
        return tau, rows

    def compute(self, x, stored=None):
        """(tau (nv,), fn (n,), penetration (n,), F (n, 3)) for the state x (stored: the discrete state, or the
        push-back travels alone)."""
        tau, rows, _ = self.contact(np.asarray(x, float).tolist(), None if stored is None else list(stored))
        r = np.array(rows).reshape(self.n, len(QUANTITIES))
        return np.array(tau), r[:, 0], r[:, 1], r[:, 2:5]

    def _update(self, context, discrete_state):
        _, _, new = self.contact(self._state.Eval(context).tolist(), self._stored(context))
        discrete_state.get_mutable_vector().SetFromVector(new)
