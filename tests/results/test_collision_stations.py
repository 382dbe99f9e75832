"""Accelerometer stations on a collision's vehicles (results.collision.collision_station_acceleration): at the CG
the station is the vehicle's own CG acceleration, and on a rigid body the stations x and -x average to the CG (the
alpha x r and omega x (omega x r) terms are odd in r); a test's station code takes the channel from there; a
station at a height reads alpha x dz + omega x (omega x dz) more, dz its height off the CG."""
import numpy as np

from drake_railcrash.model.kinematics import rotations
from drake_railcrash.pipeline import run
from drake_railcrash.results.channels import simulation_data, station_acceleration
from tests.model.test_collision import _collision


def test_collision_stations_are_the_rigid_bodys_points():
    res, _ = run(_collision(["cab_car", "coach"], ["locomotive"], 20.0, 0.1))
    for pos, v in ((1, res.vehicles[0]), (3, res.vehicles[2])):
        a0 = station_acceleration(res, pos, 0.0)
        scale = np.abs(v.a).max()
        assert scale > 1.0
        assert np.abs(a0 - v.a).max() < 1e-9 * scale
        ap, am = station_acceleration(res, pos, 12.0), station_acceleration(res, pos, -12.0)
        assert np.abs(ap + am - 2.0 * a0).max() < 1e-9 * scale
        assert np.abs(ap[:, 2] - a0[:, 2]).max() > 1e-3        # the body pitches: the ends' vertical differs
    X, t = res.run.x, res.run.t
    b = res.run.model.vehicles[0].body
    qs, vs = b.floating_positions_start(), res.run.model.plant.num_positions() + b.floating_velocities_start_in_v()
    z0 = X[qs + 6, 0]
    assert np.abs(station_acceleration(res, 1, 12.0, z0) - station_acceleration(res, 1, 12.0)).max() == 0.0
    low = station_acceleration(res, 1, 12.0, z0 - 0.6) - station_acceleration(res, 1, 12.0)
    w = X[vs:vs + 3].T
    R = rotations(X[qs:qs + 4].T)
    dz = R[:, :, 2] * -0.6
    expect = np.einsum("nji,nj->ni", R, np.cross(np.gradient(w, t, axis=0), dz) + np.cross(w, np.cross(w, dz)))
    assert np.abs(low - expect).max() < 0.05 * np.abs(expect).max() and np.abs(expect[:, 0]).max() > 1e-2
    data = simulation_data(res, stations={"10VEHCFR0000ACZ": 12.0})
    ch = data.channels["10VEHCFR0000ACZ0"]
    assert np.allclose(ch.values, -station_acceleration(res, 1, 12.0)[:, 2], atol=1e-12)   # ISO: z down, SI inside
