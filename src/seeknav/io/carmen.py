"""CARMEN text logs (plain, gzip, bzip2 or xz): ``FLASER``, ``ROBOTLASER1`` and ``ODOM`` messages.

The messages read, field by field (CARMEN's old and new laser formats)::

    FLASER n r_1 ... r_n  x y theta  odom_x odom_y odom_theta  ipc_timestamp hostname logger_timestamp
    ROBOTLASER1 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
                n r_1 ... r_n  m e_1 ... e_m  laser_x laser_y laser_theta  robot_x robot_y robot_theta
                tv rv forward_safety_dist side_safety_dist turn_axis  ipc_timestamp hostname logger_timestamp
    ODOM x y theta tv rv accel  ipc_timestamp hostname logger_timestamp
    PARAM name value [ipc_timestamp hostname logger_timestamp]

Other messages (``NEFF``, ``SYNC``, ``RLASER``, ``TRUEPOS``, ``RAWLASER*`` ...) and ``#``
comment lines are skipped.

Geometry: a ``FLASER`` scan of n readings is a 180-degree SICK LMS from -90 degrees
(:func:`~seeknav.sensors.laser.sick_lms_for_beams`: n = 180, 181, 360 or 361); a
``ROBOTLASER1`` scan carries its own start angle and resolution. ``range_max`` is the
``robot_front_laser_max`` parameter when the log sets it, the SICK's 80 m otherwise (or the
``max_range`` option); readings at or above it are *no return* (REP 117).

Poses: ``x y theta`` of ``FLASER`` and ``laser_*`` of ``ROBOTLASER1`` are the laser's pose in
the log's world frame, turned into ``logged_pose`` (``map_T_base``) with the
``robot_frontlaser_offset`` parameter (a forward offset of the laser, metres, 0 when unset).

Odometry: when the log has ``ODOM`` messages, each record's ``odometry`` is the integral of
the increments between consecutive ``ODOM`` poses up to the scan. The Radish *corrected*
logs re-anchor their ``ODOM`` stream on the corrected pose after every scan (an ``ODOM``
line that repeats the preceding scan's pose exactly); such a line contributes no increment,
so the integrated odometry is the wheel odometry with its real drift. Without ``ODOM``
lines, the odometry fields of the laser message are used.

References
----------
.. [1] M. Montemerlo, N. Roy, S. Thrun, "Perspectives on standardization in mobile robot
   programming: the Carnegie Mellon Navigation (CARMEN) toolkit", IROS 2003.
.. [2] A. Howard, N. Roy, "The Robotics Data Set Repository (Radish)", 2003.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator

import numpy as np

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.limits import check_scan_shape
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
from seeknav.sensors.laser import LaserScan, sick_lms_for_beams

__all__ = ["CarmenLog", "read_carmen", "format_flaser", "format_odom", "format_robotlaser1"]

_SICK_DEFAULT_MAX = 80.0


class CarmenLog(LaserLog):
    """A CARMEN log as :class:`~seeknav.io.laserlog.LaserLogRecord` (one per laser message).

    Parameters
    ----------
    path
        The ``.log`` / ``.log.gz`` / ``.clf`` file.
    on_error
        ``"raise"`` or ``"skip"`` malformed lines (see :mod:`seeknav.io.laserlog`).
    max_range
        Readings at or above this (metres) are no return; ``None``: the log's
        ``robot_front_laser_max`` parameter, else 80 m.
    """

    format: LogFormat = "carmen"

    def __init__(
        self, path: str | os.PathLike[str], *, on_error: OnError = "raise", max_range: float | None = None
    ) -> None:
        super().__init__(path, on_error=on_error)
        if max_range is not None and not (math.isfinite(max_range) and max_range > 0):
            raise BadInput(f"must be a positive number of metres, got {max_range!r}", field="max_range")
        self.max_range = max_range

    def _records(self) -> Iterator[LaserLogRecord]:
        params: dict[str, str] = {}
        odom_acc: Pose2 | None = None  # integrated ODOM increments
        odom_last_raw: Pose2 | None = None
        odom_v = odom_w = 0.0
        last_laser_pose: Pose2 | None = None  # laser pose of the previous laser line
        source = str(self.path)
        for number, text in numbered_lines(self):
            tokens = text.split()
            if not tokens or tokens[0].startswith("#"):
                continue
            kind = tokens[0]
            try:
                if kind == "PARAM":
                    if len(tokens) >= 3:
                        params[tokens[1]] = tokens[2]
                    continue
                if kind == "ODOM":
                    raw, odom_v, odom_w = _parse_odom(tokens, source=self.path, line=number)
                    if last_laser_pose is not None and raw == last_laser_pose:
                        odom_last_raw = raw  # a re-anchor on the corrected pose: no motion
                    elif odom_acc is None or odom_last_raw is None:
                        odom_acc, odom_last_raw = raw, raw
                    else:
                        odom_acc = odom_acc @ odom_last_raw.between(raw)
                        odom_last_raw = raw
                    last_laser_pose = None
                    continue
                if kind not in ("FLASER", "ROBOTLASER1"):
                    continue
                offset = _float_param(params, "robot_frontlaser_offset", 0.0, source=self.path, line=number)
                base_T_laser = Pose2(offset, 0.0, 0.0)
                range_max = self.max_range
                if range_max is None:
                    range_max = _float_param(params, "robot_front_laser_max", _SICK_DEFAULT_MAX,
                                             source=self.path, line=number)
                if kind == "FLASER":
                    scan, laser_pose, msg_odom, stamp = _parse_flaser(tokens, range_max, self.path, number)
                else:
                    scan, laser_pose, msg_odom, stamp = _parse_robotlaser1(tokens, self.path, number)
            except BadInput as exc:
                self._bad(exc)
                continue
            last_laser_pose = laser_pose
            odom_pose = odom_acc if odom_acc is not None else msg_odom
            yield LaserLogRecord(
                stamp=stamp,
                scan=scan,
                odometry=Odometry(stamp=stamp, odom_T_base=odom_pose, v=odom_v, w=odom_w),
                logged_pose=laser_pose @ base_T_laser.inverse(),
                base_T_laser=base_T_laser,
                source=source,
                line=number,
            )


def read_carmen(
    path: str | os.PathLike[str], *, on_error: OnError = "raise", max_range: float | None = None
) -> CarmenLog:
    """Open a CARMEN log; see :class:`CarmenLog`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "two.log"
    >>> good, bad = " ".join(["1.5"] * 180), " ".join(["1.5", "nope"] + ["1.5"] * 178)
    >>> _ = path.write_text("ODOM 0 0 0 0 0 0 1.0 h 1.0\\n"
    ...                     f"FLASER 180 {good} 0 0 0 0 0 0 1.0 h 1.0\\n"
    ...                     f"FLASER 180 {bad} 0 0 0 0 0 0 2.0 h 2.0\\n")
    >>> log = read_carmen(path, on_error="skip")
    >>> len(list(log)), log.skipped_count
    (1, 1)
    >>> print(log.skipped[0].one_line().split("/")[-1])
    two.log:3: ranges[1]: 'nope' is not a number
    """
    return CarmenLog(path, on_error=on_error, max_range=max_range)


# --------------------------------------------------------------------------- parsing
def _float_param(params: dict[str, str], name: str, default: float, *, source: os.PathLike[str], line: int) -> float:
    value = params.get(name)
    if value is None:
        return default
    try:
        out = float(value)
    except ValueError:
        raise BadInput(f"PARAM {name} is {value!r}, not a number", source=source, line=line, field=name) from None
    if not math.isfinite(out):
        raise BadInput(f"PARAM {name} is not finite", source=source, line=line, field=name)
    return out


def _pose(values: np.ndarray, *, source: os.PathLike[str], line: int, field: str) -> Pose2:
    if not np.all(np.isfinite(values)):
        raise BadInput("pose is not finite", source=source, line=line, field=field)
    return Pose2(values[0], values[1], values[2])


def _parse_odom(tokens: list[str], *, source: os.PathLike[str], line: int) -> tuple[Pose2, float, float]:
    if len(tokens) < 7:
        raise BadInput(f"ODOM needs 9 fields (x y theta tv rv accel timestamp host logger_timestamp), "
                       f"got {len(tokens) - 1}", source=source, line=line, field="ODOM")
    values = parse_floats(tokens[1:7], source=source, line=line, field="ODOM")
    pose = _pose(values[:3], source=source, line=line, field="ODOM.pose")
    return pose, float(values[3]), float(values[4])


def _stamp(tokens: list[str], *, source: os.PathLike[str], line: int) -> float:
    try:
        stamp = float(tokens[0])
    except ValueError:
        raise BadInput(f"timestamp {tokens[0][:20]!r} is not a number", source=source, line=line,
                       field="ipc_timestamp") from None
    if not math.isfinite(stamp):
        raise BadInput("timestamp is not finite", source=source, line=line, field="ipc_timestamp")
    return stamp


def _parse_flaser(
    tokens: list[str], range_max: float, source: os.PathLike[str], line: int
) -> tuple[LaserScan, Pose2, Pose2, float]:
    if len(tokens) < 2:
        raise BadInput("FLASER without a beam count", source=source, line=line, field="num_readings")
    try:
        n = int(tokens[1])
    except ValueError:
        raise BadInput(f"beam count {tokens[1][:20]!r} is not an integer", source=source, line=line,
                       field="num_readings") from None
    try:
        spec = sick_lms_for_beams(n)
    except ValueError as exc:
        raise BadInput(str(exc), source=source, line=line, field="num_readings") from None
    if not range_max > spec.range_min:
        raise BadInput(f"the maximum range {range_max:g} m is not above the laser's minimum {spec.range_min:g} m",
                       source=source, line=line, field="robot_front_laser_max")
    check_scan_shape(n, range_max, source=source, line=line, field="FLASER")
    expected = 2 + n + 6 + 3
    if len(tokens) != expected:
        raise BadInput(
            f"FLASER says {n} ranges, so {expected} fields, but the line has {len(tokens)} "
            f"({len(tokens) - 11} values where {n} ranges belong, or a truncated line)",
            source=source, line=line, field="num_readings",
        )
    ranges = parse_floats(tokens[2 : 2 + n], source=source, line=line, field="ranges")
    check_ranges(ranges, source=source, line=line)
    poses = parse_floats(tokens[2 + n : 8 + n], source=source, line=line, field="pose")
    stamp = _stamp(tokens[8 + n :], source=source, line=line)
    scan = LaserScan(
        ranges=ranges, angle_min=spec.angle_min, angle_increment=spec.angle_increment,
        range_min=spec.range_min, range_max=range_max, stamp=stamp,
    )
    laser_pose = _pose(poses[:3], source=source, line=line, field="x")
    odom = _pose(poses[3:], source=source, line=line, field="odom_x")
    return scan, laser_pose, odom, stamp


def _parse_robotlaser1(tokens: list[str], source: os.PathLike[str], line: int) -> tuple[LaserScan, Pose2, Pose2, float]:
    if len(tokens) < 9:
        raise BadInput(f"ROBOTLASER1 is truncated ({len(tokens)} fields)", source=source, line=line,
                       field="ROBOTLASER1")
    head = parse_floats(tokens[2:7], source=source, line=line, field="header")
    start_angle, fov, resolution, max_range, _accuracy = head
    try:
        n = int(tokens[8])
    except ValueError:
        raise BadInput(f"beam count {tokens[8][:20]!r} is not an integer", source=source, line=line,
                       field="num_readings") from None
    check_scan_shape(n, max_range, source=source, line=line, field="ROBOTLASER1")
    if len(tokens) < 10 + n:
        raise BadInput(f"ROBOTLASER1 says {n} ranges but the line has only {max(len(tokens) - 10, 0)} "
                       "values after the header", source=source, line=line, field="num_readings")
    try:
        m = int(tokens[9 + n])
    except ValueError:
        raise BadInput(f"remission count {tokens[9 + n][:20]!r} is not an integer", source=source, line=line,
                       field="num_remissions") from None
    expected = 10 + n + m + 11 + 3
    if m < 0 or len(tokens) != expected:
        raise BadInput(f"ROBOTLASER1 with {n} ranges and {m} remissions has {expected} fields, "
                       f"but the line has {len(tokens)}", source=source, line=line, field="num_readings")
    if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(start_angle)):
        raise BadInput("angular_resolution must be > 0 and start_angle finite", source=source, line=line,
                       field="angular_resolution")
    if abs((n - 1) * resolution - fov) > 1.5 * resolution and abs(n * resolution - fov) > 1.5 * resolution:
        raise BadInput(f"{n} beams {resolution:g} rad apart do not span the field of view {fov:g} rad",
                       source=source, line=line, field="num_readings")
    ranges = parse_floats(tokens[9 : 9 + n], source=source, line=line, field="ranges")
    check_ranges(ranges, source=source, line=line)
    k = 10 + n + m
    poses = parse_floats(tokens[k : k + 6], source=source, line=line, field="pose")
    stamp = _stamp(tokens[k + 11 :], source=source, line=line)
    scan = LaserScan(ranges=ranges, angle_min=start_angle, angle_increment=resolution, range_min=0.0,
                     range_max=max_range, stamp=stamp)
    laser_pose = _pose(poses[:3], source=source, line=line, field="laser_pose")
    robot_pose = _pose(poses[3:], source=source, line=line, field="robot_pose")
    return scan, laser_pose, robot_pose, stamp


# --------------------------------------------------------------------------- writing
def format_flaser(scan: LaserScan, laser_pose: Pose2, odom_pose: Pose2, *, host: str = "seeknav") -> str:
    """One ``FLASER`` line (no newline) of a 180-degree SICK scan; ranges written with ``%.3f``.

    Raises
    ------
    ValueError
        The scan has a beam count no ``FLASER`` line can carry.
    """
    sick_lms_for_beams(len(scan))
    ranges = " ".join("inf" if math.isinf(r) else f"{r:.3f}" for r in scan.ranges)
    p, o = laser_pose, odom_pose
    return (f"FLASER {len(scan)} {ranges} {p.x:.6f} {p.y:.6f} {p.theta:.6f} "
            f"{o.x:.6f} {o.y:.6f} {o.theta:.6f} {scan.stamp:.6f} {host} {scan.stamp:.6f}")


def format_odom(odometry: Odometry, *, host: str = "seeknav") -> str:
    """One ``ODOM`` line (no newline)."""
    p = odometry.odom_T_base
    return (f"ODOM {p.x:.6f} {p.y:.6f} {p.theta:.6f} {odometry.v:.6f} {odometry.w:.6f} 0 "
            f"{odometry.stamp:.6f} {host} {odometry.stamp:.6f}")


def format_robotlaser1(scan: LaserScan, laser_pose: Pose2, robot_pose: Pose2, *, v: float = 0.0, w: float = 0.0,
                       host: str = "seeknav") -> str:
    """One CARMEN ``ROBOTLASER1`` line (no newline): any scanner geometry, no remissions."""
    n = len(scan)
    ranges = " ".join("inf" if math.isinf(r) else f"{r:.3f}" for r in scan.ranges)
    fov = (n - 1) * scan.angle_increment
    lp, rp = laser_pose, robot_pose
    return (f"ROBOTLASER1 0 {scan.angle_min!r} {fov!r} {scan.angle_increment!r} {scan.range_max!r} 0.01 0 "
            f"{n} {ranges} 0 {lp.x:.6f} {lp.y:.6f} {lp.theta:.6f} {rp.x:.6f} {rp.y:.6f} {rp.theta:.6f} "
            f"{v:.6f} {w:.6f} 0 0 0 {scan.stamp:.6f} {host} {scan.stamp:.6f}")
