"""``seeknav convert IN OUT``: convert a laser log between CARMEN, the Mines log and ROS 2 bags.

Formats, by OUT's name unless ``--to`` says (IN's by its content unless ``--from`` says):

- ``carmen``: ``.log``, ``.clf``, ``.carmen`` (``.gz`` added: gzip-compressed). Scans of a
  180-degree SICK geometry become ``FLASER`` lines (with ``PARAM robot_front_laser_max``),
  any other scanner ``ROBOTLASER1`` lines; odometry ``ODOM`` lines (pose, speed, turn rate);
  the laser's forward offset ``PARAM robot_frontlaser_offset``. Ranges are written to the
  millimetre, poses to the micrometre; NaN and negative readings (invalid) are written 0.
  CARMEN laser lines always carry a pose: a log without one gets its odometry pose.
- ``mines``: ``.dat``, the Mines URG-04LX log (682 URG-04LX beams only; ranges in whole
  millimetres, no return as 0; the odometry becomes wheel encoder counts of the Mines robot,
  quantized to one count, the error never accumulating).
- ``ros2``: any other name, a ROS 2 bag folder (``--storage sqlite3`` or ``mcap``):
  ``sensor_msgs/LaserScan`` on /scan (ranges as float32), ``nav_msgs/Odometry`` on /odom with
  its ``odom -> base_link`` transform on /tf, the ``base_link -> laser`` mounting on
  /tf_static, and the log's own pose (a Radish log's corrected pose) as
  ``geometry_msgs/PoseStamped`` on /logged_pose in ``map``. Reading a bag back to text takes
  /logged_pose when it is there.

The output is written atomically (a temporary file renamed into place): a malformed input
line ends the run with a one-line error naming the file and line (exit 2) and leaves no
output behind. An existing OUT is refused unless ``--overwrite``.
"""

from __future__ import annotations

import argparse
import gzip
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from seeknav.cli.common import add_json, add_seed, count_in, describe, print_json, progress

__all__ = ["add_parser", "run", "convert_log", "output_format", "FORMATS"]

FORMATS = ("carmen", "mines", "ros2")
SCAN_TOPIC, ODOM_TOPIC, POSE_TOPIC = "/scan", "/odom", "/logged_pose"
_CARMEN_SUFFIXES = (".log", ".clf", ".carmen")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="convert a laser log between CARMEN, the Mines log and ROS 2 bags",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", type=Path, metavar="IN", help="CARMEN log, Mines .dat log or ROS 2 bag")
    p.add_argument("output", type=Path, metavar="OUT", help="the file or bag folder to write")
    p.add_argument("--from", dest="from_format", choices=FORMATS, default=None,
                   help="IN's format (default: detected from its content)")
    p.add_argument("--to", dest="to_format", choices=FORMATS, default=None,
                   help="OUT's format (default: from OUT's name: .log/.clf[.gz] carmen, .dat mines, else ros2)")
    p.add_argument("--storage", choices=("sqlite3", "mcap"), default="sqlite3",
                   help="storage of a ROS 2 bag output (default: sqlite3)")
    p.add_argument("--on-error", choices=("raise", "skip"), default="raise",
                   help="stop at a malformed input line (raise, the default) or leave it out (skip)")
    p.add_argument("--max-scans", type=count_in(1, 10**9), default=None, metavar="N", help="convert only the first N scans")
    p.add_argument("--overwrite", action="store_true", help="replace an existing OUT (atomically)")
    add_seed(p, default=0)
    add_json(p)
    p.set_defaults(run=run)


def output_format(path: Path, explicit: str | None = None) -> str:
    """The format to write ``path`` in: ``explicit`` or the one its name implies."""
    if explicit is not None:
        return explicit
    name = path.name.lower()
    if name.endswith(".gz"):
        name = name[:-3]
    if name.endswith(_CARMEN_SUFFIXES):
        return "carmen"
    if name.endswith(".dat"):
        return "mines"
    return "ros2"


