"""Grunwald-Letnikov weights and derivatives, and the PI^lambda D^mu controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import binom, gamma

from seeknav.control import Controller
from seeknav.control.fractional import FractionalPID, grunwald_letnikov, grunwald_letnikov_weights
from seeknav.control.pid import PID
from seeknav.errors import BadInput


@pytest.mark.parametrize("alpha", [-1.5, -0.5, 0.3, 0.5, 1.0, 1.7])
def test_weights_are_signed_binomials(alpha):
    j = np.arange(30)
    np.testing.assert_allclose(grunwald_letnikov_weights(alpha, 30), (-1.0) ** j * binom(alpha, j), atol=1e-12)


@pytest.mark.parametrize(
    "k, alpha",
    [(1, 0.5), (2, 0.5), (2, 1.5), (3, 0.3), (1, 1.0), (2, -0.5), (1, -1.0), (0.5, 0.8)],
)
def test_gl_derivative_of_a_power_matches_the_analytic_fractional_derivative(k, alpha):
    """D^alpha t^k = Gamma(k + 1) / Gamma(k + 1 - alpha) t^(k - alpha) (Riemann-Liouville, lower terminal 0)."""
    h = 1e-3
    t = np.arange(0, 2001) * h
    numeric = grunwald_letnikov(t**k, alpha, h)
    sel = t >= 0.5
    exact = gamma(k + 1) / gamma(k + 1 - alpha) * t[sel] ** (k - alpha)
    np.testing.assert_allclose(numeric[sel], exact, rtol=5e-3)


def test_gl_is_first_order_accurate():
    errs = []
    for h in (1e-2, 5e-3):
        t = np.arange(0, round(1 / h) + 1) * h
        errs.append(abs(grunwald_letnikov(t**2, 0.5, h)[-1] - gamma(3) / gamma(2.5)))
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.15)


def test_short_memory_keeps_only_the_newest_samples():
    rng = np.random.default_rng(1)
    f = rng.normal(size=50)
    h, alpha, memory = 0.1, 0.6, 8
    out = grunwald_letnikov(f, alpha, h, memory=memory)
    w = grunwald_letnikov_weights(alpha, memory)
    for k in (0, 5, 20, 49):
        expected = sum(w[j] * f[k - j] for j in range(min(memory, k + 1))) * h**-alpha
        assert out[k] == pytest.approx(expected, rel=1e-12)
    assert not np.allclose(out, grunwald_letnikov(f, alpha, h))


def test_fractional_pid_with_integer_orders_is_the_pid():
    rng = np.random.default_rng(2)
    fo = FractionalPID(kp=1.2, ki=0.7, kd=0.3, lam=1.0, mu=1.0, dt=0.4)
    pid = PID(kp=1.2, ki=0.7, kd=0.3, dt=0.4)
    assert isinstance(fo, Controller) and isinstance(pid, Controller)
    errors = rng.normal(size=150)  # beyond the initial history capacity of 64
    np.testing.assert_allclose([fo.update(e) for e in errors], [pid.update(e) for e in errors], rtol=1e-9, atol=1e-12)


def test_fractional_pid_terms_are_grunwald_letnikov_of_the_error_history():
    rng = np.random.default_rng(3)
    errors = rng.normal(size=100)
    dt, lam, mu = 0.4, 0.7, 0.4
    for memory in (None, 15):
        integ = FractionalPID(kp=0.0, ki=1.0, lam=lam, mu=mu, dt=dt, memory=memory)
        deriv = FractionalPID(kp=0.0, kd=1.0, lam=lam, mu=mu, dt=dt, memory=memory)
        ui = [integ.update(e) for e in errors]
        ud = [deriv.update(e) for e in errors]
        np.testing.assert_allclose(ui, grunwald_letnikov(errors, -lam, dt, memory=memory), rtol=1e-9)
        np.testing.assert_allclose(ud, grunwald_letnikov(errors, mu, dt, memory=memory), rtol=1e-9)


def test_reset_forgets_and_the_limit_clamps():
    c = FractionalPID(kp=1.0, ki=2.0, lam=0.5, dt=0.1, output_limit=0.5)
    first = [c.update(0.3) for _ in range(5)]
    c.reset()
    assert [c.update(0.3) for _ in range(5)] == first
    assert max(abs(u) for u in first) == 0.5


def test_pid_anti_windup_recovers_quickly():
    pid = PID(kp=1.0, ki=1.0, dt=0.1, output_limit=1.0)
    for _ in range(100):
        pid.update(5.0)  # saturated for 10 s
    # the integral did not wind up: one negative error brings the command off the limit at once
    assert pid.update(-0.5) < 1.0


@pytest.mark.parametrize("bad", [dict(lam=-0.1), dict(mu=float("nan")), dict(dt=0.0), dict(memory=0)])
def test_bad_options_are_bad_input(bad):
    kw = dict(kp=1.0, dt=0.1) | bad
    with pytest.raises(BadInput):
        FractionalPID(**kw)


@pytest.mark.parametrize("memory", [None, 12])
def test_the_kernel_is_the_impulse_response_of_update(memory):
    """While unclamped both controllers are the causal convolution of the error with their kernel."""
    rng = np.random.default_rng(4)
    errors = rng.normal(size=90)
    for c in (FractionalPID(kp=0.6, ki=1.3, kd=0.2, lam=1.3, mu=0.4, dt=0.4, memory=memory),
              PID(kp=0.6, ki=1.3, kd=0.2, dt=0.4)):
        out = [c.update(e) for e in errors]
        np.testing.assert_allclose(out, np.convolve(errors, c.kernel(90))[:90], rtol=1e-9, atol=1e-12)
    with pytest.raises(BadInput):
        PID(kp=1.0, dt=0.4).kernel(-1)
