"""The topics and services of seeknav's nodes, and the conversions of their messages.

Standard topics (any ROS 2 node can use them):

==========================  ==================================  =====================================
topic                       type                                from
==========================  ==================================  =====================================
``/clock``                  ``rosgraph_msgs/Clock``             robot (simulated time)
``/scan``                   ``sensor_msgs/LaserScan``           robot
``/camera/image_raw``       ``sensor_msgs/Image`` (mono8)       robot
``/camera/camera_info``     ``sensor_msgs/CameraInfo``          robot
``/odom``                   ``nav_msgs/Odometry``               robot
``/cmd_vel``                ``geometry_msgs/Twist``             anyone; drives a robot node run with ``--realtime``
``/tf``, ``/tf_static``     ``tf2_msgs/TFMessage``              robot (odom->base_link, base_link->laser)
``/slam/pose``              ``geometry_msgs/PoseStamped``       slam (map_T_base after every call)
``/detections``             ``vision_msgs/Detection2DArray``    recognizer
``/map``                    ``nav_msgs/OccupancyGrid`` (latched) any mapper; the planner reads it
``/goal_pose``              ``geometry_msgs/PoseStamped``       the planner reads it
``/plan``                   ``nav_msgs/Path`` (latched)         planner
==========================  ==================================  =====================================

seeknav's own (``seeknav_msgs``, see :data:`seeknav.io.ros_msgs.SEEKNAV_MSGS`): the lock-step
pair ``/robot/step`` (``StepRequest``: the mission's commands of one tick and "let ``dt``
pass") and ``/robot/status`` (``RobotStatus``: the tick's sensor data is out), the services
``/slam/ekf`` (``seeknav_msgs/srv/Ekf``: the fields of ``EkfRequest`` -> those of ``EkfState``)
and ``/recognizer/recognize`` (``seeknav_msgs/srv/Recognize``: ``RecognizeRequest`` ->
``RecognizeReply``), and ``/slam/state`` (``EkfState``, latched).

Lock-step makes a multi-process run repeat an in-process one: the robot node publishes one
tick's sensor data and then its status, and steps the simulation only when the mission's step
request for that tick arrives, exactly as ``while mission.tick() == "running": robot.step(dt)``.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from seeknav.geometry import Pose2
from seeknav.io.ros_msgs import typestore
from seeknav.slam.ekf import Association, EkfSnapshot, LandmarkEstimate, NewLandmark, Rejection, UpdateResult
from seeknav.slam.observation import RangeBearing

__all__ = [
    "CLOCK", "SCAN", "IMAGE", "CAMERA_INFO", "ODOM", "TF", "TF_STATIC", "SLAM_POSE", "DETECTIONS", "MAP",
    "GOAL", "CMD_VEL", "PLAN", "ROBOT_STEP", "ROBOT_STATUS", "SLAM_SERVICE", "SLAM_SRV", "SLAM_STATE", "RECOGNIZE_SERVICE",
    "RECOGNIZE_SRV",
    "VELOCITY", "STEP", "STOP",
    "OP_STATE", "OP_RESET", "OP_PREDICT", "OP_UPDATE", "OP_RETIRE", "OP_RESTORE",
    "pose2d_msg", "pose_from_pose2d", "clock_msg", "command_msg", "range_bearing_msg", "range_bearing_from_msg",
    "ekf_state_msg", "snapshot_from_msg", "update_result_from_msg",
]

CLOCK = "/clock"
SCAN = "/scan"
IMAGE = "/camera/image_raw"
CAMERA_INFO = "/camera/camera_info"
ODOM = "/odom"
TF = "/tf"
TF_STATIC = "/tf_static"
SLAM_POSE = "/slam/pose"
DETECTIONS = "/detections"
MAP = "/map"
GOAL = "/goal_pose"
CMD_VEL = "/cmd_vel"
PLAN = "/plan"
ROBOT_STEP = "/robot/step"
ROBOT_STATUS = "/robot/status"
SLAM_SERVICE = "/slam/ekf"
SLAM_STATE = "/slam/state"
RECOGNIZE_SERVICE = "/recognizer/recognize"
SLAM_SRV = "seeknav_msgs/srv/Ekf"
RECOGNIZE_SRV = "seeknav_msgs/srv/Recognize"

VELOCITY, STEP, STOP = 0, 1, 2
OP_STATE, OP_RESET, OP_PREDICT, OP_UPDATE, OP_RETIRE, OP_RESTORE = range(6)


def _T() -> Any:
    return typestore().types


def pose2d_msg(pose: Pose2) -> Any:
    return _T()["geometry_msgs/msg/Pose2D"](x=float(pose.x), y=float(pose.y), theta=float(pose.theta))


def pose_from_pose2d(msg: Any) -> Pose2:
    return Pose2(float(msg.x), float(msg.y), float(msg.theta))


def clock_msg(stamp: float) -> Any:
    from seeknav.io.ros_msgs import header_msg, stamp_to_ns

    return _T()["rosgraph_msgs/msg/Clock"](clock=header_msg(stamp_to_ns(stamp, what="clock"), "").stamp)


def command_msg(kind: int, *, v: float = 0.0, w: float = 0.0, step: Pose2 = Pose2()) -> Any:
    return _T()["seeknav_msgs/msg/RobotCommand"](kind=int(kind), v=float(v), w=float(w), step=pose2d_msg(step))


def range_bearing_msg(z: RangeBearing) -> Any:
    return _T()["seeknav_msgs/msg/RangeBearing"](
        range=float(z.range), bearing=float(z.bearing), covariance=np.asarray(z.covariance, float).reshape(4),
        label=z.label or "", stamp=float(z.stamp))


def range_bearing_from_msg(msg: Any) -> RangeBearing:
    return RangeBearing(float(msg.range), float(msg.bearing), covariance=np.asarray(msg.covariance).reshape(2, 2),
                        label=str(msg.label) or None, stamp=float(msg.stamp))


def _landmark_msg(lm: LandmarkEstimate) -> Any:
    return _T()["seeknav_msgs/msg/Landmark"](
        id=int(lm.id), label=lm.label or "", x=float(lm.position[0]), y=float(lm.position[1]),
        covariance=np.asarray(lm.covariance, float).reshape(4), observations=int(lm.observations))


def _landmark_from_msg(msg: Any) -> LandmarkEstimate:
    return LandmarkEstimate(int(msg.id), np.array([msg.x, msg.y], float), np.asarray(msg.covariance).reshape(2, 2),
                            str(msg.label) or None, int(msg.observations))


def ekf_state_msg(snapshot: EkfSnapshot, *, stamp: float, sequence: int, result: Any = None,
                  error: str = "") -> Any:
    """An ``EkfState`` of a filter's snapshot, with what the last update did (``result``)."""
    from seeknav.io.ros_msgs import header_msg, stamp_to_ns

    i32 = np.int32
    assoc = result.associated if result is not None else ()
    new = result.new if result is not None else ()
    rejected = result.rejected if result is not None else ()
    return _T()["seeknav_msgs/msg/EkfState"](
        header=header_msg(stamp_to_ns(max(stamp, 0.0), what="ekf_state"), "map"),
        sequence=int(sequence),
        mean=np.asarray(snapshot.mean, float),
        covariance=np.asarray(snapshot.covariance, float).reshape(-1),
        ids=np.asarray(snapshot.ids, i32),
        labels=[lab or "" for lab in snapshot.labels],
        counts=np.asarray(snapshot.counts, i32),
        next_id=int(snapshot.next_id),
        retired=[_landmark_msg(lm) for lm in snapshot.retired],
        associated_observations=np.asarray([a.observation for a in assoc], i32),
        associated_ids=np.asarray([a.landmark_id for a in assoc], i32),
        associated_mahalanobis2=np.asarray([a.mahalanobis2 for a in assoc], float),
        new_observations=np.asarray([n.observation for n in new], i32),
        new_ids=np.asarray([n.landmark_id for n in new], i32),
        rejected_observations=np.asarray([r.observation for r in rejected], i32),
        rejected_reasons=[str(r.reason) for r in rejected],
        rejected_ids=np.asarray([-1 if r.landmark_id is None else r.landmark_id for r in rejected], i32),
        rejected_mahalanobis2=np.asarray([math.nan if r.mahalanobis2 is None else r.mahalanobis2 for r in rejected],
                                         float),
        joint_nis=float(result.joint_nis) if result is not None else 0.0,
        error=error,
    )


