"""A ROS 2 bag with the estimates, in standard message types that Foxglove and RViz open.

Topics (all stamped with the frame stamp; the table is in docs/bags.md):
`/cbgraph/distance` (Range: the online estimate and its variance, NaN until initialised),
`/cbgraph/distance_smoothed` (Range: the smoother's value, header stamp t - lag),
`/cbgraph/depth_reading`, `/cbgraph/keypoint_reading` (Range: the readings with their
variances), `/cbgraph/ground_truth` (Range, variance 0), `/cbgraph/depth_used` (Bool),
`/cbgraph/status` (std_msgs/String: `tracking`, `coasting` or `lost`; a lost frame's
`/cbgraph/distance` is NaN), and `/cbgraph/sh_line` (visualization_msgs/ImageMarker
LINE_STRIP, shoulder -> hip midpoint, px).

`sensor_msgs/Range` carries a distance with its variance in one standard message (the
`variance` field is in ROS 2 Jazzy and later; the bag embeds the definition, so any reader
decodes it); RViz draws it as a cone and Foxglove plots `.range` and `.variance`.
`ImageMarker` is what Foxglove's Image panel overlays on the colour image.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

from estimators.records import Estimate, Measurement

__all__ = ["TOPICS", "EstimateBagWriter", "ShLinePx"]

TOPICS = {
    "distance": "/cbgraph/distance",
    "distance_smoothed": "/cbgraph/distance_smoothed",
    "depth_reading": "/cbgraph/depth_reading",
    "keypoint_reading": "/cbgraph/keypoint_reading",
    "ground_truth": "/cbgraph/ground_truth",
    "depth_used": "/cbgraph/depth_used",
    "status": "/cbgraph/status",
    "sh_line": "/cbgraph/sh_line",
}
RANGE_TYPE = "sensor_msgs/msg/Range"
ShLinePx = tuple[tuple[float, float], tuple[float, float]]
"""The S-H line's end points in pixels: ((shoulder_x, shoulder_y), (hip_x, hip_y))."""


class EstimateBagWriter:
    """Writes one frame's estimate, readings, ground truth and S-H line per `write` call.

    The bag is complete (metadata written) once `close` runs; the pipeline closes it in a
    `finally`, so a run that fails half-way still leaves a readable bag of the frames so far.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        storage: Literal["mcap", "sqlite3"] = "mcap",
        frame_id: str = "camera_color_optical_frame",
        min_range_m: float = 0.1,
        max_range_m: float = 20.0,
        field_of_view_rad: float = 0.1,
    ) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}.get(storage)
        if plugin is None:
            raise ValueError(f"unknown bag storage {storage!r}; known: mcap, sqlite3")
        self._writer: Any = Writer(self.path, version=9, storage_plugin=plugin)
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self.frame_id = frame_id
        self.min_range_m = float(min_range_m)
        self.max_range_m = float(max_range_m)
        self.field_of_view_rad = float(field_of_view_rad)
        self.counts: dict[str, int] = {topic: 0 for topic in TOPICS.values()}

    def __enter__(self) -> EstimateBagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def _write(self, key: str, log_ns: int, msg: Any) -> None:
        topic = TOPICS[key]
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msg.__msgtype__, typestore=self.typestore)
            self._connections[topic] = conn
        self._writer.write(conn, log_ns, self.typestore.serialize_cdr(msg, msg.__msgtype__))
        self.counts[topic] += 1

    def _header(self, t_ns: int) -> Any:
        types = self.typestore.types
        stamp = types["builtin_interfaces/msg/Time"](
            sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
        )
        return types["std_msgs/msg/Header"](stamp=stamp, frame_id=self.frame_id)

    def _range(self, t_ns: int, range_m: float, variance_m2: float) -> Any:
        return self.typestore.types[RANGE_TYPE](
            header=self._header(t_ns),
            radiation_type=2,  # INFRARED: the RealSense's active stereo
            field_of_view=self.field_of_view_rad,
            min_range=self.min_range_m,
            max_range=self.max_range_m,
            range=float(range_m),
            variance=float(variance_m2),
        )

    def _sh_marker(self, t_ns: int, line: ShLinePx) -> Any:
        types = self.typestore.types
        point = types["geometry_msgs/msg/Point"]
        color = types["std_msgs/msg/ColorRGBA"]
        marker = types["visualization_msgs/msg/ImageMarker"]
        return marker(
            header=self._header(t_ns),
            ns="cbgraph",
            id=0,
            type=1,  # LINE_STRIP
            action=0,  # ADD
            position=point(x=0.0, y=0.0, z=0.0),
            scale=3.0,
            outline_color=color(r=0.0, g=1.0, b=0.0, a=1.0),
            filled=0,
            fill_color=color(r=0.0, g=0.0, b=0.0, a=0.0),
            lifetime=types["builtin_interfaces/msg/Duration"](sec=0, nanosec=200_000_000),
            points=[point(x=float(x), y=float(y), z=0.0) for x, y in line],
            outline_colors=[],
        )

    def write(
        self,
        measurement: Measurement,
        estimate: Estimate,
        *,
        sh_line_px: ShLinePx | None = None,
        ground_truth_m: float | None = None,
    ) -> None:
        """Publish one frame. `estimate` answers `measurement` (same stamp)."""
        t_ns = estimate.t_ns
        if estimate.initialized:
            self._write(
                "distance", t_ns, self._range(t_ns, estimate.distance_m, estimate.variance_m2)
            )
        else:
            self._write("distance", t_ns, self._range(t_ns, math.nan, math.inf))
        if estimate.smoothed is not None:
            s = estimate.smoothed
            self._write("distance_smoothed", t_ns, self._range(s.t_ns, s.distance_m, s.variance_m2))
        if measurement.has_depth:
            sigma = measurement.depth_sigma_m
            var = math.nan if sigma is None else sigma * sigma
            self._write(
                "depth_reading", t_ns, self._range(t_ns, float(measurement.depth_m or 0), var)
            )
        if measurement.has_keypoint:
            sigma = measurement.keypoint_sigma_m
            var = math.nan if sigma is None else sigma * sigma
            self._write(
                "keypoint_reading", t_ns, self._range(t_ns, float(measurement.keypoint_m or 0), var)
            )
        if ground_truth_m is not None:
            self._write("ground_truth", t_ns, self._range(t_ns, ground_truth_m, 0.0))
        self._write(
            "depth_used", t_ns, self.typestore.types["std_msgs/msg/Bool"](data=estimate.depth_used)
        )
        if estimate.status:
            status = self.typestore.types["std_msgs/msg/String"](data=estimate.status)
            self._write("status", t_ns, status)
        if sh_line_px is not None:
            self._write("sh_line", t_ns, self._sh_marker(t_ns, sh_line_px))
