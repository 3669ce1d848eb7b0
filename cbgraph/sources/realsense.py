"""A live Intel RealSense (D435/D435i) through pyrealsense2, imported only when used.

Colour (bgr8) and depth (z16) at the configured profile; depth aligned to colour with
`rs.align(rs.stream.color)`; intrinsics and the depth unit read from the device. Frames are
`cbgraph.sources.bag.Frame` records, the same the bag replay yields, so one front end
serves both.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from cbgraph.camera import CameraIntrinsics
from cbgraph.clock import Clock
from cbgraph.sources.config import RealSenseConfig
from cbgraph.sources.errors import DependencyMissingError, SourceError
from cbgraph.sources.feed import Arrival

__all__ = ["INSTALL_HINT", "RealSenseSource", "import_pyrealsense2"]

INSTALL_HINT = (
    "live RealSense needs pyrealsense2 and the system's libusb-1.0: "
    "`pip install pyrealsense2` (or `pip install 'cbgraph[realsense]'`) and "
    "`apt-get install libusb-1.0-0`"
)


def import_pyrealsense2() -> Any:
    """The `pyrealsense2` module, or `DependencyMissingError` saying how to install it."""
    try:
        import pyrealsense2 as rs
    except (ImportError, OSError) as exc:  # OSError: libusb-1.0.so.0 missing
        raise DependencyMissingError(f"{INSTALL_HINT} (import failed: {exc})") from exc
    return rs


class RealSenseSource:
    """Yields aligned colour + depth `Frame`s from the first (or the named) device.

    Stamps: the colour frame's device timestamp (milliseconds) as integer nanoseconds; in
    the global or system time domain it is host time, so the capture time on the loop's
    clock is `now - (wall now - stamp)`; otherwise the frame's arrival is the capture time.

    Counters: `timeouts` (waits that returned nothing), `incomplete` (a frameset without
    colour or depth after alignment).
    """

    def __init__(self, config: RealSenseConfig, clock: Clock) -> None:
        self.config = config
        self.clock = clock
        self.rs = import_pyrealsense2()
        self.intrinsics: CameraIntrinsics | None = None
        self.depth_scale_m: float | None = None
        self.timeouts = 0
        self.incomplete = 0
        self._pipeline: Any = None
        self._stop = threading.Event()

    def _start(self) -> Any:
        rs, cfg = self.rs, self.config
        pipeline = rs.pipeline()
        rs_config = rs.config()
        if cfg.serial:
            rs_config.enable_device(cfg.serial)
        rs_config.enable_stream(
            rs.stream.color, cfg.width_px, cfg.height_px, rs.format.bgr8, cfg.fps
        )
        rs_config.enable_stream(
            rs.stream.depth, cfg.width_px, cfg.height_px, rs.format.z16, cfg.fps
        )
        try:
            profile = pipeline.start(rs_config)
        except RuntimeError as exc:
            raise SourceError(
                f"cannot start the RealSense ({cfg.width_px}x{cfg.height_px} @ {cfg.fps} Hz"
                f"{', serial ' + cfg.serial if cfg.serial else ''}): {exc}"
            ) from exc
        self.depth_scale_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
        intr = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = CameraIntrinsics(
            int(intr.width),
            int(intr.height),
            float(intr.fx),
            float(intr.fy),
            float(intr.ppx),
            float(intr.ppy),
        )
        self._pipeline = pipeline
        return rs.align(rs.stream.color)

    def _capture_ns(self, t_ns: int, domain: Any) -> int:
        now = self.clock.now_ns()
        host_domains = (self.rs.timestamp_domain.global_time, self.rs.timestamp_domain.system_time)
        if domain in host_domains:
            return now - max(0, time.time_ns() - t_ns)
        return now

    def __iter__(self) -> Iterator[Arrival]:
        from cbgraph.sources.bag import Frame

        align = self._start()
        assert self.intrinsics is not None and self.depth_scale_m is not None
        try:
            while not self._stop.is_set():
                ok, frames = self._pipeline.try_wait_for_frames(self.config.wait_timeout_ms)
                if not ok:
                    self.timeouts += 1
                    continue
                aligned = align.process(frames)
                color = aligned.get_color_frame()
                depth = aligned.get_depth_frame()
                if not color or not depth:
                    self.incomplete += 1
                    continue
                t_ns = round(float(color.get_timestamp()) * 1e6)
                capture_ns = self._capture_ns(t_ns, color.get_frame_timestamp_domain())
                # Copy out of librealsense's frame pool: holding its buffers starves it.
                color_bgr = np.array(np.asanyarray(color.get_data()), dtype=np.uint8, copy=True)
                depth_m = np.asanyarray(depth.get_data()).astype(np.float32) * np.float32(
                    self.depth_scale_m
                )
                frame = Frame(
                    t_ns=t_ns,
                    color=color_bgr,
                    depth_m=depth_m,
                    intrinsics=self.intrinsics,
                    depth_t_ns=round(float(depth.get_timestamp()) * 1e6),
                )
                yield Arrival(frame=frame, t_ns=t_ns, capture_ns=capture_ns)
        finally:
            self._pipeline.stop()
            self._pipeline = None

    def request_stop(self) -> None:
        """Stop after the current wait (at most `wait_timeout_ms`); the pipeline is then
        stopped by the generator itself, on the thread that started it."""
        self._stop.set()
