"""ROS 2 message conversion for the node, as pure functions (tested with rosbags' types).

In: `sensor_msgs/Image` colour + aligned depth + `sensor_msgs/CameraInfo` -> a
`cbgraph.sources.bag.Frame`. Out: an `LoopOutput` -> `sensor_msgs/Range` (NaN range while
stale, REP 117's "no valid reading") and `std_msgs/Float64MultiArray` [distance_m,
variance_m2, rate_mps, age_s, stale, status, identity] (always the held value, flagged;
status 0 tracking, 1 coasting, 2 lost, NaN without one, as `STATUS_CODES`; identity 0 none,
1 unconfirmed, 2 confirmed, NaN for a front end without one, as `IDENTITY_CODES`); the
loop's summary -> `diagnostic_msgs/DiagnosticArray`. In: `std_msgs/Bool` on the confirm
topic -> the operator's answer about the captured target (`apply_confirmation`).

Messages are built through a `MessageFactory`, so the same code makes rosbags' dataclasses
(tests, bags) and rclpy's classes (the node).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from cbgraph.pipeline.config import Ros2Config
from cbgraph.pipeline.records import LoopOutput
from estimators.records import STATUSES

__all__ = [
    "ESTIMATE_LAYOUT",
    "IDENTITY_CODES",
    "MessageFactory",
    "RclpyMessages",
    "RosbagsMessages",
    "apply_confirmation",
    "diagnostics_message",
    "estimate_message",
    "frame_from_messages",
    "range_message",
]

ESTIMATE_LAYOUT: tuple[str, ...] = (
    "distance_m",
    "variance_m2",
    "rate_mps",
    "age_s",
    "stale",
    "status",
    "identity",
)
# The estimate's status as a number in the Float64MultiArray (its position in STATUSES).
STATUS_CODES: dict[str, float] = {status: float(i) for i, status in enumerate(STATUSES)}
# The target identity's state as a number (cbgraph.frontend.identity.IdentityState).
IDENTITY_CODES: dict[str, float] = {"none": 0.0, "unconfirmed": 1.0, "confirmed": 2.0}

# diagnostic_msgs/DiagnosticStatus levels (bytes in ROS 2).
OK, WARN, ERROR = 0, 1, 2


class MessageFactory(Protocol):
    """Builds messages of one ROS 2 binding."""

    def make(self, typename: str, **fields: Any) -> Any:
        """A message of `typename` (e.g. `sensor_msgs/msg/Range`) with `fields` set."""
        ...

    def float64_array(self, values: Sequence[float]) -> Any:
        """A `float64[]` field value."""
        ...

    def byte(self, value: int) -> Any:
        """A `byte` field value."""
        ...


class RosbagsMessages:
    """rosbags dataclasses from a typestore (`get_typestore(Stores.ROS2_HUMBLE)`).

    rosbags needs every field; unset ones get their zero value.
    """

    def __init__(self, typestore: Any) -> None:
        self.typestore = typestore

    def _default(self, spec: Any) -> Any:
        from rosbags.interfaces import Nodetype

        kind, detail = spec
        if kind == Nodetype.BASE:
            name = detail[0]
            if name == "string":
                return ""
            if name == "bool":
                return False
            return 0.0 if name.startswith("float") else 0
        if kind == Nodetype.NAME:
            return self.make(detail)
        if kind == Nodetype.ARRAY:
            (sub_kind, sub), length = detail
            if sub_kind == Nodetype.BASE and sub[0] != "string":
                return np.zeros(length, dtype=_NUMPY.get(sub[0], np.float64))
            return [self._default((sub_kind, sub)) for _ in range(length)]
        if kind == Nodetype.SEQUENCE:
            (sub_kind, sub), _ = detail
            if sub_kind == Nodetype.BASE and sub[0] != "string":
                return np.zeros(0, dtype=_NUMPY.get(sub[0], np.float64))
            return []
        raise ValueError(f"no default for field spec {spec!r}")

    def make(self, typename: str, **fields: Any) -> Any:
        cls = self.typestore.types[typename]
        _, defs = self.typestore.fielddefs[typename]
        names = {name for name, _ in defs}
        unknown = sorted(set(fields) - names)
        if unknown:
            raise ValueError(
                f"{typename} has no field {unknown[0]!r}; fields: {', '.join(sorted(names))}"
            )
        values = {
            name: fields[name] if name in fields else self._default(spec) for name, spec in defs
        }
        return cls(**values)

    def float64_array(self, values: Sequence[float]) -> Any:
        return np.asarray(values, dtype=np.float64)

    def byte(self, value: int) -> Any:
        return int(value)


_NUMPY: dict[str, Any] = {
    "float64": np.float64,
    "float32": np.float32,
    "uint8": np.uint8,
    "int8": np.int8,
    "uint16": np.uint16,
    "int16": np.int16,
    "uint32": np.uint32,
    "int32": np.int32,
    "uint64": np.uint64,
    "int64": np.int64,
    "byte": np.uint8,
    "char": np.uint8,
}


class RclpyMessages:
    """rclpy's generated classes (imported on first use; needs a sourced ROS 2)."""

    def make(self, typename: str, **fields: Any) -> Any:
        import importlib

        package, _, name = typename.split("/")
        cls = getattr(importlib.import_module(f"{package}.msg"), name)
        return cls(**fields)

    def float64_array(self, values: Sequence[float]) -> Any:
        return [float(v) for v in values]  # rclpy accepts a list or array('d'), not ndarray

    def byte(self, value: int) -> Any:
        return bytes([value])  # rclpy's `byte` fields are length-1 bytes


