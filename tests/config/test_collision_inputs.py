"""Bad collision scenario keys and CLI flags (config/scenario.py [collision] and the vehicle/end sections): each
raises InputError naming the scenario file, the key and the reason, before any simulation."""
import pytest

from drake_railcrash.cli import main
from drake_railcrash.config.scenario import load_scenario
from drake_railcrash.errors import InputError

GOOD = """name = "t"
[collision]
enabled = true
moving = ["cab_car", "coach"]
standing = ["locomotive"]
moving_speed_mph = 20.0
"""

CASES = [
    ('moving = ["cab_car", "tram"]', "collision.moving", "'tram' is not one of"),
    ('moving = ["wall"]', "collision.moving", "'wall' is not one of"),
    ('standing = ["wall", "locomotive"]', "collision.standing", "a wall stands alone"),
    ("moving = []", "collision.moving", "at least one vehicle"),
    ('moving = "cab_car"', "collision.moving", "expected an array of strings"),
    ("closing_mph = 3.0", "collision.closing_mph", ""),
    ("moving_speed_mph = -5.0", "collision.moving_speed_mph", ""),
    ("moving_speed_mph = 0.0", "collision.moving_speed_mph", "do not close"),
    ('moving = ["cab_car"]\nconnected_vertical_offset_in = 2.0', "collision.connected_vertical_offset_in",
     "no vehicle-to-vehicle interface"),
    ("mean_deceleration_limit_g = 0.0", "collision.mean_deceleration_limit_g", ""),
    ('[cab_car]\nfront_end = "soft_end"', "cab_car.front_end", "'soft_end'"),
    ("[coach]\ntotal_mass_lbm = 20000.0", "coach.total_mass_lbm", "leaves no body mass"),
    ('[conventional_end]\ncrush_curves = ["no_such_curve.csv"]', "conventional_end.crush_curves[0]", "not found"),
    ('[cab_car]\nfront_end = "cem_end"\n[cem_end]\ncrush_curves = []', "cem_end.crush_curves",
     "at least one curve"),
    ('[cab_car]\nfront_end = "cem_end"\n[cem_end]\npushback_stroke_ft = 0.5', "cem_end.pushback_stroke_ft",
     "less than the protrusion"),
]


def _write(tmp_path, extra):
    lines = GOOD.splitlines()
    if extra.startswith("["):
        text = GOOD + extra + "\n"
    else:
        key = extra.split("=")[0].strip()
        kept = [ln for ln in lines if not ln.startswith(key + " ")]
        text = "\n".join(kept) + "\n" + extra + "\n"
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def test_the_base_scenario_is_good(tmp_path):
    sc = load_scenario(_write(tmp_path, "[cab_car]\nfront_end = \"cem_end\""))
    assert sc.collision.enabled and sc.cab_car.front_end == "cem_end"


@pytest.mark.parametrize("extra, field, reason", CASES, ids=[c[1] for c in CASES])
def test_bad_collision_key_names_file_key_and_reason(tmp_path, extra, field, reason):
    p = _write(tmp_path, extra)
    with pytest.raises(InputError) as e:
        load_scenario(p)
    assert e.value.file == str(p)
    assert e.value.field == field
    assert reason in e.value.reason and e.value.reason


def test_cli_cars_flag_on_a_collision_is_refused_by_name(tmp_path, capsys):
    p = _write(tmp_path, "moving_speed_mph = 10.0")
    rc = main(["run", str(p), "--cars", "3", "--out", str(tmp_path / "out"), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2
    assert str(p) in err and "--cars" in err
    assert not (tmp_path / "out").exists()


def test_diagnose_on_a_collision_refuses_a_wall_only_candidate_by_name(tmp_path, capsys):
    """A collision scenario is diagnosed (tests/diagnose/test_collision_diagnosis.py) with the effects that act on
    it; naming only effects of the wall model is an input error that lists those that apply, and writes nothing."""
    p = _write(tmp_path, "moving_speed_mph = 10.0")
    test = tmp_path / "test.csv"
    test.write_text("time,10VEHCCG0000ACXP\ns,g\n0.0,0.0\n")
    rc = main(["diagnose", str(test), "--scenario", str(p), "--out", str(tmp_path / "diag"), "--effects",
               "front_face_contact", "wall_friction"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "--effects" in err and "front_face_contact" in err and str(p) in err and "lateral_offset" in err
    assert not (tmp_path / "diag").exists()
