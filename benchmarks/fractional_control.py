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

**Plant-mismatch robustness study** (pre-registered: this section, the grid, the statistics and
the decision rule were written before any of its results were computed). The documented reason to
use a fractional-order controller is robustness: performance that stays good when the plant
differs from the one it was tuned on (Monje, Chen, Vinagre, Xue and Feliu, *Fractional-order
Systems and Controls*, Springer 2010, ch. 4-5: iso-damping, robustness to gain variations). On the
nominal plant above the fractional family contains the PID and adds nothing, so the study asks
whether it adds robustness.

- *Plant variations* (a walk differs from the one the controllers were tuned on): the **turn gain**
  ``g`` in {0.5, 0.75, 1, 1.25, 1.5}, the turn a step realizes per commanded turn
  (``HumanoidWalkParams.turn_gain``, new in the simulator's walk model: foot or actuator slip, the
  odometry still reports the commanded turn); the **drift rate** in {1.5, 3, 4.5} deg/m
  (``HumanoidWalkParams.drift_deg_per_m``); **one extra step of delay** off/on between measuring
  the heading and correcting it (the command computed from the heading measured before step k is
  applied to step k + 1; the first step gets no correction). That is a grid of 5 x 3 x 2 = 30
  cells; the nominal plant is the cell (1, 3 deg/m, no delay).
- *Two tuning variants*, each the same for both controllers: **(A) nominal-tuned** (primary): the
  gains tuned above, on the nominal plant (cached: reused from the result file when its tuning
  configuration and its recorded start points match this run's, else re-tuned). **(B)
  robust-tuned** (secondary): the same multi-start Nelder-Mead (same starts, same budget, same
  tolerances, same tuning seeds 0-199), but each tuning seed walks its own plant drawn from a
  training distribution, turn gain ~ U(0.5, 1.5), drift ~ U(1.5, 4.5) deg/m, extra delay with
  probability 1/2 (drawn once, from ``default_rng([seed, 3, tuning seed])``, the same for both
  controllers), and the objective is the mean heading-part ``|y|`` over those 200 (seed, plant) pairs.
- *Evaluation*: every cell on the same 500 held-out seeds (10000-10499; common random numbers: a
  seed's step and sensor noise are the same in every cell and for every controller), by the real
  walk model. No control is walked once per drift rate (without commands the turn gain and the
  delay change nothing).
- *Per cell*: each controller's median total ``|y|`` and heading-part ``|y|``; the ratio
  fractional / PID of the medians; the paired two-sided and one-sided Wilcoxon signed-rank
  p-values on the heading part (per seed), and the two-sided one on the total.
- *Summaries* (on the heading part, the primary score, as in the nominal comparison; the same on
  the total ``|y|`` is reported as secondary): the **worst case**, each controller's largest cell
  median over the grid, compared by the ratio of the two and a paired one-sided Wilcoxon test of
  the per-seed values of each controller in its own worst cell; the **grid mean**, each seed's mean
  ``|heading part|`` over the 30 cells, compared by the ratio of the medians over seeds and a paired
  one-sided Wilcoxon test. Bootstrap (over seeds, 2000 resamples) 95 % intervals of both ratios.
- *Decision rule*, per tuning variant: a summary favours the fractional controller when its ratio
  is < 1 and the one-sided Wilcoxon p (fractional smaller) < 0.025, the PID when the ratio is > 1
  and p (fractional larger) < 0.025 (0.05 split over the two summaries, Bonferroni). Verdict:
  **fractional better** if at least one summary favours it and none favours the PID, **PID
  better** in the mirror case, **mixed** if each is favoured by one, else **no significant
  difference**. The issue's target "the fractional controller does better than the best integer PID"
  *holds under plant mismatch* if and only if variant A's verdict is "fractional better"; variant
  B's verdict is reported beside it. Per-cell p-values are descriptive (30 cells: about 1.5 cells
  each way below 0.05 by chance alone). The >= 50 % reduction against no control is reported per
  cell (the fractional controller's total-``|y|`` median against no control's at the same drift).

*Added after the study's results were seen* (post hoc, outside the decision rule, it changes no
verdict): variant **A-star** (A*) evaluates variant A's fractional gains with
``FractionalPID(anti_windup=True)``, the PID's own conditional integration, on the same grid. The
PID has had that anti-windup from the start and the fractional controller had none; variant A's
delayed cells saturate most steps of both controllers, so part of the gap there is the anti-windup,
not the orders.

**What any controller can do** (added after the study; it changes no verdict): the walk,
linearized about straight ahead, is a linear plant with Gaussian noise, and the mean square of
the heading part is a quadratic cost, so the Kalman filter with finite-horizon LQR gains
(:class:`seeknav.control.lqg.LQG`) is the best any causal controller can do with the same
measurements (the separation principle). :func:`exact_rms` computes a controller's root mean
square on that plant exactly, from impulse responses; PID and fractional gains are tuned on it
from the same starts, and everything is checked on the real walk model, replayed on
``--bound-seeds`` held-out seeds. It bounds how much better than the best PID *any* heading
controller can be on this walk.

**Exact robustness study** (pre-registered: this paragraph was written, and committed, before any
of its results were computed). The study above tunes on seeds, so its tuning is noisy and each
controller can land in a different local optimum; this one removes both noises. While no command
is clamped, a PID or a PI^lambda D^mu controller is a causal convolution of the error with its
kernel (``PID.kernel``, ``FractionalPID.kernel``), so on the linearized walk of any cell of the
grid above (turn gain, drift, extra delay) the closed loop is linear and the root mean square of
the heading part is exact (:func:`kernel_rms`, a 50 x 50 linear solve; checked against the
step-by-step :func:`exact_rms`). Both controllers are tuned by the same multi-start bounded
Nelder-Mead (the 8 starts above; the fractional one also from the tuned PID, lambda = mu = 1) on
two objectives: the largest exact rms over the 30 cells (**minimax**, primary) and the mean over
the cells (secondary). For each cell the LQG that knows the cell's plant (state augmented with the
pending command when delayed) gives the floor. *Decision rule*: the fractional controller is more
robust than the PID iff its minimax worst-case exact rms is at least 5 % below the minimax PID's
**and** on the real walk model (2000 held-out seeds per cell, replayed) its median heading part in
its own worst cell is below the PID's in the PID's worst cell with a paired one-sided Wilcoxon
p < 0.05; the PID is more robust in the mirror case; else **neither is meaningfully more robust**
(a difference under 5 % of the worst case is below what matters for a walk). Saturated steps on
the walk model are reported (a clamped command leaves the linear analysis).

Runtime: the nominal tuning is reused from the result file when it matches (``--retune`` forces
it); the robust tuning is cached the same way. With both tunings cached the whole script takes about
7 minutes on 2 cores (the 30-cell study about 3 minutes, the exact robustness study about 2.5, the
LQG bound under 1); add the robust tuning (210 s in the recorded run) and, from scratch, the
nominal tuning (814 s).

Writes ``benchmarks/results/fractional_control.json``, ``.md`` and ``.png`` (the exact robustness
study as a picture); prints the Markdown table.

Usage::

    .venv/bin/python benchmarks/fractional_control.py [--tune-seeds 200] [--eval-seeds 500] [--starts 8]
        [--maxfev 600] [--jobs 2] [--bound-seeds 4000] [--retune] [--no-robust-tuning]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread for numba, OpenMP and BLAS)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import deque  # noqa: E402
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
from seeknav.control.lqg import LQG  # noqa: E402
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

# the robustness study's grid of plant variations and the robust tuning's training distribution
GRID_TURN_GAIN = (0.5, 0.75, 1.0, 1.25, 1.5)
GRID_DRIFT = (1.5, 3.0, 4.5)  # deg/m
GRID_DELAY = (0, 1)  # extra steps between measuring the heading and correcting it
TRAIN_TURN_GAIN = (0.5, 1.5)  # uniform
TRAIN_DRIFT = (1.5, 4.5)  # uniform, deg/m
TRAIN_DELAY_P = 0.5  # probability of one extra step of delay
ALPHA_SUMMARY = 0.025  # per summary (worst case, grid mean): 0.05 split over the two


