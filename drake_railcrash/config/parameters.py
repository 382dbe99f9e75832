"""The model's parameters in SI, one typed dataclass per element, each built from the scenario in one place.

A scenario key carries its US customary unit in its name (`suspension.vertical_stiffness_lbf_per_ft`); the field
it feeds has the same stem and is SI (`SuspensionParams.vertical_stiffness`, N/m). Every conversion is written out
below, once, so a key and its SI field can each be found from the other with grep. Force elements receive these
dataclasses and nothing else of the scenario.
"""
from __future__ import annotations

from dataclasses import dataclass

from drake_railcrash import units as u
from drake_railcrash.config.curves import DraftGearCurve, load_curve, load_draft_gear_curve
from drake_railcrash.errors import InputError

SPRINGS = ("draft_sill", "side_sill_left", "side_sill_right", "roof_sill_left", "roof_sill_right")
SDF_SPHERE_HEIGHT_FT = 3.725       # the coupler sphere's centre in the car model (sdf/make_cars.py)
SDF_PIN_HEIGHT_FT = 2.75           # the centre pin frames' height above the rail in the car model (H_PIN)


def _curve_kind(spring):
    return "draft_sill" if spring == "draft_sill" else spring.rsplit("_", 1)[0]


@dataclass(frozen=True)
class SimulationParams:
    duration: float          # s
    time_step: float         # s (0 for a continuous integrator)
    integrator: str
    accuracy: float
    max_step: float          # s
    log_period: float        # s
    gap: float               # m, coupler sphere to wall at t = 0
    energy_check: bool
    energy_tolerance: float

    @classmethod
    def from_scenario(cls, sc):
        s = sc.simulation
        dt = s.time_step_s if s.integrator == "discrete" else 0.0
        log = s.log_period_s if s.log_period_s > 0 else (dt if dt > 0 else s.max_step_s)
        return cls(duration=s.duration_s, time_step=dt, integrator=s.integrator, accuracy=s.accuracy,
                   max_step=s.max_step_s, log_period=log, gap=s.gap_ft * u.FT, energy_check=s.energy_check,
                   energy_tolerance=s.energy_tolerance)


@dataclass(frozen=True)
class ConsistParams:
    cars: int
    speed: float             # m/s, the impacting car (and the consist unless trailing_speed is set)
    trailing_speed: float    # m/s, cars 2..N

    @classmethod
    def from_scenario(cls, sc):
        c = sc.consist
        v = c.speed_mph * u.MPH
        return cls(cars=c.cars, speed=v, trailing_speed=c.trailing_speed_mph * u.MPH if c.trailing_speed_mph >= 0
                   else v)

    def speed_of(self, position):
        return self.speed if position == 1 else self.trailing_speed


@dataclass(frozen=True)
class CarMasses:
    """A car's masses (kg, Table 3-2); the car body takes what the others leave of the weighed total."""
    total: float
    truck: float
    front_coupler: float
    rear_coupler: float
    end_plate: float | None  # None: no end plate (trailing car)
    body_cg_shift: float = 0.0                        # m, the car body's CG moved up from the car model's
    body_inertia_scale: tuple = (1.0, 1.0, 1.0)       # roll, pitch, yaw inertia about the CG x these

    @classmethod
    def impacting(cls, sc):
        c = sc.car
        return cls(total=c.total_mass_lbm * u.LBM, truck=c.truck_mass_lbm * u.LBM,
                   front_coupler=c.front_coupler_mass_lbm * u.LBM, rear_coupler=c.rear_coupler_mass_lbm * u.LBM,
                   end_plate=c.end_plate_mass_lbm * u.LBM, **cls._body(c))

    @classmethod
    def trailing(cls, sc):
        c = sc.trailing_car
        return cls(total=c.total_mass_lbm * u.LBM, truck=c.truck_mass_lbm * u.LBM,
                   front_coupler=c.front_coupler_mass_lbm * u.LBM, rear_coupler=c.rear_coupler_mass_lbm * u.LBM,
                   end_plate=None, **cls._body(c))

    @staticmethod
    def _body(c):
        return {"body_cg_shift": c.body_cg_shift_in * u.IN,
                "body_inertia_scale": (c.body_roll_inertia_scale, c.body_pitch_inertia_scale,
                                       c.body_yaw_inertia_scale)}

    def bodies(self):
        """{link name: mass} of every body but the car body."""
        out = {"truck_front": self.truck, "truck_rear": self.truck, "coupler_front": self.front_coupler,
               "coupler_rear": self.rear_coupler}
        if self.end_plate is not None:
            out["end_plate"] = self.end_plate
        return out