def convert_log(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    *,
    from_format: str | None = None,
    to_format: str | None = None,
    on_error: str = "raise",
    max_scans: int | None = None,
    storage: str = "sqlite3",
    overwrite: bool = False,
    show_progress: bool | None = None,
) -> dict[str, Any]:
    """Convert the laser log ``src`` into ``dst``; returns a summary.

    Parameters
    ----------
    src, dst
        Input log and output path (a file, or a bag folder).
    from_format, to_format
        ``"carmen"``, ``"mines"`` or ``"ros2"``; ``None``: detected from ``src``'s content and
        ``dst``'s name (see :func:`output_format`).
    on_error
        ``"raise"`` or ``"skip"`` malformed input lines (see :mod:`seeknav.io.laserlog`).
    max_scans
        Convert at most this many scans.
    storage
        ``"sqlite3"`` or ``"mcap"`` for a bag output.
    overwrite
        Replace an existing ``dst``; without it an existing ``dst`` is refused.

    Returns
    -------
    dict
        ``input``, ``output``, ``from``, ``to``, ``scans``, ``odometry``, ``logged_poses``,
        ``skipped``, ``first_stamp``, ``last_stamp``.

    Raises
    ------
    BadInput
        A malformed input (naming file and line), a scan the output format cannot hold, an
        existing output without ``overwrite``, or no scans at all; nothing is written then.
    """
    from seeknav.errors import BadInput
    from seeknav.io.laserlog import read_laser_log

    src, dst = Path(src), Path(dst)
    fmt_out = output_format(dst, to_format)
    if fmt_out not in FORMATS:
        raise BadInput(f"unknown format {fmt_out!r} (expected {', '.join(FORMATS)})", field="--to")
    if max_scans is not None and max_scans < 1:
        raise BadInput(f"must be >= 1, got {max_scans}", field="--max-scans")
    if src.exists() and dst.exists() and src.resolve() == dst.resolve():
        raise BadInput("IN and OUT are the same", source=dst)
    if (dst.exists() or dst.is_symlink()) and not overwrite:
        raise BadInput("exists already; pass --overwrite to replace it", source=dst)
    log = read_laser_log(src, on_error=on_error, format=from_format)  # type: ignore[arg-type]
    poses = _bag_logged_poses(src) if log.format == "ros2" else {}
    summary: dict[str, Any] = {"input": str(src), "output": str(dst), "from": log.format, "to": fmt_out,
                               "scans": 0, "odometry": 0, "logged_poses": 0}

    def records() -> Iterator[Any]:
        for rec in log:
            if summary["scans"] == 0:
                summary["first_stamp"] = rec.stamp
            if poses and rec.logged_pose is None and rec.stamp in poses:
                from dataclasses import replace

                rec = replace(rec, logged_pose=poses[rec.stamp])
            summary["scans"] += 1
            summary["odometry"] += rec.odometry is not None
            summary["logged_poses"] += rec.logged_pose is not None
            summary["last_stamp"] = rec.stamp
            update(summary["scans"])
            yield rec
            if max_scans is not None and summary["scans"] >= max_scans:
                return
        if summary["scans"] == 0:
            raise BadInput("the log holds no laser scan to convert", source=src)

    writer = {"ros2": _write_bag, "carmen": _write_carmen, "mines": _write_mines}[fmt_out]
    with progress(float(max_scans or 0), f"convert {src.name}", enabled=show_progress if max_scans else False) \
            as update:
        writer(records(), dst, storage=storage)
    summary["skipped"] = log.skipped_count
    return summary


# --------------------------------------------------------------------------- readers' extras
def _bag_logged_poses(path: Path) -> dict[float, Any]:
    """The poses of the bag's /logged_pose topic by stamp (empty when it has none)."""
    from seeknav.io.ros2bag import POSE_STAMPED, Ros2BagReader, StampedPose

    reader = Ros2BagReader(path)
    topic = reader.topics().get(POSE_TOPIC)
    if topic is None or topic.msgtype != POSE_STAMPED:
        return {}
    return {rec.value.stamp: rec.value.pose for rec in reader.messages(poses=True)
            if rec.topic == POSE_TOPIC and isinstance(rec.value, StampedPose)}


# --------------------------------------------------------------------------- writers
def _write_bag(records: Iterator[Any], dst: Path, *, storage: str) -> None:
    from seeknav.io.ros2bag import Ros2BagWriter

    with Ros2BagWriter(dst, storage=storage, overwrite=True) as bag:  # type: ignore[arg-type]
        first = True
        for rec in records:
            if first:
                bag.write_tf_static(max(rec.stamp, 0.0), "base_link", rec.scan.frame_id, rec.base_T_laser)
                first = False
            if rec.odometry is not None:
                bag.write_odometry(ODOM_TOPIC, rec.odometry)
                bag.write_tf(rec.odometry.stamp, "odom", "base_link", rec.odometry.odom_T_base)
            bag.write_scan(SCAN_TOPIC, rec.scan)
            if rec.logged_pose is not None:
                bag.write_pose(POSE_TOPIC, rec.stamp, rec.logged_pose, frame_id="map")


@contextmanager
def _text_output(dst: Path) -> Iterator[IO[str]]:
    """A text file written atomically, gzip-compressed when ``dst`` ends in ``.gz``."""
    from seeknav.io.atomic import atomic_path

    with atomic_path(dst) as tmp:
        opener = gzip.open if dst.name.lower().endswith(".gz") else open
        with opener(tmp, "wt", encoding="utf-8") as fh:  # type: ignore[operator]
            yield fh


