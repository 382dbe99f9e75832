"""Accelerometer stations: read from a test description or the channel's location code (errors name the file and
the field), and the model's acceleration taken at the station: on a rigid body the point's acceleration, checked
against the rigid-body formula a + alpha x r + omega x (omega x r) from the logged state; on a flexible body a
station behind the segment boundary reads the rear segment."""
import numpy as np
import pytest

from drake_railcrash import units as u
from drake_railcrash.config.collision import CollisionParams
from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.diagnose.stations import (
    Mount,
    description_path,
    read_description,
    station_x,
    stations_of,
)
from drake_railcrash.errors import InputError


def test_location_codes_give_the_bolsters_and_the_cg():
    st = stations_of(["10VEHCFR0000ACX", "10VEHCRE0000ACZ", "20VEHCCG0000ACY", "10VEHCFR0000DSY"], "t")
    assert st == {"10VEHCFR0000ACX": pytest.approx(29.75 * u.FT), "10VEHCRE0000ACZ": pytest.approx(-29.75 * u.FT),
                  "20VEHCCG0000ACY": 0.0}


def test_the_bolster_station_is_the_models_truck_centre():
    """The FR/RE default is where the Drake model's trucks sit (sdf car model), read from the plant."""
    from drake_railcrash.model.builder import make_consist_diagram
    m = make_consist_diagram(load_scenario("single-car"))
    plant = m.plant
    ctx = plant.CreateDefaultContext()
    inst = m.cars[0].instance
    body = plant.GetBodyByName("car_body", inst)
    for name, sign in (("truck_front", 1), ("truck_rear", -1)):
        truck = plant.GetBodyByName(name, inst)
        x = plant.CalcRelativeTransform(ctx, body.body_frame(), truck.body_frame()).translation()[0]
        assert x == pytest.approx(sign * 29.75 * u.FT, abs=1e-6)


def test_bolster_codes_sit_on_each_vehicles_own_trucks():
    """FR/RE of a collision's locomotive and hopper are their own truck centres (the packaged locomotive's at
    15.5 ft, the freight car's at 20 ft, sdf/make_cars.py), not the thesis car's 29.75 ft; read from the model
    files in the channels' order (the moving consist first)."""
    from drake_railcrash.model.cars import truck_centres
    wall = truck_centres(load_scenario("two-car"))
    assert wall == [pytest.approx((29.75 * u.FT, -29.75 * u.FT))] * 2
    sc = load_scenario("train-to-train-2002")
    b = truck_centres(sc)
    models = [v.model for v in CollisionParams.from_scenario(sc).vehicles]
    expect = {"passenger_car": 29.75, "locomotive": 15.5, "freight_car": 20.0}
    assert b == [pytest.approx((expect[m] * u.FT, -expect[m] * u.FT)) for m in models]
    loco = models.index("locomotive") + 1
    st = stations_of([f"{loco}0VEHCFR0000ACX", f"{loco}0VEHCRE0000ACZ", "10VEHCFR0000ACX"], "t", bolsters=b)
    assert st == {f"{loco}0VEHCFR0000ACX": pytest.approx(15.5 * u.FT),
                  f"{loco}0VEHCRE0000ACZ": pytest.approx(-15.5 * u.FT), "10VEHCFR0000ACX": pytest.approx(29.75 * u.FT)}
    with pytest.raises(InputError, match="90VEHCFR0000ACX"):
        stations_of(["90VEHCFR0000ACX"], "t", bolsters=b)
    for code, n in (("90VEHCCG0000ACX", len(b)), ("90VEHCMI0000ACX", len(b)), ("30VEHCCG0000ACX", len(wall))):
        with pytest.raises(InputError, match=f"{code}: test object '{code[0]}' is not one of the scenario's {n} "):
            stations_of([code], "t", {code[:15]: 1.0}, bolsters=b if n == len(b) else wall)


