"""Motion models of the simulated robots: a differential drive and a humanoid walk.

Each model moves the *true* pose and reports *odometry*, the robot's own, drifting estimate.

- :class:`DifferentialDrive`: the commanded ``(v, w)`` is limited by speed and acceleration
  bounds and integrated exactly along arcs; wheel encoders measure the motion with noise whose
  spread grows with speed (the odometry motion model of Thrun et al., *Probabilistic
  Robotics*, 5.4), so the odometry drifts from the truth.
- :class:`HumanoidWalk`: motion is a sequence of discrete steps, each bounded in length and
  turn and lasting ``step_period`` seconds. The true step deviates from the planned one by a
  systematic heading drift of ``drift_deg_per_m`` degrees per metre walked plus Gaussian noise,
  as a NAO walk does, and its turn is ``turn_gain`` times the planned turn (1 by default; another
  value models actuator or foot slip that the robot does not sense); the odometry reports the
  planned step with small noise.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from seeknav.errors import BadInput
from seeknav.geometry import Pose2

__all__ = ["DifferentialDriveParams", "HumanoidWalkParams", "DifferentialDrive", "HumanoidWalk", "arc_pose"]


def arc_pose(v: float, w: float, dt: float) -> Pose2:
    """The displacement, in the robot's frame, of driving at ``(v, w)`` for ``dt`` seconds."""
    dtheta = w * dt
    if abs(dtheta) < 1e-9:
        return Pose2(v * dt, 0.0, dtheta)
    r = v / w
    return Pose2(r * math.sin(dtheta), r * (1.0 - math.cos(dtheta)), dtheta)


@dataclass(frozen=True, slots=True)
class DifferentialDriveParams:
    """Limits and odometry noise of a differential-drive robot (SI units)."""

    max_speed: float = 0.5
    max_turn_rate: float = 1.5
    max_accel: float = 1.0
    max_turn_accel: float = 3.0
    # Spread of the encoder-measured speeds: sigma_v = a1 |v| + a2 |w|, sigma_w = a3 |v| + a4 |w|.
    odom_noise: tuple[float, float, float, float] = (0.03, 0.005, 0.02, 0.03)


@dataclass(frozen=True, slots=True)
class HumanoidWalkParams:
    """Step bounds, timing and walk errors of a humanoid (a NAO by default)."""

    step_period: float = 0.4
    max_step_x: float = 0.06
    max_step_y: float = 0.04
    max_step_theta: float = math.radians(20.0)
    drift_deg_per_m: float = 3.0
    step_noise: tuple[float, float, float] = (0.004, 0.003, math.radians(0.8))
    odom_noise: tuple[float, float, float] = (0.001, 0.001, math.radians(0.2))
    # realized / planned turn of a step (foot or actuator slip); the odometry still reports the
    # planned turn. 1: the walk turns as planned.
    turn_gain: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.turn_gain) and self.turn_gain >= 0.0):
            raise BadInput(f"turn_gain must be finite and >= 0, got {self.turn_gain}", field="turn_gain")


