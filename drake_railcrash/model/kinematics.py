"""Vectorised point kinematics on the plant state vector, and the generalised forces of point forces.

Every force system in this package reads the plant's state output port (x = [q; v]) and writes generalised forces,
so no system needs the plant's context or its abstract pose lists. A point belongs to a *root* floating body (a car
body or a truck) either directly, through a weld (coupler masses) or through a prismatic joint (the end plate), and

    p_W = p_root + R_root (r + s a),     v_W = v_root + w_root x R_root (r + s a) + R_root a sdot,

where s is the prismatic coordinate and a its axis in the root frame. For a quaternion floating joint Drake's
generalised velocities are [w_WB; v_WB] expressed in the world at the body origin, so a force F_W at point P gives the
generalised force [p_BoP_W x F_W; F_W] on the root and a . (R^T F_W) on the prismatic coordinate (J^T F).
"""
import numpy as np


def rotation(w, x, y, z):
    """Row-major rotation matrix (9-tuple) of the quaternion [w, x, y, z] (normalised here), in plain floats."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return (1.0 - (yy + zz), xy - wz, xz + wy,
            xy + wz, 1.0 - (xx + zz), yz - wx,
            xz - wy, yz + wx, 1.0 - (xx + yy))


def rotations(q):
    """(n, 3, 3) rotation matrices from (n, 4) [w, x, y, z] quaternions (normalised here), vectorised for logs."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def _root_of(plant, body):
    """The floating body a body moves with, and the prismatic joint in between (or None)."""
    slide = None
    while not body.is_floating_base_body():
        joint = _inboard_joint(plant, body)
        if joint.type_name() == "prismatic":
            if slide is not None:
                raise ValueError(f"body {body.name()}: two prismatic joints to its floating root")
            slide = joint
        elif joint.type_name() != "weld":
            raise ValueError(f"body {body.name()}: joint type {joint.type_name()} not supported")
        body = joint.parent_body()
    return body, slide


def _inboard_joint(plant, body):
    for i in plant.GetJointIndices(body.model_instance()):
        j = plant.get_joint(i)
        if j.child_body().index() == body.index():
            return j
    raise ValueError(f"body {body.name()}: no inboard joint")


