"""Grid SLAM with a Rao-Blackwellized particle filter: GMapping (Grisetti et al. 2007).

Each particle is a robot trajectory with its own occupancy grid. One filter step, taken
when the robot has moved ``linear_update`` metres or turned ``angular_update`` radians since
the last step (GMapping's ``linearUpdate`` / ``angularUpdate``):

1. **Prediction.** The odometry increment ``u`` since the last step (by default of the
   scan-to-scan laser odometry, see ``RbpfOptions.laser_odometry``) is applied to every
   particle with sampled noise (the odometry motion model with GMapping's four coefficients:
   translation noise per metre and per radian, rotation noise per metre and per radian).
2. **Scan-matched proposal** (the "improved proposal", section III of [1]). From the predicted
   pose, a hill-climbing matcher (GMapping's ``optimize``: moves of ``linear_step`` /
   ``angular_step`` along x, y and theta, halving the steps ``match_iterations`` times)
   maximizes ``log tau(x)`` (below: the scan's endpoint likelihood against the particle's
   *own* map plus the Gaussian motion prior, which keeps the match from sliding along a
   corridor where the scan alone does not fix the pose). Around the
   mode ``x*`` the target ``tau(x) = p(z | m, x) p(x | x_prev, u)`` is evaluated on the
   ``3 x 3 x 3`` lattice ``x* + (i d_xy, j d_xy, k d_theta)``, ``i, j, k in {-1, 0, 1}``
   (the ``K = 27`` samples of eq. (13)-(15) of [1], placed on a lattice instead of at
   random); their weighted mean and covariance are the Gaussian approximation of the
   proposal, from which the new pose is drawn. When the match explains fewer than
   ``min_match_fraction`` of the beams (an empty or unseen map), the particle keeps its
   motion-model sample instead. When the climbed pose matches few beams although the scan
   ends in mapped cells (an error beyond the climb's reach, as at a loop closed after a long
   stretch away from the map), a wide correlative search recaptures it (``capture_radius``
   of :class:`RbpfOptions`; the weight carries the motion model's gross-error mixture).
3. **Weights** (eq. (19) of [1]): ``w <- w * eta``, ``eta = sum_j tau(x_j)``, with the
   endpoint likelihood field of the particle's map: per beam, ``exp(-d^2 / (2 sigma^2))``
   with ``d`` the distance from the beam's end point to the nearest occupied cell within
   ``kernel_size`` cells, measured to the mean of the end points that hit that cell (as
   GMapping keeps it: sub-cell precision) (that cell's neighbour along the beam, one cell nearer the sensor,
   must not be occupied, as in GMapping), and ``d`` capped at ``(kernel_size + 1)``
   cells where none is found. The beams are not independent, so the log-weights are tempered
   by ``likelihood_gain`` (GMapping's ``1 / ogain``).
4. **Adaptive resampling** (section IV of [1]): when ``N_eff = 1 / sum w_i^2`` of the
   normalized weights falls below ``resample_threshold * N``, the particles are resampled by
   the low-variance (systematic) sampler, one uniform draw from the passed generator.
5. **Mapping.** The scan is traced into each (resampled) particle's map.

Usable range (GMapping's ``maxUrange``): readings at or beyond ``min(max_range,
range_max)`` (30 m by default on a long-range scanner) are not matched, weighted or marked;
they clear free space only. Far end points on a 5 cm grid are sparse and their likelihood is
poor, and the cells traced (time) and tiles copied (memory) grow with the range: on the
Radish ``acapulco`` log (a hall with 20 % of its readings beyond 20 m) the uncapped filter
diverged and took 2.3 GB.

Memory: the maps are copy-on-write tiles of one pool (:mod:`seeknav.slam.rbpf_map`):
resampling copies tile tables only, and a step copies only the tiles its scan touches. The
particles' trajectories are a tree (one node of ``pose + parent`` per particle and step,
32 bytes; resampled particles share their ancestry), so a trajectory costs no copy either.
Scans skipped by the motion thresholds (or with no valid beam) are not filtered and not
traced into the map (as in GMapping); their pose is the pose of the last filter step composed
with the odometry since then, refined by a match against the best particle's map
(``refine_skipped``; a scan with no valid beam keeps the odometry's).

The best particle, whose trajectory and map :meth:`RbpfSlam.trajectory` and
:meth:`RbpfSlam.grid` give, is the one with the largest accumulated log-weight (GMapping's
``weightSum``, carried through resampling).

References
----------
.. [1] G. Grisetti, C. Stachniss, W. Burgard, "Improved techniques for grid mapping with
   Rao-Blackwellized particle filters", IEEE Transactions on Robotics 23(1), 34-46, 2007.
.. [2] A. Doucet, N. de Freitas, K. Murphy, S. Russell, "Rao-Blackwellised particle
   filtering for dynamic Bayesian networks", UAI 2000.
.. [3] S. Thrun, W. Burgard, D. Fox, *Probabilistic Robotics*, MIT Press 2005: the odometry
   motion model (5.4), the likelihood field (6.4), low-variance resampling (4.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import NDArray

from seeknav.geometry import Pose2
from seeknav.laser.odometry import LaserOdometry
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import LogOddsModel, OccupancyGrid, logit
from seeknav.slam.rbpf_map import HITS, LOGODDS, SUM_X, SUM_Y, SharedTileMaps, TileMemory, cell_hit_mean, cell_value

__all__ = ["RbpfOptions", "RbpfSlam", "RbpfStep", "low_variance_resample"]


# --------------------------------------------------------------------------- options
@dataclass(frozen=True, slots=True)
class RbpfOptions:
    """Parameters of :class:`RbpfSlam` (GMapping's names in brackets).

    Parameters
    ----------
    particles
        Number of particles [particles].
    resolution
        Map cell size, metres [delta].
    tile_size
        Cells per side of the copy-on-write map tiles (a power of two).
    refine_skipped
        A scan the motion thresholds leave unfiltered gets the pose of a match against the best
        particle's map (the proposal's mean from the odometry since the last step), not the
        odometry alone; it is still not traced into any map. Between filter steps the robot
        moves up to ``linear_update`` and turns up to ``angular_update``, and wheel odometry
        errs most in the turns: on the raw Intel log this halves the rotational error of the
        scans between steps.
    linear_update, angular_update
        A filter step is taken once the odometry moved this far (metres) or turned this much
        (radians) since the last step [linearUpdate, angularUpdate].
    trans_noise_per_trans, trans_noise_per_rot, rot_noise_per_trans, rot_noise_per_rot
        Odometry noise: standard deviation of the translation (metres) per metre travelled
        and per radian turned, and of the rotation (radians) per metre and per radian
        [srr, srt, str, stt].
    kernel_size
        Half-width, in cells, of the window searched for the nearest occupied cell
        [kernelSize].
    linear_step, angular_step
        First step sizes of the hill-climbing matcher, metres and radians [lstep, astep].
    match_iterations
        Times the steps are halved before the matcher stops [iterations].
    likelihood_sigma
        Standard deviation of the endpoint likelihood used for the proposal and the weights,
        metres [lsigma].
    likelihood_gain
        Factor on the log-likelihood in the weights (tempering; GMapping's ``1 / ogain``).
    max_beams
        At most this many beams (evenly strided) are used for matching and weights; all are
        traced into the map [lskip].
    max_range
        Usable range, metres [maxUrange]: the effective cap is ``min(max_range,
        scan.range_max)``, a property of the scanner. Readings at or beyond it are neither
        matched, weighted nor marked occupied; they only clear free space (up to
        ``min(cap, max_clear_range)``). ``None``: no cap below the scanner's ``range_max``.
        The default, 30 m, is where a long-range scanner's end points stop informing a
        ``0.05`` m likelihood field: at 30 m consecutive beams 0.5-1 degree apart land 26-52 cm
        (5-10 cells) apart, a wall becomes a dotted line, and a heading error of 0.01 rad moves
        the point by 6 of the ``kernel_size`` window's cells; the traced cells (time and the
        copy-on-write tiles, memory) also grow with the range. A 4 m URG-04LX is not capped.
    max_clear_range
        How far a no-return reading clears, metres; ``None``: ``min(range_max, 10)``, as
        :meth:`~seeknav.slam.grid.OccupancyGrid.integrate_scan`.
    proposal_step_xy, proposal_step_theta
        Lattice spacing of the proposal's samples around the mode (metres, radians);
        ``proposal_step_xy=None`` is the resolution.
    min_match_fraction
        A match that finds an occupied cell for fewer than this fraction of the beams is a
        failure: the particle keeps its motion-model sample.
    resample_threshold
        Resample when ``N_eff < resample_threshold * particles`` [resampleThreshold].
    laser_odometry
        The motion input of the filter is scan-to-scan laser odometry
        (:class:`~seeknav.laser.odometry.LaserOdometry`: PLICP of each scan against the one
        before it, the wheel increment as its initial guess and its fallback) instead of the
        wheel odometry itself. The proposal's hill climb starts from the odometry prediction
        and is held to it by the motion prior, and its likelihood field gives no gradient
        beyond ``kernel_size + 1`` cells of a wall: what the odometry gets wrong by more than
        that, every particle gets wrong the same way. On the raw Intel log (seed 1) the
        wheel odometry let the whole cloud drift 0.9 m and 3 degrees within one loop while
        it stayed 2-4 cm wide, so that no particle was near the truth when the loop closed
        and the wrong closure stayed in every descendant's map. The laser odometry costs about
        1 ms per scan. It fails where PLICP is confidently wrong (scans that see one small
        object only); False: the wheel odometry, as GMapping takes it.
    capture_radius, capture_angle
        Half-widths (metres, radians) of the wide capture's search window. When a particle's
        climbed pose matches fewer than ``capture_below`` of the beams although at least
        ``capture_known`` of them end in observed cells of its map (the scan falls in mapped
        space but does not fit it: a pose error beyond the climb's reach of ``kernel_size + 1``
        cells, as where a loop closes after a long stretch away from the map), the scan is
        scored on the grid of steps ``capture_step_xy`` / ``capture_step_theta`` over that
        window, against the likelihood over the wider window of ``capture_kernel`` cells
        (a blurred field, so a grid step lands within its reach); the best grid pose is climbed
        again, under a motion prior as wide as the window. Its pose is taken when it matches
        more beams and its ``log tau`` beats the climbed one's under the motion model as a
        mixture: with probability ``capture_prior`` a gross error of the window's width (the
        captured particle's weight carries that probability and the wide Gaussian's
        normalization against the regular one). ``capture_radius=0``: no capture.
    capture_step_xy, capture_step_theta
        Grid steps of the wide search, metres and radians.
    capture_kernel
        Half-width, in cells, of the nearest-occupied-cell window of the wide search.
    capture_below, capture_known
        Fractions of the beams: the capture runs when the climbed pose matches fewer than
        ``capture_below`` and at least ``capture_known`` end in observed cells.
    capture_prior
        Probability of a gross odometry error (the mixture weight above), in ``(0, 1]``.
    model
        The log-odds inverse sensor model of the maps.
    """

    particles: int = 30
    resolution: float = 0.05
    tile_size: int = 32
    refine_skipped: bool = True
    linear_update: float = 0.5
    angular_update: float = 0.25
    trans_noise_per_trans: float = 0.1
    trans_noise_per_rot: float = 0.05
    rot_noise_per_trans: float = 0.05
    rot_noise_per_rot: float = 0.1
    kernel_size: int = 1
    linear_step: float = 0.05
    angular_step: float = 0.05
    match_iterations: int = 5
    likelihood_sigma: float = 0.075
    likelihood_gain: float = 1.0 / 3.0
    max_beams: int = 90
    max_range: float | None = 30.0
    max_clear_range: float | None = None
    proposal_step_xy: float | None = None
    proposal_step_theta: float = 0.01
    min_match_fraction: float = 0.3
    resample_threshold: float = 0.5
    laser_odometry: bool = True
    capture_radius: float = 1.0
    capture_angle: float = math.radians(5.0)
    capture_step_xy: float = 0.1
    capture_step_theta: float = math.radians(1.0)
    capture_kernel: int = 2
    capture_below: float = 0.25
    capture_known: float = 0.5
    capture_prior: float = 0.01
    model: LogOddsModel = field(default_factory=LogOddsModel)

    def __post_init__(self) -> None:
        if self.particles < 1:
            raise ValueError(f"RbpfOptions.particles must be >= 1, got {self.particles}")
        for name in ("resolution", "likelihood_sigma", "linear_step", "angular_step",
                     "proposal_step_theta", "likelihood_gain"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RbpfOptions.{name} must be > 0, got {getattr(self, name)}")
        for name in ("linear_update", "angular_update", "trans_noise_per_trans", "trans_noise_per_rot",
                     "rot_noise_per_trans", "rot_noise_per_rot"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"RbpfOptions.{name} must be >= 0, got {getattr(self, name)}")
        if self.tile_size < 2 or self.tile_size & (self.tile_size - 1):
            raise ValueError(f"RbpfOptions.tile_size must be a power of two >= 2, got {self.tile_size}")
        if self.kernel_size < 0 or self.match_iterations < 0:
            raise ValueError("RbpfOptions.kernel_size and match_iterations must be >= 0")
        if self.max_beams < 1:
            raise ValueError(f"RbpfOptions.max_beams must be >= 1, got {self.max_beams}")
        for name in ("max_range", "max_clear_range", "proposal_step_xy"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"RbpfOptions.{name} must be > 0 or None, got {value}")
        if not 0.0 <= self.min_match_fraction <= 1.0:
            raise ValueError(f"RbpfOptions.min_match_fraction must be in [0, 1], got {self.min_match_fraction}")
        for name in ("capture_step_xy", "capture_step_theta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RbpfOptions.{name} must be > 0, got {getattr(self, name)}")
        if not (self.capture_radius >= 0 and self.capture_angle >= 0 and self.capture_kernel >= 0):
            raise ValueError("RbpfOptions.capture_radius, capture_angle and capture_kernel must be >= 0")
        for name in ("capture_below", "capture_known"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"RbpfOptions.{name} must be in [0, 1], got {getattr(self, name)}")
        if not 0.0 < self.capture_prior <= 1.0:
            raise ValueError(f"RbpfOptions.capture_prior must be in (0, 1], got {self.capture_prior}")
        if not 0.0 <= self.resample_threshold <= 1.0:
            raise ValueError(f"RbpfOptions.resample_threshold must be in [0, 1], got {self.resample_threshold}")

    def usable_range(self, range_max: float) -> float:
        """The usable range, metres, for a scanner whose readings are valid below ``range_max``:
        ``min(max_range, range_max)`` (``range_max`` when ``max_range`` is ``None``).

        Examples
        --------
        >>> RbpfOptions().usable_range(80.0), RbpfOptions().usable_range(4.0)
        (30.0, 4.0)
        """
        return float(range_max) if self.max_range is None else min(float(self.max_range), float(range_max))


@dataclass(frozen=True, slots=True)
class RbpfStep:
    """What one filter step did.

    Attributes
    ----------
    scan_index
        0-based index of the scan (in the order given to :meth:`RbpfSlam.update`).
    neff
        Effective sample size ``1 / sum w_i^2`` of the weights after this step's update,
        before resampling.
    resampled
        Whether the particles were resampled.
    matched
        How many particles' scan matches succeeded (the others kept their motion sample).
    """

    scan_index: int
    neff: float
    resampled: bool
    matched: int


# --------------------------------------------------------------------------- resampling
def low_variance_resample(weights: NDArray[np.float64], *, rng: np.random.Generator) -> NDArray[np.int64]:
    """Indices drawn by the low-variance (systematic) sampler (Thrun et al. 2005, table 4.4).

    Parameters
    ----------
    weights
        ``(N,)`` non-negative weights, summing to a positive value.
    rng
        One uniform number is drawn from it.

    Returns
    -------
    ndarray, shape (N,)
        Sorted particle indices; particle ``i`` appears about ``N w_i / sum(w)`` times.

    Examples
    --------
    >>> low_variance_resample(np.array([0.0, 1.0, 0.0, 1.0]), rng=np.random.default_rng(0)).tolist()
    [1, 1, 3, 3]
    """
    w = np.asarray(weights, dtype=np.float64)
    n = w.size
    cum = np.cumsum(w)
    if not (n and cum[-1] > 0 and np.isfinite(cum[-1])):
        raise ValueError("weights must be finite, non-negative and not all zero")
    positions = (rng.uniform(0.0, 1.0) + np.arange(n)) / n * cum[-1]
    return np.minimum(np.searchsorted(cum, positions, side="right"), n - 1).astype(np.int64)


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True, nogil=True, inline="always")
def _laser_in_cells(bx, by, bth, mount, x0, y0, inv_res):  # pragma: no cover - jit
    """The laser's position in cell units of the grid (origin ``x0, y0``) and the cosine and
    sine of its heading, for the base pose ``(bx, by, bth)`` and the laser's ``mount``."""
    cb, sb = math.cos(bth), math.sin(bth)
    lx = ((bx + cb * mount[0] - sb * mount[1]) - x0) * inv_res
    ly = ((by + sb * mount[0] + cb * mount[1]) - y0) * inv_res
    lth = bth + mount[2]
    return lx, ly, math.cos(lth), math.sin(lth)


