"""Draft gear force-deflection curves (issue: stiffness or curve): the curve law against the linear law, a two-car
run with a curve equal to the default stiffness against the default run, and a soft gear delaying the trailing
car's first peak (thesis 6.3.2); push-back couplers at coupled CEM joints: the return mapping against the
rigid-plastic slider's closed form, and the coupled ends meeting once the push-back has closed their gap."""
import numpy as np
import pytest

from drake_railcrash import units as u
from drake_railcrash.config.curves import DraftGearCurve, load_draft_gear_curve
from drake_railcrash.model.forces.coupler import draft_gear
from drake_railcrash.errors import InputError
from drake_railcrash.pipeline import run
from drake_railcrash.config.scenario import load_scenario

K, TRAVEL, K_SOLID = 1.0e7 * u.LBF / u.FT, 3.25 * u.IN, 5.0e7 * u.LBF / u.FT


def _write(path, rows, header="travel_in,force_lbf"):
    path.write_text(header + "\n" + "\n".join(f"{a},{b}" for a, b in rows) + "\n")
    return path


def _linear_csv(path):
    return _write(path, [(0.0, 0.0), (3.25, 1.0e7 * 3.25 / 12.0)])


def test_linear_curve_is_the_stiffness_law(tmp_path):
    curve = load_draft_gear_curve(_linear_csv(tmp_path / "lin.csv"), K_SOLID)
    rng = np.random.default_rng(3)
    for _ in range(300):
        uu = rng.uniform(-2, 8) * u.IN
        ud = rng.uniform(-3, 3)
        slack = rng.choice([0.0, 0.5 * u.IN])
        a = draft_gear(uu, ud, slack, K, TRAVEL, K_SOLID, 2e4 * u.LBF / u.FT, K)
        b = draft_gear(uu, ud, slack, 0.0, 0.0, K_SOLID, 2e4 * u.LBF / u.FT, K, curve)
        assert b == pytest.approx(a, rel=1e-12, abs=1e-6)


def test_curve_interpolates_and_continues():
    c = DraftGearCurve([0.0, 0.01, 0.05], [0.0, 1.0e4, 1.0e6], 1.0e8)
    assert c(0.005) == pytest.approx(5.0e3)
    assert c(0.03) == pytest.approx(1.0e4 + 0.5 * (1.0e6 - 1.0e4))
    assert c(0.06) == pytest.approx(1.0e6 + 1.0e8 * 0.01)


@pytest.mark.slow
def test_two_car_with_the_equivalent_curve_matches_the_default(tmp_path):
    csv = _linear_csv(tmp_path / "lin.csv")
    over = {"simulation.duration_s": 0.2}
    _, a = run(load_scenario("two-car", over))
    _, b = run(load_scenario("two-car", {**over, "coupler.curve": str(csv)}))
    for k in ("max_crush_ft", "peak_force_ma_lbf"):
        assert b[k] == pytest.approx(a[k], rel=1e-9)
    assert b["couplers"][0]["max_force_lbf"] == pytest.approx(a["couplers"][0]["max_force_lbf"], rel=1e-9)


def _first_peak_time(res, car):
    a = -res.cars[car].a[:, 0]
    dt = float(np.median(np.diff(res.t)))
    from drake_railcrash.processing.cfc import cfc_filter
    a = cfc_filter(a, dt, 60)
    k = int(np.argmax(a > 0.5 * a.max()))
    while k + 1 < len(a) and a[k + 1] >= a[k]:
        k += 1
    return res.t[k]


@pytest.mark.slow
def test_soft_gear_delays_the_trailing_cars_first_peak(tmp_path):
    """Several inches of low-force travel (a friction draft gear's soft start) before the gear stiffens: the
    trailing car's first peak comes later, as in the test (Section 6.3.2)."""
    soft = _write(tmp_path / "soft.csv", [(0.0, 0.0), (3.0, 5.0e4), (3.25, 1.0e5 + 1.0e7 * 0.25 / 12)])
    over = {"simulation.duration_s": 0.15}
    res_a, _ = run(load_scenario("two-car", over))
    res_b, b = run(load_scenario("two-car", {**over, "coupler.curve": str(soft)}))
    assert _first_peak_time(res_b, 1) > _first_peak_time(res_a, 1) + 0.005
    assert b["couplers"][0]["max_travel_in"] > 3.0


