"""The records that flow through the estimator layer: one `Measurement` in, one `Estimate` out.

Time is integer nanoseconds (`t_ns`), lengths metres, rates metres per second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

Status = Literal["", "tracking", "coasting", "lost"]
"""What an estimate is worth, as the frame loop judges it (`cbgraph.pipeline.loop`):
`tracking` (a reading within `online.max_reading_age_s`), `coasting` (none since, for at
most `online.max_coast_s`: a prediction), `lost` (no track: the distance is empty). ""
from an estimator called outside the loop."""
STATUSES: tuple[str, ...] = ("tracking", "coasting", "lost")

__all__ = ["STATUSES", "Estimate", "Measurement", "SmoothedEstimate", "Status", "usable"]


def usable(value: float | None) -> bool:
    """True when `value` is a reading an estimator may use: a finite number above zero."""
    return value is not None and math.isfinite(value) and value > 0.0


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the front end saw of the target in one frame.

    Either half may be missing (None). A frame with no person is a measurement with both
    halves missing, not a skipped call. Values that are NaN, infinite, zero or negative are
    treated by the estimators as missing and counted (see `Estimator.stats`).

    Attributes:
        t_ns: frame stamp, integer nanoseconds.
        keypoint_m: monocular C-B distance from the S-H pixel length, metres.
        keypoint_sigma_m: its standard deviation, metres; None lets the noise model decide.
        depth_m: depth sampled along the S-H line, metres.
        depth_sigma_m: its standard deviation, metres; None lets the noise model decide.
        depth_alt_m, depth_alt_sigma_m: the reading of a second surface the line crosses
            (`frontend.depth.second_surface`), metres; an estimator with a depth history
            (`keypoint_check`) takes it when only it follows that history.
        sh_px: S-H line length, pixels.
        depth_valid_count: number of valid (non-zero, in-range) depth samples along the line.
        keypoint_confidence: lowest confidence of the four S-H keypoints, 0..1.
        shoulder_width_px: distance between the two shoulder keypoints, pixels, if both
            were seen: with `sh_px`, how upright the torso is (`keypoint_check`).
        track_id: tracker id of the target, if tracked.
        ego_velocity_mps: the drone's own velocity along the camera axis, m/s (positive
            moves the camera away from the person), if known.
        edge_fraction: how far the S-H line's midpoint lies from the nearer side (left or
            right) of the image, a share of its width, 0 (at the side) to 0.5 (centre), if
            known: the depth reads worse near the sides (`depth_noise.edge_band_fraction`).
    """

    t_ns: int
    keypoint_m: float | None = None
    keypoint_sigma_m: float | None = None
    depth_m: float | None = None
    depth_sigma_m: float | None = None
    sh_px: float | None = None
    depth_valid_count: int = 0
    keypoint_confidence: float | None = None
    track_id: int | None = None
    ego_velocity_mps: float | None = None
    shoulder_width_px: float | None = None
    depth_alt_m: float | None = None
    depth_alt_sigma_m: float | None = None
    edge_fraction: float | None = None

    @property
    def has_keypoint(self) -> bool:
        return usable(self.keypoint_m)

    @property
    def has_depth(self) -> bool:
        return usable(self.depth_m)


@dataclass(frozen=True, slots=True)
class SmoothedEstimate:
    """The fixed-lag smoother's estimate of an earlier frame, using readings up to now."""

    t_ns: int
    distance_m: float
    rate_mps: float
    variance_m2: float


@dataclass(frozen=True, slots=True)
class Estimate:
    """What an estimator believes after one `update`.

    Attributes:
        t_ns: stamp of the measurement this estimate answers, nanoseconds.
        distance_m: C-B distance, metres (NaN only while `initialized` is False).
        rate_mps: its rate of change, m/s (positive: the person moves away).
        variance_m2: variance of `distance_m`, m^2 (inf while not initialized).
        depth_used: the depth reading was used in the update.
        keypoint_used: the keypoint reading was used in the update.
        depth_gated: a usable depth reading was rejected by the outlier gate.
        initialized: the estimator has had at least one reading since its last reset.
        dropped: the measurement was dropped (bad stamp, `on_bad_stamp: drop`); the state
            is the previous one, unchanged.
        smoothed: for the smoother, its estimate of the oldest frame still in its window
            (about `t_ns - lag`); None otherwise or while the window is shorter than the
            lag. One frame per update: a frame marginalised in the same update as an older
            one, or dropped with its window (a lost track), never gets one; the smoother
            counts those in `stats.smoothed_skipped`.
        status: the frame loop's verdict on it (see `Status`); "" from an estimator alone.
    """

    t_ns: int
    distance_m: float
    rate_mps: float
    variance_m2: float
    depth_used: bool = False
    keypoint_used: bool = False
    depth_gated: bool = False
    initialized: bool = True
    dropped: bool = False
    smoothed: SmoothedEstimate | None = None
    status: Status = ""

    @staticmethod
    def uninitialized(t_ns: int, status: Status = "") -> Estimate:
        """The answer to a measurement that arrives before any usable reading."""
        return Estimate(
            t_ns=t_ns,
            distance_m=math.nan,
            rate_mps=math.nan,
            variance_m2=math.inf,
            initialized=False,
            status=status,
        )
