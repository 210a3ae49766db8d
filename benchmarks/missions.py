"""Both missions in the shipped scenes and in held-out-style scenes they were never tuned on.

Landmark mission (``seeknav demo``): the shipped ``nao-three-landmarks``, its variants
``moved`` (other places, swapped textures), ``faulty`` (10 % of the scans lost, one frame in
ten black) and ``blind`` (every landmark turned to the wall), and the scenes of
``benchmarks/scenes/``: ``l-room`` (an L-shaped room, new textures, boards at 10-30 degrees),
``occluder`` (a pillar before F2), ``l-room-faults`` (twice the noise, lost scans, spurious
echoes, black frames), ``far`` (landmarks first seen 3.6-4.0 m away), ``l-room-blind`` (no
forward landmark visible: the right answer is to give up after the full turn, as in
``blind``), ``corridor`` (a 12 m corridor with four doors), ``round-room`` (a 16-sided hall)
and ``clutter-sizes`` (posters of 0.4, 0.45 and 0.9 m among eleven pieces of furniture, one
below the laser's beam), ``decoy`` (a look-alike notice on F1's template 1.3 m from it, seen
first; F2 at 50 degrees to the line of sight, a 0.4 m B) and ``gallery`` (a 10 x 2.6 m gallery
with four doorways, pillars and a bench below the beam leaving 0.7 m gaps, boards at 50-55
degrees, a 0.4 m F2; slipping feet, a blind laser sector, motion blur, overexposed frames). Per
run, by the simulator's ground truth:

- *reports success*: the mission says it succeeded;
- *all within 0.15 m*: every landmark's estimate within 0.15 m of the poster's centre;
- *true arrivals*: the robot truly stood at the safe distance (0.30 m, within 0.1 m) from the
  landmark at each of the three arrivals;
- *good*: success with both (for the blind scenes: the give-up line after a full turn);
- *false success*: reports success without being at every landmark (a false success is worse
  than a failure).

Find-object (``seeknav find-object``, graph SLAM): ``lab-five-goals`` and the held-out
``office``, ``glass-hall`` (a glass pane in line with a partition and a free-standing glass
screen) and ``annex`` (the target in an annex behind a 0.8 m door, first seen through it 4-5 m
away; three glass panes; slipping wheels); *good* is success with the robot truly within 0.5 m of the object, *false success* a
reported success without it.

Contacts (both missions): *contacts with what the laser sees* (must be 0) and *most contacts
with one unseen segment* (a glass pane, a box below the beam; at most 1 is the aim), from
:meth:`seeknav.sim.simulator.GroundTruth.contact_summary`; *contact steps* are the physics
steps the body was blocked (a robot braking against glass for 0.3 s is one contact of 15).

Writes ``benchmarks/results/missions.json`` (``--merge``: adds these runs to the file's, by
scene and seed) and prints the Markdown table. Runs go ``--jobs`` at a time, each in one thread.

Usage::

    .venv/bin/python benchmarks/missions.py [--seeds 5] [--first-seed 0] [--scenes l-room corridor ...]
        [--jobs 2] [--merge] [--localization slam]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import yaml  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.mission.landmark import LINES  # noqa: E402
from seeknav.sim.scenario import scenario_path  # noqa: E402

RESULTS = RESULTS_DIR / "missions.json"
SCENES = Path(__file__).resolve().parent / "scenes"
FAULTY = {"laser": {"drop_prob": 0.1}, "camera": {"black_prob": 0.1}}
"""The faults of the ``faulty`` variant."""
LANDMARK_SCENES = ("nao-three-landmarks", "moved", "faulty", "blind", "l-room", "occluder", "l-room-faults", "far",
                   "l-room-blind", "corridor", "round-room", "clutter-sizes", "decoy", "gallery")
FIND_OBJECT_SCENES = ("lab-five-goals", "office", "glass-hall", "annex")
BLIND = ("blind", "l-room-blind")
SAFE, ARRIVAL_TOLERANCE, LANDMARK_TOLERANCE, OBJECT_TOLERANCE = 0.30, 0.10, 0.15, 0.5


def variants(folder: Path) -> dict[str, Path]:
    """Every scene by name: the shipped ones, the two variants written into ``folder``, and
    the held-out scenes of ``benchmarks/scenes``."""
    base = yaml.safe_load(scenario_path("nao-three-landmarks").read_text())
    moved = yaml.safe_load(yaml.safe_dump(base))
    moved["name"] = "moved"
    moved["landmarks"] = [
        {"name": "F1", "role": "forward", "texture": "boat.png", "center": [2.2, 2.9], "facing_deg": 200,
         "width": 0.6, "bottom": 0.25},
        {"name": "F2", "role": "forward", "texture": "box.png", "center": [4.9, 1.2], "facing_deg": 150,
         "width": 0.6, "bottom": 0.25},
        {"name": "B", "role": "back", "texture": "graf.png", "center": [0.25, 2.8], "facing_deg": -10,
         "width": 0.6, "bottom": 0.25},
    ]
    moved["robot"]["start"] = {"x": 1.0, "y": 1.4, "theta_deg": 180}
    faulty = yaml.safe_load(yaml.safe_dump(base))
    faulty["name"] = "faulty"
    faulty["faults"] = FAULTY
    blind = yaml.safe_load(yaml.safe_dump(base))
    blind["name"] = "blind"
    for lm in blind["landmarks"]:  # all turned to face the walls
        lm["facing_deg"] = lm["facing_deg"] + 180
    out = {"nao-three-landmarks": scenario_path("nao-three-landmarks"), "lab-five-goals": scenario_path("lab-five-goals")}
    for data in (moved, faulty, blind):
        path = folder / f"{data['name']}.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        out[data["name"]] = path
    out.update({p.stem: p for p in sorted(SCENES.glob("*.yaml"))})
    return out


def judge_landmark(name: str, report: dict) -> dict:
    """One landmark-mission run against the truth (module docs)."""
    said = [u["text"] for u in report["spoken"]]
    success = report["status"] == "succeeded"
    within = bool(report["landmarks"]) and all(lm["error_m"] <= LANDMARK_TOLERANCE for lm in report["landmarks"])
    arrivals = report.get("arrivals", [])
    true_arrivals = len(arrivals) == 3 and all(abs(a["true_distance_m"] - SAFE) <= ARRIVAL_TOLERANCE for a in arrivals)
    if name in BLIND:
        good = not success and bool(said) and said[-1] == LINES["none_found"]
    else:
        good = success and within and true_arrivals
    return {"seed": report["seed"], "success": success, "within": within, "true_arrivals": true_arrivals,
            "good": good, "false_success": success and not true_arrivals, "reason": report.get("reason"),
            "bumps": report["bumps"], "contacts": report["contacts"], "last_line": said[-1] if said else None,
            "errors_m": {lm["name"]: lm["error_m"] for lm in report["landmarks"]},
            "true_distances_m": [a.get("true_distance_m") for a in arrivals],
            "simulated_s": report["simulated_s"], "wall_s": report["wall_time_s"]}


def judge_find_object(report: dict) -> dict:
    success = report["status"] == "succeeded"
    near = report["final_distance_m"] is not None and report["final_distance_m"] <= OBJECT_TOLERANCE
    return {"seed": report["seed"], "success": success, "good": success and near, "false_success": success and not near,
            "reason": report.get("reason"), "final_distance_m": report["final_distance_m"],
            "error_m": report["error_m"], "bumps": report["bumps"], "contacts": report["contacts"],
            "simulated_s": report["simulated_s"],
            "wall_s": report["wall_time_s"]}


def run_one(name: str, path: Path, seed: int, out: Path, localization: str | None) -> dict:
    """One judged run of ``name``'s mission (in a worker process), with its CPU seconds."""
    import time

    started = time.process_time()
    result = _run_one(name, path, seed, out, localization)
    return {**result, "cpu_s": round(time.process_time() - started, 1)}


