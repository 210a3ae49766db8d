"""Conditional integration (anti-windup) of the fractional controller, the PID's own scheme."""

from __future__ import annotations

import numpy as np
import pytest

from seeknav.control.fractional import FractionalPID
from seeknav.control.pid import PID


def saturating_errors() -> np.ndarray:
    rng = np.random.default_rng(5)
    # long one-sided stretches that saturate the command, then sign changes (beyond the capacity of 64)
    return np.concatenate([np.full(40, 2.0), rng.normal(0.0, 0.3, 30), np.full(50, -3.0), rng.normal(0.0, 1.0, 60)])


def test_with_integer_orders_and_anti_windup_it_is_the_pid_also_when_saturated():
    errors = saturating_errors()
    fo = FractionalPID(kp=0.8, ki=1.5, kd=0.2, lam=1.0, mu=1.0, dt=0.4, output_limit=1.0, anti_windup=True)
    pid = PID(kp=0.8, ki=1.5, kd=0.2, dt=0.4, output_limit=1.0)
    u_fo, u_pid = [fo.update(e) for e in errors], [pid.update(e) for e in errors]
    assert sum(abs(u) == 1.0 for u in u_pid) > 50  # the comparison does exercise the saturation
    np.testing.assert_allclose(u_fo, u_pid, rtol=1e-9, atol=1e-12)
    # without it the integral winds up and the two part ways
    plain = FractionalPID(kp=0.8, ki=1.5, kd=0.2, lam=1.0, mu=1.0, dt=0.4, output_limit=1.0)
    assert not np.allclose([plain.update(e) for e in errors], u_pid)


@pytest.mark.parametrize("memory", [None, 20])
def test_anti_windup_changes_nothing_while_unsaturated(memory):
    errors = np.random.default_rng(6).normal(0.0, 0.1, 120)
    kw = dict(kp=0.5, ki=0.8, kd=0.1, lam=0.7, mu=0.6, dt=0.4, memory=memory, output_limit=10.0)
    a, b = FractionalPID(**kw), FractionalPID(**kw, anti_windup=True)
    assert [a.update(e) for e in errors] == [b.update(e) for e in errors]


def test_fractional_anti_windup_recovers_quickly():
    c = FractionalPID(kp=1.0, ki=1.0, lam=0.8, mu=0.5, dt=0.1, output_limit=1.0, anti_windup=True)
    for _ in range(100):
        c.update(5.0)  # saturated for 10 s
    assert c.update(-0.5) < 1.0
    c.reset()
    assert c.update(0.1) == pytest.approx(FractionalPID(kp=1.0, ki=1.0, lam=0.8, mu=0.5, dt=0.1).update(0.1))
