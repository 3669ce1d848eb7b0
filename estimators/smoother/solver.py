"""The GTSAM fixed-lag smoothers the smoother runs on, and reading their answers."""

from __future__ import annotations

import gtsam
import numpy as np

from estimators.config import SmootherConfig
from estimators.state import Matrix, Vector

__all__ = ["BACKENDS", "GTSAM_ERRORS", "batch_marginals", "estimate_vectors", "new_solver"]


BACKENDS = ("incremental", "batch")
# What GTSAM raises on an indeterminate system, a missing key or a bad value.
GTSAM_ERRORS = (RuntimeError, ValueError, IndexError)


def new_solver(cfg: SmootherConfig) -> gtsam.FixedLagSmoother:
    """iSAM2 (`IncrementalFixedLagSmoother`) or, with `backend: batch`,
    `BatchFixedLagSmoother`, over `cfg.lag_s` seconds."""
    if cfg.backend == "batch":
        lm = gtsam.LevenbergMarquardtParams()
        lm.setLinearSolverType("MULTIFRONTAL_QR")  # see the QR note below
        return gtsam.BatchFixedLagSmoother(cfg.lag_s, lm)
    params = gtsam.ISAM2Params()
    # Reuse the slots of marginalised factors: without this iSAM2's factor list grows by a
    # null entry per removed factor, forever.
    params.findUnusedFactorSlots = True
    # Back-substitute every variable each update: the default wildfire threshold (1e-3)
    # leaves older variables' increments stale, so smoothed values would be off by mm.
    params.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(0.0))
    # QR, not Cholesky: a motion factor over a very short interval (1 ms between stamps gives
    # information ~1e10 against readings' ~1e2) makes Cholesky of the normal equations
    # report an indeterminate system; QR works on the square-root form.
    params.setFactorization("QR")
    # No relinearisation: the motion and keypoint factors are linear, and each robust depth
    # factor keeps the weight of its first linearisation (at the prediction), as a robust
    # Kalman update would. Measured on bench/latency.py's stream this is both cheaper and no
    # less accurate than relinearising every frame.
    params.enableRelinearization = False
    return gtsam.IncrementalFixedLagSmoother(cfg.lag_s, params)


def estimate_vectors(solver: gtsam.IncrementalFixedLagSmoother, keys: list[int]) -> list[Vector]:
    """The current estimates of the vector variables `keys`. gtsam 4.3.0 wraps
    `calculateEstimateVector` on the smoother; 4.3a1 (the only gtsam wheel for a Jetson's
    Python 3.10) only on its iSAM2, and the smoother's `getISAM2` returns a copy of it, Bayes
    tree and all (about 50 us a call at a 1 s lag on the 2-core x86-64 machine, twice a
    frame). There one `calculateEstimate` (the window's values, a few us) serves every key:
    the same numbers."""
    method = getattr(solver, "calculateEstimateVector", None)
    if method is not None:
        return [np.asarray(method(key), dtype=np.float64) for key in keys]
    values = solver.calculateEstimate()
    return [np.asarray(values.atVector(key), dtype=np.float64) for key in keys]


def batch_marginals(
    solver: gtsam.BatchFixedLagSmoother, keys: list[int], dim: int
) -> tuple[gtsam.Values, Matrix]:
    """The batch smoother's estimate and the joint covariance of `keys` (oldest first), by
    inverting the window's dense information matrix (dim x window size square, small): it
    has no marginals of its own."""
    estimate = solver.calculateEstimate()
    ordering = gtsam.Ordering()
    for key in keys:
        ordering.push_back(key)
    information, _ = solver.getFactors().linearize(estimate).hessian(ordering)
    covariance = np.asarray(np.linalg.inv(information), dtype=np.float64)
    assert covariance.shape == (dim * len(keys), dim * len(keys))
    return estimate, covariance
