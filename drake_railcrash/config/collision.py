"""A collision scenario's parameters in SI: the two consists' vehicles, their ends and the interfaces' contact law
(config.scenario [collision], the vehicle role sections and the end type sections; model/collision.py uses them).

Each key's US customary unit is in its name; every conversion is written out here once. No pydrake.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from drake_railcrash import units as u
from drake_railcrash.config.curves import CrushCurve, load_curve
from drake_railcrash.config.scenario import WALL

RIGID_CURVE = "rigid"


@dataclass(frozen=True)
class EndParams:
    """One vehicle end (model/forces/end_structure.py, model/forces/end_interface.py). Heights above the rail at
    rest; x from the end face outward."""
    kind: str                    # the end type's section name
    curves: tuple                # CrushCurve, sharing the end's crush; empty: a rigid (elastic) end
    stop_stiffness: float        # N/m: the uncrushed end in tension, and a rigid end
    damping: float               # N s/m on the elastic lines
    underframe_height: float     # m
    underframe_radius: float     # m
    deck_length: float           # m
    face_setback: float          # m
    face_top: float              # m
    half_width: float            # m
    coupler_height: float        # m
    coupler_radius: float        # m
    coupler_protrusion: float    # m (0: no coupler head)
    pushback_force: float        # N (0: rigid coupler)
    pushback_stroke: float       # m
    coupler_shears: bool
    coupled_pushback: bool       # the coupler pushes back at a coupled joint too (a CEM push-back coupler)
    anticlimber_capacity: float  # N (0: none)
    anticlimber_crush_limit: float  # m (inf: never lost)
    occupied_volume_crush: float | None  # m

    @property
    def rigid(self):
        return not self.curves

    @classmethod
    def from_scenario(cls, sc, kind):
        e = getattr(sc, kind)
        curves = []
        for i, path in enumerate(sc.end_curve_paths(kind)):
            if path is None:
                continue
            tension = e.draft_sill_tension_lbf * u.LBF if i == 0 else 0.0
            curves.append(load_curve(path, f"{kind}.{i}", scale=e.crush_scale, tension=tension))
        return cls(kind=kind, curves=tuple(curves), stop_stiffness=e.stop_stiffness_lbf_per_ft * u.LBF_PER_FT,
                   damping=e.damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                   underframe_height=e.underframe_height_ft * u.FT, underframe_radius=e.underframe_radius_ft * u.FT,
                   deck_length=e.deck_length_ft * u.FT, face_setback=e.face_setback_ft * u.FT,
                   face_top=e.face_top_ft * u.FT, half_width=e.half_width_ft * u.FT,
                   coupler_height=e.coupler_height_ft * u.FT, coupler_radius=e.coupler_radius_ft * u.FT,
                   coupler_protrusion=e.coupler_protrusion_ft * u.FT, pushback_force=e.pushback_force_lbf * u.LBF,
                   pushback_stroke=e.pushback_stroke_ft * u.FT, coupler_shears=e.coupler_shears,
                   coupled_pushback=e.coupled_pushback,
                   anticlimber_capacity=e.anticlimber_capacity_lbf * u.LBF,
                   anticlimber_crush_limit=e.anticlimber_crush_limit_ft * u.FT if e.anticlimber_crush_limit_ft >= 0
                   else math.inf,
                   occupied_volume_crush=e.occupied_volume_crush_ft * u.FT if e.occupied_volume_crush_ft >= 0
                   else None)


def wall_end():
    """The rigid wall as an end: a flat face from the rail up, no underframe, coupler or anticlimber."""
    return EndParams(kind=WALL, curves=(), stop_stiffness=0.0, damping=0.0, underframe_height=0.0,
                     underframe_radius=0.0, deck_length=0.0, face_setback=0.0, face_top=30.0 * u.FT,
                     half_width=20.0 * u.FT, coupler_height=0.0, coupler_radius=0.0, coupler_protrusion=0.0,
                     pushback_force=0.0, pushback_stroke=0.0, coupler_shears=False, coupled_pushback=False,
                     anticlimber_capacity=0.0,
                     anticlimber_crush_limit=math.inf, occupied_volume_crush=None)


@dataclass(frozen=True)
class VehicleParams:
    """One vehicle of a consist: its role (scenario section), model, masses (kg), ends, speed (m/s along world x:
    the moving consist +, the standing consist -) and whether it faces back (the standing consist)."""
    name: str                    # "A1" ... (moving consist), "B1" ... (standing)
    role: str
    model: str
    total_mass: float
    truck_mass: float
    end_plate_mass: float
    front: EndParams
    rear: EndParams
    speed: float
    reversed: bool
    sdf: object                  # a path, or None: the packaged model


@dataclass(frozen=True)
class ContactLaw:
    """The IMPACT law between end structures (the thesis's wall law, Appendix F) and the interlock of engaged
    anticlimbers."""
    stiffness: float             # N/m^e, shared by the lateral slices
    exponent: float
    damping: float               # N s/m
    penetration: float           # m
    friction: float
    friction_damping_limit: float  # N s/m
    slices: int
    interlock_stiffness: float   # N/m
    interlock_damping: float     # N s/m


@dataclass(frozen=True)
class CollisionParams:
    moving: tuple                # VehicleParams, lead vehicle first
    standing: tuple              # VehicleParams, its lead vehicle first (empty with a wall)
    wall: bool
    gap: float                   # m between the colliding ends' foremost points
    coupled_gap: float           # m between coupled end faces
    lead_offset: tuple           # (lateral, vertical) m, 238.707(a)
    connected_offset: tuple      # (lateral, vertical) m, 238.707(b)
    law: ContactLaw
    override_limit: float        # m
    wheel_rise_limit: float      # m
    flange_height: float         # m
    carrier_capacity: float      # N, coupler carriers of coupled vehicles (0: none)
    carrier_stiffness: float     # N/m

    @property
    def vehicles(self):
        return self.moving + self.standing

    @classmethod
    def from_scenario(cls, sc):
        c = sc.collision
        ends = {}

        def end(kind):
            if kind not in ends:
                ends[kind] = EndParams.from_scenario(sc, kind)
            return ends[kind]

        def vehicles(roles, letter, speed, reversed_):
            out = []
            for i, role in enumerate(roles):
                v = getattr(sc, role)
                out.append(VehicleParams(name=f"{letter}{i + 1}", role=role, model=v.model,
                                         total_mass=v.total_mass_lbm * u.LBM, truck_mass=v.truck_mass_lbm * u.LBM,
                                         end_plate_mass=v.end_plate_mass_lbm * u.LBM, front=end(v.front_end),
                                         rear=end(v.rear_end), speed=speed, reversed=reversed_,
                                         sdf=sc.model_file(role)))
            return tuple(out)
        wall = c.standing == [WALL]
        law = ContactLaw(stiffness=c.contact_stiffness_lbf_per_ft * u.LBF / u.FT ** c.contact_exponent,
                         exponent=c.contact_exponent, damping=c.contact_damping_lbf_s_per_ft * u.LBF_S_PER_FT,
                         penetration=c.contact_penetration_ft * u.FT, friction=c.friction,
                         friction_damping_limit=c.friction_damping_limit_lbf_s_per_ft * u.LBF_S_PER_FT,
                         slices=c.lateral_slices,
                         interlock_stiffness=c.interlock_stiffness_lbf_per_ft * u.LBF_PER_FT,
                         interlock_damping=c.interlock_damping_lbf_s_per_ft * u.LBF_S_PER_FT)
        return cls(moving=vehicles(c.moving, "A", c.moving_speed_mph * u.MPH, False),
                   standing=() if wall else vehicles(c.standing, "B", -c.standing_speed_mph * u.MPH, True),
                   wall=wall, gap=c.gap_ft * u.FT, coupled_gap=c.coupled_gap_ft * u.FT,
                   lead_offset=(c.lead_lateral_offset_in * u.IN, c.lead_vertical_offset_in * u.IN),
                   connected_offset=(c.connected_lateral_offset_in * u.IN, c.connected_vertical_offset_in * u.IN),
                   law=law, override_limit=c.override_limit_in * u.IN, wheel_rise_limit=c.wheel_rise_limit_in * u.IN,
                   flange_height=c.flange_height_in * u.IN,
                   carrier_capacity=c.coupler_carrier_capacity_lbf * u.LBF,
                   carrier_stiffness=c.coupler_carrier_stiffness_lbf_per_ft * u.LBF_PER_FT)


def collision_conditions(sc):
    """What a test of a collision scenario states (as config.parameters.test_conditions): vehicles, speeds (m/s,
    each along its own consist's direction of travel) and masses (kg), the moving consist first."""
    cp = CollisionParams.from_scenario(sc)
    vs = cp.vehicles
    return {"cars": len(vs), "speeds_mps": [abs(v.speed) for v in vs], "masses_kg": [v.total_mass for v in vs]}


def coupler_strut(a, b):
    """How far (m) the coupler heads of two colliding ends (EndParams), each pushed back as far as it goes, still
    hold the underframes' fronts apart: the two protrusions less the two push-back strokes (a rigid coupler does not
    push back; one that shears at the end of its stroke gets out of the way). Above 0 the heads become a solid strut
    once pushed back: the collision load stays on the two couplers (and their sphere-on-sphere contact, which a
    vertical offset tilts), and the anticlimbers cannot engage, which a push-back coupler exists to let them do.
    0 when either end has no coupler head (a wall, buffers)."""
    if a.coupler_protrusion <= 0.0 or b.coupler_protrusion <= 0.0:
        return 0.0
    if any(e.pushback_force > 0.0 and e.coupler_shears for e in (a, b)):
        return 0.0
    stroke = sum(e.pushback_stroke for e in (a, b) if e.pushback_force > 0.0)
    return max(a.coupler_protrusion + b.coupler_protrusion - stroke, 0.0)


def curve_total(curves, x, xmax):
    """Total force (N) of an end's curves at crush x (m) after a maximum xmax (CrushCurve.force_at)."""
    return sum(c.force_at(x, xmax) for c in curves)


__all__ = ["CollisionParams", "ContactLaw", "CrushCurve", "EndParams", "VehicleParams", "collision_conditions",
           "coupler_strut", "curve_total", "wall_end"]
