"""EKF-SLAM: the robot pose and point landmarks in one extended Kalman filter.

The state is ``x = [x_r, y_r, theta_r, m1_x, m1_y, ..., mn_x, mn_y]`` in the ``map`` frame (REP 105)
with its full covariance ``P`` (Smith, Self and Cheeseman 1990; Durrant-Whyte and Bailey 2006;
Thrun, Burgard and Fox, *Probabilistic Robotics*, 2005, ch. 10). The filter has a small fixed
lifecycle:

- :meth:`EkfSlam.predict` moves the pose by a motion increment through a :class:`MotionModel`:
  :class:`OdometryMotionModel` (a wheeled robot: the ``Pose2`` between consecutive odometry
  poses) or :class:`WalkMotionModel` (a humanoid: walk steps with a per-step error and an
  optional calibrated heading drift);
- :meth:`EkfSlam.update` associates range-bearing observations (:class:`RangeBearing`, in
  ``base_link``) with landmarks, corrects the state with the associated ones and initializes
  landmarks from the new ones, and says which was which in an :class:`UpdateResult`;
- :meth:`EkfSlam.retire` removes a landmark (marginalizes it out), so that the landmarks of one
  stretch of a mission can differ from those of the next (dynamic landmarks).

Data association is individual compatibility (Mahalanobis gating on the chi-square quantile)
with greedy nearest neighbour, or joint compatibility branch and bound (JCBB; Neira and Tardos,
"Data association in stochastic mapping using the joint compatibility test", IEEE Trans. Robotics
and Automation 17(6), 2001). An observation that carries a label (the name of a recognized object)
is only ever paired with a landmark of the same label or an unlabelled one, and a label already in
the map names that one landmark.

The models are plain functions with analytic Jacobians (:func:`compose_jacobians`,
:func:`range_bearing`, :func:`landmark_from_range_bearing`) so they can be tested and reused.

References
----------
R. Smith, M. Self, P. Cheeseman, "Estimating uncertain spatial relationships in robotics", 1990.
J. Neira, J. D. Tardos, "Data association in stochastic mapping using the joint compatibility
test", IEEE Trans. Robotics and Automation 17(6):890-897, 2001.
S. Thrun, W. Burgard, D. Fox, *Probabilistic Robotics*, MIT Press, 2005, sections 5.4 and 10.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2

from seeknav.errors import BadInput
from seeknav.geometry import Pose2, wrap_angle
from seeknav.slam.errors import UnknownLandmark
from seeknav.slam.observation import RangeBearing

__all__ = [
    "EkfSlam",
    "EkfSnapshot",
    "MotionModel",
    "OdometryMotionModel",
    "WalkMotionModel",
    "LandmarkEstimate",
    "Association",
    "NewLandmark",
    "Rejection",
    "RejectReason",
    "UpdateResult",
    "RangeBearing",
    "compose_jacobians",
    "range_bearing",
    "landmark_from_range_bearing",
]

RejectReason = Literal["ambiguous", "label_outside_gate", "not_initialized", "excluded_by_joint_test"]
"""Why an observation was neither associated nor made a landmark:

- ``ambiguous``: it is not compatible with a landmark, yet too close to one (inside the
  new-landmark threshold) to be a different one, or its compatible landmark went to another
  observation;
- ``label_outside_gate``: its label names a landmark of the map, but the two are not compatible;
- ``not_initialized``: it is new, but the filter's ``new_landmarks`` policy does not create it;
- ``excluded_by_joint_test``: JCBB left it out of the jointly compatible hypothesis although it
  was individually compatible with a landmark.
"""


# ----------------------------------------------------------------------------------- the models
def compose_jacobians(pose: ArrayLike, increment: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Pose composition ``pose (+) increment`` and its Jacobians.

    Parameters
    ----------
    pose
        ``[x, y, theta]`` of ``map_T_base`` (m, m, rad).
    increment
        ``[dx, dy, dtheta]``: the motion in the robot's frame at ``pose`` (``base_T_base'``).

    Returns
    -------
    new_pose : ndarray, shape (3,)
        ``(Pose2(pose) @ Pose2(increment)).as_array()`` (heading wrapped).
    F_pose : ndarray, shape (3, 3)
        Jacobian with respect to ``pose``.
    F_increment : ndarray, shape (3, 3)
        Jacobian with respect to ``increment``.
    """
    p = np.asarray(pose, dtype=float).reshape(3)
    u = np.asarray(increment, dtype=float).reshape(3)
    new = (Pose2.from_array(p) @ Pose2.from_array(u)).as_array()
    c, s = math.cos(p[2]), math.sin(p[2])
    F_pose = np.array([[1.0, 0.0, -s * u[0] - c * u[1]], [0.0, 1.0, c * u[0] - s * u[1]], [0.0, 0.0, 1.0]])
    F_inc = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return new, F_pose, F_inc


