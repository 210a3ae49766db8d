"""ROS 2 messages of seeknav's seam types: the typestore, message builders and decoders.

One place turns seeknav objects into ROS 2 messages (``rosbags`` message objects, serialized
as CDR by :func:`typestore`'s ``serialize_cdr``) and back, for everything that crosses a
process boundary or lands in a file: :mod:`seeknav.io.ros2bag` writes and reads bags with
them, :mod:`seeknav.nodes` sends them over Zenoh. The type mapping is the table in
:mod:`seeknav.io.ros2bag`.

The typestore is ROS 2 Jazzy's (the current LTS; these message types are the same in every
distro from Humble on) plus ``vision_msgs``' Detection2D types and seeknav's own
``seeknav_msgs`` (the node protocol of :mod:`seeknav.nodes`), registered from their ``.msg``
definitions; their RIHS01 type hashes are what rosidl would generate for the same text.

Builders (``*_msg``) check their input and raise :class:`~seeknav.errors.BadInput` naming the
field; decoders (``*_from_msg``) raise ``ValueError`` on a message that makes no valid seeknav
object (the callers add the file or topic).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.limits import check_scan_shape
from seeknav.robot import CameraFrame, Odometry
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

    from seeknav.slam.grid import OccupancyGrid

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
PATH = "nav_msgs/msg/Path"
DETECTION_2D_ARRAY = "vision_msgs/msg/Detection2DArray"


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


# seeknav's own messages: the lock-step protocol between the robot node and the mission node,
# and the EKF-SLAM and recognizer services of seeknav.nodes (ROS users need these definitions,
# like any custom package's, to decode them; the standard topics need nothing).
SEEKNAV_MSGS = {
    "seeknav_msgs/msg/RobotCommand": (
        "uint8 kind\n"  # 0 velocity (v, w), 1 walk step (step), 2 stop
        "float64 v\nfloat64 w\ngeometry_msgs/Pose2D step\n"
    ),
    "seeknav_msgs/msg/StepRequest": (
        "std_msgs/Header header\nuint64 tick\nseeknav_msgs/RobotCommand[] commands\nfloat64 dt\nbool done\n"
    ),
    "seeknav_msgs/msg/RobotStatus": (
        # time: the robot's clock as the float it keeps (the header holds it in ns)
        # and the odometry as the floats it keeps (/odom's quaternion rounds the yaw)
        "std_msgs/Header header\nuint64 tick\nfloat64 time\nbool moving\nbool has_scan\nbool has_image\n"
        "float64 odom_stamp\ngeometry_msgs/Pose2D odom_pose\nfloat64 v\nfloat64 w\n"
    ),
    "seeknav_msgs/msg/RangeBearing": (
        "float64 range\nfloat64 bearing\nfloat64[4] covariance\nstring label\nfloat64 stamp\n"
    ),
    "seeknav_msgs/msg/Landmark": (
        "int32 id\nstring label\nfloat64 x\nfloat64 y\nfloat64[4] covariance\nint32 observations\n"
    ),
    "seeknav_msgs/msg/EkfState": (
        "std_msgs/Header header\nuint64 sequence\nfloat64[] mean\nfloat64[] covariance\nint32[] ids\n"
        "string[] labels\nint32[] counts\nint32 next_id\nseeknav_msgs/Landmark[] retired\n"
        # what the last update did with each observation (UpdateResult), -1 / NaN for "none"
        "int32[] associated_observations\nint32[] associated_ids\nfloat64[] associated_mahalanobis2\n"
        "int32[] new_observations\nint32[] new_ids\nint32[] rejected_observations\nstring[] rejected_reasons\n"
        "int32[] rejected_ids\nfloat64[] rejected_mahalanobis2\nfloat64 joint_nis\nstring error\n"
    ),
    "seeknav_msgs/msg/EkfRequest": (
        "std_msgs/Header header\nuint64 sequence\n"
        "uint8 op\n"  # 0 state, 1 reset, 2 predict, 3 update, 4 retire, 5 restore
        "geometry_msgs/Pose2D increment\nfloat64 steps\nseeknav_msgs/RangeBearing[] observations\n"
        "int32 landmark_id\nfloat64 drift_per_m\nstring localization\ngeometry_msgs/Pose2D initial_pose\n"
        "seeknav_msgs/EkfState state\n"
    ),
    "seeknav_msgs/msg/Recognition": (
        "string name\nbool found\nint32 score\nint32 inliers\nfloat64[] outline\n"
        "float64[] model_points\nfloat64[] scene_points\n"
    ),
    "seeknav_msgs/msg/RecognizeRequest": "std_msgs/Header header\nuint64 sequence\nstring[] names\n",
    "seeknav_msgs/msg/RecognizeReply": (
        "std_msgs/Header header\nuint64 sequence\nbool frame_found\nseeknav_msgs/Recognition[] results\n"
    ),
}


# Services, as a .srv file holds them: (request fields, response fields). seeknav's own have the
# fields of the messages of the same role, field for field, so that a handler may take and give
# those messages (the CDR bytes are the same); std_srvs' are the standard ones.
SERVICES = {
    "seeknav_msgs/srv/Ekf": (SEEKNAV_MSGS["seeknav_msgs/msg/EkfRequest"], SEEKNAV_MSGS["seeknav_msgs/msg/EkfState"]),
    "seeknav_msgs/srv/Recognize": (SEEKNAV_MSGS["seeknav_msgs/msg/RecognizeRequest"],
                                   SEEKNAV_MSGS["seeknav_msgs/msg/RecognizeReply"]),
    "std_srvs/srv/Empty": ("", ""),
    "std_srvs/srv/Trigger": ("", "bool success\nstring message\n"),
    "std_srvs/srv/SetBool": ("bool data\n", "bool success\nstring message\n"),
}


@lru_cache(maxsize=1)
def typestore() -> "Typestore":
    """The ROS 2 Jazzy (current LTS) typestore plus vision_msgs' Detection2D types, seeknav_msgs
    and the services of :data:`SERVICES`.

    The message types used here are the same in every ROS 2 distro from Humble on. The
    vision_msgs types are registered from :data:`_VISION_MSGS` unless the store has them, and
    seeknav's own from :data:`SEEKNAV_MSGS`.
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for group in (_VISION_MSGS, SEEKNAV_MSGS):
        missing: dict[str, Any] = {}
        for name, text in group.items():
            if name not in store.types:
                missing.update(get_types_from_msg(text, name))
        if missing:
            store.register(missing)
    _hash_char_as_uint8(store, "service_msgs/msg/ServiceEventInfo")
    for name, (request, response) in SERVICES.items():
        register_service(name, request, response, store=store)
    return store


