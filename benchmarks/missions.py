"""Success rate of the landmark mission over seeds, in the default scene and in variants.

- ``nao-three-landmarks``: the shipped scene.
- ``moved``: the same room with the landmarks elsewhere and their textures swapped (the robot
  must find them by sight, not by place).
- ``blind``: no landmark visible from the room; success is ending with the give-up line
  ("No object found, experiment ends, thanks.") after the full turn.
- ``faulty``: the shipped scene with injected faults (issue 11's target): 10 % of the laser
  scans lost and one camera frame in ten black (``faults: {laser: {drop_prob: 0.1},
  camera: {black_prob: 0.1}}``).

Writes ``benchmarks/results/missions.json`` and prints a Markdown table.

Usage::

    .venv/bin/python benchmarks/missions.py [--seeds 20] [--variants faulty ...]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import yaml  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.cli.demo import run_landmark_mission  # noqa: E402
from seeknav.mission.landmark import LINES  # noqa: E402
from seeknav.sim.scenario import scenario_path  # noqa: E402

RESULTS = RESULTS_DIR / "missions.json"
FAULTY = {"laser": {"drop_prob": 0.1}, "camera": {"black_prob": 0.1}}
"""The faults of the ``faulty`` variant."""
VARIANTS = ("nao-three-landmarks", "moved", "blind", "faulty")


def variants(folder: Path) -> dict[str, Path]:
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
    blind = yaml.safe_load(yaml.safe_dump(base))
    blind["name"] = "blind"
    for lm in blind["landmarks"]:  # all turned to face the walls
        lm["facing_deg"] = lm["facing_deg"] + 180
        lm["center"] = [lm["center"][0], lm["center"][1]]
    out = {"nao-three-landmarks": scenario_path("nao-three-landmarks")}
    for data in (moved, blind):
        path = folder / f"{data['name']}.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        out[data["name"]] = path
    out["faulty"] = scene_with_faults(folder, "faulty", FAULTY)
    return out


def scene_with_faults(folder: Path, name: str, faults: dict) -> Path:
    """The shipped scene plus a ``faults`` section, written as ``folder/name.yaml``."""
    data = yaml.safe_load(scenario_path("nao-three-landmarks").read_text())
    data["name"] = name
    data["faults"] = faults
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS),
                        help="which scenes to run (default: all)")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in variants(Path(tmp)).items():
            if name not in args.variants:
                continue
            ok, walls, sims, failures = 0, [], [], []
            for seed in range(args.seeds):
                report = run_landmark_mission(path, Path(tmp) / f"{name}-{seed}", seed=seed, show_progress=False)
                if name == "blind":
                    good = not report["success"] and report["spoken"][-1]["text"] == LINES["none_found"]
                else:
                    good = report["success"]
                ok += good
                if not good:
                    failures.append({"seed": seed, "status": report["status"], "visited": report["visited"],
                                     "last_line": report["spoken"][-1]["text"]})
                walls.append(report["wall_time_s"])
                sims.append(report["simulated_s"])
                print(f"{name} seed {seed}: {'ok' if good else 'FAILED'} ({report['wall_time_s']:.1f} s)",
                      file=sys.stderr)
            rows.append({"scenario": name, "seeds": args.seeds, "succeeded": ok, "failures": failures,
                         "wall_s_median": statistics.median(walls), "simulated_s_median": statistics.median(sims)})
    write_result(args.out, {"benchmark": "missions", "rows": rows, "machine": machine()})
    print("| scenario | succeeded | median simulated time | median wall time |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['succeeded']} / {r['seeds']} | {r['simulated_s_median']:.0f} s "
              f"| {r['wall_s_median']:.1f} s |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
