"""The SLAM node (EKF-SLAM as a service) and :class:`RemoteSlam`, the filter's interface over it.

The node serves ``/slam/ekf``: each request (reset, predict, update, retire, restore, or
just "state") is applied once, in order, and answered with the whole filter state
(``EkfState``); the state also goes out latched on ``/slam/state`` and the pose on
``/slam/pose``. Requests carry a sequence number: a repeated request (a client retrying after
a lost reply) gets the stored answer instead of being applied twice.

:class:`RemoteSlam` keeps a local copy of the last state it was answered with, so reading
the pose or a landmark costs no round trip. When the node does not answer, it waits
(``on_wait`` lets the caller stop the robot and let time pass) until a SLAM node answers
again; a restarted node has lost its state, so the client hands it the copy and goes on.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Sequence

from seeknav.geometry import Pose2
from seeknav.io.ros_msgs import header_msg, pose_stamped_msg, stamp_to_ns, typestore
from seeknav.localization.ekf import landmark_ekf
from seeknav.nodes import protocol as P
from seeknav.nodes.keys import LATCHED_QOS
from seeknav.nodes.transport import Node, NodeUnavailable
from seeknav.nodes.validate import WireGuard
from seeknav.slam.ekf import EkfSlam, LandmarkEstimate, UpdateResult, WalkMotionModel
from seeknav.slam.observation import RangeBearing

__all__ = ["SlamService", "RemoteSlam"]


class SlamService:
    """The SLAM node's filter and its request handler (pure: no transport inside)."""

    def __init__(self) -> None:
        self.ekf: EkfSlam | None = None
        self.drift_per_m = 0.0
        self.applied = 0  # sequence of the last request applied
        self._last_reply: Any = None
        self.requests = 0

    def _new_filter(self, localization: str, drift_per_m: float, initial_pose: Pose2) -> EkfSlam:
        """The mission's filter from the localization stack: the request names where the
        mission's increments come from and the drift its motion model adds (none when they come
        from the laser), so the node runs the filter the mission would run in process."""
        self.drift_per_m = drift_per_m
        return landmark_ekf(localization=localization, drift_per_m=drift_per_m, initial_pose=initial_pose)

    def handle(self, req: Any) -> Any:
        """Apply one ``EkfRequest`` and return the ``EkfState`` reply."""
        self.requests += 1
        seq = int(req.sequence)
        stamp = float(req.header.stamp.sec) + req.header.stamp.nanosec * 1e-9
        op = int(req.op)
        if op == P.OP_STATE:
            return self._reply(stamp, self.applied)
        if seq <= self.applied and self._last_reply is not None and op != P.OP_RESTORE:
            return self._last_reply  # a retry of a request applied already
        result = None
        error = ""
        if op in (P.OP_RESET, P.OP_RESTORE):
            self.ekf = self._new_filter(str(req.localization), float(req.drift_per_m),
                                        P.pose_from_pose2d(req.initial_pose))
            if op == P.OP_RESTORE:
                self.ekf.restore(P.snapshot_from_msg(req.state))
        elif self.ekf is None:
            return self._reply(stamp, self.applied, error="not reset")
        elif op == P.OP_PREDICT:
            steps = float(req.steps)  # 0: the increment is not counted in steps (a SLAM increment)
            self.ekf.predict(P.pose_from_pose2d(req.increment), steps=steps if steps > 0 else None)
        elif op == P.OP_UPDATE:
            result = self.ekf.update([P.range_bearing_from_msg(z) for z in req.observations])
        elif op == P.OP_RETIRE:
            self.ekf.retire(int(req.landmark_id))
        else:
            return self._reply(stamp, self.applied, error=f"unknown op {op}")
        self.applied = seq
        self._last_reply = self._reply(stamp, seq, result=result, error=error)
        return self._last_reply

    def _reply(self, stamp: float, seq: int, *, result: UpdateResult | None = None, error: str = "") -> Any:
        if self.ekf is None:
            empty = EkfSlam(WalkMotionModel()).snapshot()
            return P.ekf_state_msg(empty, stamp=stamp, sequence=0, error=error or "not reset")
        return P.ekf_state_msg(self.ekf.snapshot(), stamp=stamp, sequence=seq, result=result, error=error)


def serve_slam(node: Node, *, log=print, stop: Callable[[], bool] = lambda: False) -> SlamService:
    """Run the SLAM service on ``node`` until ``stop()`` (or the process ends)."""
    service = SlamService()
    state_pub = node.publisher(P.SLAM_STATE, "seeknav_msgs/msg/EkfState", LATCHED_QOS)
    pose_pub = node.publisher(P.SLAM_POSE, "geometry_msgs/msg/PoseStamped")

    guard = WireGuard(log)

    def handle(req: Any) -> Any:
        guard.require(P.SLAM_SERVICE, "seeknav_msgs/msg/EkfRequest", req)
        reply = service.handle(req)
        if service.ekf is not None and not reply.error:
            state_pub.publish(reply)
            stamp = float(req.header.stamp.sec) + req.header.stamp.nanosec * 1e-9
            pose_pub.publish(pose_stamped_msg(stamp, service.ekf.pose))
        return reply

    node.service(P.SLAM_SERVICE, P.SLAM_SRV, handle)
    log("slam: serving /slam/ekf")
    while not stop():
        time.sleep(0.05)
    return service