def _clean_ranges(ranges: np.ndarray) -> np.ndarray:
    """NaN and negative readings (invalid) as 0, which text logs read as invalid too."""
    r = np.array(ranges, dtype=np.float64)
    r[np.isnan(r) | (r < 0)] = 0.0
    return r


def _is_sick_flaser(scan: Any) -> bool:
    from seeknav.sensors.laser import sick_lms_for_beams

    try:
        spec = sick_lms_for_beams(len(scan))
    except ValueError:
        return False
    # a bag stores the angles as float32: compare to a micro-radian
    return math.isclose(scan.angle_min, spec.angle_min, abs_tol=1e-6) and math.isclose(
        scan.angle_increment, spec.angle_increment, abs_tol=1e-6)


def _write_carmen(records: Iterator[Any], dst: Path, *, storage: str) -> None:
    from dataclasses import replace

    from seeknav.errors import BadInput
    from seeknav.geometry import Pose2
    from seeknav.io.carmen import format_flaser, format_odom, format_robotlaser1

    with _text_output(dst) as fh:
        fh.write("# written by seeknav convert\n")
        flaser_max: float | None = None
        offset: float | None = None
        for rec in records:
            b = rec.base_T_laser
            if offset is None:
                if abs(b.y) > 1e-9 or abs(b.theta) > 1e-9:
                    raise BadInput("CARMEN holds only a forward laser offset; this laser is mounted at "
                                   f"{b}", source=rec.source, line=rec.line, field="base_T_laser")
                offset = b.x
                fh.write(f"PARAM robot_frontlaser_offset {offset!r}\n")
            scan = replace(rec.scan, ranges=_clean_ranges(rec.scan.ranges))
            odom = rec.odometry
            odom_pose = odom.odom_T_base if odom is not None else Pose2.identity()
            base = rec.logged_pose if rec.logged_pose is not None else odom_pose
            laser_pose = base @ Pose2(offset, 0.0, 0.0)
            if odom is not None:
                fh.write(format_odom(odom) + "\n")
            if _is_sick_flaser(scan) and flaser_max in (None, scan.range_max):
                if flaser_max is None:
                    flaser_max = scan.range_max
                    fh.write(f"PARAM robot_front_laser_max {flaser_max!r}\n")
                fh.write(format_flaser(scan, laser_pose, odom_pose) + "\n")
            else:
                v, w = (odom.v, odom.w) if odom is not None else (0.0, 0.0)
                fh.write(format_robotlaser1(scan, laser_pose, odom_pose, v=v, w=w) + "\n")


def _write_mines(records: Iterator[Any], dst: Path, *, storage: str) -> None:
    from seeknav.errors import BadInput
    from seeknav.geometry import Pose2
    from seeknav.io.mines import MINES_ROBOT, format_mines_line
    from seeknav.sensors.laser import HOKUYO_URG04LX

    spec = HOKUYO_URG04LX
    robot = MINES_ROBOT
    left = right = 0
    written: Pose2 | None = None  # the odometry pose the counts so far give
    with _text_output(dst) as fh:
        for rec in records:
            scan = rec.scan
            if len(scan) != spec.n_beams or not (
                math.isclose(scan.angle_min, spec.angle_min, abs_tol=1e-6)
                and math.isclose(scan.angle_increment, spec.angle_increment, rel_tol=1e-6)
            ):
                raise BadInput(f"the Mines log holds {spec.n_beams} URG-04LX beams; this scan has {len(scan)} "
                               f"from {math.degrees(scan.angle_min):.2f} deg", source=rec.source,
                               line=rec.line, field="ranges")
            target = rec.odometry.odom_T_base if rec.odometry is not None else (written or Pose2.identity())
            if written is None:
                written = target
            else:
                dl, dr = robot.counts_for(written.between(target))
                dl, dr = round(dl), round(dr)
                left, right = left + dl, right + dr
                written = written @ robot.increment(dl, dr)
            fh.write(format_mines_line(rec.stamp, left, right, _clean_ranges(scan.ranges)) + "\n")


def run(args: argparse.Namespace) -> int:
    summary = convert_log(args.input, args.output, from_format=args.from_format, to_format=args.to_format,
                          on_error=args.on_error, max_scans=args.max_scans, storage=args.storage,
                          overwrite=args.overwrite)
    if args.json:
        print_json(summary)
    else:
        skipped = f", {summary['skipped']} malformed lines left out" if summary["skipped"] else ""
        print(f"{summary['input']} ({summary['from']}) -> {summary['output']} ({summary['to']}): "
              f"{summary['scans']} scans, {summary['odometry']} with odometry, "
              f"{summary['logged_poses']} with a logged pose{skipped}")
    return 0
