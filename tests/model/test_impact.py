"""The ADAMS IMPACT law against its formula, including the damping STEP (thesis 3.2.1, Appendix F)."""
import numpy as np
import pytest

from drake_railcrash.model.forces.adams import adams_step, impact_force
from drake_railcrash.model.forces.wall_impact import QUANTITIES

K, E, C, D, X1 = 8.76e8, 1.2, 2.92e5, 0.003, 30.63


def test_step_is_adams_cubic():
    assert adams_step(0.0, 0.0, 1.0, 1.0, 3.0) == 1.0
    assert adams_step(1.0, 0.0, 1.0, 1.0, 3.0) == 3.0
    assert adams_step(0.5, 0.0, 1.0, 1.0, 3.0) == pytest.approx(2.0)
    s = 0.25
    assert adams_step(s, 0.0, 0.0, 1.0, 1.0) == pytest.approx(3 * s ** 2 - 2 * s ** 3)
    h = 1e-6    # zero slope at both ends
    assert (adams_step(h, 0, 0, 1, 1) - adams_step(0, 0, 0, 1, 1)) / h < 1e-5


def test_separated_is_zero():
    assert impact_force(X1 + 1e-6, -5.0, X1, K, E, C, D) == 0.0
    assert impact_force(X1 + 1.0, 5.0, X1, K, E, C, D) == 0.0


def test_stiffness_and_damping_terms():
    for pen, vel in [(1e-3, -1.0), (5e-3, -3.0), (2e-2, 0.5), (0.1, -10.0)]:
        x = X1 - pen
        s = np.clip((x - (X1 - D)) / D, 0, 1)
        c = C + (0 - C) * s * s * (3 - 2 * s)
        expect = max(K * pen ** E - c * vel, 0.0)
        assert impact_force(x, vel, X1, K, E, C, D) == pytest.approx(expect, rel=1e-9)
    # beyond the damping depth the full damping applies
    assert impact_force(X1 - 2 * D, -1.0, X1, K, E, C, D) == pytest.approx(K * (2 * D) ** E + C)


def test_never_pulls():
    assert impact_force(X1 - 1e-4, 50.0, X1, K, E, C, D) == 0.0


def test_continuous_at_first_contact():
    f = [impact_force(X1 - p, -15.0, X1, K, E, C, D) for p in (1e-9, 1e-7, 1e-5)]
    assert f[0] < 1.0 and f[0] <= f[1] <= f[2]


# ----------------------------------------------------------------------------- coupler push-back and face contact


@pytest.fixture(scope="module")
def pushback_model():
    from drake_railcrash.model.builder import make_consist_diagram
    from drake_railcrash.config.scenario import load_scenario
    sc = load_scenario("single-car", {"front_face.enabled": True})
    return make_consist_diagram(sc)


def _advanced(model, delta):
    """The rest state with the car (body, and the end plate with it) moved forward by delta (m), at rest."""
    plant = model.plant
    x = np.concatenate([model.x_rest, np.zeros(plant.num_velocities())])
    qs = model.cars[0].body.floating_positions_start()
    x[qs + 4] += delta
    return x


def test_pushback_law(pushback_model):
    """Rigid below the push-back force; above it the coupler is pushed back so that the contact carries exactly the
    push-back force (the excess penetration becomes travel); solid past the travel; the face engages only once the
    coupler has pushed back by its protrusion, and acts on the end plate (through the crush springs)."""
    from drake_railcrash import units as u
    m = pushback_model
    imp = m.systems["impact"]
    sc = m.scenario
    ft = u.FT
    k = 6.0e7 * u.LBF / ft ** 1.2
    f_pb = sc.front_face.pushback_force_lbf * u.LBF
    p, travel = sc.front_face.protrusion_ft * ft, sc.front_face.pushback_travel_ft * ft
    gap = sc.simulation.gap_ft * ft
    pen_y = (f_pb / k) ** (1 / 1.2)
    assert imp.has_pushback and imp.n == 2 and all(imp.points.has_slide)     # both spheres on the end plate

    def run(pen, stored=0.0):
        tau, rows, us = imp.contact(_advanced(m, gap + pen).tolist(), [stored, 0.0])
        return rows[0], rows[len(QUANTITIES)], us[0]
    # below the push-back force: rigid, the plain IMPACT law
    fc, ff, uu = run(0.005 * ft)
    assert uu == 0.0 and fc == pytest.approx(k * (0.005 * ft) ** 1.2, rel=1e-6) and ff == 0.0
    assert fc < f_pb
    # above it: pushed back, the coupler carries the push-back force, the travel is the excess penetration
    fc, ff, uu = run(0.3 * ft)
    assert fc == pytest.approx(f_pb, rel=1e-9) and uu == pytest.approx(0.3 * ft - pen_y, rel=1e-6) and ff == 0.0
    # plastic: from a stored travel the coupler does not return, and is rigid again below the force
    fc, ff, uu = run(0.3 * ft, stored=0.3 * ft - 0.5 * pen_y)
    assert uu == pytest.approx(0.3 * ft - 0.5 * pen_y) and fc == pytest.approx(k * (0.5 * pen_y) ** 1.2, rel=1e-6)
    # the face: nothing until the coupler has pushed back by the protrusion, then the IMPACT law on the rest
    fc, ff, uu = run(p - 1e-4)
    assert ff == 0.0 and uu < p
    x = _advanced(m, gap + p + 0.01 * ft)
    P, _, _ = imp.points.evaluate(x)
    pen_f = imp.spheres[1].contact_distance - np.linalg.norm(P[1] - imp.wall[1])        # about 0.01 ft (the car's rest pitch: 5e-5 rad)
    assert pen_f == pytest.approx(0.01 * ft, rel=0.05)
    fc, ff, uu = run(p + 0.01 * ft)
    assert ff == pytest.approx(k * pen_f ** 1.2, rel=1e-9) and fc == pytest.approx(f_pb, rel=1e-9)
    # solid past the travel: the contact law again, above the push-back force
    fc, ff, uu = run(travel + 0.02 * ft)
    assert uu == pytest.approx(travel) and fc == pytest.approx(k * (0.02 * ft) ** 1.2, rel=1e-6) and fc > f_pb


