"""The `Estimator` protocol and what every implementation shares: stamp checks, reading
validation with counters, and the noise models applied to each reading."""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import ClassVar, NamedTuple, Protocol, runtime_checkable

from estimators.config import EstimatorConfig, KeypointCheckConfig
from estimators.edge import EdgeEvidence
from estimators.errors import StampError
from estimators.noise import depth_sigma_m, keypoint_sigma_m, with_overshoot_sigma_m
from estimators.overshoot import OvershootEvidence
from estimators.records import Estimate, Measurement, SmoothedEstimate, usable
from estimators.shoulders import ShoulderRatio

__all__ = [
    "MAX_EGO_MPS",
    "MAX_READING_M",
    "MAX_SIGMA_M",
    "MIN_READING_M",
    "MIN_SIGMA_M",
    "Capabilities",
    "DepthHistory",
    "Estimator",
    "EstimatorStats",
    "MeasurementGuard",
    "Readings",
    "after_gate",
    "credible",
    "credible_smoothed",
    "dropped_estimate",
    "forget_track",
]

# Readings beyond this are arithmetic accidents, not camera or model outputs (no depth camera
# or keypoint model sees a person a kilometre away); they are counted as invalid so that
# neither the state (and F x over a long gap) nor the scale is driven somewhere no reading
# of a real person can bring it back from.
MAX_READING_M = 1.0e3
# Nor is a person a centimetre from the lens: a reading below this is refused the same way.
MIN_READING_M = 0.01
# A reading's sigma (given with it or from the noise model) outside [MIN_SIGMA_M, MAX_SIGMA_M]
# is refused the same way: no camera or model measures a person to a tenth of a millimetre,
# a reading a thousand kilometres wide says nothing, and either end would overflow or divide
# by zero in the solvers (1 / sigma^2 past about 1e-154, sigma^2 past about 1e154).
MIN_SIGMA_M = 1.0e-4
MAX_SIGMA_M = 1.0e6
# The drone's own speed along the camera axis beyond this (360 km/h) is a unit or parsing
# error, not a flight: refused and counted (`stats.ego_implausible`), the frame taken as one
# without an ego velocity.
MAX_EGO_MPS = 100.0


@dataclass(frozen=True)
class Capabilities:
    """What an estimator class offers beyond the protocol, so that no code outside
    `estimators/` needs to know a kind by its name.

    smoothed: its estimates carry `Estimate.smoothed` (the fixed-lag value of an earlier
        frame): the CSV gains the smoothed columns, the tables a smoothed row.
    scale: it can estimate the person's scale (`EstimatorConfig.scale.enabled`).
    ego_input: it can take the drone's own velocity as a known input
        (`EstimatorConfig.use_ego_velocity`).
    """

    smoothed: bool = False
    scale: bool = False
    ego_input: bool = False


@runtime_checkable
class Estimator(Protocol):
    """A C-B distance estimator: one `Estimate` per `Measurement`, in stamp order.
    `capabilities` is a class attribute (the registry reads it without building one)."""

    capabilities: ClassVar[Capabilities]
    config: EstimatorConfig
    stats: EstimatorStats

    def update(self, measurement: Measurement) -> Estimate:
        """Take one frame's readings (either or both may be missing) and return the estimate."""
        ...

    def reset(self) -> None:
        """Forget the state, the gate's history and the stamps (the counters are kept)."""
        ...


