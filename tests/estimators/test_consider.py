"""The reported variance with the errors every frame shares (`consider.enabled`,
estimators/consider.py): the keypoint's scale and the depth's overshoot as consider
parameters of the estimator's own gains.

Checked three ways: against the augmented-state algebra written out independently with
numpy ([e; c] propagated as one linear system), against a Monte Carlo of the estimators
themselves (the reported variance is the error's), and as a pure reporting change (the
estimate is the same with and without it).
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from numpy.typing import NDArray

from estimators.config import (
    ConsiderConfig,
    DepthBiasConfig,
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    KeypointCheckConfig,
    ScaleConfig,
    SmootherConfig,
)
from estimators.consider import ConsiderCovariance, ConsiderRow, considered_sigmas
from estimators.ekf import PaperEkf
from estimators.noise import wavy_sigma_m
from estimators.records import Estimate, Measurement
from estimators.registry import create
from estimators.smoother import FixedLagSmoother
from estimators.state import Step

Array = NDArray[np.float64]
SIGMAS = (0.1, 0.1, 0.0)  # delta, b, u (the depth's wavy error: off)
WAVY_SIGMAS = (0.1, 0.1, 1.0)


def augmented_predict(P_aug: Array, F: Array, Q: Array, phi: float = 1.0) -> Array:
    """[e; c] over one motion step: e <- F e - w, c <- Phi c + n with Phi = diag(1, 1, phi)
    and Var n = diag(0, 0, 1 - phi^2) (u stationary with unit variance; its entry is 0 when u
    is not considered)."""
    d = F.shape[0]
    M = np.eye(d + 3)
    M[:d, :d] = F
    M[-1, -1] = phi
    out = M @ P_aug @ M.T
    out[:d, :d] += Q
    if P_aug[-1, -1] > 0:
        out[-1, -1] += 1.0 - phi * phi
    return out


def augmented_correct(P_aug: Array, K: Array, h: Array, m: Array, R_white: float) -> Array:
    """[e; c] over one reading z = h^T x + m^T c + v with the gain K: e <- (I - K h^T) e +
    K m^T c + K v."""
    d = K.shape[0]
    M = np.eye(d + 3)
    M[:d, :d] -= np.outer(K, h)
    M[:d, d:] = np.outer(K, m)
    out = M @ P_aug @ M.T
    out[:d, :d] += R_white * np.outer(K, K)
    return out


@pytest.mark.parametrize("wavy", [False, True])
@pytest.mark.parametrize("dim", [2, 3, 4])
def test_the_recursion_is_the_augmented_linear_system(dim: int, wavy: bool) -> None:
    """Random steps and readings (rows of p alone and general rows, a frozen component):
    P_ee and P_ec equal the joint covariance of [e; c] propagated as one linear system, and
    the returned covariance is the estimator's own (Joseph form with its gain). With the
    wavy error u (a Gauss-Markov process, correlation time 0.5 s, steps of 0.1 s: phi =
    e^-0.2) c is no longer constant."""
    rng = np.random.default_rng(dim)
    sigmas = WAVY_SIGMAS if wavy else SIGMAS
    consider = ConsiderCovariance(dim, sigmas, 0.5 if wavy else 0.0)
    dt_s = 0.1
    phi = math.exp(-dt_s / 0.5) if wavy else 1.0
    assert consider.persistence(dt_s) == pytest.approx(phi, rel=1e-15)
    A0 = rng.normal(size=(dim, dim))
    P0 = A0 @ A0.T + np.eye(dim)
    m0 = rng.normal(size=3)
    consider.start(P0, m0)
    P_aug = np.zeros((dim + 3, dim + 3))
    P_aug[:dim, :dim] = P0
    P_aug[dim:, dim:] = np.diag(np.square(sigmas))
    # Started at a reading of sensitivity m0: e_p = m0^T c + (white, in P0).
    e_p = np.zeros(dim)
    e_p[0] = 1.0
    M = np.eye(dim + 3)
    M[:dim, dim:] = np.outer(e_p, m0)
    P_aug = M @ P_aug @ M.T
    P_filter = P0.copy()
    for _ in range(12):
        F = np.eye(dim) + 0.1 * rng.normal(size=(dim, dim))
        B = rng.normal(size=(dim, dim))
        Q = 0.01 * (B @ B.T)
        consider.predict(F, Q, dt_s)
        P_aug = augmented_predict(P_aug, F, Q, phi)
        P_filter = F @ P_filter @ F.T + Q
        for kind in ("p", "general", "error row"):
            general = kind == "general"
            h = rng.normal(size=dim) if general else e_p
            # A reading of p whose true error also has -kp on the last component (the
            # smoother's keypoint that does not teach the scale, `ConsiderRow.h_error`).
            h_error = None
            if kind == "error row":
                h_error = e_p.copy()
                h_error[-1] -= 6.0
            m = rng.normal(size=3)
            R_filter, R_white = 0.2, 0.1
            frozen = dim - 1 if general and dim > 2 else None
            K = P_filter @ h / (h @ P_filter @ h + R_filter)
            if frozen is not None:
                K[frozen] = 0.0
            after = np.array(consider.correct(P_filter, h, R_filter, R_white, m, frozen, h_error))
            P_aug = augmented_correct(P_aug, K, h if h_error is None else h_error, m, R_white)
            A = np.eye(dim) - np.outer(K, h)
            P_filter = A @ P_filter @ A.T + R_filter * np.outer(K, K)
            np.testing.assert_allclose(after, P_filter, rtol=1e-10, atol=1e-12)
            P_ee, P_ec = consider.covariance
            np.testing.assert_allclose(P_ee, P_aug[:dim, :dim], rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(P_ec, P_aug[:dim, dim:], rtol=1e-9, atol=1e-12)
    assert consider.variance_m2 == pytest.approx(P_aug[0, 0], rel=1e-9)
    # The shared errors' part of the distance's variance: Cov(e_p, c) P_cc^-1 Cov(c, e_p).
    used = [dim + c for c in range(3) if sigmas[c] > 0]
    cross = P_aug[0, used]
    shared = float(cross @ np.linalg.inv(P_aug[np.ix_(used, used)]) @ cross)
    assert consider.shared_m2 == pytest.approx(shared, rel=1e-9)
    assert 0.0 < consider.shared_m2 < consider.variance_m2


def _config(
    kind: str,
    *,
    enabled: bool,
    scale: bool = False,
    wavy_s: float = 0.0,
    untaught: float = 0.0,
) -> EstimatorConfig:
    """No gate, no keypoint check, no robust loss: the estimators are the linear filters
    the analysis assumes; the overshoot's prior 0.1 per metre past 4 m; `wavy_s`: the
    correlation time of the depth's wavy error (0: white), on the D435i's stereo RMS error;
    `untaught`: `overshoot_untaught_sigma_per_m`."""
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="none"),
        depth_noise=DepthNoiseConfig(
            kind="d435i" if wavy_s > 0 else "paper",
            overshoot_start_m=4.0,
            overshoot_sigma_per_m=0.1,
            correlation_s=wavy_s,
            overshoot_untaught_sigma_per_m=untaught,
        ),
        keypoint_check=KeypointCheckConfig(enabled=False),
        consider=ConsiderConfig(enabled=enabled),
        ekf=EkfConfig(variant="keypoint_measurement"),
        smoother=SmootherConfig(robust="none"),
        scale=ScaleConfig(enabled=scale),
    )


def _truth_m(t_s: float) -> float:
    return 6.0 + 0.5 * math.sin(t_s)


def _run(
    kind: str, enabled: bool, trials: int, frames: int
) -> tuple[Array, Array, Array, Array, Array]:
    """(final errors, final reported variances, the same of the last smoothed estimate,
    every frame's distance) over `trials` seeded streams: a person about 6 m away (past the
    overshoot's start), each stream drawing its own delta and b from the priors the
    analysis assumes, then white noise on every frame."""
    rng = np.random.default_rng(20261218)
    errors, variances, smoothed_errors, smoothed_variances = [], [], [], []
    distances: list[float] = []
    for _ in range(trials):
        estimator = create(_config(kind, enabled=enabled))
        b, delta = rng.normal(0.0, SIGMAS[1]), rng.normal(0.0, SIGMAS[0])
        for k in range(frames):
            t = k / 30.0
            p = _truth_m(t)
            depth_sigma, kp_sigma = 0.05 + 0.01 * p, 0.05 + 0.06 * p
            estimate = estimator.update(
                Measurement(
                    t_ns=round(t * 1e9),
                    depth_m=p + b * (p - 4.0) + rng.normal(0.0, depth_sigma),
                    depth_sigma_m=depth_sigma,
                    keypoint_m=p * (1.0 - delta) + rng.normal(0.0, kp_sigma),
                    keypoint_sigma_m=kp_sigma,
                )
            )
            distances.append(estimate.distance_m)
        errors.append(estimate.distance_m - p)
        variances.append(estimate.variance_m2)
        smoothed = estimate.smoothed
        if smoothed is not None:
            smoothed_errors.append(smoothed.distance_m - _truth_m(smoothed.t_ns * 1e-9))
            smoothed_variances.append(smoothed.variance_m2)
    return (
        np.array(errors),
        np.array(variances),
        np.array(smoothed_errors),
        np.array(smoothed_variances),
        np.array(distances),
    )


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_the_reported_variance_is_the_errors_where_the_filters_is_not(kind: str) -> None:
    """Monte Carlo (300 seeded streams of 2 s at 6 m): without the analysis the errors
    every frame shares average away in the filter's P and NEES is 2 (EKF) to 5 (smoother;
    18 for its smoothed estimate); with it NEES is 1 within the draw's spread (the EKF's a
    little under: its Q exceeds the stream's smooth motion). The estimates are the same."""
    off = _run(kind, False, 300, 60)
    errors_off, variances_off, smoothed_off, smoothed_var_off, every_off = off
    errors_on, variances_on, smoothed_on, smoothed_var_on, every_on = _run(kind, True, 300, 60)
    np.testing.assert_array_equal(every_on, every_off)  # every frame's distance
    np.testing.assert_array_equal(errors_on, errors_off)
    np.testing.assert_array_equal(smoothed_on, smoothed_off)
    if kind == "smoother":
        # The smoothed estimate 1 s back: its white part scaled as the filter's, plus the
        # shared errors' part of that frame's online variance (it does not average away).
        assert smoothed_on.size == 300
        assert float(np.mean(smoothed_off**2 / smoothed_var_off)) > 5.0  # 17.8
        assert 0.75 <= float(np.mean(smoothed_on**2 / smoothed_var_on)) <= 1.25  # 0.96
    nees_off = float(np.mean(errors_off**2 / variances_off))
    nees_on = float(np.mean(errors_on**2 / variances_on))
    assert nees_off > 1.8
    assert 0.75 <= nees_on <= 1.25
    inside = float(np.mean(np.abs(errors_on) <= 2.0 * np.sqrt(variances_on)))
    assert 0.92 <= inside <= 0.99


