"""Errors of the laser algorithms."""

from __future__ import annotations

from seeknav.errors import SeeknavError

__all__ = ["ScanMatchFailed"]


class ScanMatchFailed(SeeknavError):
    """A scan match that gave no usable transform (too few points, no convergence...).

    Parameters
    ----------
    reason
        A short machine-readable reason (``"too_few_points"``, ``"too_few_correspondences"``,
        ``"not_converged"``, ``"poor_fit"``).
    message
        What happened, in words.
    result
        The :class:`~seeknav.laser.plicp.ScanMatchResult` that failed, when there is one.
    """

    def __init__(self, reason: str, message: str, *, result: object | None = None) -> None:
        self.reason = reason
        self.result = result
        super().__init__(f"scan match failed ({reason}): {message}")
