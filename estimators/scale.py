"""What the EKF and the smoother share about the person's scale and the drone's own motion.

Scale (docs/scale-and-ego.md): the pinhole monocular distance is d_kp = fx * L_assumed / x
while the truth is d = fx * L_true / x for the same S-H pixel length x, so with
s = L_true / L_assumed the keypoint reading is h(p, s) = p / s.

Ego motion: the distance p grows at the person's own rate v (away from the camera) plus the
camera's velocity u away from the person (`Measurement.ego_velocity_mps`), dp/dt = v + u.
The state's rate is the person's own v (smooth: a walker), u is a known input.
"""

from __future__ import annotations

import dataclasses
import math

from estimators.base import MAX_EGO_MPS, EstimatorStats
from estimators.config import EstimatorConfig, ScaleConfig
from estimators.records import Measurement

TEACH_MAX_SIGMAS = 3.0  # a depth this many innovation sigmas off does not teach the scale

__all__ = [
    "TEACH_MAX_SIGMAS",
    "EgoInput",
    "TargetWatch",
    "keypoint_jacobian",
    "keypoint_model",
    "readings_config",
    "teach_inflation",
    "teaches_scale",
]


def keypoint_model(p_m: float, scale: float) -> float:
    """h(p, s) = p / s: the monocular distance (m) of a person of scale s at distance p."""
    return p_m / scale


def keypoint_jacobian(p_m: float, scale: float) -> tuple[float, float]:
    """(dh/dp, dh/ds) = (1 / s, -p / s^2) of `keypoint_model` (1, m)."""
    return 1.0 / scale, -p_m / (scale * scale)


def readings_config(config: EstimatorConfig) -> EstimatorConfig:
    """The config whose noise models the `MeasurementGuard` applies: with the scale estimated,
    the keypoint's relative sigma is `scale.keypoint_relative` (see `ScaleConfig`)."""
    rel = config.scale.keypoint_relative
    if config.scale.enabled and rel is not None:
        config = dataclasses.replace(
            config, keypoint_noise=dataclasses.replace(config.keypoint_noise, relative=rel)
        )
    return config


def teaches_scale(
    config: ScaleConfig,
    depth_used_m: float | None,
    teaches: bool = True,
    innovation: tuple[float, float] | None = None,
) -> bool:
    """Whether this frame may change the scale: a used depth reading within the good range,
    on a frame the guard lets teach (`Readings.teaches`: torso not tilted, keypoint judged
    against a depth its history vouches for), and not more than `TEACH_MAX_SIGMAS` off the
    prediction (`innovation` (y, S): the reading less the prediction, m, and its variance,
    m^2; what the chi2 gate rejects outright, but the paper's gate, none, or a robust loss
    lets in: a depth 14 m off 1 ms later once taught s below 0 through the keypoint's
    linearised row)."""
    if innovation is not None:
        y, S = innovation
        if not y * y <= TEACH_MAX_SIGMAS * TEACH_MAX_SIGMAS * S:
            return False
    return teaches and depth_used_m is not None and depth_used_m <= config.teach_max_depth_m


def teach_inflation(config: ScaleConfig, dt_s: float | None) -> float:
    """The factor on a teaching keypoint's variance: (1 + phi) / (1 - phi) with
    phi = exp(-dt / tau), tau = `teach_correlation_s` and dt the frame interval (s); about
    2 tau / dt for dt << tau, 1 on a track's first frame (`dt_s` None) and with tau = 0.

    An AR(1) error of correlation time tau, sampled every dt, averages over a long run as if
    each sample were independent with this many times its variance (the factor is the sum of
    its autocorrelation over every lag, sum_k phi^|k|)."""
    tau = config.teach_correlation_s
    if dt_s is None or tau <= 0.0 or dt_s <= 0.0:
        return 1.0
    phi = math.exp(-dt_s / tau)
    return (1.0 + phi) / (1.0 - phi)


class TargetWatch:
    """Notices a change of target: the track id turns into a different non-None id.

    A frame without a track id (no person, or an untracked source) changes nothing.
    """

    def __init__(self) -> None:
        self._track_id: int | None = None

    def changed(self, track_id: int | None) -> bool:
        """True when `track_id` is a new target (not on the first id seen)."""
        if track_id is None:
            return False
        previous, self._track_id = self._track_id, track_id
        return previous is not None and previous != track_id

    def reset(self) -> None:
        self._track_id = None


class EgoInput:
    """The drone's velocity along the camera axis as a known input of the motion model.

    `displacement_m(m, dt_s)` is the camera's own travel away from the person over the
    interval that ends at `m`: the trapezoid of the velocities at both ends (the exact
    travel under a linear velocity change, and u * dt for a constant one); with only one end
    known, that one held; with neither, 0. A missing or non-finite velocity is counted in
    `stats.ego_missing`; one beyond MAX_EGO_MPS is taken as missing and also counted in
    `stats.ego_implausible`. `current_mps` is the velocity that travel used for the interval's
    end at `m`: this frame's, the previous frame's where this one is missing (held), 0 where
    both are; the estimators report the distance's rate v + `current_mps`, so the rate
    agrees with the prediction.
    """

    def __init__(self, stats: EstimatorStats) -> None:
        self.stats = stats
        self._previous_mps: float | None = None
        self.current_mps: float = 0.0  # the velocity used for this frame's end, m/s

    def observe(self, m: Measurement) -> float | None:
        """The usable velocity of `m` (m/s), None (counted) when it is missing."""
        u = m.ego_velocity_mps
        if u is not None and math.isfinite(u) and abs(u) > MAX_EGO_MPS:
            self.stats.ego_implausible += 1
            u = None
        if u is None or not math.isfinite(u):
            self.stats.ego_missing += 1
            return None
        return float(u)

    def displacement_m(self, m: Measurement, dt_s: float | None) -> float:
        """Observe `m` and return the camera's travel since the previous frame, metres;
        sets `current_mps`."""
        previous = self._previous_mps
        u = self.observe(m)
        # Held: a missing velocity is the previous frame's for this end (the next interval
        # starts from `u` itself, so two missing in a row give no travel).
        held = u if u is not None else previous
        self.current_mps = 0.0 if held is None else held
        self._previous_mps = u
        if dt_s is None:
            return 0.0
        if u is not None and previous is not None:
            return 0.5 * dt_s * (previous + u)
        return 0.0 if held is None else dt_s * held

    def reset(self) -> None:
        self._previous_mps = None
        self.current_mps = 0.0