def _run_wavy(kind: str, wavy_s: float, trials: int, frames: int) -> tuple[Array, Array, Array]:
    """(final errors, final reported variances, every frame's distance) over `trials`
    seeded streams of a person about 2.5 m away (within the overshoot's start), the depth's
    error the D435i's stereo RMS error times a unit Gauss-Markov process of correlation time
    0.5 s (the model the analysis assumes with `wavy_s` 0.5) plus 1 cm of white noise; the
    keypoint's scale drawn from its prior, then white noise on every frame."""
    rng = np.random.default_rng(20261220)
    noise = DepthNoiseConfig(kind="d435i")
    dt_s, tau_s = 1.0 / 30.0, 0.5
    phi = math.exp(-dt_s / tau_s)
    errors, variances, distances = [], [], []
    for _ in range(trials):
        estimator = create(_config(kind, enabled=True, wavy_s=wavy_s))
        delta, u = rng.normal(0.0, SIGMAS[0]), rng.normal()
        for k in range(frames):
            t = k * dt_s
            p = 2.5 + 0.3 * math.sin(t)
            if k:
                u = phi * u + math.sqrt(1.0 - phi * phi) * rng.normal()
            sensor = wavy_sigma_m(noise, p)
            kp_sigma = 0.05 + 0.06 * p
            estimate = estimator.update(
                Measurement(
                    t_ns=round(t * 1e9),
                    depth_m=p + sensor * u + rng.normal(0.0, 0.01),
                    depth_sigma_m=math.hypot(sensor, 0.01),
                    keypoint_m=p * (1.0 - delta) + rng.normal(0.0, kp_sigma),
                    keypoint_sigma_m=kp_sigma,
                )
            )
            distances.append(estimate.distance_m)
        errors.append(estimate.distance_m - p)
        variances.append(estimate.variance_m2)
    return np.array(errors), np.array(variances), np.array(distances)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_the_depths_wavy_error_is_carried_where_a_white_model_averages_it_away(kind: str) -> None:
    """Monte Carlo (200 seeded streams of 2 s at 2.5 m, the depth's stereo error lasting
    0.5 s): taken as white (`correlation_s` 0) the smoother, whose motion model lets it
    average about a second of frames, averages it away (NEES 1.72, 90% within 2 sigma); the
    EKF, whose Q forgets within a few frames, is near 1 either way (1.04). Considered with
    its correlation time NEES is 1 within the draw's spread in both (0.94 and 1.01). The
    estimates are the same."""
    errors_white, variances_white, every_white = _run_wavy(kind, 0.0, 200, 60)
    errors_wavy, variances_wavy, every_wavy = _run_wavy(kind, 0.5, 200, 60)
    np.testing.assert_array_equal(every_wavy, every_white)
    np.testing.assert_array_equal(errors_wavy, errors_white)
    nees_white = float(np.mean(errors_white**2 / variances_white))
    nees_wavy = float(np.mean(errors_wavy**2 / variances_wavy))
    if kind == "smoother":
        assert nees_white > 1.5, nees_white
    assert 0.75 <= nees_wavy <= 1.25, nees_wavy


