"""The fixed-lag GTSAM smoother (`fixed_lag.FixedLagSmoother`), its factors (`factors`), the
window's bookkeeping and covariance recursion (`window`) and the GTSAM solvers it runs on
(`solver`)."""

from estimators.smoother.factors import (
    MIN_SCALE_RANDOM_WALK,
    keypoint_factor,
    motion_factor,
    whitened_motion,
    whitening,
)
from estimators.smoother.fixed_lag import ROBUST_KINDS, FixedLagSmoother
from estimators.smoother.solver import BACKENDS

__all__ = [
    "BACKENDS",
    "MIN_SCALE_RANDOM_WALK",
    "ROBUST_KINDS",
    "FixedLagSmoother",
    "keypoint_factor",
    "motion_factor",
    "whitened_motion",
    "whitening",
]
