"""The metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbgraph.metrics import (
    consistency,
    error_by_band,
    error_stats,
    gate_stats,
    online_series,
    smoothed_series,
)
from estimators.records import Estimate, SmoothedEstimate


def test_error_stats_hand_values() -> None:
    # errors -0.1, +0.1, -0.2 (the NaN frame is left out):
    # mean = -0.2/3 = -0.066667; RMSE = sqrt((0.01 + 0.01 + 0.04) / 3) = sqrt(0.02) = 0.141421;
    # std = sqrt(0.02 - 0.004444) = 0.124722.
    s = error_stats([1.0, 2.0, 3.0, math.nan], [1.1, 1.9, 3.2, 4.0])
    assert s.n == 3 and s.frames == 4 and s.coverage == 0.75
    assert s.mean_m == pytest.approx(-0.0666667, abs=1e-6)
    assert s.rmse_m == pytest.approx(0.1414214, abs=1e-6)
    assert s.std_m == pytest.approx(0.1247219, abs=1e-6)
    assert s.cm() == pytest.approx((6.66667, 14.14214, 12.47219), abs=1e-4)


def test_error_stats_of_nothing_is_nan() -> None:
    s = error_stats([math.nan, math.nan], [1.0, 2.0])
    assert s.n == 0 and math.isnan(s.rmse_m) and s.coverage == 0.0


def test_error_stats_length_mismatch() -> None:
    with pytest.raises(ValueError, match=r"^estimate and truth differ in length: 2 and 3$"):
        error_stats([1.0, 2.0], [1.0, 2.0, 3.0])


@given(st.lists(st.floats(-50, 50), min_size=1, max_size=50))
def test_rmse_squared_is_mean_squared_plus_std_squared(errors: list[float]) -> None:
    # The paper's columns obey this (17.16^2 = 0.83^2 + 17.14^2): std is the population std.
    e = np.array(errors)
    s = error_stats(e + 5.0, np.full(e.size, 5.0))
    assert s.rmse_m**2 == pytest.approx(s.mean_m**2 + s.std_m**2, rel=1e-9, abs=1e-9)


def test_error_by_band_assigns_by_truth() -> None:
    truth = np.array([1.0, 2.0, 3.9, 4.0, 7.0, 10.0, 11.0])
    est = truth + np.array([0.1, 0.2, 0.4, -0.3, 0.5, -0.5, 9.0])
    bands = error_by_band(est, truth)
    assert list(bands) == ["0-2 m", "2-4 m", "4-7 m", "7-10 m"]
    assert bands["0-2 m"].n == 1 and bands["0-2 m"].mean_m == pytest.approx(0.1)
    # 2.0 and 3.9 fall in [2, 4): errors 0.2 and 0.4 -> mean 0.3, RMSE sqrt(0.1) = 0.316228.
    assert bands["2-4 m"].n == 2 and bands["2-4 m"].rmse_m == pytest.approx(0.3162278)
    assert bands["4-7 m"].n == 1 and bands["4-7 m"].mean_m == pytest.approx(-0.3)
    # The last band is closed: 7.0 and 10.0, errors +0.5 and -0.5; 11 m is in no band.
    assert bands["7-10 m"].n == 2 and bands["7-10 m"].mean_m == pytest.approx(0.0)
    assert bands["7-10 m"].std_m == pytest.approx(0.5)


def test_consistency_hand_values() -> None:
    # err = 0.5, -1.5, 3.0 with variances 1, 1, 4 -> z = 0.5, 1.5, 1.5;
    # NEES = (0.25 + 2.25 + 9/4) / 3 = 1.583333; within 1 sigma 1/3, within 2 sigma 1.
    truth = np.array([10.0, 10.0, 10.0, 10.0])
    est = np.array([10.5, 8.5, 13.0, math.nan])
    var = np.array([1.0, 1.0, 4.0, 1.0])
    c = consistency(est, var, truth)
    assert c.n == 3
    assert c.nees == pytest.approx(1.5833333)
    assert c.within_1sigma == pytest.approx(1 / 3)
    assert c.within_2sigma == 1.0


def test_gate_stats_hand_values() -> None:
    truth = np.full(6, 5.0)
    depth = np.array([5.01, 5.5, 4.0, 5.02, math.nan, 6.0])
    rejected = np.array([False, True, True, True, True, False])
    # sigma 0.1, k = 3: bad readings are those off by more than 0.3 m: 5.5, 4.0, 6.0.
    # The NaN frame has no reading, so its "rejection" does not count.
    g = gate_stats(depth, truth, rejected, 0.1, k_sigma=3.0)
    assert (g.readings, g.rejected, g.bad, g.rejected_bad) == (5, 3, 3, 2)
    assert g.rejection_rate == pytest.approx(0.6)
    assert g.precision == pytest.approx(2 / 3)
    assert g.recall == pytest.approx(2 / 3)


def test_gate_stats_with_no_rejection_has_nan_precision() -> None:
    g = gate_stats([5.0], [5.0], [False], 0.1)
    assert g.rejection_rate == 0.0 and math.isnan(g.precision) and math.isnan(g.recall)


def test_online_and_smoothed_series_align_by_stamp() -> None:
    s0 = SmoothedEstimate(t_ns=100, distance_m=2.0, rate_mps=0.0, variance_m2=0.01)
    s0b = SmoothedEstimate(t_ns=100, distance_m=2.5, rate_mps=0.0, variance_m2=0.02)
    estimates = [
        Estimate.uninitialized(100),
        Estimate(t_ns=200, distance_m=3.0, rate_mps=0.1, variance_m2=0.04, depth_gated=True),
        Estimate(t_ns=300, distance_m=3.1, rate_mps=0.1, variance_m2=0.05, smoothed=s0),
        Estimate(t_ns=400, distance_m=3.2, rate_mps=0.1, variance_m2=0.06, smoothed=s0b),
    ]
    on = online_series(estimates)
    np.testing.assert_array_equal(on.distance_m, [math.nan, 3.0, 3.1, 3.2])
    np.testing.assert_array_equal(on.variance_m2, [math.nan, 0.04, 0.05, 0.06])
    np.testing.assert_array_equal(on.depth_gated, [False, True, False, False])
    sm = smoothed_series(estimates, [100, 200, 300, 400])
    # The last smoothed value for a stamp wins.
    np.testing.assert_array_equal(sm.distance_m, [2.5, math.nan, math.nan, math.nan])
    np.testing.assert_array_equal(sm.variance_m2, [0.02, math.nan, math.nan, math.nan])