def test_a_wavy_error_needs_a_correlation_time() -> None:
    with pytest.raises(
        ValueError, match=re.escape("depth_noise.correlation_s must be a number >= 0, got -1.0")
    ):
        DepthNoiseConfig(correlation_s=-1.0)
    with pytest.raises(
        ValueError, match=re.escape("a considered wavy error needs correlation_s > 0, got 0.0")
    ):
        ConsiderCovariance(2, WAVY_SIGMAS, 0.0)


def test_active_follows_the_considered_sigmas() -> None:
    # Nothing considered: the reported variance is the filter's. The overshoot's sigma
    # learnt down to 0 leaves nothing considered either; assigning sigmas anew turns the
    # analysis back on.
    assert not ConsiderCovariance(2, (0.0, 0.0, 0.0)).active
    analysis = ConsiderCovariance(2, (0.0, 0.1, 0.0))
    assert analysis.active
    analysis.set_overshoot_sigma(0.0)
    assert analysis.sigmas == (0.0, 0.0, 0.0)
    assert not analysis.active
    analysis.sigmas = (0.1, 0.0, 0.0)
    assert analysis.active


def test_within_the_start_and_with_the_scale_estimated_nothing_is_considered() -> None:
    """A person at 2 m (the depth's overshoot starts at 4 m) with the scale estimated: both
    considered errors are 0 or in the state, so the reported variance is the filter's (to
    1e-6: the smoother's first frame stands for "no prior on p" with a 1e6 m^2 one)."""
    assert considered_sigmas(_config("ekf", enabled=False)) == (0.0, 0.0, 0.0)
    assert considered_sigmas(_config("ekf", enabled=True)) == SIGMAS
    assert considered_sigmas(_config("ekf", enabled=True, scale=True)) == (0.0, 0.1, 0.0)
    wavy = _config("ekf", enabled=True, wavy_s=0.5)
    assert considered_sigmas(wavy) == WAVY_SIGMAS
    for kind in ("ekf", "smoother"):
        on = create(_config(kind, enabled=True, scale=True))
        off = create(_config(kind, enabled=False, scale=True))
        for k in range(30):
            # A new track id at frame 15: the scale starts afresh from its prior, in the
            # filter and in the analysis alike.
            track = 1 if k < 15 else 2
            m = Measurement(t_ns=k * 33_333_333, depth_m=2.0, keypoint_m=2.05, track_id=track)
            a, b = on.update(m), off.update(m)
            assert a.distance_m == b.distance_m
            assert a.variance_m2 == pytest.approx(b.variance_m2, rel=1e-6), (kind, k)


