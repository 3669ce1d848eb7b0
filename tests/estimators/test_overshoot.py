"""The overshoot's sigma learnt from the sensors' disagreement past the start
(`depth_noise.overshoot_learn_s`, estimators/overshoot.py).

Checked by hand values of the least-squares fit, by the exact rescaling of the consider
analysis (the same as starting with the new sigma), and on seeded streams of both
estimators: a camera overshooting far beyond the prior gets a sigma that covers it, and
the keypoint it had dropped back; one that does not costs nothing.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from estimators.base import EstimatorStats, MeasurementGuard
from estimators.config import (
    ConsiderConfig,
    DepthBiasConfig,
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    KeypointCheckConfig,
    ScaleConfig,
)
from estimators.consider import ConsiderCovariance
from estimators.noise import depth_sigma_m
from estimators.overshoot import OvershootEvidence
from estimators.records import Measurement
from estimators.registry import create

Array = NDArray[np.float64]
PRIOR = 0.1


def _noise(learn_s: float = 1.0) -> DepthNoiseConfig:
    return DepthNoiseConfig(
        kind="d435i",
        overshoot_start_m=4.0,
        overshoot_sigma_per_m=PRIOR,
        overshoot_learn_s=learn_s,
    )


def _second_of(evidence: OvershootEvidence, depth_m: float, keypoint_m: float) -> None:
    """1 s of frames at 30 Hz reading `depth_m` and `keypoint_m`, other variances 0."""
    for _ in range(30):
        evidence.add(1 / 30, depth_m, keypoint_m, 0.0, 0.0)


# Band 1 (1.5-3 m past the start) of `overshoot_learn_bands_m: 1.5`: its prior (0.1 as 1 s)
# at x = 2.25 weighs W1 = 2.25^4; 1 s at x = 2 with the depth 0.6 m long adds 4 * 0.36 to
# its numerator and 16 to its denominator.
W1 = 2.25**4
BAND1_LONG = math.sqrt((W1 * PRIOR**2 + 4 * 0.36) / (W1 + 16))


def test_the_fit_by_hand() -> None:
    """Prior 0.1 as 1 s at 3 m past the start: W0 = 81, W0 sigma0^2 = 0.81. One frame of
    50 ms, the depth at 10 m and the keypoint at 8 m (x = 4 by the keypoint, r = 2), other
    variances 0.04 + 0.01, half of which a positive r carries: num 0.81 + 0.05 * 16 *
    (4 - 0.025) = 3.99, den 81 + 0.05 * 256 = 93.8."""
    evidence = OvershootEvidence(_noise())
    assert evidence.sigma_per_m == PRIOR
    evidence.add(0.05, 10.0, 8.0, 0.04, 0.01)
    assert evidence.frames == 1
    assert evidence.sigma_per_m == pytest.approx(math.sqrt(3.99 / 93.8), rel=1e-12)
    # A gap weighs at most 0.1 s: the same frame after 5 s counts twice the above.
    gap = OvershootEvidence(_noise())
    gap.add(5.0, 10.0, 8.0, 0.04, 0.01)
    assert gap.sigma_per_m == pytest.approx(math.sqrt((0.81 + 6.36) / (81 + 25.6)), rel=1e-12)
    evidence.reset()
    assert (evidence.frames, evidence.sigma_per_m) == (0, PRIOR)


def test_what_is_not_counted_and_the_floor() -> None:
    evidence = OvershootEvidence(_noise())
    evidence.add(0.033, 5.0, 3.5, 0.01, 0.01)  # the keypoint within the start
    evidence.add(None, 8.0, 6.0, 0.01, 0.01)  # a first frame: no interval
    evidence.add(0.0, 8.0, 6.0, 0.01, 0.01)
    assert evidence.frames == 0
    # Sensors that agree better than their other errors say: the prior stays the floor.
    for _ in range(300):
        evidence.add(0.033, 8.0, 8.0, 0.25, 0.04)
    # A depth shorter than the keypoint, by far: not an overshoot (a leaning torso reads
    # long on the keypoint), so it counts as agreement.
    for _ in range(300):
        evidence.add(0.033, 6.0, 8.0, 0.01, 0.01)
    assert evidence.frames == 600
    assert evidence.sigma_per_m == PRIOR
    # Off (0 s): the prior, whatever the readings.
    off = OvershootEvidence(_noise(0.0))
    off.add(0.033, 9.0, 4.0, 0.01, 0.01)
    assert (off.enabled, off.sigma_per_m) == (False, PRIOR)


def test_without_a_floor_agreement_lowers_the_sigma() -> None:
    """`overshoot_learn_floor: none`, the prior as 1 s at 3 m past the start (W0 = 81):
    1 s of frames at x = 3 whose readings agree exactly, other variances 0, weighs as much
    as the prior, so sigma^2 = 81 sigma0^2 / (81 + 81) = sigma0^2 / 2; with the floor
    `prior` the same frames leave sigma0; with `fixed` at 0.08 (above sigma0 / sqrt 2 =
    0.0707) the floor, at 0.05 the fit; 2 s of them (W = 81 + 162) give sigma0 / sqrt 3
    = 0.0577, still above 0.05."""
    noise = _noise()
    fixed = replace(noise, overshoot_learn_floor="fixed")
    evidences = [
        OvershootEvidence(noise),
        OvershootEvidence(replace(noise, overshoot_learn_floor="none")),
        OvershootEvidence(replace(fixed, overshoot_learn_floor_per_m=0.08)),
        OvershootEvidence(replace(fixed, overshoot_learn_floor_per_m=0.05)),
    ]
    for evidence in evidences:
        _second_of(evidence, 7.0, 7.0)
    assert evidences[0].sigma_per_m == PRIOR
    assert evidences[1].sigma_per_m == pytest.approx(PRIOR / math.sqrt(2.0), rel=1e-12)
    assert evidences[2].sigma_per_m == pytest.approx(0.08, rel=1e-12)
    assert evidences[3].sigma_per_m == pytest.approx(PRIOR / math.sqrt(2.0), rel=1e-12)
    _second_of(evidences[3], 7.0, 7.0)
    assert evidences[3].sigma_per_m == pytest.approx(PRIOR / math.sqrt(3.0), rel=1e-12)


def test_the_variance_band_fit_by_hand() -> None:
    """`overshoot_learn_bands_m: 1.5`, prior 0.1 as 1 s: band 1 (1.5-3 m past the start)
    has its prior at x = 2.25, W0 = 2.25^4 = 25.6289. 1 s of frames at x = 2 (the keypoint
    at 6 m) with the depth 0.6 m long, other variances 0, 30 frames of 1/30 s: num = 0.256289
    + 4 * 0.36, den = 25.6289 + 16. The other bands keep the prior, with no
    floor below it; the one slope (for the weights) sees the same frames with W0 = 81."""
    evidence = OvershootEvidence(replace(_noise(), overshoot_learn_bands_m=1.5))
    _second_of(evidence, 6.6, 6.0)
    assert evidence.band_sigma_per_m(2.9) == pytest.approx(BAND1_LONG, rel=1e-12)
    assert evidence.band_sigma_per_m(1.4) == pytest.approx(PRIOR, rel=1e-12)
    assert evidence.band_sigma_per_m(4.0) == pytest.approx(PRIOR, rel=1e-12)
    assert evidence.sigma_per_m == pytest.approx(
        math.sqrt((81 * PRIOR**2 + 4 * 0.36) / (81 + 16)), rel=1e-12
    )
    # Agreement lowers a band below the prior (no floor there), not the one slope.
    agreeing = OvershootEvidence(replace(_noise(), overshoot_learn_bands_m=1.5))
    _second_of(agreeing, 6.0, 6.0)
    assert agreeing.band_sigma_per_m(2.0) == pytest.approx(
        PRIOR * math.sqrt(W1 / (W1 + 16)), rel=1e-12
    )
    assert agreeing.sigma_per_m == PRIOR
    agreeing.reset()
    assert agreeing.band_sigma_per_m(2.0) == pytest.approx(PRIOR, rel=1e-12)


def test_a_band_grows_from_the_nearer_bands_fit() -> None:
    """`overshoot_learn_bands_grow`: the frames of `test_the_variance_band_fit_by_hand` in
    band 1 (0.6 m long at x = 2) raise every farther band to band 1's fit before it has
    readings of its own, and leave the nearer band 0 at the prior. A farther band that
    learns more keeps its own; one that sees the sensors agree stays at band 1's."""
    noise = replace(_noise(), overshoot_learn_bands_m=1.5, overshoot_learn_bands_grow=True)
    evidence = OvershootEvidence(noise)
    _second_of(evidence, 6.6, 6.0)
    band1 = BAND1_LONG
    assert evidence.band_sigma_per_m(2.9) == pytest.approx(band1, rel=1e-12)
    assert evidence.band_sigma_per_m(4.0) == pytest.approx(band1, rel=1e-12)
    assert evidence.band_sigma_per_m(9.0) == pytest.approx(band1, rel=1e-12)
    assert evidence.band_sigma_per_m(1.4) == pytest.approx(PRIOR, rel=1e-12)
    # Band 2 (3-4.5 m past, prior at x = 3.75) sees 1 s of a 2 m overshoot at x = 4.
    w2 = 3.75**4
    _second_of(evidence, 10.0, 8.0)
    band2 = math.sqrt((w2 * PRIOR**2 + 16 * 4.0) / (w2 + 256))
    assert band2 > band1
    assert evidence.band_sigma_per_m(4.0) == pytest.approx(band2, rel=1e-12)
    agreeing = OvershootEvidence(noise)
    _second_of(agreeing, 6.6, 6.0)
    _second_of(agreeing, 8.0, 8.0)
    assert agreeing.band_sigma_per_m(4.0) == pytest.approx(band1, rel=1e-12)
    # Off, the agreeing band falls below both.
    alone = OvershootEvidence(replace(noise, overshoot_learn_bands_grow=False))
    _second_of(alone, 8.0, 8.0)
    assert alone.band_sigma_per_m(4.0) == pytest.approx(PRIOR * math.sqrt(w2 / (w2 + 256)))


