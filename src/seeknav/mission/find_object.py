"""The wheeled robot's find-object mission, as non-blocking ticks.

The robot explores an unknown world by frontier exploration (Yamauchi 1997) on a grid it maps
from its localization's poses, looking for a trained object in its camera frames as it goes.
A recognition (with an outline and a laser fix) stops the exploration: the robot turns to face
the object and looks again, frame after frame; the object is *confirmed* when
``confirm_count`` recognitions within ``confirm_window`` seconds put it at positions that agree
within ``agree_radius``. It is then located two ways:

- **laser**: :func:`~seeknav.slam.target.locate_target` (range along the camera bearing of the
  outline's centre) in each confirming frame; the estimate is the median of the agreeing fixes;
- **triangulation**: the outline centres of all the sightings and the projection matrices of
  the poses they were seen from, by linear triangulation (DLT,
  :func:`~seeknav.slam.triangulation.triangulate_dlt`), once the views are far enough apart.

The laser estimate drives the mission (it is available at once, and the DLT needs a baseline
the robot has only after moving); the two are cross-checked in :meth:`FindObjectMission.summary`.
The object's outward normal comes from a line fitted to the laser points on its board
(:func:`board_normal`); the robot plans to the *stand-off pose* ``standoff`` metres in front
of the object (:func:`standoff_pose`), drives there with the
:class:`~seeknav.planning.Navigator` (refining the estimate from further sightings on the
way), turns to face the object, recognizes it again and measures the distance to its board
with the laser: it has arrived only when that is the stand-off distance (within
``arrival_tolerance``). Every stage is spoken, every ending has a ``reason``.

The robot localizes and maps by :mod:`seeknav.localization` (graph SLAM by default). A laser
fix counts only when the points within the outline are the object's board
(:func:`~seeknav.slam.target.verify_board`). Sightings are kept: consistent ones while
exploring confirm the object, and a sighting with too few inliers or one that does not repeat
sends the robot closer to look again instead of being given up.

:class:`FindObjectMission` uses only the :class:`~seeknav.robot.Robot` interface, never ground
truth; each :meth:`FindObjectMission.tick` reads the sensors, decides, commands and returns.
The caller lets time pass: ``while mission.tick() == "running": robot.step(dt)`` with ``dt``
the laser's scan time.

References
----------
B. Yamauchi, "A frontier-based approach for autonomous exploration", IEEE CIRA 1997.
R. Hartley and A. Zisserman, *Multiple View Geometry in Computer Vision*, 2nd ed., 2004, 12.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.errors import BadInput, SeeknavError
from seeknav.geometry import Pose2, wrap_angle
from seeknav.mission.trace import TracedMission, TraceEvent
from seeknav.mission.speech import TextSpeaker
from seeknav.planning import INSCRIBED, Costmap, CostmapParams, ExplorationParams, FrontierExplorer, Navigator
from seeknav.planning import NavigatorParams
from seeknav.planning.contacts import ContactMemory
from seeknav.localization import make_localizer, watch_slip
from seeknav.robot import CameraFrame, Robot, RobotFault, bumped
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan
from seeknav.slam.errors import DegenerateGeometry, TargetNotLocalized
from seeknav.slam.target import LocatedTarget, locate_target, verify_board
from seeknav.slam.triangulation import Triangulation, triangulate_dlt
from seeknav.vision.features import FeatureMethod, Features
from seeknav.vision.recognition import Detection, FeatureRecognizer

__all__ = [
    "FindObjectMission",
    "FindObjectConfig",
    "ObjectSighting",
    "LINES",
    "confirm_sightings",
    "board_normal",
    "standoff_pose",
    "standoff_candidates",
    "triangulate_sightings",
    "range_ahead",
]

Status = Literal["running", "succeeded", "failed"]

LINES = {
    "exploring": "Exploring.",
    "found": "Object found.",
    "going": "Going to the object.",
    "arrived": "Arrived.",
    "not_found": "Object not found.",
    "unreachable": "I cannot reach the object.",
    "not_verified": "I cannot confirm the object.",
    "timeout": "Time is up, stopping.",
    "fallen": "I have fallen, stopping.",
    "connection_lost": "Connection to the robot lost, stopping.",
}
"""What the robot says at each stage."""


@dataclass(frozen=True, slots=True)
class FindObjectConfig:
    """Every parameter of the find-object mission (SI units, radians).

    Parameters
    ----------
    recognition_period
        Seconds between two recognitions while exploring (a recognition costs about 0.1 s of
        computer time; the camera gives 5 frames a second).
    approach_recognition_period
        Seconds between two recognitions while driving to the object.
    min_inliers
        Homography inliers a recognition needs on top of the recognizer's score, unless the
        detection is confident (:attr:`~seeknav.vision.recognition.Detection.confident`: its
        inliers are no chance configuration), as a far or oblique view of the object is with a
        few inliers only; a recognizer with synthesized views recognizes only confidently.
    weak_inliers, closer_distance, closer_timeout, max_closer
        A recognition with a verified laser fix but fewer than ``min_inliers`` inliers (at
        least ``weak_inliers``), or a sighting that does not repeat, farther than
        ``closer_distance`` metres: the robot drives to ``closer_distance`` from it (for at
        most ``closer_timeout`` seconds), where the object shows more inliers, and looks again,
        ``max_closer`` times per place, instead of giving it up.
    max_range
        Laser fixes farther than this (metres) are ignored.
    confirm_count, confirm_window, agree_radius
        Confirmed when ``confirm_count`` fixes within ``confirm_window`` seconds lie within
        ``agree_radius`` metres of their median.
    confirm_timeout
        Seconds of looking, once facing the object, before an unconfirmed sighting is given up
        and the exploration goes on.
    reject_cooldown
        After giving up a sighting, recognitions within ``2 * agree_radius`` of it do not stop
        the exploration again for this many seconds; they are kept, and confirm the object
        when ``confirm_count`` of them agree.
    face_tolerance, face_turn_rate
        Heading error (rad) that counts as facing the object, and the turn-rate bound (rad/s).
    standoff
        Distance (m) from the object's centre to the stand-off pose, along the object's
        outward normal.
    standoff_step, standoff_tries
        When the stand-off pose cannot be entered, farther ones (``standoff_step`` apart) and
        ones on the line of sight are tried, ``standoff_tries`` at most.
    goal_tolerance
        How close to the stand-off position counts as arrived, metres.
    creep_half_angle, creep_tolerance, creep_speed, creep_timeout
        On arrival the robot faces the object and drives straight until the laser's range to
        the board ahead (beams within ``creep_half_angle`` of the heading) is ``standoff``
        within ``creep_tolerance`` metres, at most ``creep_speed`` m/s, for at most
        ``creep_timeout`` seconds.
    arrival_tolerance, arrival_tries
        At the stand-off pose the robot recognizes the object again and measures its distance
        to the board with the laser (a verified fix); it has arrived when that is ``standoff``
        within ``arrival_tolerance`` metres. Otherwise it closes the difference (or backs off a
        little when it cannot see the object) and measures again, ``arrival_tries`` times at
        most; then it says it cannot confirm the object and stops.
    retarget_distance
        A refined estimate that moves the stand-off pose by more than this (m) resets the goal.
    min_parallax
        Smallest angle between the triangulated views' rays, radians.
    max_triangulation_views
        Views used for the DLT (spread over the sightings).
    robot_radius, clearance, inflation
        The robot's radius and the costmap's extra lethal margin and inflation, metres.
    contact_assumed_length
        How far (metres, either way) an obstacle found by the bumper is assumed to go on while
        that leaves a way (:class:`~seeknav.planning.contacts.ContactMemory`'s provisional
        marks); None: only what the contacts prove.
    map_resolution
        Cell size of the map built while exploring, metres.
    exploration
        Options of the frontier explorer.
    """

    recognition_period: float = 0.6
    approach_recognition_period: float = 1.0
    min_inliers: int = 8
    weak_inliers: int = 5
    closer_distance: float = 1.5
    closer_timeout: float = 25.0
    max_closer: int = 2
    max_range: float = 4.0
    confirm_count: int = 3
    confirm_window: float = 4.0
    agree_radius: float = 0.15
    confirm_timeout: float = 4.0
    reject_cooldown: float = 15.0
    face_tolerance: float = math.radians(4.0)
    face_turn_rate: float = 0.6
    standoff: float = 0.40
    standoff_step: float = 0.1
    standoff_tries: int = 6
    goal_tolerance: float = 0.08
    creep_half_angle: float = math.radians(3.0)
    creep_tolerance: float = 0.02
    creep_speed: float = 0.1
    creep_timeout: float = 6.0
    arrival_tolerance: float = 0.10
    arrival_tries: int = 4
    retarget_distance: float = 0.12
    min_parallax: float = math.radians(2.0)
    max_triangulation_views: int = 8
    robot_radius: float = 0.22
    clearance: float = 0.06
    inflation: float = 0.5
    contact_assumed_length: float | None = 1.0
    map_resolution: float = 0.05
    exploration: ExplorationParams = field(default_factory=ExplorationParams)

    def __post_init__(self) -> None:
        for name in ("recognition_period", "approach_recognition_period", "confirm_window", "agree_radius",
                     "confirm_timeout", "face_tolerance", "face_turn_rate", "standoff", "goal_tolerance",
                     "map_resolution", "max_range"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
        if self.confirm_count < 1:
            raise ValueError(f"confirm_count must be >= 1, got {self.confirm_count}")
        if self.standoff_tries < 1:
            raise ValueError(f"standoff_tries must be >= 1, got {self.standoff_tries}")
        if self.standoff <= self.robot_radius:
            raise ValueError(f"standoff ({self.standoff}) must exceed robot_radius ({self.robot_radius})")

    @property
    def costmap(self) -> CostmapParams:
        """The costmap of exploration and approach (unknown space lethal)."""
        r = self.robot_radius
        return CostmapParams(robot_radius=r + self.clearance, inflation_radius=r + self.inflation)


@dataclass(frozen=True, slots=True, eq=False)
class ObjectSighting:
    """A recognition of the object in one frame, located by the laser.

    Attributes
    ----------
    stamp
        Frame time, seconds.
    map_T_base
        The robot's pose estimate when the frame was taken.
    detection
        The recognition (score, inliers, outline).
    located
        The laser fix in ``base_link``.
    position
        ``(2,)`` the object's centre in the map frame, metres.
    board_points
        ``(n, 2)`` the laser points on the object's board, map frame.
    image, features
        The frame and its features (for the report's pictures).
    """

    stamp: float
    map_T_base: Pose2
    detection: Detection
    located: LocatedTarget
    position: NDArray[np.float64]
    board_points: NDArray[np.float64]
    image: NDArray[np.uint8] = field(repr=False)
    features: Features = field(repr=False)


# ------------------------------------------------------------------------------ pure pieces
def confirm_sightings(
    stamps: ArrayLike, positions: ArrayLike, *, now: float, count: int = 3, window: float = 4.0,
    radius: float = 0.15,
) -> NDArray[np.int64] | None:
    """Which recent fixes confirm the object, if enough of them agree.

    Parameters
    ----------
    stamps
        ``(N,)`` times of the fixes, seconds.
    positions
        ``(N, 2)`` the located positions, metres, one frame.
    now
        The current time; fixes older than ``now - window`` do not count.
    count
        How many agreeing fixes confirm.
    window
        Seconds a fix counts for.
    radius
        Fixes agree when they lie within ``radius`` metres of the median of the recent ones
        (taken again over the agreeing ones until it settles).

    Returns
    -------
    ndarray of int64 or None
        Indices (into the inputs) of the agreeing recent fixes when there are at least
        ``count`` of them, else ``None``.

    Examples
    --------
    >>> confirm_sightings([0, 1, 2], [[1, 1], [1.05, 1], [1, 1.05]], now=2.5)
    array([0, 1, 2])
    >>> confirm_sightings([0, 1, 2], [[1, 1], [2, 1], [1, 1.05]], now=2.5) is None   # one is off
    True
    """
    t = np.asarray(stamps, dtype=float).reshape(-1)
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    if t.shape[0] != p.shape[0]:
        raise BadInput(f"{t.shape[0]} stamps for {p.shape[0]} positions", field="positions")
    recent = np.flatnonzero((t >= now - window - 1e-9) & (t <= now + 1e-9) & np.isfinite(p).all(axis=1))
    if recent.size < count:
        return None
    members = recent
    for _ in range(5):
        centre = np.median(p[members], axis=0)
        near = recent[np.linalg.norm(p[recent] - centre, axis=1) <= radius]
        if near.size == 0 or np.array_equal(near, members):
            members = near
            break
        members = near
    return members.astype(np.int64) if members.size >= count else None


def board_normal(points: ArrayLike, *, viewpoint: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """The outward normal of a flat board from laser points on it.

    A total-least-squares line through the points (the principal axis of their scatter); its
    normal, turned towards ``viewpoint`` (the textured side faces the camera that saw it).

    Parameters
    ----------
    points
        ``(n, 2)`` points on the board, ``n >= 3``, metres.
    viewpoint
        ``(2,)`` where the board was seen from, same frame.

    Returns
    -------
    normal : ndarray, shape (2,)
        Unit normal pointing to the side of ``viewpoint``.
    rms : float
        Root-mean-square distance of the points from the line, metres.

    Raises
    ------
    BadInput
        Fewer than three finite points, or points that do not span a line.

    Examples
    --------
    >>> n, rms = board_normal([[1, -0.2], [1, 0.0], [1, 0.2]], viewpoint=[0, 0])
    >>> n.round(6).tolist(), round(rms, 6)
    ([-1.0, 0.0], 0.0)
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=1)]
    if p.shape[0] < 3:
        raise BadInput(f"need >= 3 board points, got {p.shape[0]}", field="points")
    c = p.mean(axis=0)
    _, s, vt = np.linalg.svd(p - c, full_matrices=False)
    if s[0] < 1e-6:
        raise BadInput("the board points do not span a line", field="points")
    direction = vt[0]
    normal = np.array([-direction[1], direction[0]])
    if normal @ (np.asarray(viewpoint, dtype=float).reshape(2) - c) < 0:
        normal = -normal
    rms = float(s[1] / math.sqrt(p.shape[0]))
    return normal, rms