def test_missing_curve_names_the_field():
    with pytest.raises(InputError) as e:
        load_scenario("two-car", {"coupler.curve": "no_such_gear.csv"})
    assert e.value.field == "coupler.curve" and "not found" in e.value.reason


@pytest.mark.parametrize("rows,header,field", [
    ([(0.0, 0.0), (1.0, 1e5)], "crush_ft,force_lbf", "header"),
    ([(0.0, 0.0), (1.0, -5.0)], "travel_in,force_lbf", "force_lbf"),
    ([(0.0, 0.0), (0.0, 1e5)], "travel_in,force_lbf", "travel_in"),
    ([(0.5, 0.0), (1.0, 1e5)], "travel_in,force_lbf", "travel_in"),
])
def test_bad_curve_file_names_file_and_field(tmp_path, rows, header, field):
    p = _write(tmp_path / "bad.csv", rows, header)
    sc = load_scenario("two-car", {"coupler.curve": str(p), "simulation.duration_s": 0.01})
    with pytest.raises(InputError) as e:
        run(sc)
    assert e.value.file == str(p) and e.value.field == field


def test_cli_bad_curve_exits_2_and_writes_nothing(tmp_path, capsys):
    from drake_railcrash.cli import main
    p = _write(tmp_path / "gear.csv", [(0.0, 0.0), (1.0, 1e5)], "travel_in;force_lbf")
    out = tmp_path / "out"
    rc = main(["run", "two-car", "--out", str(out), "--no-figures", "--set", f"coupler.curve={p}",
               "--set", "simulation.duration_s=0.01"])
    err = capsys.readouterr().err
    assert rc == 2 and str(p) in err and "header" in err
    assert not out.exists()


def test_listing_coupler_spline_files():
    """Appendix F's Coupler_spline, shipped as a draft gear law (coupler_spline.csv, per gear, to 100 in) and as a
    crush curve (crush_fe_pretest.csv): its points, its 2.265e6 lb peak at 0.37 ft and 500,000 lb plateau, and the
    energy that makes it the pre-test finite element curve (the single-car test's 3.06e6 ft-lb in 2.36 ft)."""
    from drake_railcrash.config.curves import load_curve
    from drake_railcrash.config.scenario import DATA_DIR
    g = load_draft_gear_curve(DATA_DIR / "coupler_spline.csv", K_SOLID)
    assert g(0.15 * u.FT) == pytest.approx(1.13e6 * u.LBF)
    assert g(0.366667 * u.FT) == pytest.approx(2.265e6 * u.LBF, rel=1e-6)
    assert g(7.0 * u.FT) == pytest.approx(5.0e5 * u.LBF)
    c = load_curve(DATA_DIR / "crush_fe_pretest.csv")
    x = np.linspace(0.0, 30.0, 300001) * u.FT
    f = c.load(x)
    assert f[x < 8 * u.FT].max() == pytest.approx(2.265e6 * u.LBF, rel=1e-4)
    assert c.load(30.0 * u.FT) == pytest.approx(2.65e6 * u.LBF)
    e = np.concatenate([[0.0], np.cumsum(np.diff(x) * (f[1:] + f[:-1]) / 2)])
    assert np.interp(3.0596e6 * u.FTLBF, e, x) / u.FT == pytest.approx(2.36, abs=0.01)
    assert np.interp(1.0 * u.FT, x, e) / u.FTLBF == pytest.approx(1.53e6, rel=0.01)


# ---- push-back couplers at coupled joints (CEM ends, config `coupled_pushback`) ----

F_PB = 2.0e5 * u.LBF                   # cem_end's push-back force
E_PB = F_PB / K                        # one gear's travel at it (inside its 3.25 in)


def _cem_pair(speed_mph, duration_s, cab_rear="cem_end", **cem):
    from tests.model.test_collision import _collision
    return _collision(["cab_car", "coach"], ["locomotive"], speed_mph, duration_s,
                      cab_car={"front_end": "cem_end", "rear_end": cab_rear},
                      coach={"front_end": "cem_end", "rear_end": "cem_end"}, cem_end=cem)


def _closed(model, delta):
    """The rest state with the coach moved delta (m) toward the cab car: the coupled joint closes by delta."""
    plant = model.plant
    x = np.concatenate([model.x_rest, np.zeros(plant.num_velocities())])
    coach = plant.GetBodyByName("car_body", model.vehicles[1].instance)
    x[coach.floating_positions_start() + 4] += delta
    return x.tolist()


