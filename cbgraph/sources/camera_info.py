"""`sensor_msgs/CameraInfo` to `CameraIntrinsics`, for ROS 1 (`K`) and ROS 2 (`k`) field names."""

from __future__ import annotations

from typing import Any

from cbgraph.camera import CameraIntrinsics
from cbgraph.errors import InputError

__all__ = ["intrinsics_from_camera_info", "stamp_ns"]


def stamp_ns(header: Any) -> int:
    """A message header's stamp as integer nanoseconds."""
    stamp = header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def intrinsics_from_camera_info(msg: Any) -> CameraIntrinsics:
    """Pinhole intrinsics from the camera matrix K = [fx 0 cx; 0 fy cy; 0 0 1] (row-major)."""
    k = getattr(msg, "k", None)
    if k is None:
        k = getattr(msg, "K", None)
    if k is None or len(k) != 9:
        raise InputError("camera_info has no 9-element camera matrix K")
    fx, cx, fy, cy = float(k[0]), float(k[2]), float(k[4]), float(k[5])
    try:
        return CameraIntrinsics(int(msg.width), int(msg.height), fx, fy, cx, cy)
    except ValueError as exc:
        raise InputError(f"camera_info is not usable: {exc}") from exc
