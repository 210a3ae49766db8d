"""The humanoid landmark mission (the humanoid paper's Algorithm 4), as non-blocking ticks.

The robot looks for a forward landmark with its recognizer. Nothing recognized: it says so,
turns right by ``turn_deg`` and looks again; after a full turn with nothing it gives up. A
landmark recognized (score >= N): it builds the line map of what the laser sees, locates the
landmark by the laser range along the camera bearing (so only recognized objects become
landmarks), adds it to EKF-SLAM, and walks to it with the fractional-order heading controller,
checking that it stays in view, until the safe distance; there it recognizes the landmark
again (the view must also look like its training image, so a look-alike poster that shares
features with it is not taken for it: the place of a refused look-alike is remembered and the
search looks on for the landmark itself) and measures the distance to its board with the laser,
and has arrived only when that is the safe distance (within ``arrival_tolerance``); then it
turns right and looks for the next.
After ``forward_landmarks`` forward landmarks it turns around and walks back to a back
landmark. Every action is spoken, every ending (a time limit too, :meth:`LandmarkMission.abort`,
and a robot that fell or whose link is lost: :class:`~seeknav.robot.RobotFault`) has its line
and a ``reason``.

EKF-SLAM predicts with the increments of a localizer of :mod:`seeknav.localization` (graph
SLAM by default), so the walk's heading drift is measured by the laser, not only modelled. A
laser fix counts only when the points within the outline's bearings are the landmark's board
(:func:`~seeknav.slam.target.verify_board`: an occluder before part of it is left out, one
before all of it or a return from behind it is rejected, and the trace says so).

Broken sensor data is waited out, never taken for an answer: a camera frame that cannot show
anything (black or overexposed: nearly every pixel clipped at 0 or 255) is skipped rather than
read as "no object", and a landmark is located only with a scan taken with its frame (a lost
scan means waiting for the next). A laser return that no neighbouring beam confirms (a
spurious echo is one beam) is read as invalid, so it neither blocks the way nor locates a
landmark (:func:`confirmed_returns`). A camera or a laser that gives nothing usable for
``sensor_timeout`` seconds ends the mission with a clear reason.

:class:`LandmarkMission` uses only the :class:`~seeknav.robot.Robot` interface, never ground
truth; each :meth:`LandmarkMission.tick` reads the sensors, decides, commands, and returns at
once. The caller lets time pass: ``while mission.tick() == "running": robot.step(dt)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Literal, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from seeknav.control.fractional import FractionalPID
from seeknav.errors import SeeknavError
from seeknav.geometry import Pose2, wrap_angle
from seeknav.laser.linemap import LineMap
from seeknav.laser.lines import extract_lines
from seeknav.localization import LOCALIZATIONS, make_localizer
from seeknav.localization.ekf import landmark_ekf
from seeknav.mission.speech import TextSpeaker
from seeknav.planning.contacts import ContactMemory
from seeknav.mission.trace import TracedMission, TraceEvent
from seeknav.robot import CameraFrame, Robot, RobotFault, bumped
from seeknav.sensors.laser import LaserScan
from seeknav.slam.ekf import EkfSlam, LandmarkEstimate, OdometryMotionModel
from seeknav.slam.errors import TargetNotLocalized
from seeknav.slam.target import locate_target, verify_board
from seeknav.vision.affine_views import DEFAULT_TILTS
from seeknav.vision.features import FeatureMethod, Features
from seeknav.vision.recognition import Detection, FeatureRecognizer, appearance_agreement

__all__ = ["LandmarkMission", "LandmarkMissionConfig", "Landmark", "Sighting", "LINES", "train_landmarks",
           "frame_is_informative", "confirmed_returns", "walk_before_touching"]

Status = Literal["running", "succeeded", "failed"]
Look = Callable[["CameraFrame", Sequence[str]], tuple["Features | None", list[tuple[str, "Detection"]]]]
Role = Literal["forward", "back"]

LINES = {
    "hello": "Hello, I am NAO, experiment begins, my following task is to find target object.",
    "no_object": "No object, turn right, keep searching.",
    "building_map": "Building map.",
    "found": "Object found, moving forward.",
    "too_close": "Too close, turn right, keep searching.",
    "forward_ends": "Forward ends, go back.",
    "ends": "Experiment ends, thanks.",
    "none_found": "No object found, experiment ends, thanks.",
    "sensor_failed": "Sensor failed, experiment ends.",
    "look_again": "Object lost, going back to look again.",
    "not_verified": "Cannot confirm the object, experiment ends.",
    "timeout": "Time is up, experiment ends.",
    "fallen": "I have fallen, experiment ends.",
    "connection_lost": "Connection to the robot lost, experiment ends.",
    "no_way": "Cannot reach the object, experiment ends.",
}
"""What the robot says, as the paper's experiment has it (``sensor_failed``, ``look_again``,
``not_verified``, ``timeout``, ``fallen``, ``connection_lost`` and ``no_way`` are seeknav's)."""


def frame_is_informative(image: NDArray[np.uint8], *, max_clipped_fraction: float = 0.9,
                         dark: int = 8, bright: int = 247) -> bool:
    """Whether a grey image can show an object at all.

    A black frame (a lost exposure, a covered lens) or an overexposed one (a light in the lens)
    has nearly every pixel clipped at the ends of the range; no recognizer can find anything in
    it, so its "nothing found" means nothing. A dim or plain view (a bare wall) is informative.

    Parameters
    ----------
    image
        ``(rows, cols)`` uint8 grey image.
    max_clipped_fraction
        The frame is uninformative when more than this fraction of its pixels is clipped.
    dark, bright
        Grey levels at or below ``dark`` and at or above ``bright`` count as clipped.

    Returns
    -------
    bool
        False for a black or overexposed frame.

    Examples
    --------
    >>> frame_is_informative(np.full((48, 64), 3, np.uint8)), frame_is_informative(np.full((48, 64), 120, np.uint8))
    (False, True)
    """
    clipped = np.count_nonzero((image <= dark) | (image >= bright))
    return bool(clipped <= max_clipped_fraction * image.size)


def walk_before_touching(points: NDArray[np.float64], heading: float, radius: float, *,
                         min_points: int = 1) -> float:
    """How far a round body can walk straight before it touches ``min_points`` of ``points``.

    The body, of ``radius`` metres, starts at the origin of the points' frame and walks along
    ``heading`` (radians, that frame); a point ``along`` metres ahead and ``across`` to the side
    (``|across| < radius``) is touched after ``along - sqrt(radius^2 - across^2)``. This is the
    exact limit for a board seen at a steep angle, whose near edge comes within the body's
    radius to the side before its centre is reached. ``min_points`` > 1: what several laser
    points show, not one stray return (a spurious echo next to the board's own returns passes
    the neighbour check of :func:`confirmed_returns` at short range).

    Parameters
    ----------
    points
        ``(n, 2)`` obstacle points, metres.
    heading
        Direction of the walk, radians.
    radius
        The body's radius, metres.
    min_points
        The body stops at the ``min_points``-th point it would touch.

    Returns
    -------
    float
        Metres, ``>= 0`` (0 when that many points already touch the body); ``inf`` when fewer
        than ``min_points`` lie in the body's way.

    Examples
    --------
    >>> walk_before_touching(np.array([[1.0, 0.0], [0.5, 0.3]]), 0.0, 0.2)  # the side point is clear
    0.8
    >>> round(walk_before_touching(np.array([[0.3, 0.12]]), 0.0, 0.2), 3)  # an edge to the side
    0.14
    """
    pts = np.asarray(points, np.float64).reshape(-1, 2)
    c, s_ = math.cos(heading), math.sin(heading)
    along = pts[:, 0] * c + pts[:, 1] * s_
    across = -pts[:, 0] * s_ + pts[:, 1] * c
    inside = np.abs(across) < radius
    ahead = along[inside] + np.sqrt(radius * radius - across[inside] ** 2) > 0  # not already passed
    k = max(1, int(min_points))
    if np.count_nonzero(ahead) < k:
        return math.inf
    reach = along[inside][ahead] - np.sqrt(radius * radius - across[inside][ahead] ** 2)
    return float(max(0.0, np.partition(reach, k - 1)[k - 1]))


