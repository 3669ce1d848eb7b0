"""A torso tilted towards the camera read from its shoulder width (`keypoint_check.on_tilt:
shoulders`, estimators/shoulders.py): hand-worked values."""

from __future__ import annotations

import dataclasses
import math

import pytest

from estimators.base import EstimatorStats, MeasurementGuard, Readings, after_gate
from estimators.config import (
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    KeypointCheckConfig,
    KeypointNoiseConfig,
    ScaleConfig,
)
from estimators.records import Measurement
from estimators.registry import create
from estimators.shoulders import ShoulderRatio

TENTH_S_NS = 100_000_000
SIGMA_KP = 0.2  # constant keypoint sigma, m


def check(**changes: object) -> KeypointCheckConfig:
    base = KeypointCheckConfig(
        enabled=True,
        max_width_ratio=1.0,
        on_tilt="shoulders",
        upright_width_ratio=0.9,
        shoulder_frames=4,
        shoulder_min_frames=3,
        shoulder_relative_sigma=0.1,
    )
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]


def test_the_ratio_is_the_median_of_the_last_upright_frames() -> None:
    ratio = ShoulderRatio(check())
    for width in (60.0, 70.0):
        ratio.observe(1, 100.0, width)
    assert ratio.ratio is None  # 2 upright frames, 3 needed
    assert ratio.keypoint_m(1, 8.0, 40.0, 60.0) is None
    ratio.observe(1, 100.0, 95.0)  # 0.95 > 0.9: tilted, not learnt from
    assert ratio.ratio is None
    ratio.observe(1, 100.0, 80.0)
    assert ratio.ratio == pytest.approx(0.70)  # median of 0.6, 0.7, 0.8
    ratio.observe(1, 100.0, 90.0)  # exactly 0.9: upright
    assert ratio.ratio == pytest.approx(0.75)  # median of 0.6, 0.7, 0.8, 0.9
    ratio.observe(1, 50.0, 45.0)  # the fifth pushes 0.6 out (4 kept)
    assert ratio.ratio == pytest.approx(0.85)  # median of 0.7, 0.8, 0.9, 0.9
    # kp r sh / width: 8 m * 0.85 * 40 px / 60 px = 4.5333 m
    assert ratio.keypoint_m(1, 8.0, 40.0, 60.0) == pytest.approx(8.0 * 0.85 * 40.0 / 60.0)
    # Another person's ratio is not theirs; a length that is no positive number reads none.
    assert ratio.keypoint_m(2, 8.0, 40.0, 60.0) is None
    assert ratio.keypoint_m(1, 8.0, 40.0, 0.0) is None
    assert ratio.keypoint_m(1, 8.0, -40.0, 60.0) is None


def test_another_person_forgets_the_ratio() -> None:
    ratio = ShoulderRatio(check())
    for _ in range(3):
        ratio.observe(1, 100.0, 60.0)
    assert ratio.ratio == pytest.approx(0.6)
    ratio.observe(2, 100.0, 80.0)
    assert ratio.ratio is None
    ratio.observe(2, 100.0, 80.0)
    ratio.observe(2, 100.0, 80.0)
    assert ratio.ratio == pytest.approx(0.8)
    ratio.reset()
    assert ratio.ratio is None


def guard(on_tilt: str = "shoulders") -> tuple[MeasurementGuard, EstimatorStats]:
    config = EstimatorConfig(
        depth_noise=DepthNoiseConfig(kind="paper"),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=check(on_tilt=on_tilt),
    )
    stats = EstimatorStats()
    return MeasurementGuard(config, stats), stats


def body(k: int, keypoint_m: float, sh_px: float, width_px: float) -> Measurement:
    return Measurement(
        t_ns=k * TENTH_S_NS,
        keypoint_m=keypoint_m,
        sh_px=sh_px,
        shoulder_width_px=width_px,
        track_id=7,
    )


