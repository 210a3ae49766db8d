"""Fractional-order calculus by Grunwald-Letnikov, and the PI^lambda D^mu controller.

The Grunwald-Letnikov derivative of order ``alpha`` (an integral for ``alpha < 0``) of a signal
sampled every ``h`` seconds from its lower terminal ``t_0`` is

    D^alpha f(t_k) ~= h^-alpha * sum_{j=0}^{k} w_j f(t_{k-j}),   w_j = (-1)^j binom(alpha, j),

with the weights computed by the recursion ``w_0 = 1``, ``w_j = w_{j-1} (1 - (alpha + 1) / j)``
(Podlubny, *Fractional Differential Equations*, Academic Press, 1999, 7.2, eqs. 7.4-7.6). The
approximation is first order in ``h``. The *short-memory principle* (Podlubny 7.3) keeps only the
last ``memory`` samples of the sum, bounding the cost and the storage of a long run.

:class:`FractionalPID` is Podlubny's PI^lambda D^mu controller (Podlubny, "Fractional-order systems
and PI^lambda D^mu controllers", IEEE Trans. Automatic Control 44(1), 1999):

    u(t) = kp e(t) + ki D^-lam e(t) + kd D^mu e(t),

discretized by Grunwald-Letnikov. With ``lam = mu = 1`` it is exactly :class:`seeknav.control.pid.PID`
(the weights become ``1, 1, 1, ...`` and ``1, -1, 0, ...``). The humanoid paper uses it to correct the
walk's heading deviation: the error is the heading error and the command a turn rate (see
:mod:`seeknav.control.heading`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.errors import BadInput

__all__ = ["grunwald_letnikov_weights", "grunwald_letnikov", "FractionalPID"]


def grunwald_letnikov_weights(alpha: float, n: int) -> NDArray[np.float64]:
    """The first ``n`` Grunwald-Letnikov weights ``w_j = (-1)^j binom(alpha, j)``, recursively.

    Examples
    --------
    >>> grunwald_letnikov_weights(1.0, 4)
    array([ 1., -1.,  0.,  0.])
    >>> grunwald_letnikov_weights(-1.0, 3)
    array([1., 1., 1.])
    >>> grunwald_letnikov_weights(0.5, 3)
    array([ 1.   , -0.5  , -0.125])
    """
    if not math.isfinite(alpha):
        raise BadInput(f"alpha must be finite, got {alpha}", field="alpha")
    if n < 0:
        raise BadInput(f"n must be >= 0, got {n}", field="n")
    w = np.ones(n)
    if n > 1:
        w[1:] = np.cumprod(1.0 - (alpha + 1.0) / np.arange(1, n))
    return w + 0.0  # no negative zeros


def grunwald_letnikov(samples: ArrayLike, alpha: float, h: float, *, memory: int | None = None) -> NDArray[np.float64]:
    """The Grunwald-Letnikov derivative of order ``alpha`` at every sample.

    Parameters
    ----------
    samples
        ``(K,)`` values ``f(t_0 + k h)``; the lower terminal is ``t_0`` (the signal is 0 before).
    alpha
        Order: > 0 a derivative, < 0 an integral of order ``-alpha``, 0 the signal itself.
    h
        Sample period, seconds.
    memory
        Keep only the newest ``memory`` samples in each sum (short-memory principle); ``None``
        keeps them all.

    Returns
    -------
    ndarray, shape (K,)

    Examples
    --------
    The half-derivative of ``t`` is ``2 sqrt(t / pi)``:

    >>> t = np.linspace(0.0, 1.0, 2001)
    >>> round(float(grunwald_letnikov(t, 0.5, t[1])[-1]), 3), round(2 / math.sqrt(math.pi), 3)
    (1.128, 1.128)
    """
    f = np.asarray(samples, dtype=float).reshape(-1)
    if not (math.isfinite(h) and h > 0):
        raise BadInput(f"h must be finite and > 0, got {h}", field="h")
    if memory is not None and memory < 1:
        raise BadInput(f"memory must be >= 1 or None, got {memory}", field="memory")
    k = f.size
    length = k if memory is None else min(memory, k)
    w = grunwald_letnikov_weights(alpha, length)
    # out[k] = sum_{j < length} w[j] f[k - j]: a causal convolution truncated to the memory
    out = np.convolve(f, w)[:k]
    return out * h ** (-alpha)


class FractionalPID:
    """Podlubny's PI^lambda D^mu controller, discretized by Grunwald-Letnikov.

    Parameters
    ----------
    kp, ki, kd
        Gains of the error, its integral of order ``lam`` and its derivative of order ``mu``.
    lam
        Integral order, ``lam >= 0`` (1: the ordinary integral).
    mu
        Derivative order, ``mu >= 0`` (1: the ordinary derivative).
    dt
        Control period, seconds.
    memory
        Number of past errors kept (short-memory principle); ``None`` keeps all.
    output_limit
        Symmetric bound on the command, or ``None``.
    anti_windup
        Conditional integration, the anti-windup of :class:`seeknav.control.pid.PID`: while the
        command is saturated in the direction of the error, that error is left out of the
        integral's history (counted as 0 there; the derivative still sees it). With
        ``lam = mu = 1`` the controller is then the PID also when it saturates. Off by default
        (every error is integrated, saturated or not).

    Examples
    --------
    With ``lam = mu = 1`` it is the integer PID:

    >>> from seeknav.control.pid import PID
    >>> fo, pid = FractionalPID(kp=1, ki=0.5, kd=0.1, lam=1, mu=1, dt=0.4), PID(kp=1, ki=0.5, kd=0.1, dt=0.4)
    >>> [round(fo.update(e), 9) == round(pid.update(e), 9) for e in (0.3, -0.1, 0.2)]
    [True, True, True]
    """

    def __init__(
        self,
        *,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        lam: float = 1.0,
        mu: float = 1.0,
        dt: float,
        memory: int | None = None,
        output_limit: float | None = None,
        anti_windup: bool = False,
    ) -> None:
        for name, value in (("kp", kp), ("ki", ki), ("kd", kd)):
            if not math.isfinite(value):
                raise BadInput(f"{name} must be finite, got {value}", field=name)
        for name, value in (("lam", lam), ("mu", mu)):
            if not (math.isfinite(value) and value >= 0):
                raise BadInput(f"{name} must be finite and >= 0, got {value}", field=name)
        if not (math.isfinite(dt) and dt > 0):
            raise BadInput(f"dt must be finite and > 0, got {dt}", field="dt")
        if memory is not None and memory < 1:
            raise BadInput(f"memory must be >= 1 or None, got {memory}", field="memory")
        if output_limit is not None and not output_limit > 0:
            raise BadInput(f"output_limit must be > 0, got {output_limit}", field="output_limit")
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.lam, self.mu, self.dt = float(lam), float(mu), float(dt)
        self.memory = memory
        self.output_limit = output_limit
        self.anti_windup = bool(anti_windup)
        self._capacity = memory if memory is not None else 64
        self._wi = grunwald_letnikov_weights(-self.lam, self._capacity) * self.dt**self.lam
        self._wd = grunwald_letnikov_weights(self.mu, self._capacity) * self.dt ** (-self.mu)
        self.reset()

    def reset(self) -> None:
        self._history = np.zeros(self._capacity)  # newest error first
        self._integrated = np.zeros(self._capacity)  # the errors the integral counts (anti-windup)
        self._count = 0

    def _grow(self) -> None:
        cap = 2 * self._capacity
        self._wi = grunwald_letnikov_weights(-self.lam, cap) * self.dt**self.lam
        self._wd = grunwald_letnikov_weights(self.mu, cap) * self.dt ** (-self.mu)
        hist, integ = np.zeros(cap), np.zeros(cap)
        hist[: self._capacity] = self._history
        integ[: self._capacity] = self._integrated
        self._history, self._integrated, self._capacity = hist, integ, cap

    def kernel(self, n: int) -> NDArray[np.float64]:
        """The first ``n`` samples of the controller's impulse response.

        While the command is not clamped the controller is the causal convolution
        ``u_k = sum_j kernel[j] e_{k-j}``; the kernel is ``kp`` at lag 0 plus the integral's and the
        derivative's Grunwald-Letnikov weights, scaled, and 0 past ``memory``. Closed-loop analysis
        uses it (``benchmarks/fractional_control.py``).

        Examples
        --------
        >>> FractionalPID(kp=1.0, ki=0.5, kd=0.2, lam=1, mu=1, dt=0.5).kernel(4)
        array([ 1.65, -0.15,  0.25,  0.25])
        """
        if n < 0:
            raise BadInput(f"n must be >= 0, got {n}", field="n")
        h = (self.ki * grunwald_letnikov_weights(-self.lam, n) * self.dt**self.lam
             + self.kd * grunwald_letnikov_weights(self.mu, n) * self.dt ** (-self.mu))
        if n:
            h[0] += self.kp
        if self.memory is not None:
            h[self.memory:] = 0.0
        return h

    def update(self, error: float) -> float:
        e = float(error)
        if not math.isfinite(e):
            raise BadInput(f"error must be finite, got {error}", field="error")
        if self.memory is None and self._count >= self._capacity:
            self._grow()
        self._history[1:] = self._history[:-1]
        self._history[0] = e
        self._count += 1
        n = min(self._count, self._capacity)
        if self.anti_windup:
            self._integrated[1:] = self._integrated[:-1]
            self._integrated[0] = e
            integral = float(self._wi[:n] @ self._integrated[:n])
        else:
            integral = float(self._wi[:n] @ self._history[:n])
        derivative = float(self._wd[:n] @ self._history[:n])
        u = self.kp * e + self.ki * integral + self.kd * derivative
        if self.output_limit is not None and abs(u) > self.output_limit:
            if self.anti_windup and (u > 0) == (e > 0):  # integrating this error would deepen the saturation
                self._integrated[0] = 0.0
            u = math.copysign(self.output_limit, u)
        return u
