"""``seeknav info FILE``: what a laser log holds.

For a CARMEN log, a Mines URG-04LX ``.dat`` log or a ROS 2 bag: the format, the time span and
duration of its scans, how many scans and beams (and the scanner's field of view and range),
whether it has odometry and a logged pose, how many stamps do not increase, and its topics
(a bag's topics; a CARMEN log's message names; the Mines log's one record kind) with their
message counts and mean rates. A malformed log ends with a one-line error naming the file and
line (exit 2) unless ``--on-error skip``, which counts the malformed lines instead.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

from seeknav.cli.common import add_json, describe, print_json

__all__ = ["add_parser", "run", "log_info"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="summarize a laser log: duration, scans, beams, topics and rates",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", type=Path, metavar="FILE", help="CARMEN log, Mines .dat log or ROS 2 bag")
    p.add_argument("--format", choices=("carmen", "mines", "ros2"), default=None,
                   help="the log's format (default: detected from its content)")
    p.add_argument("--on-error", choices=("raise", "skip"), default="raise",
                   help="stop at a malformed line (raise, the default) or count it and go on (skip)")
    add_json(p)
    p.set_defaults(run=run)


def _rate(count: int, first: float | None, last: float | None) -> float | None:
    """Mean messages per second, ``None`` when the span is empty."""
    if count < 2 or first is None or last is None or not last > first:
        return None
    return (count - 1) / (last - first)


def _topic(name: str, msgtype: str, count: int, first: float | None, last: float | None) -> dict[str, Any]:
    rate = _rate(count, first, last)
    return {"name": name, "type": msgtype, "count": count, "rate_hz": None if rate is None else round(rate, 6)}


def _bag_topics(path: Path) -> list[dict[str, Any]]:
    """Every topic of a bag with its count and rate, from the messages' bag timestamps (counted
    as read, never taken from ``metadata.yaml``; nothing decoded)."""
    from rosbags.highlevel import AnyReader

    from seeknav.errors import BadInput
    from seeknav.io.ros2bag import Ros2BagReader

    bag = Ros2BagReader(path)  # validates the bag (BadInput otherwise)
    span: dict[str, list[float]] = {}
    try:
        with AnyReader([bag.path]) as reader:
            for conn, ts, _raw in reader.messages():
                s = span.setdefault(conn.topic, [math.inf, -math.inf, 0])
                t = ts * 1e-9
                s[0], s[1], s[2] = min(s[0], t), max(s[1], t), s[2] + 1
    except Exception as err:  # a truncated storage file
        raise BadInput(f"cannot read the bag: {type(err).__name__}: {err}", source=bag.path) from err
    out = []
    for name, topic in bag.topics().items():
        first, last, count = span.get(name, (None, None, 0))  # counted, not the metadata's claim
        out.append(_topic(name, topic.msgtype, count, first, last))
    return out


def _carmen_topics(path: Path) -> list[dict[str, Any]]:
    """CARMEN message names with counts and rates (from each line's ``ipc_timestamp``)."""
    from seeknav.io.text import numbered_lines, open_text

    stats: dict[str, list[Any]] = {}
    with open_text(path) as fh:
        for _, text in numbered_lines(fh, source=path):
            tokens = text.split()
            if not tokens or tokens[0].startswith("#"):
                continue
            s = stats.setdefault(tokens[0], [0, None, None])
            s[0] += 1
            if tokens[0] != "PARAM" and len(tokens) >= 4:
                try:
                    t = float(tokens[-3])
                except ValueError:
                    continue
                s[1] = t if s[1] is None else min(s[1], t)
                s[2] = t if s[2] is None else max(s[2], t)
    return [_topic(name, "carmen", count, first, last) for name, (count, first, last) in sorted(stats.items())]


def log_info(path: str | os.PathLike[str], *, format: str | None = None, on_error: str = "raise") -> dict[str, Any]:
    """A summary of the laser log at ``path`` (see the module docstring for its fields).

    Raises
    ------
    BadInput
        ``path`` is no log seeknav reads, or a line is malformed (with ``on_error="raise"``).
    """
    from seeknav.io.laserlog import read_laser_log

    log = read_laser_log(path, on_error=on_error, format=format)  # type: ignore[arg-type]
    scans = odometry = logged = not_increasing = 0
    beams: set[int] = set()
    first = last = prev = None
    fov = range_max = None
    for rec in log:
        scans += 1
        beams.add(len(rec.scan))
        odometry += rec.odometry is not None
        logged += rec.logged_pose is not None
        if prev is not None and rec.stamp <= prev:
            not_increasing += 1
        prev = rec.stamp
        first = rec.stamp if first is None else min(first, rec.stamp)
        last = rec.stamp if last is None else max(last, rec.stamp)
        if fov is None:
            fov = math.degrees(abs(rec.scan.angle_max - rec.scan.angle_min))
            range_max = rec.scan.range_max
    if log.format == "ros2":
        topics = _bag_topics(log.path)
    elif log.format == "carmen":
        topics = _carmen_topics(log.path)
    else:
        topics = [_topic("scan", "mines: URG-04LX ranges and wheel encoder counts", scans, first, last)]
    rate = _rate(scans, first, last)
    return {
        "file": str(log.path),
        "format": log.format,
        "start": first,
        "end": last,
        "duration_s": None if first is None else last - first,
        "scans": scans,
        "beams": sorted(beams),
        "field_of_view_deg": None if fov is None else round(fov, 6),
        "range_max_m": range_max,
        "scan_rate_hz": None if rate is None else round(rate, 6),
        "odometry": odometry > 0,
        "scans_with_odometry": odometry,
        "logged_poses": logged,
        "stamps_not_increasing": not_increasing,
        "skipped": log.skipped_count,
        "topics": topics,
    }


def run(args: argparse.Namespace) -> int:
    info = log_info(args.file, format=args.format, on_error=args.on_error)
    if args.json:
        print_json(info)
        return 0
    duration = "-" if info["duration_s"] is None else f"{info['duration_s']:.3f} s"
    rate = "-" if info["scan_rate_hz"] is None else f"{info['scan_rate_hz']:.2f} Hz"
    print(f"{info['file']}: {info['format']}")
    span = "" if info["start"] is None else f" ({info['start']} .. {info['end']})"
    print(f"  duration  {duration}{span}")
    fov = "-" if info["field_of_view_deg"] is None else f"{info['field_of_view_deg']} deg"
    reach = "-" if info["range_max_m"] is None else f"{info['range_max_m']} m"
    beams = "/".join(map(str, info["beams"])) or "no"
    print(f"  scans     {info['scans']} at {rate}, {beams} beams, {fov}, range max {reach}")
    print(f"  odometry  {'yes' if info['odometry'] else 'no'} ({info['scans_with_odometry']} scans); "
          f"logged poses {info['logged_poses']}; stamps not increasing {info['stamps_not_increasing']}"
          + (f"; malformed lines skipped {info['skipped']}" if info["skipped"] else ""))
    print("  topics")
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    for t in info["topics"]:
        r = "-" if t["rate_hz"] is None else f"{t['rate_hz']:.2f} Hz"
        print(f"    {t['name']:<{width}}  {t['count']:>7}  {r:>10}  {t['type']}")
    return 0