def standoff_pose(target: ArrayLike, direction: ArrayLike, *, distance: float) -> Pose2:
    """The pose ``distance`` metres from ``target`` along ``direction``, facing the target.

    Parameters
    ----------
    target
        ``(2,)`` the object's centre, metres.
    direction
        ``(2,)`` from the object towards where the robot should stand (the board's outward
        normal, or the reversed line of sight); need not be unit length.
    distance
        Metres, > 0.

    Examples
    --------
    >>> standoff_pose([2.0, 1.0], [-1.0, 0.0], distance=0.5)
    Pose2(x=1.5000, y=1.0000, theta=0.0000)
    """
    t = np.asarray(target, dtype=float).reshape(2)
    d = np.asarray(direction, dtype=float).reshape(2)
    n = float(np.linalg.norm(d))
    if not (n > 1e-12 and math.isfinite(n)):
        raise BadInput("direction must be a finite, non-zero vector", field="direction")
    if not (distance > 0 and math.isfinite(distance)):
        raise BadInput(f"distance must be > 0, got {distance}", field="distance")
    u = d / n
    p = t + distance * u
    return Pose2(float(p[0]), float(p[1]), math.atan2(-u[1], -u[0]))


def standoff_candidates(target: ArrayLike, normal: ArrayLike, viewpoint: ArrayLike, *, distance: float,
                        step: float = 0.1, tries: int = 6) -> list[Pose2]:
    """Stand-off poses to try in order: along the normal at ``distance``, on the line of
    sight (towards ``viewpoint``) at ``distance``, then both again ``step``, ``2 step``...
    farther, ``tries`` in all."""
    t = np.asarray(target, dtype=float).reshape(2)
    sight = np.asarray(viewpoint, dtype=float).reshape(2) - t
    out: list[Pose2] = []
    k = 0
    while len(out) < tries:
        d = distance + k * step
        out.append(standoff_pose(t, normal, distance=d))
        if len(out) < tries and np.linalg.norm(sight) > 1e-9:
            out.append(standoff_pose(t, sight, distance=d))
        k += 1
    return out


