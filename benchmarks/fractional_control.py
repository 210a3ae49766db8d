"""Heading correction of a drifting humanoid walk: no control, the best integer PID, PI^lambda D^mu.

A NAO-like walk (``seeknav.sim.motion.HumanoidWalk``, the simulator's walk model: 6 cm steps of
0.4 s, a systematic heading drift of 3 deg per metre walked, 0.8 deg of heading noise and 3 mm of
sideways foot-placement noise per step) walks straight for 3 m as measured by its odometry (the
odometry path length, so every controller walks the same number of steps on a seed). Once per step
a controller turns the heading error into the turn rate of the next step, through
:class:`seeknav.control.heading.HeadingHold`. The heading is measured by a stand-in for the NAO's
inertial unit: the true heading plus N(0, 0.5 deg) noise. The outcome is the lateral deviation
``y`` of the true pose at the end of the walk, from the line the walk started on.

**Two scores.** ``y`` is the sum of two parts:

- the *foot-placement part* ``sum_k dy_k``: the sideways error of every step, in the frame of that
  step. Neither the inertial unit nor the odometry sees it, so no heading controller can correct
  it, and with common random numbers it is the same for every controller on a seed (about 2 cm
  median over 50 steps: ``sqrt(50) * 3 mm``);
- the *heading part* ``y - sum_k dy_k``: what the heading history makes of the walk, the part a
  heading controller acts on.

The total ``|y|`` is what the issue's target names (the >= 50 % reduction against no control is
measured on it); the controllers are tuned and compared on the heading part, because on the total
the common, uncorrectable foot-placement part dominates and makes every good controller tie
(the earlier version of this benchmark found a 1.91 cm vs 1.90 cm tie that way, while the heading
part of its two controllers differed by a factor 2.5).

**Tuning, the same for both.** ``scipy.optimize.minimize`` (bounded Nelder-Mead) of the mean
heading-part ``|y|`` over the tuning seeds, from the same number of seeded random starts with the
same evaluation budget per start: over ``(kp, ki, kd)`` for the PID
(:class:`seeknav.control.pid.PID`) and over ``(kp, ki, kd, lambda, mu)`` for the fractional
controller (:class:`seeknav.control.fractional.FractionalPID`). The two share the ``(kp, ki, kd)``
of every start; the fractional controller's first start is at ``lambda = mu = 1``, the PID itself.
While tuning, a seed's walk is replayed from a tape of its step and sensor noise recorded from the
real walk model (the commanded turn only adds to a step's heading, clamped to the walk's bound);
the scores in the table are from the real walk model on *other* seeds (held out), and the replay
is checked against it.

Writes ``benchmarks/results/fractional_control.json`` and ``.md``; prints the Markdown table.

Usage::

    .venv/bin/python benchmarks/fractional_control.py [--tune-seeds 200] [--eval-seeds 500] [--starts 8]
        [--maxfev 600] [--jobs 2]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread for numba, OpenMP and BLAS)

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Callable  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402
from scipy.stats import wilcoxon  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.control import Controller  # noqa: E402
from seeknav.control.fractional import FractionalPID  # noqa: E402
from seeknav.control.heading import HeadingHold  # noqa: E402
from seeknav.control.pid import PID  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402
from seeknav.sim.motion import HumanoidWalk, HumanoidWalkParams  # noqa: E402

RESULTS = RESULTS_DIR / "fractional_control.json"
WALK = HumanoidWalkParams(drift_deg_per_m=3.0)
DISTANCE = 3.0  # metres of odometry path length
HEADING_SIGMA = math.radians(0.5)  # the inertial unit's heading noise
MAX_STEPS = 200
DT = WALK.step_period
TURN_LIMIT = WALK.max_step_theta / WALK.step_period  # rad/s: the walk cannot turn faster
SHORT_MEMORY = 20  # steps (8 s) for the short-memory variant

# search box of the tuning; lambda and mu inside Podlubny's usual (0, 2]
PID_BOUNDS = {"kp": (0.0, 5.0), "ki": (0.0, 25.0), "kd": (0.0, 2.0)}
FO_BOUNDS = {**PID_BOUNDS, "lam": (0.2, 2.2), "mu": (0.0, 2.0)}
START_BOX = {"kp": (0.1, 2.5), "ki": (0.2, 5.0), "kd": (0.0, 0.3), "lam": (0.6, 1.8), "mu": (0.2, 1.5)}

Factory = Callable[[], Controller | None]


def pid(kp: float, ki: float, kd: float) -> Factory:
    return lambda: PID(kp=kp, ki=ki, kd=kd, dt=DT, output_limit=TURN_LIMIT)


def fo(kp: float, ki: float, kd: float, lam: float, mu: float, memory: int | None = None) -> Factory:
    return lambda: FractionalPID(kp=kp, ki=ki, kd=kd, lam=lam, mu=mu, dt=DT, memory=memory, output_limit=TURN_LIMIT)


def no_control() -> None:
    return None


@dataclass
class Walk:
    """One walk's outcome (true pose at the end)."""

    y: float  # lateral deviation, m (signed)
    foot_y: float  # sum of the steps' own sideways errors, m (what no heading controller sees)
    heading: float  # rad
    steps: int
    saturated: int  # steps whose command hit the turn limit

    @property
    def heading_part(self) -> float:
        return self.y - self.foot_y


