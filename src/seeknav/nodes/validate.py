"""The one validation layer for what comes from the wire: every message and service request a
node takes is checked, field by field, against the ranges the files are held to
(:mod:`seeknav.limits`), before it touches the node's state.

Every message from another process is untrusted. A node

1. refuses a sample larger than its topic's cap (:func:`max_bytes`) before decoding it (in
   the transport: :class:`~seeknav.nodes.transport.Subscription` and ``Node.service`` count
   and drop it);
2. checks the decoded message (:func:`check_message`): every float of every field is finite
   (except where ROS itself allows otherwise: a scan's ``+inf`` "no return"), and the fields
   that size or drive something are in range (a step's ``dt``, a command's speed, an image's
   pixels, a grid's cells, a scan's beams, the landmarks of a filter state ...);
3. drops a bad one with one log line per topic and field (:class:`WireGuard`; later ones of
   the same kind are only counted) and keeps answering.

Examples
--------
>>> from seeknav.io.ros_msgs import typestore
>>> T = typestore().types
>>> V3 = T["geometry_msgs/msg/Vector3"]
>>> bad = T["geometry_msgs/msg/Twist"](linear=V3(x=float("nan"), y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0))
>>> guard = WireGuard(log=print)
>>> guard.accept("/cmd_vel", "geometry_msgs/msg/Twist", bad)
/cmd_vel: linear.x: must be finite, got nan (dropped; later ones of this kind are counted)
False
>>> guard.accept("/cmd_vel", "geometry_msgs/msg/Twist", bad), guard.dropped["/cmd_vel"]
(False, 2)
"""

from __future__ import annotations

import collections
import math
from typing import Any, Callable

import numpy as np

from seeknav.errors import BadInput
from seeknav.limits import (
    MAX_BEAMS,
    MAX_COORDINATE_M,
    MAX_GRID_CELLS,
    MAX_PIXELS,
    MAX_RANGE_M,
    MAX_SPEED_MPS,
    MAX_STEP_DT_S,
    MAX_TURN_RATE,
    MAX_WALK_STEP_M,
    check_count,
    check_number,
)

__all__ = ["max_bytes", "check_message", "WireGuard", "CHECKS", "MAX_BYTES", "DEFAULT_MAX_BYTES"]

DEFAULT_MAX_BYTES = 1 << 20
"""Largest sample (bytes of CDR) of a topic or service without a cap of its own."""

MAX_BYTES = {
    "/camera/image_raw": 3 * MAX_PIXELS + 4096,  # an rgb8 frame of the largest size taken
    "/camera/image_raw/compressed": 3 * MAX_PIXELS + 4096,
    "/map": 16 << 20,  # a 4000 x 4000 cell map
    "/slam/ekf": 16 << 20,  # a filter state of about 700 landmarks
    "/slam/state": 16 << 20,
    "/plan": 8 << 20,
    "/tf": 1 << 16,
    "/tf_static": 1 << 16,
}
"""Caps (bytes) per topic or service, by its name without the namespace."""

MAX_LANDMARKS = 1000
"""Most landmarks of a filter state or observations of one update."""
MAX_COMMANDS = 64
"""Most robot commands in one step request."""
MAX_NAMES = 64
"""Most object names in one recognition request."""
MAX_STRING = 256
"""Longest name, label or frame id, characters."""

_CHANNELS = {"mono8": 1, "8UC1": 1, "rgb8": 3, "bgr8": 3, "8UC3": 3, "rgba8": 4, "bgra8": 4}


def max_bytes(topic: str) -> int:
    """The size cap of a sample on ``topic`` (a fully qualified name, any namespace)."""
    for name, cap in MAX_BYTES.items():
        if topic == name or topic.endswith(name):
            return cap
    return DEFAULT_MAX_BYTES


# --------------------------------------------------------------------------- field checks
def _num(value: Any, field: str, lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False) -> float:
    return check_number(float(value), field, lo=lo, hi=hi, lo_open=lo_open)


def _text(value: Any, field: str, limit: int = MAX_STRING) -> None:
    if len(value) > limit:
        raise BadInput(f"{len(value)} characters, more than {limit}", field=field)


def _coordinate(value: Any, field: str) -> float:
    return _num(value, field, -MAX_COORDINATE_M, MAX_COORDINATE_M)


def _header(msg: Any, field: str = "header") -> None:
    stamp = msg.header.stamp
    check_count(int(stamp.sec), f"{field}.stamp.sec", lo=0, hi=2**31 - 1)
    check_count(int(stamp.nanosec), f"{field}.stamp.nanosec", lo=0, hi=999_999_999)
    _text(msg.header.frame_id, f"{field}.frame_id")


