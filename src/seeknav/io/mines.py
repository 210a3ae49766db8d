"""The Mines ParisTech URG-04LX log format (``exp2.dat`` of CoreSLAM / BreezySLAM).

One text line per scan, whitespace-separated integers::

    token 0        time stamp, microseconds
    tokens 2, 3    left and right wheel encoder counts, cumulative
    tokens 24..705 682 ranges in millimetres, 0 = no return (URG-04LX, 240 degrees)
    others         unused (a line has 706 or 707 tokens)

The ranges are read with the :data:`~seeknav.sensors.laser.HOKUYO_URG04LX` geometry
(682 beams, 360/1024 degrees apart, counter-clockwise from -119.5 degrees); 0 becomes
``+inf`` (no return, REP 117). The encoder counts become differential-drive odometry with
the robot's wheel parameters (:class:`WheelParameters`; the defaults are the data's source's:
77 mm wheels, half wheel base 165 mm, the laser 145 mm ahead of the wheel axis). The first
scan's odometry is the origin.

Encoder counts: the source converts counts to wheel angle as ``counts * 180 / 2000`` degrees
but then moves the robot by ``r (phi_l + phi_r)`` and turns it by ``r (phi_r - phi_l) / b``
(BreezySLAM's ``WheeledVehicle.computePoseChange``), twice the textbook
``r (phi_l + phi_r) / 2`` and ``r (phi_r - phi_l) / (2 b)``. The two agree with 2000 counts
per *whole* wheel turn, which is what :class:`WheelParameters` uses with the textbook
formulas. The scans say the same: with 2000 counts per half turn, the scan-matched path of
``exp2.dat`` is 1.9 times as long as the odometry's and turns 2.1 times as much.

References
----------
.. [1] B. Steux, O. El Hamzaoui, "tinySLAM: a SLAM algorithm in less than 200 lines
   C-language program", ICARCV 2010 (the CoreSLAM paper; the data's origin).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.laserlog import (
    LaserLog,
    LaserLogRecord,
    LogFormat,
    OnError,
    check_ranges,
    numbered_lines,
    parse_floats,
)
from seeknav.robot import Odometry
from seeknav.sensors.laser import HOKUYO_URG04LX

__all__ = ["MinesLog", "read_mines", "WheelParameters", "MINES_ROBOT", "format_mines_line"]

N_BEAMS = HOKUYO_URG04LX.n_beams
FIRST_RANGE = 24


@dataclass(frozen=True, slots=True)
class WheelParameters:
    """A differential-drive robot's odometry parameters and laser mounting.

    Parameters
    ----------
    wheel_radius
        Metres.
    half_axle
        Half the distance between the wheels, metres.
    rad_per_tick
        Wheel rotation per encoder count, radians (the default: 2000 counts per turn, see the
        module docstring).
    laser_x
        Forward offset of the laser from the wheel axis, metres.
    """

    wheel_radius: float = 0.077
    half_axle: float = 0.165
    rad_per_tick: float = 2.0 * math.pi / 2000.0
    laser_x: float = 0.145

    def __post_init__(self) -> None:
        for name in ("wheel_radius", "half_axle", "rad_per_tick"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise BadInput(f"must be a positive number, got {v!r}", field=f"WheelParameters.{name}")

    def counts_for(self, step: Pose2) -> tuple[float, float]:
        """Left and right encoder increments (counts, not rounded) that drive ``step`` on an arc.

        The inverse of :meth:`increment`: the arc's turn is the step's, its length the chord
        over ``sinc`` of half the turn (a sideways component, which a differential drive
        cannot make, is dropped).
        """
        half = 0.5 * step.theta
        chord = math.copysign(math.hypot(step.x, step.y), step.x if step.x != 0 else 1.0)
        ds = chord if abs(half) < 1e-9 else chord * half / math.sin(half)
        per_count = self.wheel_radius * self.rad_per_tick
        dl = ds - self.half_axle * step.theta
        dr = ds + self.half_axle * step.theta
        return dl / per_count, dr / per_count

    def increment(self, d_left_ticks: float, d_right_ticks: float) -> Pose2:
        """The motion of ``base_link`` (in its own frame) for the given encoder increments.

        Differential drive, integrated along the arc's mid-heading (exact for a constant
        curvature): ``ds = r (dl + dr) / 2``, ``dtheta = r (dr - dl) / (2 b)``.
        """
        dl = self.wheel_radius * self.rad_per_tick * d_left_ticks
        dr = self.wheel_radius * self.rad_per_tick * d_right_ticks
        ds = 0.5 * (dl + dr)
        dtheta = (dr - dl) / (2.0 * self.half_axle)
        half = 0.5 * dtheta
        chord = ds if abs(half) < 1e-9 else ds * math.sin(half) / half
        return Pose2(chord * math.cos(half), chord * math.sin(half), dtheta)


MINES_ROBOT = WheelParameters()
"""The Mines ParisTech robot of ``exp2.dat`` as its source describes it."""


class MinesLog(LaserLog):
    """A Mines URG-04LX ``.dat`` log as :class:`~seeknav.io.laserlog.LaserLogRecord`.

    Parameters
    ----------
    path
        The ``.dat`` file (plain, gzip, bzip2 or xz).
    on_error
        ``"raise"`` or ``"skip"`` malformed lines (see :mod:`seeknav.io.laserlog`).
    robot
        Wheel parameters for the odometry (default :data:`MINES_ROBOT`).
    """

    format: LogFormat = "mines"

    def __init__(self, path: str | os.PathLike[str], *, on_error: OnError = "raise",
                 robot: WheelParameters = MINES_ROBOT) -> None:
        super().__init__(path, on_error=on_error)
        self.robot = robot

    def _records(self) -> Iterator[LaserLogRecord]:
        robot = self.robot
        base_T_laser = Pose2(robot.laser_x, 0.0, 0.0)
        pose = Pose2.identity()
        prev: tuple[float, float, float] | None = None
        source = str(self.path)
        for number, text in numbered_lines(self):
            tokens = text.split()
            if not tokens or tokens[0].startswith("#"):
                continue
            try:
                stamp, left, right, ranges = _parse_line(tokens, self.path, number)
            except BadInput as exc:
                self._bad(exc)
                continue
            v = w = 0.0
            if prev is not None:
                t0, l0, r0 = prev
                step = robot.increment(left - l0, right - r0)
                pose = pose @ step
                dt = stamp - t0
                if dt > 0:
                    v = math.hypot(step.x, step.y) * math.copysign(1.0, step.x) / dt
                    w = step.theta / dt
            prev = (stamp, left, right)
            scan = HOKUYO_URG04LX.scan(np.where(ranges == 0.0, np.inf, ranges / 1000.0), stamp=stamp)
            yield LaserLogRecord(
                stamp=stamp, scan=scan, odometry=Odometry(stamp=stamp, odom_T_base=pose, v=v, w=w),
                logged_pose=None, base_T_laser=base_T_laser, source=source, line=number,
            )


def read_mines(path: str | os.PathLike[str], *, on_error: OnError = "raise",
               robot: WheelParameters = MINES_ROBOT) -> MinesLog:
    """Open a Mines URG-04LX log; see :class:`MinesLog`."""
    return MinesLog(path, on_error=on_error, robot=robot)


def _parse_line(tokens: list[str], source: os.PathLike[str], line: int) -> tuple[float, float, float, np.ndarray]:
    if len(tokens) not in (FIRST_RANGE + N_BEAMS, FIRST_RANGE + N_BEAMS + 1):
        have = len(tokens) - FIRST_RANGE
        raise BadInput(
            f"expected {N_BEAMS} ranges from token {FIRST_RANGE} (a line of {FIRST_RANGE + N_BEAMS} or "
            f"{FIRST_RANGE + N_BEAMS + 1} tokens), got {len(tokens)} tokens ({max(have, 0)} after the header; "
            "a truncated line or another beam count)", source=source, line=line, field="ranges",
        )
    head = parse_floats([tokens[0], tokens[2], tokens[3]], source=source, line=line, field="header")
    if not np.all(np.isfinite(head)):
        raise BadInput("time stamp and encoder counts must be finite", source=source, line=line, field="header")
    ranges = parse_floats(tokens[FIRST_RANGE : FIRST_RANGE + N_BEAMS], source=source, line=line, field="ranges")
    check_ranges(ranges, source=source, line=line)
    return float(head[0]) * 1e-6, float(head[1]), float(head[2]), ranges


def format_mines_line(stamp: float, left_ticks: int, right_ticks: int, ranges_m: np.ndarray) -> str:
    """One log line (no newline): ``ranges_m`` (682 values, metres; ``inf`` = no return) in mm."""
    r = np.asarray(ranges_m, dtype=float)
    if r.shape != (N_BEAMS,):
        raise ValueError(f"a Mines line holds {N_BEAMS} ranges, got shape {r.shape}")
    mm = np.where(np.isfinite(r), np.round(r * 1000.0), 0).astype(np.int64)
    head = [str(int(round(stamp * 1e6))), "0", str(int(left_ticks)), str(int(right_ticks))] + ["0"] * 20
    return " ".join(head + [str(v) for v in mm] + ["0"])
