"""seeknav find-object: the wheeled robot's find-object mission, in the simulator or on a robot.

The robot is trained on images of an object (--train IMG..., or by default the scenario's own
target poster texture), explores the unknown world by frontier exploration on a grid mapped
from the poses of its localization (--localization: grid SLAM by default, pose-graph or with
--slam-method gmapping the particle filter; laser-odometry; wheel odometry), recognizes the
object in its camera frames, confirms it over several frames, locates it with the laser
(range along the camera bearing) and by DLT triangulation from two or more views, plans to a
stand-off pose in front of it (along the normal of its board, as the laser sees it), drives
there, recognizes it again and measures its distance to the board with the laser (success
needs the stand-off distance within 0.1 m), and says what it does at every stage, a time
limit (--max-time, seconds of the robot's clock) and a lost connection included.

Writes into DIR: report.json (success, status and reason, the check at arrival, the object's
estimated position, the laser and the triangulated estimates, the spoken lines with times,
path length, the robot's and wall time; with the simulator also the object's true position,
the final true distance from the robot's centre to the object's centre and the clearance
between the robot's body and the object's board, coverage at detection),
trajectory.png (the map, the paths and the object), recognitions/*.png (the matches on the
object), trace.json (the tick-by-tick trace), speech/*.wav (when espeak-ng is installed) and
run.mcap (a Foxglove log: scans, poses, camera frames with detections, spoken lines, the map).
Exit code 0 when the robot reached the object, 1 when it did not, 2 for bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from seeknav.cli.common import (
    ROBOT_HELP, add_json, add_localization, add_out, add_robot, add_seed, describe, ensure_out_dir, number_in,
    print_json, progress, robot_options, slam_method_of,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("find-object", help="explore, recognize an object, locate it and drive to it",
                       description=describe(__doc__), epilog=ROBOT_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--train", type=Path, nargs="+", default=None, metavar="IMG",
                   help="training images of the object (default: the scenario's target poster texture)")
    p.add_argument("--scenario", default="lab-five-goals", metavar="NAME|PATH",
                   help="scenario with a target object (default: lab-five-goals)")
    add_out(p, required=True)
    add_seed(p)
    add_json(p)
    p.add_argument("--method", default="surf",
                   help="feature method of the recognizer (default: surf, with its bilateral + contrast prefilter)")
    p.add_argument("--standoff", type=number_in(0.0, 10.0, lo_open=True), default=0.40, metavar="M",
                   help="distance from the object's centre to the stand-off pose, m (default 0.40)")
    p.add_argument("--max-time", type=number_in(0.0, 86400.0, lo_open=True), default=600.0, metavar="S",
                   help="seconds of the robot's clock at most (simulated with --robot sim; default 600)")
    add_localization(p, "slam")
    p.add_argument("--aloud", action="store_true", help="also speak aloud when a sound device exists")
    p.add_argument("--quiet", action="store_true", help="do not echo the spoken lines")
    add_robot(p)
    p.set_defaults(run=run)


def _round(values: Any, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in values]


def final_distances(robot_xy: Sequence[float], poster: Any, *, robot_radius: float) -> dict[str, float]:
    """The true distances at the end: robot centre to object centre, and the clearance (robot
    centre to the object's board segment, minus the robot's radius), metres."""
    import numpy as np

    p = np.asarray(robot_xy, dtype=float)
    a, b = np.asarray(poster.start, dtype=float), np.asarray(poster.end, dtype=float)
    t = float(np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
    to_board = float(np.linalg.norm(p - (a + t * (b - a))))
    return {"final_distance_m": round(float(np.linalg.norm(p - poster.center[:2])), 4),
            "final_clearance_m": round(to_board - robot_radius, 4)}


def run_find_object(
    scenario_name: str | Path,
    out: Path,
    *,
    train: Sequence[Path] | None = None,
    seed: int | None = None,
    method: str = "surf",
    config: Any = None,
    max_time: float = 600.0,
    aloud: bool = False,
    echo=None,
    show_progress: bool | None = None,
    record: bool = True,
    localization: str = "slam",
    slam_method: str = "graph",
    robot: str = "sim",
    connection: Mapping[str, Any] | None = None,
    connect_timeout: float = 30.0,
) -> dict[str, Any]:
    """Run the find-object mission in a scenario, write its outputs into ``out``; the report.

    ``train``: image files of the object (default: the scenario's target poster textures);
    ``record=False`` skips the MCAP log; ``localization`` and ``slam_method`` as
    :func:`seeknav.localization.make_localizer` has them. ``robot`` and ``connection`` (the
    keyword options of :func:`seeknav.backends.open_robot`: ``connect``, ``namespace``,
    ``domain_id``, ``naoqi``, ``bumper``) pick the robot; a real one is waited for
    ``connect_timeout`` seconds, and its report has no ground truth (``"ground_truth": null``).
    """
    import cv2
    import numpy as np

    from seeknav.backends import check_robot_options, drive_mission, open_robot
    from seeknav.errors import BadInput
    from seeknav.geometry import Pose2
    from seeknav.io.atomic import atomic_path, write_json_atomic
    from seeknav.io.foxglove import FoxgloveMcapWriter, ImageDetection, RobotRecorder, foxglove_available
    from seeknav.io.images import read_gray
    from seeknav.mission.find_object import FindObjectConfig, FindObjectMission
    from seeknav.sim.scenario import load_scenario
    from seeknav.vision.features import create_method
    from seeknav.vision.affine_views import DEFAULT_TILTS
    from seeknav.vision.recognition import make_recognizer
    from seeknav.viz.matches import draw_matches

    connection = dict(connection or {})
    check_robot_options(robot, **connection)
    scenario = load_scenario(scenario_name)
    if robot == "sim" and scenario.robot.camera is None:
        raise BadInput("the find-object mission needs a robot with a camera", source=scenario.source,
                       field="robot.camera")
    targets = [p for p in scenario.world.posters if p.role == "target"]
    if not targets:
        raise BadInput("the scenario has no target object (a landmark with role: target)", source=scenario.source,
                       field="landmarks")
    target = targets[0]
    if train:
        images = [read_gray(path) for path in train]
        for path, img in zip(train, images):
            if min(img.shape) < 16:
                raise BadInput(f"image is {img.shape[1]}x{img.shape[0]}, too small to train on", source=path)
    else:
        images = [p.texture for p in targets]
    if not (math.isfinite(max_time) and max_time > 0):
        raise BadInput(f"must be a positive number, got {max_time}", field="--max-time")
    create_method(method)  # an unknown method is bad input before anything is written
    ensure_out_dir(out)
    run_seed = scenario.seed if seed is None else int(seed)
    rng = np.random.default_rng(run_seed)
    # the model also holds the object's simulated oblique views: it is recognized far off its
    # normal and from afar, and counts only when the detection is confident
    recognizer = make_recognizer(method, images, rng=rng, tilts=DEFAULT_TILTS, name=target.name)
    model = recognizer.model
    if len(model.features) < 8:
        raise BadInput(f"the training images give {len(model.features)} features, too few to recognize by",
                       source=train[0] if train else scenario.source, field="--train" if train else "landmarks")
    if config is None:
        config = FindObjectConfig(robot_radius=scenario.robot.radius)
    with open_robot(robot, scenario=scenario, seed=run_seed, speech_dir=out / "speech", aloud=aloud, echo=echo,
                    timeout=connect_timeout, **connection) as backend:
        if backend.robot.camera is None:
            raise BadInput("the find-object mission needs a robot with a camera, and this one gave no camera_info",
                           field="--robot")
        sim, speaker = backend.sim, backend.speaker
        fox = FoxgloveMcapWriter(out / "run.mcap") if (record and foxglove_available()) else None
        tapped = RobotRecorder(fox).tap(backend.robot)
        # the simulator's map frame is the scenario's; a real robot's map starts where it stands
        start = scenario.robot.start if sim is not None else Pose2()
        mission = FindObjectMission(tapped, recognizer, extractor=create_method(method), speaker=speaker,
                                    config=config, rng=rng, initial_pose=start, localization=localization,
                                    slam_method=slam_method, object_width=target.width)
        dt = tapped.laser_spec.scan_time
        started, t0 = time.perf_counter(), tapped.now()
        counts = {"spoken": 0, "seen": 0}

        def record_tick() -> None:
            if fox is not None:
                stamp, pose = mission.poses[-1]
                fox.write_transform("/tf", stamp, "map", "base_link", pose)
                for u in speaker.log[counts["spoken"]:]:
                    fox.write_log("/speech", u.stamp, u.text)
                counts["spoken"] = len(speaker.log)
                for s in mission.sightings[counts["seen"]:]:
                    det = ImageDetection.from_detection(s.detection, label=target.name)
                    if det is not None:
                        fox.write_detections("/camera/detections", s.stamp, [det])
                counts["seen"] = len(mission.sightings)
            update(tapped.now() - t0)

        # the writer closes the file when the run ends, and drops it when the run raises
        with fox if fox is not None else contextlib.nullcontext():
            if fox is not None:
                fox.write_transform("/tf", t0, "base_link", "laser", tapped.base_T_laser)
            with progress(max_time, f"find-object {scenario.name}", enabled=show_progress) as update:
                drive_mission(mission, tapped, dt=dt, max_time=max_time, on_tick=record_tick)
            mission.abort(f"time limit {max_time:g} s")
            end = tapped.now()
            if fox is not None:
                for u in speaker.log[counts["spoken"]:]:
                    fox.write_log("/speech", u.stamp, u.text)
                fox.write_poses("/trajectory/estimate", end, [p for _, p in mission.poses])
                if sim is not None:
                    fox.write_poses("/trajectory/truth", end, [s.map_T_base for s in sim.truth.trajectory()])
                fox.write_occupancy_grid("/map", end, mission.map)
        wall = time.perf_counter() - started
        elapsed = end - t0

    # ---------------------------------------------------------------- report and pictures
    found = mission.summary()
    estimated = found["laser_estimate"]
    recog_dir = out / "recognitions"
    recog_dir.mkdir(exist_ok=True)
    pictures = []
    shown = mission.confirmed[:1] + sorted(mission.confirmed[1:], key=lambda s: -s.detection.score)[:2]
    for k, s in enumerate(shown):
        pa, pb = s.detection.matches.points(model.features, s.features)
        picture = draw_matches(images[0], s.image, pa, pb, outline_b=s.detection.outline)
        name = f"recognitions/{target.name}-{k + 1}-t{s.stamp:.1f}.png"
        with atomic_path(out / name) as tmp:
            cv2.imwrite(str(tmp), picture)
        pictures.append(name)
    _figure(out / "trajectory.png", mission, target, run_seed, sim=sim, title=scenario.name)
    report = {
        "scenario": scenario.name,
        "seed": run_seed,
        "robot": backend.name,
        "robot_description": backend.description,
        "method": method,
        "localization": mission.localizer.report(),
        "trained_on": [str(p) for p in train] if train else [f"{p.name} ({p.texture_name})" for p in targets],
        "success": mission.status == "succeeded",
        "status": mission.status,
        "reason": mission.reason,
        "arrival": found["arrival"],
        "object": target.name,
        "estimated": estimated,
        "laser_estimate": found["laser_estimate"],
        "triangulated_estimate": found["triangulated_estimate"],
        "triangulation": found["triangulation"],
        "laser_vs_triangulation_m": found["laser_vs_triangulation_m"],
        "normal": found["normal"],
        "standoff_pose": found["standoff_pose"],
        "standoff_m": config.standoff,
        "sightings": found["sightings"],
        "confirmed_by": found["confirmed_by"],
        "detected_at_s": found["detected_at_s"],
        "coverage_at_detection": found["coverage_at_detection"],
        "spoken": [u.as_dict() for u in speaker.log],
        "path_length_m": round(mission.path_length, 3),
        "robot_time_s": round(elapsed, 3),
        "wall_time_s": round(wall, 3),
        "ground_truth": None if sim is None else "the simulator",
        "outputs": {
            "trajectory": "trajectory.png",
            "recognitions": pictures,
            "trace": "trace.json",
            **({"speech": "speech/"} if any(u.wav for u in speaker.log) else {}),
            **({"mcap": "run.mcap"} if fox is not None else {}),
        },
    }
    if sim is not None:  # what only the simulator knows; a real robot's report rests on its arrival check
        report.update(_truth_fields(mission, sim, scenario, target, found))
    write_json_atomic(out / "trace.json", [e.as_dict() for e in mission.trace])
    write_json_atomic(out / "report.json", report)
    return report


def _truth_fields(mission: Any, sim: Any, scenario: Any, target: Any, found: dict[str, Any]) -> dict[str, Any]:
    """What only the simulator knows (evaluation only): the object's true position and normal,
    the errors of the estimates, the true distances at the end, the bumps, and the share of the
    reachable free space mapped when the object was detected."""
    import numpy as np

    from seeknav.cli.nav_trial import reachable_free_space

    true_xy = target.center[:2]
    truth = sim.truth.pose()
    err = lambda est: None if est is None else round(float(np.linalg.norm(np.asarray(est[:2]) - true_xy)), 4)  # noqa: E731
    coverage = None
    if mission.map_at_detection is not None:
        start = scenario.robot.start
        grid = mission.map_at_detection
        reach = reachable_free_space(grid, sim.world, (start.x, start.y))
        mapped = grid.known_mask() & (grid.logodds < 0)
        coverage = {**(found["coverage_at_detection"] or {}),
                    "of_reachable_free": round(float((reach & mapped).sum() / max(int(reach.sum()), 1)), 4)}
    return {
        "true": _round(true_xy),
        "error_m": err(found["laser_estimate"]),
        **final_distances((truth.x, truth.y), target, robot_radius=scenario.robot.radius),
        "laser_error_m": err(found["laser_estimate"]),
        "triangulated_error_m": err(found["triangulated_estimate"]),
        "true_normal": _round(target.normal),
        "coverage_at_detection": coverage,
        "simulated_s": round(sim.time, 3),
        "bumps": sim.truth.bumps(),
        "contacts": sim.truth.contact_summary(),
    }


def _figure(path: Path, mission: Any, target: Any, seed: int, *, sim: Any = None, title: str = "") -> None:
    """The map, the estimated path and the object; with the simulator also its world, the
    true path and the object's true place."""
    import matplotlib.pyplot as plt
    import numpy as np

    from seeknav.viz.world import draw_trajectory, draw_world, save_figure

    grid = mission.map
    fig, ax = plt.subplots(figsize=(9, 7))
    x0, y0, x1, y1 = grid.bounds
    img = np.where(grid.known_mask(), 1.0 - grid.probability(), 0.5)
    ax.imshow(img, origin="lower", extent=(x0, x1, y0, y1), cmap="gray", vmin=0, vmax=1, alpha=0.8)
    if sim is not None:
        draw_world(ax, sim.world)
        draw_trajectory(ax, [s.map_T_base for s in sim.truth.trajectory()], label="true path", color="tab:green")
    draw_trajectory(ax, [p for _, p in mission.poses], label="estimated path", color="tab:blue", ls="--")
    if mission.estimate is not None:
        ax.plot(*mission.estimate, "x", color="tab:red", ms=10, mew=2, label="object (laser)")
    tri = mission.triangulation()
    if tri is not None:
        ax.plot(*tri.point[:2], "+", color="tab:purple", ms=12, mew=2, label="object (DLT)")
    if mission.goal is not None:
        g = mission.goal
        ax.arrow(g.x, g.y, 0.25 * np.cos(g.theta), 0.25 * np.sin(g.theta), color="tab:orange", width=0.015,
                 length_includes_head=True, label="stand-off pose")
    if sim is not None:
        ax.plot(*target.center[:2], "o", mfc="none", mec="tab:red", ms=12, label=f"{target.name} (true)")
    ax.set_xlim(min(x0, 0), x1)
    ax.set_ylim(min(y0, 0), y1)
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"{title}: find-object mission, seed {seed} ({mission.status})")
    save_figure(fig, path)


