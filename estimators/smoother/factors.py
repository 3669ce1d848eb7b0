"""The smoother's factors, all built-in GTSAM factors (no Python `CustomFactor`), on one
vector key X(k) per frame holding the state of `estimators.state.StateLayout`.

- motion: x_k = F x_{k-1} + u + w, w ~ N(0, Q) of the interval's `state.Step`, as the
  whitened linear `JacobianFactor` W (x_k - F x_{k-1} - u) (Q^-1 = W^T W) in a
  `LinearContainerFactor` whose linearisation point is zero: GTSAM relinearises a contained
  Jacobian at c by b' = b - A (c - x_lin), so with x_lin = 0 the factor is ||A c - b|| in
  absolute coordinates wherever iSAM2 linearises (without a linearisation point it would be
  applied to the increment, and its `error` would be 0). The [p, v] block is constant
  velocity with white acceleration, Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]],
  q = accel_sigma_mps2^2; every further component a random walk (diagonal Q).
- keypoint with the scale: h(x) = p / s linearised at a given point, one linear row
  (`keypoint_factor`); without it (or on a frame that does not teach the scale) a
  `PriorFactorVector` on p alone (precision 0 on every other component).
- depth: a `PriorFactorVector` on p wrapped in `noiseModel.Robust` (Huber by default, Cauchy
  or Tukey, threshold in sigmas; none = Gaussian). GTSAM reweights by the norm of the
  whitened residual, which is |z - p| / sigma because the other components have precision 0.
  With the depth bias the reading is of p + b (p - start)+, linearised once: one linear row
  (`depth_row_factor`) with the robust weight at its linearisation point.
"""

from __future__ import annotations

import functools
import math

import gtsam
import numpy as np

from estimators.state import FloatMatrix, Matrix, Step, Vector

__all__ = [
    "MIN_SCALE_RANDOM_WALK",
    "Row",
    "depth_row_factor",
    "keypoint_factor",
    "mestimator",
    "motion_factor",
    "on_p_prior",
    "process_noise",
    "process_noise_floats",
    "robust_variance",
    "scale_variance",
    "whitened_motion",
    "whitening",
]

Row = tuple[Vector, float]  # (h, R): a linear reading h x with variance R

# `scale.enabled`: the smoother's floor on the scale's random walk, per sqrt(s). The motion
# factor is whitened by Q^-1/2, so Q_ss = sigma^2 dt must be > 0; 1e-6 drifts 6e-5 in an
# hour, nothing next to the EKF's exact zero.
MIN_SCALE_RANDOM_WALK = 1e-6


def process_noise(dt_s: float, accel_sigma_mps2: float) -> Matrix:
    """Q(dt) of [p, v] under white acceleration with density q = accel_sigma^2 (m^2/s^3)."""
    return np.array(process_noise_floats(dt_s, accel_sigma_mps2))


def process_noise_floats(dt_s: float, accel_sigma_mps2: float) -> FloatMatrix:
    """`process_noise` as lists (what `StateLayout.step_floats` takes)."""
    q = accel_sigma_mps2 * accel_sigma_mps2
    q_pv = q * (dt_s**2 / 2.0)
    return [[q * (dt_s**3 / 3.0), q_pv], [q_pv, q * dt_s]]


def scale_variance(dt_s: float, random_walk_sigma_per_sqrt_s: float) -> float:
    """Q_ss = sigma^2 dt of the scale's random walk over `dt_s` (sigma floored at
    `MIN_SCALE_RANDOM_WALK`)."""
    sigma = max(random_walk_sigma_per_sqrt_s, MIN_SCALE_RANDOM_WALK)
    return sigma * sigma * dt_s


def _whitening_pv(dt_s: float, accel_sigma_mps2: float) -> tuple[float, float, float]:
    """(w11, w21, w22) of W = L^-1 on [p, v], Q = L L^T (lower triangular).

    Closed-form Cholesky of Q: L11 = sqrt(q dt^3/3), L21 = (q dt^2/2) / L11 and
    L22 = sqrt(q dt - L21^2) = sqrt(q dt / 4).
    """
    q = accel_sigma_mps2 * accel_sigma_mps2
    l11 = math.sqrt(q * dt_s**3 / 3.0)
    l21 = q * dt_s**2 / 2.0 / l11
    l22 = math.sqrt(q * dt_s / 4.0)
    return 1.0 / l11, -l21 / (l11 * l22), 1.0 / l22


def whitened_motion(dt_s: float, accel_sigma_mps2: float) -> tuple[Matrix, Matrix]:
    """(A1, A2) with A1 x_{k-1} + A2 x_k = L^-1 (x_k - F x_{k-1}) on [p, v], Q = L L^T
    (`_whitening_pv`)."""
    w11, w21, w22 = _whitening_pv(dt_s, accel_sigma_mps2)
    A2 = np.array([[w11, 0.0], [w21, w22]])
    A1 = -np.array([[w11, w11 * dt_s], [w21, w21 * dt_s + w22]])  # -W F
    return A1, A2


