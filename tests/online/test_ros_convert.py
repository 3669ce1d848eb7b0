"""ROS 2 message conversion with rosbags' Humble types: images in, Range / estimate /
diagnostics out, each serialised to CDR and read back."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from cbgraph.errors import InputError
from cbgraph.online.ros_convert import (
    ESTIMATE_LAYOUT,
    STATUS_CODES,
    RosbagsMessages,
    diagnostics_message,
    estimate_message,
    frame_from_messages,
    range_message,
)
from cbgraph.pipeline.config import Ros2Config
from cbgraph.pipeline.records import LoopOutput
from estimators.records import Estimate

STORE = get_typestore(Stores.ROS2_HUMBLE)
F = RosbagsMessages(STORE)
T_NS = 1_700_000_123_456_789


def roundtrip(msg, typename: str):
    return STORE.deserialize_cdr(STORE.serialize_cdr(msg, typename), typename)


def header(t_ns: int, frame_id: str = "camera_color_optical_frame"):
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return F.make(
        "std_msgs/msg/Header",
        stamp=F.make("builtin_interfaces/msg/Time", sec=sec, nanosec=nsec),
        frame_id=frame_id,
    )


def image(t_ns: int, array: np.ndarray, encoding: str):
    h, w = array.shape[:2]
    data = np.ascontiguousarray(array).view(np.uint8).reshape(-1)
    return F.make(
        "sensor_msgs/msg/Image",
        header=header(t_ns),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=data.size // h,
        data=data,
    )


def camera_info(t_ns: int, w: int, h: int):
    k = np.array([600.0, 0, w / 2, 0, 601.0, h / 2, 0, 0, 1])
    return F.make("sensor_msgs/msg/CameraInfo", header=header(t_ns), width=w, height=h, k=k)


def test_frame_from_ros_messages() -> None:
    rng = np.random.default_rng(3)
    bgr = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    depth_mm = rng.integers(0, 5000, (48, 64), dtype=np.uint16)
    msgs = [
        roundtrip(image(T_NS, bgr, "bgr8"), "sensor_msgs/msg/Image"),
        roundtrip(image(T_NS + 1000, depth_mm, "16UC1"), "sensor_msgs/msg/Image"),
        roundtrip(camera_info(T_NS, 64, 48), "sensor_msgs/msg/CameraInfo"),
    ]
    frame = frame_from_messages(*msgs, depth_scale_m=0.001)
    assert frame.t_ns == T_NS and frame.depth_t_ns == T_NS + 1000
    np.testing.assert_array_equal(frame.color, bgr)
    np.testing.assert_allclose(frame.depth_m, depth_mm.astype(np.float32) * 0.001, rtol=1e-6)
    assert (frame.intrinsics.fx_px, frame.intrinsics.fy_px, frame.intrinsics.cx_px) == (
        600.0,
        601.0,
        32.0,
    )


def test_unaligned_depth_is_refused() -> None:
    color = image(T_NS, np.zeros((48, 64, 3), np.uint8), "bgr8")
    depth = image(T_NS, np.zeros((24, 32), np.uint16), "16UC1")
    with pytest.raises(
        InputError,
        match=r"aligned depth is 32x24 px but colour is 64x48 px \(subscribe to aligned_depth_to_color\)",
    ):
        frame_from_messages(color, depth, camera_info(T_NS, 64, 48))


def output(stale: bool) -> LoopOutput:
    e = Estimate(t_ns=T_NS, distance_m=4.25, rate_mps=-0.5, variance_m2=0.0049, depth_used=True)
    return LoopOutput(
        e, T_NS + 40_000_000, 40_000_000, stale=stale, reason="no_frames" if stale else ""
    )


def test_range_message_fresh_and_stale() -> None:
    cfg = Ros2Config()
    fresh = roundtrip(range_message(F, output(False), cfg, "cam"), "sensor_msgs/msg/Range")
    assert fresh.range == pytest.approx(4.25)
    assert (fresh.header.stamp.sec, fresh.header.stamp.nanosec) == divmod(T_NS, 1_000_000_000)
    assert fresh.header.frame_id == "cam" and fresh.radiation_type == 1
    assert fresh.min_range == pytest.approx(0.26) and fresh.max_range == pytest.approx(20.0)
    stale = range_message(F, output(True), cfg, "cam")
    assert math.isnan(stale.range)  # a held value is never published as a reading


def test_estimate_message_carries_the_held_value_flagged() -> None:
    msg = roundtrip(estimate_message(F, output(True)), "std_msgs/msg/Float64MultiArray")
    assert msg.layout.dim[0].label == ",".join(ESTIMATE_LAYOUT)
    assert msg.data.tolist()[:5] == pytest.approx([4.25, 0.0049, -0.5, 0.04, 1.0])
    assert math.isnan(msg.data[5])  # an estimate without the loop's verdict
    coasting = dataclasses.replace(
        output(True), estimate=dataclasses.replace(output(True).estimate, status="coasting")
    )
    assert estimate_message(F, coasting).data[5] == 1.0
    assert STATUS_CODES == {"tracking": 0.0, "coasting": 1.0, "lost": 2.0}


def test_diagnostics_message() -> None:
    summary = {
        "rate_hz": 14.5,
        "frames": 120,
        "skipped": 7,
        "counters": {"frames": 120, "fresh": 118, "stale": 2, "network_error": 1},
        "estimator": {"depth_gated": 3},
        "telemetry": {"stages": {"network": {"p50_ms": 61.25, "p99_ms": 80.5, "max_ms": 95.0}}},
    }
    msg = diagnostics_message(F, summary, T_NS, hardware_id="cam", last_output=output(True))
    msg = roundtrip(msg, "diagnostic_msgs/msg/DiagnosticArray")
    (status,) = msg.status
    assert (
        status.level == 1 and status.message == "stale: no_frames" and status.hardware_id == "cam"
    )
    values = {kv.key: kv.value for kv in status.values}
    assert values == {
        "rate_hz": "14.500",
        "frames": "120",
        "skipped": "7",
        "gate_rejections": "3",
        "fresh": "118",
        "network_error": "1",
        "stale": "2",
        "network_p50_ms": "61.250",
        "network_p99_ms": "80.500",
        "network_max_ms": "95.000",
    }
    ok = diagnostics_message(F, summary, T_NS, last_output=output(False))
    assert ok.status[0].level == 0 and ok.status[0].message == "fresh"
    none = diagnostics_message(F, summary, T_NS)
    assert none.status[0].level == 2


def test_factory_names_unknown_fields() -> None:
    with pytest.raises(ValueError, match="sensor_msgs/msg/Range has no field 'variance'"):
        F.make("sensor_msgs/msg/Range", variance=1.0)