def range_bearing(pose: ArrayLike, landmark: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """The range-bearing observation model ``z = h(pose, landmark)`` and its Jacobians.

    ``range = |m - t|``, ``bearing = atan2(m_y - y, m_x - x) - theta`` (wrapped), with the
    landmark ``m`` in ``map`` and the observation in ``base_link``.

    Parameters
    ----------
    pose
        ``[x, y, theta]`` of ``map_T_base``.
    landmark
        ``[m_x, m_y]`` in ``map``, metres.

    Returns
    -------
    z : ndarray, shape (2,)
        ``[range, bearing]``.
    H_pose : ndarray, shape (2, 3)
    H_landmark : ndarray, shape (2, 2)

    Raises
    ------
    BadInput
        When the landmark coincides with the robot (the bearing is undefined).
    """
    p = np.asarray(pose, dtype=float).reshape(3)
    m = np.asarray(landmark, dtype=float).reshape(2)
    dx, dy = m[0] - p[0], m[1] - p[1]
    q = dx * dx + dy * dy
    if q < 1e-18:
        raise BadInput("a landmark at the robot's position has no bearing", field="landmark")
    r = math.sqrt(q)
    z = np.array([r, wrap_angle(math.atan2(dy, dx) - p[2])])
    H_pose = np.array([[-dx / r, -dy / r, 0.0], [dy / q, -dx / q, -1.0]])
    H_lm = np.array([[dx / r, dy / r], [-dy / q, dx / q]])
    return z, H_pose, H_lm


def landmark_from_range_bearing(pose: ArrayLike, z: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """The inverse observation model: the landmark a range-bearing ``z`` from ``pose`` sees.

    ``m = t + range * [cos(theta + bearing), sin(theta + bearing)]``.

    Returns
    -------
    landmark : ndarray, shape (2,)
        In ``map``, metres.
    G_pose : ndarray, shape (2, 3)
        Jacobian with respect to the pose.
    G_z : ndarray, shape (2, 2)
        Jacobian with respect to ``[range, bearing]``.
    """
    p = np.asarray(pose, dtype=float).reshape(3)
    r, b = np.asarray(z, dtype=float).reshape(2)
    a = p[2] + b
    c, s = math.cos(a), math.sin(a)
    m = np.array([p[0] + r * c, p[1] + r * s])
    G_pose = np.array([[1.0, 0.0, -r * s], [0.0, 1.0, r * c]])
    G_z = np.array([[c, -r * s], [s, r * c]])
    return m, G_pose, G_z


class MotionModel(Protocol):
    """How a motion increment moves the pose and how uncertain that is.

    ``propagate(pose, increment)`` returns the new ``(3,)`` pose, the ``(3, 3)`` Jacobian with
    respect to the pose and the ``(3, 3)`` process noise covariance in pose coordinates.
    """

    def propagate(self, pose: NDArray[np.float64], increment: Pose2) -> tuple[NDArray, NDArray, NDArray]:
        ...


@dataclass(frozen=True, slots=True)
class OdometryMotionModel:
    """The wheeled robot: the measured increment ``u = odom_T_prev.between(odom_T_now)``.

    The error of ``u`` is zero-mean Gaussian in the increment's own frame with independent
    components whose *variances* grow linearly with the distance ``d = |(dx, dy)|`` and the
    turn ``|dtheta|`` (a random walk in path length, after the odometry motion model of Thrun et
    al., 2005, 5.4, written so that predicting over one increment or over its halves gives the
    same covariance to first order)::

        var_x     = translation_var_per_m * d + translation_var_per_rad * |dtheta| + floor
        var_y     = lateral_var_per_m * d + floor
        var_theta = rotation_var_per_m * d + rotation_var_per_rad * |dtheta| + floor_theta

    Parameters
    ----------
    translation_var_per_m, translation_var_per_rad
        m^2 per metre travelled and per radian turned.
    lateral_var_per_m
        m^2 of sideways slip per metre travelled.
    rotation_var_per_m, rotation_var_per_rad
        rad^2 per metre travelled and per radian turned.
    floor
        ``(m^2, rad^2)`` added to every prediction (keeps the covariance positive definite).
    """

    translation_var_per_m: float = 0.02**2
    translation_var_per_rad: float = 0.005**2
    lateral_var_per_m: float = 0.01**2
    rotation_var_per_m: float = math.radians(2.0) ** 2
    rotation_var_per_rad: float = math.radians(3.0) ** 2
    floor: tuple[float, float] = (1e-10, 1e-10)

    @classmethod
    def from_velocity_noise(
        cls, alphas: tuple[float, float, float, float], *, sample_period: float, speed: float, turn_rate: float,
    ) -> "OdometryMotionModel":
        """The model that matches encoders with white speed errors, at a nominal speed and turn rate.

        Wheel encoders sampled every ``sample_period`` seconds whose measured speeds have
        independent errors ``sigma_v = a1 |v| + a2 |w|`` and ``sigma_w = a3 |v| + a4 |w|`` (the
        velocity form of the odometry noise, Thrun et al. 2005, 5.3) accumulate, over ``t``
        seconds at a constant ``(v, w)``, a distance error of variance ``t h sigma_v^2`` and a
        heading error of variance ``t h sigma_w^2`` (``h = sample_period``). Driving straight at
        ``speed`` (``t = d / speed``) and turning in place at ``turn_rate`` (``t = |dtheta| /
        turn_rate``) this is the linear-in-path model of this class with::

            translation_var_per_m  = h a1^2 speed      rotation_var_per_m  = h a3^2 speed
            translation_var_per_rad = h a2^2 turn_rate  rotation_var_per_rad = h a4^2 turn_rate

        The sideways error that the heading error makes *inside* one increment of length ``d``
        (variance ``rotation_var_per_m d^3 / 3``) is left at zero: predict with short increments
        (odometry read at the laser's rate), and the filter carries the heading error from one
        increment to the next through its Jacobian. The match is exact for motions that drive
        straight at ``speed`` or turn in place at ``turn_rate``; slower motion makes the model
        conservative.

        Examples
        --------
        >>> m = OdometryMotionModel.from_velocity_noise((0.03, 0.005, 0.02, 0.03), sample_period=0.02,
        ...                                             speed=0.25, turn_rate=0.75)
        >>> round(math.sqrt(m.translation_var_per_m), 5)  # m per sqrt(metre)
        0.00212
        """
        a1, a2, a3, a4 = (float(a) for a in alphas)
        h = float(sample_period)
        for name, value in (("sample_period", h), ("speed", speed), ("turn_rate", turn_rate)):
            if not (math.isfinite(value) and value > 0):
                raise BadInput(f"{name} must be finite and > 0, got {value}", field=name)
        if not all(math.isfinite(a) and a >= 0 for a in (a1, a2, a3, a4)):
            raise BadInput(f"alphas must be finite and >= 0, got {alphas}", field="alphas")
        return cls(
            translation_var_per_m=h * a1 * a1 * speed,
            translation_var_per_rad=h * a2 * a2 * turn_rate,
            lateral_var_per_m=0.0,
            rotation_var_per_m=h * a3 * a3 * speed,
            rotation_var_per_rad=h * a4 * a4 * turn_rate,
        )

    def propagate(self, pose: NDArray[np.float64], increment: Pose2) -> tuple[NDArray, NDArray, NDArray]:
        u = increment.as_array()
        new, F_pose, F_inc = compose_jacobians(pose, u)
        d, turn = math.hypot(u[0], u[1]), abs(u[2])
        Qu = np.diag([
            self.translation_var_per_m * d + self.translation_var_per_rad * turn + self.floor[0],
            self.lateral_var_per_m * d + self.floor[0],
            self.rotation_var_per_m * d + self.rotation_var_per_rad * turn + self.floor[1],
        ])
        return new, F_pose, F_inc @ Qu @ F_inc.T


@dataclass(frozen=True, slots=True)
class WalkMotionModel:
    """The humanoid walk: a sequence of steps, each with its own error.

    A walk step ``u`` (the displacement of ``base_link`` that the walk engine reports, in the
    frame of the robot at the step's start) moves the pose to ``pose (+) u'`` with
    ``u' = (dx, dy, dtheta + heading_drift_per_m * |(dx, dy)|)``: a NAO's walk turns by a
    systematic amount per metre walked, which a calibration measures. The step's error is
    zero-mean Gaussian in the step's frame, independent between steps: ``step_sigma`` for every
    step (the reported step's own error and the turn's error), plus ``walk_sigma`` in translation
    for a step that walks (at least ``min_step_length``; a shorter one is a turn in place).

    Parameters
    ----------
    step_sigma
        ``(sigma_x, sigma_y, sigma_theta)`` of every step, metres and radians.
    walk_sigma
        ``(sigma_x, sigma_y)`` added to a walking step, metres.
    heading_drift_per_m
        Calibrated systematic heading change, radians per metre walked (counter-clockwise > 0).
    min_step_length
        Metres per step; a shorter step is a turn in place, without ``walk_sigma``.

    Notes
    -----
    :meth:`propagate` takes ``steps``, the number of steps (or the fraction of one) that the
    increment spans: the variances scale with it, so that a step reported in pieces (odometry
    read between laser scans) accumulates one step's covariance over the step.
    """

    step_sigma: tuple[float, float, float] = (0.001, 0.001, math.radians(1.0))
    walk_sigma: tuple[float, float] = (0.005, 0.004)
    heading_drift_per_m: float = 0.0
    min_step_length: float = 0.01

    def propagate(
        self, pose: NDArray[np.float64], increment: Pose2, *, steps: float = 1.0
    ) -> tuple[NDArray, NDArray, NDArray]:
        if not (math.isfinite(steps) and steps >= 0):
            raise BadInput(f"steps must be finite and >= 0, got {steps}", field="steps")
        u = increment.as_array()
        walked = math.hypot(u[0], u[1])
        u[2] += self.heading_drift_per_m * walked
        new, F_pose, F_inc = compose_jacobians(pose, u)
        sx, sy, st = self.step_sigma
        wx, wy = self.walk_sigma
        walking = walked >= self.min_step_length * steps
        var = np.array([sx * sx + walking * wx * wx, sy * sy + walking * wy * wy, st * st])
        Qu = np.diag(steps * var + 1e-12)
        return new, F_pose, F_inc @ Qu @ F_inc.T


# ----------------------------------------------------------------------------------- results
@dataclass(frozen=True, slots=True, eq=False)
class LandmarkEstimate:
    """One landmark as the filter knows it.

    Attributes
    ----------
    id
        The filter's id of the landmark, unique over the filter's life (never reused).
    position
        ``(2,)`` estimate in ``map``, metres.
    covariance
        ``(2, 2)`` marginal covariance, m^2.
    label
        The recognized identity, or ``None``.
    observations
        How many observations built it (the initializing one included).
    """

    id: int
    position: NDArray[np.float64]
    covariance: NDArray[np.float64]
    label: str | None
    observations: int


@dataclass(frozen=True, slots=True)
class Association:
    """Observation ``observation`` (its index in the update's list) was paired with a landmark."""

    observation: int
    landmark_id: int
    mahalanobis2: float
    """Squared Mahalanobis distance of the innovation, before the update."""


@dataclass(frozen=True, slots=True)
class NewLandmark:
    """Observation ``observation`` initialized the landmark ``landmark_id``."""

    observation: int
    landmark_id: int


@dataclass(frozen=True, slots=True)
class Rejection:
    """Observation ``observation`` was left unused, for ``reason``."""

    observation: int
    reason: RejectReason
    landmark_id: int | None = None
    """The landmark it came closest to (or whose label it carries), when there is one."""
    mahalanobis2: float | None = None


@dataclass(frozen=True, slots=True)
class UpdateResult:
    """What :meth:`EkfSlam.update` did with each observation; every index is in exactly one list."""

    associated: tuple[Association, ...]
    new: tuple[NewLandmark, ...]
    rejected: tuple[Rejection, ...]
    joint_nis: float
    """Normalized innovation squared of all associated observations together (0 when none)."""

    @property
    def n_observations(self) -> int:
        return len(self.associated) + len(self.new) + len(self.rejected)

    def landmark_of(self, observation: int) -> int | None:
        """The landmark an observation was associated with or created, else ``None``."""
        for a in self.associated:
            if a.observation == observation:
                return a.landmark_id
        for n in self.new:
            if n.observation == observation:
                return n.landmark_id
        return None


@dataclass(frozen=True, slots=True, eq=False)
class EkfSnapshot:
    """The whole state of an :class:`EkfSlam`: mean, covariance and landmark bookkeeping.

    ``mean`` is ``[x, y, theta, l0x, l0y, ...]`` (``3 + 2n``), ``covariance`` its square
    covariance; ``ids``, ``labels`` and ``counts`` describe the ``n`` active landmarks in state
    order; ``next_id`` is the id the next landmark gets; ``retired`` the retired landmarks.
    """

    mean: NDArray[np.float64]
    covariance: NDArray[np.float64]
    ids: tuple[int, ...]
    labels: tuple[str | None, ...]
    counts: tuple[int, ...]
    next_id: int
    retired: tuple[LandmarkEstimate, ...] = ()


# ----------------------------------------------------------------------------------- the filter
@dataclass(frozen=True, slots=True)
class _Pair:
    obs: int
    slot: int  # position of the landmark in the state (0-based landmark index)
    nu: NDArray[np.float64]
    H: NDArray[np.float64]  # (2, N)
    d2: float


class EkfSlam:
    """EKF-SLAM of the robot pose and point landmarks, in the ``map`` frame.

    Parameters
    ----------
    motion
        The motion model that :meth:`predict` uses.
    initial_pose
        ``map_T_base`` at the start; the map frame is usually defined by it.
    initial_covariance
        ``(3, 3)`` covariance of the initial pose; zeros (the start defines the map) by default.
    association
        ``"nn"``: individual compatibility and greedy nearest neighbour; ``"jcbb"``: joint
        compatibility branch and bound.
    gate_probability
        Probability mass of the chi-square gate (2 degrees of freedom per observation, ``2k`` for
        ``k`` observations in JCBB's joint test).
    new_landmark_probability
        An observation whose squared Mahalanobis distance to every landmark exceeds this quantile
        is a new landmark; one between the gate and this threshold is rejected as ambiguous.
    new_landmarks
        Which new observations become landmarks: ``"any"``, ``"labelled"`` (only recognized
        objects, the landmark mission's rule) or ``"none"``.
    jcbb_max_nodes
        Bound on the nodes the JCBB search visits; the best hypothesis found by then is used.

    Examples
    --------
    >>> ekf = EkfSlam(OdometryMotionModel())
    >>> z = RangeBearing.from_sigmas(2.0, 0.0, range_sigma=0.05, bearing_sigma=0.02, label="door")
    >>> [n.landmark_id for n in ekf.update([z]).new]
    [0]
    >>> ekf.predict(Pose2(0.5, 0.0, 0.0))
    >>> r = ekf.update([RangeBearing.from_sigmas(1.5, 0.0, range_sigma=0.05, bearing_sigma=0.02)])
    >>> [(a.observation, a.landmark_id) for a in r.associated]
    [(0, 0)]
    """

    def __init__(
        self,
        motion: MotionModel,
        *,
        initial_pose: Pose2 = Pose2(),
        initial_covariance: ArrayLike | None = None,
        association: Literal["nn", "jcbb"] = "nn",
        gate_probability: float = 0.99,
        new_landmark_probability: float = 0.9999,
        new_landmarks: Literal["any", "labelled", "none"] = "any",
        jcbb_max_nodes: int = 20000,
    ) -> None:
        if association not in ("nn", "jcbb"):
            raise BadInput(f"association must be 'nn' or 'jcbb', got {association!r}", field="association")
        if new_landmarks not in ("any", "labelled", "none"):
            raise BadInput(f"new_landmarks must be 'any', 'labelled' or 'none', got {new_landmarks!r}",
                           field="new_landmarks")
        if not 0.0 < gate_probability <= new_landmark_probability < 1.0:
            raise BadInput("need 0 < gate_probability <= new_landmark_probability < 1", field="gate_probability")
        self.motion = motion
        self.association = association
        self.gate_probability = gate_probability
        self.new_landmark_probability = new_landmark_probability
        self.new_landmarks = new_landmarks
        self.jcbb_max_nodes = int(jcbb_max_nodes)
        self._gate = float(chi2.ppf(gate_probability, 2))
        self._new_gate = float(chi2.ppf(new_landmark_probability, 2))
        self._x = initial_pose.as_array()
        P0 = np.zeros((3, 3)) if initial_covariance is None else np.array(initial_covariance, dtype=float)
        if P0.shape != (3, 3) or not np.all(np.isfinite(P0)):
            raise BadInput(f"initial_covariance must be a finite (3, 3) array, got {P0.shape}",
                           field="initial_covariance")
        self._P = 0.5 * (P0 + P0.T)
        self._ids: list[int] = []
        self._labels: list[str | None] = []
        self._counts: list[int] = []
        self._next_id = 0
        self._retired: list[LandmarkEstimate] = []

    # ------------------------------------------------------------------------- read access
    @property
    def pose(self) -> Pose2:
        """The estimated ``map_T_base``."""
        return Pose2.from_array(self._x[:3])

    @property
    def pose_covariance(self) -> NDArray[np.float64]:
        """``(3, 3)`` covariance of ``[x, y, theta]``."""
        return self._P[:3, :3].copy()

    @property
    def mean(self) -> NDArray[np.float64]:
        """A copy of the state vector ``(3 + 2n,)``; landmark ``k`` of :attr:`landmarks` at ``3 + 2k``."""
        return self._x.copy()

    @property
    def covariance(self) -> NDArray[np.float64]:
        """A copy of the ``(3 + 2n, 3 + 2n)`` state covariance."""
        return self._P.copy()

    @property
    def n_landmarks(self) -> int:
        return len(self._ids)

    @property
    def landmarks(self) -> tuple[LandmarkEstimate, ...]:
        """The active landmarks, in state order."""
        return tuple(self._estimate(k) for k in range(len(self._ids)))

    @property
    def retired(self) -> tuple[LandmarkEstimate, ...]:
        """The retired landmarks as they were when retired, oldest first."""
        return tuple(self._retired)

    def landmark(self, landmark_id: int) -> LandmarkEstimate:
        """The active landmark with this id; raises :class:`UnknownLandmark` otherwise."""
        return self._estimate(self._slot(landmark_id))

    def find(self, label: str) -> LandmarkEstimate | None:
        """The active landmark labelled ``label``, or ``None``."""
        for k, lab in enumerate(self._labels):
            if lab == label:
                return self._estimate(k)
        return None

    def predict_observation(self, landmark_id: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Expected ``[range, bearing]`` of a landmark from the current pose and its ``(2, 2)``
        covariance (without observation noise)."""
        k = self._slot(landmark_id)
        z, H = self._h(k)
        return z, H @ self._P @ H.T

    # ------------------------------------------------------------------------- lifecycle
    def predict(self, increment: Pose2, *, steps: float | None = None) -> None:
        """Move the pose by a motion increment (``base_T_base'``) through the motion model.

        Parameters
        ----------
        increment
            For :class:`OdometryMotionModel` the odometry increment
            ``odom_T_prev.between(odom_T_now)``; for :class:`WalkMotionModel` the walk's step(s).
        steps
            For :class:`WalkMotionModel`: how many steps ``increment`` spans (default one).
        """
        if not isinstance(increment, Pose2):
            raise BadInput(f"increment must be a Pose2, got {type(increment).__name__}", field="increment")
        if steps is None:
            new, F, Q = self.motion.propagate(self._x[:3], increment)
        else:
            new, F, Q = self.motion.propagate(self._x[:3], increment, steps=steps)  # type: ignore[call-arg]
        P = self._P
        self._x[:3] = new
        P[:3, 3:] = F @ P[:3, 3:]
        P[3:, :3] = P[:3, 3:].T
        P[:3, :3] = F @ P[:3, :3] @ F.T + Q
        self._P = 0.5 * (P + P.T)

    def update(self, observations: Sequence[RangeBearing]) -> UpdateResult:
        """Associate, correct and initialize, for the observations of one instant.

        Parameters
        ----------
        observations
            Range-bearing observations in ``base_link`` taken at the current pose.

        Returns
        -------
        UpdateResult
            Which observations were associated with which landmark, which made new landmarks and
            which were rejected, and why.
        """
        obs = list(observations)
        for i, z in enumerate(obs):
            if not isinstance(z, RangeBearing):
                raise BadInput(f"observation {i} is a {type(z).__name__}, not a RangeBearing",
                               field=f"observations[{i}]")
        if not obs:
            return UpdateResult((), (), (), 0.0)
        candidates, label_slot = self._individual_compatibility(obs)
        if self.association == "jcbb":
            chosen = self._jcbb(obs, candidates)
        else:
            chosen = self._nearest_neighbour(candidates)
        paired = {p.obs for p in chosen}

        associated = tuple(Association(p.obs, self._ids[p.slot], p.d2) for p in chosen)
        joint_nis = self._correct(obs, chosen)
        new: list[NewLandmark] = []
        rejected: list[Rejection] = []
        for i, z in enumerate(obs):
            if i in paired:
                continue
            cand = candidates[i]
            nearest = min(cand, key=lambda p: p.d2) if cand else None
            if label_slot[i] is not None:
                slot = label_slot[i]
                reason: RejectReason = "label_outside_gate"
                if nearest is not None:
                    reason = "excluded_by_joint_test" if self.association == "jcbb" else "ambiguous"
                d2 = nearest.d2 if nearest is not None else self._d2_to(z, slot)
                rejected.append(Rejection(i, reason, self._ids[slot], d2))
            elif nearest is not None:
                reason = "excluded_by_joint_test" if self.association == "jcbb" else "ambiguous"
                rejected.append(Rejection(i, reason, self._ids[nearest.slot], nearest.d2))
            else:
                close = self._closest(z, i)
                if close is not None and close[1] < self._new_gate:
                    rejected.append(Rejection(i, "ambiguous", self._ids[close[0]], close[1]))
                elif self.new_landmarks == "none" or (self.new_landmarks == "labelled" and z.label is None):
                    rejected.append(Rejection(i, "not_initialized"))
                elif z.label is not None and z.label in self._labels:  # made by an earlier one of this batch
                    rejected.append(Rejection(i, "ambiguous", self._ids[self._labels.index(z.label)]))
                else:
                    new.append(NewLandmark(i, self.add_landmark(z).id))
        # associated landmarks adopt the label of a labelled observation
        for a in associated:
            label = obs[a.observation].label
            slot = self._slot(a.landmark_id)
            self._counts[slot] += 1
            if label is not None and self._labels[slot] is None:
                self._labels[slot] = label
        return UpdateResult(associated, tuple(new), tuple(rejected), joint_nis)

    def add_landmark(self, observation: RangeBearing) -> LandmarkEstimate:
        """Initialize a landmark from one observation, without association (state augmentation).

        The new landmark's covariance and its cross-covariance with the state follow from the
        inverse observation model's Jacobians: ``P_mm = G_r P_rr G_r^T + G_z R G_z^T``,
        ``P_mx = G_r P_rx``.
        """
        if observation.label is not None and observation.label in self._labels:
            raise BadInput(f"a landmark labelled {observation.label!r} exists already", field="label")
        m, G_r, G_z = landmark_from_range_bearing(self._x[:3], observation.vector)
        n = self._x.size
        P = np.zeros((n + 2, n + 2))
        P[:n, :n] = self._P
        P_mx = G_r @ self._P[:3, :]
        P[n:, :n] = P_mx
        P[:n, n:] = P_mx.T
        P[n:, n:] = G_r @ self._P[:3, :3] @ G_r.T + G_z @ observation.covariance @ G_z.T
        self._P = 0.5 * (P + P.T)
        self._x = np.concatenate((self._x, m))
        self._ids.append(self._next_id)
        self._labels.append(observation.label)
        self._counts.append(1)
        self._next_id += 1
        return self._estimate(len(self._ids) - 1)

    def retire(self, landmark_id: int) -> LandmarkEstimate:
        """Remove a landmark from the state (marginalize it out) and return its last estimate.

        Its id is never given again; it is kept in :attr:`retired`.
        """
        k = self._slot(landmark_id)
        est = self._estimate(k)
        keep = np.ones(self._x.size, dtype=bool)
        keep[3 + 2 * k : 5 + 2 * k] = False
        self._x = self._x[keep]
        self._P = self._P[np.ix_(keep, keep)]
        for lst in (self._ids, self._labels, self._counts):
            del lst[k]
        self._retired.append(est)
        return est

    # ------------------------------------------------------------------------- snapshots
    def snapshot(self) -> EkfSnapshot:
        """Everything the filter knows, as plain values (to hand over to another process)."""
        return EkfSnapshot(
            mean=self._x.copy(),
            covariance=self._P.copy(),
            ids=tuple(self._ids),
            labels=tuple(self._labels),
            counts=tuple(self._counts),
            next_id=self._next_id,
            retired=tuple(self._retired),
        )

    def restore(self, snapshot: EkfSnapshot) -> None:
        """Continue from ``snapshot`` (taken by :meth:`snapshot` of a filter with the same options).

        Raises
        ------
        BadInput
            The snapshot's arrays do not fit together.
        """
        x = np.asarray(snapshot.mean, dtype=np.float64).reshape(-1)
        P = np.asarray(snapshot.covariance, dtype=np.float64)
        n = len(snapshot.ids)
        if x.size != 3 + 2 * n or P.shape != (x.size, x.size) or not (len(snapshot.labels) == len(snapshot.counts) == n):
            raise BadInput(f"an EKF snapshot of {n} landmarks needs a mean of {3 + 2 * n} values and a square "
                           f"covariance of that size, got {x.size} and {P.shape}", field="snapshot")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
            raise BadInput("an EKF snapshot must be finite", field="snapshot")
        self._x, self._P = x.copy(), P.copy()
        self._ids, self._labels, self._counts = list(snapshot.ids), list(snapshot.labels), list(snapshot.counts)
        self._next_id = int(snapshot.next_id)
        self._retired = list(snapshot.retired)

    # ------------------------------------------------------------------------- internals
    def _slot(self, landmark_id: int) -> int:
        try:
            return self._ids.index(int(landmark_id))
        except ValueError:
            raise UnknownLandmark(f"no active landmark with id {landmark_id}") from None

    def _estimate(self, k: int) -> LandmarkEstimate:
        i = 3 + 2 * k
        return LandmarkEstimate(
            id=self._ids[k],
            position=self._x[i : i + 2].copy(),
            covariance=self._P[i : i + 2, i : i + 2].copy(),
            label=self._labels[k],
            observations=self._counts[k],
        )

    def _h(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted observation of landmark slot ``k`` and its ``(2, N)`` Jacobian."""
        i = 3 + 2 * k
        z, H_pose, H_lm = range_bearing(self._x[:3], self._x[i : i + 2])
        H = np.zeros((2, self._x.size))
        H[:, :3] = H_pose
        H[:, i : i + 2] = H_lm
        return z, H

    def _pair(self, i: int, z: RangeBearing, k: int) -> _Pair:
        zhat, H = self._h(k)
        nu = z.vector - zhat
        nu[1] = wrap_angle(nu[1])
        S = H @ self._P @ H.T + z.covariance
        d2 = float(nu @ np.linalg.solve(S, nu))
        return _Pair(i, k, nu, H, d2)

    def _d2_to(self, z: RangeBearing, k: int) -> float:
        return self._pair(-1, z, k).d2

    def _label_ok(self, z: RangeBearing, k: int, label_slot: int | None) -> bool:
        if label_slot is not None:
            return k == label_slot
        lab = self._labels[k]
        return z.label is None or lab is None or lab == z.label

    def _individual_compatibility(self, obs: list[RangeBearing]) -> tuple[list[list[_Pair]], list[int | None]]:
        candidates: list[list[_Pair]] = []
        label_slot: list[int | None] = []
        for i, z in enumerate(obs):
            slot = self._labels.index(z.label) if z.label is not None and z.label in self._labels else None
            label_slot.append(slot)
            pairs = [self._pair(i, z, k) for k in range(len(self._ids)) if self._label_ok(z, k, slot)]
            candidates.append(sorted((p for p in pairs if p.d2 < self._gate), key=lambda p: p.d2))
        return candidates, label_slot

    def _closest(self, z: RangeBearing, i: int) -> tuple[int, float] | None:
        """The label-compatible landmark nearest in Mahalanobis distance, ignoring the gate."""
        slot = self._labels.index(z.label) if z.label is not None and z.label in self._labels else None
        best: tuple[int, float] | None = None
        for k in range(len(self._ids)):
            if self._label_ok(z, k, slot):
                d2 = self._pair(i, z, k).d2
                if best is None or d2 < best[1]:
                    best = (k, d2)
        return best

    @staticmethod
    def _nearest_neighbour(candidates: list[list[_Pair]]) -> list[_Pair]:
        """Greedy one-to-one assignment in increasing Mahalanobis distance."""
        pairs = sorted((p for cand in candidates for p in cand), key=lambda p: p.d2)
        used_obs: set[int] = set()
        used_slot: set[int] = set()
        chosen = []
        for p in pairs:
            if p.obs not in used_obs and p.slot not in used_slot:
                chosen.append(p)
                used_obs.add(p.obs)
                used_slot.add(p.slot)
        return sorted(chosen, key=lambda p: p.obs)

    def _joint_nis(self, obs: list[RangeBearing], pairs: Sequence[_Pair]) -> float:
        if not pairs:
            return 0.0
        nu = np.concatenate([p.nu for p in pairs])
        H = np.vstack([p.H for p in pairs])
        S = H @ self._P @ H.T
        for j, p in enumerate(pairs):
            S[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] += obs[p.obs].covariance
        return float(nu @ np.linalg.solve(S, nu))

    def _jcbb(self, obs: list[RangeBearing], candidates: list[list[_Pair]]) -> list[_Pair]:
        """Joint compatibility branch and bound (Neira and Tardos 2001).

        Depth-first over the observations; at each one, try its individually compatible
        landmarks (nearest first) and then leaving it unpaired. A branch is kept only while the
        joint NIS of its pairings stays under the chi-square quantile of ``2k`` degrees of
        freedom, and is pruned when even pairing every remaining observation cannot beat the
        best hypothesis. Ties in the number of pairings go to the lower joint NIS.
        """
        m = len(obs)
        thresholds = [float(chi2.ppf(self.gate_probability, 2 * k)) if k else 0.0 for k in range(m + 1)]
        best: list[_Pair] = []
        best_nis = 0.0
        nodes = 0

        def search(i: int, hyp: list[_Pair], nis: float) -> None:
            nonlocal best, best_nis, nodes
            nodes += 1
            if nodes > self.jcbb_max_nodes:
                return
            if i == m:
                if len(hyp) > len(best) or (len(hyp) == len(best) and hyp and nis < best_nis):
                    best, best_nis = list(hyp), nis
                return
            used = {p.slot for p in hyp}
            for p in candidates[i]:
                if p.slot in used:
                    continue
                trial = hyp + [p]
                d2 = self._joint_nis(obs, trial)
                if d2 < thresholds[len(trial)]:
                    search(i + 1, trial, d2)
            if len(hyp) + (m - i - 1) >= len(best):  # the observation left unpaired can still tie
                search(i + 1, hyp, nis)

        search(0, [], 0.0)
        return sorted(best, key=lambda p: p.obs)

    def _correct(self, obs: list[RangeBearing], pairs: Sequence[_Pair]) -> float:
        """One batch EKF update with all associated observations (Joseph form)."""
        if not pairs:
            return 0.0
        nu = np.concatenate([p.nu for p in pairs])
        H = np.vstack([p.H for p in pairs])
        R = np.zeros((nu.size, nu.size))
        for j, p in enumerate(pairs):
            R[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] = obs[p.obs].covariance
        P = self._P
        PHt = P @ H.T
        S = H @ PHt + R
        K = np.linalg.solve(S, PHt.T).T
        nis = float(nu @ np.linalg.solve(S, nu))
        self._x = self._x + K @ nu
        self._x[2] = wrap_angle(self._x[2])
        IKH = np.eye(P.shape[0]) - K @ H
        P = IKH @ P @ IKH.T + K @ R @ K.T
        self._P = 0.5 * (P + P.T)
        return nis
