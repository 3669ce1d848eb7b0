"""The smoother's self-calibrating person scale (`scale.enabled`, docs/scale-and-ego.md):
keys [p, v, s], the scale's random walk as the motion factor's third row, the keypoint
h = p / s linearised once where the EKF linearises it, readings of p alone on non-teaching
frames, a cut between-link and a new prior on a change of target.

Unless a test says otherwise: no gate, no robust loss, depth sigma 0.05 m, keypoint sigma
0.2 m (constant), accel_sigma 1 m/s^2, lag 1 s.
"""

from __future__ import annotations

import dataclasses
import math

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X
from numpy.typing import NDArray

from estimators.config import (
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
from estimators.smoother import MIN_SCALE_RANDOM_WALK, FixedLagSmoother

Array = NDArray[np.float64]
MS = 1_000_000
DT_NS = 33 * MS
DEPTH_SIGMA_M = 0.05
KP_SIGMA_M = 0.2


def scaled_config(
    robust: str = "none", backend: str = "incremental", lag_s: float = 1.0, **scale: object
) -> EstimatorConfig:
    return EstimatorConfig(
        kind="smoother",
        gate=GateConfig(kind="none"),
        depth_noise=DepthNoiseConfig(kind="paper", paper_variance_m2=DEPTH_SIGMA_M**2),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=KP_SIGMA_M),
        smoother=SmootherConfig(robust=robust, backend=backend, lag_s=lag_s),  # type: ignore[arg-type]
        scale=ScaleConfig(enabled=True, **scale),  # type: ignore[arg-type]
    )


def walk_stream(
    seed: int, n: int, true_scale: float, far_m: float = 8.0, depth_every: int = 9
) -> list[Measurement]:
    """A walk from 2 m to `far_m` and back at 30 Hz with stamp jitter; depth N(0, 0.05^2),
    missing beyond 7 m and on every `depth_every`-th frame; keypoint = truth / s
    (1 + N(0, 0.02^2)), missing on every 13th frame."""
    rng = np.random.default_rng(seed)
    out = []
    t_ns = 0
    for k in range(n):
        truth = 2.0 + (far_m - 2.0) * 0.5 * (1.0 - math.cos(2 * math.pi * k / n))
        depth = float(truth + rng.normal(0, DEPTH_SIGMA_M))
        if k > 0 and (k % depth_every == depth_every - 1 or truth > 7.0):
            depth = None  # type: ignore[assignment]
        kp = None if k % 13 == 12 else float(truth / true_scale * (1 + rng.normal(0, 0.02)))
        out.append(Measurement(t_ns=t_ns, depth_m=depth, keypoint_m=kp))
        t_ns += int(rng.integers(30 * MS, 37 * MS))
    return out


# --- an independent filter with the smoother's model ---------------------------------------