def _hash_char_as_uint8(store: "Typestore", msgtype: str) -> None:
    """rosidl turns a .msg ``char`` into IDL ``uint8`` (so its type hash says UINT8); rosbags
    keeps ``char``, which hashes differently. Same bytes on the wire."""
    from rosbags.interfaces import Nodetype

    def fix(desc: Any) -> Any:
        if desc[0] == Nodetype.BASE and desc[1][0] == "char":
            return (Nodetype.BASE, ("uint8", 0))
        if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            return (desc[0], (fix(desc[1][0]), desc[1][1]))
        return desc

    consts, fields = store.fielddefs[msgtype]
    store.fielddefs[msgtype] = (consts, [(name, fix(desc)) for name, desc in fields])


def register_service(srvtype: str, request: str, response: str, *, store: "Typestore | None" = None) -> None:
    """Add service ``pkg/srv/Name`` to the typestore from its .srv text (``request`` and
    ``response``: the field lines above and below ``---``).

    This registers ``Name_Request``, ``Name_Response``, ``Name_Event`` (rosidl's implicit
    service event: ``service_msgs/ServiceEventInfo info``, at most one request and one
    response) and ``pkg/srv/Name`` itself with the fields ``request_message``,
    ``response_message`` and ``event_message``, which is what rosidl hashes into the service's
    RIHS01 type hash (``rosidl_generator_type_description.add_srv``). A service already known
    is left as it is.

    Raises
    ------
    ValueError
        ``srvtype`` is not ``pkg/srv/Name``.
    """
    from rosbags.interfaces import Nodetype
    from rosbags.typesys import get_types_from_msg

    store = typestore() if store is None else store
    parts = srvtype.split("/")
    if len(parts) != 3 or parts[1] != "srv" or not all(parts):
        raise ValueError(f"a ROS 2 service type is package/srv/Name, got {srvtype!r}")
    if srvtype in store.fielddefs:
        return
    package, _, name = parts
    types: dict[str, Any] = {}
    for suffix, text in (("_Request", request), ("_Response", response)):
        # the parser names what it reads package/msg/...; the definitions are the same
        (_, definition), = get_types_from_msg(text, f"{package}/msg/{name}{suffix}").items()
        types[f"{srvtype}{suffix}"] = definition

    def nested(typ: str) -> Any:
        return (Nodetype.NAME, typ)

    types[f"{srvtype}_Event"] = ([], [
        ("info", nested("service_msgs/msg/ServiceEventInfo")),
        ("request", (Nodetype.SEQUENCE, (nested(f"{srvtype}_Request"), 1))),
        ("response", (Nodetype.SEQUENCE, (nested(f"{srvtype}_Response"), 1))),
    ])
    types[srvtype] = ([], [
        ("request_message", nested(f"{srvtype}_Request")),
        ("response_message", nested(f"{srvtype}_Response")),
        ("event_message", nested(f"{srvtype}_Event")),
    ])
    store.register(types)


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