class DifferentialDrive:
    """The true motion and the odometry of a wheeled robot.

    Parameters
    ----------
    params
        Limits and noise.
    rng
        Source of the odometry noise.
    """

    def __init__(self, params: DifferentialDriveParams, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._cmd = (0.0, 0.0)
        self._v = 0.0
        self._w = 0.0
        self._plan: deque[tuple[float, float, float]] = deque()  # (v, w, seconds) of command_step

    def command_velocity(self, v: float, w: float) -> None:
        p = self.params
        self._plan.clear()
        self._cmd = (float(np.clip(v, -p.max_speed, p.max_speed)), float(np.clip(w, -p.max_turn_rate, p.max_turn_rate)))

    def command_step(self, step: Pose2) -> None:
        """Drive the planned displacement as an arc (its lateral part cannot be driven)."""
        p = self.params
        duration = max(abs(step.x) / (0.5 * p.max_speed), abs(step.theta) / (0.5 * p.max_turn_rate), 1e-3)
        self._plan.append((step.x / duration, step.theta / duration, duration))

    def stop(self) -> None:
        self._plan.clear()
        self._cmd = (0.0, 0.0)

    def is_moving(self) -> bool:
        return bool(self._plan) or abs(self._v) > 1e-6 or abs(self._w) > 1e-6 or self._cmd != (0.0, 0.0)

    @property
    def velocity(self) -> tuple[float, float]:
        """The true ``(v, w)`` now."""
        return (self._v, self._w)

    def advance(self, dt: float) -> tuple[Pose2, Pose2, tuple[float, float]]:
        """Move for ``dt`` seconds.

        Returns the true displacement and the odometry displacement (both in the robot's own
        frame at the start of the interval) and the measured ``(v, w)``.
        """
        p = self.params
        if self._plan:
            v_cmd, w_cmd, left = self._plan[0]
            if left <= dt + 1e-12:
                self._plan.popleft()
                if not self._plan:
                    self._cmd = (0.0, 0.0)
            else:
                self._plan[0] = (v_cmd, w_cmd, left - dt)
            target = (v_cmd, w_cmd)
            self._v, self._w = target  # planned steps start at once (their speeds are modest)
        else:
            target = self._cmd
            self._v += float(np.clip(target[0] - self._v, -p.max_accel * dt, p.max_accel * dt))
            self._w += float(np.clip(target[1] - self._w, -p.max_turn_accel * dt, p.max_turn_accel * dt))
        v, w = self._v, self._w
        a1, a2, a3, a4 = p.odom_noise
        v_meas = v + self._rng.normal(0.0, a1 * abs(v) + a2 * abs(w) + 1e-12)
        w_meas = w + self._rng.normal(0.0, a3 * abs(v) + a4 * abs(w) + 1e-12)
        return arc_pose(v, w, dt), arc_pose(v_meas, w_meas, dt), (v_meas, w_meas)


class HumanoidWalk:
    """The true motion and the odometry of a walking humanoid, step by step.

    Steps are queued (:meth:`command_step`) or made from a walk velocity
    (:meth:`command_velocity`). A step is split over ``step_period`` seconds so that the laser
    and the camera see intermediate poses.
    """

    def __init__(self, params: HumanoidWalkParams, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._queue: deque[Pose2] = deque()
        self._velocity = (0.0, 0.0)
        self._current: tuple[Pose2, Pose2] | None = None  # (true step, odometry step)
        self._elapsed = 0.0
        self.steps_taken = 0

    def clamp(self, step: Pose2) -> Pose2:
        """The step limited to what one step of the walk can do."""
        p = self.params
        return Pose2(
            float(np.clip(step.x, -p.max_step_x, p.max_step_x)),
            float(np.clip(step.y, -p.max_step_y, p.max_step_y)),
            float(np.clip(step.theta, -p.max_step_theta, p.max_step_theta)),
        )

    def command_step(self, step: Pose2) -> None:
        """Queue a displacement; a long one is split into as many bounded steps as it needs."""
        p = self.params
        n = max(
            1,
            math.ceil(abs(step.x) / p.max_step_x - 1e-9),
            math.ceil(abs(step.y) / p.max_step_y - 1e-9),
            math.ceil(abs(step.theta) / p.max_step_theta - 1e-9),
        )
        part = Pose2(step.x / n, step.y / n, step.theta / n)
        self._velocity = (0.0, 0.0)
        self._queue.extend([part] * n)

    def command_velocity(self, v: float, w: float) -> None:
        self._queue.clear()
        self._velocity = (float(v), float(w))

    def stop(self) -> None:
        self._queue.clear()
        self._velocity = (0.0, 0.0)

    def is_moving(self) -> bool:
        return self._current is not None or bool(self._queue) or self._velocity != (0.0, 0.0)

    @property
    def velocity(self) -> tuple[float, float]:
        """The mean ``(v, w)`` of the step in progress."""
        if self._current is None:
            return (0.0, 0.0)
        step = self._current[0]
        return (step.x / self.params.step_period, step.theta / self.params.step_period)

    def _begin_step(self) -> bool:
        p = self.params
        if self._queue:
            planned = self.clamp(self._queue.popleft())
        elif self._velocity != (0.0, 0.0):
            v, w = self._velocity
            planned = self.clamp(Pose2(v * p.step_period, 0.0, w * p.step_period))
        else:
            return False
        walked = math.hypot(planned.x, planned.y)
        sx, sy, st = p.step_noise
        ox, oy, ot = p.odom_noise
        rng = self._rng
        true = Pose2(
            planned.x + rng.normal(0.0, sx) * (walked > 0),
            planned.y + rng.normal(0.0, sy) * (walked > 0),
            p.turn_gain * planned.theta + math.radians(p.drift_deg_per_m) * walked + rng.normal(0.0, st),
        )
        odom = Pose2(planned.x + rng.normal(0.0, ox), planned.y + rng.normal(0.0, oy), planned.theta + rng.normal(0.0, ot))
        self._current = (true, odom)
        self._elapsed = 0.0
        return True

    def advance(self, dt: float) -> tuple[Pose2, Pose2, tuple[float, float]]:
        """Move for ``dt`` seconds; see :meth:`DifferentialDrive.advance`."""
        true_total = Pose2.identity()
        odom_total = Pose2.identity()
        left = dt
        period = self.params.step_period
        while left > 1e-12:
            if self._current is None and not self._begin_step():
                break
            assert self._current is not None
            true, odom = self._current
            chunk = min(left, period - self._elapsed)
            f0, f1 = self._elapsed / period, (self._elapsed + chunk) / period
            # a step moves the body along a straight line while it turns, split evenly in time
            true_total = true_total @ _fraction(true, f0).between(_fraction(true, f1))
            odom_total = odom_total @ _fraction(odom, f0).between(_fraction(odom, f1))
            self._elapsed += chunk
            left -= chunk
            if self._elapsed >= period - 1e-12:
                self._current = None
                self.steps_taken += 1
        v = odom_total.x / dt if dt > 0 else 0.0
        w = odom_total.theta / dt if dt > 0 else 0.0
        return true_total, odom_total, (v, w)


def _fraction(step: Pose2, f: float) -> Pose2:
    return Pose2(step.x * f, step.y * f, step.theta * f)
