"""Hostile but well-formed input: extreme readings, sigmas and ego velocities, bad stamps,
long gaps and NaN stretches, through every registered estimator, plain and with the person
scale and the ego input on. Nothing may raise; every input row gets one output row; an
initialised estimate is a finite, non-negative distance with a finite, positive variance;
and two seconds of ordinary readings afterwards bring the estimate back to them.
"""

from __future__ import annotations

import dataclasses
import math
import os

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from cbgraph.config import load_config
from estimators.base import MAX_EGO_MPS, MAX_READING_M, MAX_SIGMA_M, MIN_SIGMA_M
from estimators.config import EstimatorConfig
from estimators.records import Estimate, Measurement
from estimators.registry import REGISTRY, create

FRAME_NS = 33_333_333  # 30 Hz

# Values a buggy front end, a corrupt file or an arithmetic accident can produce.
EXTREME = [math.nan, math.inf, -math.inf, 0.0, -0.0, -3.0, 1e-300, 1e-160, 1e-12, 1e6, 1e154, 1e300]
readings = st.one_of(
    st.none(),
    st.sampled_from([*EXTREME, 0.011, 0.999 * MAX_READING_M, 2 * MAX_READING_M]),
    st.floats(0.3, 15.0),
    st.floats(15.0, MAX_READING_M),  # plausible numbers, absurd for a person
)
sigmas = st.one_of(
    st.none(),
    st.sampled_from(EXTREME),
    st.floats(1e-3, 2.0),
    st.floats(1e-200, 1e-100),
    st.floats(1e100, 1e300),
)
egos = st.one_of(
    st.none(),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e6, -1e6, 1e300, -1e300, 2 * MAX_EGO_MPS]),
    st.floats(-6.0, 6.0),
)
# Intervals to the previous stamp: ordinary, duplicate, backwards, long gaps (a person lost
# for seconds, a recording paused for hours).
steps_ns = st.one_of(
    st.just(FRAME_NS),
    st.sampled_from([0, -FRAME_NS, -(10**10), 10**9, 10 * 10**9, 3600 * 10**9, 1]),
    st.integers(1, 2 * 10**9),
)


@st.composite
def streams(draw: st.DrawFn) -> list[Measurement]:
    n = draw(st.integers(1, 60))
    t_ns = 10**12
    out: list[Measurement] = []
    nan_stretch = draw(st.booleans())
    for i in range(n):
        t_ns += draw(steps_ns)
        blank = nan_stretch and n // 3 <= i < 2 * n // 3
        out.append(
            Measurement(
                t_ns=t_ns,
                keypoint_m=math.nan if blank else draw(readings),
                keypoint_sigma_m=draw(sigmas),
                depth_m=math.nan if blank else draw(readings),
                depth_sigma_m=draw(sigmas),
                ego_velocity_mps=draw(egos),
                track_id=draw(st.sampled_from([None, 1, 1, 1, 2])),
            )
        )
    return out


def _config(kind: str, extended: bool) -> EstimatorConfig:
    """default.yaml's estimator (its guards on), bad stamps dropped rather than raised so
    that every row gets an answer; `extended`: the person scale and the ego input too."""
    base = load_config("default").estimator
    config = dataclasses.replace(base, kind=kind, on_bad_stamp="drop")
    if extended:
        config = dataclasses.replace(
            config,
            use_ego_velocity=True,
            scale=dataclasses.replace(config.scale, enabled=True),
            ekf=dataclasses.replace(config.ekf, variant="keypoint_measurement"),
        )
    return config


def _check(e: Estimate, m: Measurement) -> None:
    assert e.t_ns == m.t_ns
    if not e.initialized:
        assert math.isnan(e.distance_m)  # no number rather than an invented one
        return
    assert math.isfinite(e.distance_m) and e.distance_m >= 0.0, e
    assert math.isfinite(e.variance_m2) and e.variance_m2 > 0.0, e
    assert math.isfinite(e.rate_mps), e
    if e.smoothed is not None:
        s = e.smoothed
        assert math.isfinite(s.distance_m) and s.distance_m >= 0.0, e
        assert math.isfinite(s.variance_m2) and s.variance_m2 > 0.0, e


