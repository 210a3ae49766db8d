"""Pictures of EKF-SLAM: the estimated path, landmarks with covariance ellipses, and the truth.

The humanoid paper's walking graph: where the robot thinks it went and where it thinks the
landmarks are, each with its chi-square confidence ellipse, beside the true positions.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402
from scipy.stats import chi2  # noqa: E402

from seeknav.geometry import Pose2  # noqa: E402
from seeknav.sim.world import World  # noqa: E402
from seeknav.slam.ekf import EkfSlam, LandmarkEstimate  # noqa: E402
from seeknav.viz.world import draw_trajectory, draw_world  # noqa: E402

__all__ = ["covariance_ellipse", "draw_covariance_ellipse", "draw_landmarks", "ekf_figure"]


def covariance_ellipse(covariance: ArrayLike, *, confidence: float = 0.95) -> tuple[float, float, float]:
    """Axes and orientation of the ``confidence`` region of a 2D Gaussian.

    The region ``e^T P^-1 e <= chi2.ppf(confidence, 2)`` is an ellipse whose semi-axes are
    ``sqrt(k * eigenvalues)`` along the eigenvectors of ``P``.

    Returns
    -------
    width, height : float
        Full lengths of the major and minor axes, metres.
    angle : float
        Direction of the major axis, radians, counter-clockwise from x.
    """
    P = np.asarray(covariance, dtype=float).reshape(2, 2)
    vals, vecs = np.linalg.eigh(0.5 * (P + P.T))
    vals = np.clip(vals, 0.0, None)
    k = float(chi2.ppf(confidence, 2))
    major = vecs[:, 1]
    return 2.0 * math.sqrt(k * vals[1]), 2.0 * math.sqrt(k * vals[0]), math.atan2(major[1], major[0])


def draw_covariance_ellipse(ax: Axes, mean: ArrayLike, covariance: ArrayLike, *, confidence: float = 0.95,
                            color: str = "tab:blue", **kwargs: object) -> Ellipse:
    """Draw the ``confidence`` ellipse of a 2D Gaussian at ``mean`` and return the patch."""
    width, height, angle = covariance_ellipse(covariance, confidence=confidence)
    m = np.asarray(mean, dtype=float).reshape(2)
    patch = Ellipse((m[0], m[1]), width, height, angle=math.degrees(angle), fill=False, edgecolor=color,
                    lw=1.2, **kwargs)
    ax.add_patch(patch)
    return patch


def draw_landmarks(
    ax: Axes,
    landmarks: Sequence[LandmarkEstimate],
    *,
    true_landmarks: Mapping[str, ArrayLike] | None = None,
    confidence: float = 0.95,
    color: str = "tab:red",
    label: str = "estimated landmarks",
) -> None:
    """Estimated landmarks (crosses with ``confidence`` ellipses) and, by label, the true ones (stars)."""
    for i, lm in enumerate(landmarks):
        ax.plot(lm.position[0], lm.position[1], "x", color=color, ms=8, mew=2, label=label if i == 0 else "_")
        draw_covariance_ellipse(ax, lm.position, lm.covariance, confidence=confidence, color=color)
        ax.annotate(lm.label if lm.label is not None else f"#{lm.id}", lm.position, xytext=(5, -12),
                    textcoords="offset points", color=color, fontsize=8)
    if true_landmarks:
        for i, (name, xy) in enumerate(true_landmarks.items()):
            p = np.asarray(xy, dtype=float).reshape(-1)[:2]
            ax.plot(p[0], p[1], "*", color="black", ms=10, mfc="gold", label="true landmarks" if i == 0 else "_")


def ekf_figure(
    ekf: EkfSlam,
    *,
    estimate: Sequence[Pose2] = (),
    truth: Sequence[Pose2] = (),
    true_landmarks: Mapping[str, ArrayLike] | None = None,
    world: World | None = None,
    confidence: float = 0.95,
    pose_ellipses_every: int = 10,
    pose_covariances: Sequence[ArrayLike] = (),
    title: str = "",
) -> Figure:
    """A figure of an EKF-SLAM run: paths, landmarks (active and retired) with ellipses, truth.

    Parameters
    ----------
    ekf
        The filter at the end of the run; its active and retired landmarks are drawn.
    estimate, truth
        The estimated and true ``map_T_base`` over the run.
    true_landmarks
        True landmark positions by label.
    world
        The world to draw underneath, when known.
    pose_covariances
        ``(3, 3)`` pose covariances matching ``estimate``; every ``pose_ellipses_every``-th is drawn
        (its x-y block), and the final one always.
    """
    fig, ax = plt.subplots(figsize=(8, 6.5), dpi=110)
    if world is not None:
        draw_world(ax, world)
    draw_trajectory(ax, list(truth), label="true path", color="tab:blue")
    draw_trajectory(ax, list(estimate), label="EKF estimate", color="tab:orange", ls="--")
    for k, P in enumerate(pose_covariances):
        if k < len(estimate) and (k % max(pose_ellipses_every, 1) == 0):
            draw_covariance_ellipse(ax, estimate[k].translation, np.asarray(P)[:2, :2], confidence=confidence,
                                    color="tab:orange")
    draw_covariance_ellipse(ax, ekf.pose.translation, ekf.pose_covariance[:2, :2], confidence=confidence,
                            color="tab:orange")
    draw_landmarks(ax, ekf.landmarks, true_landmarks=true_landmarks, confidence=confidence)
    if ekf.retired:
        draw_landmarks(ax, ekf.retired, confidence=confidence, color="tab:gray", label="retired landmarks")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"EKF-SLAM ({100 * confidence:.0f} % ellipses)")
    fig.tight_layout()
    return fig
