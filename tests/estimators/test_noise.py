"""The noise models: the D435i depth RMS formula, the paper's constant R, keypoint sigmas."""

from __future__ import annotations

import math

import pytest

from estimators.config import DepthNoiseConfig, KeypointNoiseConfig
from estimators.noise import depth_sigma_m, keypoint_sigma_m, with_overshoot_sigma_m

# D435i at 1280x720: fx = 645 px, B = 0.050 m, subpixel 0.08 px, so
# dZ = Z^2 * 0.08 / (645 * 0.050) = Z^2 * 0.08 / 32.25 = Z^2 * 0.0024806 m^-1.
D435I_NO_FLOOR = DepthNoiseConfig(kind="d435i", floor_m=0.0)


@pytest.mark.parametrize(
    ("depth_m", "expected_m", "design_mm"),
    [
        (2.0, 4.0 * 0.08 / 32.25, 10.0),  # 0.009922 m: "about 10 mm at 2 m"
        (4.0, 16.0 * 0.08 / 32.25, 40.0),  # 0.039690 m: "40 mm at 4 m"
        (7.0, 49.0 * 0.08 / 32.25, 120.0),  # 0.121550 m: "120 mm at 7 m"
    ],
)
def test_d435i_formula_before_the_floor(
    depth_m: float, expected_m: float, design_mm: float
) -> None:
    sigma = depth_sigma_m(D435I_NO_FLOOR, depth_m, None)
    assert sigma == pytest.approx(expected_m, rel=1e-12)
    # DESIGN.md's rounded figures, within 2 %.
    assert sigma * 1000.0 == pytest.approx(design_mm, rel=0.02)


def test_d435i_floor_is_added() -> None:
    config = DepthNoiseConfig(kind="d435i")  # floor 0.02 m
    assert depth_sigma_m(config, 2.0, None) == pytest.approx(4.0 * 0.08 / 32.25 + 0.02)


def test_paper_depth_noise_is_the_constant_r() -> None:
    # R = 0.018 m^2 at any distance, so sigma = sqrt(0.018) = 0.134164 m.
    config = DepthNoiseConfig(kind="paper")
    for depth_m in (0.5, 3.0, 9.0):
        assert depth_sigma_m(config, depth_m, None) == pytest.approx(math.sqrt(0.018))


@pytest.mark.parametrize("kind", ["paper", "d435i"])
def test_given_depth_sigma_overrides_the_model(kind: str) -> None:
    config = DepthNoiseConfig(kind=kind)  # type: ignore[arg-type]
    assert depth_sigma_m(config, 7.0, 0.031) == 0.031


def test_unknown_overshoot_adds_its_uncertainty_past_the_start() -> None:
    config = DepthNoiseConfig(kind="d435i", floor_m=0.0, overshoot_sigma_per_m=0.1)
    # Up to 4 m nothing changes; at 7 m: hypot(49 * 0.0024806, 0.1 * 3) = hypot(0.12155, 0.3)
    # = 0.32369 m; a given sigma gets the same term (0.031 m at 9 m: hypot(0.031, 0.5)).
    at4 = depth_sigma_m(config, 4.0, None)
    assert with_overshoot_sigma_m(config, 4.0, at4) == at4 == pytest.approx(16 * 0.08 / 32.25)
    at7 = depth_sigma_m(config, 7.0, None)
    assert with_overshoot_sigma_m(config, 7.0, at7) == pytest.approx(0.3236889, rel=1e-6)
    assert with_overshoot_sigma_m(config, 9.0, 0.031) == pytest.approx(math.hypot(0.031, 0.5))
    paper = DepthNoiseConfig(kind="paper", overshoot_sigma_per_m=0.1, overshoot_start_m=5.0)
    assert with_overshoot_sigma_m(paper, 6.0, 0.134) == pytest.approx(math.hypot(0.134, 0.1))
    assert with_overshoot_sigma_m(DepthNoiseConfig(), 9.0, 0.031) == 0.031  # off by default


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.0, -0.1])
def test_unusable_given_sigma_falls_back_to_the_model(bad: float) -> None:
    assert depth_sigma_m(D435I_NO_FLOOR, 4.0, bad) == pytest.approx(16.0 * 0.08 / 32.25)
    assert keypoint_sigma_m(KeypointNoiseConfig(kind="constant"), 4.0, bad) == 0.2


def test_keypoint_noise_models() -> None:
    # constant: sigma_m = 0.2 m at any distance.
    assert keypoint_sigma_m(KeypointNoiseConfig(kind="constant"), 6.0, None) == 0.2
    # proportional: 0.05 + 0.06 * 5.0 = 0.35 m.
    assert keypoint_sigma_m(KeypointNoiseConfig(), 5.0, None) == pytest.approx(0.35)
    # a given sigma wins over either model.
    assert keypoint_sigma_m(KeypointNoiseConfig(), 5.0, 0.12) == 0.12