def _scale_from_one_bad_frame() -> list[Measurement]:
    """A fresh draw that failed (smoother, scale on): nothing for 17 frames, then one frame
    whose keypoint read 3.5x its depth (3.67 m), then one refused at the same stamp. That
    frame taught a scale of 0.86 that no reading beyond `teach_max_depth_m` could undo, and
    the jump to 9.0 m made the smoother ring for two seconds: it ended 0.32 m short."""
    t_ns = 10**12
    out = []
    for _ in range(18):
        t_ns += FRAME_NS
        out.append(Measurement(t_ns=t_ns))
    out[-1] = Measurement(
        t_ns=t_ns,
        keypoint_m=12.754927613154146,
        keypoint_sigma_m=1.5155298805486912,
        depth_m=3.6675985384346057,
        track_id=1,
    )
    out.append(
        Measurement(
            t_ns=t_ns, keypoint_m=1e3, keypoint_sigma_m=0.0, depth_m=1 / 3, depth_sigma_m=1e-300
        )
    )
    return out


CASES = [(kind, extended) for kind in sorted(REGISTRY) for extended in (False, True)]


@pytest.mark.parametrize(("kind", "extended"), CASES)
@settings(
    # CBGRAPH_FUZZ_EXAMPLES=2000 for a long local run; CI draws 120 per case (the same ones
    # every CI run: tests/conftest.py), local runs fresh ones.
    max_examples=int(os.environ.get("CBGRAPH_FUZZ_EXAMPLES", "120")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(stream=streams(), truth_m=st.floats(1.0, 9.0))
@example(stream=_scale_from_one_bad_frame(), truth_m=9.0)
def test_hostile_stream_gives_one_sane_row_each_then_recovers(
    kind: str, extended: bool, stream: list[Measurement], truth_m: float
) -> None:
    estimator = create(_config(kind, extended))
    for m in stream:
        _check(estimator.update(m), m)
    # Two seconds of ordinary readings: the person at truth_m, both sensors agreeing.
    t_ns = max(m.t_ns for m in stream)
    last: Estimate | None = None
    for _ in range(61):
        t_ns += FRAME_NS
        m = Measurement(
            t_ns=t_ns,
            keypoint_m=truth_m,
            depth_m=truth_m,
            depth_sigma_m=0.05,
            keypoint_sigma_m=0.3,
            ego_velocity_mps=0.0,
            track_id=1,
        )
        last = estimator.update(m)
        _check(last, m)
    assert last is not None and last.initialized
    assert abs(last.distance_m - truth_m) < 0.1, (last, estimator.stats)


@pytest.mark.parametrize(("kind", "extended"), CASES)
@pytest.mark.parametrize(
    "sigma_m", [1e-300, 1e-160, MIN_SIGMA_M / 2, 2 * MAX_SIGMA_M, 1e154, 1e300]
)
def test_a_sigma_no_sensor_has_is_refused_and_counted(
    kind: str, extended: bool, sigma_m: float
) -> None:
    """The smoother divided by zero below about 1e-160 and overflowed near 1e300 (scale on)."""
    estimator = create(_config(kind, extended))
    e = None
    for i in range(5):
        e = estimator.update(
            Measurement(
                t_ns=(i + 1) * FRAME_NS,
                keypoint_m=5.0,
                keypoint_sigma_m=sigma_m,
                depth_m=5.0,
                depth_sigma_m=sigma_m,
                track_id=1,
            )
        )
    assert e is not None and not e.initialized
    assert estimator.stats.invalid_keypoints == 5
    assert estimator.stats.invalid_depths == 5


@pytest.mark.parametrize("kind", sorted(REGISTRY))
@pytest.mark.parametrize("ego_mps", [1e6, -1e6, 1e300])
def test_an_absurd_ego_velocity_is_refused_and_counted(kind: str, ego_mps: float) -> None:
    """One ego velocity of 1e300 used to lock the smoother out for good (distance 2.4e254 m);
    one of 1e6 gave readings of +-15 km for 3 s."""
    estimator = create(_config(kind, extended=True))
    last = None
    for i in range(90):
        last = estimator.update(
            Measurement(
                t_ns=(i + 1) * FRAME_NS,
                keypoint_m=5.0,
                depth_m=5.0,
                depth_sigma_m=0.05,
                ego_velocity_mps=ego_mps if i == 30 else 0.0,
                track_id=1,
            )
        )
        assert abs(last.distance_m - 5.0) < 0.5, (i, last)
    assert estimator.stats.ego_implausible == 1
