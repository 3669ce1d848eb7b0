"""Frozen configuration records of the estimator layer, with the paper's values as defaults.

`cbgraph.config` loads them from YAML (`estimator:` section); here they are plain data so
that `estimators` stays importable with numpy and gtsam alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

__all__ = [
    "DepthNoiseConfig",
    "EkfConfig",
    "EstimatorConfig",
    "GateConfig",
    "KeypointNoiseConfig",
    "SmootherConfig",
]

GateKind = Literal["paper", "chi2", "none"]
EkfVariant = Literal[
    "constant_velocity",
    "keypoint_replaces_prediction",
    "keypoint_drives_prediction",
    "keypoint_measurement",
]


@dataclass(frozen=True)
class GateConfig:
    """Outlier gate on the depth reading.

    kind: `paper` (Algorithm 2: |dz/dt| > factor * |mean of the last `window` dz/dt|),
        `chi2` (innovation y^2 / S > `chi2_threshold`), or `none`.
    """

    kind: GateKind = "chi2"
    paper_factor: float = 1.25
    paper_window: int = 10
    chi2_threshold: float = 9.0  # 3 sigma for one degree of freedom


@dataclass(frozen=True)
class DepthNoiseConfig:
    """Standard deviation of a depth reading, metres.

    kind: `paper` (constant, R = 0.018 m^2) or `d435i` (Z^2 * subpixel / (fx * B) + floor).
    """

    kind: Literal["paper", "d435i"] = "paper"
    paper_variance_m2: float = 0.018
    subpixel_px: float = 0.08
    fx_px: float = 645.0
    baseline_m: float = 0.050
    floor_m: float = 0.02


@dataclass(frozen=True)
class KeypointNoiseConfig:
    """Standard deviation of a monocular keypoint distance, metres.

    kind: `constant` (sigma_m) or `proportional` (floor_m + relative * distance).
    """

    kind: Literal["constant", "proportional"] = "proportional"
    sigma_m: float = 0.2
    relative: float = 0.06
    floor_m: float = 0.05


@dataclass(frozen=True)
class EkfConfig:
    """The paper's Algorithm 3 and the readings of the keypoint's role in it.

    variant: `constant_velocity` (the equations as printed; keypoint unused except to
        initialise), `keypoint_replaces_prediction` (the keypoint distance replaces the
        predicted distance), `keypoint_drives_prediction` (the keypoint's frame-to-frame
        change drives the predicted distance), `keypoint_measurement` (the keypoint is a
        second measurement with its own noise).
    q_p_m2, q_v_m2ps2: Q = diag(q_p, q_v), per step as in the paper.
    q_per_second: scale Q by dt (seconds) instead of applying it per step.
    """

    variant: EkfVariant = "keypoint_replaces_prediction"
    q_p_m2: float = 0.02
    q_v_m2ps2: float = 0.8
    q_per_second: bool = False
    initial_variance_m2: float = 1.0
    initial_rate_variance_m2ps2: float = 1.0


@dataclass(frozen=True)
class SmootherConfig:
    """The fixed-lag GTSAM smoother.

    backend: `incremental` (IncrementalFixedLagSmoother, iSAM2) or `batch`.
    lag_s: window length, seconds.
    robust: robust loss on depth factors; `robust_threshold` in units of sigma.
    accel_sigma_mps2: white-acceleration density of the constant-velocity motion model;
        between-factors get covariance scaled by dt.
    """

    backend: Literal["incremental", "batch"] = "incremental"
    lag_s: float = 1.0
    robust: Literal["huber", "cauchy", "tukey", "none"] = "huber"
    robust_threshold: float = 1.345
    accel_sigma_mps2: float = 1.0
    initial_rate_sigma_mps: float = 1.0
    max_gap_s: float = 2.0


@dataclass(frozen=True)
class EstimatorConfig:
    """The `estimator:` section. `kind` names an entry of `estimators.registry.REGISTRY`."""

    kind: str = "smoother"
    on_bad_stamp: Literal["error", "drop"] = "error"
    gate: GateConfig = field(default_factory=GateConfig)
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    keypoint_noise: KeypointNoiseConfig = field(default_factory=KeypointNoiseConfig)
    ekf: EkfConfig = field(default_factory=EkfConfig)
    smoother: SmootherConfig = field(default_factory=SmootherConfig)

    def __post_init__(self) -> None:
        if not math.isfinite(self.smoother.lag_s) or self.smoother.lag_s <= 0:
            raise ValueError(f"smoother.lag_s must be a positive number, got {self.smoother.lag_s}")