def test_the_paper_variants_refuse_the_analysis() -> None:
    config = EstimatorConfig(
        kind="ekf",
        consider=ConsiderConfig(enabled=True),
        ekf=EkfConfig(variant="constant_velocity"),
    )
    with pytest.raises(
        ValueError,
        match=re.escape(
            "consider.enabled needs ekf.variant keypoint_measurement (the analysis follows "
            "a filter whose readings are corrections), got 'constant_velocity'"
        ),
    ):
        PaperEkf(config)


def _far(k: int, t_ns: int | None = None) -> Measurement:
    """A person at 6 m (past the overshoot's start), both readings."""
    return Measurement(
        t_ns=k * 33_333_333 if t_ns is None else t_ns,
        depth_m=6.0 + 0.01 * math.sin(k),
        keypoint_m=6.1,
    )


def _smoothed_variances(estimator: object, ms: list[Measurement]) -> dict[int, float]:
    out = {}
    for m in ms:
        e = estimator.update(m)  # type: ignore[attr-defined]
        if e.smoothed is not None:
            out[e.smoothed.t_ns] = e.smoothed.variance_m2
    return out


def test_a_frame_smoothed_as_it_enters_the_window_carries_the_shared_part() -> None:
    """Frames 1.5 s apart (more than the 1 s lag, less than the 2 s gap): each new frame is
    the oldest of its window at once and reported smoothed in the same update. Its
    smoothed variance carries the shared errors as the online one does."""
    stamps = [k * 33_333_333 for k in range(60)]
    stamps += [stamps[-1] + k * 1_500_000_000 for k in range(1, 4)]
    ms = [_far(k, t) for k, t in enumerate(stamps)]
    on = _smoothed_variances(create(_config("smoother", enabled=True)), ms)
    off = _smoothed_variances(create(_config("smoother", enabled=False)), ms)
    assert on.keys() == off.keys()
    for t in stamps[60:]:
        # 0.068 against 0.042 m^2 after the first gap (the frame untagged: equal).
        assert on[t] > 1.3 * off[t], (t, on[t], off[t])


