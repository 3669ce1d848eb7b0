"""Frames from a recorded run: ROS 2 bags (sqlite3, mcap) and ROS 1 bags, through rosbags'
AnyReader.

Colour and aligned depth are paired by header stamp within `pair_tolerance_s`; frames
that find no partner are counted (`SourceStats`), never dropped silently. Intrinsics come
from the colour camera_info topic.
"""

from __future__ import annotations

import bisect
from collections import deque
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.errors import InputError
from cbgraph.sources.camera_info import intrinsics_from_camera_info, stamp_ns
from cbgraph.sources.config import SourceConfig
from cbgraph.sources.errors import BagError, TopicError
from cbgraph.sources.images import decode_color, decode_depth_m

__all__ = ["BagSource", "Frame", "SourceStats", "open_reader", "resolve_topic"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
# The RealSense Viewer records the depth unit (metres per 16-bit step) as an option topic.
DEPTH_UNITS_TOPIC = "/device_0/sensor_0/option/Depth Units/value"
# Colour frames waiting for a depth partner before the oldest is resolved regardless.
_MAX_PENDING = 64


@dataclass(frozen=True)
class Frame:
    """One paired colour + aligned depth frame.

    t_ns: the colour header stamp, nanoseconds.
    color: HxWx3 uint8, BGR.
    depth_m: HxW float32, metres, aligned to `color`; 0 = invalid.
    intrinsics: of the colour image (and so of the aligned depth).
    depth_t_ns: the depth header stamp, nanoseconds.
    """

    t_ns: int
    color: NDArray[np.uint8]
    depth_m: NDArray[np.float32]
    intrinsics: CameraIntrinsics
    depth_t_ns: int


@dataclass
class SourceStats:
    """What the source did with the bag's image messages (every message lands in one count)."""

    color_messages: int = 0
    depth_messages: int = 0
    paired: int = 0
    unpaired_color: int = 0
    unpaired_depth: int = 0
    out_of_order_color: int = 0
    out_of_order_depth: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def open_reader(path: Path) -> Any:
    """An opened rosbags AnyReader on `path` (a ROS 2 bag directory or a ROS 1 `.bag`).

    Raises `BagError` naming the path for a missing, truncated or corrupt bag.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError, IndexError) as exc:
        raise BagError(f"{path}: cannot open bag (truncated or corrupt?): {exc}") from exc
    return reader


def _topic_listing(reader: Any) -> str:
    return ", ".join(f"{name} [{info.msgtype}]" for name, info in sorted(reader.topics.items()))


def resolve_topic(
    reader: Any, candidates: tuple[str, ...], types: tuple[str, ...], what: str, path: Path
) -> str:
    """The first of `candidates` present in the bag with a message type in `types`.

    Raises `TopicError` listing the bag's topics when none is present.
    """
    topics = reader.topics
    for name in candidates:
        if name in topics:
            msgtype = topics[name].msgtype
            if msgtype not in types:
                raise TopicError(
                    f"{path}: {what} topic {name} has type {msgtype}, expected {' or '.join(types)}"
                )
            return name
    raise TopicError(
        f"{path}: no {what} topic; looked for {', '.join(candidates)}; "
        f"the bag has: {_topic_listing(reader) or 'no topics'}"
    )


class _Pending:
    """A message waiting for its partner: its header stamp and the undecoded message."""

    __slots__ = ("msg", "t_ns")

    def __init__(self, t_ns: int, msg: Any) -> None:
        self.t_ns = t_ns
        self.msg = msg


class BagSource:
    """Paired frames from one bag, in colour-stamp order.

    Use as a context manager; iterate for `Frame`s; `stats` counts what happened to every
    image message; `topics` names the topics used.
    """

    def __init__(self, path: Path | str, config: SourceConfig | None = None) -> None:
        self.path = Path(path)
        self.config = config or SourceConfig()
        self.stats = SourceStats()
        self._reader = open_reader(self.path)
        try:
            cfg = self.config
            self.color_topic = resolve_topic(
                self._reader, cfg.color_topics, IMAGE_TYPES, "colour image", self.path
            )
            self.depth_topic = resolve_topic(
                self._reader, cfg.depth_topics, IMAGE_TYPES, "aligned depth image", self.path
            )
            self.camera_info_topic = resolve_topic(
                self._reader,
                cfg.camera_info_topics,
                (CAMERA_INFO_TYPE,),
                "camera_info",
                self.path,
            )
            self.depth_scale_m = self._depth_scale_m()
            self._info_stamps, self._infos = self._read_camera_infos()
        except BaseException:
            self.close()
            raise

    @property
    def reader(self) -> Any:
        """The open rosbags AnyReader (ground truth reads its pose topics through it)."""
        return self._reader

    @property
    def topics(self) -> dict[str, str]:
        return {
            "color": self.color_topic,
            "depth": self.depth_topic,
            "camera_info": self.camera_info_topic,
        }

    def message_count(self, topic: str) -> int:
        return int(self._reader.topics[topic].msgcount)

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __enter__(self) -> BagSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _messages(self, topics: tuple[str, ...]) -> Iterator[tuple[str, Any]]:
        from rosbags.highlevel import AnyReaderError

        reader = self._reader
        connections = [c for c in reader.connections if c.topic in topics]
        try:
            for connection, _, raw in reader.messages(connections=connections):
                yield connection.topic, reader.deserialize(raw, connection.msgtype)
        except (AnyReaderError, OSError, ValueError, KeyError, IndexError, AssertionError) as exc:
            raise BagError(
                f"{self.path}: cannot read messages (truncated or corrupt?): {exc}"
            ) from exc

    def _depth_scale_m(self) -> float:
        if DEPTH_UNITS_TOPIC in self._reader.topics:
            for _, msg in self._messages((DEPTH_UNITS_TOPIC,)):
                value = float(msg.data)
                if value > 0:
                    return value
        return self.config.depth_scale_m

    def _read_camera_infos(self) -> tuple[list[int], list[CameraIntrinsics]]:
        stamps: list[int] = []
        infos: list[CameraIntrinsics] = []
        for _, msg in self._messages((self.camera_info_topic,)):
            t_ns = stamp_ns(msg.header)
            intrinsics = intrinsics_from_camera_info(msg)
            if stamps and t_ns < stamps[-1]:
                continue  # camera_info repeats; an out-of-order copy adds nothing
            stamps.append(t_ns)
            infos.append(intrinsics)
        if not infos:
            raise TopicError(f"{self.path}: camera_info topic {self.camera_info_topic} is empty")
        return stamps, infos

    def intrinsics_at(self, t_ns: int) -> CameraIntrinsics:
        """The latest camera_info at or before `t_ns` (the first one before it starts)."""
        i = bisect.bisect_right(self._info_stamps, t_ns) - 1
        return self._infos[max(i, 0)]

    def __iter__(self) -> Iterator[Frame]:
        tolerance_ns = round(self.config.pair_tolerance_s * 1e9)
        colors: deque[_Pending] = deque()
        depths: deque[_Pending] = deque()
        last = {"color": -1, "depth": -1}
        for topic, msg in self._messages((self.color_topic, self.depth_topic)):
            kind = "color" if topic == self.color_topic else "depth"
            t_ns = stamp_ns(msg.header)
            if kind == "color":
                self.stats.color_messages += 1
            else:
                self.stats.depth_messages += 1
            if t_ns <= last[kind]:
                if kind == "color":
                    self.stats.out_of_order_color += 1
                else:
                    self.stats.out_of_order_depth += 1
                continue
            last[kind] = t_ns
            (colors if kind == "color" else depths).append(_Pending(t_ns, msg))
            yield from self._resolve(colors, depths, tolerance_ns, last["depth"], final=False)
        yield from self._resolve(colors, depths, tolerance_ns, last["depth"], final=True)
        self.stats.unpaired_depth += len(depths)
        depths.clear()

    def _resolve(
        self,
        colors: deque[_Pending],
        depths: deque[_Pending],
        tolerance_ns: int,
        newest_depth_ns: int,
        *,
        final: bool,
    ) -> Iterator[Frame]:
        """Pair the oldest colour frames whose partner can no longer improve."""
        while colors:
            color = colors[0]
            # A later depth message could still be the nearer partner: wait for it.
            if (
                not final
                and newest_depth_ns < color.t_ns + tolerance_ns
                and len(colors) < _MAX_PENDING
            ):
                return
            # Depth older than this colour's window can pair with no later colour either.
            while depths and depths[0].t_ns < color.t_ns - tolerance_ns:
                depths.popleft()
                self.stats.unpaired_depth += 1
            best: _Pending | None = None
            for depth in depths:
                if depth.t_ns > color.t_ns + tolerance_ns:
                    break
                if best is None or abs(depth.t_ns - color.t_ns) < abs(best.t_ns - color.t_ns):
                    best = depth
            colors.popleft()
            if best is None:
                self.stats.unpaired_color += 1
                continue
            # Depth messages before the chosen one lose their only chance (stamps increase).
            while depths[0] is not best:
                depths.popleft()
                self.stats.unpaired_depth += 1
            depths.popleft()
            self.stats.paired += 1
            yield self._frame(color, best)

    def _frame(self, color: _Pending, depth: _Pending) -> Frame:
        image = decode_color(color.msg)
        depth_m = decode_depth_m(depth.msg, self.depth_scale_m)
        depth_m[depth_m > self.config.max_depth_m] = 0.0
        intrinsics = self.intrinsics_at(color.t_ns)
        h, w = image.shape[:2]
        if depth_m.shape != (h, w):
            raise InputError(
                f"{self.path}: colour ({self.color_topic}) is {w}x{h} but depth "
                f"({self.depth_topic}) is {depth_m.shape[1]}x{depth_m.shape[0]}; depth must be "
                "aligned to colour and this bag has no registration data for it (record "
                "aligned depth: realsense2_camera align_depth.enable:=true)"
            )
        if (intrinsics.width_px, intrinsics.height_px) != (w, h):
            raise InputError(
                f"{self.path}: camera_info ({self.camera_info_topic}) is for "
                f"{intrinsics.width_px}x{intrinsics.height_px} images but colour is {w}x{h}"
            )
        return Frame(color.t_ns, image, depth_m, intrinsics, depth.t_ns)