def sensor_noise(seed: int) -> np.ndarray:
    return np.random.default_rng([seed, 7]).normal(0.0, HEADING_SIGMA, MAX_STEPS)


def walk(make: Factory, seed: int) -> Walk:
    """One 3 m walk in the simulator's walk model."""
    gait = HumanoidWalk(WALK, np.random.default_rng(seed))
    noise = sensor_noise(seed)
    controller = make()
    hold = None if controller is None else HeadingHold(controller, reference=0.0)
    v = WALK.max_step_x / WALK.step_period
    true = Pose2()
    walked = foot = 0.0
    steps = saturated = 0
    while walked < DISTANCE - 1e-9 and steps < MAX_STEPS:
        w = 0.0 if hold is None else hold.update(true.theta + noise[steps])
        saturated += abs(w) >= TURN_LIMIT * (1 - 1e-9)
        gait.command_velocity(v, w)
        true_step, odom_step, _ = gait.advance(DT)
        true = true @ true_step
        foot += true_step.y
        walked += math.hypot(odom_step.x, odom_step.y)
        steps += 1
    return Walk(true.y, foot, true.theta, steps, saturated)


@dataclass
class Tape:
    """A seed's walk noise: every step's displacement without the commanded turn, and the sensor's."""

    steps: np.ndarray  # (n, 3): x, y, theta of each true step when the command is "straight"
    sensor: np.ndarray  # (MAX_STEPS,)


def record(seed: int) -> Tape:
    """The tape of a seed, from the real walk model walked without control."""
    gait = HumanoidWalk(WALK, np.random.default_rng(seed))
    v = WALK.max_step_x / WALK.step_period
    rows, walked = [], 0.0
    while walked < DISTANCE - 1e-9 and len(rows) < MAX_STEPS:
        gait.command_velocity(v, 0.0)
        true_step, odom_step, _ = gait.advance(DT)
        rows.append(true_step.as_array())
        walked += math.hypot(odom_step.x, odom_step.y)
    return Tape(np.array(rows), sensor_noise(seed))


def replay(make: Factory, tape: Tape) -> Walk:
    """:func:`walk` from a tape: the commanded turn (clamped) adds to each step's heading."""
    controller = make()
    hold = None if controller is None else HeadingHold(controller, reference=0.0)
    limit = WALK.max_step_theta
    x = y = th = foot = 0.0
    saturated = 0
    for k, (sx, sy, st) in enumerate(tape.steps):
        w = 0.0 if hold is None else hold.update(th + tape.sensor[k])
        saturated += abs(w) >= TURN_LIMIT * (1 - 1e-9)
        turn = min(limit, max(-limit, w * DT))
        c, s = math.cos(th), math.sin(th)
        x, y = x + c * sx - s * sy, y + s * sx + c * sy
        th = math.remainder(th + st + turn, 2.0 * math.pi)
        foot += sy
    return Walk(y, foot, th, len(tape.steps), saturated)


def objective(make: Factory, tapes: list[Tape]) -> float:
    """Mean |heading part of y| over the tapes, metres."""
    return float(np.mean([abs(replay(make, t).heading_part) for t in tapes]))


