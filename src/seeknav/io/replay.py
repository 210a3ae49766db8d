"""Log replay: a recorded log as a :class:`~seeknav.robot.Robot` backend.

:class:`LogReplayRobot` plays a CARMEN log, a Mines URG-04LX ``.dat`` log or a ROS 2 bag
(laser scans, odometry and, for a bag, camera images) through the
:class:`~seeknav.robot.Robot` protocol, so that SLAM and a mission's perception run on
recorded data exactly as they run on the simulator::

    robot = LogReplayRobot("exp2.dat")
    while not robot.finished:
        robot.step(0.1)
        scan = robot.latest_scan()
        ...

Why here, in :mod:`seeknav.io`: a replay is the log readers of this package
(:func:`~seeknav.io.laserlog.read_laser_log`, :class:`~seeknav.io.ros2bag.Ros2BagReader`) with
a clock. It sits at the edge with them, depends only on them and on :mod:`seeknav.robot`, and
nothing but the CLI and the missions' callers construct it (a mission sees a ``Robot``).

The log clock
-------------
The clock starts at the stamp of the log's first scan, odometry or image (the log's own time
base: relative or Unix seconds), and moves only in :meth:`LogReplayRobot.step`. A record is
*released* once the clock has reached its stamp; records are released in log order (a record
whose stamp is earlier than its predecessor's is released right after it, so nothing is ever
reordered). The first record is released at construction, as the simulator fires its first
scan at time 0.

What a caller gets
------------------
:meth:`~LogReplayRobot.latest_scan` and :meth:`~LogReplayRobot.latest_image` follow a ROS 2
subscription with a ``KEEP_LAST`` history of ``queue_size``: with the default ``queue_size=1``
they return the newest record released since the last call (the protocol's and the
simulator's behaviour; older ones are *dropped* and counted in :attr:`~LogReplayRobot.stats`),
so a loop that steps more slowly than the log's scan rate sees fewer scans, as a slow
subscriber would. With ``queue_size=k`` they return the released records oldest first,
keeping the newest ``k``; with ``queue_size=None`` nothing is dropped and a loop that runs
until :attr:`~LogReplayRobot.finished` and then drains the queue sees every record once.
:meth:`~LogReplayRobot.odometry` is the newest odometry released (identity before the first).

Commands
--------
A replay cannot be steered. :meth:`~LogReplayRobot.command_velocity`,
:meth:`~LogReplayRobot.command_step` and :meth:`~LogReplayRobot.stop` are validated and
recorded in :attr:`~LogReplayRobot.commands` (with the log time they were given at) and have no
other effect; :meth:`~LogReplayRobot.is_moving` reports what the log measured (the newest
odometry's speed or turn rate above a threshold).

Examples
--------
>>> import tempfile, pathlib
>>> from seeknav.io.mines import format_mines_line
>>> path = pathlib.Path(tempfile.mkdtemp()) / "two.dat"
>>> lines = [format_mines_line(t, 0, 0, [1.0] * 682) for t in (10.0, 10.25)]
>>> _ = path.write_text("\\n".join(lines) + "\\n")
>>> robot = LogReplayRobot(path)
>>> robot.now(), robot.latest_scan().stamp, robot.latest_scan()
(10.0, 10.0, None)
>>> robot.step(0.2); robot.latest_scan()
>>> robot.step(0.1); robot.latest_scan().stamp, robot.finished
(10.25, True)
"""

from __future__ import annotations

import math
import os
import statistics
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.laserlog import LogFormat, OnError, check_on_error, detect_log_format, read_laser_log
from seeknav.robot import CameraFrame, Odometry, RobotKind
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan, LaserSpec

__all__ = ["LogReplayRobot", "ReplayCommand"]

_EPS = 1e-9  # seconds: a record this close after the clock counts as reached (float steps)
_DEFAULT_RATE_HZ = 10.0