@dataclass(frozen=True)
class Plant:
    """A variation of the walk: turn gain, drift rate and extra delay of the correction."""

    turn_gain: float = 1.0
    drift_deg_per_m: float = WALK.drift_deg_per_m
    delay: int = 0  # extra steps

    @property
    def params(self) -> HumanoidWalkParams:
        return dataclasses.replace(WALK, turn_gain=self.turn_gain, drift_deg_per_m=self.drift_deg_per_m)

    def label(self) -> str:
        return f"gain {self.turn_gain:g}, drift {self.drift_deg_per_m:g} deg/m, delay +{self.delay}"


NOMINAL = Plant()


def pid(kp: float, ki: float, kd: float) -> Factory:
    return lambda: PID(kp=kp, ki=ki, kd=kd, dt=DT, output_limit=TURN_LIMIT)


def fo(kp: float, ki: float, kd: float, lam: float, mu: float, memory: int | None = None,
       anti_windup: bool = False) -> Factory:
    return lambda: FractionalPID(kp=kp, ki=ki, kd=kd, lam=lam, mu=mu, dt=DT, memory=memory, output_limit=TURN_LIMIT,
                                 anti_windup=anti_windup)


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


def walk(make: Factory, seed: int, plant: Plant = NOMINAL) -> Walk:
    """One 3 m walk in the simulator's walk model, on a plant variation (nominal by default)."""
    gait = HumanoidWalk(plant.params, np.random.default_rng(seed))
    noise = sensor_noise(seed)
    controller = make()
    hold = None if controller is None else HeadingHold(controller, reference=0.0)
    pending = deque([0.0] * plant.delay)  # commands computed but not applied yet
    v = WALK.max_step_x / WALK.step_period
    true = Pose2()
    walked = foot = 0.0
    steps = saturated = 0
    while walked < DISTANCE - 1e-9 and steps < MAX_STEPS:
        w = 0.0 if hold is None else hold.update(true.theta + noise[steps])
        if plant.delay:
            pending.append(w)
            w = pending.popleft()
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
    plant: Plant = NOMINAL


def record(seed: int, plant: Plant = NOMINAL) -> Tape:
    """The tape of a seed on a plant, from the real walk model walked without control."""
    gait = HumanoidWalk(plant.params, np.random.default_rng(seed))
    v = WALK.max_step_x / WALK.step_period
    rows, walked = [], 0.0
    while walked < DISTANCE - 1e-9 and len(rows) < MAX_STEPS:
        gait.command_velocity(v, 0.0)
        true_step, odom_step, _ = gait.advance(DT)
        rows.append(true_step.as_array())
        walked += math.hypot(odom_step.x, odom_step.y)
    return Tape(np.array(rows), sensor_noise(seed), plant)


def replay(make: Factory, tape: Tape) -> Walk:
    """:func:`walk` from a tape: the commanded turn (clamped, delayed by the tape's plant, times its
    turn gain) adds to each step's heading."""
    controller = make()
    hold = None if controller is None else HeadingHold(controller, reference=0.0)
    limit = WALK.max_step_theta
    gain, delay = tape.plant.turn_gain, tape.plant.delay
    pending = deque([0.0] * delay)
    x = y = th = foot = 0.0
    saturated = 0
    for k, (sx, sy, st) in enumerate(tape.steps):
        w = 0.0 if hold is None else hold.update(th + tape.sensor[k])
        if delay:
            pending.append(w)
            w = pending.popleft()
        saturated += abs(w) >= TURN_LIMIT * (1 - 1e-9)
        turn = min(limit, max(-limit, w * DT))
        c, s = math.cos(th), math.sin(th)
        x, y = x + c * sx - s * sy, y + s * sx + c * sy
        th = math.remainder(th + st + gain * turn, 2.0 * math.pi)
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


def start_points(starts: int, seed: int) -> list[dict]:
    """The seeded starts of the tuning, shared by both kinds."""
    rng = np.random.default_rng(seed)  # the same stream for both kinds: shared (kp, ki, kd) starts
    points = []
    for i in range(starts):
        x0 = {n: float(rng.uniform(*START_BOX[n])) for n in ("kp", "ki", "kd", "lam", "mu")}
        if i == 0:
            x0["lam"] = x0["mu"] = 1.0  # the fractional controller's first start is a PID
        points.append(x0)
    return points


def tune(kind: str, tapes: list[Tape], *, starts: int, maxfev: int, seed: int, jobs: int) -> dict:
    """Multi-start bounded Nelder-Mead; returns the best parameters and the search record."""
    points = start_points(starts, seed)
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


def training_plants(seeds: list[int], seed: int) -> list[Plant]:
    """The robust tuning's plant of each tuning seed, drawn from the training distribution."""
    plants = []
    for s in seeds:
        rng = np.random.default_rng([seed, 3, s])
        plants.append(Plant(turn_gain=float(rng.uniform(*TRAIN_TURN_GAIN)), drift_deg_per_m=float(rng.uniform(*TRAIN_DRIFT)),
                            delay=int(rng.random() < TRAIN_DELAY_P)))
    return plants


def study_grid() -> list[Plant]:
    return [Plant(g, d, k) for k in GRID_DELAY for d in GRID_DRIFT for g in GRID_TURN_GAIN]


def _jsonable(x: object) -> object:
    return json.loads(json.dumps(x))


def cached_tuning(path: Path, section: str, config: dict, walk_desc: dict, points: list[dict]) -> dict | None:
    """A tuning record of a previous run of this script, if it ran the same tuning.

    The same: every entry of ``config`` equal, the same walk, and the recorded start points of both
    kinds equal to this run's ``points`` (which pins the start seed too)."""
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    record_ = old.get(section)
    if not isinstance(record_, dict) or old.get("walk") != _jsonable(walk_desc):
        return None
    if any(record_.get(k) != v for k, v in _jsonable(config).items()):
        return None
    for kind, bounds in (("pid", PID_BOUNDS), ("fo", FO_BOUNDS)):
        runs = record_.get(kind, {}).get("starts", [])
        if len(runs) != len(points) or any(r.get("start") != {n: pt[n] for n in bounds} for r, pt in zip(runs, points)):
            return None
    return record_


def evaluate(kind: str, params: dict | None, plant: Plant, seeds: list[int]) -> list[Walk]:
    """Walks of one controller on one plant (a worker of the study's process pool)."""
    make = (no_control if kind == "none" else pid(**params) if kind == "pid" else
            fo(**params, anti_windup=kind == "fo_aw"))
    return [walk(make, s, plant) for s in seeds]


def _p(a: np.ndarray, b: np.ndarray, alternative: str) -> float:
    """Paired Wilcoxon signed-rank p-value; 1 when the pairs do not differ at all."""
    if not np.any(a != b):
        return 1.0
    return float(wilcoxon(a, b, alternative=alternative).pvalue)


def cell_stats(fo_w: list[Walk], pid_w: list[Walk], none_w: list[Walk]) -> dict:
    hf, hp = (np.abs([w.heading_part for w in ws]) for ws in (fo_w, pid_w))
    yf, yp, yn = (np.abs([w.y for w in ws]) for ws in (fo_w, pid_w, none_w))
    sat = [sum(w.saturated for w in ws) / sum(w.steps for w in ws) for ws in (fo_w, pid_w)]
    return {
        "fo_lateral_median_m": float(np.median(yf)), "pid_lateral_median_m": float(np.median(yp)),
        "no_control_lateral_median_m": float(np.median(yn)),
        "lateral_median_ratio": float(np.median(yf) / np.median(yp)),
        "wilcoxon_p_lateral": _p(yf, yp, "two-sided"),
        "fo_heading_part_median_m": float(np.median(hf)), "pid_heading_part_median_m": float(np.median(hp)),
        "heading_part_median_ratio": float(np.median(hf) / np.median(hp)),
        "wilcoxon_p_heading_part": _p(hf, hp, "two-sided"),
        "wilcoxon_p_fo_smaller_heading_part": _p(hf, hp, "less"),
        "wilcoxon_p_fo_larger_heading_part": _p(hf, hp, "greater"),
        "fraction_of_seeds_fo_better_heading_part": float(np.mean(hf < hp)),
        "fo_lateral_median_reduction_vs_no_control": float(1.0 - np.median(yf) / np.median(yn)),
        "pid_lateral_median_reduction_vs_no_control": float(1.0 - np.median(yp) / np.median(yn)),
        "fo_saturated_step_fraction": float(sat[0]), "pid_saturated_step_fraction": float(sat[1]),
    }


