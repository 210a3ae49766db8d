"""``seeknav sim``: drive a robot through a scenario and record what its sensors saw.

The robot follows the scenario's script (measured on odometry). The laser scans, odometry,
camera frames and transforms go into a ROS 2 bag (``DIR/bag``, sqlite3 storage, readable by
``ros2 bag play`` and rosbags); the true and odometry trajectories into TUM files; a picture
of the world with both paths into ``DIR/world.png``, a contact sheet of camera frames into
``DIR/camera.png`` and a summary into ``DIR/report.json``. With the ``foxglove`` extra installed,
the run also goes into ``DIR/run.mcap`` (Foxglove schemas: scans, TF, camera, trajectories).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from seeknav.cli.common import add_json, add_out, add_seed, describe, ensure_out_dir, number_in, print_json, progress

TOPICS = {
    "scan": "/scan",
    "odom": "/odom",
    "image": "/camera/image_raw",
    "camera_info": "/camera/camera_info",
    "truth": "/ground_truth/pose",
}


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="drive a scenario's script in the simulator and record it", description=describe(__doc__),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="nao-three-landmarks", metavar="NAME|PATH",
                   help="a shipped scenario name (see 'seeknav scenarios') or a scenario YAML file "
                        "(default: nao-three-landmarks)")
    add_out(p, "sim-out")
    add_seed(p)
    p.add_argument("--duration", type=number_in(0.0, 86400.0, lo_open=True), default=None, metavar="S",
                   help="stop after this many simulated seconds (default: when the script ends, at most 600 s)")
    p.add_argument("--no-camera", action="store_true", help="record no camera frames (faster)")
    add_json(p)
    p.set_defaults(run=run)


def contact_sheet(frames: list[tuple[float, np.ndarray]], *, columns: int = 4, width: int = 320) -> np.ndarray:
    """Tile up to ``3 * columns`` frames, evenly spread over the run, into one grey image."""
    import cv2

    if not frames:
        return np.zeros((1, 1), np.uint8)
    picks = np.unique(np.linspace(0, len(frames) - 1, min(len(frames), 3 * columns)).round().astype(int))
    tiles = []
    for i in picks:
        stamp, img = frames[i]
        h = int(round(img.shape[0] * width / img.shape[1]))
        tile = cv2.resize(img, (width, h), interpolation=cv2.INTER_AREA)
        cv2.putText(tile, f"t={stamp:.1f}s", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 2, cv2.LINE_AA)
        cv2.putText(tile, f"t={stamp:.1f}s", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 0, 1, cv2.LINE_AA)
        tiles.append(tile)
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[r : r + columns]) for r in range(0, len(tiles), columns)]
    return np.vstack(rows)


def record_scenario(
    scenario_name: str | Path,
    out: Path,
    *,
    seed: int | None = None,
    duration: float | None = None,
    camera: bool = True,
    show_progress: bool | None = None,
) -> dict[str, Any]:
    """Run a scenario's script in the simulator and write the recording into ``out``.

    Returns the report (also written to ``out/report.json``).
    """
    import cv2

    from seeknav.io.atomic import atomic_path, write_json_atomic
    from seeknav.io.foxglove import FoxgloveMcapWriter, foxglove_available
    from seeknav.io.ros2bag import Ros2BagWriter
    from seeknav.io.ros_msgs import static_frames
    from seeknav.io.tum import write_tum
    from seeknav.sim.scenario import load_scenario
    from seeknav.sim.script import ScriptRunner
    from seeknav.sim.simulator import Simulation
    from seeknav.viz.world import save_figure, world_figure

    scenario = load_scenario(scenario_name)
    ensure_out_dir(out)
    sim = Simulation(scenario, seed=seed)
    robot = sim.robot
    cfg = scenario.robot
    speed = 0.3 if cfg.kind == "differential" else cfg.walk.max_step_x / cfg.walk.step_period
    runner = ScriptRunner(scenario.script, speed=speed, turn_rate=0.6 if cfg.kind == "differential" else 0.5)
    limit = 600.0 if duration is None else float(duration)
    if not (limit > 0 and math.isfinite(limit)):
        from seeknav.errors import BadInput

        raise BadInput(f"must be a positive number of seconds, got {duration}", field="--duration")
    dt = cfg.laser.spec.scan_time
    frames: list[tuple[float, np.ndarray]] = []
    odom_stamps: list[float] = []
    odom_poses = []
    counts = {"scans": 0, "frames": 0, "dropped_scans": 0}
    started = time.perf_counter()
    last_scan = None
    fox = FoxgloveMcapWriter(out / "run.mcap") if foxglove_available() else None
    with Ros2BagWriter(out / "bag", overwrite=True) as bag, fox or contextlib.nullcontext(), \
            progress(limit, f"sim {scenario.name}", enabled=show_progress) as update:
        mount = robot.camera.mount if camera and robot.camera is not None else None
        for parent, child, pose, z, rotation in static_frames(robot.base_T_laser, laser_z=cfg.laser.height,
                                                              camera_mount=mount):
            bag.write_tf_static(0.0, parent, child, pose, z=z, rotation=rotation)
            if fox:
                fox.write_transform("/tf", 0.0, parent, child, pose, z=z, rotation=rotation)
        expected = 0
        while sim.time < limit - 1e-9:
            status = runner.tick(robot)
            if status == "done" and duration is None:
                break
            robot.step(dt)
            expected += 1
            odom = robot.odometry()
            bag.write_odometry(TOPICS["odom"], odom)
            bag.write_tf(odom.stamp, "odom", "base_link", odom.odom_T_base)
            bag.write_pose(TOPICS["truth"], sim.time, sim.truth.pose(), frame_id="map")
            if fox:
                fox.write_transform("/tf", odom.stamp, "odom", "base_link", odom.odom_T_base)
            odom_stamps.append(odom.stamp)
            odom_poses.append(odom.odom_T_base)
            scan = robot.latest_scan()
            if scan is not None:
                bag.write_scan(TOPICS["scan"], scan, time_increment=cfg.laser.spec.time_increment,
                               scan_time=cfg.laser.spec.scan_time)
                if fox:
                    fox.write_scan(TOPICS["scan"], scan)
                counts["scans"] += 1
                last_scan = scan
            if camera:
                frame = robot.latest_image()
                if frame is not None:
                    bag.write_image(TOPICS["image"], frame)
                    bag.write_camera_info(TOPICS["camera_info"], frame)
                    if fox:
                        fox.write_image(TOPICS["image"], frame, compression="jpeg")
                    frames.append((frame.stamp, frame.image))
                    counts["frames"] += 1
            update(sim.time)
        counts["dropped_scans"] = expected - counts["scans"]
        if fox:
            fox.write_poses("/ground_truth/trajectory", sim.time, [s.map_T_base for s in sim.truth.trajectory()])
            fox.write_poses("/odometry/trajectory", sim.time, odom_poses, frame_id="odom")
    wall = time.perf_counter() - started

    truth = sim.truth.trajectory()
    write_tum(out / "truth.tum", [s.stamp for s in truth], [s.map_T_base for s in truth])
    write_tum(out / "odometry.tum", odom_stamps, odom_poses)
    start = cfg.start
    scan_points = None
    if last_scan is not None:
        map_T_laser = sim.truth.pose() @ robot.base_T_laser
        scan_points = map_T_laser.transform_points(last_scan.points())
    fig = world_figure(
        scenario.world,
        title=f"{scenario.name} (seed {sim_seed(scenario, seed)}): {sim.time:.1f} s simulated",
        goals=scenario.goals,
        truth=[s.map_T_base for s in truth],
        odometry=[start @ p for p in odom_poses],
        scan_points=scan_points,
    )
    save_figure(fig, out / "world.png")
    if frames:
        with atomic_path(out / "camera.png") as tmp:
            if not cv2.imwrite(str(tmp), contact_sheet(frames)):
                raise OSError(f"could not write {out / 'camera.png'}")
    final = sim.truth.pose()
    odom_final = start @ odom_poses[-1] if odom_poses else start
    report = {
        "scenario": scenario.name,
        "scenario_file": scenario.source,
        "robot": cfg.kind,
        "seed": sim_seed(scenario, seed),
        "simulated_s": round(sim.time, 6),
        "wall_time_s": round(wall, 3),
        "script_done": runner.done,
        **counts,
        "bumps": sim.truth.bumps(),
        "final_pose": {"x": final.x, "y": final.y, "theta": final.theta},
        "odometry_error_m": round(final.distance_to(odom_final), 6),
        "outputs": {
            "bag": "bag",
            "truth": "truth.tum",
            "odometry": "odometry.tum",
            "world": "world.png",
            **({"camera": "camera.png"} if frames else {}),
            **({"mcap": "run.mcap"} if fox else {}),
        },
        "topics": {k: v for k, v in TOPICS.items() if camera or k not in ("image", "camera_info")},
    }
    write_json_atomic(out / "report.json", report)
    return report


def sim_seed(scenario: Any, seed: int | None) -> int:
    return scenario.seed if seed is None else int(seed)


def run(args: argparse.Namespace) -> int:
    report = record_scenario(args.scenario, args.out, seed=args.seed, duration=args.duration,
                             camera=not args.no_camera)
    if args.json:
        print_json(report)
    else:
        print(
            f"{report['scenario']}: {report['simulated_s']:.1f} s simulated in {report['wall_time_s']:.1f} s, "
            f"{report['scans']} scans, {report['frames']} frames, odometry drift {report['odometry_error_m']:.3f} m"
        )
        print(f"wrote {args.out}/: bag/ world.png truth.tum odometry.tum report.json"
              + (" camera.png" if report["frames"] else "") + (" run.mcap" if "mcap" in report["outputs"] else ""))
    return 0