def test_the_weights_take_their_bands_overshoot() -> None:
    """`overshoot_learn_bands_weights`: the frames of `test_the_variance_band_fit_by_hand`
    (0.6 m long at x = 2, band 1) give a reading in band 1 and beyond (the grow rule) band
    1's fit, 0.2019, not the one slope's 0.1523; band 0 keeps the prior, which stays the
    floor where a band sees the sensors agree. Off, every reading takes the one slope."""
    noise = replace(_noise(), overshoot_learn_bands_m=1.5, overshoot_learn_bands_grow=True)
    weighed = OvershootEvidence(replace(noise, overshoot_learn_bands_weights=True))
    one_slope = OvershootEvidence(noise)
    for evidence in (weighed, one_slope):
        _second_of(evidence, 6.6, 6.0)
    slope = math.sqrt((81 * PRIOR**2 + 4 * 0.36) / (81 + 16))
    assert BAND1_LONG == pytest.approx(0.2019, abs=5e-5)
    assert slope == pytest.approx(0.1523, abs=5e-5)
    for past in (2.9, 4.0, 9.0):
        assert weighed.weight_sigma_per_m(past) == pytest.approx(BAND1_LONG, rel=1e-12)
        assert one_slope.weight_sigma_per_m(past) == pytest.approx(slope, rel=1e-12)
    assert weighed.weight_sigma_per_m(1.4) == pytest.approx(PRIOR, rel=1e-12)
    assert weighed.weight_sigma_per_m(-1.0) == weighed.sigma_per_m  # within the start
    agreeing = OvershootEvidence(replace(noise, overshoot_learn_bands_weights=True))
    _second_of(agreeing, 6.0, 6.0)
    assert agreeing.band_sigma_per_m(2.0) < PRIOR
    assert agreeing.weight_sigma_per_m(2.0) == PRIOR


