"""Where a recognized object is: its bearing from the camera, its range from the laser.

The camera tells *which* object it sees and in which direction, the laser tells *how far*: the
humanoid paper's "position information provided by laser". :func:`locate_target` takes the
outline of a recognized object (four pixel corners, as a homography-based recognizer gives them),
the camera and a laser scan taken at the same instant, and returns a range-bearing observation of
the object's centre in ``base_link`` with its covariance, ready for :class:`~seeknav.slam.ekf.EkfSlam`.

The module sits in :mod:`seeknav.slam` because it makes the landmark observations the SLAM filter
consumes; it is independent of :mod:`seeknav.vision` (it needs an outline, not a recognizer), so the
recognizer, a log replay or a test can feed it.

Method
------
1. The outline's centre is the intersection of its diagonals, the image of the centre of a planar
   rectangle under any perspective (Hartley and Zisserman, 2nd ed., 2.3: incidence is preserved by a
   homography); the mean of the corners is not.
2. The bearing of that pixel through :meth:`PinholeCamera.bearing` is the direction of the object
   from the *camera's optical centre* (``camera.mount``), in ``base_link``; the corners' bearings give
   the outline's angular span.
3. Every valid beam of the scan (:meth:`LaserScan.valid_mask`: NaN, inf, zero and out-of-range
   readings are dropped) is moved into ``base_link`` through ``base_T_laser`` and seen from the camera
   centre; the beams whose end points fall inside the central ``span_fraction`` of the span,
   symmetric about the centre bearing, hit the object. Mounting offsets (parallax between laser and
   camera) are handled exactly.
4. The depth of the object along the centre ray is the median of those end points' projections on
   the ray (robust to beams that pass beside the object), and the object's centre is the point at
   that depth on the ray; it is returned as range and bearing from the ``base_link`` origin.

Covariance: in ray coordinates the depth variance is ``pi / (2 n) * s^2 + range_bias_sigma^2``, the
variance of the median of ``n`` samples of spread ``s = max(range_sigma, 1.4826 MAD)``, and the ray
direction's variance is ``(pixel_sigma * d bearing / d u)^2``; both are carried into ``(range,
bearing)`` from the ``base_link`` origin by the Jacobian of that change of origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.errors import BadInput
from seeknav.geometry import Pose2, wrap_angle
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import LaserScan
from seeknav.slam.errors import TargetNotLocalized
from seeknav.slam.observation import RangeBearing

__all__ = ["LocatedTarget", "locate_target", "outline_centre", "BoardCheck", "verify_board"]


@dataclass(frozen=True, slots=True, eq=False)
class LocatedTarget:
    """A recognized object located by camera and laser.

    Attributes
    ----------
    observation
        Range and bearing of the object's centre from the ``base_link`` origin, with covariance
        and the object's label.
    centre_pixel
        ``(2,)`` the outline's centre ``(u, v)``, pixels.
    camera_bearing
        Bearing of the centre ray from the camera's optical centre, in ``base_link``, radians.
    span
        ``(lo, hi)`` bearings of the outline's extreme corners relative to ``camera_bearing``, radians.
    depth
        Distance from the camera's optical centre to the object along the centre ray, metres.
    beams
        ``(n,)`` indices of the scan's beams that were used.
    depth_spread
        1.4826 times the median absolute deviation of the beams' depths, metres.
    """

    observation: RangeBearing
    centre_pixel: NDArray[np.float64]
    camera_bearing: float
    span: tuple[float, float]
    depth: float
    beams: NDArray[np.int64]
    depth_spread: float

    @property
    def point(self) -> NDArray[np.float64]:
        """``(2,)`` the object's centre in ``base_link``, metres."""
        return self.observation.point()


