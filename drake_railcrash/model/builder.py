"""The consist diagram, built in steps: add the cars, add the force elements, connect them, add the loggers, build.

`make_consist_diagram(scenario)` returns a Model (diagram, plant, loggers, force elements, cars, the typed
parameters, the rest state). Every force element (model.forces) reads the plant state and writes generalised forces
into one Adder feeding the plant; each element's generalized_force and diagnostics ports are logged at the log
period. The consist starts in static equilibrium on its suspension (model.equilibrium), solved before the wall is
placed, `simulation.gap_ft` short of the coupler sphere.

Hooks (`ModelHook`) change the model without the builder knowing them: `pre_finalize` may add bodies and joints,
`pre_build` may change the masses and return force elements. The scenario's own options that need them (car body
flexibility) are hooks of the model package; attribution effects bring their own.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, LogVectorOutput

from drake_railcrash import units as u
from drake_railcrash.config.parameters import SDF_PIN_HEIGHT_FT, ImpactParams, ModelParameters
from drake_railcrash.errors import InputError
from drake_railcrash.model import cars as carlib
from drake_railcrash.model.forces.coupler import Couplers
from drake_railcrash.model.forces.base import ForceElement
from drake_railcrash.model.forces.crush import CrushSprings
from drake_railcrash.model.forces.draft_sill_lift import DraftSillLift
from drake_railcrash.model.forces.end_contact import EndContacts
from drake_railcrash.model.forces.suspension import SecondarySuspension
from drake_railcrash.model.forces.wall_impact import WallImpact
from drake_railcrash.model.forces.wheel_rail import WheelRail

CG_HEIGHT = 69.36 * u.IN
FLOOR_HEIGHT_FT, ROOF_HEIGHT_FT = 3.725, 12.7      # the car body extrusion (Appendix F)
FACE_FRAME_HEIGHT_FT = 7.725                      # the car models' front_face / rear_face frames (sdf/make_cars.py)


class ModelHook:
    """A change to the model the builder does not know. `parts` is the builder's BuildParts."""

    def pre_finalize(self, parts):
        """Before the plant is finalised: add bodies and joints (parts.plant, parts.instances)."""

    def pre_build(self, parts):
        """After the cars and the builder's own force laws exist, before the rest state is solved: may edit
        parts.inertias; returns {key: (force law, name)} to add to the diagram (model.forces.base.ForceLaw)."""
        return {}


@dataclass
class BuildParts:
    """What the builder has made so far, as the hooks see it."""
    builder: object
    plant: object
    scene_graph: object
    scenario: object
    params: ModelParameters
    instances: list = field(default_factory=list)
    cars: list = field(default_factory=list)
    inertias: list = field(default_factory=list)
    systems: dict = field(default_factory=dict)
    frames: dict = field(default_factory=dict)

    def frame(self, name, instance):
        """The model frame `name` of `instance`, or the frame a hook put in its place (e.g. on another body)."""
        return self.frames.get((instance, name)) or self.plant.GetFrameByName(name, instance)


@dataclass
class Model:
    diagram: object
    plant: object
    scene_graph: object
    loggers: dict                 # {element key: {"generalized_force": logger, "diagnostics": logger}, "state": logger}
    systems: dict                 # {element key: force element}, in the Adder's order
    cars: list
    scenario: object
    params: ModelParameters
    impact: ImpactParams
    wall_centre: np.ndarray       # m, world: the coupler sphere's wall sphere
    wall_centres: np.ndarray      # (n, 3) m, each contact sphere's wall sphere
    total_mass: float
    inertias: list
    x_rest: np.ndarray            # plant positions at static equilibrium
    meshcat: object = None
    visualizer: object = None


def default_hooks(params):
    """The hooks the scenario itself asks for."""
    hooks = []
    if params.flexibility.enabled:
        from drake_railcrash.model.flexibility import CarbodyFlexibility
        hooks.append(CarbodyFlexibility(params.flexibility))
    return hooks