def _pose2d(p: Any, field: str, *, reach: float = MAX_COORDINATE_M) -> None:
    _num(p.x, f"{field}.x", -reach, reach)
    _num(p.y, f"{field}.y", -reach, reach)
    _num(p.theta, f"{field}.theta", -100.0, 100.0)


def _pose(p: Any, field: str) -> None:
    for axis in "xyz":
        _coordinate(getattr(p.position, axis), f"{field}.position.{axis}")
    q = [_num(getattr(p.orientation, c), f"{field}.orientation.{c}", -1.0 - 1e-6, 1.0 + 1e-6) for c in "xyzw"]
    norm = math.sqrt(sum(c * c for c in q))
    if not 0.5 < norm < 1.5:
        raise BadInput(f"not a rotation (a quaternion of norm {norm:.3g})", field=f"{field}.orientation")


def _finite_array(values: Any, field: str, *, size: int | None = None, limit: float = math.inf) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64).reshape(-1)
    if size is not None and a.size != size:
        raise BadInput(f"{a.size} values where {size} belong", field=field)
    bad = np.flatnonzero(~np.isfinite(a) | (np.abs(a) > limit))
    if bad.size:
        raise BadInput(f"[{int(bad[0])}] = {a[bad[0]]!r} is not a finite number within {limit:g}", field=field)
    return a


def check_twist(msg: Any) -> None:
    """``geometry_msgs/Twist`` on ``/cmd_vel``: speeds within the robot's plausible ranges."""
    for part, top in (("linear", MAX_SPEED_MPS), ("angular", MAX_TURN_RATE)):
        vec = getattr(msg, part)
        for axis in "xyz":
            _num(getattr(vec, axis), f"{part}.{axis}", -top, top)


def check_command(c: Any, field: str) -> None:
    """One ``seeknav_msgs/RobotCommand``."""
    check_count(int(c.kind), f"{field}.kind", lo=0, hi=2)
    _num(c.v, f"{field}.v", -MAX_SPEED_MPS, MAX_SPEED_MPS)
    _num(c.w, f"{field}.w", -MAX_TURN_RATE, MAX_TURN_RATE)
    _pose2d(c.step, f"{field}.step", reach=MAX_WALK_STEP_M)
    _num(c.step.theta, f"{field}.step.theta", -math.pi, math.pi)


def check_step_request(msg: Any) -> None:
    """``seeknav_msgs/StepRequest``: a ``dt`` in ``[0, MAX_STEP_DT_S]`` and valid commands."""
    _header(msg)
    _num(msg.dt, "dt", 0.0, MAX_STEP_DT_S)
    if len(msg.commands) > MAX_COMMANDS:
        raise BadInput(f"{len(msg.commands)} commands, more than {MAX_COMMANDS}", field="commands")
    for i, c in enumerate(msg.commands):
        check_command(c, f"commands[{i}]")


def check_robot_status(msg: Any) -> None:
    """``seeknav_msgs/RobotStatus``."""
    _header(msg)
    _num(msg.time, "time", 0.0, 2.0**31)
    _num(msg.odom_stamp, "odom_stamp", 0.0, 2.0**31)
    _pose2d(msg.odom_pose, "odom_pose")
    _num(msg.v, "v", -MAX_SPEED_MPS, MAX_SPEED_MPS)
    _num(msg.w, "w", -MAX_TURN_RATE, MAX_TURN_RATE)


def check_image(msg: Any) -> None:
    """``sensor_msgs/Image``: a known 8-bit encoding, at most ``MAX_PIXELS``, consistent rows."""
    _header(msg)
    if msg.encoding not in _CHANNELS:
        raise BadInput(f"unsupported encoding {msg.encoding[:20]!r} (expected one of {', '.join(_CHANNELS)})",
                       field="encoding")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    check_count(height, "height", lo=1, hi=MAX_PIXELS)
    check_count(width, "width", lo=1, hi=MAX_PIXELS)
    if width * height > MAX_PIXELS:
        raise BadInput(f"{width}x{height} pixels, more than the {MAX_PIXELS} taken", field="width")
    channels = _CHANNELS[msg.encoding]
    if step < width * channels or step > 4 * width * channels:
        raise BadInput(f"row step {step} for {width} pixels of {channels} bytes", field="step")
    if len(msg.data) < step * height:
        raise BadInput(f"{len(msg.data)} bytes do not hold {height} rows of {step}", field="data")


