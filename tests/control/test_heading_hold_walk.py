"""Heading hold on the simulator's drifting humanoid walk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.control.fractional import FractionalPID
from seeknav.control.heading import HeadingHold
from seeknav.control.pid import PID
from seeknav.geometry import Pose2
from seeknav.sim.motion import HumanoidWalk, HumanoidWalkParams


def test_heading_error_is_wrapped():
    hold = HeadingHold(PID(kp=1.0, dt=0.4), reference=math.pi - 0.1)
    # measured just across the +-pi seam: the error is -0.2 rad, not 2 pi - 0.2
    assert hold.update(-math.pi + 0.1) == pytest.approx(-0.2)


def walk_lateral(controller, seed: int) -> float:
    params = HumanoidWalkParams(drift_deg_per_m=3.0)
    gait = HumanoidWalk(params, np.random.default_rng(seed))
    sensor = np.random.default_rng([seed, 1])
    hold = None if controller is None else HeadingHold(controller)
    pose = Pose2()
    for _ in range(50):  # 50 steps of 6 cm: 3 m
        w = 0.0 if hold is None else hold.update(pose.theta + sensor.normal(0.0, math.radians(0.5)))
        gait.command_velocity(params.max_step_x / params.step_period, w)
        step, _, _ = gait.advance(params.step_period)
        pose = pose @ step
    return abs(pose.y)


def test_fractional_heading_hold_more_than_halves_the_lateral_drift():
    seeds = range(8)
    free = np.mean([walk_lateral(None, s) for s in seeds])
    held = np.mean([walk_lateral(FractionalPID(kp=1.0, ki=1.6, lam=1.4, mu=1.0, dt=0.4), s) for s in seeds])
    assert free > 0.1  # 3 deg/m of drift over 3 m: about 0.2 m to the side
    assert held < 0.5 * free
