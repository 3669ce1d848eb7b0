"""The paper's EKF (Algorithm 3) with its outlier gate (Algorithm 2) and the readings of the
keypoint's role in it, chosen by `config.ekf.variant`.

State x = [p, p_dot] (metres, m/s), covariance P (2x2). Per frame: prediction with
F(dt) = [[1, dt], [0, 1]] and Q = diag(q_p, q_v) (per step, or times dt with
`q_per_second`), then the gated depth correction with H = [1, 0], R = sigma_depth^2.
The model is linear, so this "EKF" is a Kalman filter; the name follows the paper.

Variants (see docs/paper-mapping.md):

- `constant_velocity`: the printed equations; the keypoint only initialises the state when
  the first usable frame has no depth.
- `keypoint_replaces_prediction`: with a keypoint, the predicted distance is the keypoint
  distance, P_pp^- = P_pp + q_p (the paper's "uncertainty in the predicted C-B distance"),
  P_pv^- = 0 (the keypoint's error does not depend on the filter's rate), and the rate and
  its variance are held (no kinematics ran, so the frame says nothing about the rate; adding
  q_v to an unobserved rate would grow it without bound).
- `keypoint_drives_prediction`: with keypoints in this frame and the previous one, the
  predicted distance is p + (kp_k - kp_{k-1}) (a constant keypoint bias cancels in the
  difference); P^- = P + diag(q_p, 0); the rate is held as above.
- `keypoint_measurement`: constant-velocity prediction, then the gated depth correction, then
  the keypoint as a second scalar measurement with R = sigma_keypoint^2 (sequential update,
  equal to the joint one because the two readings' errors are independent). The keypoint is
  not gated: the gates are built for depth outliers, and the keypoint's error is a slow
  bias that its sigma covers; gating it against a depth-tightened P would reject it exactly
  when the depth fails and the keypoint is needed.

Frames without any usable reading run the prediction only (P grows). Frames without a
keypoint in the keypoint-prediction variants fall back to the constant-velocity prediction.

Beyond the paper (docs/scale-and-ego.md):

- `use_ego_velocity`: the state's rate is the person's own; the constant-velocity prediction
  adds the camera's own travel away from the person (`EgoInput.displacement_m`, the
  trapezoid of `Measurement.ego_velocity_mps`), p^- = p + dt v + travel (a known input: F
  and Q do not change). `Estimate.rate_mps` stays the distance's rate, v + u, with u the
  ego velocity the prediction used for this end of the interval (`EgoInput.current_mps`:
  this frame's, or the previous frame's held when this frame's is missing).
- `scale.enabled` (with the `keypoint_measurement` variant only: the others do not model the
  keypoint as a reading of p): a third state s, the person's scale, x = [p, v, s], a random
  walk (Q_ss = sigma_rw^2 dt), and the keypoint reading h(x) = p / s linearised at x^-,
  H = [1/s, 0, -p/s^2] (a true EKF). Only frames whose depth was used and is within
  `teach_max_depth_m` may change s; elsewhere s is a consider parameter (Schmidt-Kalman:
  the gain's s row is zeroed and P is updated in Joseph form, right for any gain), so a
  biased far depth cannot drag s. A change of track id resets s to its prior
  (`stats.scale_resets`).
- `depth_bias.enabled` (`keypoint_measurement` only: the keypoint is what teaches it): the
  depth's overshoot per metre past its start, b, one more state (docs/depth-bias.md); the
  depth reading p + b (p - start)+ is linearised at the prediction.
- `consider.enabled` (`keypoint_measurement` only; docs/variance.md): the reported variance
  is that of `estimators.consider.ConsiderCovariance`, which follows the filter's own gains
  with the keypoint's scale and the depth's overshoot as errors every frame shares; the
  estimate, the gate and P are unchanged.

With either, the filter runs on the state layout it shares with the smoother
(`estimators.state`: the components, the motion step, the readings' rows and the Kalman
correction); the paper's [p, v] filter stays on scalars.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, NamedTuple, get_args

import numpy as np
from numpy.typing import NDArray

from estimators.base import (
    MAX_READING_M,
    Capabilities,
    EstimatorStats,
    MeasurementGuard,
    Readings,
    after_gate,
    credible,
    dropped_estimate,
)
from estimators.config import EkfVariant, EstimatorConfig
from estimators.consider import ConsiderCovariance, ConsiderRow, considered_sigmas
from estimators.gates import Gate, JumpWatch, make_gate
from estimators.records import Estimate, Measurement
from estimators.scale import (
    EgoInput,
    TargetWatch,
    readings_config,
    teach_inflation,
    teaches_scale,
)
from estimators.state import (
    FloatMatrix,
    FloatVector,
    StateLayout,
    Vector,
    bias_step,
    correct_floats,
    innovation_variance,
    predict_floats,
)

__all__ = ["MAX_READING_M", "VARIANTS", "PaperEkf"]

VARIANTS: tuple[str, ...] = get_args(EkfVariant)
# MAX_READING_M (estimators.base) is re-exported here, where it was first defined.


class _State(NamedTuple):
    """x = [p, v] and the symmetric P as scalars (2x2 numpy calls cost more than the maths)."""

    p: float  # distance, m
    v: float  # rate, m/s
    Ppp: float  # m^2
    Ppv: float  # m^2/s
    Pvv: float  # m^2/s^2


class PaperEkf:
    """The paper's EKF on [distance, rate], one `Estimate` per `Measurement`.

    Attributes:
        config: the estimator configuration (`config.ekf`, `config.gate`, noise models).
        stats: counters of used, gated, invalid and dropped readings.
        track_restarts: tracks started afresh after more than `ekf.max_gap_s` without a
            reading (beyond the paper, as the smoother's `max_gap_s`).
    """

    # The scale needs ekf.variant keypoint_measurement (checked at construction).
    capabilities: ClassVar[Capabilities] = Capabilities(scale=True, ego_input=True)

    def __init__(self, config: EstimatorConfig) -> None:
        if config.ekf.variant not in VARIANTS:
            raise ValueError(
                f"unknown ekf variant {config.ekf.variant!r}; known variants: "
                f"{', '.join(sorted(VARIANTS))}"
            )
        self.config = config
        self.stats = EstimatorStats()
        self._guard = MeasurementGuard(readings_config(config), self.stats)
        self._gate: Gate = make_gate(config.gate, self.stats)
        self._gate_considered = config.gate.variance == "considered"
        self._jump = JumpWatch(config.gate)
        self._variant = config.ekf.variant
        self._scaled = config.scale.enabled
        if self._scaled and self._variant != "keypoint_measurement":
            raise ValueError(
                "scale.enabled needs ekf.variant keypoint_measurement (the keypoint as a "
                f"reading p / s of the state), got {self._variant!r}"
            )
        if config.depth_bias.enabled and self._variant != "keypoint_measurement":
            raise ValueError(
                "depth_bias.enabled needs ekf.variant keypoint_measurement (the keypoint is "
                f"what teaches the bias), got {self._variant!r}"
            )
        if config.consider.enabled and self._variant != "keypoint_measurement":
            raise ValueError(
                "consider.enabled needs ekf.variant keypoint_measurement (the analysis follows "
                f"a filter whose readings are corrections), got {self._variant!r}"
            )
        self._ego = EgoInput(self.stats) if config.use_ego_velocity else None
        self._target = TargetWatch()
        # The shared state layout (estimators/state.py): with `scale.enabled` or
        # `depth_bias.enabled` the filter runs on arrays (x, P) of the layout's components;
        # the paper's [p, v] filter on scalars (`_State`).
        self._layout = StateLayout.of(config)
        self._joint_filter = self._layout.dim > 2
        # The reported variance with the errors every frame shares (`consider.enabled`).
        self._consider = ConsiderCovariance(
            self._layout.dim, considered_sigmas(config), config.depth_noise.correlation_s
        )
        if self._guard.overshoot.band_m > 0:
            self._consider.band_sigma = self._guard.overshoot.band_sigma_per_m
        self._joint: tuple[FloatVector, FloatMatrix] | None = None  # lists: see predict_floats
        self._state: _State | None = None
        self._previous_keypoint_m: float | None = None
        self._last: Estimate | None = None
        self._last_reading_t_ns: int | None = None
        self.track_restarts = 0  # tracks started afresh after more than ekf.max_gap_s

    # --- what the contract tests (and a reader) need to rebuild the filter -----------------

    def transition(self, dt_s: float) -> NDArray[np.float64]:
        """F(dt) = [[1, dt], [0, 1]] for an interval of `dt_s` seconds."""
        return np.array([[1.0, dt_s], [0.0, 1.0]])

    def process_noise(self, dt_s: float) -> NDArray[np.float64]:
        """Q (2x2; m^2, m^2/s^2) added by one prediction over `dt_s` seconds.

        The paper's Q = diag(0.02, 0.8) is per step; `q_per_second` makes it a rate (times dt).
        """
        q_p, q_v = self._q(dt_s)
        return np.diag([q_p, q_v])

    def initial_covariance(self, sigma_m: float | None = None) -> NDArray[np.float64]:
        """P0 (2x2) of the state [reading, 0] set by the first usable reading.

        The EKF takes P0 from the config whatever the reading's sigma (`sigma_m`, unused; the
        argument exists so that every estimator answers the same question).
        """
        cfg = self.config.ekf
        return np.diag([cfg.initial_variance_m2, cfg.initial_rate_variance_m2ps2])

    @property
    def state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """(x, P) as new arrays, shapes (2,) and (2, 2); None before initialisation.

        With `scale.enabled`, the [p, v] block of the three-state filter."""
        joint = self._joint
        if joint is not None:
            x, P = joint
            return np.array(x[:2]), np.array([P[0][:2], P[1][:2]])
        s = self._state
        if s is None:
            return None
        return np.array([s.p, s.v]), np.array([[s.Ppp, s.Ppv], [s.Ppv, s.Pvv]])

    @property
    def scale_estimate(self) -> tuple[float, float] | None:
        """(s, sigma_s) of the person's scale; None without `scale.enabled` or before
        initialisation."""
        joint = self._joint
        if joint is None:
            return None
        s = self._layout.s
        return joint[0][s], math.sqrt(joint[1][s][s])

    # --- the Estimator protocol -------------------------------------------------------------

    def reset(self) -> None:
        """Forget the state, the gate's history and the stamps (the counters are kept)."""
        self._guard.reset()
        self._forget()

    def forget_track(self) -> None:
        """A person lost (the frame loop's `lost`): forget the track, as a restart after
        `ekf.max_gap_s` does; keep the stamps and the history of depth readings that judges
        the next keypoint (`keypoint_check`)."""
        self._forget_track()

    def _forget(self) -> None:
        """Forget the state and the gate's history, not the stamps."""
        self._guard.reset(keep_stamp=True)
        self._forget_track()
        self._target.reset()
        if self._ego is not None:
            self._ego.reset()

    def _forget_track(self) -> None:
        """Forget the state and the gate's history (a new track; the target and the ego
        input's history are kept)."""
        self._last_reading_t_ns = None
        self._gate.reset()
        self._jump.reset()
        self._state = None
        self._joint = None
        self._previous_keypoint_m = None
        self._last = None
        # The new track's scale starts from its prior: untaught for the overshoot's floor
        # from this frame on (the guard judged it with the old scale).
        self._consider.untaught_sigma_per_m = self.config.depth_noise.overshoot_untaught_sigma_per_m

    def update(self, measurement: Measurement) -> Estimate:
        """Run one prediction and the corrections this frame's readings allow."""
        t_ns = measurement.t_ns
        dt_s = self._guard.admit(t_ns)
        if dt_s == MeasurementGuard.DROP:
            return dropped_estimate(self._last, t_ns)
        self.stats.updates += 1
        keypoint_scale = None
        if self._scaled:
            new_target = self._target.changed(measurement.track_id)  # called on every frame
            if new_target and self._joint is not None and self.config.scale.reset == "new_track":
                self._reset_scale()
            # The keypoint cross-check judges the calibrated keypoint s kp (the prior's s
            # before the first frame, and after a reset on a new target).
            keypoint_scale = self.scale_estimate or (
                self.config.scale.initial,
                self.config.scale.initial_sigma,
            )
        readings = self._guard.readings(measurement, keypoint_scale)
        guard = self._guard
        self._consider.set_frame(
            guard.edge_sigma_m,
            guard.untaught_overshoot_sigma_per_m,
            guard.overshoot_sigma_per_m,
            guard.depth_overshoot_sigma_per_m,
        )
        travel_m = 0.0 if self._ego is None else self._ego.displacement_m(measurement, dt_s)
        if readings.depth_m is not None or readings.keypoint_m is not None:
            last, max_gap_s = self._last_reading_t_ns, self.config.ekf.max_gap_s
            if last is not None and max_gap_s is not None and (t_ns - last) * 1e-9 > max_gap_s:
                # Beyond the paper: after a gap with no reading the track starts afresh
                # from this reading (as the smoother's window does), scale included,
                # rather than correcting a prediction coasted for seconds.
                self.track_restarts += 1
                self._forget_track()
            self._last_reading_t_ns = t_ns
        if self._joint_filter:
            estimate = self._update_joint(t_ns, dt_s, readings, travel_m)
        elif self._state is None:
            estimate = self._initialise(t_ns, readings)
        else:
            assert dt_s is not None  # an initialised filter has admitted a stamp before
            estimate = self._step(t_ns, dt_s, readings, self._state, travel_m)
        if self._ego is not None and estimate.initialized:
            # The state's rate is the person's own; the estimate reports the distance's.
            estimate = dataclasses.replace(
                estimate, rate_mps=estimate.rate_mps + self._ego.current_mps
            )
        if estimate.initialized and self._consider.active:
            estimate = dataclasses.replace(estimate, variance_m2=self._consider.variance_m2)
        if estimate.initialized and not credible(estimate):
            self.stats.incredible_states += 1
            self._forget()
            estimate = Estimate.uninitialized(t_ns)
        self._previous_keypoint_m = readings.keypoint_m
        self._last = estimate
        return estimate

    # --- internals ----------------------------------------------------------------------

    def _q(self, dt_s: float) -> tuple[float, float]:
        cfg = self.config.ekf
        if cfg.q_per_second:
            return cfg.q_p_m2 * dt_s, cfg.q_v_m2ps2 * dt_s
        return cfg.q_p_m2, cfg.q_v_m2ps2

    def _initialise(self, t_ns: int, r: Readings) -> Estimate:
        cfg = self.config.ekf
        P0_pp, P0_vv = cfg.initial_variance_m2, cfg.initial_rate_variance_m2ps2
        consider = self._consider
        if r.depth_m is not None and r.depth_sigma_m is not None:
            s = _State(r.depth_m, 0.0, P0_pp, 0.0, P0_vv)
            if consider.active:
                consider.start(
                    _matrix(s),
                    consider.depth_sensitivity(self.config, r.depth_m, r.depth_m, r.depth_sigma_m),
                )
            # Seed the gate's history (the paper gate needs the previous reading); with the
            # state set from this reading the innovation is 0, so every gate accepts it.
            self._gate.accept(t_ns, r.depth_m, 0.0, P0_pp + _square(r.depth_sigma_m))
            depth_used, keypoint_used = True, False
            if self._variant == "keypoint_measurement" and r.keypoint_m is not None:
                assert r.keypoint_sigma_m is not None
                R = _square(r.keypoint_sigma_m)
                corrected = _correct(s, r.keypoint_m, R)
                if corrected is None:
                    self.stats.invalid_keypoints += 1
                else:
                    self._consider_keypoint(s, R, r.keypoint_m)
                    s, keypoint_used = corrected, True
        elif r.keypoint_m is not None and r.keypoint_sigma_m is not None:
            s = _State(r.keypoint_m, 0.0, P0_pp, 0.0, P0_vv)
            if consider.active:
                consider.start(_matrix(s), consider.keypoint_sensitivity(r.keypoint_m))
            depth_used, keypoint_used = False, True
        else:
            return Estimate.uninitialized(t_ns)
        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        self._state = s
        return _estimate(t_ns, s, None, depth_used, keypoint_used, False)

    def _step(self, t_ns: int, dt_s: float, r: Readings, s: _State, travel_m: float) -> Estimate:
        s, keypoint_used = self._predict(dt_s, r, s, travel_m)
        consider = self._consider
        if consider.active:  # keypoint_measurement: the constant-velocity prediction
            q_p, q_v = self._q(dt_s)
            consider.predict([[1.0, dt_s], [0.0, 1.0]], [[q_p, 0.0], [0.0, q_v]], dt_s)

        depth_used = depth_gated = False
        if r.depth_m is not None and r.depth_sigma_m is not None:
            R = _square(r.depth_sigma_m)
            innovation_m = r.depth_m - s.p  # y = z - H x^-
            innovation_variance_m2 = s.Ppp + R  # S = H P^- H^T + R
            row = None  # the reading as the consider analysis takes it, built once
            if consider.active:
                row = consider.depth_row(self.config, UNIT_P, R, r.depth_m, r.depth_sigma_m, s.p)
                if self._gate_considered:
                    innovation_variance_m2 = consider.innovation_variance(row)
            if self._gate.accept(t_ns, r.depth_m, innovation_m, innovation_variance_m2):
                corrected = _correct(s, r.depth_m, R)
                if corrected is None:
                    self.stats.invalid_depths += 1
                else:
                    if row is not None:
                        consider.apply(_matrix(s), [row])
                    s, depth_used = corrected, True
            else:
                depth_gated = True
        gated = after_gate(r, depth_gated)
        if self._jump.frame(gated, depth_gated, None, (s.p, s.Ppp)):
            self._restart(t_ns)
            return self._initialise(t_ns, r)
        self.stats.depth_gated += depth_gated
        standby, r = gated is not r, gated

        # Algorithm 2's "use only keypoint-based S-H" for a flagged reading (selectable);
        # keypoint_measurement applies the keypoint below in any case.
        keypoint_instead = (
            depth_gated
            and not keypoint_used
            and self.config.ekf.on_gated_depth == "keypoint"
            and self._variant != "keypoint_measurement"
        )
        if (
            self._variant == "keypoint_measurement" or keypoint_instead
        ) and r.keypoint_m is not None:
            assert r.keypoint_sigma_m is not None
            R = _square(r.keypoint_sigma_m)
            corrected = _correct(s, r.keypoint_m, R)
            if corrected is None:
                self.stats.invalid_keypoints += 1
            else:
                self._consider_keypoint(s, R, r.keypoint_m)
                s, keypoint_used = corrected, True

        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        self.stats.keypoint_standby_used += standby and keypoint_used
        self._state = s
        return _estimate(t_ns, s, None, depth_used, keypoint_used, depth_gated)

    def _consider_keypoint(self, s: _State, R: float, keypoint_m: float) -> None:
        """The consider analysis of the [p, v] filter's keypoint correction of `s`."""
        if self._consider.active:
            self._consider.apply(_matrix(s), [self._consider.keypoint_row(UNIT_P, R, keypoint_m)])

    def _predict(
        self, dt_s: float, r: Readings, s: _State, travel_m: float = 0.0
    ) -> tuple[_State, bool]:
        """x^-, P^- and whether the keypoint took part in the prediction; `travel_m`: the
        camera's own travel away from the person over dt (a known input, 0 without ego)."""
        q_p, q_v = self._q(dt_s)
        kp = r.keypoint_m
        if kp is not None:
            if self._variant == "keypoint_replaces_prediction":
                # The keypoint is the predicted distance; its variance is the previous
                # distance's plus the paper's per-step q_p, and it is independent of the
                # rate (P_pv = 0), which is held with its variance.
                return _State(kp, s.v, s.Ppp + q_p, 0.0, s.Pvv), True
            previous_kp = self._previous_keypoint_m
            if self._variant == "keypoint_drives_prediction" and previous_kp is not None:
                # p^- = p + (kp_k - kp_{k-1}): the Jacobian is the identity, so P^- = P + Q
                # with the rate held (q_v left out: nothing observes the rate here).
                return _State(s.p + (kp - previous_kp), s.v, s.Ppp + q_p, s.Ppv, s.Pvv), True
        # x^- = F x + [travel, 0]; P^- = F P F^T + Q with F = [[1, dt], [0, 1]], written out.
        Ppv_dt = s.Ppv + dt_s * s.Pvv
        return (
            _State(
                s.p + dt_s * s.v + travel_m,
                s.v,
                s.Ppp + dt_s * (s.Ppv + Ppv_dt) + q_p,  # P_pp + 2 dt P_pv + dt^2 P_vv + q_p
                Ppv_dt,
                s.Pvv + q_v,
            ),
            False,
        )

    def _restart(self, t_ns: int) -> None:
        """Both sensors jumped (`gate.restart_after`): the track starts anew from this
        frame's readings (the scale, with `scale.enabled`, from its prior)."""
        self.stats.jump_restarts += 1
        self._forget_track()
        self._last_reading_t_ns = t_ns

    # --- the filter on the shared layout [p, v, s] (`scale.enabled`) ------------------------

    def _reset_scale(self) -> None:
        """s back to its prior, uncorrelated with [p, v] (a new person)."""
        assert self._joint is not None
        cfg = self.config.scale
        x, P = list(self._joint[0]), [list(row) for row in self._joint[1]]
        s = self._layout.s
        x[s] = cfg.initial
        for i in range(len(x)):
            P[s][i] = P[i][s] = 0.0
        P[s][s] = cfg.initial_sigma * cfg.initial_sigma
        self._joint = x, P
        if self._consider.active:
            self._consider.reset_component(s, P[s][s])
        self.stats.scale_resets += 1

    def _correct_joint(
        self, x: FloatVector, P: FloatMatrix, h: Vector, y: float, R: float, teach: bool
    ) -> tuple[FloatVector, FloatMatrix] | None:
        """`state.correct_floats` with the scale frozen unless this frame `teach`es it; None
        when the result is not a usable state (the caller counts the reading)."""
        frozen = self._layout.s if self._layout.scaled and not teach else None
        out = correct_floats(x, P, h.tolist(), y, R, frozen=frozen)
        if out is None or not self._layout.usable(*out):
            return None
        return out

    def _consider_joint(self, P: FloatMatrix, row: ConsiderRow, teach: bool) -> None:
        """The consider analysis of one reading applied by `_correct_joint` (the same frozen
        scale) to the covariance `P` before it."""
        frozen = self._layout.s if self._layout.scaled and not teach else None
        self._consider.apply(P, [row], frozen)

    def _update_joint(
        self, t_ns: int, dt_s: float | None, r: Readings, travel_m: float
    ) -> Estimate:
        """The filter on the shared layout (`scale.enabled`, `depth_bias.enabled`)."""
        cfg, scale_cfg = self.config.ekf, self.config.scale
        layout = self._layout
        prior_s = (scale_cfg.initial, scale_cfg.initial_sigma * scale_cfg.initial_sigma)
        P0_pp, P0_vv = cfg.initial_variance_m2, cfg.initial_rate_variance_m2ps2
        depth_used = keypoint_used = depth_gated = teach = standby = False
        # The depth bias's prior (0 without it).
        var_b = self.config.depth_noise.overshoot_sigma_per_m**2 if layout.biased else 0.0
        if self._joint is None:
            if r.depth_m is not None and r.depth_sigma_m is not None:
                x0, P0 = layout.prior(r.depth_m, P0_pp, P0_vv, prior_s, var_b=var_b)
                x, P = x0.tolist(), P0.tolist()
                if self._consider.active:
                    m0 = self._consider.depth_sensitivity(
                        self.config, r.depth_m, r.depth_m, r.depth_sigma_m
                    )
                    self._consider.start(P0, m0)
                self._gate.accept(t_ns, r.depth_m, 0.0, P0_pp + _square(r.depth_sigma_m))
                depth_used = True
                teach = layout.scaled and teaches_scale(scale_cfg, r.depth_m, r.teaches)
            elif r.keypoint_m is not None:
                kp = r.keypoint_m
                s0, var_s0 = prior_s if layout.scaled else (1.0, 0.0)
                # p0 = s0 kp: Var p0 = P0_pp + kp^2 Var s, Cov(p0, s) = kp Var s.
                p0 = s0 * kp
                x0, P0 = layout.prior(
                    p0,
                    P0_pp + kp * kp * var_s0,
                    P0_vv,
                    prior_s,
                    cov_ps=kp * var_s0,
                    var_b=var_b,
                )
                x, P = x0.tolist(), P0.tolist()
                if self._consider.active:
                    self._consider.start(P0, self._consider.keypoint_sensitivity(kp))
                self.stats.keypoint_used += 1
                self._joint = x, P
                return _estimate(t_ns, x, P, False, True, False)
            else:
                return Estimate.uninitialized(t_ns)
        else:
            assert dt_s is not None
            x_prev, P_prev = self._joint
            q_p, q_v = self._q(dt_s)
            rw = scale_cfg.random_walk_sigma_per_sqrt_s
            bias = (1.0, 0.0)
            if layout.biased:
                sigma_b = self.config.depth_noise.overshoot_sigma_per_m
                bias = bias_step(self.config.depth_bias, sigma_b, dt_s)
            Q_pv = [[q_p, 0.0], [0.0, q_v]]
            F, Q, u = layout.step_floats(dt_s, Q_pv, travel_m, rw * rw * dt_s, bias=bias)
            x, P = predict_floats(x_prev, P_prev, F, Q, u)
            if self._consider.active:
                self._consider.predict(F, Q, dt_s)
            if r.depth_m is not None and r.depth_sigma_m is not None:
                R = _square(r.depth_sigma_m)
                # h(x) = p (+ b (p - start)+) linearised at the prediction.
                h_depth, predicted_depth = layout.depth_row(x)
                y = r.depth_m - predicted_depth
                consider_row = None
                if self._consider.active:
                    consider_row = self._consider.depth_row(
                        self.config, h_depth, R, r.depth_m, r.depth_sigma_m, x[0]
                    )
                S = innovation_variance(h_depth.tolist(), P, R)
                S_gate = S
                if self._gate_considered and consider_row is not None:
                    S_gate = self._consider.innovation_variance(consider_row)
                if self._gate.accept(t_ns, r.depth_m, y, S_gate):
                    # Whether the reading teaches judges it by the filter's own S, as the
                    # smoother's does, whichever S the gate takes.
                    teach = layout.scaled and teaches_scale(scale_cfg, r.depth_m, r.teaches, (y, S))
                    corrected = self._correct_joint(x, P, h_depth, y, R, teach)
                    if corrected is None:
                        self.stats.invalid_depths += 1
                        teach = False
                    else:
                        if consider_row is not None:
                            self._consider_joint(P, consider_row, teach)
                        (x, P), depth_used = corrected, True
                else:
                    depth_gated = True
            gated = after_gate(r, depth_gated)
            scale = None
            if layout.scaled:
                scale = (x[layout.s], math.sqrt(P[layout.s][layout.s]))
            if self._jump.frame(gated, depth_gated, scale, (x[0], P[0][0])):
                self._restart(t_ns)
                return self._update_joint(t_ns, None, r, travel_m)
            self.stats.depth_gated += depth_gated
            standby, r = gated is not r, gated
        if r.keypoint_m is not None and r.keypoint_sigma_m is not None:
            # h(x) = p / s linearised at the current x (after the depth correction).
            h, predicted_kp = layout.keypoint_row(x)
            y = r.keypoint_m - predicted_kp
            R = _square(r.keypoint_sigma_m)
            if teach:  # what s learns from it: its error lasts over frames
                R *= teach_inflation(scale_cfg, dt_s)
            corrected = self._correct_joint(x, P, h, y, R, teach)
            if corrected is None:
                self.stats.invalid_keypoints += 1
            else:
                if self._consider.active:
                    self._consider_joint(P, self._consider.keypoint_row(h, R, r.keypoint_m), teach)
                (x, P), keypoint_used = corrected, True
        self.stats.depth_used += depth_used
        self.stats.keypoint_used += keypoint_used
        self.stats.keypoint_standby_used += standby and keypoint_used
        self._joint = x, P
        return _estimate(t_ns, x, P, depth_used, keypoint_used, depth_gated)


