"""Laser scans (the ``sensor_msgs/LaserScan`` of seeknav) and the specs of real scanners.

A :class:`LaserScan` keeps every reading the scanner gave, including the bad ones. Readings
that are NaN, infinite, zero, below ``range_min`` or at/above ``range_max`` are *invalid*:
they are masked out of :meth:`LaserScan.points` and never become obstacles. Readings at or
beyond ``range_max`` (and ``+inf``) are additionally *no-return* readings, which a mapper may
use to clear free space along the beam (REP 117).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "LaserScan",
    "LaserSpec",
    "HOKUYO_URG04LX",
    "SICK_LMS200_1DEG",
    "SICK_LMS200_1DEG_181",
    "SICK_LMS200_HALF_DEG",
    "SICK_LMS200_HALF_DEG_361",
    "sick_lms_for_beams",
]


def _check_range_interval(what: str, range_min: float, range_max: float) -> None:
    if not 0 <= range_min < range_max:
        raise ValueError(f"{what} needs 0 <= range_min < range_max, got {range_min}, {range_max}")


@dataclass(frozen=True, slots=True)
class LaserSpec:
    """What a 2D laser scanner measures: its beams, their range and the scan rate.

    Parameters
    ----------
    name
        A human-readable model name.
    angle_min
        Angle of the first beam in the sensor frame, radians (counter-clockwise, 0 = forward).
    angle_increment
        Angle between consecutive beams, radians (positive: beams sweep counter-clockwise).
    n_beams
        Number of beams in one scan.
    range_min, range_max
        Valid range interval in metres; readings outside it carry no obstacle.
    rate_hz
        Scans per second.
    """

    name: str
    angle_min: float
    angle_increment: float
    n_beams: int
    range_min: float
    range_max: float
    rate_hz: float

    def __post_init__(self) -> None:
        if self.n_beams < 1:
            raise ValueError(f"LaserSpec.n_beams must be >= 1, got {self.n_beams}")
        if not self.angle_increment > 0:
            raise ValueError(f"LaserSpec.angle_increment must be > 0, got {self.angle_increment}")
        _check_range_interval("LaserSpec", self.range_min, self.range_max)

    @property
    def angle_max(self) -> float:
        """Angle of the last beam, radians."""
        return self.angle_min + (self.n_beams - 1) * self.angle_increment

    @property
    def field_of_view(self) -> float:
        """Angle from the first to the last beam, radians."""
        return (self.n_beams - 1) * self.angle_increment

    @property
    def scan_time(self) -> float:
        """Seconds between two scans."""
        return 1.0 / self.rate_hz

    @property
    def time_increment(self) -> float:
        """Seconds between two beams: the head turns once a scan (``angle_increment / 2 pi`` of
        ``scan_time``; 0.1 s / 1024 for the URG-04LX, as urg_node reports it)."""
        return self.scan_time * self.angle_increment / (2.0 * math.pi)

    def angles(self) -> NDArray[np.float64]:
        """The ``(n_beams,)`` beam angles in the sensor frame, radians."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams)

    def scan(self, ranges: ArrayLike, *, stamp: float = 0.0, frame_id: str = "laser") -> "LaserScan":
        """A :class:`LaserScan` of this spec with the given ranges."""
        return LaserScan(
            ranges=ranges,
            angle_min=self.angle_min,
            angle_increment=self.angle_increment,
            range_min=self.range_min,
            range_max=self.range_max,
            stamp=stamp,
            frame_id=frame_id,
        )


# Hokuyo URG-04LX (SCIP 2.0): steps 44..725 of a 1024-step revolution, front at step 384.
_URG_STEP = 2.0 * math.pi / 1024.0
HOKUYO_URG04LX = LaserSpec(
    name="Hokuyo URG-04LX",
    angle_min=(44 - 384) * _URG_STEP,
    angle_increment=_URG_STEP,
    n_beams=682,
    range_min=0.02,
    range_max=4.0,
    rate_hz=10.0,
)
"""The Hokuyo URG-04LX: 682 beams over about 240 degrees, 360/1024 degrees apart, 0.02 to 4 m, 10 Hz."""


def _sick(n_beams: int, step_deg: float) -> LaserSpec:
    return LaserSpec(
        name=f"SICK LMS200 ({n_beams} beams, {step_deg:g} deg)",
        angle_min=-math.pi / 2.0,
        angle_increment=math.radians(step_deg),
        n_beams=n_beams,
        range_min=0.0,
        range_max=80.0,
        rate_hz=5.0,
    )