def time_from_msg(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9



# --------------------------------------------------------------------------- the reader
def camera_from_info(info: Any) -> PinholeCamera | None:
    """The pinhole camera of a ``CameraInfo``, or ``None`` for an uncalibrated one (``K`` zero)."""
    k = np.asarray(info.k, dtype=float).reshape(-1)
    width, height = int(info.width), int(info.height)
    if k.size != 9 or not np.all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0 or width < 1 or height < 1:
        return None
    return PinholeCamera(width=width, height=height, fx=k[0], fy=k[4], cx=k[2], cy=k[5], name="camera_info")


def image_from_msg(msg: Any) -> NDArray[np.uint8]:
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


def scan_from_msg(msg: Any) -> LaserScan:
    check_scan_shape(len(msg.ranges), float(msg.range_max), field="LaserScan")
    return LaserScan(
        ranges=np.asarray(msg.ranges, dtype=np.float64),
        angle_min=float(msg.angle_min),
        angle_increment=float(msg.angle_increment),
        range_min=float(msg.range_min),
        range_max=float(msg.range_max),
        stamp=time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
    )


def pose_from_msg(pose: Any) -> Pose2:
    p, q = pose.position, pose.orientation
    return Pose2.from_quaternion(p.x, p.y, q.x, q.y, q.z, q.w)


def odometry_from_msg(msg: Any) -> Odometry:
    twist = msg.twist.twist
    return Odometry(
        stamp=time_from_msg(msg.header.stamp),
        odom_T_base=pose_from_msg(msg.pose.pose),
        v=float(twist.linear.x),
        w=float(twist.angular.z),
    )


def transforms_from_msg(msg: Any, *, static: bool) -> list[StampedTransform]:
    out = []
    for ts in msg.transforms:
        t, q = ts.transform.translation, ts.transform.rotation
        out.append(
            StampedTransform(
                stamp=time_from_msg(ts.header.stamp),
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


def stamped_pose_from_msg(msg: Any) -> StampedPose:
    return StampedPose(
        stamp=time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        pose=pose_from_msg(msg.pose),
        z=float(msg.pose.position.z),
    )


def _float32_decimal(value: float) -> float:
    """A float32 field as the shortest decimal that rounds to it (0.05 stored as float32 reads 0.05)."""
    return float(str(np.float32(value)))


def grid_from_msg(msg: Any) -> StampedGrid:
    info = msg.info
    rows, cols = int(info.height), int(info.width)
    data = np.asarray(msg.data, dtype=np.int8).reshape(-1)
    if rows < 1 or cols < 1 or data.size != rows * cols:
        raise ValueError(f"{data.size} cells of data for a {cols}x{rows} (width x height) grid")
    resolution = _float32_decimal(info.resolution)
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"the resolution must be > 0, got {resolution}")
    origin = pose_from_msg(info.origin)
    if abs(origin.theta) > 1e-6:
        raise ValueError(f"a rotated map origin (yaw {origin.theta:.6g} rad) is not supported")
    from seeknav.slam.grid import OccupancyGrid  # numba and scipy: only when a map is read

    values = data.reshape(rows, cols).copy()
    grid = OccupancyGrid.from_occupancy(values, resolution=resolution, origin=(origin.x, origin.y))
    return StampedGrid(time_from_msg(msg.header.stamp), str(msg.header.frame_id), grid, values)


def path_from_msg(msg: Any) -> StampedPath:
    return StampedPath(
        stamp=time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        poses=[pose_from_msg(p.pose) for p in msg.poses],
        stamps=[time_from_msg(p.header.stamp) for p in msg.poses],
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


def detections_from_msg(msg: Any) -> StampedDetections:
    return StampedDetections(
        stamp=time_from_msg(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        detections=[_box_from_msg(d) for d in msg.detections],
    )




# --------------------------------------------------------------------------- builders
def header_msg(ns: int, frame_id: str) -> Any:
    """A ``std_msgs/Header`` at ``ns`` nanoseconds in ``frame_id``."""
    T = typestore().types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // _NS_PER_S, nanosec=ns % _NS_PER_S)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=str(frame_id))


def pose_msg(pose: Pose2, z: float = 0.0) -> Any:
    """A ``geometry_msgs/Pose``: ``pose`` at height ``z`` with a yaw-only quaternion."""
    T = typestore().types
    qx, qy, qz, qw = pose.as_quaternion()
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=pose.x, y=pose.y, z=float(z)),
        orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )


def scan_msg(scan: LaserScan, *, time_increment: float = 0.0, scan_time: float = 0.0) -> Any:
    """A ``sensor_msgs/LaserScan``: the scan's stamp and frame in the header, ranges (metres,
    NaN and inf included) as float32, no intensities; ``time_increment`` and ``scan_time`` are
    the seconds between beams and between scans (0 when unknown, as in many drivers)."""
    if not isinstance(scan, LaserScan):
        raise TypeError(f"a LaserScan message needs a LaserScan, got {type(scan).__name__}")
    return typestore().types[LASER_SCAN](
        header=header_msg(stamp_to_ns(scan.stamp, what="scan"), scan.frame_id),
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


def odometry_msg(odom: Odometry, *, frame_id: str = "odom", child_frame_id: str = "base_link") -> Any:
    """A ``nav_msgs/Odometry``: ``odom.odom_T_base`` in ``frame_id`` (yaw quaternion, ``z = 0``),
    the twist in ``child_frame_id`` with ``linear.x = v`` and ``angular.z = w``; covariances
    zero (unknown)."""
    if not isinstance(odom, Odometry):
        raise TypeError(f"an Odometry message needs an Odometry, got {type(odom).__name__}")
    T = typestore().types
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=float(odom.v), y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(odom.w)),
    )
    return T[ODOMETRY](
        header=header_msg(stamp_to_ns(odom.stamp, what="odometry"), frame_id),
        child_frame_id=child_frame_id,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose_msg(odom.odom_T_base), covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def image_msg(frame: CameraFrame) -> Any:
    """A ``sensor_msgs/Image``, encoding ``mono8`` (rows of ``width`` bytes)."""
    if not isinstance(frame, CameraFrame):
        raise TypeError(f"an Image message needs a CameraFrame, got {type(frame).__name__}")
    image = np.ascontiguousarray(frame.image, dtype=np.uint8)
    height, width = image.shape
    return typestore().types[IMAGE](
        header=header_msg(stamp_to_ns(frame.stamp, what="image"), frame.frame_id),
        height=height,
        width=width,
        encoding="mono8",
        is_bigendian=0,
        step=width,
        data=image.reshape(-1),
    )


def camera_info_msg(frame: CameraFrame) -> Any:
    """The ``sensor_msgs/CameraInfo`` of ``frame.camera``: ``K``, ``P = [K | 0]``, ``R = I``,
    ``plumb_bob`` with five zero coefficients, the frame's stamp and frame id."""
    if not isinstance(frame, CameraFrame):
        raise TypeError(f"a CameraInfo message needs a CameraFrame, got {type(frame).__name__}")
    T = typestore().types
    cam = frame.camera
    K = cam.K
    P = np.hstack((K, np.zeros((3, 1))))
    return T[CAMERA_INFO](
        header=header_msg(stamp_to_ns(frame.stamp, what="camera_info"), frame.frame_id),
        height=int(cam.height),
        width=int(cam.width),
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=K.reshape(-1).astype(np.float64),
        r=np.eye(3).reshape(-1),
        p=P.reshape(-1).astype(np.float64),
        binning_x=0,
        binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


OPTICAL_ROTATION = (-0.5, 0.5, -0.5, 0.5)
"""The rotation ``(x, y, z, w)`` of ``camera -> camera_optical``: REP 103's optical frame (z
forward, x right, y down) in the camera's body frame (x forward, y left, z up)."""


def transform_msg(stamp: float, parent: str, child: str, pose: Pose2, *, z: float = 0.0,
                  rotation: tuple[float, float, float, float] | None = None) -> Any:
    """A ``geometry_msgs/TransformStamped`` ``parent_T_child``: ``child`` at ``(pose.x, pose.y,
    z)`` turned by ``pose.theta`` about z, or by the quaternion ``rotation`` (``(x, y, z, w)``,
    e.g. :data:`OPTICAL_ROTATION`) when given."""
    if not isinstance(pose, Pose2):
        raise TypeError(f"a transform needs a Pose2, got {type(pose).__name__}")
    T = typestore().types
    qx, qy, qz, qw = pose.as_quaternion() if rotation is None else (float(v) for v in rotation)
    return T["geometry_msgs/msg/TransformStamped"](
        header=header_msg(stamp_to_ns(stamp, what="tf"), parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=pose.x, y=pose.y, z=float(z)),
            rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def tf_msg(stamp: float, parent: str, child: str, pose: Pose2, *, z: float = 0.0,
           rotation: tuple[float, float, float, float] | None = None) -> Any:
    """A ``tf2_msgs/TFMessage`` holding one transform (:func:`transform_msg`)."""
    return transforms_msg([transform_msg(stamp, parent, child, pose, z=z, rotation=rotation)])


def static_frames(base_T_laser: Pose2, *, laser_z: float = 0.0, camera_mount: Any = None,
                  laser: str = "laser", camera: str = "camera",
                  optical: str = "camera_optical") -> list[tuple[str, str, Pose2, float, Any]]:
    """A robot's static transforms as ``(parent, child, parent_T_child, z, rotation)``:
    ``base_link -> laser`` and, with a camera (a :class:`~seeknav.sensors.camera.CameraMount`:
    ``planar()``, ``z``, ``yaw``, ``pitch``), ``base_link -> camera`` (turned by the yaw, then
    tilted down by the pitch) and ``camera -> camera_optical`` (:data:`OPTICAL_ROTATION`; the
    frame that camera images and ``camera_info`` name). ``rotation`` is ``None`` for a planar
    transform."""
    frames = [("base_link", laser, base_T_laser, float(laser_z), None)]
    if camera_mount is not None:
        # base_R_camera = Rz(yaw) Ry(pitch): the quaternion qz(yaw) * qy(pitch)
        half_yaw, half_pitch = 0.5 * float(camera_mount.yaw), 0.5 * float(getattr(camera_mount, "pitch", 0.0))
        cy, sy, cp, sp = math.cos(half_yaw), math.sin(half_yaw), math.cos(half_pitch), math.sin(half_pitch)
        base_q_camera = (-sy * sp, cy * sp, sy * cp, cy * cp)
        frames += [("base_link", camera, camera_mount.planar(), float(camera_mount.z), base_q_camera),
                   (camera, optical, Pose2(), 0.0, OPTICAL_ROTATION)]
    return frames


def transforms_msg(transforms: Iterable[Any]) -> Any:
    """A ``tf2_msgs/TFMessage`` holding several :func:`transform_msg` values (``/tf_static``
    is latched with depth 1, so a robot's static frames go out in one message)."""
    return typestore().types[TF_MESSAGE](transforms=list(transforms))


def pose_stamped_msg(stamp: float, pose: Pose2, *, frame_id: str = "map", z: float = 0.0) -> Any:
    """A ``geometry_msgs/PoseStamped``: ``pose`` (yaw quaternion, height ``z``) in ``frame_id``."""
    if not isinstance(pose, Pose2):
        raise TypeError(f"a PoseStamped needs a Pose2, got {type(pose).__name__}")
    return typestore().types[POSE_STAMPED](
        header=header_msg(stamp_to_ns(stamp, what="pose"), frame_id), pose=pose_msg(pose, z)
    )


def occupancy_grid_msg(stamp: float, grid: Any, *, frame_id: str = "map", source: Any = None,
                       field: str = "map") -> Any:
    """A ``nav_msgs/OccupancyGrid`` of ``grid``.

    ``grid`` has ``to_occupancy()`` (``(rows, cols)`` ROS values: -1 unknown, 0..100, row 0 at
    the origin, rows growing with y), ``resolution`` (metres) and ``origin`` (``(x, y)`` of the
    outer corner of cell ``(0, 0)``), such as :class:`seeknav.slam.grid.OccupancyGrid`.
    ``info.width`` is the number of columns, ``info.height`` of rows; ``data`` is the values row
    by row from the origin (ROS order, no flip); ``info.origin`` has no rotation. ``source`` and
    ``field`` name the file and topic in errors.

    Raises
    ------
    BadInput
        The values are not a non-empty 2-D array in -1..100, or the resolution or origin is
        not finite and positive.
    """
    if not all(hasattr(grid, name) for name in ("to_occupancy", "resolution", "origin")):
        raise TypeError(f"an OccupancyGrid message needs an occupancy grid, got {type(grid).__name__}")
    values = np.asarray(grid.to_occupancy())
    if values.ndim != 2 or values.size == 0:
        raise BadInput(f"an occupancy grid is a non-empty (rows, cols) array, got shape {values.shape}",
                       source=source, field=f"{field}.data")
    if values.min() < -1 or values.max() > 100:
        raise BadInput("occupancy values must be -1 (unknown) or 0..100", source=source, field=f"{field}.data")
    resolution = float(grid.resolution)
    x0, y0 = (float(v) for v in tuple(grid.origin)[:2])
    if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(x0) and math.isfinite(y0)):
        raise BadInput(f"the resolution ({resolution}) must be > 0 and the origin ({x0}, {y0}) finite",
                       source=source, field=f"{field}.info")
    rows, cols = values.shape
    T = typestore().types
    header = header_msg(stamp_to_ns(stamp, what="occupancy_grid"), frame_id)
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=header.stamp,
        resolution=resolution,
        width=cols,
        height=rows,
        origin=pose_msg(Pose2(x0, y0, 0.0)),
    )
    return T[OCCUPANCY_GRID](header=header, info=info, data=values.astype(np.int8).reshape(-1))


def path_msg(stamp: float, poses: Iterable[Pose2], *, frame_id: str = "map",
             stamps: Iterable[float] | None = None, z: float = 0.0, source: Any = None, field: str = "path") -> Any:
    """A ``nav_msgs/Path``: ``poses`` in ``frame_id``, each a ``PoseStamped`` stamped ``stamps``
    (default: ``stamp`` for all).

    Raises
    ------
    BadInput
        ``stamps`` and ``poses`` differ in length, or a stamp is negative or not finite.
    """
    poses = list(poses)
    for pose in poses:
        if not isinstance(pose, Pose2):
            raise TypeError(f"a Path needs Pose2 poses, got {type(pose).__name__}")
    ns = stamp_to_ns(stamp, what="path")
    pose_ns = [ns] * len(poses) if stamps is None else [stamp_to_ns(t, what="path.poses") for t in stamps]
    if len(pose_ns) != len(poses):
        raise BadInput(f"{len(pose_ns)} stamps for {len(poses)} poses", source=source, field=f"{field}.poses")
    T = typestore().types
    items = [T[POSE_STAMPED](header=header_msg(t, frame_id), pose=pose_msg(pose, z)) for pose, t in zip(poses, pose_ns)]
    return T[PATH](header=header_msg(ns, frame_id), poses=items)


def detections_msg(stamp: float, detections: Iterable[Any], *, frame_id: str = "camera") -> Any:
    """A ``vision_msgs/Detection2DArray``.

    ``detections`` are :class:`BoxDetection` values, or anything with an ``outline`` (``(N, 2)``
    pixels, e.g. :class:`seeknav.vision.recognition.Detection`), made into the axis-aligned box
    around it with its ``label`` (or ``name``) as the class and its ``score``; those whose
    outline is ``None`` are skipped. Each ``Detection2D`` has the array's header, one
    hypothesis (``class_id``, ``score``) whose 3D pose is unknown (identity, zero covariance),
    the box, and ``id``.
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
    T = typestore().types
    header = header_msg(stamp_to_ns(stamp, what="detections"), frame_id)
    unknown_pose = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose_msg(Pose2()), covariance=np.zeros(36))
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
    return T[DETECTION_2D_ARRAY](header=header, detections=items)
