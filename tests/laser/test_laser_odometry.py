"""Laser odometry at the sensor's rate on simulated scans: the per-scan matches must not carry a
bias, since the odometry integrates thousands of them."""

import math

import pytest

from seeknav.laser.odometry import LaserOdometry
from seeknav.sim.scenario import load_scenario
from seeknav.sim.simulator import Simulation


def drive(v: float, w: float, scans: int = 200, seed: int = 0):
    """Drive the lab robot at ``(v, w)`` for ``scans`` scans (1 cm range noise, the wheel
    odometry as each match's guess); returns the laser odometry and the true final pose."""
    sim = Simulation(load_scenario("lab-five-goals"), seed=seed)
    robot = sim.robot
    odo = LaserOdometry(base_T_laser=robot.base_T_laser, start=sim.truth.pose())
    robot.command_velocity(v, w)
    last, n = None, 0
    while n < scans:
        robot.step(robot.laser_spec.scan_time)
        scan = robot.latest_scan()
        if scan is None or scan is last:
            continue
        last = scan
        odo.update(scan, robot.odometry().odom_T_base)
        n += 1
    return odo, sim.truth.pose()


@pytest.mark.parametrize("v, w", [(0.3, 0.1), (0.2, -0.15)])
def test_twenty_seconds_of_driving_leave_little_heading_error(v, w):
    # a weighted (Cauchy) polish of every match turned 0.03-0.08 degrees per scan too far here
    # (6-15 degrees after 200 scans); trimmed PLICP stays within about a degree
    odo, truth = drive(v, w)
    assert odo.failures == 0
    assert abs(math.degrees(math.remainder(odo.pose.theta - truth.theta, 2 * math.pi))) < 2.0
    assert odo.pose.distance_to(truth) < 0.15
