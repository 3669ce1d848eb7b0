"""The depth camera's overshoot as an estimated state (`depth_bias.enabled`,
docs/depth-bias.md): a depth reading is p + b (p - start)+, b a Gauss-Markov process with
the prior N(0, overshoot_sigma_per_m^2), taught by the keypoint past the start.

Unless a test says otherwise: no gate, no robust loss, depth sigma 0.05 m, keypoint sigma
3% of the distance, overshoot start 4 m, prior sigma 0.1 per metre, tau 3 s.
"""

from __future__ import annotations

import dataclasses
import math
import re

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X
from numpy.typing import NDArray

from estimators.config import (
    DepthBiasConfig,
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    KeypointNoiseConfig,
    ScaleConfig,
    SmootherConfig,
)
from estimators.ekf import PaperEkf
from estimators.records import Measurement
from estimators.smoother import FixedLagSmoother
from estimators.state import StateLayout, bias_step

Array = NDArray[np.float64]
MS = 1_000_000
DEPTH_SIGMA_M = 0.05
SIGMA_PER_M = 0.1


def bias_config(
    kind: str = "smoother", enabled: bool = True, robust: str = "none", **scale: object
) -> EstimatorConfig:
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="none"),
        depth_noise=DepthNoiseConfig(
            kind="paper",
            paper_variance_m2=DEPTH_SIGMA_M**2,
            overshoot_start_m=4.0,
            overshoot_sigma_per_m=SIGMA_PER_M,
        ),
        keypoint_noise=KeypointNoiseConfig(kind="proportional", relative=0.03, floor_m=0.0),
        ekf=EkfConfig(variant="keypoint_measurement"),
        smoother=SmootherConfig(robust=robust, lag_s=0.6),  # type: ignore[arg-type]
        depth_bias=DepthBiasConfig(enabled=enabled, tau_s=3.0),
        scale=ScaleConfig(enabled=bool(scale), **scale),  # type: ignore[arg-type]
    )


def stream(
    seed: int, n: int, near_m: float, far_m: float, overshoot_per_m: float
) -> list[Measurement]:
    """Out from `near_m` to `far_m` and back at 30 Hz with stamp jitter; depth = truth +
    overshoot_per_m (truth - 4)+ + N(0, 0.05^2), missing on every 11th frame; keypoint =
    truth (1 + N(0, 0.03^2)), missing on every 13th."""
    rng = np.random.default_rng(seed)
    out, t_ns = [], 0
    for k in range(n):
        truth = near_m + (far_m - near_m) * 0.5 * (1.0 - math.cos(2 * math.pi * k / n))
        depth: float | None = float(
            truth + overshoot_per_m * max(truth - 4.0, 0.0) + rng.normal(0, DEPTH_SIGMA_M)
        )
        if k % 11 == 10:
            depth = None
        kp = None if k % 13 == 12 else float(truth * (1 + rng.normal(0, 0.03)))
        out.append(Measurement(t_ns=t_ns, depth_m=depth, keypoint_m=kp))
        t_ns += int(rng.integers(30 * MS, 37 * MS))
    return out


def truth_of(n: int, near_m: float, far_m: float) -> Array:
    k = np.arange(n)
    return near_m + (far_m - near_m) * 0.5 * (1.0 - np.cos(2 * np.pi * k / n))


# --- the model --------------------------------------------------------------------------------


def test_depth_row_by_hand_and_its_derivative() -> None:
    layout = StateLayout(biased=True, bias_start_m=4.0)
    assert layout.names == ("p", "v", "b") and layout.b == 2
    h, predicted = layout.depth_row(np.array([7.0, 0.3, 0.05]))
    assert predicted == pytest.approx(7.0 + 0.05 * 3.0, rel=1e-15)
    np.testing.assert_allclose(h, [1.05, 0.0, 3.0], rtol=1e-15)
    x = np.array([7.0, 0.3, 0.05])
    for i in range(3):
        dx = np.zeros(3)
        dx[i] = 1e-6
        numeric = (layout.depth_row(x + dx)[1] - layout.depth_row(x - dx)[1]) / 2e-6
        assert h[i] == pytest.approx(numeric, rel=1e-7, abs=1e-9)
    # Within the start the bias is not in the reading at all.
    h_near, near = layout.depth_row(np.array([3.0, 0.0, 0.2]))
    np.testing.assert_array_equal(h_near, [1.0, 0.0, 0.0])
    assert near == 3.0
    both = StateLayout(scaled=True, biased=True)
    assert both.names == ("p", "v", "s", "b") and both.b == 3
    with pytest.raises(ValueError, match=re.escape("this state holds no depth bias")):
        _ = StateLayout().b


