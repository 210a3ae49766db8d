"""The SLAM node's request handling: applied once and in order, and a new node restored from
the state a client kept ends up where the old one was."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.io.ros_msgs import header_msg, typestore
from seeknav.nodes import protocol as P
from seeknav.nodes.slam import SlamService
from seeknav.slam.ekf import EkfSlam, WalkMotionModel
from seeknav.slam.observation import RangeBearing

DRIFT = math.radians(3.0)
START = Pose2(0.9, 2.0, math.pi / 2)


def request(seq: int, op: int, **fields):
    T = typestore().types
    values = dict(header=header_msg(seq * 100_000_000, "map"), sequence=seq, op=op, increment=P.pose2d_msg(Pose2()),
                  steps=1.0, observations=[], landmark_id=-1, drift_per_m=DRIFT, localization="odometry", initial_pose=P.pose2d_msg(START),
                  state=P.ekf_state_msg(EkfSlam(WalkMotionModel()).snapshot(), stamp=0.0, sequence=0))
    values.update(fields)
    return T["seeknav_msgs/msg/EkfRequest"](**values)


def z(r: float, b: float, label: str) -> RangeBearing:
    return RangeBearing.from_sigmas(r, b, range_sigma=0.03, bearing_sigma=0.02, label=label)


def run_requests(service: SlamService) -> list:
    return [
        service.handle(request(1, P.OP_RESET)),
        service.handle(request(2, P.OP_UPDATE, observations=[P.range_bearing_msg(z(2.0, 0.1, "F1"))])),
        service.handle(request(3, P.OP_PREDICT, increment=P.pose2d_msg(Pose2(0.06, 0.0, 0.01)), steps=1.0)),
        service.handle(request(4, P.OP_UPDATE, observations=[P.range_bearing_msg(z(1.95, 0.1, "F1"))])),
    ]


def test_the_service_computes_what_the_filter_computes() -> None:
    service = SlamService()
    replies = run_requests(service)
    ekf = EkfSlam(WalkMotionModel(heading_drift_per_m=DRIFT), initial_pose=START, new_landmarks="labelled")
    ekf.update([z(2.0, 0.1, "F1")])
    ekf.predict(Pose2(0.06, 0.0, 0.01), steps=1.0)
    result = ekf.update([z(1.95, 0.1, "F1")])
    snap = P.snapshot_from_msg(replies[-1])
    np.testing.assert_array_equal(snap.mean, ekf.mean)
    np.testing.assert_array_equal(snap.covariance, ekf.covariance)
    assert list(replies[1].new_ids) == [0] and list(replies[-1].associated_ids) == [a.landmark_id for a in result.associated]


def test_a_repeated_request_is_not_applied_twice() -> None:
    service = SlamService()
    run_requests(service)
    before = P.snapshot_from_msg(service.handle(request(0, P.OP_STATE))).mean
    again = service.handle(request(4, P.OP_UPDATE, observations=[P.range_bearing_msg(z(1.95, 0.1, "F1"))]))
    np.testing.assert_array_equal(P.snapshot_from_msg(again).mean, before)
    assert service.applied == 4


def test_a_new_node_restored_from_the_kept_state_goes_on_identically() -> None:
    old = SlamService()
    kept = P.snapshot_from_msg(run_requests(old)[-1])
    new = SlamService()
    assert new.handle(request(5, P.OP_PREDICT)).error == "not reset"  # what tells the client to restore
    new.handle(request(4, P.OP_RESTORE, state=P.ekf_state_msg(kept, stamp=0.0, sequence=4)))
    step = dict(increment=P.pose2d_msg(Pose2(0.05, 0.01, -0.02)), steps=1.0)
    a = P.snapshot_from_msg(old.handle(request(5, P.OP_PREDICT, **step)))
    b = P.snapshot_from_msg(new.handle(request(5, P.OP_PREDICT, **step)))
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.covariance, b.covariance)
    assert a.labels == b.labels == ("F1",)


def test_a_bad_snapshot_is_refused() -> None:
    from seeknav.errors import BadInput

    ekf = EkfSlam(WalkMotionModel())
    snap = ekf.snapshot()
    with pytest.raises(BadInput):
        ekf.restore(type(snap)(mean=np.zeros(5), covariance=np.zeros((5, 5)), ids=(), labels=(), counts=(), next_id=0))


def test_what_an_update_did_crosses_intact() -> None:
    ekf = EkfSlam(WalkMotionModel(heading_drift_per_m=DRIFT), initial_pose=START, new_landmarks="labelled")
    ekf.update([z(2.0, 0.1, "F1"), z(3.0, -0.4, "F2")])
    # F1 again, F2 far from its estimate (outside the gate), an unlabelled point (not mapped)
    result = ekf.update([z(2.0, 0.1, "F1"), z(4.5, 0.6, "F2"), z(1.0, 0.0, None)])
    assert result.associated and result.rejected
    msg = P.ekf_state_msg(ekf.snapshot(), stamp=1.0, sequence=2, result=result)
    back = P.update_result_from_msg(typestore().deserialize_cdr(
        typestore().serialize_cdr(msg, "seeknav_msgs/msg/EkfState"), "seeknav_msgs/msg/EkfState"))
    assert back == result