def reference_filter(
    config: EstimatorConfig, stream: list[Measurement]
) -> list[tuple[Array, Array]]:
    """The smoother's online estimate written as a filter with 3x3 numpy matrices.

    F = [[1, dt, 0], [0, 1, 0], [0, 0, 1]]; Q = blockdiag(q [[dt^3/3, dt^2/2], [dt^2/2, dt]],
    sigma_rw^2 dt); x0 = [z0, 0, s0], P0 = diag(sigma_z0^2, sigma_rate^2, sigma_s^2).
    A frame whose depth is within `teach_max_depth_m` teaches: the depth with H = [1, 0, 0],
    then the keypoint h = p / s linearised after it, H = [1/s, 0, -p/s^2] (the textbook
    EKF), its variance times (1 + phi) / (1 - phi), phi = exp(-dt / tau), with tau =
    `teach_correlation_s` > 0 (1 on the first frame). Any other frame: each reading of p
    (the depth; the keypoint as s kp with variance (s sigma)^2 + (kp sigma_s)^2) with
    H = [1, 0, 0]: s moves only through its correlation with p. Joseph-form updates
    throughout.
    """
    sc = config.scale
    q = config.smoother.accel_sigma_mps2**2
    rw = max(sc.random_walk_sigma_per_sqrt_s, MIN_SCALE_RANDOM_WALK)
    R_d, R_k = DEPTH_SIGMA_M**2, KP_SIGMA_M**2

    def update(x: Array, P: Array, H: Array, y: float, R: float) -> tuple[Array, Array]:
        S = H @ P @ H + R
        K = P @ H / S
        A = np.eye(3) - np.outer(K, H)
        return x + K * y, A @ P @ A.T + R * np.outer(K, K)

    out = []
    x = np.zeros(3)
    P = np.zeros((3, 3))
    e0 = np.array([1.0, 0.0, 0.0])
    for k, m in enumerate(stream):
        teach = m.depth_m is not None and m.depth_m <= sc.teach_max_depth_m
        inflation = 1.0
        if k == 0:
            assert m.depth_m is not None
            x = np.array([m.depth_m, 0.0, sc.initial])
            P = np.diag([R_d, config.smoother.initial_rate_sigma_mps**2, sc.initial_sigma**2])
        else:
            dt = (m.t_ns - stream[k - 1].t_ns) * 1e-9
            if sc.teach_correlation_s > 0:
                phi = math.exp(-dt / sc.teach_correlation_s)
                inflation = (1 + phi) / (1 - phi)
            F = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            Q = np.zeros((3, 3))
            Q[:2, :2] = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
            Q[2, 2] = rw**2 * dt
            x, P = F @ x, F @ P @ F.T + Q
            if m.depth_m is not None:
                # A depth more than 3 innovation sigmas off teaches nothing (`teaches_scale`).
                y, S = m.depth_m - x[0], P[0, 0] + R_d
                teach = teach and y * y <= 9.0 * S
                x, P = update(x, P, e0, y, R_d)
        if m.keypoint_m is not None:
            p, s = x[0], x[2]
            if teach:
                H = np.array([1 / s, 0.0, -p / s**2])
                x, P = update(x, P, H, m.keypoint_m - p / s, R_k * inflation)
            else:
                R = (s * KP_SIGMA_M) ** 2 + m.keypoint_m**2 * P[2, 2]
                x, P = update(x, P, e0, s * m.keypoint_m - p, R)
        out.append((x.copy(), P.copy()))
    return out


def assert_matches(smoother: FixedLagSmoother, stream: list[Measurement]) -> None:
    for m, (x, P) in zip(stream, reference_filter(smoother.config, stream), strict=True):
        est = smoother.update(m)
        joint = smoother.joint_state
        assert joint is not None
        np.testing.assert_allclose(joint[0], x, rtol=0, atol=1e-6)
        np.testing.assert_allclose(joint[1], P, rtol=1e-6, atol=1e-9)
        assert est.distance_m == pytest.approx(x[0], abs=1e-6)
        assert est.variance_m2 == pytest.approx(P[0, 0], rel=1e-6)
        scale = smoother.scale_estimate
        assert scale is not None and scale[0] == pytest.approx(x[2], abs=1e-6)
    assert smoother.stats.solver_recoveries == 0


@pytest.mark.parametrize("teach_correlation_s", [0.0, 0.5])
def test_online_estimate_equals_an_ekf_with_the_same_q_when_every_frame_teaches(
    teach_correlation_s: float,
) -> None:
    # Depth on every frame within the teaching range: the reference is the textbook EKF on
    # [p, v, s] with the smoother's Q, and the keypoint linearised after the depth as the
    # EKF does. Relinearisation is off and the loss Gaussian, so the graph is this EKF.
    stream = walk_stream(seed=3, n=300, true_scale=1.12, far_m=6.0, depth_every=10**9)
    assert all(m.depth_m is not None for m in stream)
    config = scaled_config(
        random_walk_sigma_per_sqrt_s=0.01,
        teach_max_depth_m=100.0,
        teach_correlation_s=teach_correlation_s,
    )
    assert_matches(FixedLagSmoother(config), stream)


