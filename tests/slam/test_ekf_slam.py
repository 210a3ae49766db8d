"""EKF-SLAM: model Jacobians, convergence, gating, labels, JCBB, dynamic landmarks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2, wrap_angle
from seeknav.slam.ekf import (
    EkfSlam,
    OdometryMotionModel,
    RangeBearing,
    WalkMotionModel,
    compose_jacobians,
    landmark_from_range_bearing,
    range_bearing,
)
from seeknav.slam.errors import UnknownLandmark


def numeric_jacobian(f, x, *, angle_rows=(), eps=1e-6):
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = eps
        diff = np.asarray(f(x + d)) - np.asarray(f(x - d))
        for r in angle_rows:
            diff[r] = wrap_angle(diff[r])
        cols.append(diff / (2 * eps))
    return np.column_stack(cols)


POSES = [np.array([0.3, -1.2, 0.4]), np.array([-2.0, 0.5, 3.0]), np.array([1.0, 1.0, -2.5])]


@pytest.mark.parametrize("pose", POSES)
def test_compose_jacobians_match_finite_differences(pose):
    u = np.array([0.06, -0.01, 0.2])
    _, F_pose, F_inc = compose_jacobians(pose, u)
    np.testing.assert_allclose(F_pose, numeric_jacobian(lambda p: compose_jacobians(p, u)[0], pose, angle_rows=(2,)),
                               atol=1e-8)
    np.testing.assert_allclose(F_inc, numeric_jacobian(lambda v: compose_jacobians(pose, v)[0], u, angle_rows=(2,)),
                               atol=1e-8)


@pytest.mark.parametrize("pose", POSES)
def test_range_bearing_jacobians_match_finite_differences(pose):
    m = np.array([2.5, -0.7])
    _, H_pose, H_lm = range_bearing(pose, m)
    np.testing.assert_allclose(H_pose, numeric_jacobian(lambda p: range_bearing(p, m)[0], pose, angle_rows=(1,)),
                               atol=1e-7)
    np.testing.assert_allclose(H_lm, numeric_jacobian(lambda q: range_bearing(pose, q)[0], m, angle_rows=(1,)),
                               atol=1e-7)


@pytest.mark.parametrize("pose", POSES)
def test_inverse_observation_jacobians_and_round_trip(pose):
    z = np.array([2.2, -0.6])
    m, G_pose, G_z = landmark_from_range_bearing(pose, z)
    np.testing.assert_allclose(range_bearing(pose, m)[0], z, atol=1e-12)
    np.testing.assert_allclose(G_pose, numeric_jacobian(lambda p: landmark_from_range_bearing(p, z)[0], pose), atol=1e-7)
    np.testing.assert_allclose(G_z, numeric_jacobian(lambda q: landmark_from_range_bearing(pose, q)[0], z), atol=1e-7)


def test_walk_model_pose_jacobian_with_drift_matches_finite_differences():
    model = WalkMotionModel(heading_drift_per_m=math.radians(3.0))
    step = Pose2(0.06, 0.01, 0.05)
    pose = POSES[0]
    _, F, Q = model.propagate(pose, step)
    num = numeric_jacobian(lambda p: model.propagate(p, step)[0], pose, angle_rows=(2,))
    np.testing.assert_allclose(F, num, atol=1e-8)
    assert np.all(np.linalg.eigvalsh(Q) > 0)


def test_walk_model_applies_the_calibrated_drift_per_metre():
    model = WalkMotionModel(heading_drift_per_m=0.05)
    pose = np.zeros(3)
    for _ in range(20):  # 20 steps of 5 cm straight ahead: 1 m
        pose, _, _ = model.propagate(pose, Pose2(0.05, 0.0, 0.0))
    assert pose[2] == pytest.approx(0.05, abs=1e-9)
    assert pose[1] > 0.02  # the drift turned the walk to the left


def test_walk_model_turn_in_place_has_no_walking_noise():
    model = WalkMotionModel(step_sigma=(0.001, 0.001, 0.01), walk_sigma=(0.01, 0.01))
    _, _, Q_turn = model.propagate(np.zeros(3), Pose2(0.0, 0.0, 0.3))
    _, _, Q_walk = model.propagate(np.zeros(3), Pose2(0.06, 0.0, 0.0))
    assert Q_turn[0, 0] == pytest.approx(0.001**2, rel=1e-3)
    assert Q_walk[0, 0] == pytest.approx(0.001**2 + 0.01**2, rel=1e-3)


def test_odometry_model_covariance_does_not_depend_on_how_the_path_is_split():
    model = OdometryMotionModel()
    one = EkfSlam(model)
    one.predict(Pose2(1.0, 0.0, 0.0))
    many = EkfSlam(model)
    for _ in range(10):
        many.predict(Pose2(0.1, 0.0, 0.0))
    assert many.pose.is_close(one.pose, atol=1e-12)
    # translation and heading variances add up; the heading-induced lateral part differs at second order
    np.testing.assert_allclose(np.diag(many.pose_covariance)[[0, 2]], np.diag(one.pose_covariance)[[0, 2]], rtol=1e-4)


def test_landmark_seen_from_a_static_robot_converges():
    rng = np.random.default_rng(3)
    truth = np.array([2.0, 1.0])
    ekf = EkfSlam(OdometryMotionModel())
    sr, sb = 0.05, 0.02
    z_true, _, _ = range_bearing(np.zeros(3), truth)
    sigmas = []
    for _ in range(400):
        z = RangeBearing.from_sigmas(z_true[0] + rng.normal(0, sr), z_true[1] + rng.normal(0, sb),
                                     range_sigma=sr, bearing_sigma=sb)
        ekf.update([z])
        ekf.predict(Pose2())  # standing still
        sigmas.append(math.sqrt(np.trace(ekf.landmarks[0].covariance)))
    lm = ekf.landmarks[0]
    # about 1 % of the observations fall outside the 99 % gate and are rejected, not re-initialized
    assert ekf.n_landmarks == 1 and 390 <= lm.observations <= 400
    assert np.linalg.norm(lm.position - truth) < 0.01
    # the uncertainty shrinks like 1/sqrt(n)
    assert sigmas[-1] == pytest.approx(sigmas[0] / math.sqrt(lm.observations), rel=0.05)
    assert np.linalg.norm(ekf.pose.translation) < 1e-4  # a known start pose stays (nearly) put


def _one_landmark_filter(**kw) -> EkfSlam:
    ekf = EkfSlam(OdometryMotionModel(), **kw)
    ekf.add_landmark(RangeBearing.from_sigmas(3.0, 0.0, range_sigma=0.03, bearing_sigma=0.01))
    return ekf


def test_gating_rejects_a_far_landmark_and_keeps_the_map():
    ekf = _one_landmark_filter()
    before = ekf.mean
    # a point 1 m to the side of the landmark: far outside its gate, a different landmark
    far = RangeBearing.from_sigmas(math.hypot(3.0, 1.0), math.atan2(1.0, 3.0), range_sigma=0.03, bearing_sigma=0.01)
    result = ekf.update([far])
    assert result.associated == ()
    assert [n.observation for n in result.new] == [0]
    np.testing.assert_array_equal(ekf.mean[:5], before)  # the old landmark and the pose did not move
    assert ekf.n_landmarks == 2


def test_gating_rejects_a_spurious_observation():
    ekf = _one_landmark_filter(new_landmarks="labelled")
    before = ekf.mean
    # unlabelled clutter 1.5 m away from the landmark: not associated, and not made a landmark
    spurious = RangeBearing.from_sigmas(1.5, 0.0, range_sigma=0.03, bearing_sigma=0.01)
    result = ekf.update([spurious])
    assert result.associated == () and result.new == ()
    assert [(r.observation, r.reason) for r in result.rejected] == [(0, "not_initialized")]
    np.testing.assert_array_equal(ekf.mean, before)


def test_an_observation_between_gate_and_new_landmark_threshold_is_ambiguous():
    ekf = _one_landmark_filter()
    lm = ekf.landmarks[0]
    zhat, S0 = ekf.predict_observation(lm.id)
    R = np.diag([0.03**2, 0.01**2])
    S = S0 + R
    # a squared Mahalanobis distance of 14: beyond the 99 % gate (9.21), inside 99.99 % (18.4)
    offset = math.sqrt(14.0 * S[0, 0])
    result = ekf.update([RangeBearing(zhat[0] + offset, zhat[1], covariance=R)])
    assert [r.reason for r in result.rejected] == ["ambiguous"]
    assert result.rejected[0].mahalanobis2 == pytest.approx(14.0, rel=1e-6)
    assert ekf.n_landmarks == 1


def test_labels_are_respected_by_association():
    ekf = EkfSlam(OdometryMotionModel())
    a = ekf.add_landmark(RangeBearing.from_sigmas(3.0, 0.05, range_sigma=0.02, bearing_sigma=0.01, label="A"))
    b = ekf.add_landmark(RangeBearing.from_sigmas(3.0, -0.05, range_sigma=0.02, bearing_sigma=0.01, label="B"))
    # seen exactly where A is but recognized as B: never paired with A
    z = RangeBearing.from_sigmas(3.0, 0.05, range_sigma=0.02, bearing_sigma=0.01, label="B")
    result = ekf.update([z])
    assert result.associated == () and result.new == ()
    assert [(r.reason, r.landmark_id) for r in result.rejected] == [("label_outside_gate", b.id)]
    # unlabelled, the same observation is A's
    plain = RangeBearing.from_sigmas(3.0, 0.05, range_sigma=0.02, bearing_sigma=0.01)
    assert [x.landmark_id for x in ekf.update([plain]).associated] == [a.id]
    # a new label near an unlabelled landmark is associated with it, which then carries the label
    c = ekf.add_landmark(RangeBearing.from_sigmas(2.0, 1.0, range_sigma=0.02, bearing_sigma=0.01))
    named = RangeBearing.from_sigmas(2.0, 1.0, range_sigma=0.02, bearing_sigma=0.01, label="C")
    assert [x.landmark_id for x in ekf.update([named]).associated] == [c.id]
    assert ekf.find("C").id == c.id


def _jcbb_scene(association: str) -> tuple[EkfSlam, list[RangeBearing], list[int]]:
    """Two close landmarks, an uncertain heading, and a heading error that makes NN swap them."""
    ekf = EkfSlam(OdometryMotionModel(), association=association)
    ids = [ekf.add_landmark(RangeBearing.from_sigmas(math.hypot(3, y), math.atan2(y, 3), range_sigma=0.005,
                                                     bearing_sigma=0.001)).id for y in (-0.15, 0.15)]
    # the heading becomes uncertain (sigma 0.1 rad) without moving
    ekf.predict(Pose2(0.0, 0.0, 0.0))
    P = ekf.covariance
    ekf._P[2, 2] += 0.1**2  # white-box: inflate the heading variance only
    assert ekf.covariance[2, 2] > P[2, 2]
    # the robot is really turned by +0.1 rad, so both landmarks appear 0.1 rad to the right
    obs = []
    for y in (-0.15, 0.15):
        z, _, _ = range_bearing(np.array([0.0, 0.0, 0.1]), np.array([3.0, y]))
        obs.append(RangeBearing.from_sigmas(z[0], z[1], range_sigma=0.01, bearing_sigma=0.005))
    return ekf, obs, ids


def test_nearest_neighbour_swaps_the_landmarks_that_jcbb_pairs_correctly():
    ekf, obs, ids = _jcbb_scene("nn")
    nn = ekf.update(obs)
    assert {(a.observation, a.landmark_id) for a in nn.associated} == {(0, ids[1]), (1, ids[0])}  # wrong
    ekf, obs, ids = _jcbb_scene("jcbb")
    jc = ekf.update(obs)
    assert {(a.observation, a.landmark_id) for a in jc.associated} == {(0, ids[0]), (1, ids[1])}
    # the correction found the heading error
    assert ekf.pose.theta == pytest.approx(0.1, abs=0.01)


def test_jcbb_leaves_out_a_spurious_observation():
    ekf, obs, ids = _jcbb_scene("jcbb")
    z, _, _ = range_bearing(np.array([0.0, 0.0, 0.1]), np.array([3.3, 0.0]))  # clutter between them
    clutter = RangeBearing.from_sigmas(z[0], z[1], range_sigma=0.01, bearing_sigma=0.005)
    result = ekf.update([obs[0], clutter, obs[1]])
    assert {(a.observation, a.landmark_id) for a in result.associated} == {(0, ids[0]), (2, ids[1])}
    assert 1 not in {a.observation for a in result.associated}
    assert result.n_observations == 3


def test_retire_marginalizes_a_landmark_and_ids_are_never_reused():
    ekf = EkfSlam(OdometryMotionModel())
    f1 = ekf.add_landmark(RangeBearing.from_sigmas(2.0, 0.3, range_sigma=0.02, bearing_sigma=0.01, label="F1"))
    f2 = ekf.add_landmark(RangeBearing.from_sigmas(3.0, -0.4, range_sigma=0.02, bearing_sigma=0.01, label="F2"))
    ekf.predict(Pose2(0.5, 0.0, 0.1))
    keep = ekf.landmark(f2.id)
    cov_before = ekf.covariance
    gone = ekf.retire(f1.id)
    assert ekf.n_landmarks == 1 and ekf.mean.size == 5 and ekf.covariance.shape == (5, 5)
    assert ekf.retired[-1].id == f1.id and gone.label == "F1"
    np.testing.assert_array_equal(ekf.landmark(f2.id).position, keep.position)
    # marginalization keeps the remaining joint covariance block exactly
    idx = [0, 1, 2, 5, 6]
    np.testing.assert_array_equal(ekf.covariance, cov_before[np.ix_(idx, idx)])
    with pytest.raises(UnknownLandmark):
        ekf.retire(f1.id)
    # the walk back: a new landmark gets a fresh id, and F1's label may be used again
    b = ekf.update([RangeBearing.from_sigmas(1.0, 3.0, range_sigma=0.02, bearing_sigma=0.01, label="F1")])
    assert [n.landmark_id for n in b.new] == [2]


def test_update_result_partitions_the_observations():
    ekf = _one_landmark_filter(new_landmarks="labelled")
    zs = [
        RangeBearing.from_sigmas(3.0, 0.0, range_sigma=0.03, bearing_sigma=0.01),  # the landmark
        RangeBearing.from_sigmas(1.0, 1.0, range_sigma=0.03, bearing_sigma=0.01, label="door"),  # new
        RangeBearing.from_sigmas(1.0, -1.0, range_sigma=0.03, bearing_sigma=0.01),  # unlabelled clutter
    ]
    result = ekf.update(zs)
    seen = [a.observation for a in result.associated] + [n.observation for n in result.new] + [
        r.observation for r in result.rejected]
    assert sorted(seen) == [0, 1, 2]
    assert result.landmark_of(0) == 0 and result.landmark_of(1) == 1 and result.landmark_of(2) is None
    assert result.joint_nis >= 0


def test_update_does_not_change_its_inputs_and_rejects_wrong_types():
    ekf = _one_landmark_filter()
    z = RangeBearing.from_sigmas(3.0, 0.0, range_sigma=0.03, bearing_sigma=0.01)
    cov = z.covariance.copy()
    ekf.update([z])
    np.testing.assert_array_equal(z.covariance, cov)
    from seeknav.errors import BadInput

    with pytest.raises(BadInput):
        ekf.update([(3.0, 0.0)])
    with pytest.raises(BadInput):
        RangeBearing(-1.0, 0.0, covariance=np.eye(2))
