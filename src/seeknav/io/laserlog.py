"""One entry point for laser logs: :func:`read_laser_log` reads CARMEN, Mines URG and ROS 2 logs.

Every reader yields the same record, :class:`LaserLogRecord`: the scan, the wheel odometry at
the scan (``odom_T_base``), the pose the log itself gives for the scan when it has one (the
SLAM-corrected pose of the CARMEN Radish logs), and where the laser sits on the robot.

Text logs may be plain or compressed with gzip, bzip2 or xz (told by their magic bytes, not
their name); compressed logs are streamed, never decompressed to disk or memory whole. Which
reader is used is decided by the content (a compressed stream is looked into), with the file
name as a tie-breaker:

=====================  =============================================================
format                 recognized by
=====================  =============================================================
``carmen``             a first message line starting with a CARMEN message name
                       (``PARAM``, ``ODOM``, ``FLASER``, ``ROBOTLASER1`` ...);
                       ``.log``, ``.clf`` (each also with ``.gz``, ``.bz2``, ``.xz``)
``mines``              a first line of integers, 706 or 707 of them (the URG-04LX
                       log of the CoreSLAM / BreezySLAM ``exp2.dat``); ``.dat``
``ros2``               a folder with ``metadata.yaml`` (or a ``.db3`` / ``.mcap`` file
                       inside one)
=====================  =============================================================

Malformed input
---------------
A malformed line (a wrong number of fields, a field that is not a number, a beam count that
does not match the header, a NaN or negative range) raises :class:`~seeknav.errors.BadInput`
naming the file, the 1-based line and the field. With ``on_error="skip"`` such lines are left
out instead; every one is kept in :attr:`LaserLog.skipped` (as its ``BadInput``) and counted
in :attr:`LaserLog.skipped_count`, so a caller can report them. A file that ends in the middle
of a gzip stream, or cannot be read at all, always ends the log: ``"raise"`` raises, ``"skip"``
records the error in ``skipped`` and stops.

Ranges follow REP 117: ``+inf`` and readings at or above ``range_max`` are *no return*, 0 is
an invalid reading; both stay in the scan as they are (:class:`~seeknav.sensors.laser.LaserScan`
masks them). The Mines format writes 0 for "no return"; its reader maps 0 to ``+inf``.

Examples
--------
>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "tiny.log"
>>> ranges = " ".join(["2.0"] * 179 + ["inf"])
>>> _ = path.write_text(f"FLASER 180 {ranges} 0 0 0 0 0 0 12.5 host 12.5\\n")
>>> log = read_laser_log(path)
>>> [(r.stamp, len(r.scan), int(r.scan.valid_mask().sum())) for r in log]
[(12.5, 180, 179)]
>>> log.format
'carmen'
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, ContextManager, Literal

import numpy as np

from seeknav.errors import BadInput
from seeknav.io import text as text_io
from seeknav.geometry import Pose2
from seeknav.robot import Odometry
from seeknav.sensors.laser import LaserScan

__all__ = [
    "LaserLogRecord",
    "LaserLog",
    "OnError",
    "LogFormat",
    "read_laser_log",
    "read_laser_records",
    "detect_log_format",
]

OnError = Literal["raise", "skip"]
LogFormat = Literal["carmen", "mines", "ros2"]

_CARMEN_NAMES = frozenset(
    {
        "PARAM", "SYNC", "ODOM", "FLASER", "RLASER", "LASER3", "LASER4", "RAWLASER1", "RAWLASER2",
        "RAWLASER3", "RAWLASER4", "ROBOTLASER0", "ROBOTLASER1", "ROBOTLASER2", "TRUEPOS", "NEFF",
        "GPSNMEA", "GPSGGA", "GPSRMC", "SONAR", "BUMPER", "SCANMARK", "POSITIONLASER", "IMU",
        "VECTORMOVE", "ROBOTVELOCITY", "FOLLOWTRAJECTORY", "BASEVELOCITY", "ARM", "PANTILT",
    }
)


@dataclass(frozen=True, slots=True, eq=False)
class LaserLogRecord:
    """One laser scan of a log with what the log says about the robot at that time.

    Parameters
    ----------
    stamp
        Time of the scan, seconds (the log's clock: relative or Unix time).
    scan
        The scan in the ``laser`` frame, every reading as logged.
    odometry
        Wheel odometry at the scan: ``odom_T_base`` (metres, radians) in the ``odom`` frame,
        or ``None`` when the log has none.
    logged_pose
        The pose of ``base_link`` that the log gives for this scan (``map_T_base``), or
        ``None``. For the Radish *corrected* CARMEN logs this is the SLAM-corrected pose,
        a reference trajectory.
    base_T_laser
        Where the laser sits on the robot.
    source
        The file the record came from.
    line
        1-based line of the record in ``source`` (``None`` for a ROS 2 bag).
    """

    stamp: float
    scan: LaserScan
    odometry: Odometry | None
    logged_pose: Pose2 | None
    base_T_laser: Pose2
    source: str
    line: int | None = None

    def base_points(self) -> np.ndarray:
        """The scan's valid readings as ``(N, 2)`` points in ``base_link``."""
        return self.base_T_laser.transform_points(self.scan.points())


def check_on_error(on_error: str) -> OnError:
    """Validate an ``on_error`` option."""
    if on_error not in ("raise", "skip"):
        raise BadInput(f"on_error must be 'raise' or 'skip', got {on_error!r}", field="on_error")
    return on_error  # type: ignore[return-value]


class LaserLog:
    """A laser log to iterate over: each iteration reads the file again, in log order.

    Use :func:`read_laser_log` (or the format's own ``read_*`` function) to get one.

    Attributes
    ----------
    path
        The log file or folder.
    format
        ``"carmen"``, ``"mines"`` or ``"ros2"``.
    on_error
        ``"raise"`` (stop at the first malformed line) or ``"skip"`` (leave it out).
    skipped
        The :class:`BadInput` of every line left out during the latest iteration.
    """

    format: LogFormat

    def __init__(self, path: str | os.PathLike[str], *, on_error: OnError = "raise") -> None:
        self.path = Path(path)
        self.on_error = check_on_error(on_error)
        self.skipped: list[BadInput] = []
        if not self.path.exists() and not self.path.is_symlink():
            raise BadInput("no such file or folder", source=self.path)

    @property
    def skipped_count(self) -> int:
        """How many lines the latest iteration left out."""
        return len(self.skipped)

    def __iter__(self) -> Iterator[LaserLogRecord]:
        self.skipped = []
        return self._records()

    def _records(self) -> Iterator[LaserLogRecord]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _bad(self, error: BadInput) -> None:
        """Raise ``error`` or keep it in :attr:`skipped`, as ``on_error`` says."""
        if self.on_error == "raise":
            raise error
        self.skipped.append(error)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r}, on_error={self.on_error!r})"


