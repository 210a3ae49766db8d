"""2-D pose graphs in the g2o text format: ``VERTEX_SE2 id x y theta`` and
``EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33`` (the upper triangle of the information
matrix, row-major). Other tags (``FIX``, 3-D types, landmarks) are reported as errors unless
they are comments (``#``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.atomic import write_text_atomic
from seeknav.io.text import read_text
from seeknav.slam.posegraph import PoseGraph

__all__ = ["read_g2o", "write_g2o"]


def _numbers(parts: list[str], count: int, path: Path, line: int, tag: str) -> list[float]:
    if len(parts) != count:
        raise BadInput(f"{tag} needs {count} values, got {len(parts)}", source=path, line=line, field=tag)
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise BadInput(f"{tag} values must be numbers", source=path, line=line, field=tag) from None
    if not all(math.isfinite(v) for v in values):
        raise BadInput(f"{tag} values must be finite", source=path, line=line, field=tag)
    return values


MAX_VERTEX_ID = 2**53
"""Largest vertex id read (ids are exact in a float up to here, and GTSAM keys are unsigned)."""


def _vertex_id(value: float, path: Path, line: int, field: str) -> int:
    """A vertex id: a whole number in ``[0, MAX_VERTEX_ID]``."""
    if not value.is_integer() or not 0 <= value <= MAX_VERTEX_ID:
        raise BadInput(f"a vertex id is a whole number in [0, 2**53], got {value:g}", source=path, line=line,
                       field=field)
    return int(value)


def read_g2o(path: str | Path, *, initialize: bool = True) -> PoseGraph:
    """Read a 2-D g2o file. Nodes without a ``VERTEX_SE2`` line get a guess composed from the
    consecutive edges when ``initialize`` is true (the CSAIL graph has no vertices).

    Raises
    ------
    BadInput
        Naming file and line for a malformed line, an unknown tag, a negative or fractional
        vertex id, a vertex defined twice, or an edge to itself.
    """
    path = Path(path)
    graph = PoseGraph()
    vertex_lines: dict[int, int] = {}
    text = read_text(path)
    for number, raw in enumerate(text.splitlines(), start=1):
        parts = raw.split()
        if not parts or parts[0].startswith("#"):
            continue
        tag = parts[0]
        if tag == "VERTEX_SE2":
            v = _numbers(parts[1:], 4, path, number, tag)
            vid = _vertex_id(v[0], path, number, f"{tag}.id")
            if vid in vertex_lines:
                raise BadInput(f"vertex {vid} is defined twice (first on line {vertex_lines[vid]})", source=path,
                               line=number, field=f"{tag}.id")
            vertex_lines[vid] = number
            graph.add_node(vid, Pose2(v[1], v[2], v[3]))
        elif tag == "EDGE_SE2":
            v = _numbers(parts[1:], 11, path, number, tag)
            i, j = _vertex_id(v[0], path, number, f"{tag}.i"), _vertex_id(v[1], path, number, f"{tag}.j")
            if i == j:
                raise BadInput("edge ids must be two different integers", source=path, line=number, field=tag)
            a11, a12, a13, a22, a23, a33 = v[5:]
            info = np.array([[a11, a12, a13], [a12, a22, a23], [a13, a23, a33]])
            if np.any(np.linalg.eigvalsh(info) <= 0):
                raise BadInput("information matrix is not positive definite", source=path, line=number, field=tag)
            graph.add_edge(int(i), int(j), Pose2(v[2], v[3], v[4]), info)
        else:
            raise BadInput(f"unsupported tag {tag!r} (2-D pose graphs only)", source=path, line=number, field=tag)
    if not graph.edges:
        raise BadInput("no EDGE_SE2 lines", source=path)
    if initialize:
        try:
            graph.initialize_from_chain()
        except Exception as exc:  # a gap in the chain
            raise BadInput(str(exc), source=path) from None
    return graph


def write_g2o(graph: PoseGraph, path: str | Path, poses: dict[int, Pose2] | None = None) -> Path:
    """Write a graph (with ``poses`` as the vertices, default its own guesses), atomically."""
    poses = graph.nodes if poses is None else poses
    lines = [f"VERTEX_SE2 {k} {p.x:.9g} {p.y:.9g} {p.theta:.9g}" for k, p in sorted(poses.items())]
    for e in graph.edges:
        m, a = e.measurement, e.information
        lines.append(
            f"EDGE_SE2 {e.i} {e.j} {m.x:.9g} {m.y:.9g} {m.theta:.9g} "
            f"{a[0, 0]:.9g} {a[0, 1]:.9g} {a[0, 2]:.9g} {a[1, 1]:.9g} {a[1, 2]:.9g} {a[2, 2]:.9g}"
        )
    return write_text_atomic(path, "\n".join(lines) + "\n")
