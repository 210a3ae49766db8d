"""The robot node (a simulated robot on the topics of :mod:`seeknav.nodes.protocol`) and
:class:`RemoteRobot`, the :class:`~seeknav.robot.Robot` interface over those topics.

The robot node runs the simulator in lock-step: it publishes one tick's scan, camera frame,
odometry, transforms and clock, then its status; it waits for the step request of that tick
(the mission's commands in order and the seconds to let pass), applies it, steps, and
publishes the next tick. Ground truth never leaves the node except in its own ``truth.json``
at the end (for the evaluation that ``seeknav launch`` does).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from seeknav.geometry import Pose2
from seeknav.io.ros_msgs import (
    camera_info_msg,
    header_msg,
    image_from_msg,
    image_msg,
    odometry_msg,
    scan_from_msg,
    scan_msg,
    stamp_to_ns,
    static_frames,
    tf_msg,
    transform_msg,
    transforms_msg,
    typestore,
)
from seeknav.nodes import protocol as P
from seeknav.nodes.keys import LATCHED_QOS, QosProfile
from seeknav.nodes.transport import Node, NodeUnavailable
from seeknav.nodes.validate import WireGuard
from seeknav.robot import CameraFrame, Odometry, PushedSensors, RobotKind
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan, LaserSpec

__all__ = ["run_robot_node", "apply_commands", "RemoteRobot", "RobotDescription"]

LOCKSTEP_QOS = QosProfile(depth=50)  # reliable; deep enough that a tick's messages never push each other out


@dataclass(frozen=True, slots=True)
class RobotDescription:
    """What a node knows of the robot without asking it (its ``robot_description``): kind,
    laser, laser mounting and camera, from the same scenario file the robot node runs."""

    kind: RobotKind
    laser_spec: LaserSpec
    base_T_laser: Pose2
    camera: PinholeCamera | None

    @classmethod
    def of_scenario(cls, scenario: Any) -> "RobotDescription":
        """The robot section of a scenario (no world, no simulator)."""
        robot = scenario.robot
        return cls(robot.kind, robot.laser.spec, robot.laser.base_T_laser,
                   None if robot.camera is None else robot.camera.camera)


def run_robot_node(node: Node, scenario: Any, *, seed: int, out: Path | None = None, idle_timeout: float = 60.0,
                   start_timeout: float = 120.0, realtime: bool = False, duration: float | None = None,
                   dt: float = 0.1, bumper: str | None = "bumper", stop=lambda: False, log=print) -> dict[str, Any]:
    """Serve the simulated robot of ``scenario`` until the mission says it is done.

    In lock-step (the default) the first tick goes out once a subscriber of ``/robot/status``
    (the mission) is there, and each next one when the mission's step request arrives. With
    ``realtime`` the robot runs on the wall clock instead, ``dt`` at a time, and drives by the
    newest ``geometry_msgs/Twist`` on ``/cmd_vel`` (as a ROS 2 teleop or controller sends it;
    a command older than 0.5 s counts as stop), for ``duration`` simulated seconds or until
    ``stop()``. In real time the standard topics are relative names (``scan``, ``odom``,
    ``tf_static``, ``camera/image_raw``, ``cmd_vel``...), so the node's namespace applies, as
    on a namespaced ROS 2 robot.

    Each tick also says on ``bumper`` (``std_msgs/Bool``, ``None``: not published) whether the
    body touched something since the last tick (the simulator's contact).

    Returns (and writes to ``out/truth.json`` when ``out`` is given) the ground truth of the
    run: the true path, bumps and final time.

    Raises
    ------
    NodeUnavailable
        No step request came for ``idle_timeout`` seconds.
    """
    from seeknav.sim.simulator import Simulation

    sim = Simulation(scenario, seed=seed)
    robot = sim.robot
    T = typestore().types
    name = (lambda topic: topic.lstrip("/")) if realtime else (lambda topic: topic)  # noqa: E731
    pubs = {
        "clock": node.publisher(P.CLOCK, "rosgraph_msgs/msg/Clock", LOCKSTEP_QOS),
        "scan": node.publisher(name(P.SCAN), "sensor_msgs/msg/LaserScan", LOCKSTEP_QOS),
        "image": node.publisher(name(P.IMAGE), "sensor_msgs/msg/Image", LOCKSTEP_QOS),
        "info": node.publisher(name(P.CAMERA_INFO), "sensor_msgs/msg/CameraInfo", LOCKSTEP_QOS),
        "odom": node.publisher(name(P.ODOM), "nav_msgs/msg/Odometry", LOCKSTEP_QOS),
        "tf": node.publisher(name(P.TF), "tf2_msgs/msg/TFMessage", LOCKSTEP_QOS),
        "status": node.publisher(P.ROBOT_STATUS, "seeknav_msgs/msg/RobotStatus", LOCKSTEP_QOS),
    }
    contact = None if bumper is None else node.publisher(bumper, "std_msgs/msg/Bool", QosProfile(depth=50))
    laser = sim.scenario.robot.laser
    frames = static_frames(robot.base_T_laser, laser_z=laser.height,
                           camera_mount=None if robot.camera is None else robot.camera.mount)
    statics = [transform_msg(0.0, parent, child, pose, z=z, rotation=r) for parent, child, pose, z, r in frames]
    node.publisher(name(P.TF_STATIC), "tf2_msgs/msg/TFMessage", LATCHED_QOS).publish(transforms_msg(statics))
    steps = node.subscription(P.ROBOT_STEP, "seeknav_msgs/msg/StepRequest", LOCKSTEP_QOS, drop_stale=False)
    guard = WireGuard(log)
    truth = [_pose_list(sim.time, sim.truth.pose())]
    tick = 0

    def publish_tick(tick: int) -> None:
        now = sim.time
        scan, frame, odom = robot.latest_scan(), robot.latest_image(), robot.odometry()
        pubs["clock"].publish(P.clock_msg(now))
        if scan is not None:
            pubs["scan"].publish(scan_msg(scan, time_increment=laser.spec.time_increment,
                                          scan_time=laser.spec.scan_time))
        if frame is not None:
            pubs["info"].publish(camera_info_msg(frame))
            pubs["image"].publish(image_msg(frame))
        pubs["odom"].publish(odometry_msg(odom))
        pubs["tf"].publish(tf_msg(odom.stamp, "odom", "base_link", odom.odom_T_base))
        if contact is not None:
            contact.publish(T["std_msgs/msg/Bool"](data=robot.bumped()))
        pubs["status"].publish(T["seeknav_msgs/msg/RobotStatus"](
            header=header_msg(stamp_to_ns(now, what="status"), "base_link"), tick=tick, time=float(now),
            moving=robot.is_moving(), has_scan=scan is not None, has_image=frame is not None,
            odom_stamp=float(odom.stamp), odom_pose=P.pose2d_msg(odom.odom_T_base), v=float(odom.v), w=float(odom.w)))

    if realtime:
        tick = _run_realtime(node, robot, sim, publish_tick, truth, dt=dt, duration=duration, stop=stop, log=log,
                             guard=guard, cmd_vel=name(P.CMD_VEL))
        return _finish(sim, tick, truth, out, log)
    log(f"robot: {scenario.name}, seed {seed}, waiting for a mission on {node.resolve(P.ROBOT_STATUS)}")
    if not node.context.wait_for("MS", node.resolve(P.ROBOT_STATUS), start_timeout):
        raise NodeUnavailable(f"robot: no mission subscribed to {P.ROBOT_STATUS} within {start_timeout:g} s")
    time.sleep(0.2)  # the subscriber's declaration travels beside its token
    publish_tick(tick)
    log("robot: serving")
    while True:
        item = steps.wait(timeout=idle_timeout)
        if item is None:
            raise NodeUnavailable(f"robot: no step request for {idle_timeout:g} s (is the mission running?)")
        req = item.msg
        if not guard.accept(P.ROBOT_STEP, "seeknav_msgs/msg/StepRequest", req):
            continue
        if int(req.tick) != tick:  # a stale or repeated request: the tick it answers has passed
            continue
        apply_commands(robot, req.commands)
        if req.done:
            break
        robot.step(float(req.dt))
        truth.append(_pose_list(sim.time, sim.truth.pose()))
        tick += 1
        publish_tick(tick)
    return _finish(sim, tick, truth, out, log)


def apply_commands(robot: Any, commands: Any) -> None:
    """Give ``robot`` the ``seeknav_msgs/RobotCommand`` list of one (validated) step request."""
    for c in commands:
        if c.kind == P.VELOCITY:
            robot.command_velocity(float(c.v), float(c.w))
        elif c.kind == P.STEP:
            robot.command_step(P.pose_from_pose2d(c.step))
        elif c.kind == P.STOP:
            robot.stop()


def _run_realtime(node: Node, robot: Any, sim: Any, publish_tick: Any, truth: list, *, dt: float,
                  duration: float | None, stop: Any, log: Any, guard: WireGuard, cmd_vel: str) -> int:
    """Drive by ``cmd_vel`` on the wall clock; returns the ticks done."""
    cmd = node.subscription(cmd_vel, "geometry_msgs/msg/Twist", drop_stale=False)
    tick, last_cmd, due = 0, -math.inf, time.monotonic()
    publish_tick(tick)
    log(f"robot: running in real time, driven by {node.resolve(cmd_vel)}")
    while not stop() and (duration is None or sim.time < duration):
        items = [i for i in cmd.take_all() if guard.accept(cmd_vel, "geometry_msgs/msg/Twist", i.msg)]
        if items:
            twist = items[-1].msg
            robot.command_velocity(float(twist.linear.x), float(twist.angular.z))
            last_cmd = time.monotonic()
        elif time.monotonic() - last_cmd > 0.5 and robot.is_moving():
            robot.stop()  # no command for half a second: stop, as a base controller's watchdog does
        robot.step(dt)
        truth.append(_pose_list(sim.time, sim.truth.pose()))
        tick += 1
        publish_tick(tick)
        # the next tick dt after this one was due; a late tick is not caught up with a burst of
        # ticks (the simulation's real-time factor drops below 1 on a slow computer instead)
        due = max(due + dt, time.monotonic())
        time.sleep(max(0.0, due - time.monotonic()))
    return tick


def _finish(sim: Any, tick: int, truth: list, out: Path | None, log: Any) -> dict[str, Any]:
    from seeknav.io.atomic import write_json_atomic

    result = {"simulated_s": round(sim.time, 3), "ticks": tick, "bumps": sim.truth.bumps(), "truth_path": truth,
              # where the posters are at the end (a fault may have moved one)
              "landmarks": {p.name: [round(float(v), 4) for v in p.center[:2]] for p in sim.world.posters}}
    if out is not None:
        write_json_atomic(Path(out) / "truth.json", result)
    log(f"robot: done after {tick} ticks, {sim.time:.1f} s simulated")
    return result


def _pose_list(t: float, pose: Pose2) -> list[float]:
    return [round(t, 4), round(pose.x, 6), round(pose.y, 6), round(pose.theta, 6)]


class RemoteRobot(PushedSensors):
    """The :class:`~seeknav.robot.Robot` interface of a robot node, in lock-step.

    Commands are collected during a tick and sent with :meth:`step`, which then waits for the
    robot node's next tick. A missing tick raises :class:`NodeUnavailable` after ``timeout``.
    """

    def __init__(self, node: Node, description: RobotDescription, *, timeout: float = 10.0) -> None:
        self.node = node
        self.description = description
        self.timeout = timeout
        self._T = typestore().types
        self._step_pub = node.publisher(P.ROBOT_STEP, "seeknav_msgs/msg/StepRequest", LOCKSTEP_QOS)
        self._status = node.subscription(P.ROBOT_STATUS, "seeknav_msgs/msg/RobotStatus", LOCKSTEP_QOS,
                                         drop_stale=False)
        self._scans = node.subscription(P.SCAN, "sensor_msgs/msg/LaserScan", LOCKSTEP_QOS)
        self._images = node.subscription(P.IMAGE, "sensor_msgs/msg/Image", LOCKSTEP_QOS)
        self._odoms = node.subscription(P.ODOM, "nav_msgs/msg/Odometry", LOCKSTEP_QOS)
        self._commands: list[Any] = []
        self._tick = -1
        self._now = 0.0
        self._moving = False
        self._scan: LaserScan | None = None
        self._frame: CameraFrame | None = None
        self._odom = Odometry(0.0, Pose2())
        self.idle_ticks = 0
        self._guard = WireGuard()

    # -------------------------------------------------------------------- lock-step
    def wait_ready(self, timeout: float = 30.0) -> None:
        """Wait for the robot node's first tick (call it before the mission starts)."""
        self._read_tick(timeout)

    def _read_tick(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        while True:
            item = self._status.wait(timeout=max(0.0, end - time.monotonic()))
            if item is None:
                raise NodeUnavailable(f"robot: no tick after {self._tick} within {timeout:g} s")
            if not self._guard.accept(P.ROBOT_STATUS, "seeknav_msgs/msg/RobotStatus", item.msg):
                continue
            if int(item.msg.tick) > self._tick:
                break
        status = item.msg
        self._tick = int(status.tick)
        self._now = float(status.time)
        self._moving = bool(status.moving)
        scan = self._latest(self._scans, end) if status.has_scan else None
        frame = self._latest(self._images, end) if status.has_image else None
        if scan is not None and not self._guard.accept(P.SCAN, "sensor_msgs/msg/LaserScan", scan.msg):
            scan = None
        if frame is not None and not self._guard.accept(P.IMAGE, "sensor_msgs/msg/Image", frame.msg):
            frame = None
        self._odoms.take_all()  # /odom is for ROS tools; the status has the same odometry unrounded
        self._scan = None if scan is None else self._scan_from(scan.msg)
        self._frame = None if frame is None else self._frame_from(frame.msg)
        self._odom = Odometry(float(status.odom_stamp), P.pose_from_pose2d(status.odom_pose), float(status.v),
                              float(status.w))

    @staticmethod
    def _latest(sub: Any, end: float) -> Any:
        """The newest message of this tick (it was published before the status, so it is queued)."""
        items = sub.take_all()
        if not items:
            first = sub.wait(timeout=max(0.0, end - time.monotonic()))
            items = [first] if first is not None else []
            items += sub.take_all()
        return items[-1] if items else None

    def _scan_from(self, msg: Any) -> LaserScan:
        """The scan of a message; when it is the described laser's (same beams, the same angles
        to float32 precision) its geometry is the description's exact one, as a ROS node takes
        it from the robot description rather than from the message's float32 fields."""
        scan = scan_from_msg(msg)
        spec = self.description.laser_spec
        if (scan.ranges.size == spec.n_beams and abs(scan.angle_min - spec.angle_min) < 1e-6
                and abs(scan.angle_increment - spec.angle_increment) < 1e-9):
            return spec.scan(scan.ranges, stamp=scan.stamp, frame_id=scan.frame_id)
        return scan

    def _frame_from(self, msg: Any) -> CameraFrame:
        cam = self.description.camera
        return CameraFrame(stamp=float(msg.header.stamp.sec) + msg.header.stamp.nanosec * 1e-9,
                           image=image_from_msg(msg), camera=cam, frame_id=str(msg.header.frame_id))

    def _send(self, dt: float, *, done: bool = False) -> None:
        self._step_pub.publish(self._T["seeknav_msgs/msg/StepRequest"](
            header=header_msg(stamp_to_ns(self._now, what="step"), "base_link"), tick=self._tick,
            commands=self._commands, dt=float(dt), done=done))
        self._commands = []

    def step(self, dt: float) -> None:
        self._send(dt)
        self._read_tick(self.timeout)

    def idle_step(self, dt: float = 0.1) -> None:
        """Stop and let ``dt`` pass (while the mission waits for another node)."""
        self._commands = [P.command_msg(P.STOP)]
        self.idle_ticks += 1
        self.step(dt)

    def finish(self) -> None:
        """Tell the robot node the run is over (it stops, writes its truth and exits)."""
        self._commands.append(P.command_msg(P.STOP))
        self._send(0.0, done=True)

    # -------------------------------------------------------------------- the Robot interface
    @property
    def kind(self) -> RobotKind:
        return self.description.kind

    @property
    def laser_spec(self) -> LaserSpec:
        return self.description.laser_spec

    @property
    def base_T_laser(self) -> Pose2:
        return self.description.base_T_laser

    @property
    def camera(self) -> PinholeCamera | None:
        return self.description.camera

    def now(self) -> float:
        return self._now

    def command_velocity(self, v: float, w: float) -> None:
        self._commands.append(P.command_msg(P.VELOCITY, v=v, w=w))

    def command_step(self, step: Pose2) -> None:
        self._commands.append(P.command_msg(P.STEP, step=step))
        self._moving = True

    def stop(self) -> None:
        self._commands.append(P.command_msg(P.STOP))
        self._moving = False

    def is_moving(self) -> bool:
        return self._moving

