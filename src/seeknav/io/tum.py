"""TUM trajectory files: one pose per line, ``t x y z qx qy qz qw`` (the format evo and the
TUM RGB-D benchmark read)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.atomic import write_text_atomic
from seeknav.io.text import read_text

__all__ = ["write_tum", "read_tum", "format_tum"]


def format_tum(stamps: Sequence[float], poses: Sequence[Pose2]) -> str:
    """The TUM text of planar poses (z = 0, rotation about z)."""
    if len(stamps) != len(poses):
        raise ValueError(f"{len(stamps)} stamps for {len(poses)} poses")
    lines = ["# timestamp x y z qx qy qz qw"]
    for t, p in zip(stamps, poses):
        qx, qy, qz, qw = p.as_quaternion()
        lines.append(f"{t:.6f} {p.x:.6f} {p.y:.6f} 0.000000 {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}")
    return "\n".join(lines) + "\n"


def write_tum(path: str | Path, stamps: Sequence[float], poses: Sequence[Pose2]) -> Path:
    """Write planar poses as a TUM trajectory, atomically."""
    return write_text_atomic(path, format_tum(stamps, poses))


MAX_COORDINATE = 1e7  # metres: beyond this a planar pose in float64 has lost its millimetres
_UNIT_TOLERANCE = 1e-2  # how far a quaternion's norm may be from 1 (files round their digits)


def read_tum(path: str | Path, *, unique_stamps: bool = False) -> tuple[np.ndarray, list[Pose2]]:
    """Read a TUM trajectory: ``(N,)`` stamps and planar poses (yaw of each quaternion), in file order.

    Parameters
    ----------
    unique_stamps
        Refuse two different poses at one stamp (what a comparison by stamp needs; an exact
        repeat of a line is then kept once). Off, every line is returned, as a log with
        duplicated stamps gives them.

    Raises
    ------
    BadInput
        Naming file and line: a line that is not 8 finite numbers, a quaternion that is not of
        unit length (a zero quaternion has no rotation to read), a coordinate beyond
        :data:`MAX_COORDINATE`, or (``unique_stamps``) two poses at one stamp.
    """
    stamps: list[float] = []
    poses: list[Pose2] = []
    rows: dict[float, tuple[int, tuple[float, ...]]] = {}
    lines: Iterable[str] = read_text(path).splitlines()
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = text.replace(",", " ").split()
        try:
            values = [float(v) for v in parts]
        except ValueError:
            raise BadInput("expected 8 numbers: t x y z qx qy qz qw", source=path, line=number) from None
        if len(values) != 8 or not np.all(np.isfinite(values)):
            raise BadInput(f"expected 8 finite numbers, got {len(values)} values", source=path, line=number)
        t, x, y, z, qx, qy, qz, qw = values
        for name, v in (("x", x), ("y", y), ("z", z)):
            if abs(v) > MAX_COORDINATE:
                raise BadInput(f"{v:g} m is beyond {MAX_COORDINATE:g} m", source=path, line=number, field=name)
        norm = float(np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw))
        if abs(norm - 1.0) > _UNIT_TOLERANCE:
            raise BadInput(f"the quaternion has norm {norm:.6g}, not 1", source=path, line=number,
                           field="qx qy qz qw")
        seen = rows.get(t) if unique_stamps else None
        if seen is not None:
            if seen[1] != tuple(values):
                raise BadInput(f"stamp {parts[0]} has another pose on line {seen[0]}: a trajectory compared by "
                               "stamp needs one pose per time", source=path, line=number, field="t")
            continue
        if unique_stamps:
            rows[t] = (number, tuple(values))
        stamps.append(t)
        poses.append(Pose2.from_quaternion(x, y, qx / norm, qy / norm, qz / norm, qw / norm))
    return np.array(stamps), poses