def test_a_depth_reading_is_weighed_with_its_bands_overshoot() -> None:
    """The guard gives a depth reading 8.5 m long by 1.5 m at x = 4.5 (band 3) after 1 s of
    band 1's 0.6 m at x = 2: its sigma is the sensor's with band 1's fit (the grow rule)
    times 4.5 m in quadrature, and the consider analysis takes that share out as shared."""
    base = EstimatorConfig(
        depth_noise=replace(_noise(), overshoot_learn_bands_m=1.5, overshoot_learn_bands_grow=True),
        keypoint_check=KeypointCheckConfig(enabled=False),
        scale=ScaleConfig(enabled=False),
        consider=ConsiderConfig(enabled=True),
        ekf=EkfConfig(variant="keypoint_measurement"),
    )
    weighed = replace(
        base, depth_noise=replace(base.depth_noise, overshoot_learn_bands_weights=True)
    )
    sigmas = []
    for config in (base, weighed):
        guard = MeasurementGuard(config, EstimatorStats())
        for k in range(31):
            t_ns = round(k / 30 * 1e9)
            guard.admit(t_ns)
            last = guard.readings(Measurement(t_ns=t_ns, depth_m=6.6, keypoint_m=6.0))
        guard.admit(round(31 / 30 * 1e9))
        band = guard.overshoot.band_sigma_per_m(4.5)
        slope = guard.overshoot.sigma_per_m
        r = guard.readings(Measurement(t_ns=round(31 / 30 * 1e9), depth_m=8.5, keypoint_m=8.4))
        assert r.depth_sigma_m is not None and last.depth_sigma_m is not None
        sensor = depth_sigma_m(config.depth_noise, 8.5, None)
        per_m = band if config is weighed else slope
        assert guard.depth_overshoot_sigma_per_m == per_m
        assert r.depth_sigma_m == pytest.approx(math.hypot(sensor, per_m * 4.5), rel=1e-12)
        consider = ConsiderCovariance(4, (0.0, PRIOR, 0.0))
        consider.set_frame(0.0, 0.0, slope, guard.depth_overshoot_sigma_per_m)
        white = consider.depth_white_variance(config, 8.5, r.depth_sigma_m, 1.0)
        assert white == pytest.approx(sensor**2 / r.depth_sigma_m**2, rel=1e-12)
        sigmas.append(r.depth_sigma_m)
    assert band > slope > PRIOR
    assert sigmas[1] > sigmas[0]


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_the_estimators_give_the_consider_analysis_the_readings_overshoot(kind: str) -> None:
    """With `overshoot_learn_bands_weights`, each frame the estimator hands its consider
    analysis the overshoot sigma per metre its guard gave the depth reading (the band's),
    not the one slope: after 1 s at 6 m with the depth 0.6 m long, a reading at 8.5 m."""
    config = EstimatorConfig(
        kind=kind,
        depth_noise=replace(
            _noise(),
            overshoot_learn_bands_m=1.5,
            overshoot_learn_bands_grow=True,
            overshoot_learn_bands_weights=True,
        ),
        keypoint_check=KeypointCheckConfig(enabled=False),
        scale=ScaleConfig(enabled=False),
        consider=ConsiderConfig(enabled=True),
        ekf=EkfConfig(variant="keypoint_measurement"),
    )
    estimator = create(config)
    for k in range(31):
        estimator.update(Measurement(t_ns=round(k / 30 * 1e9), depth_m=6.6, keypoint_m=6.0))
    estimator.update(Measurement(t_ns=round(31 / 30 * 1e9), depth_m=8.5, keypoint_m=8.4))
    guard, consider = estimator._guard, estimator._consider  # type: ignore[attr-defined]
    assert guard.depth_overshoot_sigma_per_m > guard.overshoot_sigma_per_m > PRIOR
    assert consider.depth_sigma_per_m == guard.depth_overshoot_sigma_per_m


