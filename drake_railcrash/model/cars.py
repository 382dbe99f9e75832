"""The cars of a consist: their SDF models (package data, `sdf/` in the source tree), loading them into the plant,
checking what the force elements need, and their masses and initial placement (thesis Table 3-2, Appendix F).

An N-car consist is one impacting car (impacting_car.sdf: car body, two trucks, front and rear coupler/draft-sill
masses, end plate on a prismatic joint) and N-1 trailing cars (trailing_car.sdf: no end plate), nose to tail.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RotationalInertia, SpatialInertia

from drake_railcrash import units as u
from drake_railcrash.config.parameters import SPRINGS
from drake_railcrash.errors import InputError

RAIL_HALF_GAUGE = (4 + 8.5 / 12) / 2 * u.FT
SCENERY_END_X = 44.0 * u.FT       # rails and ballast end just inside the wall (car 1's coupler sphere front ~43.4 ft)
TRUCKS = ("truck_front", "truck_rear")
KINDS = ("impacting_car", "trailing_car")


@dataclass
class CarInfo:
    position: int                 # 1 = at the wall
    instance: object
    body: object                  # car body (Drake Body)
    mass: float                   # whole car, kg
    body_mass: float
    x0: float                     # initial x of the car body frame (m), before equilibrium
    kind: str = "trailing_car"
    truck_names: tuple = TRUCKS


def sdf_resource(kind):
    """The packaged car model `kind` (impacting_car or trailing_car), a Traversable."""
    return resources.files("drake_railcrash.model") / "sdf" / f"{kind}.sdf"


@contextmanager
def sdf_file(kind, user=None):
    """A filesystem path of the car model: `user` (a path) if given, else the packaged model `kind`."""
    if user is not None:
        yield Path(user)
        return
    ref = sdf_resource(kind)
    if not ref.is_file():
        raise InputError(ref, "sdf", "car model file not found in the package")
    with resources.as_file(ref) as p:
        yield Path(p)


def sdf_digest_files():
    """The packaged car model files (for cache keys)."""
    return [sdf_resource(k) for k in KINDS]


def load_cars(plant, scenario):
    """Adds the consist's car models to the plant (model instances car1, car2, ...: the scenario's car.sdf and
    trailing_car.sdf, or the packaged models); returns (instances, the model file of each car)."""
    instances, files = [], []
    for i in range(scenario.consist.cars):
        kind, section = (KINDS[0], "car") if i == 0 else (KINDS[1], "trailing_car")
        user = scenario.model_file(section)
        parser = Parser(plant, f"car{i + 1}")
        parser.SetStrictParsing()
        with sdf_file(kind, user) as path:
            try:
                instances.append(parser.AddModels(str(path))[0])
            except RuntimeError as e:
                raise InputError(path, "sdf", f"Drake could not parse the model: {e}") from None
        files.append(user or sdf_resource(kind))
    return instances, files


def truck_centres(scenario):
    """[(front, rear)]: each vehicle's truck centres (its body bolsters), m forward of its car body's origin (the
    CG of the packaged models), in the order of its channels (car 1 first; a collision's moving consist first),
    read from the vehicles' model files."""
    plant = MultibodyPlant(0.0)
    if scenario.collision.enabled:
        from drake_railcrash.model.collision import load_vehicle_models
        instances, files = load_vehicle_models(plant, scenario)
    else:
        instances, files = load_cars(plant, scenario)
    out = []
    for inst, src in zip(instances, files):
        for t in TRUCKS:
            if not plant.HasFrameNamed(f"{t}_pin_body", inst):
                raise InputError(src, f"{t}_pin_body", "required frame missing from the car model")
        out.append(tuple(float(plant.GetFrameByName(f"{t}_pin_body", inst).GetFixedPoseInBodyFrame().translation()[0])
                         for t in TRUCKS))
    return out


_CAR_FRAMES = tuple(f"{t}_{x}" for t in TRUCKS
                    for x in ("pin_body", "pin_truck", "susp_left_body", "susp_left_truck", "susp_right_body",
                              "susp_right_truck", "wheel_lead_left", "wheel_lead_right", "wheel_trail_left",
                              "wheel_trail_right")) + ("coupler_pivot_front", "coupler_pivot_rear", "front_face")
_IMPACTING_FRAMES = ("coupler_sphere",) + tuple(f"{s}_{e}" for s in SPRINGS for e in ("body", "plate"))


def check_cars(plant, instances, files):
    """InputError naming the car model file and the link, frame or joint the force elements need but it lacks."""
    need = ["car_body", *TRUCKS, "end_plate", "coupler_front", "coupler_rear"]
    for k, (inst, src) in enumerate(zip(instances, files)):
        names = need if k == 0 else need[:3] + need[4:]
        for n in names:
            if not plant.HasBodyNamed(n, inst):
                raise InputError(src, n, "required link missing from the car model")
        for n in ("car_body", *TRUCKS):
            if not plant.GetBodyByName(n, inst).is_floating_base_body():
                raise InputError(src, n, "must be a free body (no joint to the world)")
            if plant.GetBodyByName(n, inst).default_mass() <= 0:
                raise InputError(src, n, "mass must be > 0")
        frames = _CAR_FRAMES + (_IMPACTING_FRAMES if k == 0 else ())
        for n in frames:
            if not plant.HasFrameNamed(n, inst):
                raise InputError(src, n, "required frame missing from the car model")
        if k == 0 and not plant.HasJointNamed("crush_slide", inst):
            raise InputError(src, "crush_slide", "the end plate needs its prismatic joint 'crush_slide'")
        if plant.num_actuated_dofs(inst) != 0:
            raise InputError(src, "joint effort", "joints must have <effort>0</effort> (no actuators)")


def add_scenery(plant, n_cars):
    """Rails and ballast as visual geometry on the world body (for the viewer; forces come from the force
    elements)."""
    world = plant.world_body()
    length = 90.0 * u.FT * n_cars + 40 * u.FT
    x_mid = SCENERY_END_X - length / 2
    for y in (RAIL_HALF_GAUGE, -RAIL_HALF_GAUGE):
        plant.RegisterVisualGeometry(world, RigidTransform([x_mid, y, -0.045]),
                                     Box(length, 0.07, 0.09), f"rail_{'l' if y > 0 else 'r'}",
                                     np.array([0.5, 0.45, 0.4, 1.0]))
    plant.RegisterVisualGeometry(world, RigidTransform([x_mid, 0, -0.16]),
                                 Box(length, 3.0, 0.2), "ballast", np.array([0.45, 0.42, 0.38, 1.0]))


def _pivots(plant, inst):
    ctx = plant.CreateDefaultContext()
    body = plant.GetBodyByName("car_body", inst)
    f = plant.CalcRelativeTransform(ctx, body.body_frame(), plant.GetFrameByName("coupler_pivot_front", inst))
    r = plant.CalcRelativeTransform(ctx, body.body_frame(), plant.GetFrameByName("coupler_pivot_rear", inst))
    return f.translation()[0], r.translation()[0]


def body_inertia(M, cg_shift, scale, source=None, section="car"):
    """The car body's SpatialInertia M (about its body origin) with its CG moved up by cg_shift (m) and its
    central roll, pitch and yaw moments times scale (thesis 3.2.4: the shake test's CG height and inertias against
    Table 3-2's); the products of inertia are kept. InputError (naming the scale keys) if the scaled moments are
    not a physical rigid body's (each at most the sum of the other two)."""
    if cg_shift == 0.0 and tuple(scale) == (1.0, 1.0, 1.0):
        return M
    m = M.get_mass()
    p = M.get_com()
    I = M.CalcRotationalInertia().ShiftToCenterOfMass(m, p)
    moments = I.get_moments() * np.asarray(scale, float)
    axes = ("roll", "pitch", "yaw")
    for k in range(3):
        if moments[k] > (moments.sum() - moments[k]) * (1.0 + 1e-9):
            raise InputError(source, ", ".join(f"{section}.body_{a}_inertia_scale" for a in axes),
                             f"scaled {axes[k]} moment {moments[k] / (u.LBM * u.FT ** 2):.4g} lbm ft^2 exceeds the "
                             f"sum of the other two ({(moments.sum() - moments[k]) / (u.LBM * u.FT ** 2):.4g}): no "
                             f"rigid body has these inertias (scale roll, pitch and yaw together)")
    central = RotationalInertia(*moments, *I.get_products())
    return SpatialInertia.MakeFromCentralInertia(m, p + np.array([0.0, 0.0, cg_shift]), central)


def place_cars(plant, instances, params, source=None):
    """(cars, inertias): every body's SpatialInertia with the scenario's masses (unit inertias of the model kept,
    so an inertia scales with its mass, as Table 3-2 note 1 scaled the car body) and the car body frames placed
    nose to tail, couplers unloaded (x0 of car 1 = 0)."""
    cars, inertias = [], []
    x = 0.0
    for i, inst in enumerate(instances):
        c = params.masses_of(i + 1)
        body = plant.GetBodyByName("car_body", inst)
        masses = c.bodies()
        body_mass = c.total - sum(masses.values())
        masses["car_body"] = body_mass
        for name, m in masses.items():
            b = plant.GetBodyByName(name, inst)
            M = b.default_spatial_inertia()
            if name == "car_body":
                M = body_inertia(M, c.body_cg_shift, c.body_inertia_scale, source,
                                 "car" if i == 0 else "trailing_car")
            inertias.append((b, SpatialInertia(m, M.get_com(), M.get_unit_inertia())))
        if i > 0:
            _, rear_prev = _pivots(plant, instances[i - 1])
            front_this, _ = _pivots(plant, inst)
            x = x + rear_prev - front_this - params.coupler.pin_length
        cars.append(CarInfo(position=i + 1, instance=inst, body=body, mass=c.total, body_mass=body_mass, x0=x,
                            kind=KINDS[0] if i == 0 else KINDS[1]))
    return cars, inertias


def coupled_end_gap(plant, lead, trail, pin_length):
    """Gap (m) between the lead car's rear face and the trailing car's front face when coupled at rest (the car
    models' geometry)."""
    ctx = plant.CreateDefaultContext()

    def x_of(inst, frame):
        body = plant.GetBodyByName("car_body", inst)
        return plant.CalcRelativeTransform(ctx, body.body_frame(), plant.GetFrameByName(frame, inst)).translation()[0]
    return pin_length - (x_of(lead, "coupler_pivot_rear") - x_of(lead, "rear_face")) - \
        (x_of(trail, "front_face") - x_of(trail, "coupler_pivot_front"))


def vehicle_trucks(plant, inst, prefix, pin_dz=0.0, reversed=False, frame=None):
    """One vehicle's trucks for the suspension (name, frames, pin_dz) and its wheel/rail contacts (name, wheel frame,
    rail y), named PREFIX_TRUCK[_AXLE_SIDE]; pin_dz (m): the centre pins' height above the models' pin frames;
    reversed: the vehicle faces backwards, so its left wheels run on the right rail; frame(name, instance): the
    frame lookup (default plant.GetFrameByName; model.builder.BuildParts.frame, for a hook's replacements)."""
    lookup = frame or plant.GetFrameByName
    trucks, contacts = [], []
    for t in TRUCKS:
        name = f"{prefix}_{t}"
        trucks.append(dict(
            name=name,
            body_frames=[lookup(f"{t}_susp_{s}_body", inst) for s in ("left", "right")],
            truck_frames=[lookup(f"{t}_susp_{s}_truck", inst) for s in ("left", "right")],
            pin_body=lookup(f"{t}_pin_body", inst),
            pin_truck=lookup(f"{t}_pin_truck", inst), pin_dz=pin_dz))
        for axle in ("lead", "trail"):
            for side, y in (("left", RAIL_HALF_GAUGE), ("right", -RAIL_HALF_GAUGE)):
                contacts.append((f"{name}_{axle}_{side}", plant.GetFrameByName(f"{t}_wheel_{axle}_{side}", inst),
                                 -y if reversed else y))
    return trucks, contacts


def truck_elements(plant, cars, pin_dz=0.0, frame=None):
    """The suspension's trucks and the wheel/rail contacts of every car (`vehicle_trucks`, named carN_TRUCK)."""
    trucks, contacts = [], []
    for car in cars:
        t, c = vehicle_trucks(plant, car.instance, f"car{car.position}", pin_dz, frame=frame)
        trucks += t
        contacts += c
    return trucks, contacts
