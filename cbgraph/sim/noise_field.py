"""Per-pixel random numbers that are a pure function of (seed, frame, stream, pixel).

A counter-based generator (splitmix64 on the pixel's index) lets the fast path render only
the pixels along the S-H line and still draw exactly the numbers the full image would: the
two paths then give identical measurements, not merely similar ones.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["pixel_normals", "pixel_uniforms"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """splitmix64's finaliser (wrapping uint64 arithmetic)."""
    with np.errstate(over="ignore"):
        z = z + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        mixed: NDArray[np.uint64] = z ^ (z >> np.uint64(31))
        return mixed


def _key(seed: int, frame: int, stream: int) -> np.uint64:
    k = _mix(np.array([seed & 0xFFFFFFFFFFFFFFFF], dtype=np.uint64))
    k = _mix(k ^ np.array([(frame << 8) | (stream & 0xFF)], dtype=np.uint64))
    key: np.uint64 = np.uint64(k[0])
    return key


def pixel_uniforms(
    seed: int,
    frame: int,
    stream: int,
    rows: NDArray[np.integer],
    cols: NDArray[np.integer],
    width: int,
) -> NDArray[np.float64]:
    """Uniform [0, 1) numbers, one per (row, col), the same whatever window asks for them."""
    index = np.asarray(rows, dtype=np.uint64) * np.uint64(width) + np.asarray(cols, dtype=np.uint64)
    with np.errstate(over="ignore"):
        bits = _mix(index ^ _key(seed, frame, stream))
    uniforms: NDArray[np.float64] = (bits >> np.uint64(11)).astype(np.float64) * (
        1.0 / 9007199254740992.0
    )
    return uniforms


def pixel_normals(
    seed: int,
    frame: int,
    stream: int,
    rows: NDArray[np.integer],
    cols: NDArray[np.integer],
    width: int,
) -> NDArray[np.float64]:
    """Standard normal numbers per pixel (Box-Muller on two uniform streams)."""
    u1 = 1.0 - pixel_uniforms(seed, frame, 2 * stream, rows, cols, width)  # (0, 1]
    u2 = pixel_uniforms(seed, frame, 2 * stream + 1, rows, cols, width)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
