"""Class 1 of issue 20: every message from the wire is untrusted. 10^4 random and adversarial
messages per subscribed topic and service request go through CDR and the node's validation
(:mod:`seeknav.nodes.validate`); what passes is applied to the node's real state, and nothing
raises, hangs or grows; the node then still answers a good request as before. An end-to-end
run floods a robot node over Zenoh and checks it still steps.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import zlib

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io import ros_msgs as R
from seeknav.io.ros_msgs import header_msg, typestore
from seeknav.nodes import protocol as P
from seeknav.nodes.slam import SlamService
from seeknav.nodes.validate import CHECKS, WireGuard, check_message, max_bytes
from seeknav.robot import CameraFrame, Odometry
from seeknav.sensors.camera import nao_head_camera
from seeknav.sensors.laser import HOKUYO_URG04LX
from seeknav.slam.ekf import EkfSlam, WalkMotionModel
from seeknav.slam.grid import OccupancyGrid
from seeknav.slam.observation import RangeBearing

N = 10_000
FLOATS = [math.nan, math.inf, -math.inf, -5.0, 1e7, -1e7, 1e300, -1e300, 0.0, 5e-324]
INTS = [-1, -(2**31), 2**31 - 1, 2**32 - 1, 10**6, 0]


def good_messages() -> dict[str, tuple[str, object]]:
    """topic -> (type, a good message) for every topic and service request a node takes."""
    T = typestore().types
    cam = nao_head_camera()
    frame = CameraFrame(1.25, np.zeros((cam.height, cam.width), np.uint8), cam)
    image = dataclasses.replace(R.image_msg(frame), height=48, width=64, step=64, data=np.zeros(48 * 64, np.uint8))
    grid = OccupancyGrid(resolution=0.05, origin=(-1.0, 2.0), shape=(6, 9))
    V3 = T["geometry_msgs/msg/Vector3"]
    obs = RangeBearing.from_sigmas(2.0, 0.1, range_sigma=0.03, bearing_sigma=0.02, label="F1")
    snap = EkfSlam(WalkMotionModel()).snapshot()
    ekf = T["seeknav_msgs/msg/EkfRequest"](
        header=header_msg(100_000_000, "map"), sequence=2, op=P.OP_UPDATE, increment=P.pose2d_msg(Pose2(0.05, 0, 0.01)),
        steps=1.0, observations=[P.range_bearing_msg(obs)], landmark_id=-1, drift_per_m=0.05, localization="odometry",
        initial_pose=P.pose2d_msg(Pose2(1, 2, 0.5)), state=P.ekf_state_msg(snap, stamp=0.0, sequence=0))
    return {
        P.CMD_VEL: ("geometry_msgs/msg/Twist", T["geometry_msgs/msg/Twist"](linear=V3(x=0.2, y=0.0, z=0.0),
                                                                            angular=V3(x=0.0, y=0.0, z=-0.3))),
        P.ROBOT_STEP: ("seeknav_msgs/msg/StepRequest", T["seeknav_msgs/msg/StepRequest"](
            header=header_msg(6_000_000_000, "base_link"), tick=0,
            commands=[P.command_msg(P.VELOCITY, v=0.1, w=0.2), P.command_msg(P.STEP, step=Pose2(0.04, 0, 0.1))],
            dt=0.1, done=False)),
        P.IMAGE: ("sensor_msgs/msg/Image", image),
        P.SCAN: ("sensor_msgs/msg/LaserScan", R.scan_msg(HOKUYO_URG04LX.scan(np.full(682, 2.0), stamp=1.5))),
        P.ODOM: ("nav_msgs/msg/Odometry", R.odometry_msg(Odometry(2.0, Pose2(1.0, -2.0, 0.7), 0.1, 0.2))),
        P.MAP: ("nav_msgs/msg/OccupancyGrid", R.occupancy_grid_msg(3.0, grid)),
        P.GOAL: ("geometry_msgs/msg/PoseStamped", R.pose_stamped_msg(5.0, Pose2(3.0, 4.0, 1.0))),
        P.ROBOT_STATUS: ("seeknav_msgs/msg/RobotStatus", T["seeknav_msgs/msg/RobotStatus"](
            header=header_msg(1_000_000_000, "base_link"), tick=3, time=1.0, moving=True, has_scan=True,
            has_image=False, odom_stamp=1.0, odom_pose=P.pose2d_msg(Pose2(1, 0, 0)), v=0.1, w=0.0)),
        P.SLAM_SERVICE: ("seeknav_msgs/msg/EkfRequest", ekf),
        P.RECOGNIZE_SERVICE: ("seeknav_msgs/msg/RecognizeRequest", T["seeknav_msgs/msg/RecognizeRequest"](
            header=header_msg(1_000_000_000, "camera"), sequence=1, names=["F1", "F2"])),
        # the replies the mission takes
        P.SLAM_SERVICE + "#reply": ("seeknav_msgs/msg/EkfState", P.ekf_state_msg(snap, stamp=1.0, sequence=3)),
        P.RECOGNIZE_SERVICE + "#reply": ("seeknav_msgs/msg/RecognizeReply", T["seeknav_msgs/msg/RecognizeReply"](
            header=header_msg(1_000_000_000, "camera"), sequence=1, frame_found=True, results=[
                T["seeknav_msgs/msg/Recognition"](name="F1", found=True, score=9, inliers=7,
                                                  outline=np.array([0.0, 0, 10, 0, 10, 10, 0, 10]),
                                                  model_points=np.array([1.0, 2.0]), scene_points=np.array([3.0, 4.0]))])),
    }


def _leaves(msg, path=()):
    """Paths to every field of a message (lists and arrays are leaves, so are their elements)."""
    for f in dataclasses.fields(msg):
        value = getattr(msg, f.name)
        here = path + (f.name,)
        if dataclasses.is_dataclass(value):
            yield from _leaves(value, here)
        else:
            yield here
            if isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
                yield from _leaves(value[0], here + (0,))


def _set(msg, path, value):
    head, rest = path[0], path[1:]
    if isinstance(msg, list):
        out = list(msg)
        out[head] = _set(out[head], rest, value) if rest else value
        return out
    current = getattr(msg, head)
    return dataclasses.replace(msg, **{head: _set(current, rest, value) if rest else value})


def _adversarial(value, rng):
    if isinstance(value, bool):
        return not value
    if isinstance(value, float):
        return FLOATS[rng.integers(len(FLOATS))] if rng.random() < 0.8 else float(rng.normal() * 10 ** rng.integers(0, 12))
    if isinstance(value, int):
        return INTS[rng.integers(len(INTS))]
    if isinstance(value, str):
        return ["", "x" * 10_000, "\x00\xff", "é" * 300][rng.integers(4)]
    if isinstance(value, np.ndarray):
        kind = rng.integers(4)
        if kind == 0:
            return value[:0]
        if kind == 1:
            return np.resize(value, value.size * 3 + 1)
        out = value.copy()
        if out.size and out.dtype.kind == "f":
            with np.errstate(over="ignore"):
                out[rng.integers(out.size)] = FLOATS[rng.integers(len(FLOATS))]
        elif out.size:
            out[rng.integers(out.size)] = np.iinfo(out.dtype).max
        return out
    if isinstance(value, list):
        return [] if rng.random() < 0.3 or not value else value * int(rng.integers(2, 70))
    return value


def adversarial_messages(msgtype: str, good, rng, n: int):
    """``n`` CDR payloads: most a good message with 1-3 fields made adversarial, some random bytes."""
    store = typestore()
    leaves = list(_leaves(good))
    raw_good = bytes(store.serialize_cdr(good, msgtype))
    for i in range(n):
        if i % 10 == 9:  # corrupt bytes: truncated, flipped, random
            raw = bytearray(raw_good[: rng.integers(len(raw_good) + 1)])
            for _ in range(rng.integers(0, 8)):
                if raw:
                    raw[rng.integers(len(raw))] = rng.integers(256)
            yield bytes(raw)
            continue
        msg = good
        for _ in range(rng.integers(1, 4)):
            path = leaves[rng.integers(len(leaves))]
            try:
                current = msg
                for p in path:
                    current = current[p] if isinstance(p, int) else getattr(current, p)
                msg = _set(msg, path, _adversarial(current, rng))
            except (IndexError, TypeError):
                continue
        try:
            yield bytes(store.serialize_cdr(msg, msgtype))
        except Exception:  # noqa: BLE001 - a value CDR cannot carry never reaches a node
            yield raw_good[:-1]


def take(topic: str, msgtype: str, raw: bytes, guard: WireGuard):
    """What a node does with one sample: size cap, decode, validate; the message or ``None``."""
    if len(raw) > max_bytes(topic):
        return None
    try:
        msg = typestore().deserialize_cdr(raw, msgtype)
    except Exception:  # noqa: BLE001 - the transport counts and drops it
        return None
    return msg if guard.accept(topic, msgtype, msg) else None


def test_every_taken_type_has_a_check():
    assert {t for t, _ in good_messages().values()} <= set(CHECKS)
    for topic, (msgtype, msg) in good_messages().items():
        check_message(msgtype, msg, topic=topic)  # the good ones pass


@pytest.mark.parametrize("topic", sorted(good_messages()))
def test_ten_thousand_adversarial_messages_are_dropped_or_safe(topic):
    msgtype, good = good_messages()[topic]
    rng = np.random.default_rng(zlib.crc32(topic.encode()))
    lines: list[str] = []
    guard = WireGuard(log=lines.append)
    service = SlamService()
    service.handle(_reset())
    for raw in adversarial_messages(msgtype, good, rng, N):
        msg = take(topic, msgtype, raw, guard)
        if msg is None:
            continue
        _apply(topic, msg, service)  # what the node does with it: must not raise
    assert guard.dropped[topic] > N // 10  # many adversarial messages are refused ...
    assert len(lines) < 100 and all("\n" not in line and topic in line for line in lines)  # ... each kind said once
    # the node's state is still sound: a good request is answered with finite numbers
    reply = service.handle(_predict(seq=10**6))
    assert not reply.error and np.all(np.isfinite(reply.mean)), reply.error


def _reset():
    T = typestore().types
    return T["seeknav_msgs/msg/EkfRequest"](
        header=header_msg(0, "map"), sequence=1, op=P.OP_RESET, increment=P.pose2d_msg(Pose2()), steps=0.0,
        observations=[], landmark_id=-1, drift_per_m=0.05, localization="odometry", initial_pose=P.pose2d_msg(Pose2()),
        state=P.ekf_state_msg(EkfSlam(WalkMotionModel()).snapshot(), stamp=0.0, sequence=0))


def _predict(seq: int):
    return dataclasses.replace(_reset(), op=P.OP_PREDICT, sequence=seq, increment=P.pose2d_msg(Pose2(0.05, 0, 0)),
                               steps=1.0)


def _apply(topic: str, msg, service: SlamService) -> None:
    """The conversions and state changes a node makes of an accepted message."""
    if topic == P.SLAM_SERVICE:
        service.handle(msg)
    elif topic == P.SLAM_SERVICE + "#reply":
        EkfSlam(WalkMotionModel()).restore(P.snapshot_from_msg(msg))  # what RemoteSlam does with it
    elif topic == P.RECOGNIZE_SERVICE + "#reply":
        for r in msg.results:
            P.unflat_points(r.outline), P.unflat_points(r.model_points), P.unflat_points(r.scene_points)
    elif topic == P.IMAGE:
        R.image_from_msg(msg)
    elif topic == P.SCAN:
        R.scan_from_msg(msg).points()
    elif topic == P.MAP:
        R.grid_from_msg(msg)
    elif topic == P.GOAL:
        R.pose_from_msg(msg.pose)
    elif topic == P.ODOM:
        R.odometry_from_msg(msg)
    elif topic in (P.ROBOT_STEP, P.CMD_VEL, P.ROBOT_STATUS):
        _drive(topic, msg)


_SIM: dict = {}


def _drive(topic: str, msg) -> None:
    """Apply a command to a real simulated robot, as the robot node does."""
    from seeknav.sim import load_scenario
    from seeknav.sim.simulator import Simulation

    if "sim" not in _SIM:
        _SIM["sim"] = Simulation(load_scenario("nao-three-landmarks"), seed=0)
    robot = _SIM["sim"].robot
    if topic == P.CMD_VEL:
        robot.command_velocity(float(msg.linear.x), float(msg.angular.z))
    elif topic == P.ROBOT_STEP:
        from seeknav.nodes.robot import apply_commands

        apply_commands(robot, msg.commands)
        assert 0.0 <= msg.dt <= 10.0
    else:
        Odometry(float(msg.odom_stamp), P.pose_from_pose2d(msg.odom_pose), float(msg.v), float(msg.w))


def test_oversized_samples_are_refused_by_their_size():
    assert max_bytes("/ns/camera/image_raw") == max_bytes(P.IMAGE) < 100 << 20  # a 100 MB image is refused
    assert max_bytes("/robot/step") == 1 << 20


def test_the_examples_from_the_issue_are_refused_naming_the_field():
    T = typestore().types
    step = good_messages()[P.ROBOT_STEP][1]
    for field, value in (("dt", -5.0), ("dt", math.nan), ("dt", 1e7)):
        with pytest.raises(BadInput, match=f"/robot/step: {field}: "):
            check_message("seeknav_msgs/msg/StepRequest", dataclasses.replace(step, **{field: value}), topic=P.ROBOT_STEP)
    bad_cmd = dataclasses.replace(step, commands=[P.command_msg(P.VELOCITY, v=math.nan)])
    with pytest.raises(BadInput, match=r"commands\[0\].v: must be finite"):
        check_message("seeknav_msgs/msg/StepRequest", bad_cmd, topic=P.ROBOT_STEP)
    walk = dataclasses.replace(step, commands=[P.command_msg(P.STEP, step=Pose2(5.0, 0, 0))])
    with pytest.raises(BadInput, match=r"commands\[0\].step.x: 5 is out of range"):
        check_message("seeknav_msgs/msg/StepRequest", walk, topic=P.ROBOT_STEP)
    image = good_messages()[P.IMAGE][1]
    huge = dataclasses.replace(image, width=100_000, height=100_000, step=100_000)
    with pytest.raises(BadInput, match="/camera/image_raw: width: 100000x100000 pixels"):
        check_message("sensor_msgs/msg/Image", huge, topic=P.IMAGE)
    V3 = T["geometry_msgs/msg/Vector3"]
    zero_q = R.pose_stamped_msg(1.0, Pose2())
    zero_q = dataclasses.replace(zero_q, pose=dataclasses.replace(
        zero_q.pose, orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=0.0)))
    with pytest.raises(BadInput, match="pose.orientation: not a rotation"):
        check_message("geometry_msgs/msg/PoseStamped", zero_q, topic=P.GOAL)
    assert V3  # the type store has the geometry types


zenoh = pytest.importorskip("zenoh")


def test_a_flooded_robot_node_still_steps_over_zenoh(tmp_path):
    """Thousands of bad step requests (and corrupt bytes) on /robot/step: the robot node drops
    them, says so once per field, and answers the next good request with its next tick."""
    from seeknav.nodes.launch import free_port
    from seeknav.nodes.robot import LOCKSTEP_QOS, run_robot_node
    from seeknav.nodes.transport import Context, ZenohSettings
    from seeknav.sim import load_scenario

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    msgtype, good = good_messages()[P.ROBOT_STEP]
    lines: list[str] = []
    result: dict = {}
    with Context(ZenohSettings(listen=(endpoint,))) as server, Context(ZenohSettings(connect=(endpoint,))) as client:
        def serve():
            result["truth"] = run_robot_node(server.node("robot"), load_scenario("lab-five-goals"), seed=0,
                                             idle_timeout=30.0, start_timeout=30.0, log=lines.append)

        node = client.node("mission")
        status = node.subscription(P.ROBOT_STATUS, "seeknav_msgs/msg/RobotStatus", LOCKSTEP_QOS, drop_stale=False)
        pub = node.publisher(P.ROBOT_STEP, msgtype, LOCKSTEP_QOS)
        thread = threading.Thread(target=serve, daemon=True)
        thread.start()
        first = status.wait(timeout=60.0)
        assert first is not None and int(first.msg.tick) == 0
        rng = np.random.default_rng(5)
        sent = 0
        for raw in adversarial_messages(msgtype, good, rng, 3000):
            msg = None
            try:
                msg = typestore().deserialize_cdr(raw, msgtype)
            except Exception:  # noqa: BLE001
                pass
            if msg is not None and WireGuard(log=lambda s: None).accept(P.ROBOT_STEP, msgtype, msg):
                continue  # send only what must be refused: the tick must not move
            pub.publish_raw(raw)
            sent += 1
        pub.publish_raw(b"\0" * (2 << 20))  # over the topic's size cap
        time.sleep(0.5)
        pub.publish(good)  # tick 0, a good request: the robot steps
        second = status.wait(timeout=30.0)
        while second is not None and int(second.msg.tick) == 0:
            second = status.wait(timeout=30.0)
        assert second is not None and int(second.msg.tick) == 1
        pub.publish(dataclasses.replace(good, tick=1, done=True))
        thread.join(timeout=30.0)
    assert sent > 2000 and not thread.is_alive()
    dropped = [line for line in lines if "dropped" in line]
    assert dropped and len(dropped) < 60 and all("/robot/step" in line for line in dropped)
