"""Scenarios: a world, a robot and what it is asked to do, read from YAML.

A scenario file names the world (walls, boxes, posters/landmarks), the robot (kind, start
pose, laser, camera, motion noise), the goals, an optional driving script and a seed. The
format is documented, with a commented example, in the README ("Scenario files"); the shipped
scenarios live in ``seeknav/scenarios``. Any malformed file raises :class:`ConfigError`
with one line naming the file, the line and the field, e.g.
``lab.yaml:12: world.walls[3].end: expected a list of 2 numbers, got 'a'``.

Distances are metres, angles in the file are degrees (keys ending in ``_deg``).

An optional ``faults`` section injects the failures a robot meets (:class:`Faults`), all
drawn from the run's one seeded generator, so a seed gives the same faulty run::

    faults:
      laser: {drop_prob: 0.1, blind_sector_deg: [30, 60], spurious_prob: 0.01}
      camera: {black_prob: 0.1, overexposed_prob: 0.0, motion_blur_px: 0}
      motion: {wheel_slip_prob: 0.0, slip_scale: 0.0, kidnap_at_s: null, kidnap_to: null}
      world: {move_landmark: {name: F2, at_s: 30, to: [4.2, 1.5]}}

``laser.drop_prob`` loses whole scans, ``blind_sector_deg`` is a sector of the scanner
(laser frame, counter-clockwise from straight ahead) that reads 0 (no echo),
``spurious_prob`` is each beam's chance of a short reflection; ``camera.black_prob`` and
``overexposed_prob`` are each frame's chance of a black or saturated image, and
``motion_blur_px`` the length of the horizontal streak while turning at 1 rad/s;
``motion.wheel_slip_prob`` is the chance per 20 ms physics step that the wheels or feet slip
(the body keeps ``slip_scale`` of the motion, odometry all of it), ``kidnap_at_s`` with
``kidnap_to`` teleports the robot (truth only); ``world.move_landmark`` moves a poster during
the run (``facing_deg`` optional).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Callable

import numpy as np

from seeknav.assets import texture_path
from seeknav.errors import ConfigError
from seeknav.geometry import Pose2
# YAML with lines (file:line: field errors), shared with the recognition-trial manifests
from seeknav.io.text import read_text
from seeknav.io.yaml_lines import Fields as _Fields, YamlDoc as _Doc, describe_value as _kind, read_vector as _vector
from seeknav.limits import MAX_SPEED_MPS, MAX_TURN_RATE, MAX_WALK_STEP_M
from seeknav.sensors.camera import CameraMount, PinholeCamera, nao_head_camera, wheeled_robot_camera
from seeknav.sensors.laser import HOKUYO_URG04LX, SICK_LMS200_1DEG_181, LaserSpec
from seeknav.sim.motion import DifferentialDriveParams, HumanoidWalkParams
from seeknav.sim.world import POSTER_ROLES, Box, Poster, Wall, World

__all__ = [
    "Scenario",
    "RobotConfig",
    "LaserConfig",
    "CameraConfig",
    "ScriptCommand",
    "Faults",
    "LaserFaults",
    "CameraFaults",
    "MotionFaults",
    "LandmarkMove",
    "load_scenario",
    "parse_scenario",
    "scenario_names",
    "scenario_path",
]

LASER_MODELS: dict[str, LaserSpec] = {"urg-04lx": HOKUYO_URG04LX, "sick-lms200": SICK_LMS200_1DEG_181}
CAMERA_MODELS: dict[str, Callable[..., PinholeCamera]] = {"nao": nao_head_camera, "wheeled": wheeled_robot_camera}
SCRIPT_COMMANDS = ("forward", "turn_deg", "wait", "velocity")


@dataclass(frozen=True, slots=True)
class LaserConfig:
    """The simulated laser: its spec, mounting and errors."""

    spec: LaserSpec = HOKUYO_URG04LX
    base_T_laser: Pose2 = field(default_factory=Pose2.identity)
    height: float = 0.3
    range_noise: float = 0.01
    dropout_prob: float = 0.002
    drop_prob: float = 0.0


@dataclass(frozen=True, slots=True)
class CameraConfig:
    """The simulated camera: intrinsics and mounting, frame rate and image errors."""

    camera: PinholeCamera = field(default_factory=nao_head_camera)
    rate_hz: float = 5.0
    noise_sigma: float = 2.0
    blur_sigma: float = 0.0
    lighting_sigma: float = 0.05


@dataclass(frozen=True, slots=True)
class RobotConfig:
    """The simulated robot."""

    kind: str
    start: Pose2
    radius: float
    laser: LaserConfig
    camera: CameraConfig | None
    drive: DifferentialDriveParams = field(default_factory=DifferentialDriveParams)
    walk: HumanoidWalkParams = field(default_factory=HumanoidWalkParams)


@dataclass(frozen=True, slots=True)
class ScriptCommand:
    """One line of a driving script: ``forward`` (m), ``turn_deg`` (deg), ``wait`` (s), or
    ``velocity`` ``(v, w)`` for ``duration`` seconds."""

    kind: str
    value: float | tuple[float, float]
    duration: float = 0.0


@dataclass(frozen=True, slots=True)
class LaserFaults:
    """Laser failures.

    Parameters
    ----------
    drop_prob
        Chance that a whole scan is lost (on top of ``robot.laser.drop_prob``).
    blind_sector
        ``(start, end)`` beam angles (radians, laser frame, counter-clockwise, ``start < end``)
        between which nothing comes back: the beams read 0, the URG's error code (a dirty
        window, a cable in front of the scanner); ``None`` for none.
    spurious_prob
        Each beam's chance of a spurious short reflection (dust, rain, a cable): a range drawn
        uniformly between the scanner's minimum and the true range.
    """

    drop_prob: float = 0.0
    blind_sector: tuple[float, float] | None = None
    spurious_prob: float = 0.0


@dataclass(frozen=True, slots=True)
class CameraFaults:
    """Camera failures.

    Parameters
    ----------
    black_prob, overexposed_prob
        Each frame's chance of being black (a lost exposure) or saturated (a light in the lens).
    motion_blur_px
        Length of the horizontal motion streak, pixels, when the robot turns at 1 rad/s; it
        scales with the true turn rate. 0 for none.
    """

    black_prob: float = 0.0
    overexposed_prob: float = 0.0
    motion_blur_px: float = 0.0


@dataclass(frozen=True, slots=True)
class MotionFaults:
    """Motion failures.

    Parameters
    ----------
    wheel_slip_prob
        Chance per physics step (20 ms) that the wheels (or feet) slip: odometry reports the
        whole motion, the body makes only ``slip_scale`` of it.
    slip_scale
        Fraction of the motion the body makes while slipping (0: it stays in place).
    kidnap_at_s, kidnap_to
        At ``kidnap_at_s`` seconds the robot is carried to ``kidnap_to`` (``map_T_base``):
        the truth jumps, odometry does not. ``None`` for no kidnapping.
    """

    wheel_slip_prob: float = 0.0
    slip_scale: float = 0.0
    kidnap_at_s: float | None = None
    kidnap_to: Pose2 | None = None


@dataclass(frozen=True, slots=True)
class LandmarkMove:
    """A poster moved during the run: ``name`` goes to ``to`` (m, map frame) at ``at_s``
    seconds, facing ``facing`` (radians; ``None`` keeps its direction)."""

    name: str
    at_s: float
    to: tuple[float, float]
    facing: float | None = None


@dataclass(frozen=True, slots=True)
class Faults:
    """The faults injected into a run (all off by default); see the module docstring."""

    laser: LaserFaults = field(default_factory=LaserFaults)
    camera: CameraFaults = field(default_factory=CameraFaults)
    motion: MotionFaults = field(default_factory=MotionFaults)
    move_landmark: LandmarkMove | None = None

    @property
    def any(self) -> bool:
        """Whether any fault is on."""
        return self != Faults()


@dataclass(frozen=True, slots=True, eq=False)
class Scenario:
    """A world, a robot in it, goals and a script."""

    name: str
    description: str
    seed: int
    world: World
    robot: RobotConfig
    goals: tuple[tuple[float, float], ...] = ()
    script: tuple[ScriptCommand, ...] = ()
    source: str = "<memory>"
    faults: Faults = field(default_factory=Faults)


MAX_HEIGHT = 100.0
"""Largest height, width or elevation (metres) of a wall, box, poster or sensor."""
MAX_MOUNT = 10.0
"""Farthest a sensor may sit from the robot's centre, metres."""
MAX_DURATION_S = 86_400.0
"""Longest script step or fault time, seconds (a day)."""
ANGLE_DEG = {"min": -3600.0, "max": 3600.0}
"""The range of an angle given in degrees (ten turns either way)."""


