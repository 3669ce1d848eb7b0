"""The fixed-lag GTSAM smoother against an independent Kalman filter and Rauch-Tung-Striebel
smoother written here, the Huber weight worked by hand, gaps, solver failures, the batch
backend and the lag window.

Unless a test says otherwise: depth readings carry their sigma, no gate, no robust loss,
accel_sigma 1 m/s^2 (q = 1), initial rate sigma 1 m/s, lag 1 s.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re

import gtsam
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from estimators.config import (
    EstimatorConfig,
    GateConfig,
    KeypointNoiseConfig,
    ScaleConfig,
    SmootherConfig,
)
from estimators.errors import StampError
from estimators.records import Estimate, Measurement
from estimators.smoother import FixedLagSmoother, motion_factor, whitened_motion, whitening
from estimators.state import StateLayout, Step

Array = NDArray[np.float64]
FRAME_NS = 33_333_333  # 30 Hz
SIGMA_M = 0.05


def make_smoother(
    gate: str = "none", on_bad_stamp: str = "error", **smoother: object
) -> FixedLagSmoother:
    options: dict[str, object] = {"robust": "none"}
    options.update(smoother)
    config = EstimatorConfig(
        on_bad_stamp=on_bad_stamp,  # type: ignore[arg-type]
        gate=GateConfig(kind=gate),  # type: ignore[arg-type]
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=0.2),
        smoother=SmootherConfig(**options),  # type: ignore[arg-type]
    )
    return FixedLagSmoother(config)


def stream(seed: int, n: int, keypoints: bool = False) -> list[Measurement]:
    """A person walking p = 4 + 0.6 sin(0.8 t) at 30 Hz with stamp jitter; depth readings
    with per-frame sigmas, every 11th frame without any reading, optional keypoints."""
    rng = np.random.default_rng(seed)
    t_ns = 2_000_000_000
    out = []
    for k in range(n):
        t_ns += int(rng.integers(30_000_000, 37_000_000))
        truth_m = 4.0 + 0.6 * math.sin(0.8 * t_ns * 1e-9)
        if k % 11 == 10 and k > 0:
            out.append(Measurement(t_ns=t_ns))
            continue
        sigma_m = float(rng.uniform(0.03, 0.1))
        kp = float(truth_m + rng.normal(0.0, 0.2)) if keypoints and k % 3 == 0 else None
        out.append(
            Measurement(
                t_ns=t_ns,
                depth_m=float(truth_m + rng.normal(0.0, sigma_m)),
                depth_sigma_m=sigma_m,
                keypoint_m=kp,
            )
        )
    return out


# --- the independent reference: KF forward pass and RTS backward pass ---------------------


def reference_q(dt_s: float, q: float = 1.0) -> Array:
    # Continuous white acceleration of density q integrated over dt.
    return q * np.array([[dt_s**3 / 3, dt_s**2 / 2], [dt_s**2 / 2, dt_s]])


def reference_f(dt_s: float, velocity_tau_s: float = 0.0) -> Array:
    """Constant velocity, or (tau > 0) a velocity decaying as exp(-t / tau), p moving by its
    integral tau (1 - exp(-dt / tau)) v."""
    if velocity_tau_s <= 0:
        return np.array([[1.0, dt_s], [0.0, 1.0]])
    phi = math.exp(-dt_s / velocity_tau_s)
    return np.array([[1.0, velocity_tau_s * (1.0 - phi)], [0.0, phi]])


def kalman(
    ms: list[Measurement],
    rate_sigma: float = 1.0,
    kp_sigma: float = 0.2,
    velocity_tau_s: float = 0.0,
    tau_unseen_only: bool = False,
) -> tuple[list[Array], list[Array], list[Array], list[Array]]:
    """Filtered means/covariances and the one-step predictions (x_k|k-1, P_k|k-1).

    The first frame has a depth reading z0: x0 = [z0, 0], P0 = diag(sigma0^2, rate^2),
    then that frame's keypoint as a measurement. `tau_unseen_only`: the reversion only
    into a frame without readings, constant velocity into one with readings.
    """
    xs, Ps, xps, Pps = [], [], [], []
    x = np.zeros(2)
    P = np.zeros((2, 2))
    for k, m in enumerate(ms):
        readings = []
        if m.depth_m is not None:
            assert m.depth_sigma_m is not None
            readings.append((m.depth_m, m.depth_sigma_m**2))
        if m.keypoint_m is not None:
            readings.append((m.keypoint_m, kp_sigma**2))
        if k == 0:
            z0, r0 = readings.pop(0)
            x = np.array([z0, 0.0])
            P = np.diag([r0, rate_sigma**2])
            xp, Pp = x.copy(), P.copy()
        else:
            dt_s = (m.t_ns - ms[k - 1].t_ns) * 1e-9
            seen = bool(readings)
            F = reference_f(dt_s, 0.0 if tau_unseen_only and seen else velocity_tau_s)
            x = F @ x
            P = F @ P @ F.T + reference_q(dt_s)
            xp, Pp = x.copy(), P.copy()
        for z, r in readings:
            S = P[0, 0] + r
            K = P[:, 0] / S
            x = x + K * (z - x[0])
            P = P - np.outer(K, K) * S
        xs.append(x)
        Ps.append(P)
        xps.append(xp)
        Pps.append(Pp)
    return xs, Ps, xps, Pps


def rts(ms: list[Measurement]) -> tuple[list[Array], list[Array]]:
    """Fixed-interval RTS smoother over all of `ms`: x_j|n, P_j|n for every j."""
    xs, Ps, xps, Pps = kalman(ms)
    n = len(ms)
    xs_s, Ps_s = [np.zeros(2)] * n, [np.zeros((2, 2))] * n
    xs_s[-1], Ps_s[-1] = xs[-1], Ps[-1]
    for j in range(n - 2, -1, -1):
        dt_s = (ms[j + 1].t_ns - ms[j].t_ns) * 1e-9
        F = np.array([[1.0, dt_s], [0.0, 1.0]])
        C = Ps[j] @ F.T @ np.linalg.inv(Pps[j + 1])  # smoother gain
        xs_s[j] = xs[j] + C @ (xs_s[j + 1] - xps[j + 1])
        Ps_s[j] = Ps[j] + C @ (Ps_s[j + 1] - Pps[j + 1]) @ C.T
    return xs_s, Ps_s


# --- (1) smoothed = RTS over frames 0..k, (2) online = KF ---------------------------------


@pytest.mark.parametrize("keypoints", [False, True])
def test_smoothed_estimate_equals_rts_over_the_readings_so_far(keypoints: bool) -> None:
    ms = stream(seed=3, n=110, keypoints=keypoints)
    smoother = make_smoother()
    results = [smoother.update(m) for m in ms]
    checked = 0
    for k in range(0, len(ms), 3):
        smoothed = results[k].smoothed
        if smoothed is None:
            continue
        # A fixed-lag smoother's value at k - L uses readings up to k: RTS over 0..k.
        xs_s, Ps_s = rts(ms[: k + 1])
        j = [m.t_ns for m in ms].index(smoothed.t_ns)
        assert smoothed.distance_m == pytest.approx(xs_s[j][0], abs=1e-6)
        assert smoothed.rate_mps == pytest.approx(xs_s[j][1], abs=1e-6)
        assert smoothed.variance_m2 == pytest.approx(Ps_s[j][0, 0], abs=1e-6)
        checked += 1
    assert checked >= 25
    assert smoother.stats.solver_recoveries == 0


@pytest.mark.parametrize(
    ("velocity_tau_s", "unseen_only"), [(0.0, False), (1.0, False), (1.0, True)]
)
def test_online_estimate_equals_a_kalman_filter(velocity_tau_s: float, unseen_only: bool) -> None:
    """Also with a reverting velocity (`smoother.velocity_tau_s`): the same Q, F with
    phi = exp(-dt / tau); with `velocity_tau_unseen_only` that F only into the stream's
    frames without readings (every 11th), constant velocity into the others."""
    ms = stream(seed=5, n=200, keypoints=True)
    smoother = make_smoother(velocity_tau_s=velocity_tau_s, velocity_tau_unseen_only=unseen_only)
    xs, Ps, _, _ = kalman(ms, velocity_tau_s=velocity_tau_s, tau_unseen_only=unseen_only)
    for m, x, P in zip(ms, xs, Ps, strict=True):
        est = smoother.update(m)
        assert est.distance_m == pytest.approx(x[0], abs=1e-6)
        assert est.rate_mps == pytest.approx(x[1], abs=1e-6)
        assert est.variance_m2 == pytest.approx(P[0, 0], abs=1e-6)
        assert est.depth_used == (m.depth_m is not None)
        assert est.keypoint_used == (m.keypoint_m is not None)
    state = smoother.state
    assert state is not None
    np.testing.assert_allclose(state[1], Ps[-1], atol=1e-9)  # the full 2x2 joint marginal
    assert smoother.stats.depth_used == sum(m.depth_m is not None for m in ms)


def test_model_matrices_match_the_written_out_model() -> None:
    smoother = make_smoother(accel_sigma_mps2=2.0)
    dt = 0.04
    np.testing.assert_allclose(smoother.process_noise(dt), reference_q(dt, q=4.0), rtol=1e-14)
    np.testing.assert_allclose(smoother.initial_covariance(0.1), np.diag([0.01, 1.0]))
    # The whitened motion rows: A1^T A1 = F^T Q^-1 F, A2^T A2 = Q^-1 (W^T W = Q^-1, W = L^-1).
    A1, A2 = whitened_motion(dt, 2.0)
    Qinv = np.linalg.inv(reference_q(dt, q=4.0))
    F = np.array([[1.0, dt], [0.0, 1.0]])
    np.testing.assert_allclose(A2.T @ A2, Qinv, rtol=1e-10)
    np.testing.assert_allclose(A1.T @ A1, F.T @ Qinv @ F, rtol=1e-10)
    with pytest.raises(ValueError, match=re.escape("depends on the first reading's sigma_m")):
        smoother.initial_covariance()


def test_motion_factor_is_linear_in_absolute_coordinates_wherever_linearised() -> None:
    # LinearContainerFactor relinearises by b' = b - A (c - x_lin); with x_lin = 0 the
    # factor must give the same error and the same whitened residual at any point c.
    from gtsam.symbol_shorthand import X

    dt = 1 / 30
    step = Step.of(*StateLayout().step_floats(dt, reference_q(dt)))
    factor = motion_factor(X(0), X(1), step, whitening(dt, 1.0, step.Q))
    rng = np.random.default_rng(0)
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Qinv = np.linalg.inv(reference_q(dt))
    for _ in range(5):
        x0, x1 = rng.normal(5.0, 1.0, 2), rng.normal(5.0, 1.0, 2)
        values = gtsam.Values()
        values.insert(X(0), x0)
        values.insert(X(1), x1)
        r = x1 - F @ x0
        assert factor.error(values) == pytest.approx(0.5 * r @ Qinv @ r, rel=1e-9)
        linear = factor.linearize(values)
        # At c the linear factor's error at delta = 0 is the same 0.5 r^T Q^-1 r.
        zero = gtsam.VectorValues()
        zero.insert(X(0), np.zeros(2))
        zero.insert(X(1), np.zeros(2))
        assert linear.error(zero) == pytest.approx(0.5 * r @ Qinv @ r, rel=1e-9)


# --- (3) Huber down-weights a spike -------------------------------------------------------


@pytest.mark.parametrize("robust", ["huber", "none"])
def test_huber_downweights_a_2m_spike_by_threshold_over_residual(robust: str) -> None:
    # 30 exact readings of a person standing at 5 m: every residual is 0, so the robust loss
    # is quadratic there and the state equals the KF's. Then one 2 m spike.
    threshold = 1.345
    smoother = make_smoother(robust=robust, robust_threshold=threshold)
    ms = [Measurement(t_ns=k * FRAME_NS, depth_m=5.0, depth_sigma_m=SIGMA_M) for k in range(30)]
    for m in ms:
        smoother.update(m)
    spike = Measurement(t_ns=30 * FRAME_NS, depth_m=7.0, depth_sigma_m=SIGMA_M)
    est = smoother.update(spike)

    _, _, xps, Pps = kalman([*ms, spike])
    x_pred, P_pred = xps[-1], Pps[-1]
    assert x_pred[0] == pytest.approx(5.0, abs=1e-12)
    R = SIGMA_M**2
    e = (7.0 - x_pred[0]) / SIGMA_M  # whitened residual at the prediction: 40 sigma
    # Huber: weight w = k / |e| for |e| > k, i.e. the reading counts with R / w.
    R_eff = R * abs(e) / threshold if robust == "huber" else R
    K = P_pred[0, 0] / (P_pred[0, 0] + R_eff)
    expected = x_pred[0] + K * (7.0 - x_pred[0])
    assert est.distance_m == pytest.approx(expected, abs=1e-9)
    assert est.variance_m2 == pytest.approx((1 - K) * P_pred[0, 0], abs=1e-9)
    if robust == "huber":
        # The spike moves the estimate by K * 2 m with K about 0.2 (R_eff ~ 30 R).
        assert 5.0 < est.distance_m < 5.0 + 0.5 * (7.0 - 5.0)


def test_robust_losses_pull_less_than_none() -> None:
    pulls = {}
    for robust in ("none", "huber", "cauchy", "tukey"):
        smoother = make_smoother(robust=robust)
        for k in range(30):
            smoother.update(Measurement(t_ns=k * FRAME_NS, depth_m=5.0, depth_sigma_m=SIGMA_M))
        pulls[robust] = (
            smoother.update(
                Measurement(t_ns=30 * FRAME_NS, depth_m=7.0, depth_sigma_m=SIGMA_M)
            ).distance_m
            - 5.0
        )
    assert pulls["none"] > pulls["huber"] > pulls["cauchy"] > 0.0
    # Tukey gives zero weight past its threshold (4.685 sigma): the spike is ignored.
    assert pulls["tukey"] == pytest.approx(0.0, abs=1e-9)


# --- (4) long gaps ------------------------------------------------------------------------


def gap_stream(gap_frames: int) -> list[Measurement]:
    """1 s of readings at 4 m, `gap_frames` frames without any reading, then 1 s at 4 m."""
    ms = []
    for k in range(30 + gap_frames + 30):
        reading = k < 30 or k >= 30 + gap_frames
        ms.append(
            Measurement(t_ns=k * FRAME_NS, depth_m=4.0, depth_sigma_m=SIGMA_M)
            if reading
            else Measurement(t_ns=k * FRAME_NS)
        )
    return ms


def test_five_second_gap_within_max_gap_keeps_the_window_and_matches_the_kf() -> None:
    # 150 frames with only motion factors: each new variable is determined by the previous
    # one through the full-rank Q, and variables without readings get marginalised.
    ms = gap_stream(150)
    smoother = make_smoother(max_gap_s=10.0)
    xs, Ps, _, _ = kalman(ms)
    variances = []
    for m, x, P in zip(ms, xs, Ps, strict=True):
        est = smoother.update(m)
        variances.append(est.variance_m2)
        assert est.distance_m == pytest.approx(x[0], abs=1e-6)
        assert est.variance_m2 == pytest.approx(P[0, 0], rel=1e-6)
    gap = variances[29:180]
    assert all(b > a for a, b in itertools.pairwise(gap))  # grew through the gap
    assert variances[179] > 1.0  # about q t^3 / 3 = 42 m^2 after 5 s
    assert variances[-1] < 0.01  # shrank once readings came back
    assert smoother.stats.solver_recoveries == 0
    assert smoother.track_restarts == 0


def test_gap_longer_than_max_gap_coasts_then_restarts_from_the_reading() -> None:
    ms = gap_stream(150)
    smoother = make_smoother(max_gap_s=2.0)
    xs, Ps, _, _ = kalman(ms)
    estimates = [smoother.update(m) for m in ms]
    variances = [e.variance_m2 for e in estimates]
    # Coasting is the closed-form prediction: identical to the KF through the whole gap.
    for k in range(30, 180):
        assert estimates[k].distance_m == pytest.approx(xs[k][0], abs=1e-6)
        assert variances[k] == pytest.approx(Ps[k][0, 0], rel=1e-6)
    assert all(b > a for a, b in itertools.pairwise(variances[29:180]))
    assert estimates[179].smoothed is None  # no window while the track is lost
    # Frame 180: the first reading 5 s after the last one starts a new window from it.
    restart = estimates[180]
    assert smoother.track_restarts == 1
    assert (restart.distance_m, restart.rate_mps) == pytest.approx((4.0, 0.0), abs=1e-9)
    assert restart.variance_m2 == pytest.approx(SIGMA_M**2, rel=1e-9)
    assert variances[-1] < SIGMA_M**2
    assert smoother.stats.solver_recoveries == 0


def test_stamp_gap_without_frames_longer_than_max_gap_restarts() -> None:
    smoother = make_smoother(max_gap_s=2.0)
    for k in range(10):
        smoother.update(Measurement(t_ns=k * FRAME_NS, depth_m=4.0, depth_sigma_m=SIGMA_M))
    est = smoother.update(Measurement(t_ns=9 * FRAME_NS + 3_000_000_000, depth_m=6.0))
    assert smoother.track_restarts == 1
    assert est.distance_m == pytest.approx(6.0, abs=1e-12)


def test_lag_shorter_than_a_frame_marginalises_every_previous_frame() -> None:
    # Every update marginalises the previous frame, including the first one, whose only
    # factors are a prior and a reading (a known GTSAM pitfall).
    ms = stream(seed=11, n=60)
    smoother = make_smoother(lag_s=0.01)
    xs, Ps, _, _ = kalman(ms)
    for m, x, P in zip(ms, xs, Ps, strict=True):
        est = smoother.update(m)
        assert est.distance_m == pytest.approx(x[0], abs=1e-6)
        assert est.variance_m2 == pytest.approx(P[0, 0], abs=1e-6)
        assert smoother.window_stamps_ns == [m.t_ns]
    assert smoother.stats.solver_recoveries == 0


# --- (5) solver failures ------------------------------------------------------------------


class BrokenMotion(FixedLagSmoother):
    """Leaves out the motion factor of one frame: X(k) then has a depth reading on p only,
    its rate is undetermined, and iSAM2 throws IndeterminantLinearSystemException."""

    def __init__(self, config: EstimatorConfig, break_at_ns: int, times: int) -> None:
        super().__init__(config)
        self.break_at_ns = break_at_ns
        self.times = times
        self.now_ns = -1

    def update(self, measurement: Measurement) -> Estimate:
        self.now_ns = measurement.t_ns
        return super().update(measurement)

    def _motion_factors(self, key_prev: int, key: int, dt_s: float, step: Step) -> list:  # type: ignore[type-arg]
        if self.now_ns == self.break_at_ns and self.times > 0:
            self.times -= 1
            return []
        return super()._motion_factors(key_prev, key, dt_s, step)


def broken(times: int) -> tuple[BrokenMotion, list[Measurement]]:
    ms = stream(seed=13, n=80)
    ms = [m for m in ms if m.depth_m is not None][:60]
    config = make_smoother(lag_s=0.3).config
    return BrokenMotion(config, break_at_ns=ms[40].t_ns, times=times), ms


def test_the_broken_graph_really_throws_in_gtsam() -> None:
    from gtsam.symbol_shorthand import X

    solver = gtsam.IncrementalFixedLagSmoother(1.0)
    graph = gtsam.NonlinearFactorGraph()
    graph.add(
        gtsam.PriorFactorVector(
            X(0), np.array([4.0, 0.0]), gtsam.noiseModel.Diagonal.Precisions(np.array([1.0, 0.0]))
        )
    )
    values = gtsam.Values()
    values.insert(X(0), np.array([4.0, 0.0]))
    # gtsam 4.3.0 spells it "Indeterminate", 4.3a1 "Indeterminant".
    with pytest.raises(RuntimeError, match=r"Indetermina(te|nt) linear system"):
        solver.update(graph, values, {X(0): 0.0})


def test_solver_failure_is_recovered_from_the_inflated_last_estimate() -> None:
    smoother, ms = broken(times=1)
    results = [smoother.update(m) for m in ms[:40]]
    state = smoother.state
    assert state is not None
    x39, P39 = state
    est = smoother.update(ms[40])
    assert smoother.stats.solver_recoveries == 1
    # The window restarted from N(x39, 2 P39) and the frame was retried: a KF step from there.
    dt_s = (ms[40].t_ns - ms[39].t_ns) * 1e-9
    F = np.array([[1.0, dt_s], [0.0, 1.0]])
    x = F @ x39
    P = F @ (2.0 * P39) @ F.T + reference_q(dt_s)
    assert ms[40].depth_m is not None and ms[40].depth_sigma_m is not None
    S = P[0, 0] + ms[40].depth_sigma_m ** 2
    expected = x[0] + P[0, 0] / S * (ms[40].depth_m - x[0])
    assert est.distance_m == pytest.approx(expected, abs=1e-9)
    assert est.variance_m2 == pytest.approx(P[0, 0] - P[0, 0] ** 2 / S, abs=1e-9)
    assert est.depth_used and est.smoothed is None  # the window is new
    results += [est] + [smoother.update(m) for m in ms[41:]]
    assert all(math.isfinite(r.distance_m) and r.variance_m2 > 0 for r in results)
    assert results[-1].smoothed is not None  # the window filled again
    assert smoother.stats.solver_recoveries == 1


def test_repeated_failure_keeps_the_prediction_and_goes_on() -> None:
    smoother, ms = broken(times=2)
    for m in ms[:40]:
        smoother.update(m)
    state = smoother.state
    assert state is not None
    x39, P39 = state
    est = smoother.update(ms[40])
    dt_s = (ms[40].t_ns - ms[39].t_ns) * 1e-9
    F = np.array([[1.0, dt_s], [0.0, 1.0]])
    assert est.distance_m == pytest.approx((F @ x39)[0], abs=1e-12)
    assert est.variance_m2 == pytest.approx((F @ P39 @ F.T + reference_q(dt_s))[0, 0], abs=1e-12)
    assert not est.depth_used
    assert smoother.stats.solver_recoveries == 1
    later = [smoother.update(m) for m in ms[41:]]
    assert all(e.depth_used and math.isfinite(e.distance_m) for e in later)
    assert smoother.stats.solver_recoveries == 1


# --- (6) batch backend --------------------------------------------------------------------


def test_batch_backend_agrees_with_incremental_on_a_linear_run() -> None:
    ms = stream(seed=17, n=50, keypoints=True)
    incremental = make_smoother(lag_s=0.5)
    batch = make_smoother(lag_s=0.5, backend="batch")
    smoothed_seen = 0
    for m in ms:
        a, b = incremental.update(m), batch.update(m)
        assert b.distance_m == pytest.approx(a.distance_m, abs=1e-6)
        assert b.rate_mps == pytest.approx(a.rate_mps, abs=1e-6)
        assert b.variance_m2 == pytest.approx(a.variance_m2, abs=1e-6)
        assert (a.smoothed is None) == (b.smoothed is None)
        if a.smoothed is not None and b.smoothed is not None:
            smoothed_seen += 1
            assert b.smoothed.t_ns == a.smoothed.t_ns
            assert b.smoothed.distance_m == pytest.approx(a.smoothed.distance_m, abs=1e-6)
            assert b.smoothed.variance_m2 == pytest.approx(a.smoothed.variance_m2, abs=1e-6)
    assert smoothed_seen > 20
    assert batch.stats.solver_recoveries == 0


# --- (7) the lag window -------------------------------------------------------------------


@pytest.mark.parametrize("lag_s", [0.5, 1.0])
def test_smoothed_stamp_is_the_oldest_in_the_window_about_t_minus_lag(lag_s: float) -> None:
    ms = stream(seed=19, n=90)
    smoother = make_smoother(lag_s=lag_s)
    t0 = ms[0].t_ns
    lag_ns = round(lag_s * 1e9)
    for m in ms:
        est = smoother.update(m)
        window = smoother.window_stamps_ns
        assert window[-1] == m.t_ns
        if m.t_ns - t0 < lag_ns:
            assert est.smoothed is None  # the window is not that long yet
            assert window[0] == t0
            continue
        assert est.smoothed is not None
        assert est.smoothed.t_ns == window[0]
        # The oldest kept frame is at t - lag or later, the one before it (dropped) earlier.
        assert m.t_ns - lag_ns - 1 <= est.smoothed.t_ns < m.t_ns - lag_ns + 37_000_000
        assert est.smoothed.variance_m2 < est.variance_m2  # more readings than online


def test_frames_marginalised_without_a_smoothed_report_are_counted_by_hand() -> None:
    # lag 0.25 s, frames at 0, 0.1, 0.2, 0.3, 0.5 s. At 0.3 s the cutoff 0.05 s drops frame 0,
    # never reported (the window never spanned the lag), and 0.1 s is reported; at 0.5 s the
    # cutoff 0.25 s drops 0.1 s (reported) and 0.2 s (never reported), and 0.3 s is reported.
    smoother = make_smoother(lag_s=0.25)
    reports = []
    for t_ms in (0, 100, 200, 300, 500):
        est = smoother.update(Measurement(t_ns=t_ms * 1_000_000, depth_m=4.0))
        reports.append(None if est.smoothed is None else est.smoothed.t_ns // 1_000_000)
    assert reports == [None, None, None, 100, 300]
    assert smoother.window_stamps_ns == [300_000_000, 500_000_000]
    assert smoother.stats.smoothed_skipped == 2


def accounted_skips(smoother: FixedLagSmoother, ms: list[Measurement]) -> tuple[int, int]:
    """Run `ms`; return (stats.smoothed_skipped, the frames that entered a window, minus the
    frames ever reported as smoothed, minus those still in the window unreported)."""
    reported: set[int] = set()
    entered: set[int] = set()
    for m in ms:
        est = smoother.update(m)
        if est.smoothed is not None:
            reported.add(est.smoothed.t_ns)
        if m.t_ns in smoother.window_stamps_ns:
            entered.add(m.t_ns)  # not while coasting without a window
    pending = set(smoother.window_stamps_ns) - reported
    return smoother.stats.smoothed_skipped, len(entered) - len(reported) - len(pending)


@pytest.mark.parametrize(("lag_s", "count"), [(0.5, 32), (1.0, 48)])
def test_30hz_integer_stamps_sometimes_cross_two_frames_and_are_counted(
    lag_s: float, count: int
) -> None:
    # t = round(k 1e9 / 30) ns: the cutoff t_k - lag lands 1 ns either side of a frame, so
    # now and then one update marginalises two frames and one is never reported.
    rng = np.random.default_rng(3)
    ms = [
        Measurement(t_ns=round(k * 1e9 / 30), depth_m=float(4.0 + rng.normal(0.0, 0.05)))
        for k in range(600)
    ]
    smoother = make_smoother(lag_s=lag_s)
    skipped, expected = accounted_skips(smoother, ms)
    assert skipped == expected
    # Some, not most: 32 of 600 frames at a 0.5 s lag, 48 at 1 s (deterministic stamps).
    assert skipped == count
    assert smoother.track_restarts == 0 and smoother.stats.solver_recoveries == 0


def test_a_window_dropped_after_a_long_gap_counts_its_unreported_frames() -> None:
    ms = gap_stream(150)  # 1 s of readings, 5 s without, 1 s of readings: FRAME_NS apart
    smoother = make_smoother(max_gap_s=2.0)
    skipped, expected = accounted_skips(smoother, ms)
    assert smoother.track_restarts == 1
    assert skipped == expected
    # Frame 0 leaves unreported at frame 31 (30 frames span 0.99999999 s, under the lag);
    # the window dropped when the gap passes 2 s (frame 90) holds 31 frames (1 s of them,
    # both ends kept), of which only the oldest has been reported: 1 + 30.
    assert skipped == 31
    without_gap = make_smoother(max_gap_s=10.0)
    assert accounted_skips(without_gap, ms)[0] == 1


# --- stamps, first frame, config ----------------------------------------------------------


def test_before_any_reading_the_estimate_is_uninitialised() -> None:
    smoother = make_smoother()
    est = smoother.update(Measurement(t_ns=5))
    assert not est.initialized and math.isnan(est.distance_m) and est.variance_m2 == math.inf
    first = smoother.update(Measurement(t_ns=10, keypoint_m=3.0))
    # Keypoint only: p0 from it with the keypoint sigma (0.2 m constant).
    assert (first.distance_m, first.variance_m2) == pytest.approx((3.0, 0.04), abs=1e-12)
    assert first.keypoint_used and not first.depth_used


def test_first_frame_prefers_depth_and_fuses_the_keypoint() -> None:
    smoother = make_smoother()
    est = smoother.update(Measurement(t_ns=0, depth_m=4.0, depth_sigma_m=0.1, keypoint_m=4.4))
    # Information form: (4/0.01 + 4.4/0.04) / (1/0.01 + 1/0.04) = 4.08, variance 0.008.
    assert est.distance_m == pytest.approx(4.08, abs=1e-12)
    assert est.variance_m2 == pytest.approx(0.008, abs=1e-12)
    assert est.depth_used and est.keypoint_used


def test_duplicate_and_backwards_stamps() -> None:
    smoother = make_smoother()
    smoother.update(Measurement(t_ns=100, depth_m=4.0))
    with pytest.raises(
        StampError,
        match=re.escape("duplicate stamp: 100 ns is not after the previous stamp 100 ns"),
    ):
        smoother.update(Measurement(t_ns=100, depth_m=4.0))
    with pytest.raises(
        StampError, match=re.escape("backwards stamp: 50 ns is not after the previous stamp 100 ns")
    ):
        smoother.update(Measurement(t_ns=50, depth_m=4.0))

    dropping = make_smoother(on_bad_stamp="drop")
    first = dropping.update(Measurement(t_ns=100, depth_m=4.0))
    est = dropping.update(Measurement(t_ns=90, depth_m=9.0))
    assert est.dropped and not est.depth_used and est.t_ns == 90
    assert (est.distance_m, est.variance_m2) == (first.distance_m, first.variance_m2)
    assert dropping.stats.dropped_stamps == 1 and dropping.stats.updates == 1


def test_chi2_gate_rejects_an_outlier_and_counts_it() -> None:
    smoother = make_smoother(gate="chi2")
    for k in range(30):
        smoother.update(Measurement(t_ns=k * FRAME_NS, depth_m=5.0, depth_sigma_m=SIGMA_M))
    est = smoother.update(Measurement(t_ns=30 * FRAME_NS, depth_m=7.0, depth_sigma_m=SIGMA_M))
    assert est.depth_gated and not est.depth_used
    assert smoother.stats.depth_gated == 1
    assert est.distance_m == pytest.approx(5.0, abs=1e-9)  # prediction only


def test_reset_forgets_the_state_and_keeps_the_counters() -> None:
    smoother = make_smoother()
    for k in range(5):
        smoother.update(Measurement(t_ns=k * FRAME_NS, depth_m=4.0))
    smoother.reset()
    assert smoother.state is None and smoother.window_stamps_ns == []
    assert not smoother.update(Measurement(t_ns=0)).initialized  # stamps forgotten too
    assert smoother.stats.updates == 6


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"backend": "gpu"}, "unknown smoother backend 'gpu'; known backends: incremental, batch"),
        (
            {"robust": "l1"},
            "unknown smoother robust loss 'l1'; known losses: huber, cauchy, tukey, none",
        ),
        ({"accel_sigma_mps2": 0.0}, "smoother.accel_sigma_mps2 must be a positive number, got 0.0"),
        ({"max_gap_s": math.nan}, "smoother.max_gap_s must be a positive number, got nan"),
    ],
)
def test_bad_config_is_rejected(options: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        make_smoother("none", "error", **options)


# --- property: any stream of plausible and implausible readings ---------------------------


@settings(max_examples=50, deadline=None)
@given(
    frames=st.lists(
        st.tuples(
            st.integers(1_000_000, 3_000_000_000),
            st.one_of(st.none(), st.floats(0.2, 50.0), st.just(math.nan)),
            st.one_of(st.none(), st.floats(0.2, 50.0)),
            st.sampled_from([None, 1, 2]),
        ),
        min_size=1,
        max_size=50,
    ),
    robust=st.sampled_from(["huber", "cauchy", "tukey", "none"]),
    gate=st.sampled_from(["paper", "chi2", "none"]),
    backend=st.sampled_from(["incremental", "batch"]),
    scale=st.booleans(),
)
# Found by a fresh draw: a depth 14 m off the prediction 1 ms later, within the teaching
# range, once taught the scale below 0 (TEACH_MAX_SIGMAS).
@example(
    frames=[
        (1_000_000, 1.0, None, None),
        (1_000_000, 15.0, 22.0, None),
        (1_000_000, 1.0, 22.0, None),
    ],
    robust="huber",
    gate="paper",
    backend="batch",
    scale=True,
)
def test_any_stream_gives_finite_estimates_without_recoveries(
    frames: list[tuple[int, float | None, float | None, int | None]],
    robust: str,
    gate: str,
    backend: str,
    scale: bool,
) -> None:
    config = make_smoother(gate=gate, robust=robust, backend=backend, lag_s=0.3).config
    # With `scale.enabled`: keys [p, v, s] and resets on the changing track ids.
    config = dataclasses.replace(config, scale=ScaleConfig(enabled=scale))
    smoother = FixedLagSmoother(config)
    t_ns = 0
    for interval_ns, depth_m, keypoint_m, track_id in frames:
        t_ns += interval_ns
        est = smoother.update(
            Measurement(t_ns=t_ns, depth_m=depth_m, keypoint_m=keypoint_m, track_id=track_id)
        )
        if est.initialized:
            assert math.isfinite(est.distance_m) and math.isfinite(est.rate_mps)
            assert 0.0 < est.variance_m2 < math.inf
            if est.smoothed is not None:
                assert math.isfinite(est.smoothed.distance_m) and est.smoothed.variance_m2 > 0
            if scale:
                value = smoother.scale_estimate
                assert value is not None
                assert value[0] > 0.0 and math.isfinite(value[0]) and 0.0 < value[1] < math.inf
    assert smoother.stats.solver_recoveries == 0


@pytest.mark.parametrize("robust", ["huber", "tukey"])
def test_smoothed_variance_recursion_equals_gtsams_marginals(robust: str) -> None:
    # The smoothed variance comes from a covariance recursion, not from marginalCovariance on
    # the oldest key (O(window)); with spikes, gaps and keypoints it must equal GTSAM's own.
    ms = stream(seed=23, n=120, keypoints=True)
    ms = [
        Measurement(t_ns=m.t_ns, depth_m=m.depth_m + 1.5, depth_sigma_m=m.depth_sigma_m)
        if m.depth_m is not None and k % 13 == 5
        else m
        for k, m in enumerate(ms)
    ]
    smoother = make_smoother(robust=robust, lag_s=0.6)
    checked = 0
    for m in ms:
        est = smoother.update(m)
        solver = smoother._solver
        assert isinstance(solver, gtsam.IncrementalFixedLagSmoother)
        from gtsam.symbol_shorthand import X

        assert est.variance_m2 == pytest.approx(
            solver.marginalCovariance(X(smoother._key))[0, 0], rel=1e-9
        )
        if est.smoothed is not None:
            oldest = smoother._window.oldest.key
            assert est.smoothed.variance_m2 == pytest.approx(
                solver.marginalCovariance(oldest)[0, 0], rel=1e-7
            )
            checked += 1
    assert checked > 80
