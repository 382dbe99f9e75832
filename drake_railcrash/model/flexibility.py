"""Car body flexibility (scenario [flexibility]): each car body split along its length into 2 or 3 segments
(`segments`), each behind the front one on a prismatic joint along the body's x axis, neighbours joined by linear
spring-dampers tuned to the first axial mode (thesis 5.3, 7.2: 4 in of elastic recovery in the test against 1 in in
the rigid-body model; the impact wave popped windows 25-30 ft back; the accelerometers ring).

The front segment is the body link `car_body` with `front_fraction` of the body mass; it carries the crush springs,
the front truck, the front coupler and the end plate. With three segments the rear one, `car_body_rear`, has
`front_fraction` too and a middle one, `car_body_mid`, the rest; with two the rear one takes all the rest. The rear
segment carries the rear truck (its suspension and centre pin), the rear coupler mass, the rear coupler pivot and
the rear end face: each end of the body takes what is mounted on it. Every segment has the body's origin and unit
inertia, so the whole body's mass and rotational inertia are unchanged.

The segments are the nodes of a lumped axial bar (`segments`: each at its longitudinal centre of mass): the link
between neighbours i, i+1 has stiffness EA / (x_i - x_(i+1)) (a uniform bar's), EA set so that the chain's first
mode is at `frequency` (f^2 from the generalised eigenproblem K v = w^2 M v), and stiffness-proportional damping
c = 2 zeta k / w_1 (`damping_ratio` in the first mode). Two segments have that first mode only, the ends in
antiphase; three add the second, mid-body against the ends, which an accelerometer at the CG sees. The
spring-dampers are a force element (their work enters the energy balance). A model hook (model.builder.ModelHook):
it adds bodies, joints and frames before Finalize and its force element before Build.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PrismaticJoint,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)

from drake_railcrash import units as u
from drake_railcrash.model.builder import ModelHook
from drake_railcrash.model.forces.carbody_axial_spring import AxialChains

REAR_FRAMES = ("truck_rear_pin_body", "truck_rear_susp_left_body", "truck_rear_susp_right_body",
               "coupler_pivot_rear", "rear_face")
REAR_WELD = ("coupler_rear_weld", "coupler_rear")
REAR_BODIES = ("truck_rear", "coupler_rear")
BODY_HALF_LENGTH = 41.95 * u.FT      # the body's ends from its CG (Appendix F: 83.9 ft over the ends)
SEGMENT_LINKS = {2: ("car_body_rear",), 3: ("car_body_mid", "car_body_rear")}


def body_shares(n, front_fraction):
    """Each segment's share of the body mass, front first."""
    if n == 2:
        return front_fraction, 1.0 - front_fraction
    return front_fraction, 1.0 - 2.0 * front_fraction, front_fraction


