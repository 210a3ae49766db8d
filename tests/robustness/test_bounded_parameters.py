"""Classes 3, 4 and 7 of issue 20 for scenario files: every number has a sane range (the error
names the field and the range), textures stay in the scenario's folder, and the robot starts
in the room, not inside a box or outside the walls."""

from __future__ import annotations

import os
import textwrap

import cv2
import numpy as np
import pytest
import yaml

from seeknav.errors import ConfigError
from seeknav.io.yaml_lines import YamlDoc
from seeknav.sim import load_scenario, parse_scenario

ROOM = """\
name: room
world:
  walls:
    - {polyline: [[0, 0], [6, 0], [6, 4], [0, 4]], closed: true}
  boxes:
    - {center: [4.5, 2], size: [1.2, 1.2]}
robot:
  kind: %s
  start: {x: 1, y: 1, theta_deg: 0}
"""


def _with(kind: str, section: str, key: str, value: object) -> str:
    data = yaml.safe_load(ROOM % kind)
    target = data["robot"].setdefault(section, {}) if section else data["robot"]
    target[key] = value
    return yaml.safe_dump(data)


@pytest.mark.parametrize(("kind", "section", "key", "value"), [
    ("humanoid", "motion", "step_period", 1e-300),  # hung the simulator
    ("humanoid", "motion", "step_period", 1e6),
    ("humanoid", "motion", "max_step_x", 50.0),
    ("humanoid", "motion", "drift_deg_per_m", 1e9),
    ("differential", "camera", "blur_sigma", 1e6),  # took 4 GB
    ("differential", "camera", "noise_sigma", 1e9),
    ("differential", "camera", "rate_hz", 1e9),
    ("differential", "motion", "max_speed", 1e6),
    ("differential", "motion", "max_turn_rate", 1e6),
    ("differential", "laser", "range_noise", 1e3),
    ("differential", "laser", "height", 1e5),
    ("differential", "", "radius", 1e4),
])
def test_every_scenario_number_has_a_range_and_the_error_names_it(kind, section, key, value):
    with pytest.raises(ConfigError) as err:
        parse_scenario(_with(kind, section, key, value), source="s.yaml")
    line = str(err.value)
    field = f"robot.{section}.{key}" if section else f"robot.{key}"
    assert field in line and f"{value:g}" in line and "\n" not in line, line


@pytest.mark.parametrize(("key", "value"), [("odom_noise", [0.01, 0.01, -5, 0.01]), ("odom_noise", [1e9, 0, 0, 0])])
def test_vector_fields_are_checked_element_by_element(key, value):
    with pytest.raises(ConfigError, match=rf"robot.motion.{key}: \[\d\] = .* is out of range"):
        parse_scenario(_with("differential", "motion", key, value), source="s.yaml")


@pytest.mark.parametrize("script", [{"wait": 1e12}, {"velocity": [1e6, 0], "duration": 1}, {"turn_deg": 1e300},
                                    {"forward": 1e9}])
def test_script_steps_are_bounded(script):
    data = yaml.safe_load(ROOM % "differential")
    data["script"] = [script]
    with pytest.raises(ConfigError, match=r"script\[0\]"):
        parse_scenario(yaml.safe_dump(data), source="s.yaml")


def test_in_range_values_are_kept():
    s = parse_scenario(_with("humanoid", "motion", "step_period", 0.4), source="s.yaml")
    assert s.robot.walk.step_period == 0.4


def test_yaml_exponent_numbers_are_numbers():
    """YAML 1.1 reads 1e9 as a string; seeknav reads it as the number it is (YAML 1.2)."""
    assert YamlDoc("a: 1e9\nb: -2.5E-3\nc: e5\n", "x.yaml").data == {"a": 1e9, "b": -2.5e-3, "c": "e5"}
    with pytest.raises(ConfigError, match=r"robot.camera.blur_sigma: must be <= 50, got 1e\+09"):
        parse_scenario((ROOM % "differential") + "  camera: {blur_sigma: 1e9}\n", source="s.yaml")


@pytest.mark.parametrize(("start", "why"), [
    ({"x": 4.5, "y": 2.0}, "inside box world.boxes[0]"),
    ({"x": 20.0, "y": 20.0}, "outside the walls"),
    ({"x": -3.0, "y": 2.0}, "outside the walls"),
])
def test_a_robot_inside_a_box_or_outside_the_room_is_refused(start, why):
    data = yaml.safe_load(ROOM % "differential")
    data["robot"]["start"] = start
    with pytest.raises(ConfigError, match=rf"robot.start: .*{why.replace('[', '.').replace(']', '.')}"):
        parse_scenario(yaml.safe_dump(data), source="s.yaml")


def test_a_kidnap_into_a_box_is_refused():
    data = yaml.safe_load(ROOM % "differential")
    data["faults"] = {"motion": {"kidnap_at_s": 1.0, "kidnap_to": {"x": 4.5, "y": 2.0}}}
    with pytest.raises(ConfigError, match="faults.motion.kidnap_to: .*inside box"):
        parse_scenario(yaml.safe_dump(data), source="s.yaml")


# ------------------------------------------------------------------ class 4: textures in place
def _scenario_with_texture(folder, texture: str) -> str:
    path = folder / "scene.yaml"
    text = (ROOM % "differential") + textwrap.dedent(f"""\
        landmarks:
          - {{name: p, texture: {texture!r}, center: [3, 3.9], facing_deg: -90, width: 0.5}}
        """)
    path.write_text(text)
    return str(path)


@pytest.fixture()
def layout(tmp_path):
    """``tmp/scenes/`` (the scenario, a local texture, a link out) and ``tmp/outside/secret.png``."""
    scenes, outside = tmp_path / "scenes", tmp_path / "outside"
    scenes.mkdir()
    outside.mkdir()
    img = (np.indices((32, 32)).sum(axis=0) % 2 * 255).astype(np.uint8)
    cv2.imwrite(str(outside / "secret.png"), img)
    (scenes / "sub").mkdir()
    cv2.imwrite(str(scenes / "sub" / "local.png"), img)
    os.symlink(outside / "secret.png", scenes / "link.png")
    return scenes, outside


def test_a_texture_beside_the_scenario_is_read(layout):
    scenes, _ = layout
    s = load_scenario(_scenario_with_texture(scenes, "sub/local.png"))
    assert s.world.posters[0].texture.shape == (32, 32)


@pytest.mark.parametrize("texture", ["../outside/secret.png", "{outside}/secret.png", "link.png",
                                     "../outside/missing.png", "{outside}/missing.png", "/etc/shadow"])
def test_textures_outside_the_scenario_folder_are_refused_alike(layout, texture):
    scenes, outside = layout
    path = _scenario_with_texture(scenes, texture.format(outside=outside))
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    line = str(err.value)
    assert "landmarks[0].texture" in line
    # the same words whether the file out there exists or not: nothing is learnt about it
    assert "no such" not in line and "permission" not in line and "not a readable" not in line, line
