"""The arrival walk's limit before the body touches the board it walks up to."""

from __future__ import annotations

import math

import numpy as np

from seeknav.mission.landmark import walk_before_touching


def _board(distance: float, angle_deg: float, width: float) -> np.ndarray:
    """Points along a board ``distance`` ahead on the x axis, turned ``angle_deg`` from facing the robot."""
    a = math.radians(angle_deg)
    t = np.linspace(-width / 2, width / 2, 61)
    return np.stack([distance + t * math.sin(a), t * math.cos(a)], axis=1)


def _clearance(points: np.ndarray, walked: float) -> float:
    return float(np.min(np.hypot(points[:, 0] - walked, points[:, 1])))


def test_a_steep_board_stops_the_body_at_its_near_edge_not_at_its_centre():
    radius = 0.2
    board = _board(0.40, 55.0, 0.6)
    walk = walk_before_touching(board, 0.0, radius)
    # the centre is 0.40 m ahead, but the near edge (0.15 m ahead, 0.17 m aside) limits the walk
    assert 0.0 < walk < 0.40 - radius - 0.05
    assert _clearance(board, walk) >= radius - 1e-3  # at the limit the body just touches
    assert _clearance(board, walk + 0.01) < radius  # a centimetre more and it would press on it


def test_a_board_that_faces_the_robot_limits_the_walk_by_its_centre():
    board = _board(0.40, 0.0, 0.6)
    assert math.isclose(walk_before_touching(board, 0.0, 0.2), 0.20, abs_tol=1e-9)


def test_points_beside_or_behind_the_way_do_not_limit_it():
    aside = np.array([[0.5, 0.25], [0.5, -0.3], [-0.4, 0.0]])
    assert walk_before_touching(aside, 0.0, 0.2) == math.inf
    assert walk_before_touching(np.zeros((0, 2)), 1.0, 0.2) == math.inf
    # the same points seen along another heading: the one at (0.5, 0.25) is now straight ahead
    assert math.isclose(walk_before_touching(aside, math.atan2(0.25, 0.5), 0.2), math.hypot(0.5, 0.25) - 0.2)
    assert walk_before_touching(np.array([[0.1, 0.05]]), 0.0, 0.2) == 0.0  # already touching


def test_a_stray_return_before_the_board_does_not_stop_the_walk_when_several_points_are_asked_for():
    board = _board(0.40, 0.0, 0.6)
    stray = np.vstack([board, [[0.22, 0.01]]])  # one echo 18 cm before the board
    assert math.isclose(walk_before_touching(stray, 0.0, 0.2), 0.02, abs_tol=1e-3)
    assert math.isclose(walk_before_touching(stray, 0.0, 0.2, min_points=3), 0.20, abs_tol=1e-3)
    assert walk_before_touching(stray[-1:], 0.0, 0.2, min_points=3) == math.inf
