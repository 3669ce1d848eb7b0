"""The state layout both estimators share (estimators/state.py) and the smoother's motion
factor on it: known values by hand, and the Kalman algebra against the textbook forms."""

from __future__ import annotations

import re

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X
from hypothesis import given, settings
from hypothesis import strategies as st

from estimators.config import EstimatorConfig, ScaleConfig
from estimators.smoother import motion_factor, whitening
from estimators.smoother.factors import process_noise
from estimators.state import MIN_SCALE, StateLayout, Step, correct, predict


def test_the_layout_follows_the_config() -> None:
    assert StateLayout.of(EstimatorConfig()).names == ("p", "v")
    scaled = StateLayout.of(EstimatorConfig(scale=ScaleConfig(enabled=True)))
    assert scaled.names == ("p", "v", "s") and scaled.dim == 3 and scaled.s == 2
    with pytest.raises(ValueError, match=re.escape("this state holds no scale")):
        _ = StateLayout().s


def test_step_by_hand() -> None:
    Q_pv = np.array([[1.0, 2.0], [2.0, 5.0]])
    plain = Step.of(*StateLayout().step_floats(0.5, Q_pv, travel_m=0.25))
    np.testing.assert_array_equal(plain.F, [[1.0, 0.5], [0.0, 1.0]])
    np.testing.assert_array_equal(plain.Q, Q_pv)
    np.testing.assert_array_equal(plain.u, [0.25, 0.0])
    walk = Step.of(*StateLayout(scaled=True).step_floats(0.5, Q_pv, 0.25, var_s=1e-4))
    np.testing.assert_array_equal(walk.F, [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(walk.Q, [[1.0, 2.0, 0.0], [2.0, 5.0, 0.0], [0.0, 0.0, 1e-4]])
    np.testing.assert_array_equal(walk.u, [0.25, 0.0, 0.0])
    # A new person: s_k ~ N(1.0, var_s), whatever s_{k-1} was.
    reset = Step.of(*StateLayout(scaled=True).step_floats(0.5, Q_pv, 0.0, var_s=0.01, reset_s=1.0))
    x, P = predict(np.array([4.0, 1.0, 0.8]), np.diag([0.1, 0.2, 0.003]), reset)
    np.testing.assert_allclose(x, [4.5, 1.0, 1.0])
    assert P[2, 2] == pytest.approx(0.01) and P[0, 2] == 0.0 and P[1, 2] == 0.0


def test_a_reverting_velocity_by_hand() -> None:
    """`velocity_tau_s`: v_k = phi v_{k-1}, phi = exp(-dt / tau), and p moves by the
    integral of the decaying velocity, tau (1 - phi) v_{k-1}."""
    Q_pv = np.array([[1.0, 2.0], [2.0, 5.0]])
    step = Step.of(*StateLayout().step_floats(0.5, Q_pv, velocity_tau_s=1.0))
    phi = np.exp(-0.5)  # 0.60653
    np.testing.assert_allclose(step.F, [[1.0, 1.0 - phi], [0.0, phi]])
    np.testing.assert_array_equal(step.Q, Q_pv)
    x, P = predict(np.array([4.0, 2.0]), np.diag([0.1, 0.2]), step)
    np.testing.assert_allclose(x, [4.0 + 2.0 * (1.0 - phi), 2.0 * phi])
    # P^- = F P F^T + Q, by hand: 0.1 + 0.2 (1 - phi)^2 + 1, 0.2 (1 - phi) phi + 2,
    # 0.2 phi^2 + 5.
    a = 1.0 - phi
    np.testing.assert_allclose(
        P, [[1.1 + 0.2 * a * a, 2.0 + 0.2 * a * phi], [2.0 + 0.2 * a * phi, 5.0 + 0.2 * phi**2]]
    )
    # Coasting levels off: from 2 m/s the position moves at most tau * 2 = 2 m in all.
    x = np.array([4.0, 2.0])
    for _ in range(200):
        x = step.F @ x
    assert x[0] == pytest.approx(6.0, abs=1e-9) and abs(x[1]) < 1e-40
    # tau 0 (the default) is the constant-velocity model.
    plain = Step.of(*StateLayout().step_floats(0.5, Q_pv, velocity_tau_s=0.0))
    np.testing.assert_array_equal(plain.F, [[1.0, 0.5], [0.0, 1.0]])


def test_keypoint_row_is_the_derivative_of_p_over_s() -> None:
    layout = StateLayout(scaled=True)
    x = np.array([6.0, -0.4, 1.08])
    h, predicted = layout.keypoint_row(x)
    assert predicted == pytest.approx(6.0 / 1.08, rel=1e-15)
    eps = 1e-6
    for i in range(3):
        dx = np.zeros(3)
        dx[i] = eps
        numeric = (layout.keypoint_row(x + dx)[1] - layout.keypoint_row(x - dx)[1]) / (2 * eps)
        assert h[i] == pytest.approx(numeric, rel=1e-7, abs=1e-9)
    h2, predicted2 = StateLayout().keypoint_row(np.array([6.0, -0.4]))
    np.testing.assert_array_equal(h2, [1.0, 0.0])
    assert predicted2 == 6.0


def test_valid_rejects_what_no_estimator_may_report() -> None:
    layout = StateLayout(scaled=True)
    P = np.diag([0.1, 0.2, 0.01])
    assert layout.valid(np.array([5.0, 0.0, 1.0]), P)
    assert not layout.valid(np.array([5.0, 0.0, MIN_SCALE / 2]), P)
    assert not layout.valid(np.array([np.nan, 0.0, 1.0]), P)
    assert not layout.valid(np.array([5.0, 0.0, 1.0]), np.diag([0.1, 0.2, 0.0]))
    assert not StateLayout().valid(np.array([5.0, 0.0]), np.diag([0.0, 0.2]))


def _spd(draw: st.DrawFn, n: int) -> np.ndarray:
    entries = draw(st.lists(st.floats(-2.0, 2.0), min_size=n * n, max_size=n * n))
    A = np.array(entries).reshape(n, n)
    P = A @ A.T + 0.05 * np.eye(n)
    return (P + P.T) / 2  # exactly symmetric


@st.composite
def _problem(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    P = _spd(draw, 3)
    x = np.array(draw(st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3)))
    h = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)))
    return x, P, h, draw(st.floats(-5.0, 5.0)), draw(st.floats(0.01, 10.0))


