"""verify_board: a laser fix counts only when the points within the outline are the board."""

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.sensors import HOKUYO_URG04LX, CameraMount, PinholeCamera
from seeknav.sim.raycast import cast_rays
from seeknav.slam.target import locate_target, verify_board

CAM = PinholeCamera.from_fov(640, 480, hfov_deg=60, mount=CameraMount(0, 0, 0.5))
SPEC = HOKUYO_URG04LX


def seg(a, b):
    return [a[0], a[1], b[0], b[1]]


def board_at(centre, facing, width=0.6):
    """The segment of a board of ``width`` centred at ``centre`` facing direction ``facing``."""
    d = np.array([-math.sin(facing), math.cos(facing)]) * width / 2
    c = np.asarray(centre, float)
    return seg(c - d, c + d)


def look(segments, board, robot=Pose2()):
    """The scan from ``robot`` of ``segments`` and the outline of ``board`` as the camera sees it
    (its corners' bearings; the rows do not matter to the laser)."""
    segs = np.array(segments, dtype=float)
    ranges, _ = cast_rays((robot.x, robot.y), robot.theta, angle_min=SPEC.angle_min,
                          angle_increment=SPEC.angle_increment, n_rays=SPEC.n_beams, segments=segs)
    scan = SPEC.scan(np.where(np.isfinite(ranges) & (ranges < SPEC.range_max), ranges, 0.0))
    ends = robot.inverse().transform_points(np.array([board[:2], board[2:]]))
    u = CAM.cx - CAM.fx * ends[:, 1] / ends[:, 0]
    u0, u1 = sorted(u)
    outline = [[u0, 200], [u1, 200], [u1, 280], [u0, 280]]
    return locate_target(outline, CAM, scan), scan


WALL = seg((3.0, -3.0), (3.0, 3.0))


@pytest.mark.parametrize("heading", [0.0, 1.3, -2.5])
def test_a_board_before_a_wall_is_the_board_whatever_the_robot_heading(heading):
    robot = Pose2(0.5, -0.2, heading)
    board = board_at(robot.transform_points(np.array([[2.0, 0.1]]))[0], heading + math.pi + 0.2)
    wall = board_at(robot.transform_points(np.array([[3.0, 0.0]]))[0], heading + math.pi, width=6.0)
    fix, scan = look([board, wall], board, robot)
    check = verify_board(fix, CAM, scan, width=0.6)
    assert check.ok and check.reason == "board" and check.rejected == 0
    assert check.width_ratio == pytest.approx(1.0, abs=0.05)
    # its normal points back at the camera
    assert check.normal @ (np.zeros(2) - check.points.mean(axis=0)) > 0


def test_a_pillar_before_half_the_board_is_left_out_and_the_fix_moves_onto_the_board():
    board = board_at((2.0, 0.0), math.pi)
    pillar = [seg((1.4, -0.04), (1.4, 0.2)), seg((1.4, 0.2), (1.5, 0.2)), seg((1.5, 0.2), (1.5, -0.04)),
              seg((1.5, -0.04), (1.4, -0.04))]
    fix, scan = look([board, WALL, *pillar], board)
    assert fix.observation.range < 1.9  # the first returns along the ray: the pillar pulls the median in
    check = verify_board(fix, CAM, scan, width=0.6)
    assert check.ok and check.rejected > 5
    assert check.located.observation.range == pytest.approx(2.0, abs=0.02)


def test_a_crate_wider_than_the_board_in_front_of_it_is_rejected_as_in_front():
    board = board_at((2.5, 0.0), math.pi)
    crate = board_at((1.8, 0.0), math.pi, width=1.0)
    fix, scan = look([board, WALL, crate], board)
    check = verify_board(fix, CAM, scan, width=0.6)
    assert not check.ok and check.reason == "in_front"
    # without the width the geometry alone cannot tell: one straight, facing segment
    assert verify_board(fix, CAM, scan).ok


def test_a_board_the_laser_passes_under_gives_returns_behind_it():
    board = board_at((2.0, 0.0), math.pi)  # seen by the camera, not in the laser's plane
    fix, scan = look([WALL], board)
    check = verify_board(fix, CAM, scan, width=0.6)
    assert not check.ok and check.reason == "behind"


def test_a_corner_within_the_outline_is_not_a_board():
    board = board_at((2.0, 0.0), math.pi)
    corner = [seg((1.7, -0.6), (2.0, 0.0)), seg((2.0, 0.0), (1.7, 0.6))]
    fix, scan = look(corner, board)
    check = verify_board(fix, CAM, scan)
    assert not check.ok and check.reason in ("not_straight", "occluded")


def test_a_segment_seen_edge_on_is_not_facing():
    board = board_at((2.0, 0.0), math.pi)
    edge_on = board_at((2.0, 0.0), math.pi / 2 + 0.05, width=2.0)  # a wall along the line of sight
    fix, scan = look([edge_on], board)
    check = verify_board(fix, CAM, scan)
    assert not check.ok and check.reason in ("not_facing", "occluded", "too_few_points")


def test_one_spurious_echo_does_not_break_the_board():
    board = board_at((2.0, 0.0), math.pi)
    fix, scan = look([board, WALL], board)
    ranges = scan.ranges.copy()
    k = int(np.argmin(np.abs(SPEC.angles() - 0.05)))
    ranges[k] = 0.9  # a short reflection on one beam
    echo = scan.with_ranges(ranges)
    check = verify_board(fix, CAM, echo, width=0.6)
    assert check.ok and check.reason == "board"


def test_too_few_points_and_bad_options():
    board = board_at((2.0, 0.0), math.pi)
    fix, scan = look([board], board)
    empty = scan.with_ranges(np.zeros_like(scan.ranges))
    assert verify_board(fix, CAM, empty).reason == "too_few_points"
    from seeknav.errors import BadInput

    with pytest.raises(BadInput, match="width"):
        verify_board(fix, CAM, scan, width=-1.0)