def _time(factory: MessageFactory, t_ns: int) -> Any:
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return factory.make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def _header(factory: MessageFactory, t_ns: int, frame_id: str) -> Any:
    return factory.make("std_msgs/msg/Header", stamp=_time(factory, t_ns), frame_id=frame_id)


def frame_from_messages(
    color: Any, depth: Any, camera_info: Any, *, depth_scale_m: float = 0.001
) -> Any:
    """A `Frame` from one synchronised colour, aligned depth and camera_info.

    Raises:
        InputError: an undecodable image, depth of another size than colour, or unusable
            intrinsics (the loop counts it as a corrupt frame).
    """
    from cbgraph.errors import InputError
    from cbgraph.sources.bag import Frame
    from cbgraph.sources.camera_info import intrinsics_from_camera_info, stamp_ns
    from cbgraph.sources.images import decode_color, decode_depth_m

    color_bgr = decode_color(color)
    depth_m = decode_depth_m(depth, depth_scale_m)
    if depth_m.shape != color_bgr.shape[:2]:
        raise InputError(
            f"aligned depth is {depth_m.shape[1]}x{depth_m.shape[0]} px but colour is "
            f"{color_bgr.shape[1]}x{color_bgr.shape[0]} px (subscribe to aligned_depth_to_color)"
        )
    intrinsics = intrinsics_from_camera_info(camera_info)
    return Frame(
        t_ns=stamp_ns(color.header),
        color=color_bgr,
        depth_m=depth_m,
        intrinsics=intrinsics,
        depth_t_ns=stamp_ns(depth.header),
    )


def range_message(
    factory: MessageFactory, output: LoopOutput, config: Ros2Config, frame_id: str
) -> Any:
    """`sensor_msgs/Range` stamped with the estimate's frame; range NaN when stale or
    uninitialised, so no consumer takes a held value for a reading."""
    e = output.estimate
    usable = not output.stale and e.initialized and math.isfinite(e.distance_m)
    return factory.make(
        "sensor_msgs/msg/Range",
        header=_header(factory, e.t_ns, frame_id),
        radiation_type=1,  # INFRARED: the D4xx's active IR stereo
        field_of_view=float(config.field_of_view_rad),
        min_range=float(config.min_range_m),
        max_range=float(config.max_range_m),
        range=float(e.distance_m) if usable else math.nan,
    )


