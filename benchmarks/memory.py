"""Resource bounds (issue 11, item 4): memory of SLAM on the longest shared log and of a
30-minute simulated mission.

- **SLAM**: ``seeknav slam``'s pose-graph SLAM (:class:`seeknav.slam.graph_slam.GraphSlam`,
  loop closure on) over the longest shared log, ``laser/radish_corrected/intel-corrected.log.gz``
  (910 scans over 2651 s; see ``$SEEKNAV_DATA/PROVENANCE.md``), then its final trajectory and
  grid. A pose graph keeps every keyframe's scan, so its memory must grow with the keyframes,
  linearly, and no faster: the table gives the growth per 100 scans in the first and the second
  half of the log.
- **Mission**: the wheeled robot of ``seeknav nav-trial`` in ``lab-five-goals`` for 30 minutes
  of simulated time in one run: frontier exploration (at most 10 minutes) mapping with the PLICP
  laser odometry, then a patrol of the five goals in turn with the planner, the path follower
  and the failsafes until the clock reads 30 minutes. Nothing in it should grow with time
  except the simulator's own ground-truth log (one pose per 20 ms step, kept for evaluation):
  the table gives the growth per simulated hour over the second half.

Memory is the process's resident set size (RSS, ``/proc/self/statm``), sampled every 10 scans
(SLAM) or every 10 simulated seconds (mission) in the loop itself, and the kernel's peak
(``ru_maxrss``). Each part runs in a fresh process of its own; its baseline is the RSS just
before its loop starts (libraries loaded, the log read).

Writes ``benchmarks/results/memory.json`` and ``memory.md`` and prints the Markdown table.

Usage::

    .venv/bin/python benchmarks/memory.py [--minutes 30] [--log PATH] [--parts slam mission]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.data import data_root  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402

RESULTS = RESULTS_DIR / "memory.json"
LONGEST_LOG = Path("laser") / "radish_corrected" / "intel-corrected.log.gz"
_PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """The resident set size of this process now, MB (``/proc/self/statm``; the peak elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            return int(f.read().split()[1]) * _PAGE / 2**20
    except OSError:  # pragma: no cover - not Linux
        return peak_mb()


def peak_mb() -> float:
    """The kernel's peak RSS of this process, MB."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 1024.0


def growth(samples: list[tuple[float, float]]) -> dict:
    """Summary of ``(x, rss_mb)`` samples: peak, the first- and second-half peaks and the
    least-squares slope of RSS over x in each half."""
    x = np.array([s[0] for s in samples], dtype=float)
    y = np.array([s[1] for s in samples], dtype=float)
    mid = x[0] + 0.5 * (x[-1] - x[0])
    first, second = x <= mid, x >= mid

    def slope(mask: np.ndarray) -> float:
        return float(np.polyfit(x[mask], y[mask], 1)[0]) if mask.sum() >= 3 else float("nan")

    return {"start_mb": round(float(y[0]), 1), "end_mb": round(float(y[-1]), 1), "peak_mb": round(float(y.max()), 1),
            "first_half_peak_mb": round(float(y[first].max()), 1),
            "second_half_peak_mb": round(float(y[second].max()), 1),
            "first_half_slope_mb_per_x": slope(first), "second_half_slope_mb_per_x": slope(second)}


def slam_memory(log_path: Path) -> dict:
    from seeknav.io.laserlog import read_laser_records
    from seeknav.slam.graph_slam import GraphSlam, GraphSlamOptions

    _, records = read_laser_records(log_path)

    def make() -> GraphSlam:
        return GraphSlam(records[0].base_T_laser, options=GraphSlamOptions(loop_closure=True),
                         rng=np.random.default_rng(0))

    warm = make()  # compile the numba kernels before the baseline
    for rec in records[:30]:
        warm.update(rec.scan, rec.odometry.odom_T_base if rec.odometry is not None else None)
    warm.grid()
    del warm
    slam = make()
    gc.collect()
    base = rss_mb()
    samples = [(0.0, base)]
    started = time.perf_counter()
    for n, rec in enumerate(records, start=1):
        slam.update(rec.scan, rec.odometry.odom_T_base if rec.odometry is not None else None)
        if n % 10 == 0 or n == len(records):
            samples.append((float(n), rss_mb()))
    trajectory = slam.trajectory()
    grid = slam.grid()
    after = rss_mb()
    wall = time.perf_counter() - started
    g = growth(samples)
    per100 = {k.replace("_mb_per_x", "_mb_per_100_scans"): round(100 * v, 3)
              for k, v in g.items() if k.endswith("_per_x")}
    return {
        "log": str(LONGEST_LOG), "scans": len(records), "keyframes": slam.keyframe_count,
        "poses": len(trajectory), "grid_cells": int(np.prod(grid.shape)), "wall_s": round(wall, 1),
        "baseline_mb": round(base, 1), "after_map_mb": round(after, 1),
        **{k: v for k, v in g.items() if not k.endswith("_per_x")}, **per100,
        "growth_mb": round(max(s[1] for s in samples) - base, 1),
        "growth_kb_per_keyframe": round(1024 * (samples[-1][1] - base) / max(slam.keyframe_count, 1), 1),
        "samples": [[int(x), round(y, 1)] for x, y in samples],
    }


def mission_memory(minutes: float, *, seed: int = 1, explore_s: float = 600.0) -> dict:
    from seeknav.cli.nav_trial import _drive, _make_localizer
    from seeknav.localization import watch_slip
    from seeknav.planning import Costmap, CostmapParams, FrontierExplorer, Navigator, NavigatorParams
    from seeknav.sim.scenario import load_scenario
    from seeknav.sim.simulator import Simulation

    scenario = load_scenario("lab-five-goals")
    total = 60.0 * minutes
    radius = scenario.robot.radius
    cm_params = CostmapParams(robot_radius=radius + 0.06, inflation_radius=radius + 0.5)

    def start() -> tuple:
        sim = Simulation(scenario, seed=seed)
        loc = _make_localizer("laser-odometry", scenario)
        explorer = FrontierExplorer(costmap=cm_params, planner="astar")
        watch_slip(explorer.navigator, loc)
        return sim, loc, explorer

    sim, loc, explorer = start()  # a short throwaway run compiles the numba kernels before the baseline
    _drive(sim, explorer, explorer.navigator, loc, until=5.0)
    sim, loc, explorer = start()
    gc.collect()
    base = rss_mb()
    samples = [(0.0, base)]
    next_sample = [10.0]

    def sample(_tick: object = None) -> None:
        if sim.time >= next_sample[0]:
            samples.append((sim.time, rss_mb()))
            next_sample[0] += 10.0

    started = time.perf_counter()
    explored = _drive(sim, explorer, explorer.navigator, loc, until=min(explore_s, total), on_tick=sample)
    explore_end = sim.time
    nav = Navigator(Costmap(explorer.map, params=replace(cm_params, unknown="lethal")), planner="astar",
                    params=NavigatorParams(goal_tolerance=0.15))
    watch_slip(nav, loc)
    goals = {"reached": 0, "off_track": 0}
    k = 0
    while sim.time < total - 1e-9:
        nav.set_goal(scenario.goals[k % len(scenario.goals)], now=sim.time)
        status = _drive(sim, nav, nav, loc, until=min(sim.time + 150.0, total), on_tick=sample)
        if status == "timeout":
            nav.cancel()
        goals["reached" if status == "succeeded" else "off_track"] += 1
        k += 1
    sample()
    wall = time.perf_counter() - started
    g = growth(samples)
    per_hour = {k_.replace("_mb_per_x", "_mb_per_hour"): round(3600 * v, 2)
                for k_, v in g.items() if k_.endswith("_per_x")}
    return {
        "scenario": "lab-five-goals", "localization": "laser-odometry", "seed": seed,
        "simulated_s": round(sim.time, 1), "wall_s": round(wall, 1),
        "exploration": {"finished": explored == "done", "time_s": round(explore_end, 1)},
        "patrol_goals": goals, "truth_samples": len(sim.truth.trajectory()),
        "laser_scans": loc.scans, "baseline_mb": round(base, 1),
        **{k_: v for k_, v in g.items() if not k_.endswith("_per_x")}, **per_hour,
        "growth_mb": round(max(s[1] for s in samples) - base, 1),
        "samples": [[round(x, 1), round(y, 1)] for x, y in samples],
    }


def markdown(result: dict) -> str:
    lines = ["Peak memory (RSS) and its growth (`python benchmarks/memory.py`)", ""]
    s = result.get("slam")
    if s:
        lines += [
            f"**SLAM** (`seeknav slam`, pose graph with loop closure) on the longest shared log, `{s['log']}` "
            f"({s['scans']} scans, {s['keyframes']} keyframes, {s['wall_s']:.0f} s):", "",
            "| baseline | peak (loop) | after trajectory + map | growth | 1st half: per 100 scans | "
            "2nd half: per 100 scans | per keyframe |",
            "|---:|---:|---:|---:|---:|---:|---:|",
            f"| {s['baseline_mb']:.0f} MB | {s['peak_mb']:.0f} MB | {s['after_map_mb']:.0f} MB | "
            f"{s['growth_mb']:.1f} MB | {s['first_half_slope_mb_per_100_scans']:.2f} MB | "
            f"{s['second_half_slope_mb_per_100_scans']:.2f} MB | {s['growth_kb_per_keyframe']:.0f} kB |", ""]
    m = result.get("mission")
    if m:
        lines += [
            f"**{m['simulated_s'] / 60:.0f}-minute mission**: the wheeled robot in `{m['scenario']}`, {m['localization']} localization, "
            f"exploring for {m['exploration']['time_s']:.0f} s then patrolling the goals "
            f"({m['patrol_goals']['reached']} reached, {m['patrol_goals']['off_track']} off track) until "
            f"{m['simulated_s'] / 60:.0f} min simulated ({m['laser_scans']} scans, {m['wall_s']:.0f} s wall):", "",
            "| baseline | peak | 1st-half peak | 2nd-half peak | growth | 1st half: per hour | 2nd half: per hour |",
            "|---:|---:|---:|---:|---:|---:|---:|",
            f"| {m['baseline_mb']:.0f} MB | {m['peak_mb']:.0f} MB | {m['first_half_peak_mb']:.0f} MB | "
            f"{m['second_half_peak_mb']:.0f} MB | {m['growth_mb']:.1f} MB | {m['first_half_slope_mb_per_hour']:.1f} MB | "
            f"{m['second_half_slope_mb_per_hour']:.1f} MB |", ""]
    peaks = ", ".join(f"{k} {result[k]['process_peak_mb']:.0f} MB" for k in ("slam", "mission") if k in result)
    lines += [f"Process peak RSS (ru_maxrss, each part in its own process): {peaks}.", "",
              "Machine: " + ", ".join(f"{k}: {v}" for k, v in result["machine"].items()) + "."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="simulated minutes of the mission (default 30)")
    parser.add_argument("--log", type=Path, default=None, help="the SLAM log (default: the longest shared log)")
    parser.add_argument("--parts", nargs="+", choices=("slam", "mission"), default=["slam", "mission"])
    parser.add_argument("--child", choices=("slam", "mission"), help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.child:  # one part in this fresh process: its result as JSON on stdout
        if args.child == "slam":
            part = slam_memory(args.log)
        else:
            part = mission_memory(args.minutes)
        part["process_peak_mb"] = round(peak_mb(), 1)
        json.dump(part, sys.stdout)
        return 0
    log = args.log
    if "slam" in args.parts and log is None:
        root = data_root()
        if root is None:
            print("the shared data folder is missing (set SEEKNAV_DATA)", file=sys.stderr)
            return 2
        log = root / LONGEST_LOG
    result: dict = {"benchmark": "memory"}
    for name in args.parts:
        print(f"memory: {name} ...", file=sys.stderr)
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", name, "--minutes", str(args.minutes)]
        if name == "slam":
            cmd += ["--log", str(log)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        result[name] = json.loads(done.stdout)
    result["machine"] = machine()
    write_result(args.out, result)
    table = markdown(result)
    write_text_atomic(args.out.with_suffix(".md"), table)
    print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
