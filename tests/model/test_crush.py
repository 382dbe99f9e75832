"""Crush springs alone: loading curve, elastic unload/reload, no tension (thesis 3.2.2, Appendix E)."""
import numpy as np
import pytest

from drake_railcrash import units as u
from drake_railcrash.config.curves import load_curve
from drake_railcrash.errors import InputError
from drake_railcrash.config.scenario import DATA_DIR

FT, LBF = u.FT, u.LBF


@pytest.fixture(scope="module")
def curves():
    return {n: load_curve(DATA_DIR / f"crush_{n}.csv") for n in ("draft_sill", "side_sill", "roof_sill")}


def test_table_3_1_points(curves):
    d = curves["draft_sill"]
    for x_ft, f_lbf in [(0.1, 2.6e6), (0.5, 3.2e5), (0.71, 6.7e5), (1.1, 5.8e4), (1.6, 3.5e5), (10, 3.5e5), (20, 3.5e5)]:
        assert d.load(x_ft * FT) == pytest.approx(f_lbf * LBF, rel=1e-9)
    total = sum(c.load(5.0 * FT) * k for c, k in zip(curves.values(), (1, 2, 2)))
    assert total == pytest.approx(5.0e5 * LBF, rel=1e-9)   # steady total 500,000 lb


def test_elastic_slopes(curves):
    assert curves["draft_sill"].k_elastic == pytest.approx(2.6e7 * LBF / FT)   # the initial slope
    assert curves["side_sill"].k_elastic == pytest.approx(6.667e4 / 0.21 * LBF / FT)
    assert curves["roof_sill"].k_elastic == pytest.approx(3.33e4 / 0.21 * LBF / FT)


def test_load_unload_reload_path(curves):
    c = curves["side_sill"]
    k = c.k_elastic
    xmax = 3.0 * FT
    f_top = c.load(xmax)
    # unloading: straight line down the elastic slope, then zero, never negative
    x = np.linspace(xmax, 0, 200)
    f = c.force(x, xmax)
    np.testing.assert_allclose(f, np.maximum(0, f_top - k * (xmax - x)))
    assert f[-1] == 0.0 and np.all(f >= 0)
    assert np.all(np.diff(f) <= 1e-9)
    # reloading retraces the same elastic line and rejoins the curve at xmax, then follows the curve
    x_re = np.linspace(xmax - 0.1 * FT, xmax + 1 * FT, 200)
    running = np.maximum.accumulate(np.maximum(x_re, xmax))
    f_re = c.force(x_re, running)
    beyond = x_re >= xmax
    np.testing.assert_allclose(f_re[beyond], c.load(x_re[beyond]))
    np.testing.assert_allclose(f_re[~beyond], f_top - k * (xmax - x_re[~beyond]))


@pytest.mark.parametrize("name", ["draft_sill", "side_sill", "roof_sill"])
def test_never_above_curve_and_returns_to_zero(curves, name):
    c = curves[name]
    for xmax in np.linspace(0.01, 9.0, 60) * FT:
        x = np.linspace(0, xmax, 300)
        f = c.force(x, xmax)
        assert np.all(f <= c.load(x) + 1e-6)
        assert f[0] == 0.0


def test_tension_floor():
    """Appendix E's VALUE = MAX(FORCE, -70000): the elastic line continues into tension down to the floor, then the
    force stays at the floor however far the spring is pulled; T = 0 never pulls."""
    c = load_curve(DATA_DIR / "crush_draft_sill.csv", tension=70000.0 * LBF)
    xm = 3.0 * FT
    k = c.k_elastic
    f_top = c.load(xm)
    x_zero = xm - f_top / k
    assert c.force_at(x_zero, xm) == pytest.approx(0.0, abs=1e-6 * f_top)
    x_half = xm - (f_top + 35000.0 * LBF) / k
    assert c.force_at(x_half, xm) == pytest.approx(-35000.0 * LBF, rel=1e-9)
    for x in (xm - (f_top + 70000.0 * LBF) / k, x_zero - 0.1 * FT, 0.0):
        assert c.force_at(x, xm) == pytest.approx(-70000.0 * LBF, rel=1e-9)
    no_t = load_curve(DATA_DIR / "crush_draft_sill.csv")
    assert no_t.force_at(x_half, xm) == 0.0


