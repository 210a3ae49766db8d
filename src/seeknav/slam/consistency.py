"""Filter consistency: the normalized estimation error squared (NEES) and its chi-square bounds.

A consistent filter's error ``e = x_true - x_est`` is zero-mean with the covariance ``P`` the filter
reports, so ``e^T P^-1 e`` is chi-square with ``dim(x)`` degrees of freedom. Averaged over ``N``
independent runs (the ANEES), ``N * ANEES`` is chi-square with ``N dim(x)`` degrees of freedom,
which gives the two-sided acceptance interval (Bar-Shalom, Li and Kirubarajan, *Estimation with
Applications to Tracking and Navigation*, Wiley, 2001, 5.4.2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2

from seeknav.errors import BadInput
from seeknav.geometry import wrap_angle

__all__ = ["nees", "pose_error", "anees_bounds"]


def pose_error(true_pose: ArrayLike, estimate: ArrayLike) -> NDArray[np.float64]:
    """``[x, y, theta]`` of ``true - estimate`` with the heading difference wrapped."""
    t = np.asarray(true_pose, dtype=float).reshape(3)
    e = np.asarray(estimate, dtype=float).reshape(3)
    d = t - e
    d[2] = wrap_angle(d[2])
    return d


def nees(error: ArrayLike, covariance: ArrayLike) -> float:
    """``e^T P^-1 e`` for an ``(n,)`` error and its ``(n, n)`` covariance.

    Examples
    --------
    >>> nees([1.0, 2.0], np.diag([1.0, 4.0]))
    2.0
    """
    e = np.asarray(error, dtype=float).reshape(-1)
    P = np.asarray(covariance, dtype=float)
    if P.shape != (e.size, e.size):
        raise BadInput(f"covariance must be ({e.size}, {e.size}), got {P.shape}", field="covariance")
    return float(e @ np.linalg.solve(P, e))


def anees_bounds(dof: int, runs: int, *, probability: float = 0.95) -> tuple[float, float]:
    """The two-sided ``probability`` interval of the NEES averaged over ``runs`` runs.

    Examples
    --------
    >>> lo, hi = anees_bounds(3, 50)
    >>> round(lo, 2), round(hi, 2)
    (2.36, 3.72)
    """
    if dof < 1 or runs < 1 or not 0 < probability < 1:
        raise BadInput("need dof >= 1, runs >= 1 and 0 < probability < 1", field="anees_bounds")
    tail = 0.5 * (1.0 - probability)
    k = dof * runs
    return float(chi2.ppf(tail, k) / runs), float(chi2.ppf(1.0 - tail, k) / runs)
