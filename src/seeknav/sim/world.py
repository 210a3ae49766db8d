"""The simulated world: wall segments, boxes and textured posters on a flat floor.

Everything stands upright on the floor (z = 0) and is described by its footprint in the
``map`` frame. A wall is a vertical rectangle over a segment; a ``glass`` wall is seen by the
camera but not by the laser (the beam passes through, as real laser scanners do with glass).
A box is four walls. A poster is a textured rectangle on a thin board that stands on a post:
the laser sees the board when the beam height is below the board's top, and the camera sees
the texture from ``bottom`` to ``top`` and the post below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["Wall", "Box", "Poster", "World", "SurfaceTable", "POSTER_ROLES"]

POSTER_ROLES = ("forward", "back", "target", "decor")
"""What a poster is for: a forward or back landmark of the landmark mission, the target of the
find-object mission, or decoration (clutter that a recognizer must not confuse with the target)."""


def _point(value: Sequence[float], what: str) -> tuple[float, float]:
    x, y = (float(v) for v in value)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{what} must be finite, got {value}")
    return (x, y)


@dataclass(frozen=True, slots=True)
class Wall:
    """A vertical wall over the segment ``start`` -> ``end`` (metres, map frame).

    ``shade`` is the wall's grey level in [0, 1] under unit light; ``glass`` walls are invisible
    to the laser.
    """

    start: tuple[float, float]
    end: tuple[float, float]
    height: float = 2.5
    glass: bool = False
    shade: float = 0.62

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point(self.start, "Wall.start"))
        object.__setattr__(self, "end", _point(self.end, "Wall.end"))
        if self.start == self.end:
            raise ValueError("Wall.start and Wall.end must differ")
        if not self.height > 0:
            raise ValueError(f"Wall.height must be > 0, got {self.height}")
        if not 0.0 <= self.shade <= 1.0:
            raise ValueError(f"Wall.shade must be in [0, 1], got {self.shade}")

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)


@dataclass(frozen=True, slots=True)
class Box:
    """A rectangular obstacle: ``center`` (m), ``size`` = (length along its x, width), ``yaw`` (rad)."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    height: float = 0.6
    shade: float = 0.38

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point(self.center, "Box.center"))
        object.__setattr__(self, "size", _point(self.size, "Box.size"))
        if min(self.size) <= 0:
            raise ValueError(f"Box.size must be positive, got {self.size}")
        if not self.height > 0:
            raise ValueError(f"Box.height must be > 0, got {self.height}")

    def corners(self) -> NDArray[np.float64]:
        """The ``(4, 2)`` corners, counter-clockwise."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(self.center)

    def contains(self, point: Sequence[float]) -> bool:
        """Whether ``(x, y)`` (m) lies strictly inside the box's footprint."""
        dx, dy = point[0] - self.center[0], point[1] - self.center[1]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return abs(c * dx + s * dy) < self.size[0] / 2.0 and abs(-s * dx + c * dy) < self.size[1] / 2.0

    def walls(self) -> tuple[Wall, ...]:
        """The four sides as walls."""
        k = self.corners()
        return tuple(
            Wall(tuple(k[i]), tuple(k[(i + 1) % 4]), height=self.height, shade=self.shade) for i in range(4)
        )


