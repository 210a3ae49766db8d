"""The humanoid walk's turn gain (realized / commanded turn), the plant variation of the
fractional-control benchmark's robustness study."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.sim.motion import HumanoidWalk, HumanoidWalkParams

COMMANDS = [(0.15, 0.0), (0.15, 0.3), (0.15, -0.6), (0.05, 0.9), (0.15, 2.0)]  # the last one hits the turn bound


def steps(params: HumanoidWalkParams, commands, seed: int = 3):
    gait = HumanoidWalk(params, np.random.default_rng(seed))
    out = []
    for v, w in commands:
        gait.command_velocity(v, w)
        true, odom, _ = gait.advance(params.step_period)
        out.append((true.as_array(), odom.as_array()))
    return out


def test_default_turn_gain_is_one_and_reproduces_the_nominal_walk_exactly():
    nominal = HumanoidWalkParams(drift_deg_per_m=3.0)
    assert nominal.turn_gain == 1.0
    explicit = dataclasses.replace(nominal, turn_gain=1.0)
    for (t0, o0), (t1, o1) in zip(steps(nominal, COMMANDS), steps(explicit, COMMANDS)):
        np.testing.assert_array_equal(t0, t1)
        np.testing.assert_array_equal(o0, o1)


@pytest.mark.parametrize("gain", [0.5, 1.5])
def test_turn_gain_scales_the_realized_turn_not_the_drift_nor_the_odometry(gain):
    nominal = HumanoidWalkParams(drift_deg_per_m=3.0)
    varied = dataclasses.replace(nominal, turn_gain=gain)
    straight = [(v, 0.0) for v, _ in COMMANDS]
    for (v, w), (t1, o1), (tg, og), (t0, _) in zip(COMMANDS, steps(nominal, COMMANDS), steps(varied, COMMANDS),
                                                     steps(nominal, straight)):
        commanded = t1[2] - t0[2]  # the turn the command added to the step, drift and noise aside
        planned = float(np.clip(w * nominal.step_period, -nominal.max_step_theta, nominal.max_step_theta))
        assert commanded == pytest.approx(planned, abs=1e-12)
        assert tg[2] - t0[2] == pytest.approx(gain * commanded, abs=1e-12)  # gain 0.5 halves the correction
        np.testing.assert_array_equal(tg[:2], t1[:2])  # step length and sideways error unchanged
        np.testing.assert_array_equal(og, o1)  # the odometry does not see the slip


@pytest.mark.parametrize("gain", [-0.1, math.nan, math.inf])
def test_bad_turn_gain_is_rejected(gain):
    with pytest.raises(BadInput):
        HumanoidWalkParams(turn_gain=gain)