@pytest.mark.parametrize("teach_correlation_s", [0.0, 1.0])
def test_online_estimate_follows_the_consider_rule_on_frames_that_do_not_teach(
    teach_correlation_s: float,
) -> None:
    # Frames beyond 4 m, beyond 7 m (keypoint only) and every 9th (no depth) do not teach.
    stream = walk_stream(seed=4, n=400, true_scale=0.9)
    config = scaled_config(
        random_walk_sigma_per_sqrt_s=0.01,
        keypoint_relative=None,
        teach_correlation_s=teach_correlation_s,
    )
    assert_matches(FixedLagSmoother(config), stream)


def test_with_a_known_scale_it_is_the_fixed_scale_smoother() -> None:
    # A prior sigma of 1e-9 and no random walk (floored at 1e-6 / sqrt(s)) pin s = 1: the
    # three-component smoother must equal the two-component one (h = p), frame by frame.
    scaled = FixedLagSmoother(
        scaled_config(initial_sigma=1e-9, random_walk_sigma_per_sqrt_s=0.0, keypoint_relative=None)
    )
    fixed = FixedLagSmoother(dataclasses.replace(scaled.config, scale=ScaleConfig(enabled=False)))
    for m in walk_stream(seed=5, n=300, true_scale=1.0):
        a, b = scaled.update(m), fixed.update(m)
        assert a.distance_m == pytest.approx(b.distance_m, abs=1e-7)
        assert a.rate_mps == pytest.approx(b.rate_mps, abs=1e-6)
        assert a.variance_m2 == pytest.approx(b.variance_m2, rel=1e-6)
        assert (a.smoothed is None) == (b.smoothed is None)
        if a.smoothed is not None and b.smoothed is not None:
            assert a.smoothed.distance_m == pytest.approx(b.smoothed.distance_m, abs=1e-7)
            assert a.smoothed.variance_m2 == pytest.approx(b.smoothed.variance_m2, rel=1e-6)
    assert scaled.stats.solver_recoveries == 0


@pytest.mark.parametrize("robust", ["huber", "none"])
def test_covariance_recursion_equals_gtsams_marginals(robust: str) -> None:
    # The online and smoothed covariances of [p, v, s] come from the 3x3 recursion; with
    # teaching and non-teaching frames, depth spikes and a change of target (a cut
    # between-link) they must equal GTSAM's own marginals.
    stream = walk_stream(seed=6, n=200, true_scale=0.95, far_m=6.0)
    stream = [
        dataclasses.replace(
            m,
            depth_m=m.depth_m + 1.5 if m.depth_m is not None and k % 17 == 5 else m.depth_m,
            track_id=1 if k < 120 else 2,
        )
        for k, m in enumerate(stream)
    ]
    smoother = FixedLagSmoother(scaled_config(robust=robust, lag_s=0.6))
    checked = 0
    for m in stream:
        est = smoother.update(m)
        solver = smoother._solver
        assert isinstance(solver, gtsam.IncrementalFixedLagSmoother)
        joint = smoother.joint_state
        assert joint is not None
        np.testing.assert_allclose(
            joint[1], solver.marginalCovariance(X(smoother._key)), rtol=1e-7, atol=1e-12
        )
        if est.smoothed is not None:
            oldest = smoother._window.oldest.key
            np.testing.assert_allclose(
                smoother._covariances.smoothed[0], solver.marginalCovariance(oldest), rtol=1e-6, atol=1e-12
            )
            checked += 1
    assert checked > 150 and smoother.stats.scale_resets == 1
    assert smoother.stats.solver_recoveries == 0


def test_batch_backend_agrees_with_incremental_with_the_scale() -> None:
    stream = walk_stream(seed=7, n=90, true_scale=1.05, far_m=5.0)
    incremental = FixedLagSmoother(scaled_config(lag_s=0.5))
    batch = FixedLagSmoother(scaled_config(lag_s=0.5, backend="batch"))
    seen = 0
    for m in stream:
        a, b = incremental.update(m), batch.update(m)
        assert b.distance_m == pytest.approx(a.distance_m, abs=1e-6)
        assert b.variance_m2 == pytest.approx(a.variance_m2, rel=1e-6)
        sa, sb = incremental.scale_estimate, batch.scale_estimate
        assert sa is not None and sb is not None
        assert sb == pytest.approx(sa, abs=1e-6)
        if a.smoothed is not None and b.smoothed is not None:
            seen += 1
            assert b.smoothed.distance_m == pytest.approx(a.smoothed.distance_m, abs=1e-6)
            assert b.smoothed.variance_m2 == pytest.approx(a.smoothed.variance_m2, rel=1e-6)
    assert seen > 60 and batch.stats.solver_recoveries == 0


