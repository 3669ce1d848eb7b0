"""The depth's lasting error near the image's sides learnt from the sensors' disagreement
(`depth_noise.edge_band_fraction`, estimators/edge.py).

Checked by hand values of the fit and, on seeded streams of both estimators, by a camera
whose depth reads long for as long as the person stays near a side: learnt, the reported
variance covers it; off, or with no place in the image, nothing changes.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cbgraph.config import load_config
from cbgraph.errors import ConfigError

from estimators.config import (
    ConsiderConfig,
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    KeypointCheckConfig,
    ScaleConfig,
)
from estimators.base import EstimatorStats, MeasurementGuard
from estimators.consider import WAVY, ConsiderCovariance
from estimators.edge import EdgeEvidence
from estimators.noise import wavy_sigma_m
from estimators.records import Measurement
from estimators.registry import create


def _noise(band: float = 0.1) -> DepthNoiseConfig:
    return DepthNoiseConfig(kind="d435i", edge_band_fraction=band, correlation_s=1.0)


def test_the_ramp_and_the_fit_by_hand() -> None:
    """Band 0.1: g = 0 at 0.1 of the width and beyond, 0.5 at 0.05, 1 at the side. The
    prior 0 m as 1 s at the side: den 1. 1 s of frames at 0.05 (g^2 = 0.25) with the depth
    0.4 m long and other variances 0.01 + 0.01: num 0.25 * (0.16 - 0.02) = 0.035, den 1 +
    0.0625; sigma at the side sqrt(0.035 / 1.0625), at 0.05 half of it."""
    edge = EdgeEvidence(_noise())
    assert [edge.ramp(f) for f in (0.0, 0.05, 0.1, 0.3, None)] == [1.0, 0.5, 0.0, 0.0, 0.0]
    assert edge.sigma_m(0.0) == 0.0
    for _ in range(30):
        edge.add(1 / 30, 0.05, 3.4, 3.0, 0.01, 0.01)
    assert edge.frames == 30
    side = math.sqrt(0.035 / 1.0625)
    assert edge.sigma_at_side_m == pytest.approx(side, rel=1e-12)
    assert edge.sigma_m(0.05) == pytest.approx(0.5 * side, rel=1e-12)
    assert edge.sigma_m(0.2) == 0.0
    # Not counted: off the band, past the overshoot's start, no interval, no place known.
    for args in (
        (1 / 30, 0.2, 3.4, 3.0),
        (1 / 30, 0.05, 4.4, 4.0),
        (None, 0.05, 3.4, 3.0),
        (1 / 30, None, 3.4, 3.0),
    ):
        edge.add(*args, 0.01, 0.01)  # type: ignore[arg-type]
    assert edge.frames == 30
    # Agreement within the other errors pulls it to 0, never below.
    for _ in range(300):
        edge.add(1 / 30, 0.0, 3.0, 3.0, 0.01, 0.01)
    assert edge.sigma_at_side_m == 0.0
    edge.reset()
    assert (edge.frames, edge.sigma_at_side_m) == (0, 0.0)


def test_a_prior_stands_until_readings_overrule_it() -> None:
    """`edge_prior_m` 0.1 as 1 s (`edge_learn_s`): num starts at 1 * 0.01, so the sigma at
    the side is 0.1 m before any reading; after the same 1 s at 0.05 as above, num 0.01 +
    0.035, den 1.0625; `reset` goes back to the prior."""
    edge = EdgeEvidence(replace(_noise(), edge_prior_m=0.1))
    assert edge.sigma_at_side_m == pytest.approx(0.1, rel=1e-12)
    assert edge.sigma_m(0.05) == pytest.approx(0.05, rel=1e-12)
    for _ in range(30):
        edge.add(1 / 30, 0.05, 3.4, 3.0, 0.01, 0.01)
    assert edge.sigma_at_side_m == pytest.approx(math.sqrt(0.045 / 1.0625), rel=1e-12)
    edge.reset()
    assert edge.sigma_at_side_m == pytest.approx(0.1, rel=1e-12)


def test_off_it_is_zero_everywhere() -> None:
    edge = EdgeEvidence(DepthNoiseConfig(kind="d435i"))
    edge.add(1 / 30, 0.0, 5.0, 3.0, 0.0, 0.0)
    assert (edge.enabled, edge.frames, edge.sigma_m(0.0)) == (False, 0, 0.0)


def test_the_config_refuses_a_band_past_the_centre(tmp_path: Path) -> None:
    path = tmp_path / "cfg.yaml"
    path.write_text("estimator:\n  depth_noise:\n    edge_band_fraction: 0.5\n")
    with pytest.raises(
        ConfigError,
        match=re.escape(
            "cfg.yaml: estimator.depth_noise.edge_band_fraction: must be in [0, 0.5), got 0.5"
        ),
    ):
        load_config(path)


def test_the_wavy_sensitivity_grows_by_the_edge_sigma() -> None:
    """m[u] of a reading at 3 m: the wavy sigma 9 * 0.08 / 32.25 = 0.0223 m, with a frame's
    edge sigma of 0.1 m in quadrature, capped by the reading's own sigma."""
    config = EstimatorConfig(depth_noise=_noise(), consider=ConsiderConfig(enabled=True))
    consider = ConsiderCovariance(2, (0.0, 0.0, 1.0), correlation_s=1.0)
    wavy = wavy_sigma_m(config.depth_noise, 3.0)
    assert consider.depth_sensitivity(config, 3.0, 3.0, 1.0)[WAVY] == pytest.approx(wavy)
    consider.edge_sigma_m = 0.1
    m = consider.depth_sensitivity(config, 3.0, 3.0, 1.0)
    assert m[WAVY] == pytest.approx(math.hypot(wavy, 0.1), rel=1e-12)
    assert consider.depth_sensitivity(config, 3.0, 3.0, 0.05)[WAVY] == 0.05