def _estimate(
    t_ns: int,
    x: _State | FloatVector,
    P: FloatMatrix | None,
    depth_used: bool,
    keypoint_used: bool,
    depth_gated: bool,
) -> Estimate:
    """The estimate of the scalar [p, v] filter (`P` None) or of a joint (x, P)."""
    if isinstance(x, _State):
        p, v, var = x.p, x.v, x.Ppp
    else:
        assert P is not None
        p, v, var = x[0], x[1], P[0][0]
    return Estimate(
        t_ns=t_ns,
        distance_m=p,
        rate_mps=v,
        variance_m2=var,
        depth_used=depth_used,
        keypoint_used=keypoint_used,
        depth_gated=depth_gated,
    )


def _correct(s: _State, z_m: float, R_m2: float) -> _State | None:
    """Kalman correction with a scalar reading z of the distance (H = [1, 0]).

    Returns None when the result would not be finite (an infinite R, or a reading so large
    that the arithmetic overflows); the caller counts it as an invalid reading.
    """
    if not math.isfinite(R_m2):
        return None
    S = s.Ppp + R_m2  # H P H^T + R
    Kp = s.Ppp / S  # K = P H^T / S = [P_pp, P_pv] / S
    Kv = s.Ppv / S
    y = z_m - s.p
    # Joseph form P = (I - K H) P (I - K H)^T + K R K^T, expanded for H = [1, 0], instead of
    # the paper's (I - K H) P: it stays symmetric and positive semi-definite under rounding
    # (the short form subtracts nearly equal numbers when R << P, e.g. a 1 cm D435i sigma
    # against P0 = 1 m^2) and is right for any gain, not only the optimal one.
    one_minus_Kp = 1.0 - Kp
    Ppp = one_minus_Kp * one_minus_Kp * s.Ppp + R_m2 * Kp * Kp
    Ppv = one_minus_Kp * (s.Ppv - Kv * s.Ppp) + R_m2 * Kp * Kv
    Pvv = s.Pvv - 2.0 * Kv * s.Ppv + Kv * Kv * S
    out = _State(s.p + Kp * y, s.v + Kv * y, Ppp, Ppv, Pvv)
    if not (all(math.isfinite(value) for value in out) and Ppp > 0.0):
        return None
    return out


UNIT_P = [1.0, 0.0]  # H of a reading of the distance, [p, v] filter


def _matrix(s: _State) -> FloatMatrix:
    """P of the [p, v] filter as nested lists."""
    return [[s.Ppp, s.Ppv], [s.Ppv, s.Pvv]]


def _square(sigma_m: float) -> float:
    """sigma^2 as a float that overflows to inf (`**` would raise OverflowError)."""
    return sigma_m * sigma_m
