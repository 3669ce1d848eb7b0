"""Algorithm 1's S-H derivative filter on the keypoint branch (`keypoint_derivative`):
worked values at 30 Hz, the release of a lasting change, the reset after a gap, the noise
allowance, and the count through both estimators."""

from __future__ import annotations

import dataclasses

import pytest

from estimators.base import EstimatorStats, MeasurementGuard
from estimators.config import EstimatorConfig, KeypointDerivativeConfig
from estimators.records import Measurement
from estimators.registry import create

FRAME_NS = 33_333_333  # 30 Hz


def guard(**kwargs: float | bool) -> tuple[MeasurementGuard, EstimatorStats]:
    cfg = EstimatorConfig(keypoint_derivative=KeypointDerivativeConfig(enabled=True, **kwargs))
    stats = EstimatorStats()
    return MeasurementGuard(cfg, stats), stats


def kept(g: MeasurementGuard, readings: list[tuple[int, float]]) -> list[bool]:
    """For each (t_ns, keypoint_m): whether the keypoint reached the estimator."""
    return [
        g.readings(Measurement(t_ns=t, keypoint_m=kp)).keypoint_m is not None for t, kp in readings
    ]


def test_a_jump_faster_than_the_approach_is_dropped_and_the_next_normal_one_kept() -> None:
    g, stats = guard(max_rate_mps=3.0)
    # 3 m/s over one frame allows 0.1 m: 5.05 passes, 6.0 (0.95 m) does not; 5.10 is judged
    # against 5.05 two frames back (0.2 m allowed) and passes
    out = kept(g, [(0, 5.0), (FRAME_NS, 5.05), (2 * FRAME_NS, 6.0), (3 * FRAME_NS, 5.10)])
    assert out == [True, True, False, True]
    assert stats.keypoint_derivative_rejected == 1


def test_a_lasting_change_is_let_through_after_change_over_rate() -> None:
    g, stats = guard(max_rate_mps=3.0)
    readings = [(0, 5.0)] + [(k * FRAME_NS, 6.0) for k in range(1, 13)]
    out = kept(g, readings)
    # 1.0 m at 3 m/s needs 1/3 s: 10 frames allow 0.99999999 m (dropped), 11 allow 1.1 m
    assert out == [True] + [False] * 10 + [True, True]
    assert stats.keypoint_derivative_rejected == 10


def test_after_reset_s_without_an_accepted_keypoint_the_next_starts_afresh() -> None:
    g, stats = guard(max_rate_mps=1.0, reset_s=1.0)
    assert kept(g, [(0, 3.0), (1_500_000_000, 9.0), (1_533_333_333, 9.02)]) == [True, True, True]
    assert stats.keypoint_derivative_rejected == 0


def test_the_noise_allowance_is_k_sigma_of_the_two_keypoints() -> None:
    # proportional keypoint noise: sigma = 0.05 + 0.06 kp; sigma(5.0) = 0.35, sigma(6.0) = 0.41
    # allowance over one frame: 0.1 + 2 sqrt(0.35^2 + 0.41^2) = 1.178 m > 1.0: kept
    g, stats = guard(max_rate_mps=3.0, k_sigma=2.0)
    assert kept(g, [(0, 5.0), (FRAME_NS, 6.0)]) == [True, True]
    # 1.3 m: beyond it
    g, stats = guard(max_rate_mps=3.0, k_sigma=2.0)
    assert kept(g, [(0, 5.0), (FRAME_NS, 6.3)]) == [True, False]
    assert stats.keypoint_derivative_rejected == 1


def test_off_by_default_and_reset_forgets_the_reference() -> None:
    stats = EstimatorStats()
    plain = MeasurementGuard(EstimatorConfig(), stats)
    assert kept(plain, [(0, 5.0), (FRAME_NS, 9.0)]) == [True, True]
    g, _ = guard(max_rate_mps=3.0)
    assert kept(g, [(0, 5.0)]) == [True]
    g.reset()
    assert kept(g, [(FRAME_NS, 9.0)]) == [True]


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_both_estimators_count_the_dropped_keypoints(kind: str) -> None:
    cfg = dataclasses.replace(
        EstimatorConfig(kind=kind),
        keypoint_derivative=KeypointDerivativeConfig(enabled=True, max_rate_mps=3.0),
    )
    kps = [5.0, 5.02, 7.0, 5.04, 5.06]
    used = {}
    for name, config in (("on", cfg), ("off", EstimatorConfig(kind=kind))):
        est = create(config)
        for k, kp in enumerate(kps):
            est.update(Measurement(t_ns=k * FRAME_NS, keypoint_m=kp, depth_m=5.0))
        used[name] = est.stats.keypoint_used
        rejected = est.stats.keypoint_derivative_rejected
        assert rejected == (1 if name == "on" else 0)
    assert used["on"] == used["off"] - 1


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"max_rate_mps": 0.0},
            "keypoint_derivative.max_rate_mps must be a positive number, got 0.0",
        ),
        ({"reset_s": -1.0}, "keypoint_derivative.reset_s must be a positive number, got -1.0"),
        ({"k_sigma": float("nan")}, "keypoint_derivative.k_sigma must be a number >= 0, got nan"),
    ],
)
def test_bad_settings_say_which(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}$"):
        KeypointDerivativeConfig(**kwargs)
