"""Obstacles that only the bumper finds (glass, a low step): where a contact says they are.

A contact tells the robot that something stands just ahead of its body (or behind, when it
was backing), not how far that something extends. A glass pane is hit at one point and then,
when only that point is marked, again a little further along, each time the planner finds the
gap beside the last mark. :func:`contact_marks` marks, for each contact, a straight piece of
obstacle across the direction of travel (``half_length`` either way of the touched point);
contacts that lie close together are taken as one straight obstacle (a pane is flat): the
line fitted through their touched points is marked from end to end and beyond each end by
``extend``. The points it returns go into a costmap's mark layer
(:meth:`~seeknav.planning.costmap.Costmap.mark_points`), which the laser never clears.

How far a pane goes on beyond what the contacts prove, one contact cannot tell: a pane touched
near one end and marked 0.6 m either way is touched again at its other end when the detour
goes round the short mark (the lab's 1.4 m pane, touched near one end at about 45 degrees, was
touched again at its other end in 4 of 5 runs, also when only the piece across the way was
assumed 1.5 m long; with the fan assumed 1.0 m long, in none). :class:`ContactMemory` with
``assumed_length`` also gives **provisional** marks, the same pieces and fan ``assumed_length``
either way
(:meth:`~seeknav.planning.costmap.Costmap.set_provisional_marks`): the planner keeps clear
of them while that leaves a way, and drops them when they close the only one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.geometry import Pose2

__all__ = ["touched_point", "contact_marks", "ContactMemory"]


def touched_point(map_T_base_xy_theta: ArrayLike, *, reach: float, forward: bool = True) -> NDArray[np.float64]:
    """``(2,)`` the point a contact touched: ``reach`` metres ahead of the body's centre along
    its heading (behind it when it was not driving forward), map frame.

    Parameters
    ----------
    map_T_base_xy_theta
        ``(x, y, theta)`` of the body when it touched, metres and radians.
    reach
        The body's radius (plus half a map cell), metres.
    forward
        Whether it was driving forward.
    """
    x, y, theta = (float(v) for v in np.asarray(map_T_base_xy_theta, dtype=float).reshape(3))
    a = theta if forward else theta + math.pi
    return np.array([x + reach * math.cos(a), y + reach * math.sin(a)])


def contact_marks(points: ArrayLike, headings: ArrayLike, *, half_length: float = 0.6,
                  join_distance: float = 1.5, extend: float = 0.6, min_span: float = 0.3,
                  max_glance_deg: float = 75.0, spacing: float = 0.05, reach: float = 0.0,
                  fan_deg: float = 60.0, fan_step_deg: float = 30.0,
                  keep_clear: tuple[ArrayLike, float] | None = None) -> NDArray[np.float64]:
    """Points to mark as obstacle for a set of contacts.

    Parameters
    ----------
    points
        ``(N, 2)`` the touched points (:func:`touched_point`), metres, map frame.
    headings
        ``(N,)`` the direction of travel at each contact, radians (backing: the heading plus pi).
    half_length
        A lone contact marks straight pieces this long (metres) either way of its point: one
        across its direction of travel and, with ``fan_deg``, the fan described there.
    join_distance
        Contacts closer than this (metres, chained) are one straight obstacle: the line fitted
        through them (total least squares) is marked from its first to its last point and
        ``extend`` metres beyond each, when their points span at least ``min_span`` metres (closer
        together they fix no direction) and the line meets every contact's direction of travel
        within ``max_glance_deg`` of its normal (a body cannot run into a pane it drives along);
        otherwise each contact marks its own piece.
    spacing
        Distance between marked points along a piece, metres (a costmap cell or less).
    reach, fan_deg, fan_step_deg
        A round body that runs into a flat obstacle at an angle touches it where its outline
        is nearest, off its heading by the angle of incidence; which angle, one contact does not
        tell. A lone contact therefore also marks the tangents to the body's outline (the circle
        of radius ``reach`` about the centre ``reach`` behind the touched point) at every
        ``fan_step_deg`` up to ``fan_deg`` either side of the heading, each ``half_length``
        either way of its tangent point: whatever the pane's angle within the fan, one of
        them lies along it. With the piece across the heading alone, a pane hit at 50 degrees
        near its end was marked along a line that left it after 0.1 m, and the next plan hit it
        again 0.27 m further on. ``fan_deg=0``: the piece across the heading only.
    keep_clear
        ``(centre, radius)``: no mark within ``radius`` metres of ``centre`` (``(2,)``, such as
        where the body stands now: nothing stands there).

    Returns
    -------
    ndarray, shape (M, 2)
        Map points; empty without contacts.

    Examples
    --------
    >>> marks = contact_marks([[1.0, 0.0]], [0.0], fan_deg=0)  # one contact, driving along +x
    >>> bool(np.allclose(marks[:, 0], 1.0)), round(float(np.ptp(marks[:, 1])), 2)
    (True, 1.2)
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    h = np.asarray(headings, dtype=float).reshape(-1)
    if h.shape[0] != p.shape[0]:
        raise ValueError(f"{h.shape[0]} headings for {p.shape[0]} points")
    if p.shape[0] == 0:
        return np.zeros((0, 2))
    if not (np.isfinite(p).all() and np.isfinite(h).all()):
        raise ValueError("contact points and headings must be finite")
    # groups: contacts chained by join_distance (a union over the pairwise distances)
    near = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2) < join_distance
    group = np.arange(p.shape[0])
    for _ in range(p.shape[0]):
        group = np.min(np.where(near, group[None, :], p.shape[0]), axis=1)
        group = group[group]
    def piece(centre: NDArray[np.float64], direction: NDArray[np.float64], lo: float, hi: float) -> NDArray[np.float64]:
        n = max(2, int(math.ceil((hi - lo) / spacing)) + 1)
        return centre + np.linspace(lo, hi, n)[:, None] * direction

    pieces = []
    glance = math.cos(math.radians(max_glance_deg))
    for g in np.unique(group):
        members, travel = p[group == g], h[group == g]
        if members.shape[0] > 1:
            centre = members.mean(axis=0)
            _, _, vt = np.linalg.svd(members - centre)
            direction = vt[0]
            along = (members - centre) @ direction
            normal = np.array([-direction[1], direction[0]])
            facing = np.abs(np.cos(travel) * normal[0] + np.sin(travel) * normal[1])
            if float(np.ptp(along)) >= min_span and bool((facing >= glance).all()):
                pieces.append(piece(centre, direction, float(along.min()) - extend, float(along.max()) + extend))
                continue
        fan = np.radians(np.arange(-fan_deg, fan_deg + 1e-9, fan_step_deg)) if fan_deg > 0 else np.zeros(1)
        for point, heading in zip(members, travel):
            centre = point - reach * np.array([math.cos(heading), math.sin(heading)])
            for off in fan:
                a = float(heading) + float(off)
                tangent_point = centre + reach * np.array([math.cos(a), math.sin(a)]) if off else point
                b = a + 0.5 * math.pi
                pieces.append(piece(tangent_point, np.array([math.cos(b), math.sin(b)]), -half_length, half_length))
    marks = np.vstack(pieces)
    if keep_clear is not None:
        centre, radius = np.asarray(keep_clear[0], dtype=float).reshape(2), float(keep_clear[1])
        marks = marks[np.linalg.norm(marks - centre, axis=1) >= radius]
    return marks


