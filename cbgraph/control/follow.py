"""The follow controller: keeps the estimated camera-to-body distance at a set point.

One `step` per frame: the newest `Estimate`, optionally the target's horizontal pixel
position (for yaw) and the drone's own velocity along the camera axis (for feedforward),
in; one `VelocityCommand` out. The rules, in order of precedence:

0. A target the operator has not confirmed yet (`confirmed=False`, the frame loop's
   `LoopOutput.awaiting_confirmation`): hold (vx and vz -> 0, never approaching), turning
   to keep the person in view: reason `awaiting_confirmation`.
1. Stale (no reading for `max_estimate_age_s`, no initialized estimate, or an estimate the
   frame loop calls `coasting` or `lost`) or uncertain
   (sigma > `max_sigma_m`): hold (vx -> 0); after `hold_timeout_s`, the configured
   `lost_action` (back off / climb) for at most `lost_action_max_s`, then hold again.
2. Minimum-distance guard: while d_g < min_distance_m or d_g - k sigma < min_distance_m,
   vx is clipped to <= 0 (it may back off, it never approaches); d_g is d_est, or with
   `guard_lookahead_s` the distance that far ahead at the estimate's closing rate.
3. Otherwise PID on e = d_est - set point, with speed and acceleration limits.

No approach is ever commanded in 1 or 2: the acceleration limit may slow a change of
command, but never delays stopping an approach (vx is clipped to <= 0 after it).
"""

from __future__ import annotations

import math

from cbgraph.camera import CameraIntrinsics
from cbgraph.control.command import CommandReason, VelocityCommand
from cbgraph.control.config import ControlConfig
from cbgraph.control.errors import ControlError
from estimators.records import Estimate

__all__ = ["FollowController", "bearing_rad"]


def bearing_rad(target_u_px: float, intrinsics: CameraIntrinsics) -> float:
    """Horizontal angle of the pixel column `target_u_px` off the optical axis, radians;
    positive to the right of the image centre (pinhole: tan(bearing) = (u - cx) / fx)."""
    return math.atan2(target_u_px - intrinsics.cx_px, intrinsics.fx_px)


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


