"""Wall friction: Coulomb friction (regularised) between the contact spheres and the wall (thesis 4.2: the model's
wall is frictionless; a real wall resists the end's vertical and lateral sliding)."""
from drake_railcrash.diagnose.effects.base import Effect, Parameter, wall_model

EFFECT = Effect(
    name="wall_friction",
    description="friction coefficient between the car's contact spheres and the wall",
    parameters=(Parameter("friction_coefficient", 0.0, 0.8, 0.0, doc="dimensionless"),),
    overrides=lambda p, sc: {"impact.friction": p["friction_coefficient"]},
    changes="impact.friction",
    thesis="4.2: frictionless wall assumed",
    shared=lambda p, sc: {"friction_coefficient": p["friction_coefficient"]},
    applies=wall_model,
)