def test_bias_step_is_a_gauss_markov_process_with_the_prior_as_its_stationary_law() -> None:
    phi, q = bias_step(DepthBiasConfig(enabled=True, tau_s=2.0), 0.1, 0.5)
    assert phi == pytest.approx(math.exp(-0.25), rel=1e-15)
    # Var b stays 0.1^2 from one step to the next: phi^2 0.01 + q = 0.01.
    assert phi * phi * 0.01 + q == pytest.approx(0.01, rel=1e-12)


def test_the_bias_needs_a_prior_sigma_and_the_ekf_needs_the_keypoint_as_a_reading() -> None:
    with pytest.raises(
        ValueError,
        match=re.escape(
            "depth_bias.enabled needs depth_noise.overshoot_sigma_per_m > 0 (the bias's prior "
            "sigma), got 0.0"
        ),
    ):
        EstimatorConfig(depth_bias=DepthBiasConfig(enabled=True))
    config = dataclasses.replace(bias_config("ekf"), ekf=EkfConfig(variant="constant_velocity"))
    with pytest.raises(
        ValueError,
        match=re.escape(
            "depth_bias.enabled needs ekf.variant keypoint_measurement (the keypoint is what "
            "teaches the bias), got 'constant_velocity'"
        ),
    ):
        PaperEkf(config)
    with pytest.raises(ValueError, match=re.escape("depth_bias.tau_s must be a positive number")):
        DepthBiasConfig(tau_s=float("nan"))


# --- what it does -----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_within_the_start_the_bias_costs_nothing(kind: str) -> None:
    # Every frame within 4 m: the reading has no b column, b is independent of [p, v], and
    # the estimates are those without the bias state.
    ms = stream(seed=1, n=300, near_m=1.5, far_m=3.9, overshoot_per_m=0.3)
    make = PaperEkf if kind == "ekf" else FixedLagSmoother
    with_bias, without = make(bias_config(kind)), make(bias_config(kind, enabled=False))
    for m in ms:
        a, b = with_bias.update(m), without.update(m)
        assert a.distance_m == pytest.approx(b.distance_m, abs=1e-9)
        assert a.rate_mps == pytest.approx(b.rate_mps, abs=1e-8)
        assert a.variance_m2 == pytest.approx(b.variance_m2, rel=1e-8)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_an_overshoot_is_learnt_from_the_keypoint_and_its_sigma_covers_the_error(
    kind: str,
) -> None:
    # Out to 8.5 m and back, the depth overshooting 0.15 m per metre past 4 m (0.67 m at
    # 8.5 m). Without the state the overshoot's sigma is added to each reading and the
    # estimate still leans to the depth; with it the keypoint teaches b.
    n = 900
    ms = stream(seed=2, n=n, near_m=2.0, far_m=8.5, overshoot_per_m=0.15)
    truth = truth_of(n, 2.0, 8.5)
    make = PaperEkf if kind == "ekf" else FixedLagSmoother
    errors: dict[bool, list[float]] = {True: [], False: []}
    z2: list[float] = []
    for enabled in (True, False):
        estimator = make(bias_config(kind, enabled=enabled))
        for m, d in zip(ms, truth, strict=True):
            est = estimator.update(m)
            if d > 7.0:
                errors[enabled].append(est.distance_m - d)
                if enabled:
                    z2.append((est.distance_m - d) ** 2 / est.variance_m2)
    rmse = {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in errors.items()}
    mean = {k: float(np.mean(v)) for k, v in errors.items()}
    # Past 7 m the estimate without the state leans to the depth by 0.11 m (ekf 0.116,
    # smoother 0.112); with it the lean is gone (0.007, 0.005), the RMSE about halves (ekf
    # 0.175 -> 0.084 m, smoother 0.136 -> 0.070 m) and the sigma covers the error (NEES 0.54
    # and 0.55).
    assert mean[False] > 0.1
    assert abs(mean[True]) < 0.02
    assert rmse[True] < 0.6 * rmse[False]
    assert float(np.mean(z2)) < 1.5