class FollowController:
    """PID distance keeper with limits, anti-windup, a minimum-distance guard, yaw centring
    and stale-estimate fallbacks. Stateful; call `step` with strictly increasing stamps."""

    def __init__(self, config: ControlConfig, intrinsics: CameraIntrinsics) -> None:
        self.config = config
        self.intrinsics = intrinsics
        self.reset()

    def reset(self) -> None:
        """Forget the integral, the previous command, the stamps and the lost-target timer."""
        self._last_t_ns: int | None = None
        self._integral_m_s = 0.0
        self._vx_mps = 0.0
        self._vz_mps = 0.0
        self._last_reading_t_ns: int | None = None
        self._degraded_since_ns: int | None = None

    @property
    def integral_m_s(self) -> float:
        """The integrated distance error, metre-seconds."""
        return self._integral_m_s

    def step(
        self,
        t_ns: int,
        estimate: Estimate | None,
        target_u_px: float | None = None,
        ego_velocity_mps: float | None = None,
        *,
        confirmed: bool = True,
    ) -> VelocityCommand:
        """The command at `t_ns` (nanoseconds).

        Args:
            t_ns: command stamp, strictly after the previous one.
            estimate: the newest estimate (None: none yet); its `t_ns` must not be after
                `t_ns`. Its age is measured from the last estimate that used a reading.
            target_u_px: the target's horizontal image position this frame, pixels (None:
                not seen; no yaw command).
            ego_velocity_mps: the drone's own velocity along the camera axis, m/s,
                positive moving away from the person (as `Measurement.ego_velocity_mps`).
            confirmed: False while the target's identity waits for the operator (rule 0).
        """
        cfg = self.config
        dt_s = self._admit(t_ns)
        if estimate is not None:
            if estimate.t_ns > t_ns:
                raise ControlError(
                    f"estimate stamp {estimate.t_ns} ns is after the command stamp {t_ns} ns"
                )
            used = estimate.initialized and (estimate.depth_used or estimate.keypoint_used)
            last = self._last_reading_t_ns
            if used and (last is None or estimate.t_ns > last):
                self._last_reading_t_ns = estimate.t_ns

        initialized = (
            estimate is not None and estimate.initialized and math.isfinite(estimate.distance_m)
        )
        distance_m = estimate.distance_m if initialized and estimate is not None else math.nan
        sigma_m = (
            math.sqrt(estimate.variance_m2)
            if initialized and estimate is not None and estimate.variance_m2 >= 0
            else math.inf
        )
        age_s = (
            (t_ns - self._last_reading_t_ns) / 1e9
            if self._last_reading_t_ns is not None
            else math.inf
        )
        # The frame loop's verdict counts too: a coasting estimate is a prediction, a lost
        # one no estimate at all; neither may bring the drone closer.
        status = estimate.status if estimate is not None else ""
        stale = not initialized or age_s > cfg.max_estimate_age_s or status in ("coasting", "lost")
        uncertain = initialized and not sigma_m <= cfg.max_sigma_m

        yaw_rate = 0.0
        if target_u_px is not None and math.isfinite(target_u_px):
            # Turning towards the target's bearing re-centres it: a target right of centre
            # (bearing > 0) needs a clockwise (positive FRD) yaw rate.
            bearing = bearing_rad(target_u_px, self.intrinsics)
            yaw_rate = _clip(cfg.yaw_kp_per_s * bearing, cfg.max_yaw_rate_rps)

        if not confirmed:
            vx = min(self._limit_accel(0.0, self._vx_mps, dt_s), 0.0)
            vz = self._limit_accel(0.0, self._vz_mps, dt_s)
            return self._emit(
                t_ns,
                vx,
                vz,
                yaw_rate,
                "awaiting_confirmation",
                age_s=age_s,
                distance_m=distance_m,
                stale=stale,
                uncertain=uncertain,
            )
        if stale or uncertain:
            return self._degraded(t_ns, dt_s, stale, uncertain, age_s, distance_m, yaw_rate)
        self._degraded_since_ns = None
        assert estimate is not None

        # Guard on the estimate and on its k-sigma lower bound: an uncertain near estimate
        # must not let the drone close in on a person who may already be closer.
        rate = estimate.rate_mps if math.isfinite(estimate.rate_mps) else 0.0
        # The distance the drone will have closed to before it can stop (an opening rate
        # never relaxes the guard).
        guard_m = distance_m + min(rate, 0.0) * cfg.guard_lookahead_s
        guard = (
            guard_m < cfg.min_distance_m
            or guard_m - cfg.guard_sigma_k * sigma_m < cfg.min_distance_m
        )
        error_m = distance_m - cfg.setpoint_m
        integrate = abs(error_m) <= cfg.integral_band_m
        integral_candidate = (
            _clip(self._integral_m_s + error_m * dt_s, cfg.integral_limit_m_s)
            if integrate
            else self._integral_m_s
        )
        p_term = cfg.kp_per_s * error_m
        i_term = cfg.ki_per_s2 * integral_candidate
        d_term = cfg.kd * rate
        # The drone's forward speed is minus its velocity away from the person.
        ff_term = (
            cfg.ego_feedforward * -ego_velocity_mps
            if ego_velocity_mps is not None and math.isfinite(ego_velocity_mps)
            else 0.0
        )
        raw = p_term + i_term + d_term + ff_term
        vx = self._limit_accel(_clip(raw, cfg.max_speed_mps), self._vx_mps, dt_s)
        if guard:
            vx = min(vx, 0.0)
        # Anti-windup by clamping: keep the old integral when the limits cut the output in
        # the direction the error pushes it.
        if not (vx != raw and (raw - vx) * error_m > 0):
            self._integral_m_s = integral_candidate
        vz = self._limit_accel(0.0, self._vz_mps, dt_s)
        reason: CommandReason = "min_distance_guard" if guard else "tracking"
        return self._emit(
            t_ns,
            vx,
            vz,
            yaw_rate,
            reason,
            age_s=age_s,
            distance_m=distance_m,
            p_term_mps=p_term,
            i_term_mps=i_term,
            d_term_mps=d_term,
            ff_term_mps=ff_term,
        )

    def _admit(self, t_ns: int) -> float:
        if isinstance(t_ns, bool) or not isinstance(t_ns, int):
            raise ControlError(
                f"command stamp must be an integer number of nanoseconds, got {t_ns!r}"
            )
        last = self._last_t_ns
        if last is not None and t_ns <= last:
            kind = "duplicate" if t_ns == last else "backwards"
            raise ControlError(
                f"{kind} stamp: {t_ns} ns is not after the previous command {last} ns"
            )
        self._last_t_ns = t_ns
        # The first command has no interval: it repeats the initial (zero) velocity.
        return 0.0 if last is None else (t_ns - last) / 1e9

    def _limit_accel(self, target: float, previous: float, dt_s: float) -> float:
        step = self.config.max_accel_mps2 * dt_s
        return previous + _clip(target - previous, step)

    def _degraded(
        self,
        t_ns: int,
        dt_s: float,
        stale: bool,
        uncertain: bool,
        age_s: float,
        distance_m: float,
        yaw_rate: float,
    ) -> VelocityCommand:
        cfg = self.config
        if self._degraded_since_ns is None:
            self._degraded_since_ns = t_ns
        degraded_s = (t_ns - self._degraded_since_ns) / 1e9
        lost_s = degraded_s - cfg.hold_timeout_s
        reason: CommandReason = "hold"
        vx_target, vz_target = 0.0, 0.0
        if 0.0 < lost_s <= cfg.lost_action_max_s:
            if cfg.lost_action == "back_off":
                reason, vx_target = "back_off", -cfg.back_off_speed_mps
            elif cfg.lost_action == "climb":
                reason, vz_target = "climb", -cfg.climb_speed_mps  # FRD: up is -z
        vx = min(self._limit_accel(vx_target, self._vx_mps, dt_s), 0.0)
        vz = self._limit_accel(vz_target, self._vz_mps, dt_s)
        return self._emit(
            t_ns,
            vx,
            vz,
            yaw_rate,
            reason,
            age_s=age_s,
            distance_m=distance_m,
            stale=stale,
            uncertain=uncertain,
        )

    def _emit(
        self,
        t_ns: int,
        vx: float,
        vz: float,
        yaw_rate: float,
        reason: CommandReason,
        *,
        age_s: float,
        distance_m: float,
        stale: bool = False,
        uncertain: bool = False,
        **terms: float,
    ) -> VelocityCommand:
        """The command (no lateral velocity), its velocities kept as the start of the next
        command's acceleration limit; `terms`: the PID terms (`p_term_mps`, ...)."""
        self._vx_mps, self._vz_mps = vx, vz
        return VelocityCommand(
            t_ns=t_ns,
            vx_mps=vx,
            vy_mps=0.0,
            vz_mps=vz,
            yaw_rate_rps=yaw_rate,
            reason=reason,
            stale=stale,
            uncertain=uncertain,
            estimate_age_s=age_s,
            distance_m=distance_m,
            **terms,
        )