def outline_centre(outline: ArrayLike) -> NDArray[np.float64]:
    """The centre of a quadrilateral outline: the intersection of its diagonals.

    Parameters
    ----------
    outline
        ``(4, 2)`` pixel corners in order around the quadrilateral (an OpenCV outline: top-left,
        top-right, bottom-right, bottom-left).

    Returns
    -------
    ndarray, shape (2,)
        The centre, pixels. For a degenerate outline (parallel diagonals) the mean of the corners.

    Examples
    --------
    >>> outline_centre([[0, 0], [4, 0], [4, 2], [0, 2]])
    array([2., 1.])
    """
    q = _check_outline(outline)
    p, r = q[0], q[2] - q[0]
    s, t = q[1], q[3] - q[1]
    denom = r[0] * t[1] - r[1] * t[0]
    scale = max(float(np.ptp(q[:, 0])), float(np.ptp(q[:, 1])), 1e-12)
    if abs(denom) < 1e-9 * scale * scale:
        return q.mean(axis=0)
    a = ((s[0] - p[0]) * t[1] - (s[1] - p[1]) * t[0]) / denom
    return p + a * r


def locate_target(
    outline: ArrayLike,
    camera: PinholeCamera,
    scan: LaserScan,
    *,
    base_T_laser: Pose2 = Pose2(),
    label: str | None = None,
    span_fraction: float = 0.8,
    range_sigma: float = 0.01,
    range_bias_sigma: float = 0.0,
    pixel_sigma: float = 2.0,
    min_beams: int = 1,
) -> LocatedTarget:
    """Range and bearing of a recognized object from its outline and the laser scan.

    Parameters
    ----------
    outline
        ``(4, 2)`` pixel corners ``(u, v)`` of the object in the image of ``camera`` (a
        ``CameraFrame``'s ``camera``), in order around the outline.
    camera
        The camera that saw it, with its mounting ``base_T_camera``.
    scan
        A laser scan taken at (nearly) the same instant, in the ``laser`` frame.
    base_T_laser
        Where the laser sits on the robot.
    label
        The object's identity (its recognized name), copied into the observation.
    span_fraction
        Fraction, in ``(0, 1]``, of the outline's angular half-width (on its narrower side) used
        on each side of the centre ray: beams near the object's edges may pass beside it.
    range_sigma
        Standard deviation of one laser reading, metres (the URG-04LX: 0.01 m).
    range_bias_sigma
        Standard deviation of an error common to all beams (calibration, timing), metres.
    pixel_sigma
        Standard deviation of the outline centre, pixels.
    min_beams
        Fewest valid beams needed.

    Returns
    -------
    LocatedTarget
        The observation in ``base_link`` and how it was made.

    Raises
    ------
    BadInput
        For an outline that is not four finite corners, or bad options.
    TargetNotLocalized
        ``reason="outside_laser_fov"`` when no beam of the scan points into the span;
        ``reason="no_valid_beam"`` when fewer than ``min_beams`` valid readings lie in it.

    Examples
    --------
    A level camera and a laser, both at the base origin, and a wall 2 m ahead:

    >>> from seeknav.sensors import PinholeCamera, CameraMount, HOKUYO_URG04LX
    >>> cam = PinholeCamera.from_fov(640, 480, hfov_deg=60, mount=CameraMount(0, 0, 0.5))
    >>> scan = HOKUYO_URG04LX.scan(2.0 / np.cos(HOKUYO_URG04LX.angles()).clip(0.1))
    >>> hit = locate_target([[300, 200], [339, 200], [339, 280], [300, 280]], cam, scan, label="wall")
    >>> round(hit.observation.range, 3), round(hit.observation.bearing, 3), hit.observation.label
    (2.0, 0.0, 'wall')
    """
    q = _check_outline(outline)
    if not 0.0 < span_fraction <= 1.0:
        raise BadInput(f"span_fraction must be in (0, 1], got {span_fraction}", field="span_fraction")
    for name, value in (("range_sigma", range_sigma), ("pixel_sigma", pixel_sigma)):
        if not (math.isfinite(value) and value > 0):
            raise BadInput(f"{name} must be finite and > 0, got {value}", field=name)
    if not (math.isfinite(range_bias_sigma) and range_bias_sigma >= 0):
        raise BadInput(f"range_bias_sigma must be finite and >= 0, got {range_bias_sigma}", field="range_bias_sigma")
    if min_beams < 1:
        raise BadInput(f"min_beams must be >= 1, got {min_beams}", field="min_beams")

    centre = outline_centre(q)
    b_c = float(camera.bearing(centre[0], centre[1]))
    rel = wrap_angle(np.asarray(camera.bearing(q[:, 0], q[:, 1])) - b_c)
    lo, hi = float(np.min(rel)), float(np.max(rel))
    half = span_fraction * min(-lo, hi)
    if not half > 0:
        half = span_fraction * 0.5 * (hi - lo)  # the centre is not between the corners' bearings
    cam_xy = np.array([camera.mount.x, camera.mount.y])

    # beams that point into the span at all (directions only, ignoring parallax)
    beam_dirs = wrap_angle(scan.angles + base_T_laser.theta - b_c)
    if not np.any(np.abs(beam_dirs) <= max(half, abs(scan.angle_increment))):
        raise TargetNotLocalized("outside_laser_fov", f"no laser beam points into the outline's span "
                                 f"(bearing {b_c:.3f} rad +- {half:.3f})")
    ends, valid = scan.points_with_mask()
    idx = np.flatnonzero(valid)
    base_pts = base_T_laser.transform_points(ends[idx]) - cam_xy
    e = np.array([math.cos(b_c), math.sin(b_c)])
    depth = base_pts @ e
    side = base_pts @ np.array([-e[1], e[0]])
    with np.errstate(invalid="ignore", divide="ignore"):
        inside = (depth > 0) & (np.abs(np.arctan2(side, depth)) <= half)
    if int(inside.sum()) < min_beams:
        raise TargetNotLocalized(
            "no_valid_beam",
            f"{int(inside.sum())} valid beam(s) inside the outline's span, need {min_beams}",
        )
    used = idx[inside]
    depths = depth[inside]
    d = float(np.median(depths))
    spread = 1.4826 * float(np.median(np.abs(depths - d)))
    s = max(range_sigma, spread)
    var_d = math.pi / (2.0 * depths.size) * s * s + range_bias_sigma**2
    h = 0.5
    dbdu = float(wrap_angle(camera.bearing(centre[0] + h, centre[1]) - camera.bearing(centre[0] - h, centre[1]))) / (2 * h)
    var_b = (pixel_sigma * dbdu) ** 2

    # from the camera ray (depth d along bearing b_c from cam_xy) to range-bearing from the base origin
    p = cam_xy + d * e
    r = float(np.hypot(p[0], p[1]))
    if r < 1e-9:
        raise TargetNotLocalized("no_valid_beam", "the object would be at the base origin")
    beta = math.atan2(p[1], p[0])
    dp_dd = e
    dp_db = d * np.array([-e[1], e[0]])
    J_polar = np.array([[p[0] / r, p[1] / r], [-p[1] / (r * r), p[0] / (r * r)]])
    J = J_polar @ np.column_stack((dp_dd, dp_db))
    cov = J @ np.diag([var_d, var_b]) @ J.T
    obs = RangeBearing(r, beta, covariance=cov, label=label, stamp=scan.stamp)
    return LocatedTarget(
        observation=obs,
        centre_pixel=centre,
        camera_bearing=b_c,
        span=(lo, hi),
        depth=d,
        beams=used.astype(np.int64),
        depth_spread=spread,
    )


