"""Front-face contact: the coupler pushes back on the end plate and a second impact sphere on the end plate, near
the middle of the end face, meets the wall once the coupler has pushed back by its protrusion; its force goes through
the crush springs (thesis 4.2, 5.3, 7.2: in the tests the cars pitched down while the coupler was in contact and up
once the face met the wall; the lead end rose 6 in, about 1 in in the model, whose only contact is at the coupler).
The face's height is fitted too: the thesis places it only "approximately in the middle of the front face" (4.2),
and where an end face first meets a wall is the structure's (collision posts, anticlimber), not a stated number.
Null (None): the coupler sphere alone, welded to the end plate."""
from drake_railcrash.diagnose.effects.base import Effect, Parameter, wall_model


def _overrides(p, sc):
    if p["pushback_force_lbf"] is None:
        return {"front_face.enabled": False}
    return {"front_face.enabled": True, "front_face.pushback_force_lbf": p["pushback_force_lbf"],
            "front_face.height_ft": p["face_height_ft"]}


EFFECT = Effect(
    name="front_face_contact",
    description="coupler push-back and a face contact on the end plate, engaging after the coupler's protrusion",
    parameters=(Parameter("pushback_force_lbf", 2.0e4, 2.0e6, None, log=True,
                          doc="force at which the coupler pushes back: sets the split between coupler and face"),
                Parameter("face_height_ft", 5.0, 10.0, None, default=7.725,
                          doc="face contact's height above the rail: where the end face first meets the wall")),
    overrides=_overrides,
    changes="front_face.enabled, front_face.pushback_force_lbf, front_face.height_ft",
    thesis="4.2, 5.3, 7.2: the contact point moves from the coupler to the front face",
    shared=lambda p, sc: {"pushback_force_lbf": p["pushback_force_lbf"], "face_height_ft": p["face_height_ft"]},
    applies=wall_model,
)
