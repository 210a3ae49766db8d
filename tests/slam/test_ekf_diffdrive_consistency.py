"""EKF-SLAM on the differential drive: the odometry model calibrated to the encoders, and the
filter's NEES on a short loop (benchmarks/ekf_consistency.py runs the 50-seed version)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.sim.motion import DifferentialDrive, DifferentialDriveParams
from seeknav.slam.consistency import nees, pose_error
from seeknav.slam.ekf import EkfSlam, OdometryMotionModel, RangeBearing, range_bearing

PARAMS = DifferentialDriveParams()
H = 0.02  # s: the encoders' sample period in the simulator
SPEED, TURN_RATE = 0.5 * PARAMS.max_speed, 0.5 * PARAMS.max_turn_rate  # what command_step drives at
CALIBRATED = OdometryMotionModel.from_velocity_noise(PARAMS.odom_noise, sample_period=H, speed=SPEED,
                                                     turn_rate=TURN_RATE)
MARKS = {"a": (1.0, -0.8), "b": (2.6, 0.5), "c": (1.8, 2.2), "d": (-0.7, 1.6), "e": (0.9, 0.7)}
SIGMA_R, SIGMA_B = 0.03, math.radians(1.0)


def drive_once(step: Pose2, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``truth - estimate`` after one commanded step, and the covariance the filter predicts from
    the step's 10 Hz odometry increments (no observations)."""
    drive = DifferentialDrive(PARAMS, np.random.default_rng(seed))
    drive.command_step(step)
    ekf = EkfSlam(CALIBRATED)
    truth = Pose2()
    while drive.is_moving():
        increment = Pose2()
        for _ in range(5):
            t, o, _ = drive.advance(H)
            truth, increment = truth @ t, increment @ o
        ekf.predict(increment)
    return pose_error(truth.as_array(), ekf.pose.as_array()), ekf.pose_covariance


@pytest.mark.parametrize("step", [Pose2(0.5, 0.0, 0.0), Pose2(0.0, 0.0, math.pi / 2)], ids=["straight", "turn"])
def test_calibrated_odometry_model_predicts_the_simulated_encoder_errors(step):
    runs = [drive_once(step, s) for s in range(300)]
    errors = np.array([e for e, _ in runs])
    predicted = runs[0][1]  # the same commands give the same covariance, up to the noise in the increments
    for r in range(3):
        # 300 samples: the sample variance is within +-25 % of the truth with > 99.9 % probability
        assert errors[:, r].var() == pytest.approx(predicted[r, r], rel=0.25), (r, errors[:, r].var(), predicted[r, r])
    assert abs(errors[:, 0].mean()) < 4 * math.sqrt(predicted[0, 0] / len(runs))  # unbiased


def test_from_velocity_noise_rejects_bad_input():
    with pytest.raises(BadInput):
        OdometryMotionModel.from_velocity_noise((0.1, 0, 0, 0), sample_period=0.0, speed=1.0, turn_rate=1.0)
    with pytest.raises(BadInput):
        OdometryMotionModel.from_velocity_noise((-0.1, 0, 0, 0), sample_period=0.02, speed=1.0, turn_rate=1.0)


def loop_nees(model: OdometryMotionModel, seed: int) -> tuple[float, float]:
    """Mean pose NEES over one 2 x 1.5 m loop, and the mean landmark NEES at its end."""
    drive = DifferentialDrive(PARAMS, np.random.default_rng(seed))
    sensor = np.random.default_rng([seed, 1])
    for side in (2.0, 1.5, 2.0, 1.5):
        drive.command_step(Pose2(side, 0.0, 0.0))
        drive.command_step(Pose2(0.0, 0.0, math.pi / 2))
    ekf = EkfSlam(model, new_landmarks="labelled")
    truth = Pose2()
    pose_nees = []
    tick = 0
    while drive.is_moving():
        increment = Pose2()
        for _ in range(5):  # odometry at 10 Hz
            t, o, _ = drive.advance(H)
            truth, increment = truth @ t, increment @ o
        ekf.predict(increment)
        if tick % 2 == 0:
            seen = []
            for name, xy in MARKS.items():
                z, _, _ = range_bearing(truth.as_array(), xy)
                if z[0] < 4.0 and abs(z[1]) < math.radians(120):
                    seen.append(RangeBearing.from_sigmas(z[0] + sensor.normal(0, SIGMA_R), z[1] + sensor.normal(0, SIGMA_B),
                                                         range_sigma=SIGMA_R, bearing_sigma=SIGMA_B, label=name))
            ekf.update(seen)
        pose_nees.append(nees(pose_error(truth.as_array(), ekf.pose.as_array()), ekf.pose_covariance))
        tick += 1
    lm = [nees(np.array(MARKS[m.label]) - m.position, m.covariance) for m in ekf.landmarks]
    assert len(lm) == len(MARKS)
    return float(np.mean(pose_nees)), float(np.mean(lm))


def test_diff_drive_filter_nees_is_consistent_with_the_calibrated_model():
    results = np.array([loop_nees(CALIBRATED, s) for s in range(6)])
    pose, landmark = results.mean(axis=0)
    # chi-square means: 3 for the pose, 2 per landmark; loose bands for 6 seeds
    assert 1.5 < pose < 6.0, pose
    assert 0.8 < landmark < 4.0, landmark