@dataclass
class EstimatorStats:
    """Counters of what an estimator did with its input (explicit, counted fallbacks).

    `smoothed_skipped` (the smoother only): frames that left the smoother's window without
    ever being reported as `Estimate.smoothed`. Each update reports the oldest frame left in
    the window; an update whose cutoff (newest - lag) crosses two frames at once (30 Hz stamps
    rounded to whole nanoseconds do that now and then) marginalises one frame unreported, and
    a window dropped whole (a track lost for more than `max_gap_s`, a solver recovery, a
    reset) takes its unreported frames with it.
    """

    updates: int = 0
    dropped_stamps: int = 0
    invalid_keypoints: int = 0
    invalid_depths: int = 0
    depth_used: int = 0
    depth_gated: int = 0
    keypoint_used: int = 0
    solver_recoveries: int = 0
    scale_resets: int = 0  # the scale went back to its prior on a change of target
    # `use_ego_velocity` frames without a usable ego velocity: the other end of the interval's
    # velocity is held for it (0 when that one is missing too), see `EgoInput`.
    ego_missing: int = 0
    ego_implausible: int = 0  # of those, a velocity given but beyond MAX_EGO_MPS
    keypoint_rejected: int = 0  # keypoints dropped by `keypoint_check` (depth disagreed)
    keypoint_foreshortened: int = 0  # of those, for the torso's tilt (`max_width_ratio`)
    # tilted keypoints read from the shoulder width and kept (`keypoint_check.on_tilt`)
    keypoint_from_shoulders: int = 0
    # of the shoulder readings held back by a trusted depth, those that took the depth's
    # place after the gate rejected it (`keypoint_check.on_tilt: shoulders_standby`)
    keypoint_standby_used: int = 0
    keypoint_derivative_rejected: int = 0  # keypoints dropped by `keypoint_derivative`
    depth_second_surface: int = 0  # frames whose depth came from `Measurement.depth_alt_m`
    gate_recoveries: int = 0  # lock-outs ended by the gate's recovery (`gate.recover`)
    # runs of rejections that began with a jump away from an established depth track, whose
    # recovery was refused (`gate.recover_max_rate_mps`)
    gate_recoveries_refused: int = 0
    jump_restarts: int = 0  # tracks started anew on a jump of both sensors (`gate.restart_after`)
    smoothed_skipped: int = 0  # smoother frames never reported as smoothed (see above)
    incredible_states: int = 0  # tracks forgotten for a state that left `credible`


class Readings(NamedTuple):
    """The usable readings of one measurement with their sigmas (metres); None = missing.
    `teaches`: False when this frame may not teach the person's scale: the shoulder width
    says the torso is tilted beyond `scale.teach_max_width_ratio`, or (`keypoint_check` on)
    the depth reading is not one its history vouches for, so the keypoint went unjudged (a
    track's first frames, a depth spike). One unjudged frame whose keypoint read 3.5x the
    depth taught a scale of 0.86 that no later reading beyond `teach_max_depth_m` could
    undo: the estimate sat 0.3 m off two agreeing sensors for good."""

    keypoint_m: float | None
    keypoint_sigma_m: float | None
    depth_m: float | None
    depth_sigma_m: float | None
    teaches: bool = True
    # A tilted torso's shoulder reading held back because a trusted depth reading stands
    # in (`keypoint_check.on_tilt: shoulders_standby`); `after_gate` puts it in place of
    # the keypoint where the gate rejects that depth.
    standby_keypoint_m: float | None = None
    standby_keypoint_sigma_m: float | None = None


def after_gate(r: Readings, depth_gated: bool) -> Readings:
    """`r` once the gate has judged its depth: where it rejected the depth and a shoulder
    reading stands by, that reading as the frame's keypoint; otherwise `r` itself. The
    estimator counts it in `stats.keypoint_standby_used` where it applies it, and starts a
    jump restart from `r` (the standby never stands beside the depth it was held for)."""
    if not depth_gated or r.keypoint_m is not None or r.standby_keypoint_m is None:
        return r
    return r._replace(keypoint_m=r.standby_keypoint_m, keypoint_sigma_m=r.standby_keypoint_sigma_m)


def calibrated_keypoint(
    keypoint_m: float, sigma_m: float, scale: float, scale_sigma: float
) -> tuple[float, float]:
    """(s kp, sigma): the keypoint distance calibrated by the person's scale (the model:
    kp = p / s) and its sigma to first order in both errors, sqrt((s sigma_kp)^2 +
    (kp sigma_s)^2), metres."""
    return scale * keypoint_m, math.hypot(scale * sigma_m, keypoint_m * scale_sigma)


def _judged_keypoint(
    keypoint_m: float | None, sigma_m: float | None, scale: tuple[float, float] | None
) -> tuple[float, float] | None:
    """(m, sigma) of a keypoint as the checks judge it: calibrated by the person's scale
    (s, sigma_s) where one is estimated (`calibrated_keypoint`); None without a keypoint."""
    if keypoint_m is None or sigma_m is None:
        return None
    if scale is None:
        return keypoint_m, sigma_m
    return calibrated_keypoint(keypoint_m, sigma_m, *scale)


def _tilted(measurement: Measurement, max_width_ratio: float) -> bool:
    """The shoulder width exceeds `max_width_ratio` S-H lengths (0: never): the torso is
    tilted towards the camera. A measurement without both lengths is not judged."""
    width, sh = measurement.shoulder_width_px, measurement.sh_px
    return (
        max_width_ratio > 0
        and width is not None
        and sh is not None
        and width > max_width_ratio * sh
    )


