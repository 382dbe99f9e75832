"""Collisions of two consists (model/collision.py, issue 16): the energy balance and the momentum of a short
car-to-car impact, the CEM crush sequence, and the wall scenarios left as they were.

Independent expectations: the energy of the whole plant (kinetic + potential + the work of every force system)
stays what it was at t = 0 (the thesis's Chapter 4 check, within the issue's 2 %); the forces between the two cars
are internal, so the plant's momentum along the track is conserved while the wheel/rail forces (the only external
longitudinal ones) do next to no work; the CEM sequence is RTD2004-66045's (push-back coupler, then the sliding sill
and primary absorbers, then the roof absorbers).
"""
import numpy as np
import pytest

from drake_railcrash import units as u
from drake_railcrash.config.scenario import load_scenario, scenario_from_dict
from drake_railcrash.pipeline import run


def _collision(moving, standing, speed_mph, duration_s, **sections):
    data = {"name": "t", "simulation": {"duration_s": duration_s},
            "collision": {"enabled": True, "moving": moving, "standing": standing, "moving_speed_mph": speed_mph}}
    for k, v in sections.items():
        data.setdefault(k, {}).update(v)
    return scenario_from_dict(data)


@pytest.fixture(scope="module")
def car_to_car():
    return run(_collision(["cab_car"], ["cab_car"], 20.0, 0.1))


def test_short_car_to_car_impact_keeps_the_energy_balance_within_2_percent(car_to_car):
    res, s = car_to_car
    assert s["energy_balance_max_drift"] < 0.02
    # not a vacuous balance: a large part of the kinetic energy has gone into the interface and the ends
    assert s["energy_dissipated_fraction"] > 0.2
    assert s["final_kinetic_energy_ftlbf"] < 0.8 * s["kinetic_energy_ftlbf"]


def test_momentum_along_the_track_is_conserved_between_two_free_cars(car_to_car):
    res, s = car_to_car
    plant = res.run.model.plant
    ctx = plant.CreateDefaultContext()
    X = res.run.x
    p = []
    for k in range(0, X.shape[1], 10):
        plant.SetPositionsAndVelocities(ctx, X[:, k])
        p.append(plant.CalcSpatialMomentumInWorldAboutPoint(ctx, np.zeros(3)).translational()[0])
    p = np.array(p)
    assert np.max(np.abs(p - p[0])) < 1e-3 * abs(p[0])
    # the struck car has taken up a real share of it (the momentum moved from one car to the other)
    a, b = res.vehicles
    assert b.v[-1, 0] > 0.2 * a.v[0, 0]
    assert s["work_fraction_by_system"]["wheel_rail"] < 0.01


def test_cem_end_crushes_in_sequence_push_back_then_primary_absorbers_then_roof():
    res, s = run(load_scenario("cem-single-car", {"simulation.duration_s": 0.15}))
    t = res.t
    it = res.interfaces[0][2]
    end = res.end("A1.front")
    pushed = np.flatnonzero(it["pushback_a_m"] > 0.01 * u.FT)
    # the primary absorbers crushing: past their elastic rise (crush_cem_primary.csv: 0.05 ft; the push-back force,
    # below the absorbers' plateau, only loads them elastically)
    primary = np.flatnonzero(end.crush > 0.06 * u.FT)
    roof_at = 0.5 * u.FT                     # crush_cem_roof.csv: the roof absorbers start after 0.5 ft
    roof = np.flatnonzero(end.crush > roof_at + 0.01 * u.FT)
    assert pushed.size and primary.size and roof.size
    assert t[pushed[0]] < t[primary[0]] < t[roof[0]]
    # the push-back coupler strokes before the end structure starts to crush: into the wall, until the end face
    # meets it, by (about) its protrusion
    k = primary[0]
    assert it["pushback_a_m"][k] > 0.5 * load_scenario("cem-single-car").cem_end.coupler_protrusion_ft * u.FT
    assert s["energy_balance_max_drift"] < 0.02


def test_a_wall_scenario_builds_no_collision_systems_and_keeps_its_summary(car_to_car):
    from drake_railcrash.model.builder import make_consist_diagram
    collision_names = {s.get_name() for s in car_to_car[0].run.model.diagram.GetSystems()}
    assert {"end_interfaces", "end_structures"} <= collision_names
    sc = load_scenario("single-car", {"simulation.duration_s": 0.01})
    assert not sc.collision.enabled
    model = make_consist_diagram(sc)
    names = {s.get_name() for s in model.diagram.GetSystems()}
    assert not any(n in names for n in ("end_interfaces", "end_structures"))
    res, s = run(sc)
    assert getattr(res, "kind", "wall") != "collision"
    for key in ("fra_238_707", "interfaces", "ends", "override", "lead_crush_ft"):
        assert key not in s
    for key in ("max_crush_ft", "peak_accel_g", "energy_check_wall", "kinetic_energy_ftlbf", "siv_commuter_mph"):
        assert key in s


