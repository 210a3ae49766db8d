"""Success rate of the find-object mission over seeds in ``lab-five-goals``.

Each seed is one run of ``seeknav find-object`` (the mission trained on the scenario's target
poster, SURF with its bilateral + contrast prefilter): explore, recognize, confirm, locate, drive
to the stand-off pose. A run **succeeds** when the mission reports success *and* the robot
stops within 0.5 m of the object, measured by the simulator's ground truth as the distance
from the robot's centre to the object's centre (the centre of the poster; ``final_distance_m``).
The clearance between the robot's body and the object's board (``final_clearance_m``: distance
from the robot's centre to the board segment minus the robot's radius) is reported beside it.

Writes ``benchmarks/results/find_object.json`` and ``benchmarks/results/find_object.md``.

Usage::

    .venv/bin/python benchmarks/find_object.py [--seeds 10] [--jobs 2]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402

SCENARIO = "lab-five-goals"
WITHIN = 0.5  # metres, robot centre to object centre


def one_run(seed: int) -> dict:
    from seeknav.cli.find_object import run_find_object

    with tempfile.TemporaryDirectory() as tmp:
        r = run_find_object(SCENARIO, Path(tmp), seed=seed, record=False, show_progress=False)
    keep = ("seed", "success", "reason", "final_distance_m", "final_clearance_m", "error_m", "laser_error_m",
            "triangulated_error_m", "laser_vs_triangulation_m", "detected_at_s", "simulated_s", "wall_time_s",
            "path_length_m", "bumps")
    out = {k: r[k] for k in keep}
    out["within_0_5_m"] = bool(r["success"] and r["final_distance_m"] <= WITHIN)
    cov = r["coverage_at_detection"]
    out["coverage_at_detection"] = None if cov is None else cov.get("of_reachable_free")
    return out


def markdown(runs: list[dict], summary: dict) -> str:
    f = lambda v, d=2: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
    lines = [f"Find-object mission in {SCENARIO}: {summary['succeeded']}/{summary['runs']} seeds succeed and stop "
             f"within {WITHIN} m (robot centre to object centre)", "",
             "| seed | success | final distance (m) | clearance (m) | laser error (m) | DLT error (m) | "
             "found at (s) | simulated (s) | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['seed']} | {'yes' if r['within_0_5_m'] else 'no (' + str(r['reason']) + ')'} | "
                     f"{f(r['final_distance_m'])} | {f(r['final_clearance_m'])} | {f(r['laser_error_m'], 3)} | "
                     f"{f(r['triangulated_error_m'], 3)} | {f(r['detected_at_s'], 1)} | {f(r['simulated_s'], 1)} | "
                     f"{f(r['wall_time_s'], 1)} |")
    lines += ["", f"Median simulated time {summary['median_simulated_s']:.1f} s, median wall time "
              f"{summary['median_wall_s']:.1f} s per run ({summary['machine']})."]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10, help="seeds 1..N (default 10)")
    ap.add_argument("--jobs", type=int, default=2, help="runs in parallel, one core each (default 2)")
    args = ap.parse_args()
    seeds = list(range(1, args.seeds + 1))
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        runs = list(pool.map(one_run, seeds))
    ok = [r for r in runs if r["within_0_5_m"]]
    m = machine()
    summary = {
        "runs": len(runs),
        "succeeded": len(ok),
        "success_rate": round(len(ok) / len(runs), 3),
        "criterion": f"mission success and true distance robot centre -> object centre <= {WITHIN} m",
        "median_final_distance_m": round(statistics.median(r["final_distance_m"] for r in runs), 3),
        "median_simulated_s": round(statistics.median(r["simulated_s"] for r in runs), 2),
        "median_wall_s": round(statistics.median(r["wall_time_s"] for r in runs), 2),
        "jobs": args.jobs,
        "machine": m if isinstance(m, str) else ", ".join(f"{k}: {v}" for k, v in m.items()),
    }
    write_result(RESULTS_DIR / "find_object.json", {"benchmark": "find_object", "scenario": SCENARIO,
                                                      "summary": summary, "runs": runs, "machine": m})
    table = markdown(runs, summary)
    write_text_atomic(RESULTS_DIR / "find_object.md", table)
    print(table, end="")


if __name__ == "__main__":
    main()
