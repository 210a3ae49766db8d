"""The integer-order PID controller, the baseline of :mod:`seeknav.control.fractional`.

``u_k = kp e_k + ki I_k + kd (e_k - e_{k-1}) / dt`` with the integral ``I_k = dt * sum e_j`` by the
rectangle rule (backward Euler), which is exactly the fractional controller with ``lam = mu = 1``
(Astrom and Murray, *Feedback Systems*, 2nd ed., 2021, ch. 11).
"""

from __future__ import annotations

import math

import numpy as np

from seeknav.errors import BadInput

__all__ = ["PID"]


class PID:
    """A discrete PID controller.

    Parameters
    ----------
    kp, ki, kd
        Proportional, integral (per second) and derivative (seconds) gains.
    dt
        Control period, seconds.
    output_limit
        Symmetric bound on the command, or ``None``. While the command is saturated the integral
        does not grow further in the saturating direction (conditional integration, an
        anti-windup).

    Examples
    --------
    >>> pid = PID(kp=2.0, ki=1.0, kd=0.0, dt=0.5)
    >>> pid.update(1.0), pid.update(1.0)
    (2.5, 3.0)
    """

    def __init__(self, *, kp: float, ki: float = 0.0, kd: float = 0.0, dt: float,
                 output_limit: float | None = None) -> None:
        for name, value in (("kp", kp), ("ki", ki), ("kd", kd)):
            if not math.isfinite(value):
                raise BadInput(f"{name} must be finite, got {value}", field=name)
        if not (math.isfinite(dt) and dt > 0):
            raise BadInput(f"dt must be finite and > 0, got {dt}", field="dt")
        if output_limit is not None and not output_limit > 0:
            raise BadInput(f"output_limit must be > 0, got {output_limit}", field="output_limit")
        self.kp, self.ki, self.kd, self.dt = float(kp), float(ki), float(kd), float(dt)
        self.output_limit = output_limit
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._previous = 0.0

    def kernel(self, n: int) -> np.ndarray:
        """The first ``n`` samples of the impulse response: ``u_k = sum_j kernel[j] e_{k-j}`` while
        the command is not clamped (``kp + ki dt + kd / dt``, then ``ki dt - kd / dt``, then ``ki dt``).

        Examples
        --------
        >>> PID(kp=1.0, ki=0.5, kd=0.2, dt=0.5).kernel(4)
        array([ 1.65, -0.15,  0.25,  0.25])
        """
        if n < 0:
            raise BadInput(f"n must be >= 0, got {n}", field="n")
        h = np.full(n, self.ki * self.dt)
        if n:
            h[0] += self.kp + self.kd / self.dt
        if n > 1:
            h[1] -= self.kd / self.dt
        return h

    def update(self, error: float) -> float:
        e = float(error)
        if not math.isfinite(e):
            raise BadInput(f"error must be finite, got {error}", field="error")
        integral = self._integral + e * self.dt
        # before the first sample the error counts as 0 (the Grunwald-Letnikov convention)
        derivative = (e - self._previous) / self.dt
        u = self.kp * e + self.ki * integral + self.kd * derivative
        self._previous = e
        if self.output_limit is not None and abs(u) > self.output_limit:
            u_sat = math.copysign(self.output_limit, u)
            if (u > 0) == (e > 0):  # integrating further would deepen the saturation
                integral = self._integral
            self._integral = integral
            return u_sat
        self._integral = integral
        return u
