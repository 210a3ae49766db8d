"""``seeknav demo``: the one-minute tour.

Runs the humanoid scenario ``nao-three-landmarks`` in the simulator: the robot drives the
scenario's script while its laser, camera and odometry are recorded. Look at
``DIR/world.png`` and ``DIR/camera.png`` afterwards. (The full landmark mission, with
recognition, EKF-SLAM and speech, replaces the scripted drive when it lands.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seeknav.cli.common import describe, add_json, add_out, add_seed, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the one-minute demo in the simulator", description=describe(__doc__),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="nao-three-landmarks", metavar="NAME|PATH",
                   help="scenario to run (default: nao-three-landmarks)")
    add_out(p, "demo-out")
    add_seed(p)
    add_json(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from seeknav.cli.sim import record_scenario

    out = Path(args.out)
    report = record_scenario(args.scenario, out, seed=args.seed)
    if args.json:
        print_json(report)
        return 0
    print(f"seeknav demo: {report['scenario']} ({report['robot']} robot, seed {report['seed']})")
    print(f"  simulated {report['simulated_s']:.1f} s in {report['wall_time_s']:.1f} s of wall time")
    print(f"  recorded {report['scans']} laser scans and {report['frames']} camera frames into {out / 'bag'}")
    print(f"  odometry drifted {report['odometry_error_m']:.3f} m from the true path")
    print(f"  pictures: {out / 'world.png'}, {out / 'camera.png'}")
    return 0
