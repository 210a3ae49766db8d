"""GraphSlam on synthetic scans: a drifting loop closes, false closures do not bend the map."""

import math

import numpy as np
import pytest

pytest.importorskip("gtsam")

from seeknav.geometry import Pose2  # noqa: E402
from seeknav.sensors.laser import LaserScan  # noqa: E402
from seeknav.sim.raycast import cast_rays  # noqa: E402
from seeknav.slam.graph_slam import _CHI2_3DOF_99, GraphSlam, GraphSlamOptions  # noqa: E402
from seeknav.slam.scan_slam import ScanSlam  # noqa: E402

N_BEAMS = 241  # a 240-degree, 4 m scanner (like the URG-04LX), so the front end drifts
ANGLE_MIN = -math.radians(120.0)
INC = math.radians(1.0)
RANGE_MAX = 4.0


def room_segments() -> np.ndarray:
    """A 14 m x 10 m room around a 6 m x 2 m central block, with asymmetric clutter."""
    def box(x0, y0, x1, y1):
        return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]

    segs = box(0, 0, 14, 10) + box(4, 4, 10, 6)
    segs += box(1.0, 8.2, 1.6, 8.8) + box(12.0, 1.0, 12.8, 1.4) + box(6.5, 8.6, 7.3, 9.2)
    segs += [(2.0, 0.0, 2.0, 1.2), (0.0, 5.0, 0.9, 5.6), (11.0, 10.0, 11.6, 9.1), (14.0, 7.0, 13.2, 7.4),
             (8.0, 0.0, 8.6, 0.8), (4.0, 6.0, 3.3, 6.9)]
    return np.array(segs, dtype=float)


def scan_at(pose: Pose2, segs: np.ndarray, rng: np.random.Generator) -> LaserScan:
    r, _ = cast_rays((pose.x, pose.y), pose.theta, angle_min=ANGLE_MIN, angle_increment=INC,
                     n_rays=N_BEAMS, segments=segs)
    r = np.where(r < RANGE_MAX, r + rng.normal(0.0, 0.02, r.shape), np.inf)
    return LaserScan(ranges=r, angle_min=ANGLE_MIN, angle_increment=INC, range_min=0.05, range_max=RANGE_MAX)


def loop_path(step: float = 0.25) -> list[Pose2]:
    """A counter-clockwise rectangle around the block (2 m from its walls), then the first
    4 m again (the revisit that closes the loop)."""
    corners = [(2.0, 2.0), (12.0, 2.0), (12.0, 8.0), (2.0, 8.0), (2.0, 2.0), (6.0, 2.0)]
    poses = []
    for (x0, y0), (x1, y1) in zip(corners[:-1], corners[1:]):
        heading = math.atan2(y1 - y0, x1 - x0)
        n = int(round(math.hypot(x1 - x0, y1 - y0) / step))
        for k in range(n):
            t = k / n
            poses.append(Pose2(x0 + t * (x1 - x0), y0 + t * (y1 - y0), heading))
    poses.append(Pose2(6.0, 2.0, 0.0))
    return poses


def drifting_odometry(truth: list[Pose2], rng: np.random.Generator) -> list[Pose2]:
    """6 % scale error, 2 deg/m heading drift, plus noise."""
    odo = [truth[0]]
    for a, b in zip(truth[:-1], truth[1:]):
        inc = a.between(b)
        d = math.hypot(inc.x, inc.y)
        th = inc.theta * 1.02 + math.radians(2.0) * d + rng.normal(0.0, math.radians(0.3))
        odo.append(odo[-1] @ Pose2(1.06 * inc.x, 1.06 * inc.y, th))
    return odo


def run(options=None, *, seed=0):
    rng = np.random.default_rng(seed)
    segs = room_segments()
    truth = loop_path()
    odo = drifting_odometry(truth, rng)
    slam = GraphSlam(Pose2(), options=options or GraphSlamOptions(), rng=np.random.default_rng(seed))
    for pose, o in zip(truth, odo):
        slam.update(scan_at(pose, segs, rng), o)
    return slam, truth, odo


def ate(poses, truth):
    return float(np.sqrt(np.mean([p.distance_to(t) ** 2 for p, t in zip(poses, truth)])))


@pytest.fixture(scope="module")
def loop_run():
    return run()


