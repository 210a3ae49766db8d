"""A driving script: the scripted path that ``seeknav sim`` drives through a scenario.

:class:`ScriptRunner` is a non-blocking behaviour: each :meth:`ScriptRunner.tick` reads the
robot's odometry, issues commands and returns whether the script is still running. It uses
only the :class:`~seeknav.robot.Robot` interface, so it drives any backend. Distances and
turns are measured on odometry, as a robot without ground truth must.
"""

from __future__ import annotations

import math
from typing import Literal, Sequence

from seeknav.geometry import Pose2, wrap_angle
from seeknav.robot import Robot
from seeknav.sim.scenario import ScriptCommand

__all__ = ["ScriptRunner"]

Status = Literal["running", "done"]


class ScriptRunner:
    """Run :class:`ScriptCommand` lines one after the other on a robot.

    Parameters
    ----------
    commands
        The script.
    speed, turn_rate
        Cruise speed (m/s) and turn rate (rad/s) for ``forward`` and ``turn_deg`` lines.
    """

    def __init__(self, commands: Sequence[ScriptCommand], *, speed: float = 0.25, turn_rate: float = 0.6) -> None:
        self.commands = list(commands)
        self.speed = speed
        self.turn_rate = turn_rate
        self.index = 0
        self._start: Pose2 | None = None
        self._start_time = 0.0
        self._turned = 0.0
        self._last_theta = 0.0

    @property
    def done(self) -> bool:
        return self.index >= len(self.commands)

    def tick(self, robot: Robot) -> Status:
        """Advance the script by one control step; never blocks."""
        while not self.done:
            cmd = self.commands[self.index]
            odom = robot.odometry().odom_T_base
            if self._start is None:
                self._start, self._start_time = odom, robot.now()
                self._turned, self._last_theta = 0.0, odom.theta
            self._turned += float(wrap_angle(odom.theta - self._last_theta))
            self._last_theta = odom.theta
            if self._step(robot, cmd, odom):
                return "running"
            robot.stop()
            self.index += 1
            self._start = None
        return "done"

    def _step(self, robot: Robot, cmd: ScriptCommand, odom: Pose2) -> bool:
        """Command the robot for ``cmd``; False once ``cmd`` is complete."""
        assert self._start is not None
        elapsed = robot.now() - self._start_time
        if cmd.kind == "wait":
            return elapsed < float(cmd.value)  # type: ignore[arg-type]
        if cmd.kind == "velocity":
            v, w = cmd.value  # type: ignore[misc]
            if elapsed >= cmd.duration:
                return False
            robot.command_velocity(v, w)
            return True
        if cmd.kind == "forward":
            target = float(cmd.value)  # type: ignore[arg-type]
            travelled = self._start.between(odom).x
            left = target - travelled
            if abs(left) < 0.01:
                return False
            v = math.copysign(min(self.speed, 0.1 + abs(left)), left)
            robot.command_velocity(v, 0.0)
            return True
        if cmd.kind == "turn_deg":
            left = math.radians(float(cmd.value)) - self._turned  # type: ignore[arg-type]
            if abs(left) < math.radians(1.0):
                return False
            w = math.copysign(min(self.turn_rate, 0.1 + 2.0 * abs(left)), left)
            robot.command_velocity(0.0, w)
            return True
        raise ValueError(f"unknown script command {cmd.kind!r}")