def check_camera_info(msg: Any) -> None:
    """``sensor_msgs/CameraInfo``: a size of at most ``MAX_PIXELS`` and finite ``K``, ``D``,
    ``R`` and ``P`` (an all-zero ``K`` is an uncalibrated camera, and allowed)."""
    _header(msg)
    height, width = int(msg.height), int(msg.width)
    check_count(height, "height", lo=0, hi=MAX_PIXELS)
    check_count(width, "width", lo=0, hi=MAX_PIXELS)
    if width * height > MAX_PIXELS:
        raise BadInput(f"{width}x{height} pixels, more than the {MAX_PIXELS} taken", field="width")
    for name, size in (("k", 9), ("r", 9), ("p", 12)):
        _finite_array(getattr(msg, name), name, size=size, limit=1e9)
    if len(msg.d) > 64:
        raise BadInput(f"{len(msg.d)} distortion coefficients, more than 64", field="d")
    _finite_array(msg.d, "d", limit=1e9)
    _text(msg.distortion_model, "distortion_model")


def check_compressed_image(msg: Any) -> None:
    """``sensor_msgs/CompressedImage``: a JPEG or PNG stream (told by its first bytes)."""
    _header(msg)
    _text(msg.format, "format")
    head = bytes(msg.data[:8])
    if not (head.startswith(b"\xff\xd8\xff") or head.startswith(b"\x89PNG\r\n\x1a\n")):
        raise BadInput("neither JPEG nor PNG data", field="data")


def check_bool(msg: Any) -> None:
    """``std_msgs/Bool`` (a contact topic): nothing can be out of range."""
    if not isinstance(msg.data, (bool, np.bool_)):
        raise BadInput(f"not a bool: {type(msg.data).__name__}", field="data")


