"""The range-bearing observation of a point landmark, shared by the estimators of this package."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.geometry import wrap_angle

__all__ = ["RangeBearing"]


@dataclass(frozen=True, slots=True, eq=False)
class RangeBearing:
    """A point seen from ``base_link``: its range, its bearing and their covariance.

    Parameters
    ----------
    range
        Distance from the ``base_link`` origin to the point, metres (> 0).
    bearing
        Direction of the point in ``base_link``, radians, counter-clockwise from x (REP 103);
        stored wrapped into ``[-pi, pi)``.
    covariance
        ``(2, 2)`` covariance of ``(range, bearing)``, m^2, m rad, rad^2; symmetric positive
        definite.
    label
        The identity of the point when recognition gave one (the object's name), else ``None``.
        Data association never pairs an observation with a landmark of another label.
    stamp
        Time of the observation, seconds (informational).

    Examples
    --------
    >>> z = RangeBearing(2.0, 0.1, covariance=np.diag([0.01**2, 0.01**2]), label="F1")
    >>> z.vector
    array([2. , 0.1])
    """

    range: float
    bearing: float
    covariance: NDArray[np.float64]
    label: str | None = None
    stamp: float = 0.0

    def __post_init__(self) -> None:
        r, b = float(self.range), float(self.bearing)
        if not (math.isfinite(r) and r > 0.0):
            raise BadInput(f"range must be finite and > 0, got {self.range}", field="RangeBearing.range")
        if not math.isfinite(b):
            raise BadInput(f"bearing must be finite, got {self.bearing}", field="RangeBearing.bearing")
        cov = np.array(self.covariance, dtype=np.float64, copy=True)
        if cov.shape != (2, 2) or not np.all(np.isfinite(cov)):
            raise BadInput(f"covariance must be a finite (2, 2) array, got shape {cov.shape}",
                           field="RangeBearing.covariance")
        cov = 0.5 * (cov + cov.T)
        if not (cov[0, 0] > 0 and np.linalg.det(cov) > 0):
            raise BadInput("covariance must be positive definite", field="RangeBearing.covariance")
        cov.setflags(write=False)
        object.__setattr__(self, "range", r)
        object.__setattr__(self, "bearing", wrap_angle(b))
        object.__setattr__(self, "covariance", cov)

    @property
    def vector(self) -> NDArray[np.float64]:
        """``[range, bearing]``."""
        return np.array([self.range, self.bearing])

    @classmethod
    def from_sigmas(
        cls, range: float, bearing: float, *, range_sigma: float, bearing_sigma: float,
        label: str | None = None, stamp: float = 0.0,
    ) -> "RangeBearing":
        """An observation with independent range and bearing errors (standard deviations, m and rad)."""
        return cls(range, bearing, covariance=np.diag([range_sigma**2, bearing_sigma**2]), label=label, stamp=stamp)

    def point(self) -> NDArray[np.float64]:
        """The observed point in ``base_link``, ``(2,)`` metres."""
        return np.array([self.range * math.cos(self.bearing), self.range * math.sin(self.bearing)])
