"""EKF plots: the chi-square ellipse geometry, and a figure with every landmark's ellipse."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.patches import Ellipse
from scipy.stats import chi2

from seeknav.geometry import Pose2
from seeknav.slam.ekf import EkfSlam, OdometryMotionModel, RangeBearing
from seeknav.viz.ekf import covariance_ellipse, ekf_figure
from seeknav.viz.world import save_figure


def test_ellipse_axes_are_the_chi_square_scaled_standard_deviations():
    k = chi2.ppf(0.95, 2)
    w, h, a = covariance_ellipse(np.diag([4.0, 1.0]))
    assert (w, h) == pytest.approx((2 * math.sqrt(4 * k), 2 * math.sqrt(k)))
    assert abs(math.sin(a)) < 1e-12
    R = np.array([[math.cos(0.6), -math.sin(0.6)], [math.sin(0.6), math.cos(0.6)]])
    w2, h2, a2 = covariance_ellipse(R @ np.diag([4.0, 1.0]) @ R.T)
    assert (w2, h2) == pytest.approx((w, h))
    assert math.tan(a2) == pytest.approx(math.tan(0.6))


def test_ekf_figure_draws_landmarks_retired_ones_and_the_pose(tmp_path):
    ekf = EkfSlam(OdometryMotionModel())
    a = ekf.add_landmark(RangeBearing.from_sigmas(2.0, 0.3, range_sigma=0.05, bearing_sigma=0.02, label="F1"))
    ekf.add_landmark(RangeBearing.from_sigmas(3.0, -0.3, range_sigma=0.05, bearing_sigma=0.02, label="F2"))
    ekf.predict(Pose2(0.5, 0.0, 0.0))
    ekf.retire(a.id)
    fig = ekf_figure(ekf, estimate=[Pose2(), ekf.pose], truth=[Pose2(), Pose2(0.5, 0.0, 0.0)],
                     true_landmarks={"F1": (1.9, 0.6), "F2": (2.9, -0.9)})
    ellipses = [p for p in fig.axes[0].patches if isinstance(p, Ellipse)]
    assert len(ellipses) == 3  # F2, retired F1, the final pose
    out = save_figure(fig, tmp_path / "ekf.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