def range_ahead(scan: LaserScan, *, base_T_laser: Pose2 = Pose2(), half_angle: float = math.radians(3.0)) -> float | None:
    """Distance (m) from the ``base_link`` origin to what the laser sees straight ahead.

    The median ``x`` of the valid end points, in ``base_link``, that lie within
    ``half_angle`` radians of the robot's heading; ``None`` when no valid beam does.

    Examples
    --------
    >>> from seeknav.sensors import HOKUYO_URG04LX
    >>> scan = HOKUYO_URG04LX.scan(1.0 / np.cos(HOKUYO_URG04LX.angles()).clip(0.1))   # a wall 1 m ahead
    >>> round(range_ahead(scan, base_T_laser=Pose2(0.1, 0.0, 0.0)), 3)
    1.1
    """
    ends, valid = scan.points_with_mask()
    pts = base_T_laser.transform_points(ends[valid])
    if pts.size == 0:
        return None
    ok = (pts[:, 0] > 0) & (np.abs(np.arctan2(pts[:, 1], pts[:, 0])) <= half_angle)
    return float(np.median(pts[ok, 0])) if ok.any() else None


def triangulate_sightings(sightings: Sequence[ObjectSighting], camera: PinholeCamera, *,
                          min_parallax: float = math.radians(2.0), max_views: int = 8) -> Triangulation:
    """Triangulate the object's centre from the outline centres of several sightings (DLT).

    The views are the sightings spread evenly over the list (the first and the last always
    in), at most ``max_views``; each view's projection matrix is
    ``camera.projection_matrix(map_T_base)`` of the pose it was seen from.

    Raises
    ------
    DegenerateGeometry
        Fewer than two views, or too small a parallax (see :func:`triangulate_dlt`).
    """
    if len(sightings) < 2:
        raise DegenerateGeometry("too_few_views", f"need two or more sightings, got {len(sightings)}")
    idx = np.unique(np.linspace(0, len(sightings) - 1, min(max_views, len(sightings))).round().astype(int))
    views = [sightings[i] for i in idx]
    P = [camera.projection_matrix(s.map_T_base) for s in views]
    uv = np.array([s.located.centre_pixel for s in views])
    return triangulate_dlt(P, uv, min_parallax=min_parallax)


