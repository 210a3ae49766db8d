import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seeknav.geometry import Pose2, rotation_matrix, wrap_angle

coord = st.floats(-100, 100, allow_nan=False)
angle = st.floats(-20, 20, allow_nan=False)
poses = st.builds(Pose2, coord, coord, angle)
points = st.lists(st.tuples(coord, coord), min_size=1, max_size=8).map(np.array)


def close(a: Pose2, b: Pose2, tol: float = 1e-7) -> bool:
    return a.is_close(b, atol=tol)


@given(poses)
def test_compose_with_inverse_is_identity(p):
    assert close(p @ p.inverse(), Pose2.identity())
    assert close(p.inverse() @ p, Pose2.identity())


@given(poses, poses)
def test_between_is_consistent_with_compose(a, b):
    assert close(a @ a.between(b), b)
    assert close(a.between(b), a.inverse() @ b)


@given(poses, poses, poses)
def test_compose_is_associative(a, b, c):
    assert close((a @ b) @ c, a @ (b @ c), 1e-6)


@given(poses, poses, points)
def test_transform_points_agrees_with_compose(a, b, pts):
    direct = (a @ b).transform_points(pts)
    chained = a.transform_points(b.transform_points(pts))
    np.testing.assert_allclose(direct, chained, atol=1e-6)


@given(poses, points)
def test_inverse_undoes_transform(p, pts):
    np.testing.assert_allclose(p.inverse().transform_points(p.transform_points(pts)), pts, atol=1e-6)


@given(poses)
def test_matrix_round_trip_and_homogeneous_agreement(p):
    assert close(Pose2.from_matrix(p.as_matrix()), p)
    pts = np.array([[1.0, 2.0], [-3.0, 0.5]])
    homog = (p.as_matrix() @ np.c_[pts, np.ones(2)].T).T[:, :2]
    np.testing.assert_allclose(p.transform_points(pts), homog, atol=1e-9)


@given(poses)
def test_quaternion_round_trip(p):
    qx, qy, qz, qw = p.as_quaternion()
    assert math.isclose(qx * qx + qy * qy + qz * qz + qw * qw, 1.0)
    assert close(Pose2.from_quaternion(p.x, p.y, qx, qy, qz, qw), p)


@settings(max_examples=200)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-6)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-6)


def test_wrap_angle_arrays_keep_shape():
    a = np.array([[0.0, math.pi], [3 * math.pi, -3 * math.pi / 2]])
    w = wrap_angle(a)
    assert w.shape == (2, 2)
    np.testing.assert_allclose(w, [[0.0, -math.pi], [-math.pi, math.pi / 2]])


def test_named_constructors_and_known_values():
    p = Pose2.from_xy_deg(1.0, 2.0, 90.0)
    np.testing.assert_allclose(p.transform_points(np.array([[1.0, 0.0]])), [[1.0, 3.0]], atol=1e-12)
    assert Pose2.from_translation(1, 2) == Pose2(1, 2, 0)
    assert Pose2.from_rotation(math.pi / 2).theta == pytest.approx(math.pi / 2)
    assert Pose2.from_array([1, 2, 7]).theta == pytest.approx(wrap_angle(7))
    np.testing.assert_allclose(rotation_matrix(math.pi / 2) @ [1, 0], [0, 1], atol=1e-12)
    # a single (2,) point keeps its shape
    assert p.transform_points(np.array([0.0, 0.0])).shape == (2,)


def test_bad_values_are_rejected():
    with pytest.raises(ValueError, match="finite"):
        Pose2(float("nan"), 0.0, 0.0)
    with pytest.raises(ValueError, match="shape"):
        Pose2().transform_points(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        Pose2.from_array([1, 2])
