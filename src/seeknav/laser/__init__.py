"""Laser geometry: line features, line maps and PLICP scan matching.

Pure algorithms on :class:`~seeknav.sensors.laser.LaserScan` and ``(N, 2)`` point arrays:
no files, no printing, no plots. Frames: a scan's points are in its ``laser`` frame; a
scan match returns ``ref_T_cur`` (the current laser frame in the reference laser frame);
a line map lives in ``map``.

- :mod:`seeknav.laser.lines`: iterative segmentation, split-and-merge, polar line fits.
- :mod:`seeknav.laser.linemap`: lines into the world frame, association, merging.
- :mod:`seeknav.laser.plicp`: PLICP (Censi 2008) with a coarse correlative seed.
- :mod:`seeknav.laser.odometry`: scan-to-scan laser odometry over a sequence of scans.
"""

from seeknav.laser.errors import ScanMatchFailed
from seeknav.laser.linemap import LineMap, LineMapOptions, MapLine
from seeknav.laser.lines import LineSegment, extract_lines, fit_line, segment_by_distance, split_and_merge
from seeknav.laser.plicp import PLICPOptions, ScanMatchResult, match_scans, plicp

__all__ = [
    "ScanMatchFailed",
    "ScanMatchResult",
    "PLICPOptions",
    "plicp",
    "match_scans",
    "LineSegment",
    "fit_line",
    "segment_by_distance",
    "split_and_merge",
    "extract_lines",
    "LineMap",
    "LineMapOptions",
    "MapLine",
]
