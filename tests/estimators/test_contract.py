"""The contract every registered estimator keeps, parametrized over `REGISTRY`.

1. On a linear-Gaussian stream (constant-velocity truth, depth only, no gate, no robust
   loss) the online estimate equals an independent Kalman filter written here, with the
   estimator's own F, Q, R and P0, to 1e-6.
2. For any stream (gaps, missing halves, NaN/inf/zero/negative readings, outliers, bad
   stamps, every gate): only `StampError` is raised, and only for a stamp not after the
   last admitted one; one `Estimate` per `Measurement`; never NaN once initialised;
   variance > 0.
3. An unknown kind fails with the list of known kinds.

What an estimator exposes for (1):
    process_noise(dt_s) -> Q (2x2) added by one prediction over dt_s seconds;
    initial_covariance(sigma_m) -> P0 (2x2) of the state [z0, 0] set by the first usable
        depth reading z0 with standard deviation sigma_m (the estimate of that first frame).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from estimators.base import MAX_READING_M, MIN_READING_M, Estimator
from estimators.config import (
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    SmootherConfig,
)
from estimators.ekf import VARIANTS
from estimators.errors import StampError, UnknownEstimatorError
from estimators.records import Estimate, Measurement
from estimators.registry import REGISTRY, create

KINDS = sorted(REGISTRY)


def linear_config(kind: str) -> EstimatorConfig:
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="none"),
        ekf=EkfConfig(variant="constant_velocity"),
        smoother=SmootherConfig(robust="none"),
    )


def expected_process_noise(kind: str, config: EstimatorConfig, dt_s: float) -> NDArray[np.float64]:
    """Each kind's motion model, written out independently of its implementation."""
    if kind == "ekf":
        # The paper's Q = diag(sigma_p^2, sigma_v^2), per step.
        return np.diag([config.ekf.q_p_m2, config.ekf.q_v_m2ps2])
    if kind == "smoother":
        # Continuous white acceleration of density q = accel_sigma^2, integrated over dt.
        q = config.smoother.accel_sigma_mps2**2
        return q * np.array([[dt_s**3 / 3.0, dt_s**2 / 2.0], [dt_s**2 / 2.0, dt_s]])
    raise AssertionError(f"estimator kind {kind!r}: add its process model to this test")


def linear_gaussian_stream(seed: int, n: int) -> tuple[list[Measurement], float]:
    """Constant-velocity truth p = 3 + 0.4 t, depth = truth + N(0, 0.05^2), 30 Hz with
    jitter, every 17th frame without a reading. Returns the measurements and the sigma."""
    rng = np.random.default_rng(seed)
    sigma_m = 0.05
    t_ns = 1_000_000_000
    out = []
    for k in range(n):
        t_ns += int(rng.integers(30_000_000, 37_000_000))
        truth_m = 3.0 + 0.4 * (t_ns * 1e-9)
        depth_m = None if k % 17 == 16 else float(truth_m + rng.normal(0.0, sigma_m))
        out.append(Measurement(t_ns=t_ns, depth_m=depth_m, depth_sigma_m=sigma_m))
    return out, sigma_m


@pytest.mark.parametrize("kind", KINDS)
def test_registered_kinds_implement_the_protocol(kind: str) -> None:
    estimator = create(linear_config(kind))
    assert isinstance(estimator, Estimator)
    assert estimator.config.kind == kind
    for name in ("process_noise", "initial_covariance"):
        assert callable(getattr(estimator, name, None)), f"{kind} lacks {name}()"


@pytest.mark.parametrize("kind", KINDS)
def test_linear_gaussian_stream_matches_an_independent_kalman_filter(kind: str) -> None:
    config = linear_config(kind)
    estimator = create(config)
    model: Any = estimator  # process_noise / initial_covariance are beyond the protocol
    stream, sigma_m = linear_gaussian_stream(seed=7, n=240)
    R = sigma_m**2

    x: NDArray[np.float64] | None = None
    P: NDArray[np.float64] = np.zeros((2, 2))
    last_t_ns = 0
    for m in stream:
        est = estimator.update(m)
        if x is None:
            # First reading: x0 = [z0, 0] with the estimator's P0.
            assert m.depth_m is not None
            x = np.array([m.depth_m, 0.0])
            P = np.asarray(model.initial_covariance(sigma_m), dtype=np.float64)
        else:
            dt_s = (m.t_ns - last_t_ns) * 1e-9
            F = np.array([[1.0, dt_s], [0.0, 1.0]])
            Q = expected_process_noise(kind, config, dt_s)
            got_Q = np.asarray(model.process_noise(dt_s), dtype=np.float64)
            np.testing.assert_allclose(got_Q, Q, rtol=1e-12, atol=1e-15)
            x = F @ x
            P = F @ P @ F.T + Q
            if m.depth_m is not None:
                # Textbook form, not Joseph, so the algebra differs from the EKF's.
                S = P[0, 0] + R
                K = P[:, 0] / S
                x = x + K * (m.depth_m - x[0])
                P = P - np.outer(K, K) * S
        last_t_ns = m.t_ns
        assert est.initialized and not est.dropped and not est.depth_gated
        assert est.depth_used == (m.depth_m is not None)
        assert est.distance_m == pytest.approx(x[0], abs=1e-6)
        assert est.rate_mps == pytest.approx(x[1], abs=1e-6)
        assert est.variance_m2 == pytest.approx(P[0, 0], abs=1e-6)


