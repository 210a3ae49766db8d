"""The :class:`~seeknav.robot.Robot` interface of any ROS 2 robot, in real time, over rmw_zenoh.

:class:`Ros2Robot` uses only standard topics, with rmw_zenoh's wire format
(:mod:`seeknav.nodes.transport`): ``sensor_msgs/LaserScan`` on ``/scan``, ``nav_msgs/Odometry``
on ``/odom``, the laser's and camera's static transforms on ``/tf_static``,
``sensor_msgs/Image`` on ``/camera/image_raw`` (or ``sensor_msgs/CompressedImage`` on a topic
ending in ``/compressed``) with ``sensor_msgs/CameraInfo`` beside it, and
``geometry_msgs/Twist`` out on ``/cmd_vel``. Topic names and frames are a
:class:`Ros2Topics`; everything else (the laser's beams, where it and the camera sit, the
camera's intrinsics) is read from the robot's own messages when :meth:`Ros2Robot.connect`
starts.

Time is the robot's: :meth:`Ros2Robot.now` is the newest stamp of its messages, so it runs
with simulated time (``seeknav node robot --realtime``, which may fall behind the wall clock
on a loaded computer) as with a real robot's clock, and no clock offset between the computer
and the robot matters. What one step gives is taken together, as ``message_filters`` pairs
messages: the newest scan (or, with a new camera frame, the scan nearest it), the odometry
interpolated at that scan's stamp, and a frame only once its scan has come.
:meth:`Ros2Robot.step` keeps a rate of ``1/dt`` (a mission's own computing counts towards
``dt``, so a slow computer never slows the robot's commands), sends the current command
again (base controllers stop when commands stop coming) and takes what arrived; when nothing
arrives for ``timeout`` seconds it raises :class:`~seeknav.nodes.transport.NodeUnavailable`,
which a mission reports as its reason.

An optional contact topic (``Ros2Topics.bumper``, ``std_msgs/Bool``: ``True`` while or when
the body touches something) makes the robot a :class:`~seeknav.robot.Bumper`; a contact counts
once, when it starts (``False`` to ``True``), so a body that is still pressed when the next
command arrives is not one more contact to back off from.

A walk step (:meth:`Ros2Robot.command_step`) is driven open loop as a wheeled robot drives a
displacement: the velocity that covers it at the robot's speed limits, held for as long as
that takes.
"""

from __future__ import annotations

import bisect
import collections
import math
import sys
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from seeknav.geometry import Pose2
from seeknav.io.ros_msgs import (
    camera_from_info,
    image_from_msg,
    odometry_from_msg,
    scan_from_msg,
    time_from_msg,
    typestore,
)
from seeknav.nodes.keys import SENSOR_QOS, QosProfile
from seeknav.nodes.transport import Node, NodeUnavailable
from seeknav.nodes.validate import WireGuard
from seeknav.robot import CameraFrame, Odometry, PushedSensors, RobotKind
from seeknav.sensors.camera import CameraMount, PinholeCamera
from seeknav.sensors.laser import LaserScan, LaserSpec

__all__ = ["Ros2Topics", "Ros2Robot"]

# The optical frame (z forward, x right, y down) in a level camera body frame (REP 103)
_BODY_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True, slots=True)
class Ros2Topics:
    """The topics, frames and QoS of a ROS 2 robot (REP 105 names by default).

    Parameters
    ----------
    scan, odom, tf_static, cmd_vel
        Topic names. Relative ones (the defaults) resolve in the node's namespace, as a
        namespaced ROS 2 robot has them (``scan`` in ``/robot1`` is ``/robot1/scan``; a
        namespaced robot remaps its ``tf_static`` there too); an absolute one (``/tf_static``)
        is used as it is.
    image
        The camera's image topic; ``None`` for a robot without a camera. A name ending in
        ``/compressed`` carries ``sensor_msgs/CompressedImage`` (JPEG or PNG).
    camera_info
        The ``CameraInfo`` topic; ``None``: the one beside the image topic
        (``camera/image_raw`` -> ``camera/camera_info``).
    bumper
        A ``std_msgs/Bool`` contact topic (``True`` while or when the body touches
        something), e.g. a relay of a Kobuki's ``events/bumper`` or a Create's hazards;
        ``None`` (the default): the robot has no bumper.
    base_frame
        The robot's body frame (``base_link``).
    sensor_qos
        The QoS of the scan, odometry and image subscriptions.
    """

    scan: str = "scan"
    odom: str = "odom"
    tf_static: str = "tf_static"
    cmd_vel: str = "cmd_vel"
    image: str | None = "camera/image_raw"
    camera_info: str | None = None
    bumper: str | None = None
    base_frame: str = "base_link"
    sensor_qos: QosProfile = SENSOR_QOS

    @property
    def info_topic(self) -> str | None:
        """The ``CameraInfo`` topic (``None`` without a camera)."""
        if self.image is None:
            return None
        if self.camera_info is not None:
            return self.camera_info
        stem = self.image.removesuffix("/compressed")
        return f"{stem.rsplit('/', 1)[0]}/camera_info" if "/" in stem.strip("/") else \
            f"{'/' if stem.startswith('/') else ''}camera_info"