# --------------------------------------------------------------------------- text helpers
def open_text(path: str | os.PathLike[str]) -> ContextManager[IO[str]]:
    """Open a plain, gzip, bzip2 or xz text file (by its magic bytes, on the one opened
    stream) for reading, decompressed as it is read and bounded; see :mod:`seeknav.io.text`."""
    return text_io.open_text(path)


def numbered_lines(log: LaserLog) -> Iterator[tuple[int, str]]:
    """``(line_number, text)`` for every line of ``log.path``; a broken stream ends the log.

    Lines are bounded (:data:`~seeknav.limits.MAX_LINE_CHARS`), and so is the decompressed size.
    A line too long, a truncated compressed stream or undecodable bytes raise :class:`BadInput`
    (``on_error="raise"``) or are recorded in ``log.skipped`` and end the iteration (``"skip"``).
    """
    try:
        with text_io.open_text(log.path) as fh:
            yield from text_io.numbered_lines(fh, source=log.path)
    except BadInput as exc:
        log._bad(exc)


def parse_floats(tokens: Iterable[str], *, source: Path, line: int, field: str) -> np.ndarray:
    """Tokens as a float64 array; a token that is not a number raises :class:`BadInput`."""
    toks = list(tokens)
    try:
        return np.array([float(t) for t in toks], dtype=np.float64)
    except ValueError:
        for i, t in enumerate(toks):
            try:
                float(t)
            except ValueError:
                raise BadInput(f"{t[:20]!r} is not a number", source=source, line=line,
                               field=f"{field}[{i}]") from None
        raise  # pragma: no cover - unreachable


def check_ranges(ranges: np.ndarray, *, source: Path, line: int, field: str = "ranges") -> None:
    """Reject NaN and negative readings in a text log (they are corruption, not a measurement)."""
    bad = np.flatnonzero(np.isnan(ranges) | (ranges < 0))
    if bad.size:
        i = int(bad[0])
        what = "NaN" if np.isnan(ranges[i]) else f"negative ({ranges[i]:g} m)"
        more = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
        raise BadInput(f"range is {what}{more}", source=source, line=line, field=f"{field}[{i}]")


# --------------------------------------------------------------------------- format detection
def _first_message_line(path: Path) -> str | None:
    """The first line that is neither blank nor a comment, among the first 200, of the one
    opened (and decompressed) stream; ``None`` when there is none or the text is unreadable.

    Raises
    ------
    BadInput
        The file cannot be opened (missing, not a regular file, ...).
    """
    with text_io.open_text(path) as fh:
        try:
            for number, text in text_io.numbered_lines(fh, source=path):
                stripped = text.strip()
                if stripped and not stripped.startswith("#"):
                    return stripped
                if number >= 200:
                    break
        except BadInput:
            return None
    return None