def update_result_from_msg(msg: Any) -> UpdateResult:
    """What the update answered by an ``EkfState`` did with each observation."""
    associated = tuple(Association(int(o), int(i), float(d)) for o, i, d in
                       zip(msg.associated_observations, msg.associated_ids, msg.associated_mahalanobis2))
    new = tuple(NewLandmark(int(o), int(i)) for o, i in zip(msg.new_observations, msg.new_ids))
    rejected = tuple(
        Rejection(int(o), str(r), None if int(i) < 0 else int(i), None if math.isnan(d) else float(d))
        for o, r, i, d in zip(msg.rejected_observations, msg.rejected_reasons, msg.rejected_ids,
                              msg.rejected_mahalanobis2))
    return UpdateResult(associated, new, rejected, float(msg.joint_nis))


def snapshot_from_msg(msg: Any) -> EkfSnapshot:
    mean = np.asarray(msg.mean, float)
    n = mean.size
    return EkfSnapshot(
        mean=mean,
        covariance=np.asarray(msg.covariance, float).reshape(n, n) if n else np.zeros((0, 0)),
        ids=tuple(int(i) for i in msg.ids),
        labels=tuple(str(lab) or None for lab in msg.labels),
        counts=tuple(int(c) for c in msg.counts),
        next_id=int(msg.next_id),
        retired=tuple(_landmark_from_msg(m) for m in msg.retired),
    )


def flat_points(points: Any) -> np.ndarray:
    return np.zeros(0) if points is None else np.asarray(points, float).reshape(-1)


def unflat_points(values: Sequence[float]) -> np.ndarray | None:
    a = np.asarray(values, float)
    return None if a.size == 0 else a.reshape(-1, 2)


def finite_stamp(value: float) -> float:
    return value if math.isfinite(value) and value >= 0 else 0.0