def test_graph_slam_is_a_scan_slam():
    assert isinstance(GraphSlam(Pose2()), ScanSlam)


def test_a_drifting_loop_closes_and_the_error_drops(loop_run):
    slam, truth, odo = loop_run
    est = slam.trajectory()
    assert len(est) == len(truth)  # one pose per scan
    # the odometry drifts by metres; SLAM ends where it started
    assert odo[-1].distance_to(truth[-1]) > 1.5
    assert est[-1].distance_to(truth[-1]) < 0.1
    assert abs(est[-1].between(truth[-1]).theta) < math.radians(1.5)
    assert ate(est, truth) < 0.1 < 0.1 * ate(odo, truth)
    s = slam.stats
    assert s["loop_accepted"] >= 1 and s["optimizations"] >= 1
    assert s["odometry_fallbacks"] == 0


def test_every_accepted_loop_closure_is_true(loop_run):
    slam, truth, _ = loop_run
    scan_of = slam.keyframe_scan_indices()
    accepted = [c for c in slam.loop_closures if c.accepted]
    assert accepted
    for c in accepted:
        true_rel = truth[scan_of[c.i]].between(truth[scan_of[c.j]])
        err = true_rel.between(c.i_T_j)
        assert math.hypot(err.x, err.y) < 0.1 and abs(err.theta) < math.radians(1.5)


def test_without_loop_closure_the_loop_stays_open(loop_run):
    slam, truth, _ = run(GraphSlamOptions(loop_closure=False))
    assert slam.stats["loop_attempts"] == 0
    closed, *_ = loop_run
    # the front end alone drifts more than the closed loop
    assert ate(slam.trajectory(), truth) > ate(closed.trajectory(), truth)


