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


def read_tum(path: str | Path) -> tuple[np.ndarray, list[Pose2]]:
    """Read a TUM trajectory: ``(N,)`` stamps and planar poses (yaw of each quaternion).

    Raises
    ------
    BadInput
        Naming file and line for a line that is not 8 finite numbers.
    """
    stamps: list[float] = []
    poses: list[Pose2] = []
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
        t, x, y, _z, qx, qy, qz, qw = values
        stamps.append(t)
        poses.append(Pose2.from_quaternion(x, y, qx, qy, qz, qw))
    return np.array(stamps), poses
