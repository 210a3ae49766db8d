"""Line maps as GeoJSON (a ``FeatureCollection`` of ``LineString`` features) or SVG.

Coordinates are the ``map`` frame in metres (x east/forward, y north/left, as REP 103); the
GeoJSON is a *local* (non-geographic) CRS, so it names none. Each feature's properties hold
the polar parameters ``r`` (m), ``alpha`` (rad), their covariance and how often the line was
seen. The SVG flips y so that the map reads as a plan (y up) and scales 1 m to ``scale`` px.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from seeknav.io.atomic import write_json_atomic, write_text_atomic
from seeknav.laser.linemap import MapLine

__all__ = ["line_map_geojson", "write_line_map_geojson", "line_map_svg", "write_line_map_svg"]


def line_map_geojson(lines: Sequence[MapLine], *, properties: dict[str, Any] | None = None) -> dict[str, Any]:
    """The GeoJSON ``FeatureCollection`` of a line map."""
    features = []
    for i, m in enumerate(lines):
        seg = m.line
        features.append({
            "type": "Feature",
            "id": i,
            "geometry": {"type": "LineString",
                         "coordinates": [[round(float(seg.start[0]), 6), round(float(seg.start[1]), 6)],
                                         [round(float(seg.end[0]), 6), round(float(seg.end[1]), 6)]]},
            "properties": {"r": seg.r, "alpha": seg.alpha, "covariance": seg.covariance.tolist(),
                           "length": seg.length, "observations": m.observations, "n_points": seg.n_points},
        })
    out: dict[str, Any] = {"type": "FeatureCollection", "features": features}
    if properties:
        out["properties"] = properties
    return out


def write_line_map_geojson(path: str | Path, lines: Sequence[MapLine], *,
                           properties: dict[str, Any] | None = None) -> Path:
    """Write :func:`line_map_geojson` atomically."""
    return write_json_atomic(path, line_map_geojson(lines, properties=properties))


def line_map_svg(lines: Sequence[MapLine], *, scale: float = 50.0, margin: float = 0.5) -> str:
    """An SVG plan of the line map (1 m = ``scale`` px, y up)."""
    if not lines:
        return '<svg xmlns="http://www.w3.org/2000/svg" width="1" height="1"/>\n'
    xs = [v for m in lines for v in (m.line.start[0], m.line.end[0])]
    ys = [v for m in lines for v in (m.line.start[1], m.line.end[1])]
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin, max(ys) + margin
    w, h = math.ceil((x1 - x0) * scale), math.ceil((y1 - y0) * scale)
    body = []
    for m in lines:
        (ax, ay), (bx, by) = m.line.start, m.line.end
        body.append(f'  <line x1="{(ax - x0) * scale:.2f}" y1="{(y1 - ay) * scale:.2f}" '
                    f'x2="{(bx - x0) * scale:.2f}" y2="{(y1 - by) * scale:.2f}"/>')
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">\n'
            f'  <!-- line map, map frame: 1 m = {scale:g} px, origin at ({x0:.3f}, {y1:.3f}) m -->\n'
            f'  <g stroke="black" stroke-width="2" stroke-linecap="round">\n'
            + "\n".join("  " + b for b in body) + "\n  </g>\n</svg>\n")


def write_line_map_svg(path: str | Path, lines: Sequence[MapLine], *, scale: float = 50.0) -> Path:
    """Write :func:`line_map_svg` atomically."""
    return write_text_atomic(path, line_map_svg(lines, scale=scale))
