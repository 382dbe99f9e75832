"""Turns a run's raw logs into the quantities the field compares (thesis Appendices A, B; Chapters 5, 6).

Everything here is SI; `summary()` converts once to the US customary keys of summary.json. Car body channels are
taken at the car body's centre of gravity (its link origin; on an elastic body the CG station of its lumped bar,
model.flexibility.axial_motion, and the rear end on the rear segment): acceleration by differentiating the logged
velocity, expressed in the car body frame (x forward, y left, z up). Wall force estimate m1 a1 + m2 a2 + ...
(Appendix A); crush of the impacting car = the lead end's crush, the spring crush plus the coupler's push-back
travel (up to its protrusion) when the coupler pushes back (the model's measure; the test's was double-integrated CG
displacement). Vertical rise (front end, CG) is reported during the impact (to the last contact with the wall):
after the car leaves the wall the model's compression-only suspension (ADAMS IMPACT elements, as in the thesis) lets
the body fly off its trucks, which the tests did not show; the whole-run maximum is reported beside it.

Energy checks. The primary figure is Chapter 4's (`thesis_energy_check`): "both forces were plotted as a function of
spring crush at the lead end of the car. These two curves were then integrated ... compared with the total kinetic
energy" (Section 4.1; Table 4-2): int F d(lead-end crush) from first contact to maximum crush, for F = m a (the whole
consist's sum m_i a_i, Appendix A) and for the wall contact force, with the thesis's sign,
(1/2 m v^2 - int F dx) / (1/2 m v^2). It is short at low speed by the energy stored elastically in the impact spheres'
interpenetration, which moves the car without crushing the springs (at 5 mph 0.042 ft of penetration against 0.051 ft
of spring crush): not by rebound, which comes after maximum crush. Beside it, under its own name, the whole-loop
consist balance (`interface_energies`): the energy absorbed, int F dx over the whole loop (loading and unloading, to
the last contact with the wall), for F = m a against the lead car's CG displacement and for the wall contact force
against the crush, plus in a consist the energy absorbed at every coupled joint; short by the rebound kinetic energy.
For the impact stiffness study (Section 4.1): the energy the crush springs absorb (int of the summed spring forces
d crush over the whole run, a fraction of 1/2 m v^2) and the largest interpenetration of the impact spheres.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_railcrash import units as u
from drake_railcrash.config.curves import unloaded_crush
from drake_railcrash.model.flexibility import (
    BODY_HALF_LENGTH,
    axial_motion,
    body_segments,
)
from drake_railcrash.model.kinematics import rotations
from drake_railcrash.processing.cfc import cfc_filter
from drake_railcrash.processing.metrics import work_integral
from drake_railcrash.sim.energy import energy_balance

FRONT_END_X = BODY_HALF_LENGTH
FLOOR_Z = 3.725 * u.FT


@dataclass
class CarResult:
    position: int
    mass: float
    a: np.ndarray          # (n, 3) body-frame acceleration, m/s^2 (x forward)
    v: np.ndarray          # (n, 3) world velocity of the CG, m/s
    d: np.ndarray          # (n, 3) world displacement of the CG from t = 0, m
    front: np.ndarray      # (n, 3) world displacement of the body's front end (floor level), m
    rear: np.ndarray       # (n, 3) world displacement of the body's rear end, m
    front_pos: np.ndarray  # (n, 3) world position of the front end, m
    rear_pos: np.ndarray


@dataclass
class Results:
    t: np.ndarray
    cars: list
    crush: np.ndarray             # the lead end's crush (m): spring crush plus the coupler's push-back travel
    spring_forces: np.ndarray     # (5, n) N
    wall_force: np.ndarray        # magnitude sum over spheres, N
    wall_fx: np.ndarray           # x component on the car (negative = pushing back), N
    ma_force: np.ndarray          # -sum m_i a_x,i (unfiltered), N
    suspension: dict
    couplers: dict
    energy: dict
    run: object
    spring_crush: np.ndarray = None   # the end plate's travel into the body (m), the crush springs' crush
    pushback: np.ndarray = None       # the coupler's push-back travel on the end plate (m; 0 without push-back)
    extra: dict = field(default_factory=dict)


def process(run, energy=None):
    """Results of a RunLog (energy: its sim.energy.energy_balance, computed here if not given)."""
    m = run.model
    plant = m.plant
    nq = plant.num_positions()
    t, X = run.t, run.x
    cars = []
    for car in m.cars:
        b = car.body
        qs, vs = b.floating_positions_start(), nq + b.floating_velocities_start_in_v()
        R = rotations(X[qs:qs + 4].T)
        p0 = X[qs + 4:qs + 7].T
        p, v = p0, X[vs + 3:vs + 6].T
        rf = np.array([FRONT_END_X, 0.0, FLOOR_Z - _cg_height(m, car)])
        rr = np.array([-FRONT_END_X, 0.0, FLOOR_Z - _cg_height(m, car)])
        fp = p0 + np.einsum("nij,j->ni", R, rf)
        rp = p0 + np.einsum("nij,j->ni", R, rr)
        flex = body_segments(plant, m.params, car)
        if flex is not None:
            w = X[vs:vs + 3].T
            x_hat = R[:, :, 0]
            uc, ucd = axial_motion(flex, X, nq, 0.0)
            p = p0 + x_hat * uc[:, None]
            v = v + x_hat * ucd[:, None] + np.cross(w, x_hat * uc[:, None])
            rp = rp + x_hat * axial_motion(flex, X, nq, -FRONT_END_X)[0][:, None]
        aw = np.gradient(v, t, axis=0)
        ab = np.einsum("nji,nj->ni", R, aw)
        cars.append(CarResult(car.position, car.mass, ab, v, p - p[0], fp - fp[0], rp - rp[0], fp, rp))
    crush = run.diagnostics["crush"]
    impact = run.diagnostics["impact"]
    spring_crush = crush["crush_m"]
    pushback = impact["coupler.pushback_m"]
    front_face = m.scenario.front_face
    lead_end = spring_crush + (np.minimum(pushback, front_face.protrusion_ft * u.FT) if front_face.enabled
                               else pushback)
    wall_force = impact.stack("force_N").sum(0)
    wall_fx = impact.stack("fx_N").sum(0)
    ma = -sum(c.mass * c.a[:, 0] for c in cars)
    sus = run.diagnostics["suspension"]
    suspension = {"vertical": sus.stack("vertical_force_N"), "compression": sus.stack("compression_m"),
                  "lateral": sus.stack("lateral_force_N"), "pin": sus.stack("pin_force_N")}
    couplers = {}
    if "coupler" in run.diagnostics:
        co = run.diagnostics["coupler"]
        couplers = {"force": co.stack("force_N"), "travel": co.stack("travel_m"),
                    "lateral_offset": co.stack("lateral_offset_m"), "vertical_offset": co.stack("vertical_offset_m"),
                    "lateral_force": co.stack("lateral_force_N")}
        if "end_contact" in run.diagnostics:
            ec = run.diagnostics["end_contact"]
            couplers["end_force"], couplers["end_gap"] = ec.stack("force_N"), ec.stack("gap_m")
    return Results(t=t, cars=cars, crush=lead_end, spring_forces=crush.stack("force_N"),
                   wall_force=wall_force, wall_fx=wall_fx, ma_force=ma, suspension=suspension, couplers=couplers,
                   energy=energy if energy is not None else energy_balance(run), run=run, spring_crush=spring_crush,
                   pushback=pushback)


def _cg_height(model, car):
    return model.x_rest[car.body.floating_positions_start() + 6]


def interface_energies(res, k_e):
    """Energy absorbed at each interface of the consist over the impact (samples [0, k_e)), J: the lead end, then
    each coupled joint (Sections 4.4, 6.3.1, generalised to a consist).

    ``ma``: the m a estimates, as from test data. Lead end: int (sum_i m_i a_i) dx_1 (the thesis's force-crush loop,
    x_1 the lead car's CG displacement). Joint j: the force decelerating the cars behind it, -sum_{i>j} m_i a_i,
    against its closure x_{j+1} - x_j. The sum telescopes to sum_i int m_i a_i dx_i, the consist's loss of kinetic
    energy, so the check is short by the rebound and by processing errors only, as for one car.
    ``force``: the model's own force elements: the wall contact force against the spring crush, each coupler's force
    against the closure of its two draft gears."""
    sl = slice(0, k_e)
    ma = [work_integral(res.ma_force[sl], res.cars[0].d[sl, 0])]
    force = [work_integral(res.wall_force[sl], res.crush[sl])]
    behind = res.ma_force[sl]
    for j in range(len(res.cars) - 1):
        behind = behind + res.cars[j].mass * res.cars[j].a[sl, 0]
        closure = res.cars[j + 1].d[sl, 0] - res.cars[j].d[sl, 0]
        ma.append(work_integral(behind, closure))
        force.append(work_integral(res.couplers["force"][j][sl], 2.0 * res.couplers["travel"][j][sl]))
    return {"ma": ma, "force": force}


def contact_end_index(res):
    """Index of the last sample in contact with the wall (the end of the impact)."""
    on = np.flatnonzero(res.wall_force > 0.0)
    return int(on[-1]) if on.size else len(res.t) - 1


def thesis_energy_check(res, ke):
    """Chapter 4's energy check (Sections 4.1, 4.4, Table 4-2): F against the lead end's crush, from first contact
    to maximum crush (the first sample of the largest crush). Returns the works int m a dx, int F_wall dx (J) and
    the checks (1/2 m v^2 - int F dx) / (1/2 m v^2), the thesis's sign (positive: energy missing)."""
    k = int(np.argmax(res.crush)) + 1
    w_ma = work_integral(res.ma_force[:k], res.crush[:k]) if k > 1 else 0.0
    w_wall = work_integral(res.wall_force[:k], res.crush[:k]) if k > 1 else 0.0
    return {"work_ma": w_ma, "work_wall": w_wall, "check_ma": (ke - w_ma) / ke, "check_wall": (ke - w_wall) / ke}


def elastic_recovery(res):
    """Elastic recovery, two ways (Section 5.3.1). ``springs``: the end structure's, from its force-crush law:
    maximum crush minus the crush at which the five springs' total force vanishes on their elastic lines
    (config.curves.unloaded_crush), exact, whatever the end plate does after the car leaves the wall. ``cg``: as the
    test's 4 in was read, off the force-displacement plot (Figure 5-4: m a, CFC 60, against the CG displacement):
    the CG displacement recovered from its maximum to the end of the unloading branch, where m a first falls to
    zero; it adds the impact sphere's elastic interpenetration to the springs' recovery. Returns (springs recovery,
    unloaded spring crush, cg recovery), m."""
    k = int(np.argmax(res.spring_crush))
    xm = float(res.spring_crush[k])
    x_set = unloaded_crush(res.run.model.systems["crush"].curves, xm)
    d = res.cars[0].d[:, 0]
    i = int(np.argmax(d))
    dt = float(np.median(np.diff(res.t)))
    ma60 = -sum(c.mass * cfc_filter(c.a[:, 0], dt, 60) for c in res.cars)
    off = np.flatnonzero(ma60[i:] <= 0.0)
    cg = float(d[i] - d[i + off[0]]) if off.size else float("nan")
    return xm - x_set, x_set, cg
