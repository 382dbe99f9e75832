"""Wall friction (model.forces.wall_impact): Coulomb friction that sticks. The bond against its return mapping, the
apparent mass it is scaled by against Drake's own Jacobian, and whole runs: a stuck end does not slide, the
tangential force never exceeds mu F_n, and once the end is held a larger coefficient changes nothing."""
import numpy as np
import pytest

from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.model.builder import make_consist_diagram
from drake_railcrash.model.forces.wall_impact import WallImpact
from drake_railcrash.sim.simulate import simulate

K = np.array([[4.0e10, 1.0e9], [1.0e9, 2.0e10]])
C = np.array([[3.0e7, 0.0], [0.0, 2.0e7]])
BOND = (*K.ravel(), *C.ravel(), *np.linalg.inv(K).ravel())


def test_bond_is_elastic_and_damped_below_the_cap():
    anchor = [0.1, 0.2, 0.3, 1.0]
    p, v = (0.1, 0.2 + 2e-6, 0.3 - 1e-6), (0.01, -0.02)
    fy, fz, nxt = WallImpact._friction(anchor, p, v, 1.0e6, BOND)
    expect = -K @ [2e-6, -1e-6] - C @ v
    assert (fy, fz) == pytest.approx(tuple(expect), rel=1e-9)
    assert nxt == anchor


def test_bond_slides_at_the_cap_and_carries_it_from_the_new_anchor():
    anchor = [0.0, 0.0, 0.0, 1.0]
    p, v, cap = (0.0, 1e-3, 5e-4), (0.0, 0.0), 2.0e5
    fy, fz, nxt = WallImpact._friction(anchor, p, v, cap, BOND)
    trial = -K @ [1e-3, 5e-4]
    assert np.hypot(fy, fz) == pytest.approx(cap, rel=1e-12)
    assert np.array([fy, fz]) / cap == pytest.approx(trial / np.linalg.norm(trial), rel=1e-12)
    held = -K @ [p[1] - nxt[1], p[2] - nxt[2]]
    assert held == pytest.approx([fy, fz], rel=1e-9)
    again = WallImpact._friction(nxt, p, v, cap, BOND)
    assert again[:2] == pytest.approx((fy, fz), rel=1e-9) and again[2] == pytest.approx(nxt)


def test_first_touch_sets_the_anchor_and_leaving_forgets_it():
    p = (1.0, 2.0, 3.0)
    assert WallImpact._friction([0.0, 0.0, 0.0, 0.0], p, (5.0, 5.0), 1e6, BOND) == (0.0, 0.0, [1.0, 2.0, 3.0, 1.0])
    assert WallImpact._friction([1.0, 2.0, 3.0, 1.0], p, (5.0, 5.0), 0.0, BOND) == (0.0, 0.0, [0.0] * 4)


def test_tangential_mass_matches_drakes_jacobian():
    """(J M^-1 J^T)^-1 for the coupler sphere's y, z, with J from PointSet, against J from Drake's
    CalcJacobianTranslationalVelocity of the same point."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_railcrash.model.builder import apply_inertias
    m = make_consist_diagram(load_scenario("single-car", {"impact.friction": 0.3}))
    imp = m.systems["impact"]
    plant = m.plant
    w = WallImpact.BOND_W / m.params.simulation.time_step
    L = np.array(imp._bonds[0][:4]).reshape(2, 2) / w ** 2
    ctx = plant.CreateDefaultContext()
    apply_inertias(m.inertias, ctx)
    plant.SetPositions(ctx, m.x_rest)
    frame = plant.GetFrameByName(imp.spheres[0].frame, m.cars[0].instance)
    J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame, np.array(imp.spheres[0].offset),
                                                plant.world_frame(), plant.world_frame())[1:3]
    expect = np.linalg.inv(J @ np.linalg.inv(plant.CalcMassMatrix(ctx)) @ J.T)
    np.testing.assert_allclose(L, expect, rtol=1e-6, atol=1e-6 * np.abs(expect).max())
    assert 1e3 < expect[1, 1] < m.scenario.car.total_mass_lbm * 0.4536      # between a truck's and the car's


def _run(mu, **extra):
    sc = load_scenario("single-car", {"impact.friction": mu, "simulation.duration_s": 0.3, **extra})
    m = make_consist_diagram(sc)
    log = simulate(m)
    d = log.diagnostics["impact"]
    fn, fy, fz = d["coupler.force_N"], d["coupler.fy_N"], d["coupler.fz_N"]
    imp = m.systems["impact"]
    z = np.array([imp.points.evaluate(log.x[:, k])[0][0][2] for k in range(log.x.shape[1])])
    on = fn > 1e4
    return fn, fy, fz, z, on


@pytest.fixture(scope="module")
def runs():
    return {mu: _run(mu) for mu in (0.0, 0.3, 0.7)}


def test_a_stuck_end_does_not_slide(runs):
    """Frictionless, the coupler sphere slides several millimetres on the wall while it pushes; with friction it is
    held (the thesis's test cars' ends pitched while the coupler was in contact, 5.3: that is what friction stops)."""
    slide = {mu: np.ptp(z[on]) for mu, (_, _, _, z, on) in runs.items()}
    assert slide[0.0] > 5e-3
    assert slide[0.3] < 1e-3 and slide[0.7] < 1e-3


def test_friction_never_exceeds_mu_fn_and_does_not_chatter(runs):
    for mu in (0.3, 0.7):
        fn, fy, fz, _, on = runs[mu]
        assert np.all(np.hypot(fy, fz) <= mu * fn * (1 + 1e-9) + 1e-6)
        assert np.sum(np.diff(np.sign(fz[on])) != 0) < 30
        assert np.abs(fz).max() > 1e4


def test_a_larger_coefficient_changes_nothing_once_the_end_is_held(runs):
    """Past the force spike (where 0.3 slips a little) both coefficients hold: the sphere's path differs by
    micrometres, against millimetres of sliding without friction."""
    z0, z3, z7 = runs[0.0][3], runs[0.3][3], runs[0.7][3]
    assert np.abs(z3 - z7).max() < 0.01 * np.abs(z0 - z7).max()
    assert np.abs(z3 - z7).max() < 1e-4


def test_the_bond_holds_in_a_continuous_integrator():
    fn, fy, fz, z, on = _run(0.7, **{"simulation.integrator": "runge_kutta3", "simulation.duration_s": 0.15})
    assert np.ptp(z[on]) < 1e-3
    assert np.all(np.hypot(fy, fz) <= 0.7 * fn * (1 + 1e-9) + 1e-6)
