"""DLT triangulation: exact on exact projections, invariant to matrix scale, refuses degenerate views."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.sensors import wheeled_robot_camera
from seeknav.slam.errors import DegenerateGeometry
from seeknav.slam.triangulation import camera_centre, triangulate_dlt

CAM = wheeled_robot_camera()


def pixels(Ps, X):
    Xh = np.append(X, 1.0)
    return np.array([(P @ Xh)[:2] / (P @ Xh)[2] for P in Ps])


@pytest.mark.parametrize("n_views", [2, 3, 5])
def test_exact_on_exact_projections(n_views):
    rng = np.random.default_rng(n_views)
    for _ in range(20):
        X = np.array([rng.uniform(2.0, 5.0), rng.uniform(-1.0, 1.0), rng.uniform(0.1, 1.2)])
        poses = [Pose2(rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0), rng.uniform(-0.2, 0.2)) for _ in range(n_views)]
        Ps = [CAM.projection_matrix(p) for p in poses]
        try:
            t = triangulate_dlt(Ps, pixels(Ps, X))
        except DegenerateGeometry:
            continue
        np.testing.assert_allclose(t.point, X, atol=1e-8 * np.linalg.norm(X))
        assert np.all(t.reprojection_errors < 1e-6)


def test_camera_centre_is_the_robots_camera_position():
    pose = Pose2(1.0, -0.5, 0.7)
    _, t = CAM.world_T_optical(pose)
    np.testing.assert_allclose(camera_centre(CAM.projection_matrix(pose)), t, atol=1e-9)


def test_invariant_to_the_scale_and_sign_of_the_projection_matrices():
    X = np.array([3.0, 0.4, 0.6])
    Ps = [CAM.projection_matrix(Pose2(0.0, y, 0.0)) for y in (-0.25, 0.25)]
    uv = pixels(Ps, X)
    a = triangulate_dlt(Ps, uv).point
    b = triangulate_dlt([-3.0 * Ps[0], 1e4 * Ps[1]], uv).point
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_two_views_half_a_metre_apart_are_within_two_percent_of_the_range():
    """The issue's target: 1 px of pixel noise, targets 1.5 to 3.5 m away, baseline 0.5 m."""
    rng = np.random.default_rng(0)
    rel = []
    for _ in range(300):
        rng_range = rng.uniform(1.5, 3.5)
        X = np.array([rng_range, rng.uniform(-0.3, 0.3), rng.uniform(0.2, 0.6)])
        poses = [Pose2(0.0, -0.25, 0.0), Pose2(0.0, 0.25, 0.0)]
        Ps = [CAM.projection_matrix(p) for p in poses]
        uv = pixels(Ps, X) + rng.normal(0.0, 1.0, (2, 2))
        t = triangulate_dlt(Ps, uv)
        mid = np.array([0.1, 0.0, CAM.mount.z])  # between the two cameras
        rel.append(np.linalg.norm(t.point - X) / np.linalg.norm(X - mid))
    assert np.percentile(rel, 95) <= 0.02
    assert np.median(rel) < 0.01


def test_degenerate_geometry_is_refused():
    X = np.array([3.0, 0.2, 0.5])
    P = CAM.projection_matrix(Pose2())
    with pytest.raises(DegenerateGeometry) as err:
        triangulate_dlt([P], pixels([P], X))
    assert err.value.reason == "too_few_views"
    with pytest.raises(DegenerateGeometry) as err:  # the same position twice: no baseline
        triangulate_dlt([P, P], pixels([P, P], X))
    assert err.value.reason == "parallel_rays"
    Pf = CAM.projection_matrix(Pose2(0.01, 0.0, 0.0))  # 1 cm baseline along the ray: rays ~ parallel
    with pytest.raises(DegenerateGeometry) as err:
        triangulate_dlt([P, Pf], pixels([P, Pf], X), min_parallax=math.radians(0.5))
    assert err.value.reason == "parallel_rays"


def test_a_point_behind_the_cameras_is_refused():
    X = np.array([-3.0, 0.2, 0.5])  # behind robots that look along +x
    Ps = [CAM.projection_matrix(Pose2(0.0, y, 0.0)) for y in (-0.25, 0.25)]
    with pytest.raises(DegenerateGeometry) as err:
        triangulate_dlt(Ps, pixels(Ps, X))
    assert err.value.reason == "behind_camera"


def test_wrong_shapes_are_bad_input():
    P = CAM.projection_matrix(Pose2())
    with pytest.raises(BadInput):
        triangulate_dlt([P, P], np.zeros((3, 2)))
    with pytest.raises(BadInput):
        triangulate_dlt([P[:2], P[:2]], np.zeros((2, 2)))
