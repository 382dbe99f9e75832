"""Scenarios: every parameter of a run, loaded from TOML (data only), overridable by dotted key.

Keys carry their unit in their name (speed_mph, stiffness_lbf_per_ft, ...), in the thesis's US customary units;
config.parameters converts them, once and explicitly, to the SI dataclasses the model uses. An unknown key, a wrong
type or an impossible value raises InputError naming the file and the key. No pydrake here.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from importlib import resources
from dataclasses import dataclass, field, fields
from pathlib import Path

from drake_railcrash.errors import InputError

CONFIG_DIR = Path(str(resources.files("drake_railcrash.config")))
SCENARIO_DIR = CONFIG_DIR / "scenarios"
DATA_DIR = CONFIG_DIR / "data"

def _meta(lo=None, hi=None, lo_open=False, choices=None, doc=""):
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "doc": doc}


def f(default, lo=None, hi=None, lo_open=False, choices=None, doc=""):
    return field(default=default, metadata=_meta(lo, hi, lo_open, choices, doc))


def names(default, choices=None, doc=""):
    """A list of strings (TOML array), each one of `choices` if given."""
    return field(default_factory=lambda: list(default), metadata=_meta(choices=choices, doc=doc))


@dataclass
class Simulation:
    duration_s: float = f(0.5, lo=0.0, lo_open=True, doc="simulated time")
    time_step_s: float = f(2.0e-4, lo=0.0, hi=0.01, lo_open=True, doc="discrete plant step (0 with a continuous integrator)")
    integrator: str = f("discrete", choices=("discrete", "runge_kutta2", "runge_kutta3", "runge_kutta5",
                                             "radau3", "implicit_euler", "semi_explicit_euler"))
    accuracy: float = f(1.0e-4, lo=0.0, lo_open=True, doc="integrator accuracy (continuous only)")
    max_step_s: float = f(1.0e-4, lo=0.0, lo_open=True, doc="continuous integrator max step")
    log_period_s: float = f(0.0, lo=0.0, doc="logging period (>= time step); 0: every time step (the energy "
                            "balance is exact only then)")
    gap_ft: float = f(0.001, lo=0.0, doc="initial gap between coupler sphere and wall")
    energy_check: bool = f(True, doc="stop (exit 3) if the energy balance drifts by more than energy_tolerance")
    energy_tolerance: float = f(0.01, lo=0.0, lo_open=True, doc="fraction of initial kinetic energy")


@dataclass
class Consist:
    cars: int = f(1, lo=1, hi=64, doc="number of cars: one impacting car and cars-1 trailing cars")
    speed_mph: float = f(35.1, lo=0.0, hi=150.0, doc="impact speed of the whole consist")
    trailing_speed_mph: float = f(-1.0, doc="speed of trailing cars if >= 0 (momentum tests); -1: same")


@dataclass
class CarBody:
    """The car body's CG height and inertias against its car model's (thesis 3.2.4: the shake test's against
    Table 3-2's); every key of [car] and [trailing_car]."""
    body_cg_shift_in: float = f(0.0, lo=-36.0, hi=36.0, doc="car body CG moved up (+) from the car model's (69.36 "
                                "in above the rail in Table 3-2's model; the shake test put the test car's at 69.7 "
                                "to 76.7 in, 3.2.4)")
    body_roll_inertia_scale: float = f(1.0, lo=0.0, lo_open=True, hi=10.0, doc="car body roll inertia x this (1: "
                                       "the ADL model's of Table 3-2; the shake test measured ~1.5, 3.2.4)")
    body_pitch_inertia_scale: float = f(1.0, lo=0.0, lo_open=True, hi=10.0, doc="car body pitch inertia x this (as "
                                        "roll)")
    body_yaw_inertia_scale: float = f(1.0, lo=0.0, lo_open=True, hi=10.0, doc="car body yaw inertia x this (as "
                                      "roll)")


@dataclass
class Car(CarBody):
    """Impacting car (Table 3-2). The car body mass is set so the car weighs total_mass_lbm (Section 3.2.4 note 1)."""
    total_mass_lbm: float = f(74289.0, lo=0.0, lo_open=True, doc="weighed mass; car body mass = total - others")
    truck_mass_lbm: float = f(13700.0, lo=0.0, lo_open=True)
    end_plate_mass_lbm: float = f(2252.1833989491, lo=0.0, lo_open=True, doc="Cab_End (70 slug)")
    front_coupler_mass_lbm: float = f(3748.0, lo=0.0, lo_open=True)
    rear_coupler_mass_lbm: float = f(6000.0, lo=0.0, lo_open=True)
    sdf: str = f("", doc="car model file (SDF), absolute or beside the scenario file; empty: the packaged "
                         "impacting_car.sdf")


@dataclass
class TrailingCar(CarBody):
    total_mass_lbm: float = f(74289.0, lo=0.0, lo_open=True)
    truck_mass_lbm: float = f(13700.0, lo=0.0, lo_open=True)
    front_coupler_mass_lbm: float = f(3748.0, lo=0.0, lo_open=True)
    rear_coupler_mass_lbm: float = f(6000.0, lo=0.0, lo_open=True)
    sdf: str = f("", doc="car model file (SDF) of the trailing cars; empty: the packaged trailing_car.sdf")


@dataclass
class Impact:
    """ADAMS IMPACT sphere-to-sphere wall contact (Section 3.2.1, Appendix F F_impact)."""
    stiffness_lbf_per_ft: float = f(6.0e7, lo=0.0, lo_open=True, doc="k in lbf/ft^e (x in ft), the thesis's 'lb/ft'")
    exponent: float = f(1.2, lo=1.0, hi=3.0)
    damping_lbf_s_per_ft: float = f(2.0e4, lo=0.0)
    penetration_ft: float = f(9.842519685e-3, lo=0.0, lo_open=True, doc="d: depth of full damping (3 mm)")
    wall_radius_ft: float = f(100.0, lo=0.0, lo_open=True)
    sphere_radius_ft: float = f(0.5, lo=0.0, lo_open=True)
    sphere_height_ft: float = f(3.725, lo=0.0, hi=14.0, doc="coupler sphere centre above rail")
    sphere_lateral_ft: float = f(0.0, lo=-5.0, hi=5.0, doc="lateral offset of the coupler sphere (+ left) against "
                                 "the wall sphere on the track centre line: the force turns by about the offset "
                                 "over the radii (the thesis's perturbation of the force's direction, 6.3)")
    contact_lateral_ft: float = f(0.0, lo=-5.0, hi=5.0, doc="lateral offset of the first contact on the flat wall (+ "
                                  "left): the coupler sphere and its wall sphere together, so the force is normal "
                                  "to the wall at first contact (an eccentric impact: a yaw moment, no side force)")
    wall_follows_sphere: bool = f(True, doc="wall sphere centre at the coupler sphere's height: the wall acts as a "
                                  "flat plane whatever the contact height (Section 4.2)")
    wall_height_ft: float = f(3.725, lo=-100.0, hi=100.0, doc="wall sphere centre above rail, if not following")
    friction: float = f(0.0, lo=0.0, hi=2.0, doc="wall friction coefficient (Coulomb, sticking: model.forces.wall_impact)")


@dataclass
class FrontFace:
    """Coupler push-back and a front-face contact on the end plate (Sections 3.2.2, 4.2, 5.3, 7.2); off by default
    (the thesis model: the coupler sphere alone, welded to the end plate)."""
    enabled: bool = f(False, doc="coupler on a push-back slider, and a face sphere on the end plate")
    height_ft: float = f(7.725, lo=0.0, hi=14.0, doc="face sphere centre above rail: +4 ft over the coupler, "
                         "'approximately in the middle of the front face' (4.2)")
    radius_ft: float = f(0.5, lo=0.0, lo_open=True, doc="face sphere radius (as the coupler sphere)")
    protrusion_ft: float = f(1.0, lo=0.0, lo_open=True, hi=5.0, doc="coupler sphere front ahead of the face sphere "
                             "front: the coupler 'extends about a foot beyond the end of the car body' (3.2.2)")
    pushback_force_lbf: float = f(3.5e5, lo=0.0, lo_open=True, doc="force at which the coupler pushes back on the "
                                  "end plate (rigid below, constant while pushing back, no return): the coupler is "
                                  "pushed back into the car through the draft sill, whose crushing force past its "
                                  "initial buckling is 350,000 lb (Table 3-1, points E-F)")
    pushback_travel_ft: float = f(2.0, lo=0.0, lo_open=True, doc="push-back travel before the coupler is solid "
                                  "(>= protrusion); assumed")
    stiffness_lbf_per_ft: float = f(6.0e7, lo=0.0, lo_open=True, doc="face contact IMPACT k (as the coupler's)")


@dataclass
class Crush:
    """Five crush springs (Table 3-1), curves in CSV files (crush_ft, force_lbf)."""
    draft_sill: str = f("crush_draft_sill.csv")
    side_sill: str = f("crush_side_sill.csv")
    roof_sill: str = f("crush_roof_sill.csv")
    draft_sill_scale: float = f(1.0, lo=0.0)
    side_sill_scale: float = f(1.0, lo=0.0)
    roof_sill_scale: float = f(1.0, lo=0.0)
    draft_sill_tension_lbf: float = f(70000.0, lo=0.0, doc="tension floor of the draft sill spring: Appendix E's "
                                      "VALUE = MAX(FORCE, -70000) (the side and roof sills never pull: their listing "
                                      "force never goes negative); 0: no tension")
    elastic_damping_lbf_s_per_ft: float = f(4000.0, lo=0.0, doc="damping of the end plate's motion on the springs' "
                                            "elastic lines (not while crushing): about 5% of critical for the plate "
                                            "(2,252 lb) ringing on the draft sill's 2.6e7 lb/ft elastic line; assumed")
    unload_stiffness_lbf_per_ft: float = f(-1.0, doc="elastic (unload/reload) slope of every spring; -1: each curve's steepest loading slope")
    rate_coefficient_s: float = f(0.0, lo=0.0, doc="strain-rate sensitivity: force x (1 + (rate/ref)^p) (0: off)")
    rate_reference_ft_s: float = f(10.0, lo=0.0, lo_open=True)
    rate_exponent: float = f(1.0, lo=0.05, hi=5.0)
    bolster_crush_ft: float = f(12.0, lo=0.0, lo_open=True, doc="crush that reaches the body bolster (warning)")


@dataclass
class Suspension:
    """Secondary suspension per truck (Appendix F R_TRUCK_IF), one vertical element per side."""
    vertical_stiffness_lbf_per_ft: float = f(46440.0, lo=0.0, lo_open=True, doc="v_trkstiff, per side")
    bump_stiffness_lbf_per_ft: float = f(1.8e7, lo=0.0)
    free_length_ft: float = f(0.833, lo=0.0, lo_open=True)
    bump_start_ft: float = f(0.395, lo=0.0, lo_open=True)
    bump_full_ft: float = f(0.4, lo=0.0, lo_open=True)
    vertical_damping_lbf_s_per_ft: float = f(1.56e4, lo=0.0)
    damping_depth_ft: float = f(0.395, lo=0.0, lo_open=True)
    extension_stop_ft: float = f(0.167, lo=0.0, doc="free travel past the free length before the extension stop "
                                 "(Section 3.2 'extension stops'; value assumed: 2 in)")
    extension_stiffness_lbf_per_ft: float = f(1.8e7, lo=0.0, doc="extension stop stiffness (as the bump stop)")
    lateral_stiffness_lbf_per_ft: float = f(350000.0, lo=0.0, doc="l_trkstiff, per truck")
    lateral_damping_lbf_s_per_ft: float = f(1.0e4, lo=0.0, doc="assumed")
    centre_pin_height_ft: float = f(2.75, lo=0.0, hi=12.0, doc="height above the rail of the longitudinal link "
                                    "(centre pin) between truck and body (the thesis does not give it; 2.75 ft: the "
                                    "truck bolster's centre plate, assumed)")
    longitudinal_stiffness_lbf_per_ft: float = f(1.0e9, lo=0.0, lo_open=True, doc="centre pin: effectively rigid (assumed)")
    longitudinal_damping_lbf_s_per_ft: float = f(2.6e5, lo=0.0, doc="centre pin (zeta ~ 0.2 on the truck mass)")
    vertical_stiffness_scale: float = f(1.0, lo=0.0, lo_open=True)
    vertical_damping_scale: float = f(1.0, lo=0.0)


@dataclass
class WheelRail:
    """Wheel/rail per truck and rail (Appendix F F_TRUCK_DI), split between the two axles."""
    vertical_stiffness_lbf_per_ft: float = f(1.0e6, lo=0.0, lo_open=True, doc="per rail")
    vertical_damping_lbf_s_per_ft: float = f(1.0e5, lo=0.0, doc="per rail")
    free_length_ft: float = f(0.501, lo=0.0, lo_open=True)
    damping_depth_ft: float = f(1.0e-4, lo=0.0, lo_open=True)
    flange_clearance_ft: float = f(0.1667, lo=0.0)
    flange_fade_ft: float = f(0.0033, lo=0.0, lo_open=True, doc="the listing's STEP(|DZ|, 0.1667, 1, 0.17, 0): the "
                              "friction fades out over 0.1667 to 0.17 ft")
    flange_law: str = f("listing", choices=("listing", "whole", "excess"), doc="lateral law past the flange "
                        "clearance (wheel_rail.py): 'listing' (Appendix F's dynamic branch, IF(mode-4: ...) with "
                        "MODE 4 = dynamics) none, the -400,000 DZ being the listing's statics branch; 'whole' -k DZ "
                        "on the whole offset; 'excess' k on the offset past the clearance (the earlier default)")
    flange_stiffness_lbf_per_ft: float = f(400000.0, lo=0.0, doc="per rail")
    lateral_friction: float = f(0.15, lo=0.0, hi=2.0, doc="ADAMS fground (value not given): set so that a 0.5 ft sphere offset initiates buckling, as the thesis reports (6.1)")
    longitudinal_friction: float = f(0.0, lo=0.0, hi=2.0, doc="the listing's x component, fground N opposing the "
                                     "wheel's velocity inside the flange clearance, in dynamics; 0 by decision: "
                                     "the wheels roll, and with it the wall's int F dx falls below m a's, against "
                                     "Figures 4-1 to 4-3, where it is above (0.15: crush -0.11 ft, wall check +1.3%)")
    slip_velocity_ft_s: float = f(0.01, lo=0.0, lo_open=True, doc="STEP width of the friction sign")


@dataclass
class Coupler:
    """Coupler between cars: rigid pin, spherical joints, a draft gear in each car (Sections 3.2.4, 6.3.2)."""
    pin_length_ft: float = f(6.0, lo=0.0, lo_open=True, doc="pivot to pivot, coupled, unloaded")
    slack_in: float = f(0.0, lo=0.0, hi=24.0, doc="free travel per draft gear before force")
    stiffness_lbf_per_ft: float = f(1.0e7, lo=0.0, lo_open=True, doc="draft gear, per gear: stiff, no slack, as the thesis model (6.3.2)")
    travel_in: float = f(3.25, lo=0.0, lo_open=True, doc="draft gear travel to solid")
    solid_stiffness_lbf_per_ft: float = f(5.0e7, lo=0.0, lo_open=True)
    damping_lbf_s_per_ft: float = f(2.0e4, lo=0.0)
    tension_stiffness_lbf_per_ft: float = f(1.0e7, lo=0.0, doc="draft gear in draft (pulling)")
    curve: str = f("", doc="draft gear compression curve, CSV travel_in (past the slack), force_lbf; replaces "
                           "stiffness and travel, continued by the solid stiffness; empty: linear")


@dataclass
class EndContact:
    """Contact between the ends of coupled cars (anticlimbers / buffers, model/forces/end_contact.py; Section 6.3.2)."""
    enabled: bool = f(True, doc="the car ends bear on each other once they meet (saw-tooth buckling stops there)")
    stiffness_lbf_per_ft: float = f(6.0e7, lo=0.0, lo_open=True, doc="IMPACT k of a corner (as the wall's); assumed")
    exponent: float = f(1.2, lo=1.0, hi=3.0)
    damping_lbf_s_per_ft: float = f(2.0e4, lo=0.0)
    penetration_ft: float = f(9.842519685e-3, lo=0.0, lo_open=True)
    friction: float = f(0.0, lo=0.0, hi=2.0, doc="Coulomb friction between the faces (regularised); none assumed")
    half_width_ft: float = f(5.0, lo=0.0, lo_open=True, doc="half the end face's width (the 10 ft body, App. F)")
    gap_ft: float = f(1.1, doc="gap between the contact faces of coupled cars at rest: a Pioneer car is about 85 ft "
                      "over the couplers and its body 83.9 ft over the ends (App. F); -1: the car models' geometry "
                      "(body ends 41.95 ft from the CG, coupler pivots 39 ft, a 6 ft pin: 0.1 ft)")


@dataclass
class Perturbation:
    """Thesis perturbations (Section 6.1)."""
    vertical_force_factor: float = f(0.0, lo=-1.0, hi=1.0, doc="vertical force at the draft sill end / longitudinal impact force")


@dataclass
class Flexibility:
    """Optional elastic car body (attribution effect carbody_flexibility): off by default."""
    enabled: bool = f(False)
    frequency_hz: float = f(20.0, lo=1.0, hi=200.0)
    damping_ratio: float = f(0.05, lo=0.0, hi=2.0)
    front_fraction: float = f(0.3, lo=0.05, hi=0.95, doc="the front segment's share of the body mass (with 3 "
                              "segments the rear one's too, at most 0.45)")
    segments: int = f(3, choices=(2, 3), doc="2: the first axial mode only (ends in antiphase); 3: a middle "
                      "segment as well (the second mode, mid-body against the ends); model/flexibility.py")


# ---- car-to-car and train-to-train collisions (model/collision.py; docs/collisions.md) -------------------------

ROLES = ("cab_car", "coach", "locomotive", "freight_car", "wagon")
END_TYPES = ("conventional_end", "cem_end", "rigid_end", "freight_end", "buffer_end")
VEHICLE_MODELS = ("passenger_car", "locomotive", "freight_car")
WALL = "wall"


@dataclass
class Collision:
    """Two consists meeting end to end (model/collision.py): the initially moving one (lead vehicle first, facing
    the other) and the initially standing one (its lead vehicle first, facing back), each a list of vehicle roles
    ([cab_car], [coach], [locomotive], [freight_car], [wagon]); `standing = ["wall"]` is a rigid wall. Off by
    default: the wall scenarios use [consist], [car] and [trailing_car]."""
    enabled: bool = f(False, doc="simulate the two consists of this section instead of [consist] into the wall")
    moving: list = names(["cab_car"], choices=ROLES, doc="the initially moving consist, its lead vehicle first")
    standing: list = names(["locomotive"], choices=ROLES + (WALL,), doc="the initially standing consist, its lead "
                           "vehicle (the one struck) first; [\"wall\"]: a rigid wall")
    moving_speed_mph: float = f(30.0, lo=0.0, hi=150.0, doc="speed of the moving consist")
    standing_speed_mph: float = f(0.0, lo=0.0, hi=150.0, doc="speed of the standing consist toward the moving one "
                                  "(0: at rest)")
    gap_ft: float = f(0.01, lo=0.0, hi=10.0, doc="gap between the foremost points of the colliding ends at t = 0")
    coupled_gap_ft: float = f(1.1, lo=0.1, hi=5.0, doc="gap between the end faces of coupled vehicles at rest "
                              "(a Pioneer car: about 85 ft over the couplers, 83.9 ft over the ends)")
    lead_lateral_offset_in: float = f(0.0, lo=-24.0, hi=24.0, doc="49 CFR 238.707(a)(1): the moving consist's lead "
                                      "vehicle perturbed laterally at the colliding interface (+ left)")
    lead_vertical_offset_in: float = f(0.0, lo=-24.0, hi=24.0, doc="49 CFR 238.707(a)(1): ... and vertically "
                                       "(+ up) by this much at the colliding interface")
    connected_lateral_offset_in: float = f(0.0, lo=-24.0, hi=24.0, doc="49 CFR 238.707(b)(1): one vehicle "
                                           "perturbed laterally relative to its neighbour at the first "
                                           "vehicle-to-vehicle interface of the moving consist")
    connected_vertical_offset_in: float = f(0.0, lo=-24.0, hi=24.0, doc="49 CFR 238.707(b)(1): ... and vertically")
    friction: float = f(0.3, lo=0.0, hi=2.0, doc="Coulomb friction between end structures in contact (assumed: "
                        "dry steel, no source)")
    friction_damping_limit_lbf_s_per_ft: float = f(3.0e5, lo=0.0, lo_open=True, doc="the friction is viscous below "
                                                   "the sliding speed friction x force / this (regularised Coulomb): "
                                                   "about the end plate's mass over the time step, the explicit "
                                                   "step's stability limit for a damper on it")
    contact_stiffness_lbf_per_ft: float = f(6.0e7, lo=0.0, lo_open=True, doc="IMPACT k between end structures "
                                            "(the thesis's wall law, Appendix F), shared by the lateral slices")
    contact_exponent: float = f(1.2, lo=1.0, hi=3.0)
    contact_damping_lbf_s_per_ft: float = f(2.0e4, lo=0.0)
    contact_penetration_ft: float = f(9.842519685e-3, lo=0.0, lo_open=True)
    lateral_slices: int = f(3, lo=1, hi=9, doc="contact stations across the width of an end (yaw and lateral "
                            "offset put one side in contact first)")
    interlock_stiffness_lbf_per_ft: float = f(1.0e7, lo=0.0, lo_open=True, doc="vertical stiffness of engaged "
                                              "anticlimbers (assumed)")
    interlock_damping_lbf_s_per_ft: float = f(2.0e4, lo=0.0, doc="assumed")
    coupler_carrier_capacity_lbf: float = f(1.0e5, lo=0.0, doc="vertical force the coupler carriers of coupled "
                                            "vehicles hold (49 CFR 238.207: a vertical downward thrust of the shank "
                                            "of 100,000 lb without permanent deformation; the same upward assumed); "
                                            "0: a pin free to swing vertically (the wall model's, the thesis's)")
    coupler_carrier_stiffness_lbf_per_ft: float = f(1.2e7, lo=0.0, lo_open=True, doc="the carriers' vertical "
                                                    "stiffness (assumed: 100,000 lb at 0.1 in)")
    override_limit_in: float = f(4.0, lo=0.0, lo_open=True, doc="49 CFR 238.707(a)(2)(i): largest change of the "
                                 "relative elevation of the underframes")
    wheel_rise_limit_in: float = f(4.0, lo=0.0, lo_open=True, doc="49 CFR 238.707(a)(2)(ii): largest rise of a "
                                   "wheel tread of the first vehicle above the rail")
    flange_height_in: float = f(1.0, lo=0.0, lo_open=True, doc="a wheel risen or shifted this far off its rail "
                                "counts as derailed (assumed: a worn flange's height)")
    en15227_checks: bool = f(False, doc="add the checks based on EN 15227 (results/en15227.py) to the summary")
    mean_deceleration_limit_g: float = f(5.0, lo=0.0, lo_open=True, doc="EN 15227-based check: largest mean "
                                         "deceleration of a vehicle over the collision (ASSUMED, not confirmed "
                                         "from the standard)")


@dataclass
class Vehicle:
    """A vehicle of a collision consist: its model (packaged SDF, sdf/make_cars.py), masses and its two ends (end
    types: [conventional_end], [cem_end], [rigid_end], [freight_end], [buffer_end])."""
    model: str = f("passenger_car", choices=VEHICLE_MODELS, doc="packaged vehicle model (geometry, inertias)")
    total_mass_lbm: float = f(74289.0, lo=0.0, lo_open=True, doc="the vehicle's weight; the body takes what the "
                              "trucks and end plates leave")
    truck_mass_lbm: float = f(13700.0, lo=0.0, lo_open=True)
    end_plate_mass_lbm: float = f(2252.1833989491, lo=0.0, lo_open=True, doc="each end plate (Table 3-2 Cab_End)")
    front_end: str = f("conventional_end", choices=END_TYPES)
    rear_end: str = f("conventional_end", choices=END_TYPES)
    sdf: str = f("", doc="vehicle model file (SDF), absolute or beside the scenario file; empty: the packaged one")


def _vehicle(doc, **defaults):
    fields_ = [(n, fl.type, field(default=defaults.get(n, fl.default), metadata=fl.metadata))
               for n, fl in ((x.name, x) for x in fields(Vehicle))]
    return dataclasses.make_dataclass(doc[0], fields_, namespace={"__doc__": doc[1]})


CabCar = _vehicle(("CabCar", "The cab car leading a push-pull train (a Budd Pioneer-type car: the thesis car, Table "
                             "3-2; both ends crushable)."))
Coach = _vehicle(("Coach", "A coach car (the thesis car)."))
Locomotive = _vehicle(("Locomotive", "A passenger locomotive (an EMD F40-type; sdf/make_cars.py states the "
                                     "geometry's sources and assumptions)."),
                      model="locomotive", total_mass_lbm=260000.0, truck_mass_lbm=35000.0, front_end="rigid_end",
                      rear_end="rigid_end")
FreightCar = _vehicle(("FreightCar", "A ballasted open-top hopper car (sdf/make_cars.py)."),
                      model="freight_car", total_mass_lbm=187500.0, truck_mass_lbm=10000.0, front_end="freight_end",
                      rear_end="freight_end")
Wagon = _vehicle(("Wagon", "A freight wagon with side buffers (EN 15227 scenario 2's 80 t wagon; based on, see "
                           "docs/collisions.md)."),
                 model="freight_car", total_mass_lbm=176370.0, truck_mass_lbm=10000.0, front_end="buffer_end",
                 rear_end="buffer_end")


@dataclass
class EndStructure:
    """One type of vehicle end (model/forces/end_structure.py, model/forces/end_interface.py): its crush (the end
    plate's travel into the body against the crush curves, which share it), its profile (the underframe's end as a
    rounded beam with its deck behind it, the end face above it), its coupler head (on a push-back slider) and its
    anticlimber. Heights above the top of rail at rest; x from the end face outward."""
    crush_curves: list = names(["crush_draft_sill.csv"], doc="crush curves (CSV crush_ft, force_lbf) sharing the "
                               "end's crush; 'rigid': an elastic end of stop_stiffness")
    crush_scale: float = f(1.0, lo=0.0, doc="force factor on every curve")
    draft_sill_tension_lbf: float = f(0.0, lo=0.0, doc="tension floor of the first curve (Appendix E's draft sill: "
                                      "70,000)")
    stop_stiffness_lbf_per_ft: float = f(1.0e8, lo=0.0, lo_open=True, doc="the uncrushed end in tension (and a "
                                         "'rigid' end in compression): effectively solid (assumed)")
    damping_lbf_s_per_ft: float = f(4000.0, lo=0.0, doc="damping of the end plate on the elastic lines (as "
                                    "crush.elastic_damping_lbf_s_per_ft)")
    underframe_height_ft: float = f(3.725, lo=0.0, hi=15.0, doc="centre of the underframe's end (end sill, "
                                    "anticlimber) above the rail")
    underframe_radius_ft: float = f(0.5, lo=0.05, hi=5.0, doc="half the depth of the underframe's end, its rounding")
    deck_length_ft: float = f(15.0, lo=0.0, hi=100.0, doc="length of the underframe's top (deck) behind the end, "
                              "on which an overriding end rides")
    face_setback_ft: float = f(0.0, lo=0.0, hi=20.0, doc="the end face (collision posts, hood front) behind the "
                               "underframe's front")
    face_top_ft: float = f(12.7, lo=0.0, hi=20.0, doc="top of the end face above the rail")
    half_width_ft: float = f(5.0, lo=0.1, hi=10.0, doc="half the width of the end")
    coupler_height_ft: float = f(2.875, lo=0.0, hi=10.0, doc="coupler centre line above the rail (34.5 in, 49 CFR "
                                 "231.31's maximum)")
    coupler_radius_ft: float = f(0.45, lo=0.05, hi=3.0, doc="the coupler head's contact sphere")
    coupler_protrusion_ft: float = f(1.0, lo=0.0, hi=5.0, doc="the coupler head's front ahead of the end face "
                                     "('about a foot beyond the end of the car body', thesis 3.2.2); 0: no coupler "
                                     "head at a colliding end")
    pushback_force_lbf: float = f(3.5e5, lo=0.0, doc="force at which the coupler pushes back on the end plate "
                                  "(rigid below, constant while pushing back); 0: never")
    pushback_stroke_ft: float = f(2.5, lo=0.0, hi=10.0, doc="push-back travel before the coupler is solid on the "
                                  "end plate (or sheared off)")
    coupler_shears: bool = f(False, doc="at the end of its stroke the coupler shears off (carries nothing more) "
                             "instead of going solid")
    coupled_pushback: bool = f(False, doc="the coupler pushes back (at pushback_force_lbf, over pushback_stroke_ft) "
                               "at a coupled joint too, as a CEM push-back coupler does, so that the coupled ends "
                               "meet; false: the coupled coupler is a strut on its draft gears (the thesis's two-car "
                               "coupler)")
    anticlimber_capacity_lbf: float = f(0.0, lo=0.0, doc="vertical force engaged anticlimbers hold (the smaller of "
                                        "the two ends'); 0: no anticlimber")
    anticlimber_crush_limit_ft: float = f(-1.0, doc="crush of this end past which its anticlimber is gone (the end "
                                          "sill crushed); -1: kept through any crush")
    occupied_volume_crush_ft: float = f(-1.0, doc="crush of this end at which the occupied volume begins (the crush "
                                        "zone's length); -1: not defined")


def _end(doc, **defaults):
    fields_ = []
    for x in fields(EndStructure):
        if x.name in defaults:
            d = defaults[x.name]
            fl = field(default_factory=(lambda d=d: list(d)), metadata=x.metadata) if isinstance(d, list) else \
                field(default=d, metadata=x.metadata)
        elif x.default_factory is not dataclasses.MISSING:
            fl = field(default_factory=x.default_factory, metadata=x.metadata)
        else:
            fl = field(default=x.default, metadata=x.metadata)
        fields_.append((x.name, x.type, fl))
    return dataclasses.make_dataclass(doc[0], fields_, namespace={"__doc__": doc[1]})


TABLE_3_1 = ["crush_draft_sill.csv", "crush_side_sill.csv", "crush_side_sill.csv", "crush_roof_sill.csv",
             "crush_roof_sill.csv"]
ConventionalEnd = _end(("ConventionalEnd", "A conventional passenger car end: the thesis's five crush springs "
                                           "(Table 3-1), the draft sill's 70,000 lb tension floor; the coupler "
                                           "pushed back through the buckled draft sill at its 350,000 lb crushing "
                                           "force (Table 3-1, as front_face), torn out once pushed back by its "
                                           "protrusion; the anticlimber on the end sill, gone once the end sill "
                                           "crushes (assumed: 1 ft)."),
                       crush_curves=TABLE_3_1, draft_sill_tension_lbf=70000.0, pushback_stroke_ft=1.0,
                       coupler_shears=True, anticlimber_capacity_lbf=1.0e5, anticlimber_crush_limit_ft=1.0)
CemEnd = _end(("CemEnd", "A crash energy management end (push-back coupler, sliding sill and primary absorbers, "
                         "roof absorbers; config/data/crush_cem_*.csv state the assumptions). The push-back "
                         "stroke (assumed, 2.5 ft) lets the anticlimbers meet a rigid coupler that protrudes as "
                         "far as this one (1 + 1 ft): a push-back coupler exists to bring the end frames together "
                         "(config.collision.coupler_strut; docs/collisions.md)."),
              crush_curves=["crush_cem_primary.csv", "crush_cem_roof.csv", "crush_cem_occupied_volume.csv"],
              pushback_force_lbf=2.0e5, pushback_stroke_ft=2.5, coupler_shears=False, coupled_pushback=True,
              anticlimber_capacity_lbf=1.0e5, occupied_volume_crush_ft=4.0)
RigidEnd = _end(("RigidEnd", "A locomotive end: rigid at the underframe (49 CFR 238.203(a)(3): 1,000,000 lb on the "
                             "buffer beam without permanent deformation; 238.705(a)(4)'s reference is a rigid "
                             "locomotive)."),
                crush_curves=["rigid"], damping_lbf_s_per_ft=8000.0, underframe_height_ft=3.5,
                underframe_radius_ft=0.75, face_setback_ft=2.0, face_top_ft=15.6, half_width_ft=5.3,
                pushback_force_lbf=0.0, anticlimber_capacity_lbf=2.0e5)
FreightEnd = _end(("FreightEnd", "A freight car end: rigid, coupler on AAR draft gears, no anticlimber."),
                  crush_curves=["rigid"], damping_lbf_s_per_ft=8000.0, underframe_height_ft=2.875,
                  underframe_radius_ft=0.75, face_setback_ft=0.5, face_top_ft=10.0, pushback_force_lbf=0.0)
BufferEnd = _end(("BufferEnd", "A freight wagon end with side buffers (EN 15227 scenario 2, based on): rigid "
                               "behind the buffers' stroke (config/data/crush_buffers.csv)."),
                 crush_curves=["crush_buffers.csv"], damping_lbf_s_per_ft=8000.0,
                 underframe_height_ft=3.36, underframe_radius_ft=0.6, face_setback_ft=0.0, face_top_ft=10.0,
                 coupler_protrusion_ft=0.0, pushback_force_lbf=0.0)


SECTIONS = {
    "simulation": Simulation, "consist": Consist, "car": Car, "trailing_car": TrailingCar, "impact": Impact,
    "front_face": FrontFace, "crush": Crush, "suspension": Suspension, "wheel_rail": WheelRail, "coupler": Coupler,
    "perturbation": Perturbation, "flexibility": Flexibility, "end_contact": EndContact,
    "collision": Collision, "cab_car": CabCar, "coach": Coach, "locomotive": Locomotive, "freight_car": FreightCar,
    "wagon": Wagon, "conventional_end": ConventionalEnd, "cem_end": CemEnd, "rigid_end": RigidEnd,
    "freight_end": FreightEnd, "buffer_end": BufferEnd,
}


@dataclass
class Scenario:
    name: str = "single-car"
    description: str = ""
    source: str = "<defaults>"
    base_dir: str = str(DATA_DIR)
    simulation: Simulation = field(default_factory=Simulation)
    consist: Consist = field(default_factory=Consist)
    car: Car = field(default_factory=Car)
    trailing_car: TrailingCar = field(default_factory=TrailingCar)
    impact: Impact = field(default_factory=Impact)
    front_face: FrontFace = field(default_factory=FrontFace)
    crush: Crush = field(default_factory=Crush)
    suspension: Suspension = field(default_factory=Suspension)
    wheel_rail: WheelRail = field(default_factory=WheelRail)
    coupler: Coupler = field(default_factory=Coupler)
    end_contact: EndContact = field(default_factory=EndContact)
    perturbation: Perturbation = field(default_factory=Perturbation)
    flexibility: Flexibility = field(default_factory=Flexibility)
    collision: Collision = field(default_factory=Collision)
    cab_car: CabCar = field(default_factory=CabCar)
    coach: Coach = field(default_factory=Coach)
    locomotive: Locomotive = field(default_factory=Locomotive)
    freight_car: FreightCar = field(default_factory=FreightCar)
    wagon: Wagon = field(default_factory=Wagon)
    conventional_end: ConventionalEnd = field(default_factory=ConventionalEnd)
    cem_end: CemEnd = field(default_factory=CemEnd)
    rigid_end: RigidEnd = field(default_factory=RigidEnd)
    freight_end: FreightEnd = field(default_factory=FreightEnd)
    buffer_end: BufferEnd = field(default_factory=BufferEnd)

    # ---- access -------------------------------------------------------------------------------------------
    def get(self, key):
        sec, name = _split(key, self.source)
        return getattr(getattr(self, sec), name)

    def set(self, key, value, source=None):
        """Sets a dotted key with type and range checks (InputError naming the key)."""
        source = source or self.source
        sec, name = _split(key, source)
        obj = getattr(self, sec)
        fl = {x.name: x for x in fields(obj)}[name]
        setattr(obj, name, _coerce(value, fl, f"{sec}.{name}", source))
        return self

    def with_overrides(self, overrides, source="--set", *, label=False):
        """A copy with the dotted keys set and validated; with label, the copy's source names the keys as well as
        the file, so an error found later (validation, model build) points at both."""
        sc = copy.deepcopy(self)
        for k, v in (overrides or {}).items():
            sc.set(k, v, source)
        if label and overrides:
            sc.source = f"{self.source} with {source} {', '.join(overrides)}"
        sc.validate()
        return sc

    def to_dict(self):
        d = {"name": self.name, "description": self.description}
        for sec in SECTIONS:
            d[sec] = dataclasses.asdict(getattr(self, sec))
        return d

    def validate(self):
        src = self.source
        c, s = self.car, self.suspension
        others = 2 * c.truck_mass_lbm + c.end_plate_mass_lbm + c.front_coupler_mass_lbm + c.rear_coupler_mass_lbm
        if c.total_mass_lbm <= others:
            raise InputError(src, "car.total_mass_lbm",
                             f"{c.total_mass_lbm} lbm leaves no car body mass (other bodies weigh {others} lbm)")
        t = self.trailing_car
        others_t = 2 * t.truck_mass_lbm + t.front_coupler_mass_lbm + t.rear_coupler_mass_lbm
        if self.consist.cars > 1 and t.total_mass_lbm <= others_t:
            raise InputError(src, "trailing_car.total_mass_lbm", f"{t.total_mass_lbm} lbm leaves no car body mass")
        if s.bump_full_ft < s.bump_start_ft:
            raise InputError(src, "suspension.bump_full_ft", "must be >= suspension.bump_start_ft")
        if self.simulation.integrator == "discrete" and self.simulation.time_step_s <= 0:
            raise InputError(src, "simulation.time_step_s", "must be > 0 with the discrete integrator")
        if 0 < self.simulation.log_period_s < self.simulation.time_step_s * (1 - 1e-9):
            raise InputError(src, "simulation.log_period_s", "must be >= simulation.time_step_s")
        fl = self.flexibility
        if fl.segments == 3 and fl.front_fraction > 0.45:
            raise InputError(src, "flexibility.front_fraction",
                             f"{fl.front_fraction}: with 3 segments each end segment takes it, so at most 0.45 "
                             "(the middle segment keeps 10% of the body)")
        self.curve_files()
        for section in ("car", "trailing_car"):
            self.model_file(section)
        if self.collision.enabled:
            self._validate_collision()
        return self

    def _validate_collision(self):
        src, c = self.source, self.collision
        if not c.moving:
            raise InputError(src, "collision.moving", "the moving consist needs at least one vehicle")
        if WALL in c.moving:
            raise InputError(src, "collision.moving", "a wall cannot move")
        if not c.standing:
            raise InputError(src, "collision.standing", "the standing consist needs at least one vehicle (or "
                             "[\"wall\"])")
        if WALL in c.standing and c.standing != [WALL]:
            raise InputError(src, "collision.standing", "a wall stands alone: [\"wall\"]")
        if c.standing == [WALL] and c.standing_speed_mph != 0.0:
            raise InputError(src, "collision.standing_speed_mph", "a wall does not move")
        if c.moving_speed_mph + c.standing_speed_mph <= 0.0:
            raise InputError(src, "collision.moving_speed_mph", "the consists do not close (both speeds 0)")
        if len(c.moving) + len(c.standing) > 40:
            raise InputError(src, "collision.moving", "more than 40 vehicles in all")
        if (c.connected_lateral_offset_in or c.connected_vertical_offset_in) and len(c.moving) < 2:
            raise InputError(src, "collision.connected_vertical_offset_in", "the moving consist has no "
                             "vehicle-to-vehicle interface")
        for role in dict.fromkeys(r for r in c.moving + c.standing if r != WALL):
            v = getattr(self, role)
            others = 2 * v.truck_mass_lbm + 2 * v.end_plate_mass_lbm
            if v.total_mass_lbm <= others:
                raise InputError(src, f"{role}.total_mass_lbm", f"{v.total_mass_lbm} lbm leaves no body mass "
                                 f"(trucks and end plates weigh {others} lbm)")
            self.model_file(role)
        for end in self.collision_end_types():
            self.end_curve_paths(end)
            e = getattr(self, end)
            if e.pushback_force_lbf > 0 and e.coupler_protrusion_ft > 0 and \
                    e.pushback_stroke_ft < e.coupler_protrusion_ft:
                raise InputError(src, f"{end}.pushback_stroke_ft", f"{e.pushback_stroke_ft:g} ft is less than "
                                 f"the protrusion ({e.coupler_protrusion_ft:g} ft): the end face could never meet "
                                 "the other end")

    def collision_end_types(self):
        """The end types the collision's vehicles use, in order of first use."""
        c = self.collision
        out = []
        for role in c.moving + c.standing:
            if role != WALL:
                v = getattr(self, role)
                out += [v.front_end, v.rear_end]
        return list(dict.fromkeys(out))

    def end_curve_paths(self, end):
        """The crush curve files of end type `end` (resolved as curve_path does; 'rigid' stays None)."""
        out = []
        for i, val in enumerate(getattr(self, end).crush_curves):
            if val == "rigid":
                out.append(None)
                continue
            p = Path(val)
            cands = [p] if p.is_absolute() else [Path(self.base_dir) / p, DATA_DIR / p]
            hit = next((c for c in cands if c.is_file()), None)
            if hit is None:
                raise InputError(self.source, f"{end}.crush_curves[{i}]", f"crush curve file '{val}' not found")
            out.append(hit)
        if not out:
            raise InputError(self.source, f"{end}.crush_curves", "needs at least one curve (or 'rigid')")
        return out

    def curve_path(self, name, section="crush"):
        """The curve file named by `section.name`: absolute, beside the scenario file, or packaged (data/)."""
        val = getattr(getattr(self, section), name)
        p = Path(val)
        cands = [p] if p.is_absolute() else [Path(self.base_dir) / p, DATA_DIR / p]
        for c in cands:
            if c.is_file():
                return c
        raise InputError(self.source, f"{section}.{name}", f"{section} curve file '{val}' not found")

    def model_file(self, section):
        """The car model file `section.sdf` names (absolute, or beside the scenario file), or None: the packaged
        model."""
        val = getattr(self, section).sdf
        if not val:
            return None
        p = Path(val)
        p = p if p.is_absolute() else Path(self.base_dir) / p
        if not p.is_file():
            raise InputError(self.source, f"{section}.sdf", f"car model file '{val}' not found")
        return p

    def curve_files(self):
        """Every curve file the scenario uses (resolved paths)."""
        out = [self.curve_path(n) for n in ("draft_sill", "side_sill", "roof_sill")]
        out += [self.curve_path("curve", "coupler")] if self.coupler.curve else []
        if self.collision.enabled:
            out += [p for e in self.collision_end_types() for p in self.end_curve_paths(e) if p is not None]
        return out

    def input_files(self):
        """Every file the scenario reads: its curves and its own car models (resolved paths)."""
        models = [self.model_file(s) for s in ("car", "trailing_car")]
        if self.collision.enabled:
            models += [self.model_file(r) for r in dict.fromkeys(self.collision.moving + self.collision.standing)
                       if r != WALL]
        return self.curve_files() + [m for m in models if m is not None]


def _split(key, source):
    if not isinstance(key, str) or key.count(".") != 1:
        raise InputError(source, key, "keys are 'section.name' (e.g. impact.stiffness_lbf_per_ft)")
    sec, name = key.split(".")
    if sec not in SECTIONS:
        raise InputError(source, key, f"unknown section '{sec}' (known: {', '.join(SECTIONS)})")
    names = [x.name for x in fields(SECTIONS[sec])]
    if name not in names:
        raise InputError(source, key, f"unknown key '{name}' in [{sec}] (known: {', '.join(names)})")
    return sec, name


def _coerce(value, fl, key, source):
    typ = fl.type if isinstance(fl.type, type) else {"float": float, "int": int, "str": str, "bool": bool,
                                                     "list": list}[fl.type]
    m = fl.metadata
    if typ is list:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise InputError(source, key, f"expected an array of strings, got {value!r}")
        bad = [v for v in value if m.get("choices") and v not in m["choices"]]
        if bad:
            raise InputError(source, key, f"'{bad[0]}' is not one of {', '.join(m['choices'])}")
        return list(value)
    if typ is bool:
        if not isinstance(value, bool):
            raise InputError(source, key, f"expected true or false, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise InputError(source, key, f"expected a string, got {value!r}")
        if m.get("choices") and value not in m["choices"]:
            raise InputError(source, key, f"'{value}' is not one of {', '.join(m['choices'])}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, key, f"expected a number, got {value!r}")
    if typ is int:
        if float(value) != int(value):
            raise InputError(source, key, f"expected an integer, got {value!r}")
        value = int(value)
    else:
        value = float(value)
    if not math.isfinite(value):
        raise InputError(source, key, f"must be finite, got {value!r}")
    lo, hi = m.get("lo"), m.get("hi")
    if lo is not None and (value < lo or (m.get("lo_open") and value == lo)):
        raise InputError(source, key, f"{value!r} is impossible: must be {'>' if m.get('lo_open') else '>='} {lo}")
    if hi is not None and value > hi:
        raise InputError(source, key, f"{value!r} is impossible: must be <= {hi}")
    return value


def parse_value(text):
    """A --set value: a TOML literal (number, true/false, quoted string) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_overrides(pairs, source="--set"):
    out = {}
    for pr in pairs or []:
        if "=" not in pr:
            raise InputError(source, pr, "expected KEY=VALUE")
        k, v = pr.split("=", 1)
        out[k.strip()] = parse_value(v.strip())
    return out


def named_file(name_or_path, folder, what):
    """A .toml path or an existing file as given, else the packaged folder/NAME.toml; InputError listing the names."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.is_file():
        return p
    cand = Path(folder) / f"{name_or_path}.toml"
    if cand.is_file():
        return cand
    known = sorted(x.stem for x in Path(folder).glob("*.toml"))
    raise InputError(name_or_path, what, f"no such {what} file or name (known: {', '.join(known)})")


def scenario_path(name_or_path):
    return named_file(name_or_path, SCENARIO_DIR, "scenario")


def load_scenario(name_or_path, overrides=None):
    """Loads a scenario by name (packaged) or path, applies overrides, validates."""
    path = scenario_path(name_or_path)
    src = str(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise InputError(src, "scenario", f"cannot read: {e.strerror or e}") from None
    if not raw.strip():
        raise InputError(src, "scenario", "empty file (a scenario needs at least a name or one [section])")
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(src, "scenario", "not a text file (UTF-8 TOML expected)") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(src, "scenario", f"TOML syntax error: {e}") from None
    sc = scenario_from_dict(data, src, base_dir=path.parent)
    return sc.with_overrides(overrides, label=True) if overrides else sc


def scenario_from_dict(data, source="<dict>", base_dir=None):
    """A Scenario from a TOML table or Scenario.to_dict() output (scenario.json), with type and range checks."""
    if not isinstance(data, dict):
        raise InputError(source, "scenario", "expected a table of sections")
    sc = Scenario(source=str(source), base_dir=str(base_dir or DATA_DIR))
    for k, v in data.items():
        if k in ("name", "description"):
            if not isinstance(v, str):
                raise InputError(source, k, "expected a string")
            setattr(sc, k, v)
        elif k in SECTIONS:
            if not isinstance(v, dict):
                raise InputError(source, k, "expected a table [section]")
            for name, val in v.items():
                sc.set(f"{k}.{name}", val, str(source))
        else:
            raise InputError(source, k, f"unknown top-level key (known: name, description, {', '.join(SECTIONS)})")
    return sc.validate()