def _scale_taught(keypoint_scale: tuple[float, float] | None, max_sigma: float) -> bool:
    """Whether the person's scale (s, sigma_s) is known to a sigma of at most `max_sigma`
    (`keypoint_check.shoulders_taught_sigma`; 0: never); False without an estimated scale."""
    return max_sigma > 0 and keypoint_scale is not None and keypoint_scale[1] <= max_sigma


def _torso_lengths_px(measurement: Measurement) -> tuple[float, float] | None:
    """(S-H length, shoulder width) in pixels when both are usable numbers, else None."""
    sh, width = measurement.sh_px, measurement.shoulder_width_px
    if sh is None or width is None or not (usable(sh) and usable(width)):
        return None
    return sh, width


class DepthHistory:
    """The last `config.history` valid depth readings, to tell a depth reading that follows
    its own recent track from a spike (see `KeypointCheckConfig`)."""

    def __init__(self, config: KeypointCheckConfig) -> None:
        self.config = config
        self._readings: deque[tuple[int, float, float]] = deque(maxlen=config.history)
        # The newest reading that passed `consistent`: (t_ns, depth_m, sigma_m).
        self._last_consistent: tuple[int, float, float] | None = None

    def consistent(self, t_ns: int, depth_m: float, sigma_m: float) -> bool:
        """True when at least `min_agree` and more than half of the kept readings no older
        than `history_s` agree with this one: |d - d_j| <= k sqrt(sigma^2 + sigma_j^2)
        + max_rate (t - t_j), the k-sigma test of a difference widened by how far the person
        can move in between. The majority keeps a spike from vouching for itself until it
        has lasted longer than half the history."""
        cfg = self.config
        oldest_ns = t_ns - round(cfg.history_s * 1e9)
        k_sigma, max_rate = cfg.k_sigma, cfg.max_rate_mps  # locals: a loop on every frame
        var_m2 = sigma_m * sigma_m
        agree = kept = 0
        for t_j, d_j, sigma_j in self._readings:
            if t_j < oldest_ns or t_j >= t_ns:
                continue
            kept += 1
            tolerance_m = k_sigma * math.sqrt(var_m2 + sigma_j * sigma_j)
            tolerance_m += max_rate * (t_ns - t_j) * 1e-9
            agree += abs(depth_m - d_j) <= tolerance_m
        return agree >= cfg.min_agree and 2 * agree > kept

    def newest(self, t_ns: int) -> tuple[int, float, float] | None:
        """(t_ns, depth_m, sigma_m) of the newest kept reading no older than `history_s`."""
        if not self._readings:
            return None
        newest = self._readings[-1]
        if newest[0] >= t_ns or newest[0] < t_ns - round(self.config.history_s * 1e9):
            return None
        return newest

    @staticmethod
    def closeness(reading: tuple[int, float, float], depth_m: float, sigma_m: float) -> float:
        """|d - d_j| / sqrt(sigma^2 + sigma_j^2): how many sigmas of their difference apart
        `depth_m` and the kept `reading` are."""
        _, d_j, sigma_j = reading
        return abs(depth_m - d_j) / math.sqrt(sigma_m * sigma_m + sigma_j * sigma_j)

    @property
    def last_consistent(self) -> tuple[int, float, float] | None:
        """(t_ns, depth_m, sigma_m) of the newest reading that passed `consistent`."""
        return self._last_consistent

    def mark_consistent(self, t_ns: int, depth_m: float, sigma_m: float) -> None:
        self._last_consistent = (t_ns, depth_m, sigma_m)

    def reference(self, t_ns: int) -> tuple[float, float, float] | None:
        """(depth_m, sigma_m, tolerance widening m) to judge a keypoint in a frame without
        depth: the newest consistent reading, if at most `hold_s` old, its tolerance widened
        by max_rate_mps * its age. Held, not extrapolated at the depth's rate: a rate carried
        over a gap overshoots as soon as the person stops (a runner stopping beyond the
        depth's range, measured in bench/robustness.py's runs)."""
        last = self.last_consistent
        if last is None:
            return None
        age_s = (t_ns - last[0]) * 1e-9
        if age_s > self.config.hold_s or age_s <= 0.0:
            return None
        return last[1], last[2], self.config.max_rate_mps * age_s

    def add(self, t_ns: int, depth_m: float, sigma_m: float) -> None:
        """Keep a valid reading, whether or not it was consistent: a lasting change of level
        (a new target, the person stepping behind something) becomes the history."""
        self._readings.append((t_ns, depth_m, sigma_m))

    def clear(self) -> None:
        self._readings.clear()
        self._last_consistent = None