def _failing(enabled: bool, break_at_ns: int, times: int) -> FixedLagSmoother:
    """A smoother that leaves out the motion factor of the frame at `break_at_ns`, `times`
    times (iSAM2 then throws): it retries from a reseeded window, or skips the readings."""

    class Broken(FixedLagSmoother):
        left = times
        now_ns = -1

        def update(self, measurement: Measurement) -> Estimate:
            self.now_ns = measurement.t_ns
            return super().update(measurement)

        def _motion_factors(self, key_prev: int, key: int, dt_s: float, step: Step) -> list:  # type: ignore[type-arg]
            if self.now_ns == break_at_ns and self.left > 0:
                self.left -= 1
                return []
            return super()._motion_factors(key_prev, key, dt_s, step)

    return Broken(_config("smoother", enabled=enabled))


@pytest.mark.parametrize("times", [1, 2])
def test_a_solver_failure_keeps_the_shared_part(times: int) -> None:
    """A failed frame at 6 m (retried from a reseeded window, or its readings skipped): the
    frame the reseed puts back and every later frame keep the shared errors in their
    smoothed variance."""
    ms = [_far(k) for k in range(90)]
    broken = _failing(True, ms[40].t_ns, times)
    on = _smoothed_variances(broken, ms)
    off = _smoothed_variances(_failing(False, ms[40].t_ns, times), ms)
    assert broken.stats.solver_recoveries == 1
    assert broken.stats.depth_used == 90 - (times - 1)  # two failures: the frame's skipped
    assert on.keys() == off.keys()
    for t in on:
        assert on[t] > 3.0 * off[t], (t, on[t], off[t])


def _scale_run(trials: int, as_white: bool = False) -> tuple[Array, Array, Array, Array]:
    """(online errors, variances, smoothed errors, variances) of the smoother with the scale
    over `trials` seeded streams: a person of scale s ~ N(1, 0.1^2) (the prior) at 3 m,
    depth (sigma 3 cm) and keypoint (p / s, 3% white) for 3 frames, which teach s to a few
    percent; then, after a gap longer than `max_gap_s` (a new window, s kept), the keypoint
    alone at 8 m for 2 s: its error is then mostly kp (s^ - s), shared by every frame.
    `as_white`: the analysis takes those rows as the smoother does, white (the test's
    control: the analysis before the error row)."""
    rng = np.random.default_rng(20261220)
    out: tuple[list[float], list[float], list[float], list[float]] = ([], [], [], [])
    for _ in range(trials):
        smoother = create(_config("smoother", enabled=True, scale=True))
        if as_white:
            apply = smoother._consider.apply  # type: ignore[attr-defined]

            def white(P, rows, frozen=None, apply=apply):  # type: ignore[no-untyped-def]
                rows = [
                    r._replace(h_error=None, R_white=r.R_filter) if r.h_error is not None else r
                    for r in rows
                ]
                return apply(P, rows, frozen)

            smoother._consider.apply = white  # type: ignore[attr-defined]
        s = rng.normal(1.0, 0.1)
        for k in range(63):
            # 3 frames at 3 m, then (a gap longer than max_gap_s: a new window, s kept) at 8 m.
            t, p = (k / 30.0, 3.0) if k < 3 else (3.0 + (k - 3) / 30.0, 8.0)
            kp_sigma = 0.03 * p
            estimate = smoother.update(
                Measurement(
                    t_ns=round(t * 1e9),
                    depth_m=p + rng.normal(0.0, 0.03) if k < 3 else None,
                    depth_sigma_m=0.03 if k < 3 else None,
                    keypoint_m=p / s + rng.normal(0.0, kp_sigma),
                    keypoint_sigma_m=kp_sigma,
                )
            )
        out[0].append(estimate.distance_m - p)
        out[1].append(estimate.variance_m2)
        smoothed = estimate.smoothed
        assert smoothed is not None
        out[2].append(smoothed.distance_m - p)
        out[3].append(smoothed.variance_m2)
    return tuple(np.array(x) for x in out)  # type: ignore[return-value]


