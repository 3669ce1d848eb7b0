"""Configuration of recorded sources: which topics hold colour, depth, intrinsics and
ground truth, and how frames are paired (`source:` section of the YAML config)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from estimators.bounds import bounded

__all__ = ["GroundTruthConfig", "RealSenseConfig", "SourceConfig"]

# realsense2_camera (ROS 2, 4.x: namespace/name both "camera"), its older default
# (ROS 1 and ROS 2 3.x: "/camera/..."), and the RealSense Viewer's ROS 1 recordings.
DEFAULT_COLOR_TOPICS: tuple[str, ...] = (
    "/camera/camera/color/image_raw",
    "/camera/camera/color/image_raw/compressed",
    "/camera/color/image_raw",
    "/camera/color/image_raw/compressed",
    "/device_0/sensor_1/Color_0/image/data",
)
DEFAULT_DEPTH_TOPICS: tuple[str, ...] = (
    "/camera/camera/aligned_depth_to_color/image_raw",
    "/camera/camera/aligned_depth_to_color/image_raw/compressedDepth",
    "/camera/aligned_depth_to_color/image_raw",
    "/camera/aligned_depth_to_color/image_raw/compressedDepth",
    "/device_0/sensor_0/Depth_0/image/data",
)
DEFAULT_CAMERA_INFO_TOPICS: tuple[str, ...] = (
    "/camera/camera/color/camera_info",
    "/camera/color/camera_info",
    "/device_0/sensor_1/Color_0/info/camera_info",
)


@dataclass(frozen=True)
class GroundTruthConfig:
    """Where the ground-truth C-B distance comes from and how much of a gap is tolerated.

    Either two `geometry_msgs/PoseStamped` topics in the bag (camera rig and body, as a
    motion-capture bridge publishes them; the distance is between their origins, as the
    paper defines it), or a CSV `t_ns,distance_m` (`csv`, which wins when given).

    camera_pose_topic / body_pose_topic: the two pose topics ("" disables).
    csv: path of a `t_ns,distance_m` file, or None.
    max_gap_s: a frame whose neighbouring ground-truth samples are further apart than
        this gets no ground truth (counted and reported), never an interpolated guess.
    """

    camera_pose_topic: str = "/vrpn_client_node/camera/pose"
    body_pose_topic: str = "/vrpn_client_node/body/pose"
    csv: Path | None = None
    max_gap_s: float = bounded(0.1, gt=0, le=3600)

    def __post_init__(self) -> None:
        if not self.max_gap_s > 0.0:
            raise ValueError(f"max_gap_s must be positive, got {self.max_gap_s}")


@dataclass(frozen=True)
class SourceConfig:
    """Topics of a recorded run and how colour and depth are paired.

    color_topics / depth_topics / camera_info_topics: candidates, first present wins;
        raw `sensor_msgs/Image` or `sensor_msgs/CompressedImage` (jpeg/png, and
        compressedDepth for depth).
    pair_tolerance_s: colour and depth whose header stamps differ by more than this are
        not paired; the unpaired frames are counted.
    depth_scale_m: metres per unit of a 16-bit depth image (RealSense: 0.001).
    max_depth_m: depth readings above this are set invalid (0), metres.
    ground_truth: see `GroundTruthConfig`.
    ego_topic: a `geometry_msgs/TwistStamped` topic with the drone's own velocity, or None
        (no ego input). Each frame takes the newest twist stamped at or before it.
    ego_axis / ego_sign: `ego_velocity_mps = ego_sign * twist.linear.<ego_axis>`. Positive
        ego velocity moves the camera away from the person along its optical axis. A
        forward-looking camera on a body frame with x forward (ROS base_link, FLU): flying
        forward (+vx) closes on the person, so the default is axis x, sign -1. A twist in
        the camera's optical frame (z forward): axis z, sign -1.
    ego_max_age_s: a twist older than this at the frame stamp is not used (the frame gets
        no ego velocity; counted).
    restart_jump_s: a colour or depth stamp earlier than its stream's newest by more than
        this is a camera restart: the frames after it are a new segment (`Frame.segment`;
        counted in `SourceStats.segments`), and the pipeline resets its estimators there.
        A smaller step back is one message out of order (dropped, counted).
    """

    color_topics: tuple[str, ...] = DEFAULT_COLOR_TOPICS
    depth_topics: tuple[str, ...] = DEFAULT_DEPTH_TOPICS
    camera_info_topics: tuple[str, ...] = DEFAULT_CAMERA_INFO_TOPICS
    pair_tolerance_s: float = bounded(0.02, ge=0, le=10)
    depth_scale_m: float = bounded(0.001, gt=0, le=1)
    max_depth_m: float = bounded(20.0, gt=0, le=1e3)
    ground_truth: GroundTruthConfig = field(default_factory=GroundTruthConfig)
    ego_topic: str | None = None
    ego_axis: Literal["x", "y", "z"] = "x"
    ego_sign: float = bounded(-1.0, ge=-1, le=1)
    ego_max_age_s: float = bounded(0.1, gt=0, le=60)
    restart_jump_s: float = bounded(1.0, gt=0, le=3600)

    def __post_init__(self) -> None:
        for name in ("color_topics", "depth_topics", "camera_info_topics"):
            if not getattr(self, name):
                raise ValueError(f"{name} must name at least one topic")
        if not self.pair_tolerance_s > 0.0:
            raise ValueError(f"pair_tolerance_s must be positive, got {self.pair_tolerance_s}")
        if not self.depth_scale_m > 0.0:
            raise ValueError(f"depth_scale_m must be positive, got {self.depth_scale_m}")
        if self.ego_topic is not None and not self.ego_topic:
            raise ValueError("ego_topic must name a topic or be null")
        if self.ego_axis not in ("x", "y", "z"):
            raise ValueError(f"ego_axis must be x, y or z, got {self.ego_axis!r}")
        if not (math.isfinite(self.ego_sign) and self.ego_sign != 0.0):
            raise ValueError(f"ego_sign must be a finite non-zero factor, got {self.ego_sign}")
        if not self.ego_max_age_s > 0.0:
            raise ValueError(f"ego_max_age_s must be positive, got {self.ego_max_age_s}")


@dataclass(frozen=True)
class RealSenseConfig:
    """A live RealSense: colour (bgr8) and depth (z16) streams, depth aligned to colour.

    serial: the device's serial number ("" takes the first device found).
    width_px, height_px, fps: the stream profile requested for both streams.
    wait_timeout_ms: how long one wait for a frameset may block before it counts as a
        timeout (the runner's own `stale_after_s` decides when outputs turn stale).
    """

    serial: str = ""
    width_px: int = bounded(640, ge=1, le=10_000)
    height_px: int = bounded(480, ge=1, le=10_000)
    fps: int = bounded(30, ge=1, le=1000)
    wait_timeout_ms: int = bounded(1000, ge=1, le=600_000)

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px", "fps", "wait_timeout_ms"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
