"""A run's time histories as crash-test channels (ISO/TS 13499 codes, ISO sign convention: X forward, Y right,
Z down), so a simulation is written, read and compared exactly as a test is."""
from __future__ import annotations

import numpy as np

from drake_railcrash.io.channels import Channel, TestData, channel_code, coupler_code, crush_code, to_iso_sign, \
    wall_force_code
from drake_railcrash.model.flexibility import axial_motion, body_segments
from drake_railcrash.model.kinematics import rotations
from drake_railcrash.processing.cfc import cfc_filter


def channels_of(res):
    """The run's time histories as ISO-MME channels (ISO sign convention: X forward, Y right, Z down); a collision
    run's are results.collision.collision_channels."""
    if getattr(res, "kind", "wall") == "collision":
        from drake_railcrash.results.collision import collision_channels
        return collision_channels(res)
    t = res.t
    dt = float(np.median(np.diff(t)))
    t0 = float(t[0])
    out = []
    for car in res.cars:
        if car.position > 9:
            break
        for k, d in enumerate("XYZ"):
            out.append(Channel(channel_code(car.position, dimension="AC", direction=d), f"car {car.position} CG "
                               f"acceleration {d}", "g", t0, dt, to_iso_sign(d, car.a[:, k])))
        out.append(Channel(channel_code(car.position, dimension="AC", direction="X", filter_letter="D"),
                           f"car {car.position} CG acceleration X CFC60", "g", t0, dt,
                           cfc_filter(car.a[:, 0], dt, 60)))
        for k, d in enumerate("XYZ"):
            out.append(Channel(channel_code(car.position, dimension="VE", direction=d),
                               f"car {car.position} CG velocity {d}", "m/s", t0, dt, to_iso_sign(d, car.v[:, k])))
            out.append(Channel(channel_code(car.position, dimension="DS", direction=d),
                               f"car {car.position} CG displacement {d}", "m", t0, dt, to_iso_sign(d, car.d[:, k])))
        for k, d in ((1, "Y"), (2, "Z")):
            out.append(Channel(channel_code(car.position, fine1="FR", dimension="DS", direction=d),
                               f"car {car.position} front end displacement {d}", "m", t0, dt,
                               to_iso_sign(d, car.front[:, k])))
    out.append(Channel(crush_code(1), "car 1 spring crush", "m", t0, dt, res.crush))
    out.append(Channel(wall_force_code(), "wall contact force", "N", t0, dt, res.wall_force))
    if res.couplers:
        for j in range(res.couplers["force"].shape[0]):
            if j + 1 > 9:
                break
            out.append(Channel(coupler_code(j + 1, "RE", "FO", "X"), f"coupler {j + 1} force (compression +)",
                               "N", t0, dt, res.couplers["force"][j]))
            out.append(Channel(coupler_code(j + 1, "RE", "DS", "X"), f"coupler {j + 1} draft gear travel", "m",
                               t0, dt, res.couplers["travel"][j]))
            out.append(Channel(coupler_code(j + 1, "RE", "DS", "Y"), f"coupler {j + 1} lateral offset", "m",
                               t0, dt, to_iso_sign("Y", res.couplers["lateral_offset"][j])))
    return out


def station_acceleration(res, position, x_m, height_m=None):
    """Acceleration (n, 3), m/s^2, car body frame (x forward, y left, z up), at the point x_m forward of car
    `position`'s CG, on the body's axis or (height_m) that height above the top of rail at rest: v_P = v + omega x
    R r differentiated (a rigid body: a + alpha x r + omega x (omega x r)); on a flexible body
    (model.flexibility.body_segments) the segments are the nodes of a lumped bar at their centres of mass, and a
    point moves axially by the linear shape functions between neighbouring nodes, v_P + R x_hat du/dt + omega x R
    x_hat u with u = sum_i N_i(x) u_i (u_i each segment's joint coordinate, 0 for the front one; a point ahead of
    the front node moves with the front segment, one behind the rear node with the rear). A collision run's
    vehicles: results.collision.collision_station_acceleration."""
    if getattr(res, "kind", "wall") == "collision":
        from drake_railcrash.results.collision import collision_station_acceleration
        return collision_station_acceleration(res, position, x_m, height_m)
    m = res.run.model
    plant = m.plant
    car = next(c for c in m.cars if c.position == position)
    nq = plant.num_positions()
    X, t = res.run.x, res.run.t
    b = car.body
    qs, vs = b.floating_positions_start(), nq + b.floating_velocities_start_in_v()
    R = rotations(X[qs:qs + 4].T)
    w, v = X[vs:vs + 3].T, X[vs + 3:vs + 6].T
    r = np.array([x_m, 0.0, 0.0 if height_m is None else height_m - X[qs + 6, 0]])
    vp = v + np.cross(w, np.einsum("nij,j->ni", R, r))
    flex = body_segments(plant, m.params, car)
    if flex is not None:
        q, qd = axial_motion(flex, X, nq, x_m)
        vp = vp + np.cross(w, R[:, :, 0] * q[:, None]) + R[:, :, 0] * qd[:, None]
    return np.einsum("nji,nj->ni", R, np.gradient(vp, t, axis=0))


def station_channels(res, stations):
    """Accelerometer channels at given stations: {code base (15 characters, ISO/TS 13499, e.g. 10VEHCRE0000ACX):
    x_m forward of that car's CG, or a diagnose.stations.Mount (x_m, height above the rail)} -> [Channel]
    (unfiltered, ISO sign), so a simulated channel is taken where the test's accelerometer sat."""
    t = res.run.t
    dt = float(np.median(np.diff(t)))
    axis = {"X": 0, "Y": 1, "Z": 2}
    out, cache = [], {}
    for base, st in stations.items():
        pos, d = int(base[0]), base[14]
        x, h = (float(st[0]), float(st[1])) if isinstance(st, tuple) else (float(st), None)
        key = (pos, round(x, 9), None if h is None else round(h, 9))
        if key not in cache:
            cache[key] = station_acceleration(res, pos, x, h)
        where = f"{x:+.3f} m from the CG" + ("" if h is None else f", {h:.3f} m above the rail")
        out.append(Channel(base + "0", f"car {pos} acceleration {d} at {where}", "g",
                           float(t[0]), dt, to_iso_sign(d, cache[key][:, axis[d]])))
    return out


def iso_info(res):
    if getattr(res, "kind", "wall") == "collision":
        from drake_railcrash.results.collision import collision_iso_info
        return collision_iso_info(res)
    m = res.run.model
    return {"title": f"drake_railcrash simulation: {m.scenario.name}", "laboratory": "drake_railcrash",
            "test_type": "rail car wall impact (simulation)", "n_test_objects": len(m.cars),
            "impact_speed": float(m.params.consist.speed),
            "masses": [float(c.mass) for c in m.cars[:9]], "names": [f"car {c.position}" for c in m.cars[:9]]}


def simulation_data(res, name="simulation", stations=None) -> TestData:
    """A run's Results as ISO channels (channels_of) with its ISO-MME test information; stations ({code base:
    x_m or Mount}, station_channels) replace the channels of those bases by the acceleration at the test's station."""
    chans = {c.code: c for c in channels_of(res)}
    if stations:
        chans = {k: c for k, c in chans.items() if k[:15] not in stations}
        chans.update({c.code: c for c in station_channels(res, stations)})
    return TestData(name, f"<simulation {res.run.model.scenario.name}>", chans, iso_info(res))