def estimate_message(factory: MessageFactory, output: LoopOutput) -> Any:
    """`std_msgs/Float64MultiArray` with `ESTIMATE_LAYOUT` (labelled in its layout)."""
    e = output.estimate
    dim = factory.make(
        "std_msgs/msg/MultiArrayDimension",
        label=",".join(ESTIMATE_LAYOUT),
        size=len(ESTIMATE_LAYOUT),
        stride=len(ESTIMATE_LAYOUT),
    )
    layout = factory.make("std_msgs/msg/MultiArrayLayout", dim=[dim], data_offset=0)
    values = (
        e.distance_m,
        e.variance_m2,
        e.rate_mps,
        output.age_s,
        1.0 if output.stale else 0.0,
        STATUS_CODES.get(e.status, math.nan),
        IDENTITY_CODES.get(output.identity, math.nan),
    )
    return factory.make(
        "std_msgs/msg/Float64MultiArray", layout=layout, data=factory.float64_array(values)
    )


class Confirmable(Protocol):
    """A front end that takes the operator's answer (`CameraFrontEnd`)."""

    def request_confirmation(self, confirm: bool) -> None: ...


def apply_confirmation(front_end: Any, message: Any) -> bool:
    """A `std_msgs/Bool` from the confirm topic: True confirms the captured target, False
    rejects it (the front end captures someone else). Returns whether the front end takes
    answers at all (the simulation's does not; the message is then ignored)."""
    request = getattr(front_end, "request_confirmation", None)
    if request is None:
        return False
    request(bool(message.data))
    return True


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3f}"
    return str(value)


def diagnostics_message(
    factory: MessageFactory,
    summary: Mapping[str, Any],
    t_ns: int,
    *,
    name: str = "cbgraph: online distance",
    hardware_id: str = "",
    last_output: LoopOutput | None = None,
) -> Any:
    """`diagnostic_msgs/DiagnosticArray` with one status from `FrameLoop.summary()`.

    Level: OK while the last output is fresh, WARN when it is stale, ERROR when there has
    been no output at all. Values: rate, frames, skipped, fresh/stale counts, every fault
    counter, the estimator's gate rejections, and p50 / p99 / max per stage (ms).
    """
    counters = dict(summary.get("counters", {}))
    stages = summary.get("telemetry", {}).get("stages", {})
    if last_output is None:
        level, message = ERROR, "no output yet"
    elif last_output.stale:
        level, message = WARN, f"stale: {last_output.reason}"
    else:
        level, message = OK, "fresh"
    pairs: list[tuple[str, Any]] = [
        ("rate_hz", float(summary.get("rate_hz", math.nan))),
        ("frames", int(summary.get("frames", 0))),
        ("skipped", int(summary.get("skipped", 0))),
        ("gate_rejections", int(summary.get("estimator", {}).get("depth_gated", 0))),
    ]
    if last_output is not None and last_output.identity:
        pairs.append(("identity", last_output.identity))
    pairs += [(key, counters[key]) for key in sorted(counters) if key != "frames"]
    for stage, s in stages.items():
        pairs += [
            (f"{stage}_p50_ms", s["p50_ms"]),
            (f"{stage}_p99_ms", s["p99_ms"]),
            (f"{stage}_max_ms", s["max_ms"]),
        ]
    values = [factory.make("diagnostic_msgs/msg/KeyValue", key=k, value=_fmt(v)) for k, v in pairs]
    status = factory.make(
        "diagnostic_msgs/msg/DiagnosticStatus",
        level=factory.byte(level),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=values,
    )
    return factory.make(
        "diagnostic_msgs/msg/DiagnosticArray", header=_header(factory, t_ns, ""), status=[status]
    )
