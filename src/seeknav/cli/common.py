"""What every subcommand shares: standard options, progress bars, errors and JSON output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

__all__ = ["describe", "about", "add_seed", "seed_value", "number_in", "count_in", "add_out", "add_json",
           "progress", "print_json", "json_safe", "ensure_out_dir",
           "ensure_out_file", "add_robot", "robot_options", "ROBOT_HELP"]


def describe(doc: str | None) -> str:
    """A module docstring as ``--help`` text (reST literals shown plain)."""
    return (doc or "").replace("``", "")


def seed_value(text: str) -> int:
    """A ``--seed``: a non-negative integer (what ``numpy.random.default_rng`` accepts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {value}")
    return value


@contextmanager
def about(source: Any) -> Iterator[None]:
    """Name ``source`` (the input being processed) in a :class:`~seeknav.errors.BadInput` raised
    inside the block that names no file itself (an image too small for a detector ...)."""
    from seeknav.errors import BadInput

    try:
        yield
    except BadInput as exc:
        if exc.source is not None:
            raise
        raise type(exc)(exc.message, source=source, line=exc.line, field=exc.field) from None


def number_in(lo: float, hi: float, *, lo_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``);
    the usage error names the range."""

    def parse(text: str) -> float:
        from seeknav.errors import BadInput
        from seeknav.limits import check_number

        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid number: {text!r}") from None
        try:
            return check_number(value, "value", lo=lo, hi=hi, lo_open=lo_open)
        except BadInput as exc:
            raise argparse.ArgumentTypeError(exc.message) from None

    parse.__name__ = "number"
    return parse


def count_in(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer in ``[lo, hi]``; the usage error names the range."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is out of range [{lo}, {hi}]")
        return value

    parse.__name__ = "int"
    return parse


def add_seed(parser: argparse.ArgumentParser, default: int | None = None) -> None:
    """``--seed``: with ``default=None`` the seed defaults to the scenario's own."""
    what = "the scenario's own seed" if default is None else str(default)
    parser.add_argument(
        "--seed", type=seed_value, default=default,
        help=f"seed of the run's random generator (default: {what}); the same seed gives the same result",
    )


def add_out(parser: argparse.ArgumentParser, default: str | None = None, *, required: bool = False) -> None:
    parser.add_argument(
        "--out", type=Path, default=None if default is None else Path(default), required=required, metavar="DIR",
        help="folder for the outputs (created; files in it are replaced atomically)"
        + (f" (default: {default})" if default else ""),
    )


def add_json(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def ensure_out_dir(path: Path, option: str = "--out") -> Path:
    """Create the output folder (and parents) and claim it for this run (a lock, see
    :func:`seeknav.io.outdir.claim`); a file in the way, or another run writing there, is a
    usage error naming ``option``."""
    from seeknav.errors import BadInput

    if path.exists() and not path.is_dir():
        raise BadInput("exists and is not a folder", source=path, field=option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot create the folder: {exc.strerror or exc.__class__.__name__}", source=path,
                       field=option) from None
    from seeknav.io.outdir import claim

    claim(path, option=option)  # the run owns it: a lock, stale temporaries gone (seeknav.io.outdir)
    return path


def ensure_out_file(path: Path, option: str) -> Path:
    """Check that ``path`` can be an output file: not a folder, and in a folder that is one
    (created when missing); a usage error otherwise, naming the file and ``option``."""
    from seeknav.errors import BadInput

    if path.is_dir():
        raise BadInput("is a folder, not a file", source=path, field=option)
    parent = path.parent
    if parent.exists() and not parent.is_dir():
        raise BadInput(f"{parent} is not a folder", source=path, field=option)
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot create its folder: {exc.strerror or exc.__class__.__name__}", source=path,
                       field=option) from None
    from seeknav.io.outdir import clean_stale_temps

    clean_stale_temps(parent)
    return path


def json_safe(data: Any) -> Any:
    """``data`` with every float that is not finite (NaN, inf) as ``None``: JSON has no NaN."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: json_safe(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [json_safe(v) for v in data]
    return data


def print_json(data: Any) -> None:
    """Print ``data`` as strict JSON (a value that is not a finite number is printed as null)."""
    json.dump(json_safe(data), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


@contextmanager
def progress(total: float, description: str, *, enabled: bool | None = None) -> Iterator[Callable[[float], None]]:
    """A progress bar on a terminal (stderr), nothing otherwise.

    Yields ``update(completed)``, taking the absolute amount done so far.
    """
    show = sys.stderr.isatty() if enabled is None else enabled
    if not show:
        yield lambda completed: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=total)
        yield lambda completed: bar.update(task, completed=completed)


def add_localization(parser: argparse.ArgumentParser, default: str, *, what: str = "") -> None:
    """``--localization`` (:data:`seeknav.localization.LOCALIZATIONS`) and ``--slam-method``
    (:data:`seeknav.localization.SLAM_METHODS`); read them back with :func:`slam_method_of`."""
    from seeknav.localization import LOCALIZATIONS, SLAM_METHODS

    parser.add_argument("--localization", choices=LOCALIZATIONS, default=default,
                        help=f"how the robot knows where it is{what} (default: {default})")
    parser.add_argument("--slam-method", choices=SLAM_METHODS, default=None,
                        help="with --localization slam: pose-graph SLAM (graph, the default) or the particle "
                             "filter (gmapping)")


def slam_method_of(args: argparse.Namespace) -> str:
    """The SLAM method of :func:`add_localization`'s options (``graph`` unless given).

    Raises
    ------
    seeknav.errors.BadInput
        ``--slam-method`` without ``--localization slam``.
    """
    from seeknav.errors import BadInput

    if args.slam_method is not None and args.localization != "slam":
        raise BadInput(f"needs --localization slam, got --localization {args.localization}", field="--slam-method")
    return args.slam_method or "graph"


ROBOT_HELP = """\
Robot (--robot): sim (the default) runs the built-in simulator of --scenario. ros2 drives any
ROS 2 robot over rmw_zenoh in real time: scan (sensor_msgs/LaserScan), odom (nav_msgs/Odometry),
tf_static (the laser's and the camera's mounting), camera/image_raw or camera/image_raw/compressed
with camera/camera_info, cmd_vel (geometry_msgs/Twist) out, and with --bumper-topic a
std_msgs/Bool contact, all in --namespace; it joins the local rmw_zenoh router
(tcp/localhost:7447) unless --connect names the endpoints to reach (a router elsewhere, or the
robot's own session in peer mode). naoqi drives a NAO at --naoqi URL (the naoqi extra). With a
real robot the laser, the camera and their mounting come from the robot; the scenario gives only
the target (its training images, its width) and the robot's kind and radius; the map frame is
where the robot starts; there is no ground truth, so the report gives the mission's own check
at arrival (re-recognition and the laser distance) and no true positions or distances.
"""
"""What ``--robot`` does, for a command's ``--help`` (see :func:`add_robot`)."""


def add_robot(parser: argparse.ArgumentParser) -> None:
    """``--robot sim|ros2|naoqi`` and the options of each real robot (:mod:`seeknav.backends`);
    read them back with :func:`robot_options`."""
    from seeknav.backends import ROBOTS

    g = parser.add_argument_group("robot", "which robot runs the mission (sim, or a real one in real time)")
    g.add_argument("--robot", choices=ROBOTS, default=None,
                   help="sim: the simulator (default; naoqi when --naoqi is given); ros2: a ROS 2 robot over "
                        "rmw_zenoh; naoqi: a NAO")
    g.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="--robot ros2: a Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable; "
                        "default: the local rmw_zenoh router, tcp/localhost:7447)")
    g.add_argument("--namespace", default="", metavar="NS",
                   help="--robot ros2: the ROS namespace of the robot's topics, e.g. /robot1 (default none)")
    g.add_argument("--domain-id", type=count_in(0, 232), default=0, metavar="N",
                   help="--robot ros2: the ROS domain id, 0..232 (default 0, as ROS_DOMAIN_ID)")
    g.add_argument("--bumper-topic", default=None, metavar="TOPIC",
                   help="--robot ros2: a std_msgs/Bool contact topic, e.g. bumper (default: no bumper)")
    g.add_argument("--naoqi", default=None, metavar="URL",
                   help="--robot naoqi: the robot's NAOqi URL, e.g. tcp://nao.local:9559 (implies --robot naoqi)")
    g.add_argument("--laser-port", default=None, metavar="PORT",
                   help="--robot naoqi: read the head's URG-04LX on this serial port with seeknav's driver "
                        "instead of NAOqi's laser values in ALMemory")


def robot_options(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """The robot's name and the keyword options of :func:`seeknav.backends.open_robot` from
    :func:`add_robot`'s options, checked (:func:`seeknav.backends.check_robot_options`) before
    anything runs. Without ``--robot`` the robot is ``naoqi`` when ``--naoqi`` names one, else ``sim``.

    Raises
    ------
    seeknav.errors.BadInput
        An option the chosen robot does not take, or a bad value; one line naming the option.
    """
    from seeknav.backends import check_robot_options

    name = args.robot or ("naoqi" if args.naoqi is not None else "sim")  # --naoqi alone names the robot
    options = {"connect": tuple(args.connect), "namespace": args.namespace, "domain_id": args.domain_id,
               "naoqi": args.naoqi, "bumper": args.bumper_topic, "laser_port": args.laser_port}
    check_robot_options(name, **options)
    return name, options