def search(kind: str, start: dict, tapes: list[Tape], maxfev: int) -> dict:
    """One bounded Nelder-Mead search of the objective from ``start``."""
    bounds = PID_BOUNDS if kind == "pid" else FO_BOUNDS
    names = list(bounds)
    factory = pid if kind == "pid" else fo
    count = 0

    def f(p: np.ndarray) -> float:
        nonlocal count
        count += 1
        return objective(factory(**dict(zip(names, map(float, p)))), tapes)

    res = minimize(f, np.array([start[n] for n in names]), method="Nelder-Mead", bounds=[bounds[n] for n in names],
                   options={"maxfev": maxfev, "xatol": 1e-3, "fatol": 1e-6})
    return {"start": {n: float(start[n]) for n in names}, "best": dict(zip(names, map(float, res.x))),
            "score_m": float(res.fun), "evaluations": count}


def tune(kind: str, tapes: list[Tape], *, starts: int, maxfev: int, seed: int, jobs: int) -> dict:
    """Multi-start bounded Nelder-Mead; returns the best parameters and the search record."""
    rng = np.random.default_rng(seed)  # the same stream for both kinds: shared (kp, ki, kd) starts
    points = []
    for i in range(starts):
        x0 = {n: float(rng.uniform(*START_BOX[n])) for n in ("kp", "ki", "kd", "lam", "mu")}
        if i == 0:
            x0["lam"] = x0["mu"] = 1.0  # the fractional controller's first start is a PID
        points.append(x0)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        runs = list(pool.map(search, [kind] * starts, points, [tapes] * starts, [maxfev] * starts))
    best = min(runs, key=lambda r: r["score_m"])
    return {"params": best["best"], "score_m": best["score_m"], "evaluations": sum(r["evaluations"] for r in runs),
            "starts": runs}


def summarize(walks: list[Walk]) -> dict:
    y = np.abs([w.y for w in walks])
    h = np.abs([w.heading_part for w in walks])
    return {
        "lateral_median_m": float(np.median(y)),
        "lateral_mean_m": float(y.mean()),
        "lateral_p95_m": float(np.percentile(y, 95)),
        "heading_part_median_m": float(np.median(h)),
        "heading_part_mean_m": float(h.mean()),
        "heading_part_p95_m": float(np.percentile(h, 95)),
        "final_heading_median_deg": float(np.degrees(np.median(np.abs([w.heading for w in walks])))),
        "steps_mean": float(np.mean([w.steps for w in walks])),
        "saturated_step_fraction": float(sum(w.saturated for w in walks) / sum(w.steps for w in walks)),
    }


def paired(a: list[Walk], b: list[Walk], *, rng: np.random.Generator, boot: int = 2000) -> dict:
    """Fractional (a) against PID (b) on the same seeds, on the heading part."""
    ha = np.abs([w.heading_part for w in a])
    hb = np.abs([w.heading_part for w in b])
    ya = np.abs([w.y for w in a])
    yb = np.abs([w.y for w in b])
    idx = rng.integers(0, ha.size, (boot, ha.size))
    ratios = np.median(ha[idx], axis=1) / np.median(hb[idx], axis=1)
    return {
        "heading_part_median_ratio": float(np.median(ha) / np.median(hb)),
        "heading_part_median_ratio_ci95": [float(np.percentile(ratios, 2.5)), float(np.percentile(ratios, 97.5))],
        "heading_part_mean_ratio": float(ha.mean() / hb.mean()),
        "fraction_of_seeds_fo_better_heading_part": float(np.mean(ha < hb)),
        "wilcoxon_p_heading_part": float(wilcoxon(ha, hb).pvalue),
        "wilcoxon_p_fo_smaller_heading_part": float(wilcoxon(ha, hb, alternative="less").pvalue),
        "wilcoxon_p_fo_larger_heading_part": float(wilcoxon(ha, hb, alternative="greater").pvalue),
        "lateral_median_ratio": float(np.median(ya) / np.median(yb)),
        "fraction_of_seeds_fo_better_lateral": float(np.mean(ya < yb)),
        "wilcoxon_p_lateral": float(wilcoxon(ya, yb).pvalue),
    }


