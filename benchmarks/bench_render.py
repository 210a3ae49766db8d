"""Frames per second of the simulator's camera renderer, beside its per-pixel reference.

Renders 640x480 views (the NAO head camera) of a seeded world of about 200 surfaces (a room,
random interior walls and boxes, three posters with the shipped textures) from a fixed set of
poses, on one thread. The numba renderer (``seeknav.sim.render.render_view``) is timed after a
warm-up call that compiles it; the per-pixel Python ray caster
(``render_view_reference``) is timed on a few frames of the same run, on the same machine.
Writes ``benchmarks/results/render.json`` and prints a Markdown table.

Usage::

    .venv/bin/python benchmarks/bench_render.py [--repeats 5] [--reference-frames 2] [--seed 0]
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

from seeknav.assets import texture_path  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.sensors.camera import nao_head_camera  # noqa: E402
from seeknav.sim.render import render_view, render_view_reference  # noqa: E402
from seeknav.sim.world import Box, Poster, Wall, World  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "render.json"
ROOM = (14.0, 10.0)  # metres, x by y, one corner at the origin
CLEAR_Y = 3.0  # metres: no clutter between the posters' wall and y = CLEAR_Y
POSTER_TEXTURES = ("box.png", "graf.png", "boat.png")
EFFECTS = {"light_gain": 0.9, "light_offset": 0.05, "blur_sigma": 0.8, "noise_sigma": 2.0}


def benchmark_world(rng: np.random.Generator) -> World:
    """A room with 30 interior walls, 40 boxes and 3 posters on its walls: 200 surfaces."""
    lx, ly = ROOM
    corners = [(0.0, 0.0), (lx, 0.0), (lx, ly), (0.0, ly)]
    walls = [Wall(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    # the clutter keeps a 3 m strip along the posters' wall (y = 0) free
    for _ in range(30):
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
        if _distance_to_segments(np.array([x, y]), segments) > 0.5:
            poses.append(Pose2(x, y, heading))
    return poses


def _distance_to_segments(point: np.ndarray, segments: np.ndarray) -> float:
    """Distance (m) from a ``(2,)`` point to the nearest of ``(M, 4)`` segments."""
    p0, edge = segments[:, :2], segments[:, 2:] - segments[:, :2]
    s = np.clip(np.einsum("ij,ij->i", point - p0, edge) / np.einsum("ij,ij->i", edge, edge), 0.0, 1.0)
    return float(np.min(np.linalg.norm(p0 + s[:, None] * edge - point, axis=1)))


def frame_times(render, poses: list[Pose2], repeats: int) -> list[float]:
    """Seconds per frame, each pose rendered ``repeats`` times."""
    times = []
    for pose in poses:
        for _ in range(repeats):
            start = time.perf_counter()
            render(pose)
            times.append(time.perf_counter() - start)
    return times


def machine() -> dict:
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


def write_json(path: Path, payload: dict) -> None:
    """Write atomically: a temporary file in the same folder, then a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(
        "w", dir=path.parent, prefix=path.name, suffix=".tmp", delete=False, encoding="utf-8"
    ) as f:
        json.dump(payload, f, indent=2)
        f.write("\n")
    os.replace(f.name, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--poses", type=int, default=20, help="number of poses (default 20)")
    parser.add_argument("--repeats", type=int, default=5, help="renders of each pose by the fast renderer")
    parser.add_argument("--reference-frames", type=int, default=2, help="frames of the slow reference")
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"JSON result file (default {RESULTS})")
    args = parser.parse_args(argv)
    if min(args.poses, args.repeats, args.reference_frames) < 1:
        parser.error("--poses, --repeats and --reference-frames must be at least 1")
    cv2.setNumThreads(1)

    rng = np.random.default_rng(args.seed)
    world = benchmark_world(rng)
    table = world.surface_table()
    poses = benchmark_poses(rng, table.segments, args.poses)
    camera = nao_head_camera()

    start = time.perf_counter()
    render_view(table, camera, poses[0])  # compiles (or loads the numba cache)
    warmup_s = time.perf_counter() - start

    plain = frame_times(lambda pose: render_view(table, camera, pose), poses, args.repeats)
    noise_rng = np.random.default_rng(args.seed)
    effects = frame_times(
        lambda pose: render_view(table, camera, pose, **EFFECTS, rng=noise_rng),
        poses,
        args.repeats,
    )
    reference, differing = [], []
    for pose in poses[: args.reference_frames]:
        start = time.perf_counter()
        slow = render_view_reference(table, camera, pose)
        reference.append(time.perf_counter() - start)
        # the two renderers must show the same thing for the ratio to mean anything
        differing.append(float(np.mean(np.abs(render_view(table, camera, pose).astype(int) - slow) > 2)))

    fps = {
        name: 1.0 / statistics.median(t)
        for name, t in (("numba", plain), ("numba_effects", effects), ("reference", reference))
    }
    result = {
        "benchmark": "render",
        "image": [camera.width, camera.height],
        "surfaces": int(table.segments.shape[0]),
        "textured_surfaces": int(np.count_nonzero(table.texture_index >= 0)),
        "poses": len(poses),
        "repeats": args.repeats,
        "seed": args.seed,
        "warmup_s": warmup_s,
        "numba_fps_median": fps["numba"],
        "numba_frame_ms_median": 1e3 * statistics.median(plain),
        "numba_effects_fps_median": fps["numba_effects"],
        "numba_effects": EFFECTS,
        "reference_fps_median": fps["reference"],
        "reference_frames": len(reference),
        "speedup_numba_over_reference": fps["numba"] / fps["reference"],
        "reference_pixels_differing_over_2_levels_max": max(differing),
        "target_fps": 100.0,
        "machine": machine(),
    }
    write_json(args.out, result)

    print(
        "| renderer | image | surfaces | frames/s (median) | with blur+noise "
        "| reference frames/s | speed-up |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| seeknav.sim.render (numba, 1 thread) | {camera.width}x{camera.height} | {result['surfaces']} "
        f"| {fps['numba']:.0f} | {fps['numba_effects']:.0f} | {fps['reference']:.3f} "
        f"| {result['speedup_numba_over_reference']:.0f}x |"
    )
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