def test_a_tilted_torso_reads_from_its_shoulders() -> None:
    g, stats = guard()
    # Upright at 6 m: 100 px S-H, 70 px shoulders (r = 0.7), three frames.
    for k in range(3):
        assert g.readings(body(k, 6.0, 100.0, 70.0)).keypoint_m == 6.0
    # Lying down head first at 6 m: the S-H line shortens to 34 px, so the pinhole model
    # reads 6 * 100 / 34 = 17.65 m; the shoulders still span 70 px.
    r = g.readings(body(3, 6.0 * 100.0 / 34.0, 34.0, 70.0))
    assert r.keypoint_m == pytest.approx(6.0)  # 17.647 * 0.7 * 34 / 70
    # sigma: the constant 0.2 m with 10% of 6 m, sqrt(0.2^2 + 0.6^2) = 0.6325 m
    assert r.keypoint_sigma_m == pytest.approx(math.hypot(0.2, 0.6))
    assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (1, 0)


def test_a_shoulder_reading_never_teaches_the_scale() -> None:
    """Even with a trusted depth that agrees with it (and the scale's own tilt test off):
    the shoulder reading is calibrated by the scale, it does not teach it."""
    g, _ = guard()
    for k in range(3):
        r = g.readings(dataclasses.replace(body(k, 6.0, 100.0, 70.0), depth_m=6.0))
    assert r.teaches is True  # the third depth agrees with the two before it: trusted
    lying = dataclasses.replace(body(3, 6.0 * 100.0 / 34.0, 34.0, 70.0), depth_m=6.0)
    r = g.readings(lying)
    assert r.keypoint_m == pytest.approx(6.0) and r.depth_m == 6.0
    assert r.teaches is False


def test_before_a_ratio_is_learnt_or_with_drop_a_tilted_keypoint_goes() -> None:
    g, stats = guard()
    g.readings(body(0, 6.0, 100.0, 70.0))
    assert g.readings(body(1, 17.6, 34.0, 70.0)) == Readings(None, None, None, None, False)
    assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (0, 1)
    g, stats = guard(on_tilt="drop")
    for k in range(3):
        g.readings(body(k, 6.0, 100.0, 70.0))
    assert g.readings(body(3, 17.6, 34.0, 70.0)).keypoint_m is None
    assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (0, 1)


def test_unless_depth_the_shoulders_stand_in_only_without_a_trusted_depth() -> None:
    """`shoulders_unless_depth`: a tilted frame whose depth agrees with its history drops
    the keypoint (as `drop`); one without depth, or with a depth the history does not
    vouch for, reads the shoulders."""
    g, stats = guard(on_tilt="shoulders_unless_depth")
    for k in range(3):
        m = dataclasses.replace(body(k, 6.0, 100.0, 70.0), depth_m=6.0)
        assert g.readings(m).keypoint_m == 6.0
    lying = body(3, 6.0 * 100.0 / 34.0, 34.0, 70.0)
    # 6.0 m agrees with the three kept readings: trusted, so the tilted keypoint goes.
    r = g.readings(dataclasses.replace(lying, depth_m=6.0))
    assert (r.keypoint_m, r.depth_m) == (None, 6.0)
    assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (0, 1)
    # No depth: the shoulders (within hold_s the trusted 6.0 m judges them, and agrees).
    r = g.readings(dataclasses.replace(lying, t_ns=4 * TENTH_S_NS))
    assert r.keypoint_m == pytest.approx(6.0) and r.depth_m is None
    # A depth of 3.0 m that none of the kept readings agrees with (a reflection): not
    # trusted, the shoulders stay.
    r = g.readings(dataclasses.replace(lying, t_ns=5 * TENTH_S_NS, depth_m=3.0))
    assert r.keypoint_m == pytest.approx(6.0) and r.depth_m == 3.0
    assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (2, 1)


def test_standing_by_the_shoulders_take_a_gated_depths_place() -> None:
    """`shoulders_standby`: a tilted frame whose depth the history vouches for drops the
    keypoint as `shoulders_unless_depth` does, but keeps the shoulder reading by; once the
    gate has rejected that depth, `after_gate` makes it the frame's keypoint (counted)."""
    g, stats = guard(on_tilt="shoulders_standby")
    for k in range(3):
        g.readings(dataclasses.replace(body(k, 6.0, 100.0, 70.0), depth_m=6.0))
    lying = dataclasses.replace(body(3, 6.0 * 100.0 / 34.0, 34.0, 70.0), depth_m=6.0)
    r = g.readings(lying)
    assert (r.keypoint_m, r.depth_m) == (None, 6.0)
    assert r.standby_keypoint_m == pytest.approx(6.0)  # 17.647 * 0.7 * 34 / 70
    assert r.standby_keypoint_sigma_m == pytest.approx(math.hypot(0.2, 0.6))
    assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (0, 1)
    assert after_gate(r, False) is r  # the gate took the depth: nothing stands in
    gated = after_gate(r, True)
    assert gated.keypoint_m == pytest.approx(6.0) and gated.depth_m == 6.0
    assert gated.keypoint_sigma_m == pytest.approx(math.hypot(0.2, 0.6))
    assert not gated.teaches
    # `shoulders_unless_depth` keeps nothing by.
    g, stats = guard(on_tilt="shoulders_unless_depth")
    for k in range(3):
        g.readings(dataclasses.replace(body(k, 6.0, 100.0, 70.0), depth_m=6.0))
    r = g.readings(lying)
    assert r.standby_keypoint_m is None and after_gate(r, True) is r