def _run_one(name: str, path: Path, seed: int, out: Path, localization: str | None) -> dict:
    from seeknav.cli.demo import run_landmark_mission
    from seeknav.cli.find_object import run_find_object
    from seeknav.mission.landmark import LandmarkMissionConfig
    from seeknav.sim.scenario import load_scenario

    if name in FIND_OBJECT_SCENES:
        return judge_find_object(run_find_object(path, out, seed=seed, record=False, show_progress=False))
    scenario = load_scenario(path)
    extra = {} if localization is None else {"localization": localization}
    config = LandmarkMissionConfig(walk_drift_deg_per_m=scenario.robot.walk.drift_deg_per_m, **extra)
    return judge_landmark(name, run_landmark_mission(path, out, seed=seed, config=config, show_progress=False))


def summarize(name: str, runs: list[dict]) -> dict:
    """The row of one scene over its runs."""
    runs = sorted(runs, key=lambda r: r["seed"])
    errors = [e for r in runs for e in r.get("errors_m", {}).values()]
    contacts = [r.get("contacts") or {} for r in runs]
    return {
        "scene": name, "mission": "find-object" if name in FIND_OBJECT_SCENES else "landmark",
        "seeds": len(runs), "success": sum(r["success"] for r in runs), "good": sum(r["good"] for r in runs),
        "false_success": sum(r["false_success"] for r in runs),
        "within": sum(r.get("within", r["good"]) for r in runs),
        "true_arrivals": sum(r.get("true_arrivals", r["good"]) for r in runs),
        "landmark_error_median_m": round(statistics.median(errors), 4) if errors else None,
        "bumps": sum(r["bumps"] for r in runs),
        "contacts_seen": sum(c.get("seen", 0) for c in contacts),
        "most_contacts_per_unseen": max((c.get("most_per_unseen", 0) for c in contacts), default=0),
        "wall_s_median": round(statistics.median(r["wall_s"] for r in runs), 1),
        "cpu_s_median": round(statistics.median(r.get("cpu_s", math.nan) for r in runs), 1), "runs": runs,
    }


