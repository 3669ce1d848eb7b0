"""Frames from a recorded run: ROS 2 bags (sqlite3, mcap) and ROS 1 bags, through rosbags'
AnyReader.

Colour and aligned depth are paired by header stamp within `pair_tolerance_s`; frames
that find no partner are counted (`SourceStats`), never dropped silently. Intrinsics come
from the colour camera_info topic. A librealsense recording (RealSense Viewer) holds depth
unaligned: it is registered to colour from its depth intrinsics and extrinsics
(`cbgraph.sources.registration`). With `ego_topic` configured, each frame carries the
drone's own velocity (`cbgraph.sources.ego`).

Decoding: by default every frame is decoded as it is paired (`Frame`). With `lazy=True`
(the online replay, which skips frames when the loop falls behind) frames come as
`LazyFrame`s holding the undecoded messages; colour and depth are decoded, registered and
checked on the first access of either, once, so a frame never taken costs no decoding.
"""

from __future__ import annotations

import bisect
import threading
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
from cbgraph.sources.config import GroundTruthConfig, SourceConfig
from cbgraph.sources.ego import TWIST_TYPES, EgoVelocity
from cbgraph.sources.errors import BagError, SizeMismatchError, TopicError
from cbgraph.sources.ground_truth import GroundTruth, ground_truth_from_bag, ground_truth_from_csv
from cbgraph.sources.images import decode_color, decode_depth_m
from cbgraph.sources.registration import (
    Registration,
    librealsense_registration,
    register_depth_to_color,
    stream_prefix,
)

