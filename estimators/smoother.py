"""A fixed-lag GTSAM smoother of the C-B distance: iSAM2 (`IncrementalFixedLagSmoother`) by
default, `BatchFixedLagSmoother` with `smoother.backend: batch`.

State per frame k: one key X(k) holding the 2-vector x_k = [p_k, v_k] (distance in metres,
rate in m/s). One key per frame rather than scalar keys P(k), V(k): the motion factor with
its full 2x2 covariance couples p_{k-1}, v_{k-1}, p_k and v_k in every whitened row, and the
Python wrapper builds `JacobianFactor`s on at most three keys; with vector keys it is an
exact two-key factor, and the joint marginal of (p_k, v_k) that the gate needs is one
`marginalCovariance(X(k))` call.

Factors (all built-in; no Python `CustomFactor`):

- motion: the constant-velocity, white-acceleration model x_k = F x_{k-1} + w,
  w ~ N(0, Q(dt)), Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]], q = accel_sigma_mps2^2, as a
  whitened linear `JacobianFactor` L^-1 (x_k - F x_{k-1}) (Q = L L^T) in a
  `LinearContainerFactor` whose linearisation point is zero: GTSAM relinearises a contained
  Jacobian at c by b' = b - A (c - x_lin), so with x_lin = 0 the factor is
  ||A c - b|| in absolute coordinates wherever iSAM2 linearises (without a linearisation
  point it would be applied to the increment, and its `error` would be 0).
- keypoint: `PriorFactorVector` on X(k) with precisions [1/sigma^2, 0] (the rate unobserved).
- depth: the same with the precisions wrapped in `noiseModel.Robust` (Huber by default,
  Cauchy or Tukey, threshold in sigmas; none = Gaussian). GTSAM reweights by the norm of the
  whitened residual, which is |z - p| / sigma here because the rate row has precision 0.
- first frame: p from the first usable reading (depth preferred; both readings become
  factors), v with a prior N(0, initial_rate_sigma_mps^2).

Ego motion (`use_ego_velocity`, docs/scale-and-ego.md): the state's rate is the person's
own and the camera's travel over the interval (`EgoInput.displacement_m`) is a known input
on the motion factor's right-hand side, b = W [travel, 0]; the prediction for the gate and
the coasting prediction add it too; `Estimate.rate_mps` (and the smoothed one) report the
distance's rate v + u.

Scale (`scale.enabled`, docs/scale-and-ego.md): the key X(k) is the 3-vector [p, v, s], s the
person's scale (one copy per frame, so no variable outlives the window and marginalisation
stays sound). The motion factor gains a third row, the random walk s_k - s_{k-1} with
variance sigma_rw^2 dt (`motion_factor3`; sigma floored at `MIN_SCALE_RANDOM_WALK`). The
keypoint reading h = p / s is linearised once, at the prediction corrected by this frame's
depth (where the EKF linearises it), as a linear `JacobianFactor` row (`keypoint_factor`).
Only a frame with a used depth reading within `teach_max_depth_m` teaches s; on any other
frame each reading is of p alone (the depth's robust factor; the keypoint as a prior on p,
s kp with variance (s sigma)^2 + (kp sigma_s)^2), so s moves only through its correlation
with p (the EKF's consider update leaves it alone; no factor can zero a gain row). Rows
made orthogonal to s instead never shrank Cov(p, s), the motion model pumped it, and p's
variance grew without bound past the teaching range (docs/scale-and-ego.md). A change of
target (`scale.reset: new_track`) cuts the random walk's link for that frame: its third
row becomes the prior s_k ~ N(initial, initial_sigma^2 + sigma_rw^2 dt)
(`stats.scale_resets`); p, v and the window are kept. A track lost for more than
`max_gap_s` (the same person) keeps s when the window restarts.
`scale_estimate` gives (s, sigma_s); `state` the [p, v] block, `joint_state` all of it.

Gate: before adding a depth factor, the prediction F x_{k-1}, F P F^T + Q from the last
online estimate (its joint marginal) gives y = z - p^- and S = P^-_pp + R for `make_gate`;
the same-frame keypoint is not part of the prediction (as in the EKF).

Gaps: frames without readings still add X(k) and its motion factor (the system stays
determined: Q is full rank). When more than `max_gap_s` has passed since the last frame with
a used reading, the track is lost: the window is dropped and, until a reading arrives, the
estimate is the closed-form constant-velocity prediction (exactly what the graph would give
with no readings, since Q(a + b) = F(b) Q(a) F(b)^T + Q(b)), with no GTSAM work and no memory
use; the next reading starts a new window from that reading as at the first frame (counted
in `track_restarts`), because a rate extrapolated over seconds of no data is not worth
keeping. A depth reading that the gate keeps rejecting for longer than `max_gap_s` is
therefore taken as the new track.

Failures: any GTSAM exception (RuntimeError: IndeterminantLinearSystem, a missing key) or a
non-finite result is counted in `stats.solver_recoveries`; the window is rebuilt from the
last good estimate with a prior N(x, 2 P) (inflated: the solver state that failed cannot be
trusted) and the frame is retried once; if that fails too the frame's readings are skipped
and the estimate is the prediction.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from typing import ClassVar, NamedTuple

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X
from numpy.typing import NDArray

from estimators.base import (
    Capabilities,
    EstimatorStats,
    MeasurementGuard,
    Readings,
    credible,
    credible_smoothed,
    dropped_estimate,
)
from estimators.config import EstimatorConfig
from estimators.gates import Gate, JumpWatch, make_gate
from estimators.records import Estimate, Measurement, SmoothedEstimate
from estimators.scale import (
    EgoInput,
    TargetWatch,
    keypoint_jacobian,
    keypoint_model,
    readings_config,
    teaches_scale,
)

__all__ = [
    "BACKENDS",
    "MIN_SCALE_RANDOM_WALK",
    "ROBUST_KINDS",
    "FixedLagSmoother",
    "keypoint_factor",
    "motion_factor",
    "motion_factor3",
    "whitened_motion",
]

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

BACKENDS = ("incremental", "batch")
ROBUST_KINDS = ("huber", "cauchy", "tukey", "none")

# Inflation of the last good covariance when the window is rebuilt after a solver failure.
RECOVERY_INFLATION = 2.0

_GTSAM_ERRORS = (RuntimeError, ValueError, IndexError)
_ZERO2 = np.zeros(2)
_UNIT2 = gtsam.noiseModel.Unit.Create(2)
_ZERO3 = np.zeros(3)
_UNIT1 = gtsam.noiseModel.Unit.Create(1)
_UNIT3 = gtsam.noiseModel.Unit.Create(3)
_E0_3 = np.array([1.0, 0.0, 0.0])  # the row of a reading of p in [p, v, s]

# `scale.enabled`: the smoother's floor on the scale's random walk, per sqrt(s). The motion
# factor is whitened by Q^-1/2, so Q_ss = sigma^2 dt must be > 0; 1e-6 drifts 6e-5 in an
# hour, nothing next to the EKF's exact zero.
MIN_SCALE_RANDOM_WALK = 1e-6
# A keypoint whose correction would leave s below this is not used (counted in
# `stats.invalid_keypoints`), as in the EKF (s must stay > 0 for h = p / s).
_MIN_SCALE = 1e-3

Row = tuple[NDArray[np.float64], float]  # (h, R): a linear reading h x with variance R


class _Frame(NamedTuple):
    key: int
    t_s: float
    t_ns: int
    ego_mps: float = 0.0  # the frame's ego velocity (`use_ego_velocity`), m/s


def transition(dt_s: float) -> Matrix:
    """F(dt) = [[1, dt], [0, 1]] for an interval of `dt_s` seconds."""
    return np.array([[1.0, dt_s], [0.0, 1.0]])


def process_noise(dt_s: float, accel_sigma_mps2: float) -> Matrix:
    """Q(dt) of white acceleration with density q = accel_sigma^2 (m^2/s^3) over `dt_s`."""
    q = accel_sigma_mps2 * accel_sigma_mps2
    return q * np.array([[dt_s**3 / 3.0, dt_s**2 / 2.0], [dt_s**2 / 2.0, dt_s]])


def whitened_motion(dt_s: float, accel_sigma_mps2: float) -> tuple[Matrix, Matrix]:
    """(A1, A2) with A1 x_{k-1} + A2 x_k = L^-1 (x_k - F x_{k-1}), Q = L L^T.

    Closed-form Cholesky of Q: L11 = sqrt(q dt^3/3), L21 = (q dt^2/2) / L11 and
    L22 = sqrt(q dt - L21^2) = sqrt(q dt / 4).
    """
    q = accel_sigma_mps2 * accel_sigma_mps2
    l11 = math.sqrt(q * dt_s**3 / 3.0)
    l21 = q * dt_s**2 / 2.0 / l11
    l22 = math.sqrt(q * dt_s / 4.0)
    w11, w21, w22 = 1.0 / l11, -l21 / (l11 * l22), 1.0 / l22  # W = L^-1, lower triangular
    A2 = np.array([[w11, 0.0], [w21, w22]])
    A1 = -np.array([[w11, w11 * dt_s], [w21, w21 * dt_s + w22]])  # -W F
    return A1, A2


def motion_factor(
    key_prev: int, key: int, dt_s: float, accel_sigma_mps2: float, travel_m: float = 0.0
) -> gtsam.LinearContainerFactor:
    """The constant-velocity factor between X(k-1) and X(k) (see the module docstring).

    `travel_m`: the camera's own travel away from the person over the interval, a known
    input (`use_ego_velocity`): the residual is W (x_k - F x_{k-1} - [travel, 0]), so the
    right-hand side is b = W [travel, 0] with W = A2 (docs/scale-and-ego.md).
    """
    A1, A2 = whitened_motion(dt_s, accel_sigma_mps2)
    b = _ZERO2 if travel_m == 0.0 else A2 @ np.array([travel_m, 0.0])
    jacobian = gtsam.JacobianFactor(key_prev, A1, key, A2, b, _UNIT2)
    origin = gtsam.Values()
    origin.insert(key_prev, _ZERO2)
    origin.insert(key, _ZERO2)
    return gtsam.LinearContainerFactor(jacobian, origin)


# --- the three-component state [p, v, s] (`scale.enabled`) ------------------------------


def scale_variance(dt_s: float, random_walk_sigma_per_sqrt_s: float) -> float:
    """Q_ss = sigma^2 dt of the scale's random walk over `dt_s` (sigma floored at
    `MIN_SCALE_RANDOM_WALK`)."""
    sigma = max(random_walk_sigma_per_sqrt_s, MIN_SCALE_RANDOM_WALK)
    return sigma * sigma * dt_s


def transition3(dt_s: float, reset: bool = False) -> Matrix:
    """F(dt) of [p, v, s]: [[1, dt, 0], [0, 1, 0], [0, 0, 1]]; with `reset` the s row is 0
    (a new person's s does not depend on the previous one)."""
    return np.array([[1.0, dt_s, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0 if reset else 1.0]])


def process_noise3(dt_s: float, accel_sigma_mps2: float, var_s: float) -> Matrix:
    """Q (3x3) = blockdiag(Q_cv(dt), var_s): `var_s` is the random walk's sigma^2 dt, or on
    a reset the variance of the scale's new prior."""
    Q = np.zeros((3, 3))
    Q[:2, :2] = process_noise(dt_s, accel_sigma_mps2)
    Q[2, 2] = var_s
    return Q


def motion_factor3(
    key_prev: int,
    key: int,
    dt_s: float,
    accel_sigma_mps2: float,
    var_s: float,
    travel_m: float = 0.0,
    reset_scale: float | None = None,
) -> gtsam.LinearContainerFactor:
    """The motion factor on [p, v, s]: W (x_k - F x_{k-1} - u), Q = blockdiag(Q_cv, var_s),
    W = Q^-1/2 block-diagonal, as one exact linear `JacobianFactor` (see `motion_factor`).

    Rows 1-2: constant velocity with the known input u_p = `travel_m`. Row 3: the scale's
    random walk s_k - s_{k-1} with variance `var_s`; with `reset_scale` (a new target) the
    between-link is cut and row 3 is a prior s_k ~ N(reset_scale, var_s) instead.
    """
    A1cv, A2cv = whitened_motion(dt_s, accel_sigma_mps2)
    w_s = 1.0 / math.sqrt(var_s)
    A1 = np.zeros((3, 3))
    A2 = np.zeros((3, 3))
    A1[:2, :2], A2[:2, :2] = A1cv, A2cv
    A2[2, 2] = w_s
    b = np.zeros(3)
    if travel_m != 0.0:
        b[:2] = A2cv @ np.array([travel_m, 0.0])
    if reset_scale is None:
        A1[2, 2] = -w_s
    else:
        b[2] = w_s * reset_scale
    jacobian = gtsam.JacobianFactor(key_prev, A1, key, A2, b, _UNIT3)
    origin = gtsam.Values()
    origin.insert(key_prev, _ZERO3)
    origin.insert(key, _ZERO3)
    return gtsam.LinearContainerFactor(jacobian, origin)


def keypoint_factor(
    key: int, keypoint_m: float, sigma_m: float, x_lin: Vector
) -> tuple[gtsam.LinearContainerFactor, Row]:
    """The keypoint reading h(x) = p / s linearised at `x_lin` = [p, v, s]: the whitened row
    (H x - (kp - h(x_lin) + H x_lin)) / sigma, H = [1/s, 0, -p/s^2], as a linear
    `JacobianFactor` in absolute coordinates (zero linearisation point, see
    `motion_factor`). Returns the factor and (H, sigma^2) for the covariance recursion.
    """
    p, s = float(x_lin[0]), float(x_lin[2])
    h_p, h_s = keypoint_jacobian(p, s)
    H = np.array([h_p, 0.0, h_s])
    # kp ~ h(x_lin) + H (x - x_lin): a linear reading of H x equal to kp - h(x_lin) + H x_lin.
    z = keypoint_m - keypoint_model(p, s) + h_p * p + h_s * s
    jacobian = gtsam.JacobianFactor(key, (H / sigma_m)[None, :], np.array([z / sigma_m]), _UNIT1)
    origin = gtsam.Values()
    origin.insert(key, _ZERO3)
    return gtsam.LinearContainerFactor(jacobian, origin), (H, sigma_m * sigma_m)


def _scalar_update(x: Vector, P: Matrix, h: Vector, y: float, R: float) -> tuple[Vector, Matrix]:
    """Kalman update of (x, P) with a linear reading of row h, innovation y, variance R."""
    Ph = P @ h
    S = float(h @ Ph) + R
    return x + Ph * (y / S), P - np.outer(Ph, Ph) / S


def _estimate_vector(solver: gtsam.IncrementalFixedLagSmoother, key: int) -> Vector:
    """The current estimate of one vector variable. gtsam 4.3.0 wraps it on the smoother;
    4.3a1 (the only gtsam wheel for a Jetson's Python 3.10) only on its iSAM2, which the
    smoother's accessor returns as a copy: slower, the same numbers."""
    method = getattr(solver, "calculateEstimateVector", None)
    if method is not None:
        return np.asarray(method(key), dtype=np.float64)
    return np.asarray(solver.getISAM2().calculateEstimateVector(key), dtype=np.float64)


class FixedLagSmoother:
    """Fixed-lag smoother on [distance, rate] (and the person's scale with `scale.enabled`):
    one `Estimate` per `Measurement`, with the smoothed estimate of the oldest frame still in
    the window (about `lag_s` ago).

    Attributes:
        config: the estimator configuration (`config.smoother`, `config.gate`, noise models).
        stats: counters of used, gated, invalid and dropped readings and solver recoveries.
        track_restarts: windows started anew after more than `max_gap_s` without a reading.
    """

    capabilities: ClassVar[Capabilities] = Capabilities(smoothed=True, scale=True, ego_input=True)

    def __init__(self, config: EstimatorConfig) -> None:
        cfg = config.smoother
        if cfg.backend not in BACKENDS:
            raise ValueError(
                f"unknown smoother backend {cfg.backend!r}; known backends: {', '.join(BACKENDS)}"
            )
        if cfg.robust not in ROBUST_KINDS:
            raise ValueError(
                f"unknown smoother robust loss {cfg.robust!r}; known losses: "
                f"{', '.join(ROBUST_KINDS)}"
            )
        for name in ("robust_threshold", "accel_sigma_mps2", "initial_rate_sigma_mps", "max_gap_s"):
            value = getattr(cfg, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"smoother.{name} must be a positive number, got {value}")
        self.config = config
        # The person's scale (docs/scale-and-ego.md): the state is [p, v, s], 3-vector keys.
        self._scaled = config.scale.enabled
        self._target = TargetWatch()
        self._reset_scale = False  # this frame starts a new target (`scale.reset`)
        self._keypoint_invalid = False  # this frame's keypoint was not usable (`_add_keypoint3`)
        self.stats = EstimatorStats()
        self.track_restarts = 0
        # The drone's own motion as a known input (docs/scale-and-ego.md): the state's rate is
        # the person's own; `_travel_m` is this frame's camera travel, `_frame_ego_mps` the
        # ego velocity of the newest frame in the state.
        self._ego = EgoInput(self.stats) if config.use_ego_velocity else None
        self._travel_m = 0.0
        self._frame_ego_mps = 0.0
        self._guard = MeasurementGuard(readings_config(config), self.stats)
        self._gate: Gate = make_gate(config.gate, self.stats)
        self._jump = JumpWatch(config.gate)
        self._mestimator = _mestimator(cfg.robust, cfg.robust_threshold)
        self._solver: gtsam.FixedLagSmoother | None = None
        self._window: deque[_Frame] = deque()
        self._window_full = False
        # `stats.smoothed_skipped`: the stamp of the newest frame reported as smoothed, and
        # the frames counted when a window was dropped, uncounted if the rebuilt window takes
        # them back (`_reseed`, the retried frame).
        self._reported_t_ns: int | None = None
        self._dropped_unreported: set[int] = set()
        # Covariance recursion over the window, oldest first (see `_solve`): P_{j|k} and
        # Cov(x_j, x_k | readings to k) for every frame j in the window, shape (n, d, d).
        d = 3 if self._scaled else 2
        self._smoothed_P = np.zeros((0, d, d))
        self._cross_P = np.zeros((0, d, d))
        self._key = -1
        self._t0_ns: int | None = None
        self._x: Vector | None = None
        self._P: Matrix | None = None
        self._t_s = 0.0
        self._t_ns = 0
        self._last_reading_t_ns = 0
        self._last: Estimate | None = None

    # --- what the contract tests (and a reader) need to rebuild the model -----------------

    def transition(self, dt_s: float) -> Matrix:
        """F(dt) = [[1, dt], [0, 1]] for an interval of `dt_s` seconds."""
        return transition(dt_s)

    def process_noise(self, dt_s: float) -> Matrix:
        """Q (2x2; m^2, m^2/s, m^2/s^2) of the motion factor over `dt_s` seconds."""
        return process_noise(dt_s, self.config.smoother.accel_sigma_mps2)

    def initial_covariance(self, sigma_m: float | None = None) -> Matrix:
        """P0 (2x2) of the state [reading, 0] set by the first usable reading.

        The distance has that reading's variance `sigma_m`^2 (the reading is a factor on
        p_0, not an extra prior), the rate `initial_rate_sigma_mps`^2. Further readings of
        the first frame are measurements on top of this.
        """
        if sigma_m is None:
            raise ValueError("the smoother's P0 depends on the first reading's sigma_m")
        rate_sigma = self.config.smoother.initial_rate_sigma_mps
        return np.diag([sigma_m * sigma_m, rate_sigma * rate_sigma])

    @property
    def state(self) -> tuple[Vector, Matrix] | None:
        """Copies of the online (x, P) of [p, v], or None before initialisation (with
        `scale.enabled`, the [p, v] block, as the EKF's `state`; see `joint_state`)."""
        if self._x is None or self._P is None:
            return None
        return self._x[:2].copy(), self._P[:2, :2].copy()

    @property
    def joint_state(self) -> tuple[Vector, Matrix] | None:
        """Copies of the whole online (x, P): [p, v] or, with `scale.enabled`, [p, v, s]."""
        if self._x is None or self._P is None:
            return None
        return self._x.copy(), self._P.copy()

    @property
    def scale_estimate(self) -> tuple[float, float] | None:
        """(s, sigma_s) of the person's scale at the newest frame; None without
        `scale.enabled` or before initialisation."""
        if not self._scaled or self._x is None or self._P is None:
            return None
        return float(self._x[2]), math.sqrt(float(self._P[2, 2]))

    @property
    def window_stamps_ns(self) -> list[int]:
        """Stamps of the frames in the smoother's window, oldest first."""
        return [frame.t_ns for frame in self._window]

    # --- the Estimator protocol -------------------------------------------------------------

    def reset(self) -> None:
        """Forget the state, the window, the gate's history and the stamps (counters kept)."""
        self._guard.reset()
        self._forget()

    def forget_track(self) -> None:
        """A person lost (the frame loop's `lost`): forget the state, the window and the
        gate's history; keep the stamps and the history of depth readings that judges the
        next keypoint (`keypoint_check`), as a track restart after `max_gap_s` does."""
        self._forget(keep_history=True)

    def _forget(self, *, keep_history: bool = False) -> None:
        """Forget the state, the window and the gate's history, not the stamps."""
        if not keep_history:
            self._guard.reset(keep_stamp=True)
        self._gate.reset()
        self._jump.reset()
        self._drop_window()
        self._reported_t_ns = None
        self._dropped_unreported.clear()
        self._key = -1
        self._t0_ns = None
        self._x = None
        self._P = None
        self._last = None
        self._travel_m = 0.0
        self._frame_ego_mps = 0.0
        self._target.reset()
        self._reset_scale = False
        if self._ego is not None:
            self._ego.reset()

    def update(self, measurement: Measurement) -> Estimate:
        """Add this frame's variables and factors, solve, and return the estimates."""
        t_ns = measurement.t_ns
        dt_s = self._guard.admit(t_ns)
        if dt_s == MeasurementGuard.DROP:
            return dropped_estimate(self._last, t_ns)
        self.stats.updates += 1
        keypoint_scale = None
        if self._scaled:
            new_target = self._target.changed(measurement.track_id)  # called on every frame
            self._reset_scale = (
                new_target and self._x is not None and self.config.scale.reset == "new_track"
            )
            self.stats.scale_resets += self._reset_scale
            # The keypoint cross-check judges the calibrated keypoint s kp: the newest
            # frame's scale, or the prior's before the first frame and on a new target.
            current = self.scale_estimate
            if current is None or self._reset_scale:
                current = (self.config.scale.initial, self.config.scale.initial_sigma)
            keypoint_scale = current
        readings = self._guard.readings(measurement, keypoint_scale)
        ego = self._ego
        self._travel_m = 0.0 if ego is None else ego.displacement_m(measurement, dt_s)
        if self._t0_ns is None:
            self._t0_ns = t_ns
        # Seconds since the first stamp: small doubles keep sub-microsecond resolution.
        t_s = (t_ns - self._t0_ns) * 1e-9
        has_reading = readings.depth_m is not None or readings.keypoint_m is not None
        if self._x is None or self._P is None:
            estimate = self._start(t_ns, t_s, readings) if has_reading else None
            if estimate is None:
                return Estimate.uninitialized(t_ns)
        else:
            assert dt_s is not None  # an initialised smoother has admitted a stamp before
            gap_s = (t_ns - self._last_reading_t_ns) * 1e-9
            if gap_s > self.config.smoother.max_gap_s:
                if has_reading:
                    self.track_restarts += 1
                    estimate = self._start(t_ns, t_s, readings, dt_s)
                else:
                    estimate = self._coast(t_ns, t_s, dt_s)
            else:
                estimate = self._step(t_ns, t_s, dt_s, readings, self._x, self._P)
        if ego is not None:
            self._frame_ego_mps = ego.current_mps
            # The state's rate is the person's own; the estimate reports the distance's.
            estimate = dataclasses.replace(estimate, rate_mps=estimate.rate_mps + ego.current_mps)
        if not credible(estimate):
            self.stats.incredible_states += 1
            self._forget()
            return Estimate.uninitialized(t_ns)
        smoothed = estimate.smoothed
        if smoothed is not None and not credible_smoothed(smoothed):
            self.stats.smoothed_skipped += 1
            estimate = dataclasses.replace(estimate, smoothed=None)
        self._last = estimate
        return estimate

    # --- frames -------------------------------------------------------------------------------

    def _start(self, t_ns: int, t_s: float, r: Readings, dt_s: float | None = None) -> Estimate:
        """A new window from this frame's readings (the first frame, or after a long gap;
        `dt_s`: the interval since the previous frame, None for the first)."""
        if self._scaled:
            return self._start3(t_ns, t_s, r, dt_s)
        self._drop_window()
        self._gate.reset()
        self._jump.reset()
        if r.depth_m is not None and r.depth_sigma_m is not None:
            p0, sigma0 = r.depth_m, r.depth_sigma_m
            # Seed the gate's history (the paper gate needs the previous reading); the state
            # starts at this reading, so the innovation is 0 and every gate accepts it.
            self._gate.accept(t_ns, p0, 0.0, 2.0 * sigma0 * sigma0)
        else:
            assert r.keypoint_m is not None and r.keypoint_sigma_m is not None
            p0, sigma0 = r.keypoint_m, r.keypoint_sigma_m
        rate_sigma = self.config.smoother.initial_rate_sigma_mps
        x0 = np.array([p0, 0.0])
        key = self._next_key()
        graph = gtsam.NonlinearFactorGraph()
        graph.add(
            gtsam.PriorFactorVector(
                key, _ZERO2, gtsam.noiseModel.Diagonal.Precisions(np.array([0.0, rate_sigma**-2]))
            )
        )
        depth_var = self._add_depth(graph, key, r, x0)
        keypoint_var = self._add_keypoint(graph, key, r)
        depth_used, keypoint_used = depth_var is not None, keypoint_var is not None
        try:
            self._solver = self._new_solver()
            x, P, smoothed = self._solve(graph, key, x0, t_s, t_ns, None, [])
        except _GTSAM_ERRORS:
            # A prior on both components and a reading: this cannot be singular, but never
            # crash: start from the reading with P0 and no window.
            self.stats.solver_recoveries += 1
            self._drop_window()
            x, P, smoothed = x0, self.initial_covariance(sigma0), None
        self._x, self._P, self._t_s, self._t_ns = x, P, t_s, t_ns
        self._last_reading_t_ns = t_ns
        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        return self._estimate(t_ns, depth_used, keypoint_used, False, smoothed)

    def _start3(self, t_ns: int, t_s: float, r: Readings, dt_s: float | None) -> Estimate:
        """`_start` on [p, v, s]: the scale's prior is the config's (first frame, new
        target) or the scale carried over the gap (the same person), plus its random walk."""
        self._drop_window()
        self._gate.reset()
        self._jump.reset()
        s0, var_s0 = self._scale_prior(dt_s)
        rate_sigma = self.config.smoother.initial_rate_sigma_mps
        depth = r.depth_m is not None and r.depth_sigma_m is not None
        if r.depth_m is not None and r.depth_sigma_m is not None:
            p0, var_p0 = r.depth_m, r.depth_sigma_m * r.depth_sigma_m
            self._gate.accept(t_ns, p0, 0.0, 2.0 * var_p0)  # as in `_start`
        else:
            assert r.keypoint_m is not None and r.keypoint_sigma_m is not None
            # The keypoint alone: p0 = s0 kp with the variance of the prior on p the
            # keypoint factor becomes (see `_add_keypoint3`).
            p0 = s0 * r.keypoint_m
            var_p0 = (s0 * r.keypoint_sigma_m) ** 2 + r.keypoint_m**2 * var_s0
        x0 = np.array([p0, 0.0, s0])
        P0 = np.diag([var_p0, rate_sigma * rate_sigma, var_s0])
        key = self._next_key()
        graph = gtsam.NonlinearFactorGraph()
        graph.add(
            gtsam.PriorFactorVector(
                key,
                np.array([0.0, 0.0, s0]),
                gtsam.noiseModel.Diagonal.Precisions(np.array([0.0, rate_sigma**-2, 1.0 / var_s0])),
            )
        )
        depth_var = self._add_depth(graph, key, r, x0)
        # x0 already holds the depth reading, so the keypoint is linearised there.
        teach = depth and teaches_scale(self.config.scale, r.depth_m, r.teaches)
        self._keypoint_invalid = False
        keypoint_row = self._add_keypoint3(graph, key, r, x0, P0, teach)
        self.stats.invalid_keypoints += self._keypoint_invalid
        depth_used, keypoint_used = depth_var is not None, keypoint_row is not None
        try:
            self._solver = self._new_solver()
            x, P, smoothed = self._solve(graph, key, x0, t_s, t_ns, None, [])
        except _GTSAM_ERRORS:
            self.stats.solver_recoveries += 1  # as in `_start`
            self._drop_window()
            x, P, smoothed = x0, P0, None
            keypoint_used = keypoint_used and r.depth_m is None
        self._x, self._P, self._t_s, self._t_ns = x, P, t_s, t_ns
        self._last_reading_t_ns = t_ns
        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        return self._estimate(t_ns, depth_used, keypoint_used, False, smoothed)

    def _scale_prior(self, dt_s: float | None) -> tuple[float, float]:
        """(mean, variance) of the scale at a window's first frame: the config's prior on the
        first frame and on a new target, else the current scale; plus the random walk over
        `dt_s` where there was a previous frame (the EKF's reset-then-predict)."""
        cfg = self.config.scale
        walk = 0.0 if dt_s is None else scale_variance(dt_s, cfg.random_walk_sigma_per_sqrt_s)
        if self._x is None or self._P is None or self._reset_scale:
            return cfg.initial, cfg.initial_sigma * cfg.initial_sigma + walk
        return float(self._x[2]), float(self._P[2, 2]) + walk

    def _predict(self, dt_s: float, x: Vector, P: Matrix) -> tuple[Vector, Matrix]:
        """x^- = F x + u, P^- = F P F^T + Q over `dt_s` (with the scale: F, Q of
        `_model3`, and on a new target s^- = the scale's prior)."""
        if not self._scaled:
            F = self.transition(dt_s)
            x_pred = F @ x
            x_pred[0] += self._travel_m  # the known input (0 without `use_ego_velocity`)
            return x_pred, F @ P @ F.T + self.process_noise(dt_s)
        F, Q = self._model3(dt_s)
        x_pred = F @ x
        x_pred[0] += self._travel_m
        if self._reset_scale:
            x_pred[2] = self.config.scale.initial
        return x_pred, F @ P @ F.T + Q

    def _model3(self, dt_s: float) -> tuple[Matrix, Matrix]:
        """F and Q of [p, v, s] over `dt_s` for this frame (a new target: `transition3`'s
        reset and Q_ss = the prior's variance plus the walk)."""
        cfg = self.config.scale
        var_s = scale_variance(dt_s, cfg.random_walk_sigma_per_sqrt_s)
        if self._reset_scale:
            var_s += cfg.initial_sigma * cfg.initial_sigma
        F = transition3(dt_s, self._reset_scale)
        return F, process_noise3(dt_s, self.config.smoother.accel_sigma_mps2, var_s)

    def _step(
        self, t_ns: int, t_s: float, dt_s: float, r: Readings, x: Vector, P: Matrix
    ) -> Estimate:
        x_pred, P_pred = self._predict(dt_s, x, P)

        depth_gated = False
        accept_depth = False
        if r.depth_m is not None and r.depth_sigma_m is not None:
            innovation_m = r.depth_m - x_pred[0]  # y = z - H x^-
            innovation_variance_m2 = P_pred[0, 0] + r.depth_sigma_m * r.depth_sigma_m  # S
            accept_depth = self._gate.accept(t_ns, r.depth_m, innovation_m, innovation_variance_m2)
            depth_gated = not accept_depth
        scale = None
        if self._scaled:
            scale = (float(x_pred[2]), math.sqrt(max(float(P_pred[2, 2]), 0.0)))
        predicted = (float(x_pred[0]), float(P_pred[0, 0]))
        if self._jump.frame(r, depth_gated, scale, predicted):
            # Both sensors left the estimate together: a new track from this frame's
            # readings, and (`scale.reset: new_track`) the scale's prior, as for a new target.
            self.stats.jump_restarts += 1
            self._reset_scale = self._scaled and self.config.scale.reset == "new_track"
            return self._start(t_ns, t_s, r, dt_s)
        self.stats.depth_gated += depth_gated

        self._keypoint_invalid = False
        result = self._try_frame(t_ns, t_s, dt_s, r, x_pred, P_pred, accept_depth)
        if result is None:
            self.stats.solver_recoveries += 1
            self._reseed(x, RECOVERY_INFLATION * P)
            result = self._try_frame(t_ns, t_s, dt_s, r, x_pred, P_pred, accept_depth)
        self.stats.invalid_keypoints += self._keypoint_invalid
        if result is None:
            # The rebuilt window failed too: skip this frame's readings, keep the prediction,
            # and rebuild the window from it on the next frame.
            self._drop_window()
            x_new, P_new, smoothed, depth_used, keypoint_used = x_pred, P_pred, None, False, False
        else:
            x_new, P_new, smoothed, depth_used, keypoint_used = result
        self._x, self._P, self._t_s, self._t_ns = x_new, P_new, t_s, t_ns
        if depth_used or keypoint_used:
            self._last_reading_t_ns = t_ns
        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        return self._estimate(t_ns, depth_used, keypoint_used, depth_gated, smoothed)

    def _try_frame(
        self,
        t_ns: int,
        t_s: float,
        dt_s: float,
        r: Readings,
        x_pred: Vector,
        P_pred: Matrix,
        use_depth: bool,
    ) -> tuple[Vector, Matrix, SmoothedEstimate | None, bool, bool] | None:
        """Add X(k) with its factors and solve; None when GTSAM fails or returns non-finite.

        With the scale, the keypoint is linearised where the EKF linearises it: at the
        prediction (`x_pred`, `P_pred`) corrected by this frame's depth factor."""
        if self._scaled:
            return self._try_frame3(t_ns, t_s, dt_s, r, x_pred, P_pred, use_depth)
        if self._solver is None:
            assert self._x is not None and self._P is not None
            self._reseed(self._x, self._P)
        key_prev = X(self._key)
        key = self._next_key()
        graph = gtsam.NonlinearFactorGraph()
        for factor in self._motion_factors(key_prev, key, dt_s):
            graph.add(factor)
        depth_var = self._add_depth(graph, key, r, x_pred) if use_depth else None
        keypoint_var = self._add_keypoint(graph, key, r)
        variances = [v for v in (depth_var, keypoint_var) if v is not None]
        try:
            x, P, smoothed = self._solve(graph, key, x_pred, t_s, t_ns, dt_s, variances)
        except _GTSAM_ERRORS:
            return None
        return x, P, smoothed, depth_var is not None, keypoint_var is not None

    def _try_frame3(
        self,
        t_ns: int,
        t_s: float,
        dt_s: float,
        r: Readings,
        x_pred: Vector,
        P_pred: Matrix,
        use_depth: bool,
    ) -> tuple[Vector, Matrix, SmoothedEstimate | None, bool, bool] | None:
        """`_try_frame` on [p, v, s]."""
        if self._solver is None:
            assert self._x is not None and self._P is not None
            self._reseed(self._x, self._P)
        key_prev = X(self._key)
        key = self._next_key()
        graph = gtsam.NonlinearFactorGraph()
        for factor in self._motion_factors(key_prev, key, dt_s):
            graph.add(factor)
        rows: list[Row] = []
        x_lin, P_lin, teach = x_pred, P_pred, False
        depth_var = None
        if use_depth and r.depth_m is not None and r.depth_sigma_m is not None:
            depth_var = self._depth_variance(r.depth_m, r.depth_sigma_m, x_pred)
            teach = math.isfinite(depth_var) and teaches_scale(
                self.config.scale, r.depth_m, r.teaches
            )
            if math.isfinite(depth_var):
                self._add_depth(graph, key, r, x_pred)  # the robust factor on p
                rows.append((_E0_3, depth_var))
                # The depth acts as a linear reading: the keypoint's linearisation point.
                y = r.depth_m - float(x_pred[0])
                x_lin, P_lin = _scalar_update(x_pred, P_pred, _E0_3, y, depth_var)
        keypoint_row = self._add_keypoint3(graph, key, r, x_lin, P_lin, teach)
        if keypoint_row is not None:
            rows.append(keypoint_row)
        try:
            x, P, smoothed = self._solve(graph, key, x_pred, t_s, t_ns, dt_s, [], rows)
        except _GTSAM_ERRORS:
            return None
        return x, P, smoothed, depth_var is not None, keypoint_row is not None

    def _coast(self, t_ns: int, t_s: float, dt_s: float) -> Estimate:
        """The track is lost: closed-form prediction, no window."""
        assert self._x is not None and self._P is not None
        if self._scaled:
            self._drop_window()
            self._x, self._P = self._predict(dt_s, self._x, self._P)
            self._t_s, self._t_ns = t_s, t_ns
            return self._estimate(t_ns, False, False, False, None)
        self._drop_window()
        F = self.transition(dt_s)
        self._x = F @ self._x
        self._x[0] += self._travel_m
        self._P = F @ self._P @ F.T + self.process_noise(dt_s)
        self._t_s, self._t_ns = t_s, t_ns
        return self._estimate(t_ns, False, False, False, None)

    def _reseed(self, x: Vector, P: Matrix) -> None:
        """A new window holding the last frame X(key) with the prior N(x, P)."""
        self._drop_window()
        self._solver = self._new_solver()
        key = X(self._key)
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.PriorFactorVector(key, x, gtsam.noiseModel.Gaussian.Covariance(P)))
        values = gtsam.Values()
        values.insert(key, x)
        try:
            self._solver.update(graph, values, {key: self._t_s})
        except _GTSAM_ERRORS:
            self._solver = None  # the retry in `_step` then fails and keeps the prediction
            return
        self._append(_Frame(key, self._t_s, self._t_ns, self._frame_ego_mps))
        self._smoothed_P = P[None].copy()
        self._cross_P = P[None].copy()

    # --- factors --------------------------------------------------------------------------

    def _motion_factors(self, key_prev: int, key: int, dt_s: float) -> list[gtsam.NonlinearFactor]:
        """The factors linking X(k-1) and X(k) (a method so that tests can break it)."""
        if self._scaled:
            cfg = self.config.scale
            var_s = scale_variance(dt_s, cfg.random_walk_sigma_per_sqrt_s)
            reset = None
            if self._reset_scale:
                var_s += cfg.initial_sigma * cfg.initial_sigma
                reset = cfg.initial
            accel = self.config.smoother.accel_sigma_mps2
            return [motion_factor3(key_prev, key, dt_s, accel, var_s, self._travel_m, reset)]
        return [
            motion_factor(
                key_prev, key, dt_s, self.config.smoother.accel_sigma_mps2, self._travel_m
            )
        ]

    def _add_depth(
        self, graph: gtsam.NonlinearFactorGraph, key: int, r: Readings, x_lin: Vector
    ) -> float | None:
        """Add the depth factor; return the variance it acts with (m^2), None if no reading.

        The robust factor is linearised once, at `x_lin` (the initial value of X(k)), and
        never again (relinearisation is off): GTSAM then weights it by w = rho'(e) / e of
        the whitened residual e there, i.e. it is a linear reading with variance
        sigma^2 / w (inf for a Tukey weight of 0).
        """
        if r.depth_m is None or r.depth_sigma_m is None:
            return None
        variance = r.depth_sigma_m * r.depth_sigma_m
        noise: gtsam.noiseModel.Base = gtsam.noiseModel.Diagonal.Precisions(
            self._on_p(1.0 / variance)
        )
        if self._mestimator is not None:
            noise = gtsam.noiseModel.Robust.Create(self._mestimator, noise)
            variance = self._depth_variance(r.depth_m, r.depth_sigma_m, x_lin)
        graph.add(gtsam.PriorFactorVector(key, self._on_p(r.depth_m), noise))
        return variance

    def _depth_variance(self, depth_m: float, sigma_m: float, x_lin: Vector) -> float:
        """sigma^2 / w: the variance a depth reading acts with, w = rho'(e) / e the robust
        weight at the whitened residual e = |z - p| / sigma at `x_lin` (1 without a robust
        loss; inf for a Tukey weight of 0)."""
        variance = sigma_m * sigma_m
        if self._mestimator is None:
            return variance
        e = abs(depth_m - float(x_lin[0])) / sigma_m
        weight = float(self._mestimator.weight(e))  # type: ignore[attr-defined]
        return variance / weight if weight > 0.0 else math.inf

    def _add_keypoint(
        self, graph: gtsam.NonlinearFactorGraph, key: int, r: Readings
    ) -> float | None:
        """Add the keypoint factor; return its variance (m^2), None if no reading."""
        if r.keypoint_m is None or r.keypoint_sigma_m is None:
            return None
        variance = r.keypoint_sigma_m * r.keypoint_sigma_m
        noise = gtsam.noiseModel.Diagonal.Precisions(np.array([1.0 / variance, 0.0]))
        graph.add(gtsam.PriorFactorVector(key, np.array([r.keypoint_m, 0.0]), noise))
        return variance

    def _add_keypoint3(
        self,
        graph: gtsam.NonlinearFactorGraph,
        key: int,
        r: Readings,
        x_lin: Vector,
        P_lin: Matrix,
        teach: bool,
    ) -> Row | None:
        """The keypoint factor on [p, v, s]; its (h, R) for the recursion, None if unused.

        A frame that teaches the scale (`teach`: a used depth within `teach_max_depth_m`)
        gets `keypoint_factor` linearised at `x_lin` (the depth-corrected prediction). Any
        other frame takes the scale as known: a prior on p alone, mean s kp and variance
        (s sigma)^2 + (kp sigma_s)^2 at s, sigma_s of `x_lin`, `P_lin` (the graph analogue
        of the EKF's consider update; docs/scale-and-ego.md). A keypoint that would leave s
        at or below `_MIN_SCALE` is not used (`_keypoint_invalid`, counted by the caller).
        """
        if r.keypoint_m is None or r.keypoint_sigma_m is None:
            return None
        kp, sigma = r.keypoint_m, r.keypoint_sigma_m
        s = float(x_lin[2])
        if not s >= _MIN_SCALE:
            self._keypoint_invalid = True
            return None
        if teach:
            factor, row = keypoint_factor(key, kp, sigma, x_lin)
            h, R = row
            # The EKF's correction from the same point: s must stay positive.
            x_after, P_after = _scalar_update(
                x_lin, P_lin, h, kp - keypoint_model(float(x_lin[0]), s), R
            )
            if not (
                _finite_state(x_after, P_after) and x_after[2] >= _MIN_SCALE and P_after[2, 2] > 0.0
            ):
                self._keypoint_invalid = True
                return None
            graph.add(factor)
            return row
        mean = s * kp
        variance = (s * sigma) ** 2 + kp * kp * float(P_lin[2, 2])
        if not (math.isfinite(mean) and math.isfinite(variance) and variance > 0.0):
            self._keypoint_invalid = True
            return None
        noise = gtsam.noiseModel.Diagonal.Precisions(self._on_p(1.0 / variance))
        graph.add(gtsam.PriorFactorVector(key, self._on_p(mean), noise))
        return _E0_3, variance

    def _on_p(self, value: float) -> Vector:
        """[value, 0] or, with the scale, [value, 0, 0]."""
        if self._scaled:
            return np.array([value, 0.0, 0.0])
        return np.array([value, 0.0])

    # --- the solver -------------------------------------------------------------------------

    def _new_solver(self) -> gtsam.FixedLagSmoother:
        cfg = self.config.smoother
        if cfg.backend == "batch":
            lm = gtsam.LevenbergMarquardtParams()
            lm.setLinearSolverType("MULTIFRONTAL_QR")  # see the QR note below
            return gtsam.BatchFixedLagSmoother(cfg.lag_s, lm)
        params = gtsam.ISAM2Params()
        # Reuse the slots of marginalised factors: without this iSAM2's factor list grows by
        # a null entry per removed factor, forever.
        params.findUnusedFactorSlots = True
        # Back-substitute every variable each update: the default wildfire threshold (1e-3)
        # leaves older variables' increments stale, so smoothed values would be off by mm.
        params.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(0.0))
        # QR, not Cholesky: a motion factor over a very short interval (1 ms between stamps
        # gives information ~1e10 against readings' ~1e2) makes Cholesky of the normal
        # equations report an indeterminate system; QR works on the square-root form.
        params.setFactorization("QR")
        # No relinearisation: the motion and keypoint factors are linear, and each robust
        # depth factor keeps the weight of its first linearisation (at the prediction), as
        # a robust Kalman update would. Measured on bench/latency.py's stream this is both
        # cheaper and no less accurate than relinearising every frame.
        params.enableRelinearization = False
        return gtsam.IncrementalFixedLagSmoother(cfg.lag_s, params)

    def _solve(
        self,
        graph: gtsam.NonlinearFactorGraph,
        key: int,
        x_init: Vector,
        t_s: float,
        t_ns: int,
        dt_s: float | None,
        variances: list[float],
        rows: list[Row] | None = None,
    ) -> tuple[Vector, Matrix, SmoothedEstimate | None]:
        """Update the solver with X(k) = `x_init` and `graph`; the online and smoothed answers.

        `dt_s` is the interval from the previous frame (None for a window's first frame) and
        `variances` those of the readings on p_k, for the covariance recursion (with the
        scale: `rows`, each reading's (h, R) on [p, v, s]).
        Raises a GTSAM RuntimeError (or ValueError for a non-finite result).
        """
        solver = self._solver
        assert solver is not None
        values = gtsam.Values()
        values.insert(key, x_init)
        solver.update(graph, values, {key: t_s})
        window = self._window
        self._append(_Frame(key, t_s, t_ns, 0.0 if self._ego is None else self._ego.current_mps))
        # Older frames dropped with an earlier window cannot come back now.
        self._dropped_unreported.clear()
        # The smoothers marginalise the keys stamped before (newest - lag); mirror that rule
        # with the same double arithmetic so that the oldest kept frame is known.
        cutoff_s = t_s - self.config.smoother.lag_s
        popped = 0
        while window[0].t_s < cutoff_s:
            # Only the oldest frame is ever reported: when the cutoff crosses two frames in
            # one update, the second leaves unreported (`stats.smoothed_skipped`).
            self._count_unreported(window.popleft())
            popped += 1
            self._window_full = True
        oldest = window[0]
        report_smoothed = self._window_full or t_s - oldest.t_s >= self.config.smoother.lag_s
        if isinstance(solver, gtsam.IncrementalFixedLagSmoother):
            x = _estimate_vector(solver, key)
            P = np.asarray(solver.marginalCovariance(key))  # at the root: cheap
            if self._scaled:
                self._advance_covariances3(P, dt_s, rows or [], popped)
            else:
                self._advance_covariances(P, dt_s, variances, popped)
            if report_smoothed:
                xs = _estimate_vector(solver, oldest.key)
                Ps = self._smoothed_P[0]
        else:
            # The batch smoother has no marginals of its own: invert the window's dense
            # information matrix (d x window size square, small), ordered oldest first.
            estimate = solver.calculateEstimate()
            ordering = gtsam.Ordering()
            for frame in window:
                ordering.push_back(frame.key)
            assert isinstance(solver, gtsam.BatchFixedLagSmoother)
            information, _ = solver.getFactors().linearize(estimate).hessian(ordering)
            covariance = np.asarray(np.linalg.inv(information), dtype=np.float64)
            x = np.asarray(estimate.atVector(key))
            d = 3 if self._scaled else 2
            P = covariance[-d:, -d:]
            if report_smoothed:
                xs = np.asarray(estimate.atVector(oldest.key))
                Ps = covariance[:d, :d]
        if not _finite_state(x, P):
            raise ValueError(f"the smoother returned a non-finite state {x} {P.ravel()}")
        if self._scaled and not (x[2] >= _MIN_SCALE and P[2, 2] > 0.0 and np.isfinite(P).all()):
            raise ValueError(f"the smoother returned a scale {x[2]} with variance {P[2, 2]}")
        smoothed = None
        if report_smoothed and _finite_state(xs, Ps):
            smoothed = SmoothedEstimate(
                t_ns=oldest.t_ns,
                distance_m=float(xs[0]),
                rate_mps=float(xs[1]) + oldest.ego_mps,
                variance_m2=float(Ps[0, 0]),
            )
            self._reported_t_ns = oldest.t_ns
        return x, P, smoothed

    def _advance_covariances(
        self, P_online: Matrix, dt_s: float | None, variances: list[float], popped: int
    ) -> None:
        """Carry every window frame's smoothed covariance to the new frame (fixed-lag
        smoother recursion), so that the oldest frame's is known without
        `marginalCovariance` on it, which recomputes the Bayes-tree shortcuts of the whole
        window (O(window), about half the update time at a 1 s lag).

        The factors are linear once linearised (see `_add_depth`), so this is exact:
        with C_j = Cov(x_j, x_k), the prediction gives Cov(x_j, x_{k+1}) = C_j F^T, and each
        reading on p_{k+1} with S = P^-_pp + R and g_j = C_j[:, 0] (Cov(x_j, p_{k+1}))
        removes g_j g_j^T / S from P_{j|k} and g_j P^-_{0,:} / S from C_j.
        `tests/estimators/test_smoother.py` checks it against GTSAM's own marginals.
        """
        if dt_s is None:
            self._smoothed_P = P_online[None].copy()
            self._cross_P = P_online[None].copy()
            return
        F = transition(dt_s)
        Ps, Cs = self._smoothed_P, self._cross_P @ F.T
        P_pred = F @ Ps[-1] @ F.T + self.process_noise(dt_s)
        for R in variances:
            if not math.isfinite(R):
                continue
            S = P_pred[0, 0] + R
            g = Cs[:, :, 0]
            Ps = Ps - g[:, :, None] * g[:, None, :] / S
            Cs = Cs - g[:, :, None] * P_pred[0, :][None, None, :] / S
            P_pred = P_pred - np.outer(P_pred[:, 0], P_pred[0, :]) / S
        self._smoothed_P = np.concatenate((Ps[popped:], P_pred[None]))
        self._cross_P = np.concatenate((Cs[popped:], P_pred[None]))

    def _advance_covariances3(
        self, P_online: Matrix, dt_s: float | None, rows: list[Row], popped: int
    ) -> None:
        """`_advance_covariances` on [p, v, s], with this frame's F, Q (`_model3`: a new
        target cuts the scale's link) and readings of any rows H: with G_j = C_j H^T
        (Cov(x_j, H x_{k+1})) and S = H P^- H^T + R, P_{j|k} loses G_j S^-1 G_j^T and C_j
        loses G_j S^-1 (P^- H^T)^T."""
        if dt_s is None:
            self._smoothed_P = P_online[None].copy()
            self._cross_P = P_online[None].copy()
            return
        F, Q = self._model3(dt_s)
        Ps, Cs = self._smoothed_P, self._cross_P @ F.T
        P_pred = F @ Ps[-1] @ F.T + Q
        finite = [(h, R) for h, R in rows if math.isfinite(R)]
        if finite:
            # All of the frame's readings at once (equal to one after the other): H (m x 3),
            # S = H P^- H^T + diag(R), G_j = C_j H^T.
            H = np.array([h for h, _ in finite])
            PHt = P_pred @ H.T
            S_inv = np.linalg.inv(H @ PHt + np.diag([R for _, R in finite]))
            G = Cs @ H.T
            GS = G @ S_inv
            Ps = Ps - GS @ G.transpose(0, 2, 1)
            Cs = Cs - GS @ PHt.T
        # The newest frame's covariance is GTSAM's marginal, not the recursion's P^- update:
        # carried from frame to frame, the recursion's rounding grows without bound here (the
        # scale's variance is ~1e-6 of p's and the keypoint row couples them), so it only
        # carries each frame over the window, from an exact start.
        self._smoothed_P = np.concatenate((Ps[popped:], P_online[None]))
        self._cross_P = np.concatenate((Cs[popped:], P_online[None]))

    # --- helpers ----------------------------------------------------------------------------

    def _next_key(self) -> int:
        self._key += 1
        return X(self._key)

    def _drop_window(self) -> None:
        """Forget the solver and its window, counting the frames never reported as smoothed
        (`stats.smoothed_skipped`)."""
        self._solver = None
        for frame in self._window:
            if self._count_unreported(frame):
                self._dropped_unreported.add(frame.t_ns)
        self._window.clear()
        self._window_full = False

    def _count_unreported(self, frame: _Frame) -> bool:
        """Count `frame`, leaving the window, in `stats.smoothed_skipped` unless it was
        reported as smoothed; True when counted."""
        reported = self._reported_t_ns
        if reported is not None and frame.t_ns <= reported:
            return False
        self.stats.smoothed_skipped += 1
        return True

    def _append(self, frame: _Frame) -> None:
        """Put `frame` in the window; a frame counted unreported when an earlier window was
        dropped and now taken back (a rebuilt window) is uncounted."""
        if frame.t_ns in self._dropped_unreported:
            self._dropped_unreported.discard(frame.t_ns)
            self.stats.smoothed_skipped -= 1
        self._window.append(frame)

    def _estimate(
        self,
        t_ns: int,
        depth_used: bool,
        keypoint_used: bool,
        depth_gated: bool,
        smoothed: SmoothedEstimate | None,
    ) -> Estimate:
        assert self._x is not None and self._P is not None
        return Estimate(
            t_ns=t_ns,
            distance_m=float(self._x[0]),
            rate_mps=float(self._x[1]),
            variance_m2=float(self._P[0, 0]),
            depth_used=depth_used,
            keypoint_used=keypoint_used,
            depth_gated=depth_gated,
            smoothed=smoothed,
        )


def _mestimator(kind: str, threshold: float) -> gtsam.noiseModel.mEstimator.Base | None:
    """The robust loss on whitened depth residuals (threshold in sigmas); None = Gaussian."""
    mest = gtsam.noiseModel.mEstimator
    if kind == "huber":
        return mest.Huber.Create(threshold)
    if kind == "cauchy":
        return mest.Cauchy.Create(threshold)
    if kind == "tukey":
        return mest.Tukey.Create(threshold)
    return None


def _finite_state(x: Vector, P: Matrix) -> bool:
    """Finite mean and covariance with positive variances (scalar checks: cheaper than
    numpy reductions on 2x2 arrays)."""
    p, v = float(x[0]), float(x[1])
    a, b, c = float(P[0, 0]), float(P[0, 1]), float(P[1, 1])
    return math.isfinite(p + v) and math.isfinite(a + b + c) and a > 0.0 and c > 0.0