def detect_log_format(path: str | os.PathLike[str]) -> LogFormat:
    """Which laser log format ``path`` holds: ``"carmen"``, ``"mines"`` or ``"ros2"``.

    Raises
    ------
    BadInput
        The path does not exist, or its content is none of the three formats.
    """
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise BadInput("no such file or folder", source=p)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return "ros2"
        raise BadInput("a folder that is not a ROS 2 bag (no metadata.yaml)", source=p)
    if p.suffix in (".db3", ".mcap") or p.name == "metadata.yaml":
        if (p.parent / "metadata.yaml").is_file():
            return "ros2"
    first = _first_message_line(p)
    if first is not None:
        tokens = first.split()
        if tokens[0] in _CARMEN_NAMES:
            return "carmen"
        if len(tokens) >= 24 and all(t.lstrip("-").isdigit() for t in tokens[:24]):
            return "mines"
    name = p.name.lower()
    for compressed in (".gz", ".bz2", ".xz"):
        name = name.removesuffix(compressed)
    if name.endswith((".log", ".clf", ".carmen")):
        return "carmen"
    if name.endswith(".dat"):
        return "mines"
    raise BadInput(
        "not a laser log seeknav reads (CARMEN text log, Mines URG .dat log, or ROS 2 bag)", source=p
    )


def read_laser_log(
    path: str | os.PathLike[str],
    *,
    on_error: OnError = "raise",
    format: LogFormat | None = None,
) -> LaserLog:
    """Open a laser log of any supported format; iterate over it for :class:`LaserLogRecord`.

    Parameters
    ----------
    path
        A CARMEN log (plain or gzip), a Mines URG ``.dat`` log, or a ROS 2 bag folder.
    on_error
        ``"raise"`` (default): a malformed line raises :class:`BadInput` naming file and line.
        ``"skip"``: malformed lines are left out and kept in ``log.skipped``.
    format
        Force a format instead of detecting it.

    Returns
    -------
    LaserLog
        Iterable, in log order; iterating again reads the file again.

    Raises
    ------
    BadInput
        The path is missing or is no supported log (at the call); a malformed line (while
        iterating, with ``on_error="raise"``).
    """
    check_on_error(on_error)
    fmt = detect_log_format(path) if format is None else format
    if fmt == "carmen":
        from seeknav.io.carmen import CarmenLog

        return CarmenLog(path, on_error=on_error)
    if fmt == "mines":
        from seeknav.io.mines import MinesLog

        return MinesLog(path, on_error=on_error)
    if fmt == "ros2":
        return Ros2LaserLog(path, on_error=on_error)
    raise BadInput(f"unknown log format {fmt!r} (expected carmen, mines or ros2)", field="format")


# --------------------------------------------------------------------------- ROS 2 bags
class Ros2LaserLog(LaserLog):
    """The ``sensor_msgs/LaserScan`` messages of a ROS 2 bag with the odometry at each scan.

    Each scan gets the newest ``nav_msgs/Odometry`` at or before its bag time (``None`` before
    the first), and ``base_T_laser`` from a static ``base_link -> <scan frame>`` transform of
    ``/tf_static`` when the bag has one (identity otherwise). Bags have no logged pose.
    A message that cannot be decoded raises :class:`BadInput` naming the bag and the topic;
    with ``on_error="skip"`` it is recorded in :attr:`skipped` and the bag ends there.
    """

    format: LogFormat = "ros2"

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        on_error: OnError = "raise",
        scan_topic: str | None = None,
        odom_topic: str | None = None,
    ) -> None:
        super().__init__(path, on_error=on_error)
        from seeknav.io.ros2bag import Ros2BagReader

        self._reader = Ros2BagReader(self.path)
        self.scan_topic = scan_topic
        self.odom_topic = odom_topic

    def _records(self) -> Iterator[LaserLogRecord]:
        from seeknav.io.ros2bag import StampedTransform

        statics: dict[tuple[str, str], Pose2] = {}
        odom: Odometry | None = None
        try:
            for rec in self._reader.messages(scan_topic=self.scan_topic, odom_topic=self.odom_topic, tf=True):
                value = rec.value
                if isinstance(value, StampedTransform):
                    if value.static:
                        statics[(value.parent, value.child)] = value.parent_T_child
                elif isinstance(value, Odometry):
                    odom = value
                elif isinstance(value, LaserScan):
                    base_T_laser = statics.get(("base_link", value.frame_id), Pose2.identity())
                    yield LaserLogRecord(
                        stamp=value.stamp, scan=value, odometry=odom, logged_pose=None,
                        base_T_laser=base_T_laser, source=str(self.path), line=None,
                    )
        except BadInput as exc:
            self._bad(exc)


def read_laser_records(
    path: str | os.PathLike[str], *, on_error: OnError = "raise", max_scans: int | None = None
) -> tuple[LaserLog, list[LaserLogRecord]]:
    """Read a laser log (any format :func:`read_laser_log` reads) into a list of records,
    the first ``max_scans`` of them at most; returns the log (for its skipped lines) too."""
    log = read_laser_log(path, on_error=on_error)
    records: list[LaserLogRecord] = []
    for rec in log:
        records.append(rec)
        if max_scans is not None and len(records) >= max_scans:
            break
    return log, records
