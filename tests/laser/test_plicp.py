"""PLICP: a known transform between a real scan and its re-cast copy, corridors, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2, wrap_angle
from seeknav.laser import PLICPOptions, ScanMatchFailed, match_scans, plicp
from seeknav.laser.odometry import LaserOdometry, relative_errors
from seeknav.sensors.laser import HOKUYO_URG04LX, LaserScan
from seeknav.sim.raycast import cast_rays


def polyline_segments(points: np.ndarray, max_gap: float = 0.3) -> np.ndarray:
    """The surfaces of a scan: segments between consecutive points closer than ``max_gap``."""
    a, b = points[:-1], points[1:]
    keep = np.hypot(*(b - a).T) < max_gap
    return np.hstack([a[keep], b[keep]])


def recast(scan: LaserScan, segments: np.ndarray, ref_T_cur: Pose2) -> LaserScan:
    r, _ = cast_rays((ref_T_cur.x, ref_T_cur.y), ref_T_cur.theta, angle_min=scan.angle_min,
                     angle_increment=scan.angle_increment, n_rays=len(scan), segments=segments)
    return scan.with_ranges(np.where(np.isfinite(r) & (r < scan.range_max), r, np.inf))


@pytest.fixture(scope="module")
def intel_scan(data_dir):
    from seeknav.io.carmen import read_carmen

    for i, rec in enumerate(read_carmen(data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz")):
        if i == 120:
            return rec.scan
    raise AssertionError("the Intel log is shorter than expected")


def corridor_scan(pose: Pose2, *, length: float = 60.0, half_width: float = 1.0) -> LaserScan:
    walls = np.array([[-length / 2, half_width, length / 2, half_width],
                      [-length / 2, -half_width, length / 2, -half_width]])
    spec = HOKUYO_URG04LX
    r, _ = cast_rays((pose.x, pose.y), pose.theta, angle_min=spec.angle_min,
                     angle_increment=spec.angle_increment, n_rays=spec.n_beams, segments=walls)
    return spec.scan(np.where(r < spec.range_max, r, np.inf))


@pytest.mark.parametrize("truth", [Pose2(0.15, -0.10, math.radians(4.0)), Pose2(-0.25, 0.2, math.radians(-9.0))])
def test_recovers_known_transform_of_a_real_scan(intel_scan, truth):
    segments = polyline_segments(intel_scan.points())
    cur = recast(intel_scan, segments, truth)
    assert cur.valid_mask().sum() > 50
    res = plicp(intel_scan, cur, initial_guess=Pose2.identity())
    assert res.converged, res.reason
    e = truth.between(res.ref_T_cur)
    assert math.hypot(e.x, e.y) < 0.01 and abs(e.theta) < math.radians(0.2)
    assert res.rms_error < 0.01 and res.inlier_fraction > 0.8
    # the covariance is a proper, small covariance
    assert np.all(np.linalg.eigvalsh(res.covariance) > 0) and res.covariance[0, 0] < 1e-3


def test_coarse_search_recovers_from_a_large_initial_error(intel_scan):
    truth = Pose2(0.2, 0.1, math.radians(6.0))
    cur = recast(intel_scan, polyline_segments(intel_scan.points()), truth)
    guess = truth @ Pose2(0.25, -0.15, math.radians(14.0))
    res = match_scans(intel_scan, cur, initial_guess=guess)
    e = truth.between(res.ref_T_cur)
    assert res.converged and math.hypot(e.x, e.y) < 0.02 and abs(e.theta) < math.radians(0.5)


def test_corridor_reports_the_weak_direction_in_its_covariance():
    ref = corridor_scan(Pose2.identity())
    truth = Pose2(0.4, 0.05, math.radians(2.0))
    cur = corridor_scan(truth)
    res = plicp(ref, cur, initial_guess=Pose2(0.1, 0.0, 0.0))
    assert res.converged
    # across the corridor and in heading the walls pin the pose down ...
    assert abs(res.ref_T_cur.y - truth.y) < 0.005 and abs(wrap_angle(res.ref_T_cur.theta - truth.theta)) < 1e-3
    # ... along it they do not: the x variance dwarfs the y variance, and the weak axis is x
    cov = res.covariance
    assert cov[0, 0] > 1e3 * cov[1, 1]
    assert abs(res.weak_direction()[0]) > 0.99


def test_invalid_readings_are_ignored(intel_scan):
    truth = Pose2(0.1, 0.05, math.radians(3.0))
    cur = recast(intel_scan, polyline_segments(intel_scan.points()), truth)
    r = cur.ranges.copy()
    r[::9] = np.nan
    r[1::9] = -1.0
    r[2::9] = 0.0
    r[3::9] = np.inf
    res = plicp(intel_scan, cur.with_ranges(r))
    e = truth.between(res.ref_T_cur)
    assert res.converged and math.hypot(e.x, e.y) < 0.01


def test_too_few_valid_points_is_a_typed_failure():
    spec = HOKUYO_URG04LX
    good = corridor_scan(Pose2.identity())
    r = np.full(spec.n_beams, np.nan)
    r[:9] = 1.0  # nine valid readings: fewer than ten
    sparse = spec.scan(r)
    for fn in (plicp, match_scans):
        res = fn(good, sparse)
        assert not res.converged and res.reason == "too_few_points"
        with pytest.raises(ScanMatchFailed) as info:
            res.raise_if_failed()
        assert info.value.reason == "too_few_points" and info.value.result is res


def test_no_overlap_does_not_report_convergence():
    ref = corridor_scan(Pose2.identity())
    # a scan of a wall far from anything in the reference
    spec = HOKUYO_URG04LX
    r, _ = cast_rays((0.0, 0.0), 0.0, angle_min=spec.angle_min, angle_increment=spec.angle_increment,
                     n_rays=spec.n_beams, segments=np.array([[3.5, -3.0, 3.5, 3.0]]))
    cur = spec.scan(np.where(r < spec.range_max, r, np.inf))
    res = match_scans(ref, cur, initial_guess=Pose2(0.0, 0.0, 0.0))
    assert not res.converged


def test_inputs_are_not_changed(intel_scan):
    before = intel_scan.ranges.copy()
    plicp(intel_scan, intel_scan)
    assert np.array_equal(before, intel_scan.ranges, equal_nan=True)


def test_laser_odometry_beats_corrupted_wheel_odometry(data_dir):
    """The issue's target: the local relative error below half that of corrupted wheel odometry."""
    from seeknav.io.carmen import read_carmen

    recs = []
    for rec in read_carmen(data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz"):
        recs.append(rec)
        if len(recs) == 60:
            break
    rng = np.random.default_rng(11)
    ref = [r.logged_pose for r in recs]
    wheel = [ref[0]]
    for a, b in zip(recs[:-1], recs[1:]):
        inc = a.odometry.odom_T_base.between(b.odometry.odom_T_base)
        s = 1.0 + rng.normal(0, 0.1)
        th = inc.theta * (1 + rng.normal(0, 0.1)) + math.radians(rng.normal(0, 0.5))
        wheel.append(wheel[-1] @ Pose2(inc.x * s, inc.y * s, th))
    odo = LaserOdometry(base_T_laser=recs[0].base_T_laser, start=ref[0])
    laser = [odo.update(r.scan, w).odom_T_base for r, w in zip(recs, wheel)]
    lt, lr = relative_errors(laser, ref)
    wt, wr = relative_errors(wheel, ref)
    assert np.mean(lt) < 0.5 * np.mean(wt) and np.mean(lr) < 0.5 * np.mean(wr)
    assert odo.failures <= 3


# --------------------------------------------------------------------------- free-space check, seeds, cycles
def _plicp_module():
    import importlib

    return importlib.import_module("seeknav.laser.plicp")


def test_free_space_check_flags_a_misaligned_fit_and_passes_the_true_one(intel_scan):
    """Points moved into the reference's free space are violations; at the truth there are few."""
    P = _plicp_module()
    truth = Pose2(0.15, -0.05, math.radians(3.0))
    cur = recast(intel_scan, polyline_segments(intel_scan.points()), truth)
    prep = P._Prepared(intel_scan, cur, P.DEFAULT_OPTIONS)
    ref_r, ref_valid = prep.ref[2], prep.ref[3]

    def violations(T):
        n_vis, n_viol = P._visibility(T.x, T.y, T.theta, prep.cur_x, prep.cur_y, ref_r, ref_valid,
                                      prep.angle_min, prep.inc, 0.05)
        return n_vis, n_viol / max(n_vis + n_viol, 1)

    n_vis, at_truth = violations(truth)
    assert n_vis > 0.8 * prep.n_cur and at_truth < 0.02
    # half a metre forward of the truth, much of the scan sits in front of the reference's walls
    _, off = violations(truth @ Pose2(0.5, 0.0, 0.0))
    assert off > 0.2
    # a point behind every reference reading is occluded, not a violation: far beyond the scan
    far = P._visibility(0.0, 0.0, 0.0, np.array([60.0]), np.array([0.0]), ref_r, ref_valid,
                        prep.angle_min, prep.inc, 0.05)
    assert far == (0, 0)


def test_pick_seeds_returns_separated_maxima_best_first():
    P = _plicp_module()
    scores = np.zeros((7, 9, 9))
    scores[3, 4, 4] = 10.0
    scores[3, 4, 5] = 9.0  # the neighbour of the best cell: suppressed
    scores[0, 0, 8] = 8.0
    scores[6, 8, 0] = 7.0
    cells = P._pick_seeds(scores, 3, 2, 3)
    assert [tuple(c) for c in cells] == [(3, 4, 4), (0, 0, 8), (6, 8, 0)]
    assert len(P._pick_seeds(scores, 1, 2, 3)) == 1


def test_match_scans_searches_only_when_the_first_fit_is_inconsistent(intel_scan):
    truth = Pose2(0.1, 0.05, math.radians(2.0))
    cur = recast(intel_scan, polyline_segments(intel_scan.points()), truth)
    near = match_scans(intel_scan, cur, initial_guess=truth @ Pose2(0.02, -0.02, 0.01))
    assert near.converged and near.hypotheses == 1
    e = truth.between(near.ref_T_cur)
    assert math.hypot(e.x, e.y) < 0.01
    # a guess that PLICP alone cannot recover from makes it search, and the search finds the truth
    far_guess = truth @ Pose2(-0.3, 0.1, math.radians(-15.0))
    alone = plicp(intel_scan, cur, initial_guess=far_guess)
    searched = match_scans(intel_scan, cur, initial_guess=far_guess)
    assert not truth.between(alone.ref_T_cur).is_close(Pose2.identity(), atol=0.02)
    assert searched.hypotheses > 1 and searched.converged
    e = truth.between(searched.ref_T_cur)
    assert math.hypot(e.x, e.y) < 0.02 and abs(e.theta) < math.radians(0.5)
    assert searched.close_fraction > 0.8


def test_plicp_stops_on_a_limit_cycle_instead_of_running_out_of_iterations(data_dir):
    """Csail key scans 1 and 2 from a perturbed guess: the correspondences flip between two sets.

    Without the cycle test the estimate alternates by 0.1 mm per step until ``max_iterations``
    (40) runs out and the fit reports ``not_converged``.
    """
    from seeknav.io.carmen import read_carmen

    recs = []
    for rec in read_carmen(data_dir / "laser" / "radish_corrected" / "csail-corrected.log.gz"):
        recs.append(rec)
        if len(recs) == 3:
            break
    a, b = recs[1], recs[2]
    truth = (a.logged_pose @ a.base_T_laser).between(b.logged_pose @ b.base_T_laser)
    guess = Pose2(0.2778608883125933, 0.02002255648540569, 0.7489210090702008)
    res = plicp(a.scan, b.scan, initial_guess=guess)
    assert res.converged and res.iterations < 40
    e = truth.between(res.ref_T_cur)
    assert math.hypot(e.x, e.y) < 0.05 and abs(e.theta) < math.radians(1.5)


# Intel key-scan pairs (index i: scans i and i + 1) with the benchmark's seed-0 perturbations
# of the reference ``ref_T_cur``: before the robust polish, match_scans stopped at another
# fixed point of the trimmed cost from each of these guesses (up to 20 cm / 1.5 degrees from
# its exact-start result).
INTEL_PERTURBED = [
    (8, Pose2(-0.17523147326344785, 0.15709420998634674, 0.26033851359453974)),
    (12, Pose2(0.1606889281973631, -0.13380676608319833, 0.22726465351107317)),
    (31, Pose2(0.27685289083606796, -0.03286464601686857, 0.23939469023537896)),
]


@pytest.fixture(scope="module")
def intel_key_scans(data_dir):
    from seeknav.io.laserlog import read_laser_log

    recs = []
    for rec in read_laser_log(data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz"):
        recs.append(rec)
        if len(recs) == 33:
            break
    return recs


def _pair(recs, i):
    a, b = recs[i], recs[i + 1]
    return a.scan, b.scan, (a.logged_pose @ a.base_T_laser).between(b.logged_pose @ b.base_T_laser)


@pytest.mark.parametrize(("index", "perturbation"), INTEL_PERTURBED)
def test_large_perturbation_ends_at_the_exact_start_result(intel_key_scans, index, perturbation):
    """From 0.2-0.3 m / 13-15 degrees off, the same pose as from the reference (5 cm, 1 degree)."""
    ref, cur, truth = _pair(intel_key_scans, index)
    exact = match_scans(ref, cur, initial_guess=truth)
    far = match_scans(ref, cur, initial_guess=truth @ perturbation)
    assert exact.converged and far.converged
    e = exact.ref_T_cur.between(far.ref_T_cur)
    assert math.hypot(e.x, e.y) <= 0.05 and abs(e.theta) <= math.radians(1.0)
    # and both agree with the SLAM-corrected reference within its own noise
    e = truth.between(far.ref_T_cur)
    assert math.hypot(e.x, e.y) <= 0.05 and abs(e.theta) <= math.radians(1.0)


def test_robust_polish_keeps_a_known_transform_and_can_be_switched_off(intel_scan):
    truth = Pose2(0.15, -0.10, math.radians(4.0))
    cur = recast(intel_scan, polyline_segments(intel_scan.points()), truth)
    guess = truth @ Pose2(0.05, 0.04, math.radians(2.0))
    polished = match_scans(intel_scan, cur, initial_guess=guess)
    plain = match_scans(intel_scan, cur, initial_guess=guess, polish_scales=(), hypothesis_epsilon=1e-4)
    alone = plicp(intel_scan, cur, initial_guess=guess)
    for res in (polished, plain):
        assert res.converged
        e = truth.between(res.ref_T_cur)
        assert math.hypot(e.x, e.y) < 0.01 and abs(e.theta) < math.radians(0.2)
    # without polishing (and with the options' epsilons) the accepted first fit is plain PLICP's
    assert plain.ref_T_cur.is_close(alone.ref_T_cur, atol=1e-9)
    assert polished.iterations > plain.iterations


def test_cauchy_weighted_step_ignores_a_gross_outlier():
    """Censi's step with Cauchy weights: a gross outlier barely moves the exact solution."""
    P = _plicp_module()
    rng = np.random.default_rng(3)
    n = 100
    ang = rng.uniform(0, 2 * math.pi, n)
    nrm = np.column_stack([np.cos(ang), np.sin(ang)])
    lines = rng.uniform(-3, 3, size=(n, 2))
    delta = np.array([0.02, -0.01])  # the current points are the line points moved by delta
    pts = lines + delta
    pts[0] += 0.4 * nrm[0]  # but one lies 40 cm off its line
    e = np.sum(nrm * (pts - lines), axis=1)
    errors = {}
    for scale in (0.0, 0.02):
        ok, dtx, dty, dth, kept = P._censi_step(pts[:, 0].copy(), pts[:, 1].copy(), nrm[:, 0].copy(),
                                                nrm[:, 1].copy(), e, np.abs(e), n, np.inf, 1e-9, scale)
        assert ok and kept == n
        errors[scale] = math.hypot(dtx + delta[0], dty + delta[1]) + abs(dth)
    assert errors[0.02] < 1e-3 and errors[0.02] < 0.1 * errors[0.0]


def test_reference_smoothing_removes_the_rotation_bias_of_noisy_two_point_lines():
    """URG-04LX scans with 1 cm range noise, the robot turning 3.4 degrees per scan in the lab:
    lines through two raw neighbouring readings (beams a centimetre apart) tilt with the noise,
    and PLICP fell short of the turn by 0.035 degrees per scan on average; smoothed, it does not."""
    from dataclasses import replace

    from seeknav.sim.scenario import load_scenario
    from seeknav.sim.simulator import Simulation

    sim = Simulation(load_scenario("lab-five-goals"), seed=0)
    spec, mount = sim.robot.laser_spec, sim.robot.base_T_laser
    rng = np.random.default_rng(0)
    pose = load_scenario("lab-five-goals").robot.start
    errors = {"smoothed": [], "raw": []}
    raw = replace(PLICPOptions(), smoothing_beams=0)
    for _ in range(60):
        nxt = pose @ Pose2(0.0, 0.0, math.radians(3.44))
        scans = []
        for p in (pose, nxt):
            r = sim.laser_ranges(p)
            hit = np.isfinite(r)
            r[hit] += rng.normal(0.0, 0.01, int(hit.sum()))
            scans.append(spec.scan(r))
        truth = (pose @ mount).between(nxt @ mount)
        for name, opts in (("smoothed", PLICPOptions()), ("raw", raw)):
            res = plicp(scans[0], scans[1], initial_guess=truth, options=opts)
            errors[name].append(math.degrees(wrap_angle(res.ref_T_cur.theta - truth.theta)))
        pose = nxt
    assert abs(np.mean(errors["smoothed"])) < 0.012 < abs(np.mean(errors["raw"]))
    with pytest.raises(ValueError):
        PLICPOptions(smoothing_beams=-1)
