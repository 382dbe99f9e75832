"""The elastic car body in segments (model.flexibility): its free axial vibration has the tuned first mode whatever
the mass split and the number of segments, three segments add the second mode of a uniform bar's lumped model, and
each end of the body carries what is mounted on it."""
import itertools
import math

import numpy as np
import pytest

from drake_railcrash.config.scenario import load_scenario


def _free_vibration(segments, front_fraction, f0, z0, duration=0.3, mode=0):
    """The car at rest short of the wall, its segments displaced 1 mm in the lumped bar's mode `mode` and released:
    (model, the segments (model.flexibility.Segments), the state log, the joints behind the front segment)."""
    from pydrake.systems.analysis import Simulator

    from drake_railcrash.model.builder import make_consist_diagram
    from drake_railcrash.model.flexibility import body_segments
    from drake_railcrash.sim.simulate import initial_context
    sc = load_scenario("single-car", {"simulation.duration_s": duration, "simulation.gap_ft": 1.0,
                                      "consist.speed_mph": 0.0, "flexibility.enabled": True,
                                      "flexibility.frequency_hz": f0, "flexibility.damping_ratio": z0,
                                      "flexibility.front_fraction": front_fraction, "flexibility.segments": segments})
    m = make_consist_diagram(sc)
    seg, joints = body_segments(m.plant, m.params, m.cars[0])
    _, v = _modes(seg)
    shape = v[:, mode] - v[0, mode]
    ctx = initial_context(m)
    pc = m.plant.GetMyMutableContextFromRoot(ctx)
    for j, a in zip(joints, shape[1:]):
        j.set_translation(pc, 1e-3 * a / np.max(np.abs(shape)))
    Simulator(m.diagram, ctx).AdvanceTo(duration)
    return m, seg, m.loggers["state"].FindLog(ctx), joints


def _modes(seg):
    """The lumped bar's elastic modes (w^2 ascending, shapes as columns) from its links' stiffnesses."""
    n = len(seg.masses)
    K = np.zeros((n, n))
    for i, (k, _) in enumerate(seg.links(1.0, 0.0)):
        K[i:i + 2, i:i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    w2, v = np.linalg.eig(np.diag(1.0 / np.asarray(seg.masses)) @ K)
    order = np.argsort(w2.real)[1:]
    return w2.real[order], v.real[:, order]


def _frequency_and_damping(t, q):
    up = np.flatnonzero((q[:-1] < 0) & (q[1:] >= 0))
    tc = t[up] - q[up] * (t[up + 1] - t[up]) / (q[up + 1] - q[up])
    peaks = [q[a:b].max() for a, b in itertools.pairwise(up)]
    delta = math.log(peaks[0] / peaks[2]) / 2
    return 1.0 / np.mean(np.diff(tc)), delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)


@pytest.mark.parametrize("segments,front_fraction", [(2, 0.3), (2, 0.5), (3, 1 / 3), (3, 0.2), (3, 0.45)])
def test_free_vibration_has_the_tuned_first_mode(segments, front_fraction):
    """Links from f, zeta on the segments' masses (each end with its own truck and coupler): at an even two-way
    split the masses are 37,144 lb each, and with the rear truck and coupler on the front segment the frequency
    would be 8% low."""
    f0, z0 = 18.0, 0.03
    _, _, log, joints = _free_vibration(segments, front_fraction, f0, z0)
    f, zeta = _frequency_and_damping(log.sample_times(), log.data()[joints[-1].position_start()])
    assert f == pytest.approx(f0 * math.sqrt(1 - z0 ** 2), rel=0.02)
    assert zeta == pytest.approx(z0, rel=0.25)  # the centre pins' dampers add a little


def test_three_segments_keep_a_middle_one():
    from drake_railcrash.errors import InputError
    with pytest.raises(InputError, match="flexibility.front_fraction"):
        load_scenario("single-car", {"flexibility.enabled": True, "flexibility.front_fraction": 0.5})
    load_scenario("single-car", {"flexibility.enabled": True, "flexibility.front_fraction": 0.5,
                                 "flexibility.segments": 2})


def test_three_segments_have_a_uniform_bars_second_mode():
    """Three equal thirds of a uniform bar lumped at their centres (equal end masses, links EA / spacing) have
    w2 / w1 = sqrt(3) exactly; with the car's trucks, couplers and end plate on the end segments the ratio is
    sqrt(1 + 2 m_end / m_mid), above it; the free vibration started in the second mode rings at it, mid-body
    against the ends."""
    _, seg, log, joints = _free_vibration(3, 1 / 3, 12.0, 0.01, duration=0.2, mode=1)
    m_end, m_mid = seg.masses[0], seg.masses[1]
    assert seg.masses[2] == pytest.approx(m_end, rel=1e-3)
    assert seg.stations[1] == pytest.approx(0.5 * (seg.stations[0] + seg.stations[2]), abs=0.05)
    f2 = 12.0 * math.sqrt(1 + 2 * m_end / m_mid)
    assert f2 / 12.0 > math.sqrt(3)
    f, _ = _frequency_and_damping(log.sample_times(), log.data()[joints[0].position_start()])
    assert f == pytest.approx(f2, rel=0.02)


def test_each_end_of_the_body_carries_its_truck_and_coupler():
    """In the free vibration the rear truck moves longitudinally with the rear segment and the front truck with the
    front one (their centre pins, once the pins' own transient from the initial displacement has died out after
    20 ms), the rear coupler is welded to the rear segment, and the car's momentum stays zero."""
    m, _, log, _ = _free_vibration(3, 1 / 3, 18.0, 0.03, duration=0.12)
    plant, inst = m.plant, m.cars[0].instance
    assert plant.GetJointByName("coupler_rear_weld", inst).parent_body().name() == "car_body_rear"
    assert plant.GetJointByName("coupler_front_weld", inst).parent_body().name() == "car_body"
    from drake_railcrash.model.builder import apply_parameters
    ctx = plant.CreateDefaultContext()
    apply_parameters(m, ctx)
    names = ("car_body", "car_body_mid", "car_body_rear", "truck_front", "truck_rear")
    v = {n: [] for n in names}
    p = []
    t = log.sample_times()
    for x in log.data().T[(t > 0.02) & (np.arange(t.size) % 10 == 0)]:
        plant.SetPositionsAndVelocities(ctx, x)
        for n in names:
            v[n].append(plant.EvalBodySpatialVelocityInWorld(ctx, plant.GetBodyByName(n, inst)).translational()[0])
        p.append(plant.CalcSpatialMomentumInWorldAboutPoint(ctx, [inst], np.zeros(3)).translational()[0])
    v = {n: np.array(a) for n, a in v.items()}
    amp = np.max(np.abs(v["car_body"] - v["car_body_rear"]))
    assert amp > 1e-2
    assert np.max(np.abs(v["truck_rear"] - v["car_body_rear"])) < 0.1 * amp
    assert np.max(np.abs(v["truck_front"] - v["car_body"])) < 0.1 * amp
    assert np.max(np.abs(p)) < 0.05 * amp * m.cars[0].mass
