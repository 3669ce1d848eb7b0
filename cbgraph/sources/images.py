"""Decode `sensor_msgs/Image` and `sensor_msgs/CompressedImage` messages into arrays.

Colour comes out as HxWx3 uint8 BGR (OpenCV's order, what the front end takes); depth as
HxW float32 metres with 0 marking an invalid pixel (the RealSense convention).
"""

from __future__ import annotations

import struct
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from cbgraph.sources.errors import EncodingError, UnsupportedEncodingError

__all__ = [
    "COLOR_ENCODINGS",
    "DEPTH_ENCODINGS",
    "decode_color",
    "decode_depth_m",
    "encode_compressed_depth",
    "image_size",
]

COLOR_ENCODINGS = ("bgr8", "rgb8", "bgra8", "rgba8", "mono8")
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")

# compressed_depth_image_transport's ConfigHeader: int32 format enum, float32 depthParam[2].
_CDEPTH_HEADER = struct.Struct("<iff")


def _is_compressed(msg: Any) -> bool:
    return hasattr(msg, "format") and not hasattr(msg, "encoding")


def image_size(msg: Any) -> tuple[int, int] | None:
    """(width, height) of a raw image message; None for a compressed one (known only decoded)."""
    if _is_compressed(msg):
        return None
    return int(msg.width), int(msg.height)


def _raw_array(msg: Any, dtype: np.dtype[Any], channels: int) -> NDArray[Any]:
    """The pixel array of a raw Image, honouring `step` (row padding) and endianness."""
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    itemsize = dtype.itemsize
    row_bytes = width * channels * itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if step < row_bytes or data.size < step * height:
        raise EncodingError(
            f"image data too short for {width}x{height} {msg.encoding}: "
            f"{data.size} bytes, step {step} (need step >= {row_bytes} and {step * height} bytes)"
        )
    rows = data[: step * height].reshape(height, step)[:, :row_bytes]
    order: Literal[">", "<"] = ">" if int(msg.is_bigendian) else "<"
    arr = np.ascontiguousarray(rows).view(dtype.newbyteorder(order))
    arr = arr.reshape(height, width, channels) if channels > 1 else arr.reshape(height, width)
    native: NDArray[Any] = arr.astype(dtype.newbyteorder("="), copy=False)
    return native


def decode_color(msg: Any) -> NDArray[np.uint8]:
    """HxWx3 uint8 BGR from a raw (bgr8, rgb8, bgra8, rgba8, mono8) or jpeg/png image."""
    import cv2

    if _is_compressed(msg):
        fmt = str(msg.format).lower()
        if "compresseddepth" in fmt:
            raise UnsupportedEncodingError(
                f"colour topic holds compressedDepth data (format {msg.format!r})"
            )
        image = _imdecode(msg.data, cv2.IMREAD_COLOR, "compressed colour image")
        if image is None:
            raise EncodingError(f"cannot decode compressed colour image (format {msg.format!r})")
        # image_transport's "rgb8; jpeg compressed bgr8": the codec stores BGR either way.
        return np.asarray(image, dtype=np.uint8)
    enc = str(msg.encoding)
    if enc in ("bgr8", "rgb8"):
        arr = _raw_array(msg, np.dtype(np.uint8), 3)
        return np.ascontiguousarray(arr[:, :, ::-1]) if enc == "rgb8" else arr
    if enc in ("bgra8", "rgba8"):
        arr = _raw_array(msg, np.dtype(np.uint8), 4)[:, :, :3]
        return np.ascontiguousarray(arr[:, :, ::-1] if enc == "rgba8" else arr)
    if enc == "mono8":
        arr = _raw_array(msg, np.dtype(np.uint8), 1)
        return np.ascontiguousarray(np.repeat(arr[:, :, None], 3, axis=2))
    raise UnsupportedEncodingError(
        f"unsupported colour encoding {enc!r}; supported: {', '.join(COLOR_ENCODINGS)}, "
        "or a jpeg/png CompressedImage"
    )


def _imdecode(data: Any, flags: int, what: str) -> NDArray[Any] | None:
    """`cv2.imdecode` of a message's bytes; an empty buffer (which OpenCV answers with an
    exception, not None) or any codec failure is an `EncodingError` or None, never cv2.error."""
    import cv2

    buf = np.asarray(data, dtype=np.uint8).reshape(-1)
    if buf.size == 0:
        raise EncodingError(f"empty {what} (0 bytes)")
    try:
        image: NDArray[Any] | None = cv2.imdecode(buf, flags)
    except cv2.error as exc:
        raise EncodingError(f"cannot decode {what}: {exc}") from exc
    return image


