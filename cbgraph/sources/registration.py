"""Registration data of a librealsense recording (the RealSense Viewer's ROS 1 `.bag`), whose
depth is the depth sensor's own image, not aligned to colour.

The file format (librealsense `src/media/ros/ros_writer.cpp`, `ros_file_format.h`,
`playback_device.cpp`):

- stream topics are `/device_<d>/sensor_<s>/<Stream>_<i>/...`: images on `.../image/data`,
  intrinsics on `.../info/camera_info` (K row-major, as ROS);
- each stream has one `geometry_msgs/Transform` on `.../tf/<g>`, written from
  `device::get_extrinsics(stream)`: the rs2 extrinsics **from the pin (reference) stream of
  extrinsics group g to this stream**, i.e. p_stream = R p_ref + t (metres), the quaternion
  that of R (the rotation is column-major inside librealsense; `rot2quat` converts it).
  Playback reads it back the same way ("recording is writing extrinsics from some reference
  point to the stream at hand", `playback_device::calc_extrinsic`). For a D400 the pin is
  the depth stream, so `Depth_0/tf/0` is the identity; the code does not assume it:
  color_T_depth = color_T_ref @ inv(depth_T_ref).
- a librealsense recording holds `/file_version` (std_msgs/UInt32).

`register_depth_to_color` re-projects such depth into the colour camera (what RealSense's
`rs2::align` does); the bag source applies it, and anyone with unaligned depth can.

Lens distortion in camera_info is not applied (pinhole registration; D400 depth is
undistorted and D435 colour coefficients are zero).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.sources.camera_info import intrinsics_from_camera_info
from cbgraph.sources.errors import TopicError

__all__ = [
    "FILE_VERSION_TOPIC",
    "Registration",
    "librealsense_registration",
    "register_depth_to_color",
    "stream_prefix",
    "transform_matrix",
]

FILE_VERSION_TOPIC = "/file_version"
TRANSFORM_TYPE = "geometry_msgs/msg/Transform"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
_STREAM_IMAGE = re.compile(r"^(/device_\d+/sensor_\d+/[A-Za-z0-9 ]+_\d+)/image/data$")


@dataclass(frozen=True)
class Registration:
    """What it takes to move a depth image into the colour camera.

    depth_intrinsics: of the depth image (pixels).
    color_T_depth: 4x4 rigid transform, depth camera frame to colour camera frame, metres.
    source: the topics it came from (for messages and the summary).
    """

    depth_intrinsics: CameraIntrinsics
    color_T_depth: NDArray[np.float64]  # noqa: N815 (frames in the name, as cam_T_body)
    source: tuple[str, ...]


def stream_prefix(image_topic: str) -> str | None:
    """`/device_0/sensor_0/Depth_0` of a librealsense image topic; None for any other topic."""
    m = _STREAM_IMAGE.match(image_topic)
    return m.group(1) if m else None


def transform_matrix(msg: Any) -> NDArray[np.float64]:
    """4x4 matrix [R t; 0 1] of a `geometry_msgs/Transform` (unit quaternion x, y, z, w)."""
    q = np.array([msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w], dtype=np.float64)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-6:
        raise ValueError(f"transform has no usable rotation quaternion: {q.tolist()}")
    x, y, z, w = q / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = [msg.translation.x, msg.translation.y, msg.translation.z]
    if not np.isfinite(T).all():
        raise ValueError("transform has a non-finite translation")
    return T


def _invert(T: NDArray[np.float64]) -> NDArray[np.float64]:
    R, t = T[:3, :3], T[:3, 3]
    inv = np.eye(4)
    inv[:3, :3] = R.T
    inv[:3, 3] = -R.T @ t
    return inv


def _first(topic: str, read: Any) -> Any:
    for _, msg in read((topic,)):
        return msg
    return None


def librealsense_registration(
    reader: Any, color_topic: str, depth_topic: str, read: Any, path: Path
) -> Registration | None:
    """The registration of a librealsense recording; None for any other bag.

    `read(topics)` yields (topic, message) pairs (the bag source's reader). A librealsense
    recording (it has `/file_version` and stream image topics) records depth unaligned, so
    one without the depth camera_info or the two extrinsics is refused (`TopicError` naming
    what is missing and listing the bag's extrinsics topics).
    """
    topics = reader.topics
    depth_prefix, color_prefix = stream_prefix(depth_topic), stream_prefix(color_topic)
    if FILE_VERSION_TOPIC not in topics or depth_prefix is None or color_prefix is None:
        return None
    info_topic = f"{depth_prefix}/info/camera_info"

    def tf_topics(prefix: str) -> dict[str, str]:
        """group -> topic of the stream's extrinsics."""
        out = {}
        for name, info in topics.items():
            if name.startswith(f"{prefix}/tf/") and info.msgtype == TRANSFORM_TYPE:
                out[name[len(prefix) + 4 :]] = name
        return out

    depth_tf, color_tf = tf_topics(depth_prefix), tf_topics(color_prefix)
    groups = sorted(set(depth_tf) & set(color_tf))
    missing = []
    if info_topic not in topics or topics[info_topic].msgtype != CAMERA_INFO_TYPE:
        missing.append(f"{info_topic} [{CAMERA_INFO_TYPE}]")
    if not groups:
        missing.append(
            f"{depth_prefix}/tf/<g> and {color_prefix}/tf/<g> of one extrinsics group g "
            f"[{TRANSFORM_TYPE}]"
        )
    if missing:
        have = sorted(n for n in topics if "/tf/" in n)
        raise TopicError(
            f"{path}: a librealsense recording holds depth unaligned to colour; registering it "
            f"needs {' and '.join(missing)}; the bag's extrinsics topics: "
            f"{', '.join(have) or 'none'}"
        )
    group = groups[0]
    info = _first(info_topic, read)
    depth_msg = _first(depth_tf[group], read)
    color_msg = _first(color_tf[group], read)
    if info is None or depth_msg is None or color_msg is None:
        raise TopicError(
            f"{path}: registration topics {info_topic}, {depth_tf[group]}, {color_tf[group]} "
            "must each hold a message"
        )
    try:
        depth_T_ref = transform_matrix(depth_msg)
        color_T_ref = transform_matrix(color_msg)
    except ValueError as exc:
        raise TopicError(f"{path}: unusable extrinsics ({exc})") from exc
    # p_color = color_T_ref p_ref and p_depth = depth_T_ref p_ref, so the depth-to-colour
    # motion is color_T_ref @ inv(depth_T_ref).
    color_T_depth = color_T_ref @ _invert(depth_T_ref)
    return Registration(
        intrinsics_from_camera_info(info),
        color_T_depth,
        (info_topic, depth_tf[group], color_tf[group]),
    )


def _as_matrix(
    name: str, value: NDArray[np.floating], shape: tuple[int, int]
) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def register_depth_to_color(
    depth_m: NDArray[np.floating],
    depth_K: NDArray[np.floating],
    color_K: NDArray[np.floating],
    color_T_depth: NDArray[np.floating],
    color_shape: tuple[int, int],
) -> NDArray[np.float64]:
    """Depth re-projected into the colour camera, pixel for pixel, metres (0 = no depth).

    Each valid depth pixel is back-projected with `depth_K`, moved by `color_T_depth`
    (4x4, depth frame to colour frame, metres) and its footprint (the projections of its
    two opposite corners) is filled in the colour image; where footprints overlap the
    nearest depth wins (a z-buffer). This is what RealSense's `rs2::align` does.

    Args:
        depth_m: (h, w) depth, metres, 0 or NaN = invalid.
        depth_K, color_K: 3x3 intrinsic matrices, pixels.
        color_T_depth: 4x4 rigid transform from the depth to the colour camera frame.
        color_shape: (H, W) of the colour image.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"depth image must be 2-D (H, W), got shape {depth.shape}")
    Kd = _as_matrix("depth_K", depth_K, (3, 3))
    Kc = _as_matrix("color_K", color_K, (3, 3))
    T = _as_matrix("color_T_depth", color_T_depth, (4, 4))
    H, W = int(color_shape[0]), int(color_shape[1])
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    z = depth[v, u]
    out = np.full(H * W, np.inf)
    if z.size:
        corners = []
        for du in (-0.5, 0.5):
            # Back-project the pixel corner at depth z, move to the colour frame, project.
            x = (u + du - Kd[0, 2]) / Kd[0, 0] * z
            y = (v + du - Kd[1, 2]) / Kd[1, 1] * z
            p = T[:3, :3] @ np.vstack([x, y, z]) + T[:3, 3:4]
            zc = p[2]
            corners.append((Kc[0, 0] * p[0] / zc + Kc[0, 2], Kc[1, 1] * p[1] / zc + Kc[1, 2], zc))
        (x0, y0, z0), (x1, y1, z1) = corners
        zc = (z0 + z1) / 2.0
        front = zc > 0
        # Colour pixel j (centre j, spanning [j - 0.5, j + 0.5)) is filled when its centre
        # lies in the footprint [lo, hi): j = ceil(lo) .. ceil(hi) - 1.
        eps = 1e-9
        cx0 = np.ceil(np.minimum(x0, x1) - eps).astype(np.int64)
        cx1 = np.ceil(np.maximum(x0, x1) - eps).astype(np.int64) - 1
        cy0 = np.ceil(np.minimum(y0, y1) - eps).astype(np.int64)
        cy1 = np.ceil(np.maximum(y0, y1) - eps).astype(np.int64) - 1
        # A footprint with no pixel centre inside still fills the pixel its centre falls in.
        mx = np.rint((x0 + x1) / 2.0).astype(np.int64)
        my = np.rint((y0 + y1) / 2.0).astype(np.int64)
        small_x, small_y = cx1 < cx0, cy1 < cy0
        cx0[small_x], cx1[small_x] = mx[small_x], mx[small_x]
        cy0[small_y], cy1[small_y] = my[small_y], my[small_y]
        span_x = int(np.max(cx1 - cx0)) + 1 if front.any() else 0
        span_y = int(np.max(cy1 - cy0)) + 1 if front.any() else 0
        span_x, span_y = min(span_x, 16), min(span_y, 16)
        for dy in range(span_y):
            for dx in range(span_x):
                cols = cx0 + dx
                rows = cy0 + dy
                ok = (
                    front
                    & (cols <= cx1)
                    & (rows <= cy1)
                    & (cols >= 0)
                    & (cols < W)
                    & (rows >= 0)
                    & (rows < H)
                )
                np.minimum.at(out, rows[ok] * W + cols[ok], zc[ok])
    out[~np.isfinite(out)] = 0.0
    return out.reshape(H, W)