def grid_summary(fo_c: np.ndarray, pid_c: np.ndarray, labels: list[str], *, rng: np.random.Generator,
                 boot: int = 2000) -> dict:
    """Worst case and grid mean of per-seed costs ``(cells, seeds)``, fractional against PID."""
    mf, mp = np.median(fo_c, axis=1), np.median(pid_c, axis=1)
    cf, cp = int(np.argmax(mf)), int(np.argmax(mp))
    gf, gp = fo_c.mean(axis=0), pid_c.mean(axis=0)
    idx = rng.integers(0, fo_c.shape[1], (boot, fo_c.shape[1]))
    bf = np.stack([np.median(row[idx], axis=1) for row in fo_c])  # (cells, boot)
    bp = np.stack([np.median(row[idx], axis=1) for row in pid_c])
    worst_boot = bf.max(axis=0) / bp.max(axis=0)
    grid_boot = np.median(gf[idx], axis=1) / np.median(gp[idx], axis=1)
    ci = lambda r: [float(np.percentile(r, 2.5)), float(np.percentile(r, 97.5))]  # noqa: E731
    return {
        "worst_case": {
            "fo_cell": labels[cf], "pid_cell": labels[cp],
            "fo_median_m": float(mf[cf]), "pid_median_m": float(mp[cp]), "ratio": float(mf[cf] / mp[cp]),
            "ratio_ci95": ci(worst_boot),
            "wilcoxon_p_fo_smaller": _p(fo_c[cf], pid_c[cp], "less"),
            "wilcoxon_p_fo_larger": _p(fo_c[cf], pid_c[cp], "greater"),
        },
        "grid_mean": {
            "fo_median_m": float(np.median(gf)), "pid_median_m": float(np.median(gp)),
            "ratio": float(np.median(gf) / np.median(gp)), "ratio_ci95": ci(grid_boot),
            "wilcoxon_p_fo_smaller": _p(gf, gp, "less"), "wilcoxon_p_fo_larger": _p(gf, gp, "greater"),
            "fo_mean_of_cell_medians_m": float(mf.mean()), "pid_mean_of_cell_medians_m": float(mp.mean()),
        },
    }


def decide(summary: dict) -> tuple[str, dict]:
    """The pre-registered decision rule on the two summaries of the heading part."""
    favours = {}
    for name in ("worst_case", "grid_mean"):
        s_ = summary[name]
        favours[name] = ("fractional" if s_["ratio"] < 1 and s_["wilcoxon_p_fo_smaller"] < ALPHA_SUMMARY else
                         "PID" if s_["ratio"] > 1 and s_["wilcoxon_p_fo_larger"] < ALPHA_SUMMARY else "neither")
    v = set(favours.values())
    verdict = ("mixed" if {"fractional", "PID"} <= v else "fractional better" if "fractional" in v else
               "PID better" if "PID" in v else "no significant difference")
    return verdict, favours


def fmt(params: dict | None) -> str:
    return "-" if params is None else ", ".join(f"{k}={v:.3g}" for k, v in params.items())


# --- what any controller can do: the LQG bound on the linearized walk (added after the study) ---

LIN_STEPS = round(DISTANCE / WALK.max_step_x)  # 50 steps of 6 cm
IMPULSE = 1e-4  # rad: small enough that no controller here saturates on it


def drift_per_step(plant: Plant) -> float:
    return math.radians(plant.drift_deg_per_m) * WALK.max_step_x


def _linear_walk(controller: Controller | None, w: np.ndarray, v: np.ndarray, plant: Plant = NOMINAL) -> np.ndarray:
    """The walk linearized about straight ahead: ``theta += gain * turn + drift + w`` per step (the
    turn commanded ``plant.delay`` steps before), the heading measured as ``theta + v``; returns the
    heading before every step, ``(LIN_STEPS,)``."""
    hold = None if controller is None else HeadingHold(controller, reference=0.0)
    pending = deque([0.0] * plant.delay)
    th, drift = 0.0, drift_per_step(plant)
    out = np.empty(LIN_STEPS)
    for k in range(LIN_STEPS):
        out[k] = th
        u = 0.0 if hold is None else hold.update(th + v[k])
        if plant.delay:
            pending.append(u)
            u = pending.popleft()
        th += plant.turn_gain * u * DT + drift + w[k]
    return out


def _heading_part_rms(mean: np.ndarray, noise: np.ndarray) -> float:
    """Exact rms of ``sum_k x_k theta_k`` from the headings' mean ``(steps,)`` and their response to one
    standard deviation of every noise ``(noises, steps)``: ``E[y^2] = x^2 E[(sum theta)^2] +
    sigma_x^2 sum E[theta^2]``, the step-length noise ``sigma_x`` being independent of the headings."""
    x, sx = WALK.max_step_x, WALK.step_noise[0]
    whole = mean.sum() ** 2 + float(np.sum(noise.sum(axis=1) ** 2))
    each = float(mean @ mean) + float(np.sum(noise**2))
    return math.sqrt(x**2 * whole + sx**2 * each)


def exact_rms(make: Factory, plant: Plant = NOMINAL) -> float:
    """Root mean square of the heading part on the linearized walk, exactly, for an affine controller.

    The heading part is ``sum_k x_k theta_k`` over the steps, with the step length ``x_k`` the nominal
    6 cm plus its own noise (sigma 4 mm, which no sensor sees). The headings are affine in the 2 x 50
    Gaussian noises (every step's heading noise and every heading measurement's), so the mean square
    is exact: the drift's response squared plus the noise variances times the squared responses to
    unit impulses (:func:`_heading_part_rms`). No sampling error, so controllers can be compared to a
    fraction of a per cent. Step by step, so it takes any controller (the LQG too)."""
    zero = np.zeros(LIN_STEPS)
    base = _linear_walk(make(), zero, zero, plant)
    responses = []
    for k in range(LIN_STEPS):
        e = zero.copy()
        e[k] = IMPULSE
        responses.append(WALK.step_noise[2] * (_linear_walk(make(), e, zero, plant) - base) / IMPULSE)
        responses.append(HEADING_SIGMA * (_linear_walk(make(), zero, e, plant) - base) / IMPULSE)
    return _heading_part_rms(base, np.array(responses))


def kernel_rms(kernel: np.ndarray, plant: Plant = NOMINAL) -> float:
    """:func:`exact_rms` of a linear time-invariant controller from its kernel, in one linear solve.

    With ``S`` the strictly lower triangular matrix of ones (``theta_k`` sums the increments before
    step ``k``), ``Z`` the delay shift and ``H`` the kernel's lower triangular Toeplitz matrix, the
    command is ``u = -H (theta + v)`` and ``theta = S (drift + w + c Z u)`` with ``c = gain * dt``,
    so ``(I + c S Z H) theta = S (drift + w) - c S Z H v``."""
    n = LIN_STEPS
    h = np.asarray(kernel, dtype=float)[:n]
    idx = np.subtract.outer(np.arange(n), np.arange(n))
    H = np.where(idx >= 0, h[np.clip(idx, 0, n - 1)], 0.0)
    S = np.tril(np.ones((n, n)), -1)
    Z = np.eye(n, k=-plant.delay)
    c = plant.turn_gain * DT
    szh = c * (S @ Z @ H)
    M = np.eye(n) + szh
    aw = np.linalg.solve(M, S)  # headings per unit of each step's heading increment
    av = -np.linalg.solve(M, szh)  # per unit of each measurement's noise
    mean = aw @ np.full(n, drift_per_step(plant))
    noise = np.vstack([WALK.step_noise[2] * aw.T, HEADING_SIGMA * av.T])
    return _heading_part_rms(mean, noise)