def test_past_the_teaching_the_smoothers_keypoint_carries_the_scales_error() -> None:
    """Monte Carlo (200 streams): the smoother's keypoint that does not teach s is a prior on
    p with s's variance folded in as if new each frame; the analysis follows its true error
    row u_p - kp u_s (`ConsiderRow.h_error`), and the smoothed estimate counts the part
    s's error explains as shared (it does not average over the lag): NEES 1 within the
    draw's spread (0.97 online, 1.21 smoothed). Taken as white, as the smoother takes them,
    they average away: 2.09 online, 6.67 smoothed."""
    errors, variances, smoothed, smoothed_var = _scale_run(200)
    nees = float(np.mean(errors**2 / variances))
    nees_smoothed = float(np.mean(smoothed**2 / smoothed_var))
    white = _scale_run(200, as_white=True)
    np.testing.assert_array_equal(white[0], errors)  # the estimate is the same
    nees_white = float(np.mean(white[0] ** 2 / white[1]))
    nees_white_smoothed = float(np.mean(white[2] ** 2 / white[3]))
    assert 0.7 <= nees <= 1.25
    assert 0.7 <= nees_smoothed <= 1.25
    assert nees_white > 1.5 and nees_white_smoothed > 1.5


def test_an_untaught_scales_depth_carries_the_wide_overshoot_by_hand() -> None:
    """A depth reading's b column is (p - start) scaled to max(the band's learnt sigma, this
    frame's untaught floor) over sigma_b: at 6 m, 2 m past the start, sigma_b 0.1, a floor
    of 0.2 doubles it (4.0); a learnt 0.3 stands over it (6.0); within the start it is 0."""
    config = _config("ekf", enabled=True, untaught=0.2)
    consider = ConsiderCovariance(2, SIGMAS)
    assert consider.depth_sensitivity(config, 6.0) == [0.0, 2.0, 0.0]
    consider.untaught_sigma_per_m = 0.2
    assert consider.depth_sensitivity(config, 6.0) == pytest.approx([0.0, 4.0, 0.0], abs=1e-12)
    assert consider.depth_sensitivity(config, 3.5) == [0.0, 0.0, 0.0]
    consider.band_sigma = lambda past_m: 0.3
    assert consider.depth_sensitivity(config, 6.0) == pytest.approx([0.0, 6.0, 0.0], abs=1e-12)


def _untaught_stream(kind: str, untaught: float, near_s: float) -> tuple[Array, Array, float]:
    """(distances, reported variances, the scale's final sigma) of one seeded stream with
    the scale estimated: the person at 2.5 m for `near_s` seconds (within the overshoot's
    start: the depth teaches the scale there), then at 6 m for 2 s, the depth 0.3 m long
    there."""
    rng = np.random.default_rng(20261223)
    estimator = create(_config(kind, enabled=True, scale=True, untaught=untaught))
    distances, variances = [], []
    for k in range(round((near_s + 2.0) * 30)):
        t = k / 30.0
        p = 2.5 if t < near_s else 6.0
        depth_sigma, kp_sigma = 0.05 + 0.01 * p, 0.05 + 0.06 * p
        estimate = estimator.update(
            Measurement(
                t_ns=round(t * 1e9),
                depth_m=p + 0.15 * max(p - 4.0, 0.0) + rng.normal(0.0, depth_sigma),
                depth_sigma_m=depth_sigma,
                keypoint_m=p * 1.05 + rng.normal(0.0, kp_sigma),
                keypoint_sigma_m=kp_sigma,
            )
        )
        distances.append(estimate.distance_m)
        variances.append(estimate.variance_m2)
    scale = estimator.scale_estimate
    assert scale is not None
    return np.array(distances), np.array(variances), scale[1]


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_an_untaught_scale_widens_only_the_variance_and_a_taught_one_nothing(kind: str) -> None:
    """`depth_noise.overshoot_untaught_sigma_per_m` 0.2: a person seen only at 6 m (the scale
    never taught) gets a wider reported variance past the start, the estimate unchanged; one
    who stood at 2.5 m long enough to teach the scale to 0.05 gets the variance without it
    on every frame (the depth within the start has no b column, and past it the floor is
    off)."""
    far, far_var, far_sigma = _untaught_stream(kind, 0.0, 0.0)
    wide, wide_var, _ = _untaught_stream(kind, 0.2, 0.0)
    assert far_sigma > 0.05  # never taught
    np.testing.assert_array_equal(wide, far)
    assert np.all(wide_var >= far_var - 1e-15)
    assert wide_var[-1] > 1.5 * far_var[-1]
    taught, taught_var, taught_sigma = _untaught_stream(kind, 0.0, 6.0)
    floored, floored_var, _ = _untaught_stream(kind, 0.2, 6.0)
    assert taught_sigma <= 0.05
    np.testing.assert_array_equal(floored, taught)
    np.testing.assert_allclose(floored_var, taught_var, rtol=1e-12)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_with_default_yamls_estimators_the_floor_widens_only_the_variance(kind: str) -> None:
    """default.yaml's estimator section (the learnt overshoot and its bands, the gate, the
    keypoint check) on a person seen only at 6-7 m, the depth 0.3 m long: with the floor the
    estimate is the same frame by frame and the reported variance at least as wide, wider
    at the end; without it the learnt sigma alone."""
    from cbgraph.config import load_config

    shipped = load_config("default").estimator
    assert shipped.depth_noise.overshoot_untaught_sigma_per_m == 0.15
    off = replace(
        shipped, depth_noise=replace(shipped.depth_noise, overshoot_untaught_sigma_per_m=0.0)
    )
    runs = []
    for config in (shipped, off):
        rng = np.random.default_rng(20261223)
        estimator = create(replace(config, kind=kind))
        out = []
        for k in range(90):
            p = 6.5 + 0.5 * math.sin(k / 30.0)
            estimate = estimator.update(
                Measurement(
                    t_ns=round(k * 1e9 / 30),
                    depth_m=p + 0.3 + rng.normal(0.0, 0.05),
                    keypoint_m=p + rng.normal(0.0, 0.15),
                )
            )
            out.append((estimate.distance_m, estimate.variance_m2))
        runs.append(np.array(out))
    on, without = runs
    np.testing.assert_array_equal(on[:, 0], without[:, 0])
    assert np.all(on[:, 1] >= without[:, 1] - 1e-15)
    assert on[-1, 1] > 1.2 * without[-1, 1], (on[-1, 1], without[-1, 1])


