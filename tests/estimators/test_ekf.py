"""The paper's EKF: hand-worked one- and two-step values for each variant, stamps, gaps,
gates and bad readings.

Unless a test says otherwise: P0 = diag(1, 1), Q = diag(0.02, 0.8) per step, R_depth = 0.018
(the paper's constant), keypoint sigma 0.2 m (R_kp = 0.04), no gate.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from estimators.config import EkfConfig, EstimatorConfig, GateConfig, KeypointNoiseConfig
from estimators.ekf import MAX_READING_M, PaperEkf
from estimators.errors import StampError
from estimators.records import Measurement

MS = 1_000_000  # nanoseconds per millisecond


def make_ekf(
    variant: str = "constant_velocity",
    gate: GateConfig | None = None,
    on_bad_stamp: str = "error",
    **ekf: float | bool,
) -> PaperEkf:
    config = EstimatorConfig(
        kind="ekf",
        on_bad_stamp=on_bad_stamp,  # type: ignore[arg-type]
        gate=gate if gate is not None else GateConfig(kind="none"),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=0.2),
        ekf=EkfConfig(variant=variant, **ekf),  # type: ignore[arg-type]
    )
    return PaperEkf(config)


def state(ekf: PaperEkf) -> tuple[float, float, float, float, float]:
    """(p, v, P_pp, P_pv, P_vv)."""
    s = ekf.state
    assert s is not None
    x, P = s
    assert P[0, 1] == pytest.approx(P[1, 0], abs=1e-15)
    return float(x[0]), float(x[1]), float(P[0, 0]), float(P[0, 1]), float(P[1, 1])


# --- constant_velocity: the printed equations ------------------------------------------


def test_constant_velocity_one_step() -> None:
    ekf = make_ekf()
    first = ekf.update(Measurement(t_ns=0, depth_m=5.0))
    # Initialised from the depth: x = [5, 0], P = P0 = diag(1, 1).
    assert (first.distance_m, first.rate_mps, first.variance_m2) == (5.0, 0.0, 1.0)
    assert first.initialized and first.depth_used and not first.keypoint_used

    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=5.2))
    # dt = 0.1 s from the stamps.
    # x- = F x = [5 + 0.1 * 0, 0] = [5, 0]
    # P- = F P F^T + Q = [[1 + 0.1^2 * 1 + 0.02, 0.1 * 1], [0.1, 1 + 0.8]]
    #    = [[1.03, 0.1], [0.1, 1.8]]
    # y = 5.2 - 5 = 0.2; S = 1.03 + 0.018 = 1.048; K = [1.03, 0.1] / 1.048
    # x = [5 + 0.2 * 1.03 / 1.048, 0 + 0.2 * 0.1 / 1.048] = [5.196565, 0.019084]
    # P = P- - K S K^T: P_pp = 1.03 - 1.03^2 / 1.048 = 1.03 * 0.018 / 1.048
    #                   P_pv = 0.1 - 1.03 * 0.1 / 1.048 = 0.1 * 0.018 / 1.048
    #                   P_vv = 1.8 - 0.1^2 / 1.048
    assert est.distance_m == pytest.approx(5.0 + 0.2 * 1.03 / 1.048, rel=1e-12)
    assert est.rate_mps == pytest.approx(0.2 * 0.1 / 1.048, rel=1e-12)
    assert est.variance_m2 == pytest.approx(1.03 * 0.018 / 1.048, rel=1e-12)
    _, _, _, Ppv, Pvv = state(ekf)
    assert Ppv == pytest.approx(0.1 * 0.018 / 1.048, rel=1e-12)
    assert Pvv == pytest.approx(1.8 - 0.01 / 1.048, rel=1e-12)
    assert est.depth_used and not est.depth_gated and not est.keypoint_used


def test_constant_velocity_two_steps_with_a_frame_without_readings() -> None:
    ekf = make_ekf()
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    ekf.update(Measurement(t_ns=100 * MS, depth_m=5.2))
    p1, v1, Ppp1, Ppv1, Pvv1 = state(ekf)

    # No person at 300 ms (dt = 0.2 s): prediction only.
    # p = p1 + 0.2 v1; v = v1
    # P_pp = P_pp1 + 2 * 0.2 * P_pv1 + 0.2^2 * P_vv1 + 0.02
    # P_pv = P_pv1 + 0.2 * P_vv1; P_vv = P_vv1 + 0.8
    est = ekf.update(Measurement(t_ns=300 * MS))
    p2 = p1 + 0.2 * v1
    Ppp2 = Ppp1 + 0.4 * Ppv1 + 0.04 * Pvv1 + 0.02
    Ppv2 = Ppv1 + 0.2 * Pvv1
    Pvv2 = Pvv1 + 0.8
    assert est.distance_m == pytest.approx(p2, rel=1e-12)
    assert est.rate_mps == pytest.approx(v1, rel=1e-12)
    assert est.variance_m2 == pytest.approx(Ppp2, rel=1e-12)
    assert est.variance_m2 > Ppp1  # the variance grows without a reading
    assert not est.depth_used and not est.keypoint_used and not est.depth_gated
    assert state(ekf)[3:] == pytest.approx((Ppv2, Pvv2), rel=1e-12)

    # Depth 5.25 at 400 ms (dt = 0.1 s).
    Ppp3 = Ppp2 + 0.2 * Ppv2 + 0.01 * Pvv2 + 0.02
    Ppv3 = Ppv2 + 0.1 * Pvv2
    S = Ppp3 + 0.018
    y = 5.25 - (p2 + 0.1 * v1)
    est = ekf.update(Measurement(t_ns=400 * MS, depth_m=5.25))
    assert est.distance_m == pytest.approx(p2 + 0.1 * v1 + Ppp3 / S * y, rel=1e-12)
    assert est.rate_mps == pytest.approx(v1 + Ppv3 / S * y, rel=1e-12)
    assert est.variance_m2 == pytest.approx(Ppp3 * 0.018 / S, rel=1e-12)


def test_constant_velocity_uses_the_keypoint_only_to_initialise() -> None:
    ekf = make_ekf()
    first = ekf.update(Measurement(t_ns=0, keypoint_m=6.0))
    # No depth: initialised from the keypoint, x = [6, 0], P = P0.
    assert (first.distance_m, first.variance_m2) == (6.0, 1.0)
    assert first.keypoint_used and not first.depth_used
    est = ekf.update(Measurement(t_ns=100 * MS, keypoint_m=6.5))
    # Prediction only: p = 6, P_pp = 1 + 0.01 + 0.02 = 1.03; the keypoint is ignored.
    assert est.distance_m == 6.0
    assert est.variance_m2 == pytest.approx(1.03, rel=1e-12)
    assert not est.keypoint_used
    assert ekf.stats.keypoint_used == 1


def test_depth_is_preferred_for_initialisation() -> None:
    est = make_ekf().update(Measurement(t_ns=0, depth_m=4.0, keypoint_m=6.0))
    assert est.distance_m == 4.0 and est.depth_used and not est.keypoint_used


# --- keypoint_replaces_prediction -----------------------------------------------------


def test_keypoint_replaces_prediction_two_steps() -> None:
    ekf = make_ekf("keypoint_replaces_prediction")
    ekf.update(Measurement(t_ns=0, depth_m=5.0, keypoint_m=5.5))  # x = [5, 0], P = I

    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=5.2, keypoint_m=5.4))
    # x- = [kp, v] = [5.4, 0] (rate held)
    # P- = [[P_pp + q_p, 0], [0, P_vv]] = [[1.02, 0], [0, 1]]
    # y = 5.2 - 5.4 = -0.2; S = 1.02 + 0.018 = 1.038; K = [1.02 / 1.038, 0]
    # p = 5.4 - 0.2 * 1.02 / 1.038; v = 0; P_pp = 1.02 * 0.018 / 1.038; P_pv = 0; P_vv = 1
    assert est.distance_m == pytest.approx(5.4 - 0.2 * 1.02 / 1.038, rel=1e-12)
    assert est.rate_mps == 0.0
    assert est.variance_m2 == pytest.approx(1.02 * 0.018 / 1.038, rel=1e-12)
    assert state(ekf)[3:] == (0.0, 1.0)
    assert est.keypoint_used and est.depth_used

    Ppp1 = 1.02 * 0.018 / 1.038
    est = ekf.update(Measurement(t_ns=200 * MS, keypoint_m=5.3))
    # Keypoint only: x = [5.3, 0], P_pp = P_pp1 + 0.02.
    assert est.distance_m == 5.3
    assert est.variance_m2 == pytest.approx(Ppp1 + 0.02, rel=1e-12)
    assert est.keypoint_used and not est.depth_used

    est = ekf.update(Measurement(t_ns=300 * MS, depth_m=5.25))
    # No keypoint: the constant-velocity prediction from [5.3, 0], P = diag(P_pp2, 1):
    # P- = [[P_pp2 + 0.01 + 0.02, 0.1], [0.1, 1.8]]; y = 5.25 - 5.3 = -0.05
    Ppp = Ppp1 + 0.02 + 0.01 + 0.02
    S = Ppp + 0.018
    assert est.distance_m == pytest.approx(5.3 - 0.05 * Ppp / S, rel=1e-12)
    assert est.rate_mps == pytest.approx(-0.05 * 0.1 / S, rel=1e-12)
    assert not est.keypoint_used


# --- keypoint_drives_prediction -------------------------------------------------------


def test_keypoint_drives_prediction_steps() -> None:
    ekf = make_ekf("keypoint_drives_prediction")
    ekf.update(Measurement(t_ns=0, depth_m=5.0, keypoint_m=5.5))  # x = [5, 0], P = I

    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=5.3, keypoint_m=5.7))
    # x- = [5 + (5.7 - 5.5), 0] = [5.2, 0]; P- = P + diag(q_p, 0) = [[1.02, 0], [0, 1]]
    # y = 5.3 - 5.2 = 0.1; S = 1.038
    # p = 5.2 + 0.1 * 1.02 / 1.038; v = 0; P_pp = 1.02 * 0.018 / 1.038
    assert est.distance_m == pytest.approx(5.2 + 0.1 * 1.02 / 1.038, rel=1e-12)
    assert est.rate_mps == 0.0
    assert est.variance_m2 == pytest.approx(1.02 * 0.018 / 1.038, rel=1e-12)
    assert est.keypoint_used

    # 200 ms: depth only -> constant-velocity prediction (and no keypoint to difference next).
    est = ekf.update(Measurement(t_ns=200 * MS, depth_m=5.3))
    assert not est.keypoint_used
    # 300 ms: a keypoint, but the previous frame had none -> constant velocity again.
    before = state(ekf)
    est = ekf.update(Measurement(t_ns=300 * MS, keypoint_m=5.9))
    F = np.array([[1.0, 0.1], [0.0, 1.0]])
    P = np.array([[before[2], before[3]], [before[3], before[4]]])
    assert est.distance_m == pytest.approx(before[0] + 0.1 * before[1], rel=1e-12)
    assert est.variance_m2 == pytest.approx((F @ P @ F.T)[0, 0] + 0.02, rel=1e-12)
    assert not est.keypoint_used
    # 400 ms: keypoints in consecutive frames -> p = p3 + (6.0 - 5.9); P = P3 + diag(0.02, 0).
    p3, v3, Ppp3, Ppv3, Pvv3 = state(ekf)
    est = ekf.update(Measurement(t_ns=400 * MS, keypoint_m=6.0))
    assert est.distance_m == pytest.approx(p3 + (6.0 - 5.9), rel=1e-12)
    assert est.rate_mps == v3
    assert est.variance_m2 == pytest.approx(Ppp3 + 0.02, rel=1e-12)
    assert state(ekf)[3:] == (Ppv3, Pvv3)  # cross term kept, rate variance held
    assert est.keypoint_used


# --- keypoint_measurement -------------------------------------------------------------


def test_keypoint_measurement_sequential_update() -> None:
    ekf = make_ekf("keypoint_measurement")
    ekf.update(Measurement(t_ns=0, depth_m=5.0))  # x = [5, 0], P = I
    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=5.2, keypoint_m=5.5))
    # The depth correction as in test_constant_velocity_one_step:
    pa = 5.0 + 0.2 * 1.03 / 1.048
    va = 0.2 * 0.1 / 1.048
    Ppp_a = 1.03 * 0.018 / 1.048
    Ppv_a = 0.1 * 0.018 / 1.048
    # then the keypoint, R_kp = 0.2^2 = 0.04: y = 5.5 - pa; S = Ppp_a + 0.04
    # p = pa + Ppp_a / S * y; v = va + Ppv_a / S * y; P_pp = Ppp_a * 0.04 / S
    S = Ppp_a + 0.04
    y = 5.5 - pa
    assert est.distance_m == pytest.approx(pa + Ppp_a / S * y, rel=1e-12)
    assert est.rate_mps == pytest.approx(va + Ppv_a / S * y, rel=1e-12)
    assert est.variance_m2 == pytest.approx(Ppp_a * 0.04 / S, rel=1e-12)
    assert est.depth_used and est.keypoint_used


def test_keypoint_measurement_sequential_equals_joint_update() -> None:
    ekf = make_ekf("keypoint_measurement")
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    ekf.update(Measurement(t_ns=100 * MS, depth_m=5.2, keypoint_m=5.5))
    # Joint update with z = [5.2, 5.5], H = [[1, 0], [1, 0]], R = diag(0.018, 0.04).
    x = np.array([5.0, 0.0])
    P = np.array([[1.03, 0.1], [0.1, 1.8]])
    H = np.array([[1.0, 0.0], [1.0, 0.0]])
    R = np.diag([0.018, 0.04])
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    x = x + K @ (np.array([5.2, 5.5]) - H @ x)
    P = (np.eye(2) - K @ H) @ P
    got_x, got_P = ekf.state  # type: ignore[misc]
    np.testing.assert_allclose(got_x, x, rtol=1e-12)
    np.testing.assert_allclose(got_P, P, rtol=1e-9)


def test_keypoint_measurement_at_initialisation() -> None:
    ekf = make_ekf("keypoint_measurement")
    est = ekf.update(Measurement(t_ns=0, depth_m=5.0, keypoint_m=5.5))
    # x = [5, 0], P = I from the depth, then the keypoint: y = 0.5, S = 1 + 0.04 = 1.04
    # p = 5 + 0.5 / 1.04; P_pp = 0.04 / 1.04; the rate is untouched (P_pv = 0).
    assert est.distance_m == pytest.approx(5.0 + 0.5 / 1.04, rel=1e-12)
    assert est.variance_m2 == pytest.approx(0.04 / 1.04, rel=1e-12)
    assert est.depth_used and est.keypoint_used


def test_keypoint_measurement_is_not_gated() -> None:
    ekf = make_ekf("keypoint_measurement", gate=GateConfig(kind="chi2", chi2_threshold=1.0))
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    est = ekf.update(Measurement(t_ns=100 * MS, keypoint_m=9.0))
    # y = 4, S = 1.03 + 0.04: far beyond a threshold of 1, yet the keypoint is used.
    assert est.keypoint_used and not est.depth_gated
    assert ekf.stats.depth_gated == 0


# --- process noise and time -----------------------------------------------------------


def test_dt_comes_from_the_stamps() -> None:
    for dt_ms, dt_s in [(50, 0.05), (200, 0.2)]:
        ekf = make_ekf()
        ekf.update(Measurement(t_ns=1_000 * MS, depth_m=5.0))
        est = ekf.update(Measurement(t_ns=(1_000 + dt_ms) * MS))
        # P_pp- = 1 + dt^2 * 1 + 0.02
        assert est.variance_m2 == pytest.approx(1.0 + dt_s**2 + 0.02, rel=1e-12)


def test_q_per_second_scales_q_by_dt() -> None:
    ekf = make_ekf(q_per_second=True)
    np.testing.assert_allclose(ekf.process_noise(0.5), np.diag([0.01, 0.4]))
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    ekf.update(Measurement(t_ns=500 * MS))
    # P- = [[1 + 0.25 + 0.02 * 0.5, 0.5], [0.5, 1 + 0.8 * 0.5]]
    _, _, Ppp, Ppv, Pvv = state(ekf)
    assert (Ppp, Ppv, Pvv) == pytest.approx((1.26, 0.5, 1.4), rel=1e-12)


def test_long_gap_grows_the_variance_and_the_next_reading_dominates() -> None:
    ekf = make_ekf()
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    ekf.update(Measurement(t_ns=100 * MS, depth_m=5.0))
    variances = [
        ekf.update(Measurement(t_ns=(100 + 1_000 * k) * MS)).variance_m2 for k in (1, 2, 3)
    ]
    assert variances[0] < variances[1] < variances[2]
    est = ekf.update(Measurement(t_ns=3_200 * MS, depth_m=6.0))
    # P_pp- is several m^2 against R = 0.018: K_p > 0.99, the estimate lands near 6.0.
    assert est.distance_m == pytest.approx(6.0, abs=0.01)
    assert 0.0 < est.variance_m2 < 0.018


def test_very_long_gap_stays_finite() -> None:
    ekf = make_ekf()
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    est = ekf.update(Measurement(t_ns=10**18))  # about 31.7 years
    assert math.isfinite(est.distance_m) and math.isfinite(est.variance_m2)
    assert est.variance_m2 > 0.0


# --- gates inside the filter ----------------------------------------------------------


@pytest.mark.parametrize(("threshold", "gated"), [(15.2, True), (15.3, False)])
def test_chi2_gate_sees_the_predicted_innovation(threshold: float, gated: bool) -> None:
    ekf = make_ekf(gate=GateConfig(kind="chi2", chi2_threshold=threshold))
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=9.0))
    # y = 9 - 5 = 4, S = P-_pp + R = 1.03 + 0.018 = 1.048: y^2 / S = 16 / 1.048 = 15.267.
    assert est.depth_gated is gated
    assert est.depth_used is not gated
    if gated:
        # Prediction only: p = 5, P_pp = 1.03.
        assert est.distance_m == 5.0
        assert est.variance_m2 == pytest.approx(1.03, rel=1e-12)
    assert ekf.stats.depth_gated == int(gated)


@pytest.mark.parametrize("on_gated", ["skip", "keypoint"])
def test_a_flagged_depth_is_replaced_by_the_keypoint_when_asked(on_gated: str) -> None:
    """Algorithm 2's "use only keypoint-based S-H" (`on_gated_depth: keypoint`) against
    Algorithm 3 as printed (`skip`), on the chi-square case above (y^2 / S = 15.27 > 15.2)."""
    ekf = make_ekf(gate=GateConfig(kind="chi2", chi2_threshold=15.2), on_gated_depth=on_gated)  # type: ignore[arg-type]
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=9.0, keypoint_m=5.5))
    assert est.depth_gated and not est.depth_used
    if on_gated == "skip":
        # Prediction only: p = 5, P_pp = 1.03; the keypoint is not used.
        assert (est.distance_m, est.keypoint_used) == (5.0, False)
        assert est.variance_m2 == pytest.approx(1.03, rel=1e-12)
        return
    # The keypoint corrects instead, with R = 0.2^2 = 0.04: S = 1.03 + 0.04 = 1.07,
    # p = 5 + 1.03 / 1.07 * 0.5, P_pp = 1.03 * 0.04 / 1.07.
    assert est.keypoint_used
    assert est.distance_m == pytest.approx(5.0 + 0.5 * 1.03 / 1.07, rel=1e-12)
    assert est.variance_m2 == pytest.approx(1.03 * 0.04 / 1.07, rel=1e-12)
    # A frame whose depth is accepted does not use the keypoint (the variant's own rule).
    ok = ekf.update(Measurement(t_ns=200 * MS, depth_m=est.distance_m, keypoint_m=9.9))
    assert ok.depth_used and not ok.keypoint_used


def test_paper_gate_in_the_filter() -> None:
    ekf = make_ekf(gate=GateConfig(kind="paper"))
    depths = [5.0, 5.1, 5.2, 6.5, 5.4]
    ests = [ekf.update(Measurement(t_ns=k * 100 * MS, depth_m=z)) for k, z in enumerate(depths)]
    # d = 1.0 (no history: accepted), 1.0 (<= 1.25 * 1.0), 13.0 (> 1.25 * 1.0: gated),
    # (5.4 - 6.5) / 0.1 = -11.0 against |mean [1, 1, 13]| = 5.0 -> 11 > 6.25: gated.
    assert [e.depth_gated for e in ests] == [False, False, False, True, True]
    assert ekf.stats.depth_gated == 2
    assert ekf.stats.depth_used == 3


# --- readings and stamps --------------------------------------------------------------


def test_before_initialisation_the_estimate_is_uninitialized() -> None:
    ekf = make_ekf()
    for k, depth in enumerate([None, math.nan, math.inf, 0.0, -1.0]):
        est = ekf.update(Measurement(t_ns=k * MS, depth_m=depth, keypoint_m=-2.0))
        assert not est.initialized
        assert math.isnan(est.distance_m) and est.variance_m2 == math.inf
    assert ekf.stats.invalid_depths == 4
    assert ekf.stats.invalid_keypoints == 5
    assert ekf.update(Measurement(t_ns=10 * MS, depth_m=3.0)).initialized


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 0.0, -3.0, 2 * MAX_READING_M])
def test_invalid_depth_is_counted_and_only_predicts(bad: float) -> None:
    ekf = make_ekf()
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=bad))
    assert est.distance_m == 5.0
    assert est.variance_m2 == pytest.approx(1.03, rel=1e-12)
    assert not est.depth_used and not est.depth_gated
    assert ekf.stats.invalid_depths == 1


def test_an_overflowing_sigma_is_counted_as_invalid() -> None:
    ekf = make_ekf()
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    # sigma^2 = 1e400 overflows to inf; the correction would be 0 * inf = NaN.
    est = ekf.update(Measurement(t_ns=100 * MS, depth_m=5.5, depth_sigma_m=1e200))
    assert not est.depth_used and est.variance_m2 == pytest.approx(1.03, rel=1e-12)
    assert ekf.stats.invalid_depths == 1


def test_duplicate_and_backwards_stamps_raise() -> None:
    ekf = make_ekf()
    ekf.update(Measurement(t_ns=100, depth_m=5.0))
    with pytest.raises(
        StampError,
        match=re.escape("duplicate stamp: 100 ns is not after the previous stamp 100 ns"),
    ):
        ekf.update(Measurement(t_ns=100, depth_m=5.1))
    with pytest.raises(
        StampError, match=re.escape("backwards stamp: 50 ns is not after the previous stamp 100 ns")
    ):
        ekf.update(Measurement(t_ns=50, depth_m=5.1))
    # The bad calls changed nothing: dt of the next frame is measured from 100 ns.
    est = ekf.update(Measurement(t_ns=100 + 100 * MS))
    assert est.variance_m2 == pytest.approx(1.03, rel=1e-12)


@pytest.mark.parametrize(("stamp", "shown"), [(1.5, "1.5"), (True, "True"), ("7", "'7'")])
def test_non_integer_stamps_raise(stamp: object, shown: str) -> None:
    ekf = make_ekf(on_bad_stamp="drop")  # even in drop mode: this is not a stamp at all
    with pytest.raises(
        StampError, match=re.escape(f"stamp must be an integer number of nanoseconds, got {shown}")
    ):
        ekf.update(Measurement(t_ns=stamp, depth_m=5.0))  # type: ignore[arg-type]


def test_drop_mode_returns_the_previous_estimate() -> None:
    ekf = make_ekf(on_bad_stamp="drop")
    previous = ekf.update(Measurement(t_ns=100 * MS, depth_m=5.0))
    dropped = ekf.update(Measurement(t_ns=100 * MS, depth_m=7.0))
    assert dropped.dropped and dropped.t_ns == 100 * MS
    assert (dropped.distance_m, dropped.rate_mps, dropped.variance_m2) == (
        previous.distance_m,
        previous.rate_mps,
        previous.variance_m2,
    )
    assert not dropped.depth_used
    backwards = ekf.update(Measurement(t_ns=40 * MS, depth_m=7.0))
    assert backwards.dropped and backwards.t_ns == 40 * MS and backwards.distance_m == 5.0
    assert ekf.stats.dropped_stamps == 2
    assert ekf.stats.updates == 1
    # dt of the next admitted frame is from 100 ms: P_pp- = 1 + 0.1^2 + 0.02.
    est = ekf.update(Measurement(t_ns=200 * MS))
    assert not est.dropped and est.variance_m2 == pytest.approx(1.03, rel=1e-12)


def test_drop_before_initialisation() -> None:
    ekf = make_ekf(on_bad_stamp="drop")
    ekf.update(Measurement(t_ns=100))
    est = ekf.update(Measurement(t_ns=50, depth_m=5.0))
    assert est.dropped and not est.initialized and est.t_ns == 50


def test_reset_forgets_state_and_stamps_but_keeps_counters() -> None:
    ekf = make_ekf(gate=GateConfig(kind="paper"))
    ekf.update(Measurement(t_ns=1_000 * MS, depth_m=5.0))
    ekf.update(Measurement(t_ns=1_100 * MS, depth_m=5.0))
    ekf.reset()
    assert ekf.state is None
    est = ekf.update(Measurement(t_ns=0, depth_m=2.0))  # an earlier stamp is fine now
    assert (est.distance_m, est.variance_m2) == (2.0, 1.0)
    assert ekf.stats.updates == 3 and ekf.stats.depth_used == 3


def test_unknown_variant_is_rejected() -> None:
    with pytest.raises(
        ValueError,
        match=re.escape(
            "unknown ekf variant 'magic'; known variants: constant_velocity, "
            "keypoint_drives_prediction, keypoint_measurement, keypoint_replaces_prediction"
        ),
    ):
        make_ekf("magic")


def test_a_reading_after_max_gap_starts_a_fresh_track() -> None:
    """Beyond the paper (ekf.max_gap_s): the 3.1 s gap above, with max_gap_s = 2 s, is a new
    track from the next reading, not a correction of a prediction coasted through it."""
    ekf = PaperEkf(dataclasses.replace(EstimatorConfig(kind="ekf"), ekf=EkfConfig(max_gap_s=2.0)))
    ekf.update(Measurement(t_ns=0, depth_m=5.0))
    ekf.update(Measurement(t_ns=100 * MS, depth_m=5.0))
    ekf.update(Measurement(t_ns=1_100 * MS))  # no reading: coasting, 1 s
    est = ekf.update(Measurement(t_ns=3_200 * MS, depth_m=6.0))
    # Initialised from the reading: p = 6.0, v = 0, P = diag(initial variances).
    assert (est.distance_m, est.rate_mps) == (6.0, 0.0)
    assert est.variance_m2 == EstimatorConfig().ekf.initial_variance_m2
    assert ekf.track_restarts == 1
    # 2.0 s after the last reading exactly is no gap yet.
    ekf.update(Measurement(t_ns=5_200 * MS, depth_m=6.0))
    assert ekf.track_restarts == 1
