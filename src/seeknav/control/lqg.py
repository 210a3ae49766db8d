"""Linear-quadratic-Gaussian control: a Kalman filter and a finite-horizon LQR, the optimal baseline.

For a linear plant with Gaussian noise,

    x_{k+1} = A x_k + B u_k + w_k,    w_k ~ N(0, W)
    z_k     = C x_k + v_k,            v_k ~ N(0, V)

and the quadratic cost ``E[x_N' Qf x_N + sum_{k<N} (x_k' Q x_k + R u_k^2)]``, the certainty-equivalent
controller ``u_k = -K_k x_{k|k}`` (the LQR gains of the backward Riccati recursion applied to the
Kalman filter's estimate) is optimal among *all* causal controllers that see the same measurements,
linear or not: the separation principle (Astrom, *Introduction to Stochastic Control Theory*,
Academic Press 1970, ch. 8; Bertsekas, *Dynamic Programming and Optimal Control* I, 4th ed., 5.2).

seeknav uses it as the yardstick of the walk's heading controllers: on the simulator's walk,
linearized about straight ahead (where it is such a plant), it is the best any heading controller
can do, so a PID or a PI^lambda D^mu controller can be judged by how far it is from it
(``benchmarks/fractional_control.py``).

:class:`LQG` has the :class:`~seeknav.control.Controller` lifecycle. Its input is the error
``reference - measurement`` of a single-output plant, as :class:`~seeknav.control.heading.HeadingHold`
passes it; the filter's measurement is ``z = -error``, so the state is the deviation from the
reference (the regulator drives it to 0).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.errors import BadInput

__all__ = ["LQG", "lqr_gains"]


def _matrix(value: ArrayLike, name: str, shape: tuple[int, int] | None) -> NDArray[np.float64]:
    try:
        m = np.array(value, dtype=float, ndmin=2)
    except (TypeError, ValueError):
        raise BadInput(f"must be a numeric matrix, got {value!r}", field=name) from None
    if shape is not None and m.shape != shape:
        raise BadInput(f"must have shape {shape}, got {m.shape}", field=name)
    if not np.all(np.isfinite(m)):
        raise BadInput("must be finite", field=name)
    return m


def _square(value: ArrayLike, name: str) -> NDArray[np.float64]:
    m = _matrix(value, name, None)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        raise BadInput(f"must be a square matrix, got shape {m.shape}", field=name)
    return m


def _covariance(value: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """An ``(n, n)`` symmetric positive semi-definite matrix (a covariance or a cost weight)."""
    m = _matrix(value, name, (n, n))
    if not np.allclose(m, m.T, rtol=1e-9, atol=1e-12):
        raise BadInput("must be symmetric", field=name)
    low = float(np.linalg.eigvalsh(0.5 * (m + m.T)).min())
    if low < -1e-12 * max(1.0, float(np.abs(m).max())):
        raise BadInput(f"must be positive semi-definite (smallest eigenvalue {low:.3g})", field=name)
    return 0.5 * (m + m.T)


def lqr_gains(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: float, Qf: ArrayLike, horizon: int) -> NDArray[np.float64]:
    """The finite-horizon LQR gains ``K_0 .. K_{N-1}`` of a single-input plant, ``u_k = -K_k x_k``.

    The backward Riccati recursion ``P_N = Qf``,
    ``K_k = (R + B' P_{k+1} B)^-1 B' P_{k+1} A``, ``P_k = Q + A' P_{k+1} (A - B K_k)``.

    Returns
    -------
    ndarray, shape (horizon, n)
        Row ``k`` is the gain of step ``k``.

    Examples
    --------
    A scalar integrator whose only cost is the final state (and a tiny command cost) moves half
    way with two steps to go and the rest with one:

    >>> lqr_gains([[1.0]], [[1.0]], [[0.0]], 1e-9, [[1.0]], 2).round(3)
    array([[0.5],
           [1. ]])
    """
    a = _square(A, "A")
    n = a.shape[0]
    b = _matrix(B, "B", (n, 1))
    q = _covariance(Q, "Q", n)
    qf = _covariance(Qf, "Qf", n)
    if not (math.isfinite(R) and R > 0):
        raise BadInput(f"must be finite and > 0, got {R}", field="R")
    if horizon < 1:
        raise BadInput(f"must be >= 1, got {horizon}", field="horizon")
    gains = np.empty((horizon, n))
    p = qf
    for k in range(horizon - 1, -1, -1):
        pb = p @ b
        gain = (b.T @ p @ a) / (float(R) + (b.T @ pb).item())
        gains[k] = gain[0]
        p = q + a.T @ p @ (a - b @ gain)
        p = 0.5 * (p + p.T)
    return gains


class LQG:
    """A Kalman filter and finite-horizon LQR gains: the optimal controller of a linear-Gaussian plant.

    Parameters
    ----------
    A, B, C
        Plant ``x' = A x + B u + w``, measurement ``z = C x + v``: shapes ``(n, n)``, ``(n, 1)``,
        ``(1, n)``.
    W, V
        Covariances of the process noise ``w`` (``(n, n)``, positive semi-definite) and of the
        measurement noise ``v`` (a positive scalar).
    Q, R, Qf
        Cost weights: the running state cost ``(n, n)``, the command cost (a positive scalar) and
        the final state cost ``(n, n)``.
    horizon
        Number of steps ``N`` the cost runs over; past it the controller keeps the gain of the last
        step.
    x0, P0
        Mean ``(n,)`` and covariance ``(n, n)`` of the initial state (the prior of the filter).
    output_limit
        Symmetric bound on the command, or ``None``. The filter predicts with the command actually
        sent (the clamped one), so saturation does not corrupt the estimate.

    Notes
    -----
    Per call of :meth:`update`: the filter takes the measurement ``z_k = -error``, the command is
    ``u_k = -K_k x_{k|k}`` (clamped), and the filter predicts ``x_{k+1|k}`` with it.

    Examples
    --------
    A heading ``x`` that a turn rate ``u`` changes by ``u * 0.4`` per step, measured exactly, is
    turned back to 0 in one step when only the final heading costs:

    >>> c = LQG(A=[[1.0]], B=[[0.4]], C=[[1.0]], W=[[0.0]], V=1e-12, Q=[[0.0]], R=1e-12, Qf=[[1.0]],
    ...         horizon=1, x0=[0.0], P0=[[1.0]])
    >>> round(c.update(-0.2), 6)  # measured heading 0.2 rad
    -0.5
    """

    def __init__(
        self,
        *,
        A: ArrayLike,
        B: ArrayLike,
        C: ArrayLike,
        W: ArrayLike,
        V: float,
        Q: ArrayLike,
        R: float,
        Qf: ArrayLike,
        horizon: int,
        x0: ArrayLike,
        P0: ArrayLike,
        output_limit: float | None = None,
    ) -> None:
        self.A = _square(A, "A")
        n = self.A.shape[0]
        self.B = _matrix(B, "B", (n, 1))[:, 0]
        self.C = _matrix(C, "C", (1, n))[0]
        self.W = _covariance(W, "W", n)
        if not (math.isfinite(V) and V > 0):
            raise BadInput(f"must be finite and > 0, got {V}", field="V")
        self.V = float(V)
        self.gains = lqr_gains(self.A, self.B[:, None], Q, R, Qf, horizon)
        x = np.array(x0, dtype=float).reshape(-1)
        if x.shape != (n,) or not np.all(np.isfinite(x)):
            raise BadInput(f"must be {n} finite numbers, got {x0!r}", field="x0")
        self.x0 = x
        self.P0 = _covariance(P0, "P0", n)
        if output_limit is not None and not output_limit > 0:
            raise BadInput(f"must be > 0, got {output_limit}", field="output_limit")
        self.output_limit = output_limit
        self.reset()

    def reset(self) -> None:
        self.x = self.x0.copy()
        self.P = self.P0.copy()
        self.step = 0

    def update(self, error: float) -> float:
        e = float(error)
        if not math.isfinite(e):
            raise BadInput(f"error must be finite, got {error}", field="error")
        # measurement update with z = -error
        pc = self.P @ self.C
        s = float(self.C @ pc) + self.V
        gain = pc / s
        self.x = self.x + gain * (-e - float(self.C @ self.x))
        self.P = self.P - np.outer(gain, pc)
        self.P = 0.5 * (self.P + self.P.T)
        # command of this step
        k = min(self.step, len(self.gains) - 1)
        u = -float(self.gains[k] @ self.x)
        if self.output_limit is not None and abs(u) > self.output_limit:
            u = math.copysign(self.output_limit, u)
        # prediction with the command actually sent
        self.x = self.A @ self.x + self.B * u
        self.P = self.A @ self.P @ self.A.T + self.W
        self.step += 1
        return u
