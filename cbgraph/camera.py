"""Pinhole camera intrinsics, shared by the front end, the simulation and the sources."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CameraIntrinsics", "D435I_COLOR_640x480", "D435I_COLOR_1280x720"]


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
        if self.fx_px <= 0 or self.fy_px <= 0:
            raise ValueError(f"focal lengths must be positive, got {self.fx_px}, {self.fy_px}")


# DESIGN.md's RealSense D435i colour facts.
D435I_COLOR_1280x720 = CameraIntrinsics(1280, 720, 919.0, 919.0, 640.0, 360.0)
D435I_COLOR_640x480 = CameraIntrinsics(640, 480, 612.0, 612.0, 320.0, 240.0)