class PointSet:
    """Points fixed in plant bodies. Positions/velocities/generalised forces from the state vector.

    frames: Drake frames (each point is a frame's origin) plus optional offsets (n, 3) in the frame, in metres.
    The plant must be finalised; the default context fixes the offsets (prismatic coordinates at zero).
    """

    def __init__(self, plant, frames, offsets=None):
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        ctx = plant.CreateDefaultContext()
        n = len(frames)
        offsets = np.zeros((n, 3)) if offsets is None else np.asarray(offsets, float).reshape(n, 3)
        self.n = n
        self.q_quat = np.zeros((n, 4), int)
        self.q_pos = np.zeros((n, 3), int)
        self.v_w = np.zeros((n, 3), int)
        self.v_v = np.zeros((n, 3), int)
        self.r = np.zeros((n, 3))
        self.axis = np.zeros((n, 3))
        self.q_slide = np.zeros(n, int)
        self.v_slide = np.zeros(n, int)
        self.has_slide = np.zeros(n, bool)
        self.root_names = []
        for i, (frame, off) in enumerate(zip(frames, offsets)):
            root, slide = _root_of(plant, frame.body())
            self.root_names.append(f"{plant.GetModelInstanceName(root.model_instance())}::{root.name()}")
            qs, vs = root.floating_positions_start(), root.floating_velocities_start_in_v()
            self.q_quat[i] = np.arange(qs, qs + 4)
            self.q_pos[i] = np.arange(qs + 4, qs + 7)
            self.v_w[i] = self.nq + np.arange(vs, vs + 3)
            self.v_v[i] = self.nq + np.arange(vs + 3, vs + 6)
            X_RF = plant.CalcRelativeTransform(ctx, root.body_frame(), frame)
            self.r[i] = X_RF.multiply(off)
            if slide is not None:
                self.has_slide[i] = True
                self.q_slide[i] = slide.position_start()
                self.v_slide[i] = self.nq + slide.velocity_start()
                X_RJ = plant.CalcRelativeTransform(ctx, root.body_frame(), slide.frame_on_parent())
                self.axis[i] = X_RJ.rotation().multiply(slide.translation_axis())
        self.g_w = self.v_w - self.nq
        self.g_v = self.v_v - self.nq
        self.g_slide = self.v_slide - self.nq
        # unique roots: rotations are computed once per root
        keys = [tuple(qq) for qq in self.q_quat]
        uniq = sorted(set(keys), key=keys.index)
        self.root_q = np.array(uniq, int)
        self.root_of = np.array([uniq.index(k) for k in keys], int)
        self.any_slide = bool(self.has_slide.any())
        # plain-int index records for the per-call paths (tuples of Python scalars index lists fastest)
        self._roots = []
        for k, qq in enumerate(self.root_q):
            i = int(np.flatnonzero(self.root_of == k)[0])
            self._roots.append(tuple(int(j) for j in qq) + (int(self.q_pos[i, 0]), int(self.v_w[i, 0]),
                                                          int(self.v_v[i, 0])))
        self._points = []
        for i in range(n):
            slide = None
            if self.has_slide[i]:
                slide = (tuple(self.axis[i].tolist()), int(self.q_slide[i]), int(self.v_slide[i]),
                         int(self.g_slide[i]))
            self._points.append((int(self.root_of[i]), int(self.g_w[i, 0]), int(self.g_v[i, 0]),
                                 tuple(self.r[i].tolist()), slide))
        self._arms = None

    def angular_velocity_index(self, i):
        """Index in the state vector of point i's root body's angular velocity (wx; wy, wz follow)."""
        return self._roots[self._points[i][0]][5]

    def kinematics(self, x):
        """(p_W, v_W, R) of all points for the state x, a list of floats: lists of (x, y, z) tuples and each point's
        root rotation as a row-major 9-tuple. Plain float arithmetic: up to about 25 points it beats numpy, whose
        per-call overhead dominates at this size (docs/performance.md). Remembers the lever arms for `forces`."""
        roots = [(rotation(x[a], x[b], x[c], x[d]), x[iq], x[iq + 1], x[iq + 2], x[iw], x[iw + 1], x[iw + 2],
                  x[iv], x[iv + 1], x[iv + 2]) for a, b, c, d, iq, iw, iv in self._roots]
        P, V, R, arms = [], [], [], []
        for root, _, _, (rx, ry, rz), slide in self._points:
            m, px, py, pz, wx, wy, wz, vx, vy, vz = roots[root]
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = m
            if slide is not None:
                (ax, ay, az), qs, vs, _ = slide
                s = x[qs]
                rx, ry, rz = rx + s * ax, ry + s * ay, rz + s * az
            ux = r00 * rx + r01 * ry + r02 * rz
            uy = r10 * rx + r11 * ry + r12 * rz
            uz = r20 * rx + r21 * ry + r22 * rz
            vx += wy * uz - wz * uy
            vy += wz * ux - wx * uz
            vz += wx * uy - wy * ux
            aw = None
            if slide is not None:
                aw = (r00 * ax + r01 * ay + r02 * az, r10 * ax + r11 * ay + r12 * az, r20 * ax + r21 * ay + r22 * az)
                sd = x[vs]
                vx, vy, vz = vx + aw[0] * sd, vy + aw[1] * sd, vz + aw[2] * sd
            P.append((px + ux, py + uy, pz + uz))
            V.append((vx, vy, vz))
            R.append(m)
            arms.append((ux, uy, uz, aw))
        self._arms = arms
        return P, V, R

    def forces(self, F):
        """J^T F (list of nv floats) for world forces F, a sequence of (Fx, Fy, Fz), at the points of the last
        `kinematics` call: [p_BoP_W x F; F] on each root's [w; v], a . F on a prismatic coordinate."""
        tau = [0.0] * self.nv
        for (_, gw, gv, _, slide), (ux, uy, uz, aw), (fx, fy, fz) in zip(self._points, self._arms, F):
            tau[gw] += uy * fz - uz * fy
            tau[gw + 1] += uz * fx - ux * fz
            tau[gw + 2] += ux * fy - uy * fx
            tau[gv] += fx
            tau[gv + 1] += fy
            tau[gv + 2] += fz
            if slide is not None:
                tau[slide[3]] += aw[0] * fx + aw[1] * fy + aw[2] * fz
        return tau

    def shift_arm(self, o, d):
        """Moves point o's lever arm by d = (dx, dy, dz) (world, m) until the next `kinematics` call."""
        ux, uy, uz, aw = self._arms[o]
        self._arms[o] = (ux + d[0], uy + d[1], uz + d[2], aw)

    def add_offset_forces(self, tau, extra):
        """Adds J^T F to tau for each (o, d, F) in extra: the world force F applied d (world, m) from point o."""
        for o, (dx, dy, dz), (fx, fy, fz) in extra:
            _, gw, gv, _, slide = self._points[o]
            ux, uy, uz, aw = self._arms[o]
            ux, uy, uz = ux + dx, uy + dy, uz + dz
            tau[gw] += uy * fz - uz * fy
            tau[gw + 1] += uz * fx - ux * fz
            tau[gw + 2] += ux * fy - uy * fx
            tau[gv] += fx
            tau[gv + 1] += fy
            tau[gv + 2] += fz
            if slide is not None:
                tau[slide[3]] += aw[0] * fx + aw[1] * fy + aw[2] * fz

    def evaluate(self, x):
        """Returns (p_W, v_W, R) for all points as arrays: (n,3), (n,3), (n,3,3) root rotations."""
        P, V, R = self.kinematics(np.asarray(x, float).tolist())
        return np.array(P).reshape(-1, 3), np.array(V).reshape(-1, 3), np.array(R).reshape(-1, 3, 3)

    def generalized_forces(self, F, tau=None):
        """Adds J^T F for world forces F (n,3) applied at the points evaluated last; returns tau (nv,)."""
        out = np.array(self.forces(np.asarray(F, float).reshape(-1, 3).tolist()))
        if tau is not None:
            out += tau
        return out