@pytest.mark.parametrize("robust", ["gnc", "dcs"])
def test_a_false_loop_closure_is_rejected_by_the_robust_back_end(loop_run, robust):
    slam, truth, _ = run(GraphSlamOptions(robust=robust), seed=0) if robust != "gnc" else loop_run
    before = ate(slam.trajectory(), truth)
    n = slam.keyframe_count
    # a confident, wrong constraint: a keyframe a quarter of the loop away "is" at keyframe 3
    slam.add_loop_closure(3, n // 4 + 3, Pose2(0.0, 0.0, 0.0), np.diag([1e4, 1e4, 1e4]))
    assert ate(slam.trajectory(), truth) < before + 0.05


def test_least_squares_would_bend_the_map_with_that_closure():
    slam, truth, _ = run(GraphSlamOptions(robust="none", loop_closure=False))
    n = slam.keyframe_count
    slam.add_loop_closure(3, n // 4 + 3, Pose2(0.0, 0.0, 0.0), np.diag([1e4, 1e4, 1e4]))
    assert ate(slam.trajectory(), truth) > 0.5


def test_scans_without_valid_beams_and_odometry_are_carried_over():
    rng = np.random.default_rng(4)
    segs = room_segments()
    truth = loop_path()[:30]
    odo = drifting_odometry(truth, rng)
    slam = GraphSlam(Pose2(), options=GraphSlamOptions(loop_closure=False))
    for k, (pose, o) in enumerate(zip(truth, odo)):
        scan = scan_at(pose, segs, rng)
        if k in (10, 11):
            scan = scan.with_ranges(np.where(np.arange(N_BEAMS) % 2 == 0, np.nan, 0.0))
        slam.update(scan, None if k == 20 else o)
    est = slam.trajectory()
    assert len(est) == len(truth)
    s = slam.stats
    assert s["scans_without_points"] == 2 and s["scans_without_odometry"] == 1
    assert s["odometry_fallbacks"] == 2
    assert max(p.distance_to(t) for p, t in zip(est, truth)) < 0.25


def _wall_and_corridor(slam):
    grid = slam.grid()
    occ = grid.occupied_mask()
    # along the wall y = 0: is some cell within 15 cm occupied; the path's corridor y = 3
    xs = np.arange(3.0, 11.0, 0.5)
    near_wall = [occ[grid.world_to_cell(np.array([[x, y] for y in np.arange(-0.15, 0.16, 0.05)]))[:, 0],
                     grid.world_to_cell(np.array([[x, 0.0]]))[0, 1]].any() for x in xs]
    inside = grid.world_to_cell(np.array([[x, 3.0] for x in xs]))
    return float(np.mean(near_wall)), grid.free_mask()[inside[:, 0], inside[:, 1]], occ[inside[:, 0], inside[:, 1]]


def test_the_grid_shows_the_room_walls(loop_run):
    # the wall seen at grazing angles is sharp only where the keyframes agree to a few tenths of
    # a degree, which varies from one noise draw to the next: judged over four of them (a beam
    # that grazes the wall a cell above it clears the wall's cell, so the share of the wall's
    # length with an occupied cell swings with sub-degree changes of single keyframes)
    fractions = []
    for seed in range(4):
        slam = loop_run[0] if seed == 0 else run(seed=seed)[0]
        near_wall, free, occupied = _wall_and_corridor(slam)
        fractions.append(near_wall)
        assert near_wall > 0.3  # the clutter at x = 8 .. 8.6 shadows part of the wall
        # the corridor is free and nothing in it is a wall (a cell may stay unknown where the
        # 240-degree scanner's blind sector behind the keyframes leaves a gap)
        assert free.mean() >= 0.9 and not occupied.any()
    assert np.mean(fractions) > 0.65


def test_options_are_validated():
    with pytest.raises(ValueError):
        GraphSlamOptions(point_spacing=0.0)
    with pytest.raises(ValueError):
        GraphSlamOptions(min_fit=1.5)


def test_the_splatted_search_field_is_the_likelihood_field_of_its_cells():
    from seeknav.slam.graph_slam import _splat_likelihood
    from seeknav.slam.grid import OccupancyGrid

    rng = np.random.default_rng(5)
    shape, res, sigma = (60, 80), 0.05, 0.065
    cells = np.unique(rng.integers(0, [shape[0], shape[1]], size=(40, 2)), axis=0)
    occ = np.full(shape, -1, dtype=np.int8)
    occ[cells[:, 0], cells[:, 1]] = 100
    exact = OccupancyGrid.from_occupancy(occ, resolution=res, origin=(0.0, 0.0)).likelihood_field(
        sigma=sigma, max_distance=0.5)
    radius = int(math.ceil(4 * sigma / res))
    fast = _splat_likelihood(cells[:, 0].copy(), cells[:, 1].copy(), shape[0], shape[1], res, sigma, radius)
    assert fast.dtype == np.float32 and fast.shape == shape
    # equal within the 4-sigma cut-off (beyond it the likelihood is below exp(-8))
    assert np.max(np.abs(fast - exact)) < math.exp(-0.5 * (radius * res / sigma) ** 2) + 1e-6
    assert np.all(fast[cells[:, 0], cells[:, 1]] == 1.0)


def test_far_sparse_walls_get_normals_and_their_surfaces_are_filled():
    from seeknav.slam.graph_slam import _fill_surfaces

    # a wall 20 m ahead seen with 1-degree beams: its points are 0.35 m apart
    a = np.radians(np.arange(-10.0, 10.5, 1.0))
    scan = LaserScan(ranges=20.0 / np.cos(a), angle_min=float(a[0]), angle_increment=math.radians(1.0),
                     range_min=0.1, range_max=80.0)
    pts, normals, ok = GraphSlam(Pose2())._scan_points(scan)
    assert ok.mean() > 0.8
    assert np.all(np.abs(normals[ok, 0]) > 0.99)  # the wall x = 20 has normal +-x
    # a neighbourhood of fixed radius finds no normal there
    _, _, ok_fixed = GraphSlam(Pose2(), options=GraphSlamOptions(normal_beams=1e-3))._scan_points(scan)
    assert not ok_fixed.any()
    filled = _fill_surfaces(pts[ok], normals[ok], 0.025, 0.5, math.cos(math.radians(20.0)))
    assert len(filled) > 10 * ok.sum()
    assert np.allclose(filled[:, 0], 20.0, atol=1e-6)  # on the wall, between its points
    gaps = np.diff(np.sort(np.concatenate((filled[:, 1], pts[ok, 1]))))
    assert gaps.max() <= 0.025 + 1e-9
    # a corner (normals at right angles) is not bridged
    corner = np.array([[1.0, 0.0], [1.0, 0.3]])
    assert len(_fill_surfaces(corner, np.array([[1.0, 0.0], [0.0, 1.0]]), 0.025, 0.5, 0.94)) == 0


def test_visibility_counts_only_points_the_keyframe_could_see():
    # one keyframe at the origin facing +x in front of the wall x = 3 (the test scanner: 240 deg, 4 m)
    slam = GraphSlam(Pose2(), options=GraphSlamOptions(loop_closure=False))
    segs = np.array([[3.0, -5.0, 3.0, 5.0]])
    slam.update(scan_at(Pose2(), segs, np.random.default_rng(0)), Pose2())
    pts = np.array([[2.0, 0.0],    # in front of the wall: seen
                    [3.0, 0.5],    # on it: seen
                    [5.0, 0.0],    # 2 m behind it: hidden
                    [-2.0, 0.05],  # behind the scanner, outside its 240 degrees: not seen
                    [1.0, 0.5],    # seen
                    [1.0, 1.0]])   # on a beam with no return (the wall is 4.2 m away there): unknown
    assert slam._visible([0], Pose2(), pts).tolist() == [True, True, False, False, True, False]


def _harmless(err, information) -> bool:
    """Whether a closure off the truth by ``err`` cannot bend the map: within 10 cm and 1.5 deg
    along the directions its edge determines (standard deviation under 10 cm), and within the
    99 % bound of its own covariance (a closure in the block's corridor, 0.2 to 0.3 m off along
    it, is an edge that is weak along the corridor)."""
    e = np.array([err.x, err.y, err.theta])
    cov = np.linalg.inv(information)
    vals, vecs = np.linalg.eigh(cov[:2, :2])
    along = vecs.T @ e[:2]
    determined = np.sqrt(vals) < 0.1
    return (bool(np.all(np.abs(along[determined]) < 0.1)) and abs(err.theta) < math.radians(1.5)
            and float(e @ information @ e) < _CHI2_3DOF_99)


def test_small_queries_close_the_loop_without_false_closures():
    # a one-keyframe query holds only 40 to 80 points at the query spacing (as a 4 m scanner's
    # three-keyframe query does on the Mines log): the true closures are partial overlaps that an
    # absolute count of 40 inliers rejects, and the window the search then covers keeps growing
    # until the block's corridor aliases (with 40: 0.7 m false closures on seed 3)
    fates = []
    for seed in range(4):
        slam, truth, _ = run(GraphSlamOptions(loop_query_keyframes=1), seed=seed)
        scan_of = slam.keyframe_scan_indices()
        fates += [fate for _, _, fate in slam.closure_log]
        edges = {(i, j) for i, j, fate in slam.closure_log if fate in ("added", "corroborated")}
        assert edges, seed
        for c in slam.loop_closures:
            if (c.i, c.j) in edges:
                err = truth[scan_of[c.i]].between(truth[scan_of[c.j]]).between(c.i_T_j)
                assert _harmless(err, c.information), (seed, c.i, c.j)
        assert ate(slam.trajectory(), truth) < 0.1, seed
    # weak closures that would move the map became edges only after a second match agreed
    assert "corroborated" in fates


def _straight(a, b, heading, step=0.1) -> list[Pose2]:
    n = max(1, int(round(math.hypot(b[0] - a[0], b[1] - a[1]) / step)))
    return [Pose2(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n, heading) for k in range(n)]


def _two_visits(segs_first, segs_second, first, second, **options):
    """A GraphSlam (no loop search of its own, true odometry) that drove ``first`` among
    ``segs_first`` and then ``second`` among ``segs_second``; its last keyframe's query."""
    rng = np.random.default_rng(0)
    slam = GraphSlam(Pose2(), options=GraphSlamOptions(loop_closure=False, **options))
    for p in first:
        slam.update(scan_at(p, segs_first, rng), p)
    for p in second:
        slam.update(scan_at(p, segs_second, rng), p)
    j = slam.keyframe_count - 1
    truth = first + second
    return slam, j, slam._loop_query(j), [truth[k] for k in slam.keyframe_scan_indices()]


def test_a_partial_revisit_is_closed_by_what_the_candidate_could_see():
    # the room is revisited from the side (a one-keyframe query of the 4 m scanner) after two
    # boxes were put where the first visit saw free floor: about a third of the query lies where
    # the first visit's scans reached, and a fifth of that is on the boxes. With 30 as the least
    # number of points the candidate could see (standing for the Mines log's 20 at its 80-point
    # queries), the inliers are fewer than that, yet most of what could be seen fits: the
    # closure is found from guesses 0.2 to 0.4 m and 3 to 5 degrees off, in a 1.08 m window
    segs = room_segments()
    boxes = np.array([[1.8, 3.2, 2.3, 3.2], [2.6, 2.8, 2.6, 3.3]])
    first = _straight((2.0, 2.0), (8.0, 2.0), 0.0)
    second = [Pose2(2.0, 4.5 + 0.1 * k, math.radians(-80.0)) for k in range(8)]  # backing up
    opts = GraphSlamOptions(loop_query_keyframes=1, loop_min_inliers=30)
    slam, j, query, truth = _two_visits(segs, np.vstack((segs, boxes)), first, second,
                                        loop_query_keyframes=1, loop_min_inliers=30)
    i = 3
    true_i_T_j = truth[i].between(truth[j])
    for off in [(0.2, -0.15, 3.0), (-0.3, 0.3, -5.0)]:
        claim = truth[j] @ Pose2(off[0], off[1], math.radians(off[2]))
        c = slam._verify(i, j, query, claim, 1.08, math.radians(10.8))
        assert c.accepted, (off, c.reason)
        err = true_i_T_j.between(c.i_T_j)
        assert math.hypot(err.x, err.y) < 0.05 and abs(err.theta) < math.radians(1.0), off
        ids = range(max(0, i - opts.loop_candidate_halfwidth), i + opts.loop_candidate_halfwidth + 1)
        visible = int(slam._visible(ids, slam._graph.nodes[i], c.i_T_j.transform_points(query)).sum())
        assert visible < 0.6 * len(query)  # a partial overlap
        assert opts.loop_min_inliers <= visible and round(c.fit * visible) < opts.loop_min_inliers


def test_a_match_that_only_one_place_fits_keeps_its_edge_tight():
    # the same search in the room (no repeated structure): no translation of the revisit's
    # query fits nearly as well as the match, and the edge keeps the floor of a true closure
    segs = room_segments()
    slam, j, query, truth = _two_visits(segs, segs, _straight((2.0, 2.0), (8.0, 2.0), 0.0),
                                        [Pose2(1.0, 3.0 + 0.1 * k, math.radians(-45.0)) for k in range(8)],
                                        loop_query_keyframes=1)
    c = slam._verify(3, j, query, truth[j] @ Pose2(0.2, -0.15, math.radians(3.0)), 1.08, math.radians(10.8))
    assert c.accepted
    sd = np.sqrt(np.linalg.eigvalsh(np.linalg.inv(c.information)[:2, :2]))
    assert sd.max() < 0.06


def test_an_aliased_closure_is_rejected():
    # the room is symmetric about its centre (7, 5) but for its clutter: the robot, truly at the
    # counterpart of the first stretch's place (north-east of the block, among boxes the first
    # stretch never came near), is claimed to be back at that stretch (its drift would put it
    # there). The walls and the block fit; the boxes' points lie where the candidate's scans saw
    # free floor: no candidate of the stretch accepts the match, from any of the guesses
    boxes = np.array([[11.4, 6.6, 12.2, 6.6], [12.6, 6.2, 13.0, 6.9], [11.2, 5.0, 11.2, 5.6]])
    segs = np.vstack((room_segments(), boxes))
    second = [Pose2(12.0, 5.5 - 0.1 * k, math.radians(100.0)) for k in range(8)]
    slam, j, query, truth = _two_visits(segs, segs, _straight((2.0, 2.0), (8.0, 2.0), 0.0), second,
                                        loop_query_keyframes=1)
    t = truth[j]
    alias = Pose2(14.0 - t.x, 10.0 - t.y, t.theta + math.pi)  # the counterpart of j's place
    for i in (2, 3, 5):
        for off in [(0.0, 0.0, 0.0), (0.2, -0.15, 3.0), (-0.3, 0.3, -5.0)]:
            c = slam._verify(i, j, query, alias @ Pose2(off[0], off[1], math.radians(off[2])), 1.08,
                             math.radians(10.8))
            assert not c.accepted, (i, off, c.reason)