@dataclass(frozen=True)
class Segments:
    """The segments of a flexible car body, front first: longitudinal masses (kg) and node stations (m forward of
    the body origin: each segment's longitudinal centre of mass), and the stations where their body shares meet."""
    masses: tuple
    stations: tuple
    boundaries: tuple

    def links(self, frequency, damping_ratio):
        """(k, c) of each link between neighbours, N/m and N s/m (module docstring)."""
        ea = [1.0 / (a - b) for a, b in zip(self.stations, self.stations[1:])]
        n = len(self.masses)
        K = np.zeros((n, n))
        for i, k in enumerate(ea):
            K[i:i + 2, i:i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
        Minv = np.diag(1.0 / np.asarray(self.masses))
        lam = np.sort(np.linalg.eigvals(Minv @ K).real)[1]
        w = 2 * math.pi * frequency
        scale = w * w / lam
        return [(scale * k, 2 * damping_ratio * scale * k / w) for k in ea]

    def shape(self, x):
        """Weights of the segments' axial displacements at station x (m): the linear shape functions between
        neighbouring nodes, constant beyond the end nodes."""
        s = self.stations
        out = np.zeros(len(s))
        if x >= s[0]:
            out[0] = 1.0
        elif x <= s[-1]:
            out[-1] = 1.0
        else:
            i = next(i for i in range(len(s) - 1) if s[i + 1] <= x <= s[i])
            a = (s[i] - x) / (s[i] - s[i + 1])
            out[i], out[i + 1] = 1.0 - a, a
        return out


def segments(plant, car, masses, n, front_fraction, half_length=BODY_HALF_LENGTH):
    """Segments of `car`'s body in n segments. The body mass is spread uniformly over its length 2 half_length,
    body_shares(n, front_fraction) of it on the segments in turn from the front; every other body of the car
    (masses: {link: kg}, config.parameters.CarMasses.bodies) goes with the rear segment if it is one of
    REAR_BODIES, else with the front, at its station in the car model."""
    ctx = plant.CreateDefaultContext()
    frame = car.body.body_frame()
    shares = body_shares(n, front_fraction)
    edges = half_length - 2 * half_length * np.concatenate([[0.0], np.cumsum(shares)])
    m = [share * car.body_mass for share in shares]
    s = [mi * 0.5 * (a + b) for mi, a, b in zip(m, edges, edges[1:])]
    for name, mass in masses.items():
        x = plant.CalcRelativeTransform(ctx, frame, plant.GetBodyByName(name, car.instance).body_frame()) \
            .translation()[0]
        k = n - 1 if name in REAR_BODIES else 0
        m[k] += mass
        s[k] += mass * x
    return Segments(tuple(m), tuple(si / mi for si, mi in zip(s, m)), tuple(edges[1:-1]))


def body_segments(plant, params, car):
    """(Segments, the prismatic joints of the segments behind the front one) of car `car`'s flexible body, or None
    for a rigid body; params: config.parameters.ModelParameters."""
    fl = params.flexibility
    if not fl.enabled or not plant.HasJointNamed("car_body_rear_flex", car.instance):
        return None
    seg = segments(plant, car, params.masses_of(car.position).bodies(), fl.segments, fl.front_fraction)
    return seg, [plant.GetJointByName(f"{name}_flex", car.instance) for name in SEGMENT_LINKS[fl.segments]]


def axial_motion(flex, X, nq, x_m):
    """(u, du/dt): the axial displacement (m) and velocity of the body point x_m forward of the body origin
    relative to the front segment, for the logged states X (num_positions nq; columns are samples), by the linear
    shape functions between the segments' nodes; flex: body_segments."""
    seg, joints = flex
    weights = seg.shape(x_m)[1:]
    u = sum(a * X[j.position_start()] for a, j in zip(weights, joints))
    ud = sum(a * X[nq + j.velocity_start()] for a, j in zip(weights, joints))
    return u, ud


class CarbodyFlexibility(ModelHook):
    """Elastic car bodies in segments (params: config.parameters.FlexibilityParams)."""

    def __init__(self, params):
        self.p = params
        self.links = SEGMENT_LINKS[params.segments]
        self.bodies, self.joints = [], []

    def pre_finalize(self, parts):
        plant = parts.plant
        for inst in parts.instances:
            body = plant.GetBodyByName("car_body", inst)
            segs, joints = [], []
            for name in self.links:
                seg = plant.AddRigidBody(name, inst, SpatialInertia(1.0, np.zeros(3), UnitInertia(1, 1, 1)))
                joints.append(plant.AddJoint(PrismaticJoint(f"{name}_flex", body.body_frame(), seg.body_frame(),
                                                            [1.0, 0.0, 0.0])))
                segs.append(seg)
            rear = segs[-1]
            for name in REAR_FRAMES:
                if plant.HasFrameNamed(name, inst):
                    f = plant.GetFrameByName(name, inst)
                    parts.frames[(inst, name)] = plant.AddFrame(FixedOffsetFrame(
                        f"{name}_flex", rear.body_frame(), f.GetFixedPoseInBodyFrame()))
            weld, child = REAR_WELD
            if plant.HasJointNamed(weld, inst):
                old = plant.GetJointByName(weld, inst)
                X_PC = old.frame_on_parent().GetFixedPoseInBodyFrame().multiply(
                    old.frame_on_child().GetFixedPoseInBodyFrame().inverse())
                plant.RemoveJoint(old)
                plant.AddJoint(WeldJoint(weld, rear.body_frame(), plant.GetBodyByName(child, inst).body_frame(),
                                         X_PC))
            self.bodies.append(segs)
            self.joints.append(joints)

    def pre_build(self, parts):
        shares = body_shares(self.p.segments, self.p.front_fraction)
        bodies = {c.body.index(): k for k, c in enumerate(parts.cars)}
        out = []
        for b, M in parts.inertias:
            k = bodies.get(b.index())
            if k is None:
                out.append((b, M))
                continue
            m, com, unit = M.get_mass(), M.get_com(), M.get_unit_inertia()
            out.append((b, SpatialInertia(shares[0] * m, com, unit)))
            out += [(seg, SpatialInertia(share * m, com, unit)) for seg, share in zip(self.bodies[k], shares[1:])]
        parts.inertias[:] = out
        constants = []
        for car in parts.cars:
            seg = segments(parts.plant, car, parts.params.masses_of(car.position).bodies(), self.p.segments,
                           self.p.front_fraction)
            constants.append(seg.links(self.p.frequency, self.p.damping_ratio))
        system = AxialChains(parts.plant, self.joints, constants, [f"car{c.position}" for c in parts.cars])
        return {"flexibility": (system, "carbody_flexibility")}
