"""Scans per second of the simulator's laser ray casting, beside straightforward per-beam loops.

Casts 682-beam URG-04LX scans in the seeded ~200-segment benchmark world (a room, random
interior walls and boxes, three posters; see ``common.py``) from a fixed set of poses, on one
thread. Three implementations run in the same process on the same scans:

- ``seeknav.sim.raycast.cast_rays``: segment-major interval rasterization, numba;
- a per-beam Python loop, each beam intersected with all segments at once in NumPy;
- ``cast_rays_reference``: the per-beam, per-segment pure Python loop (a few scans only).

All three must agree on every range. Writes ``benchmarks/results/raycast.json`` and prints a
Markdown table row.

Usage::

    .venv/bin/python benchmarks/bench_raycast.py [--poses 50] [--repeats 20] [--seed 0]
"""

from __future__ import annotations

import common  # noqa: F401  (sets one thread for numba, OpenMP and BLAS before they load)

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, benchmark_poses, benchmark_world, machine, write_result  # noqa: E402
from seeknav.sensors.laser import HOKUYO_URG04LX  # noqa: E402
from seeknav.sim.raycast import cast_rays, cast_rays_reference  # noqa: E402

RESULTS = RESULTS_DIR / "raycast.json"
SPEC = HOKUYO_URG04LX


def cast_rays_numpy_per_beam(origin, heading, *, angle_min, angle_increment, n_rays, segments):
    """The straightforward version: a Python loop over beams, NumPy over segments."""
    ox, oy = origin
    p0 = segments[:, :2] - (ox, oy)
    e = segments[:, 2:] - segments[:, :2]
    cross0 = p0[:, 0] * e[:, 1] - p0[:, 1] * e[:, 0]
    ranges = np.full(n_rays, np.inf)
    for k in range(n_rays):
        a = heading + angle_min + k * angle_increment
        dx, dy = math.cos(a), math.sin(a)
        denom = dx * e[:, 1] - dy * e[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = cross0 / denom
            s = (dy * p0[:, 0] - dx * p0[:, 1]) / denom
        ok = (t > 0) & (s >= -1e-9) & (s <= 1 + 1e-9)
        if ok.any():
            ranges[k] = t[ok].min()
    return ranges


def scan_times(cast, poses, segments, repeats: int) -> tuple[list[float], list[np.ndarray]]:
    times, scans = [], []
    for pose in poses:
        for _ in range(repeats):
            start = time.perf_counter()
            out = cast((pose.x, pose.y), pose.theta, angle_min=SPEC.angle_min, angle_increment=SPEC.angle_increment,
                       n_rays=SPEC.n_beams, segments=segments)
            times.append(time.perf_counter() - start)
        scans.append(out[0] if isinstance(out, tuple) else out)
    return times, scans


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--poses", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=20, help="casts of each pose by the numba kernel")
    parser.add_argument("--reference-scans", type=int, default=3, help="scans of the pure Python loop")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    world = benchmark_world(rng)
    segments = world.laser_segments(0.3)
    poses = benchmark_poses(rng, world.obstacle_segments(), args.poses)

    start = time.perf_counter()
    cast_rays((0.0, 0.0), 0.0, angle_min=0.0, angle_increment=0.1, n_rays=3, segments=segments)  # compile / load
    warmup_s = time.perf_counter() - start
    fast_t, fast = scan_times(cast_rays, poses, segments, args.repeats)
    loop_t, loop = scan_times(cast_rays_numpy_per_beam, poses, segments, 1)
    ref_t, ref = scan_times(cast_rays_reference, poses[: args.reference_scans], segments, 1)
    for a, b in zip(fast, loop):
        np.testing.assert_allclose(a, b, rtol=1e-9)
    for a, b in zip(fast, ref):
        np.testing.assert_allclose(a, b, rtol=1e-9)

    rate = {name: 1.0 / statistics.median(t) for name, t in (("numba", fast_t), ("loop", loop_t), ("ref", ref_t))}
    result = {
        "benchmark": "raycast",
        "laser": SPEC.name,
        "beams": SPEC.n_beams,
        "segments": int(segments.shape[0]),
        "poses": len(poses),
        "repeats": args.repeats,
        "seed": args.seed,
        "warmup_s": warmup_s,
        "numba_scans_per_s_median": rate["numba"],
        "numba_scan_us_median": 1e6 * statistics.median(fast_t),
        "numpy_per_beam_loop_scans_per_s_median": rate["loop"],
        "pure_python_loop_scans_per_s_median": rate["ref"],
        "pure_python_loop_scans": len(ref_t),
        "speedup_over_numpy_per_beam_loop": rate["numba"] / rate["loop"],
        "speedup_over_pure_python_loop": rate["numba"] / rate["ref"],
        "target_scans_per_s": 2000.0,
        "machine": machine(),
    }
    write_result(args.out, result)
    print("| ray casting | beams | segments | scans/s (median) | per-beam NumPy loop | pure Python loop | speed-up |")
    print("|---|---|---|---|---|---|---|")
    print(
        f"| seeknav.sim.raycast (numba, 1 thread) | {SPEC.n_beams} | {result['segments']} | {rate['numba']:,.0f} "
        f"| {rate['loop']:,.1f} | {rate['ref']:.2f} | {result['speedup_over_numpy_per_beam_loop']:,.0f}x "
        f"/ {result['speedup_over_pure_python_loop']:,.0f}x |"
    )
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