@pytest.mark.parametrize("on_tilt", ["shoulders_unless_depth", "shoulders_standby"])
def test_with_a_taught_scale_the_shoulders_stand_beside_a_trusted_depth(on_tilt: str) -> None:
    """`shoulders_taught_sigma` 0.05: a scale known to sigma 0.05 or better keeps the
    shoulder reading next to a trusted depth; a wider one (0.051), no estimated scale, or
    the option off (0) drops it for that depth, as before."""
    config = EstimatorConfig(
        depth_noise=DepthNoiseConfig(kind="paper"),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=check(on_tilt=on_tilt, shoulders_taught_sigma=0.05),
    )
    lying = dataclasses.replace(body(3, 6.0 * 100.0 / 34.0, 34.0, 70.0), depth_m=6.0)
    for scale, kept in (((1.0, 0.05), True), ((1.0, 0.051), False), (None, False)):
        stats = EstimatorStats()
        g = MeasurementGuard(config, stats)
        for k in range(3):
            g.readings(dataclasses.replace(body(k, 6.0, 100.0, 70.0), depth_m=6.0), scale)
        r = g.readings(lying, scale)
        assert r.depth_m == 6.0
        if kept:
            assert r.keypoint_m == pytest.approx(6.0) and not r.teaches
            assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (1, 0)
        else:
            assert r.keypoint_m is None
            assert (stats.keypoint_from_shoulders, stats.keypoint_foreshortened) == (0, 1)
    g, stats = guard(on_tilt=on_tilt)  # shoulders_taught_sigma 0: off
    for k in range(3):
        g.readings(dataclasses.replace(body(k, 6.0, 100.0, 70.0), depth_m=6.0), (1.0, 0.01))
    assert g.readings(lying, (1.0, 0.01)).keypoint_m is None


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
@pytest.mark.parametrize("on_tilt", ["shoulders_unless_depth", "shoulders_standby"])
def test_a_gated_depth_on_a_tilted_frame_leaves_the_shoulders(kind: str, on_tilt: str) -> None:
    """Upright at 6 m with depth 6 m for 0.5 s, then lying with a depth of 5.2 m: the
    history (readings 0.1-0.3 s old allow 6 m/s) vouches for it, the gate (0.8 m off: beyond 3
    innovation sigmas) rejects it. Unless standing by, the frame has no reading.
    The EKF as default.yaml runs it (`keypoint_measurement`: the keypoint after the gate)."""
    config = EstimatorConfig(
        kind=kind,  # type: ignore[arg-type]
        ekf=EkfConfig(variant="keypoint_measurement"),
        depth_noise=DepthNoiseConfig(kind="paper"),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=check(on_tilt=on_tilt),
    )
    estimator = create(config)
    step_ns = 50_000_000
    for k in range(10):
        m = dataclasses.replace(body(k, 6.0, 100.0, 70.0), t_ns=k * step_ns, depth_m=6.0)
        assert estimator.update(m).depth_used
    lying = body(10, 6.0 * 100.0 / 34.0, 34.0, 70.0)
    estimate = estimator.update(dataclasses.replace(lying, t_ns=10 * step_ns, depth_m=5.2))
    standby = on_tilt == "shoulders_standby"
    assert estimate.depth_gated and not estimate.depth_used
    assert estimate.keypoint_used is standby
    assert estimator.stats.keypoint_standby_used == int(standby)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_jump_restart_starts_from_the_depth_not_beside_its_standby(kind: str) -> None:
    """The standby shoulder reading (5.0 m) agrees with the gated depth (5.0 m) and not with
    the prediction (6 m): with `restart_after` 1 the jump watch restarts the track, from the
    depth alone, as for any frame whose keypoint was dropped for that depth."""
    config = EstimatorConfig(
        kind=kind,  # type: ignore[arg-type]
        ekf=EkfConfig(variant="keypoint_measurement"),
        gate=GateConfig(chi2_threshold=1.0, restart_after=1),
        depth_noise=DepthNoiseConfig(kind="paper"),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=check(on_tilt="shoulders_standby"),
    )
    estimator = create(config)
    step_ns = 50_000_000
    for k in range(10):
        m = dataclasses.replace(body(k, 6.0, 100.0, 70.0), t_ns=k * step_ns, depth_m=6.0)
        estimator.update(m)
    # 14.706 * 0.7 * 34 / 70 = 5.0 m from the shoulders.
    lying = body(10, 5.0 * 70.0 / (0.7 * 34.0), 34.0, 70.0)
    estimate = estimator.update(dataclasses.replace(lying, t_ns=10 * step_ns, depth_m=5.0))
    assert estimator.stats.jump_restarts == 1
    assert estimate.depth_used and not estimate.keypoint_used
    assert estimate.distance_m == pytest.approx(5.0)
    assert estimator.stats.keypoint_standby_used == 0


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_new_person_is_not_read_with_the_last_ones_ratio(kind: str) -> None:
    """A lost track (`forget_track`) keeps the ratio for the same track id (the person
    back); another track id, tilted from its first frame, gets no shoulder reading until
    its own upright frames teach one; `reset` forgets it."""
    config = EstimatorConfig(
        kind=kind,  # type: ignore[arg-type]
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=check(),
    )
    estimator = create(config)
    step_ns = 50_000_000
    for k in range(3):
        estimator.update(dataclasses.replace(body(k, 6.0, 100.0, 70.0), t_ns=k * step_ns))
    estimator.forget_track()  # type: ignore[attr-defined]
    lying = body(3, 6.0 * 100.0 / 34.0, 34.0, 70.0)
    assert estimator.update(dataclasses.replace(lying, t_ns=3 * step_ns)).keypoint_used
    other = dataclasses.replace(lying, t_ns=4 * step_ns, track_id=8)
    assert not estimator.update(other).keypoint_used
    assert estimator.stats.keypoint_from_shoulders == 1
    assert estimator.stats.keypoint_foreshortened == 1
    estimator.reset()
    assert not estimator.update(dataclasses.replace(lying, t_ns=5 * step_ns)).keypoint_used