@dataclass(frozen=True, slots=True)
class ReplayCommand:
    """A command given to a replay (recorded, never executed).

    Parameters
    ----------
    stamp
        Log time at which it was given, seconds.
    kind
        ``"velocity"``, ``"step"`` or ``"stop"``.
    v, w
        Commanded forward speed (m/s) and turn rate (rad/s) of a ``"velocity"`` command (0 otherwise).
    step
        The walk step of a ``"step"`` command (``None`` otherwise).
    """

    stamp: float
    kind: Literal["velocity", "step", "stop"]
    v: float = 0.0
    w: float = 0.0
    step: Pose2 | None = None


class _Event(NamedTuple):
    stamp: float
    kind: Literal["scan", "odom", "image", "tf_static"]
    value: Any


class LogReplayRobot:
    """A recorded log played through the :class:`~seeknav.robot.Robot` protocol.

    Parameters
    ----------
    path
        A CARMEN log (``.log``, ``.log.gz``, ``.clf``), a Mines URG-04LX ``.dat`` log or a ROS 2
        bag folder (``sqlite3`` or ``mcap``).
    camera
        The camera that took the bag's images. ``None``: the camera each image comes with
        (its ``CameraInfo``, see :meth:`~seeknav.io.ros2bag.Ros2BagReader.messages`). Given,
        every image must have its size.
    on_error
        ``"raise"``: a malformed record raises :class:`~seeknav.errors.BadInput` from
        :meth:`step` when the replay reads it (right after releasing the record before it,
        which stays available). ``"skip"``: it is left out and kept in :attr:`skipped`
        (a bag that cannot be decoded further ends there).
    format
        ``"carmen"``, ``"mines"`` or ``"ros2"``; detected from the content when ``None``.
    kind
        The robot that recorded the log: ``"differential"`` (default) or ``"humanoid"``.
    queue_size
        History depth of :meth:`latest_scan` and :meth:`latest_image` (see the module
        docstring): 1 (default) keeps the newest record only; ``None`` keeps every record.
    scan_topic, odom_topic, image_topic
        For a bag, the topic of each kind to replay. ``None``: the bag's only topic of that
        type (a bag with several must name one).
    moving_speed, moving_turn_rate
        :meth:`is_moving` is true while the newest odometry reports a speed (m/s) or a turn
        rate (rad/s) above these.

    Attributes
    ----------
    path, format
        The log and its format.
    commands
        Every :class:`ReplayCommand` given so far, in order.
    skipped
        The :class:`~seeknav.errors.BadInput` of every record left out (``on_error="skip"``).

    Raises
    ------
    BadInput
        The path is no log seeknav reads, holds no laser scan, or (a bag) several topics of a
        kind with none named; a bad option.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        camera: PinholeCamera | None = None,
        on_error: OnError = "raise",
        format: LogFormat | None = None,
        kind: RobotKind = "differential",
        queue_size: int | None = 1,
        scan_topic: str | None = None,
        odom_topic: str | None = None,
        image_topic: str | None = None,
        moving_speed: float = 0.01,
        moving_turn_rate: float = 0.01,
    ) -> None:
        self.path = Path(path)
        self.on_error = check_on_error(on_error)
        if kind not in ("differential", "humanoid"):
            raise BadInput(f"kind must be 'differential' or 'humanoid', got {kind!r}", field="kind")
        if queue_size is not None and (isinstance(queue_size, bool) or int(queue_size) != queue_size
                                       or queue_size < 1):
            raise BadInput(f"queue_size must be an integer >= 1 or None, got {queue_size!r}", field="queue_size")
        for name, value in (("moving_speed", moving_speed), ("moving_turn_rate", moving_turn_rate)):
            if not (math.isfinite(value) and value >= 0):
                raise BadInput(f"must be a finite number >= 0, got {value!r}", field=name)
        if camera is not None and not isinstance(camera, PinholeCamera):
            raise TypeError(f"camera must be a PinholeCamera, got {type(camera).__name__}")
        self.format: LogFormat = detect_log_format(self.path) if format is None else format
        self._kind: RobotKind = kind
        self._given_camera = camera
        self._moving = (float(moving_speed), float(moving_turn_rate))
        self._topics = {"scan_topic": scan_topic, "odom_topic": odom_topic, "image_topic": image_topic}
        self.commands: list[ReplayCommand] = []
        self.skipped: list[BadInput] = []
        self._text_log: Any = None
        self._scans: deque[LaserScan] = deque(maxlen=queue_size)
        self._images: deque[CameraFrame] = deque(maxlen=queue_size)
        self._odom: Odometry | None = None
        self._statics: dict[tuple[str, str], Pose2] = {}
        self._counts = {"scans_released": 0, "scans_returned": 0, "scans_dropped": 0,
                        "images_released": 0, "images_returned": 0, "images_dropped": 0,
                        "odometry_released": 0}
        self._survey_cache: tuple[float, int, float | None] | None = None

        self._events = self._event_stream()
        # Look ahead to the first scan (and, for a bag with images, the first image) for the
        # laser geometry, its mounting and the camera; what is read on the way waits in _ahead.
        self._ahead: deque[_Event] = deque()
        first_scan: LaserScan | None = None
        first_image: CameraFrame | None = None
        want_image = self._has_images()
        self._exhausted = False
        while first_scan is None or (want_image and first_image is None):
            event = self._pull()
            if event is None:
                break
            self._ahead.append(event)
            if event.kind == "tf_static":
                self._statics[(event.value.parent, event.value.child)] = event.value.parent_T_child
            elif event.kind == "scan" and first_scan is None:
                first_scan = event.value
            elif event.kind == "image" and first_image is None:
                first_image = event.value
        if first_scan is None:
            raise BadInput("the log holds no laser scan to replay", source=self.path)
        self._first_scan = first_scan
        self._camera = camera if camera is not None else (None if first_image is None else first_image.camera)
        if self._text_log is not None:
            self._base_T_laser = self._text_base_T_laser
        else:
            self._base_T_laser = self._statics.get(("base_link", first_scan.frame_id), Pose2.identity())
        timed = [e.stamp for e in self._ahead if e.kind != "tf_static"]
        self._start = min(timed) if timed else first_scan.stamp
        self._clock = self._start
        self._release_due()

    # ----------------------------------------------------------------- Robot: properties
    @property
    def kind(self) -> RobotKind:
        return self._kind

    @property
    def laser_spec(self) -> LaserSpec:
        """The geometry of the log's first scan; ``rate_hz`` from the median scan interval."""
        s = self._first_scan
        _, _, period = self._survey()
        rate = 1.0 / period if period else _DEFAULT_RATE_HZ
        try:
            return LaserSpec(name=f"{self.format} log {self.path.name}", angle_min=s.angle_min,
                             angle_increment=s.angle_increment, n_beams=len(s), range_min=s.range_min,
                             range_max=s.range_max, rate_hz=rate)
        except ValueError as exc:
            raise BadInput(f"the log's laser has no valid geometry: {exc}", source=self.path) from None

    @property
    def base_T_laser(self) -> Pose2:
        """Where the laser sits: the log's laser offset (text logs) or the bag's static
        ``base_link -> <scan frame>`` transform (identity without one)."""
        return self._base_T_laser

    @property
    def camera(self) -> PinholeCamera | None:
        """The camera given, or the one of the bag's first image; ``None`` for a log without images."""
        return self._camera

    # ----------------------------------------------------------------- Robot: time and sensors
    def now(self) -> float:
        """The log clock, seconds (in the log's own time base)."""
        return self._clock

    def step(self, dt: float) -> None:
        """Advance the log clock by ``dt`` seconds and release the records it reaches.

        Raises
        ------
        ValueError
            ``dt`` is negative or not finite.
        BadInput
            A released record is malformed (``on_error="raise"``).
        """
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite number >= 0, got {dt}")
        self._clock += float(dt)
        self._release_due()

    def latest_scan(self) -> LaserScan | None:
        """The next released scan not yet returned (the newest with ``queue_size=1``), or ``None``."""
        if not self._scans:
            return None
        self._counts["scans_returned"] += 1
        return self._scans.popleft()

    def latest_image(self) -> CameraFrame | None:
        """The next released camera frame not yet returned, or ``None``."""
        if not self._images:
            return None
        self._counts["images_returned"] += 1
        return self._images.popleft()

    def odometry(self) -> Odometry:
        """The newest odometry released; before the first, the identity at the current time."""
        if self._odom is None:
            return Odometry(stamp=self._clock, odom_T_base=Pose2.identity())
        return self._odom

    # ----------------------------------------------------------------- Robot: commands
    def command_velocity(self, v: float, w: float) -> None:
        """Record a velocity command; a replay cannot be steered."""
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(f"velocity command must be finite, got v={v}, w={w}")
        self.commands.append(ReplayCommand(self._clock, "velocity", v=float(v), w=float(w)))

    def command_step(self, step: Pose2) -> None:
        """Record a walk step; a replay cannot be steered."""
        if not isinstance(step, Pose2):
            raise TypeError(f"command_step needs a Pose2, got {type(step).__name__}")
        self.commands.append(ReplayCommand(self._clock, "step", step=step))

    def stop(self) -> None:
        """Record a stop; a replay cannot be stopped."""
        self.commands.append(ReplayCommand(self._clock, "stop"))

    def is_moving(self) -> bool:
        """True while the newest odometry reports motion (speed or turn rate above the thresholds)."""
        odom = self._odom
        if odom is None:
            return False
        return abs(odom.v) > self._moving[0] or abs(odom.w) > self._moving[1]

    # ----------------------------------------------------------------- replay state
    @property
    def start_time(self) -> float:
        """The clock at construction: the stamp of the log's first record, seconds."""
        return self._start

    @property
    def end_time(self) -> float:
        """The stamp of the log's last scan, seconds (the first call reads the log once more)."""
        return self._survey()[0]

    @property
    def scan_count(self) -> int:
        """How many scans the log holds (the first call reads the log once more)."""
        return self._survey()[1]

    @property
    def finished(self) -> bool:
        """True once every record of the log has been released (some may still wait in the queues)."""
        return self._exhausted and not self._ahead

    @property
    def stats(self) -> dict[str, int]:
        """Counts of scans, images and odometry released, returned and dropped so far."""
        return dict(self._counts)

    def __repr__(self) -> str:
        return f"LogReplayRobot({str(self.path)!r}, format={self.format!r}, now={self._clock:.3f})"

    # ----------------------------------------------------------------- internals
    def _release_due(self) -> None:
        limit = self._clock + _EPS
        while True:
            if not self._ahead:
                event = self._pull()
                if event is None:
                    return
                self._ahead.append(event)
            event = self._ahead[0]
            if event.kind != "tf_static" and event.stamp > limit:
                return
            self._ahead.popleft()
            self._release(event)

    def _release(self, event: _Event) -> None:
        c = self._counts
        if event.kind == "scan":
            c["scans_released"] += 1
            if self._scans.maxlen is not None and len(self._scans) == self._scans.maxlen:
                c["scans_dropped"] += 1
            self._scans.append(event.value)
        elif event.kind == "image":
            c["images_released"] += 1
            if self._images.maxlen is not None and len(self._images) == self._images.maxlen:
                c["images_dropped"] += 1
            self._images.append(event.value)
        elif event.kind == "odom":
            c["odometry_released"] += 1
            self._odom = event.value
        else:
            self._statics[(event.value.parent, event.value.child)] = event.value.parent_T_child

    def _pull(self) -> _Event | None:
        if self._exhausted:
            return None
        try:
            return next(self._events)
        except StopIteration:
            self._exhausted = True
            return None
        except BadInput as exc:
            if self.on_error == "raise":
                raise
            self.skipped.append(exc)  # a bag that cannot be decoded further ends here
            self._exhausted = True
            return None

    def _has_images(self) -> bool:
        if self.format != "ros2":
            return False
        from seeknav.io.ros2bag import IMAGE, Ros2BagReader

        return any(t.msgtype == IMAGE for t in Ros2BagReader(self.path).topics().values())

    def _bag_topics(self) -> dict[str, str | None]:
        """The topics to replay, checked: a bag with several topics of a kind must name one."""
        from seeknav.io.ros2bag import IMAGE, LASER_SCAN, ODOMETRY, Ros2BagReader

        topics = Ros2BagReader(self.path).topics().values()
        chosen: dict[str, str | None] = {}
        for option, msgtype in (("scan_topic", LASER_SCAN), ("odom_topic", ODOMETRY), ("image_topic", IMAGE)):
            name = self._topics[option]
            if name is None:
                have = sorted(t.name for t in topics if t.msgtype == msgtype)
                if len(have) > 1:
                    raise BadInput(f"the bag has several {msgtype} topics ({', '.join(have)}): name one with "
                                   f"{option}", source=self.path, field=option)
                name = have[0] if have else None
            chosen[option] = name
        return chosen

    def _event_stream(self) -> Iterator[_Event]:
        if self.format == "ros2":
            return self._bag_events()
        self._text_log = read_laser_log(self.path, on_error=self.on_error, format=self.format)
        return self._text_events()

    def _text_events(self) -> Iterator[_Event]:
        first = True
        for rec in self._text_log:
            if first:
                self._text_base_T_laser = rec.base_T_laser
                first = False
            if rec.odometry is not None:
                yield _Event(rec.stamp, "odom", rec.odometry)
            yield _Event(rec.stamp, "scan", rec.scan)
        self.skipped.extend(self._text_log.skipped)

    def _bag_events(self) -> Iterator[_Event]:
        from seeknav.io.ros2bag import Ros2BagReader, StampedTransform

        topics = self._bag_topics()
        reader = Ros2BagReader(self.path)
        camera = self._given_camera
        kw = {k: v for k, v in topics.items() if v is not None}
        records = reader.messages(**kw, tf=True)

        def events() -> Iterator[_Event]:
            for rec in records:
                value = rec.value
                if isinstance(value, StampedTransform):
                    if value.static:
                        yield _Event(value.stamp, "tf_static", value)
                elif isinstance(value, LaserScan):
                    if topics["scan_topic"] is None or rec.topic == topics["scan_topic"]:
                        yield _Event(value.stamp, "scan", value)
                elif isinstance(value, Odometry):
                    if topics["odom_topic"] is None or rec.topic == topics["odom_topic"]:
                        yield _Event(value.stamp, "odom", value)
                elif isinstance(value, CameraFrame):
                    if topics["image_topic"] is not None and rec.topic != topics["image_topic"]:
                        continue
                    if camera is not None:
                        try:
                            value = CameraFrame(stamp=value.stamp, image=value.image, camera=camera,
                                                frame_id=value.frame_id)
                        except ValueError as exc:
                            raise BadInput(str(exc), source=self.path, field=rec.topic) from None
                    yield _Event(value.stamp, "image", value)

        return events()

    def _survey(self) -> tuple[float, int, float | None]:
        """(last scan stamp, scan count, median scan interval or None), from one more pass."""
        if self._survey_cache is None:
            if self.format == "ros2":
                stream = (e for e in self._bag_events() if e.kind == "scan")
                stamps = []
                try:
                    stamps = [e.stamp for e in stream]
                except BadInput:
                    if self.on_error == "raise":
                        raise
            else:
                stamps = [r.stamp for r in read_laser_log(self.path, on_error=self.on_error, format=self.format)]
            gaps = [b - a for a, b in zip(stamps, stamps[1:]) if b > a]
            end = stamps[-1] if stamps else self._first_scan.stamp
            self._survey_cache = (end, len(stamps), statistics.median(gaps) if gaps else None)
        return self._survey_cache