SICK_LMS200_1DEG = _sick(180, 1.0)
"""The 180-degree SICK LMS of the CARMEN logs, 180 beams 1 degree apart from -90 degrees."""
SICK_LMS200_1DEG_181 = _sick(181, 1.0)
"""The 180-degree SICK LMS with 181 beams from -90 to +90 degrees."""
SICK_LMS200_HALF_DEG = _sick(360, 0.5)
"""The 180-degree SICK LMS with 360 beams 0.5 degrees apart from -90 degrees."""
SICK_LMS200_HALF_DEG_361 = _sick(361, 0.5)
"""The 180-degree SICK LMS with 361 beams from -90 to +90 degrees."""


def sick_lms_for_beams(n_beams: int) -> LaserSpec:
    """The SICK spec that a CARMEN ``FLASER`` line with ``n_beams`` readings implies.

    Raises
    ------
    ValueError
        For a beam count that no 180-degree SICK model gives.
    """
    for spec in (SICK_LMS200_1DEG, SICK_LMS200_1DEG_181, SICK_LMS200_HALF_DEG, SICK_LMS200_HALF_DEG_361):
        if spec.n_beams == n_beams:
            return spec
    raise ValueError(f"no 180-degree SICK model has {n_beams} beams (expected 180, 181, 360 or 361)")


@dataclass(frozen=True, slots=True, eq=False)
class LaserScan:
    """One 2D laser scan, as ``sensor_msgs/LaserScan`` holds it.

    Parameters
    ----------
    ranges
        ``(N,)`` readings in metres, as the scanner gave them (NaN, inf and 0 allowed).
    angle_min
        Angle of the first beam in the sensor frame, radians.
    angle_increment
        Angle between consecutive beams, radians.
    range_min, range_max
        Valid reading interval, metres: readings ``< range_min`` or ``>= range_max`` are invalid.
    stamp
        Time of the scan, seconds.
    frame_id
        The sensor frame, ``laser`` by default.
    """

    ranges: NDArray[np.float64]
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    stamp: float = 0.0
    frame_id: str = "laser"
    _angles: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ranges = np.array(self.ranges, dtype=np.float64, copy=True).reshape(-1)
        ranges.setflags(write=False)
        object.__setattr__(self, "ranges", ranges)
        if not (math.isfinite(self.angle_min) and math.isfinite(self.angle_increment)):
            raise ValueError("LaserScan.angle_min and angle_increment must be finite")
        if self.angle_increment == 0:
            raise ValueError("LaserScan.angle_increment must not be 0")
        _check_range_interval("LaserScan", self.range_min, self.range_max)
        angles = self.angle_min + self.angle_increment * np.arange(ranges.size)
        angles.setflags(write=False)
        object.__setattr__(self, "_angles", angles)

    def __len__(self) -> int:
        return int(self.ranges.size)

    @property
    def angles(self) -> NDArray[np.float64]:
        """The ``(N,)`` beam angles in the sensor frame, radians."""
        return self._angles

    @property
    def angle_max(self) -> float:
        """Angle of the last beam, radians."""
        return self.angle_min + (len(self) - 1) * self.angle_increment

    def valid_mask(self) -> NDArray[np.bool_]:
        """True for readings that are finite, non-zero and inside ``[range_min, range_max)``."""
        r = self.ranges
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r > 0.0) & (r >= self.range_min) & (r < self.range_max)

    def no_return_mask(self) -> NDArray[np.bool_]:
        """True for readings that saw nothing within range: ``+inf`` or ``>= range_max``."""
        with np.errstate(invalid="ignore"):
            return (self.ranges >= self.range_max) & ~np.isnan(self.ranges)

    def points(self) -> NDArray[np.float64]:
        """The ``(M, 2)`` end points of the valid readings in the sensor frame, metres."""
        mask = self.valid_mask()
        r = self.ranges[mask]
        a = self._angles[mask]
        return np.column_stack((r * np.cos(a), r * np.sin(a)))

    def points_with_mask(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """``(N, 2)`` end points for every beam (NaN where invalid) and the validity mask."""
        mask = self.valid_mask()
        r = np.where(mask, self.ranges, np.nan)
        return np.column_stack((r * np.cos(self._angles), r * np.sin(self._angles))), mask

    def with_ranges(self, ranges: ArrayLike, *, stamp: float | None = None) -> "LaserScan":
        """A copy with other ranges (same geometry), and optionally another stamp."""
        return LaserScan(
            ranges=ranges,
            angle_min=self.angle_min,
            angle_increment=self.angle_increment,
            range_min=self.range_min,
            range_max=self.range_max,
            stamp=self.stamp if stamp is None else stamp,
            frame_id=self.frame_id,
        )
