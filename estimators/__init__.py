"""The estimator layer: camera-to-body distance from keypoint and depth readings.

Importable on its own (numpy and gtsam only). `create(config)` builds the estimator that
`config.kind` names from `REGISTRY`.
"""

from estimators.base import Estimator, EstimatorStats
from estimators.config import (
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    KeypointCheckConfig,
    KeypointNoiseConfig,
    ScaleConfig,
    SmootherConfig,
)
from estimators.errors import EstimatorError, StampError, UnknownEstimatorError
from estimators.records import Estimate, Measurement, SmoothedEstimate
from estimators.registry import REGISTRY, create, known_kinds

__all__ = [
    "REGISTRY",
    "DepthNoiseConfig",
    "EkfConfig",
    "Estimate",
    "Estimator",
    "EstimatorConfig",
    "EstimatorError",
    "EstimatorStats",
    "GateConfig",
    "KeypointCheckConfig",
    "KeypointNoiseConfig",
    "Measurement",
    "ScaleConfig",
    "SmoothedEstimate",
    "SmootherConfig",
    "StampError",
    "UnknownEstimatorError",
    "create",
    "known_kinds",
]