def _config(kind: str, band: float) -> EstimatorConfig:
    return EstimatorConfig(
        kind=kind,
        depth_noise=replace(_noise(band), overshoot_sigma_per_m=0.1),
        keypoint_check=KeypointCheckConfig(enabled=True),
        consider=ConsiderConfig(enabled=True),
        ekf=EkfConfig(variant="keypoint_measurement"),
        scale=ScaleConfig(enabled=True),
    )


def _stream(kind: str, band: float, place: bool = True):  # type: ignore[no-untyped-def]
    """(errors, variances) of 8 seeded streams: a person at 3 m walks across the image in
    10 s and stays at 2% of the width from its side for 10 s more; within 5% of the side
    the depth reads 0.3 m long, one error for the whole stay (a lasting one), the keypoint
    with 5% white noise. The last 5 s."""
    rng = np.random.default_rng(5)
    errors, variances = [], []
    for _ in range(8):
        estimator = create(_config(kind, band))
        for k in range(600):
            t = k / 30.0
            p = 3.0 + 0.2 * math.sin(0.5 * t)
            fraction = max(0.5 - 0.05 * t, 0.02)
            long_m = 0.3 if fraction < 0.05 else 0.0
            d_sigma = 0.02 + p * p * 0.08 / (645.0 * 0.05)
            estimate = estimator.update(
                Measurement(
                    t_ns=round(t * 1e9),
                    depth_m=p + long_m + rng.normal(0.0, d_sigma),
                    keypoint_m=p * (1.0 + rng.normal(0.0, 0.05)),
                    edge_fraction=fraction if place else None,
                )
            )
            if k >= 450:
                errors.append(estimate.distance_m - p)
                variances.append(estimate.variance_m2)
    return np.array(errors), np.array(variances)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_lasting_error_near_a_side_is_covered(kind: str) -> None:
    """Off, the estimate follows the long depth and promises a seventh of its error (NEES
    40-59); learnt from the depth's disagreement with the keypoint near the side, the
    depth weighs less and the variance covers most of what is left (NEES 2.3-3.0: the
    depth also teaches the person's scale, so the calibrated keypoint drifts towards it and
    the evidence stops growing)."""
    off_err, off_var = _stream(kind, 0.0)
    on_err, on_var = _stream(kind, 0.1)
    off_nees = float(np.mean(off_err**2 / off_var))
    on_nees = float(np.mean(on_err**2 / on_var))
    assert off_nees > 30.0, off_nees
    assert on_nees < 3.5, on_nees
    rmse = [float(np.sqrt(np.mean(e**2))) for e in (off_err, on_err)]
    assert rmse[1] < 0.7 * rmse[0], rmse


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_without_a_place_in_the_image_nothing_changes(kind: str) -> None:
    """A front end that does not say where the line lies (a CSV of readings): the band on
    gives the same estimates, bit for bit, as off."""
    off = _stream(kind, 0.0, place=False)
    on = _stream(kind, 0.1, place=False)
    for a, b in zip(off, on, strict=True):
        np.testing.assert_array_equal(a, b)


def test_past_the_start_the_edge_stays_in_the_overshoots_other_errors() -> None:
    """The guard counts a frame for both fits, each without its own share of the depth's
    sigma only: 1 s near a side at 3 m (the depth 0.4 m long) teaches the edge, then 1 s
    near the side at 6 m (0.6 m long) teaches the overshoot, whose other errors then hold
    the edge's variance, so it finds less than a camera without the edge term."""
    base = EstimatorConfig(
        depth_noise=DepthNoiseConfig(
            kind="d435i", overshoot_sigma_per_m=0.1, overshoot_learn_s=1.0, correlation_s=1.0
        ),
        keypoint_check=KeypointCheckConfig(enabled=False),
        scale=ScaleConfig(enabled=False),
    )
    with_edge = replace(base, depth_noise=replace(base.depth_noise, edge_band_fraction=0.1))
    guards = [MeasurementGuard(config, EstimatorStats()) for config in (base, with_edge)]
    for guard in guards:
        for k in range(60):
            p = 3.0 if k < 30 else 6.0
            t_ns = round(k / 30 * 1e9)
            guard.admit(t_ns)
            guard.readings(
                Measurement(
                    t_ns=t_ns,
                    depth_m=p + (0.4 if k < 30 else 0.6),
                    keypoint_m=p,
                    edge_fraction=0.0,
                )
            )
    plain, edged = guards
    assert plain.edge.sigma_at_side_m == 0.0 and edged.edge.sigma_at_side_m > 0.05
    assert plain.overshoot.frames == edged.overshoot.frames == 30
    # Each overshoot frame's other errors differ by the edge's variance at the side
    # (g = 1): the fit's numerator by 1/30 * x^2 * 0.5 * sigma_e^2 a frame (x = 2), over
    # the same denominator, the prior's 81 plus 30 * 1/30 * x^4.
    edge_var = edged.edge.sigma_at_side_m**2
    sigma2 = [g.overshoot.sigma_per_m**2 for g in guards]
    assert sigma2[1] > 0.1**2  # both above the floor
    assert sigma2[0] - sigma2[1] == pytest.approx(4 * 0.5 * edge_var / (81 + 16), rel=1e-9)
