"""Write RealSense-style recordings with rosbags: ROS 2 (sqlite3, mcap) with realsense2_camera's
topics, or ROS 1 with the RealSense Viewer's topics. The sample recording and the tests use it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.sources.images import encode_compressed_depth

__all__ = ["ROS1_TOPICS", "ROS2_TOPICS", "RecordingWriter", "Storage"]

Storage = Literal["sqlite3", "mcap", "ros1"]

ROS2_TOPICS = {
    "color": "/camera/camera/color/image_raw",
    "color_compressed": "/camera/camera/color/image_raw/compressed",
    "depth": "/camera/camera/aligned_depth_to_color/image_raw",
    "depth_compressed": "/camera/camera/aligned_depth_to_color/image_raw/compressedDepth",
    "camera_info": "/camera/camera/color/camera_info",
    "camera_pose": "/vrpn_client_node/camera/pose",
    "body_pose": "/vrpn_client_node/body/pose",
}
# The RealSense Viewer's layout (its depth is not aligned; ours is, with the colour intrinsics).
ROS1_TOPICS = {
    "color": "/device_0/sensor_1/Color_0/image/data",
    "color_compressed": "/device_0/sensor_1/Color_0/image/data",
    "depth": "/device_0/sensor_0/Depth_0/image/data",
    "depth_compressed": "/device_0/sensor_0/Depth_0/image/data",
    "camera_info": "/device_0/sensor_1/Color_0/info/camera_info",
    "camera_pose": "/vrpn_client_node/camera/pose",
    "body_pose": "/vrpn_client_node/body/pose",
}


class RecordingWriter:
    """A bag being written; `close` (or the context manager) finishes it.

    Each `write_*` takes the header stamp `t_ns`; the log time is the same stamp.
    """

    def __init__(self, path: Path | str, storage: Storage = "sqlite3") -> None:
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        self.storage = storage
        self.is_ros1 = storage == "ros1"
        if self.is_ros1:
            from rosbags.rosbag1 import Writer as Writer1

            self.typestore = get_typestore(Stores.ROS1_NOETIC)
            self._writer: Any = Writer1(self.path)
            self.topics = dict(ROS1_TOPICS)
        elif storage in ("sqlite3", "mcap"):
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2

            self.typestore = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
            self._writer = Writer2(self.path, version=9, storage_plugin=plugin)
            self.topics = dict(ROS2_TOPICS)
        else:
            raise ValueError(f"unknown storage {storage!r}; known: sqlite3, mcap, ros1")
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self._seq = 0

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def _connection(self, topic: str, msgtype: str) -> Any:
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msgtype, typestore=self.typestore)
            self._connections[topic] = conn
        return conn

    def header(self, t_ns: int, frame_id: str) -> Any:
        types = self.typestore.types
        stamp = types["builtin_interfaces/msg/Time"](
            sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
        )
        if self.is_ros1:
            self._seq += 1
            return types["std_msgs/msg/Header"](seq=self._seq, stamp=stamp, frame_id=frame_id)
        return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        conn = self._connection(topic, msg.__msgtype__)
        if self.is_ros1:
            data = self.typestore.serialize_ros1(msg, msg.__msgtype__)
        else:
            data = self.typestore.serialize_cdr(msg, msg.__msgtype__)
        self._writer.write(conn, t_ns, data)

    def image_msg(self, t_ns: int, array: NDArray[Any], encoding: str, frame_id: str) -> Any:
        """A raw sensor_msgs/Image of `array` (HxW or HxWxC), little-endian."""
        arr = np.ascontiguousarray(array)
        h, w = arr.shape[:2]
        step = arr.strides[0]
        data = arr.view(np.uint8).reshape(-1)
        return self.typestore.types["sensor_msgs/msg/Image"](
            header=self.header(t_ns, frame_id),
            height=h,
            width=w,
            encoding=encoding,
            is_bigendian=0,
            step=step,
            data=data,
        )

    def compressed_msg(self, t_ns: int, data: bytes, fmt: str, frame_id: str) -> Any:
        return self.typestore.types["sensor_msgs/msg/CompressedImage"](
            header=self.header(t_ns, frame_id),
            format=fmt,
            data=np.frombuffer(data, dtype=np.uint8),
        )

    def write_color(
        self,
        t_ns: int,
        bgr: NDArray[np.uint8],
        *,
        jpeg_quality: int | None = None,
        encoding: str = "rgb8",
    ) -> None:
        """Colour: raw (`encoding` rgb8 or bgr8) or, with `jpeg_quality`, a jpeg CompressedImage."""
        frame_id = "camera_color_optical_frame"
        if jpeg_quality is None:
            arr = bgr[:, :, ::-1] if encoding == "rgb8" else bgr
            self.write(self.topics["color"], t_ns, self.image_msg(t_ns, arr, encoding, frame_id))
            return
        import cv2

        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if not ok:
            raise ValueError("cannot encode jpeg")
        msg = self.compressed_msg(t_ns, buf.tobytes(), "bgr8; jpeg compressed bgr8", frame_id)
        self.write(self.topics["color_compressed"], t_ns, msg)

    def write_depth(
        self, t_ns: int, depth_mm: NDArray[np.uint16], *, compressed: bool = False
    ) -> None:
        """Aligned depth in millimetres: raw 16UC1, or a compressedDepth png."""
        frame_id = "camera_color_optical_frame"
        if compressed:
            msg = self.compressed_msg(
                t_ns, encode_compressed_depth(depth_mm), "16UC1; compressedDepth png", frame_id
            )
            self.write(self.topics["depth_compressed"], t_ns, msg)
        else:
            self.write(
                self.topics["depth"], t_ns, self.image_msg(t_ns, depth_mm, "16UC1", frame_id)
            )

    def write_camera_info(self, t_ns: int, intrinsics: CameraIntrinsics) -> None:
        i = intrinsics
        k = np.array([i.fx_px, 0, i.cx_px, 0, i.fy_px, i.cy_px, 0, 0, 1], dtype=np.float64)
        p = np.array([i.fx_px, 0, i.cx_px, 0, 0, i.fy_px, i.cy_px, 0, 0, 0, 1, 0], dtype=np.float64)
        r = np.eye(3).reshape(-1)
        types = self.typestore.types
        roi = types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        fields: dict[str, Any] = {
            "header": self.header(t_ns, "camera_color_optical_frame"),
            "height": i.height_px,
            "width": i.width_px,
            "distortion_model": "plumb_bob",
            "binning_x": 0,
            "binning_y": 0,
            "roi": roi,
        }
        names = ("D", "K", "R", "P") if self.is_ros1 else ("d", "k", "r", "p")
        fields.update(zip(names, (np.zeros(5), k, r, p), strict=True))
        self.write(self.topics["camera_info"], t_ns, types["sensor_msgs/msg/CameraInfo"](**fields))

    def write_pose(self, topic: str, t_ns: int, xyz: tuple[float, float, float]) -> None:
        """A geometry_msgs/PoseStamped at `xyz` (metres, mocap world frame), no rotation."""
        types = self.typestore.types
        pose = types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
            orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        msg = types["geometry_msgs/msg/PoseStamped"](header=self.header(t_ns, "world"), pose=pose)
        self.write(topic, t_ns, msg)
