"""Trajectory accuracy: the relative error of Kümmerle et al. and the absolute trajectory error.

- **Relative error** (R. Kümmerle et al., "On measuring the accuracy of SLAM algorithms",
  Autonomous Robots 27(4), 2009): for pose pairs ``(i, j)``,
  ``eps_ij = (ref_i^-1 ref_j)^-1 (x_i^-1 x_j)``, the error of the estimated relative motion
  in SE(2); its translation norm and its rotation angle are averaged over the pairs.
  Consecutive pairs measure local accuracy, random pairs global consistency. It needs no
  alignment of the two trajectories.
- **Absolute trajectory error** (Sturm et al., IROS 2012): the estimate is aligned to the
  reference by the SE(2) transform that minimizes the squared position errors (Umeyama 1991
  without scale), then the position errors are summarized.
- **Consistency at revisited places** (:func:`revisit_consistency`), which needs no reference:
  each scan's points, placed by the trajectory, against the points of the scans taken at the
  same place after (or before) a long stretch of travel. A map whose loop is closed puts the
  two visits' walls on top of each other; a drifted one shows the walls twice. It also judges
  a reference: a trajectory that is more consistent than the reference it is compared with
  cannot be expected to agree with that reference more closely than the reference's own
  error. :func:`consecutive_consistency` is its local counterpart (each scan against the one
  before it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from seeknav.errors import BadInput
from seeknav.geometry import Pose2, wrap_angle

__all__ = ["ErrorStats", "TrajectoryErrors", "relative_errors", "absolute_trajectory_error", "associate",
           "align_se2", "evaluate_trajectory", "RelationErrors", "relation_errors", "nearest_stamps", "RevisitConsistency", "revisit_consistency",
           "consecutive_consistency"]


@dataclass(frozen=True, slots=True)
class ErrorStats:
    """Mean, standard deviation, median and maximum of one error over pairs or poses."""

    mean: float
    std: float
    median: float
    max: float
    count: int

    @classmethod
    def of(cls, values: ArrayLike, *, ddof: int = 0) -> "ErrorStats":
        """The statistics of ``values``; ``ddof=1`` gives the sample standard deviation."""
        v = np.asarray(values, dtype=float)
        if v.size == 0:
            return cls(math.nan, math.nan, math.nan, math.nan, 0)
        std = float(v.std(ddof=ddof)) if v.size > ddof else math.nan
        return cls(float(v.mean()), std, float(np.median(v)), float(v.max()), int(v.size))

    def as_dict(self) -> dict:
        """The fields, with ``None`` for a value that is not a number (JSON has no NaN)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True, slots=True)
class TrajectoryErrors:
    """Everything ``seeknav eval-slam`` reports."""

    matched_poses: int
    local_translation_m: ErrorStats
    local_rotation_deg: ErrorStats
    global_translation_m: ErrorStats
    global_rotation_deg: ErrorStats
    ate_m: ErrorStats
    ate_rmse_m: float
    alignment: tuple[float, float, float]

    def as_dict(self) -> dict:
        return asdict(self)


def _as_arrays(poses: Sequence[Pose2]) -> NDArray[np.float64]:
    return np.array([[p.x, p.y, p.theta] for p in poses], dtype=float).reshape(-1, 3)


def _relative(a: NDArray[np.float64], i: NDArray[np.int64], j: NDArray[np.int64]) -> NDArray[np.float64]:
    """``a_i^-1 a_j`` for rows of ``[x, y, theta]``, vectorized."""
    dx = a[j, 0] - a[i, 0]
    dy = a[j, 1] - a[i, 1]
    c, s = np.cos(a[i, 2]), np.sin(a[i, 2])
    return np.column_stack((c * dx + s * dy, -s * dx + c * dy, wrap_angle(a[j, 2] - a[i, 2])))


