"""EKF-SLAM consistency and landmark accuracy: the ``nao-three-landmarks`` walk and a differential-drive loop.

Each run drives the scenario's script (``seeknav.sim.script.ScriptRunner``) in the simulator with
its own seed, and runs :class:`seeknav.slam.ekf.EkfSlam` on what the robot senses:

- **motion**: the increments of ``sim.robot.odometry()`` between laser scans (never the truth),
  through :class:`~seeknav.slam.ekf.WalkMotionModel` with the walk's step errors and heading drift
  as a calibration would measure them (the scenario's motion parameters);
- **landmark observations** at the camera's 5 Hz: for every poster the camera sees (in front, inside
  the image, facing the camera, not occluded), its outline is the camera projection of the poster's
  true corners plus 1 px of Gaussian corner noise. *This stands in for recognition* (the
  Harris-SIFT recognizer lives in ``seeknav.vision``; the benchmark measures the estimator, not the
  recognizer), and the poster's name is its label. The range comes from the **simulated laser
  scan** through :func:`seeknav.slam.target.locate_target` (median of the beams inside the outline's
  span, with the laser and camera mounts).

Reported, over ``--runs`` seeds (default 50):

- the pose NEES averaged over the runs at every laser tick (ANEES), against the two-sided 95 %
  chi-square bounds for 3 degrees of freedom and that many runs (Bar-Shalom et al. 2001, 5.4.2):
  the fraction of ticks inside, and the ANEES averaged over the walk against the same bounds;
- the landmark NEES at the end (2 degrees of freedom per landmark);
- the landmark position error at the end of the walk, median (target <= 5 cm) and 95th percentile
  over seeds and landmarks;
- the same with JCBB association and with labels withheld (association by geometry only).

Runs in which the robot's body bumps into an obstacle (``sim.truth.bumps() > 0``: the script's
second leg passes within a body radius of F1's board, and with some seeds' drift the robot grazes
it) are counted and reported apart: during a bump the odometry reports steps the body did not
make, which no odometry motion model describes, so they are not part of the consistency test.

**The differential drive** (``--drive-runs`` seeds, default 50): the wheeled robot's motion model
(``seeknav.sim.motion.DifferentialDrive``: the true motion follows the commands, the encoders
measure the speeds every 20 ms physics step with independent errors ``sigma_v = a1 |v| + a2 |w|``,
``sigma_w = a3 |v| + a4 |w|``) drives two loops of a 4 x 3 m rectangle (straight at 0.25 m/s,
turns in place at 0.75 rad/s) among 12 point landmarks. The filter gets the odometry increments
at 10 Hz through :class:`~seeknav.slam.ekf.OdometryMotionModel` and range-bearing observations of
the landmarks in range (4 m) and in the 240-degree field of view at 5 Hz, with the noise it is told
(3 cm, 1 deg), labelled by the landmark's name. The odometry model's variances are calibrated to
the encoders (:meth:`~seeknav.slam.ekf.OdometryMotionModel.from_velocity_noise`: white speed
errors sampled every ``h`` seconds give a distance variance of ``h a1^2 v`` per metre); the class
defaults (a generic, far noisier wheel odometry) are run beside it to show what a mismatched noise
model does. Reported: the pose ANEES against the 95 % bounds, the landmark NEES (2 degrees of freedom
each) and the NEES of all landmarks jointly (2 n degrees of freedom, with their correlations).

Writes ``benchmarks/results/ekf_consistency.json`` and ``.md`` (and with ``--plot`` a PNG of the first
walk) and prints the Markdown tables.

Usage::

    .venv/bin/python benchmarks/ekf_consistency.py [--runs 50] [--seed 0] [--drive-runs 50] [--plot PATH]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread for numba, OpenMP and BLAS)

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402
from seeknav.sim import Simulation, load_scenario  # noqa: E402
from seeknav.sim.motion import DifferentialDrive, DifferentialDriveParams  # noqa: E402
from seeknav.sim.raycast import cast_rays  # noqa: E402
from seeknav.sim.scenario import Scenario  # noqa: E402
from seeknav.sim.script import ScriptRunner  # noqa: E402
from seeknav.slam.consistency import anees_bounds, nees, pose_error  # noqa: E402
from seeknav.slam.ekf import EkfSlam, OdometryMotionModel, WalkMotionModel, range_bearing  # noqa: E402
from seeknav.slam.errors import TargetNotLocalized  # noqa: E402
from seeknav.slam.observation import RangeBearing  # noqa: E402
from seeknav.slam.target import locate_target  # noqa: E402

RESULTS = RESULTS_DIR / "ekf_consistency.json"
SCENARIO = "nao-three-landmarks"
PIXEL_SIGMA = 1.0  # outline corner noise, pixels (the recognition stand-in)
CAMERA_EVERY = 2  # laser ticks per camera frame (10 Hz laser, 5 Hz camera)
MAX_TICKS = 2000


@dataclass
class RunResult:
    seed: int
    pose_nees: list[float] = field(default_factory=list)
    stamps: list[float] = field(default_factory=list)
    landmark_errors: dict[str, float] = field(default_factory=dict)
    landmark_nees: dict[str, float] = field(default_factory=dict)
    landmark_errors_robot_frame: dict[str, float] = field(default_factory=dict)
    landmark_sigma: dict[str, float] = field(default_factory=dict)
    heading_error_at_first_sighting: float = 0.0
    bumps: int = 0
    final_pose_error: float = 0.0
    observations: int = 0
    rejected: int = 0
    truth: list[Pose2] = field(default_factory=list)
    estimate: list[Pose2] = field(default_factory=list)
    pose_covariances: list[np.ndarray] = field(default_factory=list)
    ekf: EkfSlam | None = None
    landmark_of: dict[int, str] = field(default_factory=dict)


def walk_model(scenario: Scenario) -> WalkMotionModel:
    """The walk model a calibration of the scenario's robot would give."""
    w = scenario.robot.walk
    (sx, sy, st), (ox, oy, ot) = w.step_noise, w.odom_noise
    return WalkMotionModel(step_sigma=(ox, oy, math.hypot(st, ot)), walk_sigma=(sx, sy),
                           heading_drift_per_m=math.radians(w.drift_deg_per_m))