def test_only_a_band_that_has_seen_enough_bounds_the_farther_ones() -> None:
    """`overshoot_learn_bands_grow_from: seen`: band 1's 1 s of readings at x = 2 weigh 16
    against its prior's W1 = 25.63, short of the prior (16 < 25.63): band 2 keeps its own
    prior. After 2 s (32 >= 25.63) band 1's fit bounds it: sqrt((W1 0.01 + 2 * 4 * 0.36) /
    (W1 + 32))."""
    noise = replace(
        _noise(),
        overshoot_learn_bands_m=1.5,
        overshoot_learn_bands_grow=True,
        overshoot_learn_bands_grow_from="seen",
    )
    evidence = OvershootEvidence(noise)
    _second_of(evidence, 6.6, 6.0)
    assert evidence.band_sigma_per_m(2.9) == pytest.approx(BAND1_LONG, rel=1e-12)
    assert evidence.band_sigma_per_m(4.0) == pytest.approx(PRIOR, rel=1e-12)
    _second_of(evidence, 6.6, 6.0)
    band1 = math.sqrt((W1 * PRIOR**2 + 2 * 4 * 0.36) / (W1 + 32))
    assert evidence.band_sigma_per_m(2.9) == pytest.approx(band1, rel=1e-12)
    assert evidence.band_sigma_per_m(4.0) == pytest.approx(band1, rel=1e-12)
    with pytest.raises(ValueError, match="overshoot_learn_bands_grow_from needs"):
        replace(noise, overshoot_learn_bands_grow=False)


