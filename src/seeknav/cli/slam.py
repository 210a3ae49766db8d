"""``seeknav slam``: laser grid SLAM over a laser log.

Reads a CARMEN log, a Mines URG-04LX ``.dat`` log or a ROS 2 bag and runs

- ``--method graph`` (default): pose-graph SLAM (scan-to-submap matching, loop closure within
  the pose uncertainty, a robust GTSAM back end; seeknav.slam.graph_slam), or
- ``--method gmapping``: the Rao-Blackwellized particle filter (seeknav.slam.rbpf).

It writes into ``--out``:

- ``trajectory.tum``: map_T_base of every scan used, in log order (TUM: t x y z qx qy qz qw);
- ``map.pgm`` + ``map.yaml``: the occupancy grid as ROS map_server files; ``map.png``: its picture;
- ``run.mcap`` (with the ``foxglove`` extra): the run for Foxglove: ``/scan`` (every scan used,
  ``foxglove.LaserScan``), ``/tf`` (``foxglove.FrameTransform``: base_link -> laser once, then
  map -> base_link at every scan, from the final trajectory), ``/trajectory``
  (``foxglove.PosesInFrame``) and ``/map`` (``foxglove.Grid``), both at the last scan's time;
- ``map_bag/``: a ROS 2 bag (sqlite3) of the result: ``/map`` (``nav_msgs/OccupancyGrid``) and
  ``/trajectory`` (``nav_msgs/Path``, every pose with its scan's stamp);
- ``report.json``: scans, wall_time_s, mean seconds per scan, the real-time factor (log
  duration over wall time), peak memory, the method's own counts, and what was wrong with
  the input, and ``status``: ``running`` while the run goes on, then ``completed`` or
  ``interrupted``.

Ctrl-C stops the run between two scans: the trajectory and the map of the scans used so far,
the run files and the report (``"status": "interrupted"``, ``interrupted.done``: the scans
used) are written as usual and the command exits with 130. Every file is replaced
atomically, so a rerun into the same ``--out`` is safe.

Bad input is reported, never hidden: malformed lines (``--on-error skip`` leaves them out and
counts them), zero and NaN readings (invalid, never obstacles), scans with no valid beam
(the odometry carries the pose over them), gaps in time, duplicated and out-of-order stamps
(the scans are used in log order; the stamps are written as logged, and the report says how
many are not increasing). An exact repeat of the previous record (same stamp, ranges and
odometry) is dropped and counted.
"""

from __future__ import annotations

import argparse
import math
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from seeknav.cli.common import add_json, add_out, add_seed, count_in, describe, ensure_out_dir, print_json, progress
from seeknav.cli.runs import InterruptibleRun, exit_status