def visible_outlines(sim: Simulation, map_T_base: Pose2, rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    """Noisy pixel outlines of the posters the camera sees from ``map_T_base`` (recognition stand-in)."""
    cam = sim.robot.camera
    assert cam is not None
    world = sim.world
    _, cam_t = cam.world_T_optical(map_T_base)
    out = []
    for poster in world.posters:
        uv, front = cam.project_world(poster.corners(), map_T_base)
        if not (front.all() and cam.in_image(uv).all()):
            continue
        to_cam = cam_t[:2] - poster.center[:2]
        if poster.normal @ to_cam <= 0:
            continue  # its back faces the camera
        others = [(*w.start, *w.end) for w in world.all_walls() if not w.glass and w.height >= cam.mount.z]
        others += [(*p.start, *p.end) for p in world.posters if p is not poster and p.bottom <= cam.mount.z <= p.top]
        dist = float(np.linalg.norm(to_cam))
        heading = math.atan2(-to_cam[1], -to_cam[0])
        hit, _ = cast_rays(cam_t[:2], heading, angle_min=0.0, angle_increment=1.0, n_rays=1,
                           segments=np.array(others, dtype=float).reshape(-1, 4))
        if hit[0] < dist - 0.05:
            continue  # something stands between the camera and the poster's centre
        out.append((poster.name, uv + rng.normal(0.0, PIXEL_SIGMA, uv.shape)))
    return out


def run_walk(scenario: Scenario, seed: int, *, association: str = "nn", labels: bool = True,
             keep_paths: bool = False) -> RunResult:
    sim = Simulation(scenario, seed=seed)
    robot = sim.robot
    cam = robot.camera
    assert cam is not None
    rng = np.random.default_rng([seed, 2024])  # outline noise, separate from the simulator's
    ekf = EkfSlam(walk_model(scenario), initial_pose=scenario.robot.start, association=association,  # type: ignore[arg-type]
                  new_landmarks="labelled" if labels else "any")
    runner = ScriptRunner(scenario.script)
    period = scenario.robot.walk.step_period
    dt = robot.laser_spec.scan_time
    odom_prev = robot.odometry().odom_T_base
    result = RunResult(seed)
    landmark_of: dict[int, str] = {}
    for tick in range(MAX_TICKS):
        status = runner.tick(robot)
        if status == "done":
            break
        robot.step(dt)
        odom = robot.odometry().odom_T_base
        increment = odom_prev.between(odom)
        odom_prev = odom
        moved = not increment.is_close(Pose2.identity(), atol=0.0)
        ekf.predict(increment, steps=dt / period if moved else 0.0)
        scan = robot.latest_scan()
        truth = sim.truth.pose()
        if scan is not None and tick % CAMERA_EVERY == 0:
            observations: list[RangeBearing] = []
            names: list[str] = []
            for name, outline in visible_outlines(sim, truth, rng):
                try:
                    hit = locate_target(outline, cam, scan, base_T_laser=robot.base_T_laser,
                                        label=name if labels else None, pixel_sigma=PIXEL_SIGMA,
                                        range_sigma=scenario.robot.laser.range_noise)
                except TargetNotLocalized:
                    continue
                observations.append(hit.observation)
                names.append(name)
            update = ekf.update(observations)
            result.observations += len(observations)
            result.rejected += len(update.rejected)
            for n in update.new:
                landmark_of[n.landmark_id] = names[n.observation]
                if len(landmark_of) == 1:
                    result.heading_error_at_first_sighting = abs(pose_error(truth.as_array(), ekf.pose.as_array())[2])
        est = ekf.pose
        result.pose_nees.append(nees(pose_error(truth.as_array(), est.as_array()), ekf.pose_covariance))
        result.stamps.append(robot.now())
        if keep_paths:
            result.truth.append(truth)
            result.estimate.append(est)
            result.pose_covariances.append(ekf.pose_covariance)
    truth = sim.truth.pose()
    result.final_pose_error = truth.distance_to(ekf.pose)
    result.bumps = sim.truth.bumps()
    for lm in ekf.landmarks:
        name = landmark_of[lm.id]
        true_xy = sim.world.poster(name).center[:2]
        result.landmark_errors[name] = float(np.linalg.norm(lm.position - true_xy))
        result.landmark_nees[name] = nees(true_xy - lm.position, lm.covariance)
        result.landmark_sigma[name] = float(math.sqrt(np.trace(lm.covariance)))
        seen_true = truth.inverse().transform_points(true_xy)
        seen_est = ekf.pose.inverse().transform_points(lm.position)
        result.landmark_errors_robot_frame[name] = float(np.linalg.norm(seen_est - seen_true))
    if keep_paths:
        result.ekf = ekf
        result.landmark_of = landmark_of
    return result


def summarize(all_runs: list[RunResult]) -> dict:
    bumped = [r for r in all_runs if r.bumps > 0]
    runs = [r for r in all_runs if r.bumps == 0]
    n_runs = len(runs)
    ticks = min(len(r.pose_nees) for r in runs)
    per_tick = np.array([r.pose_nees[:ticks] for r in runs])  # (runs, ticks)
    anees = per_tick.mean(axis=0)
    lo, hi = anees_bounds(3, n_runs)
    # the NEES of the very first ticks is 0 / 0 (a known start): leave out ticks before the first motion
    moving = np.flatnonzero(per_tick.max(axis=0) > 0)
    first = int(moving[0]) if moving.size else 0
    window = anees[first:]
    inside = float(np.mean((window >= lo) & (window <= hi)))
    errors = np.array([e for r in runs for e in r.landmark_errors.values()])
    per_seed_median = np.array([np.median(list(r.landmark_errors.values())) for r in runs if r.landmark_errors])
    rel = np.array([e for r in runs for e in r.landmark_errors_robot_frame.values()])
    lm_nees = np.array([v for r in runs for v in r.landmark_nees.values()])
    lm_lo, lm_hi = anees_bounds(2, lm_nees.size)
    return {
        "runs": n_runs,
        "runs_with_bumps": len(bumped),
        "bumped_seeds": [r.seed for r in bumped],
        "bumped_landmark_error_median_m": float(np.median([e for r in bumped for e in r.landmark_errors.values()]))
        if bumped else None,
        "bumped_anees_mean_over_walk": float(np.mean([np.mean(r.pose_nees) for r in bumped])) if bumped else None,
        "ticks": ticks,
        "anees_bounds_95": [lo, hi],
        "anees_mean_over_walk": float(window.mean()),
        "anees_min": float(window.min()),
        "anees_max": float(window.max()),
        "fraction_of_ticks_inside_bounds": inside,
        "landmark_nees_mean": float(lm_nees.mean()),
        "landmark_nees_bounds_95": [lm_lo, lm_hi],
        "landmarks_per_run_mean": float(np.mean([len(r.landmark_errors) for r in runs])),
        "landmark_error_median_m": float(np.median(errors)),
        "landmark_error_p95_m": float(np.percentile(errors, 95)),
        "landmark_error_max_m": float(errors.max()),
        "landmark_error_median_of_seed_medians_m": float(np.median(per_seed_median)),
        "landmark_sigma_median_m": float(np.median([v for r in runs for v in r.landmark_sigma.values()])),
        "landmark_error_robot_frame_median_m": float(np.median(rel)),
        "landmark_error_robot_frame_p95_m": float(np.percentile(rel, 95)),
        "heading_error_at_first_sighting_median_deg": float(np.degrees(np.median(
            [r.heading_error_at_first_sighting for r in runs]))),
        "final_pose_error_median_m": float(np.median([r.final_pose_error for r in runs])),
        "observations_per_run_mean": float(np.mean([r.observations for r in runs])),
        "rejected_per_run_mean": float(np.mean([r.rejected for r in runs])),
        "anees_per_tick": [float(v) for v in anees],
    }


# ----------------------------------------------------------------------- the differential drive
DRIVE = DifferentialDriveParams()  # the simulator's wheeled robot and its encoder noise
PHYSICS_DT = 0.02  # s: the simulator's motion step (seeknav.sim.simulator), the encoders' sample period
ODOM_DT = 0.1  # s between the odometry increments the filter gets (the laser's 10 Hz)
OBSERVE_EVERY = 2  # odometry increments per batch of observations (5 Hz)
LOOP = (4.0, 3.0)  # m: the rectangle driven counter-clockwise from the origin, heading +x
LOOPS = 2
DRIVE_SPEED = 0.5 * DRIVE.max_speed  # what DifferentialDrive.command_step drives at
DRIVE_TURN_RATE = 0.5 * DRIVE.max_turn_rate
DRIVE_LANDMARKS = {  # point landmarks around and inside the loop, map frame, metres
    "L0": (1.0, -1.0), "L1": (3.0, -1.2), "L2": (5.0, 0.4), "L3": (5.2, 2.4), "L4": (3.6, 4.1),
    "L5": (1.4, 4.2), "L6": (-1.0, 3.1), "L7": (-1.1, 1.0), "L8": (2.0, 1.5), "L9": (0.6, 1.6),
    "L10": (3.4, 1.1), "L11": (6.0, -0.8),
}
SENSOR_RANGE = 4.0  # m
SENSOR_HALF_FOV = math.radians(120.0)  # the URG-04LX's 240 degrees
RANGE_SIGMA = 0.03  # m
BEARING_SIGMA = math.radians(1.0)


def drive_model(kind: str) -> OdometryMotionModel:
    """``calibrated``: the odometry model that matches the simulator's encoder noise at the loop's
    speeds (:meth:`OdometryMotionModel.from_velocity_noise`); ``default``: the class defaults."""
    if kind == "default":
        return OdometryMotionModel()
    return OdometryMotionModel.from_velocity_noise(DRIVE.odom_noise, sample_period=PHYSICS_DT,
                                                  speed=DRIVE_SPEED, turn_rate=DRIVE_TURN_RATE)


@dataclass
class DriveRun:
    seed: int
    pose_nees: list[float] = field(default_factory=list)
    landmark_nees: dict[str, float] = field(default_factory=dict)
    landmark_errors: dict[str, float] = field(default_factory=dict)
    map_nees: float = 0.0  # NEES of all landmarks together (2 n degrees of freedom)
    final_pose_error: float = 0.0
    observations: int = 0
    rejected: int = 0


def observe(map_T_base: Pose2, rng: np.random.Generator) -> list[RangeBearing]:
    """Range-bearing observations of the landmarks in range and field of view, with the noise the
    filter is told."""
    out = []
    for name, xy in DRIVE_LANDMARKS.items():
        z, _, _ = range_bearing(map_T_base.as_array(), xy)
        if z[0] <= SENSOR_RANGE and abs(z[1]) <= SENSOR_HALF_FOV:
            r = z[0] + rng.normal(0.0, RANGE_SIGMA)
            b = z[1] + rng.normal(0.0, BEARING_SIGMA)
            out.append(RangeBearing.from_sigmas(r, b, range_sigma=RANGE_SIGMA, bearing_sigma=BEARING_SIGMA,
                                                label=name))
    return out


def run_drive(seed: int, model: str = "calibrated", *, loops: int = LOOPS) -> DriveRun:
    """The wheeled robot drives ``loops`` rectangles among point landmarks; EKF-SLAM on its
    odometry increments (``seeknav.sim.motion.DifferentialDrive``, never the truth)."""
    drive = DifferentialDrive(DRIVE, np.random.default_rng(seed))
    sensor = np.random.default_rng([seed, 2025])
    for _ in range(loops):
        for side in (*LOOP, *LOOP):
            drive.command_step(Pose2(side, 0.0, 0.0))
            drive.command_step(Pose2(0.0, 0.0, math.pi / 2))
    ekf = EkfSlam(drive_model(model), new_landmarks="labelled")
    result = DriveRun(seed)
    truth = Pose2()
    per_increment = round(ODOM_DT / PHYSICS_DT)
    tick = 0
    while drive.is_moving():
        increment = Pose2()
        for _ in range(per_increment):
            true_step, odom_step, _ = drive.advance(PHYSICS_DT)
            truth, increment = truth @ true_step, increment @ odom_step
        ekf.predict(increment)
        if tick % OBSERVE_EVERY == 0:
            obs = observe(truth, sensor)
            update = ekf.update(obs)
            result.observations += len(obs)
            result.rejected += len(update.rejected)
        result.pose_nees.append(nees(pose_error(truth.as_array(), ekf.pose.as_array()), ekf.pose_covariance))
        tick += 1
    result.final_pose_error = truth.distance_to(ekf.pose)
    errors = []
    for lm in ekf.landmarks:
        true_xy = np.array(DRIVE_LANDMARKS[lm.label])
        result.landmark_nees[lm.label] = nees(true_xy - lm.position, lm.covariance)
        result.landmark_errors[lm.label] = float(np.linalg.norm(true_xy - lm.position))
        errors.append(true_xy - lm.position)
    if errors:
        result.map_nees = nees(np.concatenate(errors), ekf.covariance[3:, 3:])
    return result


def summarize_drive(runs: list[DriveRun]) -> dict:
    ticks = min(len(r.pose_nees) for r in runs)
    anees = np.array([r.pose_nees[:ticks] for r in runs]).mean(axis=0)
    lo, hi = anees_bounds(3, len(runs))
    lm_nees = np.array([v for r in runs for v in r.landmark_nees.values()])
    lm_lo, lm_hi = anees_bounds(2, lm_nees.size)
    n_landmarks = {len(r.landmark_nees) for r in runs}
    map_dof = 2 * max(n_landmarks)
    map_lo, map_hi = anees_bounds(map_dof, len(runs))
    errors = np.array([e for r in runs for e in r.landmark_errors.values()])
    walk_mean = float(anees.mean())
    lm_mean = float(lm_nees.mean())
    return {
        "runs": len(runs),
        "ticks": ticks,
        "anees_bounds_95": [lo, hi],
        "anees_mean_over_drive": walk_mean,
        "anees_min": float(anees.min()),
        "anees_max": float(anees.max()),
        "fraction_of_ticks_inside_bounds": float(np.mean((anees >= lo) & (anees <= hi))),
        "landmark_nees_mean": lm_mean,
        "landmark_nees_bounds_95": [lm_lo, lm_hi],
        "map_nees_mean": float(np.mean([r.map_nees for r in runs])),
        "map_nees_dof": map_dof if len(n_landmarks) == 1 else None,
        "map_nees_bounds_95": [map_lo, map_hi] if len(n_landmarks) == 1 else None,
        "landmarks_per_run": sorted(n_landmarks),
        "landmark_error_median_m": float(np.median(errors)),
        "landmark_error_p95_m": float(np.percentile(errors, 95)),
        "final_pose_error_median_m": float(np.median([r.final_pose_error for r in runs])),
        "observations_per_run_mean": float(np.mean([r.observations for r in runs])),
        "rejected_per_run_mean": float(np.mean([r.rejected for r in runs])),
        "consistent": bool(lo <= walk_mean <= hi and lm_lo <= lm_mean <= lm_hi),
        "anees_per_tick": [float(v) for v in anees],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0, help="first seed; runs use seed .. seed + runs - 1")
    parser.add_argument("--variant-runs", type=int, default=20, help="runs of the JCBB and unlabelled variants")
    parser.add_argument("--drive-runs", type=int, default=50, help="runs of the differential-drive loop")
    parser.add_argument("--drive-default-runs", type=int, default=20,
                        help="runs of the loop with the odometry model's default parameters")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--plot", type=Path, default=None, help="write a PNG of the first run here")
    args = parser.parse_args(argv)

    scenario = load_scenario(SCENARIO)
    seeds = list(range(args.seed, args.seed + args.runs))
    start = time.perf_counter()
    runs = [run_walk(scenario, s, keep_paths=(i == 0 and args.plot is not None)) for i, s in enumerate(seeds)]
    elapsed = time.perf_counter() - start
    main_summary = summarize(runs)
    variants = {}
    for name, kw in (("jcbb_labelled", {"association": "jcbb"}),
                     ("nn_unlabelled", {"labels": False}),
                     ("jcbb_unlabelled", {"association": "jcbb", "labels": False})):
        vruns = [run_walk(scenario, s, **kw) for s in seeds[: args.variant_runs]]  # type: ignore[arg-type]
        summary = summarize(vruns)
        summary.pop("anees_per_tick")
        variants[name] = summary
    start = time.perf_counter()
    drive_seeds = list(range(args.seed, args.seed + args.drive_runs))
    drive = summarize_drive([run_drive(s, "calibrated") for s in drive_seeds])
    drive_s = time.perf_counter() - start
    drive_default = summarize_drive([run_drive(s, "default") for s in drive_seeds[: args.drive_default_runs]])
    drive_default.pop("anees_per_tick")
    calibrated = drive_model("calibrated")

    result = {
        "benchmark": "ekf_consistency",
        "scenario": SCENARIO,
        "seeds": [seeds[0], seeds[-1]],
        "observation_source": "camera projection of the true poster corners + N(0, 1 px) (recognition stand-in), "
                              "range from the simulated laser scan via seeknav.slam.target.locate_target",
        "motion_source": "sim.robot.odometry() increments, WalkMotionModel with the scenario's walk errors and drift",
        "association": "nn, labels from the stand-in recognition",
        "targets": {"anees_inside_95_bounds": True, "landmark_error_median_m": 0.05},
        "seconds_per_run": elapsed / len(runs),
        **main_summary,
        "variants": variants,
        "differential_drive": {
            "setup": {"loop_m": list(LOOP), "loops": LOOPS, "speed_m_s": DRIVE_SPEED, "turn_rate_rad_s": DRIVE_TURN_RATE,
                      "encoder_noise_alphas": list(DRIVE.odom_noise), "encoder_sample_period_s": PHYSICS_DT,
                      "odometry_increment_period_s": ODOM_DT, "observation_rate_hz": 1.0 / (ODOM_DT * OBSERVE_EVERY),
                      "landmarks": {k: list(v) for k, v in DRIVE_LANDMARKS.items()}, "sensor_range_m": SENSOR_RANGE,
                      "sensor_fov_deg": math.degrees(2 * SENSOR_HALF_FOV), "range_sigma_m": RANGE_SIGMA,
                      "bearing_sigma_deg": math.degrees(BEARING_SIGMA),
                      "motion_source": "seeknav.sim.motion.DifferentialDrive odometry increments (never the truth)",
                      "association": "nn, landmarks labelled by name"},
            "seeds": [drive_seeds[0], drive_seeds[-1]],
            "seconds_per_run": drive_s / len(drive_seeds),
            "calibrated_model": {"translation_var_per_m": calibrated.translation_var_per_m,
                                 "translation_var_per_rad": calibrated.translation_var_per_rad,
                                 "lateral_var_per_m": calibrated.lateral_var_per_m,
                                 "rotation_var_per_m": calibrated.rotation_var_per_m,
                                 "rotation_var_per_rad": calibrated.rotation_var_per_rad},
            "calibrated": drive,
            "default_parameters": drive_default,
        },
        "machine": machine(),
    }
    write_result(args.out, result)
    if args.plot is not None:
        from seeknav.viz.ekf import ekf_figure
        from seeknav.viz.world import save_figure

        first = runs[0]
        assert first.ekf is not None
        truth_xy = {p.name: p.center[:2] for p in scenario.world.posters}
        fig = ekf_figure(first.ekf, estimate=first.estimate, truth=first.truth, true_landmarks=truth_xy,
                         world=scenario.world, pose_covariances=first.pose_covariances, pose_ellipses_every=20,
                         title=f"EKF-SLAM, {SCENARIO}, seed {first.seed}")
        save_figure(fig, args.plot)
    lo, hi = main_summary["anees_bounds_95"]
    lines = [
        "# EKF-SLAM consistency",
        "",
        f"Machine: {result['machine']['platform']}, {result['machine']['cpu']}, one thread.",
        "",
        "| EKF-SLAM, nao-three-landmarks | runs (+ bumped) | ANEES (walk mean) | 95 % bounds | ticks inside | "
        "landmark NEES | landmark error, map (median / p95) | filter sigma (median) | "
        "landmark error, robot frame (median / p95) | target (median) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    rows = [("NN, labelled", main_summary)] + [(k.replace("_", ", "), v) for k, v in variants.items()]
    for name, s in rows:
        lines.append(
            f"| {name} | {s['runs']} (+{s['runs_with_bumps']}) | {s['anees_mean_over_walk']:.2f} | "
            f"[{s['anees_bounds_95'][0]:.2f}, {s['anees_bounds_95'][1]:.2f}] | "
            f"{100 * s['fraction_of_ticks_inside_bounds']:.0f} % | {s['landmark_nees_mean']:.2f} | "
            f"{100 * s['landmark_error_median_m']:.1f} / {100 * s['landmark_error_p95_m']:.1f} cm | "
            f"{100 * s['landmark_sigma_median_m']:.1f} cm | {100 * s['landmark_error_robot_frame_median_m']:.1f} / "
            f"{100 * s['landmark_error_robot_frame_p95_m']:.1f} cm | <= 5 cm |")
    lines += [
        "",
        f"Differential drive: {LOOPS} counter-clockwise loops of a {LOOP[0]:g} x {LOOP[1]:g} m rectangle at "
        f"{DRIVE_SPEED:g} m/s (turns in place at {DRIVE_TURN_RATE:g} rad/s) among {len(DRIVE_LANDMARKS)} point "
        f"landmarks, odometry increments at {1 / ODOM_DT:g} Hz from the simulator's encoders, range-bearing "
        f"observations at {1 / (ODOM_DT * OBSERVE_EVERY):g} Hz (range <= {SENSOR_RANGE:g} m, "
        f"{math.degrees(2 * SENSOR_HALF_FOV):g} deg field of view, sigma {100 * RANGE_SIGMA:g} cm / "
        f"{math.degrees(BEARING_SIGMA):g} deg).",
        "",
        "| EKF-SLAM, differential-drive loop | runs | ANEES (drive mean) | 95 % bounds | ticks inside | "
        "landmark NEES | 95 % bounds | map NEES (all landmarks jointly) | 95 % bounds | landmark error (median / p95) | "
        "observations rejected by the gate |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in (("calibrated odometry model", drive), ("OdometryMotionModel defaults", drive_default)):
        map_bounds = "-" if s["map_nees_bounds_95"] is None else \
            f"[{s['map_nees_bounds_95'][0]:.1f}, {s['map_nees_bounds_95'][1]:.1f}] ({s['map_nees_dof']} dof)"
        lines.append(
            f"| {name} | {s['runs']} | {s['anees_mean_over_drive']:.2f} | [{s['anees_bounds_95'][0]:.2f}, "
            f"{s['anees_bounds_95'][1]:.2f}] | {100 * s['fraction_of_ticks_inside_bounds']:.0f} % | "
            f"{s['landmark_nees_mean']:.2f} | [{s['landmark_nees_bounds_95'][0]:.2f}, "
            f"{s['landmark_nees_bounds_95'][1]:.2f}] | {s['map_nees_mean']:.1f} | {map_bounds} | "
            f"{100 * s['landmark_error_median_m']:.2f} / {100 * s['landmark_error_p95_m']:.2f} cm | "
            f"{100 * s['rejected_per_run_mean'] / s['observations_per_run_mean']:.2f} % |")
    md = "\n".join(lines) + "\n"
    write_text_atomic(args.out.with_suffix(".md"), md)
    print(md)
    print(f"wrote {args.out} and {args.out.with_suffix('.md')} ({elapsed:.1f} s for {len(runs)} walks, "
          f"{drive_s:.1f} s for {len(drive_seeds)} drives; bounds [{lo:.2f}, {hi:.2f}])", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
