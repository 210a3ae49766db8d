"""``seeknav odom``: scan-to-scan laser odometry (PLICP) over a laser log.

Reads a CARMEN log, a Mines URG-04LX ``.dat`` log or a ROS 2 bag, matches every scan to the
one before it with the wheel odometry increment as the initial guess, and writes

- ``trajectory.tum``: the laser odometry, one pose of ``base_link`` per scan, in log order;
- ``wheel.tum``: the wheel odometry at the same scans (when the log has odometry);
- ``reference.tum``: the log's own poses (the corrected Radish logs' SLAM poses), when given;
- ``trajectory.png``: the trajectories; ``report.json``: counts, timing and, with a
  reference, the consecutive relative errors of the laser and the wheel odometry.

The trajectories start at the log's first reference pose when it has one, else at the first
wheel odometry pose. A match that fails (too few valid points, no convergence) falls back
on the wheel increment; the report counts them.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path
from typing import Any

from seeknav.cli.common import add_json, add_out, add_seed, count_in, ensure_out_dir, print_json, progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("odom", help="laser odometry (PLICP scan-to-scan) over a laser log",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, metavar="LOG", help="CARMEN log (.log/.clf, plain or .gz/.bz2/.xz), Mines .dat log or ROS 2 bag")
    add_out(p, "odom-out")
    add_seed(p, default=0)
    p.add_argument("--on-error", choices=("raise", "skip"), default="raise",
                   help="stop at a malformed log line (raise, the default) or leave it out (skip)")
    p.add_argument("--max-scans", type=count_in(1, 10**9), default=None, metavar="N", help="use only the first N scans")
    p.add_argument("--no-coarse", action="store_true",
                   help="plain PLICP from the wheel guess, without the coarse correlative search")
    add_json(p)
    p.set_defaults(run=run)


def _rpe_summary(trans: list[float], rot: list[float]) -> dict[str, float]:
    if not trans:
        return {}
    return {
        "translation_median_m": round(statistics.median(trans), 6),
        "translation_mean_m": round(statistics.fmean(trans), 6),
        "rotation_median_deg": round(math.degrees(statistics.median(rot)), 6),
        "rotation_mean_deg": round(math.degrees(statistics.fmean(rot)), 6),
    }


def run_odometry(log_path: Path, out: Path, *, on_error: str = "raise", max_scans: int | None = None,
                 coarse: bool = True, show_progress: bool | None = None) -> dict[str, Any]:
    """Run laser odometry over ``log_path`` and write the outputs into ``out``; return the report."""
    from seeknav.errors import BadInput
    from seeknav.geometry import Pose2
    from seeknav.io.atomic import write_json_atomic
    from seeknav.io.laserlog import read_laser_records
    from seeknav.io.tum import write_tum
    from seeknav.laser.odometry import LaserOdometry, relative_errors
    from seeknav.viz.laser import trajectories_figure
    from seeknav.viz.world import save_figure

    if max_scans is not None and max_scans < 2:
        raise BadInput(f"must be at least 2, got {max_scans}", field="--max-scans")
    log, records = read_laser_records(log_path, on_error=on_error, max_scans=max_scans)  # type: ignore[arg-type]
    if len(records) < 2:
        raise BadInput(f"the log has {len(records)} laser scan(s); odometry needs at least 2", source=log_path)
    ensure_out_dir(out)
    first = records[0]
    has_wheel = all(r.odometry is not None for r in records)
    has_ref = all(r.logged_pose is not None for r in records)
    if has_ref:
        start = first.logged_pose
    elif has_wheel:
        start = first.odometry.odom_T_base
    else:
        start = Pose2.identity()
    odo = LaserOdometry(base_T_laser=first.base_T_laser, start=start, coarse_search=coarse)
    poses, sources, times = [], {"first": 0, "laser": 0, "wheel": 0, "none": 0}, []
    reasons: dict[str, int] = {}
    with progress(len(records), f"odom {log_path.name}", enabled=show_progress) as update:
        for i, rec in enumerate(records):
            t0 = time.perf_counter()
            step = odo.update(rec.scan, rec.odometry.odom_T_base if rec.odometry is not None else None)
            if step.match is not None:
                times.append(time.perf_counter() - t0)
                reasons[step.match.reason] = reasons.get(step.match.reason, 0) + 1
            poses.append(step.odom_T_base)
            sources[step.source] += 1
            update(i + 1)
    stamps = [r.stamp for r in records]
    write_tum(out / "trajectory.tum", stamps, poses)
    outputs = {"trajectory": "trajectory.tum", "plot": "trajectory.png", "report": "report.json"}
    trajectories = {"laser": poses}
    report: dict[str, Any] = {
        "log": str(log_path), "format": log.format, "scans": len(records),
        "skipped_lines": log.skipped_count,
        "skipped": [e.one_line() for e in log.skipped[:20]],
        "matches": len(records) - 1, "used": {k: v for k, v in sources.items() if k != "first"},
        "match_reasons": reasons,
        "match_time_ms": {"median": round(1e3 * statistics.median(times), 4),
                          "mean": round(1e3 * statistics.fmean(times), 4)},
        "coarse_search": coarse,
        "final_pose": {"x": poses[-1].x, "y": poses[-1].y, "theta": poses[-1].theta},
    }
    if has_wheel:
        w0 = first.odometry.odom_T_base
        wheel = [start @ w0.between(r.odometry.odom_T_base) for r in records]
        write_tum(out / "wheel.tum", stamps, wheel)
        outputs["wheel"] = "wheel.tum"
        trajectories["wheel"] = wheel
    if has_ref:
        ref = [r.logged_pose for r in records]
        write_tum(out / "reference.tum", stamps, ref)
        outputs["reference"] = "reference.tum"
        trajectories["reference"] = ref
        report["relative_error_laser"] = _rpe_summary(*relative_errors(poses, ref))
        if has_wheel:
            report["relative_error_wheel"] = _rpe_summary(*relative_errors(trajectories["wheel"], ref))
    report["outputs"] = outputs
    fig = trajectories_figure(trajectories, title=f"{log_path.name}: laser odometry over {len(records)} scans")
    save_figure(fig, out / "trajectory.png")
    write_json_atomic(out / "report.json", report)
    return report


def run(args: argparse.Namespace) -> int:
    report = run_odometry(args.log, args.out, on_error=args.on_error, max_scans=args.max_scans,
                          coarse=not args.no_coarse)
    if args.json:
        print_json(report)
    else:
        used = report["used"]
        line = (f"{report['log']}: {report['scans']} scans, {used['laser']} matched, {used['wheel'] + used['none']} "
                f"fell back on wheel odometry, {report['match_time_ms']['median']:.2f} ms per match")
        if "relative_error_laser" in report:
            e = report["relative_error_laser"]
            line += (f"; relative error {100 * e['translation_median_m']:.1f} cm / "
                     f"{e['rotation_median_deg']:.2f} deg median")
        print(line)
        if report["skipped_lines"]:
            print(f"skipped {report['skipped_lines']} malformed line(s); first: {report['skipped'][0]}")
        print(f"wrote {args.out}/: " + " ".join(report["outputs"].values()))
    return 0