def _within(doc: _Doc, f: _Fields, key: str, n: int, default: object, lo: float, hi: float, *,
            last_max: float | None = None) -> tuple[float, ...]:
    """``n`` numbers of field ``key``, each in ``[lo, hi]`` (the last in ``[lo, last_max]``
    when given, or ``[-last_max, last_max]`` when ``lo`` is negative)."""
    values = f.vector(key, n, default)
    for i, v in enumerate(values):
        top = last_max if (last_max is not None and i == n - 1) else hi
        bottom = -top if lo < 0 else lo
        if not bottom <= v <= top:
            raise doc.error(f"{f.path}.{key}" if f.path else key, f"[{i}] = {v:g} is out of range [{bottom:g}, {top:g}]")
    return values


def _pose(f: _Fields, key: str, default: Pose2 | None = None) -> Pose2:
    if not f.has(key) and default is not None:
        f.used.add(key)
        return default
    g = f.mapping(key, optional=False)
    pose = Pose2(g.number("x", 0.0, min=-MAX_EXTENT, max=MAX_EXTENT), g.number("y", 0.0, min=-MAX_EXTENT, max=MAX_EXTENT),
                 math.radians(g.number("theta_deg", 0.0, **ANGLE_DEG)))
    g.finish()
    return pose


def _texture(doc: _Doc, name: str, path: str) -> np.ndarray:
    """The grey texture ``name``: a file beside the scenario (in its folder or below), else a
    shipped texture. An absolute path or one that leaves the scenario's folder (``..``, or a
    symbolic link out of it) is refused without looking at it, so the error says nothing about
    files elsewhere."""
    rel = Path(name)
    if not name or rel.is_absolute() or ".." in rel.parts or "\0" in name:
        raise doc.error(path, f"{name!r}: a texture is a file name beside the scenario (no absolute path, no '..')")
    candidate: Path | None = None
    if doc.source not in ("<memory>", "<string>"):
        folder = Path(doc.source).resolve().parent
        local = (folder / rel).resolve()
        if local.is_relative_to(folder):
            if local.is_file():
                candidate = local
        else:
            raise doc.error(path, f"{name!r} leads out of the scenario's folder")
    if candidate is None:
        try:
            candidate = texture_path(name)
        except FileNotFoundError as exc:
            raise doc.error(path, str(exc)) from None
    from seeknav.errors import BadInput
    from seeknav.io.images import read_gray  # quiet about broken files (libpng prints its errors itself)

    try:
        image = read_gray(candidate)
    except BadInput as exc:
        raise doc.error(path, f"{name!r}: {exc.message}") from None
    if image.size == 0 or min(image.shape) < 8:
        raise doc.error(path, f"{name!r} is not a readable image of at least 8x8 pixels")
    return image