def test_a_users_car_model_gives_its_own_bolsters(tmp_path):
    from importlib import resources

    from drake_railcrash.model.cars import truck_centres
    text = resources.files("drake_railcrash.model.sdf").joinpath("impacting_car.sdf").read_text()
    lines = [ln.replace("9.067800", "7.620000") if 'name="truck_front_pin_body"' in ln else ln
             for ln in text.splitlines()]
    (tmp_path / "car.sdf").write_text("\n".join(lines) + "\n")
    sc = load_scenario("single-car", {"car.sdf": str(tmp_path / "car.sdf")})
    assert truck_centres(sc) == [pytest.approx((25.0 * u.FT, -29.75 * u.FT))]
    bad = tmp_path / "bad.sdf"
    bad.write_text("\n".join(ln for ln in text.splitlines() if 'name="truck_rear_pin_body"' not in ln) + "\n")
    with pytest.raises(InputError, match="truck_rear_pin_body"):
        truck_centres(load_scenario("single-car", {"car.sdf": str(bad)}))


def test_a_description_overrides_and_bad_ones_name_file_and_field(tmp_path):
    test = tmp_path / "t1"
    test.mkdir()
    (tmp_path / "t1.toml").write_text('[stations]\n"10VEHCFR0000ACX0" = 12.5\n')
    assert description_path(str(test)) == tmp_path / "t1.toml"
    assert description_path(str(test / "t1.mme")) == tmp_path / "t1.toml"
    st = stations_of(["10VEHCFR0000ACX", "10VEHCRE0000ACX"], "t", tmp_path / "t1.toml")
    assert st["10VEHCFR0000ACX"] == pytest.approx(12.5 * u.FT)
    assert st["10VEHCRE0000ACX"] == pytest.approx(-29.75 * u.FT)
    for text, field in (('[stations]\n"10VEHCFR0000ACX0" = "x"\n', "stations.10VEHCFR0000ACX0"),
                        ('[stations]\n"10VEHCFR0000ACX0" = 90.0\n', "stations.10VEHCFR0000ACX0"),
                        ('[stations]\n"10WALL000000FOX0" = 1.0\n', "stations.10WALL000000FOX0"),
                        ("stations = 3\n", "stations"), ("[stations\n", "-")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(InputError) as e:
            read_description(bad)
        assert e.value.file == str(bad) or str(bad) in str(e.value)
        assert field in str(e.value)
    with pytest.raises(InputError, match="10VEHCMI0000ACX"):
        stations_of(["10VEHCMI0000ACX"], "t")


def test_mounts_give_the_height_and_bad_ones_name_file_and_field(tmp_path):
    """[mounts] gives a height above the rail (a Mount) beside [stations]' x, or the x itself; a code without a
    height stays a float on the body's axis."""
    good = tmp_path / "t.toml"
    good.write_text('[stations]\n"10VEHCFR0000ACX" = 29.75\n"10VEHCCG0000ACZ" = 0.0\n\n[mounts]\n'
                    '"10VEHCFR0000ACX" = { station = "FR", x_ft = 29.75, z_ft_above_rail = 3.725, car = 1 }\n'
                    '"20VEHCRE0000ACZ0" = { x_ft = -20.0, z_ft_above_rail = 4.0 }\n')
    d = read_description(good)
    assert d["10VEHCFR0000ACX"] == Mount(pytest.approx(29.75 * u.FT), pytest.approx(3.725 * u.FT))
    assert d["20VEHCRE0000ACZ"] == Mount(pytest.approx(-20.0 * u.FT), pytest.approx(4.0 * u.FT))
    assert d["10VEHCCG0000ACZ"] == 0.0 and not isinstance(d["10VEHCCG0000ACZ"], Mount)
    st = stations_of(["10VEHCFR0000ACX", "20VEHCRE0000ACZ", "10VEHCCG0000ACZ"], "t", good)
    assert st == d
    assert [station_x(v) for v in st.values()] == pytest.approx([29.75 * u.FT, -20.0 * u.FT, 0.0])
    for text, field in (
            ('[stations]\n"10VEHCFR0000ACX" = 29.75\n[mounts]\n"10VEHCFR0000ACX" = { x_ft = 28.0 }\n',
             "mounts.10VEHCFR0000ACX.x_ft"),
            ('[mounts]\n"10VEHCFR0000ACX" = { z_ft_above_rail = 3.7 }\n', "mounts.10VEHCFR0000ACX.x_ft"),
            ('[mounts]\n"10VEHCFR0000ACX" = { x_ft = 29.75, z_ft_above_rail = -1.0 }\n',
             "mounts.10VEHCFR0000ACX.z_ft_above_rail"),
            ('[mounts]\n"10VEHCFR0000ACX" = { x_ft = 29.75, z_ft_above_rail = "low" }\n',
             "mounts.10VEHCFR0000ACX.z_ft_above_rail"),
            ('[mounts]\n"10VEHCFR0000ACX" = { x_ft = 29.75, z_ft_above_rail = 3.7, car = 2 }\n',
             "mounts.10VEHCFR0000ACX.car"),
            ('[mounts]\n"10VEHCFR0000ACX" = 3.7\n', "mounts.10VEHCFR0000ACX"),
            ('[mounts]\n"10VEHCFR0000ACX" = { x_ft = 29.75, z_ft_above_rails = 3.7 }\n',
             "mounts.10VEHCFR0000ACX.z_ft_above_rails"),
            ('[mounts]\n"10VEHCFR0000DSX" = { x_ft = 1.0 }\n', "mounts.10VEHCFR0000DSX"),
            ("mounts = 1\n", "mounts")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(InputError) as e:
            read_description(bad)
        assert str(bad) in str(e.value) and field in str(e.value)


@pytest.mark.slow
def test_a_mounted_station_reads_the_point_drake_moves():
    """A station at a height above the rail: its acceleration is the time derivative of the point's velocity in
    the plant's own kinematics (the body's spatial velocity shifted to the point, SpatialVelocity.Shift, over the
    logged states), expressed in the body frame; on the CG's height it is the axis station, and below the CG a
    pitching body's X reading differs."""
    from drake_railcrash.pipeline import run
    from drake_railcrash.results.channels import simulation_data, station_acceleration
    sc = load_scenario("single-car", {"simulation.duration_s": 0.15, "front_face.enabled": True})
    res, _ = run(sc)
    m = res.run.model
    plant, b = m.plant, m.cars[0].body
    X, t = res.run.x, res.run.t
    z0 = X[b.floating_positions_start() + 6, 0]
    x, h = 29.75 * u.FT, 3.725 * u.FT
    ctx = plant.CreateDefaultContext()
    vel, rot = np.empty((t.size, 3)), np.empty((t.size, 3, 3))
    for k in range(t.size):
        plant.SetPositionsAndVelocities(ctx, X[:, k])
        R = plant.EvalBodyPoseInWorld(ctx, b).rotation()
        rot[k] = R.matrix()
        vel[k] = plant.EvalBodySpatialVelocityInWorld(ctx, b).Shift(R.multiply([x, 0.0, h - z0])).translational()
    expect = np.einsum("nji,nj->ni", rot, np.gradient(vel, t, axis=0))
    got = station_acceleration(res, 1, x, h)
    assert np.max(np.abs(got - expect)) < 1e-6 * np.max(np.abs(expect))
    axis = station_acceleration(res, 1, x)
    assert np.max(np.abs(station_acceleration(res, 1, x, z0) - axis)) < 1e-9 * np.max(np.abs(axis))
    assert np.max(np.abs(got[:, 0] - axis[:, 0])) > 0.05 * u.G0
    data = simulation_data(res, stations={"10VEHCFR0000ACX": Mount(x, h)})
    ch = data.channels["10VEHCFR0000ACX0"]
    assert np.allclose(ch.values, got[:, 0], atol=1e-12) and "above the rail" in ch.name


@pytest.mark.slow
def test_station_acceleration_is_the_rigid_body_point_acceleration():
    from drake_railcrash.model.kinematics import rotations
    from drake_railcrash.pipeline import run
    from drake_railcrash.results.channels import station_acceleration
    sc = load_scenario("single-car", {"simulation.duration_s": 0.2})
    res, _ = run(sc)
    m = res.run.model
    b = m.cars[0].body
    nq = m.plant.num_positions()
    X, t = res.run.x, res.run.t
    qs, vs = b.floating_positions_start(), nq + b.floating_velocities_start_in_v()
    R = rotations(X[qs:qs + 4].T)
    w = X[vs:vs + 3].T
    alpha = np.gradient(w, t, axis=0)
    x = 29.75 * u.FT
    r = np.einsum("nij,j->ni", R, [x, 0.0, 0.0])
    a_cg = np.gradient(X[vs + 3:vs + 6].T, t, axis=0)
    expect_w = a_cg + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
    expect = np.einsum("nji,nj->ni", R, expect_w)
    got = station_acceleration(res, 1, x)
    scale = np.max(np.abs(expect[:, 2]))
    assert scale > 1.0
    assert np.max(np.abs(got - expect)) < 0.02 * np.max(np.abs(expect))
    assert np.max(np.abs(station_acceleration(res, 1, 0.0) - res.cars[0].a)) == 0.0
    front, rear = station_acceleration(res, 1, x), station_acceleration(res, 1, -x)
    assert np.max(np.abs(front[:, 2] - rear[:, 2])) > 0.1 * scale


@pytest.mark.slow
def test_a_flexible_bodys_stations_move_between_its_segments_by_the_shape_functions():
    """The three segments are the nodes of a lumped bar at their centres of mass: the whole car's mass is theirs,
    each node's station reads its segment (the joint's axial acceleration apart from the front's), and a station
    between two nodes moves linearly between them."""
    from drake_railcrash.model.flexibility import body_segments
    from drake_railcrash.pipeline import run
    from drake_railcrash.results.channels import station_acceleration
    sc = load_scenario("single-car", {"simulation.duration_s": 0.2, "flexibility.enabled": True,
                                      "flexibility.frequency_hz": 15.0, "flexibility.front_fraction": 0.3})
    res, _ = run(sc)
    m = res.run.model
    car = m.cars[0]
    seg, joints = body_segments(m.plant, m.params, car)
    assert sum(seg.masses) == pytest.approx(car.mass, rel=1e-9)
    L = 41.95 * u.FT
    assert seg.boundaries == pytest.approx((L * (1 - 2 * 0.3), -L * (1 - 2 * 0.3)), rel=1e-9)
    x_front, x_mid, x_rear = seg.stations
    assert -L < x_rear < -29.75 * u.FT < x_mid < 29.75 * u.FT < x_front < L
    plant = m.plant
    nq = plant.num_positions()
    front, mid, rear = (station_acceleration(res, 1, x) for x in seg.stations)
    for node, j in zip((mid, rear), joints):
        qdd = np.gradient(res.run.x[nq + j.velocity_start()], res.run.t)
        assert np.max(np.abs(qdd)) > 0.1 * np.max(np.abs(front[:, 0]))
        assert np.max(np.abs(node[:, 0] - front[:, 0] - qdd)) < 0.05 * np.max(np.abs(qdd))
    between = station_acceleration(res, 1, 0.75 * x_mid + 0.25 * x_rear)
    assert np.max(np.abs(between - (0.75 * mid + 0.25 * rear))) < 1e-6 * np.max(np.abs(front))


def test_a_station_neither_the_code_nor_a_description_gives_stops_the_cli_naming_it_and_writing_nothing(tmp_path,
                                                                                                        capsys):
    """`railcrash diagnose` on a test whose vertical accelerometer has fine location 1 '00' and no description:
    exit 2, one error naming the test and the channel, and no --out folder left behind (not even empty)."""
    from drake_railcrash.cli import main
    from drake_railcrash.io.channels import Channel
    from drake_railcrash.io.isomme import write_isomme
    dt = 1e-4
    t = -0.05 + np.arange(int(round(0.45 / dt)) + 1) * dt
    pulse = np.where(t >= 0.0, -10.0 * u.G0 * np.sin(np.pi * np.clip(t, 0.0, 0.1) / 0.1), 0.0)
    test = write_isomme(tmp_path, "t", [Channel("10VEHCCG0000ACX0", "car 1 x", "m/s^2", t[0], dt, pulse),
                                        Channel("10VEHC000000ACZ0", "car 1 z", "m/s^2", t[0], dt, 0.0 * t)],
                        {"impact_speed": 35.1 * u.MPH})
    out = tmp_path / "out"
    assert main(["diagnose", str(test), "--scenario", "single-car", "--workers", "1", "--out", str(out)]) == 2
    errors = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("railcrash: error: ")]
    assert len(errors) == 1
    assert errors[0].startswith(f"railcrash: error: {test}: 10VEHC000000ACZ: station unknown"), errors[0]
    assert not out.exists()