class MeasurementGuard:
    """Checks stamps and cleans readings the same way for every estimator.

    `admit` returns the interval to the previous admitted stamp in seconds (None for the
    first), raises `StampError` for a duplicate or backwards stamp, or returns `DROP` when
    the config says `on_bad_stamp: drop` (counted in `stats.dropped_stamps`).

    `readings` drops readings above `MAX_READING_M` (`plausible`), applies the noise models,
    drops a reading whose sigma lies outside [MIN_SIGMA_M, MAX_SIGMA_M] (counted as invalid)
    and, with `keypoint_check.enabled`, drops a keypoint that disagrees with a depth reading
    which follows its own recent history (counted in `stats.keypoint_rejected`). With the
    person's scale estimated (`scale.enabled`) the keypoint reads p / s, so the estimator
    passes its scale (s, sigma_s) as `keypoint_scale` and the check compares the calibrated
    keypoint distance s kp, with sigma sqrt((s sigma_kp)^2 + (kp sigma_s)^2), with the depth:
    the raw keypoint of a person whose s is well off 1 would disagree with every depth
    reading, and the check would reject the very keypoints that teach s.

    Why the depth is the judge: the depth's errors are brief (reflection spikes, fast-motion
    bleed, holes) or small (edges, overshoot), and a brief one breaks the agreement with the
    depth's own history, so the keypoint is then kept and the gate decides; the keypoint's
    errors are lasting and large (posture: lying down the S-H line shortens to cos 70 deg =
    0.34, a 3x distance; the person's size: 6-12%), and no history check would see them. A
    depth that agrees with its past and disagrees with the keypoint by more than k combined
    sigmas is far likelier right.
    """

    DROP = -1.0

    def __init__(self, config: EstimatorConfig, stats: EstimatorStats) -> None:
        self.config = config
        self.stats = stats
        self.last_t_ns: int | None = None
        check = config.keypoint_check
        self._depth_history = DepthHistory(check) if check.enabled else None
        self._shoulders = (
            ShoulderRatio(check) if check.enabled and check.on_tilt != "drop" else None
        )
        self._dropping = False  # the last judged keypoint was dropped
        self._last_keypoint: tuple[int, float, float] | None = None  # (t_ns, kp, sigma)
        self._dt_s: float | None = None  # the last admitted stamp's interval
        self.overshoot = OvershootEvidence(config.depth_noise)
        # The overshoot's sigma per metre this frame's readings were given (the learnt one
        # with `depth_noise.overshoot_learn_s`): the consider analysis takes the same.
        self.overshoot_sigma_per_m = config.depth_noise.overshoot_sigma_per_m
        # The overshoot's sigma per metre this frame's depth reading was given: the one
        # above, or its band's (`depth_noise.overshoot_learn_bands_weights`).
        self.depth_overshoot_sigma_per_m = self.overshoot_sigma_per_m
        self.edge = EdgeEvidence(config.depth_noise)
        # The lasting extra sigma this frame's depth was given near a side of the image
        # (`depth_noise.edge_band_fraction`): the consider analysis carries it as wavy.
        self.edge_sigma_m = 0.0
        # The least overshoot sigma per metre the consider analysis carries for this frame's
        # depth (`depth_noise.overshoot_untaught_sigma_per_m` while the scale is untaught).
        self.untaught_overshoot_sigma_per_m = 0.0

    def admit(self, t_ns: int) -> float | None:
        if isinstance(t_ns, bool) or not isinstance(t_ns, int):
            raise StampError(f"stamp must be an integer number of nanoseconds, got {t_ns!r}")
        last = self.last_t_ns
        if last is not None and t_ns <= last:
            if self.config.on_bad_stamp == "drop":
                self.stats.dropped_stamps += 1
                return self.DROP
            kind = "duplicate" if t_ns == last else "backwards"
            raise StampError(f"{kind} stamp: {t_ns} ns is not after the previous stamp {last} ns")
        self.last_t_ns = t_ns
        self._dt_s = None if last is None else (t_ns - last) * 1e-9
        return self._dt_s

    def plausible(self, measurement: Measurement) -> Measurement:
        """`measurement` without readings outside [MIN_READING_M, MAX_READING_M] (counted as
        invalid), before the noise models see them (a float's `**` raises OverflowError past
        about 1e154; a reading of 1e-160 m would let the state cross zero)."""
        m = measurement
        if m.has_keypoint and not _plausible_reading(m.keypoint_m):
            self.stats.invalid_keypoints += 1
            m = dataclasses.replace(m, keypoint_m=None)
        if m.has_depth and not _plausible_reading(m.depth_m):
            self.stats.invalid_depths += 1
            m = dataclasses.replace(m, depth_m=None)
        return m

    def readings(
        self, measurement: Measurement, keypoint_scale: tuple[float, float] | None = None
    ) -> Readings:
        """The usable readings of `measurement` with their sigmas (see the class docstring);
        `keypoint_scale`: the estimator's (s, sigma_s) of the person's scale with
        `scale.enabled`, None for the fixed-scale model (keypoint = distance)."""
        cfg = self.config
        measurement = self.plausible(measurement)
        self.overshoot_sigma_per_m = self.overshoot.sigma_per_m
        self.depth_overshoot_sigma_per_m = self.overshoot_sigma_per_m
        noise = cfg.depth_noise
        self.untaught_overshoot_sigma_per_m = (
            noise.overshoot_untaught_sigma_per_m
            if not _scale_taught(keypoint_scale, noise.overshoot_taught_scale_sigma)
            else 0.0
        )
        edge_sigma = self.edge_sigma_m = self.edge.sigma_m(measurement.edge_fraction)
        keypoint_m = measurement.keypoint_m
        kp_sigma: float | None = None
        if measurement.has_keypoint:
            assert keypoint_m is not None
            kp_sigma = _plausible_sigma(
                keypoint_sigma_m(cfg.keypoint_noise, keypoint_m, measurement.keypoint_sigma_m)
            )
            if kp_sigma is None:
                self.stats.invalid_keypoints += 1
                keypoint_m = None
        else:
            if keypoint_m is not None:
                self.stats.invalid_keypoints += 1
            keypoint_m = None
        depth_m = measurement.depth_m
        d_sigma: float | None = None
        check_d_sigma: float | None = None  # what the keypoint check judges the depth by
        if measurement.has_depth:
            assert depth_m is not None
            d_sigma = _plausible_sigma(
                depth_sigma_m(cfg.depth_noise, depth_m, measurement.depth_sigma_m)
            )
            if d_sigma is None:
                self.stats.invalid_depths += 1
                depth_m = None
            else:
                # The unknown overshoot past 4 m, added to a sigma already found plausible;
                # with `depth_bias` the state carries it and the reading keeps its own sigma.
                per_m = self.depth_overshoot_sigma_per_m = self.overshoot.weight_sigma_per_m(
                    depth_m - noise.overshoot_start_m
                )
                check_d_sigma = with_overshoot_sigma_m(noise, depth_m, d_sigma, per_m)
                if not cfg.depth_bias.enabled:
                    d_sigma = check_d_sigma
                if edge_sigma > 0:
                    d_sigma = math.hypot(d_sigma, edge_sigma)
                    check_d_sigma = math.hypot(check_d_sigma, edge_sigma)
            if depth_m is not None and d_sigma is not None and check_d_sigma is not None:
                judge = None
                if cfg.keypoint_check.surface_judge == "keypoint" and not _tilted(
                    measurement, cfg.scale.teach_max_width_ratio
                ):
                    judge = _judged_keypoint(keypoint_m, kp_sigma, keypoint_scale)
                depth_m, d_sigma, check_d_sigma = self._surface(
                    measurement, depth_m, d_sigma, check_d_sigma, judge
                )
        else:
            if depth_m is not None:
                self.stats.invalid_depths += 1
            depth_m = None
        if (
            keypoint_m is not None
            and kp_sigma is not None
            and self._derivative_rejected(measurement.t_ns, keypoint_m, kp_sigma)
        ):
            self.stats.keypoint_derivative_rejected += 1
            keypoint_m, kp_sigma = None, None
        tilted = _tilted(measurement, cfg.keypoint_check.max_width_ratio)
        from_shoulders = False
        if self._depth_history is not None and keypoint_m is not None and tilted:
            keypoint_m, kp_sigma = self._from_shoulders(measurement, keypoint_m)
            from_shoulders = keypoint_m is not None
            if not from_shoulders:
                self.stats.keypoint_rejected += 1
                self.stats.keypoint_foreshortened += 1
        elif self._shoulders is not None and keypoint_m is not None:
            lengths = _torso_lengths_px(measurement)
            if lengths is not None:
                self._shoulders.observe(measurement.track_id, *lengths)
        depth_trusted = True  # the keypoint check off: no history to judge by
        standby: tuple[float | None, float | None] = (None, None)
        judged = _judged_keypoint(keypoint_m, kp_sigma, keypoint_scale)
        check_m, check_sigma = judged if judged is not None else (keypoint_m, kp_sigma)
        if self._depth_history is not None:
            rejected, depth_trusted = self._keypoint_rejected(
                measurement.t_ns, check_m, check_sigma, depth_m, check_d_sigma
            )
            if rejected:
                self.stats.keypoint_rejected += 1
                keypoint_m, kp_sigma = None, None
            elif (
                from_shoulders
                and depth_trusted
                and cfg.keypoint_check.on_tilt in ("shoulders_unless_depth", "shoulders_standby")
                and not _scale_taught(keypoint_scale, cfg.keypoint_check.shoulders_taught_sigma)
            ):
                # The shoulders stand in only where no trusted depth reading does (and,
                # standing by, where the gate rejects that reading: `after_gate`).
                self.stats.keypoint_rejected += 1
                self.stats.keypoint_foreshortened += 1
                if cfg.keypoint_check.on_tilt == "shoulders_standby":
                    standby = (keypoint_m, kp_sigma)
                keypoint_m, kp_sigma = None, None
        self.stats.keypoint_from_shoulders += from_shoulders and keypoint_m is not None
        teaches = (
            depth_trusted
            and not from_shoulders
            and not _tilted(measurement, cfg.scale.teach_max_width_ratio)
        )
        if (
            (self.overshoot.enabled or self.edge.enabled)
            and teaches
            and check_m is not None
            and check_sigma is not None
            and depth_m is not None
            and check_d_sigma is not None
        ):
            self._evidence(
                measurement, depth_m, check_d_sigma, check_m, check_sigma, keypoint_scale
            )
        return Readings(keypoint_m, kp_sigma, depth_m, d_sigma, teaches, *standby)

    def _from_shoulders(
        self, measurement: Measurement, keypoint_m: float
    ) -> tuple[float | None, float | None]:
        """(kp_w, sigma) of a tilted torso from its shoulder width (`estimators.shoulders`),
        or (None, None): `on_tilt: drop`, no ratio learnt for this person (this track id)
        yet, a length that is no positive number, or kp_w implausible."""
        shoulders = self._shoulders
        lengths = _torso_lengths_px(measurement)
        if shoulders is None or lengths is None:
            return None, None
        kp_w = shoulders.keypoint_m(measurement.track_id, keypoint_m, *lengths)
        if kp_w is None or not _plausible_reading(kp_w):
            return None, None
        cfg = self.config
        sigma = math.hypot(
            keypoint_sigma_m(cfg.keypoint_noise, kp_w, None),
            cfg.keypoint_check.shoulder_relative_sigma * kp_w,
        )
        plausible = _plausible_sigma(sigma)
        return (kp_w, plausible) if plausible is not None else (None, None)

    def _evidence(
        self,
        measurement: Measurement,
        depth_m: float,
        check_sigma_m: float,
        keypoint_m: float,
        keypoint_sigma_m: float,
        keypoint_scale: tuple[float, float] | None,
    ) -> None:
        """Count one frame in `overshoot` and `edge` (before the keypoint check's verdict: a
        keypoint the check drops for disagreeing with an overshooting depth is the
        evidence): for each, the depth's variance without its own share of `check_sigma_m`
        (the other's stays: it is one of the errors other than this one), the keypoint's
        with the scale's prior where the state does not calibrate it."""
        cfg = self.config
        past = depth_m - cfg.depth_noise.overshoot_start_m
        total_var = check_sigma_m * check_sigma_m
        overshoot_var = (self.depth_overshoot_sigma_per_m * past) ** 2 if past > 0 else 0.0
        edge_var = self.edge_sigma_m * self.edge_sigma_m
        keypoint_var = keypoint_sigma_m * keypoint_sigma_m
        if keypoint_scale is None:
            keypoint_var += (keypoint_m * cfg.scale.initial_sigma) ** 2
        self.overshoot.add(
            self._dt_s, depth_m, keypoint_m, keypoint_var, max(total_var - overshoot_var, 0.0)
        )
        self.edge.add(
            self._dt_s,
            measurement.edge_fraction,
            depth_m,
            keypoint_m,
            keypoint_var,
            max(total_var - overshoot_var - edge_var, 0.0),
        )

    def _surface(
        self,
        measurement: Measurement,
        depth_m: float,
        sigma_m: float,
        check_sigma_m: float,
        judge: tuple[float, float] | None = None,
    ) -> tuple[float, float, float]:
        """(depth, sigma, sigma the keypoint check judges by): the reading of the surface
        the depth history vouches for. A line that crossed two surfaces (`depth_alt_m`)
        reads the larger one, which is a reflection or the background when it covers most
        of the line; the other surface is taken when only it agrees with the recent
        history (`DepthHistory.consistent`), or, when both or neither do, when it is nearer
        the newest kept reading (`DepthHistory.closeness`), or nearer `judge` (the frame's
        keypoint as (m, sigma), `keypoint_check.surface_judge`) where given; counted in
        `stats.depth_second_surface`. The chosen reading joins the history, so a reflection
        lasting several frames never vouches for itself. Without `keypoint_check` there is
        no history and no choice."""
        history = self._depth_history
        alt_m = measurement.depth_alt_m
        if history is None or not usable(alt_m) or not _plausible_reading(alt_m):
            return depth_m, sigma_m, check_sigma_m
        assert alt_m is not None
        cfg = self.config
        alt_sigma = _plausible_sigma(
            depth_sigma_m(cfg.depth_noise, alt_m, measurement.depth_alt_sigma_m)
        )
        if alt_sigma is None:
            return depth_m, sigma_m, check_sigma_m
        t_ns = measurement.t_ns
        alt_per_m = self.overshoot.weight_sigma_per_m(alt_m - cfg.depth_noise.overshoot_start_m)
        alt_check = with_overshoot_sigma_m(cfg.depth_noise, alt_m, alt_sigma, alt_per_m)
        if self.edge_sigma_m > 0:
            alt_check = math.hypot(alt_check, self.edge_sigma_m)
            alt_sigma = math.hypot(alt_sigma, self.edge_sigma_m)
        vouched = history.consistent(t_ns, depth_m, check_sigma_m)
        if vouched == history.consistent(t_ns, alt_m, alt_check):
            # Both (or neither): the history's rate allowance spans several frames, so a
            # reflection of +0.7 m agrees with readings 0.1 s old; the surface nearer the
            # newest reading, in sigmas of the difference, is the person's.
            reference = history.newest(t_ns) if judge is None else (t_ns, *judge)
            if reference is None or history.closeness(reference, depth_m, check_sigma_m) <= (
                history.closeness(reference, alt_m, alt_check)
            ):
                return depth_m, sigma_m, check_sigma_m
        elif vouched:
            return depth_m, sigma_m, check_sigma_m
        self.stats.depth_second_surface += 1
        self.depth_overshoot_sigma_per_m = alt_per_m
        return alt_m, alt_sigma if cfg.depth_bias.enabled else alt_check, alt_check

    def _derivative_rejected(self, t_ns: int, keypoint_m: float, sigma_m: float) -> bool:
        """Algorithm 1's S-H derivative filter (`keypoint_derivative`): whether the keypoint
        moved away from the last one let through faster than `max_rate_mps` allows, its
        noise allowance added."""
        cfg = self.config.keypoint_derivative
        if not cfg.enabled:
            return False
        last = self._last_keypoint
        if last is not None:
            t_ref, kp_ref, sigma_ref = last
            dt_s = (t_ns - t_ref) * 1e-9
            if dt_s <= cfg.reset_s:
                allowed = cfg.max_rate_mps * dt_s
                if cfg.k_sigma > 0:
                    allowed += cfg.k_sigma * math.hypot(sigma_m, sigma_ref)
                if abs(keypoint_m - kp_ref) > allowed:
                    return True
        self._last_keypoint = (t_ns, keypoint_m, sigma_m)
        return False

    def _keypoint_rejected(
        self,
        t_ns: int,
        keypoint_m: float | None,
        kp_sigma: float | None,
        depth_m: float | None,
        d_sigma: float | None,
    ) -> tuple[bool, bool]:
        """Update the depth history and say (rejected, trusted): whether the keypoint
        disagrees with a trusted depth, and whether this frame's depth is one (consistent
        with its history). The trusted depth is this frame's, else (no depth this frame) the
        newest consistent one within `hold_s`, its tolerance widened by the motion since."""
        history = self._depth_history
        assert history is not None
        k = self.config.keypoint_check.k_sigma
        if depth_m is not None and d_sigma is not None:
            consistent = history.consistent(t_ns, depth_m, d_sigma)
            history.add(t_ns, depth_m, d_sigma)
            if not consistent:
                return False, False
            history.mark_consistent(t_ns, depth_m, d_sigma)
            reference_m, sigma_m, widening_m = depth_m, d_sigma, 0.0
        else:
            reference = history.reference(t_ns)
            if reference is None:
                # No trusted depth left to judge by: a keypoint found biased stays dropped
                # until a trusted depth reading clears it. Lying down beyond the depth's
                # range, the keypoint reads 3-10x too far for as long as the person lies;
                # taking it back after `hold_s` drove the estimate to 40-50 m.
                return self._dropping and keypoint_m is not None, False
            reference_m, sigma_m, widening_m = reference
        trusted = depth_m is not None
        if keypoint_m is None or kp_sigma is None:
            return False, trusted
        if self._dropping:
            # Hysteresis: the keypoint's error is a slow bias (posture, lean, size), so one
            # just inside k sigma right after one outside is most likely still biased.
            k = self.config.keypoint_check.release_k_sigma
        # |kp - d| > k sqrt(sigma_kp^2 + sigma_d^2): the two readings' difference has that
        # sigma when their errors are independent; plus how far the person can have moved.
        tolerance_m = k * math.sqrt(kp_sigma * kp_sigma + sigma_m * sigma_m) + widening_m
        self._dropping = abs(keypoint_m - reference_m) > tolerance_m
        return self._dropping, trusted

    def reset(self, *, keep_stamp: bool = False) -> None:
        """Forget the depth history and, unless `keep_stamp` (a new track of the same
        camera), the last admitted stamp and the overshoot's and the edge's evidence."""
        if not keep_stamp:
            self.last_t_ns = None
            self._dt_s = None
            self.overshoot.reset()
            self.edge.reset()
        if self._depth_history is not None:
            self._depth_history.clear()
        if self._shoulders is not None:
            self._shoulders.reset()
        self._dropping = False
        self._last_keypoint = None