@dataclass(frozen=True, slots=True, eq=False)
class Poster:
    """A textured rectangle on a board, the landmarks and target objects of the missions.

    The texture faces the side to the right of ``start`` -> ``end``: a viewer in front of it
    sees ``start`` on the left. Its normal is :attr:`normal`.

    Parameters
    ----------
    name
        Identifier, unique in a world.
    start, end
        The board's footprint, metres, map frame.
    bottom, top
        Heights of the texture's lower and upper edge above the floor, metres.
    texture
        ``(rows, cols)`` uint8 grey image.
    role
        One of :data:`POSTER_ROLES`.
    texture_name
        Where the texture came from (a file name), for reports.
    """

    name: str
    start: tuple[float, float]
    end: tuple[float, float]
    bottom: float
    top: float
    texture: NDArray[np.uint8] = field(repr=False)
    role: str = "decor"
    texture_name: str = ""
    board_shade: float = 0.30

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point(self.start, "Poster.start"))
        object.__setattr__(self, "end", _point(self.end, "Poster.end"))
        if self.start == self.end:
            raise ValueError("Poster.start and Poster.end must differ")
        if not 0.0 <= self.bottom < self.top:
            raise ValueError(f"Poster needs 0 <= bottom < top, got {self.bottom}, {self.top}")
        tex = np.asarray(self.texture)
        if tex.ndim != 2 or tex.dtype != np.uint8 or min(tex.shape) < 2:
            raise ValueError(f"Poster.texture must be a (rows, cols) uint8 image, got {tex.dtype} {tex.shape}")
        if self.role not in POSTER_ROLES:
            raise ValueError(f"Poster.role must be one of {', '.join(POSTER_ROLES)}, got {self.role!r}")

    @classmethod
    def facing(
        cls,
        name: str,
        texture: NDArray[np.uint8],
        *,
        center: Sequence[float],
        facing: float,
        width: float,
        bottom: float,
        role: str = "decor",
        texture_name: str = "",
    ) -> "Poster":
        """A poster centred at ``center`` whose texture faces direction ``facing`` (radians).

        Its height follows from ``width`` and the texture's aspect ratio.
        """
        cx, cy = _point(center, "Poster.center")
        if not width > 0:
            raise ValueError(f"Poster width must be > 0, got {width}")
        rows, cols = np.asarray(texture).shape[:2]
        height = width * rows / cols
        d = np.array([-math.sin(facing), math.cos(facing)])  # start -> end, normal = (dy, -dx)
        half = 0.5 * width * d
        return cls(
            name=name,
            start=(cx - half[0], cy - half[1]),
            end=(cx + half[0], cy + half[1]),
            bottom=bottom,
            top=bottom + height,
            texture=np.asarray(texture),
            role=role,
            texture_name=texture_name,
        )

    @property
    def width(self) -> float:
        return math.dist(self.start, self.end)

    @property
    def center(self) -> NDArray[np.float64]:
        """The ``(3,)`` centre of the texture: x, y and height."""
        return np.array(
            [(self.start[0] + self.end[0]) / 2, (self.start[1] + self.end[1]) / 2, (self.bottom + self.top) / 2]
        )

    @property
    def width(self) -> float:
        """The board's width, metres."""
        return float(math.dist(self.start, self.end))

    @property
    def normal(self) -> NDArray[np.float64]:
        """Unit ``(2,)`` normal on the textured side."""
        dx, dy = self.end[0] - self.start[0], self.end[1] - self.start[1]
        n = np.array([dy, -dx])
        return n / np.linalg.norm(n)

    @property
    def facing_angle(self) -> float:
        """Direction of :attr:`normal`, radians."""
        n = self.normal
        return math.atan2(n[1], n[0])

    def corners(self) -> NDArray[np.float64]:
        """``(4, 3)`` texture corners as a viewer in front sees them: top-left, top-right,
        bottom-right, bottom-left (the order of an OpenCV object outline)."""
        (x0, y0), (x1, y1) = self.start, self.end
        return np.array(
            [[x0, y0, self.top], [x1, y1, self.top], [x1, y1, self.bottom], [x0, y0, self.bottom]]
        )


class SurfaceTable(NamedTuple):
    """The world flattened into arrays for the camera renderer.

    ``M`` vertical surfaces over segments, each with a height span, a shade and optionally a
    texture in a shared atlas. Textured surfaces are one-sided (their back shows ``shade``).
    """

    segments: NDArray[np.float64]
    """``(M, 4)`` x0, y0, x1, y1 in metres."""
    bottom: NDArray[np.float64]
    """``(M,)`` lower edge height, metres."""
    top: NDArray[np.float64]
    """``(M,)`` upper edge height, metres."""
    shade: NDArray[np.float64]
    """``(M,)`` grey level in [0, 1] of untextured surfaces and of the back of textured ones."""
    texture_index: NDArray[np.int64]
    """``(M,)`` index into ``texture_rects``, or -1 for no texture."""
    atlas: NDArray[np.float32]
    """``(H, W)`` all textures side by side, grey levels in [0, 1]."""
    texture_rects: NDArray[np.int64]
    """``(T, 4)`` row0, col0, rows, cols of each texture in the atlas."""


