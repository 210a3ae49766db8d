import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.slam.metrics import absolute_trajectory_error, align_se2, associate, evaluate_trajectory, relative_errors


def square_walk(n=200, rng=None):
    poses = [Pose2()]
    for k in range(1, n):
        step = Pose2(0.1, 0.0, math.pi / 2 if k % 25 == 0 else 0.0)
        poses.append(poses[-1] @ step)
    return poses


def test_identical_trajectories_have_zero_error():
    ref = square_walk()
    t = np.arange(len(ref)) * 0.1
    e = evaluate_trajectory(t, ref, t, ref, rng=np.random.default_rng(0))
    assert e.matched_poses == len(ref)
    assert e.local_translation_m.max < 1e-12 and e.global_rotation_deg.max < 1e-9 and e.ate_rmse_m < 1e-12


def test_a_rigid_transform_of_the_whole_trajectory_leaves_relative_errors_at_zero_and_is_aligned_away():
    ref = square_walk()
    moved = [Pose2(3.0, -1.0, 0.7) @ p for p in ref]
    t = np.arange(len(ref)) * 0.1
    e = evaluate_trajectory(t, moved, t, ref, rng=np.random.default_rng(0))
    assert e.global_translation_m.max < 1e-9 and e.ate_rmse_m < 1e-9
    # the alignment found is the inverse of the transform applied
    assert Pose2(*e.alignment).is_close(Pose2(3.0, -1.0, 0.7).inverse(), atol=1e-9)


def test_a_known_per_step_perturbation_comes_back():
    ref = square_walk()
    bias = Pose2(0.01, 0.0, math.radians(0.5))  # each step 1 cm too long and 0.5 deg too far left
    est = [Pose2()]
    for a, b in zip(ref[:-1], ref[1:]):
        est.append(est[-1] @ a.between(b) @ bias)
    t = np.arange(len(ref)) * 0.1
    e = evaluate_trajectory(t, est, t, ref, rng=np.random.default_rng(1))
    # consecutive pairs: exactly the bias, on every pair
    assert e.local_translation_m.mean == pytest.approx(0.01, rel=1e-6)
    assert e.local_translation_m.std == pytest.approx(0.0, abs=1e-9)
    assert e.local_rotation_deg.mean == pytest.approx(0.5, rel=1e-6)
    # global pairs grow with their length
    assert e.global_translation_m.mean > 0.1 and e.ate_rmse_m > 0.05


def test_relative_error_of_single_pair_matches_hand_computation():
    ref = [Pose2(), Pose2(1.0, 0.0, 0.0)]
    est = [Pose2(), Pose2(1.0, 0.2, math.radians(10))]
    t, r = relative_errors(est, ref, [[0, 1]])
    assert t[0] == pytest.approx(0.2) and math.degrees(r[0]) == pytest.approx(10.0)


def test_align_se2_recovers_rotation_and_translation():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-5, 5, (50, 2))
    T = Pose2(1.0, 2.0, -0.4)
    assert align_se2(pts, T.transform_points(pts)).is_close(T, atol=1e-9)
    err, _ = absolute_trajectory_error([Pose2(*p, 0) for p in pts], [Pose2(*p, 0) for p in T.transform_points(pts)])
    assert err.max() < 1e-9


def test_association_by_stamp():
    i, j = associate([0.0, 0.1, 0.2, 0.35], [0.2001, 0.0, 0.1, 0.5], max_dt=0.01)
    assert i.tolist() == [0, 1, 2] and j.tolist() == [1, 2, 0]


def test_too_few_matches_is_bad_input():
    from seeknav.errors import BadInput

    with pytest.raises(BadInput, match="matching stamps"):
        evaluate_trajectory([0.0, 1.0], [Pose2(), Pose2()], [5.0, 6.0], [Pose2(), Pose2()], rng=np.random.default_rng(0))