__all__ = ["add_parser", "run", "run_slam"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("slam", help="laser grid SLAM over a log: trajectory, map and report",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, metavar="LOG", help="CARMEN log (.log/.clf, plain or .gz/.bz2/.xz), Mines .dat log or ROS 2 bag")
    p.add_argument("--method", choices=("graph", "gmapping"), default="graph",
                   help="pose-graph SLAM (graph, the default) or the particle filter (gmapping)")
    add_out(p, "slam-out")
    add_seed(p, default=0)
    p.add_argument("--on-error", choices=("raise", "skip"), default="raise",
                   help="stop at a malformed log line (raise, the default) or leave it out (skip)")
    p.add_argument("--max-scans", type=count_in(1, 10**9), default=None, metavar="N", help="use only the first N scans")
    p.add_argument("--no-loop-closure", action="store_true", help="graph method: no loop-closure search")
    add_json(p)
    p.set_defaults(run=run)


def peak_memory_mb() -> float:
    """This process's peak resident memory, MB."""
    # ru_maxrss is in kilobytes on Linux (bytes on macOS)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024.0 * 1024.0) if sys.platform == "darwin" else rss / 1024.0


def _make_slam(method: str, base_T_laser, *, seed: int, loop_closure: bool):
    """:func:`seeknav.localization.make_scan_slam`, with a missing compiled part as a usage error."""
    from seeknav.errors import BadInput
    from seeknav.localization.slam import make_scan_slam

    try:
        return make_scan_slam(method, base_T_laser, seed=seed, loop_closure=loop_closure)
    except ImportError as exc:
        raise BadInput(f"the {method} method is not available in this installation ({exc})",
                       field="--method") from None


def _write_run_outputs(out: Path, records: list[Any], stamps: list[float], trajectory: list[Any],
                      grid: Any) -> dict[str, str]:
    """Write ``run.mcap`` (when the ``foxglove`` extra is installed) and ``map_bag/`` into ``out``.

    Parameters
    ----------
    out
        The output folder.
    records
        The laser records used, in log order (their ``scan`` and ``base_T_laser``).
    stamps
        Their stamps, seconds.
    trajectory
        ``map_T_base`` at each record (the final SLAM estimate).
    grid
        The final occupancy grid (map frame).

    Returns
    -------
    dict
        The files written, by kind (``mcap``, ``map_bag``), relative to ``out``.
    """
    from seeknav.io.foxglove import FoxgloveMcapWriter, foxglove_available
    from seeknav.io.ros2bag import Ros2BagWriter

    end = max(stamps)
    written: dict[str, str] = {}
    if foxglove_available():
        with FoxgloveMcapWriter(out / "run.mcap") as fox:
            first = records[0]
            fox.write_transform("/tf", stamps[0], "base_link", first.scan.frame_id, first.base_T_laser)
            for rec, stamp, pose in zip(records, stamps, trajectory):
                fox.write_transform("/tf", stamp, "map", "base_link", pose)
                fox.write_scan("/scan", rec.scan)
            fox.write_poses("/trajectory", end, trajectory)
            fox.write_occupancy_grid("/map", end, grid)
        written["mcap"] = "run.mcap"
    with Ros2BagWriter(out / "map_bag", overwrite=True) as bag:
        bag.write_occupancy_grid("/map", end, grid)
        bag.write_path("/trajectory", end, trajectory, stamps=stamps)
    written["map_bag"] = "map_bag"
    return written


def run_slam(log_path: Path, out: Path, *, method: str = "graph", seed: int = 0, on_error: str = "raise",
             max_scans: int | None = None, loop_closure: bool = True,
             show_progress: bool | None = None) -> dict[str, Any]:
    """Run SLAM over ``log_path``, write the outputs into ``out`` and return the report."""
    from seeknav.errors import BadInput
    from seeknav.io.laserlog import read_laser_records

    if max_scans is not None and max_scans < 1:
        raise BadInput(f"must be at least 1, got {max_scans}", field="--max-scans")
    log, records = read_laser_records(log_path, on_error=on_error, max_scans=max_scans)  # type: ignore[arg-type]
    if not records:
        raise BadInput("the log has no laser scan", source=log_path)
    slam = _make_slam(method, records[0].base_T_laser, seed=seed, loop_closure=loop_closure)
    ensure_out_dir(out)
    with InterruptibleRun(out / "report.json", command="slam") as run:
        return _run_slam(run, slam, log_path, log, records, out, method=method, seed=seed,
                         show_progress=show_progress)


def _run_slam(run: InterruptibleRun, slam: Any, log_path: Path, log: Any, records: list[Any], out: Path, *,
              method: str, seed: int, show_progress: bool | None) -> dict[str, Any]:
    """The scan loop of :func:`run_slam` and its outputs (the run stops early on Ctrl-C)."""
    import numpy as np

    from seeknav.errors import BadInput
    from seeknav.geometry import Pose2
    from seeknav.io.atomic import write_json_atomic
    from seeknav.io.map_server import write_map
    from seeknav.io.tum import write_tum

    # what is wrong with the input, counted as it goes
    issues = {"exact_duplicate_records_dropped": 0, "duplicated_stamps": 0, "out_of_order_stamps": 0,
              "time_gaps": 0, "largest_time_gap_s": 0.0, "zero_readings": 0, "nan_readings": 0,
              "scans_without_valid_beam": 0, "scans_without_odometry": 0}
    examples: dict[str, list[str]] = {}

    def note(kind: str, rec) -> None:
        where = f"{rec.source}:{rec.line}" if rec.line is not None else f"{rec.source} @ {rec.stamp:.6f}"
        lst = examples.setdefault(kind, [])
        if len(lst) < 5:
            lst.append(where)

    stamps_all = np.array([r.stamp for r in records], dtype=float)
    dts = np.diff(stamps_all)
    positive = dts[dts > 0]
    typical = float(np.median(positive)) if positive.size else 0.0
    gap_threshold = max(1.0, 10.0 * typical)

    used = []
    stamps, times = [], []
    prev = None
    records_seen = 0
    started = time.perf_counter()
    with progress(len(records), f"slam {log_path.name}", enabled=show_progress) as update:
        for n, rec in enumerate(records):
            if run.stop_requested:
                break
            records_seen = n + 1
            if prev is not None:
                dt = rec.stamp - prev.stamp
                same_odom = (rec.odometry is None) == (prev.odometry is None) and (
                    rec.odometry is None or rec.odometry.odom_T_base == prev.odometry.odom_T_base)
                if dt == 0 and same_odom and np.array_equal(rec.scan.ranges, prev.scan.ranges, equal_nan=True):
                    issues["exact_duplicate_records_dropped"] += 1
                    note("exact_duplicate_records_dropped", rec)
                    update(n + 1)
                    continue
                if dt == 0:
                    issues["duplicated_stamps"] += 1
                    note("duplicated_stamps", rec)
                elif dt < 0:
                    issues["out_of_order_stamps"] += 1
                    note("out_of_order_stamps", rec)
                elif dt > gap_threshold:
                    issues["time_gaps"] += 1
                    issues["largest_time_gap_s"] = max(issues["largest_time_gap_s"], float(dt))
                    note("time_gaps", rec)
            r = rec.scan.ranges
            issues["zero_readings"] += int(np.count_nonzero(r == 0))
            issues["nan_readings"] += int(np.count_nonzero(np.isnan(r)))
            if not rec.scan.valid_mask().any():
                issues["scans_without_valid_beam"] += 1
                note("scans_without_valid_beam", rec)
            odom = rec.odometry.odom_T_base if rec.odometry is not None else None
            if odom is None:
                issues["scans_without_odometry"] += 1
                if method != "graph":
                    odom = Pose2.identity()
            t0 = time.perf_counter()
            slam.update(rec.scan, odom)
            times.append(time.perf_counter() - t0)
            used.append(rec)
            stamps.append(rec.stamp)
            prev = rec
            update(n + 1)
    wall = time.perf_counter() - started
    report: dict[str, Any] = {"log": str(log_path), "format": log.format, "method": method, "seed": seed,
                              "scans": len(used), "records_read": len(records)}
    run.finish(report, done={"records": records_seen, "scans": len(used)})
    if not used:  # interrupted before the first scan: only the report
        report["outputs"] = {"report": "report.json"}
        write_json_atomic(out / "report.json", report)
        return report
    trajectory = slam.trajectory()
    grid = slam.grid()
    if len(trajectory) != len(used):
        raise BadInput(f"the {method} method returned {len(trajectory)} poses for {len(used)} scans",
                       field="--method")
    write_tum(out / "trajectory.tum", stamps, trajectory)
    write_map(grid, out / "map.yaml", png=True)
    extra_outputs = _write_run_outputs(out, used, stamps, trajectory, grid)
    duration = float(stamps_all.max() - stamps_all.min()) if len(stamps_all) > 1 else 0.0
    stamps_ok = issues["duplicated_stamps"] == 0 and issues["out_of_order_stamps"] == 0
    report.update({
        "wall_time_s": round(wall, 4),
        "mean_s_per_scan": round(wall / max(len(used), 1), 6),
        "median_update_s": round(statistics.median(times), 6) if times else None,
        "max_update_s": round(max(times), 6) if times else None,
        "real_time_factor": round(duration / wall, 4) if duration > 0 and wall > 0 and stamps_ok else None,
        "log_duration_s": round(duration, 3),
        "peak_memory_mb": round(peak_memory_mb(), 1),
        "skipped_lines": log.skipped_count,
        "skipped": [e.one_line() for e in log.skipped[:20]],
        "input_issues": issues,
        "input_issue_examples": examples,
        "stamps_increasing": stamps_ok,
        "map": {"resolution": grid.resolution, "origin": list(grid.origin), "shape": list(grid.shape)},
        "final_pose": {"x": trajectory[-1].x, "y": trajectory[-1].y, "theta": trajectory[-1].theta},
        "outputs": {"trajectory": "trajectory.tum", "map": "map.yaml", "image": "map.pgm",
                    "picture": "map.png", **extra_outputs, "report": "report.json"},
    })
    stats = getattr(slam, "stats", None)
    if isinstance(stats, dict):
        report["slam"] = stats
    if not math.isfinite(report["mean_s_per_scan"]):  # pragma: no cover - defensive
        report["mean_s_per_scan"] = None
    write_json_atomic(out / "report.json", report)
    return report


def run(args: argparse.Namespace) -> int:
    report = run_slam(args.log, args.out, method=args.method, seed=args.seed, on_error=args.on_error,
                      max_scans=args.max_scans, loop_closure=not args.no_loop_closure)
    code = exit_status(report, 0)
    if args.json:
        print_json(report)
        return code
    if code:
        done = report["interrupted"]["done"]
        print(f"seeknav slam: interrupted after {done['records']} of {report['records_read']} records; "
              f"the outputs hold the {done['scans']} scans used", file=sys.stderr)
        if "wall_time_s" not in report:
            return code
    line = (f"{report['log']}: {report['scans']} scans by {report['method']} in {report['wall_time_s']:.1f} s "
            f"({1e3 * report['mean_s_per_scan']:.1f} ms per scan, peak memory {report['peak_memory_mb']:.0f} MB)")
    s = report.get("slam")
    if s and "loop_accepted" in s:
        line += f"; {s['keyframes']} keyframes, {s['loop_accepted']} loop closures"
    print(line)
    bad = {k: v for k, v in report["input_issues"].items() if v and k != "largest_time_gap_s"}
    if bad or report["skipped_lines"]:
        what = ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in bad.items())
        if report["skipped_lines"]:
            what = f"skipped lines: {report['skipped_lines']}" + (f", {what}" if what else "")
        print(f"input issues: {what}")
    print(f"wrote {args.out}/: " + " ".join(report["outputs"].values()))
    return code