@dataclass(frozen=True, slots=True, eq=False)
class World:
    """A simulated world: walls, boxes and posters.

    Examples
    --------
    >>> w = World(walls=(Wall((0, 0), (4, 0)), Wall((4, 0), (4, 3), glass=True)))
    >>> w.laser_segments(0.3).shape
    (1, 4)
    """

    walls: tuple[Wall, ...] = ()
    boxes: tuple[Box, ...] = ()
    posters: tuple[Poster, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "walls", tuple(self.walls))
        object.__setattr__(self, "boxes", tuple(self.boxes))
        object.__setattr__(self, "posters", tuple(self.posters))
        names = [p.name for p in self.posters]
        if len(set(names)) != len(names):
            raise ValueError(f"poster names must be unique, got {names}")

    def all_walls(self) -> tuple[Wall, ...]:
        """Walls plus the sides of every box."""
        return self.walls + tuple(w for b in self.boxes for w in b.walls())

    def poster(self, name: str) -> Poster:
        for p in self.posters:
            if p.name == name:
                return p
        raise KeyError(f"no poster named {name!r}")

    def posters_with_role(self, role: str) -> tuple[Poster, ...]:
        return tuple(p for p in self.posters if p.role == role)

    def laser_segments(self, beam_height: float) -> NDArray[np.float64]:
        """``(M, 4)`` segments a laser beam at ``beam_height`` (m) hits: opaque walls and boxes
        taller than the beam, and poster boards whose top is above it."""
        segs = [
            (*w.start, *w.end) for w in self.all_walls() if not w.glass and w.height >= beam_height
        ]
        segs += [(*p.start, *p.end) for p in self.posters if p.top >= beam_height]
        return np.array(segs, dtype=np.float64).reshape(-1, 4)

    def obstacle_segments(self) -> NDArray[np.float64]:
        """``(M, 4)`` every segment the robot's body collides with (glass included)."""
        segs = [(*w.start, *w.end) for w in self.all_walls()]
        segs += [(*p.start, *p.end) for p in self.posters]
        return np.array(segs, dtype=np.float64).reshape(-1, 4)

    def bounds(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of everything in the world, grown by ``margin``."""
        segs = self.obstacle_segments()
        if segs.size == 0:
            return (-margin, -margin, margin, margin)
        xs = np.concatenate((segs[:, 0], segs[:, 2]))
        ys = np.concatenate((segs[:, 1], segs[:, 3]))
        return (xs.min() - margin, ys.min() - margin, xs.max() + margin, ys.max() + margin)

    def surface_table(self) -> SurfaceTable:
        """The world as arrays for the camera renderer (posters, their posts, walls, boxes)."""
        segs: list[tuple[float, float, float, float]] = []
        bottom: list[float] = []
        top: list[float] = []
        shade: list[float] = []
        tex_index: list[int] = []
        for w in self.all_walls():
            segs.append((*w.start, *w.end))
            bottom.append(0.0)
            top.append(w.height)
            shade.append(w.shade)
            tex_index.append(-1)
        rects: list[tuple[int, int, int, int]] = []
        col = 0
        rows_max = max((p.texture.shape[0] for p in self.posters), default=1)
        for i, p in enumerate(self.posters):
            r, c = p.texture.shape
            rects.append((0, col, r, c))
            col += c
            segs.append((*p.start, *p.end))
            bottom.append(p.bottom)
            top.append(p.top)
            shade.append(p.board_shade)
            tex_index.append(i)
            if p.bottom > 0:  # the post under the board, a thin dark strip
                mid = ((p.start[0] + p.end[0]) / 2, (p.start[1] + p.end[1]) / 2)
                d = np.subtract(p.end, p.start) / max(p.width, 1e-9) * 0.02
                segs.append((mid[0] - d[0], mid[1] - d[1], mid[0] + d[0], mid[1] + d[1]))
                bottom.append(0.0)
                top.append(p.bottom)
                shade.append(0.15)
                tex_index.append(-1)
        atlas = np.zeros((rows_max, max(col, 1)), dtype=np.float32)
        for p, (r0, c0, r, c) in zip(self.posters, rects):
            atlas[r0 : r0 + r, c0 : c0 + c] = p.texture.astype(np.float32) / 255.0
        return SurfaceTable(
            segments=np.array(segs, dtype=np.float64).reshape(-1, 4),
            bottom=np.array(bottom, dtype=np.float64),
            top=np.array(top, dtype=np.float64),
            shade=np.array(shade, dtype=np.float64),
            texture_index=np.array(tex_index, dtype=np.int64),
            atlas=atlas,
            texture_rects=np.array(rects, dtype=np.int64).reshape(-1, 4),
        )