class Ros2Robot(PushedSensors):
    """A ROS 2 robot over rmw_zenoh as a :class:`~seeknav.robot.Robot`, in real time.

    Parameters
    ----------
    node
        The node its subscriptions and the ``/cmd_vel`` publisher belong to.
    kind
        ``differential`` or ``humanoid`` (a humanoid's walk is driven by ``/cmd_vel`` too, as
        ROS 2 humanoid stacks take it).
    topics
        Topic names, frames and QoS.
    laser_spec
        The laser; ``None``: read from the first scan (its beams, range limits and
        ``scan_time``).
    max_speed, max_turn_rate
        The speeds a walk step is driven at (m/s, rad/s).
    timeout
        Seconds without a scan or odometry message after which :meth:`step` raises.

    Call :meth:`connect` before the mission starts.
    """

    def __init__(self, node: Node, *, kind: RobotKind = "differential", topics: Ros2Topics = Ros2Topics(),
                 laser_spec: LaserSpec | None = None, max_speed: float = 0.3, max_turn_rate: float = 0.6,
                 timeout: float = 2.0, log=None) -> None:
        for name, value in (("max_speed", max_speed), ("max_turn_rate", max_turn_rate), ("timeout", timeout)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.node, self.topics, self.timeout = node, topics, float(timeout)
        self._kind: RobotKind = kind
        self._spec = laser_spec
        self.max_speed, self.max_turn_rate = float(max_speed), float(max_turn_rate)
        self._T = typestore().types
        self._guard = WireGuard(log or _stderr)  # one line per kind of bad message
        qos = topics.sensor_qos
        self._cmd = node.publisher(topics.cmd_vel, "geometry_msgs/msg/Twist")
        self._scans = node.subscription(topics.scan, "sensor_msgs/msg/LaserScan", qos)
        # odometry comes faster than scans (20-50 Hz): deep enough to keep every one between two steps
        self._odoms = node.subscription(topics.odom, "nav_msgs/msg/Odometry", replace(qos, depth=max(qos.depth, 50)))
        # transient local: the static frames published before this node started come too
        self._statics = node.subscription(topics.tf_static, "tf2_msgs/msg/TFMessage",
                                          QosProfile(durability="transient_local", depth=10), drop_stale=False)
        compressed = topics.image is not None and topics.image.endswith("/compressed")
        self._image_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
        self._images = None if topics.image is None else node.subscription(topics.image, self._image_type, qos)
        self._infos = None if topics.info_topic is None else node.subscription(
            topics.info_topic, "sensor_msgs/msg/CameraInfo", qos)
        # a contact must not be lost: reliable, every message kept
        self._bumps = None if topics.bumper is None else node.subscription(
            topics.bumper, "std_msgs/msg/Bool", QosProfile(depth=50), drop_stale=False)
        self._touched = False
        self._pressed = False  # the contact topic's last value
        self._tf: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}  # child -> (parent, translation, R)
        self._camera: PinholeCamera | None = None
        self._base_T_laser = Pose2()
        self._scan: LaserScan | None = None
        self._frame: CameraFrame | None = None
        self._pending: CameraFrame | None = None  # a frame whose scan has not come yet
        self._backlog: list[LaserScan] = []  # a scan newer than the one given with a frame
        self._delivered = -math.inf  # the stamp of the newest scan given to the mission
        self._odom = Odometry(0.0, Pose2())
        self._history: collections.deque[Odometry] = collections.deque(maxlen=400)  # the odometry, by stamp
        self._stamp = 0.0  # the robot's clock: the newest stamp taken
        self._heard = time.monotonic()
        self._wake: float | None = None  # when the current step ends (wall clock)
        self._v = self._w = 0.0
        self._steps: list[tuple[float, float, float]] = []  # queued (v, w, seconds)
        self._step_until: float | None = None  # robot time at which the current walk step is over

    @property
    def has_bumper(self) -> bool:
        """Whether a contact topic is configured (:class:`~seeknav.robot.Bumper`)."""
        return self._bumps is not None

    # -------------------------------------------------------------------- start
    def connect(self, timeout: float = 30.0) -> None:
        """Wait for the robot: a scan, odometry and, with a camera, its ``camera_info``; then
        read the laser spec, the laser's and camera's mounting (``/tf_static``; identity for a
        frame with no static transform) and the intrinsics.

        Raises
        ------
        NodeUnavailable
            Something did not arrive within ``timeout`` seconds.
        """
        end = time.monotonic() + timeout
        scan = self._first(self._scans, self.topics.scan, "sensor_msgs/msg/LaserScan", end)
        odom = self._first(self._odoms, self.topics.odom, "nav_msgs/msg/Odometry", end)
        info = None if self._infos is None else self._first(self._infos, self.topics.info_topic,
                                                            "sensor_msgs/msg/CameraInfo", end)
        while not self._static_parent(scan.msg.header.frame_id) and time.monotonic() < end:
            self._read_statics()
            time.sleep(0.05)
        self._read_statics()
        if self._spec is None:
            s = scan.msg
            rate = 1.0 / float(s.scan_time) if s.scan_time > 0 else 10.0
            self._spec = LaserSpec(name=f"ROS 2 {self.node.resolve(self.topics.scan)}", angle_min=float(s.angle_min),
                                   angle_increment=float(s.angle_increment), n_beams=len(s.ranges),
                                   range_min=float(s.range_min), range_max=float(s.range_max), rate_hz=rate)
        self._base_T_laser = self._planar(self._base_T(str(scan.msg.header.frame_id)))
        if info is not None:
            camera = camera_from_info(info.msg)
            if camera is not None:
                self._camera = camera.with_mount(self._mount(str(info.msg.header.frame_id)))
        self._take(first=(scan, odom))

    def _first(self, sub: Any, topic: str | None, msgtype: str, end: float) -> Any:
        """The first valid message of ``sub`` before ``end`` (monotonic time)."""
        while True:
            item = sub.wait(timeout=max(0.0, end - time.monotonic()))
            if item is None:
                raise NodeUnavailable(f"ros2 robot: nothing on {self.node.resolve(topic)} within the connect timeout "
                                      "(is the robot up, and the router or --connect endpoint reachable?)")
            if self._guard.accept(topic, msgtype, item.msg):
                return item

    # -------------------------------------------------------------------- TF
    def _read_statics(self) -> None:
        for item in self._statics.take_all():
            for ts in item.msg.transforms:
                t, q = ts.transform.translation, ts.transform.rotation
                self._tf[str(ts.child_frame_id)] = (str(ts.header.frame_id), np.array([t.x, t.y, t.z]),
                                                    _rotation(q.x, q.y, q.z, q.w))

    def _static_parent(self, frame: str) -> bool:
        return frame == self.topics.base_frame or frame in self._tf

    def _base_T(self, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """``(translation, rotation)`` of ``frame`` in the base frame along ``/tf_static``."""
        t, R = np.zeros(3), np.eye(3)
        seen = set()
        while frame != self.topics.base_frame and frame in self._tf and frame not in seen:
            seen.add(frame)
            parent, pt, pR = self._tf[frame]
            t, R = pR @ t + pt, pR @ R
            frame = parent
        return t, R

    @staticmethod
    def _planar(transform: tuple[np.ndarray, np.ndarray]) -> Pose2:
        t, R = transform
        return Pose2(float(t[0]), float(t[1]), math.atan2(R[1, 0], R[0, 0]))

    def _mount(self, optical_frame: str) -> CameraMount:
        """The camera mounting of the optical frame ``optical_frame``: base_R_optical =
        Rz(yaw) Ry(pitch) times the level optical rotation."""
        t, R = self._base_T(optical_frame)
        body = R @ _BODY_R_OPTICAL.T
        return CameraMount(x=float(t[0]), y=float(t[1]), z=float(t[2]), yaw=math.atan2(body[1, 0], body[0, 0]),
                           pitch=math.atan2(-body[2, 0], body[2, 2]))

    # -------------------------------------------------------------------- messages
    def _valid(self, sub: Any, topic: str, msgtype: str) -> list[Any]:
        return [i for i in sub.take_all() if self._guard.accept(topic, msgtype, i.msg)]

    def _take(self, first: tuple[Any, Any] | None = None) -> None:
        """Take what arrived, paired by stamp (``first``: the scan and odometry that
        :meth:`connect` waited for)."""
        now = time.monotonic()
        T = self.topics
        scans = self._valid(self._scans, T.scan, "sensor_msgs/msg/LaserScan")
        odoms = self._valid(self._odoms, T.odom, "nav_msgs/msg/Odometry")
        if first is not None:
            scans.insert(0, first[0])
            odoms.insert(0, first[1])
        if scans or odoms:
            self._heard = now
        for item in odoms:
            od = odometry_from_msg(item.msg)
            if not self._history or od.stamp >= self._history[-1].stamp:
                self._history.append(od)
        if self._images is not None and self._camera is not None:
            frames = self._valid(self._images, T.image, self._image_type)
            frame = None if not frames else self._frame_of(frames[-1].msg)
            if frame is not None:
                self._pending = frame
        if self._bumps is not None:
            for item in self._valid(self._bumps, T.bumper, "std_msgs/msg/Bool"):
                pressed = bool(item.msg.data)
                # a contact counts once, when it starts: a body still pressed a tick later (the
                # command took a tick to arrive) is the same touch, not a new one to react to
                self._touched |= pressed and not self._pressed
                self._pressed = pressed
        decoded = [s for s in self._backlog + [scan_from_msg(i.msg) for i in scans] if s.stamp > self._delivered]
        tolerance = 0.5 * self.laser_spec.scan_time
        self._backlog = []
        if decoded:
            pick = decoded[-1]
            pending = self._pending
            if pending is not None and pending.stamp <= pick.stamp + tolerance:
                # the frame and the scan of (nearly) the same moment go to the mission together;
                # a newer scan waits for the next step
                pick = min(decoded, key=lambda s: abs(s.stamp - pending.stamp))
                self._frame, self._pending = pending, None
                self._backlog = [s for s in decoded if s.stamp > pick.stamp][-1:]
            self._scan = self.laser_spec.scan(pick.ranges, stamp=pick.stamp, frame_id=pick.frame_id) \
                if pick.ranges.size == self.laser_spec.n_beams else pick
            self._delivered = pick.stamp
            self._odom = self._odometry_at(pick.stamp)
            self._stamp = max(self._stamp, pick.stamp)
        else:
            if self._pending is not None and self._pending.stamp <= self._delivered + tolerance:
                self._frame, self._pending = self._pending, None  # it came after its scan
            if self._history and self._history[-1].stamp > self._odom.stamp:
                self._odom = self._history[-1]  # no scan this step: the newest odometry
        if self._history:
            self._stamp = max(self._stamp, self._history[-1].stamp)
        self._read_statics()

    def _odometry_at(self, stamp: float) -> Odometry:
        """The odometry at ``stamp``, interpolated between the two messages around it (the
        nearest one outside their span)."""
        history = self._history
        if not history:
            return self._odom
        stamps = [o.stamp for o in history]
        k = bisect.bisect_left(stamps, stamp)
        if k == 0:
            return history[0]
        if k == len(history):
            return history[-1]
        a, b = history[k - 1], history[k]
        if b.stamp - a.stamp <= 0:
            return b
        f = (stamp - a.stamp) / (b.stamp - a.stamp)
        pa, pb = a.odom_T_base, b.odom_T_base
        turn = math.remainder(pb.theta - pa.theta, math.tau)
        pose = Pose2(pa.x + f * (pb.x - pa.x), pa.y + f * (pb.y - pa.y), math.remainder(pa.theta + f * turn, math.tau))
        return Odometry(float(stamp), pose, a.v + f * (b.v - a.v), a.w + f * (b.w - a.w))

    def _frame_of(self, msg: Any) -> CameraFrame | None:
        if self._image_type.endswith("CompressedImage"):
            import cv2

            image = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_GRAYSCALE)
            if image is None:
                return None
        else:
            image = image_from_msg(msg)
        if image.shape != (self._camera.height, self._camera.width):
            return None
        return CameraFrame(time_from_msg(msg.header.stamp), image, self._camera, frame_id=str(msg.header.frame_id))

    # -------------------------------------------------------------------- the Robot interface
    @property
    def kind(self) -> RobotKind:
        return self._kind

    @property
    def laser_spec(self) -> LaserSpec:
        if self._spec is None:
            raise NodeUnavailable("ros2 robot: not connected (call connect() first)")
        return self._spec

    @property
    def base_T_laser(self) -> Pose2:
        return self._base_T_laser

    @property
    def camera(self) -> PinholeCamera | None:
        return self._camera

    def now(self) -> float:
        """The robot's clock: the newest stamp of its scans and odometry, seconds."""
        return self._stamp

    def command_velocity(self, v: float, w: float) -> None:
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(f"velocity command must be finite, got v={v}, w={w}")
        self._steps, self._step_until = [], None
        self._send(float(v), float(w))

    def command_step(self, step: Pose2) -> None:
        # the displacement at the speed limits (a turn in place when it does not move)
        seconds = max(abs(step.x) / self.max_speed, abs(step.theta) / self.max_turn_rate, 1e-3)
        self._steps.append((step.x / seconds, step.theta / seconds, seconds))
        if self._step_until is None:
            self._next_step()

    def _next_step(self) -> None:
        if self._steps:
            v, w, seconds = self._steps.pop(0)
            self._step_until = self.now() + seconds  # by the robot's clock: it moves in its own time
            self._send(v, w)
        else:
            self._step_until = None
            self._send(0.0, 0.0)

    def stop(self) -> None:
        self._steps, self._step_until = [], None
        self._send(0.0, 0.0)

    def is_moving(self) -> bool:
        return self._v != 0.0 or self._w != 0.0

    def _send(self, v: float, w: float) -> None:
        self._v, self._w = v, w
        V = self._T["geometry_msgs/msg/Vector3"]
        self._cmd.publish(self._T["geometry_msgs/msg/Twist"](linear=V(x=v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=w)))

    def step(self, dt: float) -> None:
        """Let ``dt`` seconds pass at a steady rate, keep the command alive and take what arrived.

        The step ends ``dt`` after the previous one ended (what the caller computed in between
        counts), or at once when the caller is already late; a late caller never makes the
        following steps shorter to catch up.

        Raises
        ------
        NodeUnavailable
            No scan or odometry for ``timeout`` seconds (the robot or the link is gone).
        """
        dt = max(0.0, float(dt))
        wall = time.monotonic()
        self._wake = wall + dt if self._wake is None else max(self._wake + dt, wall)
        time.sleep(max(0.0, self._wake - wall))
        self._take()
        if self._step_until is not None and self.now() >= self._step_until - 1e-9:
            self._next_step()
        if self.is_moving():
            self._send(self._v, self._w)  # a base controller's watchdog stops a robot whose commands stop
        silent = time.monotonic() - self._heard
        if silent > self.timeout:
            raise NodeUnavailable(f"ros2 robot: no {self.node.resolve(self.topics.scan)} or "
                                  f"{self.node.resolve(self.topics.odom)} for {silent:.1f} s "
                                  "(the robot or the connection is gone)")

    def bumped(self) -> bool:
        """Whether a contact started since the last call (the contact topic went from ``False``
        to ``True``; :class:`~seeknav.robot.Bumper`; always False without one)."""
        touched, self._touched = self._touched, False
        return touched


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _rotation(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The 3x3 rotation matrix of a unit quaternion ``(x, y, z, w)``."""
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
