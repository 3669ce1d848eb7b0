"""The `online:` section: the frame loop's staleness rules, telemetry window, live sources
(RealSense: `cbgraph.sources.config.RealSenseConfig`; replay, simulation) and the ROS 2
node's topics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

from cbgraph.frontend.config import FrontendConfig
from cbgraph.sources.config import RealSenseConfig, SourceConfig
from estimators.bounds import bounded
from estimators.config import EstimatorConfig

__all__ = ["FrontEndSections", "OnlineConfig", "Ros2Config", "RunSections"]


def _positive(obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class Ros2Config:
    """Topics and timing of the ROS 2 node (`cbgraph.online.ros2_node`).

    The defaults are realsense2_camera 4.x's names with `align_depth.enable:=true`.
    sync_slop_s: ApproximateTimeSynchronizer's slop between colour and depth, seconds.
    sync_queue_size: its queue of candidate messages per topic.
    diagnostics_period_s: how often `/diagnostics` is published, seconds.
    confirm_topic: `std_msgs/Bool` from the operator: true confirms the captured target,
        false rejects it (`frontend.identity.confirm: operator`).
    """

    color_topic: str = "/camera/camera/color/image_raw"
    depth_topic: str = "/camera/camera/aligned_depth_to_color/image_raw"
    camera_info_topic: str = "/camera/camera/color/camera_info"
    range_topic: str = "~/range"
    estimate_topic: str = "~/estimate"
    diagnostics_topic: str = "/diagnostics"
    confirm_topic: str = "~/confirm_target"
    frame_id: str = ""
    sync_slop_s: float = bounded(0.02, gt=0, le=10)
    sync_queue_size: int = bounded(10, ge=1, le=10_000)
    diagnostics_period_s: float = bounded(1.0, gt=0, le=3600)
    min_range_m: float = bounded(0.26, ge=0, le=100)
    max_range_m: float = bounded(20.0, gt=0, le=1e4)
    field_of_view_rad: float = bounded(1.204, gt=0, le=6.3)  # D435 colour HFOV, about 69 deg

    def __post_init__(self) -> None:
        _positive(self, ("sync_slop_s", "sync_queue_size", "diagnostics_period_s", "max_range_m"))


@dataclass(frozen=True)
class OnlineConfig:
    """The real-time loop (see docs/online.md).

    stale_after_s: with no new frame for this long, the loop emits a stale output (the last
        good estimate, its variance grown) and does so again every `stale_after_s`.
    max_reading_age_s: an estimate is fresh only while the newest reading it used (depth or
        keypoint) is at most this old; past it outputs are marked stale (`no_reading`).
    stale_rate_sigma_mps: the rate uncertainty added to a held stale estimate on top of its
        last rate, m/s.
    stale_accel_sigma_mps2: white-acceleration density used to grow a stale estimate's
        variance, m/s^2.
    telemetry_window: per-stage latencies kept for the quantiles (a ring buffer; memory is
        fixed whatever the run length).
    sim_rate_hz: frame rate of `--source sim`.
    replay_speed: bag replay speed (1.0 = the recorded rate; 2.0 = twice as fast).
    restart_jump_s: a frame stamp earlier than the previous frame's by more than this is a
        new stream (a camera restart, a looped bag): the estimators start afresh, seconds.
    max_coast_s: the longest an estimate may coast on its motion model without a reading,
        seconds; past it the track is `lost` (an empty distance, the estimator reset, so
        that a person who comes back starts a fresh track). Estimates with no reading for
        more than `max_reading_age_s` and at most this long are `coasting`.
    pipeline: run the next frame's network pass on a worker thread while this frame's
        rest (target, S-H line, depth, estimators, outputs) runs, so that the loop keeps
        up with the network alone (`FrameLoop.step`); false: one stage after the other.
    """

    stale_after_s: float = bounded(0.3, gt=0, le=60)
    max_reading_age_s: float = bounded(0.5, gt=0, le=60)
    stale_rate_sigma_mps: float = bounded(0.5, ge=0, le=100)
    stale_accel_sigma_mps2: float = bounded(1.0, ge=0, le=100)
    telemetry_window: int = bounded(4096, ge=1, le=10_000_000)
    sim_rate_hz: float = bounded(30.0, gt=0, le=1000)
    replay_speed: float = bounded(1.0, gt=0, le=math.inf)
    restart_jump_s: float = bounded(1.0, gt=0, le=3600)
    max_coast_s: float = bounded(2.0, gt=0, le=3600)
    pipeline: bool = True
    realsense: RealSenseConfig = field(default_factory=RealSenseConfig)
    ros2: Ros2Config = field(default_factory=Ros2Config)

    def __post_init__(self) -> None:
        _positive(
            self,
            (
                "stale_after_s",
                "max_reading_age_s",
                "telemetry_window",
                "sim_rate_hz",
                "replay_speed",
            ),
        )
        if self.max_coast_s < self.max_reading_age_s:
            raise ValueError(
                f"max_coast_s ({self.max_coast_s}) must be at least max_reading_age_s "
                f"({self.max_reading_age_s})"
            )
        if self.stale_rate_sigma_mps < 0 or self.stale_accel_sigma_mps2 < 0:
            raise ValueError("stale_rate_sigma_mps and stale_accel_sigma_mps2 must be >= 0")


class FrontEndSections(Protocol):
    """The sections a camera front end reads (`cbgraph.config.Config` has them): the
    network and S-H line (`frontend`), the depth noise model (`estimator.depth_noise`)."""

    @property
    def frontend(self) -> FrontendConfig: ...

    @property
    def estimator(self) -> EstimatorConfig: ...


class RunSections(FrontEndSections, Protocol):
    """The sections a run over a recording reads: the front end's, the recording's topics
    and ground truth (`source`), the frame loop's rules (`online`)."""

    @property
    def source(self) -> SourceConfig: ...

    @property
    def online(self) -> OnlineConfig: ...