__all__ = ["BagSource", "Frame", "LazyFrame", "SourceStats", "open_reader", "resolve_topic"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
# The RealSense Viewer records the depth unit (metres per 16-bit step) as an option topic of
# the depth sensor; librealsense spells the option with a space in older versions and with an
# underscore in newer ones.
DEPTH_UNITS_TOPICS = (
    "/device_0/sensor_0/option/Depth_Units/value",
    "/device_0/sensor_0/option/Depth Units/value",
)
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
    ego_velocity_mps: the drone's own velocity along the camera axis, m/s, positive away
        from the person (`SourceConfig.ego_topic`); None when not configured or too old.
    segment: 0 for the first stretch of the recording, one more after each camera restart
        (stamps that jump back, `SourceConfig.restart_jump_s`).
    """

    t_ns: int
    color: NDArray[np.uint8]
    depth_m: NDArray[np.float32]
    intrinsics: CameraIntrinsics
    depth_t_ns: int
    ego_velocity_mps: float | None = None
    segment: int = 0


class LazyFrame:
    """A paired frame whose colour and depth are decoded on first access, once (thread-safe).

    Same attributes as `Frame`. `decoded` says whether decoding has happened; a decoding
    error (an `InputError`) is raised on every access, decoded once.
    """

    __slots__ = (
        "_decode",
        "_error",
        "_frame",
        "_lock",
        "depth_t_ns",
        "ego_velocity_mps",
        "intrinsics",
        "segment",
        "t_ns",
    )

    def __init__(
        self,
        t_ns: int,
        depth_t_ns: int,
        intrinsics: CameraIntrinsics,
        ego_velocity_mps: float | None,
        decode: Any,
        segment: int = 0,
    ) -> None:
        self.t_ns = t_ns
        self.depth_t_ns = depth_t_ns
        self.intrinsics = intrinsics
        self.ego_velocity_mps = ego_velocity_mps
        self.segment = segment
        self._decode = decode
        self._frame: Frame | None = None
        self._error: InputError | None = None
        self._lock = threading.Lock()

    @property
    def decoded(self) -> bool:
        return self._frame is not None or self._error is not None

    def frame(self) -> Frame:
        """The decoded `Frame` (decoding it now if not yet done)."""
        with self._lock:
            if self._frame is None and self._error is None:
                try:
                    color, depth_m = self._decode()
                except InputError as exc:
                    self._error = exc
                else:
                    self._frame = Frame(
                        self.t_ns,
                        color,
                        depth_m,
                        self.intrinsics,
                        self.depth_t_ns,
                        self.ego_velocity_mps,
                        self.segment,
                    )
                self._decode = None  # the undecoded messages are no longer needed
            if self._error is not None:
                raise self._error
            assert self._frame is not None
            return self._frame

    @property
    def color(self) -> NDArray[np.uint8]:
        return self.frame().color

    @property
    def depth_m(self) -> NDArray[np.float32]:
        return self.frame().depth_m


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
    decoded: int = 0  # frames whose images were decoded (all paired ones unless lazy)
    registered: int = 0  # of those, depth registered to colour (librealsense recordings)
    segments: int = 1  # stretches between camera restarts (stamps that jump back)
    bad_camera_infos: int = 0  # camera_info messages skipped as unusable (named in `notes`)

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
    if path.is_file() and path.suffix != ".bag" and _starts_with(path, b"#ROSBAG"):
        raise BagError(
            f"{path}: a ROS 1 bag, which rosbags reads only under a name ending in .bag; "
            f"rename it to {path.name}.bag"
        )
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        _by_content(reader, path)
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError, IndexError) as exc:
        raise BagError(f"{path}: cannot open bag (truncated or corrupt?): {exc}") from exc
    return reader


def _starts_with(path: Path, magic: bytes) -> bool:
    with open(path, "rb") as handle:
        return handle.read(len(magic)) == magic


def _by_content(reader: Any, path: Path) -> None:
    """Make `reader` read a ROS 2 bag as one whatever its name: AnyReader takes any path
    ending in `.bag` for a ROS 1 file, so a ROS 2 bag directory named `run.bag` failed with
    "Is a directory". A directory holding `metadata.yaml` is a ROS 2 bag."""
    from rosbags.rosbag2 import Reader as Reader2

    if path.is_dir() and (path / "metadata.yaml").is_file() and not reader.is2:
        reader.is2, reader.readers = True, [Reader2(path)]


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

    Use as a context manager; iterate for `Frame`s (`LazyFrame`s with `lazy=True`);
    `stats` counts what happened to every image message (and `ego.stats` to the twists);
    `topics` names the topics used; `registration` is set for a librealsense recording.
    """

    def __init__(
        self, path: Path | str, config: SourceConfig | None = None, *, lazy: bool = False
    ) -> None:
        self.path = Path(path)
        self.config = config or SourceConfig()
        self.lazy = lazy
        self.stats = SourceStats()
        self.ego: EgoVelocity | None = None
        self.ego_topic: str | None = None
        self.registration: Registration | None = None
        self.notes: list[str] = []  # what the source did that a user should hear about
        self._segment = 0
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
            if cfg.ego_topic is not None:
                self.ego_topic = resolve_topic(
                    self._reader,
                    (cfg.ego_topic,),
                    TWIST_TYPES,
                    "ego velocity (geometry_msgs/TwistStamped)",
                    self.path,
                )
            self.depth_scale_m = self._depth_scale_m()
            self._info_stamps, self._infos = self._read_camera_infos()
            self.registration = librealsense_registration(
                self._reader, self.color_topic, self.depth_topic, self._messages, self.path
            )
            if self.ego_topic is not None:
                self.ego = EgoVelocity(
                    (msg for _, msg in self._messages((self.ego_topic,))),
                    cfg.ego_axis,
                    cfg.ego_sign,
                    cfg.ego_max_age_s,
                )
        except BaseException:
            self.close()
            raise

    def ground_truth(self, config: GroundTruthConfig) -> GroundTruth | None:
        """The recording's ground truth: `config.csv` when set, else its two pose topics
        (None when the bag has neither; one without the other is an error naming it)."""
        if config.csv is not None:
            return ground_truth_from_csv(config.csv, config.max_gap_s)
        return ground_truth_from_bag(
            self._reader,
            config.camera_pose_topic,
            config.body_pose_topic,
            config.max_gap_s,
            self.path,
        )

    @property
    def topics(self) -> dict[str, str]:
        out = {
            "color": self.color_topic,
            "depth": self.depth_topic,
            "camera_info": self.camera_info_topic,
        }
        if self.ego_topic is not None:
            out["ego"] = self.ego_topic
        if self.registration is not None:
            out["registration"] = ", ".join(self.registration.source)
        return out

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
        candidates = list(DEPTH_UNITS_TOPICS)
        prefix = stream_prefix(self.depth_topic)
        if prefix is not None:  # the option topics of the depth stream's own sensor
            sensor = prefix.rsplit("/", 1)[0]
            candidates[:0] = [f"{sensor}/option/{n}/value" for n in ("Depth_Units", "Depth Units")]
        for topic in candidates:
            if topic in self._reader.topics:
                for _, msg in self._messages((topic,)):
                    value = float(msg.data)
                    if value > 0:
                        return value
        return self.config.depth_scale_m

    def _read_camera_infos(self) -> tuple[list[int], list[CameraIntrinsics]]:
        stamps: list[int] = []
        infos: list[CameraIntrinsics] = []
        bad: list[str] = []
        for _, msg in self._messages((self.camera_info_topic,)):
            t_ns = stamp_ns(msg.header)
            try:
                intrinsics = intrinsics_from_camera_info(msg)
            except InputError as exc:
                # One unusable copy of a message that repeats every frame: skipped, counted.
                self.stats.bad_camera_infos += 1
                bad.append(f"{t_ns} ns: {exc}")
                continue
            if stamps and t_ns < stamps[-1]:
                continue  # camera_info repeats; an out-of-order copy adds nothing
            stamps.append(t_ns)
            infos.append(intrinsics)
        if not infos:
            detail = f"; every message is unusable, first: {bad[0]}" if bad else " is empty"
            raise TopicError(f"{self.path}: camera_info topic {self.camera_info_topic}{detail}")
        if bad:
            self.notes.append(
                f"{len(bad)} unusable camera_info message(s) on {self.camera_info_topic} "
                f"skipped, first at {bad[0]}"
            )
        return stamps, infos

    def intrinsics_at(self, t_ns: int) -> CameraIntrinsics:
        """The latest camera_info at or before `t_ns` (the first one before it starts)."""
        i = bisect.bisect_right(self._info_stamps, t_ns) - 1
        return self._infos[max(i, 0)]

    def __iter__(self) -> Iterator[Any]:
        tolerance_ns = round(self.config.pair_tolerance_s * 1e9)
        restart_ns = round(self.config.restart_jump_s * 1e9)
        colors: deque[_Pending] = deque()
        depths: deque[_Pending] = deque()
        last = {"color": -1, "depth": -1}
        self._segment = 0
        for topic, msg in self._messages((self.color_topic, self.depth_topic)):
            kind = "color" if topic == self.color_topic else "depth"
            t_ns = stamp_ns(msg.header)
            if kind == "color":
                self.stats.color_messages += 1
            else:
                self.stats.depth_messages += 1
            if t_ns < last[kind] - restart_ns:
                # A camera restart: finish the old segment's pairing, start a new one.
                yield from self._resolve(colors, depths, tolerance_ns, last["depth"], final=True)
                self.stats.unpaired_depth += len(depths)
                depths.clear()
                self.notes.append(
                    f"camera restart: {kind} stamps jump back from {last[kind]} ns to {t_ns} ns; "
                    f"segment {self._segment + 1} starts there"
                )
                self._segment += 1
                self.stats.segments += 1
                last = {"color": -1, "depth": -1}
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
    ) -> Iterator[Any]:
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

    def _frame(self, color: _Pending, depth: _Pending) -> Frame | LazyFrame:
        intrinsics = self.intrinsics_at(color.t_ns)
        ego = self.ego.at(color.t_ns) if self.ego is not None else None
        color_msg, depth_msg = color.msg, depth.msg

        def decode() -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
            return self._decode(color_msg, depth_msg, intrinsics)

        lazy = LazyFrame(color.t_ns, depth.t_ns, intrinsics, ego, decode, self._segment)
        return lazy if self.lazy else lazy.frame()

    def _decode(
        self, color_msg: Any, depth_msg: Any, intrinsics: CameraIntrinsics
    ) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
        """Colour (BGR) and depth aligned to it (metres), checked against the intrinsics."""
        image = decode_color(color_msg)
        depth_m = decode_depth_m(depth_msg, self.depth_scale_m)
        depth_m[depth_m > self.config.max_depth_m] = 0.0
        self.stats.decoded += 1
        h, w = image.shape[:2]
        if self.registration is not None:
            depth_m = self._register(depth_m, intrinsics, (h, w))
        if depth_m.shape != (h, w):
            raise SizeMismatchError(
                f"{self.path}: colour ({self.color_topic}) is {w}x{h} but depth "
                f"({self.depth_topic}) is {depth_m.shape[1]}x{depth_m.shape[0]}; depth must be "
                "aligned to colour and this bag has no registration data for it (record "
                "aligned depth: realsense2_camera align_depth.enable:=true)"
            )
        if (intrinsics.width_px, intrinsics.height_px) != (w, h):
            raise SizeMismatchError(
                f"{self.path}: camera_info ({self.camera_info_topic}) is for "
                f"{intrinsics.width_px}x{intrinsics.height_px} images but colour is {w}x{h}"
            )
        return image, depth_m

    def _register(
        self, depth_m: NDArray[np.float32], color: CameraIntrinsics, shape: tuple[int, int]
    ) -> NDArray[np.float32]:
        reg = self.registration
        assert reg is not None
        d = reg.depth_intrinsics
        if depth_m.shape != (d.height_px, d.width_px):
            raise SizeMismatchError(
                f"{self.path}: depth ({self.depth_topic}) is {depth_m.shape[1]}x"
                f"{depth_m.shape[0]} but its camera_info ({reg.source[0]}) is for "
                f"{d.width_px}x{d.height_px} images"
            )
        registered = register_depth_to_color(
            depth_m, _k_matrix(d), _k_matrix(color), reg.color_T_depth, shape
        )
        self.stats.registered += 1
        return registered.astype(np.float32)


def _k_matrix(i: CameraIntrinsics) -> NDArray[np.float64]:
    return np.array([[i.fx_px, 0.0, i.cx_px], [0.0, i.fy_px, i.cy_px], [0.0, 0.0, 1.0]])
