"""Relation files of the Freiburg SLAM benchmark (Kümmerle et al. 2009): ground truth as relative poses.

Each line is ``t1 t2 x y z roll pitch yaw``: the pose of the robot at time ``t2`` in the frame
of its pose at time ``t1`` (metres, radians), checked by hand against the scans. The stamps are
the ``ipc_timestamp`` of the log's laser messages. seeknav is planar: ``z``, ``roll`` and
``pitch`` must be 0 (they are in every file of the benchmark); a relation that is not planar
is an error, not something to drop silently.

References
----------
.. [1] R. Kümmerle, B. Steder, C. Dornhege, M. Ruhnke, G. Grisetti, C. Stachniss, A. Kleiner,
   "On measuring the accuracy of SLAM algorithms", Autonomous Robots 27(4):387-407, 2009.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.io.text import read_text

__all__ = ["Relations", "read_relations"]

_PLANAR_TOLERANCE = 1e-6  # z (m), roll and pitch (rad) of a planar relation


@dataclass(frozen=True, slots=True, eq=False)
class Relations:
    """Relative-pose ground truth: ``t1[k]_T_t2[k] = (x, y, yaw)[k]``.

    Attributes
    ----------
    t1, t2
        ``(K,)`` stamps, seconds (the log's clock).
    expected
        ``(K, 3)`` rows ``x, y, yaw``: the pose at ``t2`` in the frame of the pose at ``t1``
        (metres, radians).
    lines
        ``(K,)`` 1-based line of each relation in :attr:`source`.
    source
        The file the relations came from.
    """

    t1: NDArray[np.float64]
    t2: NDArray[np.float64]
    expected: NDArray[np.float64]
    lines: NDArray[np.int64]
    source: str

    def __len__(self) -> int:
        return int(self.t1.size)


def read_relations(path: str | Path) -> Relations:
    """Read a relations file (``t1 t2 x y z roll pitch yaw`` per line; ``#`` comments, blank lines).

    Raises
    ------
    BadInput
        Naming the file, the line and the field: a line that is not 8 finite numbers, a
        relation that is not planar, a ``t2`` equal to ``t1``, or a file with no relation.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tiny.relations"
    >>> _ = path.write_text("10.0 12.5 1.0 0.0 0 0 0 0.5\\n")
    >>> r = read_relations(path)
    >>> len(r), r.expected.tolist()
    (1, [[1.0, 0.0, 0.5]])
    """
    rows: list[tuple[float, ...]] = []
    lines: list[int] = []
    fields = ("t1", "t2", "x", "y", "z", "roll", "pitch", "yaw")
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = text.split()
        if len(parts) != 8:
            raise BadInput(f"expected 8 numbers (t1 t2 x y z roll pitch yaw), got {len(parts)}", source=path,
                           line=number)
        values = []
        for name, token in zip(fields, parts):
            try:
                value = float(token)
            except ValueError:
                raise BadInput(f"{token[:20]!r} is not a number", source=path, line=number, field=name) from None
            if not math.isfinite(value):
                raise BadInput(f"must be finite, got {token[:20]}", source=path, line=number, field=name)
            values.append(value)
        for name, value in zip(("z", "roll", "pitch"), values[4:7]):
            if abs(value) > _PLANAR_TOLERANCE:
                raise BadInput(f"a planar relation has {name} = 0, got {value:g}", source=path, line=number,
                               field=name)
        if values[0] == values[1]:
            raise BadInput("t2 equals t1: a relation needs two different stamps", source=path, line=number,
                           field="t2")
        rows.append(tuple(values))
        lines.append(number)
    if not rows:
        raise BadInput("no relation in the file (lines of t1 t2 x y z roll pitch yaw)", source=path)
    a = np.array(rows, dtype=np.float64)
    return Relations(t1=a[:, 0], t2=a[:, 1], expected=a[:, [2, 3, 7]].copy(), lines=np.array(lines, np.int64),
                     source=str(path))