# ------------------------------------------------------------------------------- sections
def _world(doc: _Doc, f: _Fields) -> tuple[list[Wall], list[Box]]:
    walls: list[Wall] = []
    boxes: list[Box] = []
    default_height = f.number("wall_height", 2.5, positive=True, max=MAX_HEIGHT)
    for path, item in f.items("walls"):
        w = _Fields(doc, item, path)
        height = w.number("height", default_height, positive=True, max=MAX_HEIGHT)
        glass = w.boolean("glass", False)
        shade = w.number("shade", 0.62, min=0.0, max=1.0)
        if w.has("polyline"):
            raw = w.raw("polyline")
            if not isinstance(raw, list) or len(raw) < 2:
                raise doc.error(f"{path}.polyline", f"expected a list of at least 2 points, got {_kind(raw)}")
            pts = [_vector(doc, p, f"{path}.polyline[{i}]", 2) for i, p in enumerate(raw)]
            if w.boolean("closed", False):
                pts.append(pts[0])
            for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
                if a == b:
                    raise doc.error(f"{path}.polyline[{i + 1}]", "repeats the previous point")
                walls.append(Wall(a, b, height=height, glass=glass, shade=shade))
        else:
            a, b = w.vector("start", 2), w.vector("end", 2)
            if a == b:
                raise doc.error(f"{path}.end", "equals start")
            walls.append(Wall(a, b, height=height, glass=glass, shade=shade))
        w.finish()
    for path, item in f.items("boxes"):
        b = _Fields(doc, item, path)
        size = b.vector("size", 2)
        if min(size) <= 0:
            raise doc.error(f"{path}.size", f"must be positive, got {list(size)}")
        boxes.append(
            Box(
                b.vector("center", 2),
                size,
                yaw=math.radians(b.number("yaw_deg", 0.0, **ANGLE_DEG)),
                height=b.number("height", 0.6, positive=True, max=MAX_HEIGHT),
                shade=b.number("shade", 0.38, min=0.0, max=1.0),
            )
        )
        b.finish()
    f.finish()
    return walls, boxes