@numba.njit(cache=True, nogil=True)
def _evaluate(pool, table, p, shift, x0, y0, inv_res, l_occ, bx, by, bth, mount, xs, ys, fxs, fys,
              kr, inv2s_cells, ll_miss, floor):  # pragma: no cover - jit
    """Endpoint log-likelihood and matched-beam count of a scan at base pose ``(bx, by, bth)``.

    ``xs, ys`` are the beams' end points and ``fxs, fys`` the points ``free_delta`` nearer the
    sensor along each beam, in the laser frame and in cell units (metres ``* inv_res``);
    ``inv2s_cells`` is ``res^2 / (2 sigma^2)``, so that the squared distance stays in cells.
    Every beam's term is <= 0, so the sum only falls: once it is below ``floor`` the pose
    cannot win and the evaluation stops, returning that partial sum and ``hits = -1``.
    """
    lx, ly, c, s = _laser_in_cells(bx, by, bth, mount, x0, y0, inv_res)
    ll = 0.0
    hits = 0
    mask = (1 << shift) - 1
    n_tr = table.shape[1]
    n_tc = table.shape[2]
    for k in range(xs.shape[0]):
        if ll < floor:
            return ll, -1
        gx = lx + c * xs[k] - s * ys[k]
        gy = ly + s * xs[k] + c * ys[k]
        ec = int(math.floor(gx))
        er = int(math.floor(gy))
        t = -1
        if er >= kr and ec >= kr:
            tr = (er - kr) >> shift
            tc = (ec - kr) >> shift
            if tr == (er + kr) >> shift and tc == (ec + kr) >> shift:
                # the window lies in one tile: read it directly (the common case)
                if tr >= n_tr or tc >= n_tc:
                    ll += ll_miss
                    continue
                t = table[p, tr, tc]
                if t < 0:
                    ll += ll_miss
                    continue
        fc = int(math.floor(lx + c * fxs[k] - s * fys[k]))
        fr = int(math.floor(ly + s * fxs[k] + c * fys[k]))
        # the free-space window in the same tile as the end point's window (the common case)
        tf = t if (t >= 0 and fr >= kr and fc >= kr and (fr - kr) >> shift == tr and (fr + kr) >> shift == tr
                   and (fc - kr) >> shift == tc and (fc + kr) >> shift == tc) else -1
        best = 1e300
        for dr in range(-kr, kr + 1):
            for dc in range(-kr, kr + 1):
                if t >= 0:
                    v = pool[t, LOGODDS, (er + dr) & mask, (ec + dc) & mask]
                else:
                    v = cell_value(pool, table, p, er + dr, ec + dc, shift)
                if v <= l_occ:
                    continue
                if tf >= 0:
                    vf = pool[tf, LOGODDS, (fr + dr) & mask, (fc + dc) & mask]
                else:
                    vf = cell_value(pool, table, p, fr + dr, fc + dc, shift)
                if vf > l_occ:
                    continue
                if t >= 0:
                    n = pool[t, HITS, (er + dr) & mask, (ec + dc) & mask]
                    if n > 0.0:
                        mx = pool[t, SUM_X, (er + dr) & mask, (ec + dc) & mask] / n
                        my = pool[t, SUM_Y, (er + dr) & mask, (ec + dc) & mask] / n
                    else:
                        mx, my = 0.5, 0.5
                else:
                    mx, my = cell_hit_mean(pool, table, p, er + dr, ec + dc, shift)
                d2 = (gx - (ec + dc + mx)) ** 2 + (gy - (er + dr + my)) ** 2
                if d2 < best:
                    best = d2
        if best < 1e300:
            ll -= best * inv2s_cells
            hits += 1
        else:
            ll += ll_miss
    return ll, hits


