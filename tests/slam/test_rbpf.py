"""Tests of the GMapping-style particle filter (seeknav.slam.rbpf) and its shared maps."""

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.laser.odometry import LaserOdometry
from seeknav.sensors import HOKUYO_URG04LX as SPEC
from seeknav.sensors import SICK_LMS200_1DEG
from seeknav.sim.raycast import cast_rays
from seeknav.slam.grid import OccupancyGrid
from seeknav.slam.rbpf import RbpfOptions, RbpfSlam, low_variance_resample
from seeknav.slam.rbpf_map import SharedTileMaps
from seeknav.slam.scan_slam import ScanSlam

# a 10 m x 7 m room with boxes and a partition, so that every pose sees structure
SEGMENTS = np.array(
    [
        (0, 0, 10, 0), (10, 0, 10, 7), (10, 7, 0, 7), (0, 7, 0, 0),
        (2, 2, 3, 2), (3, 2, 3, 2.6), (3, 2.6, 2, 2.6), (2, 2.6, 2, 2),
        (6, 4.5, 7, 5.2), (8.3, 1.0, 8.9, 1.6), (1.0, 5.0, 1.6, 5.8), (5, 5.8, 5, 7),
        (4.5, 0, 4.5, 1.0), (7.5, 3.0, 8.0, 3.0),
    ],
    dtype=float,
)