def walk_lqg(steps: int = LIN_STEPS, *, drift_known: bool, plant: Plant = NOMINAL) -> Factory:
    """The LQG of the walk: state (heading, lateral deviation, drift per step, and with a delayed
    plant the command not yet applied); the cost is the final lateral deviation squared plus the
    step-length variance times every heading squared (the deviation the step-length noise makes of a
    heading); the drift either known exactly or with a prior N(0, drift^2)."""
    x, c, d = WALK.max_step_x, plant.turn_gain * DT, drift_per_step(plant)
    if plant.delay == 0:
        A, B = [[1.0, 0.0, 1.0], [x, 1.0, 0.0], [0.0, 0.0, 1.0]], [[c], [0.0], [0.0]]
    elif plant.delay == 1:
        A = [[1.0, 0.0, 1.0, c], [x, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0]]
        B = [[0.0], [0.0], [0.0], [1.0]]
    else:
        raise ValueError(f"walk_lqg models a delay of 0 or 1 step, not {plant.delay}")
    n = len(A)

    def diag(*head: float) -> np.ndarray:
        return np.diag([*head, *[0.0] * (n - len(head))])

    return lambda: LQG(A=A, B=B, C=[[1.0, *[0.0] * (n - 1)]], W=diag(WALK.step_noise[2] ** 2), V=HEADING_SIGMA**2,
                       Q=diag(WALK.step_noise[0] ** 2), R=1e-12, Qf=diag(0.0, 1.0), horizon=steps,
                       x0=[0.0, 0.0, d if drift_known else 0.0, *[0.0] * (n - 3)],
                       P0=diag(0.0, 0.0, 0.0 if drift_known else d**2), output_limit=TURN_LIMIT)


EXACT_MAXFEV = 1500  # per start: the minimax objective is not smooth, so allow more than the seed tuning


def _kernel(kind: str, params: dict) -> np.ndarray:
    make = PID(dt=DT, **params) if kind == "pid" else FractionalPID(dt=DT, **params)
    return make.kernel(LIN_STEPS)


def grid_rms(kind: str, params: dict, grid: list[Plant]) -> np.ndarray:
    """Exact rms of the heading part in every cell (inf where the closed loop blows up)."""
    h = _kernel(kind, params)
    with np.errstate(all="ignore"):
        out = np.array([kernel_rms(h, q) for q in grid])
    return np.where(np.isfinite(out), out, np.inf)


def exact_search(kind: str, objective: str, grid: list[Plant], start: dict, maxfev: int) -> dict:
    """One bounded Nelder-Mead search of the largest (``minimax``) or the mean (``mean``) exact rms
    over the cells of ``grid`` (a worker of the process pool)."""
    bounds = PID_BOUNDS if kind == "pid" else FO_BOUNDS
    names = list(bounds)

    def f(p: np.ndarray) -> float:
        r = grid_rms(kind, dict(zip(names, map(float, p))), grid)
        value = float(r.max() if objective == "minimax" else r.mean())
        return value if math.isfinite(value) else 1e9

    res = minimize(f, np.array([start[n] for n in names]), method="Nelder-Mead", bounds=[bounds[n] for n in names],
                   options={"maxfev": maxfev, "xatol": 1e-4, "fatol": 1e-9})
    return {"start": {n: float(start[n]) for n in names}, "best": dict(zip(names, map(float, res.x))),
            "value_m": float(res.fun), "evaluations": int(res.nfev)}


def exact_tune(pool: ProcessPoolExecutor, objective: str, grid: list[Plant], points: list[dict]) -> dict:
    """Both controllers tuned on the exact objective from the same starts; the fractional one also
    from the best PID itself (lambda = mu = 1), so it can only do as well or better."""
    def runs(kind: str, starts: list[dict]) -> list[dict]:
        n = len(starts)
        return list(pool.map(exact_search, [kind] * n, [objective] * n, [grid] * n, starts, [EXACT_MAXFEV] * n))

    pid_runs = runs("pid", points)
    best_pid = min(pid_runs, key=lambda r: r["value_m"])
    fo_runs = runs("fo", [*points, {**best_pid["best"], "lam": 1.0, "mu": 1.0}])
    best_fo = min(fo_runs, key=lambda r: r["value_m"])
    return {"pid": {"params": best_pid["best"], "value_m": best_pid["value_m"], "starts": pid_runs},
            "fo": {"params": best_fo["best"], "value_m": best_fo["value_m"], "starts": fo_runs}}


def optimality_bound(args: argparse.Namespace, seeds: list[int], points: list[dict], nominal: dict) -> tuple[dict, list[str]]:
    """How far the PID and the fractional controller are from the best any controller can do."""
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        tuned = exact_tune(pool, "minimax", [NOMINAL], points)
    pid_params, fo_params = tuned["pid"]["params"], tuned["fo"]["params"]
    tuning_s = time.perf_counter() - start
    ctrl: dict[str, tuple[Factory, dict | None]] = {
        "best integer PID (tuned on seeds, the table above)": (pid(**nominal["pid"]["params"]), nominal["pid"]["params"]),
        "fractional (tuned on seeds, the table above)": (fo(**nominal["fo"]["params"]), nominal["fo"]["params"]),
        "best integer PID (exact objective)": (pid(**pid_params), pid_params),
        "best fractional (exact objective)": (fo(**fo_params), fo_params),
        "LQG, drift unknown (prior N(0, drift^2))": (walk_lqg(drift_known=False), None),
        "LQG, drift known": (walk_lqg(drift_known=True), None),
    }
    rms = {name: exact_rms(make) for name, (make, _) in ctrl.items()}
    bound = rms["LQG, drift known"]
    # the same controllers on the real walk model, replayed (exact to 1e-13 m) on more held-out seeds
    # than the table above, as the differences are small; the LQG is told each walk's number of
    # steps (50 or 51: the walk ends when the odometry has measured 3 m)
    start = time.perf_counter()
    tapes = [record(s) for s in seeds]
    lqg_drift_known = {"LQG, drift unknown (prior N(0, drift^2))": False, "LQG, drift known": True}
    real = {name: [replay(walk_lqg(len(t.steps), drift_known=lqg_drift_known[name]) if name in lqg_drift_known else make, t)
                   for t in tapes] for name, (make, _) in ctrl.items()}
    replay_s = time.perf_counter() - start
    rows = {}
    for name in ctrl:
        h = np.array([w.heading_part for w in real[name]])
        rows[name] = {"params": ctrl[name][1], "exact_rms_m": rms[name], "exact_rms_over_bound": rms[name] / bound,
                      "walk_model_rms_m": float(np.sqrt(np.mean(h**2))), "walk_model_median_m": float(np.median(np.abs(h))),
                      "walk_model_saturated_steps": int(sum(w.saturated for w in real[name]))}
    hf = np.abs([w.heading_part for w in real["best fractional (exact objective)"]])
    hp = np.abs([w.heading_part for w in real["best integer PID (exact objective)"]])
    pid_rms, fo_rms = rms["best integer PID (exact objective)"], rms["best fractional (exact objective)"]
    out = {
        "model": "the walk linearized about straight ahead, 50 steps, the drift, heading noise and step-length noise "
                 "of the walk model, the heading sensor's noise; exact mean square from impulse responses",
        "tuning": {"method": "scipy.optimize.minimize Nelder-Mead with bounds, the same starts as the tuning above "
                             "(and for the fractional controller one more, at the best PID with lambda = mu = 1)",
                   "pid": {**tuned["pid"], "rms_m": pid_rms}, "fo": {**tuned["fo"], "rms_m": fo_rms}, "seconds": tuning_s},
        "rows": rows,
        "best_fo_over_best_pid_exact": fo_rms / pid_rms,
        "headroom_of_any_controller_over_best_pid": 1.0 - bound / pid_rms,
        "share_of_headroom_the_fractional_orders_take": (pid_rms - fo_rms) / (pid_rms - bound),
        "walk_model_fo_over_pid_rms": float(np.sqrt(np.mean(hf**2)) / np.sqrt(np.mean(hp**2))),
        "walk_model_wilcoxon_p_fo_smaller": _p(hf, hp, "less"),
        "walk_model_wilcoxon_p_fo_larger": _p(hf, hp, "greater"),
        "walk_model_seeds": [seeds[0], seeds[-1]],
        "walk_model_seconds": replay_s,
    }
    md = ["", "## What any controller can do: the LQG bound (added after the study)", "",
          "The walk linearized about straight ahead (50 steps; the heading part is `sum_k x_k heading_k`, the step length "
          "`x_k` 6 cm with 4 mm of noise; `heading += turn + drift + noise`; the heading measured with its noise) is linear "
          "with Gaussian noise, and the step-length noise is independent of everything a controller can see, so the mean "
          "square of the heading part is a quadratic cost: the final lateral deviation squared plus (4 mm)^2 times every "
          "heading squared. For such a plant the Kalman filter with finite-horizon LQR gains on that cost "
          "(`seeknav.control.lqg.LQG`, state: heading, lateral deviation, drift) is the best any causal controller seeing "
          "the same measurements can do, linear or not (the separation principle). Each controller's root-mean-square "
          "heading part is computed *exactly* from its impulse responses (no seeds, so differences of a fraction of a per "
          "cent are real), and PID and fractional gains are also tuned on that exact objective, from the same starts as "
          f"above. The last column is the same controllers on the real walk model, replayed on {len(seeds)} held-out seeds "
          f"({seeds[0]}-{seeds[-1]}; the LQG told each walk's number of steps).", "",
          "| controller | parameters | exact rms, linearized walk | over the bound | walk model: rms / median |",
          "|---|---|---|---|---|"]
    for name, r in rows.items():
        md.append(f"| {name} | {fmt(r['params'])} | {100 * r['exact_rms_m']:.4f} cm | "
                  f"{100 * (r['exact_rms_over_bound'] - 1):+.2f} % | {100 * r['walk_model_rms_m']:.3f} / "
                  f"{100 * r['walk_model_median_m']:.3f} cm |")
    md += ["", f"No controller can be more than **{100 * out['headroom_of_any_controller_over_best_pid']:.2f} %** better "
           f"(rms) than the best PID on this walk. The best fractional controller is "
           f"{100 * (1 - out['best_fo_over_best_pid_exact']):.3f} % better than the best PID on the exact objective "
           f"(it contains the PID, so it cannot be worse), "
           f"{100 * out['share_of_headroom_the_fractional_orders_take']:.0f} % of that headroom; on the walk model the "
           f"two differ by a ratio of {out['walk_model_fo_over_pid_rms']:.4f} (rms; paired Wilcoxon p = "
           f"{out['walk_model_wilcoxon_p_fo_smaller']:.2g} fractional smaller / {out['walk_model_wilcoxon_p_fo_larger']:.2g} "
           f"larger). Exact tuning: {tuning_s:.0f} s in {args.jobs} processes; walks: {replay_s:.0f} s."]
    return out, md