@dataclass(frozen=True, slots=True, eq=False)
class BoardCheck:
    """Whether the laser points within an outline's bearings are the recognized board.

    Attributes
    ----------
    ok
        True when they are (:func:`verify_board`).
    reason
        ``"board"`` when ``ok``; otherwise why not: ``"too_few_points"``, ``"occluded"`` (some
        of the points lie well in front of the others: something stands before the board),
        ``"not_straight"``, ``"not_facing"`` (the segment is seen too obliquely to show the
        texture), ``"in_front"`` / ``"behind"`` (one straight segment, but too near / too far
        for the width of the board the camera sees: an occluder before it, or what is behind a
        board the laser passes under or over).
    detail
        A readable sentence with the numbers.
    points
        ``(n, 2)`` the points used, ``base_link``, in beam order.
    normal
        ``(2,)`` the segment's unit normal, turned towards the camera, ``base_link`` (``None``
        without a fit).
    rms
        Root mean square distance of the points from their line, metres (``nan`` without a fit).
    width_ratio
        The angular width a board of the known width would have at the laser's segment, over
        the outline's angular width (``None`` when the width is unknown or there is no fit).
    centre
        ``(2,)`` where the centre ray meets the board's segment, ``base_link`` (when ``ok``).
    located
        The fix to use when ``ok``: the one checked, or, when points in front of the board
        were left out, the same fix moved onto the board's segment (its ``beams`` the board's).
    rejected
        How many points within the outline were left out as not the board's.
    """

    ok: bool
    reason: str
    detail: str
    points: NDArray[np.float64]
    normal: NDArray[np.float64] | None = None
    rms: float = float("nan")
    width_ratio: float | None = None
    centre: NDArray[np.float64] | None = None
    located: LocatedTarget | None = None
    rejected: int = 0