def fmt(params: dict | None) -> str:
    return "-" if params is None else ", ".join(f"{k}={v:.3g}" for k, v in params.items())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tune-seeds", type=int, default=200)
    parser.add_argument("--eval-seeds", type=int, default=500)
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--maxfev", type=int, default=600, help="objective evaluations per start at most")
    parser.add_argument("--seed", type=int, default=0, help="seed of the tuning starts and the bootstrap")
    parser.add_argument("--jobs", type=int, default=2, help="processes for the tuning starts")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    tune_seeds = list(range(args.tune_seeds))
    held_out = list(range(10_000, 10_000 + args.eval_seeds))

    start = time.perf_counter()
    tapes = [record(s) for s in tune_seeds]
    pid_tuning = tune("pid", tapes, starts=args.starts, maxfev=args.maxfev, seed=args.seed,
                      jobs=args.jobs)
    fo_tuning = tune("fo", tapes, starts=args.starts, maxfev=args.maxfev, seed=args.seed,
                      jobs=args.jobs)
    tuning_s = time.perf_counter() - start
    pid_params, fo_params = pid_tuning["params"], fo_tuning["params"]
    # FO contains PID: at lambda = mu = 1 and the PID's gains it must score the same
    fo_at_pid = objective(fo(**pid_params, lam=1.0, mu=1.0), tapes)

    controllers: dict[str, tuple[Factory, dict | None]] = {
        "no control": (no_control, None),
        "best integer PID": (pid(**pid_params), pid_params),
        "fractional PI^lambda D^mu": (fo(**fo_params), fo_params),
        f"fractional, memory {SHORT_MEMORY} steps": (fo(**fo_params, memory=SHORT_MEMORY),
                                                     {**fo_params, "memory": SHORT_MEMORY}),
    }
    start = time.perf_counter()
    walks = {name: [walk(make, s) for s in held_out] for name, (make, _) in controllers.items()}
    eval_s = time.perf_counter() - start
    # the replay used for tuning against the walk model, on held-out seeds
    check = held_out[:20]
    replay_error = max(abs(replay(controllers[n][0], record(s)).y - walks[n][i].y)
                       for n in ("best integer PID", "fractional PI^lambda D^mu") for i, s in enumerate(check))

    rows = {name: summarize(w) for name, w in walks.items()}
    none = rows["no control"]
    for r in rows.values():
        r["lateral_median_reduction_vs_no_control"] = 1.0 - r["lateral_median_m"] / none["lateral_median_m"]
        r["lateral_mean_reduction_vs_no_control"] = 1.0 - r["lateral_mean_m"] / none["lateral_mean_m"]
    fo_row, pid_row = rows["fractional PI^lambda D^mu"], rows["best integer PID"]
    comparison = paired(walks["fractional PI^lambda D^mu"], walks["best integer PID"],
                        rng=np.random.default_rng([args.seed, 1]))
    foot = np.abs([w.foot_y for w in walks["no control"]])
    fo_beats = (comparison["heading_part_median_ratio_ci95"][1] < 1.0
                and comparison["wilcoxon_p_fo_smaller_heading_part"] < 0.05)
    fo_worse = (comparison["heading_part_median_ratio_ci95"][0] > 1.0
                or comparison["wilcoxon_p_fo_larger_heading_part"] < 0.05)
    verdict = ("the fractional controller is better than the PID" if fo_beats else
               "the fractional controller is worse than the PID" if fo_worse else
               "no significant difference between the fractional controller and the PID")
    result = {
        "benchmark": "fractional_control",
        "walk": {"distance_m": DISTANCE, "step_period_s": WALK.step_period, "step_x_m": WALK.max_step_x,
                 "drift_deg_per_m": WALK.drift_deg_per_m, "step_noise_xy_m": list(WALK.step_noise[:2]),
                 "step_heading_noise_deg": math.degrees(WALK.step_noise[2]),
                 "heading_sensor_sigma_deg": math.degrees(HEADING_SIGMA),
                 "turn_limit_deg_per_step": math.degrees(WALK.max_step_theta)},
        "tuning": {"method": "scipy.optimize.minimize Nelder-Mead with bounds, multi-start",
                   "objective": "mean |heading part of the final lateral deviation| over the tuning seeds",
                   "seeds": [tune_seeds[0], tune_seeds[-1]], "starts": args.starts, "maxfev_per_start": args.maxfev,
                   "tolerances": {"xatol": 1e-3, "fatol_m": 1e-6},
                   "pid_bounds": PID_BOUNDS, "fo_bounds": FO_BOUNDS, "start_box": START_BOX,
                   "pid": pid_tuning, "fo": fo_tuning, "fo_at_pid_params_lambda_mu_1_score_m": fo_at_pid,
                   "seconds": tuning_s},
        "evaluation_seeds": [held_out[0], held_out[-1]],
        "evaluation_s": eval_s,
        "replay_max_error_m": replay_error,
        "foot_placement_part_median_m": float(np.median(foot)),
        "results": rows,
        "fo_vs_pid": comparison,
        "fo_lateral_median_reduction_vs_no_control": fo_row["lateral_median_reduction_vs_no_control"],
        "fo_over_pid_lateral_median_ratio": fo_row["lateral_median_m"] / pid_row["lateral_median_m"],
        "fo_over_pid_heading_part_median_ratio": comparison["heading_part_median_ratio"],
        "verdict_held_out_heading_part": verdict,
        "targets": {"fo_reduction_vs_no_control_min": 0.5,
                    "fo_beats_best_pid": "heading-part median ratio < 1 with its bootstrap 95 % CI below 1 "
                                         "and a one-sided paired Wilcoxon p < 0.05"},
        "targets_met": {"fo_reduction_vs_no_control": fo_row["lateral_median_reduction_vs_no_control"] >= 0.5,
                        "fo_beats_best_pid": bool(fo_beats)},
        "machine": machine(),
    }
    write_result(args.out, result)

    lines = [
        "# Fractional-order heading control of a drifting walk",
        "",
        f"3 m walk (odometry path length), drift {WALK.drift_deg_per_m:g} deg/m, "
        f"{math.degrees(WALK.step_noise[2]):g} deg heading and {1000 * WALK.step_noise[1]:g} mm sideways noise per "
        f"{100 * WALK.max_step_x:g} cm step, inertial heading sigma {math.degrees(HEADING_SIGMA):g} deg. "
        f"Tuned on seeds {tune_seeds[0]}-{tune_seeds[-1]} by the same multi-start Nelder-Mead "
        f"({args.starts} starts, at most {args.maxfev} evaluations each, same tolerances), scored on {len(held_out)} held-out seeds "
        f"(real walk model). The *heading part* leaves out the steps' own sideways errors (median "
        f"{100 * float(np.median(foot)):.2f} cm), which no heading controller sees.",
        "",
        "| controller | parameters | lateral deviation, median (mean / p95) | reduction vs no control (median) | "
        "heading part, median (mean / p95) | saturated steps |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {fmt(controllers[name][1])} | {100 * r['lateral_median_m']:.2f} cm "
            f"({100 * r['lateral_mean_m']:.2f} / {100 * r['lateral_p95_m']:.2f}) | "
            f"{100 * r['lateral_median_reduction_vs_no_control']:.1f} % | {100 * r['heading_part_median_m']:.2f} cm "
            f"({100 * r['heading_part_mean_m']:.2f} / {100 * r['heading_part_p95_m']:.2f}) | "
            f"{100 * r['saturated_step_fraction']:.1f} % |")
    c = comparison
    lines += [
        "",
        f"Fractional / PID, heading part: median ratio {c['heading_part_median_ratio']:.3f} "
        f"(bootstrap 95 % CI {c['heading_part_median_ratio_ci95'][0]:.3f}-{c['heading_part_median_ratio_ci95'][1]:.3f}), "
        f"mean ratio {c['heading_part_mean_ratio']:.3f}, "
        f"fractional better on {100 * c['fraction_of_seeds_fo_better_heading_part']:.0f} % of seeds, "
        f"paired Wilcoxon p = {c['wilcoxon_p_fo_smaller_heading_part']:.2g} (fractional smaller) / "
        f"{c['wilcoxon_p_fo_larger_heading_part']:.2g} (fractional larger): **{verdict}** on held-out seeds. "
        f"Total lateral deviation: median ratio "
        f"{c['lateral_median_ratio']:.3f}, Wilcoxon p = {c['wilcoxon_p_lateral']:.2g}. "
        f"Tuning scores (mean heading part): PID {100 * pid_tuning['score_m']:.3f} cm, fractional "
        f"{100 * fo_tuning['score_m']:.3f} cm (fractional at the PID's gains with lambda = mu = 1: "
        f"{100 * fo_at_pid:.3f} cm).",
        "",
        f"Evaluations used: PID {pid_tuning['evaluations']}, fractional {fo_tuning['evaluations']} of "
        f"{args.starts * args.maxfev} each. Machine: {result['machine']['platform']}, {result['machine']['cpu']}, "
        f"one thread per process, tuning in {args.jobs} processes; tuning {tuning_s:.0f} s, evaluation {eval_s:.0f} s.",
    ]
    md = "\n".join(lines) + "\n"
    write_text_atomic(args.out.with_suffix(".md"), md)
    print(md)
    print(f"wrote {args.out} and {args.out.with_suffix('.md')} (replay vs walk model: {replay_error:.1e} m)",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