def relative_errors(
    estimate: Sequence[Pose2], reference: Sequence[Pose2], pairs: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Translation (m) and rotation (rad, absolute) errors of the relative motions over ``(K, 2)`` pairs."""
    est, ref = _as_arrays(estimate), _as_arrays(reference)
    if est.shape != ref.shape:
        raise ValueError(f"estimate has {len(est)} poses, reference {len(ref)}")
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if p.size == 0:
        return np.zeros(0), np.zeros(0)
    d_est = _relative(est, p[:, 0], p[:, 1])
    d_ref = _relative(ref, p[:, 0], p[:, 1])
    # eps = d_ref^-1 d_est
    dx, dy = d_est[:, 0] - d_ref[:, 0], d_est[:, 1] - d_ref[:, 1]
    c, s = np.cos(d_ref[:, 2]), np.sin(d_ref[:, 2])
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    return np.hypot(ex, ey), np.abs(wrap_angle(d_est[:, 2] - d_ref[:, 2]))


def align_se2(estimate: ArrayLike, reference: ArrayLike) -> Pose2:
    """The ``ref_T_est`` that best maps ``(N, 2)`` estimated positions onto the reference ones
    (least squares; Umeyama 1991 without scale)."""
    a = np.asarray(estimate, dtype=float).reshape(-1, 2)
    b = np.asarray(reference, dtype=float).reshape(-1, 2)
    if len(a) < 2:
        return Pose2(*(b.mean(axis=0) - a.mean(axis=0)), 0.0) if len(a) else Pose2()
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ma).T @ (b - mb)
    theta = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(theta), math.sin(theta)
    t = mb - np.array([[c, -s], [s, c]]) @ ma
    return Pose2(t[0], t[1], theta)


def absolute_trajectory_error(
    estimate: Sequence[Pose2], reference: Sequence[Pose2]
) -> tuple[NDArray[np.float64], Pose2]:
    """Per-pose position errors (m) after SE(2) alignment, and the alignment ``ref_T_est``."""
    est, ref = _as_arrays(estimate)[:, :2], _as_arrays(reference)[:, :2]
    ref_T_est = align_se2(est, ref)
    return np.linalg.norm(ref_T_est.transform_points(est) - ref, axis=1), ref_T_est


def associate(
    est_stamps: ArrayLike, ref_stamps: ArrayLike, *, max_dt: float = 0.01
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Indices ``(i_est, i_ref)`` of poses whose stamps agree within ``max_dt`` seconds.

    Each estimated stamp takes the nearest reference stamp; a reference pose is used once.
    Stamps need not be sorted; the pairs come in the order of the reference stamps, so the
    result does not depend on the order of either file.
    """
    te = np.asarray(est_stamps, dtype=float)
    tr = np.asarray(ref_stamps, dtype=float)
    if te.size == 0 or tr.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    nearest, dt = nearest_stamps(tr, te)
    i_est = np.flatnonzero(dt <= max_dt)
    i_ref = nearest[i_est]
    # one estimated pose per reference pose (the nearest in time), in reference-stamp order
    order = np.lexsort((dt[i_est], tr[i_ref], i_ref))
    i_est, i_ref = i_est[order], i_ref[order]
    first = np.ones(i_ref.size, dtype=bool)
    first[1:] = i_ref[1:] != i_ref[:-1]
    i_est, i_ref = i_est[first], i_ref[first]
    by_time = np.lexsort((i_ref, tr[i_ref]))
    return i_est[by_time], i_ref[by_time]


def evaluate_trajectory(
    est_stamps: ArrayLike,
    estimate: Sequence[Pose2],
    ref_stamps: ArrayLike,
    reference: Sequence[Pose2],
    *,
    global_pairs: int = 1000,
    max_dt: float = 0.01,
    rng: np.random.Generator,
) -> TrajectoryErrors:
    """Relative errors (local and global) and the ATE of an estimate against a reference.

    Poses are matched by stamp (``max_dt`` seconds). Local pairs are consecutive matched
    poses; ``global_pairs`` random pairs ``i < j`` are drawn with ``rng``.

    Raises
    ------
    BadInput
        When fewer than two poses match.
    """
    i_est, i_ref = associate(est_stamps, ref_stamps, max_dt=max_dt)
    if len(i_est) < 2:
        raise BadInput(
            f"only {len(i_est)} poses have matching stamps (within {max_dt} s); nothing to compare",
            field="stamps",
        )
    est = [estimate[i] for i in i_est]
    ref = [reference[i] for i in i_ref]
    n = len(est)
    local = np.column_stack((np.arange(n - 1), np.arange(1, n)))
    a = rng.integers(0, n, size=(global_pairs, 2))
    a = a[a[:, 0] != a[:, 1]]
    glob = np.sort(a, axis=1)
    lt, lr = relative_errors(est, ref, local)
    gt, gr = relative_errors(est, ref, glob)
    ate, align = absolute_trajectory_error(est, ref)
    return TrajectoryErrors(
        matched_poses=n,
        local_translation_m=ErrorStats.of(lt),
        local_rotation_deg=ErrorStats.of(np.degrees(lr)),
        global_translation_m=ErrorStats.of(gt),
        global_rotation_deg=ErrorStats.of(np.degrees(gr)),
        ate_m=ErrorStats.of(ate),
        ate_rmse_m=float(np.sqrt(np.mean(ate**2))),
        alignment=(align.x, align.y, align.theta),
    )


def nearest_stamps(stamps: ArrayLike, queries: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """For each query stamp, the index of the nearest of ``stamps`` and the absolute difference.

    ``stamps`` need not be sorted (a log's clock may step back); a tie takes the earlier stamp.
    """
    t = np.asarray(stamps, dtype=float).ravel()
    q = np.asarray(queries, dtype=float).ravel()
    if t.size == 0:
        return np.zeros(q.size, np.int64), np.full(q.size, math.inf)
    order = np.argsort(t, kind="stable")
    ts = t[order]
    k = np.clip(np.searchsorted(ts, q), 1, max(len(ts) - 1, 1)) if len(ts) > 1 else np.zeros(q.size, np.int64)
    left = np.maximum(k - 1, 0)
    pick = np.where(np.abs(ts[left] - q) <= np.abs(ts[k] - q), left, k)
    return order[pick], np.abs(ts[pick] - q)


@dataclass(frozen=True, slots=True, eq=False)
class RelationErrors:
    """The error of a trajectory over ground-truth relations (Kümmerle et al. 2009).

    For each relation ``k`` with poses ``P1, P2`` of the trajectory at its two stamps and the
    expected relative pose ``D``, ``E = (P1^-1 P2) D^-1``; the translational error is ``|t(E)|``
    and the rotational error ``|angle(E)|``. Means are reported with the *sample* standard
    deviation, as Cartographer's ``compute_relations_metrics`` does (Hess et al. 2016, Table I).

    Attributes
    ----------
    used, skipped
        Relations evaluated, and relations left out because a stamp has no pose within
        ``max_dt`` (counted, never dropped silently).
    translation_m, translation_sq_m2, rotation_deg, rotation_sq_deg2
        Statistics of ``|t(E)|``, its square, ``|angle(E)|`` in degrees and its square.
    index
        ``(used,)`` index (into the relations given) of each evaluated relation.
    translation, rotation
        ``(used,)`` per-relation errors, metres and radians.
    skipped_index
        ``(skipped,)`` index of each relation left out.
    max_dt
        The stamp tolerance used, seconds.
    """

    used: int
    skipped: int
    translation_m: ErrorStats
    translation_sq_m2: ErrorStats
    rotation_deg: ErrorStats
    rotation_sq_deg2: ErrorStats
    index: NDArray[np.int64]
    translation: NDArray[np.float64]
    rotation: NDArray[np.float64]
    skipped_index: NDArray[np.int64]
    max_dt: float

    def worst(self, by: str = "translation") -> int | None:
        """Index (into the relations given) of the relation with the largest error, or ``None``."""
        if self.used == 0:
            return None
        values = self.translation if by == "translation" else self.rotation
        return int(self.index[int(np.argmax(values))])

    def count_over(self, translation_m: float) -> int:
        """How many evaluated relations err by more than ``translation_m`` metres."""
        return int(np.count_nonzero(self.translation > translation_m))

    def summary(self) -> dict:
        """The statistics as a JSON-safe dict (no per-relation arrays)."""
        return {"used": self.used, "skipped": self.skipped, "max_dt_s": self.max_dt,
                "translation_m": self.translation_m.as_dict(), "translation_sq_m2": self.translation_sq_m2.as_dict(),
                "rotation_deg": self.rotation_deg.as_dict(), "rotation_sq_deg2": self.rotation_sq_deg2.as_dict(),
                "over_0.5m": self.count_over(0.5)}


def relation_errors(
    stamps: ArrayLike,
    poses: Sequence[Pose2] | ArrayLike,
    t1: ArrayLike,
    t2: ArrayLike,
    expected: ArrayLike,
    *,
    max_dt: float = 0.1,
) -> RelationErrors:
    """The relation error of a trajectory (Kümmerle et al. 2009; see :class:`RelationErrors`).

    Parameters
    ----------
    stamps
        ``(N,)`` stamps of the trajectory, seconds, in any order (each must be unique).
    poses
        ``N`` poses (:class:`~seeknav.geometry.Pose2` or rows ``x, y, theta``), in the frame
        the relations are about (the robot's odometry point).
    t1, t2, expected
        ``(K,)``, ``(K,)`` and ``(K, 3)``: the relations, ``t1_T_t2 = (x, y, yaw)``.
    max_dt
        A relation whose stamp has no pose within this many seconds is skipped and counted.

    Examples
    --------
    >>> from seeknav.geometry import Pose2
    >>> r = relation_errors([0.0, 1.0], [Pose2(0, 0, 0), Pose2(1.0, 0.1, 0.0)], [0.0], [1.0], [[1.0, 0.0, 0.0]])
    >>> round(r.translation_m.mean, 6), r.used, r.skipped
    (0.1, 1, 0)
    """
    a = _as_arrays(poses) if len(poses) and isinstance(poses[0], Pose2) else np.asarray(poses, float).reshape(-1, 3)
    t = np.asarray(stamps, dtype=float).ravel()
    if t.size != len(a):
        raise ValueError(f"{t.size} stamps for {len(a)} poses")
    q1, q2 = np.asarray(t1, float).ravel(), np.asarray(t2, float).ravel()
    d = np.asarray(expected, float).reshape(-1, 3)
    if not (q1.size == q2.size == len(d)):
        raise ValueError(f"relations: {q1.size} t1, {q2.size} t2, {len(d)} expected poses")
    i1, dt1 = nearest_stamps(t, q1)
    i2, dt2 = nearest_stamps(t, q2)
    ok = (dt1 <= max_dt) & (dt2 <= max_dt)
    used = np.flatnonzero(ok)
    rel = _relative(a, i1[used], i2[used])  # P1^-1 P2
    dk = d[used]
    # E = rel * D^-1: rotation rel.theta - D.theta, translation t_rel - R(angle E) t_D
    angle = wrap_angle(rel[:, 2] - dk[:, 2])
    c, s = np.cos(angle), np.sin(angle)
    ex = rel[:, 0] - (c * dk[:, 0] - s * dk[:, 1])
    ey = rel[:, 1] - (s * dk[:, 0] + c * dk[:, 1])
    trans = np.hypot(ex, ey)
    rot = np.abs(angle)
    deg = np.degrees(rot)
    return RelationErrors(
        used=int(used.size), skipped=int(q1.size - used.size),
        translation_m=ErrorStats.of(trans, ddof=1), translation_sq_m2=ErrorStats.of(trans**2, ddof=1),
        rotation_deg=ErrorStats.of(deg, ddof=1), rotation_sq_deg2=ErrorStats.of(deg**2, ddof=1),
        index=used.astype(np.int64), translation=trans, rotation=rot,
        skipped_index=np.flatnonzero(~ok).astype(np.int64), max_dt=float(max_dt),
    )


@dataclass(frozen=True, slots=True)
class RevisitConsistency:
    """What :func:`revisit_consistency` measured.

    ``distance_m`` summarizes the point-to-surface distances of the points that found a
    surface of the other visit within ``max_distance``; ``within_3cm`` and ``within_5cm`` are
    fractions of those points; ``matched_fraction`` is the share of the revisiting points that
    found a surface at all. ``scans`` counts the scans that had a revisit.
    """

    distance_m: ErrorStats
    within_3cm: float
    within_5cm: float
    matched_fraction: float
    points: int
    scans: int

    def summary(self) -> dict:
        """The figures a report shows, JSON-safe: median and mean distance (metres), the share
        within 3 cm and the matched fraction (``None`` where nothing was compared), the points
        measured and the scans compared."""
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {"median_m": num(self.distance_m.median), "mean_m": num(self.distance_m.mean),
                "within_3cm": num(self.within_3cm), "matched_fraction": num(self.matched_fraction),
                "points": self.points, "compared": self.scans}


def revisit_consistency(
    points: Sequence[ArrayLike],
    poses: Sequence[Pose2],
    *,
    min_travel: float = 10.0,
    radius: float = 5.0,
    max_range: float = 8.0,
    max_distance: float = 0.3,
    stride: int = 1,
) -> RevisitConsistency:
    """How well the scans of revisited places agree when placed by ``poses``.

    Parameters
    ----------
    points
        Per scan, its ``(N, 2)`` points in the frame that ``poses`` place (``base_link`` for a
        ``map_T_base`` trajectory); points farther than ``max_range`` from that frame's origin
        are left out (far points are sparse and carry the largest angular error).
    poses
        One pose per scan, in the scans' order (the order defines the travel between them).
    min_travel
        Two scans are visits of one place when their poses are within ``radius`` of each other
        and the trajectory between them is at least ``min_travel`` metres long (nearer in
        travel, they are the same visit: the front end made them agree).
    max_distance
        A point farther than this from every point of the other visits has no surface there
        (it sees what the other visit did not).
    stride
        Use every ``stride``-th scan as a query (all scans still form the other visits).

    Each query point's distance is to the line through its two nearest points of the other
    visits (the local surface, as in point-to-line ICP), or to the nearest point when the
    second one is not within ``max_distance`` either.

    Raises
    ------
    BadInput
        Mismatched lengths or a bad parameter.
    """
    if len(points) != len(poses):
        raise BadInput(f"{len(points)} scans but {len(poses)} poses", field="poses")
    if min_travel < 0 or radius <= 0 or max_range <= 0 or max_distance <= 0 or stride < 1:
        raise BadInput("min_travel >= 0, radius, max_range, max_distance > 0 and stride >= 1 are required",
                       field="revisit_consistency")
    xyt = _as_arrays(poses)
    n = len(xyt)
    travel = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xyt[:, :2], axis=0).T)))) if n else np.zeros(0)
    world = _placed(points, poses, max_range)
    centres = cKDTree(xyt[:, :2]) if n else None
    distances, queried, scans = [], 0, 0
    for i in range(0, n, stride):
        if len(world[i]) == 0:
            continue
        near = np.asarray(centres.query_ball_point(xyt[i, :2], radius), dtype=np.int64)
        others = near[np.abs(travel[near] - travel[i]) >= min_travel]
        cloud = [world[j] for j in others if len(world[j])]
        if sum(len(c) for c in cloud) < 2:
            continue
        scans += 1
        queried += len(world[i])
        distances.append(_surface_distances(world[i], np.vstack(cloud), max_distance))
    return _consistency(distances, queried, scans)


