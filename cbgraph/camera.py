"""Pinhole camera intrinsics, shared by the front end, the simulation and the sources."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "FOCAL_LENGTH_RANGE_PX",
    "CameraIntrinsics",
    "D435I_COLOR_640x480",
    "D435I_COLOR_1280x720",
]

# Focal lengths of real cameras, pixels: a fisheye at 64 px wide to a telephoto at 8K.
FOCAL_LENGTH_RANGE_PX = (1.0, 1.0e5)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an image, pixels; no distortion (RealSense colour is rectified)."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(f"image size must be positive, got {self.width_px}x{self.height_px}")
        lo, hi = FOCAL_LENGTH_RANGE_PX
        if not all(lo <= f <= hi for f in (self.fx_px, self.fy_px)):
            # NaN fails too. Beyond the range no lens exists, and the distances it would give
            # (fx * L / x) overflow or vanish in the estimators and the bag writer.
            raise ValueError(
                f"focal lengths must be numbers in [{lo:g}, {hi:g}] px, "
                f"got {self.fx_px}, {self.fy_px}"
            )
        if not (math.isfinite(self.cx_px) and math.isfinite(self.cy_px)):
            raise ValueError(f"principal point must be finite, got {self.cx_px}, {self.cy_px}")


# DESIGN.md's RealSense D435i colour facts.
D435I_COLOR_1280x720 = CameraIntrinsics(1280, 720, 919.0, 919.0, 640.0, 360.0)
D435I_COLOR_640x480 = CameraIntrinsics(640, 480, 612.0, 612.0, 320.0, 240.0)
