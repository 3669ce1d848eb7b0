"""Frozen configuration records of the estimator layer, with the paper's values as defaults.

`cbgraph.config` loads them from YAML (`estimator:` section); here they are plain data so
that `estimators` stays importable with numpy and gtsam alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from estimators.bounds import bounded

__all__ = [
    "ConsiderConfig",
    "DepthBiasConfig",
    "DepthNoiseConfig",
    "EkfConfig",
    "EstimatorConfig",
    "GateConfig",
    "KeypointCheckConfig",
    "KeypointNoiseConfig",
    "ScaleConfig",
    "SmootherConfig",
]

GateKind = Literal["paper", "chi2", "none"]
OnGatedDepth = Literal["skip", "keypoint"]
GateVariance = Literal["filter", "considered"]
EkfVariant = Literal[
    "constant_velocity",
    "keypoint_replaces_prediction",
    "keypoint_drives_prediction",
    "keypoint_measurement",
]


@dataclass(frozen=True)
class GateConfig:
    """Outlier gate on the depth reading.

    kind: `paper` (Algorithm 2: |dz/dt| > factor * |mean of the last `window` dz/dt|),
        `chi2` (innovation y^2 / S > `chi2_threshold`), or `none`.
    recover: beyond the paper, for `chi2` only (docs/paper-mapping.md, "Beyond the paper"):
        lock-out recovery. After `recover_after` consecutive rejected readings that agree
        with each other (every one within `recover_tolerance_sigma` innovation sigmas of
        the straight line fitted through them), the gate accepts again and keeps accepting
        readings on that line until the inner gate accepts one of its own.
    recover_max_rate_mps (0: off): with `recover`, once the gate has accepted at least
        `recover_after` readings since its reset, a run of rejections recovers only while
        its oldest reading (of the last `recover_after`) lies within
        `recover_tolerance_sigma` innovation sigmas plus this speed (m/s) times the time
        between them of the last accepted reading: a background the line sees is not a
        lost track. A run that jumped is refused until the person could have covered the
        jump (counted once in `stats.gate_recoveries_refused`; if it lasts that long, it
        then recovers and counts in `gate_recoveries` too).
    restart_after: beyond the paper (0: off): after this many frames in a row whose depth
        the gate rejected while the keypoint agrees with that depth and not with the
        prediction (both within / beyond sqrt(`chi2_threshold`) combined sigmas), the
        track starts anew from the readings (`gates.JumpWatch`, `stats.jump_restarts`).
    variance: the innovation variance S the gate (and its recovery) judges a depth reading
        by: `filter`, the estimator's own H P^- H^T + R, whose R counts the overshoot and
        the wavy error as if new each frame; `considered` (needs `consider.enabled` and an
        error it considers), the one the consider analysis promises
        (`ConsiderCovariance.innovation_variance`): the errors the prediction shares with
        the reading cancel in the innovation, so a jump the camera's lasting errors cannot
        make is judged by what can make it. Whether a reading teaches the scale is judged
        by the filter's S either way.
    """

    kind: GateKind = "chi2"
    paper_factor: float = bounded(1.25, gt=0, le=1e3)
    paper_window: int = bounded(10, ge=1, le=10_000)
    chi2_threshold: float = bounded(9.0, gt=0, le=1e6)  # 3 sigma for one degree of freedom
    recover: bool = False
    recover_after: int = bounded(10, ge=3, le=100_000)  # frames: 1/3 s at 30 Hz
    recover_tolerance_sigma: float = bounded(3.0, gt=0, le=1e3)
    recover_max_rate_mps: float = bounded(0.0, ge=0, le=1e3)
    restart_after: int = bounded(0, ge=0, le=100_000)  # frames; 0: off
    variance: GateVariance = "filter"

    def __post_init__(self) -> None:
        if isinstance(self.recover_after, bool) or self.recover_after < 3:
            # A line through the readings needs three to say anything about their spread.
            raise ValueError(
                f"gate.recover_after must be an integer >= 3, got {self.recover_after}"
            )
        tol = self.recover_tolerance_sigma
        if not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"gate.recover_tolerance_sigma must be a positive number, got {tol}")


@dataclass(frozen=True)
class DepthNoiseConfig:
    """Standard deviation of a depth reading, metres.

    kind: `paper` (constant, R = 0.018 m^2) or `d435i` (Z^2 * subpixel / (fx * B) + floor).
    overshoot_start_m, overshoot_sigma_per_m (0: off): the depth's bias past `start` is not
        known (the paper: it "overshoots" beyond 4 m; its size differs between cameras), so
        its uncertainty, `overshoot_sigma_per_m` * (Z - start), is added in quadrature to
        the sigma, the model's or the measurement's own (a per-frame sigma from the samples'
        spread cannot see a bias common to all of them).
    correlation_s (0: white): the correlation time (s) of the error the sensor model's sigma
        stands for, the common-mode ("wavy") error all samples of a frame share. The
        estimate weights each reading as before; with `consider.enabled` the reported
        variance carries this error as a first-order Gauss-Markov process
        (`estimators.consider`), which thirty frames a second do not average away.
    overshoot_learn_s (0: off): learn the overshoot's sigma from how far the depth and the
        (calibrated) keypoint disagree past the start beyond their other errors
        (`estimators.overshoot`); `overshoot_sigma_per_m` is then the floor and counts as
        this many seconds of readings 3 m past the start. The learnt sigma stands wherever
        the prior did: each reading's sigma, the keypoint check, the consider analysis.
        Needs `depth_bias` off (the state would hold the overshoot instead).
    overshoot_learn_floor ("prior"): what the learnt sigma may not fall below: "prior",
        `overshoot_sigma_per_m` on every frame; "none", nothing, the prior then weighing
        only as its `overshoot_learn_s` seconds of readings (a camera seen to agree with
        the keypoint past the start is trusted more than the prior says); "fixed",
        `overshoot_learn_floor_per_m` (a wide prior for a camera not yet seen, a narrower
        floor for one seen to agree).
    overshoot_learn_floor_per_m (0.1): the floor of `overshoot_learn_floor: fixed`, m/m.
    overshoot_learn_bands_m (0: off): with `overshoot_learn_s`, the reported variance's
        overshoot (the consider analysis) fitted on its own in each band of this width
        (m) past the start, each band's prior weighing as `overshoot_learn_s` seconds of
        readings at its centre, with no floor; the readings' weights and the keypoint
        check keep the one slope with its floor (unless `overshoot_learn_bands_weights`).
        The overshoot's shape is not known: a slope fitted at 5 m does not hold at 9 m.
    overshoot_learn_bands_grow (false): with `overshoot_learn_bands_m`, no band's sigma
        below a nearer band's fit: the overshoot per metre past the start grows with range
        (the paper: its error "increases exponentially"; every convex shape), so what a
        nearer band has seen stands for a farther one before it has its own readings.
    overshoot_learn_bands_grow_from ("any"): which nearer bands bound a farther one: "any",
        every band with readings; "seen", only one whose readings weigh at least as much
        as its prior (a band that has seen little stands at its prior, and a prior wider
        than the readings' floor would otherwise bound every band beyond it).
    overshoot_learn_bands_weights (false): with `overshoot_learn_bands_m`, a depth
        reading's sigma (its weight, and the keypoint check's sigma for it) takes the
        overshoot per metre of its own band, max(floor, the band's fit), in place of the one
        slope; the consider analysis takes the same share out as the shared error.
    edge_band_fraction (0: off): the share of the image's width, on each side, within
        which the depth's lasting error grows towards the side by a sigma learnt from the
        depth's disagreement with the (calibrated) keypoint (`estimators.edge`; needs
        `Measurement.edge_fraction`); carried as part of the wavy error.
    edge_learn_s (1.0): the edge's prior, `edge_prior_m` (0: the sides as good as the
        centre), counts as this many seconds of readings at a side.
    overshoot_learn_weights ("interval"): how the fit weighs a frame: "interval", by its
        interval in seconds; "information", by its interval times its information on the
        overshoot's variance, (sigma_0^2 x^2 / (v0 + sigma_0^2 x^2))^2 of a frame with no
        other error (v0: the other errors' variance, the person's scale's included),
        the prior then counting as `overshoot_learn_s` seconds of such frames: a keypoint
        whose scale is not well taught can hide or mimic an overshoot.
    overshoot_untaught_sigma_per_m (0: off): with `consider.enabled`, the overshoot's sigma
        per metre past the start (at least; a larger learnt one stands) that the reported
        variance carries for a depth reading applied while nothing can show the overshoot:
        the person's scale not estimated, or its sigma above `overshoot_taught_scale_sigma`
        (an uncalibrated keypoint cannot tell an overshoot from a tall person). The
        estimate, the readings' sigmas, the gates and the learnt fit are unchanged; a
        no-op where the overshoot is not considered (`consider` off, `depth_bias` on,
        `overshoot_sigma_per_m` 0).
    overshoot_taught_scale_sigma (0.05): the scale's sigma at or below which it counts as
        taught for `overshoot_untaught_sigma_per_m`.
    """

    kind: Literal["paper", "d435i"] = "paper"
    paper_variance_m2: float = bounded(0.018, gt=0, le=100)
    subpixel_px: float = bounded(0.08, gt=0, le=10)
    fx_px: float = bounded(645.0, ge=1, le=1e5)
    baseline_m: float = bounded(0.050, gt=0, le=10)
    floor_m: float = bounded(0.02, gt=0, le=100)
    overshoot_start_m: float = bounded(4.0, ge=0, le=100)
    overshoot_sigma_per_m: float = bounded(0.0, ge=0, le=10)
    correlation_s: float = bounded(0.0, ge=0, le=60)
    overshoot_learn_s: float = bounded(0.0, ge=0, le=3600)
    overshoot_learn_floor: Literal["prior", "none", "fixed"] = "prior"
    overshoot_learn_floor_per_m: float = bounded(0.1, ge=0, le=10)
    overshoot_learn_bands_m: float = bounded(0.0, ge=0, le=100)
    overshoot_learn_bands_grow: bool = False
    overshoot_learn_bands_grow_from: Literal["any", "seen"] = "any"
    overshoot_learn_bands_weights: bool = False
    edge_band_fraction: float = bounded(0.0, ge=0, lt=0.5)
    edge_learn_s: float = bounded(1.0, gt=0, le=3600)
    edge_prior_m: float = bounded(0.0, ge=0, le=10)
    overshoot_learn_weights: Literal["interval", "information"] = "interval"
    overshoot_untaught_sigma_per_m: float = bounded(0.0, ge=0, le=10)
    overshoot_taught_scale_sigma: float = bounded(0.05, gt=0, le=10)

    def __post_init__(self) -> None:
        tau = self.correlation_s
        if not (math.isfinite(tau) and tau >= 0):
            raise ValueError(f"depth_noise.correlation_s must be a number >= 0, got {tau}")
        learn = self.overshoot_learn_s
        if not (math.isfinite(learn) and learn >= 0):
            raise ValueError(f"depth_noise.overshoot_learn_s must be a number >= 0, got {learn}")
        bands = self.overshoot_learn_bands_m
        if not (math.isfinite(bands) and bands >= 0):
            raise ValueError(
                f"depth_noise.overshoot_learn_bands_m must be a number >= 0, got {bands}"
            )
        if bands > 0 and not learn > 0:
            raise ValueError("depth_noise.overshoot_learn_bands_m needs overshoot_learn_s > 0")
        if self.overshoot_learn_bands_grow and not bands > 0:
            raise ValueError(
                "depth_noise.overshoot_learn_bands_grow needs overshoot_learn_bands_m > 0"
            )
        if self.overshoot_learn_bands_grow_from != "any" and not self.overshoot_learn_bands_grow:
            raise ValueError(
                "depth_noise.overshoot_learn_bands_grow_from needs overshoot_learn_bands_grow"
            )
        if self.overshoot_learn_bands_weights and not bands > 0:
            raise ValueError(
                "depth_noise.overshoot_learn_bands_weights needs overshoot_learn_bands_m > 0"
            )
        if learn > 0 and not self.overshoot_sigma_per_m > 0:
            raise ValueError(
                "depth_noise.overshoot_learn_s needs overshoot_sigma_per_m > 0 (the prior it "
                f"starts from), got {self.overshoot_sigma_per_m}"
            )


@dataclass(frozen=True)
class KeypointNoiseConfig:
    """Standard deviation of a monocular keypoint distance, metres.

    kind: `constant` (sigma_m) or `proportional` (floor_m + relative * distance).
    """

    kind: Literal["constant", "proportional"] = "proportional"
    sigma_m: float = bounded(0.2, gt=0, le=100)
    relative: float = bounded(0.06, ge=0, le=10)
    floor_m: float = bounded(0.05, gt=0, le=100)


def _require_positive(config: object, section: str, names: tuple[str, ...]) -> None:
    """`ValueError` naming `section.name` for the first of `names` not a finite number > 0."""
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{section}.{name} must be a positive number, got {value}")


def _require_non_negative(config: object, section: str, names: tuple[str, ...]) -> None:
    """`ValueError` naming `section.name` for the first of `names` not a finite number >= 0."""
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{section}.{name} must be a number >= 0, got {value}")


@dataclass(frozen=True)
class KeypointDerivativeConfig:
    """The paper's Algorithm 1 outlier filter on the keypoint branch: "the calculated S-H
    distance value is filtered by comparing its derivative to the threshold value that
    represents the derivative of the change when the person moves towards the camera
    sensor" (docs/paper-mapping.md). In `MeasurementGuard.readings`, before the estimator.

    A keypoint distance kp at t is dropped (`stats.keypoint_derivative_rejected`) when
    |kp - kp_ref| > max_rate_mps * (t - t_ref) + k_sigma * sqrt(sigma_kp^2 + sigma_ref^2),
    kp_ref being the last keypoint the filter let through (at t_ref, with sigma_ref). The
    paper's wording is the first term alone (`k_sigma: 0`): a derivative beyond the fastest
    approach. The second allows for the keypoint's own noise between two frames, which at
    30 Hz and 5 m alone is a derivative of several m/s. The tolerance grows with the time
    since the last accepted keypoint, so a lasting change (a real stop, a new posture) is
    let through after |change| / max_rate_mps seconds. Nothing accepted within `reset_s`:
    the next keypoint starts afresh.
    """

    enabled: bool = False
    max_rate_mps: float = bounded(3.0, gt=0, le=1e3)
    k_sigma: float = bounded(0.0, ge=0, le=1e3)
    reset_s: float = bounded(1.0, gt=0, le=3600)

    def __post_init__(self) -> None:
        _require_positive(self, "keypoint_derivative", ("max_rate_mps", "reset_s"))
        _require_non_negative(self, "keypoint_derivative", ("k_sigma",))


@dataclass(frozen=True)
class KeypointCheckConfig:
    """Beyond the paper: the keypoint distance cross-checked against the depth reading
    (docs/paper-mapping.md, "Beyond the paper"), in `MeasurementGuard.readings`.

    When a frame has both readings, the depth reading is consistent with its own recent
    history, and |keypoint - depth| > k_sigma * sqrt(sigma_kp^2 + sigma_d^2), the keypoint
    is dropped for that frame (`stats.keypoint_rejected`). The depth is consistent when at
    least `min_agree`, and more than half, of the last `history` valid depth readings no
    older than `history_s` agree with it: |d - d_j| <= k_sigma * sqrt(sigma_d^2 + sigma_j^2)
    + max_rate_mps * (t - t_j). Otherwise (a spike, a hole-ridden edge, a new target) both
    readings go on to the estimator and its gate. A frame with a keypoint and no depth is
    judged by the newest consistent depth reading if it is at most `hold_s` old, with the
    tolerance widened by max_rate_mps * its age (lying down, the short S-H line often has
    no valid depth, and the keypoint reads 3-10x too far). Hysteresis: after a dropped
    keypoint, the next one judged is dropped already beyond `release_k_sigma` (<= k_sigma)
    combined sigmas, so a keypoint hovering at the threshold does not flip the estimate
    frame by frame. A keypoint found biased stays dropped while no trusted depth is left to
    judge it by (a person lying down beyond the depth's range).

    `max_width_ratio` (0: off): a keypoint whose shoulder width exceeds this many S-H
    lengths is dropped whatever the depth says (`stats.keypoint_foreshortened`): the torso
    tilts towards the camera, and the pinhole model, made for an upright torso, reads
    1 / cos(tilt) too far. Upright and facing the camera the ratio is about 0.76 (0.38 m
    between the shoulder keypoints over 0.50 m); 1.2 is a tilt of about 50 degrees (the
    keypoint 1.6x too far), beyond a crouch and short of lying down (70 degrees: 2.2).
    Side on, the width shrinks, so the ratio never trips there.

    `on_tilt`: what a keypoint beyond `max_width_ratio` becomes: `drop` (above) or
    `shoulders`, the distance its shoulder width gives with the person's own shoulder
    width over S-H length learnt while upright (`estimators.shoulders`: frames at most
    `upright_width_ratio`, the median of the last `shoulder_frames`, none before
    `shoulder_min_frames`; its sigma adds `shoulder_relative_sigma` of the distance).
    Counted in `stats.keypoint_from_shoulders`; exact for the pinhole monocular model.
    `shoulders_unless_depth`: the same, but only on a frame without a depth reading its
    history vouches for; one with such a depth drops the tilted keypoint, after the check
    has judged the shoulder reading against that depth (which sets the check's hysteresis,
    as for any keypoint, where `drop` leaves it alone). `shoulders_standby`: as
    `shoulders_unless_depth`, but the shoulder reading it holds back (one the check kept)
    stands by, and where the estimator's gate then rejects that depth it becomes the
    frame's keypoint (`base.after_gate`, counted in `stats.keypoint_standby_used`): a frame
    whose only depth is gated would otherwise have no reading at all.

    `shoulders_taught_sigma` (0: off): with the person's scale estimated (`scale.enabled`)
    to a sigma at most this, a shoulder reading is kept even where a trusted depth stands
    in (as `shoulders` would), under either `shoulders_unless_depth` or
    `shoulders_standby`: the reading is calibrated by that scale, so a taught one makes
    it as good as an upright keypoint; an untaught one is what cost `shoulders` the slight
    undershoot family (docs/depth-bias.md).

    `surface_judge`: where the S-H line crossed two surfaces (`Measurement.depth_alt_m`)
    and the depth history vouches for both or for neither, which one is the person's:
    `history`, the one nearer the newest kept reading in sigmas of their difference;
    `keypoint`, the one nearer this frame's keypoint (calibrated by the person's scale
    where it is estimated, its sigma included), where the frame has one and its torso is
    not tilted past `scale.teach_max_width_ratio` (else as `history`): a surface that has
    filled the line for a few frames is the newest kept reading, so the history alone
    keeps to it.
    """

    enabled: bool = False
    k_sigma: float = bounded(3.0, gt=0, le=1e3)
    # valid depth readings kept: 0.2 s at 30 Hz without holes
    history: int = bounded(6, ge=1, le=10_000)
    min_agree: int = bounded(2, ge=1, le=10_000)
    history_s: float = bounded(2.0, gt=0, le=3600)
    # relative speed allowed between two depth readings
    max_rate_mps: float = bounded(6.0, ge=0, le=1e3)
    hold_s: float = bounded(2.0, ge=0, le=3600)
    release_k_sigma: float = bounded(1.5, gt=0, le=1e3)
    max_width_ratio: float = bounded(0.0, ge=0, le=100)
    on_tilt: Literal["drop", "shoulders", "shoulders_unless_depth", "shoulders_standby"] = "drop"
    upright_width_ratio: float = bounded(0.9, gt=0, le=100)
    shoulder_frames: int = bounded(150, ge=1, le=100_000)
    shoulder_min_frames: int = bounded(10, ge=1, le=100_000)
    shoulder_relative_sigma: float = bounded(0.07, ge=0, le=10)
    shoulders_taught_sigma: float = bounded(0.0, ge=0, le=10)
    surface_judge: Literal["history", "keypoint"] = "history"

    def __post_init__(self) -> None:
        _require_positive(self, "keypoint_check", ("k_sigma", "history_s"))
        for name in ("shoulder_frames", "shoulder_min_frames"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"keypoint_check.{name} must be an integer >= 1, got {value}")
        if self.shoulder_min_frames > self.shoulder_frames:
            raise ValueError(
                f"keypoint_check.shoulder_min_frames ({self.shoulder_min_frames}) must be at "
                f"most shoulder_frames ({self.shoulder_frames}): no ratio could be learnt"
            )
        rel = self.release_k_sigma
        if not (math.isfinite(rel) and 0 < rel <= self.k_sigma):
            raise ValueError(
                "keypoint_check.release_k_sigma must be in (0, k_sigma "
                f"({self.k_sigma})], got {rel}"
            )
        _require_non_negative(self, "keypoint_check", ("hold_s", "max_rate_mps"))
        if isinstance(self.history, bool) or self.history < 1:
            raise ValueError(f"keypoint_check.history must be an integer >= 1, got {self.history}")
        if isinstance(self.min_agree, bool) or not 1 <= self.min_agree <= self.history:
            raise ValueError(
                f"keypoint_check.min_agree must be an integer in 1..history ({self.history}), "
                f"got {self.min_agree}"
            )


@dataclass(frozen=True)
class EkfConfig:
    """The paper's Algorithm 3 and the readings of the keypoint's role in it.

    variant: `constant_velocity` (the equations as printed; keypoint unused except to
        initialise), `keypoint_replaces_prediction` (the keypoint distance replaces the
        predicted distance), `keypoint_drives_prediction` (the keypoint's frame-to-frame
        change drives the predicted distance), `keypoint_measurement` (the keypoint is a
        second measurement with its own noise).
    q_p_m2, q_v_m2ps2: Q = diag(q_p, q_v), per step as in the paper.
    q_per_second: scale Q by dt (seconds) instead of applying it per step.
    max_gap_s: beyond the paper: the first reading after more than this long without one
        starts a fresh track (scale included) instead of correcting a prediction coasted
        through the gap, as the smoother's `max_gap_s` does; None (the paper): never.
    on_gated_depth: what a depth reading the gate flags leaves: `skip` (no correction,
        Algorithm 3 as printed) or `keypoint` (Algorithm 2's "use only keypoint-based S-H":
        the frame's keypoint distance corrects the prediction instead, with its noise
        model's variance; only where the variant has not used the keypoint already).
    """

    variant: EkfVariant = "keypoint_replaces_prediction"
    q_p_m2: float = bounded(0.02, ge=0, le=1e4)
    q_v_m2ps2: float = bounded(0.8, ge=0, le=1e4)
    q_per_second: bool = False
    initial_variance_m2: float = bounded(1.0, gt=0, le=1e6)
    initial_rate_variance_m2ps2: float = bounded(1.0, gt=0, le=1e6)
    max_gap_s: float | None = bounded(None, gt=0, le=3600)
    on_gated_depth: OnGatedDepth = "skip"


@dataclass(frozen=True)
class SmootherConfig:
    """The fixed-lag GTSAM smoother.

    backend: `incremental` (IncrementalFixedLagSmoother, iSAM2) or `batch`.
    lag_s: window length, seconds.
    robust: robust loss on depth factors; `robust_threshold` in units of sigma.
    accel_sigma_mps2: white-acceleration density of the constant-velocity motion model;
        between-factors get covariance scaled by dt.
    velocity_tau_s: > 0: the velocity reverts to 0 with this time constant (a person who
        is not seen is likelier to have stopped than to keep running; the coast after a
        gap then levels off); 0: constant velocity.
    velocity_tau_unseen_only: the reversion acts only over an interval ending on a frame
        without a usable reading (a gap, a coast); while readings arrive the motion is
        constant velocity, so that a steady walk is not pulled towards a stop (a lag of
        the estimate the follow controller closes on).
    """

    backend: Literal["incremental", "batch"] = "incremental"
    lag_s: float = bounded(1.0, gt=0, le=60)
    robust: Literal["huber", "cauchy", "tukey", "none"] = "huber"
    robust_threshold: float = bounded(1.345, gt=0, le=1e3)
    accel_sigma_mps2: float = bounded(1.0, gt=0, le=1e3)
    velocity_tau_s: float = bounded(0.0, ge=0, le=3600)
    velocity_tau_unseen_only: bool = False
    initial_rate_sigma_mps: float = bounded(1.0, gt=0, le=1e3)
    max_gap_s: float = bounded(2.0, gt=0, le=3600)


@dataclass(frozen=True)
class ScaleConfig:
    """The person's scale s = true S-H length / the monocular model's assumed one, estimated
    online (docs/scale-and-ego.md). The keypoint reading is then modelled as p / s.

    enabled: estimate s (off: the fixed-scale forms, s = 1, exactly as before).
    initial: prior mean of s (1: the assumed length is right on average).
    initial_sigma: prior standard deviation of s (about 0.1: men and women differ by 10%,
        people of one sex by 6%).
    random_walk_sigma_per_sqrt_s: s drifts as a random walk, sigma * sqrt(dt) per interval
        (posture, clothing, the keypoints' placement change slowly).
    teach_max_depth_m: only a used depth reading up to this distance teaches s (the D435i's
        good range; beyond it the depth's wavy error and overshoot would bias s); other frames
        use s as a known parameter and do not change it.
    teach_max_width_ratio (0: off): nor does a frame whose shoulder width exceeds this many
        S-H lengths (`Measurement.shoulder_width_px`; about 0.76 upright and facing the
        camera): a torso tilted towards the camera (a crouch at 40 degrees reads 0.99) has
        a short S-H line that would teach s too small. A frame without a width teaches.
    reset: `new_track` resets s to its prior when the measurement's track id changes to a
        different id (a new person); `never` keeps it.
    keypoint_relative: with s estimated, the keypoint noise model's `relative` sigma (the
        between-people spread is then in the state; what is left is the per-frame part:
        keypoint jitter, lean); None keeps `keypoint_noise.relative`. A sigma that the
        measurement carries still overrides the model.
    teach_correlation_s (0: off): how long a pose network's misplacement of the joints
        lasts (s). Consecutive frames show the same pose, so their keypoint errors are not
        independent, and a second of frames is worth far fewer than 30 readings of s. A
        teaching frame's keypoint enters with its variance times about 2 tau / dt (dt: the
        frame interval), the information an AR(1) error of correlation time tau gives per
        frame over a long run (`estimators.scale.teach_inflation`).
    """

    enabled: bool = False
    initial: float = bounded(1.0, gt=0, le=10)
    initial_sigma: float = bounded(0.1, gt=0, le=10)
    random_walk_sigma_per_sqrt_s: float = bounded(0.0005, ge=0, le=10)
    teach_max_depth_m: float = bounded(4.0, ge=0, le=math.inf)
    teach_max_width_ratio: float = bounded(0.0, ge=0, le=100)
    reset: Literal["new_track", "never"] = "new_track"
    keypoint_relative: float | None = bounded(0.03, ge=0, le=10)
    teach_correlation_s: float = bounded(0.0, ge=0, le=60)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.initial) and self.initial > 0):
            raise ValueError(f"scale.initial must be a positive number, got {self.initial}")
        if not (math.isfinite(self.initial_sigma) and self.initial_sigma > 0):
            raise ValueError(
                f"scale.initial_sigma must be a positive number, got {self.initial_sigma}"
            )
        rw = self.random_walk_sigma_per_sqrt_s
        if not (math.isfinite(rw) and rw >= 0):
            raise ValueError(f"scale.random_walk_sigma_per_sqrt_s must be a number >= 0, got {rw}")
        if math.isnan(self.teach_max_depth_m):
            raise ValueError("scale.teach_max_depth_m must be a number, got nan")
        rel = self.keypoint_relative
        if rel is not None and not (math.isfinite(rel) and rel >= 0):
            raise ValueError(f"scale.keypoint_relative must be a number >= 0, got {rel}")
        if self.reset not in ("new_track", "never"):
            raise ValueError(f"scale.reset must be new_track or never, got {self.reset!r}")
        tau = self.teach_correlation_s
        if not (math.isfinite(tau) and tau >= 0):
            raise ValueError(f"scale.teach_correlation_s must be a number >= 0, got {tau}")


@dataclass(frozen=True)
class DepthBiasConfig:
    """The depth camera's overshoot as a state b, a depth reading being p + b (p - start)+
    with start = `depth_noise.overshoot_start_m` (docs/depth-bias.md): b, the overshoot per
    metre past the start, is learnt from the (calibrated) keypoint instead of being averaged
    away as if it were white noise on every reading.

    enabled: estimate b (off: the overshoot's sigma is added to each reading's, as before).
        Its prior is N(0, `depth_noise.overshoot_sigma_per_m`^2), which must then be > 0,
        and that sigma is no longer added to each reading's.
    tau_s: b is a first-order Gauss-Markov process with this correlation time (s): the
        overshoot's shape is not known to be linear, so its slope changes with the range,
        and while the person is within the start b returns to its prior.
    """

    enabled: bool = False
    tau_s: float = bounded(3.0, gt=0, le=3600)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tau_s) and self.tau_s > 0):
            raise ValueError(f"depth_bias.tau_s must be a positive number, got {self.tau_s}")


@dataclass(frozen=True)
class ConsiderConfig:
    """The errors every frame shares in the reported variance (`estimators.consider`).

    enabled: the estimate's variance carries the keypoint's scale error (sigma
        `scale.initial_sigma`, unless `scale.enabled` estimates it) and the depth's overshoot
        (sigma `depth_noise.overshoot_sigma_per_m` per metre past its start, unless
        `depth_bias.enabled` estimates it) as errors common to every frame of a track, not
        new ones each frame, and the depth's common-mode error as one lasting
        `depth_noise.correlation_s` (where that is > 0). The estimate itself does not
        change. EKF: needs
        `ekf.variant: keypoint_measurement`.
    """

    enabled: bool = False


@dataclass(frozen=True)
class EstimatorConfig:
    """The `estimator:` section. `kind` names an entry of `estimators.registry.REGISTRY`.

    scale: the self-calibrating person scale (off by default).
    depth_bias: the depth camera's overshoot as an estimated state (off by default).
    consider: the errors every frame shares in the reported variance (off by default).
    use_ego_velocity: add the drone's own velocity along the camera axis
        (`Measurement.ego_velocity_mps`) to the motion model as a known input; the rate in
        the state is then the person's own (docs/scale-and-ego.md).
    keypoint_check: the keypoint cross-checked against a self-consistent depth reading
        (off by default: the paper has no such check).
    keypoint_derivative: Algorithm 1's derivative filter on the keypoint (off by default).
    """

    kind: str = "smoother"
    on_bad_stamp: Literal["error", "drop"] = "error"
    gate: GateConfig = field(default_factory=GateConfig)
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    keypoint_noise: KeypointNoiseConfig = field(default_factory=KeypointNoiseConfig)
    ekf: EkfConfig = field(default_factory=EkfConfig)
    smoother: SmootherConfig = field(default_factory=SmootherConfig)
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    depth_bias: DepthBiasConfig = field(default_factory=DepthBiasConfig)
    consider: ConsiderConfig = field(default_factory=ConsiderConfig)
    use_ego_velocity: bool = False
    keypoint_check: KeypointCheckConfig = field(default_factory=KeypointCheckConfig)
    keypoint_derivative: KeypointDerivativeConfig = field(default_factory=KeypointDerivativeConfig)

    def __post_init__(self) -> None:
        if not math.isfinite(self.smoother.lag_s) or self.smoother.lag_s <= 0:
            raise ValueError(f"smoother.lag_s must be a positive number, got {self.smoother.lag_s}")
        if self.depth_bias.enabled and self.depth_noise.overshoot_learn_s > 0:
            raise ValueError(
                "depth_noise.overshoot_learn_s needs depth_bias off (with it the state "
                "estimates the overshoot)"
            )
        # Sigmas at or below which the scale counts as taught: its prior alone must not.
        taught_sigmas = [
            ("keypoint_check.shoulders_taught_sigma", self.keypoint_check.shoulders_taught_sigma)
        ]
        if self.depth_noise.overshoot_untaught_sigma_per_m > 0:
            taught_sigmas.append(
                (
                    "depth_noise.overshoot_taught_scale_sigma",
                    self.depth_noise.overshoot_taught_scale_sigma,
                )
            )
        for key, taught in taught_sigmas:
            if self.scale.enabled and taught >= self.scale.initial_sigma:
                raise ValueError(
                    f"{key} ({taught}) must be below scale.initial_sigma "
                    f"({self.scale.initial_sigma}): the scale's prior alone would count as taught"
                )
        if self.gate.variance == "considered":
            from estimators.consider import considered_sigmas  # it imports this module

            if not any(sigma > 0 for sigma in considered_sigmas(self)):
                raise ValueError(
                    "gate.variance 'considered' needs consider.enabled and an error it "
                    "considers (the consider analysis gives the innovation variance it "
                    "judges by)"
                )
        if self.depth_bias.enabled and not self.depth_noise.overshoot_sigma_per_m > 0:
            raise ValueError(
                "depth_bias.enabled needs depth_noise.overshoot_sigma_per_m > 0 (the bias's "
                f"prior sigma), got {self.depth_noise.overshoot_sigma_per_m}"
            )