def _posters(doc: _Doc, f: _Fields, key: str) -> list[Poster]:
    posters: list[Poster] = []
    names: set[str] = set()
    for path, item in f.items(key):
        p = _Fields(doc, item, path)
        name = p.string("name")
        if name in names:
            raise doc.error(f"{path}.name", f"{name!r} is used twice")
        names.add(name)
        texture_name = p.string("texture")
        texture = _texture(doc, texture_name, f"{path}.texture")
        posters.append(
            Poster.facing(
                name,
                texture,
                center=p.vector("center", 2),
                facing=math.radians(p.number("facing_deg", **ANGLE_DEG)),
                width=p.number("width", positive=True, max=MAX_HEIGHT),
                bottom=p.number("bottom", 0.3, min=0.0, max=MAX_HEIGHT),
                role=p.string("role", "decor", choices=POSTER_ROLES),
                texture_name=texture_name,
            )
        )
        p.finish()
    return posters


def _robot(doc: _Doc, f: _Fields) -> RobotConfig:
    kind = f.string("kind", choices=("differential", "humanoid"))
    start = _pose(f, "start", Pose2.identity())
    radius = f.number("radius", 0.2 if kind == "humanoid" else 0.25, positive=True, max=5.0)

    lf = f.mapping("laser")
    spec = LASER_MODELS[lf.string("model", "urg-04lx", choices=tuple(LASER_MODELS))]
    laser = LaserConfig(
        spec=spec,
        base_T_laser=_pose(lf, "mount", Pose2.identity()),
        height=lf.number("height", 0.56 if kind == "humanoid" else 0.3, positive=True, max=MAX_HEIGHT),
        range_noise=lf.number("range_noise", 0.01, min=0.0, max=1.0),
        dropout_prob=lf.number("dropout_prob", 0.002, min=0.0, max=1.0),
        drop_prob=lf.number("drop_prob", 0.0, min=0.0, max=1.0),
    )
    lf.finish()

    camera: CameraConfig | None = None
    if f.has("camera") and f.data["camera"] is None:
        f.used.add("camera")
    else:
        cf = f.mapping("camera")
        model = cf.string("model", "nao" if kind == "humanoid" else "wheeled", choices=tuple(CAMERA_MODELS))
        cam = CAMERA_MODELS[model]()
        if cf.has("mount"):
            mf = cf.mapping("mount")
            m = cam.mount
            cam = cam.with_mount(
                CameraMount(
                    x=mf.number("x", m.x, min=-MAX_MOUNT, max=MAX_MOUNT),
                    y=mf.number("y", m.y, min=-MAX_MOUNT, max=MAX_MOUNT),
                    z=mf.number("z", m.z, positive=True, max=MAX_MOUNT),
                    yaw=math.radians(mf.number("yaw_deg", math.degrees(m.yaw), **ANGLE_DEG)),
                    pitch=0.0,
                )
            )
            mf.finish()
        camera = CameraConfig(
            camera=cam,
            rate_hz=cf.number("rate_hz", 5.0, positive=True, max=100.0),
            noise_sigma=cf.number("noise_sigma", 2.0, min=0.0, max=255.0),
            blur_sigma=cf.number("blur_sigma", 0.0, min=0.0, max=50.0),
            lighting_sigma=cf.number("lighting_sigma", 0.05, min=0.0, max=1.0),
        )
        cf.finish()

    mo = f.mapping("motion")
    if kind == "differential":
        d = DifferentialDriveParams()
        drive = DifferentialDriveParams(
            max_speed=mo.number("max_speed", d.max_speed, positive=True, max=MAX_SPEED_MPS),
            max_turn_rate=mo.number("max_turn_rate", d.max_turn_rate, positive=True, max=MAX_TURN_RATE),
            max_accel=mo.number("max_accel", d.max_accel, positive=True, max=100.0),
            max_turn_accel=mo.number("max_turn_accel", d.max_turn_accel, positive=True, max=200.0),
            odom_noise=tuple(_within(doc, mo, "odom_noise", 4, list(d.odom_noise), 0.0, 1.0)),  # type: ignore[arg-type]
        )
        walk = HumanoidWalkParams()
    else:
        h = HumanoidWalkParams()
        sn = _within(doc, mo, "step_noise", 3, [h.step_noise[0], h.step_noise[1], math.degrees(h.step_noise[2])],
                     0.0, 1.0, last_max=90.0)
        walk = HumanoidWalkParams(
            step_period=mo.number("step_period", h.step_period, min=0.05, max=10.0),
            max_step_x=mo.number("max_step_x", h.max_step_x, positive=True, max=MAX_WALK_STEP_M),
            max_step_y=mo.number("max_step_y", h.max_step_y, positive=True, max=MAX_WALK_STEP_M),
            max_step_theta=math.radians(mo.number("max_step_theta_deg", math.degrees(h.max_step_theta), positive=True,
                                                  max=180.0)),
            drift_deg_per_m=mo.number("drift_deg_per_m", h.drift_deg_per_m, min=-90.0, max=90.0),
            step_noise=(sn[0], sn[1], math.radians(sn[2])),
        )
        drive = DifferentialDriveParams()
    mo.finish()
    f.finish()
    return RobotConfig(kind=kind, start=start, radius=radius, laser=laser, camera=camera, drive=drive, walk=walk)


