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


# ---------------------------------------------------------------- consistency at revisited places
from seeknav.errors import BadInput  # noqa: E402
from seeknav.sim.raycast import cast_rays  # noqa: E402
from seeknav.slam.metrics import revisit_consistency  # noqa: E402


def _room_loop_scans():
    """A 14 m x 10 m room around a 6 m x 2 m block, driven round once and 4 m again; noiseless
    360-beam scans (points in the robot frame) and the true poses."""
    def box(x0, y0, x1, y1):
        return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]

    segs = np.array(box(0, 0, 14, 10) + box(4, 4, 10, 6) + box(1.0, 8.2, 1.6, 8.8), dtype=float)
    corners = [(2.0, 2.0), (12.0, 2.0), (12.0, 8.0), (2.0, 8.0), (2.0, 2.0), (6.0, 2.0)]
    poses = []
    for (x0, y0), (x1, y1) in zip(corners[:-1], corners[1:]):
        n = int(round(math.hypot(x1 - x0, y1 - y0) / 0.5))
        poses += [Pose2(x0 + k / n * (x1 - x0), y0 + k / n * (y1 - y0), math.atan2(y1 - y0, x1 - x0)) for k in range(n)]
    inc = 2 * math.pi / 360
    points = []
    for p in poses:
        r, _ = cast_rays((p.x, p.y), p.theta, angle_min=-math.pi, angle_increment=inc, n_rays=360, segments=segs)
        a = -math.pi + inc * np.arange(360)
        ok = r < 8.0
        points.append(np.column_stack((r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok]))))
    return points, poses


def test_true_poses_put_the_revisited_walls_on_top_of_each_other():
    points, poses = _room_loop_scans()
    rc = revisit_consistency(points, poses)
    assert rc.scans > 0 and rc.points > 1000
    assert rc.distance_m.median < 1e-3 and rc.within_3cm > 0.97 and rc.matched_fraction > 0.8


def test_a_drifted_second_visit_shows_the_walls_twice():
    points, poses = _room_loop_scans()
    drift = [p if k < 40 else Pose2(0.0, 0.0, math.radians(2.0)) @ p for k, p in enumerate(poses)]
    good, bad = revisit_consistency(points, poses), revisit_consistency(points, drift)
    assert bad.distance_m.median > 10 * max(good.distance_m.median, 1e-4)
    assert bad.within_3cm < good.within_3cm - 0.2


def test_revisit_consistency_is_invariant_to_a_rigid_motion_of_the_map_and_skips_nearby_travel():
    points, poses = _room_loop_scans()
    # (a radius between the 0.5 m spacing of the poses, so that no distance ties with it)
    a = revisit_consistency(points, poses, radius=4.8)
    b = revisit_consistency(points, [Pose2(5.0, -3.0, 1.1) @ p for p in poses], radius=4.8)
    assert b.points == a.points and b.distance_m.mean == pytest.approx(a.distance_m.mean, abs=1e-9)
    # the loop is 36 m long: with a longer minimum travel no two scans are visits of one place
    none = revisit_consistency(points, poses, min_travel=100.0)
    assert none.scans == 0 and none.points == 0 and math.isnan(none.distance_m.median)


def test_revisit_consistency_refuses_bad_input():
    points, poses = _room_loop_scans()
    with pytest.raises(BadInput, match="poses"):
        revisit_consistency(points, poses[:-1])
    with pytest.raises(BadInput):
        revisit_consistency(points, poses, radius=0.0)
    nan_points = [np.vstack((p, [[np.nan, np.inf]])) for p in points]  # non-finite points are left out
    assert revisit_consistency(nan_points, poses).points == revisit_consistency(points, poses).points


def test_consecutive_scans_agree_under_true_poses_and_not_under_a_jittered_trajectory():
    from seeknav.slam.metrics import consecutive_consistency

    points, poses = _room_loop_scans()
    good = consecutive_consistency(points, poses)
    assert good.scans == len(poses) - 1 and good.distance_m.median < 1e-3 and good.within_3cm > 0.97
    rng = np.random.default_rng(0)
    jitter = [p @ Pose2(*rng.normal(0.0, [0.05, 0.05, math.radians(1.0)])) for p in poses]
    bad = consecutive_consistency(points, jitter)
    assert bad.distance_m.median > 0.01 and bad.within_3cm < good.within_3cm - 0.2
    with pytest.raises(BadInput, match="poses"):
        consecutive_consistency(points[:3], poses)


