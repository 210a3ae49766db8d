import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seeknav.geometry import Pose2
from seeknav.sensors import CameraMount, PinholeCamera, nao_head_camera, wheeled_robot_camera


def test_presets():
    nao = nao_head_camera()
    assert (nao.width, nao.height) == (640, 480)
    assert math.degrees(nao.hfov) == pytest.approx(60.9)
    assert math.degrees(nao.vfov) == pytest.approx(47.6)
    wheeled = wheeled_robot_camera()
    assert (wheeled.width, wheeled.height) == (1024, 768)


@given(
    st.floats(0, 639), st.floats(0, 479), st.floats(0.1, 50.0)
)
def test_project_unproject_round_trip(u, v, depth):
    cam = nao_head_camera()
    p = cam.unproject([[u, v]], depth)
    uv, ok = cam.project(p)
    assert ok[0]
    np.testing.assert_allclose(uv[0], [u, v], atol=1e-6)


def test_points_behind_the_camera_are_flagged():
    cam = nao_head_camera()
    uv, ok = cam.project([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    assert ok.tolist() == [False, True] and np.isnan(uv[0]).all()


@given(st.floats(-0.5, 0.5), st.floats(-1.0, 1.0))
def test_bearing_and_column_are_inverse(b, yaw):
    cam = nao_head_camera(mount=CameraMount(z=0.5, yaw=yaw))
    u = cam.column_of_bearing(b + yaw)
    assert cam.bearing(u) == pytest.approx(b + yaw, abs=1e-9)


def test_bearing_sign_follows_rep103():
    cam = nao_head_camera()
    assert cam.bearing(0.0) > 0  # the left edge of the image looks to the robot's left
    assert cam.bearing(cam.width - 1) < 0
    assert cam.bearing(cam.cx) == pytest.approx(0.0, abs=1e-12)
    assert cam.bearing(0.0) == pytest.approx(cam.hfov / 2, abs=0.01)


def test_projection_matrix_agrees_with_project_world():
    cam = wheeled_robot_camera(mount=CameraMount(x=0.1, y=-0.05, z=0.4, yaw=0.2, pitch=0.1))
    robot = Pose2(1.0, -2.0, 0.7)
    rng = np.random.default_rng(0)
    # world points in front of the camera
    R, t = cam.world_T_optical(robot)
    local = np.column_stack((rng.uniform(-1, 1, 20), rng.uniform(-1, 1, 20), rng.uniform(1, 6, 20)))
    world = local @ R.T + t
    uv, ok = cam.project_world(world, robot)
    P = cam.projection_matrix(robot)
    h = (P @ np.c_[world, np.ones(20)].T).T
    assert ok.all()
    np.testing.assert_allclose(h[:, :2] / h[:, 2:], uv, atol=1e-9)
    np.testing.assert_allclose(cam.world_to_camera(world, robot), local, atol=1e-9)


def test_a_point_straight_ahead_projects_to_the_principal_point_at_camera_height():
    cam = nao_head_camera(mount=CameraMount(x=0.0, y=0.0, z=0.48))
    robot = Pose2(2.0, 1.0, math.pi / 2)
    uv, ok = cam.project_world([[2.0, 4.0, 0.48]], robot)  # 3 m ahead (the robot looks along +y)
    np.testing.assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-9)
    # a point higher than the camera appears above the centre (smaller v), one to the left at smaller u
    uv2, _ = cam.project_world([[1.0, 4.0, 1.0]], robot)
    assert uv2[0, 1] < cam.cy and uv2[0, 0] < cam.cx


def test_rays_are_unit_and_point_forward():
    cam = nao_head_camera()
    r = cam.rays([[cam.cx, cam.cy], [0, 0]])
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0)
    np.testing.assert_allclose(r[0], [1.0, 0.0, 0.0], atol=1e-12)
    assert r[1, 1] > 0 and r[1, 2] > 0  # top-left pixel: left and up


def test_bad_intrinsics_are_rejected():
    with pytest.raises(ValueError):
        PinholeCamera(width=0, height=10, fx=1, fy=1, cx=0, cy=0)
    with pytest.raises(ValueError):
        PinholeCamera(width=10, height=10, fx=-1, fy=1, cx=0, cy=0)
    with pytest.raises(ValueError, match="level"):
        nao_head_camera(mount=CameraMount(pitch=0.2)).column_of_bearing(0.0)
