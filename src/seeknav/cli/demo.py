"""seeknav demo: the humanoid landmark mission, in the simulator or on a robot (--robot).

A NAO trained on images of its landmarks (the scenario's forward and back posters) looks for
the forward landmarks with Harris-SIFT, turning right 40 degrees between looks; builds the
line map; locates each recognized landmark with the laser along the camera bearing (a fix
counts only when the laser points within the outline are its board) and estimates it with
EKF-SLAM, which predicts with the increments of --localization (graph SLAM by default);
walks to it with the fractional-order heading controller; stops at the 30 cm safe distance,
recognizes the landmark again and measures the distance to its board with the laser; after
the forward landmarks turns around and walks back to the back landmark; and says what it
does at every step, a time limit (--max-time) and a lost connection included.

Writes into DIR: report.json (success, status and reason, the landmarks found with estimated
(and, in the simulator, true) positions, each verified arrival with the laser's (and the true)
distance, the spoken lines with times, path length, the robot's and wall time),
trajectory.png (paths, landmarks, covariance ellipses), map.png (the line map over the true
walls), recognitions/*.png (the matches on each landmark), speech/*.wav (when espeak-ng is
installed), trace.json (the tick-by-tick trace) and run.mcap (a Foxglove log: scans, poses,
camera frames with detections, spoken lines).

Ctrl-C stops the mission between two ticks: the pictures, trace.json, run.mcap (closed with
its index) and report.json (``"status": "interrupted"``, the mission's state, the landmarks
found and the spoken lines so far) are written as usual and the command exits with 130.
While the mission runs, report.json says ``"status": "running"``. Every file is replaced
atomically, so a rerun into the same DIR is safe.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path
from typing import Any, Mapping

from seeknav.cli.common import (
    ROBOT_HELP, add_json, add_localization, add_out, add_robot, add_seed, count_in, describe, ensure_out_dir,
    number_in, print_json, progress, robot_options, slam_method_of,
)
from seeknav.cli.runs import InterruptibleRun, exit_status


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the landmark mission (in the simulator: the one-minute tour)",
                       description=describe(__doc__), epilog=ROBOT_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="nao-three-landmarks", metavar="NAME|PATH",
                   help="scenario with forward and back landmarks (default: nao-three-landmarks)")
    add_out(p, "demo-out")
    add_seed(p)
    p.add_argument("--method", default="harris-sift", help="feature method of the recognizer (default: harris-sift)")
    p.add_argument("--turn-deg", type=number_in(0.0, 360.0, lo_open=True), default=40.0, help="turn between two looks, degrees (default 40)")
    p.add_argument("--safe-distance", type=number_in(0.0, 10.0, lo_open=True), default=0.30, help="stop this far from a landmark, m (default 0.30)")
    p.add_argument("--min-score", type=count_in(1, 100_000), default=5, help="matches that make a landmark recognized, N (default 5)")
    p.add_argument("--forward-landmarks", type=count_in(0, 100), default=2, help="forward landmarks before going back, T2 (default 2)")
    p.add_argument("--max-time", type=number_in(0.0, 86400.0, lo_open=True), default=400.0, metavar="S", help="seconds of the robot's clock at most (simulated with --robot sim; default 400)")
    add_localization(p, "slam", what=" (the motion EKF-SLAM predicts with)")
    p.add_argument("--aloud", action="store_true", help="also speak aloud when a sound device exists")
    p.add_argument("--quiet", action="store_true", help="do not echo the spoken lines")
    add_json(p)
    add_robot(p)
    p.set_defaults(run=run)


def run_landmark_mission(
    scenario_name: str | Path,
    out: Path,
    *,
    seed: int | None = None,
    method: str = "harris-sift",
    config: Any = None,
    max_time: float = 400.0,
    aloud: bool = False,
    echo=None,
    show_progress: bool | None = None,
    robot: str = "sim",
    connection: Mapping[str, Any] | None = None,
    connect_timeout: float = 30.0,
) -> dict[str, Any]:
    """Run the landmark mission in a scenario and write its outputs into ``out``; returns the report.

    ``robot`` and ``connection`` (the keyword options of :func:`seeknav.backends.open_robot`)
    pick the robot; a real one is waited for ``connect_timeout`` seconds, and its report has
    no ground truth (``"ground_truth": null``: no true landmark positions or distances).
    """
    import cv2
    import numpy as np

    from seeknav.backends import check_robot_options, drive_mission, open_robot
    from seeknav.errors import BadInput
    from seeknav.geometry import Pose2
    from seeknav.io.atomic import atomic_path, write_json_atomic
    from seeknav.io.foxglove import FoxgloveMcapWriter, ImageDetection, RobotRecorder, foxglove_available
    from seeknav.mission.landmark import LandmarkMission, LandmarkMissionConfig, train_landmarks
    from seeknav.mission.trace import TraceEvent
    from seeknav.sim.scenario import load_scenario
    from seeknav.viz.ekf import ekf_figure
    from seeknav.viz.laser import line_map_figure
    from seeknav.viz.matches import draw_matches
    from seeknav.viz.world import save_figure
    from seeknav.vision.features import create_method

    connection = dict(connection or {})
    check_robot_options(robot, **connection)
    scenario = load_scenario(scenario_name)
    if robot == "sim" and scenario.robot.camera is None:
        raise BadInput("the landmark mission needs a robot with a camera", source=scenario.source, field="robot.camera")
    trained = [p for p in scenario.world.posters if p.role in ("forward", "back")]
    roles = {p.role for p in trained}
    if roles != {"forward", "back"}:
        raise BadInput("the landmark mission needs forward and back landmarks", source=scenario.source,
                       field="landmarks")
    ensure_out_dir(out)
    run_seed = scenario.seed if seed is None else int(seed)
    rng = np.random.default_rng(run_seed)
    if config is None:
        # the robot's walk calibration: the drift its walk engine is known to have
        config = LandmarkMissionConfig(walk_drift_deg_per_m=scenario.robot.walk.drift_deg_per_m)
    # training: the robot is given one image of each landmark (the posters' textures)
    landmarks = train_landmarks(trained, method=method, rng=rng, min_score=config.min_score)
    with open_robot(robot, scenario=scenario, seed=run_seed, speech_dir=out / "speech", aloud=aloud, echo=echo,
                    timeout=connect_timeout, **connection) as backend, contextlib.ExitStack() as stack:
        if backend.robot.camera is None:
            raise BadInput("the landmark mission needs a robot with a camera, and this one gave no camera_info",
                           field="--robot")
        sim, speaker = backend.sim, backend.speaker
        fox = FoxgloveMcapWriter(out / "run.mcap") if foxglove_available() else None
        recorder = RobotRecorder(fox)
        tapped = recorder.tap(backend.robot)
        # the simulator's map frame is the scenario's; a real robot's map starts where it stands
        mission = LandmarkMission(tapped, landmarks, extractor=create_method(method), speaker=speaker, config=config,
                                  rng=rng, initial_pose=scenario.robot.start if sim is not None else Pose2())
        run = stack.enter_context(InterruptibleRun(out / "report.json", command="demo"))  # Ctrl-C from here on
        started, t0 = time.perf_counter(), tapped.now()
        truth_path = []
        counts = {"spoken": 0}
        dt = 0.1

        def record_tick() -> None:
            if sim is not None:
                truth_path.append(sim.truth.pose())
            if fox is not None:
                stamp, pose, _ = mission.poses[-1]
                fox.write_transform("/tf", stamp, "map", "base_link", pose)
                for u in speaker.log[counts["spoken"]:]:
                    fox.write_log("/speech", u.stamp, u.text)
                counts["spoken"] = len(speaker.log)
                seen = mission.sightings.get(mission.target or "")
                frame = recorder.last_frame
                if frame is not None and seen is not None and seen.stamp == frame.stamp:
                    det = ImageDetection.from_detection(seen.detection, label=seen.name)
                    if det is not None:
                        fox.write_detections("/camera/detections", seen.stamp, [det])
            update(tapped.now() - t0)

        # the writer closes the file when the run ends, and drops it when the run raises
        with fox if fox is not None else contextlib.nullcontext():
            if fox is not None:
                fox.write_transform("/tf", t0, "base_link", "laser", tapped.base_T_laser)
            with progress(max_time, f"demo {scenario.name}", enabled=show_progress) as update:
                ending = drive_mission(mission, tapped, dt=dt, max_time=max_time, on_tick=record_tick,
                                       stop_requested=lambda: run.stop_requested)
            end = tapped.now()
            if fox is not None:
                for u in speaker.log[counts["spoken"]:]:
                    fox.write_log("/speech", u.stamp, u.text)
                fox.write_poses("/trajectory/estimate", end, [p for _, p, _ in mission.poses])
                if sim is not None:
                    fox.write_poses("/trajectory/truth", end, truth_path)
        wall = time.perf_counter() - started
        if mission.status == "running" and ending == "stopped":
            mission.trace.append(TraceEvent(end, mission.state, "interrupted", "SIGINT"))
        elif mission.status == "running":
            mission.abort(f"time limit {max_time:g} s")

        # ---------------------------------------------------------------- report and pictures
        world = None if sim is None else sim.world  # where the landmarks are now (a fault may have moved one)
        found = []
        for lm in mission.latest_estimates().values():  # a moved landmark was mapped again
            entry = {"name": lm.label, "role": mission.landmarks[lm.label].role,
                     "estimated": [round(float(v), 4) for v in lm.position], "visited": lm.label in mission.visited}
            if world is not None:
                true = world.poster(lm.label).center[:2]
                entry["true"] = [round(float(v), 4) for v in true]
                entry["error_m"] = round(float(np.linalg.norm(lm.position - true)), 4)
            found.append(entry)
        fig = ekf_figure(
            mission.ekf,
            estimate=[p for _, p, _ in mission.poses],
            truth=truth_path,
            true_landmarks=None if world is None else {p.name: p.center[:2] for p in trained},
            world=world,
            pose_covariances=[c for _, _, c in mission.poses],
            pose_ellipses_every=50,
            title=f"{scenario.name}: landmark mission, seed {run_seed} ({mission.status})",
        )
        save_figure(fig, out / "trajectory.png")
        lines = mission.line_map.segments()
        save_figure(line_map_figure(lines, world=world, trajectory=[p for _, p, _ in mission.poses],
                                    title=f"line map: {len(lines)} lines over the true walls"), out / "map.png")
        recog_dir = out / "recognitions"
        recog_dir.mkdir(exist_ok=True)
        textures = {p.name: p.texture for p in trained}
        for name, s in mission.sightings.items():
            model = mission.landmarks[name].recognizer.model
            pa, pb = s.detection.matches.points(model.features, s.features)
            picture = draw_matches(textures[name], s.image, pa, pb, outline_b=s.detection.outline)
            with atomic_path(recog_dir / f"{name}.png") as tmp:
                cv2.imwrite(str(tmp), picture)
        arrivals = mission.arrivals if sim is None else _with_truth(mission.arrivals, sim, world)
        report = {
            "scenario": scenario.name,
            "seed": run_seed,
            "robot": backend.name,
            "robot_description": backend.description,
            "ground_truth": None if sim is None else "the simulator",
            "method": method,
            "success": mission.status == "succeeded",
            "status": mission.status,
            "reason": mission.reason,
            "mission_state": mission.state,
            "arrivals": arrivals,
            "landmarks": found,
            "visited": list(mission.visited),
            "spoken": [u.as_dict() for u in speaker.log],
            "path_length_m": round(mission.path_length, 3),
            "robot_time_s": round(end - t0, 3),
            **({} if sim is None else {"simulated_s": round(sim.time, 3)}),
            "wall_time_s": round(wall, 3),
            **({} if sim is None else {"bumps": sim.truth.bumps(), "contacts": sim.truth.contact_summary()}),
            "line_map_lines": len(lines),
            "outputs": {
                "trajectory": "trajectory.png",
                "map": "map.png",
                "recognitions": sorted(f"recognitions/{n}.png" for n in mission.sightings),
                "trace": "trace.json",
                **({"speech": "speech/"} if any(u.wav for u in speaker.log) else {}),
                **({"mcap": "run.mcap"} if fox is not None else {}),
            },
        }
        if mission.status == "running":  # interrupted: the mission neither succeeded nor failed
            del report["status"]
            report["reason"] = "interrupted"
        clock = "robot_time_s" if sim is None else "simulated_s"
        run.finish(report, done={clock: report[clock], "visited": report["visited"],
                                 "mission_state": mission.state, "trace_events": len(mission.trace)})
        write_json_atomic(out / "trace.json", [e.as_dict() for e in mission.trace])
        write_json_atomic(out / "report.json", report)
    return report


def _with_truth(arrivals: list[dict[str, Any]], sim: Any, world: Any) -> list[dict[str, Any]]:
    """Each verified arrival with the robot's true distance then to the landmark's centre
    (``true_distance_m``, evaluation only: the simulator's ground truth)."""
    import math

    import numpy as np

    truth = sim.truth.trajectory()
    stamps = np.array([s.stamp for s in truth])
    out = []
    for a in arrivals:
        entry = dict(a)
        if stamps.size:
            pose = truth[int(np.argmin(np.abs(stamps - a["t"])))].map_T_base
            entry["true_distance_m"] = round(math.dist((pose.x, pose.y), world.poster(a["landmark"]).center[:2]), 3)
        out.append(entry)
    return out


def _check_options(args: argparse.Namespace, total_landmarks: int) -> None:
    """Bad option values are usage errors (exit 2) naming the option, before anything runs."""
    import math

    from seeknav.errors import BadInput

    checks = (
        ("--turn-deg", args.turn_deg, 0 < args.turn_deg < 360, "must be in (0, 360) degrees"),
        ("--safe-distance", args.safe_distance, args.safe_distance > 0 and math.isfinite(args.safe_distance),
         "must be a positive number of metres"),
        ("--min-score", args.min_score, args.min_score >= 1, "must be at least 1"),
        ("--forward-landmarks", args.forward_landmarks, 1 <= args.forward_landmarks <= total_landmarks,
         f"must be 1 to {total_landmarks}"),
        ("--max-time", args.max_time, args.max_time > 0 and math.isfinite(args.max_time),
         "must be a positive number of seconds"),
    )
    for option, value, ok, rule in checks:
        if not ok:
            raise BadInput(f"{rule}, got {value}", field=option)


def run(args: argparse.Namespace) -> int:
    from seeknav.mission.landmark import LandmarkMissionConfig

    from seeknav.sim.scenario import load_scenario

    _check_options(args, LandmarkMissionConfig().total_landmarks)
    robot, connection = robot_options(args)
    scenario = load_scenario(args.scenario)
    config = LandmarkMissionConfig(turn_deg=args.turn_deg, safe_distance=args.safe_distance,
                                   min_score=args.min_score, forward_landmarks=args.forward_landmarks,
                                   walk_drift_deg_per_m=scenario.robot.walk.drift_deg_per_m,
                                   localization=args.localization, slam_method=slam_method_of(args))
    echo = None if (args.json or args.quiet) else print
    report = run_landmark_mission(args.scenario, Path(args.out), seed=args.seed, method=args.method, config=config,
                                  max_time=args.max_time, aloud=args.aloud, echo=echo, robot=robot,
                                  connection=connection)
    if args.json:
        print_json(report)
    else:
        outcome = "interrupted" if report["status"] == "interrupted" else \
            "success" if report["success"] else "failed"
        clock = f"{report['simulated_s']:.1f} s simulated" if "simulated_s" in report else \
            f"{report['robot_time_s']:.1f} s of the robot's time"
        print(f"seeknav demo: {report['scenario']} (seed {report['seed']}, {report['robot']}): "
              f"{outcome} after {clock} ({report['wall_time_s']:.1f} s wall), {report['path_length_m']:.2f} m walked")
        if report.get("reason"):
            print(f"  reason: {report['reason']}")
        for lm in report["landmarks"]:
            truth = f", true {lm['true']}, error {100 * lm['error_m']:.1f} cm" if "true" in lm else ""
            print(f"  {lm['name']:<4} ({lm['role']}): estimated {lm['estimated']}{truth}")
        print(f"  pictures: {args.out}/trajectory.png, map.png, recognitions/; report: {args.out}/report.json")
    return exit_status(report, 0 if report["success"] else 1)