class VectorPointSet(PointSet):
    """A PointSet evaluated with numpy arrays: for the larger point sets of a collision model (every truck of a
    train), where one numpy operation over all points beats a Python loop per point (docs/performance.md: plain floats
    win below about 25 points). `kinematics_array(x)` -> (P, V, R): (n, 3) positions and velocities, (n, 3, 3) root
    rotations; `forces_array(F)` -> tau (nv,) for world forces F (n, 3) at the points of the last call."""

    def __init__(self, plant, frames, offsets=None):
        super().__init__(plant, frames, offsets)
        self._rq = np.array(self.root_q, int)
        self._qp = self.q_pos[:, 0][:, None] + np.arange(3)
        self._vw = self.v_w[:, 0][:, None] + np.arange(3)
        self._vv = self.v_v[:, 0][:, None] + np.arange(3)
        self._slides = np.flatnonzero(self.has_slide)
        self._index = np.concatenate([self.g_w.ravel(), self.g_v.ravel()] +
                                     ([self.g_slide[self._slides]] if self.any_slide else []))

    def kinematics_array(self, x):
        x = np.asarray(x, float)
        q = x[self._rq]
        q = q / np.sqrt((q * q).sum(1))[:, None]
        w, a, b, c = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        Rr = np.empty((len(q), 3, 3))
        Rr[:, 0, 0] = 1 - 2 * (b * b + c * c)
        Rr[:, 0, 1] = 2 * (a * b - w * c)
        Rr[:, 0, 2] = 2 * (a * c + w * b)
        Rr[:, 1, 0] = 2 * (a * b + w * c)
        Rr[:, 1, 1] = 1 - 2 * (a * a + c * c)
        Rr[:, 1, 2] = 2 * (b * c - w * a)
        Rr[:, 2, 0] = 2 * (a * c - w * b)
        Rr[:, 2, 1] = 2 * (b * c + w * a)
        Rr[:, 2, 2] = 1 - 2 * (a * a + b * b)
        R = Rr[self.root_of]
        r = self.r
        if self.any_slide:
            r = r.copy()
            i = self._slides
            r[i] += x[self.q_slide[i]][:, None] * self.axis[i]
        u = (R * r[:, None, :]).sum(2)
        om = x[self._vw]
        v = x[self._vv] + _cross(om, u)
        aw = None
        if self.any_slide:
            i = self._slides
            aw = (R[i] * self.axis[i][:, None, :]).sum(2)
            v[i] += aw * x[self.v_slide[i]][:, None]
        self._u, self._aw = u, aw
        return x[self._qp] + u, v, R

    def forces_array(self, F):
        F = np.asarray(F, float)
        parts = [_cross(self._u, F).ravel(), F.ravel()]
        if self.any_slide:
            i = self._slides
            parts.append((self._aw * F[i]).sum(1))
        return np.bincount(self._index, np.concatenate(parts), self.nv)


def _cross(a, b):
    """Row-wise cross products of two (n, 3) arrays (numpy.cross is slow at this size)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out