# --- the simulated person -------------------------------------------------------------------


def simulated_config(kind: str) -> EstimatorConfig:
    """D435i depth noise, chi2 gate, the default keypoint noise and scale; the EKF as
    `keypoint_measurement`."""
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="chi2"),
        depth_noise=DepthNoiseConfig(kind="d435i"),
        ekf=EkfConfig(variant="keypoint_measurement"),
        scale=ScaleConfig(enabled=True),
    )


def test_scale_converges_to_the_simulated_persons_scale_and_agrees_with_the_ekf() -> None:
    from cbgraph.frontend.monocular import PinholeModelConfig
    from cbgraph.sim import simulate
    from cbgraph.sim.config import BodySimConfig, KeypointSimConfig, SimConfig

    # The paper's discrete steps, first 20 s: 1 m, 2 m, 3 m with the D435i's good depth.
    # Seed 5 draws, from ANSUR II's people (both sexes, 6% spread), a woman with an S-H length of 0.414 m: scale 0.83 against the assumed
    # 0.50 m (17% off). Tolerance 2% of the true scale, as for the EKF (test_scale.py).
    # The keypoint noise is white here, as the estimators' model assumes: with the calibrated
    # placement error (3.5% of the S-H length, correlated over 0.5 s) the scale lands 2.1%
    # off at 7 of its own sigmas (issue 14, part 2: the scale's variance under correlated
    # keypoint error).
    ansur = BodySimConfig(male_fraction=0.5, male_sh_m=0.50, relative_spread=0.06)
    white = KeypointSimConfig(placement_sigma=0.0)
    run = simulate(
        "discrete", seed=5, config=SimConfig(body=ansur, keypoints=white), max_duration_s=20.0
    )
    true_scale = run.person.sh_length_m / PinholeModelConfig().sh_length_m
    assert true_scale == pytest.approx(0.8285, abs=1e-3)
    smoother = FixedLagSmoother(simulated_config("smoother"))
    ekf = PaperEkf(simulated_config("ekf"))
    for k, m in enumerate(run.measurements()):
        smoother.update(m)
        ekf.update(m)
        s, e = smoother.scale_estimate, ekf.scale_estimate
        assert s is not None and e is not None
        if k >= 60:
            # Same readings, same linearisation rule; the motion models differ (white
            # acceleration vs the paper's per-step Q) and so do P0: after 2 s the two
            # scales agree to 1.5% (the calibrated depth's 1.2 reflection spikes a second
            # meet the two gates on different frames), and to 0.5% at the end.
            assert s[0] == pytest.approx(e[0], rel=0.015)
    assert s is not None and e is not None
    assert s[0] == pytest.approx(e[0], rel=0.005)
    scale = smoother.scale_estimate
    assert scale is not None
    assert scale[0] == pytest.approx(true_scale, rel=0.02)
    assert scale[1] < 0.02 * true_scale  # and it knows it
    assert smoother.stats.solver_recoveries == 0


# --- teaching range, reset on a new target ----------------------------------------------------


