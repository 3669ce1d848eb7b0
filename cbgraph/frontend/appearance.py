"""A person's body appearance: colour histograms of the torso and the legs. Pure numpy + cv2.

The descriptor is two hue-saturation histograms (`HUE_BINS` x `SAT_BINS`, OpenCV's HSV:
hue 0-180, saturation 0-255), one over the torso (the box between the shoulders and the
hips, from the keypoints, inset by a fifth of its width to stay off the arms and the
background) and one over the legs (hips to the box's bottom, inset the same way). Without
confident keypoints the box's upper 20-55% and lower 55-95% stand in. Dark and grey pixels
(value < 40 or saturation < 30) carry no hue: they go to a third of each histogram, binned
by value (`GREY_BINS`), so that a black coat and a white shirt still differ. Each part is
normalised to unit mass; the distance of two descriptors is the Hellinger distance
sqrt(1 - sum sqrt(p q)) averaged over the parts (0 same colours, 1 nothing in common).

Measured (tests/frontend/test_appearance.py, bench/identity.py): on the real people of
bus.jpg, zidane.jpg and five_people, every person is nearer to a resized, blurred and
darkened copy of itself than to anyone else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Appearance", "appearance_distance", "describe_body"]

HUE_BINS = 12
SAT_BINS = 4
GREY_BINS = 3
MIN_PIXELS = 64
INSET = 0.2
_SHOULDERS = (5, 6)
_HIPS = (11, 12)


@dataclass(frozen=True)
class Appearance:
    """A body descriptor: the torso's and the legs' histograms (each sums to 1, or is
    empty when its region had fewer than `MIN_PIXELS` pixels)."""

    torso: NDArray[np.float64]
    legs: NDArray[np.float64]

    def blend(self, other: Appearance, weight: float) -> Appearance:
        """This descriptor moved `weight` (0-1) of the way to `other` (a part missing on
        either side keeps the one that is there)."""
        return Appearance(
            _blend(self.torso, other.torso, weight), _blend(self.legs, other.legs, weight)
        )


def _blend(a: NDArray[np.float64], b: NDArray[np.float64], w: float) -> NDArray[np.float64]:
    if a.size == 0:
        return b
    if b.size == 0:
        return a
    out: NDArray[np.float64] = (1.0 - w) * a + w * b
    total = float(out.sum())
    return out / total


def _histogram(hsv: NDArray[np.uint8]) -> NDArray[np.float64]:
    pixels = hsv.reshape(-1, 3)
    if len(pixels) < MIN_PIXELS:
        return np.zeros(0)
    h = pixels[:, 0].astype(np.int64)
    s = pixels[:, 1].astype(np.int64)
    v = pixels[:, 2].astype(np.int64)
    grey = (v < 40) | (s < 30)
    colour_bin = (np.minimum(h * HUE_BINS // 180, HUE_BINS - 1) * SAT_BINS) + np.minimum(
        s * SAT_BINS // 256, SAT_BINS - 1
    )
    grey_bin = HUE_BINS * SAT_BINS + np.minimum(v * GREY_BINS // 256, GREY_BINS - 1)
    bins = np.where(grey, grey_bin, colour_bin)
    counts = np.bincount(bins, minlength=HUE_BINS * SAT_BINS + GREY_BINS).astype(np.float64)
    total = float(counts.sum())
    return counts / total


def _region(
    hsv: NDArray[np.uint8], x0: float, y0: float, x1: float, y1: float
) -> NDArray[np.uint8]:
    h, w = hsv.shape[:2]
    inset = INSET * (x1 - x0)
    c0, c1 = max(0, round(x0 + inset)), min(w, round(x1 - inset))
    r0, r1 = max(0, round(y0)), min(h, round(y1))
    if c1 <= c0 or r1 <= r0:
        return np.zeros((0, 3), dtype=np.uint8)
    return hsv[r0:r1, c0:c1]


def describe_body(
    image_bgr: NDArray[np.uint8],
    box_xyxy_px: tuple[float, float, float, float],
    keypoints_xy_px: NDArray[np.floating] | None = None,
    keypoint_conf: NDArray[np.floating] | None = None,
    min_confidence: float = 0.5,
) -> Appearance:
    """The body descriptor of the person in `box_xyxy_px` (pixels) of a BGR image; the
    torso from the shoulder and hip keypoints when all four are confident."""
    import cv2

    x0, y0, x1, y1 = box_xyxy_px
    h_img, w_img = image_bgr.shape[:2]
    bx0, by0 = max(0, math.floor(x0)), max(0, math.floor(y0))
    bx1, by1 = min(w_img, math.ceil(x1)), min(h_img, math.ceil(y1))
    if bx1 - bx0 < 4 or by1 - by0 < 8:
        return Appearance(np.zeros(0), np.zeros(0))
    hsv: NDArray[np.uint8] = np.asarray(
        cv2.cvtColor(np.ascontiguousarray(image_bgr[by0:by1, bx0:bx1]), cv2.COLOR_BGR2HSV),
        dtype=np.uint8,
    )
    # in crop coordinates
    height = by1 - by0
    torso: tuple[float, float, float, float] = (0.0, 0.20 * height, bx1 - bx0, 0.55 * height)
    legs: tuple[float, float, float, float] = (0.0, 0.55 * height, bx1 - bx0, 0.95 * height)
    if keypoints_xy_px is not None and keypoint_conf is not None:
        idx = [*_SHOULDERS, *_HIPS]
        if np.all(np.asarray(keypoint_conf)[idx] >= min_confidence):
            kp = np.asarray(keypoints_xy_px, dtype=np.float64)[idx] - (bx0, by0)
            if np.all(np.isfinite(kp)):
                sy = kp[:2, 1].mean()
                hy = kp[2:, 1].mean()
                left, right = kp[:, 0].min(), kp[:, 0].max()
                if hy - sy > 4 and right - left > 4:
                    torso = (left, sy, right, hy)
                    legs = (left, hy, right, 0.95 * height)
    return Appearance(_histogram(_region(hsv, *torso)), _histogram(_region(hsv, *legs)))


def _hellinger(p: NDArray[np.float64], q: NDArray[np.float64]) -> float | None:
    if p.size == 0 or q.size == 0:
        return None
    bc = float(np.sqrt(p * q).sum())
    return math.sqrt(max(0.0, 1.0 - bc))


def appearance_distance(a: Appearance, b: Appearance) -> float | None:
    """The mean Hellinger distance of the parts both descriptors have (0-1); None when
    they share none."""
    parts = [d for d in (_hellinger(a.torso, b.torso), _hellinger(a.legs, b.legs)) if d is not None]
    if not parts:
        return None
    return sum(parts) / len(parts)