def consecutive_consistency(
    points: Sequence[ArrayLike],
    poses: Sequence[Pose2],
    *,
    max_range: float = 8.0,
    max_distance: float = 0.3,
) -> RevisitConsistency:
    """How well each scan's points fall on the previous scan's surfaces when both are placed by
    ``poses``: the local counterpart of :func:`revisit_consistency` (same arguments, same
    result; ``scans`` counts the pairs).

    It judges relative motions without a reference, and judges a reference's: where a
    trajectory's consecutive scans agree better than the reference's do, the reference's own
    local error is at least of the order of their difference.
    """
    if len(points) != len(poses):
        raise BadInput(f"{len(points)} scans but {len(poses)} poses", field="poses")
    if max_range <= 0 or max_distance <= 0:
        raise BadInput("max_range and max_distance must be > 0", field="consecutive_consistency")
    world = _placed(points, poses, max_range)
    distances, queried, pairs = [], 0, 0
    for prev, cur in zip(world[:-1], world[1:]):
        if len(prev) < 2 or len(cur) == 0:
            continue
        pairs += 1
        queried += len(cur)
        distances.append(_surface_distances(cur, prev, max_distance))
    return _consistency(distances, queried, pairs)


def _placed(points: Sequence[ArrayLike], poses: Sequence[Pose2], max_range: float) -> list[NDArray[np.float64]]:
    """Each scan's finite points within ``max_range`` of its frame, moved by its pose."""
    world = []
    for p, pose in zip(points, poses):
        q = np.asarray(p, dtype=float).reshape(-1, 2)
        q = q[np.all(np.isfinite(q), axis=1) & (np.hypot(q[:, 0], q[:, 1]) <= max_range)]
        world.append(pose.transform_points(q))
    return world