@settings(max_examples=60, deadline=None)
@given(
    frames=st.lists(
        st.tuples(st.floats(4.0, 12.0), st.floats(-2.0, 4.0), st.floats(0.0, 0.5)),
        min_size=1,
        max_size=40,
    ),
    past=st.floats(0.01, 9.0),
)
def test_no_band_falls_below_a_nearer_bands_fit(
    frames: list[tuple[float, float, float]], past: float
) -> None:
    """For any readings: with `overshoot_learn_bands_grow` a band's sigma is the largest of
    its own fit (the same as without) and the fit of every nearer band that has readings (a
    nearer band without any, at its prior, says nothing about this one)."""
    noise = replace(_noise(), overshoot_learn_bands_m=1.5, overshoot_learn_weights="information")
    grows = OvershootEvidence(replace(noise, overshoot_learn_bands_grow=True))
    alone = OvershootEvidence(noise)
    for keypoint_m, long_m, var in frames:
        for evidence in (grows, alone):
            evidence.add(1 / 30, keypoint_m + long_m, keypoint_m, var, 0.01)
    nearer = [alone.band_sigma_per_m(1.5 * i + 0.75) for i in range(int(past // 1.5))]
    own = alone.band_sigma_per_m(past)
    seen = {int((keypoint_m - 4.0) // 1.5) for keypoint_m, _, _ in frames if keypoint_m > 4.0}
    visited = [s for i, s in enumerate(nearer) if i in seen]
    assert grows.band_sigma_per_m(past) == pytest.approx(max([own, *visited]), rel=1e-12)


def test_the_information_weights_by_hand() -> None:
    """`overshoot_learn_weights: information`, prior 0.1 as 1 s of frames with no other
    error: W0 = 1 / 0.1^4 = 1e4, W0 sigma0^2 = 100. The frame of `test_the_fit_by_hand`
    (50 ms, x = 4, r = 2, other variances 0.05) weighs 0.05 / (0.05 + 0.01 * 16)^2 =
    1.1338: num 100 + 1.1338 * 16 * 3.975, den 1e4 + 1.1338 * 256. A keypoint whose
    untaught scale adds 0.64 m^2 weighs 0.05 / (0.69 + 0.16)^2 = 0.069, 16x less."""
    noise = replace(_noise(), overshoot_learn_weights="information")
    evidence = OvershootEvidence(noise)
    evidence.add(0.05, 10.0, 8.0, 0.04, 0.01)
    w = 0.05 / 0.21**2
    expected = math.sqrt((100 + w * 16 * 3.975) / (1e4 + w * 256))
    assert evidence.sigma_per_m == pytest.approx(expected, rel=1e-12)
    untaught = OvershootEvidence(noise)
    untaught.add(0.05, 10.0, 8.0, 0.68, 0.01)
    w = 0.05 / 0.85**2
    expected = math.sqrt((100 + w * 16 * (4 - 0.345)) / (1e4 + w * 256))
    assert untaught.sigma_per_m == pytest.approx(expected, rel=1e-12)
    # Bands: every band's prior is the same W0.
    banded = OvershootEvidence(replace(noise, overshoot_learn_bands_m=1.5))
    banded.add(0.05, 10.0, 8.0, 0.04, 0.01)
    assert banded.band_sigma_per_m(3.5) == pytest.approx(
        math.sqrt((100 + 0.05 / 0.21**2 * 16 * 3.975) / (1e4 + 0.05 / 0.21**2 * 256)), rel=1e-12
    )
    assert banded.band_sigma_per_m(0.5) == pytest.approx(PRIOR, rel=1e-12)


def test_a_linear_overshoot_is_found() -> None:
    """10 s at 5-9 m of a camera reading 0.4 m per metre long past 4 m, the keypoint with 5%
    white noise: the fit finds 0.35 (the prior's second of 0.1 and the keypoint's noise in
    x pull it down by about 5% each)."""
    rng = np.random.default_rng(3)
    evidence = OvershootEvidence(_noise())
    for k in range(300):
        p = 7.0 + 2.0 * math.sin(k / 30.0)
        kp_sigma, d_sigma = 0.05 * p, 0.1
        d = p + 0.4 * (p - 4.0) + rng.normal(0.0, d_sigma)
        evidence.add(1 / 30, d, p + rng.normal(0.0, kp_sigma), kp_sigma**2, d_sigma**2)
    assert 0.33 <= evidence.sigma_per_m <= 0.41, evidence.sigma_per_m


def test_the_config_refuses_what_cannot_work() -> None:
    with pytest.raises(
        ValueError,
        match=re.escape("depth_noise.overshoot_learn_bands_m needs overshoot_learn_s > 0"),
    ):
        DepthNoiseConfig(overshoot_sigma_per_m=0.1, overshoot_learn_bands_m=1.5)
    with pytest.raises(
        ValueError,
        match=re.escape("depth_noise.overshoot_learn_bands_grow needs overshoot_learn_bands_m > 0"),
    ):
        DepthNoiseConfig(
            overshoot_sigma_per_m=0.1, overshoot_learn_s=1.0, overshoot_learn_bands_grow=True
        )
    with pytest.raises(
        ValueError,
        match=re.escape(
            "depth_noise.overshoot_learn_bands_weights needs overshoot_learn_bands_m > 0"
        ),
    ):
        DepthNoiseConfig(
            overshoot_sigma_per_m=0.1, overshoot_learn_s=1.0, overshoot_learn_bands_weights=True
        )
    with pytest.raises(
        ValueError,
        match=re.escape(
            "depth_noise.overshoot_learn_s needs overshoot_sigma_per_m > 0 (the prior it "
            "starts from), got 0.0"
        ),
    ):
        DepthNoiseConfig(overshoot_learn_s=1.0)
    with pytest.raises(
        ValueError, match=re.escape("depth_noise.overshoot_learn_s must be a number >= 0")
    ):
        DepthNoiseConfig(overshoot_sigma_per_m=0.1, overshoot_learn_s=math.nan)
    with pytest.raises(
        ValueError,
        match=re.escape(
            "depth_noise.overshoot_learn_s needs depth_bias off (with it the state "
            "estimates the overshoot)"
        ),
    ):
        EstimatorConfig(depth_noise=_noise(), depth_bias=DepthBiasConfig(enabled=True))


@pytest.mark.parametrize("dim", [2, 4])
def test_a_new_sigma_is_as_if_it_had_been_there_from_the_start(dim: int) -> None:
    """The analysis run with b's sigma 0.1 and set to 0.35 after ten steps equals the one
    run with 0.35 throughout, for the same gains (random steps and readings)."""
    rng = np.random.default_rng(dim)
    late = ConsiderCovariance(dim, (0.1, PRIOR, 1.0), 0.5)
    early = ConsiderCovariance(dim, (0.1, 0.35, 1.0), 0.5)
    A0 = rng.normal(size=(dim, dim))
    P0 = A0 @ A0.T + np.eye(dim)
    m0 = rng.normal(size=3)
    late.start(P0, m0)
    early.start(P0, m0)
    P = P0.copy()
    for _ in range(10):
        F = np.eye(dim) + 0.1 * rng.normal(size=(dim, dim))
        B = rng.normal(size=(dim, dim))
        Q = 0.01 * (B @ B.T)
        P = F @ P @ F.T + Q
        late.predict(F, Q, 0.05)
        early.predict(F, Q, 0.05)
        h, m = rng.normal(size=dim), rng.normal(size=3)
        early.correct(P, h, 0.2, 0.1, m)  # the same gain: P is the filter's, not the analysis's
        P = np.array(late.correct(P, h, 0.2, 0.1, m))
    late.set_overshoot_sigma(0.35)
    (E_late, C_late), (E_early, C_early) = late.covariance, early.covariance
    np.testing.assert_allclose(E_late, E_early, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(C_late, C_early, rtol=1e-12, atol=1e-14)
    assert late.sigmas == early.sigmas
    # Not considered (sigma 0): nothing to rescale.
    off = ConsiderCovariance(dim, (0.1, 0.0, 0.0))
    off.start(P0)
    off.set_overshoot_sigma(0.35)
    assert off.sigmas == (0.1, 0.0, 0.0)


def _config(kind: str, learn_s: float) -> EstimatorConfig:
    """default.yaml's kind of estimator: the keypoint check, the consider analysis, the
    EKF as keypoint_measurement, the person's scale off (its prior sigma 0.1 considered)."""
    return EstimatorConfig(
        kind=kind,
        depth_noise=_noise(learn_s),
        keypoint_check=KeypointCheckConfig(enabled=True),
        consider=ConsiderConfig(enabled=True),
        ekf=EkfConfig(variant="keypoint_measurement"),
        scale=ScaleConfig(enabled=False),
    )


def _stream(overshoot_per_m: float, trials: int, seconds: float, kind: str, learn_s: float):  # type: ignore[no-untyped-def]
    """(errors, variances, keypoints used, distances) over the last 2 s of `trials` seeded
    streams of a person walking between 5 and 9 m, the camera reading `overshoot_per_m`
    per metre long past 4 m, the keypoint with 5% white noise and a person 3% larger than
    assumed."""
    rng = np.random.default_rng(11)
    errors, variances, used, distances = [], [], 0, []
    frames = round(seconds * 30)
    for _ in range(trials):
        estimator = create(_config(kind, learn_s))
        phase = rng.uniform(0.0, 2.0 * math.pi)
        for k in range(frames):
            t = k / 30.0
            p = 7.0 + 2.0 * math.sin(0.4 * t + phase)
            d_sigma = 0.02 + p * p * 0.08 / (645.0 * 0.05)
            estimate = estimator.update(
                Measurement(
                    t_ns=round(t * 1e9),
                    depth_m=p + overshoot_per_m * (p - 4.0) + rng.normal(0.0, d_sigma),
                    keypoint_m=p / 1.03 * (1.0 + rng.normal(0.0, 0.05)),
                )
            )
            distances.append(estimate.distance_m)
            if k >= frames - 60:
                errors.append(estimate.distance_m - p)
                variances.append(estimate.variance_m2)
                used += estimate.keypoint_used
    return np.array(errors), np.array(variances), used, np.array(distances)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_camera_overshooting_past_the_prior_is_covered(kind: str) -> None:
    """0.5 m per metre past 4 m (2.5 m long at 9 m; the prior says 0.1): with the prior
    alone the keypoint check drops the keypoint, the estimate follows the depth and its
    variance promises a tenth of the error (NEES far above 1); learnt, the sigma covers the
    overshoot, the keypoint comes back and the error falls."""
    fixed_err, fixed_var, fixed_used, _ = _stream(0.5, 12, 20.0, kind, 0.0)
    learnt_err, learnt_var, learnt_used, _ = _stream(0.5, 12, 20.0, kind, 1.0)
    fixed_nees = float(np.mean(fixed_err**2 / fixed_var))
    learnt_nees = float(np.mean(learnt_err**2 / learnt_var))
    assert fixed_nees > 5.0, fixed_nees
    assert learnt_nees < 2.0, learnt_nees
    assert learnt_used > 2 * fixed_used
    rmse = [float(np.sqrt(np.mean(e**2))) for e in (fixed_err, learnt_err)]
    assert rmse[1] < 0.7 * rmse[0], rmse


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_an_unbiased_camera_keeps_the_prior(kind: str) -> None:
    """No overshoot: the disagreement is what the other errors explain and the estimates
    are those without learning to well under a millimetre. Not exactly: the person is 3%
    larger than assumed and never within the scale's teaching range, so the keypoint reads
    3% short, which the one-sided fit cannot tell from a depth reading long; the scale's
    prior (6%) explains most of it, a few noisy frames lift the sigma just past its floor."""
    *_, fixed = _stream(0.0, 3, 10.0, kind, 0.0)
    *_, learnt = _stream(0.0, 3, 10.0, kind, 1.0)
    np.testing.assert_allclose(learnt, fixed, rtol=0.0, atol=5e-4)
    assert not np.array_equal(learnt, fixed)  # the fit did run on these frames