@dataclass(frozen=True)
class ContactSphere:
    """One car sphere against the wall sphere (ADAMS IMPACT, thesis 3.2.1, Appendix F F_impact)."""
    name: str
    frame: str               # car model frame the sphere is fixed to
    offset: tuple            # m, sphere centre in that frame
    contact_distance: float  # m, x1 = R_wall + R_sphere
    stiffness: float         # N/m^e
    exponent: float
    damping: float           # N s/m, c_max
    penetration: float       # m, d: depth of full damping
    friction: float
    pushback: tuple | None = None   # (force N, travel m): the sphere rides on a push-back slider (front_face)


@dataclass(frozen=True)
class WallParams:
    radius: float            # m
    follows_sphere: bool     # wall centre at the coupler sphere's height
    height: float            # m above rail, when not following
    sphere_radius: float     # m, the coupler sphere
    sphere_height: float     # m above rail
    sphere_lateral: float    # m, + left, the coupler sphere alone
    contact_lateral: float = 0.0   # m, + left, the coupler sphere and its wall sphere together


def impact_stiffness_si(k_us, exponent):
    """ADAMS IMPACT stiffness in the model's units (lbf/ft^e with x in ft, the thesis's 'lb/ft') to N/m^e."""
    return k_us * u.LBF / u.FT ** exponent


@dataclass(frozen=True)
class ImpactParams:
    wall: WallParams
    spheres: tuple           # ContactSphere, the coupler sphere first

    @classmethod
    def from_scenario(cls, sc):
        """The coupler sphere; with front_face enabled it rides on a push-back slider, and a face sphere on the end
        plate sits `protrusion` behind it at the face height (model.forces.wall_impact)."""
        im = sc.impact
        e = im.exponent
        wall = WallParams(radius=im.wall_radius_ft * u.FT, follows_sphere=im.wall_follows_sphere,
                          height=im.wall_height_ft * u.FT, sphere_radius=im.sphere_radius_ft * u.FT,
                          sphere_height=im.sphere_height_ft * u.FT, sphere_lateral=im.sphere_lateral_ft * u.FT,
                          contact_lateral=im.contact_lateral_ft * u.FT)
        common = dict(exponent=e, damping=im.damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                      penetration=im.penetration_ft * u.FT, friction=im.friction)
        coupler = dict(name="coupler", frame="coupler_sphere",
                       offset=(0.0, wall.sphere_lateral + wall.contact_lateral,
                               wall.sphere_height - SDF_SPHERE_HEIGHT_FT * u.FT),
                       contact_distance=wall.radius + wall.sphere_radius,
                       stiffness=impact_stiffness_si(im.stiffness_lbf_per_ft, e), **common)
        if not sc.front_face.enabled:
            return cls(wall=wall, spheres=(ContactSphere(**coupler),))
        ff = FrontFaceParams.from_scenario(sc)
        if ff.pushback_travel < ff.protrusion:
            raise InputError(sc.source, "front_face.pushback_travel_ft",
                             f"{sc.front_face.pushback_travel_ft:g} ft is less than the protrusion "
                             f"({sc.front_face.protrusion_ft:g} ft): the face could never reach the wall")
        face = ContactSphere(name="front_face", frame="coupler_sphere",
                             offset=((wall.sphere_radius - ff.radius) - ff.protrusion, 0.0,
                                     ff.height - SDF_SPHERE_HEIGHT_FT * u.FT),
                             contact_distance=wall.radius + ff.radius,
                             stiffness=impact_stiffness_si(sc.front_face.stiffness_lbf_per_ft, e), **common)
        return cls(wall=wall, spheres=(ContactSphere(**coupler, pushback=(ff.pushback_force, ff.pushback_travel)),
                                       face))


@dataclass(frozen=True)
class FrontFaceParams:
    """Coupler push-back and the face contact on the end plate (thesis 3.2.2, 4.2, 5.3, 7.2)."""
    height: float            # m above rail, the face sphere's centre
    radius: float            # m
    protrusion: float        # m, the coupler sphere's front ahead of the face sphere's front
    pushback_force: float    # N
    pushback_travel: float   # m

    @classmethod
    def from_scenario(cls, sc):
        f = sc.front_face
        return cls(height=f.height_ft * u.FT, radius=f.radius_ft * u.FT, protrusion=f.protrusion_ft * u.FT,
                   pushback_force=f.pushback_force_lbf * u.LBF, pushback_travel=f.pushback_travel_ft * u.FT)


@dataclass(frozen=True)
class StrainRate:
    coefficient: float       # c of 1 + c (rate / reference)^p
    reference: float         # m/s
    exponent: float


