"""The `control:` section: the follow controller's set point, gains, limits and fallbacks,
and the vehicle response the closed-loop simulation gives the drone."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from estimators.bounds import bounded

__all__ = ["ControlConfig", "DroneModelConfig", "LostAction"]

LostAction = Literal["hold", "back_off", "climb"]


def _check_positive(obj: object, names: tuple[str, ...], *, allow_zero: bool = False) -> None:
    for name in names:
        value = getattr(obj, name)
        bad = not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero)
        if bad:
            need = "a non-negative" if allow_zero else "a positive"
            raise ValueError(f"{name} must be {need} number, got {value}")


@dataclass(frozen=True)
class DroneModelConfig:
    """First-order velocity response of the simulated drone to a velocity command.

    v' = (v_cmd - v) / tau per axis; yaw rate likewise with its own time constant.
    """

    velocity_time_constant_s: float = bounded(0.4, gt=0, le=60)
    yaw_rate_time_constant_s: float = bounded(0.2, gt=0, le=60)
    # camera height above the person's torso centre
    start_altitude_m: float = bounded(0.0, ge=-100, le=100)

    def __post_init__(self) -> None:
        _check_positive(self, ("velocity_time_constant_s", "yaw_rate_time_constant_s"))


@dataclass(frozen=True)
class ControlConfig:
    """Follow controller (see docs/control.md for the command frame and every rule).

    Distance error e = d_est - setpoint_m (m; positive: too far, so fly forward).
    vx = kp_per_s * e + ki_per_s2 * integral(e dt) + kd * rate_mps
         + ego_feedforward * (the drone's own forward speed), then limited.

    setpoint_m: distance to hold, metres (the paper: 5 m within 3-10 m).
    kp_per_s: forward speed per metre of error, 1/s.
    ki_per_s2: forward speed per metre-second of integrated error, 1/s^2.
    kd: forward speed per m/s of the estimated distance rate (dimensionless); derivative
        on the estimator's filtered rate, not on a finite difference of the distance.
    ego_feedforward: gain on the drone's own forward speed (0 disables); with kd = 1 the
        sum rate + own speed is the person's speed away from the camera.
    integral_limit_m_s: |integral(e dt)| is clamped here (anti-windup, with clamping).
    integral_band_m: the error is integrated only while |e| <= this (conditional
        integration: a large approach or retreat does not wind the integral up).
    max_speed_mps, max_accel_mps2: per-axis limits on the commanded velocity and on its
        change between commands.
    min_distance_m: no approach (vx > 0) is commanded while d_est < min_distance_m or
        d_est - guard_sigma_k * sigma < min_distance_m.
    guard_lookahead_s: the guard judges the distance this far ahead at the estimate's
        closing rate, d_est + min(rate, 0) * guard_lookahead_s, seconds (0: now): the
        drone keeps closing for about its velocity time constant after the guard trips,
        so a guard on the present distance stops it inside min_distance_m.
    max_estimate_age_s: an estimate is stale when its last reading is older than this.
    max_sigma_m: an estimate is uncertain when its standard deviation exceeds this.
    hold_timeout_s: stale/uncertain for longer than this: `lost_action` instead of hold.
    lost_action: `hold`, `back_off` (fly backwards at back_off_speed_mps) or `climb`
        (climb at climb_speed_mps); either lasts at most lost_action_max_s, then hold.
    yaw_kp_per_s: yaw rate per radian of the target's bearing off the optical axis, 1/s.
    max_yaw_rate_rps: limit on the commanded yaw rate, rad/s.
    """

    setpoint_m: float = bounded(5.0, gt=0, le=100)
    kp_per_s: float = bounded(1.0, ge=0, le=100)
    ki_per_s2: float = bounded(0.05, ge=0, le=100)
    kd: float = bounded(0.8, ge=0, le=100)
    ego_feedforward: float = bounded(0.8, ge=0, le=2)
    integral_limit_m_s: float = bounded(4.0, ge=0, le=1e3)
    integral_band_m: float = bounded(1.0, ge=0, le=1e3)
    max_speed_mps: float = bounded(6.0, gt=0, le=50)
    max_accel_mps2: float = bounded(4.0, gt=0, le=100)
    min_distance_m: float = bounded(3.0, ge=0, le=100)
    guard_sigma_k: float = bounded(2.0, ge=0, le=10)
    guard_lookahead_s: float = bounded(0.0, ge=0, le=10)
    max_estimate_age_s: float = bounded(0.5, gt=0, le=60)
    max_sigma_m: float = bounded(1.0, gt=0, le=1e3)
    hold_timeout_s: float = bounded(1.5, ge=0, le=60)
    lost_action: LostAction = "back_off"
    back_off_speed_mps: float = bounded(0.5, ge=0, le=50)
    climb_speed_mps: float = bounded(0.5, ge=0, le=50)
    lost_action_max_s: float = bounded(4.0, ge=0, le=600)
    yaw_kp_per_s: float = bounded(1.5, ge=0, le=100)
    max_yaw_rate_rps: float = bounded(1.0, gt=0, le=10)
    drone: DroneModelConfig = field(default_factory=DroneModelConfig)

    def __post_init__(self) -> None:
        _check_positive(
            self,
            (
                "setpoint_m",
                "max_speed_mps",
                "max_accel_mps2",
                "max_estimate_age_s",
                "max_sigma_m",
                "max_yaw_rate_rps",
            ),
        )
        _check_positive(
            self,
            (
                "kp_per_s",
                "ki_per_s2",
                "kd",
                "ego_feedforward",
                "integral_limit_m_s",
                "integral_band_m",
                "min_distance_m",
                "guard_sigma_k",
                "guard_lookahead_s",
                "hold_timeout_s",
                "back_off_speed_mps",
                "climb_speed_mps",
                "lost_action_max_s",
                "yaw_kp_per_s",
            ),
            allow_zero=True,
        )
        if self.setpoint_m <= self.min_distance_m:
            raise ValueError(
                f"setpoint_m ({self.setpoint_m}) must be above min_distance_m "
                f"({self.min_distance_m})"
            )