def confirmed_returns(scan: LaserScan, *, max_gap: float = 0.20) -> NDArray[np.bool_]:
    """The valid readings of a scan that a neighbouring beam confirms.

    Anything solid enough to walk into is seen by several consecutive beams (0.35 degrees apart
    on a URG-04LX: 6 mm at 1 m), so the end point of at least one neighbouring beam lies close
    to it. A spurious echo (dust, a reflection, a mixed pixel) is a single beam at a random
    range short of the truth: no neighbour confirms it. ``max_gap`` is the segmentation's break
    distance (the humanoid paper's delta = 20 cm): an unconfirmed return would be a segment of
    one point there, dropped as noise.

    Parameters
    ----------
    scan
        The scan, ``N`` beams.
    max_gap
        Largest distance, metres, between the end points of two neighbouring beams that confirm
        each other.

    Returns
    -------
    ``(N,)`` bool
        True for valid readings with a valid neighbouring beam whose end point is within
        ``max_gap``; False for isolated returns and invalid readings.

    Examples
    --------
    >>> ranges = np.full(9, 2.0); ranges[4] = 0.7  # one short echo in a wall
    >>> scan = LaserScan(ranges, angle_min=0.0, angle_increment=0.006, range_min=0.02, range_max=4.0)
    >>> confirmed_returns(scan).astype(int)
    array([1, 1, 1, 1, 0, 1, 1, 1, 1])
    """
    ends, valid = scan.points_with_mask()
    confirmed = np.zeros(valid.shape, dtype=bool)
    if valid.size >= 2:
        with np.errstate(invalid="ignore"):
            near = np.hypot(*(ends[1:] - ends[:-1]).T) <= max_gap  # NaN (an invalid beam): False
        confirmed[:-1] |= near
        confirmed[1:] |= near
    return confirmed & valid


@dataclass(frozen=True, slots=True)
class LandmarkMissionConfig:
    """Every parameter of the mission (SI units; degrees only in ``*_deg`` names).

    Parameters
    ----------
    turn_deg
        How far to turn right between two looks (the paper: 40 degrees).
    looks_per_heading
        Frames recognized at each heading of the search before turning on (a landmark at the
        edge of recognition range shows in some frames, not in every one).
    safe_distance
        Stop this far from the landmark, metres (the paper: 0.30 m).
    min_score
        Two-way matches that make a landmark recognized (the paper's N = 5).
    total_landmarks, forward_landmarks
        The paper's T1 (all landmarks) and T2 (forward landmarks before going back).
    walk_speed, max_turn_rate
        Forward walk speed (m/s) and turn-rate bound (rad/s) while approaching.
    recognition_period
        Seconds between two recognitions while walking (looking costs time).
    lost_after
        Seconds without recognizing the landmark, while still farther than ``near_distance``,
        after which the robot stops and looks again.
    near_distance
        Closer than this (metres) the landmark fills the view and the walk goes on the EKF
        estimate alone.
    map_every
        Metres walked between two line-map updates.
    closer_step, min_outline_px
        Metres walked towards a landmark that is recognized but out of the laser's reach, or
        whose laser fix is rejected while its outline is narrower than ``min_outline_px``
        pixels (a small or far board: few beams hit it, the rest pass beside it).
    body_radius, clearance
        The robot's radius and the gap it keeps from obstacles the laser sees while walking,
        metres; when the way to the landmark is blocked it walks around (the nearest free
        heading, in 15-degree steps).
    scan_max_age
        Seconds between a camera frame and the scan that may locate what it shows.
    reach_margin
        A fix whose returns come within this many metres of the laser's maximum range is taken
        as out of reach (the robot walks closer): the board's far part lies beyond what the
        laser sees, the returns left are its near part, and the fix leans towards them (a
        corridor's F2 first located at 3.99 m of a 4 m laser was 5 cm off, and the EKF then
        fitted the pose to that for the rest of the approach: F2 ended 16 cm off).
    max_fix_turn_deg
        A laser fix made while walking updates EKF-SLAM only when the heading estimate turned by
        at most this much (degrees) from a little before the frame and the scan were taken until
        now: the fix combines the frame's bearing, the scan's range and the pose now, taken at
        three moments, and a turning robot (0.5 rad/s in a detour) turns several degrees between
        them, while the laser localizer lags the turn: at 3.5 m that put a landmark, and with it
        the pose that stays consistent with it, 15 cm off.
    sensor_timeout
        Seconds without an informative camera frame, or without a laser scan, after which the
        mission stops (``"sensor_failed"``) instead of waiting on.
    moved_distance
        A recognized landmark located by a verified fix this far (metres) from its estimate,
        outside the EKF's gate, when its previous observation was inside the gate (a jump, not
        the pose's slow drift), and located there again by the next verified fix (within half
        this distance), was moved: its estimate is retired and it is mapped again where it is.
    arrival_tolerance, arrival_tries
        At the safe distance by the estimate the robot stops, recognizes the landmark again and
        measures its distance to the board with the laser (a verified fix); it has arrived
        when that is ``safe_distance`` within half ``arrival_tolerance`` metres, or within the
        whole tolerance when it cannot get closer to the mark (the last try, or the way
        blocked): a stop at the tolerance's edge would be outside it with the next centimetre
        of the laser's noise. Otherwise it walks the difference (or backs off a little when it
        cannot see the landmark) and measures again, ``arrival_tries`` times at most; then it
        says it cannot confirm and stops.
    min_appearance
        At arrival the landmark fills the view, and a recognition there counts only when the
        frame looks like the landmark's training image over the whole visible outline (a
        correlation of at least this, :func:`~seeknav.vision.recognition.appearance_agreement`;
        landmarks trained without their image are not checked): a look-alike poster (the same
        template, title or pictogram, other content) matches the model with many inliers on
        what they share, but not here.
    lookalike_radius, max_lookalikes
        Where a look-alike was refused at arrival, the landmark mapped there is forgotten and a
        later fix within ``lookalike_radius`` metres of that place is the look-alike again (the
        search looks on); at most ``max_lookalikes`` such places per landmark, then an arrival
        that cannot be confirmed ends the mission as before.
    stall_after, max_stalls
        An approach that gets no closer (by 5 cm) for ``stall_after`` seconds, the way blocked
        where no detour is free, steps aside (``sidestep``) and looks again, ``max_stalls``
        times per landmark; then the mission stops (``"no_way"``).
    sidestep, max_rejections
        A recognized landmark whose laser fix is rejected (something stands in front of the
        board, or the laser passes it) is looked at again after a side step of ``sidestep``
        metres to a free side, ``max_rejections`` times; then the search turns on.
    max_relocations
        Times the robot may walk back to look again: when it lost the landmark it was walking to
        and a full search turn finds nothing, it walks back along the way it came (that way was
        free) and searches again: with 2, half-way back first, then to where it last saw the
        landmark from (0: give up at once, as the paper does). The same when a full turn from
        where it reached a landmark finds nothing (the next may be out of recognition range
        from there; in a 12 m corridor the robot gave up at F1 with F2 down the hall): back along
        the way it walked to that landmark. Before any landmark is reached there is no way
        back: nothing in a full turn from the start ends the mission.
    walk_drift_deg_per_m
        The walk's systematic heading drift as a calibration measured it (degrees per metre,
        counter-clockwise positive); the motion model of EKF-SLAM expects it when the motion
        comes from the walk's odometry (``localization="odometry"``).
    localization
        Where the motion that EKF-SLAM predicts with comes from
        (:data:`seeknav.localization.LOCALIZATIONS`): ``slam`` (the increments of laser grid
        SLAM, pose-graph by default: each scan matched against the map built so far, so neither
        the walk's heading drift nor scan-to-scan error accumulates), ``laser-odometry`` (PLICP
        scan-to-scan matching with the walk odometry as each match's guess: no drift, but its
        per-match error adds up over a walk) or the walk's own ``odometry`` (the drift left to
        the calibration).
    slam_method
        With ``localization="slam"``: :data:`seeknav.localization.SLAM_METHODS`.
    controller
        Gains and orders of the fractional-order PI^lambda D^mu heading controller.
    """

    turn_deg: float = 40.0
    looks_per_heading: int = 2
    safe_distance: float = 0.30
    min_score: int = 5
    total_landmarks: int = 3
    forward_landmarks: int = 2
    walk_speed: float = 0.14
    max_turn_rate: float = 0.5
    recognition_period: float = 1.0
    lost_after: float = 6.0
    near_distance: float = 0.8
    map_every: float = 0.5
    closer_step: float = 0.5
    min_outline_px: float = 70.0
    body_radius: float = 0.2
    clearance: float = 0.06
    scan_max_age: float = 0.25
    reach_margin: float = 0.15
    max_fix_turn_deg: float = 1.5
    sensor_timeout: float = 5.0
    moved_distance: float = 0.4
    max_relocations: int = 2
    arrival_tolerance: float = 0.10
    arrival_tries: int = 4
    min_appearance: float = 0.85
    lookalike_radius: float = 0.5
    max_lookalikes: int = 2
    sidestep: float = 0.4
    stall_after: float = 10.0
    max_stalls: int = 3
    max_rejections: int = 2
    walk_drift_deg_per_m: float = 0.0
    localization: str = "slam"
    slam_method: str = "graph"
    controller: Mapping[str, float] = field(
        default_factory=lambda: {"kp": 0.9, "ki": 0.25, "kd": 0.05, "lam": 0.7, "mu": 0.5}
    )

    def __post_init__(self) -> None:
        if not 0 < self.turn_deg < 360:
            raise ValueError(f"turn_deg must be in (0, 360), got {self.turn_deg}")
        if not self.safe_distance > 0:
            raise ValueError(f"safe_distance must be > 0, got {self.safe_distance}")
        if self.min_score < 1:
            raise ValueError(f"min_score must be >= 1, got {self.min_score}")
        if not 1 <= self.forward_landmarks <= self.total_landmarks:
            raise ValueError("need 1 <= forward_landmarks <= total_landmarks")
        if not (self.scan_max_age > 0 and self.sensor_timeout > 0):
            raise ValueError("scan_max_age and sensor_timeout must be > 0")
        if self.looks_per_heading < 1:
            raise ValueError(f"looks_per_heading must be >= 1, got {self.looks_per_heading}")
        if self.max_relocations < 0:
            raise ValueError(f"max_relocations must be >= 0, got {self.max_relocations}")
        if not (self.arrival_tolerance > 0 and self.arrival_tries >= 1 and self.max_rejections >= 0):
            raise ValueError("need arrival_tolerance > 0, arrival_tries >= 1 and max_rejections >= 0")
        if not -1.0 <= self.min_appearance <= 1.0:
            raise ValueError(f"min_appearance must be in [-1, 1], got {self.min_appearance}")
        if not (self.lookalike_radius > 0 and self.max_lookalikes >= 0):
            raise ValueError("need lookalike_radius > 0 and max_lookalikes >= 0")
        if self.localization not in LOCALIZATIONS:
            raise ValueError(f"localization must be one of {', '.join(LOCALIZATIONS)}, got {self.localization!r}")

    @property
    def ekf_drift_per_m(self) -> float:
        """The heading drift (rad/m) that EKF-SLAM's walk model adds: the calibrated one when the
        motion is the walk's odometry, none when the laser measured it."""
        return math.radians(self.walk_drift_deg_per_m) if self.localization == "odometry" else 0.0