def verify_board(
    located: LocatedTarget,
    camera: PinholeCamera,
    scan: LaserScan,
    *,
    base_T_laser: Pose2 = Pose2(),
    width: float | None = None,
    edge_margin: float = 0.1,
    min_points: int = 5,
    max_rms: float = 0.03,
    max_step: float = 0.08,
    max_incidence: float = math.radians(75.0),
    width_tolerance: float = 0.2,
    min_coverage: float = 0.3,
) -> BoardCheck:
    """Check that the laser sees the recognized board where :func:`locate_target` put it.

    A fix is only as good as the return it is made of: the first return along the camera
    bearing may be a crate in front of the poster, or, where the laser passes under or over
    the poster, whatever stands behind it. The board is a flat rectangle, so the valid points
    whose bearings (from the camera's optical centre) fall inside the outline's angular span,
    less ``edge_margin`` of the span on each side, must

    1. be at least ``min_points``;
    2. form one straight segment: no step between consecutive points of more than
       ``max_step`` metres plus four beam spacings at their range plus four times the range
       noise (estimated from the points' consecutive differences): an occluder in front of
       part of the board, or a return passing beside it, makes one; and a total-least-squares
       line with residuals of at most ``max_rms`` metres rms;
    3. face the camera: the angle between the segment's normal and the line of sight to its
       centre at most ``max_incidence``;
    4. with the board's ``width`` known: subtend, at the segment's distance and in its
       orientation, the angular width the outline has, within a factor ``1 + width_tolerance``
       (a full occluder in front subtends too much, a return from behind too little).

    Where the points break into runs (something in front of part of the board), the farthest
    run that passes 2-4 and spans at least ``min_coverage`` of the outline's bearings is the
    board: the fix is moved onto it and the points in front are left out (and counted); when no
    run passes, the fix is rejected as ``"occluded"``.

    Parameters
    ----------
    located
        The fix to check (its centre ray and the outline's span).
    camera
        The camera that saw the outline (its mounting gives the optical centre).
    scan
        The scan the fix was made from.
    base_T_laser
        Where the laser sits on the robot.
    width
        The board's width, metres, when known.
    edge_margin, min_points, max_rms, max_step, max_incidence, width_tolerance, min_coverage
        As described above (fraction, count, metres, metres, radians, fraction, fraction).

    Returns
    -------
    BoardCheck
        The verdict, why, and the segment.

    Examples
    --------
    A 0.6 m board 2 m ahead, and the same fix with a crate 0.5 m in front of its left half:

    >>> from seeknav.sensors import PinholeCamera, CameraMount, HOKUYO_URG04LX
    >>> cam = PinholeCamera.from_fov(640, 480, hfov_deg=60, mount=CameraMount(0, 0, 0.5))
    >>> a = HOKUYO_URG04LX.angles()
    >>> r = 2.0 / np.cos(a).clip(0.1)
    >>> u = 320 + cam.fx * 0.3 / 2.0
    >>> outline = [[640 - u, 200], [u, 200], [u, 280], [640 - u, 280]]
    >>> scan = HOKUYO_URG04LX.scan(r)
    >>> verify_board(locate_target(outline, cam, scan), cam, scan, width=0.6).reason
    'board'
    >>> r2 = np.where((a > 0.0) & (a < 0.12), 1.5 / np.cos(a), r)
    >>> scan2 = HOKUYO_URG04LX.scan(r2)
    >>> check = verify_board(locate_target(outline, cam, scan2), cam, scan2, width=0.6)
    >>> check.ok, check.rejected > 0, round(check.located.observation.range, 2)   # the crate is left out
    (True, True, 2.0)
    """
    if not 0.0 <= edge_margin < 0.5:
        raise BadInput(f"edge_margin must be in [0, 0.5), got {edge_margin}", field="edge_margin")
    if width is not None and not (math.isfinite(width) and width > 0):
        raise BadInput(f"width must be a positive number of metres, got {width}", field="width")
    cam_xy = np.array([camera.mount.x, camera.mount.y])
    b_c = located.camera_bearing
    lo, hi = located.span
    cut = edge_margin * (hi - lo)
    ends, valid = scan.points_with_mask()
    beam = np.flatnonzero(valid)
    pts = base_T_laser.transform_points(ends[valid])
    rel = pts - cam_xy
    angle = np.asarray(wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - b_c))
    ahead = rel @ np.array([math.cos(b_c), math.sin(b_c)]) > 0
    inside = np.flatnonzero(ahead & (angle >= lo + cut) & (angle <= hi - cut))
    inside = inside[np.argsort(angle[inside])]
    if inside.size < min_points:
        return BoardCheck(False, "too_few_points", f"{inside.size} laser point(s) within the outline, need "
                          f"{min_points}", pts[inside].reshape(-1, 2))
    keep, breaks = _drop_isolated(pts[inside], cam_xy, abs(scan.angle_increment), max_step)
    inside = inside[keep]
    if inside.size < min_points:
        return BoardCheck(False, "too_few_points", f"{inside.size} laser point(s) within the outline, need "
                          f"{min_points}", pts[inside])
    groups = np.split(inside, np.flatnonzero(breaks) + 1)
    usable = hi - lo - 2 * cut
    opts = dict(cam_xy=cam_xy, b_c=b_c, outline_width=hi - lo, width=width, max_rms=max_rms,
                max_incidence=max_incidence, width_tolerance=width_tolerance)
    if len(groups) == 1:
        check = _segment_check(pts[inside], **opts)
        return check if not check.ok else replace(check, located=located)
    # an occluder before part of the board, or returns beside it: the board is the farthest
    # group that is one board segment and covers a good part of the outline
    depth = np.linalg.norm(pts[inside] - cam_xy, axis=1)
    jump = float(np.ptp(depth))
    for g in sorted(groups, key=lambda g: -float(np.median(np.linalg.norm(pts[g] - cam_xy, axis=1)))):
        cover = float(np.ptp(angle[g])) / max(usable, 1e-9) if g.size > 1 else 0.0
        if g.size < min_points or cover < min_coverage:
            continue
        check = _segment_check(pts[g], **opts)
        if check.ok:
            before = inside.size - g.size
            fix = _fix_on_line(located, check, cam_xy, beams=beam[g])
            return replace(check, located=fix, rejected=before,
                           detail=f"{before} of {inside.size} points within the outline lie up to {jump:.2f} m "
                                  f"before the board (an occluder) and were not used; {check.detail}")
    return BoardCheck(False, "occluded", f"the points within the outline break into {len(groups)} groups up to "
                      f"{jump:.2f} m apart, and none is the board", pts[inside])


