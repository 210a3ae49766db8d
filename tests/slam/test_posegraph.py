import math

import numpy as np
import pytest

pytest.importorskip("gtsam")

from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.g2o import read_g2o, write_g2o  # noqa: E402
from seeknav.slam.posegraph import PoseGraph, chi2, optimize  # noqa: E402

INFO = np.diag([400.0, 400.0, 2500.0])  # 5 cm, 1.1 deg


def loop_graph(rng, *, n=40, odom_noise=(0.02, 0.02, 0.01)):
    """A square loop walked twice; drifting odometry edges and true loop closures."""
    truth = [Pose2()]
    for k in range(1, n):
        truth.append(truth[-1] @ Pose2(0.5, 0.0, math.pi / 2 if k % 5 == 0 else 0.0))
    g = PoseGraph()
    g.add_node(0, truth[0])
    for k in range(1, n):
        meas = truth[k - 1].between(truth[k]) @ Pose2(*rng.normal(0, odom_noise))
        g.add_edge(k - 1, k, meas, INFO)
        g.add_node(k, g.nodes[k - 1] @ meas)
    for k in range(20, n):  # the second lap sees the first
        g.add_edge(k - 20, k, truth[k - 20].between(truth[k]), INFO)
    return g, truth


def position_error(poses, truth):
    return max(poses[k].distance_to(t) for k, t in enumerate(truth))


def test_a_known_loop_closes():
    g, truth = loop_graph(np.random.default_rng(0))
    before = position_error(g.nodes, truth)
    r = optimize(g)
    assert r.final_chi2 < r.initial_chi2 * 0.1
    assert position_error(r.poses, truth) < 0.1 < before


def test_a_false_loop_closure_is_rejected_by_the_robust_kernel():
    g, truth = loop_graph(np.random.default_rng(1))
    # a confident, wrong loop closure: node 7 "is" at node 33's place
    g.add_edge(7, 33, Pose2(0.0, 0.0, 0.0), INFO)
    plain = optimize(g)
    assert position_error(plain.poses, truth) > 0.5  # least squares bends the map
    for robust in ("dcs", "gnc"):
        r = optimize(g, robust=robust, kernel_width=1.0)
        assert position_error(r.poses, truth) < 0.15, robust  # the robust back ends do not


def test_gnc_finds_the_optimum_from_a_poor_guess():
    g, truth = loop_graph(np.random.default_rng(3), odom_noise=(0.05, 0.05, 0.02))  # as INFO says
    g.add_edge(5, 30, Pose2(1.0, 1.0, 1.0), INFO)  # an outlier
    plain_inliers = PoseGraph(nodes=dict(g.nodes), edges=g.edges[:-1])
    best = optimize(plain_inliers).final_chi2
    r = optimize(g, robust="gnc")
    assert chi2(plain_inliers, optimize(g).poses) > 2 * best  # least squares pays for the outlier
    # the outlier is switched off: the inliers reach their own optimum
    assert chi2(plain_inliers, r.poses) == pytest.approx(best, rel=0.05)


def test_chi2_of_exact_graph_is_zero_and_grows_with_error():
    g = PoseGraph()
    g.add_node(0, Pose2())
    g.add_node(1, Pose2(1, 0, 0))
    g.add_edge(0, 1, Pose2(1, 0, 0), INFO)
    assert chi2(g) == pytest.approx(0.0)
    g.nodes[1] = Pose2(1.1, 0, 0)
    assert chi2(g) == pytest.approx(400 * 0.01)


def test_g2o_round_trip_and_chain_initialization(tmp_path):
    g, _ = loop_graph(np.random.default_rng(2))
    path = write_g2o(g, tmp_path / "g.g2o")
    back = read_g2o(path)
    assert len(back.nodes) == len(g.nodes) and len(back.edges) == len(g.edges)
    assert all(back.nodes[k].is_close(g.nodes[k], atol=1e-6) for k in g.nodes)
    np.testing.assert_allclose(back.edges[3].information, INFO)
    # without vertices the guesses are composed from the consecutive edges
    edges_only = tmp_path / "edges.g2o"
    edges_only.write_text("\n".join(l for l in path.read_text().splitlines() if l.startswith("EDGE")) + "\n")
    chain = read_g2o(edges_only)
    assert all(chain.nodes[k].is_close(g.nodes[k], atol=1e-5) for k in g.nodes)


def test_g2o_errors_name_file_and_line(tmp_path):
    from seeknav.errors import BadInput

    p = tmp_path / "bad.g2o"
    p.write_text("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0\n")
    with pytest.raises(BadInput, match=r"bad.g2o:2: EDGE_SE2: EDGE_SE2 needs 11 values"):
        read_g2o(p)
    p.write_text("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n")
    with pytest.raises(BadInput, match="unsupported tag"):
        read_g2o(p)
    p.write_text("EDGE_SE2 0 1 1 0 0 -1 0 0 1 0 1\n")
    with pytest.raises(BadInput, match="positive definite"):
        read_g2o(p)


def test_real_pose_graphs_optimize(data_dir):
    for name in ("intel", "CSAIL"):
        g = read_g2o(data_dir / "laser" / "posegraph_g2o" / f"{name}.g2o")
        r = optimize(g)
        assert r.final_chi2 < 0.1 * r.initial_chi2
        assert r.final_chi2 < 100  # both optima are near 40-45 with this chi-square
        assert optimize(g, robust="gnc").final_chi2 == pytest.approx(r.final_chi2, rel=1e-3)


def test_gnc_reports_the_false_closure_and_skipping_it_gives_the_inlier_solution():
    g, truth = loop_graph(np.random.default_rng(1))
    g.add_edge(7, 33, Pose2(0.0, 0.0, 0.0), INFO)
    false_edge = len(g.edges) - 1
    r = optimize(g, robust="gnc")
    assert r.outliers == (false_edge,)
    # least squares without that edge is the robust solution, and it still counts in chi2
    skipped = optimize(g, skip_edges={false_edge})
    assert position_error(skipped.poses, truth) < 0.15
    assert max(p.distance_to(r.poses[k]) for k, p in skipped.poses.items()) < 0.01
    assert skipped.final_chi2 > 1e3  # the false edge's residual, left out of the solution only


def test_edge_chi2_sums_to_chi2():
    g, _ = loop_graph(np.random.default_rng(2))
    from seeknav.slam.posegraph import edge_chi2

    per_edge = edge_chi2(g)
    assert per_edge.shape == (len(g.edges),) and np.all(per_edge >= 0)
    assert per_edge.sum() == pytest.approx(chi2(g))