@numba.njit(cache=True, nogil=True)
def _evaluate_shifted(pool, table, p, shift, x0, y0, inv_res, l_occ, bx, by, bth, mount, xs, ys, fxs,
                      fys, kr, inv2s_cells, ll_miss, out):  # pragma: no cover - jit
    """:func:`_evaluate`'s log-likelihood at the 9 poses ``(bx + i res, by + k res, bth)``,
    ``i, k in {-1, 0, 1}``, into ``out[3 (i + 1) + (k + 1)]``.

    A shift by whole cells moves every end point's window and free-space cell by the same
    cells, so which cells count (occupied, with a free neighbour toward the sensor) and their
    mean hit points are read once per beam over the ``(2 kernel_size + 3)^2`` union of the
    nine windows; only the distances differ.
    """
    lx, ly, c, s = _laser_in_cells(bx, by, bth, mount, x0, y0, inv_res)
    kw = kr + 1
    w = 2 * kw + 1
    ok = np.empty((w, w), dtype=np.bool_)
    rx = np.empty((w, w))
    ry = np.empty((w, w))
    for j in range(9):
        out[j] = 0.0
    mask = (1 << shift) - 1
    n_tr = table.shape[1]
    n_tc = table.shape[2]
    for k in range(xs.shape[0]):
        gx = lx + c * xs[k] - s * ys[k]
        gy = ly + s * xs[k] + c * ys[k]
        ec = int(math.floor(gx))
        er = int(math.floor(gy))
        fc = int(math.floor(lx + c * fxs[k] - s * fys[k]))
        fr = int(math.floor(ly + s * fxs[k] + c * fys[k]))
        t = -1
        if er >= kw and ec >= kw:
            tr = (er - kw) >> shift
            tc = (ec - kw) >> shift
            if tr == (er + kw) >> shift and tc == (ec + kw) >> shift:
                if tr >= n_tr or tc >= n_tc:
                    for j in range(9):
                        out[j] += ll_miss
                    continue
                t = table[p, tr, tc]
                if t < 0:
                    for j in range(9):
                        out[j] += ll_miss
                    continue
        tf = t if (t >= 0 and fr >= kw and fc >= kw and (fr - kw) >> shift == tr and (fr + kw) >> shift == tr
                   and (fc - kw) >> shift == tc and (fc + kw) >> shift == tc) else -1
        for a in range(w):
            dr = a - kw
            for b in range(w):
                dc = b - kw
                if t >= 0:
                    v = pool[t, LOGODDS, (er + dr) & mask, (ec + dc) & mask]
                else:
                    v = cell_value(pool, table, p, er + dr, ec + dc, shift)
                ok[a, b] = False
                if v <= l_occ:
                    continue
                if tf >= 0:
                    vf = pool[tf, LOGODDS, (fr + dr) & mask, (fc + dc) & mask]
                else:
                    vf = cell_value(pool, table, p, fr + dr, fc + dc, shift)
                if vf > l_occ:
                    continue
                if t >= 0:
                    n = pool[t, HITS, (er + dr) & mask, (ec + dc) & mask]
                    if n > 0.0:
                        mx = pool[t, SUM_X, (er + dr) & mask, (ec + dc) & mask] / n
                        my = pool[t, SUM_Y, (er + dr) & mask, (ec + dc) & mask] / n
                    else:
                        mx, my = 0.5, 0.5
                else:
                    mx, my = cell_hit_mean(pool, table, p, er + dr, ec + dc, shift)
                ok[a, b] = True
                rx[a, b] = gx - (ec + dc + mx)
                ry[a, b] = gy - (er + dr + my)
        for i in range(-1, 2):
            for kk in range(-1, 2):
                best = 1e300
                for a in range(kk + 1, kk + 2 * kr + 2):
                    for b in range(i + 1, i + 2 * kr + 2):
                        if ok[a, b]:
                            d2 = (rx[a, b] + i) ** 2 + (ry[a, b] + kk) ** 2
                            if d2 < best:
                                best = d2
                j = 3 * (i + 1) + (kk + 1)
                if best < 1e300:
                    out[j] -= best * inv2s_cells
                else:
                    out[j] += ll_miss
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _log_prior(qx, qy, qt, nx, ny, nt, sd):  # pragma: no cover - jit
    """Log of the Gaussian motion prior around the odometry prediction ``(nx, ny, nt)``,
    standard deviations ``sd`` along, across and in heading."""
    cn, sn = math.cos(nt), math.sin(nt)
    ex = qx - nx
    ey = qy - ny
    fwd = cn * ex + sn * ey
    side = -sn * ex + cn * ey
    et = (qt - nt + math.pi) % (2.0 * math.pi) - math.pi
    return -0.5 * ((fwd / sd[0]) ** 2 + (side / sd[1]) ** 2 + (et / sd[2]) ** 2)


