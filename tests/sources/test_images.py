"""Image decoding: every supported encoding against hand-made arrays, and the errors."""

from __future__ import annotations

import struct
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbgraph.sources.errors import EncodingError
from cbgraph.sources.images import decode_color, decode_depth_m, encode_compressed_depth


def raw(
    array: np.ndarray, encoding: str, *, pad: int = 0, bigendian: bool = False
) -> SimpleNamespace:
    """A duck-typed sensor_msgs/Image (rosbags messages are plain attribute records)."""
    arr = np.ascontiguousarray(array)
    if bigendian:
        arr = arr.astype(arr.dtype.newbyteorder(">"))
    h = arr.shape[0]
    rows = arr.view(np.uint8).reshape(h, -1)
    step = rows.shape[1] + pad
    data = np.zeros((h, step), np.uint8)
    data[:, : rows.shape[1]] = rows
    return SimpleNamespace(
        height=h,
        width=arr.shape[1],
        encoding=encoding,
        is_bigendian=int(bigendian),
        step=step,
        data=data.reshape(-1),
    )


def compressed(data: bytes, fmt: str) -> SimpleNamespace:
    return SimpleNamespace(format=fmt, data=np.frombuffer(data, np.uint8))


RNG = np.random.default_rng(7)
BGR = RNG.integers(0, 256, (4, 5, 3), dtype=np.uint8)


def test_bgr8_and_rgb8_give_bgr() -> None:
    assert np.array_equal(decode_color(raw(BGR, "bgr8")), BGR)
    assert np.array_equal(decode_color(raw(BGR[:, :, ::-1], "rgb8")), BGR)


def test_row_padding_is_skipped() -> None:
    assert np.array_equal(decode_color(raw(BGR, "bgr8", pad=7)), BGR)


def test_alpha_and_mono() -> None:
    bgra = np.concatenate([BGR, np.full((4, 5, 1), 9, np.uint8)], axis=2)
    assert np.array_equal(decode_color(raw(bgra, "bgra8")), BGR)
    rgba = np.concatenate([BGR[:, :, ::-1], np.full((4, 5, 1), 9, np.uint8)], axis=2)
    assert np.array_equal(decode_color(raw(rgba, "rgba8")), BGR)
    mono = BGR[:, :, 0]
    out = decode_color(raw(mono, "mono8"))
    assert out.shape == (4, 5, 3) and np.array_equal(out[:, :, 2], mono)


def test_png_colour_is_lossless() -> None:
    ok, buf = cv2.imencode(".png", BGR)
    assert ok
    assert np.array_equal(decode_color(compressed(buf.tobytes(), "png")), BGR)


def test_jpeg_colour_is_close() -> None:
    smooth = np.tile(np.linspace(0, 255, 64, dtype=np.uint8)[None, :, None], (48, 1, 3))
    ok, buf = cv2.imencode(".jpg", smooth, [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert ok
    out = decode_color(compressed(buf.tobytes(), "bgr8; jpeg compressed bgr8"))
    assert out.shape == smooth.shape
    assert np.abs(out.astype(int) - smooth).max() <= 4


def test_16uc1_is_scaled_to_metres() -> None:
    mm = np.array([[0, 1000], [2500, 65535]], np.uint16)
    out = decode_depth_m(raw(mm, "16UC1"), 0.001)
    assert out.dtype == np.float32
    assert np.allclose(out, [[0.0, 1.0], [2.5, 65.535]])


def test_big_endian_16uc1() -> None:
    mm = np.array([[1, 258]], np.uint16)
    assert np.allclose(decode_depth_m(raw(mm, "16UC1", bigendian=True), 0.001), [[0.001, 0.258]])


def test_32fc1_non_finite_becomes_invalid() -> None:
    m = np.array([[1.5, np.nan], [np.inf, -2.0]], np.float32)
    assert np.array_equal(
        decode_depth_m(raw(m, "32FC1")), np.array([[1.5, 0.0], [0.0, 0.0]], np.float32)
    )


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(0, 65535), min_size=6, max_size=6))
def test_compressed_depth_16uc1_round_trip(values: list[int]) -> None:
    mm = np.array(values, np.uint16).reshape(2, 3)
    msg = compressed(encode_compressed_depth(mm), "16UC1; compressedDepth png")
    assert np.array_equal(decode_depth_m(msg, 0.001), mm.astype(np.float32) * np.float32(0.001))


def test_compressed_depth_32fc1_inverse_depth() -> None:
    # The codec's quantisation: q = A / d + B, stored as uint16; here A = 1000, B = 10 (by
    # hand): d = 2 m -> q = 510, d = 4 m -> q = 260; q = 0 marks no reading.
    q = np.array([[510, 260, 0]], np.uint16)
    ok, png = cv2.imencode(".png", q)
    assert ok
    data = struct.pack("<iff", 0, 1000.0, 10.0) + png.tobytes()
    out = decode_depth_m(compressed(data, "32FC1; compressedDepth"))
    assert np.allclose(out, [[2.0, 4.0, 0.0]])


def test_unsupported_colour_encoding() -> None:
    with pytest.raises(
        EncodingError, match=r"unsupported colour encoding 'yuv422'; supported: bgr8, rgb8"
    ):
        decode_color(raw(np.zeros((2, 2, 2), np.uint8), "yuv422"))


def test_unsupported_depth_encoding() -> None:
    with pytest.raises(
        EncodingError, match=r"unsupported depth encoding '8UC1'; supported: 16UC1, mono16, 32FC1"
    ):
        decode_depth_m(raw(np.zeros((2, 2), np.uint8), "8UC1"))


def test_rvl_compressed_depth_is_refused() -> None:
    with pytest.raises(
        EncodingError, match=r"unsupported compressedDepth format '16UC1; compressedDepth rvl'"
    ):
        decode_depth_m(compressed(b"\0" * 40, "16UC1; compressedDepth rvl"))


def test_short_data() -> None:
    msg = raw(BGR, "bgr8")
    msg.data = msg.data[:-1]
    with pytest.raises(
        EncodingError, match=r"image data too short for 5x4 bgr8: 59 bytes, step 15"
    ):
        decode_color(msg)


def test_garbage_jpeg() -> None:
    with pytest.raises(
        EncodingError, match=r"cannot decode compressed colour image \(format 'jpeg'\)"
    ):
        decode_color(compressed(b"not a jpeg at all", "jpeg"))