def _script(doc: _Doc, f: _Fields) -> list[ScriptCommand]:
    out: list[ScriptCommand] = []
    for path, item in f.items("script"):
        s = _Fields(doc, item, path)
        kinds = [k for k in SCRIPT_COMMANDS if s.has(k)]
        if len(kinds) != 1:
            raise doc.error(path, f"each script line needs exactly one of {', '.join(SCRIPT_COMMANDS)}")
        kind = kinds[0]
        if kind == "velocity":
            out.append(ScriptCommand("velocity", tuple(_within(doc, s, "velocity", 2, ..., -MAX_SPEED_MPS, MAX_SPEED_MPS,
                                                       last_max=MAX_TURN_RATE)),
                                     s.number("duration", positive=True, max=MAX_DURATION_S)))  # type: ignore[arg-type]
        elif kind == "wait":
            out.append(ScriptCommand("wait", s.number("wait", positive=True, max=MAX_DURATION_S)))
        else:
            bound = ANGLE_DEG if kind == "turn_deg" else {"min": -MAX_EXTENT, "max": MAX_EXTENT}
            out.append(ScriptCommand(kind, s.number(kind, **bound)))
        s.finish()
    return out


def _optional(f: _Fields, key: str) -> bool:
    """Whether ``key`` is given and not null (a null or missing key is marked as read)."""
    return f.raw(key, None) is not None