@numba.njit(cache=True, nogil=True)
def _climb(pool, table, p, shift, x0, y0, inv_res, l_occ, mount, cx_, cy_, fx_, fy_, kr, inv2s, ll_miss,
           px, py, pth, nx, ny, nt, motion_sd, lstep, astep, iterations):  # pragma: no cover - jit
    """Hill climbing on ``log tau`` from ``(px, py, pth)`` (GMapping's ``ScanMatcher::optimize``):
    ``(x, y, theta, log tau, log-likelihood, hits)`` of the mode."""
    cur_ll, cur_hits = _evaluate(pool, table, p, shift, x0, y0, inv_res, l_occ, px, py, pth, mount,
                                 cx_, cy_, fx_, fy_, kr, inv2s, ll_miss, -math.inf)
    cur = cur_ll + _log_prior(px, py, pth, nx, ny, nt, motion_sd)
    ld = lstep
    ad = astep
    refinement = 0
    rounds = 0
    back = -1  # the move that would undo the last one (its pose scored below ``cur``)
    while refinement < iterations and rounds < 200:
        rounds += 1
        bx, by, bt = px, py, pth
        best = cur
        best_ll, best_hits = cur_ll, cur_hits
        chosen = -1
        for move in range(6):
            if move == back:
                continue
            cx, cy, ct = px, py, pth
            if move == 0:
                cx += ld
            elif move == 1:
                cx -= ld
            elif move == 2:
                cy += ld
            elif move == 3:
                cy -= ld
            elif move == 4:
                ct += ad
            else:
                ct -= ad
            prior = _log_prior(cx, cy, ct, nx, ny, nt, motion_sd)
            # a pose whose likelihood falls below ``best - prior`` cannot win: stop there
            ll, hits = _evaluate(pool, table, p, shift, x0, y0, inv_res, l_occ, cx, cy, ct, mount,
                                 cx_, cy_, fx_, fy_, kr, inv2s, ll_miss, best - prior)
            sc = ll + prior
            if hits >= 0 and sc > best:
                best = sc
                best_ll, best_hits = ll, hits
                bx, by, bt = cx, cy, ct
                chosen = move
        if best > cur:
            px, py, pth = bx, by, bt
            cur = best
            cur_ll, cur_hits = best_ll, best_hits
            back = chosen ^ 1  # moves come in opposite pairs (0, 1), (2, 3), (4, 5)
        else:
            ld *= 0.5
            ad *= 0.5
            refinement += 1
            back = -1
    return px, py, pth, cur, cur_ll, cur_hits


