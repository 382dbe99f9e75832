"""`railcrash diagnose` on a collision scenario (issue 16: "compare and diagnose accept the new scenarios"): the
model's own synthetic test of a conventional cab car and coach into a standing locomotive with coupler slack hidden
(measurement noise, a per-vehicle mass nuisance, sampling and time-zero jitter from synthetic.model_generator) is
diagnosed through the CLI; the verdict names the slack (accepted against the baseline's BIC, noise and validation
uncertainty) and its joint slack (2 x per gear) is near the hidden value; a candidate that acts only on the wall
model is refused by name. CI settings (docs/diagnosis.md): one candidate, 0.15 s of evaluation, 2 Monte Carlo runs,
no intervals; the plant keeps its 2e-4 s step (at 4e-4 s the coupled end plates on the solid draft gear diverge).
With both coupler candidates and the default settings the same test gives coupler_slack at 1.995 in
(docs/diagnosis.md, "Collision scenarios"). The test also records an occupant's head and the car's pitch rate,
which the diagnosis lists as not read."""
import json

import numpy as np
import pytest

from drake_railcrash.cli import main
from tests.io.test_channel_readings import _add

pytestmark = pytest.mark.slow

SLACK_IN = 2.0
OTHER_QUANTITIES = {"13HEAD0000H3ACXA": "g", "20VEHCCG0000AVY0": "rad/s"}
SCENARIO = """name = "conv-pair"
description = "A conventional cab car and coach at 20 mph into a standing locomotive"

[simulation]
duration_s = 0.4

[collision]
enabled = true
moving = ["cab_car", "coach"]
standing = ["locomotive"]
moving_speed_mph = 20.0
"""


@pytest.fixture(scope="module")
def collision_diagnosis(tmp_path_factory):
    out = tmp_path_factory.mktemp("collision")
    sc = out / "conv-pair.toml"
    sc.write_text(SCENARIO)
    assert main(["synth", "--scenario", str(sc), "--effect", "coupler_slack", "--set",
                 f"coupler_slack.slack_in={SLACK_IN}", "--seed", "4", "--duration-s", "0.3", "--out",
                 str(out / "tests"), "--name", "t"]) == 0
    for code, unit in OTHER_QUANTITIES.items():
        _add(out / "tests" / "t", code, unit, np.zeros(64))
    d = out / "d"
    assert main(["diagnose", str(out / "tests" / "t"), "--scenario", str(sc), "--out", str(d), "--workers", "2",
                 "--no-report", "--budget", "reduced", "--eval-s", "0.15", "--mc-samples", "2",
                 "--interval-level", "0", "--effects", "coupler_slack"]) == 0
    return sc, json.loads((d / "diagnosis.json").read_text())


def test_the_hidden_slack_of_a_collision_is_named_with_its_value(collision_diagnosis):
    _, js = collision_diagnosis
    assert list(js["test_channels"]["not_read"]) == list(OTHER_QUANTITIES)
    assert js["verdict"] == "coupler_slack", [(e["name"], e["criterion"]["delta_vs_baseline"]) for e in js["effects"]]
    best = next(e for e in js["effects"] if e["name"] == "coupler_slack")
    assert best["shared_parameters"]["joint_slack_in"] == pytest.approx(2 * SLACK_IN, rel=0.25)
    assert best["validation_test"]["removed_over_u_val"] > 1


def test_a_wall_only_effect_is_refused_for_a_collision(collision_diagnosis, tmp_path, capsys):
    sc, _ = collision_diagnosis
    assert main(["synth", "--scenario", str(sc), "--effect", "front_face_contact", "--set",
                 "front_face_contact.pushback_force_lbf=3e5", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "front_face_contact" in err and "does not apply" in err and "coupler_slack" in err
    assert not (tmp_path / "x").exists()
