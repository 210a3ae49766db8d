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

Time is the robot's: :meth:`Ros2Robot.now` is the newest scan or odometry stamp plus the
wall time since it arrived, so it runs with simulated time (``seeknav node robot
--realtime``) as with a real robot's clock. :meth:`Ros2Robot.step` sleeps ``dt`` of wall time,
sends the current command again (base controllers stop when commands stop coming) and takes
what arrived; when nothing arrives for ``timeout`` seconds it raises
:class:`~seeknav.nodes.transport.NodeUnavailable`, which a mission reports as its reason.

A walk step (:meth:`Ros2Robot.command_step`) is driven open loop as a wheeled robot drives a
displacement: the velocity that covers it at the robot's speed limits, held for as long as
that takes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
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
from seeknav.robot import CameraFrame, Odometry, RobotKind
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
        Topic names (relative ones resolve in the node's namespace).
    image
        The camera's image topic; ``None`` for a robot without a camera. A name ending in
        ``/compressed`` carries ``sensor_msgs/CompressedImage`` (JPEG or PNG).
    camera_info
        The ``CameraInfo`` topic; ``None``: the one beside the image topic
        (``/camera/image_raw`` -> ``/camera/camera_info``).
    base_frame
        The robot's body frame (``base_link``).
    sensor_qos
        The QoS of the scan, odometry and image subscriptions.
    """

    scan: str = "/scan"
    odom: str = "/odom"
    tf_static: str = "/tf_static"
    cmd_vel: str = "/cmd_vel"
    image: str | None = "/camera/image_raw"
    camera_info: str | None = None
    base_frame: str = "base_link"
    sensor_qos: QosProfile = SENSOR_QOS

    @property
    def info_topic(self) -> str | None:
        if self.image is None:
            return None
        if self.camera_info is not None:
            return self.camera_info
        stem = self.image.removesuffix("/compressed")
        return f"{stem.rsplit('/', 1)[0]}/camera_info"


class Ros2Robot:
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
                 timeout: float = 2.0) -> None:
        for name, value in (("max_speed", max_speed), ("max_turn_rate", max_turn_rate), ("timeout", timeout)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.node, self.topics, self.timeout = node, topics, float(timeout)
        self._kind: RobotKind = kind
        self._spec = laser_spec
        self.max_speed, self.max_turn_rate = float(max_speed), float(max_turn_rate)
        self._T = typestore().types
        qos = topics.sensor_qos
        self._cmd = node.publisher(topics.cmd_vel, "geometry_msgs/msg/Twist")
        self._scans = node.subscription(topics.scan, "sensor_msgs/msg/LaserScan", qos)
        self._odoms = node.subscription(topics.odom, "nav_msgs/msg/Odometry", qos)
        # transient local: the static frames published before this node started come too
        self._statics = node.subscription(topics.tf_static, "tf2_msgs/msg/TFMessage",
                                          QosProfile(durability="transient_local", depth=10), drop_stale=False)
        compressed = topics.image is not None and topics.image.endswith("/compressed")
        self._image_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
        self._images = None if topics.image is None else node.subscription(topics.image, self._image_type, qos)
        self._infos = None if topics.info_topic is None else node.subscription(
            topics.info_topic, "sensor_msgs/msg/CameraInfo", qos)
        self._tf: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}  # child -> (parent, translation, R)
        self._camera: PinholeCamera | None = None
        self._base_T_laser = Pose2()
        self._scan: LaserScan | None = None
        self._frame: CameraFrame | None = None
        self._odom = Odometry(0.0, Pose2())
        self._stamp, self._arrived = 0.0, time.monotonic()  # the robot's clock: newest stamp, when it came
        self._heard = time.monotonic()
        self._v = self._w = 0.0
        self._steps: list[tuple[float, float, float]] = []  # queued (v, w, seconds)
        self._step_left = 0.0

    # -------------------------------------------------------------------- start
    def connect(self, timeout: float = 30.0) -> None:
        """Wait for the robot: a scan, odometry and, with a camera, its ``camera_info`` and a
        frame; then read the laser spec, the laser's and camera's mounting (``/tf_static``;
        identity for a frame with no static transform) and the intrinsics.

        Raises
        ------
        NodeUnavailable
            Something did not arrive within ``timeout`` seconds.
        """
        end = time.monotonic() + timeout
        scan = self._first(self._scans, self.topics.scan, end)
        odom = self._first(self._odoms, self.topics.odom, end)
        info = None if self._infos is None else self._first(self._infos, self.topics.info_topic, end)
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

    @staticmethod
    def _first(sub: Any, topic: str | None, end: float) -> Any:
        item = sub.wait(timeout=max(0.0, end - time.monotonic()))
        if item is None:
            raise NodeUnavailable(f"ros2 robot: nothing on {topic} (is the robot up and the router reachable?)")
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
    def _take(self, first: tuple[Any, Any] | None = None) -> None:
        """Take the newest of what arrived (``first``: the scan and odometry that
        :meth:`connect` waited for)."""
        now = time.monotonic()
        scans, odoms = self._scans.take_all(), self._odoms.take_all()
        if first is not None:
            scans.insert(0, first[0])
            odoms.insert(0, first[1])
        if scans:
            s = scan_from_msg(scans[-1].msg)
            self._scan = self.laser_spec.scan(s.ranges, stamp=s.stamp, frame_id=s.frame_id) \
                if s.ranges.size == self.laser_spec.n_beams else s
            self._clock(s.stamp, now)
        if odoms:
            self._odom = odometry_from_msg(odoms[-1].msg)
            self._clock(self._odom.stamp, now)
        if self._images is not None:
            frames = self._images.take_all()
            if frames and self._camera is not None:
                self._frame = self._frame_of(frames[-1].msg)
        self._read_statics()

    def _clock(self, stamp: float, arrived: float) -> None:
        self._heard = arrived
        if stamp >= self._stamp:
            self._stamp, self._arrived = stamp, arrived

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
        return self._stamp + (time.monotonic() - self._arrived)

    def command_velocity(self, v: float, w: float) -> None:
        self._steps, self._step_left = [], 0.0
        self._send(float(v), float(w))

    def command_step(self, step: Pose2) -> None:
        # the displacement at the speed limits (a turn in place when it does not move)
        seconds = max(abs(step.x) / self.max_speed, abs(step.theta) / self.max_turn_rate, 1e-3)
        self._steps.append((step.x / seconds, step.theta / seconds, seconds))
        if self._step_left <= 0.0:
            self._next_step()

    def _next_step(self) -> None:
        if self._steps:
            v, w, self._step_left = self._steps.pop(0)
            self._send(v, w)
        else:
            self._step_left = 0.0
            self._send(0.0, 0.0)

    def stop(self) -> None:
        self._steps, self._step_left = [], 0.0
        self._send(0.0, 0.0)

    def is_moving(self) -> bool:
        return self._v != 0.0 or self._w != 0.0

    def _send(self, v: float, w: float) -> None:
        self._v, self._w = v, w
        V = self._T["geometry_msgs/msg/Vector3"]
        self._cmd.publish(self._T["geometry_msgs/msg/Twist"](linear=V(x=v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=w)))

    def step(self, dt: float) -> None:
        """Let ``dt`` seconds of wall time pass, keep the command alive and take what arrived.

        Raises
        ------
        NodeUnavailable
            No scan or odometry for ``timeout`` seconds (the robot or the link is gone).
        """
        time.sleep(max(0.0, float(dt)))
        if self._step_left > 0.0:
            self._step_left -= float(dt)
            if self._step_left <= 0.0:
                self._next_step()
        if self.is_moving():
            self._send(self._v, self._w)  # a base controller's watchdog stops a robot whose commands stop
        self._take()
        silent = time.monotonic() - self._heard
        if silent > self.timeout:
            raise NodeUnavailable(f"ros2 robot: no {self.topics.scan} or {self.topics.odom} for {silent:.1f} s "
                                  "(the robot or the connection is gone)")

    def latest_scan(self) -> LaserScan | None:
        scan, self._scan = self._scan, None
        return scan

    def latest_image(self) -> CameraFrame | None:
        frame, self._frame = self._frame, None
        return frame

    def odometry(self) -> Odometry:
        return self._odom


def _rotation(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The 3x3 rotation matrix of a unit quaternion ``(x, y, z, w)``."""
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