def _segment_check(points: NDArray[np.float64], *, cam_xy, b_c, outline_width, width, max_rms, max_incidence,
                   width_tolerance) -> BoardCheck:
    """Whether one unbroken run of points is the board: straight, facing the camera, and (with
    ``width``) as wide as the outline says."""
    centre = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - centre, full_matrices=False)
    direction = vt[0]
    normal = np.array([-direction[1], direction[0]])
    if normal @ (cam_xy - centre) < 0:
        normal = -normal
    rms = float(sv[1] / math.sqrt(points.shape[0]))
    if rms > max_rms:
        return BoardCheck(False, "not_straight", f"the points within the outline are {100 * rms:.1f} cm rms off one "
                          f"line (at most {100 * max_rms:.1f})", points, normal, rms)
    sight = cam_xy - centre
    incidence = math.acos(float(np.clip(normal @ sight / np.linalg.norm(sight), -1.0, 1.0)))
    if incidence > max_incidence:
        return BoardCheck(False, "not_facing", f"the segment is seen {math.degrees(incidence):.0f} deg off its "
                          f"normal (at most {math.degrees(max_incidence):.0f})", points, normal, rms)
    # where the centre ray meets the segment's line
    e = np.array([math.cos(b_c), math.sin(b_c)])
    denom = float(e @ normal)
    t = float((centre - cam_xy) @ normal) / denom if abs(denom) > 1e-9 else float(np.linalg.norm(sight))
    mid = cam_xy + t * e
    if width is None:
        return BoardCheck(True, "board", f"{points.shape[0]} points on one line, {100 * rms:.1f} cm rms", points,
                          normal, rms, centre=mid)
    corners = np.array([mid - 0.5 * width * direction, mid + 0.5 * width * direction]) - cam_xy
    b = np.asarray(wrap_angle(np.arctan2(corners[:, 1], corners[:, 0]) - b_c))
    ratio = float(abs(b[1] - b[0]) / max(outline_width, 1e-9))
    detail = (f"a {width:.2f} m board there would look {ratio:.2f} times as wide as the outline "
              f"({points.shape[0]} points, {100 * rms:.1f} cm rms)")
    if ratio > 1.0 + width_tolerance:
        return BoardCheck(False, "in_front", "the return is in front of the board: " + detail, points, normal, rms,
                          ratio)
    if ratio < 1.0 / (1.0 + width_tolerance):
        return BoardCheck(False, "behind", "the return is behind the board: " + detail, points, normal, rms, ratio)
    return BoardCheck(True, "board", detail, points, normal, rms, ratio, centre=mid)