@dataclass(frozen=True)
class CrushParams:
    curves: tuple            # CrushCurve per spring, in SPRINGS order
    rate: StrainRate | None
    bolster_crush: float     # m
    elastic_damping: float = 0.0   # N s/m, on the end plate's motion along the springs' elastic lines

    @classmethod
    def from_scenario(cls, sc):
        c = sc.crush
        k_e = c.unload_stiffness_lbf_per_ft * u.LBF_PER_FT
        curves = []
        for name in SPRINGS:
            kind = _curve_kind(name)
            tension = c.draft_sill_tension_lbf * u.LBF if name == "draft_sill" else 0.0
            curve = load_curve(sc.curve_path(kind), name, k_elastic=k_e, scale=getattr(c, f"{kind}_scale"),
                               tension=tension)
            if curve.k_elastic < curve.steepest_slope * (1 - 1e-9):
                raise InputError(sc.source, "crush.unload_stiffness_lbf_per_ft",
                                 f"{c.unload_stiffness_lbf_per_ft:g} lbf/ft is below the steepest loading slope of "
                                 f"{curve.name} ({curve.steepest_slope / u.LBF_PER_FT:.4g} lbf/ft): the elastic line "
                                 "would rise above the loading curve")
            curves.append(curve)
        rate = None
        if c.rate_coefficient_s > 0:
            rate = StrainRate(coefficient=c.rate_coefficient_s, reference=c.rate_reference_ft_s * u.FT,
                              exponent=c.rate_exponent)
        return cls(curves=tuple(curves), rate=rate, bolster_crush=c.bolster_crush_ft * u.FT,
                   elastic_damping=c.elastic_damping_lbf_s_per_ft * u.LBF_S_PER_FT)


@dataclass(frozen=True)
class SuspensionParams:
    """Secondary suspension, per side element (vertical) and per truck (lateral, centre pin), Appendix F."""
    vertical_stiffness: float     # N/m, v_trkstiff x scale
    bump_stiffness: float         # N/m
    free_length: float            # m
    bump_start: float             # m of compression
    bump_full: float              # m of compression
    vertical_damping: float       # N s/m, x scale
    damping_depth: float          # m
    extension_stop: float         # m past the free length
    extension_stiffness: float    # N/m
    lateral_stiffness: float      # N/m per truck
    lateral_damping: float        # N s/m per truck
    longitudinal_stiffness: float  # N/m, centre pin
    longitudinal_damping: float   # N s/m, centre pin
    centre_pin_height: float      # m above rail

    @classmethod
    def from_scenario(cls, sc):
        s = sc.suspension
        return cls(vertical_stiffness=s.vertical_stiffness_lbf_per_ft * u.LBF_PER_FT * s.vertical_stiffness_scale,
                   bump_stiffness=s.bump_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   free_length=s.free_length_ft * u.FT, bump_start=s.bump_start_ft * u.FT,
                   bump_full=s.bump_full_ft * u.FT,
                   vertical_damping=s.vertical_damping_lbf_s_per_ft * u.LBF_S_PER_FT * s.vertical_damping_scale,
                   damping_depth=s.damping_depth_ft * u.FT, extension_stop=s.extension_stop_ft * u.FT,
                   extension_stiffness=s.extension_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   lateral_stiffness=s.lateral_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   lateral_damping=s.lateral_damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                   longitudinal_stiffness=s.longitudinal_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   longitudinal_damping=s.longitudinal_damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                   centre_pin_height=s.centre_pin_height_ft * u.FT)


@dataclass(frozen=True)
class WheelRailParams:
    """Wheel/rail element per truck and rail (Appendix F F_TRUCK_DI)."""
    vertical_stiffness: float     # N/m per rail
    vertical_damping: float       # N s/m per rail
    free_length: float            # m
    damping_depth: float          # m
    flange_clearance: float       # m
    flange_fade: float            # m: the friction fades out over clearance to clearance + fade
    flange_law: str               # model.forces.wheel_rail.LAWS
    flange_stiffness: float       # N/m per rail
    lateral_friction: float
    longitudinal_friction: float
    slip_velocity: float          # m/s

    @classmethod
    def from_scenario(cls, sc):
        w = sc.wheel_rail
        return cls(vertical_stiffness=w.vertical_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   vertical_damping=w.vertical_damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                   free_length=w.free_length_ft * u.FT, damping_depth=w.damping_depth_ft * u.FT,
                   flange_clearance=w.flange_clearance_ft * u.FT, flange_fade=w.flange_fade_ft * u.FT,
                   flange_law=w.flange_law, flange_stiffness=w.flange_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   lateral_friction=w.lateral_friction, longitudinal_friction=w.longitudinal_friction,
                   slip_velocity=w.slip_velocity_ft_s * u.FT)