# --- the exact robustness study (pre-registered in the module docstring) ---

ROBUST_MARGIN = 0.05  # the fractional worst case must be this much lower (or higher) to count
ROBUST_SEEDS = 2000  # held-out walk-model seeds per cell
ROBUST_FIRST_SEED = 40_000


_TAPES: dict[tuple[float, int, int], list[Tape]] = {}


def _drift_tapes(drift: float, first: int, count: int) -> list[Tape]:
    """Tapes of held-out seeds at one drift rate, kept per process (turn gain and delay act in the replay)."""
    key = (drift, first, count)
    if key not in _TAPES:
        _TAPES[key] = [record(s, Plant(1.0, drift, 0)) for s in range(first, first + count)]
    return _TAPES[key]


def robust_walks(kind: str, params: dict, plant: Plant, first: int, count: int) -> tuple[np.ndarray, int, int]:
    """Heading parts of the replayed walks of one controller in one cell (a worker of the pool)."""
    make = pid(**params) if kind == "pid" else fo(**params)
    walks = [replay(make, dataclasses.replace(t, plant=plant)) for t in _drift_tapes(plant.drift_deg_per_m, first, count)]
    return np.array([w.heading_part for w in walks]), sum(w.saturated for w in walks), sum(w.steps for w in walks)


def exact_robustness(args: argparse.Namespace, points: list[dict]) -> tuple[dict, list[str]]:
    """The pre-registered exact robustness study (module docstring): result and Markdown."""
    grid = study_grid()
    labels = [q.label() for q in grid]
    start = time.perf_counter()
    tuned: dict[str, dict] = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for objective in ("minimax", "mean"):
            tuned[objective] = exact_tune(pool, objective, grid, points)
        tuning_s = time.perf_counter() - start
        floor = np.array([exact_rms(walk_lqg(drift_known=True, plant=q), q) for q in grid])
        # the minimax-tuned controllers on the real walk model, every cell, the same seeds in each
        start = time.perf_counter()
        tasks = [(kind, tuned["minimax"][kind]["params"], q) for kind in ("pid", "fo") for q in grid]
        outs = list(pool.map(robust_walks, *zip(*tasks), [ROBUST_FIRST_SEED] * len(tasks), [ROBUST_SEEDS] * len(tasks)))
        walks_s = time.perf_counter() - start
    heading = {kind: np.abs(np.stack([o[0] for (k, _, _), o in zip(tasks, outs) if k == kind])) for kind in ("pid", "fo")}
    saturated = {kind: sum(o[1] for (k, _, _), o in zip(tasks, outs) if k == kind) /
                 sum(o[2] for (k, _, _), o in zip(tasks, outs) if k == kind) for kind in ("pid", "fo")}
    exact = {obj: {kind: grid_rms(kind, tuned[obj][kind]["params"], grid) for kind in ("pid", "fo")} for obj in tuned}
    # the one-solve closed loop against the step-by-step impulse responses, on a few cells
    check = [grid[i] for i in (0, 7, 19, 29)]
    kernel_check = max(abs(kernel_rms(_kernel(kind, tuned["minimax"][kind]["params"]), q)
                           / exact_rms((pid if kind == "pid" else fo)(**tuned["minimax"][kind]["params"]), q) - 1.0)
                       for kind in ("pid", "fo") for q in check)
    ep, ef = exact["minimax"]["pid"], exact["minimax"]["fo"]
    wp, wf = int(np.argmax(ep)), int(np.argmax(ef))
    ratio = float(ef[wf] / ep[wp])
    med_p, med_f = float(np.median(heading["pid"][wp])), float(np.median(heading["fo"][wf]))
    p_less = _p(heading["fo"][wf], heading["pid"][wp], "less")
    p_greater = _p(heading["fo"][wf], heading["pid"][wp], "greater")
    verdict = ("the fractional controller is more robust" if ratio <= 1 - ROBUST_MARGIN and med_f < med_p and p_less < 0.05
               else "the PID is more robust" if ratio >= 1 + ROBUST_MARGIN and med_f > med_p and p_greater < 0.05
               else "neither is meaningfully more robust")
    cells = [{"label": labels[i], "lqg_floor_rms_m": float(floor[i]),
              "minimax_pid_exact_rms_m": float(ep[i]), "minimax_fo_exact_rms_m": float(ef[i]),
              "mean_pid_exact_rms_m": float(exact["mean"]["pid"][i]), "mean_fo_exact_rms_m": float(exact["mean"]["fo"][i]),
              "walk_pid_median_m": float(np.median(heading["pid"][i])), "walk_fo_median_m": float(np.median(heading["fo"][i])),
              "walk_pid_rms_m": float(np.sqrt(np.mean(heading["pid"][i] ** 2))),
              "walk_fo_rms_m": float(np.sqrt(np.mean(heading["fo"][i] ** 2)))} for i in range(len(grid))]
    out = {
        "pre_registered": True, "grid_cells": len(grid), "maxfev_per_start": EXACT_MAXFEV, "margin": ROBUST_MARGIN,
        "walk_model_seeds": [ROBUST_FIRST_SEED, ROBUST_FIRST_SEED + ROBUST_SEEDS - 1],
        "tuned": tuned, "cells": cells,
        "minimax": {"pid_worst_cell": labels[wp], "fo_worst_cell": labels[wf], "pid_worst_exact_rms_m": float(ep[wp]),
                    "fo_worst_exact_rms_m": float(ef[wf]), "fo_over_pid_worst_exact": ratio,
                    "lqg_floor_worst_m": float(floor.max()),
                    "walk_pid_worst_cell_median_m": med_p, "walk_fo_worst_cell_median_m": med_f,
                    "wilcoxon_p_fo_smaller": p_less, "wilcoxon_p_fo_larger": p_greater,
                    "walk_saturated_step_fraction": saturated},
        "mean": {kind: {"mean_exact_rms_m": float(exact["mean"][kind].mean()), "worst_exact_rms_m": float(exact["mean"][kind].max())}
                 for kind in ("pid", "fo")},
        "verdict": verdict, "tuning_s": tuning_s, "walks_s": walks_s,
        "kernel_rms_vs_exact_rms_max_relative_difference": kernel_check,
    }
    mm = out["mean"]
    md = ["", "## Exact robustness (pre-registered)", "",
          "Both controllers tuned on the exact rms of the linearized walk in the 30 cells of the grid above (no seeds), by "
          f"the same multi-start bounded Nelder-Mead ({len(points)} starts, the fractional one also from the tuned PID; at "
          f"most {EXACT_MAXFEV} evaluations per start): **minimax** (the largest cell, primary) and the mean over the cells. "
          "The floor is the LQG that knows the cell's plant. Walk model: the minimax-tuned controllers replayed on "
          f"{ROBUST_SEEDS} held-out seeds ({ROBUST_FIRST_SEED}-{ROBUST_FIRST_SEED + ROBUST_SEEDS - 1}) per cell. Decision rule "
          f"(fixed before the results): the fractional controller is more robust iff its minimax worst case is at least "
          f"{100 * ROBUST_MARGIN:g} % below the PID's and, on the walk model, its median heading part in its worst cell is "
          "below the PID's in the PID's worst cell with a paired one-sided Wilcoxon p < 0.05 (the PID in the mirror case).",
          "",
          f"Minimax gains: PID {fmt(tuned['minimax']['pid']['params'])}; fractional {fmt(tuned['minimax']['fo']['params'])}. "
          f"Mean-tuned: PID {fmt(tuned['mean']['pid']['params'])}; fractional {fmt(tuned['mean']['fo']['params'])}.", "",
          "| cell | LQG floor | minimax PID / fractional, exact rms | walk model median, PID / fractional | "
          "mean-tuned PID / fractional, exact rms |",
          "|---|---|---|---|---|"]
    for c in cells:
        md.append(f"| {c['label']} | {100 * c['lqg_floor_rms_m']:.3f} cm | {100 * c['minimax_pid_exact_rms_m']:.3f} / "
                  f"{100 * c['minimax_fo_exact_rms_m']:.3f} cm | {100 * c['walk_pid_median_m']:.3f} / "
                  f"{100 * c['walk_fo_median_m']:.3f} cm | {100 * c['mean_pid_exact_rms_m']:.3f} / "
                  f"{100 * c['mean_fo_exact_rms_m']:.3f} cm |")
    m = out["minimax"]
    md += ["", f"Minimax worst case, exact: fractional {100 * m['fo_worst_exact_rms_m']:.3f} cm ({m['fo_worst_cell']}) against "
           f"PID {100 * m['pid_worst_exact_rms_m']:.3f} cm ({m['pid_worst_cell']}), ratio {ratio:.4f} (the LQG floor's worst "
           f"cell: {100 * m['lqg_floor_worst_m']:.3f} cm). On the walk model, in those cells: median {100 * med_f:.3f} against "
           f"{100 * med_p:.3f} cm, Wilcoxon p = {p_less:.2g} (fractional smaller) / {p_greater:.2g} (larger); saturated "
           f"steps PID {100 * saturated['pid']:.2f} %, fractional {100 * saturated['fo']:.2f} %. Mean-tuned: mean over the "
           f"cells PID {100 * mm['pid']['mean_exact_rms_m']:.3f} cm, fractional {100 * mm['fo']['mean_exact_rms_m']:.3f} cm "
           f"(worst {100 * mm['pid']['worst_exact_rms_m']:.3f} / {100 * mm['fo']['worst_exact_rms_m']:.3f} cm). "
           f"**Verdict: {verdict}.** Exact tuning {tuning_s:.0f} s, walks {walks_s:.0f} s, in {args.jobs} processes; the "
           f"one-solve closed loop agrees with the step-by-step one to {kernel_check:.1e} (relative)."]
    return out, md