def _faults(doc: _Doc, f: _Fields, posters: list[Poster]) -> Faults:
    prob = {"min": 0.0, "max": 1.0}
    lf = f.mapping("laser")
    sector = None
    if _optional(lf, "blind_sector_deg"):
        a, b = lf.vector("blind_sector_deg", 2)
        if not 0 < b - a < 360:
            raise doc.error(f"{lf.path}.blind_sector_deg", f"needs start < end < start + 360, got {[a, b]}")
        sector = (math.radians(a), math.radians(b))
    laser = LaserFaults(drop_prob=lf.number("drop_prob", 0.0, **prob), blind_sector=sector,
                        spurious_prob=lf.number("spurious_prob", 0.0, **prob))
    lf.finish()

    cf = f.mapping("camera")
    camera = CameraFaults(black_prob=cf.number("black_prob", 0.0, **prob),
                          overexposed_prob=cf.number("overexposed_prob", 0.0, **prob),
                          motion_blur_px=cf.number("motion_blur_px", 0.0, min=0.0, max=1000.0))
    if camera.black_prob + camera.overexposed_prob > 1:
        raise doc.error(f"{cf.path}.overexposed_prob", "black_prob + overexposed_prob must be <= 1")
    cf.finish()

    mf = f.mapping("motion")
    kidnap_at = kidnap_to = None
    if _optional(mf, "kidnap_at_s"):
        kidnap_at = mf.number("kidnap_at_s", min=0.0, max=MAX_DURATION_S)
        if not _optional(mf, "kidnap_to"):
            raise doc.error(f"{mf.path}.kidnap_to", "missing (kidnap_at_s needs a pose {x, y, theta_deg})")
        kidnap_to = _pose(mf, "kidnap_to")
    elif _optional(mf, "kidnap_to"):
        raise doc.error(f"{mf.path}.kidnap_at_s", "missing (kidnap_to needs a time)")
    motion = MotionFaults(wheel_slip_prob=mf.number("wheel_slip_prob", 0.0, **prob),
                          slip_scale=mf.number("slip_scale", 0.0, **prob), kidnap_at_s=kidnap_at, kidnap_to=kidnap_to)
    mf.finish()

    wf = f.mapping("world")
    move = None
    if _optional(wf, "move_landmark"):
        m = wf.mapping("move_landmark")
        if not posters:
            raise doc.error(m.path, "the world has no landmark to move")
        name = m.string("name", choices=tuple(p.name for p in posters))
        facing = math.radians(m.number("facing_deg", **ANGLE_DEG)) if _optional(m, "facing_deg") else None
        move = LandmarkMove(name=name, at_s=m.number("at_s", min=0.0, max=MAX_DURATION_S), to=tuple(m.vector("to", 2)),  # type: ignore[arg-type]
                            facing=facing)
        m.finish()
    wf.finish()
    f.finish()
    return Faults(laser=laser, camera=camera, motion=motion, move_landmark=move)


def parse_scenario(text: str, *, source: str = "<string>") -> Scenario:
    """Build a :class:`Scenario` from YAML text; ``source`` names the file in errors.

    Raises
    ------
    ConfigError
        For any malformed, missing or unknown field, naming file, line and field.
    """
    doc = _Doc(text, source)
    top = _Fields(doc, doc.data, "")
    name = top.string("name")
    description = top.string("description", "")
    seed = top.integer("seed", 0)
    if not 0 <= seed < 2**63:
        raise doc.error("seed", f"must be in [0, 2**63), got {seed}")
    _check_extent(doc)
    walls, boxes = _world(doc, top.mapping("world", optional=False))
    posters = _posters(doc, top, "landmarks")
    robot = _robot(doc, top.mapping("robot", optional=False))
    goals = tuple(tuple(_vector(doc, g, p, 2)) for p, g in top.items("goals"))
    script = _script(doc, top)
    faults = _faults(doc, top.mapping("faults"), posters) if _optional(top, "faults") else Faults()
    top.finish()
    try:  # what the world model itself rejects (a box too thin to have four distinct corners...)
        world = World(walls=tuple(walls), boxes=tuple(boxes), posters=tuple(posters))
        world.obstacle_segments()
    except ValueError as exc:
        raise doc.error("world", str(exc)) from None
    scenario = Scenario(
        name=name,
        description=description,
        seed=seed,
        world=world,
        robot=robot,
        goals=goals,  # type: ignore[arg-type]
        script=tuple(script),
        source=source,
        faults=faults,
    )
    _check_free(doc, scenario, scenario.robot.start, "robot.start")
    if faults.motion.kidnap_to is not None:
        _check_free(doc, scenario, faults.motion.kidnap_to, "faults.motion.kidnap_to")
    return scenario


