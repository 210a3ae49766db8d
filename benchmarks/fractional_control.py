"""Heading correction of a drifting humanoid walk: no control, the best integer PID, PI^lambda D^mu.

A NAO-like walk (``seeknav.sim.motion.HumanoidWalk``, the simulator's walk model: 6 cm steps of
0.4 s, a systematic heading drift of 3 deg per metre walked, 0.8 deg of heading noise per step)
is told to walk straight for 3 m, as measured by its odometry. Once per step a controller turns
the heading error into the turn rate of the next step, through
:class:`seeknav.control.heading.HeadingHold`. The heading is measured by a stand-in for the NAO's
inertial unit: the true heading plus N(0, 0.5 deg) noise (the odometry cannot see the drift: it
reports the planned steps). The score is the lateral deviation ``|y|`` of the true pose at the end
of the walk, from the line the walk started on, averaged over seeds.

- **no control**: turn rate 0;
- **integer PID** (:class:`seeknav.control.pid.PID`): the best of a small grid of
  ``(kp, ki, kd)``;
- **fractional PI^lambda D^mu** (:class:`seeknav.control.fractional.FractionalPID`): the best of a
  grid of gains and orders ``(lambda, mu)``.

Both grids are searched on the tuning seeds; the scores in the table are on *other* seeds
(held out), with common random numbers (every controller sees the same walk noise per seed).
Targets: the fractional controller reduces the deviation by at least 50 % against no control and
does better than the best PID. Also reports the fractional controller with a short memory.

Writes ``benchmarks/results/fractional_control.json`` and prints a Markdown table.

Usage::

    .venv/bin/python benchmarks/fractional_control.py [--tune-seeds 30] [--eval-seeds 200]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread for numba, OpenMP and BLAS)

import argparse  # noqa: E402
import itertools  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Callable  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.control import Controller  # noqa: E402
from seeknav.control.fractional import FractionalPID  # noqa: E402
from seeknav.control.heading import HeadingHold  # noqa: E402
from seeknav.control.pid import PID  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.sim.motion import HumanoidWalk, HumanoidWalkParams  # noqa: E402

RESULTS = RESULTS_DIR / "fractional_control.json"
WALK = HumanoidWalkParams(drift_deg_per_m=3.0)
DISTANCE = 3.0  # metres, by odometry
HEADING_SIGMA = math.radians(0.5)  # the inertial unit's heading noise
MAX_STEPS = 200
DT = WALK.step_period
TURN_LIMIT = WALK.max_step_theta / WALK.step_period  # rad/s: the walk cannot turn faster

PID_GRID = {"kp": [0.25, 0.5, 1.0, 1.5, 2.0], "ki": [0.0, 0.4, 0.8, 1.6, 2.4, 3.2, 4.8], "kd": [0.0, 0.1, 0.3]}
FO_GRID = {"kp": [0.25, 0.5, 1.0, 1.5], "ki": [0.8, 1.6, 3.2, 4.8], "kd": [0.0, 0.1],
           "lam": [0.8, 1.2, 1.4, 1.6, 1.8], "mu": [0.5, 1.0]}
SHORT_MEMORY = 20  # steps (8 s) for the short-memory variant

Factory = Callable[[], Controller | None]


def walk(make: Factory, seed: int) -> tuple[float, float, int]:
    """One 3 m walk; returns ``(|y| at the end, |heading| at the end, steps)`` of the true pose."""
    rng = np.random.default_rng(seed)
    sensor = np.random.default_rng([seed, 7])
    gait = HumanoidWalk(WALK, rng)
    controller = make()
    hold = None if controller is None else HeadingHold(controller, reference=0.0)
    v = WALK.max_step_x / WALK.step_period
    true, odom = Pose2(), Pose2()
    steps = 0
    while odom.x < DISTANCE - 1e-9 and steps < MAX_STEPS:
        w = 0.0 if hold is None else hold.update(true.theta + sensor.normal(0.0, HEADING_SIGMA))
        gait.command_velocity(v, w)
        true_step, odom_step, _ = gait.advance(DT)
        true, odom = true @ true_step, odom @ odom_step
        steps += 1
    return abs(true.y), abs(true.theta), steps


def score(make: Factory, seeds: list[int]) -> dict:
    out = np.array([walk(make, s) for s in seeds])
    return {
        "lateral_mean_m": float(out[:, 0].mean()),
        "lateral_median_m": float(np.median(out[:, 0])),
        "lateral_p95_m": float(np.percentile(out[:, 0], 95)),
        "heading_mean_deg": float(np.degrees(out[:, 1].mean())),
        "steps_mean": float(out[:, 2].mean()),
    }


def pid(kp: float, ki: float, kd: float) -> Factory:
    return lambda: PID(kp=kp, ki=ki, kd=kd, dt=DT, output_limit=TURN_LIMIT)


def fo(kp: float, ki: float, kd: float, lam: float, mu: float, memory: int | None = None) -> Factory:
    return lambda: FractionalPID(kp=kp, ki=ki, kd=kd, lam=lam, mu=mu, dt=DT, memory=memory, output_limit=TURN_LIMIT)


def grid(make: Callable[..., Factory], space: dict, seeds: list[int]) -> tuple[dict, float, int]:
    names = list(space)
    best: tuple[float, dict] | None = None
    count = 0
    for values in itertools.product(*(space[n] for n in names)):
        params = dict(zip(names, values))
        s = score(make(**params), seeds)["lateral_mean_m"]
        count += 1
        if best is None or s < best[0]:
            best = (s, params)
    assert best is not None
    return best[1], best[0], count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tune-seeds", type=int, default=30)
    parser.add_argument("--eval-seeds", type=int, default=200)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    tune = list(range(args.tune_seeds))
    held_out = list(range(10_000, 10_000 + args.eval_seeds))

    start = time.perf_counter()
    pid_params, pid_tuned, pid_count = grid(pid, PID_GRID, tune)
    fo_params, fo_tuned, fo_count = grid(fo, FO_GRID, tune)
    tuning_s = time.perf_counter() - start

    rows = {
        "no control": score(lambda: None, held_out),
        "best integer PID": score(pid(**pid_params), held_out),
        "fractional PI^lambda D^mu": score(fo(**fo_params), held_out),
        f"fractional, memory {SHORT_MEMORY} steps": score(fo(**fo_params, memory=SHORT_MEMORY), held_out),
    }
    none = rows["no control"]["lateral_mean_m"]
    for r in rows.values():
        r["reduction_vs_no_control"] = 1.0 - r["lateral_mean_m"] / none
    fo_mean = rows["fractional PI^lambda D^mu"]["lateral_mean_m"]
    pid_mean = rows["best integer PID"]["lateral_mean_m"]
    result = {
        "benchmark": "fractional_control",
        "walk": {"distance_m": DISTANCE, "step_period_s": WALK.step_period, "step_x_m": WALK.max_step_x,
                 "drift_deg_per_m": WALK.drift_deg_per_m, "step_heading_noise_deg": math.degrees(WALK.step_noise[2]),
                 "heading_sensor_sigma_deg": math.degrees(HEADING_SIGMA)},
        "tuning_seeds": [tune[0], tune[-1]],
        "evaluation_seeds": [held_out[0], held_out[-1]],
        "pid_grid": PID_GRID,
        "pid_candidates": pid_count,
        "pid_best": pid_params,
        "pid_tuning_score_m": pid_tuned,
        "fo_grid": FO_GRID,
        "fo_candidates": fo_count,
        "fo_best": fo_params,
        "fo_tuning_score_m": fo_tuned,
        "tuning_s": tuning_s,
        "results": rows,
        "fo_reduction_vs_no_control": 1.0 - fo_mean / none,
        "fo_over_pid_ratio": fo_mean / pid_mean,
        "targets": {"fo_reduction_vs_no_control_min": 0.5, "fo_beats_best_pid": True},
        "targets_met": {"fo_reduction_vs_no_control": 1.0 - fo_mean / none >= 0.5, "fo_beats_best_pid": fo_mean < pid_mean},
        "machine": machine(),
    }
    write_result(args.out, result)
    print(f"| 3 m walk, drift {WALK.drift_deg_per_m:g} deg/m, {len(held_out)} held-out seeds | parameters | "
          "lateral deviation (mean) | median | p95 | reduction vs no control |")
    print("|---|---|---|---|---|---|")
    params = {"no control": "-", "best integer PID": pid_params, "fractional PI^lambda D^mu": fo_params,
              f"fractional, memory {SHORT_MEMORY} steps": {**fo_params, "memory": SHORT_MEMORY}}
    for name, r in rows.items():
        p = params[name] if isinstance(params[name], str) else ", ".join(f"{k}={v:g}" for k, v in params[name].items())
        print(f"| {name} | {p} | {100 * r['lateral_mean_m']:.2f} cm | {100 * r['lateral_median_m']:.2f} cm | "
              f"{100 * r['lateral_p95_m']:.2f} cm | {100 * r['reduction_vs_no_control']:.1f} % |")
    print(f"wrote {args.out} (tuning {tuning_s:.0f} s over {pid_count} PID and {fo_count} fractional candidates; "
          f"fractional / PID = {fo_mean / pid_mean:.3f})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
