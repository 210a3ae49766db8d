"""The robot backend interface: what a mission may ask of a robot, whatever drives it.

The simulator implements :class:`Robot`; log replay and hardware backends implement the same
protocol, so missions and mapping never know which one they drive. Ground truth is *not*
part of this interface: the simulator exposes it through a separate, explicit API
(:class:`seeknav.sim.GroundTruth`) that only evaluation code uses.

All calls are non-blocking. Time passes only through :meth:`Robot.step` (the simulator
simulates, a replay advances the log, hardware waits), so a mission is a loop of
``read sensors -> decide -> command -> robot.step(dt)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import SeeknavError
from seeknav.geometry import Pose2
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan, LaserSpec

__all__ = ["Robot", "Bumper", "TappedRobot", "Odometry", "CameraFrame", "RobotKind", "RobotFault", "bumped"]

RobotKind = Literal["differential", "humanoid"]


@dataclass(frozen=True, slots=True)
class Odometry:
    """The robot's own estimate of where it went (``nav_msgs/Odometry``).

    Parameters
    ----------
    stamp
        Time, seconds.
    odom_T_base
        Pose of ``base_link`` in the ``odom`` frame; it drifts from the truth.
    v, w
        Measured forward speed (m/s) and turn rate (rad/s).
    """

    stamp: float
    odom_T_base: Pose2
    v: float = 0.0
    w: float = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class CameraFrame:
    """One grayscale camera image (``sensor_msgs/Image``, ``mono8``) and the camera that took it."""

    stamp: float
    image: NDArray[np.uint8]
    camera: PinholeCamera
    frame_id: str = "camera_optical"

    def __post_init__(self) -> None:
        img = np.asarray(self.image)
        if img.ndim != 2 or img.dtype != np.uint8:
            raise ValueError(f"CameraFrame.image must be (rows, cols) uint8, got {img.dtype} {img.shape}")
        if img.shape != (self.camera.height, self.camera.width):
            raise ValueError(
                f"CameraFrame.image is {img.shape[1]}x{img.shape[0]} but the camera is "
                f"{self.camera.width}x{self.camera.height}"
            )


class RobotFault(SeeknavError):
    """The robot body cannot go on: it fell, or the link to it is lost.

    A hardware backend raises it from any :class:`Robot` call once the fault happened (its
    :meth:`Robot.stop` never raises); a mission that catches it ends, failed, with ``reason``
    and the line of ``kind``.

    Parameters
    ----------
    kind
        ``"fallen"`` or ``"connection_lost"``.
    reason
        What happened, in a few words, with the robot's time.
    """

    def __init__(self, kind: Literal["fallen", "connection_lost"], reason: str) -> None:
        self.kind = kind
        self.reason = reason
        super().__init__(reason)


@runtime_checkable
class Robot(Protocol):
    """A mobile robot with a 2D laser, a camera and odometry."""

    @property
    def kind(self) -> RobotKind:
        """``differential`` (wheeled) or ``humanoid`` (walking)."""
        ...

    @property
    def laser_spec(self) -> LaserSpec:
        """The laser's beams and ranges."""
        ...

    @property
    def base_T_laser(self) -> Pose2:
        """Where the laser sits on the robot."""
        ...

    @property
    def camera(self) -> PinholeCamera | None:
        """The camera (intrinsics and mounting), or ``None`` for a robot without one."""
        ...

    def now(self) -> float:
        """The robot's clock, seconds."""
        ...

    def command_velocity(self, v: float, w: float) -> None:
        """Drive at forward speed ``v`` (m/s) and turn rate ``w`` (rad/s) until told otherwise.

        A humanoid turns the velocity into walk steps.
        """
        ...

    def command_step(self, step: Pose2) -> None:
        """Queue one walk step (humanoid); a wheeled robot drives the displacement instead."""
        ...

    def stop(self) -> None:
        """Stop moving and drop queued steps."""
        ...

    def is_moving(self) -> bool:
        """True while a commanded motion or queued step is still being executed."""
        ...

    def step(self, dt: float) -> None:
        """Let ``dt`` seconds pass."""
        ...

    def latest_scan(self) -> LaserScan | None:
        """The newest laser scan not yet returned, or ``None`` (none new, or the scan was dropped)."""
        ...

    def latest_image(self) -> CameraFrame | None:
        """The newest camera frame not yet returned, or ``None``."""
        ...

    def odometry(self) -> Odometry:
        """The current odometry."""
        ...


@runtime_checkable
class Bumper(Protocol):
    """An optional signal beside :class:`Robot`: the body's contact sensor (the simulator's
    contact, a bumper on a real robot). Where a robot has it, the missions mark the place of a
    contact as an obstacle and replan, so what the laser does not see (glass) is hit once, not
    pushed into."""

    def bumped(self) -> bool:
        """Whether the body touched something since the last call."""
        ...


def bumped(robot: object) -> bool:
    """``robot.bumped()`` where the robot has a bumper (:class:`Bumper`), else False."""
    probe = getattr(robot, "bumped", None)
    return bool(probe()) if callable(probe) else False


class PushedSensors:
    """The sensor half of :class:`Robot` for a robot whose readings arrive by message: the
    receiving side stores the newest scan in ``_scan``, frame in ``_frame`` and odometry in
    ``_odom``; :meth:`latest_scan` and :meth:`latest_image` hand each reading out once."""

    _scan: LaserScan | None = None
    _frame: CameraFrame | None = None
    _odom: Odometry = Odometry(0.0, Pose2())

    def latest_scan(self) -> LaserScan | None:
        scan, self._scan = self._scan, None
        return scan

    def latest_image(self) -> CameraFrame | None:
        frame, self._frame = self._frame, None
        return frame

    def odometry(self) -> Odometry:
        return self._odom


class TappedRobot:
    """A :class:`Robot` that passes every call through and shows what the robot sensed to
    ``on_scan`` and ``on_image`` (for recording a run) before the caller gets it.

    It exposes only the :class:`Robot` interface: wrapping a simulated robot in it is also how
    a test proves that a mission never reaches for ground truth.
    """

    def __init__(self, robot: Robot, *, on_scan=None, on_image=None) -> None:
        self._robot = robot
        self._on_scan = on_scan
        self._on_image = on_image

    @property
    def kind(self) -> RobotKind:
        return self._robot.kind

    @property
    def laser_spec(self) -> LaserSpec:
        return self._robot.laser_spec

    @property
    def base_T_laser(self) -> Pose2:
        return self._robot.base_T_laser

    @property
    def camera(self) -> PinholeCamera | None:
        return self._robot.camera

    def now(self) -> float:
        return self._robot.now()

    def command_velocity(self, v: float, w: float) -> None:
        self._robot.command_velocity(v, w)

    def command_step(self, step: Pose2) -> None:
        self._robot.command_step(step)

    def stop(self) -> None:
        self._robot.stop()

    def is_moving(self) -> bool:
        return self._robot.is_moving()

    def step(self, dt: float) -> None:
        self._robot.step(dt)

    def latest_scan(self) -> LaserScan | None:
        scan = self._robot.latest_scan()
        if scan is not None and self._on_scan is not None:
            self._on_scan(scan)
        return scan

    def latest_image(self) -> CameraFrame | None:
        frame = self._robot.latest_image()
        if frame is not None and self._on_image is not None:
            self._on_image(frame)
        return frame

    def odometry(self) -> Odometry:
        return self._robot.odometry()

    def bumped(self) -> bool:
        """The wrapped robot's bumper (:func:`bumped`: False without one)."""
        return bumped(self._robot)