def test_pushback_travel_is_a_discrete_state(pushback_model):
    """The update stores what the output used, and the output with the stored travel is unchanged."""
    m = pushback_model
    imp = m.systems["impact"].law
    ctx = imp.CreateDefaultContext()
    x = _advanced(m, (m.scenario.simulation.gap_ft + 0.4) * 0.3048)
    imp.get_input_port(0).FixValue(ctx, x)
    out1 = imp.get_output_port(0).Eval(ctx).copy()
    state = ctx.get_discrete_state().Clone()
    imp._update(ctx, state)
    ctx.SetDiscreteState(state.get_vector().value())
    u_stored = ctx.get_discrete_state_vector().GetAtIndex(0)
    assert u_stored > 0.3 * 0.3048
    out2 = imp.get_output_port(0).Eval(ctx)
    np.testing.assert_allclose(out2, out1, rtol=1e-9, atol=1e-6)


# ----------------------------------------------------------------------------- lateral offsets against the wall

def _first_contact(overrides, pen_ft=0.01):
    """(Fx, Fy, Fz) on the car (N) and the yaw moment about the car body CG (N m) at pen_ft of penetration from the
    rest state, and the coupler sphere's rest y (m)."""
    from drake_railcrash import units as u
    from drake_railcrash.config.scenario import load_scenario
    from drake_railcrash.model.builder import make_consist_diagram
    m = make_consist_diagram(load_scenario("single-car", overrides))
    imp = m.systems["impact"]
    x = _advanced(m, (m.scenario.simulation.gap_ft + pen_ft) * u.FT)
    _, _, _, F = imp.compute(x)
    P, _, _ = imp.points.evaluate(x)
    body = m.plant.GetBodyByName("car_body", m.cars[0].instance)
    ctx = m.plant.CreateDefaultContext()
    m.plant.SetPositionsAndVelocities(ctx, x)
    cg = body.EvalPoseInWorld(ctx).multiply(body.default_spatial_inertia().get_com())
    r = P[0] - cg
    return F[0], r[0] * F[0][1] - r[1] * F[0][0], P[0][1]


def test_an_eccentric_contact_on_the_flat_wall_pushes_straight_back():
    """contact_lateral_ft moves the coupler sphere and its wall sphere together: the force is normal to the
    (flat) wall, its yaw moment F d; sphere_lateral_ft moves the sphere alone against the wall sphere on the
    centre line, which turns the force by d over the radii (the thesis's perturbation of its direction, 6.3)."""
    from drake_railcrash import units as u
    d = 0.8
    F0, M0, y0 = _first_contact({})
    Fc, Mc, yc = _first_contact({"impact.contact_lateral_ft": d})
    Fs, Ms, ys = _first_contact({"impact.sphere_lateral_ft": d})
    assert yc - y0 == pytest.approx(d * u.FT) and ys - y0 == pytest.approx(d * u.FT)
    assert Fc[0] == pytest.approx(F0[0], rel=1e-6) and Fc[0] < 0
    assert abs(Fc[1]) < 1e-9 * abs(Fc[0])
    assert Mc == pytest.approx(-Fc[0] * d * u.FT, rel=1e-6)
    x1 = (100.0 + 0.5) * u.FT
    assert Fs[1] / -Fs[0] == pytest.approx(d * u.FT / x1, rel=1e-3)


@pytest.mark.parametrize("key, value", [("impact.sphere_lateral_ft", 3.0), ("impact.sphere_height_ft", 13.0)])
def test_a_sphere_beyond_the_wall_sphere_is_refused_naming_its_offset(key, value):
    """On a 1-ft wall sphere (x1 = 1.5 ft) a coupler sphere 3 ft to the side, or ~9 ft above a wall at the
    rest height, never meets it: the build refuses, naming the key whose offset is the larger."""
    from drake_railcrash.config.scenario import load_scenario
    from drake_railcrash.errors import InputError
    from drake_railcrash.model.builder import make_consist_diagram
    over = {"impact.wall_radius_ft": 1.0, key: value}
    if key == "impact.sphere_height_ft":
        over["impact.wall_follows_sphere"] = False
    with pytest.raises(InputError) as e:
        make_consist_diagram(load_scenario("single-car", over))
    assert key in str(e.value) and "exceeds the radii" in str(e.value)