@settings(max_examples=60, deadline=None)
@given(_problem())
def test_correct_is_the_kalman_update_and_the_consider_update(
    problem: tuple[np.ndarray, np.ndarray, np.ndarray, float, float],
) -> None:
    x, P, h, y, R = problem
    # The optimal gain: the textbook short form P - K S K^T.
    out = correct(x, P, h, y, R)
    assert out is not None
    S = h @ P @ h + R
    K = P @ h / S
    np.testing.assert_allclose(out[0], x + K * y, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out[1], P - np.outer(K, K) * S, rtol=1e-7, atol=1e-9)
    # The consider update: gain row 2 zeroed, Joseph form (I - K h^T) P (I - K h^T)^T + K R K^T.
    frozen = correct(x, P, h, y, R, frozen=2)
    assert frozen is not None
    Kf = K.copy()
    Kf[2] = 0.0
    A = np.eye(3) - np.outer(Kf, h)
    assert frozen[0][2] == x[2]
    np.testing.assert_allclose(frozen[0], x + Kf * y, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        frozen[1], A @ P @ A.T + R * np.outer(Kf, Kf), rtol=1e-7, atol=1e-9
    )
    np.testing.assert_array_equal(frozen[1], frozen[1].T)


def test_correct_refuses_an_infinite_variance() -> None:
    assert correct(np.zeros(2), np.eye(2), np.array([1.0, 0.0]), 1.0, float("inf")) is None


def test_motion_factor_of_the_scaled_layout_is_the_step_whitened() -> None:
    # 0.5 r^T Q^-1 r with r = x_k - F x_{k-1} - u, for the walk and for a reset step.
    dt = 1 / 30
    layout = StateLayout(scaled=True)
    rng = np.random.default_rng(4)
    for reset in (None, 1.0):
        step = Step.of(*layout.step_floats(dt, process_noise(dt, 1.5), 0.02, var_s=2.5e-7, reset_s=reset))
        W = whitening(dt, 1.5, step.Q)
        np.testing.assert_allclose(W.T @ W, np.linalg.inv(step.Q), rtol=1e-9)
        factor = motion_factor(X(0), X(1), step, W)
        for _ in range(3):
            x0 = rng.normal([5.0, 0.0, 1.0], 0.3)
            x1 = rng.normal([5.0, 0.0, 1.0], 0.3)
            values = gtsam.Values()
            values.insert(X(0), x0)
            values.insert(X(1), x1)
            r = x1 - step.F @ x0 - step.u
            expected = 0.5 * r @ np.linalg.inv(step.Q) @ r
            assert factor.error(values) == pytest.approx(expected, rel=1e-9)
