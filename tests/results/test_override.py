"""Override metrics and the 49 CFR 238.707 checks (results/override.py) on constructed histories with known answers,
the saw-tooth pattern of buckled joints, and the underframe geometry of a run against the scenario's heights and
offsets (238.707's limits: 4 in of relative underframe elevation change, 4 in of wheel rise)."""
import numpy as np
import pytest

from drake_railcrash import units as u
from drake_railcrash.results.override import InterfaceOverride, WheelsetRise, check_238_707, sawtooth

LIMIT = 4.0 * u.IN


def _iface(elev_in, depth_in=12.0, name="A1-B1", kind="colliding"):
    e = np.asarray(elev_in, float) * u.IN
    z = np.zeros_like(e)
    return InterfaceOverride(name, kind, e, z, z, depth_in * u.IN)


def test_elevation_change_is_measured_from_the_initial_offset_and_override_needs_the_underframe_depth():
    # A starts 5.7 in above B (an offset is not a change), rises to 9.7 in: a 4.0 in change
    ov = _iface([5.7, 6.0, 9.7, 8.0])
    assert ov.max_elevation_change == pytest.approx(4.0 * u.IN)
    assert not ov.overridden and ov.climber is None
    # a change past the sum of the two half-depths (12 in): A's underframe has passed over B's
    up = _iface([0.0, 5.0, 12.5, 20.0])
    assert up.overridden and up.climber == "A"
    down = _iface([0.0, -3.0, -13.0])
    assert down.overridden and down.climber == "B"
    s = up.summary()
    assert s["max_underframe_elevation_change_in"] == pytest.approx(20.0)
    assert s["final_underframe_elevation_change_in"] == pytest.approx(20.0)


def test_climb_angle_is_the_sum_of_the_two_tilts():
    ov = InterfaceOverride("A1-B1", "colliding", np.zeros(3), np.radians([0.0, 5.0, 15.0]),
                           np.radians([0.0, 3.0, 5.0]), 1.0)
    s = ov.summary()
    assert s["climb_angle_a_deg"] == pytest.approx(15.0)
    assert s["relative_climb_angle_deg"] == pytest.approx(20.0)


@pytest.mark.parametrize("change_in, rise_in, passes", [(3.9, 1.0, True), (4.1, 1.0, False), (1.0, 4.2, False),
                                                        (4.0, 4.0, True)])
def test_238_707_passes_at_or_under_4_in_and_reports_signed_margins(change_in, rise_in, passes):
    col = _iface([2.0, 2.0 + change_in])
    wheels = [WheelsetRise("A1_truck_front_lead", "A1", np.array([0.0, rise_in * u.IN])),
              WheelsetRise("A1_truck_rear_lead", "A1", np.array([0.0, 0.5 * u.IN]))]
    c = check_238_707(col, None, wheels, LIMIT, LIMIT)
    assert c["pass"] is passes
    assert c["underframe_elevation_margin_in"] == pytest.approx(4.0 - change_in)
    assert c["wheel_rise_margin_in"] == pytest.approx(4.0 - rise_in)
    assert c["wheel_rise_wheelset"] == "A1_truck_front_lead"
    assert "connected_interface" not in c


def test_238_707_connected_interface_fails_the_whole_check():
    col = _iface([0.0, 1.0])
    con = _iface([0.0, -4.5], name="A1-A2", kind="coupled")
    c = check_238_707(col, con, [], LIMIT, LIMIT)
    assert c["underframe_elevation_pass"] and c["wheel_rise_pass"]
    assert not c["connected_elevation_pass"] and not c["pass"]
    assert c["connected_elevation_margin_in"] == pytest.approx(-0.5)
    assert "assumed" in c["connected_criteria"]


def test_sawtooth_counts_consecutive_buckled_joints_from_the_colliding_end_and_names_their_pattern():
    """Thesis 6.3.2: saw-tooth buckling is cars translating laterally with respect to one another, whichever way:
    the run is the consecutive joints from the colliding end whose ends stepped past the threshold."""
    t = np.linspace(0, 1, 11)
    thr = 6.0 * u.IN

    def saw(*peaks_in):
        return sawtooth(np.array([p * u.IN * t for p in peaks_in]), thr)

    s = saw(10, -12, 8, 9, 1)
    assert s["buckled_joints"] == [1, 2, 3, 4]
    assert s["sawtooth_run"] == 4 and s["pattern"] == "mixed"
    assert s["peak_offsets_in"][1] == pytest.approx(-12.0)
    teeth = saw(43, 42, 13, 1)                    # every car yawed the same way, as the model's 2002 train
    assert teeth["sawtooth_run"] == 3 and teeth["pattern"] == "same side"
    zigzag = saw(-10, 12, -8)
    assert zigzag["sawtooth_run"] == 3 and zigzag["pattern"] == "alternating"
    gap = saw(10, 2, 8)                           # the run stops at the first joint that held
    assert gap["buckled_joints"] == [1, 3] and gap["sawtooth_run"] == 1 and gap["pattern"] == ""
    inline = saw(1, -1.2, 0.8)
    assert inline["buckled_joints"] == [] and inline["sawtooth_run"] == 0


def test_initial_underframe_elevation_is_the_height_difference_plus_the_lead_offset():
    from drake_railcrash.config.scenario import scenario_from_dict
    from drake_railcrash.pipeline import run
    sc = scenario_from_dict({"name": "t", "simulation": {"duration_s": 0.004},
                             "collision": {"enabled": True, "moving": ["cab_car"], "standing": ["locomotive"],
                                           "moving_speed_mph": 5.0, "lead_vertical_offset_in": 3.0}})
    res, s = run(sc)
    ov = res.interfaces[0][1]
    expected = (sc.conventional_end.underframe_height_ft - sc.rigid_end.underframe_height_ft) * u.FT + 3.0 * u.IN
    # heights are at rest; the suspension's static set is in both, within a small fraction of an inch
    assert ov.elevation[0] == pytest.approx(expected, abs=0.3 * u.IN)
    assert ov.depth == pytest.approx((sc.conventional_end.underframe_radius_ft + sc.rigid_end.underframe_radius_ft)
                                     * u.FT)
    assert s["lead_offset_in"] == pytest.approx([0.0, 3.0])
