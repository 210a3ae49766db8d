"""ROS 2 bags (rosbag2, ``sqlite3`` or ``mcap`` storage) of seeknav's seam types, via ``rosbags``.

:class:`Ros2BagWriter` writes seeknav objects as standard ROS 2 messages; :class:`Ros2BagReader`
(and its shortcut :func:`read_ros2_bag`) reads them back, from bags written here or recorded
with ``ros2 bag record``. The types map as follows:

=====================================  ==============================================================
ROS 2 message type                     seeknav type
=====================================  ==============================================================
``sensor_msgs/msg/LaserScan``          :class:`~seeknav.sensors.laser.LaserScan` (ranges as float32;
                                       NaN and inf survive; intensities are not kept)
``nav_msgs/msg/Odometry``              :class:`~seeknav.robot.Odometry` (``odom_T_base`` from the
                                       pose and its yaw, ``v = twist.linear.x``,
                                       ``w = twist.angular.z``)
``sensor_msgs/msg/Image``              :class:`~seeknav.robot.CameraFrame` (written ``mono8``; read
                                       from ``mono8``/``8UC1``, and ``rgb8``/``bgr8``/``rgba8``/``bgra8``
                                       converted to gray)
``sensor_msgs/msg/CameraInfo``         the :class:`~seeknav.sensors.camera.PinholeCamera` of a
                                       ``CameraFrame`` (``K``; written as ``plumb_bob`` with zero
                                       distortion)
``tf2_msgs/msg/TFMessage``             :class:`StampedTransform`, one per ``TransformStamped``
                                       (``/tf``; ``/tf_static`` is written with the transient-local
                                       QoS that ``ros2 bag play`` needs to latch it)
``geometry_msgs/msg/PoseStamped``      :class:`StampedPose`
``nav_msgs/msg/OccupancyGrid``         :class:`StampedGrid`: a :class:`~seeknav.slam.grid.OccupancyGrid`
                                       and the exact ROS values (-1 unknown, 0..100; row-major, rows
                                       growing with y from the origin, as ROS stores them)
``nav_msgs/msg/Path``                  :class:`StampedPath`: a list of :class:`~seeknav.geometry.Pose2`
``vision_msgs/msg/Detection2DArray``   :class:`StampedDetections`: :class:`BoxDetection` boxes in
                                       pixels with a class and a score
=====================================  ==============================================================

``vision_msgs`` is not in ``rosbags``' ROS 2 typestores; its Detection2D types are registered
from their ``.msg`` definitions (vision_msgs 4.x, the layout of ROS 2 Humble, Jazzy and later:
``bbox.center.position.x``, ``results[i].hypothesis.class_id``) with
:func:`rosbags.typesys.get_types_from_msg`; their RIHS01 type hash equals the one that rosidl
generates for the real package (tests/io/test_ros2bag_maps.py checks it). The definitions are
stored in the bag, so
``ros2 bag play`` and ``ros2 topic echo`` users with ``ros-<distro>-vision-msgs`` installed
read them as the real messages, and any ``rosbags`` reader decodes them without seeknav.

Planar poses (:class:`~seeknav.geometry.Pose2`) become 3D poses with a yaw-only quaternion
(:meth:`~seeknav.geometry.Pose2.as_quaternion`) and ``z`` (0 unless given); reading keeps ``x``,
``y`` and the yaw only. Frames follow REP 103/105.

Time: seeknav stamps are float seconds; ROS stamps are ``(sec, nanosec)`` and bag timestamps
are integer nanoseconds. The writer stamps every message in the bag with its header stamp, and
the reader yields messages in bag-timestamp order.

Failure is explicit: a path that is not a ROS 2 bag, or a message that cannot be decoded or
does not make a valid seeknav object, raises :class:`~seeknav.errors.BadInput` naming the
file (and the topic as ``field``). A writer never leaves a half-written bag at its path: it
writes into a temporary folder beside it and renames that into place on a successful close.

Examples
--------
>>> import tempfile, pathlib
>>> from seeknav.sensors.laser import HOKUYO_URG04LX
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> with Ros2BagWriter(folder / "run") as bag:
...     bag.write_scan("/scan", HOKUYO_URG04LX.scan([1.0] * 682, stamp=0.1))
>>> [type(m).__name__ for m in read_ros2_bag(folder / "run")]
['LaserScan']
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.robot import CameraFrame, Odometry
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan

if TYPE_CHECKING:
    from seeknav.slam.grid import OccupancyGrid
    from rosbags.interfaces import Connection
    from rosbags.typesys.store import Typestore

__all__ = [
    "Ros2BagWriter",
    "Ros2BagReader",
    "read_ros2_bag",
    "stamp_to_ns",
    "BagTopic",
    "BagRecord",
    "StampedTransform",
    "StampedPose",
    "StampedGrid",
    "StampedPath",
    "StampedDetections",
    "BoxDetection",
    "LASER_SCAN",
    "ODOMETRY",
    "IMAGE",
    "CAMERA_INFO",
    "TF_MESSAGE",
    "POSE_STAMPED",
    "OCCUPANCY_GRID",
    "PATH",
    "DETECTION_2D_ARRAY",
]

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
PATH = "nav_msgs/msg/Path"
DETECTION_2D_ARRAY = "vision_msgs/msg/Detection2DArray"

Storage = Literal["sqlite3", "mcap"]

_NS_PER_S = 1_000_000_000
_INT32_MAX = 2**31 - 1
_FALLBACK_HFOV_DEG = 60.0
# Channels and the (R, G, B) channel positions of the image encodings the reader accepts.
_ENCODINGS: dict[str, tuple[int, tuple[int, int, int] | None]] = {
    "mono8": (1, None),
    "8UC1": (1, None),
    "rgb8": (3, (0, 1, 2)),
    "bgr8": (3, (2, 1, 0)),
    "rgba8": (4, (0, 1, 2)),
    "bgra8": (4, (2, 1, 0)),
}


# --------------------------------------------------------------------------- value types
@dataclass(frozen=True, slots=True)
class StampedTransform:
    """One ``geometry_msgs/TransformStamped`` as a planar transform ``parent_T_child``.

    Parameters
    ----------
    stamp
        Time, seconds.
    parent, child
        Frame ids: the header's ``frame_id`` and the ``child_frame_id``.
    parent_T_child
        The planar part of the transform (x, y in metres, yaw in radians).
    z
        Height of the child frame in the parent frame, metres.
    static
        True for a transform from ``/tf_static``.
    """

    stamp: float
    parent: str
    child: str
    parent_T_child: Pose2
    z: float = 0.0
    static: bool = False


@dataclass(frozen=True, slots=True)
class StampedPose:
    """One ``geometry_msgs/PoseStamped`` as a planar pose ``frame_T_pose``.

    Parameters
    ----------
    stamp
        Time, seconds.
    frame_id
        The frame the pose is given in (``map`` by default when written).
    pose
        Position (metres) and yaw (radians) in ``frame_id``.
    z
        Height, metres.
    """

    stamp: float
    frame_id: str
    pose: Pose2
    z: float = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class StampedGrid:
    """One ``nav_msgs/OccupancyGrid`` as read from a bag.

    Parameters
    ----------
    stamp
        Time, seconds.
    frame_id
        The frame the grid lies in (``map``).
    grid
        The map as seeknav's log-odds grid (``resolution`` in metres, ``origin`` the map
        position of the outer corner of cell ``(0, 0)``), made by
        :meth:`~seeknav.slam.grid.OccupancyGrid.from_occupancy`. A grid clamps its log-odds
        and holds "unknown" as log-odds 0, so ROS values at the extremes (0, 100) come back from
        ``grid.to_occupancy()`` as about 2 and 98, and 50 as unknown; grids that seeknav wrote
        come back equal.
    values
        ``(rows, cols)`` int8: the ROS values exactly as stored (-1 unknown, 0..100), row 0 at
        the origin, rows growing with y.
    """

    stamp: float
    frame_id: str
    grid: OccupancyGrid
    values: NDArray[np.int8]


@dataclass(frozen=True, slots=True)
class StampedPath:
    """One ``nav_msgs/Path`` as planar poses.

    Parameters
    ----------
    stamp
        Time of the path (its header), seconds.
    frame_id
        The frame of the path (``map``).
    poses
        The path's poses in order (x, y in metres, yaw in radians; heights dropped).
    stamps
        The stamp of each pose, seconds.
    """

    stamp: float
    frame_id: str
    poses: list[Pose2]
    stamps: list[float]


@dataclass(frozen=True, slots=True)
class BoxDetection:
    """One ``vision_msgs/Detection2D``: a box in image pixels, its class and score.

    Pixel coordinates ``(u, v)`` have pixel centres at integers, as in
    :class:`~seeknav.sensors.camera.PinholeCamera` and OpenCV (and ROS ``image_geometry``).

    Parameters
    ----------
    center
        ``(u, v)`` of the box centre, pixels.
    size
        ``(width, height)`` of the box, pixels (``size_x``, ``size_y``).
    theta
        Rotation of the box about its centre, radians (0: axis-aligned).
    class_id
        The object's name (the hypothesis' ``class_id``).
    score
        The detector's score (the hypothesis' ``score``; for seeknav's feature recognizers,
        the number of two-way matches).
    id
        The detection's id (``Detection2D.id``; empty when there is none).
    """

    center: tuple[float, float]
    size: tuple[float, float]
    theta: float = 0.0
    class_id: str = ""
    score: float = 0.0
    id: str = ""

    @classmethod
    def from_outline(cls, outline: Any, *, class_id: str = "", score: float = 0.0, id: str = "") -> "BoxDetection":
        """The axis-aligned box around an ``(N, 2)`` pixel outline (e.g. a recognizer's four corners).

        Raises
        ------
        BadInput
            The outline is empty or not finite.
        """
        pts = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
        if pts.size == 0 or not np.all(np.isfinite(pts)):
            raise BadInput("a detection outline must be finite (N, 2) pixel coordinates", field="outline")
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, size = (lo + hi) / 2.0, hi - lo
        return cls((float(centre[0]), float(centre[1])), (float(size[0]), float(size[1])), 0.0, str(class_id),
                   float(score), str(id))


@dataclass(frozen=True, slots=True)
class StampedDetections:
    """One ``vision_msgs/Detection2DArray``: the detections in one camera frame.

    Parameters
    ----------
    stamp
        Time of the frame the detections were made in, seconds.
    frame_id
        The camera's frame.
    detections
        The boxes (the first hypothesis of each ``Detection2D``).
    """

    stamp: float
    frame_id: str
    detections: list[BoxDetection]


class BagTopic(NamedTuple):
    """A topic of a bag: its name, its ROS 2 message type and how many messages it holds."""

    name: str
    msgtype: str
    count: int


class BagRecord(NamedTuple):
    """One decoded message: its topic, its bag timestamp (nanoseconds) and its seeknav value."""

    topic: str
    timestamp_ns: int
    value: (LaserScan | Odometry | CameraFrame | StampedTransform | StampedPose | StampedGrid | StampedPath
            | StampedDetections)


# --------------------------------------------------------------------------- shared helpers
# vision_msgs 4.x (ROS 2 Humble and later), field for field as in ros-perception/vision_msgs'
# msg/*.msg (comments dropped); a field out of order would serialize into nonsense for ROS users.
_VISION_MSGS = {
    "vision_msgs/msg/Point2D": "float64 x\nfloat64 y\n",
    "vision_msgs/msg/Pose2D": "vision_msgs/Point2D position\nfloat64 theta\n",
    "vision_msgs/msg/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/Detection2D": (
        "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox2D bbox\nstring id\n"
    ),
    "vision_msgs/msg/Detection2DArray": "std_msgs/Header header\nvision_msgs/Detection2D[] detections\n",
}


@lru_cache(maxsize=1)
def _typestore() -> "Typestore":
    """The ROS 2 Jazzy (current LTS) typestore plus vision_msgs' Detection2D types.

    The message types used here are the same in every ROS 2 distro from Humble on. The
    vision_msgs types are registered from :data:`_VISION_MSGS` unless the store has them.
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    missing: dict[str, Any] = {}
    for name, text in _VISION_MSGS.items():
        if name not in store.types:
            missing.update(get_types_from_msg(text, name))
    if missing:
        store.register(missing)
    return store


@lru_cache(maxsize=1)
def _static_tf_qos() -> list[Any]:
    """The offered QoS of a ``/tf_static`` publisher: reliable and transient-local (latched).

    History and depth are ``unknown``/0 and the durations "infinite" (Humble's spelling), as
    ``ros2 bag record`` stores them and ``rosbags`` itself writes for latched topics.
    """
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    infinite = QosTime(2147483647, 4294967295)
    return [
        Qos(
            QosHistory.UNKNOWN,
            0,
            QosReliability.RELIABLE,
            QosDurability.TRANSIENT_LOCAL,
            infinite,
            infinite,
            QosLiveliness.AUTOMATIC,
            infinite,
            avoid_ros_namespace_conventions=False,
        )
    ]


def stamp_to_ns(stamp: float, *, what: str) -> int:
    """Seconds to integer nanoseconds, exactly for the fractional part; ``[0, 2**31)`` seconds only."""
    value = float(stamp)
    if not math.isfinite(value) or value < 0.0:
        raise BadInput(f"the stamp must be finite and >= 0 s, got {stamp!r}", field=f"{what}.stamp")
    sec = math.floor(value)
    nsec = round((value - sec) * _NS_PER_S)
    if nsec >= _NS_PER_S:
        sec, nsec = sec + 1, nsec - _NS_PER_S
    if sec > _INT32_MAX:
        raise BadInput(
            f"the stamp {stamp!r} s does not fit ROS 2 time (int32 seconds)", field=f"{what}.stamp"
        )
    return sec * _NS_PER_S + nsec


def _time_from_msg(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _check_topic(topic: str) -> str:
    if not isinstance(topic, str) or not topic.startswith("/") or len(topic) < 2:
        raise BadInput(
            f"a topic must be an absolute ROS 2 name such as '/scan', got {topic!r}", field="topic"
        )
    return topic


# --------------------------------------------------------------------------- the writer
class Ros2BagWriter:
    """Write seeknav objects into a new ROS 2 bag, atomically.

    Use it as a context manager; each ``write_*`` call serializes one message (CDR) and adds
    its topic to the bag on first use. The bag timestamp of every message equals its header
    stamp. The bag is written into a hidden temporary folder beside ``path`` and renamed to
    ``path`` when the ``with`` block ends normally; when it ends with an exception nothing is
    left behind and an existing bag at ``path`` is untouched.

    Parameters
    ----------
    path
        The bag folder to create (its parent folders are created as needed).
    storage
        ``"sqlite3"`` (``.db3``, the default) or ``"mcap"``.
    overwrite
        Replace an existing file or folder at ``path`` (only at the end, on success).
        Without it an existing ``path`` raises :class:`~seeknav.errors.BadInput`.
    version
        The rosbag2 metadata version, 9 (Jazzy and later; the default) or 8 (Iron).

    Raises
    ------
    BadInput
        ``path`` exists and ``overwrite`` is false; a message field that ROS 2 cannot hold
        (a negative or non-finite stamp, a relative topic name); a topic reused with another
        message type.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from seeknav.geometry import Pose2
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tf"
    >>> with Ros2BagWriter(path, storage="mcap") as bag:
    ...     bag.write_tf_static(0.0, "base_link", "laser", Pose2(0.1, 0.0, 0.0), z=0.3)
    >>> sorted(p.suffix for p in path.iterdir())
    ['.mcap', '.yaml']
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        storage: Storage = "sqlite3",
        overwrite: bool = False,
        version: Literal[8, 9] = 9,
    ) -> None:
        if storage not in ("sqlite3", "mcap"):
            raise BadInput(f"unknown bag storage {storage!r} (expected 'sqlite3' or 'mcap')", field="storage")
        if version not in (8, 9):
            raise BadInput(f"unsupported rosbag2 version {version!r} (expected 8 or 9)", field="version")
        self.path = Path(path)
        self.storage: Storage = storage
        self.overwrite = bool(overwrite)
        self.version = version
        self._writer: Any = None
        self._tmpdir: Path | None = None
        self._connections: dict[str, "Connection"] = {}
        self._counts: dict[str, int] = {}
        self._done = False

    # ----------------------------------------------------------------- lifecycle
    def __enter__(self) -> "Ros2BagWriter":
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> Literal[False]:
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close` (or :meth:`abort`)."""
        return self._writer is not None

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, by topic."""
        return dict(self._counts)

    def open(self) -> None:
        """Start the bag in a temporary folder beside ``path``.

        Raises
        ------
        BadInput
            ``path`` exists and ``overwrite`` is false.
        RuntimeError
            The writer is open already or was closed (a writer writes one bag).
        """
        if self._writer is not None or self._done:
            raise RuntimeError("a Ros2BagWriter writes one bag: it is open already or was closed")
        self._refuse_existing()
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmpdir = Path(
            tempfile.mkdtemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        )
        plugin = StoragePlugin.SQLITE3 if self.storage == "sqlite3" else StoragePlugin.MCAP
        writer = Writer(self._tmpdir / self.path.name, version=self.version, storage_plugin=plugin)
        try:
            writer.open()
        except BaseException:
            self._remove_tmpdir()
            raise
        self._writer = writer

    def close(self) -> None:
        """Finish the bag (index and ``metadata.yaml``) and rename it to ``path``.

        Raises
        ------
        BadInput
            ``path`` appeared meanwhile and ``overwrite`` is false (the new bag is discarded).
        """
        writer = self._require_open()
        staged = self._tmpdir / self.path.name  # type: ignore[operator]
        try:
            writer.close()
            self._writer = None
            self._refuse_existing()
            self._move_into_place(staged)
        except BaseException:
            self.abort()
            raise
        self._remove_tmpdir()
        self._done = True

    def abort(self) -> None:
        """Drop the bag being written; ``path`` stays as it was."""
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.abort()
            except Exception:  # noqa: BLE001 - the folder is removed below anyway
                pass
        self._remove_tmpdir()
        self._done = True

    # ----------------------------------------------------------------- message writers
    def write_scan(
        self,
        topic: str,
        scan: LaserScan,
        *,
        time_increment: float = 0.0,
        scan_time: float = 0.0,
    ) -> None:
        """Write a ``sensor_msgs/msg/LaserScan``.

        Parameters
        ----------
        topic
            Absolute topic name, e.g. ``/scan``.
        scan
            The scan; its ``stamp`` and ``frame_id`` go into the header, its ranges (metres,
            NaN and inf included) are stored as float32.
        time_increment, scan_time
            Seconds between beams and between scans (0 when unknown, as in many drivers).
        """
        if not isinstance(scan, LaserScan):
            raise TypeError(f"write_scan needs a LaserScan, got {type(scan).__name__}")
        T = _typestore().types
        ns = stamp_to_ns(scan.stamp, what="scan")
        msg = T[LASER_SCAN](
            header=self._header(ns, scan.frame_id),
            angle_min=float(scan.angle_min),
            angle_max=float(scan.angle_max),
            angle_increment=float(scan.angle_increment),
            time_increment=float(time_increment),
            scan_time=float(scan_time),
            range_min=float(scan.range_min),
            range_max=float(scan.range_max),
            ranges=np.asarray(scan.ranges, dtype=np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )
        self._write(topic, LASER_SCAN, msg, ns)

    def write_odometry(
        self,
        topic: str,
        odom: Odometry,
        *,
        frame_id: str = "odom",
        child_frame_id: str = "base_link",
    ) -> None:
        """Write a ``nav_msgs/msg/Odometry``.

        The pose is ``odom.odom_T_base`` (yaw quaternion, ``z = 0``) in ``frame_id``; the twist,
        in ``child_frame_id``, has ``linear.x = v`` (m/s) and ``angular.z = w`` (rad/s). The
        covariances are all zero (unknown).
        """
        if not isinstance(odom, Odometry):
            raise TypeError(f"write_odometry needs an Odometry, got {type(odom).__name__}")
        T = _typestore().types
        ns = stamp_to_ns(odom.stamp, what="odometry")
        twist = T["geometry_msgs/msg/Twist"](
            linear=T["geometry_msgs/msg/Vector3"](x=float(odom.v), y=0.0, z=0.0),
            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(odom.w)),
        )
        msg = T[ODOMETRY](
            header=self._header(ns, frame_id),
            child_frame_id=child_frame_id,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self._pose(odom.odom_T_base, 0.0), covariance=np.zeros(36)
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )
        self._write(topic, ODOMETRY, msg, ns)

    def write_image(self, topic: str, frame: CameraFrame) -> None:
        """Write a ``sensor_msgs/msg/Image``, encoding ``mono8`` (rows of ``width`` bytes)."""
        if not isinstance(frame, CameraFrame):
            raise TypeError(f"write_image needs a CameraFrame, got {type(frame).__name__}")
        image = np.ascontiguousarray(frame.image, dtype=np.uint8)
        height, width = image.shape
        ns = stamp_to_ns(frame.stamp, what="image")
        msg = _typestore().types[IMAGE](
            header=self._header(ns, frame.frame_id),
            height=height,
            width=width,
            encoding="mono8",
            is_bigendian=0,
            step=width,
            data=image.reshape(-1),
        )
        self._write(topic, IMAGE, msg, ns)

    def write_camera_info(self, topic: str, frame: CameraFrame) -> None:
        """Write the ``sensor_msgs/msg/CameraInfo`` of ``frame.camera``.

        ``K`` is the camera's intrinsic matrix, ``P = [K | 0]``, ``R = I``, distortion
        ``plumb_bob`` with five zero coefficients; the stamp and frame are the frame's. Put it
        on the ``camera_info`` topic beside the image topic (``/camera/image_raw`` ->
        ``/camera/camera_info``) so that the reader pairs them.
        """
        if not isinstance(frame, CameraFrame):
            raise TypeError(f"write_camera_info needs a CameraFrame, got {type(frame).__name__}")
        T = _typestore().types
        cam = frame.camera
        K = cam.K
        P = np.hstack((K, np.zeros((3, 1))))
        ns = stamp_to_ns(frame.stamp, what="camera_info")
        msg = T[CAMERA_INFO](
            header=self._header(ns, frame.frame_id),
            height=int(cam.height),
            width=int(cam.width),
            distortion_model="plumb_bob",
            d=np.zeros(5),
            k=K.reshape(-1).astype(np.float64),
            r=np.eye(3).reshape(-1),
            p=P.reshape(-1).astype(np.float64),
            binning_x=0,
            binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](
                x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
            ),
        )
        self._write(topic, CAMERA_INFO, msg, ns)

    def write_tf(
        self,
        stamp: float,
        parent: str,
        child: str,
        pose: Pose2,
        *,
        z: float = 0.0,
        topic: str = "/tf",
    ) -> None:
        """Write a ``tf2_msgs/msg/TFMessage`` holding one transform ``parent_T_child``.

        Parameters
        ----------
        stamp
            Time, seconds.
        parent, child
            Frame ids (``frame_id`` and ``child_frame_id``), e.g. ``odom`` and ``base_link``.
        pose
            The planar transform ``parent_T_child``.
        z
            Height of ``child`` in ``parent``, metres.
        topic
            ``/tf`` by default.
        """
        self._write_tf(stamp, parent, child, pose, z=z, topic=topic, qos=())

    def write_tf_static(
        self,
        stamp: float,
        parent: str,
        child: str,
        pose: Pose2,
        *,
        z: float = 0.0,
        topic: str = "/tf_static",
    ) -> None:
        """Like :meth:`write_tf`, on ``/tf_static`` with the transient-local (latched) offered QoS."""
        self._write_tf(stamp, parent, child, pose, z=z, topic=topic, qos=_static_tf_qos())

    def write_pose(
        self,
        topic: str,
        stamp: float,
        pose: Pose2,
        *,
        frame_id: str = "map",
        z: float = 0.0,
    ) -> None:
        """Write a ``PoseStamped``: ``pose`` (yaw quaternion, height ``z``) in ``frame_id``."""
        if not isinstance(pose, Pose2):
            raise TypeError(f"write_pose needs a Pose2, got {type(pose).__name__}")
        ns = stamp_to_ns(stamp, what="pose")
        msg = _typestore().types[POSE_STAMPED](header=self._header(ns, frame_id), pose=self._pose(pose, z))
        self._write(topic, POSE_STAMPED, msg, ns)

    def write_occupancy_grid(self, topic: str, stamp: float, grid: Any, *, frame_id: str = "map") -> None:
        """Write a ``nav_msgs/msg/OccupancyGrid``.

        Parameters
        ----------
        topic
            Absolute topic name, e.g. ``/map``.
        stamp
            Time, seconds (the header stamp and ``info.map_load_time``).
        grid
            A grid with ``to_occupancy()`` (``(rows, cols)`` ROS values: -1 unknown, 0..100,
            row 0 at the origin, rows growing with y), ``resolution`` (metres) and ``origin``
            (``(x, y)`` of the outer corner of cell ``(0, 0)``, metres), such as
            :class:`seeknav.slam.grid.OccupancyGrid`.
        frame_id
            The map frame.

        Notes
        -----
        ``info.width`` is the number of columns, ``info.height`` of rows; ``data`` is the
        values row by row from the origin (ROS order, no flip); ``info.origin`` is the origin
        at ``z = 0`` with no rotation. ROS stores the resolution as float32.

        Raises
        ------
        BadInput
            The values are not a non-empty 2-D array in -1..100, or the resolution or origin
            is not finite and positive.
        """
        if not all(hasattr(grid, name) for name in ("to_occupancy", "resolution", "origin")):
            raise TypeError(f"write_occupancy_grid needs an occupancy grid, got {type(grid).__name__}")
        values = np.asarray(grid.to_occupancy())
        if values.ndim != 2 or values.size == 0:
            raise BadInput(f"an occupancy grid is a non-empty (rows, cols) array, got shape {values.shape}",
                           source=self.path, field=f"{topic}.data")
        if values.min() < -1 or values.max() > 100:
            raise BadInput("occupancy values must be -1 (unknown) or 0..100", source=self.path, field=f"{topic}.data")
        resolution = float(grid.resolution)
        x0, y0 = (float(v) for v in tuple(grid.origin)[:2])
        if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(x0) and math.isfinite(y0)):
            raise BadInput(f"the resolution ({resolution}) must be > 0 and the origin ({x0}, {y0}) finite",
                           source=self.path, field=f"{topic}.info")
        rows, cols = values.shape
        T = _typestore().types
        ns = stamp_to_ns(stamp, what="occupancy_grid")
        header = self._header(ns, frame_id)
        info = T["nav_msgs/msg/MapMetaData"](
            map_load_time=header.stamp,
            resolution=resolution,
            width=cols,
            height=rows,
            origin=self._pose(Pose2(x0, y0, 0.0), 0.0),
        )
        msg = T[OCCUPANCY_GRID](header=header, info=info, data=values.astype(np.int8).reshape(-1))
        self._write(topic, OCCUPANCY_GRID, msg, ns)

    def write_path(
        self,
        topic: str,
        stamp: float,
        poses: Iterable[Pose2],
        *,
        frame_id: str = "map",
        stamps: Iterable[float] | None = None,
        z: float = 0.0,
    ) -> None:
        """Write a ``nav_msgs/msg/Path``: ``poses`` in ``frame_id``, each a ``PoseStamped``.

        Parameters
        ----------
        topic
            Absolute topic name, e.g. ``/trajectory`` or ``/plan``.
        stamp
            Time of the path, seconds.
        poses
            The poses in order (yaw quaternions at height ``z``).
        frame_id
            The frame of the path and of every pose.
        stamps
            The stamp of each pose, seconds (a trajectory's times); default: ``stamp`` for all.

        Raises
        ------
        BadInput
            ``stamps`` and ``poses`` differ in length, or a stamp is negative or not finite.
        """
        poses = list(poses)
        for pose in poses:
            if not isinstance(pose, Pose2):
                raise TypeError(f"write_path needs Pose2 poses, got {type(pose).__name__}")
        ns = stamp_to_ns(stamp, what="path")
        pose_ns = [ns] * len(poses) if stamps is None else [stamp_to_ns(t, what="path.poses") for t in stamps]
        if len(pose_ns) != len(poses):
            raise BadInput(f"{len(pose_ns)} stamps for {len(poses)} poses", source=self.path, field=f"{topic}.poses")
        T = _typestore().types
        items = [
            T[POSE_STAMPED](header=self._header(t, frame_id), pose=self._pose(pose, z))
            for pose, t in zip(poses, pose_ns)
        ]
        self._write(topic, PATH, T[PATH](header=self._header(ns, frame_id), poses=items), ns)

    def write_detections(
        self,
        topic: str,
        stamp: float,
        detections: Iterable[Any],
        *,
        frame_id: str = "camera",
    ) -> None:
        """Write a ``vision_msgs/msg/Detection2DArray`` (see the module notes on vision_msgs).

        Parameters
        ----------
        topic
            Absolute topic name, e.g. ``/camera/detections``.
        stamp
            Time of the camera frame the detections were made in, seconds.
        detections
            :class:`BoxDetection` values, or anything with an ``outline`` (``(N, 2)`` pixels,
            e.g. :class:`seeknav.vision.recognition.Detection` or
            :class:`seeknav.io.foxglove.ImageDetection`), made into the axis-aligned box around
            it with its ``label`` (or ``name``) as the class and its ``score``; those whose
            outline is ``None`` are skipped.
        frame_id
            The camera's frame.

        Notes
        -----
        Each ``Detection2D`` has the array's header, one hypothesis (``class_id``, ``score``)
        whose 3D pose is unknown (identity, zero covariance), the box, and ``id``.
        """
        boxes = []
        for det in detections:
            if not isinstance(det, BoxDetection):
                outline = getattr(det, "outline", None)
                if outline is None:
                    continue
                label = getattr(det, "label", None) or getattr(det, "name", None) or ""
                det = BoxDetection.from_outline(outline, class_id=str(label), score=float(getattr(det, "score", 0.0)))
            boxes.append(det)
        T = _typestore().types
        ns = stamp_to_ns(stamp, what="detections")
        header = self._header(ns, frame_id)
        unknown_pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self._pose(Pose2(), 0.0), covariance=np.zeros(36)
        )
        items = []
        for box in boxes:
            bbox = T["vision_msgs/msg/BoundingBox2D"](
                center=T["vision_msgs/msg/Pose2D"](
                    position=T["vision_msgs/msg/Point2D"](x=float(box.center[0]), y=float(box.center[1])),
                    theta=float(box.theta),
                ),
                size_x=float(box.size[0]),
                size_y=float(box.size[1]),
            )
            hypothesis = T["vision_msgs/msg/ObjectHypothesisWithPose"](
                hypothesis=T["vision_msgs/msg/ObjectHypothesis"](class_id=box.class_id, score=float(box.score)),
                pose=unknown_pose,
            )
            items.append(T["vision_msgs/msg/Detection2D"](header=header, results=[hypothesis], bbox=bbox, id=box.id))
        msg = T[DETECTION_2D_ARRAY](header=header, detections=items)
        self._write(topic, DETECTION_2D_ARRAY, msg, ns)

    # ----------------------------------------------------------------- internals
    def _write_tf(
        self, stamp: float, parent: str, child: str, pose: Pose2, *, z: float, topic: str, qos: Any
    ) -> None:
        if not isinstance(pose, Pose2):
            raise TypeError(f"write_tf needs a Pose2, got {type(pose).__name__}")
        T = _typestore().types
        ns = stamp_to_ns(stamp, what="tf")
        qx, qy, qz, qw = pose.as_quaternion()
        transform = T["geometry_msgs/msg/TransformStamped"](
            header=self._header(ns, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=pose.x, y=pose.y, z=float(z)),
                rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )
        self._write(topic, TF_MESSAGE, T[TF_MESSAGE](transforms=[transform]), ns, qos=qos)

    @staticmethod
    def _header(ns: int, frame_id: str) -> Any:
        T = _typestore().types
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // _NS_PER_S, nanosec=ns % _NS_PER_S)
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=str(frame_id))

    @staticmethod
    def _pose(pose: Pose2, z: float) -> Any:
        T = _typestore().types
        qx, qy, qz, qw = pose.as_quaternion()
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=pose.x, y=pose.y, z=float(z)),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def _require_open(self) -> Any:
        if self._writer is None:
            raise RuntimeError("the Ros2BagWriter is not open: use it in a 'with' block")
        return self._writer

    def _write(self, topic: str, msgtype: str, msg: Any, ns: int, *, qos: Any = ()) -> None:
        writer = self._require_open()
        _check_topic(topic)
        connection = self._connections.get(topic)
        if connection is None:
            connection = writer.add_connection(
                topic, msgtype, typestore=_typestore(), offered_qos_profiles=list(qos)
            )
            self._connections[topic] = connection
            self._counts[topic] = 0
        elif connection.msgtype != msgtype:
            raise BadInput(
                f"topic {topic} already carries {connection.msgtype}, cannot write a {msgtype}",
                source=self.path,
                field=topic,
            )
        writer.write(connection, ns, _typestore().serialize_cdr(msg, msgtype))
        self._counts[topic] += 1

    def _refuse_existing(self) -> None:
        if (self.path.exists() or self.path.is_symlink()) and not self.overwrite:
            raise BadInput("exists already; pass overwrite=True to replace it", source=self.path)

    def _move_into_place(self, staged: Path) -> None:
        """Rename ``staged`` to ``path``, moving an old ``path`` aside first and restoring it on failure."""
        assert self._tmpdir is not None
        previous: Path | None = None
        if self.path.exists() or self.path.is_symlink():
            previous = self._tmpdir / ".previous"
            os.replace(self.path, previous)
        try:
            os.replace(staged, self.path)
        except BaseException:
            if previous is not None:
                os.replace(previous, self.path)
            raise

    def _remove_tmpdir(self) -> None:
        tmpdir, self._tmpdir = self._tmpdir, None
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)


# --------------------------------------------------------------------------- the reader
def _camera_from_info(info: Any) -> PinholeCamera | None:
    """The pinhole camera of a ``CameraInfo``, or ``None`` for an uncalibrated one (``K`` zero)."""
    k = np.asarray(info.k, dtype=float).reshape(-1)
    width, height = int(info.width), int(info.height)
    if k.size != 9 or not np.all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0 or width < 1 or height < 1:
        return None
    return PinholeCamera(width=width, height=height, fx=k[0], fy=k[4], cx=k[2], cy=k[5], name="camera_info")


def _image_from_msg(msg: Any) -> NDArray[np.uint8]:
    """The ``(rows, cols)`` uint8 gray image of a ``sensor_msgs/Image``."""
    encoding = str(msg.encoding)
    if encoding not in _ENCODINGS:
        raise ValueError(f"unsupported image encoding {encoding!r} (expected one of {', '.join(_ENCODINGS)})")
    channels, rgb = _ENCODINGS[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height < 1 or width < 1:
        raise ValueError(f"empty image ({width}x{height})")
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if step < width * channels or data.size < step * height:
        raise ValueError(
            f"image data of {data.size} bytes does not hold {height} rows of step {step} "
            f"for {width} {encoding} pixels"
        )
    rows = data[: step * height].reshape(height, step)
    pixels = rows[:, : width * channels].reshape(height, width, channels)
    if rgb is None:
        return pixels[:, :, 0].copy()
    r, g, b = (pixels[:, :, i].astype(np.float32) for i in rgb)
    # ITU-R BT.601 luma, as OpenCV's RGB2GRAY.
    return np.clip(np.rint(0.299 * r + 0.587 * g + 0.114 * b), 0, 255).astype(np.uint8)


def _scan_from_msg(msg: Any) -> LaserScan:
    return LaserScan(
        ranges=np.asarray(msg.ranges, dtype=np.float64),
        angle_min=float(msg.angle_min),
        angle_increment=float(msg.angle_increment),
        range_min=float(msg.range_min),
        range_max=float(msg.range_max),
        stamp=_time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
    )


def _pose_from_msg(pose: Any) -> Pose2:
    p, q = pose.position, pose.orientation
    return Pose2.from_quaternion(p.x, p.y, q.x, q.y, q.z, q.w)


def _odometry_from_msg(msg: Any) -> Odometry:
    twist = msg.twist.twist
    return Odometry(
        stamp=_time_from_msg(msg.header.stamp),
        odom_T_base=_pose_from_msg(msg.pose.pose),
        v=float(twist.linear.x),
        w=float(twist.angular.z),
    )


def _transforms_from_msg(msg: Any, *, static: bool) -> list[StampedTransform]:
    out = []
    for ts in msg.transforms:
        t, q = ts.transform.translation, ts.transform.rotation
        out.append(
            StampedTransform(
                stamp=_time_from_msg(ts.header.stamp),
                parent=str(ts.header.frame_id),
                child=str(ts.child_frame_id),
                parent_T_child=Pose2.from_quaternion(t.x, t.y, q.x, q.y, q.z, q.w),
                z=float(t.z),
                static=static,
            )
        )
    return out


def _camera_info_topic_for(image_topic: str) -> str:
    """The ``camera_info`` topic beside an image topic (image_transport's convention)."""
    namespace = image_topic.rsplit("/", 1)[0]
    return f"{namespace}/camera_info"


def _stamped_pose_from_msg(msg: Any) -> StampedPose:
    return StampedPose(
        stamp=_time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        pose=_pose_from_msg(msg.pose),
        z=float(msg.pose.position.z),
    )


def _float32_decimal(value: float) -> float:
    """A float32 field as the shortest decimal that rounds to it (0.05 stored as float32 reads 0.05)."""
    return float(str(np.float32(value)))


def _grid_from_msg(msg: Any) -> StampedGrid:
    info = msg.info
    rows, cols = int(info.height), int(info.width)
    data = np.asarray(msg.data, dtype=np.int8).reshape(-1)
    if rows < 1 or cols < 1 or data.size != rows * cols:
        raise ValueError(f"{data.size} cells of data for a {cols}x{rows} (width x height) grid")
    resolution = _float32_decimal(info.resolution)
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"the resolution must be > 0, got {resolution}")
    origin = _pose_from_msg(info.origin)
    if abs(origin.theta) > 1e-6:
        raise ValueError(f"a rotated map origin (yaw {origin.theta:.6g} rad) is not supported")
    from seeknav.slam.grid import OccupancyGrid  # numba and scipy: only when a map is read

    values = data.reshape(rows, cols).copy()
    grid = OccupancyGrid.from_occupancy(values, resolution=resolution, origin=(origin.x, origin.y))
    return StampedGrid(_time_from_msg(msg.header.stamp), str(msg.header.frame_id), grid, values)


def _path_from_msg(msg: Any) -> StampedPath:
    return StampedPath(
        stamp=_time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        poses=[_pose_from_msg(p.pose) for p in msg.poses],
        stamps=[_time_from_msg(p.header.stamp) for p in msg.poses],
    )


def _box_from_msg(det: Any) -> BoxDetection:
    hyp = det.results[0].hypothesis if len(det.results) else None
    centre = det.bbox.center
    return BoxDetection(
        center=(float(centre.position.x), float(centre.position.y)),
        size=(float(det.bbox.size_x), float(det.bbox.size_y)),
        theta=float(centre.theta),
        class_id="" if hyp is None else str(hyp.class_id),
        score=0.0 if hyp is None else float(hyp.score),
        id=str(det.id),
    )


def _detections_from_msg(msg: Any) -> StampedDetections:
    return StampedDetections(
        stamp=_time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        detections=[_box_from_msg(d) for d in msg.detections],
    )


_CONVERTERS = {
    LASER_SCAN: _scan_from_msg,
    ODOMETRY: _odometry_from_msg,
    POSE_STAMPED: _stamped_pose_from_msg,
    OCCUPANCY_GRID: _grid_from_msg,
    PATH: _path_from_msg,
    DETECTION_2D_ARRAY: _detections_from_msg,
}


class _ImageDecoder:
    """Turns ``Image`` messages into :class:`CameraFrame`, sharing one fallback camera per image size."""

    def __init__(self) -> None:
        self._fallback: dict[tuple[int, int], PinholeCamera] = {}

    def frame_maker(self, camera: PinholeCamera | None, info_topic: str | None) -> Any:
        """A converter of one ``Image`` message taken by ``camera`` (``None``: unknown camera)."""

        def make(msg: Any) -> CameraFrame:
            image = _image_from_msg(msg)
            rows, cols = image.shape
            cam = camera
            if cam is None:
                cam = self._fallback.get((cols, rows))
                if cam is None:
                    cam = PinholeCamera.from_fov(cols, rows, hfov_deg=_FALLBACK_HFOV_DEG)
                    self._fallback[(cols, rows)] = cam
            elif (cam.width, cam.height) != (cols, rows):
                raise ValueError(
                    f"the image is {cols}x{rows} but {info_topic} says {cam.width}x{cam.height}"
                )
            return CameraFrame(
                stamp=_time_from_msg(msg.header.stamp),
                image=image,
                camera=cam,
                frame_id=str(msg.header.frame_id),
            )

        return make


class Ros2BagReader:
    """Read a ROS 2 bag (``sqlite3`` or ``mcap``) as seeknav objects.

    Parameters
    ----------
    path
        The bag folder (the one holding ``metadata.yaml``), or one of its storage files.

    Raises
    ------
    BadInput
        The path does not exist or is not a readable ROS 2 bag.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from seeknav.geometry import Pose2
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "poses"
    >>> with Ros2BagWriter(path) as bag:
    ...     bag.write_pose("/goal", 1.5, Pose2(2.0, 1.0, 0.5))
    >>> reader = Ros2BagReader(path)
    >>> reader.topics()
    {'/goal': BagTopic(name='/goal', msgtype='geometry_msgs/msg/PoseStamped', count=1)}
    >>> [r.value.pose for r in reader.messages(poses=True)]
    [Pose2(x=2.0000, y=1.0000, theta=0.5000)]
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = self._resolve(Path(path))
        reader = self._open()
        try:
            self._topics = {
                name: BagTopic(name, info.msgtype or "", int(info.msgcount))
                for name, info in sorted(reader.topics.items())
            }
        except Exception as err:  # a metadata.yaml whose fields have the wrong types
            raise BadInput(f"not a readable ROS 2 bag: {_describe(err)}", source=self.path) from err
        finally:
            try:
                reader.close()
            except Exception:  # noqa: BLE001 - closing a broken reader must not hide the error
                pass

    def topics(self) -> dict[str, BagTopic]:
        """Every topic of the bag (known to seeknav or not), by name."""
        return dict(self._topics)

    def messages(
        self,
        *,
        scan_topic: str | None = None,
        odom_topic: str | None = None,
        image_topic: str | None = None,
        camera_info_topic: str | None = None,
        tf: bool = False,
        poses: bool = False,
        maps: bool = False,
        paths: bool = False,
        detections: bool = False,
    ) -> Iterator[BagRecord]:
        """Decode the bag's messages into seeknav objects, in bag-timestamp order.

        Parameters
        ----------
        scan_topic, odom_topic, image_topic
            The one topic of that kind to read; ``None`` (the default) reads every topic of
            the matching type (``LaserScan`` -> :class:`LaserScan`, ``Odometry`` ->
            :class:`Odometry`, ``Image`` -> :class:`CameraFrame`).
        camera_info_topic
            The ``CameraInfo`` topic that gives every image its camera. ``None``: each image
            topic uses the ``camera_info`` topic beside it when the bag has one
            (``/cam/image_raw`` -> ``/cam/camera_info``); images without one (or whose info is
            uncalibrated, ``K = 0``) get ``PinholeCamera.from_fov(width, height, hfov_deg=60)``.
            The newest info at the time of the image is used (the first one before it arrives).
        tf
            Also yield a :class:`StampedTransform` for every transform of every
            ``TFMessage`` topic (``static`` is true on ``/tf_static``).
        poses
            Also yield a :class:`StampedPose` for every ``PoseStamped`` topic.
        maps
            Also yield a :class:`StampedGrid` for every ``OccupancyGrid`` topic.
        paths
            Also yield a :class:`StampedPath` for every ``Path`` topic.
        detections
            Also yield a :class:`StampedDetections` for every ``vision_msgs`` ``Detection2DArray``
            topic.

        Yields
        ------
        BagRecord
            ``(topic, timestamp_ns, value)``. Topics of other types are skipped.

        Raises
        ------
        BadInput
            A named topic is missing or has another type (raised at the call); a message
            cannot be decoded or makes no valid seeknav object (raised while iterating),
            with ``field`` the topic.
        """
        wanted: dict[str, str] = {}
        for kind, msgtype, name in (
            ("scan_topic", LASER_SCAN, scan_topic),
            ("odom_topic", ODOMETRY, odom_topic),
            ("image_topic", IMAGE, image_topic),
        ):
            if name is None:
                wanted.update({t.name: msgtype for t in self._topics.values() if t.msgtype == msgtype})
            else:
                self._require_topic(name, msgtype, kind)
                wanted[name] = msgtype
        for extra, msgtype in ((tf, TF_MESSAGE), (poses, POSE_STAMPED), (maps, OCCUPANCY_GRID), (paths, PATH),
                               (detections, DETECTION_2D_ARRAY)):
            if extra:
                wanted.update({t.name: msgtype for t in self._topics.values() if t.msgtype == msgtype})

        image_topics = [name for name, msgtype in wanted.items() if msgtype == IMAGE]
        info_for: dict[str, str | None] = {}
        if camera_info_topic is not None:
            self._require_topic(camera_info_topic, CAMERA_INFO, "camera_info_topic")
            info_for = dict.fromkeys(image_topics, camera_info_topic)
        else:
            for name in image_topics:
                candidate = _camera_info_topic_for(name)
                known = self._topics.get(candidate)
                info_for[name] = candidate if known is not None and known.msgtype == CAMERA_INFO else None
        info_topics = {t for t in info_for.values() if t is not None}
        return self._iterate(wanted, info_for, info_topics)

    # ----------------------------------------------------------------- internals
    @staticmethod
    def _resolve(path: Path) -> Path:
        if not path.exists():
            raise BadInput("no such file or folder", source=path)
        if path.is_file() and (path.parent / "metadata.yaml").is_file():
            return path.parent
        if not (path.is_dir() and (path / "metadata.yaml").is_file()):
            raise BadInput("not a ROS 2 bag (a folder with metadata.yaml)", source=path)
        return path

    def _open(self) -> Any:
        """An open ``rosbags`` ``AnyReader`` on the bag; every failure becomes :class:`BadInput`."""
        from rosbags.highlevel import AnyReader

        try:
            reader = AnyReader([self.path], default_typestore=_typestore())
            reader.open()
        except Exception as err:
            raise BadInput(f"not a readable ROS 2 bag: {_describe(err)}", source=self.path) from err
        return reader

    def _require_topic(self, name: str, msgtype: str, kind: str) -> None:
        known = self._topics.get(name)
        if known is None:
            have = ", ".join(self._topics) or "none"
            raise BadInput(
                f"{kind} {name!r} is not in the bag (topics: {have})", source=self.path, field=name
            )
        if known.msgtype != msgtype:
            raise BadInput(
                f"{kind} {name!r} carries {known.msgtype}, not {msgtype}", source=self.path, field=name
            )

    def _iterate(
        self, wanted: dict[str, str], info_for: dict[str, str | None], info_topics: set[str]
    ) -> Iterator[BagRecord]:
        reader = None
        try:
            reader = self._open()
            cameras: dict[str, PinholeCamera | None] = {}
            info_conns = [c for c in reader.connections if c.topic in info_topics]
            if info_conns:
                # The first info of each topic serves the images recorded before it.
                for conn, ts, raw in reader.messages(connections=info_conns):
                    if conn.topic not in cameras:
                        cameras[conn.topic] = self._decode(reader, conn, ts, raw, _camera_from_info)
                    if len(cameras) == len(info_topics):
                        break
            connections = [c for c in reader.connections if c.topic in wanted or c.topic in info_topics]
            if not connections:
                return
            images = _ImageDecoder()
            for conn, ts, raw in reader.messages(connections=connections):
                topic, msgtype = conn.topic, conn.msgtype
                if topic in info_topics and msgtype == CAMERA_INFO:
                    cameras[topic] = self._decode(reader, conn, ts, raw, _camera_from_info)
                    continue
                if wanted.get(topic) != msgtype:
                    continue
                if msgtype == IMAGE:
                    info_topic = info_for.get(topic)
                    camera = None if info_topic is None else cameras.get(info_topic)
                    values = [self._decode(reader, conn, ts, raw, images.frame_maker(camera, info_topic))]
                elif msgtype == TF_MESSAGE:
                    static = topic.endswith("tf_static")
                    values = self._decode(
                        reader, conn, ts, raw, lambda m: _transforms_from_msg(m, static=static)
                    )
                else:
                    values = [self._decode(reader, conn, ts, raw, _CONVERTERS[msgtype])]
                for value in values:
                    yield BagRecord(topic, ts, value)
        except BadInput:
            raise
        except Exception as err:
            # Storage-level failures while iterating (a truncated database or MCAP file).
            raise BadInput(f"cannot read the bag: {_describe(err)}", source=self.path) from err
        finally:
            if reader is not None:
                try:
                    reader.close()
                except Exception:  # noqa: BLE001 - closing a broken reader must not hide the error
                    pass

    def _decode(self, reader: Any, conn: "Connection", ts: int, raw: bytes, convert: Any) -> Any:
        """Deserialize one message and convert it; any failure becomes :class:`BadInput` on its topic."""
        try:
            return convert(reader.deserialize(raw, conn.msgtype))
        except Exception as err:
            raise BadInput(
                f"bad {conn.msgtype} message at {ts} ns: {_describe(err)}", source=self.path, field=conn.topic
            ) from err


def _describe(err: BaseException) -> str:
    """An exception as one short line."""
    text = " ".join(str(err).split()) or "no details"
    return f"{type(err).__name__}: {text}"


def read_ros2_bag(
    path: str | os.PathLike[str],
    *,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    image_topic: str | None = None,
    camera_info_topic: str | None = None,
    tf: bool = False,
    poses: bool = False,
    maps: bool = False,
    paths: bool = False,
    detections: bool = False,
) -> Iterator[
    LaserScan | Odometry | CameraFrame | StampedTransform | StampedPose | StampedGrid | StampedPath | StampedDetections
]:
    """The seeknav objects of a ROS 2 bag, in time order; see :meth:`Ros2BagReader.messages`.

    The bag is checked (and the topics named) at the call; messages are decoded lazily.

    Raises
    ------
    BadInput
        ``path`` is not a ROS 2 bag, a named topic is missing, or (while iterating) a
        message is malformed; the message names the file and the topic.
    """
    records = Ros2BagReader(path).messages(
        scan_topic=scan_topic,
        odom_topic=odom_topic,
        image_topic=image_topic,
        camera_info_topic=camera_info_topic,
        tf=tf,
        poses=poses,
        maps=maps,
        paths=paths,
        detections=detections,
    )
    return (record.value for record in records)
