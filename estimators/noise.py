"""Noise models: the standard deviation of each reading, metres.

A sigma carried in the `Measurement` overrides the model.
"""

from __future__ import annotations

import math

from estimators.config import DepthNoiseConfig, KeypointNoiseConfig

__all__ = ["depth_sigma_m", "keypoint_sigma_m", "wavy_sigma_m", "with_overshoot_sigma_m"]


def depth_sigma_m(config: DepthNoiseConfig, depth_m: float, given_sigma_m: float | None) -> float:
    """Standard deviation of a depth reading at `depth_m` metres (the sensor's noise)."""
    if given_sigma_m is not None and math.isfinite(given_sigma_m) and given_sigma_m > 0:
        return given_sigma_m
    if config.kind == "paper":
        return math.sqrt(config.paper_variance_m2)
    return wavy_sigma_m(config, depth_m) + config.floor_m


def wavy_sigma_m(config: DepthNoiseConfig, depth_m: float) -> float:
    """Standard deviation of the error all samples of one frame share at `depth_m` metres
    (the common-mode "wavy" error, `correlation_s`): the stereo RMS error dZ = Z^2 *
    subpixel / (fx * B) (Intel's D4xx depth RMS formula, a plane fit's residual: the wavy
    pattern itself), without the model's floor; the paper's constant sigma for `paper`."""
    if config.kind == "paper":
        return math.sqrt(config.paper_variance_m2)
    return depth_m * depth_m * config.subpixel_px / (config.fx_px * config.baseline_m)


def with_overshoot_sigma_m(
    config: DepthNoiseConfig, depth_m: float, sigma_m: float, per_m: float | None = None
) -> float:
    """`sigma_m` with the unknown overshoot's uncertainty past `overshoot_start_m`,
    `per_m` (default `overshoot_sigma_per_m`; the learnt one, `estimators.overshoot`) *
    (Z - start), added in quadrature (see `DepthNoiseConfig`)."""
    per_m = config.overshoot_sigma_per_m if per_m is None else per_m
    past_m = depth_m - config.overshoot_start_m
    if per_m > 0 and past_m > 0:
        return math.hypot(sigma_m, per_m * past_m)
    return sigma_m


def keypoint_sigma_m(
    config: KeypointNoiseConfig, keypoint_m: float, given_sigma_m: float | None
) -> float:
    """Standard deviation of a monocular distance of `keypoint_m` metres."""
    if given_sigma_m is not None and math.isfinite(given_sigma_m) and given_sigma_m > 0:
        return given_sigma_m
    if config.kind == "constant":
        return config.sigma_m
    return config.floor_m + config.relative * keypoint_m