class ConsistBuilder:
    """Builds a Model from a scenario in the steps of the module docstring."""

    def __init__(self, scenario, hooks=(), meshcat=None):
        self.params = ModelParameters.from_scenario(scenario)
        self.hooks = default_hooks(self.params) + list(hooks)
        self.meshcat = meshcat
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=self.params.simulation.time_step),
                                               builder)
        self.parts = BuildParts(builder=builder, plant=plant, scene_graph=scene_graph, scenario=scenario,
                                params=self.params)
        self.impact = None
        self.wall_centre = None
        self.x_rest = None

    def add_cars(self):
        p = self.parts
        p.instances, files = carlib.load_cars(p.plant, p.scenario)
        carlib.add_scenery(p.plant, self.params.consist.cars)
        p.plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -u.G0])
        for h in self.hooks:
            h.pre_finalize(p)
        p.plant.Finalize()
        carlib.check_cars(p.plant, p.instances, files)
        p.cars, p.inertias = carlib.place_cars(p.plant, p.instances, self.params, p.scenario.source)

    def add_force_elements(self):
        p, prm = self.parts, self.params
        plant, b = p.plant, p.builder
        own = {"crush": (CrushSprings(plant, p.instances[0], prm.crush, prm.simulation.time_step), "crush_springs")}
        trucks, contacts = carlib.truck_elements(plant, p.cars,
                                                 prm.suspension.centre_pin_height - SDF_PIN_HEIGHT_FT * u.FT, p.frame)
        own["suspension"] = (SecondarySuspension(plant, trucks, prm.suspension), "secondary_suspension")
        own["wheel_rail"] = (WheelRail(plant, contacts, prm.wheel_rail), "wheel_rail")
        if len(p.cars) > 1:
            joints = [(p.frame("coupler_pivot_rear", a.instance), p.frame("coupler_pivot_front", c.instance))
                      for a, c in zip(p.cars, p.cars[1:])]
            own["coupler"] = (Couplers(plant, joints, prm.coupler), "couplers")
            if prm.end_contact.enabled:
                own["end_contact"] = (self._end_contacts(), "end_contacts")
        added = {}
        for h in self.hooks:
            added.update(h.pre_build(p))
        self.x_rest = self._rest_state([s for s, _ in list(own.values()) + list(added.values())])
        self.impact = ImpactParams.from_scenario(p.scenario)
        frames = [plant.GetFrameByName(s.frame, p.instances[0]) for s in self.impact.spheres]
        self.wall_centres = self._wall_centres(frames)
        self.wall_centre = self.wall_centres[0]
        masses = self._tangential_masses(frames) if any(s.friction for s in self.impact.spheres) else None
        order = {"crush": own["crush"],
                 "impact": (WallImpact(plant, self.impact.spheres, frames, self.wall_centres,
                                       prm.simulation.time_step, masses,
                                       prm.simulation.time_step or prm.simulation.max_step), "wall_impact")}
        order.update({k: own[k] for k in ("suspension", "wheel_rail", "coupler", "end_contact") if k in own})
        if prm.perturbation.vertical_force_factor != 0.0:
            lift = DraftSillLift(plant, plant.GetFrameByName("coupler_front", p.instances[0]),
                                 prm.perturbation.vertical_force_factor, order["impact"][0])
            order["lift"] = (lift, "draft_sill_lift")
        order.update(added)
        for key, (law, name) in order.items():
            p.systems[key] = b.AddSystem(ForceElement(law, name))

    def connect(self):
        p = self.parts
        nv = p.plant.num_velocities()
        adder = p.builder.AddSystem(Adder(len(p.systems), nv))
        for k, system in enumerate(p.systems.values()):
            p.builder.Connect(p.plant.get_state_output_port(), system.GetInputPort("state"))
            p.builder.Connect(system.GetOutputPort("generalized_force"), adder.get_input_port(k))
        if "lift" in p.systems:
            p.builder.Connect(p.systems["impact"].GetOutputPort("diagnostics"),
                              p.systems["lift"].GetInputPort("impact_diagnostics"))
        p.builder.Connect(adder.get_output_port(), p.plant.get_applied_generalized_force_input_port())

    def add_loggers(self):
        p = self.parts
        period = self.params.simulation.log_period
        self.loggers = {key: {port: LogVectorOutput(s.GetOutputPort(port), p.builder, period)
                              for port in ("generalized_force", "diagnostics")} for key, s in p.systems.items()}
        self.loggers["state"] = LogVectorOutput(p.plant.get_state_output_port(), p.builder, period)
        self.visualizer = None
        if self.meshcat is not None:
            from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
            self.visualizer = MeshcatVisualizer.AddToBuilder(
                p.builder, p.scene_graph, self.meshcat,
                MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / 240))

    def build(self):
        p = self.parts
        diagram = p.builder.Build()
        diagram.set_name(f"railcrash_{len(p.cars)}car")
        return Model(diagram=diagram, plant=p.plant, scene_graph=p.scene_graph, loggers=self.loggers,
                     systems=p.systems, cars=p.cars, scenario=p.scenario, params=self.params, impact=self.impact,
                     wall_centre=self.wall_centre, wall_centres=self.wall_centres, total_mass=sum(c.mass for c in p.cars), inertias=p.inertias,
                     x_rest=self.x_rest, meshcat=self.meshcat, visualizer=self.visualizer)

    # ---- helpers

    def _rest_state(self, forces):
        """Plant positions at static equilibrium with `forces` (the wall is not touched)."""
        from drake_railcrash.model.equilibrium import static_equilibrium
        p = self.parts
        plant = p.plant
        pc = plant.CreateDefaultContext()
        apply_inertias(p.inertias, pc)
        for car in p.cars:
            for name in ("car_body", *carlib.TRUCKS):
                body = plant.GetBodyByName(name, car.instance)
                X = plant.GetFreeBodyPose(pc, body)
                plant.SetFreeBodyPose(pc, body, RigidTransform(X.rotation(), X.translation() + [car.x0, 0, 0]))
        static_equilibrium(plant, pc, forces, p.cars[0].body)
        return plant.GetPositions(pc).copy()

    def _tangential_masses(self, frames):
        """Each wall sphere's apparent mass (2 x 2, kg) for a force in the wall plane (world y, z) at rest,
        (J M^-1 J^T)^-1 with J its centre's y, z velocity rows: what the wall friction's bond holds."""
        from drake_railcrash.model.kinematics import PointSet
        p = self.parts
        plant = p.plant
        pc = plant.CreateDefaultContext()
        apply_inertias(p.inertias, pc)
        plant.SetPositions(pc, self.x_rest)
        m_inv = np.linalg.inv(plant.CalcMassMatrix(pc))
        spheres = self.impact.spheres
        points = PointSet(plant, frames, [s.offset for s in spheres])
        points.kinematics(np.concatenate([self.x_rest, np.zeros(plant.num_velocities())]).tolist())
        out = []
        for j in range(len(spheres)):
            rows = []
            for axis in ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
                rows.append(points.forces([axis if i == j else (0.0, 0.0, 0.0) for i in range(len(spheres))]))
            jac = np.array(rows)
            out.append(np.linalg.inv(jac @ m_inv @ jac.T))
        return out

    def _wall_centres(self, frames):
        """Each sphere's wall sphere centre. The coupler's is placed `gap` ahead of the coupler sphere at rest: at
        the sphere's height when the wall follows it (a flat wall wherever the contact is), else at the wall height;
        laterally at the contact's offset (impact.contact_lateral_ft), so that a sphere moved by sphere_lateral_ft
        alone meets it off its centre line and the force turns. A level wall (wall_follows_sphere) is a plane for
        every contact: each further sphere meets a wall sphere centred at its own height and lateral position at
        rest, in the same plane; a wall centre at a fixed height is one sphere for all."""
        from drake_railcrash.model.kinematics import PointSet
        p, wall = self.parts, self.impact.wall
        x = np.concatenate([self.x_rest, np.zeros(p.plant.num_velocities())])
        points = PointSet(p.plant, frames, [s.offset for s in self.impact.spheres]).evaluate(x)[0]
        sphere = points[0]
        x1 = self.impact.spheres[0].contact_distance + self.params.simulation.gap
        wall_z = sphere[2] if wall.follows_sphere else wall.height
        wall_y = wall.contact_lateral
        dz, dy = sphere[2] - wall_z, sphere[1] - wall_y
        if x1 ** 2 <= dy ** 2 + dz ** 2:
            key = ("impact.sphere_height_ft" if abs(dz) >= abs(dy) else
                   "impact.sphere_lateral_ft")
            raise InputError(p.scenario.source, key,
                             f"sphere offset from the wall centre ({np.hypot(dy, dz) / u.FT:.3g} ft: lateral "
                             f"{dy / u.FT:.3g}, vertical {dz / u.FT:.3g}) exceeds the radii ({x1 / u.FT:.3g} ft)")
        centre = np.array([sphere[0] + np.sqrt(x1 ** 2 - dy ** 2 - dz ** 2), wall_y, wall_z])
        out = [centre]
        for point in points[1:]:
            c = centre.copy()
            if wall.follows_sphere:
                c[1], c[2] = point[1], point[2]
            out.append(c)
        return np.array(out)

    def _end_contacts(self):
        """End-to-end contact of every coupled joint (model.forces.end_contact): contact points across each end
        face (every 2.5 ft of the 10 ft width: a yawed face crossing the other within its width always puts one of
        them through it) at the underframe and the roof line, the faces `end_contact.gap_ft` apart at rest."""
        p, ec = self.parts, self.params.end_contact
        plant = p.plant
        faces = [(p.frame("rear_face", a.instance), p.frame("front_face", c.instance))
                 for a, c in zip(p.cars, p.cars[1:])]
        z_floor, z_roof = (FLOOR_HEIGHT_FT - FACE_FRAME_HEIGHT_FT) * u.FT, (ROOF_HEIGHT_FT - FACE_FRAME_HEIGHT_FT) * u.FT
        points = [(y, z) for y in np.linspace(-ec.half_width, ec.half_width, 5) for z in (z_floor, z_roof)]
        recess = 0.0
        if ec.gap is not None:
            g0 = carlib.coupled_end_gap(plant, p.cars[0].instance, p.cars[1].instance, self.params.coupler.pin_length)
            recess = 0.5 * (ec.gap - g0)
        return EndContacts(plant, faces, points, ec, z_floor - 0.5 * u.FT, z_roof + 0.5 * u.FT, recess)