def table(rows: list[dict]) -> str:
    """The Markdown table of the rows."""
    lines = ["| scene | mission | reports success | all within 0.15 m / 0.5 m | truly at the safe distance "
             "| good | false successes | landmark error median | contacts with seen obstacles "
             "| most contacts per unseen pane | contact steps |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        med = "-" if r["landmark_error_median_m"] is None else f"{100 * r['landmark_error_median_m']:.1f} cm"
        lines.append(f"| {r['scene']} | {r['mission']} | {r['success']}/{r['seeds']} | {r['within']} "
                     f"| {r['true_arrivals']} | {r['good']}/{r['seeds']} | {r['false_success']} | {med} "
                     f"| {r.get('contacts_seen', '-')} | {r.get('most_contacts_per_unseen', '-')} | {r['bumps']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from concurrent.futures import ProcessPoolExecutor

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--scenes", nargs="+", choices=LANDMARK_SCENES + FIND_OBJECT_SCENES,
                        default=list(LANDMARK_SCENES + FIND_OBJECT_SCENES), help="which scenes to run (default: all)")
    parser.add_argument("--localization", default=None,
                        help="the landmark mission's localization (default: the mission's own default)")
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time (processes, one thread each)")
    parser.add_argument("--merge", action="store_true",
                        help="add these runs to those already in --out (a run of a scene and seed replaces its own)")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be at least 1")
    runs: dict[str, dict[int, dict]] = {}
    if args.merge and args.out.exists():
        import json

        for row in json.loads(args.out.read_text())["rows"]:
            runs[row["scene"]] = {r["seed"]: r for r in row["runs"]}
    with tempfile.TemporaryDirectory() as tmp:
        paths = variants(Path(tmp))
        todo = [(name, seed) for name in args.scenes for seed in range(args.first_seed, args.first_seed + args.seeds)]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(run_one, name, paths[name], seed, Path(tmp) / f"{name}-{seed}", args.localization)
                       for name, seed in todo]
            for (name, seed), future in zip(todo, futures):
                r = future.result()
                runs.setdefault(name, {})[seed] = r
                print(f"{name} seed {seed}: {'ok' if r['good'] else 'FAILED'}"
                      f"{' FALSE SUCCESS' if r['false_success'] else ''} ({r['reason']}; {r['wall_s']:.0f} s wall, "
                      f"{r['cpu_s']:.0f} s CPU)",
                      file=sys.stderr)
    order = [n for n in LANDMARK_SCENES + FIND_OBJECT_SCENES if n in runs]
    rows = [summarize(name, list(runs[name].values())) for name in order]
    write_result(args.out, {"benchmark": "missions", "localization": args.localization, "rows": rows,
                            "machine": machine()})
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