def reference_filter(config: EstimatorConfig, ms: list[Measurement]) -> list[tuple[Array, Array]]:
    """The smoother's online estimate on [p, v, b] as a numpy filter: F = [[1, dt, 0],
    [0, 1, 0], [0, 0, phi]], Q = blockdiag(q [[dt^3/3, dt^2/2], [dt^2/2, dt]], (1 - phi^2)
    sigma_b^2), the depth p + b (p - 4)+ linearised at the prediction, the keypoint p."""
    q = config.smoother.accel_sigma_mps2**2
    tau = config.depth_bias.tau_s

    def update(x: Array, P: Array, H: Array, y: float, R: float) -> tuple[Array, Array]:
        K = P @ H / (H @ P @ H + R)
        A = np.eye(3) - np.outer(K, H)
        return x + K * y, A @ P @ A.T + R * np.outer(K, K)

    out = []
    x, P = np.zeros(3), np.zeros((3, 3))
    for k, m in enumerate(ms):
        if k == 0:
            assert m.depth_m is not None
            # The first frame: b ~ N(0, sigma_b^2) and the depth row at x0 = [z, 0, 0],
            # z = p + b g with g = (z - 4)+, so p = z - b g: Var p = R + g^2 sigma_b^2,
            # Cov(p, b) = -g sigma_b^2.
            g, var_b = max(m.depth_m - 4.0, 0.0), SIGMA_PER_M**2
            x = np.array([m.depth_m, 0.0, 0.0])
            P = np.diag([DEPTH_SIGMA_M**2 + g * g * var_b, config.smoother.initial_rate_sigma_mps**2, var_b])
            P[0, 2] = P[2, 0] = -g * var_b
        else:
            dt = (m.t_ns - ms[k - 1].t_ns) * 1e-9
            phi = math.exp(-dt / tau)
            F = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, phi]])
            Q = np.zeros((3, 3))
            Q[:2, :2] = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
            Q[2, 2] = (1 - phi * phi) * SIGMA_PER_M**2
            x, P = F @ x, F @ P @ F.T + Q
            if m.depth_m is not None:
                g = max(x[0] - 4.0, 0.0)
                H = np.array([1.0 + (x[2] if g > 0 else 0.0), 0.0, g])
                x, P = update(x, P, H, m.depth_m - (x[0] + x[2] * g), DEPTH_SIGMA_M**2)
        if m.keypoint_m is not None:
            x, P = update(x, P, np.array([1.0, 0.0, 0.0]), m.keypoint_m - x[0], (0.03 * m.keypoint_m) ** 2)
        out.append((x.copy(), P.copy()))
    return out


def test_the_smoothers_online_estimate_is_the_filter_with_its_model() -> None:
    # Relinearisation off and a Gaussian loss: the graph's online estimate is the EKF with
    # the smoother's Q and the depth linearised at the prediction.
    ms = stream(seed=3, n=400, near_m=3.0, far_m=8.0, overshoot_per_m=0.1)
    smoother = FixedLagSmoother(bias_config())
    for m, (x, P) in zip(ms, reference_filter(smoother.config, ms), strict=True):
        smoother.update(m)
        joint = smoother.joint_state
        assert joint is not None
        np.testing.assert_allclose(joint[0], x, rtol=0, atol=1e-6)
        np.testing.assert_allclose(joint[1], P, rtol=1e-5, atol=1e-9)
    assert smoother.stats.solver_recoveries == 0


@pytest.mark.parametrize("robust", ["huber", "none"])
def test_covariance_recursion_with_scale_and_bias_equals_gtsams_marginals(robust: str) -> None:
    ms = stream(seed=4, n=240, near_m=2.0, far_m=8.0, overshoot_per_m=0.12)
    ms = [
        dataclasses.replace(
            m,
            depth_m=m.depth_m + 1.5 if m.depth_m is not None and k % 17 == 5 else m.depth_m,
            track_id=1 if k < 150 else 2,
        )
        for k, m in enumerate(ms)
    ]
    smoother = FixedLagSmoother(bias_config(robust=robust, initial_sigma=0.1))
    assert smoother.joint_state is None
    checked = 0
    for m in ms:
        est = smoother.update(m)
        solver = smoother._solver
        assert isinstance(solver, gtsam.IncrementalFixedLagSmoother)
        joint = smoother.joint_state
        assert joint is not None and joint[0].shape == (4,)
        np.testing.assert_allclose(
            joint[1], solver.marginalCovariance(X(smoother._key)), rtol=1e-7, atol=1e-12
        )
        if est.smoothed is not None:
            oldest = smoother._window.oldest.key
            np.testing.assert_allclose(
                smoother._covariances.smoothed[0],
                solver.marginalCovariance(oldest),
                rtol=1e-6,
                atol=1e-12,
            )
            checked += 1
    assert checked > 200 and smoother.stats.scale_resets == 1
    assert smoother.stats.solver_recoveries == 0
