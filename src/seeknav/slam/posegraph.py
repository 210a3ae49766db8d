"""Pose graphs of the plane and their optimization with GTSAM.

A :class:`PoseGraph` holds nodes (``map_T_node`` poses, the initial guess) and edges, each a
measured ``i_T_j`` with its 3x3 information matrix over ``(x, y, theta)``, the convention of
g2o's ``EDGE_SE2``. :func:`optimize` builds GTSAM ``BetweenFactorPose2`` factors, optionally
with a robust kernel (Huber, Cauchy, dynamic covariance scaling, Geman-McClure) so that a
false loop closure cannot bend the map, anchors the first node, and runs Levenberg-Marquardt
(Dellaert & Kaess, "Factor graphs for robot perception", 2017). A plain kernel needs a
good initial guess (from a poor one it may down-weight true loop closures too); ``gnc``
instead runs graduated non-convexity (Yang et al., "Graduated non-convexity for robust
spatial perception", RA-L 2020) with the odometry edges as known inliers, which finds the
outliers from any initial guess at a few times the cost.

GTSAM is an optional dependency (``pip install seeknav[slam]``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import SeeknavError
from seeknav.geometry import Pose2, wrap_angle

__all__ = ["PoseGraph", "Edge", "OptimizationResult", "optimize", "to_gtsam", "chi2", "edge_chi2", "edge_errors", "RobustKernel"]

RobustKernel = Literal["none", "huber", "cauchy", "dcs", "geman-mcclure", "gnc"]


@dataclass(frozen=True, slots=True)
class Edge:
    """A relative pose measurement ``i_T_j`` with its information matrix (3x3, x y theta)."""

    i: int
    j: int
    measurement: Pose2
    information: NDArray[np.float64]

    def __post_init__(self) -> None:
        info = np.asarray(self.information, dtype=float)
        if info.shape != (3, 3) or not np.all(np.isfinite(info)):
            raise ValueError(f"edge {self.i}->{self.j}: information must be a finite 3x3 matrix")
        object.__setattr__(self, "information", info)


@dataclass(slots=True)
class PoseGraph:
    """Nodes (initial ``map_T_node`` guesses, by id) and relative-pose edges."""

    nodes: dict[int, Pose2] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)

    def add_node(self, node_id: int, pose: Pose2) -> None:
        self.nodes[int(node_id)] = pose

    def add_edge(self, i: int, j: int, measurement: Pose2, information: NDArray[np.float64]) -> None:
        self.edges.append(Edge(int(i), int(j), measurement, information))

    def odometry_edges(self) -> list[Edge]:
        """The edges between consecutive ids (the chain an initial guess is composed from)."""
        return [e for e in self.edges if e.j == e.i + 1]

    def loop_edges(self) -> list[Edge]:
        return [e for e in self.edges if e.j != e.i + 1]

    def initialize_from_chain(self) -> None:
        """Give nodes without a guess one composed from the consecutive edges (from node 0)."""
        ids = sorted({e.i for e in self.edges} | {e.j for e in self.edges} | set(self.nodes))
        if not ids:
            return
        chain = {e.i: e for e in self.odometry_edges()}
        first = ids[0]
        self.nodes.setdefault(first, Pose2())
        for k in ids[1:]:
            if k not in self.nodes:
                prev = chain.get(k - 1)
                if prev is None or (k - 1) not in self.nodes:
                    raise SeeknavError(f"node {k} has no guess and no edge from node {k - 1}")
                self.nodes[k] = self.nodes[k - 1] @ prev.measurement


def edge_errors(graph: PoseGraph, poses: dict[int, Pose2]) -> NDArray[np.float64]:
    """``(E, 3)`` residuals ``log(measurement^-1 * (x_i^-1 x_j))`` of every edge (x, y, theta)."""
    if not graph.edges:
        return np.zeros((0, 3))
    ids = sorted(poses)
    index = {k: n for n, k in enumerate(ids)}
    x = np.array([(p.x, p.y, p.theta) for p in (poses[k] for k in ids)])
    i = np.array([index[e.i] for e in graph.edges])
    j = np.array([index[e.j] for e in graph.edges])
    m = np.array([(e.measurement.x, e.measurement.y, e.measurement.theta) for e in graph.edges])
    # x_i^-1 x_j, then measurement^-1 of it, vectorized over the edges
    c, s = np.cos(x[i, 2]), np.sin(x[i, 2])
    dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
    rx, ry, rt = c * dx + s * dy, -s * dx + c * dy, x[j, 2] - x[i, 2]
    cm, sm = np.cos(m[:, 2]), np.sin(m[:, 2])
    ex, ey = rx - m[:, 0], ry - m[:, 1]
    return np.column_stack((cm * ex + sm * ey, -sm * ex + cm * ey, wrap_angle(rt - m[:, 2])))


def edge_chi2(graph: PoseGraph, poses: dict[int, Pose2] | None = None) -> NDArray[np.float64]:
    """``(E,)``: each edge's ``e^T Omega e`` (its squared Mahalanobis residual) at ``poses``
    (the graph's nodes by default)."""
    poses = graph.nodes if poses is None else poses
    e = edge_errors(graph, poses)
    info = np.stack([edge.information for edge in graph.edges]) if graph.edges else np.zeros((0, 3, 3))
    return np.einsum("ki,kij,kj->k", e, info, e)


def chi2(graph: PoseGraph, poses: dict[int, Pose2] | None = None) -> float:
    """The sum over edges of ``e^T Omega e``: the objective a pose-graph optimizer minimizes
    (without robust kernels), comparable across optimizers."""
    return float(edge_chi2(graph, poses).sum())


@dataclass(frozen=True, slots=True)
class OptimizationResult:
    """The optimized poses and how the optimization went (``iterations`` is 0 for ``gnc``,
    which does not report them)."""

    poses: dict[int, Pose2]
    initial_chi2: float
    final_chi2: float
    iterations: int
    seconds: float
    robust: str
    outliers: tuple[int, ...] = ()
    """Indices (into ``graph.edges``) of the edges ``gnc`` weighted below one half (left out
    of the solution); empty for the other kernels."""


def _kernel(name: str, width: float):  # -> gtsam mEstimator
    import gtsam

    m = gtsam.noiseModel.mEstimator
    if name == "huber":
        return m.Huber.Create(width)
    if name == "cauchy":
        return m.Cauchy.Create(width)
    if name == "dcs":
        return m.DCS.Create(width)
    if name == "geman-mcclure":
        return m.GemanMcClure.Create(width)
    raise ValueError(f"unknown robust kernel {name!r} (none, huber, cauchy, dcs, geman-mcclure)")


def to_gtsam(
    graph: PoseGraph,
    *,
    robust: RobustKernel = "none",
    kernel_width: float = 1.0,
    robust_odometry: bool = False,
    skip_edges: frozenset[int] | set[int] = frozenset(),
) -> tuple["gtsam.NonlinearFactorGraph", "gtsam.Values", list[int]]:
    """The graph as GTSAM factors (a tight prior on the first node, one ``BetweenFactorPose2``
    per edge, robust where asked; the edges whose indices are in ``skip_edges`` left out),
    initial values, and the indices of the factors known to be inliers (the prior and, unless
    ``robust_odometry``, the odometry edges). Factor ``1 + n`` is the ``n``-th edge kept."""
    import gtsam

    missing = {e.i for e in graph.edges} | {e.j for e in graph.edges}
    missing -= set(graph.nodes)
    if missing:
        raise SeeknavError(f"{len(missing)} nodes have no initial guess (e.g. {min(missing)})")
    factors = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for k, p in graph.nodes.items():
        values.insert(k, gtsam.Pose2(p.x, p.y, p.theta))
    first = min(graph.nodes)
    p0 = graph.nodes[first]
    factors.add(gtsam.PriorFactorPose2(first, gtsam.Pose2(p0.x, p0.y, p0.theta),
                                       gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-6, 1e-6, 1e-8]))))
    known_inliers = [0]  # the prior
    for n, e in enumerate(graph.edges):
        if n in skip_edges:
            continue
        # g2o orders the information as (x, y, theta), as gtsam.Pose2's tangent space does
        noise = gtsam.noiseModel.Gaussian.Information(e.information)
        if e.j == e.i + 1 and not robust_odometry:
            known_inliers.append(factors.size())
        if robust not in ("none", "gnc") and (robust_odometry or e.j != e.i + 1):
            noise = gtsam.noiseModel.Robust.Create(_kernel(robust, kernel_width), noise)
        m = e.measurement
        factors.add(gtsam.BetweenFactorPose2(e.i, e.j, gtsam.Pose2(m.x, m.y, m.theta), noise))
    return factors, values, known_inliers