# ----------------------------------------------------------------------------- relations
def _walk(n=60, seed=0):
    rng = np.random.default_rng(seed)
    poses = [Pose2()]
    for _ in range(n - 1):
        poses.append(poses[-1] @ Pose2(rng.uniform(0.1, 0.3), rng.normal(0, 0.02), rng.normal(0, 0.2)))
    return poses


def _relations_of(poses, pairs):
    rel = [poses[i].between(poses[j]) for i, j in pairs]
    return np.array([[r.x, r.y, r.theta] for r in rel])


def test_relation_errors_are_zero_for_the_true_poses_and_blind_to_a_rigid_motion():
    from seeknav.slam.metrics import relation_errors

    poses = _walk()
    t = np.arange(len(poses)) * 0.2 + 1000.0
    pairs = [(0, 5), (3, 40), (59, 2), (10, 11)]
    d = _relations_of(poses, pairs)
    moved = [Pose2(3.0, -2.0, 1.1) @ p for p in poses]
    for traj in (poses, moved):
        e = relation_errors(t, traj, t[[i for i, _ in pairs]], t[[j for _, j in pairs]], d)
        assert e.used == 4 and e.skipped == 0
        assert e.translation_m.max < 1e-9 and e.rotation_deg.max < 1e-7


def test_relation_error_is_the_cartographer_formula_and_the_std_is_the_sample_one():
    from seeknav.slam.metrics import relation_errors

    # P1 = identity, P2 = (1, 0, 0.1); expected (1, 0.1, 0): E = (P1^-1 P2) expected^-1
    est = [Pose2(), Pose2(1.0, 0.0, 0.1)]
    e = relation_errors([0.0, 1.0], est, [0.0, 0.0], [1.0, 1.0], [[1.0, 0.1, 0.0], [1.0, 0.0, 0.1]])
    err = (est[0].between(est[1])) @ Pose2(1.0, 0.1, 0.0).inverse()
    assert e.translation[0] == pytest.approx(math.hypot(err.x, err.y))
    assert e.rotation[0] == pytest.approx(0.1)
    assert e.translation[1] == pytest.approx(0.0, abs=1e-12)
    assert e.translation_m.std == pytest.approx(np.std(e.translation, ddof=1))
    assert e.rotation_sq_deg2.mean == pytest.approx(np.mean(np.degrees(e.rotation) ** 2))
    assert e.worst() == 0 and e.count_over(0.05) == 1


def test_relations_without_a_pose_near_their_stamps_are_skipped_and_counted_in_any_order():
    from seeknav.slam.metrics import relation_errors

    poses = _walk(30)
    t = np.arange(30) * 1.0
    pairs = [(0, 10), (4, 20), (7, 29)]
    d = _relations_of(poses, pairs)
    t1 = t[[0, 4, 7]].copy()
    t2 = t[[10, 20, 29]].copy()
    t2[1] += 0.5  # no pose within 0.1 s of this stamp
    perm = np.random.default_rng(3).permutation(30)  # the trajectory's order does not matter
    e = relation_errors(t[perm], [poses[k] for k in perm], t1, t2, d, max_dt=0.1)
    assert (e.used, e.skipped) == (2, 1) and e.skipped_index.tolist() == [1]
    assert e.translation_m.max < 1e-9
    assert e.summary()["skipped"] == 1


def test_trajectory_evaluation_does_not_depend_on_the_order_of_the_estimate():
    poses = _walk(80, seed=2)
    t = np.arange(80) * 0.1
    rng = np.random.default_rng(5)
    est = [p @ Pose2(rng.normal(0, 0.01), rng.normal(0, 0.01), rng.normal(0, 0.005)) for p in poses]
    perm = rng.permutation(80)
    a = evaluate_trajectory(t, est, t, poses, rng=np.random.default_rng(0))
    b = evaluate_trajectory(t[perm], [est[k] for k in perm], t, poses, rng=np.random.default_rng(0))
    assert a.local_translation_m.mean == pytest.approx(b.local_translation_m.mean)
    assert a.global_translation_m.mean == pytest.approx(b.global_translation_m.mean)
