"""Lateral offset: the coupler strikes the wall off the car's centre line (thesis 5.3, 6.3: the lead end moved
about 1 ft laterally in the single-car test; the model needs a lateral perturbation to move at all). Sign: + left.
The contact is eccentric on the flat wall (impact.contact_lateral_ft: the coupler sphere and its wall sphere move
together), so the offset gives the wall force a yaw moment about the car and no side force; the thesis's own
perturbation, the sphere alone moved against the wall sphere on the centre line (impact.sphere_lateral_ft), also
turns the force by the offset over the 100.5 ft of the radii, a side force no flat wall exerts.
In a collision, the lead's colliding end is offset from the struck end (collision.lead_lateral_offset_in, the
misalignment of 49 CFR 238.707(a))."""
from drake_railcrash import units as u
from drake_railcrash.diagnose.effects.base import Effect, Parameter


def _overrides(p, sc):
    if sc.collision.enabled:
        return {"collision.lead_lateral_offset_in": sc.collision.lead_lateral_offset_in
                + p["lateral_offset_ft"] * u.FT / u.IN}
    return {"impact.contact_lateral_ft": sc.impact.contact_lateral_ft + p["lateral_offset_ft"]}


EFFECT = Effect(
    name="lateral_offset",
    description="lateral offset of the first contact on the flat wall (+ left)",
    parameters=(Parameter("lateral_offset_ft", -1.5, 1.5, 0.0),),
    overrides=_overrides,
    changes="impact.contact_lateral_ft (+ offset); a collision's collision.lead_lateral_offset_in",
    thesis="5.3, 6.3: lateral motion of the lead end",
    grid=((0.0, 0.15, 0.3, 0.4, 0.6, 0.7, 0.85, 1.0),),
    shared=lambda p, sc: {"lateral_offset_ft": p["lateral_offset_ft"]},
)