@dataclass(frozen=True, slots=True, eq=False)
class Landmark:
    """A landmark the robot was trained to recognize: its name, role and recognizer (``None``
    when another process recognizes it: the mission's ``look``)."""

    name: str
    role: Role
    recognizer: FeatureRecognizer | None = None
    width: float | None = None
    """The board's width, metres, when known: a laser fix must then subtend the width the
    outline has (:func:`~seeknav.slam.target.verify_board`)."""
    image: NDArray[np.uint8] | None = field(default=None, repr=False, compare=False)
    """The image it was trained on, when known: the arrival's recognition must then look like
    it over the whole visible outline (:func:`~seeknav.vision.recognition.appearance_agreement`)."""


def train_landmarks(posters: Sequence, *, method: str, rng: np.random.Generator, min_score: int,
                    tilts: Sequence[float] = DEFAULT_TILTS) -> list[Landmark]:
    """One recognizer per forward and back landmark, each trained on its poster's one image.

    ``posters`` are anything with ``name``, ``role`` and ``texture`` (a scenario's posters),
    and a ``width`` (metres) where the board's width is known; the models are trained in order
    from ``rng``, so a run with the same seed repeats. ``tilts``: the models also describe
    simulated oblique views of each image (:func:`~seeknav.vision.recognition.make_recognizer`),
    so a poster seen far off its normal or from several metres is recognized, and a landmark
    then counts only when its detection is also confident (``Detection.confident``: a
    homography that chance would not give, of a convex, not too oblique outline): a handful of
    chance matches never makes a landmark. No tilts: frontal models and the score alone.
    """
    from seeknav.vision.recognition import make_recognizer

    return [
        Landmark(p.name, p.role, make_recognizer(method, [p.texture], rng=rng, min_score=min_score, tilts=tilts,
                                                 name=p.name),
                 width=getattr(p, "width", None), image=p.texture)
        for p in posters if p.role in ("forward", "back")
    ]


@dataclass(frozen=True, slots=True, eq=False)
class Sighting:
    """A recognition of a landmark in one camera frame (the best one of each landmark is kept
    for the report's pictures)."""

    stamp: float
    name: str
    detection: Detection
    image: NDArray[np.uint8]
    features: Features


