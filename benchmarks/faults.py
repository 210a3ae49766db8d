"""The landmark mission under each injected fault: the fault x outcome table over seeds.

Each row is the shipped scene ``nao-three-landmarks`` plus one ``faults`` section (see the
README's "Scenario files"); each seed is one run of ``seeknav demo``'s mission. An outcome is
``succeeded`` (all three landmarks reached), ``gave up`` (the full turn with nothing seen),
``sensor failed`` (a camera or laser gave nothing usable for 5 s) or ``timed out`` (400 s
simulated). The mission has no explicit recovery for a kidnapped robot or a moved landmark
(its EKF trusts odometry; a landmark is not expected to move): their rows measure how far its
re-observations of each landmark carry it anyway.

Writes ``benchmarks/results/faults.json`` and ``faults.md`` and prints the Markdown table.

Usage::

    .venv/bin/python benchmarks/faults.py [--seeds 10] [--faults black-frames ...]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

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
}
"""Name -> (what it is, the ``faults`` section)."""


def outcome(report: dict) -> str:
    """One word or two for how a run ended."""
    if report["success"]:
        return "succeeded"
    last = report["spoken"][-1]["text"] if report["spoken"] else ""
    # the mission itself ends only by succeeding, giving up or a sensor failure: else the clock ran out
    return {LINES["none_found"]: "gave up", LINES["sensor_failed"]: "sensor failed"}.get(last, "timed out")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--faults", nargs="+", choices=tuple(FAULTS), default=list(FAULTS))
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.faults:
            what, faults = FAULTS[name]
            path = scene_with_faults(Path(tmp), name, faults)
            outcomes: Counter[str] = Counter()
            sims, walls, runs = [], [], []
            for seed in range(args.seeds):
                report = run_landmark_mission(path, Path(tmp) / f"{name}-{seed}", seed=seed, show_progress=False)
                got = outcome(report)
                outcomes[got] += 1
                sims.append(report["simulated_s"])
                walls.append(report["wall_time_s"])
                runs.append({"seed": seed, "outcome": got, "visited": report["visited"], "bumps": report["bumps"]})
                print(f"{name} seed {seed}: {got} ({report['wall_time_s']:.1f} s)", file=sys.stderr)
            rows.append({"fault": name, "what": what, "faults": faults, "seeds": args.seeds,
                         "outcomes": dict(outcomes), "succeeded": outcomes["succeeded"], "runs": runs,
                         "simulated_s_median": statistics.median(sims), "wall_s_median": statistics.median(walls)})
    info = machine()
    write_result(args.out, {"benchmark": "faults", "scene": "nao-three-landmarks", "rows": rows, "machine": info})
    kinds = ["succeeded", "gave up", "sensor failed", "timed out"]
    kinds = [k for k in kinds if any(k in r["outcomes"] for r in rows)]
    lines = [f"Landmark mission in nao-three-landmarks under injected faults, {args.seeds} seeds each "
             "(`python benchmarks/faults.py`)", "",
             "| fault | " + " | ".join(kinds) + " | median simulated time |",
             "|---|" + "---:|" * len(kinds) + "---:|"]
    for r in rows:
        lines.append(f"| {r['what']} | " + " | ".join(str(r["outcomes"].get(k, 0)) for k in kinds)
                     + f" | {r['simulated_s_median']:.0f} s |")
    lines += ["", "Machine: " + ", ".join(f"{k}: {v}" for k, v in info.items()) + "."]
    with atomic_path(args.out.with_suffix(".md")) as tmp_md:
        Path(tmp_md).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