@numba.njit(cache=True, nogil=True)
def _known_beams(pool, table, p, shift, x0, y0, inv_res, bx, by, bth, mount, xs, ys):  # pragma: no cover - jit
    """How many of the beams (end points ``xs, ys`` in cell units, laser frame) end in a cell of
    particle ``p``'s map that has been observed (free or occupied) at base pose ``(bx, by, bth)``."""
    lx, ly, c, s = _laser_in_cells(bx, by, bth, mount, x0, y0, inv_res)
    known = 0
    for k in range(xs.shape[0]):
        col = int(math.floor(lx + c * xs[k] - s * ys[k]))
        row = int(math.floor(ly + s * xs[k] + c * ys[k]))
        if row >= 0 and col >= 0 and cell_value(pool, table, p, row, col, shift) != 0.0:
            known += 1
    return known


@numba.njit(cache=True, nogil=True)
def _wide_search(pool, table, p, shift, x0, y0, inv_res, l_occ, mount, cx_, cy_, fx_, fy_, kw, inv2s_w,
                 ll_miss_w, px, py, pth, radius, angle, step_xy, step_th):  # pragma: no cover - jit
    """The best pose of a grid ``(px, py, pth) + (i step_xy, j step_xy, k step_th)`` within
    ``radius`` and ``angle``, by the endpoint likelihood over the wider window ``kw`` (a
    blurred field, so that a grid step still scores near the optimum); no motion prior.
    A pose stops being scored once it cannot beat the best so far."""
    nxy = int(radius / step_xy + 1e-9)
    nth = int(angle / step_th + 1e-9)
    best = -math.inf
    bx, by, bt = px, py, pth
    for k in range(-nth, nth + 1):
        ct = pth + k * step_th
        for i in range(-nxy, nxy + 1):
            for j in range(-nxy, nxy + 1):
                cx = px + i * step_xy
                cy = py + j * step_xy
                ll, hits = _evaluate(pool, table, p, shift, x0, y0, inv_res, l_occ, cx, cy, ct, mount,
                                     cx_, cy_, fx_, fy_, kw, inv2s_w, ll_miss_w, best)
                if hits >= 0 and ll > best:
                    best = ll
                    bx, by, bt = cx, cy, ct
    return bx, by, bt


