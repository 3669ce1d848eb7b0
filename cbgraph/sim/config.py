"""The `sim:` section: every parameter of the simulated person, camera and sensors.

Defaults follow DESIGN.md's sensor and body facts (RealSense D435i at 1280x720, ANSUR II torso
lengths). Each sub-section is frozen; `cbgraph.config.load_config` builds them from YAML.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from estimators.bounds import bounded

__all__ = [
    "BodySimConfig",
    "DepthSimConfig",
    "KeypointSimConfig",
    "SimConfig",
]


@dataclass(frozen=True)
class DepthSimConfig:
    """The aligned depth image of a D435i. The defaults are calibrated to the paper's
    single-source errors (docs/simulation.md, `bench/single_source.py`).

    Per pixel: measured = truth + overshoot(truth) + common_k + rms(truth) * n(u, v, k) (+ edge
    error), then holes (0), spikes, fast-motion bleed, range limits and 1 mm quantisation.

    fx_px, baseline_m, subpixel_px: the stereo RMS law rms(Z) = Z^2 * subpixel / (fx * B).
    temporal_fraction: sigma of the per-frame common-mode ("wavy") error, in units of rms(Z);
        it does not average out along the S-H line. `temporal_tau_s`: its correlation time.
    overshoot_shape, overshoot_start_m, overshoot_at_9m_m, overshoot_curvature: the bias past
        `start` (the paper: depth "overshoots" beyond 4 m, its error "increases
        exponentially"), with u = (Z - start) / (9 m - start) and b9 = `overshoot_at_9m_m`
        (negative: an undershoot): `quadratic` b9 u^2, `exponential`
        b9 (e^(c u) - 1) / (e^c - 1), `power` b9 u^c (c = `overshoot_curvature`), `none` 0.
    hole_rate: share of pixels that read 0.
    left_band: the invalid band on the left edge, width fx_colour * B / Z pixels.
    edge_band_fraction: share of the image width, on each side, where readings go bad;
        within it an error of up to `edge_error_m` (correlated over time, ramping to the edge)
        and up to `edge_hole_rate` extra holes.
    spike_rate_hz, spike_duration_s: reflection spikes (a stretch of the torso reads
        `truth * scale`, scale in [spike_scale_min, spike_scale_max], over a share in
        [spike_fraction_min, spike_fraction_max] of the S-H line).
    motion_threshold_mps, motion_outlier_per_mps: per-frame chance of a fast-motion outlier is
        this times the speed above the threshold; then a share in [bleed_min, bleed_max] of
        the torso pixels reads the background.
    background_m: depth of the wall behind the person (beyond max_range_m reads 0).
    min_range_m, max_range_m: readings outside this are 0 (D435i minimum ~0.26 m).
    quantum_m: depth unit (RealSense: 1 mm).
    """

    fx_px: float = bounded(645.0, ge=1, le=1e5)
    baseline_m: float = bounded(0.050, gt=0, le=10)
    subpixel_px: float = bounded(0.08, gt=0, le=10)
    temporal_fraction: float = bounded(1.0, ge=0, le=1)
    temporal_tau_s: float = bounded(0.5, gt=0, le=60)
    overshoot_shape: Literal["none", "quadratic", "exponential", "power"] = "quadratic"
    overshoot_start_m: float = bounded(4.0, ge=0, le=8.5)
    overshoot_at_9m_m: float = bounded(1.75, ge=-5, le=5)
    overshoot_curvature: float = bounded(2.0, gt=0, le=20)
    hole_rate: float = bounded(0.04, ge=0, le=1)
    left_band: bool = True
    edge_band_fraction: float = bounded(0.08, ge=0, le=1)
    edge_error_m: float = bounded(0.2, ge=0, le=100)
    edge_hole_rate: float = bounded(0.3, ge=0, le=1)
    spike_rate_hz: float = bounded(1.2, ge=0, le=100)
    spike_duration_s: float = bounded(0.2, gt=0, le=60)
    spike_fraction_min: float = bounded(0.2, ge=0, le=1)
    spike_fraction_max: float = bounded(0.6, ge=0, le=1)
    spike_scale_min: float = bounded(0.6, gt=0, le=10)
    spike_scale_max: float = bounded(1.5, gt=0, le=10)
    motion_threshold_mps: float = bounded(0.8, ge=0, le=100)
    motion_outlier_per_mps: float = bounded(0.03, ge=0, le=10)
    bleed_min: float = bounded(0.2, ge=0, le=1)
    bleed_max: float = bounded(0.6, ge=0, le=1)
    background_m: float = bounded(9.0, gt=0, le=1e3)
    min_range_m: float = bounded(0.26, ge=0, le=100)
    max_range_m: float = bounded(12.0, gt=0, le=1e3)
    quantum_m: float = bounded(0.001, ge=0, le=1)

    def __post_init__(self) -> None:
        for name in ("hole_rate", "edge_hole_rate", "edge_band_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {value}")
        if self.fx_px <= 0 or self.baseline_m <= 0 or self.subpixel_px < 0:
            raise ValueError("fx_px and baseline_m must be positive and subpixel_px >= 0")


@dataclass(frozen=True)
class KeypointSimConfig:
    """The pose network's output for the target.

    jitter_px: per-keypoint pixel noise (x and y), px.
    miss_rate, miss_rate_per_m: per-frame chance the person is not detected, plus per metre.
    confidence_*: keypoint confidence ~ N(mean - drop_per_m * Z, sigma), clipped to [0, 1].
    lean_sigma_deg, lean_tau_s: slow sway of the torso towards / away from the camera.
    lean_event_rate_hz, lean_event_deg, lean_event_duration_s: deliberate leans towards
        the camera (the paper's monocular failure case: the S-H line shortens by cos(lean)).
    turn_sigma_deg, turn_tau_s: slow turning of the body about its vertical axis on top of
        the scenario's yaw (a person facing a drone does not face it squarely): the shoulder
        line narrows by cos(yaw), the S-H line does not change. Off (0) in the paper's
        calibrated world; `cbgraph.sim.families` draws it.
    placement_sigma, placement_tau_s: where the network puts a shoulder or a hip on a real
        body (clothing, arms, the joint hidden under the torso): per keypoint and axis, an
        error with this standard deviation as a share of the person's S-H length in the
        image, correlated over `placement_tau_s` (a network misplaces a joint the same way
        on consecutive frames). It scales with the person's size in the image, as COCO's
        per-keypoint spreads do (shoulders 7.9%, hips 10.7% of the object scale).
    """

    jitter_px: float = bounded(2.0, ge=0, le=100)
    miss_rate: float = bounded(0.02, ge=0, le=1)
    miss_rate_per_m: float = bounded(0.004, ge=0, le=1)
    confidence_mean: float = bounded(0.92, ge=0, le=1)
    confidence_drop_per_m: float = bounded(0.02, ge=0, le=1)
    confidence_sigma: float = bounded(0.05, ge=0, le=1)
    lean_sigma_deg: float = bounded(4.0, ge=0, le=90)
    lean_tau_s: float = bounded(1.0, gt=0, le=600)
    lean_event_rate_hz: float = bounded(0.03, ge=0, le=100)
    lean_event_deg: float = bounded(25.0, ge=-90, le=90)
    lean_event_duration_s: float = bounded(1.5, gt=0, le=600)
    turn_sigma_deg: float = bounded(0.0, ge=0, le=90)
    turn_tau_s: float = bounded(2.0, gt=0, le=600)
    placement_sigma: float = bounded(0.035, ge=0, le=1)
    placement_tau_s: float = bounded(0.5, ge=0, le=600)


@dataclass(frozen=True)
class BodySimConfig:
    """The person: keypoint S-H length ~ N(mean of the sex, relative_spread * mean).

    The default is the paper's subject, one man, calibrated (docs/simulation.md): 0.49 m, 2%
    shorter than the 0.50 m the estimators assume. The sexes and ANSUR II's spread (men 0.50 m,
    women 0.45 m, 6%) are `male_fraction: 0.5, relative_spread: 0.06`; the benchmark's
    held-back draws use person scales 0.85-1.12 (`cbgraph.sim.families`).
    """

    male_fraction: float = bounded(1.0, ge=0, le=1)
    male_sh_m: float = bounded(0.49, gt=0, le=2)
    female_sh_m: float = bounded(0.45, gt=0, le=2)
    relative_spread: float = bounded(0.0, ge=0, le=1)

    def __post_init__(self) -> None:
        if not 0.0 <= self.male_fraction <= 1.0:
            raise ValueError(f"male_fraction must be in [0, 1], got {self.male_fraction}")


@dataclass(frozen=True)
class SimConfig:
    """The `sim:` section. `camera`: the colour intrinsics the depth is aligned to.

    How raw frames become measurements is the front end's business (`frontend:` section,
    `cbgraph.frontend.config.FrontendConfig`), not the simulation's.
    """

    rate_hz: float = bounded(30.0, gt=0, le=1000)
    camera: Literal["d435i_1280x720", "d435i_640x480"] = "d435i_1280x720"
    depth: DepthSimConfig = field(default_factory=DepthSimConfig)
    keypoints: KeypointSimConfig = field(default_factory=KeypointSimConfig)
    body: BodySimConfig = field(default_factory=BodySimConfig)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number, got {self.rate_hz}")