def test_the_untaught_floor_needs_a_taught_sigma_below_the_scales_prior() -> None:
    with pytest.raises(
        ValueError,
        match=re.escape(
            "depth_noise.overshoot_taught_scale_sigma (0.1) must be below scale.initial_sigma "
            "(0.1): the scale's prior alone would count as taught"
        ),
    ):
        EstimatorConfig(
            depth_noise=DepthNoiseConfig(
                overshoot_sigma_per_m=0.1,
                overshoot_untaught_sigma_per_m=0.2,
                overshoot_taught_scale_sigma=0.1,
            ),
            scale=ScaleConfig(enabled=True, initial_sigma=0.1),
        )


@pytest.mark.parametrize("dim", [2, 3])
def test_the_innovation_variance_is_the_augmented_systems(dim: int) -> None:
    """Var(z - h^T x^-) of a reading z = h^T x + m^T c + v after random steps and readings:
    the variance of [-h; m]^T [e; c] + v in the joint covariance of [e; c] propagated as one
    linear system (the helpers above), for a row of p and a general row."""
    rng = np.random.default_rng(20261224 + dim)
    consider = ConsiderCovariance(dim, WAVY_SIGMAS, 0.5)
    phi = math.exp(-0.1 / 0.5)
    A0 = rng.normal(size=(dim, dim))
    P0 = A0 @ A0.T + np.eye(dim)
    consider.start(P0)
    P_aug = np.zeros((dim + 3, dim + 3))
    P_aug[:dim, :dim] = P0
    P_aug[dim:, dim:] = np.diag(np.square(WAVY_SIGMAS))
    P_filter = P0.copy()
    e_p = np.zeros(dim)
    e_p[0] = 1.0
    for _ in range(6):
        F = np.eye(dim) + 0.1 * rng.normal(size=(dim, dim))
        B = rng.normal(size=(dim, dim))
        Q = 0.01 * (B @ B.T)
        consider.predict(F, Q, 0.1)
        P_aug = augmented_predict(P_aug, F, Q, phi)
        P_filter = F @ P_filter @ F.T + Q
        for h in (e_p, rng.normal(size=dim)):
            m = rng.normal(size=3)
            R_white = 0.1
            row = ConsiderRow(h, 0.2, R_white, list(m))
            a = np.concatenate([-h, m])
            expected = float(a @ P_aug @ a) + R_white
            assert consider.innovation_variance(row) == pytest.approx(expected, rel=1e-10)
            K = P_filter @ h / (h @ P_filter @ h + 0.2)
            consider.correct(P_filter, h, 0.2, R_white, m)
            P_aug = augmented_correct(P_aug, K, h, m, R_white)
            A = np.eye(dim) - np.outer(K, h)
            P_filter = A @ P_filter @ A.T + 0.2 * np.outer(K, K)