@numba.njit(cache=True, nogil=True)
def _propose(pool, table, shift, x0, y0, res, l_occ, mount, xs, ys, ux, uy, free_delta, kr,
             inv2s_ll, ll_miss, predicted, nominal, motion_sd, lstep, astep, iterations,
             min_hits, dxy, dth, normals, capture, kw, inv2s_w_ll, ll_miss_w, out_pose, out_loglik,
             out_matched, out_captured):  # pragma: no cover - jit
    """Scan-matched proposal and weight of every particle (steps 2 and 3 of the module doc).

    ``capture``: ``(radius, angle, step_xy, step_theta, below, known, log prior)`` of the wide
    capture (``radius <= 0``: none); ``out_captured`` is 1 where the search ran, 2 where its
    pose was taken."""
    n = predicted.shape[0]
    lat = np.empty((27, 3))
    lp = np.empty(27)
    inv_res = 1.0 / res
    inv2s = inv2s_ll * res * res
    inv2s_w = inv2s_w_ll * res * res
    cx_ = xs * inv_res
    cy_ = ys * inv_res
    fx_ = (xs - free_delta * ux) * inv_res
    fy_ = (ys - free_delta * uy) * inv_res
    cell_steps = abs(dxy * inv_res - 1.0) < 1e-9
    shifted = np.empty((3, 9))
    n_beams = xs.shape[0]
    wide_sd = np.array([capture[0], capture[0], capture[1]])
    for p in range(n):
        nx, ny, nt = nominal[p, 0], nominal[p, 1], nominal[p, 2]
        sd = motion_sd
        px, py, pth, cur, cur_ll, cur_hits = _climb(
            pool, table, p, shift, x0, y0, inv_res, l_occ, mount, cx_, cy_, fx_, fy_, kr, inv2s, ll_miss,
            predicted[p, 0], predicted[p, 1], predicted[p, 2], nx, ny, nt, motion_sd, lstep, astep, iterations)
        extra = 0.0
        out_captured[p] = 0
        if (capture[0] > 0.0 and cur_hits < capture[4] * n_beams
                and _known_beams(pool, table, p, shift, x0, y0, inv_res, px, py, pth, mount, cx_, cy_)
                >= capture[5] * n_beams):
            # the scan falls in mapped space but does not fit it: a wider capture
            out_captured[p] = 1
            wx, wy, wt = _wide_search(pool, table, p, shift, x0, y0, inv_res, l_occ, mount, cx_, cy_, fx_, fy_,
                                      kw, inv2s_w, ll_miss_w, px, py, pth, capture[0], capture[1],
                                      capture[2], capture[3])
            qx, qy, qt, q, q_ll, q_hits = _climb(
                pool, table, p, shift, x0, y0, inv_res, l_occ, mount, cx_, cy_, fx_, fy_, kr, inv2s, ll_miss,
                wx, wy, wt, nx, ny, nt, wide_sd, lstep, astep, iterations)
            # the motion model as a mixture: with probability ``capture[6]`` a gross error of
            # the width of the search window (normalized against the regular Gaussian)
            penalty = capture[6] + math.log(motion_sd[0] * motion_sd[1] * motion_sd[2]
                                            / (wide_sd[0] * wide_sd[1] * wide_sd[2]))
            if q_hits > cur_hits and q + penalty > cur:
                px, py, pth, cur, cur_ll, cur_hits = qx, qy, qt, q, q_ll, q_hits
                sd = wide_sd
                extra = penalty
                out_captured[p] = 2
        if cur_hits < min_hits:
            qx, qy, qt = predicted[p, 0], predicted[p, 1], predicted[p, 2]
            out_pose[p, 0] = qx
            out_pose[p, 1] = qy
            out_pose[p, 2] = qt
            ll, _ = _evaluate(pool, table, p, shift, x0, y0, inv_res, l_occ, qx, qy, qt, mount,
                              cx_, cy_, fx_, fy_, kr, inv2s, ll_miss, -math.inf)
            out_loglik[p] = ll
            out_matched[p] = False
            continue
        # tau(x) = p(z | m, x) p(x | x_prev, u) on the lattice around the mode
        j = 0
        top = -1e300
        if cell_steps:  # the lattice steps by one cell: 3 shifted evaluations of 9 poses each
            for m in range(-1, 2):
                _evaluate_shifted(pool, table, p, shift, x0, y0, inv_res, l_occ, px, py,
                                  pth + m * dth, mount, cx_, cy_, fx_, fy_, kr, inv2s, ll_miss, shifted[m + 1])
        for i in range(-1, 2):
            for k in range(-1, 2):
                for m in range(-1, 2):
                    qx = px + i * dxy
                    qy = py + k * dxy
                    qt = pth + m * dth
                    if i == 0 and k == 0 and m == 0:
                        ll = cur_ll  # the mode itself, scored by the climb
                    elif cell_steps:
                        ll = shifted[m + 1, 3 * (i + 1) + (k + 1)]
                    else:
                        ll, _ = _evaluate(pool, table, p, shift, x0, y0, inv_res, l_occ, qx, qy, qt,
                                          mount, cx_, cy_, fx_, fy_, kr, inv2s, ll_miss, -math.inf)
                    lat[j, 0] = i * dxy
                    lat[j, 1] = k * dxy
                    lat[j, 2] = m * dth
                    lp[j] = ll + _log_prior(qx, qy, qt, nx, ny, nt, sd)
                    if lp[j] > top:
                        top = lp[j]
                    j += 1
        eta = 0.0
        mu = np.zeros(3)
        for j in range(27):
            w = math.exp(lp[j] - top)
            lp[j] = w
            eta += w
            for a in range(3):
                mu[a] += w * lat[j, a]
        for a in range(3):
            mu[a] /= eta
        cov = np.zeros((3, 3))
        for j in range(27):
            for a in range(3):
                for b in range(3):
                    cov[a, b] += lp[j] * (lat[j, a] - mu[a]) * (lat[j, b] - mu[b])
        for a in range(3):
            for b in range(3):
                cov[a, b] /= eta
        cov[0, 0] += 1e-12
        cov[1, 1] += 1e-12
        cov[2, 2] += 1e-14
        chol = np.linalg.cholesky(cov)
        for a in range(3):
            v = mu[a]
            for b in range(a + 1):
                v += chol[a, b] * normals[p, b]
            mu[a] = v
        out_pose[p, 0] = px + mu[0]
        out_pose[p, 1] = py + mu[1]
        out_pose[p, 2] = (pth + mu[2] + math.pi) % (2.0 * math.pi) - math.pi
        out_loglik[p] = top + math.log(eta) + extra
        out_matched[p] = True