MAX_EXTENT = 10_000.0
"""Largest coordinate or size (metres) a scenario may give: a world beyond it is a typo, and
its maps would not fit in memory."""


def _check_extent(doc: _Doc) -> None:
    """Reject a number in the world, the landmarks, the goals or the start pose beyond :data:`MAX_EXTENT`."""

    def walk(value: object, path: str) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                if not str(key).endswith("_deg"):
                    walk(item, f"{path}.{key}" if path else str(key))
        elif isinstance(value, list):
            for i, item in enumerate(value):
                walk(item, f"{path}[{i}]")
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) > MAX_EXTENT:
            raise doc.error(path, f"{value:g} m is beyond the {MAX_EXTENT:g} m a scenario may span")

    data = doc.data if isinstance(doc.data, dict) else {}
    for key in ("world", "landmarks", "goals"):
        walk(data.get(key), key)
    faults = data.get("faults")
    if isinstance(faults, dict):  # the places a fault puts the robot or a landmark
        for path in ("motion.kidnap_to", "world.move_landmark.to"):
            value: object = faults
            for key in path.split("."):
                value = value.get(key) if isinstance(value, dict) else None
            walk(value, f"faults.{path}")
    robot = data.get("robot")
    if isinstance(robot, dict):
        walk(robot.get("start"), "robot.start")


def _check_free(doc: _Doc, scenario: Scenario, pose: Pose2, path: str) -> None:
    """Reject a robot pose (field ``path``) where the body overlaps an obstacle."""
    from seeknav.sim.collision import distance_to_segments  # local: keeps the parser light
    from seeknav.sim.raycast import cast_rays

    world = scenario.world
    for i, box in enumerate(world.boxes):
        if box.contains(pose.translation):
            raise doc.error(path, f"the robot starts inside box world.boxes[{i}]")
    segs = world.obstacle_segments()
    if segs.size:
        d = distance_to_segments(pose.translation, segs)
        if d < scenario.robot.radius:
            raise doc.error(path, f"the robot ({scenario.robot.radius:g} m radius) overlaps an obstacle there")
    walls = np.array([(*w.start, *w.end) for w in world.walls], dtype=np.float64).reshape(-1, 4)
    if len(walls):
        n = 72
        ranges, _ = cast_rays(pose.translation, 0.0, angle_min=0.0, angle_increment=2 * math.pi / n, n_rays=n,
                              segments=walls)
        escaping = int(np.isinf(ranges).sum())
        if escaping > n // 2:
            raise doc.error(path, f"the robot is outside the walls ({escaping} of {n} directions from it "
                                  "meet no wall)")


def scenario_names() -> list[str]:
    """Names of the shipped scenarios."""
    folder = resources.files("seeknav").joinpath("scenarios")
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a shipped scenario by name, or the given path when it is a file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise ConfigError("no such scenario file", source=path)
        return path
    shipped = Path(str(resources.files("seeknav").joinpath("scenarios", f"{name_or_path}.yaml")))
    if not shipped.is_file():
        raise ConfigError(
            f"unknown scenario {str(name_or_path)!r}; shipped: {', '.join(scenario_names())}", field="scenario"
        )
    return shipped


MAX_SCENARIO_BYTES = 1 << 20
"""Largest scenario file read (1 MiB: some 20 000 walls; the shipped ones are a few KB)."""


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``nao-three-landmarks``) or a scenario file by path."""
    path = scenario_path(name_or_path)
    text = read_text(path, error=ConfigError, max_bytes=MAX_SCENARIO_BYTES)
    return parse_scenario(text, source=str(path))