def _fix_on_line(located: LocatedTarget, check: BoardCheck, cam_xy: NDArray[np.float64], *,
                 beams: NDArray[np.int64]) -> LocatedTarget:
    """``located`` moved to where its centre ray meets the board's segment (``check.centre``)."""
    p = check.centre
    r = float(np.hypot(p[0], p[1]))
    obs = located.observation
    fixed = RangeBearing(r, math.atan2(p[1], p[0]), covariance=obs.covariance, label=obs.label, stamp=obs.stamp)
    return replace(located, observation=fixed, depth=float(np.linalg.norm(p - cam_xy)), beams=beams.astype(np.int64))


def _drop_isolated(board: NDArray[np.float64], cam_xy: NDArray[np.float64], increment: float, max_step: float):
    """Which board points to keep (not those that no neighbour is near: a spurious echo, a mixed
    pixel, one beam) and, between consecutive kept ones, where the run breaks: a step of more
    than ``max_step`` plus four beam spacings at their range plus four times the range noise
    (estimated from the consecutive depth differences)."""

    def breaks_of(points):
        depth = np.linalg.norm(points - cam_xy, axis=1)
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        noise = 1.4826 * float(np.median(np.abs(np.diff(depth)))) / math.sqrt(2.0) if steps.size else 0.0
        return steps > max_step + 4.0 * increment * np.maximum(depth[1:], depth[:-1]) + 4.0 * noise

    far = np.concatenate(([True], breaks_of(board), [True]))  # a missing neighbour is far
    keep = ~(far[:-1] & far[1:])
    return keep, breaks_of(board[keep])


def _check_outline(outline: ArrayLike) -> NDArray[np.float64]:
    try:
        q = np.array(outline, dtype=np.float64)
    except (TypeError, ValueError):
        raise BadInput("outline must be a (4, 2) array of pixel corners", field="outline") from None
    if q.shape != (4, 2):
        raise BadInput(f"outline must have shape (4, 2), got {q.shape}", field="outline")
    if not np.all(np.isfinite(q)):
        raise BadInput("outline corners must be finite", field="outline")
    return q