def _compose_rows(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise ``a_i @ b_i`` of ``(N, 3)`` poses ``x, y, theta`` (``b`` may be one ``(3,)`` pose)."""
    b = np.broadcast_to(b, a.shape)
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    out = np.empty_like(a)
    out[:, 0] = a[:, 0] + c * b[:, 0] - s * b[:, 1]
    out[:, 1] = a[:, 1] + s * b[:, 0] + c * b[:, 1]
    out[:, 2] = np.mod(a[:, 2] + b[:, 2] + math.pi, 2.0 * math.pi) - math.pi
    return out


_FREE_DELTA = math.sqrt(2.0)
"""How far (in cells) the free-space check steps back from an end point toward the sensor."""
# --------------------------------------------------------------------------- the filter
class RbpfSlam:
    """GMapping: grid SLAM by a Rao-Blackwellized particle filter (Grisetti et al. 2007).

    Implements :class:`~seeknav.slam.scan_slam.ScanSlam`; the algorithm is described in the
    module docstring (:mod:`seeknav.slam.rbpf`).

    Parameters
    ----------
    base_T_laser
        Pose of the laser in ``base_link``.
    options
        :class:`RbpfOptions`; defaults when ``None``.
    rng
        The only source of randomness (motion noise, proposal samples, resampling); the same
        seed and the same input give the same result.

    Notes
    -----
    The ``map`` frame is the ``odom`` frame of the first scan: the first scan's
    ``map_T_base`` is its ``odom_T_base``. Per filter step and particle the cost is one
    hill-climbing match (about 75 score evaluations of ``<= max_beams`` beams over a
    ``(2 kernel_size + 1)^2`` window; a candidate stops as soon as its partial score can no
    longer beat the best, since every beam's term is <= 0), the 27 lattice evaluations (with
    the default one-cell lattice step, 3 passes that read each beam's cells once for the 9
    shifts) and the ray tracing of the beams within the usable range.

    Examples
    --------
    >>> from seeknav.sensors import HOKUYO_URG04LX
    >>> slam = RbpfSlam(Pose2(), options=RbpfOptions(particles=5), rng=np.random.default_rng(1))
    >>> walls = np.full(HOKUYO_URG04LX.n_beams, 2.0)
    >>> slam.update(HOKUYO_URG04LX.scan(walls), Pose2(1.0, 0.0, 0.0))
    Pose2(x=1.0000, y=0.0000, theta=0.0000)
    >>> len(slam.trajectory()), bool(slam.grid().occupied_mask().any())
    (1, True)
    """

    def __init__(self, base_T_laser: Pose2, *, options: RbpfOptions | None = None,
                 rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.options = options or RbpfOptions()
        self.base_T_laser = base_T_laser
        self._rng = rng
        o = self.options
        n = o.particles
        self._maps = SharedTileMaps(count=n, resolution=o.resolution, tile_size=o.tile_size, model=o.model)
        self._poses = np.zeros((n, 3))
        self._logw = np.full(n, -math.log(n))
        self._acc = np.zeros(n)
        self._node_pose = np.zeros((1024, 3))
        self._node_parent = np.full(1024, -1, dtype=np.int64)
        self._n_nodes = 0
        self._nodes = np.zeros(n, dtype=np.int64)
        self._step_of_scan: list[int] = []
        self._offset_of_scan: list[tuple[float, float, float]] = []
        self._steps: list[RbpfStep] = []
        self._last_odom: Pose2 | None = None
        self._mount = np.array(base_T_laser.as_array())
        self._l_occ = logit(o.model.occupied_above)
        self._scans_without_beams = 0
        self._laser_odometry: LaserOdometry | None = None
        self._captures_tried = 0
        self._captures_taken = 0

    # ----------------------------------------------------------------- diagnostics
    @property
    def steps(self) -> tuple[RbpfStep, ...]:
        """One :class:`RbpfStep` per filter step taken so far (the first scan included)."""
        return tuple(self._steps)

    @property
    def scans_without_beams(self) -> int:
        """Scans that had no valid reading: attached by odometry, not filtered."""
        return self._scans_without_beams

    @property
    def stats(self) -> dict:
        """What the run did, for a report: filter steps, resamplings, scans without a valid beam,
        the motion input (``"laser odometry"`` or ``"wheel odometry"``) and, with the laser
        odometry, the scan matches that failed and fell back on the wheel increment."""
        out = {"filter_steps": len(self._steps), "resamplings": int(sum(s.resampled for s in self._steps)),
               "scans_without_beams": self._scans_without_beams,
               "motion_input": "laser odometry" if self.options.laser_odometry else "wheel odometry"}
        out["captures_tried"] = self._captures_tried
        out["captures_taken"] = self._captures_taken
        if self._laser_odometry is not None:
            out["laser_odometry_fallbacks"] = self._laser_odometry.failures
        return out

    def memory(self) -> TileMemory:
        """Tiles and bytes of the particles' shared maps (see :mod:`seeknav.slam.rbpf_map`)."""
        return self._maps.memory()

    def weights(self) -> NDArray[np.float64]:
        """``(N,)`` normalized particle weights."""
        w = np.exp(self._logw - self._logw.max())
        return w / w.sum()

    def particle_poses(self) -> list[Pose2]:
        """``map_T_base`` of every particle at the last filter step."""
        return [Pose2.from_array(p) for p in self._poses]

    # ----------------------------------------------------------------- ScanSlam
    def update(self, scan: LaserScan, odom_T_base: Pose2) -> Pose2:
        """Add one scan with the odometry pose at its time; returns its ``map_T_base``.

        Parameters
        ----------
        scan
            The scan, in the laser frame; NaN, 0, ``inf`` and out-of-range readings are
            handled as :class:`~seeknav.sensors.laser.LaserScan` masks them.
        odom_T_base
            Odometry pose of ``base_link`` at the scan's time (the wheel odometry; with
            ``laser_odometry`` it is the laser odometry's initial guess and fallback).
        """
        index = len(self._step_of_scan)
        o = self.options
        if o.laser_odometry:
            if self._laser_odometry is None:
                self._laser_odometry = LaserOdometry(base_T_laser=self.base_T_laser, start=odom_T_base)
            odom_T_base = self._laser_odometry.update(scan, odom_T_base).odom_T_base
        match_pts, match_dirs, trace_pts, trace_hit = self._beams(scan)
        if self._last_odom is None:
            if trace_pts.shape[0] == 0 or match_pts.shape[0] == 0:
                return self._attach(odom_T_base, odom_T_base, first=True)
            self._start(index, odom_T_base, trace_pts, trace_hit)
            return self._attach(odom_T_base, odom_T_base)
        u = self._last_odom.between(odom_T_base)
        moved = math.hypot(u.x, u.y) >= o.linear_update or abs(u.theta) >= o.angular_update
        if not moved or match_pts.shape[0] == 0:
            if match_pts.shape[0] == 0:
                self._scans_without_beams += 1
                return self._attach(odom_T_base, self._last_odom)
            return self._attach(odom_T_base, self._last_odom, refine=(match_pts, match_dirs) if o.refine_skipped else None)
        self._step(index, u, match_pts, match_dirs, trace_pts, trace_hit)
        self._last_odom = odom_T_base
        return self._attach(odom_T_base, odom_T_base)

    def trajectory(self) -> list[Pose2]:
        """``map_T_base`` of every scan given so far, along the best particle's path."""
        if not self._step_of_scan:
            return []
        path = self._best_path()
        steps = np.asarray(self._step_of_scan)
        offsets = np.asarray(self._offset_of_scan, dtype=np.float64).reshape(-1, 3)
        # scans before the first filter step (no valid beam yet) are left at their odometry
        out = np.where((steps >= 0)[:, None], _compose_rows(path[np.maximum(steps, 0)], offsets), offsets)
        return [Pose2(x, y, t) for x, y, t in out]

    def grid(self) -> OccupancyGrid:
        """The best particle's occupancy grid."""
        return self._maps.grid(self._best())

    # ----------------------------------------------------------------- internals
    def _beams(self, scan: LaserScan):
        """Matching beams (strided, usable range) and tracing beams of a scan, laser frame."""
        o = self.options
        valid = scan.valid_mask()
        no_return = scan.no_return_mask()
        r = scan.ranges
        a = scan.angles
        usable = o.usable_range(scan.range_max)
        clear = min(scan.range_max, 10.0) if o.max_clear_range is None else o.max_clear_range
        with np.errstate(invalid="ignore"):
            hit = valid & (r < usable)
            far = valid & ~hit
        idx = np.flatnonzero(hit)
        if idx.size > o.max_beams:
            idx = idx[np.round(np.linspace(0, idx.size - 1, o.max_beams)).astype(np.int64)]
        dirs = np.column_stack((np.cos(a[idx]), np.sin(a[idx])))
        match_pts = dirs * r[idx, None]
        use = hit | far | (no_return & (clear > 0))
        tr = np.where(hit, r, np.where(far, np.minimum(usable, clear), clear))[use]
        ta = a[use]
        trace_pts = np.column_stack((tr * np.cos(ta), tr * np.sin(ta)))
        return match_pts, dirs, trace_pts, hit[use]

    def _laser_poses(self) -> NDArray[np.float64]:
        return _compose_rows(self._poses, self._mount)

    def _add_nodes(self) -> None:
        n = self._poses.shape[0]
        need = self._n_nodes + n
        if need > self._node_pose.shape[0]:
            cap = max(2 * self._node_pose.shape[0], need)
            self._node_pose = np.resize(self._node_pose, (cap, 3))
            self._node_parent = np.resize(self._node_parent, cap)
        ids = np.arange(self._n_nodes, need)
        self._node_pose[ids] = self._poses
        self._node_parent[ids] = self._nodes if self._n_nodes else -1
        self._nodes = ids
        self._n_nodes = need

    def _start(self, index: int, odom_T_base: Pose2, trace_pts, trace_hit) -> None:
        self._poses[:] = odom_T_base.as_array()
        self._maps.integrate(self._laser_poses(), trace_pts, trace_hit)
        self._maps.resample(np.zeros(self._poses.shape[0], dtype=np.int64))  # one map, shared
        self._add_nodes()
        self._last_odom = odom_T_base
        self._steps.append(RbpfStep(index, float(self._poses.shape[0]), False, 0))

    def _step(self, index: int, u: Pose2, match_pts, match_dirs, trace_pts, trace_hit) -> None:
        o = self.options
        n = o.particles
        rng = self._rng
        motion = self._motion_sd(u)
        nominal = _compose_rows(self._poses, u.as_array())
        noisy_u = u.as_array() + rng.standard_normal((n, 3)) * motion
        predicted = _compose_rows(self._poses, noisy_u)
        normals = rng.standard_normal((n, 3))
        out_pose, loglik, matched = self._propose(self._maps.table, predicted, nominal, motion, normals,
                                                  match_pts, match_dirs, capture=True)
        gain = o.likelihood_gain * loglik
        self._poses = out_pose
        self._acc = self._acc + gain
        logw = self._logw + gain
        logw -= logw.max()
        w = np.exp(logw)
        w /= w.sum()
        self._logw = np.log(np.maximum(w, 1e-300))
        neff = float(1.0 / np.sum(w**2))
        resampled = neff < o.resample_threshold * n
        if resampled:
            idx = low_variance_resample(w, rng=rng)
            self._poses = self._poses[idx]
            self._acc = self._acc[idx]
            self._nodes = self._nodes[idx]
            self._maps.resample(idx)
            self._logw = np.full(n, -math.log(n))
        self._maps.integrate(self._laser_poses(), trace_pts, trace_hit)
        self._add_nodes()
        self._steps.append(RbpfStep(index, neff, bool(resampled), int(matched.sum())))

    def _attach(self, odom_T_base: Pose2, step_odom: Pose2, *, first: bool = False, refine=None) -> Pose2:
        """Record the scan as the last step's pose composed with the odometry since then; with
        ``refine`` (its matching beams) that pose is refined by a match against the best
        particle's map first (the scan is not traced into any map)."""
        offset = step_odom.between(odom_T_base)
        if first or self._last_odom is None:
            self._step_of_scan.append(-1)
            self._offset_of_scan.append(tuple(odom_T_base.as_array()))
            return odom_T_base
        best = self._best()
        base = Pose2.from_array(self._poses[best])
        if refine is not None:
            offset = base.between(self._refine(best, base @ offset, offset, *refine))
        self._step_of_scan.append(len(self._steps) - 1)
        self._offset_of_scan.append(tuple(offset.as_array()))
        return base @ offset

    def _refine(self, particle: int, predicted: Pose2, u: Pose2, match_pts, match_dirs) -> Pose2:
        """The scan-matched pose of a scan that the motion thresholds leave unfiltered: the
        proposal's mean (its mode's neighbourhood, no sample drawn) on one particle's map,
        with the odometry since the last step as the prior; the prediction when the scan
        does not match."""
        pred = np.array([predicted.as_array()])
        out_pose, _, matched = self._propose(self._maps.table[particle:particle + 1], pred, pred.copy(),
                                             self._motion_sd(u), np.zeros((1, 3)), match_pts, match_dirs)
        return Pose2.from_array(out_pose[0]) if matched[0] else predicted

    def _motion_sd(self, u: Pose2) -> NDArray[np.float64]:
        """Standard deviations ``(x, y, theta)`` of the odometry increment ``u`` (the motion model)."""
        o = self.options
        dist, rot = math.hypot(u.x, u.y), abs(u.theta)
        sd_xy = o.trans_noise_per_trans * dist + o.trans_noise_per_rot * rot
        return np.array([sd_xy, sd_xy, o.rot_noise_per_trans * dist + o.rot_noise_per_rot * rot])

    def _propose(self, tables, predicted, nominal, motion, normals, match_pts, match_dirs, *, capture=False):
        """The scan-matched proposal (:func:`_propose`) of each row of ``predicted`` on the maps of
        ``tables`` (one per row): ``(poses, log-likelihoods, matched)``."""
        o = self.options
        n = predicted.shape[0]
        out_pose, loglik, matched = np.empty((n, 3)), np.empty(n), np.zeros(n, dtype=np.bool_)
        captured = np.zeros(n, dtype=np.int8)
        maps = self._maps
        res = o.resolution
        capture = np.array([o.capture_radius if capture else 0.0, o.capture_angle, o.capture_step_xy,
                            o.capture_step_theta, o.capture_below, o.capture_known,
                            math.log(o.capture_prior)])
        sigma_w = o.likelihood_sigma * (o.capture_kernel + 1) / (o.kernel_size + 1)
        _propose(
            maps.pool, tables, maps.shift, maps.origin[0], maps.origin[1], res, self._l_occ, self._mount,
            np.ascontiguousarray(match_pts[:, 0]), np.ascontiguousarray(match_pts[:, 1]),
            np.ascontiguousarray(match_dirs[:, 0]), np.ascontiguousarray(match_dirs[:, 1]),
            _FREE_DELTA * res, o.kernel_size, 0.5 / o.likelihood_sigma**2,
            -0.5 * ((o.kernel_size + 1) * res / o.likelihood_sigma) ** 2,
            predicted, nominal, np.maximum(motion, [0.01, 0.01, 0.005]), o.linear_step, o.angular_step,
            o.match_iterations, max(1, int(math.ceil(o.min_match_fraction * match_pts.shape[0]))),
            o.proposal_step_xy or res, o.proposal_step_theta, normals, capture, o.capture_kernel,
            0.5 / sigma_w**2, -0.5 * ((o.capture_kernel + 1) * res / sigma_w) ** 2,
            out_pose, loglik, matched, captured,
        )
        self._captures_tried += int(np.count_nonzero(captured))
        self._captures_taken += int(np.count_nonzero(captured == 2))
        return out_pose, loglik, matched

    def _best(self) -> int:
        return int(np.argmax(self._acc))

    def _best_path(self) -> NDArray[np.float64]:
        """``(steps, 3)`` poses of the best particle at every filter step."""
        node = int(self._nodes[self._best()])
        chain = []
        while node >= 0:
            chain.append(node)
            node = int(self._node_parent[node])
        return self._node_pose[np.asarray(chain[::-1], dtype=np.int64)]
