"""The LQG controller: Riccati and Kalman recursions against SciPy, optimality, saturation, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from seeknav.control import Controller
from seeknav.control.lqg import LQG, lqr_gains
from seeknav.control.pid import PID
from seeknav.errors import BadInput

DT = 0.4
# heading and the lateral deviation it accumulates (6 cm steps), and a constant drift per step
A3 = np.array([[1.0, 0.0, 1.0], [0.06, 1.0, 0.0], [0.0, 0.0, 1.0]])
B3 = np.array([[DT], [0.0], [0.0]])
C3 = np.array([[1.0, 0.0, 0.0]])


def walk_lqg(horizon: int, *, drift_prior: float, drift_sigma: float, sw: float, sv: float, **kw) -> LQG:
    return LQG(A=A3, B=B3, C=C3, W=np.diag([sw**2, 0.0, 0.0]), V=sv**2, Q=np.zeros((3, 3)), R=1e-12,
               Qf=np.diag([0.0, 1.0, 0.0]), horizon=horizon, x0=[0.0, 0.0, drift_prior],
               P0=np.diag([0.0, 0.0, drift_sigma**2]), **kw)


def lateral(controller, w: np.ndarray, v: np.ndarray, drift: float) -> float:
    """The linear walk: lateral deviation after len(w) steps."""
    th = y = 0.0
    for k in range(len(w)):
        u = controller.update(-(th + v[k]))
        y += 0.06 * th
        th += u * DT + drift + w[k]
    return y


def test_long_horizon_gains_reach_the_algebraic_riccati_solution():
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.005], [0.1]])
    q, r = np.diag([1.0, 0.1]), 0.01
    gains = lqr_gains(a, b, q, r, np.zeros((2, 2)), 400)
    p = solve_discrete_are(a, b, q, r)
    k_inf = np.linalg.solve(b.T @ p @ b + r, b.T @ p @ a)[0]
    np.testing.assert_allclose(gains[0], k_inf, rtol=1e-8)
    # the last step only sees Qf = 0: no reason to act
    np.testing.assert_allclose(gains[-1], 0.0, atol=1e-12)


def test_filter_covariance_reaches_the_steady_state_kalman_solution():
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    w = np.diag([1e-4, 1e-3])
    c = LQG(A=a, B=[[0.0], [0.1]], C=[[1.0, 0.0]], W=w, V=0.01, Q=np.eye(2), R=1.0, Qf=np.eye(2),
            horizon=10, x0=[0.0, 0.0], P0=np.eye(2))
    for _ in range(500):
        c.update(0.0)
    # the prior covariance of the filter is the solution of the dual (filtering) Riccati equation
    p_prior = solve_discrete_are(a.T, np.array([[1.0], [0.0]]), w, 0.01)
    np.testing.assert_allclose(c.P, p_prior, rtol=1e-8)


def test_noise_free_known_state_is_driven_to_the_target_in_the_horizon():
    # a heading of 0.3 rad, known exactly: the final lateral deviation is cancelled
    c = walk_lqg(20, drift_prior=0.0, drift_sigma=0.0, sw=0.0, sv=1e-9)
    c.x0 = np.array([0.3, 0.0, 0.0])
    c.reset()
    th, y = 0.3, 0.0
    for k in range(20):
        u = c.update(-th)
        y += 0.06 * th
        th += u * DT
    assert abs(y) < 1e-6
    assert isinstance(c, Controller)


def test_lqg_estimates_an_unknown_drift_and_beats_a_tuned_pid():
    """The separation principle on the linear walk: the LQG, told neither the drift nor the noise
    realisation, ends closer to the line (root mean square over seeds) than the best of a grid of PIDs."""
    sw, sv, drift, n = math.radians(0.8), math.radians(0.5), math.radians(3.0) * 0.06, 50
    rng = np.random.default_rng(3)
    noise = [(rng.normal(0, sw, n), rng.normal(0, sv, n)) for _ in range(300)]

    def rms(make) -> float:
        return float(np.sqrt(np.mean([lateral(make(), w, v, drift) ** 2 for w, v in noise])))

    lqg = rms(lambda: walk_lqg(n, drift_prior=0.0, drift_sigma=drift, sw=sw, sv=sv))
    pids = [rms(lambda kp=kp, ki=ki: PID(kp=kp, ki=ki, kd=0.04, dt=DT)) for kp in (1.0, 2.2, 4.0) for ki in (2.0, 5.5, 10.0)]
    free = rms(lambda: PID(kp=0.0, dt=DT))
    assert lqg < min(pids)
    assert lqg < 0.05 * free


def test_the_filter_predicts_with_the_clamped_command():
    c = walk_lqg(30, drift_prior=0.0, drift_sigma=0.0, sw=1e-6, sv=1e-6, output_limit=0.05)
    c.x0 = np.array([0.5, 0.0, 0.0])
    c.reset()
    th = 0.5
    for _ in range(30):
        u = c.update(-th)
        assert abs(u) <= 0.05 + 1e-15
        th += u * DT
        # the estimate follows the true heading although most commands were clamped
        assert c.x[0] == pytest.approx(th, abs=1e-4)


def test_reset_replays_the_same_commands():
    c = walk_lqg(10, drift_prior=0.003, drift_sigma=0.003, sw=0.01, sv=0.01)
    errors = [0.01, -0.02, 0.005, 0.0, 0.03]
    first = [c.update(e) for e in errors]
    c.reset()
    assert [c.update(e) for e in errors] == first


def test_past_the_horizon_the_last_gain_is_kept():
    c = walk_lqg(3, drift_prior=0.0, drift_sigma=0.0, sw=0.01, sv=0.01)
    for _ in range(10):
        assert math.isfinite(c.update(0.01))
    assert c.step == 10


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"A": np.eye(2)}, "B"),
        ({"B": [[1.0], [0.0]]}, "B"),
        ({"C": [[1.0, 0.0]]}, "C"),
        ({"V": 0.0}, "V"),
        ({"V": float("nan")}, "V"),
        ({"R": 0.0}, "R"),
        ({"W": -np.eye(3)}, "W"),
        ({"Qf": [[0, 1, 0], [0, 0, 0], [0, 0, 0]]}, "Qf"),
        ({"horizon": 0}, "horizon"),
        ({"x0": [0.0, 0.0]}, "x0"),
        ({"x0": [0.0, float("inf"), 0.0]}, "x0"),
        ({"P0": np.full((3, 3), np.nan)}, "P0"),
        ({"output_limit": 0.0}, "output_limit"),
        ({"A": "north"}, "A"),
    ],
)
def test_bad_parameters_name_their_field(change, field):
    kw = {"A": A3, "B": B3, "C": C3, "W": np.diag([1e-4, 0.0, 0.0]), "V": 1e-4, "Q": np.zeros((3, 3)), "R": 1e-12,
          "Qf": np.diag([0.0, 1.0, 0.0]), "horizon": 5, "x0": [0.0, 0.0, 0.0], "P0": np.zeros((3, 3))}
    kw.update(change)
    with pytest.raises(BadInput) as err:
        LQG(**kw)
    assert err.value.field == field


def test_a_non_finite_error_is_refused():
    c = walk_lqg(5, drift_prior=0.0, drift_sigma=0.0, sw=0.01, sv=0.01)
    with pytest.raises(BadInput, match="finite"):
        c.update(float("nan"))
