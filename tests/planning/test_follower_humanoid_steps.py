"""Walk steps from the path follower: a velocity command as a step (``VelocityCommand.as_step``)
and the step targets of ``RegulatedPurePursuit.compute_step``, on the simulator's NAO walk."""

import itertools
import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.planning.follower import (
    PurePursuitParams,
    RegulatedPurePursuit,
    StepLimits,
    VelocityCommand,
    closest_on_path,
)
from seeknav.sim.motion import HumanoidWalkParams
from seeknav.sim.scenario import parse_scenario
from seeknav.sim.simulator import Simulation


def test_as_step_holds_the_velocity_for_the_period():
    step = VelocityCommand(0.1, -0.5).as_step(0.4)
    assert step.is_close(Pose2(0.04, 0.0, -0.2))


NAO = StepLimits.from_walk(HumanoidWalkParams())
# a humanoid turns in place well, so it turns until the carrot is nearly straight ahead; with the
# default rotate rate (0.8 rad/s) one 0.4 s step turns 18 degrees, far more than this threshold
HUMANOID = PurePursuitParams(rotate_to_heading_angle=math.radians(5.0))
L_PATH = np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0]])  # 2 m east, a left corner, 2 m north


def test_step_limits_come_from_the_walk_and_reject_nonsense():
    assert NAO == StepLimits(period=0.4, max_x=0.06, max_theta=math.radians(20.0))
    with pytest.raises(ValueError, match="max_x"):
        StepLimits(period=0.4, max_x=0.0, max_theta=0.3)


@pytest.mark.parametrize("heading_deg", [30.0, 100.0, -170.0])
def test_a_rotate_step_turns_towards_the_carrot_and_never_past_it(heading_deg):
    follower = RegulatedPurePursuit(params=HUMANOID)
    follower.set_path([[0.0, 0.0], [1.0, 0.0]])
    step = follower.compute_step(Pose2(0.0, 0.0, math.radians(heading_deg)), limits=NAO)
    bearing = follower.bearing
    assert follower.rotating and step.x == 0.0 and step.y == 0.0
    assert math.copysign(1.0, step.theta) == math.copysign(1.0, bearing)
    assert abs(step.theta) == pytest.approx(min(abs(bearing), NAO.max_theta, HUMANOID.rotate_turn_rate * NAO.period))


def test_a_step_near_the_end_of_the_path_stops_on_it():
    follower = RegulatedPurePursuit(params=HUMANOID)
    follower.set_path([[0.0, 0.0], [1.0, 0.0]])
    far = follower.compute_step(Pose2(0.0, 0.0, 0.0), limits=NAO)
    near = follower.compute_step(Pose2(0.985, 0.0, 0.0), limits=NAO)
    assert far.x == pytest.approx(NAO.max_x)  # the desired speed (0.3 m/s) is more than a step can walk
    assert near.x == pytest.approx(0.015)


def test_a_segment_longer_than_the_search_window_does_not_hide_the_next_one():
    # the window (1.5 m) counts from the robot's projection, not from the start of its 2 m segment
    assert closest_on_path(L_PATH, (2.98, 1.3), start=0, t=0.99, window=1.5)[:2] == (1, pytest.approx(0.15))
    follower = RegulatedPurePursuit(params=HUMANOID)
    follower.set_path(L_PATH)
    for x in np.arange(1.0, 2.95, 0.1):  # walk the first leg, then stand past the corner
        follower.compute(Pose2(x, 1.0, 0.0))
    follower.compute(Pose2(3.0, 1.4, math.pi / 2))
    assert follower.progress[0] == 1 and follower.carrot[1] > 1.6  # the carrot is up the second leg


ROOM = """
name: l-walk
seed: 5
world:
  walls:
    - {polyline: [[0, 0], [5, 0], [5, 4], [0, 4]], closed: true}
robot:
  kind: humanoid
  start: {x: 1.0, y: 1.0, theta_deg: 0}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}
"""
TOLERANCE = 0.1


def walk_the_l(seed, *, step_targets, max_steps=120):
    """Follow L_PATH on the simulator's NAO walk (drift 3 deg/m, step noise), one step command at a
    time, each made when the last step has ended, from the true pose (a perfect localizer: this
    tests the follower, not localization), for at most ``max_steps`` walk steps (of 0.4 s).
    Returns the walk steps taken, whether the goal was reached and the carrot's bearing at each
    command of the rotate-in-place phase."""
    sim = Simulation(parse_scenario(ROOM), seed=seed)
    follower = RegulatedPurePursuit(params=HUMANOID)
    follower.set_path(L_PATH)
    rotating = []
    reached = False
    while sim.time < max_steps * NAO.period - 1e-9:
        pose = sim.truth.pose()
        if math.dist(pose.translation, L_PATH[-1]) <= TOLERANCE:
            reached = True
            break
        if step_targets:
            step = follower.compute_step(pose, limits=NAO)
            assert abs(step.x) <= NAO.max_x + 1e-12 and abs(step.theta) <= NAO.max_theta + 1e-12
        else:
            step = follower.compute(pose).as_step(NAO.period)  # more than a step walks: split in two
        if follower.rotating:
            rotating.append(follower.bearing)
        sim.robot.command_step(step)
        while sim.robot.is_moving():
            sim.robot.step(0.1)
    return round(sim.time / NAO.period), reached, rotating


def sign_changes(values):
    return sum(1 for a, b in itertools.pairwise(values) if a * b < 0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_step_targets_turn_the_corner_of_an_l_path_without_oscillating(seed):
    steps, reached, rotating = walk_the_l(seed, step_targets=True)
    assert reached
    # 4 m of 6 cm steps is 67 steps; the corner takes about 5 turning steps and the approach a few short ones
    assert steps <= 80
    assert 3 <= len(rotating) <= 10  # 90 degrees at <= 18 degrees a step
    assert sign_changes(rotating) <= 1
    # the velocity command held for a step period turns 18 degrees at once against a 5 degree
    # threshold: it turns past the carrot, back and past it again, and is not there in that time
    _, naive_reached, naive_rotating = walk_the_l(seed, step_targets=False, max_steps=steps)
    assert sign_changes(naive_rotating) >= 5 and not naive_reached
