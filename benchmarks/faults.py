"""The landmark mission under each injected fault: the fault x outcome table over seeds.

Each row is the shipped scene ``nao-three-landmarks`` plus one ``faults`` section (see the
README's "Scenario files"); each seed is one run of ``seeknav demo``'s mission. An outcome is
``succeeded`` (all three landmarks reached), ``gave up`` (the full turn with nothing seen),
``sensor failed`` (a camera or laser gave nothing usable for 5 s) or ``timed out`` (400 s
simulated). The mission has no explicit recovery for a kidnapped robot (its EKF trusts
odometry): that row measures how far its re-observations of each landmark carry it anyway. A
moved landmark is recovered: a recognized landmark located well outside the EKF's gate is
mapped again where it is, and a landmark lost on the way is looked for again from half-way back
and from where it was last seen. The glass pane (``world.walls`` with ``glass: true``) is
invisible to the laser and opaque to the camera: across the way from F1 to F2 it hides F2.

Writes ``benchmarks/results/faults.json`` and ``faults.md`` and prints the Markdown table.

Usage::

    .venv/bin/python benchmarks/faults.py [--seeds 10] [--jobs 2] [--faults black-frames ...]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

import yaml  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from missions import FAULTY, scene_with_faults  # noqa: E402
from seeknav.cli.demo import run_landmark_mission  # noqa: E402
from seeknav.io.atomic import atomic_path  # noqa: E402
from seeknav.mission.landmark import LINES  # noqa: E402

RESULTS = RESULTS_DIR / "faults.json"

FAULTS: dict[str, tuple[str, dict]] = {
    "none": ("no fault", {}),
    "dropped-scans": ("10 % of laser scans lost", {"laser": {"drop_prob": 0.1}}),
    "blind-sector": ("laser blind from -60 to -30 deg (reads 0)", {"laser": {"blind_sector_deg": [-60, -30]}}),
    "spurious": ("2 % of beams short spurious echoes", {"laser": {"spurious_prob": 0.02}}),
    "black-frames": ("10 % of frames black", {"camera": {"black_prob": 0.1}}),
    "overexposed": ("10 % of frames overexposed", {"camera": {"overexposed_prob": 0.1}}),
    "target": ("issue 11 target: 10 % scans lost + 10 % frames black", FAULTY),
    "motion-blur": ("motion blur, 30 px at 1 rad/s", {"camera": {"motion_blur_px": 30}}),
    "wheel-slip": ("feet slip in 5 % of 20 ms steps", {"motion": {"wheel_slip_prob": 0.05}}),
    "kidnap": ("carried to (1.5, 1.2), facing 0 deg, at 20 s",
               {"motion": {"kidnap_at_s": 20, "kidnap_to": {"x": 1.5, "y": 1.2, "theta_deg": 0}}}),
    "moved-landmark": ("F2 moved 1.2 m at 25 s", {"world": {"move_landmark": {"name": "F2", "at_s": 25,
                                                                              "to": [4.6, 2.3]}}}),
    "glass-wall": ("a 1 m glass pane across the way from F1 to F2", {}),
}
"""Name -> (what it is, the ``faults`` section)."""

GLASS = {"glass-wall": [{"start": [3.24, 1.43], "end": [3.77, 2.28], "height": 1.0, "glass": True}]}
"""Name -> glass walls added to the scene: the laser's beams pass through them, the camera and
the robot's body do not (a wall of ``world.walls`` with ``glass: true``)."""


def scene(folder: Path, name: str) -> Path:
    """The scene of fault ``name``: the shipped scene, its ``faults`` section and its glass."""
    path = scene_with_faults(folder, name, FAULTS[name][1])
    if name in GLASS:
        data = yaml.safe_load(path.read_text())
        data["world"]["walls"] = [*data["world"]["walls"], *GLASS[name]]
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def outcome(report: dict) -> str:
    """One word or two for how a run ended."""
    if report["success"]:
        return "succeeded"
    last = report["spoken"][-1]["text"] if report["spoken"] else ""
    # the mission itself ends only by succeeding, giving up or a sensor failure: else the clock ran out
    return {LINES["none_found"]: "gave up", LINES["sensor_failed"]: "sensor failed"}.get(last, "timed out")