def test_far_frames_use_the_scale_and_move_it_only_through_its_correlation() -> None:
    smoother = FixedLagSmoother(
        scaled_config(teach_max_depth_m=4.0, random_walk_sigma_per_sqrt_s=0.0)
    )
    t = 0
    for _ in range(60):  # 2 s at 3 m: depth teaches s = 3 / 2.5 = 1.2
        smoother.update(Measurement(t_ns=t, depth_m=3.0, keypoint_m=2.5))
        t += DT_NS
    taught = smoother.scale_estimate
    assert taught is not None and taught[0] == pytest.approx(1.2, rel=0.01)
    sigmas = []
    for _ in range(60):  # beyond 4 m: depth and keypoint disagree (s = 1.3)
        est = smoother.update(Measurement(t_ns=t, depth_m=6.5, keypoint_m=5.0))
        t += DT_NS
        assert est.keypoint_used and est.depth_used
        sigmas.append(math.sqrt(est.variance_m2))
    scale = smoother.scale_estimate
    assert scale is not None
    # Only through Cov(p, s) left by the teaching frames: 1.9% in 2 s (0 in the EKF), its
    # variance unchanged. p's sigma stays that of two readings of p (the orthogonal rows
    # it replaced let it grow without bound once the person moved).
    assert 0.0 < scale[0] / taught[0] - 1.0 < 0.025
    assert scale[1] == pytest.approx(taught[1], rel=1e-3)
    assert max(sigmas) < 0.035 and sigmas[-1] == pytest.approx(sigmas[-2], rel=1e-6)
    # Keypoint alone at range: the distance follows s * kp.
    for _ in range(90):
        est = smoother.update(Measurement(t_ns=t, keypoint_m=7.0))
        t += DT_NS
    assert est.distance_m == pytest.approx(scale[0] * 7.0, rel=0.01)


def test_scale_resets_on_a_new_track_and_says_so() -> None:
    smoother = FixedLagSmoother(scaled_config(initial=1.0, initial_sigma=0.1))
    t = 0
    for _ in range(60):
        smoother.update(Measurement(t_ns=t, depth_m=3.0, keypoint_m=2.5, track_id=4))
        t += DT_NS
    scale = smoother.scale_estimate
    assert scale is not None and scale[0] == pytest.approx(1.2, rel=0.01)
    # No person (track id None) and the same id again: no reset.
    smoother.update(Measurement(t_ns=t, track_id=None))
    t += DT_NS
    smoother.update(Measurement(t_ns=t, track_id=4))
    t += DT_NS
    assert smoother.stats.scale_resets == 0
    # A different id: s back to its prior at this frame (the between-link is cut).
    est = smoother.update(Measurement(t_ns=t, track_id=9))
    t += DT_NS
    assert smoother.stats.scale_resets == 1
    scale = smoother.scale_estimate
    assert scale is not None
    assert scale[0] == pytest.approx(1.0, abs=1e-12)
    # The prior's variance plus the random walk over one frame (the EKF's reset-then-predict).
    assert scale[1] ** 2 == pytest.approx(0.1**2 + 0.0005**2 * 0.033, rel=1e-9)
    joint = smoother.joint_state
    assert joint is not None
    np.testing.assert_allclose(joint[1][2, :2], 0.0, atol=1e-15)  # uncorrelated with [p, v]
    assert est.distance_m == pytest.approx(3.0, abs=0.01)  # p and v are kept
    assert est.smoothed is not None  # the window too
    # The new person (s = 0.9) is learned from the readings after the reset.
    for _ in range(60):
        smoother.update(Measurement(t_ns=t, depth_m=3.0, keypoint_m=3.0 / 0.9, track_id=9))
        t += DT_NS
    scale = smoother.scale_estimate
    assert scale is not None and scale[0] == pytest.approx(0.9, rel=0.01)
    assert smoother.stats.scale_resets == 1


def test_reset_policy_never_keeps_the_scale() -> None:
    smoother = FixedLagSmoother(scaled_config(reset="never"))
    smoother.update(Measurement(t_ns=0, depth_m=3.0, keypoint_m=2.5, track_id=1))
    before = smoother.scale_estimate
    smoother.update(Measurement(t_ns=DT_NS, track_id=2))
    assert smoother.stats.scale_resets == 0
    after = smoother.scale_estimate
    assert before is not None and after is not None
    assert after[0] == pytest.approx(before[0], abs=1e-12)