@pytest.mark.parametrize("a, b, gap_ft", [
    ((1.0, 2e5, 1.5, False), (1.0, 0.0, 0.0, False), 0.5),    # push-back 1.5 ft against a rigid 1 ft head
    ((1.0, 2e5, 2.5, False), (1.0, 0.0, 0.0, False), 0.0),
    ((1.0, 3.5e5, 1.0, True), (1.0, 0.0, 0.0, False), 0.0),   # sheared off: out of the way
    ((1.0, 0.0, 0.0, False), (1.5, 0.0, 0.0, False), 2.5),    # two rigid couplers
    ((1.0, 2e5, 1.5, False), (1.0, 2e5, 1.5, False), 0.0),
    ((1.0, 0.0, 0.0, False), (0.0, 0.0, 0.0, False), 0.0),    # no head on B (buffers): nothing to strut
])
def test_coupler_strut_is_the_protrusions_less_the_strokes(a, b, gap_ft):
    """(protrusion ft, push-back force lbf, stroke ft, shears) of each end."""
    from dataclasses import replace

    from drake_railcrash.config.collision import EndParams, coupler_strut
    base = EndParams.from_scenario(load_scenario("fra-238-707"), "cem_end")

    def end(prot, pb, stroke, shears):
        return replace(base, coupler_protrusion=prot * u.FT, pushback_force=pb * u.LBF,
                       pushback_stroke=stroke * u.FT, coupler_shears=shears)
    assert coupler_strut(end(*a), end(*b)) == pytest.approx(gap_ft * u.FT, abs=1e-12)


def test_a_push_back_stroke_short_of_the_mating_coupler_leaves_the_load_on_the_couplers():
    """A CEM cab car at 20 mph into a standing locomotive whose rigid coupler protrudes 1 ft, as the cab car's does:
    with 2.5 ft of push-back the anticlimbers engage once the heads have pushed back the two protrusions (the
    geometry: 2 ft); with 1.5 ft the heads become a solid strut 0.5 ft short, carry the whole collision, and their
    sphere-on-sphere contact (unstable to a vertical offset) lifts the cab car's underframe."""
    out = {}
    for stroke in (1.5, 2.5):
        res, s = run(_collision(["cab_car"], ["locomotive"], 20.0, 0.25,
                                cab_car={"front_end": "cem_end", "rear_end": "cem_end"},
                                cem_end={"pushback_stroke_ft": stroke}))
        _, ov, d = res.interfaces[0]
        out[stroke] = (s, ov, d, np.flatnonzero(d["engaged"] > 0))
    s, ov, d, eng = out[1.5]
    assert s["colliding_coupler_strut_ft"] == pytest.approx(0.5)
    assert any("solid strut" in w for w in s["warnings"])
    assert eng.size == 0
    assert d["head_force_N"].sum() > 0.99 * d["force_N"].sum()
    short_rise = ov.max_elevation_change
    s, ov, d, eng = out[2.5]
    assert s["colliding_coupler_strut_ft"] == 0.0 and not s["warnings"]
    assert eng.size
    assert d["pushback_a_m"][eng[0]] == pytest.approx(2.0 * u.FT, abs=0.1 * u.FT)
    assert d["head_force_N"].sum() < 0.6 * d["force_N"].sum()
    assert ov.max_elevation_change < 4.0 * u.IN < short_rise


def _carrier_model(cap):
    from drake_railcrash.model.collision import make_collision_diagram
    cem = {"front_end": "cem_end", "rear_end": "cem_end"}
    return make_collision_diagram(_collision(["cab_car", "coach"], ["locomotive"], 20.0, 0.4, cab_car=cem,
                                             coach=cem, collision={"connected_vertical_offset_in": 2.0,
                                                                   "coupler_carrier_capacity_lbf": cap}))


