"""Polar line fits, segmentation and split-and-merge on synthetic data with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2, wrap_angle
from seeknav.laser.lines import extract_lines, fit_line, segment_by_distance, split_and_merge
from seeknav.sensors.laser import LaserScan


def points_on_line(r: float, alpha: float, along: np.ndarray) -> np.ndarray:
    n = np.array([math.cos(alpha), math.sin(alpha)])
    t = np.array([-n[1], n[0]])
    return r * n + along[:, None] * t


def room_scan(width: float = 6.0, depth: float = 4.0, robot=(2.0, 1.5), n_beams: int = 720) -> LaserScan:
    """A full-circle scan from inside a width x depth room (walls x=0, x=width, y=0, y=depth)."""
    x0, y0 = robot
    angles = -math.pi + 2 * math.pi * np.arange(n_beams) / n_beams
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore"):
        t = np.stack([np.where(c > 0, (width - x0) / c, np.where(c < 0, -x0 / c, np.inf)),
                      np.where(s > 0, (depth - y0) / s, np.where(s < 0, -y0 / s, np.inf))])
    ranges = t.min(axis=0)
    return LaserScan(ranges=ranges, angle_min=-math.pi, angle_increment=2 * math.pi / n_beams,
                     range_min=0.0, range_max=30.0)


def test_fit_recovers_known_line_under_noise():
    rng = np.random.default_rng(3)
    r_true, a_true = 2.5, math.radians(35.0)
    pts = points_on_line(r_true, a_true, np.linspace(-1.5, 1.5, 200))
    pts = pts + rng.normal(0.0, 0.01, pts.shape)
    line = fit_line(pts)
    # 1 cm noise, 200 points over 3 m: std(alpha) ~ 0.01/sqrt(200*0.75) = 0.8 mrad, std(r) ~ 0.7 mm
    assert abs(line.r - r_true) < 0.004
    assert abs(wrap_angle(line.alpha - a_true)) < math.radians(0.3)
    # the covariance matches the true scatter of the estimates (within a factor 2)
    sd_r, sd_a = math.sqrt(line.covariance[0, 0]), math.sqrt(line.covariance[1, 1])
    assert 0.0004 < sd_r < 0.0015 and 0.0004 < sd_a < 0.0016
    # end points lie on the line, near the first and last points
    assert abs(line.distance(line.start[None])[0]) < 1e-9 and abs(line.distance(line.end[None])[0]) < 1e-9
    assert np.linalg.norm(line.start - pts[0]) < 0.05 and np.linalg.norm(line.end - pts[-1]) < 0.05


def test_fit_covariance_is_calibrated_over_trials():
    rng = np.random.default_rng(7)
    truth = points_on_line(1.0, 0.3, np.linspace(-1, 1, 50))
    est = np.array([[l.r, l.alpha] for l in (fit_line(truth + rng.normal(0, 0.02, truth.shape), sigma=0.02)
                                               for _ in range(400))])
    predicted = fit_line(truth, sigma=0.02).covariance
    empirical = np.cov(est.T)
    assert np.allclose(np.diag(empirical), np.diag(predicted), rtol=0.25)


def test_fit_normalizes_r_positive_and_handles_vertical_lines():
    line = fit_line([[-2.0, -1.0], [-2.0, 0.0], [-2.0, 1.0]])  # x = -2
    assert line.r == pytest.approx(2.0) and abs(wrap_angle(line.alpha - math.pi)) < 1e-9
    with pytest.raises(ValueError):
        fit_line([[1.0, 2.0]])
    with pytest.raises(ValueError):
        fit_line([[1.0, np.nan], [2.0, 3.0]])


def test_transformed_line_matches_transformed_points():
    pts = points_on_line(1.5, 0.2, np.linspace(-1, 1, 30))
    pose = Pose2(1.0, -2.0, 0.7)
    moved = fit_line(pose.transform_points(pts))
    direct = fit_line(pts).transformed(pose)
    assert direct.r == pytest.approx(moved.r, abs=1e-9)
    assert abs(wrap_angle(direct.alpha - moved.alpha)) < 1e-9
    assert np.allclose(direct.start, moved.start) and np.allclose(direct.end, moved.end)


def test_segmentation_breaks_at_delta_and_drops_small_segments():
    a = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])          # 0.1 m apart
    b = np.column_stack([np.linspace(1.5, 1.8, 4), np.zeros(4)])        # 4 points: noise
    c = np.column_stack([np.linspace(2.25, 3.0, 6), np.zeros(6)])       # 0.15 m apart
    segs = segment_by_distance(np.vstack([a, b, c]), delta=0.2, min_points=5)
    assert [s.tolist() for s in segs] == [list(range(11)), list(range(15, 21))]


def test_split_and_merge_gives_two_lines_at_a_corner():
    leg1 = np.column_stack([np.full(20, 2.0), np.linspace(-1.0, 0.95, 20)])
    leg2 = np.column_stack([np.linspace(2.0, 0.1, 20), np.full(20, 1.0)])
    pts = np.vstack([leg1, leg2])
    pieces = split_and_merge(pts, split_threshold=0.03)
    assert len(pieces) == 2
    lines = [fit_line(pts[p]) for p in pieces]
    assert lines[0].r == pytest.approx(2.0, abs=0.02) and abs(lines[0].alpha) < 0.02
    assert lines[1].r == pytest.approx(1.0, abs=0.02) and abs(lines[1].alpha - math.pi / 2) < 0.02


def test_synthetic_room_gives_its_four_walls():
    lines = extract_lines(room_scan(), split_threshold=0.03, min_length=0.5)
    got = sorted((round(l.r, 2), round(math.degrees(l.alpha) % 360)) for l in lines)
    # robot at (2, 1.5) in a 6 x 4 room: walls at x = 4 ahead, x = -2 behind, y = 2.5 left, y = -1.5 right
    walls = sorted([(4.0, 0), (2.0, 180), (2.5, 90), (1.5, 270)])
    # the wall behind the robot may be cut where the scan starts and ends (at -pi): merge by wall
    uniq = sorted(set(got))
    assert uniq == walls


def test_extract_lines_ignores_invalid_readings():
    scan = room_scan()
    r = scan.ranges.copy()
    r[::7] = np.nan
    r[3::11] = 0.0
    r[5::13] = np.inf
    lines = extract_lines(scan.with_ranges(r), split_threshold=0.03, min_length=0.5)
    assert sorted(set((round(l.r, 2), round(math.degrees(l.alpha) % 360)) for l in lines)) == \
        sorted([(4.0, 0), (2.0, 180), (2.5, 90), (1.5, 270)])