def _compressed_depth_m(msg: Any, depth_scale_m: float) -> NDArray[np.float32]:
    """compressedDepth: a 12-byte ConfigHeader then a PNG (16UC1 raw, or 32FC1 inverse depth)."""
    import cv2

    fmt = str(msg.format)
    data = np.asarray(msg.data, dtype=np.uint8)
    if "rvl" in fmt.lower():
        raise UnsupportedEncodingError(
            f"unsupported compressedDepth format {fmt!r}; only the png codec is supported"
        )
    if data.size <= _CDEPTH_HEADER.size:
        raise EncodingError(f"compressedDepth message too short ({data.size} bytes)")
    _, quant_a, quant_b = _CDEPTH_HEADER.unpack(data[: _CDEPTH_HEADER.size].tobytes())
    png = _imdecode(data[_CDEPTH_HEADER.size :], cv2.IMREAD_UNCHANGED, "compressedDepth PNG")
    if png is None or png.dtype != np.uint16 or png.ndim != 2:
        raise EncodingError(f"cannot decode the PNG of a compressedDepth image (format {fmt!r})")
    base = fmt.split(";")[0].strip()
    if base in ("16UC1", "mono16"):
        scaled: NDArray[np.float32] = png.astype(np.float32) * np.float32(depth_scale_m)
        return scaled
    if base == "32FC1":
        # The codec stores inverse depth: q = A / depth + B, so depth = A / (q - B); q == 0 is
        # an invalid pixel.
        q = png.astype(np.float64)
        depth = np.zeros(q.shape, dtype=np.float64)
        valid = q > 0
        depth[valid] = quant_a / (q[valid] - quant_b)
        return depth.astype(np.float32)
    raise UnsupportedEncodingError(
        f"unsupported compressedDepth encoding {base!r}; supported: 16UC1, 32FC1"
    )


def decode_depth_m(msg: Any, depth_scale_m: float = 0.001) -> NDArray[np.float32]:
    """HxW float32 depth, metres, 0 = invalid, from 16UC1/mono16 (x `depth_scale_m`), 32FC1
    (metres; NaN and inf become 0), a compressedDepth message or a 16-bit png."""
    import cv2

    if _is_compressed(msg):
        if "compresseddepth" in str(msg.format).lower():
            depth = _compressed_depth_m(msg, depth_scale_m)
        else:
            png = _imdecode(msg.data, cv2.IMREAD_UNCHANGED, "compressed depth image")
            if png is None or png.dtype != np.uint16 or png.ndim != 2:
                raise EncodingError(
                    f"unsupported compressed depth image (format {msg.format!r}); "
                    "expected compressedDepth or a 16-bit single-channel png"
                )
            depth = (png.astype(np.float32) * np.float32(depth_scale_m)).astype(np.float32)
    else:
        enc = str(msg.encoding)
        if enc in ("16UC1", "mono16"):
            raw = _raw_array(msg, np.dtype(np.uint16), 1)
            depth = (raw.astype(np.float32) * np.float32(depth_scale_m)).astype(np.float32)
        elif enc == "32FC1":
            depth = _raw_array(msg, np.dtype(np.float32), 1).astype(np.float32, copy=True)
        else:
            raise UnsupportedEncodingError(
                f"unsupported depth encoding {enc!r}; supported: {', '.join(DEPTH_ENCODINGS)}, "
                "or a compressedDepth CompressedImage"
            )
    depth[~np.isfinite(depth)] = 0.0
    depth[depth < 0] = 0.0
    return depth


def encode_compressed_depth(depth_mm: NDArray[np.uint16]) -> bytes:
    """compressedDepth bytes (header + PNG) of a 16UC1 image, as the ROS codec writes them."""
    import cv2

    ok, png = cv2.imencode(".png", np.ascontiguousarray(depth_mm, dtype=np.uint16))
    if not ok:
        raise EncodingError("cannot encode depth as png")
    return _CDEPTH_HEADER.pack(0, 0.0, 0.0) + png.tobytes()