def run(args: argparse.Namespace) -> int:
    from seeknav.errors import BadInput
    from seeknav.mission.find_object import FindObjectConfig
    from seeknav.sim.scenario import load_scenario

    robot, connection = robot_options(args)
    scenario = load_scenario(args.scenario)
    try:
        config = FindObjectConfig(robot_radius=scenario.robot.radius, standoff=args.standoff)
    except ValueError as exc:
        raise BadInput(str(exc), field="--standoff") from None
    slam_method = slam_method_of(args)
    echo = None if (args.json or args.quiet) else print
    report = run_find_object(args.scenario, Path(args.out), train=args.train, seed=args.seed, method=args.method,
                             config=config, max_time=args.max_time, aloud=args.aloud, echo=echo,
                             localization=args.localization, slam_method=slam_method, robot=robot,
                             connection=connection)
    if args.json:
        print_json(report)
    else:
        clock = f"{report['simulated_s']:.1f} s simulated" if "simulated_s" in report else \
            f"{report['robot_time_s']:.1f} s of the robot's time"
        print(f"seeknav find-object: {report['scenario']} (seed {report['seed']}, {report['robot']}): "
              f"{'success' if report['success'] else 'failed'} after {clock} "
              f"({report['wall_time_s']:.1f} s wall), {report['path_length_m']:.2f} m driven")
        if report["reason"]:
            print(f"  reason: {report['reason']}")
        if report["estimated"] is not None and "true" in report:
            print(f"  {report['object']}: estimated {report['estimated']}, true {report['true']}, "
                  f"error {100 * report['error_m']:.1f} cm; triangulated {report['triangulated_estimate']}")
        elif report["estimated"] is not None:
            print(f"  {report['object']}: estimated {report['estimated']} (map frame: where the robot started); "
                  f"triangulated {report['triangulated_estimate']}")
        if "final_distance_m" in report:
            print(f"  final distance to the object {report['final_distance_m']:.2f} m "
                  f"(clearance {report['final_clearance_m']:.2f} m)")
        if report["arrival"]:
            print(f"  at arrival: {json.dumps(report['arrival'])}")
        print(f"  pictures: {args.out}/trajectory.png, recognitions/; report: {args.out}/report.json")
    return 0 if report["success"] else 1