def test_coupler_carriers_resist_the_vertical_shear_equal_and_opposite_up_to_their_capacity():
    """49 CFR 238.207's carriers as a vertical shear between the coupled pivots: restoring with the stated stiffness
    from the rest geometry (the 2 in 238.707(b) offset carries next to nothing at rest), capped at the capacity, and
    an internal force: no net force or moment on the two vehicles."""
    m = _carrier_model(1e5)
    law = m.systems["coupler"].law
    plant = m.plant
    ctx = plant.CreateDefaultContext()
    x0 = np.concatenate([m.x_rest, np.zeros(plant.num_velocities())])
    coach = plant.GetBodyByName("car_body", m.vehicles[1].instance)
    iz = coach.floating_positions_start() + 6
    k_c, cap = 1.2e7 * u.LBF_PER_FT, 1e5 * u.LBF
    col = law.diagnostic_names.index("joint1.carrier_force_N")
    tau0, rows0 = law.values(x0.tolist())
    rest = rows0[col]
    assert abs(rest) < 0.02 * cap                     # the suspension's settling in the static solve
    for dz in (0.05 * u.IN, -0.05 * u.IN, 2.0 * u.IN, -2.0 * u.IN):
        x = x0.copy()
        x[iz] += dz
        tau, rows = law.values(x.tolist())
        fc = rows[col]
        if abs(dz) > 1.0 * u.IN:
            assert fc == pytest.approx(np.sign(dz) * cap, rel=1e-9)     # on the lead car: up when the coach rises
            continue
        assert fc - rest == pytest.approx(k_c * dz, rel=0.02)
        # what the shear adds is internal to the two vehicles: no net force, no net moment about the origin
        tau_c = np.asarray(tau) - np.asarray(tau0)
        plant.SetPositionsAndVelocities(ctx, x)
        net_f, net_m = np.zeros(3), np.zeros(3)
        for b in (plant.GetBodyByName("car_body", v.instance) for v in m.vehicles[:2]):
            v0 = b.floating_velocities_start_in_v()
            p = plant.EvalBodyPoseInWorld(ctx, b).translation()
            net_f += tau_c[v0 + 3: v0 + 6]
            net_m += tau_c[v0: v0 + 3] + np.cross(p, tau_c[v0 + 3: v0 + 6])
        assert np.abs(net_f).max() < 0.01 * k_c * abs(dz)
        assert np.abs(net_m).max() < 0.01 * k_c * abs(dz) * 1.0
        # the coach is pushed back toward its rest offset
        assert np.sign(tau_c[coach.floating_velocities_start_in_v() + 5]) == -np.sign(dz)


def test_without_carriers_a_compressed_coupler_amplifies_a_vertical_offset_and_with_them_it_is_held():
    """A CEM cab car and coach, the coach 2 in up at the joint (238.707(b)), at 20 mph into a standing locomotive: a
    pin free to swing vertically is unstable in compression (the offset grows while the ends never meet); the
    carriers hold it."""
    out = {}
    for cap in (0.0, 1e5):
        cem = {"front_end": "cem_end", "rear_end": "cem_end"}
        _, s = run(_collision(["cab_car", "coach"], ["locomotive"], 20.0, 0.4, cab_car=cem, coach=cem,
                              collision={"connected_vertical_offset_in": 2.0, "coupler_carrier_capacity_lbf": cap}))
        out[cap] = s
        assert s["energy_balance_max_drift"] < 0.02
    free = out[0.0]["fra_238_707"]["connected_elevation_change_in"]
    held = out[1e5]["fra_238_707"]["connected_elevation_change_in"]
    assert free > 1.0
    assert held < 0.25 * free


def test_grouped_static_solve_finds_the_dense_solves_equilibrium(monkeypatch):
    """model/equilibrium.py's grouped differences (one residual per colour of vehicles that do not act on each other)
    against scipy's dense differences, a second method: the same rest state of a 4-vehicle collision model, reached
    from the vehicles' assembled poses."""
    import functools

    import drake_railcrash.model.collision as mc
    import drake_railcrash.model.equilibrium as eq
    sc = _collision(["cab_car", "coach", "coach"], ["locomotive"], 20.0, 0.01,
                    collision={"connected_vertical_offset_in": 2.0})
    solves, lsq = [], eq.least_squares

    def recording(*args, **kw):
        solves.append("jac" in kw)
        return lsq(*args, **kw)
    monkeypatch.setattr(eq, "least_squares", recording)
    q = {}
    for grouped in (True, False):
        monkeypatch.setattr(mc, "static_equilibrium", functools.partial(eq.static_equilibrium, grouped=grouped))
        m = mc.make_collision_diagram(sc)
        q[grouped] = np.asarray(m.x_rest)[:m.plant.num_positions()]
    assert solves == [True, False]           # the grouped solve met the tolerance itself, no dense fallback
    assert np.max(np.abs(q[True] - q[False])) < 1e-9
    # not a trivial rest: the bodies have settled on their springs from the assembled poses
    bodies = [m.plant.GetBodyByName("car_body", v.instance) for v in m.vehicles]
    z = [q[True][b.floating_positions_start() + 6] for b in bodies]
    posed = m.plant.CreateDefaultContext()
    assert max(abs(zi - m.plant.GetFreeBodyPose(posed, b).translation()[2]) for zi, b in zip(z, bodies)) > 1e-3