@dataclass(frozen=True)
class CouplerParams:
    """Coupler pin and draft gears (thesis 3.2.4, 6.3.2); gear values are per gear."""
    pin_length: float             # m
    slack: float                  # m
    stiffness: float              # N/m
    travel: float                 # m
    solid_stiffness: float        # N/m
    damping: float                # N s/m
    tension_stiffness: float      # N/m
    curve: DraftGearCurve | None
    carrier_capacity: float = 0.0   # N, coupler carriers (0: none; a collision's [collision] keys set them)
    carrier_stiffness: float = 0.0  # N/m

    @classmethod
    def from_scenario(cls, sc):
        c = sc.coupler
        k_solid = c.solid_stiffness_lbf_per_ft * u.LBF_PER_FT
        curve = load_draft_gear_curve(sc.curve_path("curve", "coupler"), k_solid) if c.curve else None
        return cls(pin_length=c.pin_length_ft * u.FT, slack=c.slack_in * u.IN,
                   stiffness=c.stiffness_lbf_per_ft * u.LBF_PER_FT, travel=c.travel_in * u.IN,
                   solid_stiffness=k_solid, damping=c.damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                   tension_stiffness=c.tension_stiffness_lbf_per_ft * u.LBF_PER_FT, curve=curve)


@dataclass(frozen=True)
class EndContactParams:
    """Contact between the ends of coupled cars (thesis 6.3.2; model.forces.end_contact)."""
    enabled: bool
    stiffness: float         # N/m^e
    exponent: float
    damping: float           # N s/m
    penetration: float       # m
    friction: float
    half_width: float        # m
    gap: float | None        # m between the faces at rest; None: the car models' geometry

    @classmethod
    def from_scenario(cls, sc):
        e = sc.end_contact
        return cls(enabled=e.enabled, stiffness=impact_stiffness_si(e.stiffness_lbf_per_ft, e.exponent),
                   exponent=e.exponent, damping=e.damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                   penetration=e.penetration_ft * u.FT, friction=e.friction, half_width=e.half_width_ft * u.FT,
                   gap=e.gap_ft * u.FT if e.gap_ft >= 0 else None)


@dataclass(frozen=True)
class FlexibilityParams:
    enabled: bool
    frequency: float         # Hz
    damping_ratio: float
    front_fraction: float
    segments: int

    @classmethod
    def from_scenario(cls, sc):
        f = sc.flexibility
        return cls(enabled=f.enabled, frequency=f.frequency_hz, damping_ratio=f.damping_ratio,
                   front_fraction=f.front_fraction, segments=f.segments)


@dataclass(frozen=True)
class PerturbationParams:
    vertical_force_factor: float

    @classmethod
    def from_scenario(cls, sc):
        return cls(vertical_force_factor=sc.perturbation.vertical_force_factor)


@dataclass(frozen=True)
class ModelParameters:
    """Everything the model needs from a scenario, SI (`from_scenario`)."""
    simulation: SimulationParams
    consist: ConsistParams
    car: CarMasses
    trailing_car: CarMasses
    crush: CrushParams
    suspension: SuspensionParams
    wheel_rail: WheelRailParams
    coupler: CouplerParams
    end_contact: EndContactParams
    flexibility: FlexibilityParams
    perturbation: PerturbationParams

    @classmethod
    def from_scenario(cls, sc):
        return cls(simulation=SimulationParams.from_scenario(sc), consist=ConsistParams.from_scenario(sc),
                   car=CarMasses.impacting(sc), trailing_car=CarMasses.trailing(sc),
                   crush=CrushParams.from_scenario(sc), suspension=SuspensionParams.from_scenario(sc),
                   wheel_rail=WheelRailParams.from_scenario(sc), coupler=CouplerParams.from_scenario(sc),
                   end_contact=EndContactParams.from_scenario(sc),
                   flexibility=FlexibilityParams.from_scenario(sc),
                   perturbation=PerturbationParams.from_scenario(sc))

    def masses_of(self, position):
        return self.car if position == 1 else self.trailing_car


def test_conditions(sc):
    """What a test of the scenario states: consist size, speeds (m/s) and masses (kg), car 1 first (a collision:
    config.collision.collision_conditions, the moving consist's vehicles first)."""
    if sc.collision.enabled:
        from drake_railcrash.config.collision import collision_conditions
        return collision_conditions(sc)
    cp = ConsistParams.from_scenario(sc)
    return {"cars": cp.cars, "speeds_mps": [cp.speed] + [cp.trailing_speed] * (cp.cars - 1),
            "masses_kg": [CarMasses.impacting(sc).total] + [CarMasses.trailing(sc).total] * (cp.cars - 1)}
