"""The stated test conditions a diagnosis scales: impact speed, vehicle masses and crush force levels, for the wall
model's scenario and for a collision's (issue 16), so that the nuisance fit (attribution.nuisance_scenario) and the
validation Monte Carlo (validation.input_samples) treat both alike.

Wall model: `consist.speed_mph` (and the trailing car's own speed when stated), `car` and `trailing_car` masses, the
three Table 3-1 curve types' scales. Collision: `collision.moving_speed_mph` (and a standing consist's own speed
when it moves), the mass of every vehicle type in either consist, the crush scale of every end type they carry.
"""
from __future__ import annotations


def mass_sections(scenario):
    """The scenario sections whose `total_mass_lbm` states a vehicle's mass, the impacting car's first."""
    if scenario.collision.enabled:
        c = scenario.collision
        return list(dict.fromkeys(r for r in list(c.moving) + list(c.standing) if r != "wall"))
    return ["car"] + (["trailing_car"] if scenario.consist.cars > 1 else [])


def crush_keys(scenario):
    """The scenario keys scaling each crush curve's force level."""
    if scenario.collision.enabled:
        ends = []
        for role in mass_sections(scenario):
            v = getattr(scenario, role)
            ends += [v.front_end, v.rear_end]
        return [f"{e}.crush_scale" for e in dict.fromkeys(ends)]
    return ["crush.draft_sill_scale", "crush.side_sill_scale", "crush.roof_sill_scale"]


def impact_speed_mph(scenario):
    """The stated speed of the impacting car (a collision: the moving consist's)."""
    return scenario.collision.moving_speed_mph if scenario.collision.enabled else scenario.consist.speed_mph


def _get(scenario, key):
    section, name = key.split(".")
    return getattr(getattr(scenario, section), name)


def speed_overrides(scenario, factor):
    """Every stated speed times `factor`."""
    if scenario.collision.enabled:
        c = scenario.collision
        over = {"collision.moving_speed_mph": c.moving_speed_mph * factor}
        if c.standing_speed_mph > 0:
            over["collision.standing_speed_mph"] = c.standing_speed_mph * factor
        return over
    over = {"consist.speed_mph": scenario.consist.speed_mph * factor}
    if scenario.consist.trailing_speed_mph >= 0:
        over["consist.trailing_speed_mph"] = scenario.consist.trailing_speed_mph * factor
    return over


def mass_overrides(scenario, factors):
    """Each vehicle section's mass times its factor (factors in mass_sections order; a shorter list repeats its
    last factor)."""
    secs = mass_sections(scenario)
    f = list(factors) + [factors[-1]] * (len(secs) - len(factors))
    return {f"{s}.total_mass_lbm": getattr(scenario, s).total_mass_lbm * x for s, x in zip(secs, f)}


def crush_overrides(scenario, factors):
    """Each crush scale times its factor (crush_keys order)."""
    return {k: _get(scenario, k) * x for k, x in zip(crush_keys(scenario), factors)}


SUSPENSION_KEYS = ("suspension.vertical_stiffness_scale", "suspension.vertical_damping_scale",
                   "suspension.lateral_stiffness_lbf_per_ft", "suspension.lateral_damping_lbf_s_per_ft")


def suspension_overrides(scenario, factors):
    """The secondary suspension's vertical and lateral stiffness and damping times their factors (SUSPENSION_KEYS
    order; one suspension for every truck of the consist)."""
    return {k: _get(scenario, k) * float(x) for k, x in zip(SUSPENSION_KEYS, factors)}


def body_overrides(scenario, inertia_factors, cg_shifts_in):
    """Each car body's roll, pitch and yaw inertia scales times its factor and its CG height shifted by its
    inches (mass_sections order; sections without a car body, and zero changes, give no key)."""
    over = {}
    for s, fi, dz in zip(mass_sections(scenario), inertia_factors, cg_shifts_in):
        v = getattr(scenario, s)
        if not hasattr(v, "body_cg_shift_in"):
            continue
        if fi != 1.0:
            over.update({f"{s}.body_{a}_inertia_scale": getattr(v, f"body_{a}_inertia_scale") * float(fi)
                         for a in ("roll", "pitch", "yaw")})
        if dz != 0.0:
            over[f"{s}.body_cg_shift_in"] = v.body_cg_shift_in + float(dz)
    return over