def test_unloaded_crush(curves):
    """The springs' total force vanishes at xmax - max(f_i / k_i) without tension; with the draft sill's 70,000 lb
    floor, where the side and roof sills' elastic force equals 70,000 lb."""
    from drake_railcrash.config.curves import unloaded_crush
    cs = [curves["draft_sill"], curves["side_sill"], curves["side_sill"], curves["roof_sill"], curves["roof_sill"]]
    xm = 5.2 * FT
    x0 = unloaded_crush(cs, xm)
    assert xm - x0 == pytest.approx(max(c.load(xm) / c.k_elastic for c in cs), rel=1e-9)
    assert (xm - x0) / u.IN == pytest.approx(1.89, abs=0.01)
    dt = load_curve(DATA_DIR / "crush_draft_sill.csv", "draft_sill", tension=70000.0 * LBF)
    x1 = unloaded_crush([dt] + cs[1:], xm)
    k_sills = 2 * curves["side_sill"].k_elastic + 2 * curves["roof_sill"].k_elastic
    f_sills = 2 * curves["side_sill"].load(xm) + 2 * curves["roof_sill"].load(xm)
    assert x1 == pytest.approx(xm - (f_sills - 70000.0 * LBF) / k_sills, rel=1e-9)
    assert sum(c.force_at(x1, xm) for c in [dt] + cs[1:]) == pytest.approx(0.0, abs=1.0)


def test_system_hysteresis_in_a_diagram(curves):
    """The LeafSystem's discrete max-crush state: crush to 2 ft, back to 1.9 ft, force on the elastic line."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from drake_railcrash.config.parameters import CrushParams
    from drake_railcrash.model.cars import sdf_file
    from drake_railcrash.model.forces.base import ForceElement
    from drake_railcrash.model.forces.crush import CrushSprings
    plant = MultibodyPlant(1e-4)
    with sdf_file("impacting_car") as path:
        inst = Parser(plant, "car1").AddModels(str(path))[0]
    plant.Finalize()
    cs = [curves["draft_sill"], curves["side_sill"], curves["side_sill"], curves["roof_sill"], curves["roof_sill"]]
    law = CrushSprings(plant, inst, CrushParams(curves=tuple(cs), rate=None, bolster_crush=12 * FT), 1e-4)
    element = ForceElement(law, "crush_springs")
    ctx = element.CreateDefaultContext()
    lctx = law.GetMyMutableContextFromRoot(ctx)
    j = plant.GetJointByName("crush_slide", inst)
    x = np.zeros(plant.num_positions() + plant.num_velocities())
    x[0] = 1.0
    x[j.position_start()] = -2.0 * FT
    element.GetInputPort("state").FixValue(ctx, x)
    state = lctx.get_discrete_state().Clone()
    law._update(lctx, state)
    lctx.SetDiscreteState(state.get_vector().value())
    assert lctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(2.0 * FT)
    x[j.position_start()] = -1.9 * FT
    element.GetInputPort("state").FixValue(ctx, x)
    diag = dict(zip(element.diagnostic_names, element.GetOutputPort("diagnostics").Eval(ctx)))
    tau = element.GetOutputPort("generalized_force").Eval(ctx)
    f = [diag[f"{s}.force_N"] for s in ("draft_sill", "side_sill_left", "side_sill_right", "roof_sill_left",
                                        "roof_sill_right")]
    expect = [max(0, c.load(2 * FT) - c.k_elastic * 0.1 * FT) for c in cs]
    np.testing.assert_allclose(f, expect)
    assert tau[j.velocity_start()] == pytest.approx(sum(expect))   # pushes the plate forward (restoring)


def test_bad_curves(tmp_path):
    bad = {"nonmono.csv": "crush_ft,force_lbf\n0,0\n0.5,10\n0.4,20\n",
           "neg.csv": "crush_ft,force_lbf\n0,0\n0.5,-10\n",
           "hdr.csv": "x,y\n0,0\n1,1\n",
           "empty.csv": ""}
    for name, text in bad.items():
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(InputError) as e:
            load_curve(p)
        assert name in str(e.value)


@pytest.mark.parametrize("p", [1.0, 0.25])
def test_strain_rate_factor(curves, p):
    """The loading force times 1 + c (rate / ref)^p at and above a tenth of the reference rate, linear in the rate
    below it (continuous at the join), 1 at rest; p = 1 is the linear law at every rate."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from drake_railcrash.config.parameters import CrushParams, StrainRate
    from drake_railcrash.model.cars import sdf_file
    from drake_railcrash.model.forces.crush import CrushSprings
    plant = MultibodyPlant(1e-4)
    with sdf_file("impacting_car") as path:
        inst = Parser(plant, "car1").AddModels(str(path))[0]
    plant.Finalize()
    cs = [curves["draft_sill"], curves["side_sill"], curves["side_sill"], curves["roof_sill"], curves["roof_sill"]]
    c, ref = 0.2, 10.0 * FT
    law = CrushSprings(plant, inst, CrushParams(curves=tuple(cs), rate=StrainRate(c, ref, p), bolster_crush=12 * FT),
                       1e-4)
    static = law._spring_forces(2.0 * FT, 2.0 * FT, 0.0)
    for rate_ft_s in (30.0, 10.0, 1.0, 0.5, 0.1):
        r = rate_ft_s * FT / ref
        g = 1.0 + c * (r ** p if r >= 0.1 else 0.1 ** p * r / 0.1)
        np.testing.assert_allclose(law._spring_forces(2.0 * FT, 2.0 * FT, rate_ft_s * FT), np.array(static) * g)
    below, above = (law._spring_forces(2.0 * FT, 2.0 * FT, (1.0 + s) * FT)[0] for s in (-1e-9, 1e-9))
    assert below == pytest.approx(above, rel=1e-8)
    if p == 1.0:
        assert law._spring_forces(2.0 * FT, 2.0 * FT, 0.5 * FT)[0] == pytest.approx(static[0] * (1 + c * 0.05))


