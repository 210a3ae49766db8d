"""Small non-blocking behaviours: rotate in place (spin), back up, wait.

Each behaviour has the lifecycle of a py_trees behaviour: :meth:`start` with the pose and
time, then :meth:`tick` once per control step, which never blocks and returns a status and
the velocity command to send. Progress is measured on the pose estimate given (odometry or a
localizer's ``map_T_base``), never on ground truth. :data:`RECOVERIES` holds them by name
(Nav2's ``spin``, ``backup``, ``wait`` recovery behaviours).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Literal, Protocol

from seeknav.geometry import Pose2, wrap_angle
from seeknav.planning.errors import UnknownPlanner
from seeknav.planning.follower import STOP, VelocityCommand

__all__ = ["Behavior", "Spin", "BackUp", "Wait", "RECOVERIES", "make_behavior", "BehaviorStatus"]

BehaviorStatus = Literal["running", "succeeded", "failed"]


class Behavior(Protocol):
    name: str

    def start(self, map_T_base: Pose2, now: float) -> None: ...

    def tick(self, map_T_base: Pose2, now: float) -> tuple[BehaviorStatus, VelocityCommand]: ...


@dataclass
class Spin:
    """Turn in place by ``angle`` radians (counter-clockwise when positive) at ``turn_rate`` rad/s.

    Fails after ``timeout`` seconds (a robot that cannot turn).
    """

    angle: float = 2.0 * math.pi
    turn_rate: float = 0.8
    timeout: float = 20.0
    name: str = "spin"
    _turned: float = field(default=0.0, init=False)
    _last: float = field(default=0.0, init=False)
    _t0: float = field(default=0.0, init=False)

    def start(self, map_T_base: Pose2, now: float) -> None:
        self._turned, self._last, self._t0 = 0.0, map_T_base.theta, now

    @property
    def turned(self) -> float:
        """Angle turned so far, radians (signed)."""
        return self._turned

    def tick(self, map_T_base: Pose2, now: float) -> tuple[BehaviorStatus, VelocityCommand]:
        self._turned += float(wrap_angle(map_T_base.theta - self._last))
        self._last = map_T_base.theta
        left = self.angle - self._turned
        if abs(left) < math.radians(2.0) or math.copysign(1.0, left) != math.copysign(1.0, self.angle):
            return "succeeded", STOP
        if now - self._t0 > self.timeout:
            return "failed", STOP
        w = math.copysign(min(self.turn_rate, 0.15 + 2.0 * abs(left)), left)
        return "running", VelocityCommand(0.0, w)


@dataclass
class BackUp:
    """Drive straight backwards ``distance`` metres at ``speed`` m/s; fails after ``timeout`` s.

    ``forward=True`` drives forwards instead: away from what a robot touched while backing.
    """

    distance: float = 0.25
    speed: float = 0.1
    timeout: float = 6.0
    forward: bool = False
    name: str = "backup"
    _start: Pose2 = field(default_factory=Pose2.identity, init=False)
    _t0: float = field(default=0.0, init=False)

    def start(self, map_T_base: Pose2, now: float) -> None:
        self._start, self._t0 = map_T_base, now

    def tick(self, map_T_base: Pose2, now: float) -> tuple[BehaviorStatus, VelocityCommand]:
        moved = self._start.distance_to(map_T_base)
        if moved >= self.distance:
            return "succeeded", STOP
        if now - self._t0 > self.timeout:
            return "failed", STOP
        return "running", VelocityCommand(abs(self.speed) if self.forward else -abs(self.speed), 0.0)


@dataclass
class Wait:
    """Stand still for ``duration`` seconds (let a passing obstacle go)."""

    duration: float = 2.0
    name: str = "wait"
    _t0: float = field(default=0.0, init=False)

    def start(self, map_T_base: Pose2, now: float) -> None:
        self._t0 = now

    def tick(self, map_T_base: Pose2, now: float) -> tuple[BehaviorStatus, VelocityCommand]:
        return ("succeeded" if now - self._t0 >= self.duration else "running"), STOP


RECOVERIES: dict[str, Callable[..., Behavior]] = {"spin": Spin, "backup": BackUp, "wait": Wait}
"""Recovery behaviour name -> factory taking keyword-only options."""


def make_behavior(name: str, **options: object) -> Behavior:
    """The behaviour registered as ``name`` in :data:`RECOVERIES`."""
    try:
        return RECOVERIES[name](**options)
    except KeyError:
        raise UnknownPlanner(f"unknown behaviour {name!r} (known: {', '.join(sorted(RECOVERIES))})") from None
