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

import common  # noqa: F401  (sets one thread for numba, OpenMP and BLAS before they load)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from common import RESULTS_DIR, benchmark_poses, benchmark_world, machine, write_result  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.sensors.camera import nao_head_camera  # noqa: E402
from seeknav.sim.render import render_view, render_view_reference  # noqa: E402

RESULTS = RESULTS_DIR / "render.json"
EFFECTS = {"light_gain": 0.9, "light_offset": 0.05, "blur_sigma": 0.8, "noise_sigma": 2.0}


def frame_times(render, poses: list[Pose2], repeats: int) -> list[float]:
    """Seconds per frame, each pose rendered ``repeats`` times."""
    times = []
    for pose in poses:
        for _ in range(repeats):
            start = time.perf_counter()
            render(pose)
            times.append(time.perf_counter() - start)
    return times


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
    write_result(args.out, result)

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