def run_one(name: str, seed: int, folder: str) -> dict:
    """One seed of one fault: the run's outcome and numbers."""
    path = scene(Path(folder), f"{name}")
    report = run_landmark_mission(path, Path(folder) / f"{name}-{seed}", seed=seed, show_progress=False)
    if report["status"] == "interrupted":  # Ctrl-C stopped the mission: stop the benchmark too
        raise KeyboardInterrupt
    got = outcome(report)
    print(f"{name} seed {seed}: {got} ({report['wall_time_s']:.1f} s)", file=sys.stderr)
    return {"seed": seed, "outcome": got, "visited": report["visited"], "bumps": report["bumps"],
            "simulated_s": report["simulated_s"], "wall_time_s": report["wall_time_s"]}


def table(rows: list[dict], seeds: int, info: dict) -> list[str]:
    """The Markdown table of ``rows``: outcomes, median simulated time, and collisions (the
    simulator's blocked physics steps, summed over the seeds, and in how many runs)."""
    kinds = ["succeeded", "gave up", "sensor failed", "timed out"]
    kinds = [k for k in kinds if any(k in r["outcomes"] for r in rows)]
    lines = [f"Landmark mission in nao-three-landmarks under injected faults, {seeds} seeds each "
             f"(`python benchmarks/faults.py --seeds {seeds}`)", "",
             "| fault | " + " | ".join(kinds) + " | median simulated time | collision steps (runs) |",
             "|---|" + "---:|" * len(kinds) + "---:|---:|"]
    for r in rows:
        bumps = [run["bumps"] for run in r["runs"]]
        lines.append(f"| {r['what']} | " + " | ".join(str(r["outcomes"].get(k, 0)) for k in kinds)
                     + f" | {r['simulated_s_median']:.0f} s | {sum(bumps)} ({sum(b > 0 for b in bumps)}) |")
    lines += ["", "Machine: " + ", ".join(f"{k}: {v}" for k, v in info.items()) + "."]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=1, help="runs at once, each in its own process (default 1)")
    parser.add_argument("--faults", nargs="+", choices=tuple(FAULTS), default=list(FAULTS))
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = [(name, seed) for name in args.faults for seed in range(args.seeds)]
        if args.jobs > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            folders = {name: Path(tmp) / name for name in args.faults}
            for f in folders.values():
                f.mkdir()
            with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
                done = list(pool.map(run_one, *zip(*[(n, s, str(folders[n])) for n, s in work])))
        else:
            done = [run_one(n, s, tmp) for n, s in work]
        by_fault: dict[str, list[dict]] = {}
        for (name, _), r in zip(work, done):
            by_fault.setdefault(name, []).append(r)
        for name in args.faults:
            what, faults = FAULTS[name]
            runs = by_fault[name]
            outcomes = Counter(r["outcome"] for r in runs)
            sims = [r["simulated_s"] for r in runs]
            walls = [r["wall_time_s"] for r in runs]
            rows.append({"fault": name, "what": what, "faults": faults, "seeds": args.seeds,
                         "outcomes": dict(outcomes), "succeeded": outcomes["succeeded"], "runs": runs,
                         "simulated_s_median": statistics.median(sims), "wall_s_median": statistics.median(walls)})
    info = machine()
    write_result(args.out, {"benchmark": "faults", "scene": "nao-three-landmarks", "rows": rows, "glass": GLASS,
                            "machine": info})
    lines = table(rows, args.seeds, info)
    with atomic_path(args.out.with_suffix(".md")) as tmp_md:
        Path(tmp_md).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
