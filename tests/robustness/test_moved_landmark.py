"""The landmark mission recovers from a landmark moved while it walks to it (issue 11, item 2).

F2 is carried 1.2 m at 25 s, while the robot walks to it; the robot loses it, searches again,
recognizes F2 outside the EKF's gate, maps it again where it is once a second verified fix
agrees, and reaches it, truly at the safe distance.
"""

from __future__ import annotations

import json
import math

import pytest
import yaml

from seeknav.cli.demo import run_landmark_mission
from seeknav.mission.landmark import LINES, LandmarkMissionConfig
from seeknav.sim.scenario import scenario_path

MOVED_TO = (4.6, 2.3)


@pytest.fixture(scope="module")
def moved_scene(tmp_path_factory):
    data = yaml.safe_load(scenario_path("nao-three-landmarks").read_text())
    data["faults"] = {"world": {"move_landmark": {"name": "F2", "at_s": 25, "to": list(MOVED_TO)}}}
    path = tmp_path_factory.mktemp("moved") / "moved.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.slow
def test_a_moved_landmark_is_mapped_again_where_it_is(moved_scene, tmp_path):
    # 80 s simulated: F2 is reached at about 50 s (the whole mission, B too, takes about 85 s;
    # benchmarks/faults.py runs it to the end over 10 seeds)
    report = run_landmark_mission(moved_scene, tmp_path, seed=1, max_time=80.0, show_progress=False)
    assert report["visited"][:2] == ["F1", "F2"] and report["bumps"] == 0
    trace = json.loads((tmp_path / "trace.json").read_text())
    events = [e["event"] for e in trace]
    # found outside the gate, and mapped again only once a second verified fix agreed (whether
    # the robot loses sight of it on the way first depends on the run)
    assert events.index("outside-gate") < events.index("moved")
    assert "lost" not in events or events.index("lost") < events.index("moved")
    moved = next(e for e in trace if e["event"] == "moved")
    assert "two verified fixes" in moved["detail"]
    f2 = [lm for lm in report["landmarks"] if lm["name"] == "F2"]
    assert len(f2) == 1  # its last estimate only
    assert f2[0]["true"] == pytest.approx(MOVED_TO) and f2[0]["error_m"] < 0.25
    assert math.dist(f2[0]["estimated"], MOVED_TO) < 0.25
    # and the robot truly stood at the safe distance of the moved board
    arrival = next(a for a in report["arrivals"] if a["landmark"] == "F2")
    assert abs(arrival["true_distance_m"] - 0.30) <= 0.10


@pytest.mark.slow
def test_without_the_recovery_the_run_never_walks_back_and_claims_only_what_is_true(moved_scene, tmp_path):
    config = LandmarkMissionConfig(walk_drift_deg_per_m=3.0, max_relocations=0)
    report = run_landmark_mission(moved_scene, tmp_path, seed=1, config=config, show_progress=False)
    assert LINES["look_again"] not in [u["text"] for u in report["spoken"]]
    if report["success"]:  # a success is true: every arrival at the safe distance by the truth
        assert len(report["arrivals"]) == 3
        assert all(abs(a["true_distance_m"] - 0.30) <= 0.10 for a in report["arrivals"])
    else:
        assert report["spoken"][-1]["text"] in (LINES["none_found"], LINES["not_verified"])


def test_max_relocations_is_validated():
    with pytest.raises(ValueError, match="max_relocations"):
        LandmarkMissionConfig(max_relocations=-1)