def test_a_lost_track_keeps_the_scale_and_a_new_target_resets_it() -> None:
    # More than max_gap_s (2 s) without readings: the window restarts from the next reading
    # but the scale (the same person) is carried over with the walk's variance added.
    smoother = FixedLagSmoother(scaled_config())
    t = 0
    for _ in range(60):
        smoother.update(Measurement(t_ns=t, depth_m=3.0, keypoint_m=2.5, track_id=1))
        t += DT_NS
    taught = smoother.scale_estimate
    assert taught is not None
    t += 3_000_000_000
    smoother.update(Measurement(t_ns=t, depth_m=3.0, track_id=1))
    assert smoother.track_restarts == 1
    kept = smoother.scale_estimate
    assert kept is not None and kept[0] == pytest.approx(taught[0], abs=1e-12)
    assert kept[1] ** 2 == pytest.approx(taught[1] ** 2 + 0.0005**2 * 3.033, rel=1e-9)
    t += 3_000_000_000
    smoother.update(Measurement(t_ns=t, depth_m=3.0, track_id=2))
    reset = smoother.scale_estimate
    assert reset is not None and reset[0] == 1.0 and smoother.stats.scale_resets == 1


def test_scale_estimate_is_none_without_the_switch() -> None:
    smoother = FixedLagSmoother(dataclasses.replace(scaled_config(), scale=ScaleConfig()))
    smoother.update(Measurement(t_ns=0, depth_m=3.0, keypoint_m=2.5))
    assert smoother.scale_estimate is None
    joint = smoother.joint_state
    assert joint is not None and joint[0].shape == (2,)


def test_first_frame_keypoint_only_starts_at_the_scaled_keypoint() -> None:
    smoother = FixedLagSmoother(scaled_config(initial=1.1, initial_sigma=0.1))
    est = smoother.update(Measurement(t_ns=0, keypoint_m=5.0))
    # p0 = s0 kp = 5.5; variance (s0 sigma)^2 + (kp sigma_s)^2 = 0.0484 + 0.25.
    assert est.distance_m == pytest.approx(5.5, abs=1e-9)
    assert est.variance_m2 == pytest.approx(1.1**2 * 0.04 + 25 * 0.01, rel=1e-9)
    assert est.keypoint_used and not est.depth_used
    assert smoother.scale_estimate == pytest.approx((1.1, 0.1), abs=1e-12)


def test_long_run_keeps_the_recursion_exact_without_recoveries() -> None:
    # 6,000 frames (200 s) of a walk at 3-7 m with D435i-like depth, 6% keypoints, 2% depth
    # outliers and 5% empty frames, Huber loss: the covariance recursion must not drift
    # (carried frame to frame, its rounding once grew to 1e34 after ~4,600 frames).
    rng = np.random.default_rng(8)
    n = 6000
    t_s = np.arange(n) / 30.0
    truth = 5.0 + 1.5 * np.sin(2 * np.pi * t_s / 20.0) + 0.5 * np.sin(2 * np.pi * t_s / 7.0)
    sigma = 0.01 + 0.0025 * truth**2
    depth = truth + rng.normal(0.0, 1.0, n) * sigma
    outlier = rng.random(n) < 0.02
    depth[outlier] += rng.uniform(-2.0, 2.0, outlier.sum())
    keypoint = truth * (1.0 + rng.normal(0.0, 0.06, n))
    empty = rng.random(n) < 0.05
    smoother = FixedLagSmoother(
        dataclasses.replace(
            scaled_config(robust="huber", lag_s=0.5),
            keypoint_noise=KeypointNoiseConfig(),
        )
    )
    worst = 0.0
    for k in range(n):
        m = (
            Measurement(t_ns=k * 33_333_333)
            if empty[k]
            else Measurement(
                t_ns=k * 33_333_333,
                depth_m=float(depth[k]),
                depth_sigma_m=float(sigma[k]),
                keypoint_m=float(keypoint[k]),
            )
        )
        est = smoother.update(m)
        if k % 250 == 249:
            assert est.smoothed is not None
            solver = smoother._solver
            assert isinstance(solver, gtsam.IncrementalFixedLagSmoother)
            marginal = solver.marginalCovariance(smoother._window.oldest.key)
            worst = max(worst, float(np.max(np.abs(smoother._covariances.smoothed[0] - marginal))))
    assert worst < 1e-10
    assert smoother.stats.solver_recoveries == 0
    scale = smoother.scale_estimate
    assert scale is not None and scale[0] == pytest.approx(1.0, abs=0.02)  # the truth: s = 1
