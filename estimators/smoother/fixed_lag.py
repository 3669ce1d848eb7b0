"""A fixed-lag GTSAM smoother of the C-B distance: iSAM2 (`IncrementalFixedLagSmoother`) by
default, `BatchFixedLagSmoother` with `smoother.backend: batch` (`solver.py`).

State per frame k: one key X(k) holding the vector x_k of the shared layout
(`estimators.state.StateLayout`): [p_k, v_k] (distance in metres, rate in m/s), with
`scale.enabled` [p_k, v_k, s_k]. One key per frame rather than scalar keys P(k), V(k): the
motion factor with its full covariance couples p_{k-1}, v_{k-1}, p_k and v_k in every
whitened row, and the Python wrapper builds `JacobianFactor`s on at most three keys; with
vector keys it is an exact two-key factor, and the joint marginal that the gate needs is one
`marginalCovariance(X(k))` call. The factors are in `factors.py`; the window's frames and
its covariance recursion in `window.py`.

First frame: p from the first usable reading (depth preferred; both readings become
factors), v with a prior N(0, initial_rate_sigma_mps^2).

Ego motion (`use_ego_velocity`, docs/scale-and-ego.md): the state's rate is the person's
own and the camera's travel over the interval (`EgoInput.displacement_m`) is the known input
u of the motion step; the prediction for the gate and the coasting prediction add it too;
`Estimate.rate_mps` (and the smoothed one) report the distance's rate v + u.

Scale (`scale.enabled`, docs/scale-and-ego.md): s, the person's scale, one copy per frame
(so no variable outlives the window and marginalisation stays sound), a random walk with
variance sigma_rw^2 dt (sigma floored at `MIN_SCALE_RANDOM_WALK`). The keypoint reading
h = p / s is linearised once, at the prediction corrected by this frame's depth (where the
EKF linearises it), as a linear `JacobianFactor` row (`keypoint_factor`). Only a frame with
a used depth reading within `teach_max_depth_m` teaches s; on any other frame each reading
is of p alone (the depth's robust factor; the keypoint as a prior on p, s kp with variance
(s sigma)^2 + (kp sigma_s)^2), so s moves only through its correlation with p (the EKF's
consider update leaves it alone; no factor can zero a gain row). Rows made orthogonal to s
instead never shrank Cov(p, s), the motion model pumped it, and p's variance grew without
bound past the teaching range (docs/scale-and-ego.md). A change of target (`scale.reset:
new_track`) cuts the random walk's link for that frame: the step draws s_k ~ N(initial,
initial_sigma^2 + sigma_rw^2 dt) (`stats.scale_resets`); p, v and the window are kept. A
track lost for more than `max_gap_s` (the same person) keeps s when the window restarts.
`scale_estimate` gives (s, sigma_s); `state` the [p, v] block, `joint_state` all of it.

Depth bias (`depth_bias.enabled`, docs/depth-bias.md): the key's last component is b, the
depth's overshoot per metre past its start, a Gauss-Markov process (the motion factor's last
row); the depth reading p + b (p - start)+ is linearised once, at the prediction, as one
linear row with the robust weight there (`factors.depth_row_factor`); the gate's prediction
is h(x^-) with S = H P^- H^T + R. Within the start the row has no b column.

Variance (`consider.enabled`, docs/variance.md): the online estimate is the Kalman filter
with this frame's rows, so `ConsiderCovariance` follows it row by row (from P^- and each
row's (h, R), a window's first frame from a diffuse prior on p) and the reported variance
carries the keypoint's scale and the depth's overshoot as errors every frame shares; the
smoothed estimate gets its frame's shared part and its white part scaled as the filter's
(`Frame.consider`, set as the frame enters the window; a frame put back by a reseed keeps
its own). A retry after a solver failure follows the inflated prior's gains. The state,
the gate and the window keep GTSAM's covariance.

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
from typing import ClassVar

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from estimators.base import (
    Capabilities,
    EstimatorStats,
    MeasurementGuard,
    Readings,
    after_gate,
    credible,
    credible_smoothed,
    dropped_estimate,
)
from estimators.config import EstimatorConfig
from estimators.consider import DIFFUSE_M2, ConsiderCovariance, ConsiderRow, considered_sigmas
from estimators.gates import Gate, JumpWatch, make_gate
from estimators.records import Estimate, Measurement, SmoothedEstimate
from estimators.scale import (
    EgoInput,
    TargetWatch,
    readings_config,
    teach_inflation,
    teaches_scale,
)
from estimators.smoother.factors import (
    Row,
    depth_row_factor,
    keypoint_factor,
    mestimator,
    motion_factor,
    on_p_prior,
    process_noise,
    process_noise_floats,
    robust_variance,
    scale_variance,
    whitening,
)
from estimators.smoother.solver import (
    BACKENDS,
    GTSAM_ERRORS,
    batch_marginals,
    estimate_vectors,
    new_solver,
)
from estimators.smoother.window import Frame, Window, WindowCovariances
from estimators.state import Matrix, StateLayout, Step, Vector, bias_step, correct, predict

__all__ = ["ROBUST_KINDS", "FixedLagSmoother"]


ROBUST_KINDS = ("huber", "cauchy", "tukey", "none")

# Inflation of the last good covariance when the window is rebuilt after a solver failure.
RECOVERY_INFLATION = 2.0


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
        # The shared state layout (estimators/state.py): [p, v], or [p, v, s] with the scale.
        self._layout = StateLayout.of(config)
        self._scaled = self._layout.scaled
        self._velocity_tau_s = config.smoother.velocity_tau_s
        self._target = TargetWatch()
        self._reset_scale = False  # this frame starts a new target (`scale.reset`)
        self._keypoint_invalid = False  # this frame's keypoint was not usable (`_add_keypoint`)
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
        self._gate_considered = config.gate.variance == "considered"
        self._jump = JumpWatch(config.gate)
        self._mestimator = mestimator(cfg.robust, cfg.robust_threshold)
        self._solver: gtsam.FixedLagSmoother | None = None
        self._window = Window(self.stats)
        self._covariances = WindowCovariances(self._layout.dim)
        # The reported variance with the errors every frame shares (`consider.enabled`).
        self._consider = ConsiderCovariance(
            self._layout.dim, considered_sigmas(config), config.depth_noise.correlation_s
        )
        if self._guard.overshoot.band_m > 0:
            self._consider.band_sigma = self._guard.overshoot.band_sigma_per_m
        self._consider_rows: list[ConsiderRow] = []  # this frame's readings, as applied
        self._consider_tag = (1.0, 0.0)  # the newest frame's `Frame.consider`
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
        """F(dt) of [p, v] for an interval of `dt_s` seconds: [[1, dt], [0, 1]], or with
        `smoother.velocity_tau_s` = tau > 0 [[1, tau (1 - phi)], [0, phi]], phi = exp(-dt/tau)."""
        F, _, _ = StateLayout().step_floats(
            dt_s, np.zeros((2, 2)), velocity_tau_s=self._velocity_tau_s
        )
        return np.array(F)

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
        """Copies of the whole online (x, P) in the layout's order ([p, v] or [p, v, s])."""
        if self._x is None or self._P is None:
            return None
        return self._x.copy(), self._P.copy()

    @property
    def scale_estimate(self) -> tuple[float, float] | None:
        """(s, sigma_s) of the person's scale at the newest frame; None without
        `scale.enabled` or before initialisation."""
        if not self._scaled or self._x is None or self._P is None:
            return None
        s = self._layout.s
        return float(self._x[s]), math.sqrt(float(self._P[s, s]))

    @property
    def window_stamps_ns(self) -> list[int]:
        """Stamps of the frames in the smoother's window, oldest first."""
        return self._window.stamps_ns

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
        self._solver = None
        self._window.forget()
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
        guard = self._guard
        self._consider.set_frame(
            guard.edge_sigma_m,
            guard.untaught_overshoot_sigma_per_m,
            guard.overshoot_sigma_per_m,
            guard.depth_overshoot_sigma_per_m,
        )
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
        `dt_s`: the interval since the previous frame, None for the first). The scale's prior
        is the config's (first frame, new target) or the scale carried over the gap (the same
        person), plus its random walk."""
        layout = self._layout
        self._drop_window()
        self._gate.reset()
        self._jump.reset()
        rate_sigma = self.config.smoother.initial_rate_sigma_mps
        mean = np.zeros(layout.dim)  # the prior's mean, precisions and P0 on v (and s)
        precisions = np.zeros(layout.dim)
        precisions[1] = rate_sigma**-2
        variances = np.zeros(layout.dim)
        variances[1] = rate_sigma * rate_sigma
        s0, var_s0 = 1.0, 0.0
        if self._scaled:
            s0, var_s0 = self._scale_prior(dt_s)
            mean[layout.s], precisions[layout.s], variances[layout.s] = s0, 1.0 / var_s0, var_s0
        depth = r.depth_m is not None and r.depth_sigma_m is not None
        if r.depth_m is not None and r.depth_sigma_m is not None:
            p0, var_p0 = r.depth_m, r.depth_sigma_m * r.depth_sigma_m
            # Seed the gate's history (the paper gate needs the previous reading); the state
            # starts at this reading, so the innovation is 0 and every gate accepts it.
            self._gate.accept(t_ns, p0, 0.0, 2.0 * var_p0)
        else:
            assert r.keypoint_m is not None and r.keypoint_sigma_m is not None
            # The keypoint alone: p0 = s0 kp with the variance of the prior on p the keypoint
            # factor becomes (see `_add_keypoint`).
            p0 = s0 * r.keypoint_m
            var_p0 = (s0 * r.keypoint_sigma_m) ** 2 + r.keypoint_m**2 * var_s0
        if layout.biased:
            var_b0 = self.config.depth_noise.overshoot_sigma_per_m**2
            precisions[layout.b], variances[layout.b] = 1.0 / var_b0, var_b0
        x0 = mean.copy()
        x0[0] = p0
        prior = np.diag(variances)  # the graph's prior, none on p: its readings set it
        prior[0, 0] = DIFFUSE_M2
        variances[0] = var_p0
        P0 = np.diag(variances)
        self._consider_rows = []
        key = self._next_key()
        graph = gtsam.NonlinearFactorGraph()
        graph.add(
            gtsam.PriorFactorVector(key, mean, gtsam.noiseModel.Diagonal.Precisions(precisions))
        )
        depth_var = self._add_depth(graph, key, r, x0)
        if depth_var is not None:
            self._consider_depth(self._layout.depth_row(x0)[0], depth_var, r, p0)
        # x0 already holds the depth reading, so the keypoint is linearised there.
        teach = self._scaled and depth and teaches_scale(self.config.scale, r.depth_m, r.teaches)
        self._keypoint_invalid = False
        keypoint_row = self._add_keypoint(graph, key, r, x0, P0, teach)
        self.stats.invalid_keypoints += self._keypoint_invalid
        depth_used, keypoint_used = depth_var is not None, keypoint_row is not None
        self._consider.start(prior)
        tag = self._consider_frame(prior)
        try:
            self._solver = new_solver(self.config.smoother)
            x, P, smoothed = self._solve(graph, key, x0, t_s, t_ns, None, tag)
        except GTSAM_ERRORS:
            # A prior on every component and a reading: this cannot be singular, but never
            # crash: start from the reading with P0 and no window (a keypoint counts as used
            # only where P0 came from it).
            self.stats.solver_recoveries += 1
            self._drop_window()
            x, P, smoothed = x0, P0, None
            keypoint_used = keypoint_used and not depth
            if depth:  # the state is the depth reading
                self._consider_rows = self._consider_rows[:1]
            self._consider.start(prior)
            self._consider_frame(prior)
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
        s = self._layout.s
        return float(self._x[s]), float(self._P[s, s]) + walk

    def _motion(self, dt_s: float, seen: bool) -> Step:
        """This frame's motion step over `dt_s`: white acceleration on [p, v] with the camera's
        travel as the known input; the scale's random walk, or on a new target
        (`_reset_scale`) a fresh draw from its prior plus the walk. `seen`: the frame has a
        usable reading (with `velocity_tau_unseen_only` the velocity then does not revert)."""
        cfg_s = self.config.smoother
        Q_pv = process_noise_floats(dt_s, cfg_s.accel_sigma_mps2)
        tau_s = 0.0 if cfg_s.velocity_tau_unseen_only and seen else self._velocity_tau_s
        bias = (1.0, 0.0)
        if self._layout.biased:
            sigma_b = self.config.depth_noise.overshoot_sigma_per_m
            bias = bias_step(self.config.depth_bias, sigma_b, dt_s)
        if not self._scaled:
            return Step.of(
                *self._layout.step_floats(
                    dt_s, Q_pv, self._travel_m, bias=bias, velocity_tau_s=tau_s
                )
            )
        cfg = self.config.scale
        var_s = scale_variance(dt_s, cfg.random_walk_sigma_per_sqrt_s)
        reset = None
        if self._reset_scale:
            var_s += cfg.initial_sigma * cfg.initial_sigma
            reset = cfg.initial
        return Step.of(
            *self._layout.step_floats(dt_s, Q_pv, self._travel_m, var_s, reset, bias, tau_s)
        )

    def _step(
        self, t_ns: int, t_s: float, dt_s: float, r: Readings, x: Vector, P: Matrix
    ) -> Estimate:
        seen = r.depth_m is not None or r.keypoint_m is not None
        step = self._motion(dt_s, seen)  # once per frame: the prediction, the factor, the recursion
        x_pred, P_pred = predict(x, P, step)

        # The consider analysis follows the frame's readings before the solve (so that the
        # frame enters the window with its split) and goes back to the prediction when the
        # solve fails; predicted before the gate, which may judge by it (`gate.variance`).
        consider = self._consider
        if consider.active:
            consider.predict(step.F, step.Q, dt_s)
        depth_gated = False
        accept_depth = False
        if r.depth_m is not None and r.depth_sigma_m is not None:
            h, predicted_depth = self._layout.depth_row(x_pred)
            innovation_m = r.depth_m - predicted_depth  # y = z - h(x^-)
            R = r.depth_sigma_m * r.depth_sigma_m
            if self._gate_considered and consider.active:
                row = consider.depth_row(
                    self.config, h, R, r.depth_m, r.depth_sigma_m, float(x_pred[0])
                )
                innovation_variance_m2 = consider.innovation_variance(row)
            else:
                innovation_variance_m2 = float(h @ P_pred @ h) + R  # S = H P^- H^T + R
            accept_depth = self._gate.accept(t_ns, r.depth_m, innovation_m, innovation_variance_m2)
            depth_gated = not accept_depth
        gated = after_gate(r, depth_gated)
        scale = None
        if self._scaled:
            s = self._layout.s
            scale = (float(x_pred[s]), math.sqrt(max(float(P_pred[s, s]), 0.0)))
        predicted = (float(x_pred[0]), float(P_pred[0, 0]))
        if self._jump.frame(gated, depth_gated, scale, predicted):
            # Both sensors left the estimate together: a new track from this frame's
            # readings, and (`scale.reset: new_track`) the scale's prior, as for a new target.
            self.stats.jump_restarts += 1
            self._reset_scale = self._scaled and self.config.scale.reset == "new_track"
            if self._reset_scale:  # untaught from this frame on (the guard had the old one)
                floor = self.config.depth_noise.overshoot_untaught_sigma_per_m
                self._consider.untaught_sigma_per_m = floor
            return self._start(t_ns, t_s, r, dt_s)
        self.stats.depth_gated += depth_gated
        standby, r = gated is not r, gated

        self._keypoint_invalid = False
        predicted_consider = self._consider.snapshot()
        result = self._try_frame(t_ns, t_s, dt_s, step, r, x_pred, P_pred, accept_depth, P_pred)
        if result is None:
            self.stats.solver_recoveries += 1
            self._consider.restore(predicted_consider)
            inflated = RECOVERY_INFLATION * P
            self._reseed(x, inflated)
            # The retry's prior is the inflated one, and so are the gains GTSAM applies.
            P_gain = predict(x, inflated, step)[1]
            result = self._try_frame(t_ns, t_s, dt_s, step, r, x_pred, P_pred, accept_depth, P_gain)
        self.stats.invalid_keypoints += self._keypoint_invalid
        if result is None:
            # The rebuilt window failed too: skip this frame's readings, keep the prediction,
            # and rebuild the window from it on the next frame.
            self._consider.restore(predicted_consider)
            self._drop_window()
            x_new, P_new, smoothed, depth_used, keypoint_used = x_pred, P_pred, None, False, False
        else:
            x_new, P_new, smoothed, depth_used, keypoint_used = result
        self._x, self._P, self._t_s, self._t_ns = x_new, P_new, t_s, t_ns
        if depth_used or keypoint_used:
            self._last_reading_t_ns = t_ns
        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        self.stats.keypoint_standby_used += standby and keypoint_used
        return self._estimate(t_ns, depth_used, keypoint_used, depth_gated, smoothed)

    def _try_frame(
        self,
        t_ns: int,
        t_s: float,
        dt_s: float,
        step: Step,
        r: Readings,
        x_pred: Vector,
        P_pred: Matrix,
        use_depth: bool,
        P_gain: Matrix,
    ) -> tuple[Vector, Matrix, SmoothedEstimate | None, bool, bool] | None:
        """Add X(k) with its factors and solve; None when GTSAM fails or returns non-finite.

        With the scale, the keypoint is linearised where the EKF linearises it: at the
        prediction (`x_pred`, `P_pred`) corrected by this frame's depth factor. `P_gain`: the
        prior covariance GTSAM's gains come from (`P_pred`, or the inflated one of a retry),
        for the consider analysis, which the caller rolls back when this returns None."""
        if self._solver is None:
            assert self._x is not None and self._P is not None
            self._reseed(self._x, self._P)
            if self._solver is None:  # GTSAM refused the reseed too: a failed frame
                return None
        key_prev = X(self._key)
        key = self._next_key()
        graph = gtsam.NonlinearFactorGraph()
        for factor in self._motion_factors(key_prev, key, dt_s, step):
            graph.add(factor)
        rows: list[Row] = []
        self._consider_rows = []
        x_lin, P_lin, teach = x_pred, P_pred, False
        depth_var = self._add_depth(graph, key, r, x_pred) if use_depth else None
        if depth_var is not None:
            h_depth, predicted_depth = self._layout.depth_row(x_pred)
            rows.append((h_depth, depth_var))
            self._consider_depth(h_depth, depth_var, r, float(x_pred[0]))
            if self._scaled and math.isfinite(depth_var):
                assert r.depth_m is not None and r.depth_sigma_m is not None
                # The depth acts as a linear reading: the keypoint's linearisation point.
                y = r.depth_m - predicted_depth
                # A reading far off the prediction is used with its robust weight but
                # teaches nothing (`teaches_scale`).
                S = float(h_depth @ P_pred @ h_depth) + r.depth_sigma_m**2
                teach = teaches_scale(self.config.scale, r.depth_m, r.teaches, (y, S))
                corrected = correct(x_pred, P_pred, h_depth, y, depth_var)
                if corrected is not None:
                    x_lin, P_lin = corrected
        keypoint_row = self._add_keypoint(graph, key, r, x_lin, P_lin, teach, dt_s)
        if keypoint_row is not None:
            rows.append(keypoint_row)
        tag = self._consider_frame(P_gain)
        try:
            x, P, smoothed = self._solve(graph, key, x_pred, t_s, t_ns, (step, rows), tag)
        except GTSAM_ERRORS:
            return None
        return x, P, smoothed, depth_var is not None, keypoint_row is not None

    def _coast(self, t_ns: int, t_s: float, dt_s: float) -> Estimate:
        """The track is lost: closed-form prediction, no window."""
        assert self._x is not None and self._P is not None
        self._drop_window()
        step = self._motion(dt_s, seen=False)
        self._x, self._P = predict(self._x, self._P, step)
        if self._consider.active:
            self._consider.predict(step.F, step.Q, dt_s)
        self._t_s, self._t_ns = t_s, t_ns
        return self._estimate(t_ns, False, False, False, None)

    def _reseed(self, x: Vector, P: Matrix) -> None:
        """A new window holding the last frame X(key) with the prior N(x, P)."""
        self._drop_window()
        self._solver = new_solver(self.config.smoother)
        key = X(self._key)
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.PriorFactorVector(key, x, gtsam.noiseModel.Gaussian.Covariance(P)))
        values = gtsam.Values()
        values.insert(key, x)
        try:
            self._solver.update(graph, values, {key: self._t_s})
        except GTSAM_ERRORS:
            self._solver = None  # `_try_frame` reseeds from the last state, or fails the frame
            return
        # The frame is the last one again: its consider split as it was.
        self._window.append(
            Frame(key, self._t_s, self._t_ns, self._frame_ego_mps, self._consider_tag)
        )
        self._covariances.start(P)

    # --- factors --------------------------------------------------------------------------

    def _motion_factors(
        self, key_prev: int, key: int, dt_s: float, step: Step
    ) -> list[gtsam.NonlinearFactor]:
        """The factors linking X(k-1) and X(k) over `step` (a method so that tests can
        break it)."""
        W = whitening(dt_s, self.config.smoother.accel_sigma_mps2, step.Q)
        return [motion_factor(key_prev, key, step, W)]

    def _add_depth(
        self, graph: gtsam.NonlinearFactorGraph, key: int, r: Readings, x_lin: Vector
    ) -> float | None:
        """Add the depth factor; return the variance it acts with (m^2), None if no reading.

        The robust factor is linearised once, at `x_lin` (the initial value of X(k)), and
        never again (relinearisation is off): GTSAM then weights it by w = rho'(e) / e of
        the whitened residual e there, i.e. it is a linear reading with variance
        sigma^2 / w (`factors.robust_variance`; inf for a Tukey weight of 0).
        """
        if r.depth_m is None or r.depth_sigma_m is None:
            return None
        sigma = r.depth_sigma_m
        h, predicted = self._layout.depth_row(x_lin)
        variance = robust_variance(self._mestimator, r.depth_m - predicted, sigma)
        if self._layout.biased:
            # A reading of p + b (p - start)+ linearised at `x_lin`: one linear row with the
            # robust weight there, which is what GTSAM's robust model gives without
            # relinearisation (`factors.depth_row_factor`).
            if math.isfinite(variance):
                z = r.depth_m - predicted + float(h @ x_lin)
                graph.add(depth_row_factor(key, h, z, variance))
            return variance
        noise: gtsam.noiseModel.Base = gtsam.noiseModel.Diagonal.Precisions(
            self._layout.on_p(1.0 / (sigma * sigma))
        )
        if self._mestimator is not None:
            noise = gtsam.noiseModel.Robust.Create(self._mestimator, noise)
        graph.add(gtsam.PriorFactorVector(key, self._layout.on_p(r.depth_m), noise))
        return variance

    def _add_keypoint(
        self,
        graph: gtsam.NonlinearFactorGraph,
        key: int,
        r: Readings,
        x_lin: Vector,
        P_lin: Matrix,
        teach: bool,
        dt_s: float | None = None,
    ) -> Row | None:
        """Add the keypoint factor; its (h, R) for the recursion, None if not used.

        A frame that teaches the scale (`teach`: a used depth within `teach_max_depth_m`)
        gets `keypoint_factor` of h = p / s linearised at `x_lin` (the depth-corrected
        prediction), its variance times `teach_inflation` of the frame interval `dt_s`
        (None: a track's first frame). Any other frame, and every frame without the scale,
        takes the scale as known: a prior on p alone, mean s kp and variance
        (s sigma)^2 + (kp sigma_s)^2 at s, sigma_s of `x_lin`, `P_lin` (s = 1, sigma_s = 0
        without the scale; its true error for the consider analysis: `ConsiderRow`; the graph
        analogue of the EKF's consider update; docs/scale-and-ego.md). A keypoint whose
        correction would leave no usable state is not used (`_keypoint_invalid`, counted by
        the caller).
        """
        if r.keypoint_m is None or r.keypoint_sigma_m is None:
            return None
        layout = self._layout
        kp, sigma = r.keypoint_m, r.keypoint_sigma_m
        s, var_s = 1.0, 0.0
        if self._scaled:
            s, var_s = float(x_lin[layout.s]), float(P_lin[layout.s, layout.s])
            if not layout.valid(x_lin, P_lin):
                self._keypoint_invalid = True
                return None
        if teach:
            h, predicted = layout.keypoint_row(x_lin)
            sigma *= math.sqrt(teach_inflation(self.config.scale, dt_s))
            factor, row = keypoint_factor(key, h, predicted, kp, sigma, x_lin)
            # The EKF's correction from the same point: the state must stay usable.
            after = correct(x_lin, P_lin, h, kp - predicted, row[1])
            if after is None or not layout.valid(*after):
                self._keypoint_invalid = True
                return None
            graph.add(factor)
            self._consider_keypoint(row, kp)
            return row
        mean = s * kp
        variance = (s * sigma) ** 2 + kp * kp * var_s
        if not (math.isfinite(mean) and math.isfinite(variance) and variance > 0.0):
            self._keypoint_invalid = True
            return None
        graph.add(on_p_prior(key, layout.on_p(mean), 1.0 / variance))
        if self._consider.active:
            considered = self._consider.keypoint_row(layout.unit_p, variance, kp)
            if self._scaled:
                # Its true error kp (s^ - s) + s v: shared through s's error (`ConsiderRow`).
                h_error = layout.unit_p.copy()
                h_error[layout.s] = -kp
                considered = considered._replace(R_white=(s * sigma) ** 2, h_error=h_error)
            self._consider_rows.append(considered)
        return layout.unit_p, variance

    def _consider_depth(self, h: Vector, variance: float, r: Readings, p_m: float) -> None:
        """Keep this frame's depth reading, applied as (`h`, `variance`) at distance `p_m`,
        for the consider analysis."""
        if self._consider.active:
            assert r.depth_m is not None and r.depth_sigma_m is not None
            row = self._consider.depth_row(
                self.config, h, variance, r.depth_m, r.depth_sigma_m, p_m
            )
            self._consider_rows.append(row)

    def _consider_frame(self, P_gain: Matrix) -> tuple[float, float]:
        """Apply this frame's readings (`_consider_rows`) to the consider analysis with the
        gains of the prior covariance `P_gain`; the frame's split (`Frame.consider`): its
        white part over the filter's own variance, and the shared part (m^2)."""
        consider = self._consider
        if not consider.active:
            return (1.0, 0.0)
        P_after = consider.apply(P_gain, self._consider_rows)
        shared = consider.shared_m2
        if self._scaled:
            # The scale's error does not average away over the lag either.
            shared = min(shared + consider.explained_m2(self._layout.s), consider.variance_m2)
        white = max(consider.variance_m2 - shared, 0.0)
        self._consider_tag = (white / P_after[0][0], shared)
        return self._consider_tag

    def _consider_keypoint(self, row: Row, keypoint_m: float) -> None:
        """Keep this frame's keypoint reading, applied as `row`, for the consider analysis."""
        if self._consider.active:
            self._consider_rows.append(self._consider.keypoint_row(row[0], row[1], keypoint_m))

    # --- the solver -------------------------------------------------------------------------

    def _solve(
        self,
        graph: gtsam.NonlinearFactorGraph,
        key: int,
        x_init: Vector,
        t_s: float,
        t_ns: int,
        motion: tuple[Step, list[Row]] | None,
        consider: tuple[float, float] = (1.0, 0.0),
    ) -> tuple[Vector, Matrix, SmoothedEstimate | None]:
        """Update the solver with X(k) = `x_init` and `graph`; the online and smoothed answers.

        `motion`: for the covariance recursion, the step from the previous frame and each
        reading's (h, R) on the state (None for a window's first frame); `consider` the
        frame's `Frame.consider`.
        Raises a GTSAM RuntimeError (or ValueError for a non-finite result).
        """
        solver = self._solver
        assert solver is not None
        layout = self._layout
        values = gtsam.Values()
        values.insert(key, x_init)
        solver.update(graph, values, {key: t_s})
        window = self._window
        ego_mps = 0.0 if self._ego is None else self._ego.current_mps
        window.append(Frame(key, t_s, t_ns, ego_mps, consider))
        window.settle()
        # The smoothers marginalise the keys stamped before (newest - lag); mirror that rule
        # with the same double arithmetic so that the oldest kept frame is known.
        popped = window.pop_before(t_s - self.config.smoother.lag_s)
        oldest = window.oldest
        report_smoothed = window.full or t_s - oldest.t_s >= self.config.smoother.lag_s
        if isinstance(solver, gtsam.IncrementalFixedLagSmoother):
            vectors = estimate_vectors(solver, [key, oldest.key] if report_smoothed else [key])
            x = vectors[0]
            P = np.asarray(solver.marginalCovariance(key))  # at the root: cheap
            if motion is None:
                self._covariances.start(P)
            else:
                self._covariances.advance(*motion, P, popped)
            if report_smoothed:
                xs = vectors[1]
                Ps = self._covariances.smoothed[0]
        else:
            assert isinstance(solver, gtsam.BatchFixedLagSmoother)
            d = layout.dim
            estimate, covariance = batch_marginals(solver, [f.key for f in window.frames], d)
            x = np.asarray(estimate.atVector(key))
            P = covariance[-d:, -d:]
            if report_smoothed:
                xs = np.asarray(estimate.atVector(oldest.key))
                Ps = covariance[:d, :d]
        if not layout.valid(x, P):
            raise ValueError(f"the smoother returned an unusable state {x} {P.ravel()}")
        smoothed = None
        if report_smoothed and layout.valid(xs, Ps):
            smoothed = SmoothedEstimate(
                t_ns=oldest.t_ns,
                distance_m=float(xs[0]),
                rate_mps=float(xs[1]) + oldest.ego_mps,
                variance_m2=float(Ps[0, 0]) * oldest.consider[0] + oldest.consider[1],
            )
            window.reported_t_ns = oldest.t_ns
        return x, P, smoothed

    # --- helpers ----------------------------------------------------------------------------

    def _next_key(self) -> int:
        self._key += 1
        return X(self._key)

    def _drop_window(self) -> None:
        """Forget the solver and its window, counting the frames never reported as smoothed
        (`stats.smoothed_skipped`)."""
        self._solver = None
        self._window.clear()

    def _estimate(
        self,
        t_ns: int,
        depth_used: bool,
        keypoint_used: bool,
        depth_gated: bool,
        smoothed: SmoothedEstimate | None,
    ) -> Estimate:
        assert self._x is not None and self._P is not None
        consider = self._consider
        return Estimate(
            t_ns=t_ns,
            distance_m=float(self._x[0]),
            rate_mps=float(self._x[1]),
            variance_m2=consider.variance_m2 if consider.active else float(self._P[0, 0]),
            depth_used=depth_used,
            keypoint_used=keypoint_used,
            depth_gated=depth_gated,
            smoothed=smoothed,
        )