class ContactMemory:
    """The contacts a robot has had and the obstacle marks they give (:func:`contact_marks`).

    A bumper reports a contact on every control tick while the body stays pressed (a robot
    braking against glass); such reports, within ``same_seconds`` of the last and with the body
    within ``same_metres`` of where it was, are one contact.

    Parameters
    ----------
    reach
        Distance from the body's centre to the touched point (its radius, plus half a map cell
        for a costmap), metres.
    keep_clear
        No mark within this distance (metres) of where the body stands at a contact (its
        radius: nothing stands there).
    same_seconds, same_metres
        When a report is the same contact as the last.
    assumed_length
        Where given, :attr:`provisional` holds the marks as if the obstacle went on this far
        (metres) either way of a lone contact (each piece of its fan) and beyond the ends of a
        line of contacts.
    **mark_options
        Options of :func:`contact_marks`.

    Examples
    --------
    >>> memory = ContactMemory(reach=0.2, keep_clear=0.18, fan_deg=0)  # the piece across the way only
    >>> memory.add(10.0, Pose2(1.0, 0.0, 0.0)), memory.add(10.1, Pose2(1.0, 0.0, 0.0))
    (True, False)
    >>> len(memory), bool(np.allclose(memory.marks[:, 0], 1.2))
    (1, True)
    """

    def __init__(self, *, reach: float, keep_clear: float, same_seconds: float = 1.0, same_metres: float = 0.15,
                 assumed_length: float | None = None, **mark_options: float) -> None:
        if assumed_length is not None and not assumed_length > 0:
            raise ValueError(f"assumed_length must be > 0, got {assumed_length}")
        self.reach, self.keep_clear = float(reach), float(keep_clear)
        self.assumed_length = assumed_length
        self.same_seconds, self.same_metres = float(same_seconds), float(same_metres)
        self.mark_options = mark_options
        self.points: list[NDArray[np.float64]] = []
        self.headings: list[float] = []
        self.marks: NDArray[np.float64] = np.zeros((0, 2))
        """``(M, 2)`` the points to treat as obstacle, metres, map frame."""
        self.provisional: NDArray[np.float64] = np.zeros((0, 2))
        """``(K, 2)`` the provisional marks (``assumed_length``; empty without it)."""
        self._last = (-math.inf, np.zeros(2))

    def __len__(self) -> int:
        return len(self.points)

    def add(self, now: float, map_T_base: Pose2, *, forward: bool = True) -> bool:
        """A contact reported at ``now`` (seconds) with the body at ``map_T_base``, driving
        forward or not; True when it is a new contact (the marks then changed)."""
        here = map_T_base.translation
        same = (self.points and now - self._last[0] < self.same_seconds
                and float(np.linalg.norm(here - self._last[1])) < self.same_metres)
        if same:
            self._last = (now, self._last[1])
            return False
        self._last = (now, here)
        self.points.append(touched_point((map_T_base.x, map_T_base.y, map_T_base.theta), reach=self.reach,
                                         forward=forward))
        self.headings.append(map_T_base.theta if forward else map_T_base.theta + math.pi)
        options = {"reach": self.reach, **self.mark_options}
        self.marks = contact_marks(self.points, self.headings, keep_clear=(here, self.keep_clear), **options)
        if self.assumed_length is not None:
            options.update(half_length=self.assumed_length, extend=self.assumed_length)
            self.provisional = contact_marks(self.points, self.headings, keep_clear=(here, self.keep_clear),
                                             **options)
        return True