@pytest.mark.parametrize("cab_rear", ["cem_end", "conventional_end"])
def test_push_back_return_mapping_holds_the_pin_at_the_weaker_ends_force(cab_rear):
    """Rigid-plastic sliders in series with the two draft gears: below F_pb the gears carry k u; past it the pin
    carries F_pb and the slider takes the closure beyond the gears' travel at F_pb (2 e per joint: delta - 2 e);
    past its stroke a slider goes solid and the other end's takes over. A conventional end's coupler is a strut at a
    coupled joint (its push-back is the struck end's, through the buckled draft sill), so only the coach pushes."""
    from drake_railcrash.model.collision import make_collision_diagram
    m = make_collision_diagram(_cem_pair(20.0, 0.1, cab_rear))
    law = m.systems["coupler"].law
    f_col, a_col, b_col = (law.diagnostic_names.index(f"joint1.{q}") for q in ("force_N", "pushback_a_m",
                                                                             "pushback_b_m"))
    f0 = law.evaluate(_closed(m, 0.0), [0.0] * 3)[1][f_col]
    assert abs(f0) < 1e-3 * F_PB                       # at rest the pin carries nothing

    def at(delta, stored=(0.0, 0.0, 0.0)):
        rows = law.evaluate(_closed(m, delta), list(stored))[1]
        return rows[f_col], rows[a_col], rows[b_col]

    f, pa, pb = at(0.02 * u.FT)
    assert f == pytest.approx(K * 0.01 * u.FT, rel=1e-3) and pa == pb == 0.0
    first = 0 if cab_rear == "cem_end" else 1          # equal forces: the lead pivot first
    f, *push = at(1.0 * u.FT)
    assert f == pytest.approx(F_PB, rel=1e-12)
    assert push[first] == pytest.approx(1.0 * u.FT - 2.0 * E_PB, abs=1e-4 * u.FT) and push[1 - first] == 0.0
    stored = [0.0, 0.0, 0.0]
    stored[first] = push[first]
    f, *again = at(1.0 * u.FT, stored)                  # the stored travel leaves the gears at F_pb: no more push
    assert f == pytest.approx(F_PB, rel=1e-3) and again[first] == pytest.approx(push[first], rel=1e-9)
    f, pa, pb = at(3.5 * u.FT)
    if cab_rear == "cem_end":
        assert pa == pytest.approx(2.5 * u.FT) and pb == pytest.approx(1.0 * u.FT - 2.0 * E_PB, abs=1e-4 * u.FT)
        assert f == pytest.approx(F_PB, rel=1e-12)
    else:
        assert pa == 0.0 and pb == pytest.approx(2.5 * u.FT)
        assert f > 10.0 * F_PB                          # the coach's slider is solid, the cab car's end holds
    strut = make_collision_diagram(_cem_pair(20.0, 0.1, coupled_pushback=False)).systems["coupler"].law
    assert strut.num_discrete_states() == 0
    f_strut = strut.evaluate(_closed(m, 1.0 * u.FT), None)[1][f_col]
    assert f_strut > 10.0 * F_PB


def test_push_back_couplers_bring_the_coupled_ends_together():
    """A CEM cab car and coach at 30 mph into a standing locomotive: with push-back couplers the pin never carries
    more than F_pb, the push-back never returns, and the coupled end faces meet (the interface takes the load) once
    it has closed their 1.1 ft gap less the gears' 2 e; a strut coupler carries several times F_pb and the ends never
    meet. The energy balance holds either way."""
    out = {}
    for cpb in (True, False):
        res, s = run(_cem_pair(30.0, 0.4, coupled_pushback=cpb))
        info, _, d = res.interfaces[1]
        assert info.kind == "coupled"
        assert s["energy_balance_max_drift"] < 0.02
        out[cpb] = (res, d)
    res, d = out[True]
    f, push = res.couplers["force"][0], res.couplers["pushback"][0]
    assert f.max() <= F_PB * (1.0 + 1e-9)
    assert np.all(np.diff(push) >= 0.0)
    touch = np.flatnonzero(d["force_N"] > 1.0e3)
    assert touch.size
    gap = res.run.model.collision.coupled_gap
    assert push[touch[0]] == pytest.approx(gap - 2.0 * E_PB, abs=0.02 * u.FT)
    assert d["force_N"].max() > 3.0 * F_PB             # the ends, not the pin, carry the collision then
    res, d = out[False]
    assert "pushback" not in res.couplers
    assert res.couplers["force"][0].max() > 2.0 * F_PB
    assert d["force_N"].max() == 0.0
