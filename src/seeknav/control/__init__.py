"""Controllers: the fractional-order PI^lambda D^mu of the humanoid walk, an integer PID beside it, and
the LQG that bounds what any controller can do.

All are small stateful objects with the same two-call lifecycle, :class:`Controller`:
``update(error) -> command`` once per control period, ``reset()`` to forget the past. Import the
modules directly: :mod:`seeknav.control.fractional`, :mod:`seeknav.control.pid`,
:mod:`seeknav.control.lqg`, :mod:`seeknav.control.heading`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """A discrete-time single-input single-output controller with a fixed period."""

    def update(self, error: float) -> float:
        """Take the error of this period; return the command."""
        ...

    def reset(self) -> None:
        """Forget every past error."""
        ...