def _steady_then_jump(config: EstimatorConfig, jump_m: float) -> tuple[int, float, float]:
    """A person at 6 m whose depth reads a lasting 0.3 m long (white noise 2 cm) for 3 s,
    then one frame `jump_m` longer: (depth readings gated, the estimate before the jump, the
    estimate on it)."""
    rng = np.random.default_rng(20261224)
    estimator = create(config)
    before = on = math.nan
    for k in range(91):
        jump = jump_m if k == 90 else 0.0
        estimate = estimator.update(
            Measurement(
                t_ns=round(k * 1e9 / 30),
                depth_m=6.3 + jump + rng.normal(0.0, 0.02),
                keypoint_m=6.0 + rng.normal(0.0, 0.15),
            )
        )
        before, on = (on, estimate.distance_m)
    return estimator.stats.depth_gated, before, on


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_gate_judging_by_the_promised_variance_refuses_a_jump_the_lasting_errors_cannot_make(
    kind: str,
) -> None:
    """default.yaml's estimators: the depth's sigma at 6.3 m counts the overshoot's untaught
    0.15 m per metre past 4 m, as if new each frame, so the estimator's own S lets a jump
    of 0.8 m in one frame through (3 sigmas are about 1.3 m); the prediction carries the
    same lasting error, and the promised S (`gate.variance: considered`) refuses it. Every
    steady frame passes both. (The smoother's Huber loss takes the accepted jump at a lower
    weight.)"""
    from cbgraph.config import load_config

    shipped = replace(load_config("default").estimator, kind=kind)
    assert shipped.gate.variance == "filter"
    considered = replace(shipped, gate=replace(shipped.gate, variance="considered"))
    for config in (shipped, considered):
        assert _steady_then_jump(config, 0.0)[0] == 0
    gated, before, on = _steady_then_jump(shipped, 0.8)
    assert gated == 0 and on > before + 0.05, (before, on)
    gated, before, on = _steady_then_jump(considered, 0.8)
    assert gated == 1 and abs(on - before) < 0.05, (before, on)


def test_a_gate_judging_by_the_promised_variance_needs_the_analysis() -> None:
    with pytest.raises(
        ValueError,
        match=re.escape(
            "gate.variance 'considered' needs consider.enabled and an error it considers (the "
            "consider analysis gives the innovation variance it judges by)"
        ),
    ):
        EstimatorConfig(gate=GateConfig(variance="considered"))
    # On, but with nothing to consider: the scale and the overshoot estimated as states, the
    # depth's wavy error white.
    with pytest.raises(ValueError, match=re.escape("needs consider.enabled and an error")):
        EstimatorConfig(
            gate=GateConfig(variance="considered"),
            consider=ConsiderConfig(enabled=True),
            scale=ScaleConfig(enabled=True),
            depth_bias=DepthBiasConfig(enabled=True),
            depth_noise=DepthNoiseConfig(correlation_s=0.0, overshoot_sigma_per_m=0.1),
            ekf=EkfConfig(variant="keypoint_measurement"),
        )


@pytest.mark.parametrize("kind, scale", [("ekf", False), ("ekf", True), ("smoother", True)])
def test_the_gate_takes_the_promised_variance_of_the_predicted_analysis(
    kind: str, scale: bool
) -> None:
    """With `gate.variance: considered`, on every frame after the first the gate's S is the
    value `innovation_variance` returned on that frame, computed after the analysis's
    prediction: the EKF's [p, v] filter (`scale` off), its joint filter and the smoother."""
    from cbgraph.config import load_config

    shipped = load_config("default").estimator
    config = replace(
        shipped,
        kind=kind,
        gate=replace(shipped.gate, variance="considered"),
        scale=replace(shipped.scale, enabled=scale),
    )
    estimator = create(config)
    consider, gate = estimator._consider, estimator._gate  # type: ignore[attr-defined]
    events: list[tuple[str, float]] = []

    def spy(name: str, method):  # type: ignore[no-untyped-def]
        def wrapped(*args, **kwargs):  # type: ignore[no-untyped-def]
            out = method(*args, **kwargs)
            value = args[3] if name == "accept" else out if name == "variance" else 0.0
            events.append((name, float(value)))
            return out

        return wrapped

    consider.predict = spy("predict", consider.predict)
    consider.innovation_variance = spy("variance", consider.innovation_variance)
    gate.accept = spy("accept", gate.accept)
    rng = np.random.default_rng(20261224)
    for k in range(30):
        events.append(("frame", 0.0))
        estimator.update(
            Measurement(
                t_ns=round(k * 1e9 / 30),
                depth_m=6.3 + rng.normal(0.0, 0.02),
                keypoint_m=6.0 + rng.normal(0.0, 0.15),
            )
        )
    frames = [i for i, (name, _) in enumerate(events) if name == "frame"]
    assert len(frames) == 30
    for start, end in zip(frames[1:], [*frames[2:], len(events)], strict=True):
        frame = events[start:end]
        assert [name for name, _ in frame] == ["frame", "predict", "variance", "accept"], frame
        assert frame[3][1] == frame[2][1] > 0.0
