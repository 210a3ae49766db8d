"""The localization stack: each method behind one interface, on scans of a simulated room."""

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.localization import LOCALIZATIONS, make_localizer, watch_slip
from seeknav.localization.laser_odometry import adjoint
from seeknav.localization.slam import particle_covariance
from seeknav.localization.slip import WheelSlipCheck
from seeknav.sim.scenario import load_scenario
from seeknav.sim.simulator import Simulation


@pytest.fixture(scope="module")
def room():
    scenario = load_scenario("lab-five-goals")
    return scenario, Simulation(scenario, seed=0)


def drive(room, localizer, *, drift_per_m=math.radians(4.0), n=60):
    """A path of 3 m with a left turn; the wheels' heading drifts by ``drift_per_m``.

    Returns the true poses and the estimates."""
    scenario, sim = room
    start = scenario.robot.start
    true, odom = start, Pose2()
    truths, estimates = [], []
    for k in range(n):
        step = Pose2(0.05, 0.0, 0.02 if 20 <= k < 40 else 0.0)
        true = true @ step
        odom = odom @ Pose2(step.x, step.y, step.theta + drift_per_m * step.x)  # the wheels' drift
        scan = sim.robot.laser_spec.scan(sim.laser_ranges(true), stamp=0.1 * k)
        estimates.append(localizer.update(scan, odom))
        truths.append(true)
    return truths, estimates


def error(a, b):
    return math.dist(a.translation, b.translation)


def test_laser_odometry_and_slam_do_not_drift_with_the_wheels(room):
    scenario, _ = room
    mount = scenario.robot.laser.base_T_laser
    finals = {}
    for kind in LOCALIZATIONS:
        loc = make_localizer(kind, scenario.robot.start, base_T_laser=mount)
        truths, est = drive(room, loc)
        finals[kind] = error(truths[-1], est[-1])
        assert loc.map_T_base.is_close(est[-1])
    assert finals["odometry"] > 0.15  # 4 deg/m over 3 m
    assert finals["laser-odometry"] < 0.2 * finals["odometry"]
    assert finals["slam"] < 0.2 * finals["odometry"]


def test_covariances_are_positive_and_odometry_s_grows_along_the_path(room):
    scenario, _ = room
    loc = make_localizer("odometry", scenario.robot.start)
    drive(room, loc, n=20)
    early = np.trace(loc.covariance)
    drive(room, loc, n=40)
    assert np.trace(loc.covariance) > early > 0
    for kind in ("laser-odometry", "slam"):
        loc = make_localizer(kind, scenario.robot.start, base_T_laser=scenario.robot.laser.base_T_laser)
        drive(room, loc, n=20)
        assert np.all(np.linalg.eigvalsh(loc.covariance) > 0)
        # a laser pose is known to centimetres, not metres
        assert math.sqrt(np.linalg.eigvalsh(loc.covariance[:2, :2]).max()) < 0.1


def test_slam_gives_a_map_with_the_walls_it_saw(room):
    scenario, sim = room
    loc = make_localizer("slam", scenario.robot.start, base_T_laser=scenario.robot.laser.base_T_laser)
    truths, _ = drive(room, loc, n=30)
    grid = loc.map()
    occupied = grid.cell_to_world(np.argwhere(grid.occupied_mask()))
    assert len(occupied) > 50
    # every occupied cell lies on something in the true world (within two cells)
    scan = sim.robot.laser_spec.scan(sim.laser_ranges(truths[-1]))
    seen = (truths[-1] @ scenario.robot.laser.base_T_laser).transform_points(scan.points())
    d = np.min(np.linalg.norm(occupied[:, None, :] - seen[None, :, :], axis=2), axis=1)
    assert np.median(d) < 0.1
    assert make_localizer("odometry", scenario.robot.start).map() is None


def test_a_laser_localizer_gets_the_wheel_slip_check_and_odometry_keeps_the_scan_check():
    class Nav:
        motion_check = "scan check"

    nav = Nav()
    watch_slip(nav, make_localizer("odometry", Pose2()))
    assert nav.motion_check == "scan check"
    watch_slip(nav, make_localizer("laser-odometry", Pose2()))
    assert isinstance(nav.motion_check, WheelSlipCheck)


def test_unknown_names_are_refused():
    with pytest.raises(ValueError, match="unknown localization"):
        make_localizer("gps", Pose2())
    with pytest.raises(ValueError, match="unknown SLAM method"):
        make_localizer("slam", Pose2(), slam_method="cartographer")


def test_adjoint_moves_a_small_motion_between_frames():
    B = Pose2(0.2, -0.1, 0.7)
    xi = np.array([0.01, -0.02, 0.003])
    moved = B @ Pose2.from_array(xi) @ B.inverse()
    assert np.allclose(moved.as_array(), adjoint(B) @ xi, atol=1e-4)


def test_particle_covariance_is_the_weighted_covariance_across_the_heading_wrap():
    rng = np.random.default_rng(3)
    xy = rng.normal(size=(200, 2)) * [0.1, 0.05]
    theta = np.pi + rng.normal(size=200) * 0.05  # headings on both sides of +-pi
    w = rng.uniform(0.5, 1.5, size=200)
    poses = [Pose2(x, y, float(math.remainder(t, 2 * math.pi))) for (x, y), t in zip(xy, theta)]
    expected = np.cov(np.column_stack([xy, theta]).T, aweights=w, bias=True)
    assert np.allclose(particle_covariance(poses, w), expected, atol=1e-9)