class LandmarkMission(TracedMission):
    """The landmark mission over a :class:`~seeknav.robot.Robot`.

    Parameters
    ----------
    robot
        The robot (simulator, replay or hardware); only its interface is used.
    landmarks
        The trained landmarks, forward and back.
    extractor
        The feature method that the recognizers' models were trained with; scene features are
        extracted once per frame and matched against every landmark.
    speaker
        Where the robot's lines go.
    config
        Mission parameters.
    rng
        Seeds the homography fits.
    initial_pose
        The robot's starting ``map_T_base`` if it is known (as a ROS user sets an initial
        pose); by default the map frame is where the robot starts.
    slam
        The EKF-SLAM to use (anything with :class:`~seeknav.slam.ekf.EkfSlam`'s interface,
        such as a client of a SLAM node); by default one of the walk's motion model, set up
        with ``initial_pose`` and the calibrated drift, in this process.
    look
        ``look(frame, names) -> (features, [(name, detection), ...])``: recognition of the
        named landmarks in a frame (such as a client of a recognizer node); by default the
        landmarks' recognizers on ``extractor``'s features, in this process.
    """

    LINES = LINES  # what it says, by key

    def __init__(
        self,
        robot: Robot,
        landmarks: Sequence[Landmark],
        *,
        extractor: FeatureMethod | None = None,
        speaker: TextSpeaker | None = None,
        config: LandmarkMissionConfig | None = None,
        rng: np.random.Generator,
        initial_pose: Pose2 = Pose2(),
        slam: EkfSlam | None = None,
        look: Look | None = None,
    ) -> None:
        if robot.camera is None:
            raise SeeknavError("the landmark mission needs a robot with a camera")
        self.robot = robot
        self.landmarks = {lm.name: lm for lm in landmarks}
        if len(self.landmarks) != len(landmarks):
            raise ValueError("landmark names must be unique")
        if not any(lm.role == "forward" for lm in landmarks) or not any(lm.role == "back" for lm in landmarks):
            raise ValueError("the mission needs at least one forward and one back landmark")
        self.extractor = extractor
        self.speaker = speaker or TextSpeaker()
        self.config = config or LandmarkMissionConfig()
        self.rng = rng
        if look is None and extractor is None:
            raise ValueError("the mission needs a feature extractor, or a look function that recognizes for it")
        self._look: Look = look if look is not None else self._look_here
        if slam is None:
            slam = landmark_ekf(localization=self.config.localization, drift_per_m=self.config.ekf_drift_per_m,
                                initial_pose=initial_pose)
        # the motion EKF-SLAM predicts with: the increments of this localizer's estimate
        self.localizer = make_localizer(self.config.localization,
                                        initial_pose @ robot.odometry().odom_T_base.inverse(),
                                        base_T_laser=robot.base_T_laser, slam_method=self.config.slam_method)
        self._moved_to: Pose2 | None = None
        self._forward = True
        self.ekf = slam
        self.line_map = LineMap()
        self.trace: list[TraceEvent] = []
        self.sightings: dict[str, Sighting] = {}
        self.poses: list[tuple[float, Pose2, NDArray[np.float64]]] = []
        self.visited: list[str] = []
        self.status: Status = "running"
        self.phase: Role = "forward"
        self.state = "start"
        self.target: str | None = None
        self._landmark_ids: dict[str, int] = {}
        self._path_length = 0.0
        self._scan: LaserScan | None = None
        self._searched = 0.0  # radians turned since the last sighting
        self._turn_start: float | None = None
        self._after_motion = "search"
        self._announced: str | None = None
        self._detour = 0.0
        self._last_seen = 0.0
        self._last_look = -math.inf
        self._walked_since_map = math.inf
        self._frames_seen_in_state = 0
        self._seen_from: dict[str, int] = {}  # index in poses where the approach to each landmark last began
        self._lost: str | None = None  # the landmark lost on the way to it, until seen again
        self._way_back: list[NDArray[np.float64]] = []  # the way walked towards it, reversed, 0.25 m apart
        # where each landmark's last verified fix put it when that fell outside the gate, and
        # whether it jumped there (the fix before agreed with the map)
        self._outside_gate: dict[str, tuple[NDArray[np.float64], bool]] = {}
        self.relocations = 0
        self.reason: str | None = None
        self.arrivals: list[dict] = []  # each verified arrival: landmark, laser distance, estimate's distance
        self._rejections: dict[str, int] = {}
        self._stalls: dict[str, int] = {}
        self._progress = (0.0, math.inf)  # when the approach last got closer, and how close
        self._return_to: list[NDArray[np.float64]] = []  # waypoints still to walk back to (look again)
        # where the bumper touched something, and the obstacle marks that gives
        # short pieces, one across the way (no fan): the walk detours locally (within 0.8 m, 90
        # degrees either way), a long piece across its way left it no free heading before a
        # stool, and with the one piece each unseen obstacle of the clutter was touched once
        self.contacts = ContactMemory(reach=self.config.body_radius + 0.02, keep_clear=self.config.body_radius,
                                      half_length=0.25, fan_deg=0.0)
        self._last_fix: dict[str, tuple[float, NDArray[np.float64]]] = {}  # time and map point of the last verified fix
        self._verify_tries = 0
        self._verify_frames = 0
        self._verify_rounds: dict[str, int] = {}
        # where a look-alike was walked to and refused at arrival, per landmark (map points): a
        # fix there is the look-alike again
        self._refused: dict[str, list[NDArray[np.float64]]] = {}
        self._lookalike_here = False
        self._last_good_frame = self._last_scan_time = robot.now()
        self.skipped_frames = 0
        c = self.config.controller
        self._heading = FractionalPID(kp=c["kp"], ki=c["ki"], kd=c["kd"], lam=c["lam"], mu=c["mu"],
                                      dt=0.1, memory=50, output_limit=self.config.max_turn_rate)

    # ------------------------------------------------------------------ reading the robot
    @property
    def pose(self) -> Pose2:
        """The EKF's ``map_T_base`` (the map frame is where the robot started)."""
        return self.ekf.pose

    @property
    def path_length(self) -> float:
        """Metres walked, by odometry."""
        return self._path_length

    def _sense(self) -> tuple[LaserScan | None, CameraFrame | None]:
        odom = self.robot.odometry().odom_T_base
        now = self.robot.now()
        scan = self.robot.latest_scan()
        if scan is not None:
            # isolated returns (spurious echoes) read as invalid: no corridor, landmark fix or
            # map line is built on one beam
            isolated = scan.valid_mask() & ~confirmed_returns(scan)
            scan = self._scan = scan.with_ranges(np.where(isolated, np.nan, scan.ranges)) if isolated.any() else scan
            self._last_scan_time = now
        moved_to = self.localizer.update(scan, odom)
        if self._moved_to is not None:
            step = self._moved_to.between(moved_to)
            if step.x or step.y or step.theta:
                walked = math.hypot(step.x, step.y)
                # walk odometry reports the walk as planned (the calibrated drift is in the
                # model); the laser measures the walk as it was
                if isinstance(getattr(self.ekf, "motion", None), OdometryMotionModel):
                    self.ekf.predict(step)  # an increment whose error grows with the motion it measures
                else:
                    self.ekf.predict(step, steps=max(walked / 0.06, 1e-3) if walked > 1e-4 else 1.0)
                self._path_length += walked
                self._walked_since_map += walked
                if walked > 1e-3:
                    self._forward = step.x >= 0.0  # which way the body goes: where a contact is
                if self._turn_start is not None:
                    self._searched += abs(step.theta) if step.theta < 0 else 0.0
        self._moved_to = moved_to
        self.poses.append((now, self.ekf.pose, self.ekf.pose_covariance))
        if bumped(self.robot) and self.contacts.add(now, self.pose, forward=self._forward):
            # the bumper: what the laser does not see stays in the way
            ahead = self.contacts.points[-1]
            self._log("bump", f"the body touched something at ({ahead[0]:.2f}, {ahead[1]:.2f}): an obstacle now")
        frame = self.robot.latest_image()
        if frame is not None:
            if frame_is_informative(frame.image):
                self._last_good_frame = now
            else:  # a black or overexposed frame shows nothing: wait for the next one
                self.skipped_frames += 1
                self._log("frame-skipped", f"mean grey {float(frame.image.mean()):.0f}")
                frame = None
        return scan, frame

    def _sensor_failure(self) -> str | None:
        """What has given nothing usable for ``sensor_timeout`` seconds, if anything."""
        now, limit = self.robot.now(), self.config.sensor_timeout
        if now - self._last_good_frame > limit:
            return f"no informative camera frame for {now - self._last_good_frame:.1f} s"
        if now - self._last_scan_time > limit:
            return f"no laser scan for {now - self._last_scan_time:.1f} s"
        return None

    # ------------------------------------------------------------------ helpers
    def _enter(self, state: str) -> None:
        self._frames_seen_in_state = 0
        super()._enter(state)

    def _candidates(self) -> list[Landmark]:
        return [lm for lm in self.landmarks.values() if lm.role == self.phase and lm.name not in self.visited]

    def _recognize(self, frame: CameraFrame, names: Sequence[str]) -> tuple[str, Detection] | None:
        """The best-scoring recognized landmark among ``names`` in ``frame``, with an outline."""
        features, detections = self._look(frame, names)
        best: tuple[str, Detection] | None = None
        for name, det in detections:
            if det.found and det.outline is not None and (best is None or det.score > best[1].score):
                best = (name, det)
        if best is not None:
            name, det = best
            kept = self.sightings.get(name)
            if kept is None or det.score > kept.detection.score:
                self.sightings[name] = Sighting(frame.stamp, name, det, frame.image, features)
            self._log("recognized", f"{name} score {det.score}")
        return best

    def _look_here(self, frame: CameraFrame, names: Sequence[str]) -> tuple[Features | None, list[tuple[str, Detection]]]:
        """Recognition in this process: the frame's features, extracted once, against each model."""
        features = self.extractor.detect_and_describe(frame.image)
        return features, [(name, self.landmarks[name].recognizer.detect_features(features, rng=self.rng))
                          for name in names]

    def _steady_since(self, stamp: float, *, margin: float = 0.2) -> bool:
        """Whether the heading estimate has turned by at most ``max_fix_turn_deg`` from
        ``margin`` seconds before ``stamp`` (seconds, robot clock) until now."""
        limit, theta = math.radians(self.config.max_fix_turn_deg), self.pose.theta
        for t, pose, _ in reversed(self.poses):
            if abs(float(wrap_angle(pose.theta - theta))) > limit:
                return False
            if t < stamp - margin - 1e-6:  # a stamp that crossed the wire as nanoseconds ends alike
                break
        return True

    def _scan_matches(self, frame: CameraFrame) -> bool:
        """Whether the latest scan was taken with ``frame`` (lost scans leave it stale)."""
        return self._scan is not None and abs(self._scan.stamp - frame.stamp) <= self.config.scan_max_age

    def _fix(self, name: str, det: Detection, frame: CameraFrame):
        """The verified laser fix of a recognized landmark: ``(located, check)``, or ``(None,
        reason)`` without one (``"no-scan"``, ``"out-of-reach"``, or the rejection's reason)."""
        if not self._scan_matches(frame):
            return None, "no-scan"
        try:
            located = locate_target(det.outline, frame.camera, self._scan, base_T_laser=self.robot.base_T_laser,
                                    label=name)
        except (TargetNotLocalized, ValueError) as exc:
            self._log("no-laser-fix", f"{name}: {exc}")
            return None, "out-of-reach"
        ranges = self._scan.ranges[located.beams]
        if float(np.nanmax(ranges, initial=located.observation.range)) >= self._scan.range_max - self.config.reach_margin:
            # part of the board lies beyond what the laser reaches: the returns left are the
            # near part of it, and the fix is biased towards them
            self._log("no-laser-fix", f"{name}: its returns come within {self.config.reach_margin:.2f} m of the "
                                      f"laser's {self._scan.range_max:.1f} m range")
            return None, "out-of-reach"
        check = verify_board(located, frame.camera, self._scan, base_T_laser=self.robot.base_T_laser,
                             width=self.landmarks[name].width)
        if not check.ok:
            self._log("fix-rejected", f"{name}: {check.reason}: {check.detail}")
            return None, check.reason
        if check.rejected:
            self._log("occluder-rejected", f"{name}: {check.detail}")
        return check.located, check

    def _observe(self, name: str, det: Detection, frame: CameraFrame) -> str:
        """Locate a recognized landmark with the laser, verify the fix and update EKF-SLAM.

        Returns ``"used"`` (or ``"outside-gate"``: verified, but not used) or why there is no
        fix: ``"no-scan"``, ``"out-of-reach"`` or the reason the fix was rejected.
        """
        located, why = self._fix(name, det, frame)
        if located is None:
            return why
        obs, pose = located.observation, self.pose
        seen = np.array([pose.x + obs.range * math.cos(pose.theta + obs.bearing),
                         pose.y + obs.range * math.sin(pose.theta + obs.bearing)])
        refused = [float(np.linalg.norm(seen - p)) for p in self._refused.get(name, [])]
        if refused and min(refused) < self.config.lookalike_radius:
            self._log("look-alike", f"{name}: this fix is {min(refused):.2f} m from where a look-alike was "
                                    "refused: not the landmark")
            return "look-alike"
        self._last_fix[name] = (self.robot.now(), seen)
        result = self.ekf.update([located.observation])
        outside = [r for r in result.rejected if r.reason == "label_outside_gate" and r.landmark_id is not None]
        if not outside:
            self._outside_gate.pop(name, None)
        else:
            off = float(np.linalg.norm(seen - self.ekf.landmark(outside[0].landmark_id).position))
            before = self._outside_gate.get(name)
            jump = before is None and off >= self.config.moved_distance
            self._outside_gate[name] = (seen, jump)
            # moved: a jump (the last fix agreed with the map, this one is far off) that the next
            # verified fix repeats at the same new place; a small or growing gap is the pose's
            # own drift (a robot pushing against what it cannot see walks on by odometry)
            again = (before is not None and before[1] and off >= self.config.moved_distance
                     and float(np.linalg.norm(seen - before[0])) < 0.5 * self.config.moved_distance)
            if not again:
                self._log("outside-gate", f"{name}: {off:.2f} m from its estimate, not used"
                                          + (" (a jump: a second fix must repeat it)" if jump else ""))
                return "outside-gate"
            # the landmark (or the robot) was moved; the old estimate would drag the pose
            # away: retire it and map the landmark where it is now
            self._outside_gate.pop(name, None)
            self._log("moved", f"{name} is {off:.2f} m from where the map has it, in two verified fixes: "
                               "mapped again")
            self.ekf.retire(outside[0].landmark_id)
            self._landmark_ids.pop(name, None)
            result = self.ekf.update([located.observation])
        for new in result.new:
            self._landmark_ids[name] = new.landmark_id
        return "used"

    def _build_map(self) -> None:
        if self._scan is None:
            return
        lines = extract_lines(self._scan)
        self.line_map.integrate(lines, self.pose @ self.robot.base_T_laser,
                                pose_covariance=self.ekf.pose_covariance)
        self._walked_since_map = 0.0

    def _start_motion(self, step: Pose2, next_state: str, *, turning: bool = False) -> None:
        """Walk ``step`` (in the robot's frame), then enter ``next_state``; ``turning`` counts
        the turn towards the full search turn."""
        self.robot.command_step(step)
        self._turn_start = self.robot.now() if turning else None
        self._after_motion = next_state
        self._enter("moving")

    def _landmark_position(self, name: str) -> NDArray[np.float64] | None:
        lid = self._landmark_ids.get(name)
        if lid is None:
            return None
        return self.ekf.landmark(lid).position

    def latest_estimates(self) -> dict[str, "LandmarkEstimate"]:
        """The last estimate of each recognized landmark, retired or active (a landmark that was
        moved and mapped again appears once, where it was mapped last)."""
        latest: dict[str, LandmarkEstimate] = {}
        for lm in (*self.ekf.retired, *self.ekf.landmarks):
            if lm.label is not None:
                latest.pop(lm.label, None)
                latest[lm.label] = lm
        return latest

    def resumed(self, reason: str) -> None:
        """Go on after waiting for something outside the mission (a node of its own that was
        gone): what the sensors gave meanwhile went unread, so their watchdogs start again now."""
        self._last_good_frame = self._last_scan_time = self.robot.now()
        self._log("resumed", reason)

    def _finish(self, status: Status, key: str, reason: str) -> None:
        self.robot.stop()
        self.reason = reason
        self._log("end", reason)
        self._say(key)
        self.status = status
        self._enter("done")

    def abort(self, reason: str, *, line: str = "timeout") -> None:
        """End a running mission now: failed, with ``reason``, and the robot says so (the line
        ``line`` of :data:`LINES`: ``timeout`` for the caller's time limit, ``connection_lost``
        for a robot that stopped answering)."""
        if self.status == "running":
            self._finish("failed", line, reason)

    # ------------------------------------------------------------------ the behaviour
    def tick(self) -> Status:
        """One control step: sense, decide, command. Never blocks."""
        if self.status != "running":
            return self.status
        try:
            scan, frame = self._sense()
            failure = self._sensor_failure()
            if failure is not None:
                self._log("sensor-failed", failure)
                self._finish("failed", "sensor_failed", failure)
                return self.status
            handler = getattr(self, f"_tick_{self.state}")
            handler(scan, frame)
        except RobotFault as fault:  # the body fell or its link is gone: nothing more to do
            self._log("robot-fault", fault.reason)
            self._finish("failed", fault.kind, fault.reason)
        return self.status

    def _tick_start(self, scan, frame) -> None:
        self._say("hello")
        self._enter("search")

    def _tick_moving(self, scan, frame) -> None:
        if self.robot.is_moving():
            return
        self._turn_start = None
        self._enter(self._after_motion)

    def _tick_search(self, scan, frame) -> None:
        if frame is None:
            return
        self._frames_seen_in_state += 1
        if self._frames_seen_in_state < 2:  # let the image settle after a motion
            return
        names = [lm.name for lm in self._candidates()]
        hit = self._recognize(frame, names)
        if hit is None:
            if self._frames_seen_in_state < 1 + self.config.looks_per_heading:
                return  # a far landmark is recognized in some frames, not in every one: look again
            self._nothing_here()
            return
        name, det = hit
        self._lost = None
        if not self._scan_matches(frame):
            self._log("no-scan", "the scan of this frame was lost: look again")
            return
        if self._announced != name:
            self._announced = name
            self._say("building_map")
            self._build_map()
            self._say("found")
        outcome = self._observe(name, det, frame)
        if outcome == "look-alike":  # the one refused at arrival: look on
            self._nothing_here()
            return
        # recognized but out of the laser's reach, or a board that looks too small for the laser
        # to see as one (a small or far one: few beams hit it, the rest pass beside it)
        small = float(np.ptp(det.outline[:, 0])) < self.config.min_outline_px
        if outcome == "out-of-reach" or (small and outcome not in ("used", "outside-gate", "no-scan")):
            self._walk_closer(name, det, frame)
            return
        if outcome not in ("used", "outside-gate"):  # the fix was rejected: not the board
            self._rejected_fix(name, det, frame)
            return
        self._rejections.pop(name, None)
        self._searched = 0.0
        self.target = name
        self._seen_from[name] = len(self.poses) - 1
        self._way_back = []
        self._last_seen = self._last_look = self.robot.now()
        self._heading.reset()
        self._progress = (self.robot.now(), math.inf)
        self._enter("approach")

    def _walk_closer(self, name: str, det: Detection, frame: CameraFrame) -> None:
        """Walk ``closer_step`` towards a recognized landmark (along the camera bearing of its
        outline's centre, or the nearest free heading), then look again."""
        self._searched = 0.0
        centre = det.outline.mean(axis=0)
        bearing = float(frame.camera.bearing(centre[0], centre[1]))
        step = self.config.closer_step
        heading = self._free_heading(bearing, step + self.config.safe_distance + 0.1)
        if not self._corridor_free(heading, step):  # nothing free that way: look elsewhere
            self._log("blocked", f"{name} at {math.degrees(bearing):+.0f} deg: no free way closer")
            self._nothing_here()
            return
        self._log("closer", f"{name} at {math.degrees(bearing):+.0f} deg, walking at "
                            f"{math.degrees(heading):+.0f} deg")
        # turn to the free heading, walk, then face the landmark's bearing again
        self.robot.command_step(Pose2(0.0, 0.0, heading))
        self.robot.command_step(Pose2(step, 0.0, 0.0))
        self._start_motion(Pose2(0.0, 0.0, float(wrap_angle(bearing - heading))), "search")

    def _nothing_here(self) -> None:
        """Nothing to go to in this view: turn right and look again, until a full turn (360
        degrees, less a quarter of one turn step for the turns' own error) has been searched."""
        step = math.radians(self.config.turn_deg)
        if self._searched >= 2 * math.pi - 0.25 * step:
            if self._lost is None and self.visited and not self._way_back:
                # nothing in view from where it reached the last landmark (the next one may be
                # out of recognition range from there): look from along the way it came, free
                self._way_back = self._waypoints_back(self._seen_from.get(self.visited[-1], 0))
            if self._way_back and self.relocations < self.config.max_relocations:
                self._look_again()
                return
            self._finish("failed", "none_found",
                         f"nothing recognized in a full turn ({math.degrees(self._searched):.0f} deg)")
            return
        self._say("no_object")
        self._turn_then(-step, "search", turning=True)

    def _rejected_fix(self, name: str, det: Detection, frame: CameraFrame) -> None:
        """A recognized landmark whose laser fix is not its board: look from a step to the side
        (the side the laser finds free), a few times; then search on."""
        n = self._rejections.get(name, 0) + 1
        self._rejections[name] = n
        centre = det.outline.mean(axis=0)
        bearing = float(frame.camera.bearing(centre[0], centre[1]))
        if n <= self.config.max_rejections and self._sidestep(bearing, n, f"{name}: the fix was rejected"):
            return
        self._log("ignored", f"{name}: no verified fix after {n} look(s); searching on")
        self._nothing_here()

    def _sidestep(self, bearing: float, n: int, why: str) -> bool:
        """Step ``sidestep`` metres across ``bearing`` (radians, robot frame) to a side whose
        corridor is free (left first on odd ``n``), then search; False when neither is free."""
        for side in (1.0, -1.0) if n % 2 else (-1.0, 1.0):
            heading = bearing + side * math.pi / 2
            if self._corridor_free(heading, self.config.sidestep):
                self._log("sidestep", f"{why}; looking from {self.config.sidestep:.2f} m to the "
                                      f"{'left' if side > 0 else 'right'}")
                c, s_ = math.cos(heading), math.sin(heading)
                self._start_motion(Pose2(self.config.sidestep * c, self.config.sidestep * s_, 0.0), "search")
                return True
        return False

    def _stalled(self, distance: float, bearing: float) -> None:
        """The approach has got no closer for ``stall_after`` seconds (the way is blocked where
        no detour is free): step aside and look again, ``max_stalls`` times; then stop."""
        assert self.target is not None
        name, cfg = self.target, self.config
        n = self._stalls.get(name, 0) + 1
        self._stalls[name] = n
        self.robot.stop()
        why = f"{name}: no closer in {cfg.stall_after:.0f} s, {distance:.2f} m away"
        self._log("stalled", why)
        if n <= cfg.max_stalls:
            self.target = None
            if self._sidestep(bearing, n, why):
                return
            self._step_back(0.2, "search")
            return
        self._finish("failed", "no_way", f"no way to {name}: the approach stalled {n} times")

    def _tick_approach(self, scan, frame) -> None:
        assert self.target is not None
        now = self.robot.now()
        cfg = self.config
        if frame is not None and now - self._last_look >= cfg.recognition_period:
            self._last_look = now
            hit = self._recognize(frame, [self.target])
            if hit is not None:
                self._last_seen = now
                if self._steady_since(min(frame.stamp, self._scan.stamp if self._scan is not None else frame.stamp)):
                    self._observe(self.target, hit[1], frame)
                else:
                    self._log("fix-skipped", f"{self.target}: turning (more than {cfg.max_fix_turn_deg:.1f} deg "
                                             f"since the frame), no fix")
        target = self._landmark_position(self.target)
        if target is None:
            self._enter("search")
            return
        fix = self._last_fix.get(self.target)
        if fix is not None and now - fix[0] <= 3.0 * cfg.recognition_period:
            target = fix[1]  # a fresh verified fix: where the laser saw the board a moment ago
        pose = self.pose
        dx, dy = target[0] - pose.x, target[1] - pose.y
        distance = math.hypot(dx, dy)
        if distance < self._progress[1] - 0.05:
            self._progress = (now, distance)
        elif now - self._progress[0] > cfg.stall_after:
            self._stalled(distance, float(wrap_angle(math.atan2(dy, dx) - pose.theta)))
            return
        # something solid (several beams) right before the body
        blocked = not self._corridor_free(0.0, 0.05, min_points=3)
        if distance <= cfg.safe_distance + 1e-3 or (blocked and distance <= cfg.near_distance):
            self.robot.stop()
            self._log("at-safe-distance", f"{self.target}: {distance:.2f} m by the estimate"
                                          f"{', the way ahead blocked' if blocked else ''}; measuring")
            self._verify_tries = 0
            self._lookalike_here = False
            self._enter("verify")
            return
        if distance > self.config.near_distance and now - self._last_seen > self.config.lost_after:
            self.robot.stop()
            self._log("lost", self.target)
            self._lost = self.target
            self._way_back = self._waypoints_back(self._seen_from.get(self.target, len(self.poses) - 1))
            self.target = None
            self._enter("search")
            return
        if self._walked_since_map >= self.config.map_every:
            self._build_map()
        wanted = float(wrap_angle(math.atan2(dy, dx) - pose.theta))
        error = self._free_heading(wanted, distance)
        w = self._heading.update(error)
        v = self.config.walk_speed * max(0.0, math.cos(error)) if abs(error) < math.radians(45) else 0.0
        v = min(v, max(0.02, distance - self.config.safe_distance))
        if blocked:  # never push: turn towards the free heading in place
            v = 0.0
        self.robot.command_velocity(v, w)

    def _free_heading(self, bearing: float, distance: float) -> float:
        """The heading (relative to the robot, radians) nearest to ``bearing`` along which the
        corridor of the robot's width is free for the next stretch, from the latest scan.

        Points near the landmark itself (within ``safe_distance`` of the way's end) do not
        block: the robot walks up to it. Isolated returns (:func:`confirmed_returns`) are
        already gone from the scan: a spurious echo is one beam, and with a few in every scan
        nearly every corridor would look blocked, which left the robot no free heading to walk
        around what is really there.
        """
        if self._scan is None:
            return bearing
        reach = min(0.8, max(0.0, distance - self.config.safe_distance - 0.1))
        if reach <= 0.05:
            return bearing
        for offset in np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90]):
            h = bearing + offset
            if self._corridor_free(h, reach):
                if offset != self._detour:
                    self._log("detour", f"{math.degrees(offset):+.0f} deg")
                    self._detour = offset
                return float(wrap_angle(h))
        return bearing

    def _free_length(self, heading: float, length: float, *,
                     ignore: tuple[NDArray[np.float64], float] | None = None) -> float:
        """How far (metres, at most ``length``) the body can walk along ``heading`` (radians,
        robot frame) before the corridor of :meth:`_corridor_free` meets an obstacle point;
        ``ignore``: ``(centre, radius)``, ``base_link``, leave the points there out (the board
        walked up to)."""
        along = self._corridor_points(heading, length, ignore=ignore)
        return length if along.size == 0 else max(0.0, min(length, float(along.min()) - self.config.body_radius))

    def _walk_to_board(self, heading: float, centre: NDArray[np.float64], radius: float) -> float:
        """How far the body (``body_radius``) can walk along ``heading`` (radians, robot frame)
        before it touches the obstacle points within ``radius`` of ``centre`` (``base_link``:
        the board walked up to, which :meth:`_free_length` leaves out)."""
        points = self._obstacle_points()
        near = points[np.linalg.norm(points - np.asarray(centre)[:2], axis=1) <= radius] if points.size else points
        return walk_before_touching(near, heading, self.config.body_radius, min_points=3)

    def _corridor_points(self, heading: float, length: float, *, contact_weight: int = 1,
                         ignore: tuple[NDArray[np.float64], float] | None = None) -> NDArray[np.float64]:
        """How far along ``heading`` the obstacle points inside its corridor lie, metres."""
        points = self._obstacle_points(contact_weight=contact_weight)
        if ignore is not None and points.size:
            points = points[np.linalg.norm(points - np.asarray(ignore[0])[:2], axis=1) > ignore[1]]
        if points.size == 0:
            return np.zeros(0)
        half_width = self.config.body_radius + self.config.clearance
        c, s_ = math.cos(heading), math.sin(heading)
        along = points[:, 0] * c + points[:, 1] * s_
        across = -points[:, 0] * s_ + points[:, 1] * c
        return along[(along > 0.0) & (along < length + self.config.body_radius) & (np.abs(across) < half_width)]

    def _corridor_free(self, heading: float, length: float, *, min_points: int = 1) -> bool:
        """Whether the latest scan shows fewer than ``min_points`` points in the corridor of the
        robot's width (plus the clearance) that runs ``length`` metres (plus the body's radius)
        along ``heading`` (radians, robot frame), the places where the bumper touched something
        included; True without either."""
        return self._corridor_points(heading, length, contact_weight=max(min_points, 1)).size < min_points

    def _obstacle_points(self, *, contact_weight: int = 1) -> NDArray[np.float64]:
        """``(n, 2)`` what is in the way, ``base_link``: the latest scan's points and the places
        the bumper touched (glass the laser does not see), each of those ``contact_weight``
        times (a contact blocks as several beams would)."""
        points = np.zeros((0, 2))
        if self._scan is not None:
            points = self.robot.base_T_laser.transform_points(self._scan.points())
        if len(self.contacts):
            touched = self.pose.inverse().transform_points(self.contacts.marks)
            points = np.vstack([points, np.repeat(touched, contact_weight, axis=0)])
        return points

    def _waypoints_back(self, since: int) -> list[NDArray[np.float64]]:
        """The way walked from ``poses[since]`` to now, reversed: points 0.25 m apart, then its start."""
        way = [p for _, p, _ in self.poses[since:]][::-1]
        points = [np.array([way[0].x, way[0].y])]
        for p in way[1:]:
            if math.hypot(p.x - points[-1][0], p.y - points[-1][1]) >= 0.25:
                points.append(np.array([p.x, p.y]))
        start = np.array([way[-1].x, way[-1].y])
        if np.linalg.norm(points[-1] - start) > 1e-6:
            points.append(start)
        return points[1:]

    def _look_again(self) -> None:
        """Recovery: walk back part of the way the robot came towards the lost landmark (that way
        was free): half of it the first time, the rest the next, leg by leg, each checked
        (:meth:`_tick_returning`); then search there again."""
        left = self.config.max_relocations - self.relocations
        self.relocations += 1
        n = math.ceil(len(self._way_back) / left)
        points, self._way_back = self._way_back[:n], self._way_back[n:]
        end = points[-1]
        what = self._lost or f"nothing in view after {self.visited[-1]}"
        self._log("look-again", f"{what}: back {len(points)} waypoints to ({end[0]:.2f}, {end[1]:.2f})")
        self._say("look_again")
        self._searched = 0.0
        self._return_to = list(points)
        self._enter("returning")

    def _tick_returning(self, scan, frame) -> None:
        """Walk back to the next waypoint of the way back: turn towards it first (the laser sees
        ahead, not behind), then walk the leg only when the scan shows its corridor free; a
        blocked leg (something moved into the way, or a contact there) ends the walk back, and
        the search goes on from here."""
        if not self._return_to:
            self._enter("search")
            return
        rel = self.pose.inverse().transform_points(self._return_to[0][None])[0]
        distance, bearing = float(np.hypot(*rel)), float(math.atan2(rel[1], rel[0]))
        if distance < 0.05:
            self._return_to.pop(0)
            return
        if abs(bearing) > math.radians(10.0):
            self._turn_then(bearing, "returning")
            return
        if not self._corridor_free(bearing, distance):
            self._log("blocked", f"the way back is blocked {distance:.2f} m ahead: searching from here")
            self._return_to = []
            self._enter("search")
            return
        self._return_to.pop(0)
        self.robot.command_step(Pose2(0.0, 0.0, bearing))
        self._start_motion(Pose2(distance, 0.0, 0.0), "returning")

    def _near_points(self, radius: float) -> NDArray[np.float64]:
        """The obstacle points (latest scan and contacts, ``base_link``) within ``radius`` metres."""
        points = self._obstacle_points()
        return points[np.hypot(points[:, 0], points[:, 1]) < radius]

    def _turn_then(self, angle: float, next_state: str, *, turning: bool = False) -> None:
        """Turn in place by ``angle`` (radians), then enter ``next_state``; when something is
        within the body's reach (its radius plus the clearance: a round body turning in place
        sweeps nothing farther), first step 0.1 m away from it where the corridor is free."""
        near = self._near_points(self.config.body_radius + self.config.clearance)
        if near.shape[0]:
            closest = near[np.argmin(np.hypot(near[:, 0], near[:, 1]))]
            away = float(math.atan2(-closest[1], -closest[0]))
            if self._corridor_free(away, 0.1):
                self._log("turn-clearance", f"an obstacle {float(np.hypot(*closest)):.2f} m away: stepping "
                                            f"away before turning")
                self.robot.command_step(Pose2(0.1 * math.cos(away), 0.1 * math.sin(away), 0.0))
        self._start_motion(Pose2(0.0, 0.0, angle), next_state, turning=turning)

    def _step_back(self, distance: float, next_state: str) -> None:
        """Back off ``distance`` metres, then enter ``next_state``; only as far as the corridor
        behind is free (the scan's edges and the contacts: the laser does not see straight
        behind, but the robot came that way), otherwise stay."""
        if self._corridor_free(math.pi, distance):
            self._start_motion(Pose2(-distance, 0.0, 0.0), next_state)
        else:
            self._log("blocked", f"no free way {distance:.2f} m back: staying")
            self._enter(next_state)

    def _tick_verify(self, scan, frame) -> None:
        """At the safe distance by the estimate: recognize the landmark again and measure the
        distance to its board with the laser; arrived when that is the safe distance."""
        assert self.target is not None
        cfg = self.config
        if frame is None:
            return
        self._frames_seen_in_state += 1
        if self._frames_seen_in_state < 2:  # let the image settle after a motion
            return
        name = self.target
        hit = self._recognize(frame, [name])
        located = None
        if hit is not None and not self._looks_like(name, hit[1], frame):
            hit = None
            self._lookalike_here = True
        if hit is not None:
            located, _ = self._fix(name, hit[1], frame)
        if located is None and self._frames_seen_in_state < 6:
            return  # a few frames to recognize it in
        self._verify_tries += 1
        if located is None:
            if self._verify_tries >= cfg.arrival_tries:
                self._unverified(name, "the landmark is not recognized with a verified laser fix")
                return
            self._log("verify", f"{name}: not seen from here; backing off 0.1 m to look again")
            self._step_back(0.1, "verify")
            return
        measured = located.observation.range
        error = measured - cfg.safe_distance
        within = abs(error) <= cfg.arrival_tolerance
        if within and (abs(error) <= 0.5 * cfg.arrival_tolerance or self._verify_tries >= cfg.arrival_tries):
            self._arrival_verified(name, located)
            return
        if self._verify_tries >= cfg.arrival_tries:
            self._unverified(name, f"the laser puts its board {measured:.2f} m away, not {cfg.safe_distance:.2f}")
            return
        # walk the difference along the landmark's bearing (forward, or back when too close)
        bearing = located.observation.bearing
        if error < 0:
            self._log("verify", f"{name}: the laser puts its board {measured:.2f} m away; backing {error:+.2f} m")
            self._step_back(-error, "verify")
            return
        # what stands in the way, the board itself aside (an oblique board's near edge is closer);
        # the board's own points (and the wall's beside it) only as far as the round body would
        # touch them (a board at 50-60 degrees to the line of sight has its near edge within the
        # body's radius to the side)
        board = (self.landmarks[name].width or 0.6) / 2 + 0.1
        walk = min(error, self._free_length(bearing, error, ignore=(located.point, board)),
                   self._walk_to_board(bearing, located.point, board))
        if walk < 0.02:
            if within:  # as close as the way allows, and within the tolerance
                self._arrival_verified(name, located)
                return
            self._unverified(name, f"the laser puts its board {measured:.2f} m away, and the way closer is blocked")
            return
        self._log("verify", f"{name}: the laser puts its board {measured:.2f} m away; walking {walk:+.2f} m")
        self.robot.command_step(Pose2(0.0, 0.0, bearing))
        self._start_motion(Pose2(walk, 0.0, 0.0), "verify")

    def _looks_like(self, name: str, detection: Detection, frame: CameraFrame) -> bool:
        """Whether the frame looks like ``name``'s training image where ``detection`` puts it
        (``min_appearance``; True when the image or the homography is unknown, or too little
        of the outline is in view to tell)."""
        image = self.landmarks[name].image
        if image is None or detection.homography is None:
            return True
        agreement = appearance_agreement(image, frame.image, detection.homography)
        if not agreement < self.config.min_appearance:  # NaN: cannot tell
            return True
        self._log("look-alike", f"{name}: the view correlates {agreement:.2f} with its image "
                                f"(needs {self.config.min_appearance:.2f}): another poster")
        return False

    def _arrival_verified(self, name: str, located) -> None:
        """The laser measured ``name``'s board at the safe distance: the arrival counts."""
        measured = located.observation.range
        self.ekf.update([located.observation])
        self.arrivals.append({"landmark": name, "t": round(self.robot.now(), 3), "laser_distance_m": round(measured, 3),
                              "bearing_deg": round(math.degrees(located.observation.bearing), 1)})
        self._log("arrival-verified", f"{name}: the laser puts its board {measured:.2f} m away")
        self._arrived()

    def _unverified(self, name: str, why: str) -> None:
        """The arrival at ``name`` could not be confirmed: search for it again once, then stop."""
        self._log("arrival-unverified", f"{name}: {why}")
        lid = self._landmark_ids.get(name)
        refused = self._refused.setdefault(name, [])
        if self._lookalike_here and lid is not None and len(refused) < self.config.max_lookalikes:
            # a look-alike was walked to: remember where, forget the landmark mapped there, and
            # search for the real one
            refused.append(np.array(self.ekf.retire(lid).position, dtype=float))
            self._landmark_ids.pop(name, None)
            self._log("look-alike-refused", f"{name}: a look-alike stands at ({refused[-1][0]:.2f}, "
                                            f"{refused[-1][1]:.2f}); searching for the landmark itself")
        else:
            rounds = self._verify_rounds.get(name, 0) + 1
            self._verify_rounds[name] = rounds
            if rounds >= 2:
                self._finish("failed", "not_verified", f"could not confirm the arrival at {name}: {why}")
                return
        self.target = None
        self._searched = 0.0
        self._step_back(0.2, "search")

    def _arrived(self) -> None:
        assert self.target is not None
        self.robot.stop()
        self.visited.append(self.target)
        self._log("arrived", self.target)
        lid = self._landmark_ids.get(self.target)
        if lid is not None:
            self.ekf.retire(lid)  # dynamic landmarks: the way back uses others
        self.target = None
        done_forward = sum(self.landmarks[n].role == "forward" for n in self.visited)
        if self.phase == "back":
            self._finish("succeeded", "ends", "every landmark reached, each at the safe distance by the laser")
            return
        if done_forward >= min(self.config.forward_landmarks, sum(lm.role == "forward" for lm in self.landmarks.values())):
            self._say("forward_ends")
            self.phase = "back"
            self._searched = 0.0
            self._turn_then(math.pi, "search")  # turning around is no search
            return
        self._say("too_close")
        self._searched = 0.0
        self._turn_then(-math.radians(self.config.turn_deg), "search", turning=True)
