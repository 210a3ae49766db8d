"""What the benchmarks share: one thread, the cluttered benchmark world, poses in it, the
machine description and atomic result files.

Import this module before numpy or numba: it pins them to one thread.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import math  # noqa: E402
import platform  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

from seeknav.assets import texture_path  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.atomic import write_json_atomic  # noqa: E402
from seeknav.sim.collision import distance_to_segments  # noqa: E402
from seeknav.sim.world import Box, Poster, Wall, World  # noqa: E402

RESULTS_DIR = Path(__file__).resolve().parent / "results"
ROOM = (14.0, 10.0)  # metres, x by y, one corner at the origin
CLEAR_Y = 3.0  # metres: no clutter between the posters' wall and y = CLEAR_Y
POSTER_TEXTURES = ("box.png", "graf.png", "boat.png")


def benchmark_world(rng: np.random.Generator) -> World:
    """A room with 33 interior walls, 40 boxes and 3 posters on its walls: 200 laser segments
    (203 camera surfaces with the posters' posts)."""
    lx, ly = ROOM
    corners = [(0.0, 0.0), (lx, 0.0), (lx, ly), (0.0, ly)]
    walls = [Wall(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    # the clutter keeps a 3 m strip along the posters' wall (y = 0) free
    for _ in range(33):
        centre = rng.uniform((1.5, CLEAR_Y + 1.0), (lx - 1.5, ly - 1.0))
        half = 0.5 * rng.uniform(0.8, 2.5) * np.array([math.cos(a := rng.uniform(0, math.pi)), math.sin(a)])
        walls.append(Wall(tuple(centre - half), tuple(centre + half), height=rng.uniform(1.0, 2.5)))
    boxes = [
        Box(
            center=tuple(rng.uniform((1.0, CLEAR_Y + 0.5), (lx - 1.0, ly - 0.5))),
            size=tuple(rng.uniform(0.2, 0.8, size=2)),
            yaw=rng.uniform(0, math.pi),
            height=rng.uniform(0.3, 1.0),
        )
        for _ in range(40)
    ]
    posters = []
    for i, name in enumerate(POSTER_TEXTURES):
        texture = cv2.imread(str(texture_path(name)), cv2.IMREAD_GRAYSCALE)
        width = 1.2
        height = width * texture.shape[0] / texture.shape[1]
        y = 0.05 + 0.02 * i  # just in front of the wall at y = 0, facing +y (into the room)
        x0 = 3.0 + 4.0 * i
        posters.append(
            Poster(
                name=f"poster{i}",
                start=(x0 + width, y),  # normal (dy, -dx) points to +y
                end=(x0, y),
                bottom=0.4,
                top=0.4 + height,
                texture=texture,
                texture_name=name,
            )
        )
    return World(walls=tuple(walls), boxes=tuple(boxes), posters=tuple(posters))


def benchmark_poses(rng: np.random.Generator, segments: np.ndarray, count: int) -> list[Pose2]:
    """``count`` poses at least 0.5 m from every surface: even ones look at the posters from the
    clear strip, odd ones stand anywhere in the room and look anywhere."""
    lx, ly = ROOM
    poses: list[Pose2] = []
    while len(poses) < count:
        if len(poses) % 2 == 0:
            x, y = rng.uniform((1.5, 1.5), (lx - 1.5, CLEAR_Y))
            heading = -math.pi / 2 + rng.uniform(-0.5, 0.5)
        else:
            x, y = rng.uniform((0.5, 0.5), (lx - 0.5, ly - 0.5))
            heading = rng.uniform(-math.pi, math.pi)
        if distance_to_segments((x, y), segments) > 0.5:
            poses.append(Pose2(x, y, heading))
    return poses


def machine() -> dict:
    """The machine and library versions, for result files."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "threads_used": 1,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "opencv": cv2.__version__,
    }


def write_result(path: Path, payload: dict) -> Path:
    """Write a benchmark's JSON result atomically."""
    return write_json_atomic(path, payload)