def optimize(
    graph: PoseGraph,
    *,
    robust: RobustKernel = "none",
    kernel_width: float = 1.0,
    max_iterations: int = 100,
    relative_tolerance: float = 1e-6,
    robust_odometry: bool = False,
    gnc_step: float = 1.4,
    skip_edges: frozenset[int] | set[int] = frozenset(),
) -> OptimizationResult:
    """Optimize a pose graph with GTSAM's Levenberg-Marquardt.

    Parameters
    ----------
    graph
        Nodes with initial guesses for every id that an edge names (see
        :meth:`PoseGraph.initialize_from_chain`).
    robust
        Robust kernel on the loop-closure edges (``none`` keeps least squares), or ``gnc``.
    kernel_width
        The kernel's width on the whitened (Mahalanobis) residual (not used by ``gnc``,
        whose inlier threshold is the 99 % chi-square bound of 3 degrees of freedom).
    max_iterations, relative_tolerance
        Levenberg-Marquardt stopping rules.
    robust_odometry
        Also put the kernel on consecutive (odometry) edges.
    gnc_step
        ``gnc``: the factor by which the surrogate cost's control parameter moves towards the
        robust cost at each outer iteration (GTSAM's ``muStep``, 1.4 by default); a larger one
        takes fewer outer iterations (each a Levenberg-Marquardt solve).
    skip_edges
        Indices of edges (into ``graph.edges``) to leave out, e.g. the ``outliers`` of an
        earlier ``gnc`` run; they still count in ``initial_chi2`` and ``final_chi2``.
    """
    try:
        import gtsam
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise SeeknavError("pose-graph optimization needs GTSAM: pip install 'seeknav[slam]'") from None
    factors, values, known_inliers = to_gtsam(graph, robust=robust, kernel_width=kernel_width,
                                              robust_odometry=robust_odometry, skip_edges=skip_edges)
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(int(max_iterations))
    params.setRelativeErrorTol(relative_tolerance)
    initial = chi2(graph)
    started = time.perf_counter()
    if robust == "gnc":
        gnc = gtsam.GncLMParams(params)
        gnc.setKnownInliers(known_inliers)
        gnc.setLambdaStep(float(gnc_step))
        optimizer = gtsam.GncLMOptimizer(factors, values, gnc)
        solution = optimizer.optimize()
        iterations = 0  # GNC does not report its inner iterations
        kept = [n for n in range(len(graph.edges)) if n not in skip_edges]
        weights = np.asarray(optimizer.getWeights(), dtype=float)[1:]  # factor 0 is the prior
        outliers = tuple(kept[f] for f in np.flatnonzero(weights < 0.5))
    else:
        optimizer = gtsam.LevenbergMarquardtOptimizer(factors, values, params)
        solution = optimizer.optimize()
        iterations = int(optimizer.iterations())
        outliers = ()
    seconds = time.perf_counter() - started
    poses = {}
    for k in graph.nodes:
        q = solution.atPose2(k)
        poses[k] = Pose2(q.x(), q.y(), q.theta())
    final = chi2(graph, poses)
    if not math.isfinite(final):
        raise SeeknavError("pose-graph optimization diverged (non-finite error)")
    return OptimizationResult(poses=poses, initial_chi2=initial, final_chi2=final,
                              iterations=iterations, seconds=seconds, robust=robust, outliers=outliers)
