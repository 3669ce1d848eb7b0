"""The smoother's window covariance recursion applied as one block against the same readings
applied one at a time, each a rank-one update written out here; and the two ways of reading
the smoother's estimates (gtsam 4.3.0's accessor and 4.3a1's whole-window values) against
each other on one real solver."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X

from estimators.config import EstimatorConfig, ScaleConfig, SmootherConfig
from estimators.records import Measurement
from estimators.smoother import FixedLagSmoother, window
from estimators.smoother.solver import estimate_vectors
from estimators.smoother.window import WindowCovariances
from estimators.state import Step

Array = np.ndarray


def sequential(
    Ps: Array, Cs: Array, step: Step, rows: list[tuple[Array, float]], P_pred: Array
) -> tuple[Array, Array]:
    """The recursion one reading at a time: g_j = C_j h, S = h P^- h + R; P_j -= g g^T / S,
    C_j -= g (P^- h)^T / S, P^- -= (P^- h)(P^- h)^T / S (an infinite R has no weight)."""
    Ps, Cs, P_pred = Ps.copy(), np.array([C @ step.F.T for C in Cs]), P_pred.copy()
    for h, R in rows:
        if not math.isfinite(R):
            continue
        Ph = P_pred @ h
        S = float(h @ Ph) + R
        for j in range(len(Ps)):
            g = Cs[j] @ h
            Ps[j] = Ps[j] - np.outer(g, g) / S
            Cs[j] = Cs[j] - np.outer(g, Ph) / S
        P_pred = P_pred - np.outer(Ph, Ph) / S
    return Ps, Cs


def random_spd(rng: np.random.Generator, d: int) -> Array:
    A = rng.normal(size=(d, d))
    return A @ A.T + 0.5 * np.eye(d)


@pytest.mark.parametrize("n_rows", [0, 1, 2, 3])
@pytest.mark.parametrize("popped", [0, 1, 2])
def test_block_update_equals_readings_one_at_a_time(n_rows: int, popped: int) -> None:
    rng = np.random.default_rng(100 + 10 * n_rows + popped)
    d, n = 3, 6
    covariances = WindowCovariances(d)
    covariances.start(random_spd(rng, d))
    # A window of n frames with unrelated covariances (the algebra does not need them to
    # come from one stream).
    covariances.smoothed = np.array([random_spd(rng, d) for _ in range(n)])
    covariances.cross = rng.normal(size=(n, d, d))
    F = np.eye(d)
    F[0, 1] = 1.0 / 30.0
    F[1, 1] = 0.97
    step = Step(F=F, Q=np.diag([1e-4, 1e-2, 1e-6]), u=np.zeros(d))
    P_pred = F @ covariances.smoothed[-1] @ F.T + step.Q
    rows = [(rng.normal(size=d), float(rng.uniform(0.01, 0.5))) for _ in range(n_rows)]
    rows.insert(len(rows) // 2, (rng.normal(size=d), math.inf))  # a Tukey weight of 0
    expected_P, expected_C = sequential(covariances.smoothed, covariances.cross, step, rows, P_pred)
    P_online = random_spd(rng, d)
    covariances.advance(step, rows, P_online, popped)
    assert covariances.smoothed.shape == (n - popped + 1, d, d)
    np.testing.assert_allclose(covariances.smoothed[:-1], expected_P[popped:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(covariances.cross[:-1], expected_C[popped:], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(covariances.smoothed[-1], P_online)
    np.testing.assert_array_equal(covariances.cross[-1], P_online)


class WithoutVectorAccessor:
    """A real GTSAM smoother seen as gtsam 4.3a1 wraps it: no `calculateEstimateVector`."""

    def __init__(self, solver: gtsam.IncrementalFixedLagSmoother) -> None:
        self._solver = solver

    def calculateEstimate(self) -> gtsam.Values:  # noqa: N802 (GTSAM's name)
        return self._solver.calculateEstimate()


def test_both_ways_of_reading_the_estimates_agree() -> None:
    config = EstimatorConfig(scale=ScaleConfig(enabled=True), smoother=SmootherConfig(lag_s=0.5))
    smoother = FixedLagSmoother(config)
    rng = np.random.default_rng(7)
    for k in range(60):
        p = 3.0 + 0.02 * k
        smoother.update(
            Measurement(
                t_ns=k * 33_333_333,
                depth_m=p + float(rng.normal(0.0, 0.03)),
                depth_sigma_m=0.03,
                keypoint_m=p * (1.0 + float(rng.normal(0.0, 0.05))),
            )
        )
    solver = smoother._solver
    assert isinstance(solver, gtsam.IncrementalFixedLagSmoother)
    keys = [X(smoother._key), smoother._window.oldest.key]
    assert keys[0] != keys[1]
    values = solver.calculateEstimate()
    expected = [np.asarray(values.atVector(key)) for key in keys]
    for got in (
        estimate_vectors(solver, keys),
        estimate_vectors(WithoutVectorAccessor(solver), keys),  # type: ignore[arg-type]
    ):
        assert len(got) == 2
        for vector, want in zip(got, expected, strict=True):
            assert vector.dtype == np.float64 and vector.shape == (3,)
            np.testing.assert_array_equal(vector, want)
    assert float(expected[0][0]) == pytest.approx(4.18, abs=0.1)  # p near the last truth 4.18 m


def test_collinear_readings_on_a_wide_prior_fall_back_to_one_at_a_time() -> None:
    # Without the scale the depth and the keypoint rows are both e_p: with P^- 2e8 m^2 and
    # R 1e-8 m^2 the block's L22^2 = S11 - S01^2 / S00 cancels to 0 or below (it is R1 + the
    # second reading's variance after the first, at least R1), which raised
    # ZeroDivisionError; the readings then go one after the other.
    d = 3
    P = np.diag([2e8, 1.0, 1e-6])
    covariances = WindowCovariances(d)
    covariances.start(P)
    step = Step(F=np.eye(d), Q=np.zeros((d, d)), u=np.zeros(d))
    unit = np.array([1.0, 0.0, 0.0])
    rows = [(unit, 1e-8), (unit, 1e-8)]
    H = np.array([unit, unit])
    HP = H @ P
    assert window._inverse_cholesky((HP @ H.T).tolist(), [1e-8, 1e-8]) is None
    expected_P, expected_C = sequential(covariances.smoothed, covariances.cross, step, rows, P)
    covariances.advance(step, rows, np.eye(d), 0)
    np.testing.assert_allclose(covariances.smoothed[0], expected_P[0], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(covariances.cross[0], expected_C[0], rtol=1e-9, atol=1e-15)
    # Finite, and at most R / 2 (the subtraction rounds 2e8 - 2e8 (1 - 5e-17) to 0 here: an
    # unusable smoothed state, which `_solve` then does not report).
    assert np.isfinite(covariances.smoothed).all()
    assert abs(covariances.smoothed[0][0, 0]) <= 0.5e-8


def test_the_smoother_takes_collinear_readings_after_a_wide_first_frame() -> None:
    # The hostile stream that crashed `update`: a first keypoint of sigma 12663.8 m (inside
    # the guard's bounds), then depth and keypoint agreeing to 0.1 mm.
    smoother = FixedLagSmoother(EstimatorConfig(scale=ScaleConfig(enabled=False)))
    smoother.update(Measurement(t_ns=0, keypoint_m=5.0, keypoint_sigma_m=12663.801734674022))
    for k in range(1, 40):
        est = smoother.update(
            Measurement(
                t_ns=k * 33_333_333,
                depth_m=5.0,
                depth_sigma_m=1e-4,
                keypoint_m=5.0,
                keypoint_sigma_m=1e-4,
            )
        )
        assert est.initialized and est.depth_used and est.keypoint_used
        assert est.distance_m == pytest.approx(5.0, abs=1e-3)
        assert math.isfinite(est.variance_m2) and est.variance_m2 > 0.0
    assert est.smoothed is not None and est.smoothed.variance_m2 > 0.0
    assert smoother.stats.solver_recoveries == 0