# ------------------------------------------------------------------------------ the mission
class FindObjectMission(TracedMission):
    """Explore, recognize, confirm, locate and drive to an object (module docs).

    Parameters
    ----------
    robot
        The robot (simulator, replay or hardware); only its interface is used. It needs a
        camera.
    recognizer
        The trained object (a :class:`~seeknav.vision.recognition.FeatureRecognizer`).
    extractor
        The feature method of the scene frames (default: the recognizer's own).
    speaker
        Where the robot's lines go.
    config
        Mission parameters.
    rng
        Seeds the homography fits.
    initial_pose
        The robot's starting ``map_T_base`` if it is known; by default the map frame is where
        the robot starts.
    object_width
        The width of the object's board, metres, when known: a laser fix must then subtend the
        width the outline has (:func:`~seeknav.slam.target.verify_board`).
    localization, slam_method
        How the robot knows where it is (:func:`seeknav.localization.make_localizer`): grid SLAM
        (``slam``, pose-graph by default, as the wheeled robot it stands for maps and localizes
        with its laser), ``laser-odometry`` or wheel ``odometry``.

    Attributes
    ----------
    status, state
        ``running``/``succeeded``/``failed``, and the state of the state machine
        (``start``, ``exploring``, ``closing``, ``facing``, ``confirming``, ``approaching``,
        ``arriving``, ``verifying``, ``done``).
    trace
        One :class:`~seeknav.mission.trace.TraceEvent` per state change, recognition and
        utterance.
    sightings
        Every located recognition.
    estimate, normal
        The object's laser estimate (map frame) and its board's normal, once confirmed.
    poses
        ``(stamp, map_T_base)`` at every tick.
    """

    LINES = LINES  # what it says, by key

    def __init__(
        self,
        robot: Robot,
        recognizer: FeatureRecognizer,
        *,
        extractor: FeatureMethod | None = None,
        speaker: TextSpeaker | None = None,
        config: FindObjectConfig | None = None,
        rng: np.random.Generator,
        initial_pose: Pose2 = Pose2(),
        localization: str = "slam",
        slam_method: str = "graph",
        object_width: float | None = None,
    ) -> None:
        if robot.camera is None:
            raise SeeknavError("the find-object mission needs a robot with a camera")
        self.robot = robot
        self.recognizer = recognizer
        self.extractor = extractor or recognizer.extractor
        self.speaker = speaker or TextSpeaker()
        self.config = cfg = config or FindObjectConfig()
        self.rng = rng
        self.object_width = object_width
        self.arrival: dict | None = None
        self._verify_tries = 0
        self._verify_frames = 0
        self._backing_until: float | None = None
        self._weak: tuple[float, NDArray[np.float64]] | None = None  # the last weak sighting
        self._closer: list[NDArray[np.float64]] = []  # places driven closer to
        self._closer_start = 0.0
        # where the bumper touched something, and the marks that gives
        self.contacts = ContactMemory(reach=cfg.robot_radius + 0.5 * cfg.map_resolution, keep_clear=cfg.robot_radius,
                                      assumed_length=cfg.contact_assumed_length)
        self.localizer = make_localizer(localization, initial_pose @ robot.odometry().odom_T_base.inverse(),
                                        base_T_laser=robot.base_T_laser, slam_method=slam_method,
                                        seed=int(rng.integers(2**31)))
        self.explorer = FrontierExplorer(resolution=cfg.map_resolution, costmap=cfg.costmap,
                                         params=cfg.exploration)
        watch_slip(self.explorer.navigator, self.localizer)
        self.navigator: Navigator | None = None
        self.status: Status = "running"
        self.state = "start"
        self.trace: list[TraceEvent] = []
        self.sightings: list[ObjectSighting] = []
        self.confirmed: list[ObjectSighting] = []
        self.poses: list[tuple[float, Pose2]] = []
        self.estimate: NDArray[np.float64] | None = None
        self.normal: NDArray[np.float64] | None = None
        self.normal_rms: float | None = None
        self.goal: Pose2 | None = None
        self.detected_at: float | None = None
        self.coverage_at_detection: dict[str, float] | None = None
        self.reason: str | None = None
        self.map_at_detection = None
        self._viewpoint: NDArray[np.float64] | None = None
        self._odom = robot.odometry()
        self._pose = initial_pose
        self._path_length = 0.0
        self._last_look = -math.inf
        self._aim: NDArray[np.float64] | None = None
        self._look_start = 0.0
        self._rejected: list[tuple[float, NDArray[np.float64]]] = []
        self._candidates: list[Pose2] = []
        self._creep_start: float | None = None

    # ------------------------------------------------------------------ reading the robot
    @property
    def pose(self) -> Pose2:
        """The robot's ``map_T_base`` (odometry, stuck-corrected)."""
        return self._pose

    @property
    def map(self):
        """The :class:`~seeknav.slam.grid.OccupancyGrid` mapped so far (map frame)."""
        return self.explorer.map

    @property
    def path_length(self) -> float:
        """Metres driven, by the pose estimate."""
        return self._path_length

    def _nav(self) -> Navigator:
        return self.navigator if self.navigator is not None else self.explorer.navigator

    def _sense(self) -> tuple[LaserScan | None, CameraFrame | None, float]:
        od = self.robot.odometry()
        scan = self.robot.latest_scan()
        pose = self.localizer.update(scan, od.odom_T_base)
        self._path_length += math.hypot(pose.x - self._pose.x, pose.y - self._pose.y)
        self._pose = pose
        self._odom = od
        self.poses.append((self.robot.now(), pose))
        return scan, self.robot.latest_image(), od.v

    # ------------------------------------------------------------------ helpers
    def _finish(self, status: Status, key: str, reason: str | None = None) -> None:
        self.robot.stop()
        self.reason = reason
        self._say(key)
        self.status = status
        self._enter("done")

    def _look(self, frame: CameraFrame, scan: LaserScan | None) -> ObjectSighting | None:
        """Recognize and locate the object in ``frame``; the sighting, or ``None``."""
        cfg = self.config
        features = self.extractor.detect_and_describe(frame.image)
        det = self.recognizer.detect_features(features, rng=self.rng)
        if not det.found or det.outline is None or det.inliers < min(cfg.weak_inliers, cfg.min_inliers):
            return None
        # a confident detection counts at any range and angle (a far, oblique view has few
        # inliers); one that is not confident needs the inliers of a close view
        weak = det.inliers < cfg.min_inliers and not det.confident
        if scan is None:
            self._log("no-laser-fix", "no scan")
            return None
        try:
            located = locate_target(det.outline, frame.camera, scan, base_T_laser=self.robot.base_T_laser,
                                    label="object", min_beams=3)
        except (TargetNotLocalized, BadInput) as exc:
            self._log("no-laser-fix", str(exc))
            return None
        if located.observation.range > cfg.max_range:
            return None
        check = verify_board(located, frame.camera, scan, base_T_laser=self.robot.base_T_laser,
                             width=self.object_width)
        if not check.ok:
            self._log("fix-rejected", f"{check.reason}: {check.detail}")
            return None
        if check.rejected:
            self._log("occluder-rejected", check.detail)
        located = check.located
        pose = self._pose
        if weak:  # seen, but too few inliers to count: a place to look at from closer
            self._weak = (self.robot.now(), pose.transform_points(located.point[None])[0])
            self._log("weak-sighting", f"inliers {det.inliers} < {cfg.min_inliers}, not confident, "
                                       f"{located.observation.range:.2f} m away")
            return None
        board = pose.transform_points(check.points)
        sighting = ObjectSighting(frame.stamp, pose, det, located, pose.transform_points(located.point[None])[0],
                                  board, frame.image, features)
        self.sightings.append(sighting)
        self._log("recognized", f"score {det.score}, inliers {det.inliers}, at "
                                f"({sighting.position[0]:.2f}, {sighting.position[1]:.2f})")
        return sighting

    def _scan_input(self, scan: LaserScan | None) -> dict:
        return {"now": self.robot.now(), "map_T_base": self._pose, "scan": scan,
                "map_T_laser": None if scan is None else self._pose @ self.robot.base_T_laser,
                "v_now": self._odom.v}

    def _drive(self, behaviour, scan: LaserScan | None):
        """One tick of ``behaviour`` (explorer or navigator), the stuck correction, the command."""
        nav = self._nav()
        seen = len(nav.stuck_events)
        if bumped(self.robot):  # the bumper: what the laser does not see is hit once, not pushed into
            forward = self._odom.v > -0.02  # braking against it, the measured speed dithers about 0
            self._contact(forward=forward)
            tick = nav.contact(self.robot.now(), self._pose, forward=forward)
        else:
            tick = behaviour.tick(**self._scan_input(scan))
        if len(nav.stuck_events) > seen:
            self.localizer.stuck(nav.stuck_events[-1].map_T_base_then, self._odom.odom_T_base)
            self._log("stuck", "the wheels turned while the body stood: marked as an obstacle")
        if tick.status in ("running",):
            self.robot.command_velocity(tick.command.v, tick.command.w)
        else:
            self.robot.stop()
        return tick

    def _contact(self, *, forward: bool) -> None:
        """The bumper touched something: mark where the contacts so far say the unseen obstacle
        is (:func:`~seeknav.planning.contacts.contact_marks`: a piece across the way for one
        contact, the line through contacts close together, a pane being flat) in every costmap
        the robot plans on, now and later."""
        if not self.contacts.add(self.robot.now(), self._pose, forward=forward):
            return  # the same contact, still pressed (the body brakes against it)
        for nav in {id(n): n for n in (self.explorer.navigator, self.navigator) if n is not None}.values():
            nav.costmap.mark_points(self.contacts.marks)
            nav.costmap.set_provisional_marks(self.contacts.provisional)
        point = self.contacts.points[-1]
        self._log("bump", f"the body touched something at ({point[0]:.2f}, {point[1]:.2f}): marked as an obstacle "
                          f"({len(self.contacts)} contact(s) so far), replanning")

    def _new_navigator(self, goal_tolerance: float) -> Navigator:
        """A navigator on the map so far, with the contacts' marks, its slips watched."""
        cfg = self.config
        nav = Navigator(Costmap(self.map, params=cfg.costmap), planner=self.explorer.navigator.planner,
                        params=NavigatorParams(goal_tolerance=goal_tolerance))
        if len(self.contacts):
            nav.costmap.mark_points(self.contacts.marks)
            nav.costmap.set_provisional_marks(self.contacts.provisional)
        watch_slip(nav, self.localizer)
        return nav

    def _turn_towards(self, xy: NDArray[np.float64]) -> float:
        """Command a turn in place towards ``xy``; returns the heading error, radians."""
        err = float(wrap_angle(math.atan2(xy[1] - self._pose.y, xy[0] - self._pose.x) - self._pose.theta))
        rate = self.config.face_turn_rate
        w = float(np.clip(1.5 * err, -rate, rate))
        if abs(w) < 0.12:
            w = math.copysign(0.12, err)
        self.robot.command_velocity(0.0, w)
        return err

    def _integrate(self, scan: LaserScan | None) -> None:
        """Keep mapping while the explorer is not ticked (the map stays the static layer of
        the explorer's and the approach navigator's costmaps)."""
        if scan is not None and self.explorer.coverage:  # the explorer has placed the map
            self.map.integrate_scan(scan, self._pose @ self.robot.base_T_laser)
            self.explorer.costmap.set_static(self.map)
            if self.navigator is not None:
                self.navigator.costmap.set_static(self.map)

    # ------------------------------------------------------------------ the behaviour
    def tick(self) -> Status:
        """One control step: sense, decide, command. Never blocks."""
        if self.status != "running":
            return self.status
        try:
            scan, frame, _ = self._sense()
            getattr(self, f"_tick_{self.state}")(scan, frame)
        except RobotFault as fault:  # the body fell or its link is gone: nothing more to do
            self._log("robot-fault", fault.reason)
            self._finish("failed", fault.kind, fault.reason)
        return self.status

    def abort(self, reason: str, *, line: str = "timeout") -> None:
        """End a running mission now: failed, with ``reason``, and the robot says so (the line
        ``line`` of :data:`LINES`: ``timeout`` for the caller's time limit, ``connection_lost``
        for a robot that stopped answering)."""
        if self.status == "running":
            self._log("abort", reason)
            self._finish("failed", line, reason)

    def _tick_start(self, scan, frame) -> None:
        self._say("exploring")
        self._enter("exploring")
        self._tick_exploring(scan, frame)

    def _tick_exploring(self, scan, frame) -> None:
        now = self.robot.now()
        if frame is not None and now - self._last_look >= self.config.recognition_period - 1e-9:
            self._last_look = now
            s = self._look(frame, scan)
            if s is not None:
                self._integrate(scan)
                agreeing = self._agreeing(self.sightings, now)
                if agreeing is not None:  # consistent sightings while exploring confirm it too
                    self.robot.stop()
                    self._on_confirmed(agreeing)
                    return
                if not self._is_rejected(s.position, now):
                    self.robot.stop()
                    self._aim = s.position
                    self._enter("facing")
                    return
            elif self._weak is not None and self._weak[0] >= now - 1e-9 and self._go_closer(self._weak[1]):
                return
        tick = self._drive(self.explorer, scan)
        if tick.status == "done":
            self._finish("failed", "not_found", "explored without finding the object")

    def _go_closer(self, xy: NDArray[np.float64]) -> bool:
        """Drive to ``closer_distance`` from a place the object may be (module docs); False
        when it is near already, was driven to ``max_closer`` times, or no free goal exists."""
        cfg = self.config
        here = self._pose.translation
        away = here - xy
        d = float(np.linalg.norm(away))
        tries = sum(1 for p in self._closer if np.linalg.norm(p - xy) < 2 * cfg.agree_radius)
        if d <= cfg.closer_distance + 0.3 or tries >= cfg.max_closer or self._is_rejected(xy, self.robot.now()):
            return False
        nav = self._new_navigator(0.15)
        goals = [xy + away / d * r for r in (cfg.closer_distance, cfg.closer_distance + 0.3, cfg.closer_distance - 0.3)]
        i = self._first_free(nav, goals)
        if i is None:
            return False
        goal = goals[i]
        self._closer.append(np.array(xy, dtype=float))
        nav.set_goal(goal, now=self.robot.now())
        self.navigator = nav
        self._aim = np.array(xy, dtype=float)
        self._closer_start = self.robot.now()
        self._log("closer", f"to ({goal[0]:.2f}, {goal[1]:.2f}), {cfg.closer_distance:.1f} m from a sighting "
                            f"{d:.2f} m away")
        self.robot.stop()
        self._enter("closing")
        return True

    def _tick_closing(self, scan, frame) -> None:
        """Drive closer to a sighting, then face it and look again."""
        self._integrate(scan)
        assert self.navigator is not None
        tick = self._drive(self.navigator, scan)
        if tick.status == "running" and self.robot.now() - self._closer_start <= self.config.closer_timeout:
            return
        self.robot.stop()
        self.navigator = None
        self.explorer.navigator.motion_check.reset()
        self._enter("facing")

    def _agreeing(self, sightings: Sequence[ObjectSighting], now: float) -> list[ObjectSighting] | None:
        """The recent sightings that confirm the object (:func:`confirm_sightings`), or ``None``."""
        cfg = self.config
        ok = confirm_sightings([x.stamp for x in sightings], [x.position for x in sightings], now=now,
                               count=cfg.confirm_count, window=cfg.confirm_window, radius=cfg.agree_radius)
        return None if ok is None else [sightings[i] for i in ok]

    def _is_rejected(self, xy: NDArray[np.float64], now: float) -> bool:
        r = 2.0 * self.config.agree_radius
        return any(now - t < self.config.reject_cooldown and np.linalg.norm(xy - p) < r for t, p in self._rejected)

    def _tick_facing(self, scan, frame) -> None:
        self._integrate(scan)
        assert self._aim is not None
        err = self._turn_towards(self._aim)
        if abs(err) <= self.config.face_tolerance:
            self.robot.stop()
            self._look_start = self.robot.now()
            self._enter("confirming")

    def _tick_confirming(self, scan, frame) -> None:
        cfg = self.config
        self._integrate(scan)
        self.robot.stop()
        now = self.robot.now()
        if frame is not None:
            s = self._look(frame, scan)
            if s is not None:
                agreeing = self._agreeing(self.sightings, now)
                if agreeing is not None:
                    self._on_confirmed(agreeing)
                    return
        if now - self._look_start > cfg.confirm_timeout:
            if self._go_closer(self._aim):
                return
            self._rejected.append((now, self._aim))
            self._log("unconfirmed", "the sighting did not repeat; exploring on")
            self.explorer.navigator.motion_check.reset()
            self._enter("exploring")

    def _on_confirmed(self, agreeing: list[ObjectSighting]) -> None:
        cfg = self.config
        self.confirmed = list(agreeing)
        self.detected_at = self.robot.now()
        known = self.map.known_mask()
        a = self.map.resolution ** 2
        self.coverage_at_detection = {"free_m2": round(float((known & (self.map.logodds < 0)).sum() * a), 3),
                                      "known_m2": round(float(known.sum() * a), 3)}
        self.map_at_detection = self.map.copy()
        self._update_estimate(agreeing)
        self._say("found")
        self._log("located", f"laser estimate ({self.estimate[0]:.3f}, {self.estimate[1]:.3f}) from "
                             f"{len(agreeing)} fixes")
        self.navigator = self._new_navigator(cfg.goal_tolerance)
        self._candidates = self._standoffs()
        self._say("going")
        self._next_goal()

    def _update_estimate(self, agreeing: Sequence[ObjectSighting]) -> None:
        self.estimate = np.median(np.array([s.position for s in agreeing]), axis=0)
        board = np.vstack([s.board_points for s in agreeing])
        board = board[np.linalg.norm(board - self.estimate, axis=1) < 0.6]
        view = np.mean([s.map_T_base.translation for s in agreeing], axis=0)
        try:
            self.normal, self.normal_rms = board_normal(board, viewpoint=view)
        except BadInput:
            sight = view - self.estimate
            self.normal, self.normal_rms = sight / np.linalg.norm(sight), None
        self._viewpoint = view

    def _standoffs(self) -> list[Pose2]:
        cfg = self.config
        return standoff_candidates(self.estimate, self.normal, self._viewpoint, distance=cfg.standoff,
                                   step=cfg.standoff_step, tries=cfg.standoff_tries)

    def _next_goal(self) -> None:
        """Set the navigator to the first remaining stand-off candidate it can enter."""
        nav = self.navigator
        assert nav is not None
        i = self._first_free(nav, [goal.translation for goal in self._candidates])
        if i is None:
            self._candidates = []
            self._finish("failed", "unreachable", "no stand-off pose can be reached")
            return
        goal, self._candidates = self._candidates[i], self._candidates[i + 1:]
        self.goal = goal
        nav.set_goal(goal.translation, now=self.robot.now())
        self._log("goal", f"stand-off ({goal.x:.2f}, {goal.y:.2f})")
        self._enter("approaching")

    def _first_free(self, nav: Navigator, goals: Sequence[NDArray[np.float64]]) -> int | None:
        """The index of the first of ``goals`` (map points) the robot can stand on in ``nav``'s
        costmap; where only provisional contact marks cover them all, those are dropped (said in
        the trace) and the goals tried again. None when none can be stood on."""
        def first() -> int | None:
            return next((i for i, goal in enumerate(goals) if int(nav.costmap.cost_at(goal)[0]) < INSCRIBED), None)

        i = first()
        if i is None and goals and nav.costmap.drop_provisional_marks():
            self._log("relaxed", "the provisional contact marks cover every goal: keeping only what the contacts prove")
            i = first()
        return i

    def _tick_approaching(self, scan, frame) -> None:
        cfg = self.config
        self._integrate(scan)
        now = self.robot.now()
        if frame is not None and now - self._last_look >= cfg.approach_recognition_period - 1e-9:
            self._last_look = now
            s = self._look(frame, scan)
            if s is not None and np.linalg.norm(s.position - self.estimate) <= 2 * cfg.agree_radius:
                self.confirmed.append(s)
                self._update_estimate(self.confirmed[-max(cfg.confirm_count, 5):])
                fresh = self._standoffs()
                if self.goal is not None and fresh[0].distance_to(self.goal) > cfg.retarget_distance:
                    self._log("retarget", f"estimate refined to ({self.estimate[0]:.3f}, {self.estimate[1]:.3f})")
                    self._candidates = fresh
                    self._next_goal()
                    return
        assert self.navigator is not None
        tick = self._drive(self.navigator, scan)
        if tick.status == "succeeded":
            self.robot.stop()
            self._creep_start = None
            self._enter("arriving")
        elif tick.status == "failed":
            self._log("nav-failed", tick.reason or "")
            self._next_goal()

    def _tick_arriving(self, scan, frame) -> None:
        """Face the object, then close the last centimetres on the laser's range to the board
        straight ahead (what the laser measures, not the pose estimate)."""
        cfg = self.config
        self._integrate(scan)
        assert self.estimate is not None
        if self._creep_start is None:
            err = self._turn_towards(self.estimate)
            if abs(err) <= cfg.face_tolerance:
                self.robot.stop()
                self._creep_start = self.robot.now()
            return
        if scan is None:
            return
        ahead = range_ahead(scan, base_T_laser=self.robot.base_T_laser, half_angle=cfg.creep_half_angle)
        now = self.robot.now()
        if ahead is None or now - self._creep_start > cfg.creep_timeout:
            self._begin_verify()
            return
        error = ahead - cfg.standoff
        if abs(error) <= cfg.creep_tolerance or (error > 0 and ahead < cfg.robot_radius + cfg.clearance):
            self._begin_verify()
            return
        v = float(np.clip(0.8 * error, -cfg.creep_speed, cfg.creep_speed))
        self.robot.command_velocity(math.copysign(max(abs(v), 0.03), v), 0.0)

    def _begin_verify(self) -> None:
        self.robot.stop()
        self._verify_frames = 0
        self._enter("verifying")

    def _tick_verifying(self, scan, frame) -> None:
        """At the stand-off pose: recognize the object again and measure the distance to its
        board with the laser (a verified fix); arrived when that is the stand-off distance."""
        cfg = self.config
        self._integrate(scan)
        if self._backing_until is not None:  # backing off to see more of the object
            if self.robot.now() < self._backing_until:
                self.robot.command_velocity(-0.05, 0.0)
                return
            self.robot.stop()
            self._backing_until = None
            self._verify_frames = 0
        if frame is None:
            return
        self._verify_frames += 1
        if self._verify_frames < 2:  # let the image settle
            return
        s = self._look(frame, scan)
        if s is None and self._verify_frames < 6:
            return  # a few frames to recognize it in
        self._verify_tries += 1
        if s is None:
            if self._verify_tries >= cfg.arrival_tries:
                self._finish("failed", "not_verified", "at the stand-off pose the object is not recognized with a "
                                                       "verified laser fix")
                return
            self._log("verify", "the object is not seen from here; backing off to look again")
            self._backing_until = self.robot.now() + 2.0
            return
        measured = s.located.observation.range
        off = float(np.linalg.norm(s.position - self.estimate)) if self.estimate is not None else 0.0
        error = measured - cfg.standoff
        if abs(error) <= cfg.arrival_tolerance:
            self.arrival = {"laser_distance_m": round(measured, 3), "from_estimate_m": round(off, 3),
                            "inliers": int(s.detection.inliers)}
            self._log("arrival-verified", f"the object is recognized {measured:.2f} m away by the laser")
            self._finish("succeeded", "arrived", f"arrived: the object recognized again, its board {measured:.2f} m "
                                                 f"away by the laser")
            return
        if self._verify_tries >= cfg.arrival_tries:
            self._finish("failed", "not_verified", f"the laser puts the object's board {measured:.2f} m away, not "
                                                   f"{cfg.standoff:.2f}")
            return
        self._log("verify", f"the laser puts the object's board {measured:.2f} m away: closing {error:+.2f} m")
        self.estimate = s.position
        self._creep_start = None
        self._enter("arriving")

    # ------------------------------------------------------------------ results
    def triangulation(self) -> Triangulation | None:
        """The DLT estimate from the sightings so far, or ``None`` when the views do not
        determine it (too few, or too small a parallax); see :func:`triangulate_sightings`."""
        views = self.confirmed or self.sightings
        try:
            return triangulate_sightings(views, self.robot.camera, min_parallax=self.config.min_parallax,
                                         max_views=self.config.max_triangulation_views)
        except DegenerateGeometry:
            return None

    def summary(self) -> dict:
        """What the mission found, in its own map frame (JSON-friendly): the laser and the
        triangulated estimates, their disagreement, the normal and the stand-off pose."""
        tri = self.triangulation()
        r4 = lambda v: [round(float(x), 4) for x in v]  # noqa: E731
        out: dict = {
            "status": self.status,
            "reason": self.reason,
            "arrival": self.arrival,
            "laser_estimate": None if self.estimate is None else r4(self.estimate),
            "triangulated_estimate": None if tri is None else r4(tri.point),
            "triangulation": None if tri is None else {
                "views": int(tri.reprojection_errors.size),
                "parallax_deg": round(math.degrees(tri.parallax), 2),
                "max_reprojection_px": round(float(tri.reprojection_errors.max()), 2),
            },
            "laser_vs_triangulation_m": None if (tri is None or self.estimate is None)
            else round(float(np.linalg.norm(tri.point[:2] - self.estimate)), 4),
            "normal": None if self.normal is None else r4(self.normal),
            "standoff_pose": None if self.goal is None else r4(self.goal.as_array()),
            "sightings": len(self.sightings),
            "confirmed_by": len(self.confirmed),
            "detected_at_s": None if self.detected_at is None else round(self.detected_at, 3),
            "coverage_at_detection": self.coverage_at_detection,
        }
        return out