def check_scan(msg: Any) -> None:
    """``sensor_msgs/LaserScan``: at most ``MAX_BEAMS`` beams, a sane geometry and range
    interval; readings may be ``+inf`` or NaN (REP 117) but not negative infinity."""
    _header(msg)
    check_count(len(msg.ranges), "ranges", lo=1, hi=MAX_BEAMS)
    _num(msg.angle_min, "angle_min", -2 * math.pi, 2 * math.pi)
    _num(msg.angle_max, "angle_max", -2 * math.pi, 2 * math.pi)
    inc = _num(msg.angle_increment, "angle_increment", -2 * math.pi, 2 * math.pi)
    if inc == 0:
        raise BadInput("must not be 0", field="angle_increment")
    lo = _num(msg.range_min, "range_min", 0.0, MAX_RANGE_M)
    _num(msg.range_max, "range_max", lo, MAX_RANGE_M, lo_open=True)
    _num(msg.time_increment, "time_increment", -1.0, 1.0)
    _num(msg.scan_time, "scan_time", 0.0, 60.0)
    r = np.asarray(msg.ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        neg = np.flatnonzero(r < 0)
    if neg.size:
        raise BadInput(f"[{int(neg[0])}] = {r[neg[0]]:g} is negative", field="ranges")
    if len(msg.intensities) not in (0, len(msg.ranges)):
        raise BadInput(f"{len(msg.intensities)} intensities for {len(msg.ranges)} ranges", field="intensities")


def check_odometry(msg: Any) -> None:
    """``nav_msgs/Odometry``."""
    _header(msg)
    _text(msg.child_frame_id, "child_frame_id")
    _pose(msg.pose.pose, "pose.pose")
    _finite_array(msg.pose.covariance, "pose.covariance", size=36)
    check_twist(msg.twist.twist)
    _finite_array(msg.twist.covariance, "twist.covariance", size=36)


def check_pose_stamped(msg: Any) -> None:
    """``geometry_msgs/PoseStamped``: a finite pose within reach, a unit quaternion."""
    _header(msg)
    _pose(msg.pose, "pose")


def check_grid(msg: Any) -> None:
    """``nav_msgs/OccupancyGrid``: at most ``MAX_GRID_CELLS`` cells, as many values, -1..100."""
    _header(msg)
    info = msg.info
    width, height = int(info.width), int(info.height)
    check_count(width, "info.width", lo=1, hi=MAX_GRID_CELLS)
    check_count(height, "info.height", lo=1, hi=MAX_GRID_CELLS)
    if width * height > MAX_GRID_CELLS:
        raise BadInput(f"{width}x{height} cells, more than the {MAX_GRID_CELLS} taken", field="info.width")
    _num(info.resolution, "info.resolution", 0.0, 100.0, lo_open=True)
    _pose(info.origin, "info.origin")
    q = info.origin.orientation
    if abs(q.x) > 1e-6 or abs(q.y) > 1e-6 or abs(2.0 * math.atan2(q.z, q.w)) > 1e-6:
        raise BadInput("a rotated map origin is not supported", field="info.origin.orientation")
    data = np.asarray(msg.data)
    if data.size != width * height:
        raise BadInput(f"{data.size} values for {width}x{height} cells", field="data")
    if data.size and (data.min() < -1 or data.max() > 100):
        raise BadInput("values must be -1 (unknown) or 0..100", field="data")


def _range_bearing(z: Any, field: str) -> None:
    _num(z.range, f"{field}.range", 0.0, MAX_RANGE_M)
    _num(z.bearing, f"{field}.bearing", -2 * math.pi, 2 * math.pi)
    cov = _finite_array(z.covariance, f"{field}.covariance", size=4, limit=1e6).reshape(2, 2)
    if not (cov[0, 0] > 0 and cov[1, 1] > 0 and np.linalg.det(cov) > 0 and abs(cov[0, 1] - cov[1, 0]) < 1e-9):
        raise BadInput("not a covariance (symmetric, positive definite)", field=f"{field}.covariance")
    _text(z.label, f"{field}.label")
    _num(z.stamp, f"{field}.stamp", 0.0, 2.0**31)


def check_ekf_state(msg: Any, field: str = "state") -> None:
    """``seeknav_msgs/EkfState`` as a filter state to restore: consistent sizes, finite numbers."""
    n = len(msg.ids)
    check_count(n, f"{field}.ids", lo=0, hi=MAX_LANDMARKS)
    dim = 3 + 2 * n
    if len(msg.mean) != dim:
        raise BadInput(f"{len(msg.mean)} values for {n} landmarks ({dim} expected)", field=f"{field}.mean")
    _finite_array(msg.mean, f"{field}.mean", limit=MAX_COORDINATE_M)
    _finite_array(msg.covariance, f"{field}.covariance", size=dim * dim, limit=1e12)
    for name in ("labels", "counts"):
        if len(getattr(msg, name)) != n:
            raise BadInput(f"{len(getattr(msg, name))} values for {n} landmarks", field=f"{field}.{name}")
    for i, label in enumerate(msg.labels):
        _text(label, f"{field}.labels[{i}]")
    if len(msg.retired) > MAX_LANDMARKS:
        raise BadInput(f"{len(msg.retired)} retired landmarks, more than {MAX_LANDMARKS}", field=f"{field}.retired")
    for i, lm in enumerate(msg.retired):
        _coordinate(lm.x, f"{field}.retired[{i}].x")
        _coordinate(lm.y, f"{field}.retired[{i}].y")
        _finite_array(lm.covariance, f"{field}.retired[{i}].covariance", size=4, limit=1e12)
        _text(lm.label, f"{field}.retired[{i}].label")


def check_ekf_request(msg: Any) -> None:
    """``seeknav_msgs/EkfRequest``: a known op and every field of it in range."""
    _header(msg)
    op = check_count(int(msg.op), "op", lo=0, hi=5)
    _pose2d(msg.increment, "increment", reach=100.0)
    _num(msg.steps, "steps", 0.0, 1e4)
    if len(msg.observations) > MAX_LANDMARKS:
        raise BadInput(f"{len(msg.observations)} observations, more than {MAX_LANDMARKS}", field="observations")
    for i, z in enumerate(msg.observations):
        _range_bearing(z, f"observations[{i}]")
    _num(msg.drift_per_m, "drift_per_m", -math.pi / 2, math.pi / 2)
    from seeknav.localization import LOCALIZATIONS

    if msg.localization not in LOCALIZATIONS:
        raise BadInput(f"unknown localization {msg.localization!r} (known: {', '.join(LOCALIZATIONS)})",
                       field="localization")
    _pose2d(msg.initial_pose, "initial_pose")
    if op == 5:  # restore
        check_ekf_state(msg.state)


def check_recognize_request(msg: Any) -> None:
    """``seeknav_msgs/RecognizeRequest``: at most ``MAX_NAMES`` names of sane length."""
    _header(msg)
    if len(msg.names) > MAX_NAMES:
        raise BadInput(f"{len(msg.names)} names, more than {MAX_NAMES}", field="names")
    for i, name in enumerate(msg.names):
        _text(name, f"names[{i}]")


def check_recognize_reply(msg: Any) -> None:
    """``seeknav_msgs/RecognizeReply``: at most ``MAX_NAMES`` results, each with sane counts and
    finite point lists of whole ``(x, y)`` pairs."""
    _header(msg)
    if len(msg.results) > MAX_NAMES:
        raise BadInput(f"{len(msg.results)} results, more than {MAX_NAMES}", field="results")
    for i, r in enumerate(msg.results):
        field = f"results[{i}]"
        _text(r.name, f"{field}.name")
        check_count(int(r.score), f"{field}.score", lo=0, hi=10**7)
        check_count(int(r.inliers), f"{field}.inliers", lo=0, hi=10**7)
        for name, most in (("outline", 64), ("model_points", 2 * 10**6), ("scene_points", 2 * 10**6)):
            values = _finite_array(getattr(r, name), f"{field}.{name}", limit=MAX_COORDINATE_M)
            if values.size % 2 or values.size > most:
                raise BadInput(f"{values.size} values: not (x, y) pairs, or more than {most}", field=f"{field}.{name}")
        if len(r.model_points) != len(r.scene_points):
            raise BadInput("model and scene points differ in number", field=f"{field}.scene_points")


CHECKS: dict[str, Callable[[Any], None]] = {
    "geometry_msgs/msg/Twist": check_twist,
    "geometry_msgs/msg/PoseStamped": check_pose_stamped,
    "sensor_msgs/msg/Image": check_image,
    "sensor_msgs/msg/CompressedImage": check_compressed_image,
    "sensor_msgs/msg/CameraInfo": check_camera_info,
    "std_msgs/msg/Bool": check_bool,
    "sensor_msgs/msg/LaserScan": check_scan,
    "nav_msgs/msg/Odometry": check_odometry,
    "nav_msgs/msg/OccupancyGrid": check_grid,
    "seeknav_msgs/msg/StepRequest": check_step_request,
    "seeknav_msgs/msg/RobotStatus": check_robot_status,
    "seeknav_msgs/msg/EkfRequest": check_ekf_request,
    "seeknav_msgs/msg/EkfState": check_ekf_state,
    "seeknav_msgs/msg/RecognizeRequest": check_recognize_request,
    "seeknav_msgs/msg/RecognizeReply": check_recognize_reply,
}
"""The check of each message type a node takes."""


def check_message(msgtype: str, msg: Any, *, topic: str) -> None:
    """Check one decoded message of ``msgtype`` that came on ``topic``.

    Raises
    ------
    BadInput
        Naming the topic (as ``source``) and the field, for the first field out of range;
        also for a message type without a check (nothing unchecked is taken).
    """
    check = CHECKS.get(msgtype)
    if check is None:
        raise BadInput(f"no check for {msgtype}: not taken", source=topic)
    try:
        check(msg)
    except BadInput as exc:
        raise BadInput(exc.message, source=topic, field=exc.field) from None
    except (AttributeError, TypeError, ValueError, OverflowError) as exc:  # a field of the wrong shape
        raise BadInput(f"malformed {msgtype}: {exc}", source=topic) from None


class WireGuard:
    """Checks the messages a node takes; logs the first bad one of each topic and field, counts all.

    Parameters
    ----------
    log
        Where the one line per kind of bad message goes (the node's log).
    """

    def __init__(self, log: Callable[[str], None] = print) -> None:
        self.log = log
        self.dropped: collections.Counter[str] = collections.Counter()
        self._said: set[tuple[str, str | None]] = set()

    def accept(self, topic: str, msgtype: str, msg: Any) -> bool:
        """Whether ``msg`` passes :func:`check_message`; a bad one is logged (once) and counted."""
        try:
            check_message(msgtype, msg, topic=topic)
        except BadInput as exc:
            self.refuse(exc)
            return False
        return True

    def require(self, topic: str, msgtype: str, msg: Any) -> None:
        """As :meth:`accept`, but raise the :class:`BadInput` (a service's error reply)."""
        try:
            check_message(msgtype, msg, topic=topic)
        except BadInput as exc:
            self.refuse(exc)
            raise

    def take(self, subscription: Any, topic: str, msgtype: str) -> list[Any]:
        """The queued messages of ``subscription`` that pass, in order (the others dropped)."""
        return [item for item in subscription.take_all() if self.accept(topic, msgtype, item.msg)]

    def refuse(self, exc: BadInput) -> None:
        """Count a refused message; log it when it is the first of its topic and field."""
        topic = exc.source or "?"
        self.dropped[topic] += 1
        key = (topic, exc.field)
        if key not in self._said:
            self._said.add(key)
            self.log(f"{exc.one_line()} (dropped; later ones of this kind are counted)")
