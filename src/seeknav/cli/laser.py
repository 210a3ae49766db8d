"""``seeknav laser``: record a Hokuyo URG-04LX into a ROS 2 bag, or emulate one on a pty.

Recording: ``seeknav laser --port /dev/ttyACM0 --out BAG --scans 100`` streams scans (SCIP 2.0
``MD``) into the ROS 2 bag folder BAG (``sensor_msgs/msg/LaserScan`` on ``/scan``, frame
``laser``), until the scan count or the duration is reached or Ctrl-C is pressed; the bag is
closed properly in every case. A device that goes away is reconnected with a bounded back-off.

Emulation: ``seeknav laser --emulate`` opens a pseudo-terminal that answers like a URG-04LX,
prints its path on the first line of stdout and runs until Ctrl-C (or ``--duration``). Its
scans come from the simulator (``--scenario``, the robot standing at its start) or from the
scans of a ROS 2 bag (``--replay``). Give ``--link PATH`` for a stable path to the pty.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from seeknav.cli.common import add_json, add_seed, count_in, describe, number_in, print_json, progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("laser", help="record a URG-04LX into a ROS 2 bag, or emulate one on a pty",
                       description=describe(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--port", metavar="DEVICE", help="the sensor's serial port (a path or a pyserial URL)")
    mode.add_argument("--emulate", action="store_true", help="start an emulated URG-04LX on a pty")
    p.add_argument("--out", type=Path, metavar="BAG", help="the ROS 2 bag folder to write (with --port; replaced)")
    stop = p.add_mutually_exclusive_group()
    stop.add_argument("--scans", type=count_in(1, 10**9), metavar="N", help="stop after N scans")
    stop.add_argument("--duration", type=number_in(0.0, 86400.0, lo_open=True), metavar="S",
                   help="stop after S seconds (recording: wall time; emulation: how long the emulator runs)")
    p.add_argument("--topic", default="/scan", help="the bag topic (default: /scan)")
    p.add_argument("--encoding", type=int, choices=(2, 3), default=3,
                   help="characters per reading: 3 (MD, the default) or 2 (MS, readings up to 4.095 m)")
    p.add_argument("--timeout", type=number_in(0.0, 60.0, lo_open=True), default=1.0, metavar="S",
                   help="seconds without an answer before the device counts as silent (default: 1)")
    p.add_argument("--scenario", default="lab-five-goals", metavar="NAME|PATH",
                   help="with --emulate: the simulated world the scans come from (default: lab-five-goals)")
    p.add_argument("--replay", type=Path, metavar="BAG", help="with --emulate: replay the scans of this ROS 2 bag")
    p.add_argument("--link", type=Path, metavar="PATH", help="with --emulate: also make PATH a link to the pty")
    p.add_argument("--speed", type=number_in(0.0, 1000.0, lo_open=True), default=1.0,
                   help="with --emulate: emulated seconds per real second (default: 1)")
    add_seed(p)
    add_json(p)
    p.set_defaults(run=run)


def _positive(value: float | None, option: str) -> float | None:
    from seeknav.errors import BadInput

    if value is not None and not (value > 0 and math.isfinite(value)):
        raise BadInput(f"must be a positive number, got {value}", field=option)
    return value


@contextmanager
def open_sensor(port: str, *, timeout: float = 1.0) -> Iterator[Any]:
    """The URG-04LX at ``port``, open and shaken hands with, closed at the end of the block.

    A port that cannot be opened, or where no sensor answers the handshake, is bad input
    (:class:`~seeknav.errors.BadInput` naming the port and ``--port``); a failure after that
    is the driver's own error (a run that could not finish).
    """
    from seeknav.drivers.errors import DriverError
    from seeknav.drivers.urg import UrgDriver
    from seeknav.errors import BadInput

    driver = UrgDriver(port, timeout=timeout)
    try:
        driver.open()
    except DriverError as exc:
        message = str(exc)
        if message.startswith(f"{port}: "):
            message = message[len(port) + 2:]
        raise BadInput(f"no URG-04LX there: {message}", source=port, field="--port") from None
    try:
        yield driver
    finally:
        driver.close()


def record(port: str, out: Path, *, scans: int | None = None, duration: float | None = None,
           topic: str = "/scan", encoding: int = 3, timeout: float = 1.0,
           show_progress: bool | None = None) -> dict[str, Any]:
    """Stream scans from the sensor at ``port`` into the ROS 2 bag ``out``; returns a summary.

    Stops after ``scans`` scans, ``duration`` seconds of wall time (kept whatever the sensor
    sends: acknowledgements only, bad frames only) or Ctrl-C (whichever comes first; with
    neither, at Ctrl-C). The bag holds every scan yielded before the stop, also when the
    sensor fails: then the bag is closed and :class:`~seeknav.drivers.errors.DriverError` says
    how many scans it holds.
    """
    from seeknav.io.ros2bag import Ros2BagWriter

    from seeknav.drivers.errors import DriverError

    count = 0
    first = last = None
    interrupted = False
    failure: DriverError | None = None
    started = time.monotonic()
    until = None if duration is None else started + duration  # wall time, whatever the sensor sends
    total = float(scans) if scans is not None else (duration or 0.0)
    with open_sensor(port, timeout=timeout) as laser, Ros2BagWriter(out, overwrite=True) as bag, \
            progress(total, f"laser {port}", enabled=show_progress if total else False) as update:
        info = laser.info
        try:
            for scan in laser.stream(count=scans, encoding=encoding, until=until):
                bag.write_scan(topic, scan, scan_time=info.scan_period if info else 0.0)
                count += 1
                first = scan.stamp if first is None else first
                last = scan.stamp
                elapsed = time.monotonic() - started
                update(count if scans is not None else elapsed)
                if duration is not None and elapsed >= duration:
                    break
        except KeyboardInterrupt:
            interrupted = True
        except DriverError as exc:  # the sensor went silent or away: the bag keeps what came before
            failure = exc
        stats = laser.stats.as_dict()
    if failure is not None:
        raise DriverError(f"{failure} (the {count} scans recorded before are in {out})") from None
    return {
        "port": port,
        "bag": str(out),
        "topic": topic,
        "scans": count,
        "first_stamp": first,
        "last_stamp": last,
        "interrupted": interrupted,
        "sensor": {"version": info.version, "parameters": info.parameters} if info else None,
        "driver": stats,
    }


def _scan_source(args: argparse.Namespace) -> tuple[Any, str]:
    from seeknav.drivers.emulator import sequence_source, simulation_source

    if args.replay is not None:
        from seeknav.errors import BadInput
        from seeknav.io.ros2bag import read_ros2_bag
        from seeknav.sensors.laser import LaserScan

        scans = [m for m in read_ros2_bag(args.replay) if isinstance(m, LaserScan)]
        if not scans:
            raise BadInput("the bag holds no LaserScan messages", source=args.replay)
        return sequence_source(scans), f"{len(scans)} scans of {args.replay}"
    from seeknav.sim.scenario import load_scenario
    from seeknav.sim.simulator import Simulation

    scenario = load_scenario(args.scenario)
    return simulation_source(Simulation(scenario, seed=args.seed).robot), f"scenario {scenario.name}"


def emulate(args: argparse.Namespace) -> dict[str, Any]:
    """Run the emulator until Ctrl-C or ``args.duration``; prints the port path first."""
    import numpy as np

    from seeknav.drivers.emulator import UrgEmulator

    source, what = _scan_source(args)
    seed = 0 if args.seed is None else args.seed
    interrupted = False
    with UrgEmulator(source, speed=args.speed, link=args.link, rng=np.random.default_rng(seed)) as emu:
        print(emu.port, flush=True)
        if not args.json:
            print(f"emulating a URG-04LX on {emu.pty_path} ({what}); Ctrl-C stops", file=sys.stderr)
        try:
            threading.Event().wait(args.duration)
        except KeyboardInterrupt:
            interrupted = True
        sent, commands = emu.scans_sent, len(emu.commands)
    return {"port": str(args.link) if args.link else None, "scans_sent": sent, "commands": commands,
            "source": what, "interrupted": interrupted}


def run(args: argparse.Namespace) -> int:
    from seeknav.errors import BadInput

    _positive(args.duration, "--duration")
    _positive(args.timeout, "--timeout")
    if args.emulate:
        _positive(args.speed, "--speed")
        report = emulate(args)
        if args.json:
            print_json(report)
        return 0
    if args.out is None:
        raise BadInput("recording needs --out BAG", field="--out")
    if args.scans is not None and args.scans < 1:
        raise BadInput(f"must be at least 1, got {args.scans}", field="--scans")
    report = record(args.port, args.out, scans=args.scans, duration=args.duration, topic=args.topic,
                    encoding=args.encoding, timeout=args.timeout)
    if args.json:
        print_json(report)
    else:
        print(f"wrote {report['scans']} scans to {args.out} ({args.topic})"
              + (" (interrupted)" if report["interrupted"] else ""))
    return 0
