import math
import textwrap

import pytest

from seeknav.errors import ConfigError
from seeknav.sim import load_scenario, parse_scenario, scenario_names

MINIMAL = """\
name: tiny
seed: 3
world:
  walls:
    - {polyline: [[0, 0], [4, 0], [4, 3], [0, 3]], closed: true}
robot:
  kind: differential
  start: {x: 1, y: 1, theta_deg: 90}
"""


def test_shipped_scenarios_load_and_match_their_story():
    assert {"nao-three-landmarks", "lab-five-goals"} <= set(scenario_names())
    nao = load_scenario("nao-three-landmarks")
    assert nao.robot.kind == "humanoid"
    roles = [p.role for p in nao.world.posters]
    assert roles.count("forward") == 2 and roles.count("back") == 1
    f1, f2 = nao.world.posters_with_role("forward")
    start = nao.robot.start
    # two forward landmarks not in line with the start
    a1 = math.atan2(f1.center[1] - start.y, f1.center[0] - start.x)
    a2 = math.atan2(f2.center[1] - start.y, f2.center[0] - start.x)
    assert abs(a1 - a2) > math.radians(10)
    # the robot starts turned away from F1: F1 is outside the camera's field of view
    cam = nao.robot.camera.camera
    assert abs(math.remainder(a1 - start.theta, 2 * math.pi)) > cam.hfov / 2
    lab = load_scenario("lab-five-goals")
    assert lab.robot.kind == "differential" and len(lab.goals) == 5
    assert len(lab.world.posters_with_role("target")) == 1
    assert any(w.glass for w in lab.world.walls)
    assert {p.texture_name for p in nao.world.posters} | {p.texture_name for p in lab.world.posters} >= {
        "graf.png", "boat.png", "bikes.png", "box.png"}


def test_minimal_scenario_gets_defaults():
    s = parse_scenario(MINIMAL)
    assert s.name == "tiny" and s.seed == 3
    assert len(s.world.walls) == 4
    assert s.robot.start.theta == pytest.approx(math.pi / 2)
    assert s.robot.laser.spec.n_beams == 682
    assert s.robot.camera is not None and s.robot.camera.camera.width == 1024


def error_for(text: str, tmp_path) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(textwrap.dedent(text))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    return message


@pytest.mark.parametrize(
    "change, field, line, words",
    [
        (("kind: differential", "kind: tank"), "robot.kind", 7, "must be one of"),
        (("[4, 0]", "[4, a]"), "world.walls[0].polyline[1]", 5, "2 numbers"),
        (("theta_deg: 90", "theta_deg: .nan"), "robot.start.theta_deg", 8, "finite"),
        (("seed: 3", "seed: three"), "seed", 2, "integer"),
        (("  kind: differential", "  kind: differential\n  wheels: 4"), "robot.wheels", 8, "unknown field"),
        (("start: {x: 1, y: 1", "start: {x: 0, y: 0"), "robot.start", 8, "overlaps"),
    ],
)
def test_malformed_scenarios_name_line_and_field(tmp_path, change, field, line, words):
    message = error_for(MINIMAL.replace(*change), tmp_path)
    assert f":{line}: {field}: " in message
    assert words in message


def test_missing_and_unparseable(tmp_path):
    assert "name: missing" in error_for(MINIMAL.replace("name: tiny\n", ""), tmp_path)
    assert "not valid YAML" in error_for("name: [unclosed\n", tmp_path)
    assert "empty" in error_for("", tmp_path)
    assert "expected a mapping" in error_for("- 1\n- 2\n", tmp_path)
    with pytest.raises(ConfigError, match="unknown scenario"):
        load_scenario("no-such-scenario")


def test_landmark_errors(tmp_path):
    text = MINIMAL + "landmarks:\n  - {name: A, texture: nothing.png, center: [2, 2], facing_deg: 0, width: 0.5}\n"
    assert "landmarks[0].texture" in error_for(text, tmp_path)
    text = MINIMAL + "landmarks:\n  - {name: A, texture: box.png, center: [2, 2], facing_deg: 0, width: -1}\n"
    assert "landmarks[0].width: must be > 0" in error_for(text, tmp_path)
    text = MINIMAL + "landmarks:\n  - {name: A, texture: box.png, center: [2, 2], facing_deg: 0, width: 1, role: boss}\n"
    assert "landmarks[0].role" in error_for(text, tmp_path)
