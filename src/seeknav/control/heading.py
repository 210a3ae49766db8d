"""Heading hold: a controller that keeps the walk on a heading, the humanoid paper's use of the
fractional-order controller."""

from __future__ import annotations

import math

from seeknav.control import Controller
from seeknav.errors import BadInput
from seeknav.geometry import wrap_angle

__all__ = ["HeadingHold"]


class HeadingHold:
    """Turn-rate commands that hold a reference heading.

    Parameters
    ----------
    controller
        Any :class:`~seeknav.control.Controller` (``FractionalPID``, ``PID``); it receives the
        heading error ``wrap_angle(reference - measured)`` in radians and returns a turn rate in
        rad/s (counter-clockwise positive, REP 103).
    reference
        The heading to hold, radians, in the frame of the measured heading.

    Examples
    --------
    >>> from seeknav.control.pid import PID
    >>> hold = HeadingHold(PID(kp=2.0, dt=0.4), reference=0.0)
    >>> round(hold.update(0.1), 3)
    -0.2
    """

    def __init__(self, controller: Controller, *, reference: float = 0.0) -> None:
        if not math.isfinite(reference):
            raise BadInput(f"reference must be finite, got {reference}", field="reference")
        self.controller = controller
        self.reference = float(reference)

    def update(self, measured_heading: float) -> float:
        """The turn rate for this control period, from the measured heading (radians)."""
        return self.controller.update(float(wrap_angle(self.reference - measured_heading)))

    def reset(self, *, reference: float | None = None) -> None:
        """Forget the past errors; optionally hold a new reference."""
        if reference is not None:
            self.reference = float(reference)
        self.controller.reset()
