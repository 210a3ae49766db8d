"""Errors of the SLAM and estimation algorithms."""

from __future__ import annotations

from seeknav.errors import SeeknavError

__all__ = ["TargetNotLocalized", "DegenerateGeometry", "UnknownLandmark"]


class TargetNotLocalized(SeeknavError):
    """The laser could not give a range for a recognized object.

    Parameters
    ----------
    reason
        A short machine-readable reason: ``"outside_laser_fov"`` (no beam of the scan points into
        the outline's angular span) or ``"no_valid_beam"`` (beams point there, but every one of
        them is NaN, infinite, zero or out of the scanner's range).
    message
        What happened, in words.
    """

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(f"target not localized ({reason}): {message}")


class DegenerateGeometry(SeeknavError):
    """Views that cannot fix a point: too few, rays (nearly) parallel, or a point behind a camera.

    Parameters
    ----------
    reason
        ``"too_few_views"``, ``"parallel_rays"``, ``"point_at_infinity"`` or ``"behind_camera"``.
    message
        What happened, in words.
    """

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(f"degenerate geometry ({reason}): {message}")


class UnknownLandmark(SeeknavError, KeyError):
    """A landmark id that the filter does not hold (never created, or already retired)."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else "unknown landmark"