def whitening(dt_s: float, accel_sigma_mps2: float, Q: Matrix) -> Matrix:
    """W with W^T W = Q^-1 for a `Step`'s Q: the closed form of `whitened_motion` on [p, v]
    (Q's [p, v] block must be `process_noise(dt_s, accel_sigma_mps2)`), 1 / sqrt(Q_ii) on
    every further (independent) component. Built on Python floats: one array, where numpy
    calls on a 3x3 would cost more than the arithmetic on every frame."""
    n = Q.shape[0]
    W = [[0.0] * n for _ in range(n)]
    W[0][0], W[1][0], W[1][1] = _whitening_pv(dt_s, accel_sigma_mps2)
    diagonal = Q.diagonal().tolist()
    for i in range(2, n):
        W[i][i] = 1.0 / math.sqrt(diagonal[i])
    return np.array(W)


def motion_factor(key_prev: int, key: int, step: Step, W: Matrix) -> gtsam.LinearContainerFactor:
    """The motion factor W (x_k - F x_{k-1} - u) between X(k-1) and X(k) (see the module
    docstring): A1 = -W F, A2 = W, b = W u."""
    n = W.shape[0]
    jacobian = gtsam.JacobianFactor(key_prev, -(W @ step.F), key, W, W @ step.u, _unit(n))
    zero = np.zeros(n)
    origin = gtsam.Values()
    origin.insert(key_prev, zero)
    origin.insert(key, zero)
    return gtsam.LinearContainerFactor(jacobian, origin)


@functools.cache
def _unit(n: int) -> gtsam.noiseModel.Unit:
    """The unit noise model of dimension `n` (immutable: one per size)."""
    return gtsam.noiseModel.Unit.Create(n)


def keypoint_factor(
    key: int, h: Vector, predicted_m: float, keypoint_m: float, sigma_m: float, x_lin: Vector
) -> tuple[gtsam.LinearContainerFactor, Row]:
    """A keypoint reading linearised at `x_lin`, where its model gives `predicted_m` with the
    Jacobian row `h`: the whitened row (h x - (kp - h(x_lin) + h x_lin)) / sigma as a linear
    `JacobianFactor` in absolute coordinates (zero linearisation point, see `motion_factor`).
    Returns the factor and (h, sigma^2) for the covariance recursion."""
    # kp ~ h(x_lin) + h (x - x_lin): a linear reading of h x equal to kp - h(x_lin) + h x_lin.
    z = keypoint_m - predicted_m + float(h @ x_lin)
    jacobian = gtsam.JacobianFactor(key, (h / sigma_m)[None, :], np.array([z / sigma_m]), _unit(1))
    origin = gtsam.Values()
    origin.insert(key, np.zeros(h.shape[0]))
    return gtsam.LinearContainerFactor(jacobian, origin), (h, sigma_m * sigma_m)


def depth_row_factor(
    key: int, h: Vector, depth_m: float, variance_m2: float
) -> gtsam.LinearContainerFactor:
    """A linearised depth reading h x = `depth_m` (with the depth bias: the reading less
    h(x_lin) - h x_lin) with the variance it acts with (its robust weight applied:
    `robust_variance` at the linearisation point), as one linear row in absolute
    coordinates. GTSAM's `noiseModel.Robust` wraps only nonlinear factors and
    relinearisation is off, so this is the same reading the robust prior on p is."""
    sigma = math.sqrt(variance_m2)
    jacobian = gtsam.JacobianFactor(
        key, (h / sigma)[None, :], np.array([depth_m / sigma]), _unit(1)
    )
    origin = gtsam.Values()
    origin.insert(key, np.zeros(h.shape[0]))
    return gtsam.LinearContainerFactor(jacobian, origin)


def on_p_prior(key: int, mean: Vector, precision_on_p: float) -> gtsam.PriorFactorVector:
    """A Gaussian reading of p alone: `PriorFactorVector` with precision 0 elsewhere."""
    precisions = np.zeros(mean.shape[0])
    precisions[0] = precision_on_p
    return gtsam.PriorFactorVector(key, mean, gtsam.noiseModel.Diagonal.Precisions(precisions))


def mestimator(kind: str, threshold: float) -> gtsam.noiseModel.mEstimator.Base | None:
    """The robust loss on whitened depth residuals (threshold in sigmas); None = Gaussian."""
    mest = gtsam.noiseModel.mEstimator
    if kind == "huber":
        return mest.Huber.Create(threshold)
    if kind == "cauchy":
        return mest.Cauchy.Create(threshold)
    if kind == "tukey":
        return mest.Tukey.Create(threshold)
    return None


def robust_variance(
    loss: gtsam.noiseModel.mEstimator.Base | None, residual_m: float, sigma_m: float
) -> float:
    """sigma^2 / w: the variance a robust reading acts with, w = rho'(e) / e the loss's
    weight at the whitened residual e = |residual| / sigma (sigma^2 without a loss; inf for
    a Tukey weight of 0)."""
    variance = sigma_m * sigma_m
    if loss is None:
        return variance
    weight = float(loss.weight(abs(residual_m) / sigma_m))  # type: ignore[attr-defined]
    return variance / weight if weight > 0.0 else math.inf