def distance_to_walls(points: np.ndarray) -> np.ndarray:
    a, b = SEGMENTS[:, :2], SEGMENTS[:, 2:]
    ab = b - a
    t = np.clip(((points[:, None, :] - a) * ab).sum(-1) / (ab**2).sum(-1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(points[:, None, :] - closest, axis=-1).min(axis=1)


def corridor(length: float = 40.0) -> np.ndarray:
    """A 3 m wide corridor with door frames every 2 m on alternating sides."""
    segs = [(0, 0, length, 0), (0, 3, length, 3), (0, 0, 0, 3), (length, 0, length, 3)]
    for i, x in enumerate(np.arange(2.0, length - 1.0, 2.0)):
        y0, y1 = (0.0, 0.3) if i % 2 else (3.0, 2.7)
        segs += [(x, y0, x, y1), (x, y1, x + 0.4, y1), (x + 0.4, y1, x + 0.4, y0)]
    return np.array(segs, dtype=float)


def scan_at(pose: Pose2, rng: np.random.Generator, noise: float = 0.01, segments: np.ndarray = SEGMENTS):
    r, _ = cast_rays((pose.x, pose.y), pose.theta, angle_min=SPEC.angle_min,
                     angle_increment=SPEC.angle_increment, n_rays=SPEC.n_beams, segments=segments)
    r = r + rng.normal(0.0, noise, r.size)
    return SPEC.scan(np.where(r < SPEC.range_max, r, np.inf))


def loop_path(n: int = 360) -> list[Pose2]:
    # an ellipse 0.4 m clear of every wall and box (a path through a box would scan it from inside)
    t = np.linspace(0.0, 2.0 * math.pi, n)
    x = 6.0 + 2.6 * np.cos(t)
    y = 2.8 + 1.2 * np.sin(t)
    th = np.arctan2(np.gradient(y), np.gradient(x))
    return [Pose2(a, b, c) for a, b, c in zip(x, y, th)]


def drifting_odometry(truth: list[Pose2], rng: np.random.Generator, *, scale: float = 1.05,
                      drift_deg_per_m: float = 2.0) -> list[Pose2]:
    odom = [truth[0]]
    for a, b in zip(truth[:-1], truth[1:]):
        d = a.between(b)
        dist = math.hypot(d.x, d.y)
        step = Pose2(d.x * scale, d.y * scale, d.theta + math.radians(drift_deg_per_m) * dist + rng.normal(0, 0.002))
        odom.append(odom[-1] @ step)
    return odom


def position_errors(truth: list[Pose2], est: list[Pose2]) -> np.ndarray:
    # the map frame is the odometry frame of the first scan, which starts at the true pose
    return np.array([t.distance_to(e) for t, e in zip(truth, est)])


def run(scans, odom, *, seed: int = 1, **options) -> RbpfSlam:
    slam = RbpfSlam(Pose2(), options=RbpfOptions(**options), rng=np.random.default_rng(seed))
    for scan, o in zip(scans, odom):
        slam.update(scan, o)
    return slam


@pytest.fixture(scope="module")
def world():
    rng = np.random.default_rng(7)
    truth = loop_path()
    scans = [scan_at(p, rng) for p in truth]
    odom = drifting_odometry(truth, rng)
    return truth, scans, odom


@pytest.fixture(scope="module")
def filtered(world):
    truth, scans, odom = world
    return run(scans, odom, particles=20)


# --------------------------------------------------------------------------- accuracy
def test_is_a_scan_slam(filtered):
    assert isinstance(filtered, ScanSlam)


def test_trajectory_error_is_well_below_the_odometry_error(world, filtered):
    truth, scans, odom = world
    est = filtered.trajectory()
    assert len(est) == len(scans)
    e_odom = position_errors(truth, odom)
    e_est = position_errors(truth, est)
    assert e_odom.max() > 0.6  # the odometry drifts: a filter that follows it fails below
    assert e_est.mean() < 0.25 * e_odom.mean()
    assert e_est.max() < 0.35 * e_odom.max()
    heading = np.array([abs(math.remainder(t.theta - e.theta, 2 * math.pi)) for t, e in zip(truth, est)])
    # (the scans between filter steps are matched on the best particle's map: a few of them, seeing
    # one wall of the 4 m scanner's room, turn up to 4 degrees; on the raw Intel log the matching
    # takes the mean rotational error from 1.39 to 0.55 degrees)
    assert np.degrees(heading.mean()) < 0.8 and np.degrees(heading.max()) < 5.0


def test_the_best_map_lies_on_the_walls(filtered):
    grid = filtered.grid()
    cells = np.argwhere(grid.occupied_mask())
    assert len(cells) > 300
    d = distance_to_walls(grid.cell_to_world(cells))
    assert np.mean(d < 0.15) > 0.9


def test_skipped_scans_follow_the_odometry_from_the_last_step(world):
    truth, scans, odom = world
    laser = LaserOdometry(base_T_laser=Pose2(), start=odom[0])
    laser_odom = [laser.update(scan, o).odom_T_base for scan, o in zip(scans, odom)]
    for motion, use_laser in ((odom, False), (laser_odom, True)):
        plain = run(scans, odom, particles=20, refine_skipped=False, laser_odometry=use_laser)
        est = plain.trajectory()
        steps = [s.scan_index for s in plain.steps]
        assert 10 < len(steps) < len(scans) / 3  # the motion thresholds skip most scans
        k, i = steps[5], steps[5] + 1
        assert i not in steps
        expected = est[k] @ motion[k].between(motion[i])
        assert est[i].is_close(expected, atol=1e-9)


def test_skipped_scans_matched_on_the_map_are_nearer_the_truth_than_the_odometry(world, filtered):
    # each skipped scan relative to its filter step: the odometry's increment against the matched one
    truth, scans, odom = world
    est = filtered.trajectory()
    steps = [s.scan_index for s in filtered.steps]
    step_of = np.searchsorted(steps, np.arange(len(scans)), side="right") - 1
    by_odom, by_match = [], []
    for i in range(len(scans)):
        k = steps[step_of[i]]
        if i == k:
            continue
        true_rel = truth[k].between(truth[i])
        by_odom.append(true_rel.between(odom[k].between(odom[i])))
        by_match.append(true_rel.between(est[k].between(est[i])))
    turn = lambda errs: np.mean([abs(e.theta) for e in errs])  # noqa: E731
    assert len(by_match) > len(scans) / 2
    assert turn(by_match) < 0.7 * turn(by_odom)


# --------------------------------------------------------------------------- motion input
def test_the_laser_odometry_moves_the_filter_where_the_wheels_report_nothing(world):
    # a robot whose wheel odometry is stuck at the start (slipping wheels, a lost encoder
    # topic): the filter's motion input is the scan-to-scan laser odometry, so it still takes
    # its steps and follows the loop; on the wheel odometry alone it never moves
    truth, scans, _ = world
    stuck = [truth[0]] * len(scans)
    laser = run(scans, stuck, particles=10)
    wheels = run(scans, stuck, particles=10, laser_odometry=False)
    assert len(wheels.steps) == 1 and position_errors(truth, wheels.trajectory()).max() > 4.0
    assert len(laser.steps) > 10
    assert laser.stats["motion_input"] == "laser odometry" and wheels.stats["motion_input"] == "wheel odometry"
    assert laser.stats["filter_steps"] == len(laser.steps) and laser.stats["laser_odometry_fallbacks"] < 5
    e = position_errors(truth, laser.trajectory())
    assert e.mean() < 0.1 and e.max() < 0.3


def test_a_biased_wheel_heading_does_not_bend_the_map(world):
    # wheel odometry turning 20 degrees per metre too far (0.17 rad per filter step, beyond what
    # the proposal's climb can pull back against its motion prior): on the scan-matched laser
    # odometry the trajectory and the map stay on the walls; on the wheels they bend
    truth, scans, _ = world
    bent = drifting_odometry(truth, np.random.default_rng(3), scale=1.0, drift_deg_per_m=20.0)
    assert position_errors(truth, bent).max() > 3.0
    slam = run(scans, bent, particles=10)
    assert position_errors(truth, slam.trajectory()).max() < 0.15
    grid = slam.grid()
    assert np.mean(distance_to_walls(grid.cell_to_world(np.argwhere(grid.occupied_mask()))) < 0.15) > 0.9
    wheels = run(scans, bent, particles=10, laser_odometry=False)
    assert position_errors(truth, wheels.trajectory()).max() > 0.3


def test_a_pose_far_off_the_mapped_walls_is_captured_by_the_wide_search():
    # the wheel odometry jumps 0.5 m sideways on the way back through mapped space (a slip the
    # scans do not see): five cells beyond the hill climb's reach, so without the wide capture
    # every particle keeps the jump and the rest of the loop is 0.4 m off; with it the scan is
    # matched back onto the particle's own map
    rng = np.random.default_rng(7)
    truth = loop_path()
    scans = [scan_at(p, rng) for p in truth]
    jump = Pose2(0.0, 0.5, 0.0)
    odom = [o if i < 200 else o @ jump for i, o in enumerate(truth)]
    captured = run(scans, odom, particles=10, laser_odometry=False)
    plain = run(scans, odom, particles=10, laser_odometry=False, capture_radius=0.0)
    after = slice(210, None)
    assert position_errors(truth, plain.trajectory())[after].mean() > 0.3
    assert plain.stats["captures_taken"] == 0
    assert position_errors(truth, captured.trajectory())[after].mean() < 0.1
    assert 0 < captured.stats["captures_taken"] <= captured.stats["captures_tried"]


def test_no_capture_where_the_scans_fit_the_map(world, filtered):
    # on a loop whose odometry drifts smoothly the climb keeps every scan on its map: the wide
    # search never replaces a pose
    assert filtered.stats["captures_taken"] == 0


# --------------------------------------------------------------------------- resampling
def test_resampling_happens_exactly_when_neff_drops(filtered):
    steps = filtered.steps[1:]
    n = filtered.options.particles
    assert all(s.resampled == (s.neff < 0.5 * n) for s in steps)
    assert any(s.resampled for s in steps) and not all(s.resampled for s in steps)
    assert np.mean([s.matched == n for s in steps]) > 0.8  # the scan matches mostly succeed


def test_no_resampling_below_a_zero_threshold(world):
    truth, scans, odom = world
    slam = run(scans[:180], odom[:180], particles=8, resample_threshold=0.0)
    assert not any(s.resampled for s in slam.steps)
    assert min(s.neff for s in slam.steps) < 4  # the weights did degenerate


def test_low_variance_resampling_keeps_the_proportions():
    rng = np.random.default_rng(3)
    w = np.array([0.5, 0.25, 0.125, 0.125, 0.0, 0.0, 0.0, 0.0])
    for _ in range(20):
        idx = low_variance_resample(w, rng=rng)
        assert np.bincount(idx, minlength=8).tolist() == [4, 2, 1, 1, 0, 0, 0, 0]
    with pytest.raises(ValueError):
        low_variance_resample(np.zeros(3), rng=rng)


# --------------------------------------------------------------------------- determinism
def test_same_seed_same_result_other_seed_other_result(world):
    truth, scans, odom = world
    a = run(scans[:150], odom[:150], particles=6, seed=5)
    b = run(scans[:150], odom[:150], particles=6, seed=5)
    c = run(scans[:150], odom[:150], particles=6, seed=6)
    pa = np.array([p.as_array() for p in a.trajectory()])
    pb = np.array([p.as_array() for p in b.trajectory()])
    pc = np.array([p.as_array() for p in c.trajectory()])
    assert np.array_equal(pa, pb)
    assert np.array_equal(a.grid().logodds, b.grid().logodds)
    assert not np.array_equal(pa, pc)


# --------------------------------------------------------------------------- memory
def test_particle_maps_share_their_tiles_along_a_corridor():
    rng = np.random.default_rng(2)
    segs = corridor()
    x = np.linspace(1.0, 38.0, 400)
    truth = [Pose2(a, 1.5 + 0.3 * math.sin(a / 3.0), 0.1 * math.cos(a / 3.0)) for a in x]
    scans = [scan_at(p, rng, segments=segs) for p in truth]
    odom = drifting_odometry(truth, rng)
    slam = RbpfSlam(Pose2(), options=RbpfOptions(particles=30, tile_size=16), rng=np.random.default_rng(1))
    memory = []
    for i, (scan, o) in enumerate(zip(scans, odom)):
        slam.update(scan, o)
        if i in (199, 399):
            memory.append(slam.memory())
    mid, end = memory
    assert sum(s.resampled for s in slam.steps) >= 3
    one_map = int((slam._maps.table[slam._best()] >= 0).sum())
    assert end.listed_tiles >= 25 * one_map  # what 30 private maps would hold
    # the map doubles in the second half; the shared tiles barely grow
    assert end.distinct_tiles - mid.distinct_tiles < 0.25 * (end.listed_tiles - mid.listed_tiles)
    assert end.distinct_tiles < 0.6 * end.listed_tiles
    assert end.in_use_bytes < 0.6 * end.dense_bytes
    assert position_errors(truth, slam.trajectory()).max() < 0.1 * position_errors(truth, odom).max()


def test_resampled_maps_share_all_but_the_tiles_written_since():
    maps = SharedTileMaps(count=100, resolution=0.05, tile_size=16)
    rng = np.random.default_rng(4)
    big = scan_at(Pose2(5.02, 3.51, 0.3), rng)
    maps.integrate(np.tile([5.02, 3.51, 0.3], (100, 1)), big.points(), np.ones(len(big.points()), dtype=bool))
    assert maps.memory().distinct_tiles == maps.memory().listed_tiles  # 100 private copies so far
    maps.resample(np.zeros(100, dtype=np.int64))
    base = maps.memory().distinct_tiles
    pool = maps.memory().pool_tiles
    assert base * 100 == maps.memory().listed_tiles
    # each particle writes one short beam: only the tiles it crosses are copied
    poses = np.column_stack((np.full(100, 5.02), np.full(100, 3.51), np.linspace(-3.0, 3.0, 100)))
    maps.integrate(poses, np.array([[0.3, 0.0]]), np.array([True]))
    assert base < maps.memory().distinct_tiles <= base + 2 * 100
    assert maps.memory().pool_tiles == pool  # the tiles freed by the resampling were reused


def test_copy_on_write_keeps_resampled_maps_apart():
    rng = np.random.default_rng(0)
    a, b = Pose2(3.013, 3.021, 0.1), Pose2(6.04, 4.032, 2.0)  # off cell borders: no rounding ties
    first, second = scan_at(a, rng), scan_at(b, rng)
    maps = SharedTileMaps(count=2, resolution=0.05, tile_size=16)

    def trace(scan, poses):
        pts, hit = scan.points(), np.ones(int(scan.valid_mask().sum()), dtype=bool)
        maps.integrate(np.array([p.as_array() for p in poses]), pts, hit)

    trace(first, [a, a])
    maps.resample(np.array([0, 0]))
    assert maps.memory().distinct_tiles * 2 == maps.memory().listed_tiles
    trace(second, [a, b])  # particle 0 sees the second scan from a (wrongly), particle 1 from b
    ref_a = OccupancyGrid(resolution=0.05, origin=(-20.0, -20.0), shape=(800, 800))
    ref_b = OccupancyGrid(resolution=0.05, origin=(-20.0, -20.0), shape=(800, 800))
    for ref, pose in ((ref_a, a), (ref_b, b)):
        ref.integrate_scan(SPEC.scan(np.where(first.valid_mask(), first.ranges, np.nan)), a)
        ref.integrate_scan(SPEC.scan(np.where(second.valid_mask(), second.ranges, np.nan)), pose)
    for particle, ref in ((0, ref_a), (1, ref_b)):
        grid = maps.grid(particle)
        cells = np.argwhere(np.ones(grid.shape, dtype=bool))
        mine = grid.logodds[cells[:, 0], cells[:, 1]]
        theirs = ref.logodds[tuple(ref.world_to_cell(grid.cell_to_world(cells)).T)]
        assert np.mean(np.isclose(mine, theirs, atol=1e-5)) > 0.999
    assert not np.allclose(maps.grid(0).logodds.sum(), maps.grid(1).logodds.sum())


# --------------------------------------------------------------------------- usable range
def long_range_scans(truth: list[Pose2], seed: int) -> list:
    """SICK scans (80 m scanner) of the room, every 9th beam replaced by a far return of
    35-75 m drawn from ``seed`` (a reading through a doorway: beyond the usable range)."""
    rng = np.random.default_rng(seed)
    spec = SICK_LMS200_1DEG
    out = []
    for pose in truth:
        r, _ = cast_rays((pose.x, pose.y), pose.theta, angle_min=spec.angle_min,
                         angle_increment=spec.angle_increment, n_rays=spec.n_beams, segments=SEGMENTS)
        r = r + np.random.default_rng(len(out)).normal(0.0, 0.01, r.size)  # the same near beams for any seed
        r[::9] = rng.uniform(35.0, 75.0, r[::9].size)
        out.append(spec.scan(r))
    return out


def test_beams_beyond_the_usable_range_neither_mark_the_map_nor_move_the_filter():
    truth = loop_path(240)[:150]
    odom = drifting_odometry(truth, np.random.default_rng(5))
    a, b = long_range_scans(truth, seed=1), long_range_scans(truth, seed=2)
    assert not np.array_equal(a[0].ranges, b[0].ranges)
    assert RbpfOptions().usable_range(a[0].range_max) == 30.0  # the default cap on an 80 m scanner
    assert RbpfOptions().usable_range(SPEC.range_max) == SPEC.range_max  # a 4 m URG is not capped
    capped = [run(scans, odom, particles=6, seed=3) for scans in (a, b)]
    # the far beams differ between a and b, yet the filter and its map are exactly the same
    ta, tb = (np.array([p.as_array() for p in s.trajectory()]) for s in capped)
    assert np.array_equal(ta, tb)
    assert np.array_equal(capped[0].grid().logodds, capped[1].grid().logodds)
    assert np.array_equal(capped[0].weights(), capped[1].weights())
    # and they only cleared free space: every occupied cell is on a wall of the 10 m x 7 m room,
    # and nothing is known farther than the clearing range (10 m) from the path
    grid = capped[0].grid()
    occupied = grid.cell_to_world(np.argwhere(grid.occupied_mask()))
    assert len(occupied) > 200 and distance_to_walls(occupied).max() < 0.3
    known = grid.cell_to_world(np.argwhere(grid.logodds != 0))
    path = np.array([[p.x, p.y] for p in truth])
    reach = np.sqrt(((known[:, None, :] - path[None, :, :]) ** 2).sum(-1)).min(axis=1)
    assert reach.max() < 10.5
    assert position_errors(truth, capped[0].trajectory()).max() < 0.5 * position_errors(truth, odom).max()
    # without the cap the same far beams are mapped as walls 35-75 m away and change the filter
    uncapped = [run(scans, odom, particles=6, seed=3, max_range=None) for scans in (a, b)]
    far = uncapped[0].grid()
    far_occupied = far.cell_to_world(np.argwhere(far.occupied_mask()))
    assert distance_to_walls(far_occupied).max() > 25.0
    assert not np.array_equal(uncapped[0].grid().logodds, uncapped[1].grid().logodds)
    # a cap shorter than the room (10 m, its diagonal is 12 m) still maps only its walls
    small = run(a, odom, particles=6, seed=3, max_range=10.0).grid()
    small_occupied = small.cell_to_world(np.argwhere(small.occupied_mask()))
    assert len(small_occupied) > 200 and distance_to_walls(small_occupied).max() < 0.3


# --------------------------------------------------------------------------- bad input
def test_invalid_ranges_are_ignored(world):
    truth, scans, odom = world
    rng = np.random.default_rng(11)
    bad_scans = []
    for i, scan in enumerate(scans):
        r = scan.ranges.copy()
        pick = rng.random(r.size)
        r[pick < 0.1] = np.nan
        r[(pick >= 0.1) & (pick < 0.2)] = 0.0
        r[(pick >= 0.2) & (pick < 0.25)] = np.inf
        if i in (40, 41):
            r[:] = np.nan  # scans with no valid beam at all
        bad_scans.append(scan.with_ranges(r))
    slam = run(bad_scans, odom, particles=15)
    est = slam.trajectory()
    assert len(est) == len(scans)
    assert slam.scans_without_beams == 2
    assert 40 not in {s.scan_index for s in slam.steps}
    e_est = position_errors(truth, est)
    assert e_est.max() < 0.35 * position_errors(truth, odom).max()
    grid = slam.grid()
    d = distance_to_walls(grid.cell_to_world(np.argwhere(grid.occupied_mask())))
    assert np.mean(d < 0.15) > 0.9


def test_options_are_validated():
    with pytest.raises(ValueError):
        RbpfOptions(particles=0)
    with pytest.raises(ValueError):
        RbpfOptions(tile_size=24)
    with pytest.raises(ValueError):
        RbpfOptions(max_range=0.0)
    with pytest.raises(ValueError):
        RbpfOptions(capture_step_xy=0.0)
    with pytest.raises(ValueError):
        RbpfOptions(capture_prior=0.0)
    with pytest.raises(TypeError):
        RbpfSlam(Pose2(), rng=1)  # type: ignore[arg-type]