def plot_exact_robustness(result: dict, path: Path) -> None:
    """The exact robustness study as a picture: every cell's rms for the minimax-tuned PID and
    fractional controller, over the LQG floor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = result["cells"]
    x = np.arange(len(cells))
    fig, ax = plt.subplots(figsize=(11, 4.2), dpi=110)
    for key, label, style in (("lqg_floor_rms_m", "LQG floor (knows the plant)", dict(color="0.6", ls="--")),
                              ("minimax_pid_exact_rms_m", "minimax-tuned PID", dict(color="tab:blue", marker="o")),
                              ("minimax_fo_exact_rms_m", "minimax-tuned PI^lambda D^mu", dict(color="tab:orange", marker="s"))):
        ax.plot(x, [100 * c[key] for c in cells], label=label, ms=4, **style)
    ax.set_xticks(x, [c["label"].replace(" deg/m", "").replace(", delay ", "\n") for c in cells], rotation=90, fontsize=6)
    ax.axvline(len(cells) / 2 - 0.5, color="0.8", lw=0.8)
    ax.set_ylabel("heading part of the lateral deviation, rms (cm)")
    ax.set_title("Exact rms on the linearized walk in every plant of the grid (turn gain, drift, extra delay)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def robustness_study(args: argparse.Namespace, tune_seeds: list[int], held_out: list[int], points: list[dict],
                     walk_desc: dict, tuning_config: dict, nominal: dict, nominal_walks: dict) -> tuple[dict, list[str]]:
    """The pre-registered plant-mismatch study (see the module docstring): its result and Markdown."""
    variants = {"A": {"name": "nominal-tuned", "pid": nominal["pid"], "fo": nominal["fo"], "fo_kind": "fo"}}
    robust_config = {**tuning_config,
                     "objective": "mean |heading part of the final lateral deviation| over the tuning seeds, "
                                  "each seed on its own plant drawn from the training distribution",
                     "training_distribution": {"turn_gain_uniform": TRAIN_TURN_GAIN, "drift_deg_per_m_uniform": TRAIN_DRIFT,
                                               "extra_delay_probability": TRAIN_DELAY_P,
                                               "rng": f"default_rng([{args.seed}, 3, tuning seed])"}}
    robust: dict | None = None
    if not args.no_robust_tuning:
        start = time.perf_counter()
        plants = training_plants(tune_seeds, args.seed)
        cache = None if args.retune else cached_tuning(args.out, "robust_tuning", robust_config, walk_desc, points)
        if cache is not None:
            pid_t, fo_t, seconds = cache["pid"], cache["fo"], float(cache["seconds"])
            print(f"robust tuning: reused from {args.out} (tuned in {seconds:.0f} s)", file=sys.stderr)
        else:
            tapes = [record(s, plant) for s, plant in zip(tune_seeds, plants)]
            pid_t = tune("pid", tapes, starts=args.starts, maxfev=args.maxfev, seed=args.seed, jobs=args.jobs)
            fo_t = tune("fo", tapes, starts=args.starts, maxfev=args.maxfev, seed=args.seed, jobs=args.jobs)
            seconds = time.perf_counter() - start
        robust = {**robust_config, "pid": pid_t, "fo": fo_t, "seconds": seconds, "cached": cache is not None,
                  "this_run_seconds": time.perf_counter() - start,
                  "training_plants_summary": {
                      "turn_gain_mean": float(np.mean([q.turn_gain for q in plants])),
                      "drift_mean_deg_per_m": float(np.mean([q.drift_deg_per_m for q in plants])),
                      "delayed_fraction": float(np.mean([q.delay for q in plants]))}}
        variants["B"] = {"name": "robust-tuned", "pid": pid_t, "fo": fo_t, "fo_kind": "fo"}
    # post hoc, added after the pre-registered results were seen, outside the decision rule: the PID
    # has conditional integration (anti-windup) and FractionalPID had none; variant A's gains with
    # the fractional controller given the PID's anti-windup scheme (FractionalPID(anti_windup=True))
    variants["A*"] = {"name": "nominal-tuned, fractional with the PID's anti-windup (post hoc)", "pid": nominal["pid"],
                      "fo": nominal["fo"], "fo_kind": "fo_aw", "post_hoc": True}

    grid = study_grid()
    labels = [q.label() for q in grid]
    start = time.perf_counter()
    tasks = [("none", None, Plant(1.0, d, 0)) for d in GRID_DRIFT]
    tasks += [(kind, variants[v]["pid" if kind == "pid" else "fo"]["params"], q) for v in variants for q in grid
              for kind in ("pid", variants[v]["fo_kind"]) if not (v == "A*" and kind == "pid")]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        outs = list(pool.map(evaluate, *zip(*tasks), [held_out] * len(tasks)))
    study_s = time.perf_counter() - start
    by_task = {(kind, None if params is None else tuple(params.items()), q): w for (kind, params, q), w in zip(tasks, outs)}
    none = {d: by_task[("none", None, Plant(1.0, d, 0))] for d in GRID_DRIFT}
    # the study's nominal cell of variant A is the nominal table's evaluation, walk for walk
    same = all(a.y == b.y for kind, name in (("pid", "best integer PID"), ("fo", "fractional PI^lambda D^mu"))
               for a, b in zip(by_task[(kind, tuple(nominal[kind]["params"].items()), NOMINAL)], nominal_walks[name]))
    same = same and all(a.y == b.y for a, b in zip(none[WALK.drift_deg_per_m], nominal_walks["no control"]))
    # the replay (what the robust tuning optimizes) against the walk model, on varied plants
    checks = [Plant(0.5, 1.5, 1), Plant(1.5, 4.5, 1), Plant(0.75, 4.5, 0), Plant(1.25, 1.5, 0)]
    replay_error = 0.0
    for kind in ("pid", "fo"):
        params = variants["A"][kind]["params"]
        make = pid(**params) if kind == "pid" else fo(**params)
        for q in checks:
            ws = by_task[(kind, tuple(params.items()), q)]
            replay_error = max(replay_error, max(abs(replay(make, record(s, q)).y - ws[i].y)
                                                 for i, s in enumerate(held_out[:10])))

    out: dict = {"grid": {"turn_gain": GRID_TURN_GAIN, "drift_deg_per_m": GRID_DRIFT, "extra_delay_steps": GRID_DELAY},
                 "seeds": [held_out[0], held_out[-1]], "alpha_per_summary": ALPHA_SUMMARY,
                 "primary_score": "heading part of |y|", "robust_tuning": robust,
                 "nominal_cell_reproduces_nominal_table": bool(same),
                 "replay_max_error_on_varied_plants_m": replay_error, "evaluation_s": study_s, "variants": {}}
    md = ["", "## Plant-mismatch robustness (pre-registered)", "",
          f"Grid: turn gain (realized / commanded turn) {', '.join(f'{g:g}' for g in GRID_TURN_GAIN)}; drift "
          f"{', '.join(f'{d:g}' for d in GRID_DRIFT)} deg/m; extra delay of the correction 0 or 1 step: "
          f"{len(grid)} cells, each on the same {len(held_out)} held-out seeds (real walk model, common random numbers). "
          "**A, nominal-tuned** (primary): the gains of the table above. **B, robust-tuned** (secondary): both re-tuned "
          "by the same multi-start Nelder-Mead and budget, each tuning seed on its own plant drawn from turn gain "
          f"U{TRAIN_TURN_GAIN}, drift U{TRAIN_DRIFT} deg/m, extra delay with probability {TRAIN_DELAY_P:g}. "
          "Per cell: medians of the total lateral deviation |y| and of its heading part, fractional / PID ratios, "
          "paired two-sided Wilcoxon p on the heading part. Decision rule, fixed before the results: a summary (worst "
          "case: each controller's largest cell median; grid mean: each seed's mean over the cells) favours a "
          f"controller when its median is lower with a one-sided paired Wilcoxon p < {ALPHA_SUMMARY:g} (0.05 split over "
          "the two summaries); *fractional better* if a summary favours it and none the PID. The target holds under "
          "plant mismatch iff variant A says *fractional better*."]
    for v, spec in variants.items():
        pid_p, fo_p, fk = spec["pid"]["params"], spec["fo"]["params"], spec["fo_kind"]
        cells = []
        for q, label in zip(grid, labels):
            fo_w = by_task[(fk, tuple(fo_p.items()), q)]
            pid_w = by_task[("pid", tuple(pid_p.items()), q)]
            cells.append({"turn_gain": q.turn_gain, "drift_deg_per_m": q.drift_deg_per_m, "extra_delay_steps": q.delay,
                          "label": label, **cell_stats(fo_w, pid_w, none[q.drift_deg_per_m])})
        cost = {key: {m: np.stack([np.abs([getattr(w, m) for w in by_task[(kind, tuple(params.items()), q)]])
                                   for q in grid]) for m in ("heading_part", "y")}
                for key, kind, params in (("fo", fk, fo_p), ("pid", "pid", pid_p))}
        rng = np.random.default_rng([args.seed, 4])
        heading = grid_summary(cost["fo"]["heading_part"], cost["pid"]["heading_part"], labels, rng=rng)
        lateral = grid_summary(cost["fo"]["y"], cost["pid"]["y"], labels, rng=rng)
        verdict, favours = decide(heading)
        lateral_verdict, lateral_favours = decide(lateral)
        p2 = np.array([c["wilcoxon_p_heading_part"] for c in cells])
        r = np.array([c["heading_part_median_ratio"] for c in cells])
        reductions = [c["fo_lateral_median_reduction_vs_no_control"] for c in cells]
        out["variants"][v] = {
            "name": spec["name"], "post_hoc": bool(spec.get("post_hoc", False)), "fractional_kind": fk,
            "pid_params": pid_p, "fo_params": fo_p, "cells": cells,
            "summary_heading_part": heading, "summary_lateral": lateral,
            "verdict": verdict, "favours": favours,
            "secondary_verdict_lateral": lateral_verdict, "secondary_favours_lateral": lateral_favours,
            "cells_fo_better_p05": int(np.sum((r < 1) & (p2 < 0.05))), "cells_pid_better_p05": int(np.sum((r > 1) & (p2 < 0.05))),
            "fo_min_lateral_reduction_vs_no_control": float(min(reductions)),
            "fo_reduction_at_least_50pct_in_every_cell": bool(min(reductions) >= 0.5),
        }
        rv = out["variants"][v]
        md += ["", f"### {v}: {spec['name']}", "",
               f"PID {fmt(pid_p)}; fractional {fmt(fo_p)}"
               + (", with conditional integration (`FractionalPID(anti_windup=True)`)" if fk == "fo_aw" else "") + "."
               + (" Training objective (mean heading part over the 200 seed-plant pairs): PID "
                  f"{100 * spec['pid']['score_m']:.3f} cm ({spec['pid']['evaluations']} evaluations), fractional "
                  f"{100 * spec['fo']['score_m']:.3f} cm ({spec['fo']['evaluations']} evaluations)." if v == "B" else "")
               + (" **Post hoc**: added after the pre-registered results were seen, because the PID has conditional "
                  "integration (anti-windup) and the fractional controller had none, and variant A saturates in the "
                  "delayed cells; it is outside the decision rule and does not change the verdict." if spec.get("post_hoc")
                  else ""), "",
               "| turn gain | drift, deg/m | delay | lateral median, fractional / PID | ratio | "
               "heading part median, fractional / PID | ratio | Wilcoxon p | fractional: reduction vs no control | "
               "saturated steps, fractional / PID |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        for c in cells:
            md.append(
                f"| {c['turn_gain']:g} | {c['drift_deg_per_m']:g} | +{c['extra_delay_steps']} | "
                f"{100 * c['fo_lateral_median_m']:.2f} / {100 * c['pid_lateral_median_m']:.2f} cm | "
                f"{c['lateral_median_ratio']:.3f} | "
                f"{100 * c['fo_heading_part_median_m']:.2f} / {100 * c['pid_heading_part_median_m']:.2f} cm | "
                f"{c['heading_part_median_ratio']:.3f} | {c['wilcoxon_p_heading_part']:.2g} | "
                f"{100 * c['fo_lateral_median_reduction_vs_no_control']:.1f} % | "
                f"{100 * c['fo_saturated_step_fraction']:.1f} / {100 * c['pid_saturated_step_fraction']:.1f} % |")
        for title, sm, fav, ver in (("heading part (primary)", heading, favours, verdict),
                                    ("total lateral deviation (secondary)", lateral, lateral_favours, lateral_verdict)):
            w, g = sm["worst_case"], sm["grid_mean"]
            md += ["", f"Summary, {title}: worst case fractional {100 * w['fo_median_m']:.2f} cm ({w['fo_cell']}) vs PID "
                   f"{100 * w['pid_median_m']:.2f} cm ({w['pid_cell']}), ratio {w['ratio']:.3f} (95 % CI "
                   f"{w['ratio_ci95'][0]:.3f}-{w['ratio_ci95'][1]:.3f}), p = {w['wilcoxon_p_fo_smaller']:.2g} (fractional "
                   f"smaller) / {w['wilcoxon_p_fo_larger']:.2g} (larger); grid mean, median over seeds, fractional "
                   f"{100 * g['fo_median_m']:.2f} cm vs PID {100 * g['pid_median_m']:.2f} cm, ratio {g['ratio']:.3f} (95 % CI "
                   f"{g['ratio_ci95'][0]:.3f}-{g['ratio_ci95'][1]:.3f}), p = {g['wilcoxon_p_fo_smaller']:.2g} / "
                   f"{g['wilcoxon_p_fo_larger']:.2g} (mean of the cell medians {100 * g['fo_mean_of_cell_medians_m']:.2f} vs "
                   f"{100 * g['pid_mean_of_cell_medians_m']:.2f} cm). Worst case favours: {fav['worst_case']}; grid mean "
                   f"favours: {fav['grid_mean']}: **{ver}**."]
        md += ["", f"Cells with a two-sided p < 0.05 on the heading part: {rv['cells_fo_better_p05']} for the fractional "
               f"controller, {rv['cells_pid_better_p05']} for the PID (of {len(cells)}). Fractional controller against no "
               f"control: smallest reduction of the median lateral deviation over the grid "
               f"{100 * rv['fo_min_lateral_reduction_vs_no_control']:.1f} % (target >= 50 %)."]
    a = out["variants"]["A"]["verdict"]
    out["target_fo_beats_best_pid_under_plant_mismatch"] = a == "fractional better"
    md += ["", f"**Target (fractional better than the best PID) under plant mismatch, variant A: "
           f"{'holds' if a == 'fractional better' else 'does not hold'}** ({a})"
           + (f"; variant B: {out['variants']['B']['verdict']}" if "B" in out["variants"] else "")
           + f"; post hoc A*: {out['variants']['A*']['verdict']}."
           + f" Study evaluation {study_s:.0f} s in {args.jobs} processes"
           + (f"; robust tuning {robust['seconds']:.0f} s" + (" (cached from an earlier run)" if robust["cached"] else "")
              if robust else "")
           + f". Replay against the walk model on varied plants: {replay_error:.1e} m; the study's nominal cell "
           f"{'reproduces' if same else 'does NOT reproduce'} the table above walk for walk."]
    return out, md


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tune-seeds", type=int, default=200)
    parser.add_argument("--eval-seeds", type=int, default=500)
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--maxfev", type=int, default=600, help="objective evaluations per start at most")
    parser.add_argument("--seed", type=int, default=0, help="seed of the tuning starts and the bootstrap")
    parser.add_argument("--jobs", type=int, default=2, help="processes for the tuning starts and the study")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--bound-seeds", type=int, default=4000,
                        help="held-out seeds of the walk-model check of the LQG bound")
    parser.add_argument("--retune", action="store_true",
                        help="tune again even when the result file holds the same tuning (cached)")
    parser.add_argument("--no-robust-tuning", action="store_true",
                        help="leave out the robustness study's variant B (tuning on a distribution of plants)")
    args = parser.parse_args(argv)
    tune_seeds = list(range(args.tune_seeds))
    held_out = list(range(10_000, 10_000 + args.eval_seeds))
    run_start = time.perf_counter()
    walk_desc = {"distance_m": DISTANCE, "step_period_s": WALK.step_period, "step_x_m": WALK.max_step_x,
                 "drift_deg_per_m": WALK.drift_deg_per_m, "step_noise_xy_m": list(WALK.step_noise[:2]),
                 "step_heading_noise_deg": math.degrees(WALK.step_noise[2]),
                 "heading_sensor_sigma_deg": math.degrees(HEADING_SIGMA),
                 "turn_limit_deg_per_step": math.degrees(WALK.max_step_theta)}
    tuning_config = {"method": "scipy.optimize.minimize Nelder-Mead with bounds, multi-start",
                     "objective": "mean |heading part of the final lateral deviation| over the tuning seeds",
                     "seeds": [tune_seeds[0], tune_seeds[-1]], "starts": args.starts, "maxfev_per_start": args.maxfev,
                     "tolerances": {"xatol": 1e-3, "fatol_m": 1e-6},
                     "pid_bounds": PID_BOUNDS, "fo_bounds": FO_BOUNDS, "start_box": START_BOX}
    points = start_points(args.starts, args.seed)

    start = time.perf_counter()
    tapes = [record(s) for s in tune_seeds]
    cache = None if args.retune else cached_tuning(args.out, "tuning", tuning_config, walk_desc, points)
    if cache is not None:
        pid_tuning, fo_tuning, tuning_s = cache["pid"], cache["fo"], float(cache["seconds"])
        print(f"nominal tuning: reused from {args.out} (tuned in {tuning_s:.0f} s)", file=sys.stderr)
    else:
        pid_tuning = tune("pid", tapes, starts=args.starts, maxfev=args.maxfev, seed=args.seed,
                          jobs=args.jobs)
        fo_tuning = tune("fo", tapes, starts=args.starts, maxfev=args.maxfev, seed=args.seed,
                          jobs=args.jobs)
        tuning_s = time.perf_counter() - start
    tuning_this_run_s = time.perf_counter() - start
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
    robustness, robustness_md = robustness_study(args, tune_seeds, held_out, points, walk_desc, tuning_config,
                                                 {"pid": pid_tuning, "fo": fo_tuning}, walks)
    bound_seeds = list(range(20_000, 20_000 + args.bound_seeds))
    bound, bound_md = optimality_bound(args, bound_seeds, points, {"pid": pid_tuning, "fo": fo_tuning})
    exact_robust, exact_robust_md = exact_robustness(args, points)
    result = {
        "benchmark": "fractional_control",
        "walk": walk_desc,
        "tuning": {**tuning_config,
                   "pid": pid_tuning, "fo": fo_tuning, "fo_at_pid_params_lambda_mu_1_score_m": fo_at_pid,
                   "seconds": tuning_s, "cached": cache is not None, "this_run_seconds": tuning_this_run_s},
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
                                         "and a one-sided paired Wilcoxon p < 0.05",
                    "fo_beats_best_pid_robust_design_exact": "minimax-tuned worst-case exact rms over the 30 plants "
                                                             "at least 5 % below the minimax-tuned PID's, and lower "
                                                             "on the walk model (one-sided Wilcoxon p < 0.05)"},
        "targets_met": {"fo_reduction_vs_no_control": fo_row["lateral_median_reduction_vs_no_control"] >= 0.5,
                        "fo_beats_best_pid": bool(fo_beats),
                        "fo_beats_best_pid_under_plant_mismatch": robustness["target_fo_beats_best_pid_under_plant_mismatch"],
                        "fo_beats_best_pid_robust_design_exact": exact_robust["verdict"] == "the fractional controller is more robust"},
        "robust_tuning": robustness.pop("robust_tuning"),
        "robustness": robustness,
        "optimality_bound": bound,
        "exact_robustness": exact_robust,
        "total_s": time.perf_counter() - run_start,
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
        f"one thread per process, tuning in {args.jobs} processes; tuning {tuning_s:.0f} s"
        + (" (cached: reused from an earlier run's result file with the same tuning configuration and start points)"
           if cache is not None else "")
        + f", evaluation {eval_s:.0f} s.",
        *robustness_md,
        *bound_md,
        *exact_robust_md,
        "",
        f"Whole script in this run: {result['total_s']:.0f} s.",
    ]
    plot_exact_robustness(exact_robust, args.out.with_suffix(".png"))
    md = "\n".join(lines) + "\n"
    write_text_atomic(args.out.with_suffix(".md"), md)
    print(md)
    print(f"wrote {args.out} and {args.out.with_suffix('.md')} (replay vs walk model: {replay_error:.1e} m)",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
