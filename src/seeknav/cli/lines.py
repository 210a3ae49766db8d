"""``seeknav lines``: the line map of a laser log (segmentation, polar line fits, merging).

Every scan's lines (a break where consecutive points are more than ``--delta`` apart,
segments of fewer than ``--min-points`` points dropped, split-and-merge at corners, polar
least-squares fits) are moved into the ``map`` frame by the robot's pose and merged into a
line map. The pose is the log's own (the corrected Radish logs) when it has one, the laser
odometry (PLICP with the wheel odometry as the guess) otherwise, or as ``--pose`` says.

Writes ``lines.png`` (the map and the path), ``lines.geojson`` or ``lines.svg``
(``--format``) and ``report.json``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from seeknav.cli.common import add_json, add_out, add_seed, count_in, ensure_out_dir, number_in, print_json, progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("lines", help="build the line map of a laser log (PNG + GeoJSON or SVG)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, metavar="LOG", help="CARMEN log (.log/.clf, plain or .gz/.bz2/.xz), Mines .dat log or ROS 2 bag")
    add_out(p, "lines-out")
    add_seed(p, default=0)
    p.add_argument("--format", choices=("geojson", "svg"), default="geojson", help="vector output (default geojson)")
    p.add_argument("--pose", choices=("auto", "logged", "laser", "wheel"), default="auto",
                   help="robot pose of each scan: the log's (logged), laser odometry, wheel odometry; "
                        "auto: logged when the log has poses, else laser")
    p.add_argument("--delta", type=number_in(0.0, 10.0, lo_open=True), default=0.20, metavar="M",
                   help="break distance between consecutive points, metres (default 0.20)")
    p.add_argument("--min-points", type=count_in(2, 100_000), default=5, metavar="N", help="smallest segment kept (default 5)")
    p.add_argument("--split", type=number_in(0.0, 10.0, lo_open=True), default=0.05, metavar="M",
                   help="split-and-merge threshold, metres (default 0.05)")
    p.add_argument("--min-length", type=number_in(0.0, 1000.0), default=0.3, metavar="M", help="shortest line kept, metres (default 0.3)")
    p.add_argument("--every", type=count_in(1, 10**6), default=1, metavar="K", help="use every K-th scan (default 1)")
    p.add_argument("--on-error", choices=("raise", "skip"), default="raise",
                   help="stop at a malformed log line (raise) or leave it out (skip)")
    add_json(p)
    p.set_defaults(run=run)


def build_line_map(log_path: Path, out: Path, *, fmt: str = "geojson", pose: str = "auto", delta: float = 0.20,
                   min_points: int = 5, split: float = 0.05, min_length: float = 0.3, every: int = 1,
                   on_error: str = "raise", show_progress: bool | None = None) -> dict[str, Any]:
    """Build the line map of ``log_path`` and write it into ``out``; return the report."""
    import math

    from seeknav.errors import BadInput
    from seeknav.io.atomic import write_json_atomic
    from seeknav.io.laserlog import read_laser_log
    from seeknav.io.linemap import write_line_map_geojson, write_line_map_svg
    from seeknav.laser.linemap import LineMap
    from seeknav.laser.lines import extract_lines
    from seeknav.laser.odometry import LaserOdometry
    from seeknav.viz.laser import line_map_figure
    from seeknav.viz.world import save_figure

    for name, value, ok in (("--delta", delta, delta > 0), ("--split", split, split > 0),
                            ("--min-length", min_length, min_length >= 0), ("--min-points", min_points, min_points >= 2),
                            ("--every", every, every >= 1)):
        if not (ok and math.isfinite(value)):
            raise BadInput(f"out of range: {value!r}", field=name)
    log = read_laser_log(log_path, on_error=on_error)  # type: ignore[arg-type]
    records = list(log)
    if not records:
        raise BadInput("the log has no laser scans", source=log_path)
    if pose == "auto":
        pose = "logged" if records[0].logged_pose is not None else "laser"
    if pose == "logged" and any(r.logged_pose is None for r in records):
        raise BadInput("the log gives no pose for its scans; use --pose laser or wheel", source=log_path, field="--pose")
    if pose == "wheel" and any(r.odometry is None for r in records):
        raise BadInput("the log has no wheel odometry; use --pose laser", source=log_path, field="--pose")
    ensure_out_dir(out)
    odo = LaserOdometry(base_T_laser=records[0].base_T_laser) if pose == "laser" else None
    line_map = LineMap()
    path = []
    n_lines = 0
    with progress(len(records), f"lines {log_path.name}", enabled=show_progress) as update:
        for i, rec in enumerate(records):
            if odo is not None:
                map_T_base = odo.update(rec.scan, None if rec.odometry is None else rec.odometry.odom_T_base).odom_T_base
            elif pose == "logged":
                map_T_base = rec.logged_pose
            else:
                map_T_base = rec.odometry.odom_T_base
            path.append(map_T_base)
            if i % every == 0:
                lines = extract_lines(rec.scan, delta=delta, min_points=min_points, split_threshold=split,
                                      min_length=min_length)
                n_lines += len(lines)
                line_map.integrate(lines, map_T_base @ rec.base_T_laser)
            update(i + 1)
    vector = out / ("lines.geojson" if fmt == "geojson" else "lines.svg")
    props = {"source": str(log_path), "frame": "map", "units": "m", "pose": pose}
    if fmt == "geojson":
        write_line_map_geojson(vector, line_map.lines, properties=props)
    else:
        write_line_map_svg(vector, line_map.lines)
    fig = line_map_figure(line_map.segments(), trajectory=path,
                          title=f"{log_path.name}: {len(line_map)} lines from {len(records)} scans ({pose} poses)")
    save_figure(fig, out / "lines.png")
    report = {
        "log": str(log_path), "format": log.format, "scans": len(records), "pose": pose,
        "skipped_lines": log.skipped_count, "scan_lines": n_lines, "map_lines": len(line_map),
        "total_length_m": round(sum(s.length for s in line_map.segments()), 3),
        "options": {"delta": delta, "min_points": min_points, "split": split, "min_length": min_length, "every": every},
        "outputs": {"plot": "lines.png", "map": vector.name, "report": "report.json"},
    }
    write_json_atomic(out / "report.json", report)
    return report


def run(args: argparse.Namespace) -> int:
    report = build_line_map(args.log, args.out, fmt=args.format, pose=args.pose, delta=args.delta,
                            min_points=args.min_points, split=args.split, min_length=args.min_length,
                            every=args.every, on_error=args.on_error)
    if args.json:
        print_json(report)
    else:
        print(f"{report['log']}: {report['scans']} scans, {report['scan_lines']} scan lines merged into "
              f"{report['map_lines']} map lines ({report['total_length_m']:.1f} m, {report['pose']} poses)")
        print(f"wrote {args.out}/: " + " ".join(report["outputs"].values()))
    return 0