def test_a_taught_sigma_the_prior_already_meets_is_refused() -> None:
    with pytest.raises(
        ValueError,
        match=r"keypoint_check.shoulders_taught_sigma \(0.1\) must be below scale.initial_sigma "
        r"\(0.1\): the scale's prior alone would count as taught",
    ):
        EstimatorConfig(
            keypoint_check=check(shoulders_taught_sigma=0.1),
            scale=ScaleConfig(enabled=True, initial_sigma=0.1),
        )
    EstimatorConfig(keypoint_check=check(shoulders_taught_sigma=0.1))  # no scale: allowed


def test_no_ratio_could_be_learnt_is_refused() -> None:
    with pytest.raises(
        ValueError, match=r"shoulder_min_frames \(5\) must be at most shoulder_frames \(4\)"
    ):
        check(shoulder_min_frames=5)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_both_estimators_follow_a_person_lying_down(kind: str) -> None:
    """Upright at 6 m for 1 s, then lying for 1 s: the estimate stays on the shoulder
    reading (6 m), where with `drop` it would have no keypoint at all."""
    config = EstimatorConfig(
        kind=kind,  # type: ignore[arg-type]
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=check(),
    )
    estimator = create(config)
    estimate = None
    for k in range(20):
        lying = k >= 10
        sh = 34.0 if lying else 100.0
        m = dataclasses.replace(body(k, 6.0 * 100.0 / sh, sh, 70.0), t_ns=k * 50_000_000)
        estimate = estimator.update(m)
        assert estimate.keypoint_used
    assert estimate is not None
    assert estimate.distance_m == pytest.approx(6.0, abs=1e-6)
    assert estimator.stats.keypoint_from_shoulders == 10