def make_consist_diagram(scenario, meshcat=None, hooks=()):
    """Builds the consist diagram for `scenario` (config.scenario.Scenario). Returns a Model."""
    b = ConsistBuilder(scenario, hooks, meshcat)
    b.add_cars()
    b.add_force_elements()
    b.connect()
    b.add_loggers()
    return b.build()


def apply_inertias(inertias, plant_context):
    """Writes [(body, SpatialInertia)] into a plant context."""
    for body, M in inertias:
        body.SetSpatialInertiaInBodyFrame(plant_context, M)


def apply_parameters(model, plant_context):
    """Writes the scenario's masses (car body mass so the car weighs its total; unit inertias kept, so the
    inertia scales with the mass as Table 3-2 note 1 did) into a plant context."""
    apply_inertias(model.inertias, plant_context)


def release_model(model):
    """Frees a finished model's diagram: pydrake 1.51 keeps a Diagram holding Python LeafSystems alive through a
    reference cycle that passes through C++ ownership (drake issues #23161, #24162), 2.6 MB per run. Dropping the
    internal peer links lets it go. Only for a model nothing will use again (study cases)."""
    for system in model.diagram.GetSystems():
        system.__dict__.pop("_pydrake_internal_ref_cycle_peers", None)
    model.diagram.__dict__.pop("_pydrake_internal_ref_cycle_peers", None)