# --- property tests -------------------------------------------------------------------

BAD_VALUES = [None, math.nan, math.inf, -math.inf, 0.0, -1.0, -0.0]
readings = st.one_of(
    st.sampled_from(BAD_VALUES),
    st.floats(0.3, 12.0),  # plausible distances
    st.floats(12.0, 1.0e4),  # outliers
    st.floats(1e-6, 0.3),  # too close, still positive
)
sigmas = st.one_of(st.none(), st.floats(1e-3, 2.0), st.just(math.nan), st.just(0.0))
# Interval to the previous stamp: mostly 30 Hz, some gaps up to 5 s, some bad (<= 0).
intervals_ns = st.one_of(
    st.integers(30_000_000, 37_000_000),
    st.integers(1, 5_000_000_000),
    st.integers(-100_000_000, 0),
)
frames = st.lists(st.tuples(intervals_ns, readings, sigmas, readings, sigmas), max_size=40)


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    frames=frames,
    gate=st.sampled_from(["paper", "chi2", "none"]),
    variant=st.sampled_from(VARIANTS),
    depth_noise=st.sampled_from(["paper", "d435i"]),
    on_bad_stamp=st.sampled_from(["error", "drop"]),
)
def test_any_stream_keeps_the_contract(
    kind: str,
    frames: list[tuple[int, float | None, float | None, float | None, float | None]],
    gate: str,
    variant: str,
    depth_noise: str,
    on_bad_stamp: str,
) -> None:
    config = EstimatorConfig(
        kind=kind,
        on_bad_stamp=on_bad_stamp,  # type: ignore[arg-type]
        gate=GateConfig(kind=gate),  # type: ignore[arg-type]
        depth_noise=DepthNoiseConfig(kind=depth_noise),  # type: ignore[arg-type]
        ekf=EkfConfig(variant=variant),  # type: ignore[arg-type]
    )
    estimator = create(config)
    t_ns = 10_000_000_000
    last_admitted_ns: int | None = None
    had_reading = False
    previous: Estimate | None = None
    for interval_ns, depth_m, depth_sigma_m, keypoint_m, keypoint_sigma_m in frames:
        t_ns += interval_ns
        m = Measurement(
            t_ns=t_ns,
            depth_m=depth_m,
            depth_sigma_m=depth_sigma_m,
            keypoint_m=keypoint_m,
            keypoint_sigma_m=keypoint_sigma_m,
        )
        bad_stamp = last_admitted_ns is not None and t_ns <= last_admitted_ns
        if bad_stamp and on_bad_stamp == "error":
            which = "duplicate" if t_ns == last_admitted_ns else "backwards"
            message = (
                f"{which} stamp: {t_ns} ns is not after the previous stamp {last_admitted_ns} ns"
            )
            with pytest.raises(StampError, match=re.escape(message)):
                estimator.update(m)
            continue
        forgotten = estimator.stats.incredible_states
        est = estimator.update(m)
        assert isinstance(est, Estimate)
        assert est.t_ns == t_ns
        if bad_stamp:
            assert est.dropped
            if previous is not None and previous.initialized:
                assert est.distance_m == previous.distance_m
                assert est.variance_m2 == previous.variance_m2
            assert not (est.depth_used or est.keypoint_used or est.depth_gated)
        else:
            assert not est.dropped
            last_admitted_ns = t_ns
            had_reading = had_reading or plausible(m.depth_m) or plausible(m.keypoint_m)
            if estimator.stats.incredible_states > forgotten:
                had_reading = False  # the track was forgotten (`credible`): no number
            assert est.initialized == had_reading
        if est.initialized:
            assert math.isfinite(est.distance_m) and est.distance_m >= 0.0
            assert math.isfinite(est.rate_mps)
            assert math.isfinite(est.variance_m2) and est.variance_m2 > 0.0
        assert not est.depth_used or m.has_depth
        assert not est.keypoint_used or m.has_keypoint
        assert not est.depth_gated or (m.has_depth and not est.depth_used)
        previous = est


def plausible(value_m: float | None) -> bool:
    """A reading the estimators use: a number in [MIN_READING_M, MAX_READING_M]."""
    return value_m is not None and MIN_READING_M <= value_m <= MAX_READING_M


def test_unknown_kind_lists_the_known_kinds() -> None:
    with pytest.raises(
        UnknownEstimatorError,
        match=re.escape("unknown estimator kind 'foo'; known kinds: ekf, smoother"),
    ):
        create(EstimatorConfig(kind="foo"))