class RemoteSlam:
    """:class:`~seeknav.slam.ekf.EkfSlam`'s interface, answered by a SLAM node.

    Parameters
    ----------
    node
        The client's node.
    drift_per_m
        The walk's calibrated heading drift (radians per metre) for the node's motion model.
    localization
        Where the mission's increments come from (:data:`seeknav.localization.LOCALIZATIONS`;
        the motion model follows it, :func:`seeknav.localization.ekf.walk_motion_model`).
    initial_pose
        ``map_T_base`` at the start.
    clock
        The robot's clock (stamps of the requests).
    on_wait
        Called repeatedly while the SLAM node does not answer (the mission stops the robot and
        lets time pass in it); ``on_pause(reason)`` and ``on_resume()`` mark the interval.
    timeout
        Seconds a request may take before the node counts as gone.
    give_up_after
        Seconds of waiting after which :class:`NodeUnavailable` is raised.
    """

    def __init__(self, node: Node, *, drift_per_m: float, initial_pose: Pose2, clock: Callable[[], float],
                 localization: str = "odometry",
                 on_wait: Callable[[], None] = lambda: time.sleep(0.1),
                 on_pause: Callable[[str], None] = lambda reason: None, on_resume: Callable[[], None] = lambda: None,
                 timeout: float = 1.0, give_up_after: float = 120.0) -> None:
        self._T = typestore().types
        self._client = node.client(P.SLAM_SERVICE, P.SLAM_SRV)
        self._drift = float(drift_per_m)
        self._localization = localization
        self._initial = initial_pose
        self._clock = clock
        self._on_wait, self._on_pause, self._on_resume = on_wait, on_pause, on_resume
        self.timeout, self.give_up_after = timeout, give_up_after
        self._seq = 0
        self._mirror = landmark_ekf(localization=localization, drift_per_m=self._drift, initial_pose=initial_pose)
        self.calls = 0
        self.pauses: list[tuple[float, float]] = []
        self._guard = WireGuard()
        self._request(P.OP_RESET)

    # -------------------------------------------------------------------- requests
    def _message(self, op: int, seq: int, **fields: Any) -> Any:
        T = self._T
        zero = P.pose2d_msg(Pose2())
        values = dict(
            header=header_msg(stamp_to_ns(max(self._clock(), 0.0), what="slam request"), "map"), sequence=seq, op=op,
            increment=zero, steps=1.0, observations=[], landmark_id=-1, drift_per_m=self._drift,
            localization=self._localization,
            initial_pose=P.pose2d_msg(self._initial),
            state=P.ekf_state_msg(self._mirror.snapshot(), stamp=0.0, sequence=self._seq))
        values.update(fields)
        return T["seeknav_msgs/msg/EkfRequest"](**values)

    def _request(self, op: int, **fields: Any) -> Any:
        self._seq += 1
        seq = self._seq
        paused_at = None
        started = time.monotonic()
        while True:
            try:
                reply = self._client.call(self._message(op, seq, **fields), timeout=self.timeout)
                self.calls += 1
                if op != P.OP_RESET and (reply.error == "not reset" or int(reply.sequence) < seq - 1):
                    # a new SLAM node that never saw this run: give it the last state we know
                    self._client.call(self._message(P.OP_RESTORE, seq - 1), timeout=self.timeout)
                    reply = self._client.call(self._message(op, seq, **fields), timeout=self.timeout)
                if reply.error:
                    raise NodeUnavailable(f"slam: {reply.error}")
                if not self._guard.accept(P.SLAM_SERVICE, "seeknav_msgs/msg/EkfState", reply):
                    raise NodeUnavailable("slam: a reply out of range (dropped)")
                break
            except NodeUnavailable:
                if paused_at is None:
                    paused_at = self._clock()
                    self._on_pause("slam node not answering")
                if time.monotonic() - started > self.give_up_after:
                    raise NodeUnavailable(f"slam: no SLAM node for {self.give_up_after:g} s") from None
                self._on_wait()
        if paused_at is not None:
            self.pauses.append((paused_at, self._clock()))
            self._on_resume()
        self._mirror.restore(P.snapshot_from_msg(reply))
        return reply

    # -------------------------------------------------------------------- EkfSlam's interface
    def predict(self, increment: Pose2, *, steps: float | None = None) -> None:
        self._request(P.OP_PREDICT, increment=P.pose2d_msg(increment), steps=0.0 if steps is None else float(steps))

    def update(self, observations: Sequence[RangeBearing]) -> UpdateResult:
        obs = list(observations)
        reply = self._request(P.OP_UPDATE, observations=[P.range_bearing_msg(z) for z in obs])
        return P.update_result_from_msg(reply)

    def retire(self, landmark_id: int) -> LandmarkEstimate:
        est = self._mirror.landmark(landmark_id)
        self._request(P.OP_RETIRE, landmark_id=int(landmark_id))
        return est

    @property
    def motion(self) -> Any:
        """The motion model, the node's as the mirror's (the mission chooses how to predict by it)."""
        return self._mirror.motion

    @property
    def pose(self) -> Pose2:
        return self._mirror.pose

    @property
    def pose_covariance(self) -> Any:
        return self._mirror.pose_covariance

    @property
    def landmarks(self) -> tuple[LandmarkEstimate, ...]:
        return self._mirror.landmarks

    @property
    def retired(self) -> tuple[LandmarkEstimate, ...]:
        return self._mirror.retired

    def landmark(self, landmark_id: int) -> LandmarkEstimate:
        return self._mirror.landmark(landmark_id)

    def snapshot(self) -> Any:
        return self._mirror.snapshot()