def _surface_distances(query: NDArray[np.float64], cloud: NDArray[np.float64], max_distance: float) -> NDArray[np.float64]:
    """Distances of the ``query`` points that have a ``cloud`` point within ``max_distance``
    to the line through their two nearest cloud points (to the nearest point when the second
    is farther than ``max_distance``)."""
    d, idx = cKDTree(cloud).query(query, k=2, distance_upper_bound=max_distance)
    ok = np.isfinite(d[:, 0])
    a = cloud[idx[ok, 0]]
    q = query[ok]
    line = np.isfinite(d[ok, 1])
    dist = d[ok, 0].copy()
    b = cloud[np.where(line, idx[ok, 1], idx[ok, 0])]
    t = b - a
    norm = np.hypot(t[:, 0], t[:, 1])
    use = line & (norm > 1e-9)
    cross = np.abs(t[:, 0] * (q[:, 1] - a[:, 1]) - t[:, 1] * (q[:, 0] - a[:, 0]))
    dist[use] = cross[use] / norm[use]
    return dist


def _consistency(distances: list[NDArray[np.float64]], queried: int, scans: int) -> RevisitConsistency:
    d = np.concatenate(distances) if distances else np.zeros(0)

    def frac(v: float) -> float:
        return float(np.mean(d <= v)) if d.size else math.nan

    return RevisitConsistency(
        distance_m=ErrorStats.of(d), within_3cm=frac(0.03), within_5cm=frac(0.05),
        matched_fraction=float(d.size / queried) if queried else math.nan, points=int(d.size), scans=scans,
    )