def test_strain_rate_on_reloading_is_continuous_at_the_curve(curves):
    """While reloading below the running maximum the factor multiplies the elastic line's force, so the force is
    continuous where the line rejoins the loading curve at x_max (a factor on the curve alone would step there by
    (g - 1) f(x_max)); at rest the elastic line is the static one."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from drake_railcrash.config.parameters import CrushParams, StrainRate
    from drake_railcrash.model.cars import sdf_file
    from drake_railcrash.model.forces.crush import CrushSprings
    plant = MultibodyPlant(1e-4)
    with sdf_file("impacting_car") as path:
        inst = Parser(plant, "car1").AddModels(str(path))[0]
    plant.Finalize()
    cs = [curves["draft_sill"], curves["side_sill"], curves["side_sill"], curves["roof_sill"], curves["roof_sill"]]
    c, ref, rate = 0.3, 10.0 * FT, 20.0 * FT
    law = CrushSprings(plant, inst, CrushParams(curves=tuple(cs), rate=StrainRate(c, ref, 1.0), bolster_crush=12 * FT),
                       1e-4)
    g = 1.0 + c * rate / ref
    xmax = 3.0 * FT
    for x in (xmax - 1e-4 * FT, xmax - 1e-3 * FT):
        reload = np.array(law._spring_forces(x, xmax, rate))
        elastic = np.array([cv.load(xmax) - cv.k_elastic * (xmax - x) for cv in cs]).clip(min=0.0)
        np.testing.assert_allclose(reload, g * elastic, rtol=1e-9)
        np.testing.assert_allclose(law._spring_forces(x, xmax, 0.0), elastic, rtol=1e-9)
    at_curve = sum(law._spring_forces(xmax, xmax, rate))
    just_below = sum(law._spring_forces(xmax - 1e-9 * FT, xmax, rate))
    assert just_below == pytest.approx(at_curve, rel=1e-6)
    assert at_curve == pytest.approx(g * sum(cv.load(xmax) for cv in cs), rel=1e-9)