def _plausible_reading(value_m: float | None) -> bool:
    return value_m is not None and MIN_READING_M <= value_m <= MAX_READING_M


def forget_track(estimator: Estimator) -> None:
    """A person lost: the estimator's own `forget_track` where it has one (the track goes;
    the stamps and the history of readings that judge the next ones stay), else `reset`."""
    method = getattr(estimator, "forget_track", None)
    if callable(method):
        method()
    else:
        estimator.reset()


def credible(estimate: Estimate) -> bool:
    """An initialised estimate the estimators may report: a finite distance >= 0 with a
    finite positive variance and a finite rate. An estimator whose state leaves this (a
    prediction carried through zero after hostile readings) forgets the track and reports
    it uninitialised, counted in `stats.incredible_states`: a number it cannot stand behind
    is not reported."""
    return (
        math.isfinite(estimate.distance_m)
        and estimate.distance_m >= 0.0
        and math.isfinite(estimate.rate_mps)
        and math.isfinite(estimate.variance_m2)
        and estimate.variance_m2 > 0.0
    )


def credible_smoothed(smoothed: SmoothedEstimate) -> bool:
    """`credible` for a smoother's value of an earlier frame (one that fails is not
    reported, and counted in `stats.smoothed_skipped`)."""
    return (
        math.isfinite(smoothed.distance_m)
        and smoothed.distance_m >= 0.0
        and math.isfinite(smoothed.variance_m2)
        and smoothed.variance_m2 > 0.0
    )


def _plausible_sigma(sigma_m: float) -> float | None:
    """`sigma_m` if it lies in [MIN_SIGMA_M, MAX_SIGMA_M] (NaN does not), else None."""
    return sigma_m if MIN_SIGMA_M <= sigma_m <= MAX_SIGMA_M else None


def dropped_estimate(previous: Estimate | None, t_ns: int) -> Estimate:
    """The answer to a measurement dropped for its stamp (`on_bad_stamp: drop`): the previous
    estimate (uninitialised when there is none) at `t_ns`, marked `dropped`, with no reading
    used or gated and no smoothed value."""
    base = previous if previous is not None else Estimate.uninitialized(t_ns)
    return dataclasses.replace(
        base,
        t_ns=t_ns,
        dropped=True,
        depth_used=False,
        keypoint_used=False,
        depth_gated=False,
        smoothed=None,
    )
