"""Static equilibrium on the suspension: the consist starts at rest on its springs, not dropped.

Solves, for every floating body (car bodies and trucks), the height, roll and pitch at which the force systems and
gravity balance (zero vertical force, roll and pitch moment), with all velocities zero, by least squares on the
generalised forces; trucks and trailing cars also settle longitudinally (centre pins and couplers unloaded). The end
plate stays at zero crush (the springs and the wall carry nothing at rest).
"""
from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import BodyIndex
from pydrake.math import RollPitchYaw
from scipy.optimize import least_squares

from drake_railcrash.errors import NumericalFault


def _floating(plant):
    return [plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())
            if plant.get_body(BodyIndex(i)).is_floating_base_body()]


def _quaternions(roll, pitch, yaw):
    """(n, 4) unit quaternions (w, x, y, z) of body-fixed roll-pitch-yaw angles (Drake's RollPitchYaw convention:
    R = Rz(yaw) Ry(pitch) Rx(roll))."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr, cy * sp * cr + sy * cp * sr,
                     sy * cp * cr - cy * sp * sr], axis=1)


def _block_pattern(residual, y0, groups, steps):
    """The Jacobian's sparsity pattern by groups of unknowns (the bodies of one vehicle): each group's unknowns are
    moved together by `steps` (finite, unequal, so their effects do not cancel) and the groups of residuals that
    change are marked as acting on the whole group. One residual per group."""
    r0 = residual(y0)
    ng = int(groups.max()) + 1
    blocks = np.eye(ng, dtype=bool)
    for g in range(ng):
        y = y0.copy()
        y[groups == g] += steps[groups == g]
        blocks[groups[np.flatnonzero(residual(y) != r0)], g] = True
    return blocks[np.ix_(groups, groups)]


def _grouped_jacobian(residual, pattern):
    """A forward-difference Jacobian (dense, scipy's 2-point step) that perturbs together the unknowns whose
    residual rows do not overlap in `pattern` (greedy column colouring): one residual per colour, not per unknown."""
    n = pattern.shape[1]
    colour, used = np.empty(n, dtype=int), []
    for j in range(n):
        for c, rows in enumerate(used):
            if not (rows & pattern[:, j]).any():
                rows |= pattern[:, j]
                colour[j] = c
                break
        else:
            used.append(pattern[:, j].copy())
            colour[j] = len(used) - 1
    members = [np.flatnonzero(colour == c) for c in range(len(used))]

    def jac(y):
        r0 = residual(y)
        h = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(y))
        J = np.zeros(pattern.shape)
        for cols in members:
            y1 = y.copy()
            y1[cols] += h[cols]
            dr = residual(y1) - r0
            for j in cols:
                rows = pattern[:, j]
                J[rows, j] = dr[rows] / h[j]
        return J
    return jac


def static_equilibrium(plant, plant_context, forces, car1_body, tol=1e-6, grouped=True):
    """Moves the floating bodies of plant_context to static equilibrium under gravity and the force elements
    `forces` (each evaluated without a context: discrete states at their initial values); car 1's body (or each of
    a list of bodies: one per consist) keeps its longitudinal place. Returns the residual force (N).

    With several model instances (vehicles) the Jacobian is taken by grouped finite differences over the probed
    coupling between vehicles (_block_pattern, _grouped_jacobian); a solve that misses the tolerance that way is
    repeated with scipy's own dense differences (grouped=False: only those)."""
    bodies = _floating(plant)
    X0 = [plant.GetFreeBodyPose(plant_context, b) for b in bodies]
    plant.SetVelocities(plant_context, np.zeros(plant.num_velocities()))

    fixed = {b.index() for b in (car1_body if isinstance(car1_body, (list, tuple)) else [car1_body])}
    trucks = [k for k, b in enumerate(bodies) if b.index() not in fixed]   # trucks and trailing car bodies slide in x
    nb = len(bodies)
    rpy0 = np.array([[r.roll_angle(), r.pitch_angle(), r.yaw_angle()] for r in
                     (RollPitchYaw(X.rotation()) for X in X0)])
    p0 = np.array([X.translation() for X in X0])
    q_start = np.array([b.floating_positions_start() for b in bodies])
    sliding = np.array(trucks, dtype=int)
    q_base = plant.GetPositions(plant_context).copy()

    def set_pose(y):
        d = y[:3 * nb].reshape(nb, 3)
        p = p0.copy()
        p[:, 2] += d[:, 0]
        p[sliding, 0] += y[3 * nb:]
        quat = _quaternions(rpy0[:, 0] + d[:, 1], rpy0[:, 1] + d[:, 2], rpy0[:, 2])
        q = q_base.copy()
        cols = q_start[:, None] + np.arange(7)
        q[cols] = np.hstack([quat, p])
        plant.SetPositions(plant_context, q)

    idx = []
    for b in bodies:
        v0 = b.floating_velocities_start_in_v()
        idx += [v0 + 5, v0 + 0, v0 + 1]
    idx += [bodies[k].floating_velocities_start_in_v() + 3 for k in trucks]
    idx = np.array(idx)
    scale = np.array([1.0, 1e-1, 1e-1] * nb + [1.0] * len(trucks))

    def residual(y):
        set_pose(y)
        x = plant.GetPositionsAndVelocities(plant_context)
        tau = plant.CalcGravityGeneralizedForces(plant_context).copy()
        xl = x.tolist()
        for s in forces:
            tau += np.array(s.values(xl)[0])
        return tau[idx] * scale

    y0 = np.zeros(3 * nb + len(trucks))
    opts = {"xtol": 1e-14, "ftol": 1e-14, "gtol": 1e-14, "max_nfev": 2000}
    weight = sum(b.default_mass() for b in bodies) * 9.80665
    instance = np.array([int(b.model_instance()) for b in bodies])
    groups = np.unique(np.concatenate([np.repeat(instance, 3), instance[sliding]]), return_inverse=True)[1]
    attempts = []
    if grouped and groups.max() > 0:
        steps = np.array([1e-3, 1e-4, 1e-4] * nb + [1e-3] * len(trucks)) * (1.0 + 0.1 * np.arange(y0.size) / y0.size)
        attempts.append({"jac": _grouped_jacobian(residual, _block_pattern(residual, y0, groups, steps))})
    attempts.append({})
    for extra in attempts:
        sol = least_squares(residual, y0, **opts, **extra)
        res = float(np.max(np.abs(residual(sol.x) / scale)))
        if np.isfinite(res) and res <= 1e-6 * weight + 1.0:
            break
    set_pose(sol.x)
    if not np.isfinite(res) or res > 1e-6 * weight + 1.0:
        raise NumericalFault(0.0, "consist", "static_equilibrium", f"no static equilibrium (residual {res:.3g} N)")
    return res
