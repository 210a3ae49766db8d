"""A publisher process for the multi-process tests: every message type on its own topic.

Run as ``python peer_publisher.py ENDPOINT``: it listens on ENDPOINT and publishes
:func:`sample_messages` every 50 ms for at most 30 s (the test kills it sooner).
"""

from __future__ import annotations

import sys
import time

import numpy as np


def sample_messages() -> dict[str, tuple[str, object]]:
    """topic -> (type, message): one of each message type seeknav's nodes exchange."""
    from seeknav.geometry import Pose2
    from seeknav.io import ros_msgs as R
    from seeknav.io.ros_msgs import BoxDetection
    from seeknav.nodes import protocol as P
    from seeknav.robot import CameraFrame, Odometry
    from seeknav.sensors.camera import nao_head_camera
    from seeknav.sensors.laser import HOKUYO_URG04LX
    from seeknav.slam.grid import OccupancyGrid

    T = R.typestore().types
    rng = np.random.default_rng(7)
    ranges = rng.uniform(0.1, 4.0, 682)
    ranges[[3, 5]] = [np.nan, np.inf]
    cam = nao_head_camera()
    frame = CameraFrame(1.25, rng.integers(0, 256, (cam.height, cam.width), dtype=np.uint8), cam)
    grid = OccupancyGrid(resolution=0.05, origin=(-1.0, 2.0), shape=(6, 9))
    grid.logodds[:] = rng.uniform(-4, 4, grid.shape).astype(np.float32)
    twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.2, y=0.0, z=0.0),
                                         angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=-0.3))
    return {
        "/t/scan": ("sensor_msgs/msg/LaserScan", R.scan_msg(HOKUYO_URG04LX.scan(ranges, stamp=1.5))),
        "/t/image": ("sensor_msgs/msg/Image", R.image_msg(frame)),
        "/t/camera_info": ("sensor_msgs/msg/CameraInfo", R.camera_info_msg(frame)),
        "/t/odom": ("nav_msgs/msg/Odometry", R.odometry_msg(Odometry(2.0, Pose2(1.0, -2.0, 0.7), 0.1, 0.2))),
        "/t/map": ("nav_msgs/msg/OccupancyGrid", R.occupancy_grid_msg(3.0, grid)),
        "/t/path": ("nav_msgs/msg/Path", R.path_msg(3.5, [Pose2(0, 0, 0), Pose2(1, 1, 0.5)])),
        "/t/cmd_vel": ("geometry_msgs/msg/Twist", twist),
        "/t/tf": ("tf2_msgs/msg/TFMessage", R.tf_msg(4.0, "odom", "base_link", Pose2(0.5, 0.25, -1.0))),
        "/t/detections": ("vision_msgs/msg/Detection2DArray",
                          R.detections_msg(4.5, [BoxDetection((10.0, 20.0), (5.0, 6.0), class_id="F1", score=9.0)])),
        "/t/pose": ("geometry_msgs/msg/PoseStamped", R.pose_stamped_msg(5.0, Pose2(3.0, 4.0, 1.0))),
        "/t/clock": ("rosgraph_msgs/msg/Clock", P.clock_msg(5.5)),
        "/t/step": ("seeknav_msgs/msg/StepRequest", T["seeknav_msgs/msg/StepRequest"](
            header=R.header_msg(6_000_000_000, "base_link"), tick=60,
            commands=[P.command_msg(P.VELOCITY, v=0.1, w=0.2), P.command_msg(P.STEP, step=Pose2(0.04, 0, 0.1))],
            dt=0.1, done=False)),
    }


def main(endpoint: str) -> None:
    from seeknav.nodes.transport import Context, ZenohSettings

    with Context(ZenohSettings(listen=(endpoint,), router=None)) as ctx:
        node = ctx.node("peer_publisher")
        msgs = sample_messages()
        pubs = {topic: node.publisher(topic, msgtype) for topic, (msgtype, _) in msgs.items()}
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            for topic, (_, msg) in msgs.items():
                pubs[topic].publish(msg)
            time.sleep(0.05)


if __name__ == "__main__":
    main(sys.argv[1])
