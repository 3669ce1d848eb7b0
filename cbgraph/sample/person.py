"""A real person for the sample recording: cut from ultralytics' `bus.jpg` and composited into
a frame at a simulated distance, scaled by pinhole geometry.

The crop and the keypoints below were found by YOLO11n-pose on `bus.jpg` (the left-most
man, all four S-H keypoints at confidence >= 0.99); `tests/sources/test_sample.py` checks
them against the real network, so a change of the photo or the model shows up there.
"""

from __future__ import annotations

import functools
import importlib.resources
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["BUS_PERSON", "CutOut", "PersonPlacement", "composite", "cut_out_person"]


@dataclass(frozen=True)
class PersonInPhoto:
    """Where the person is in the photo, pixels: a crop box (x0, y0, x1, y1) and the 17 COCO
    keypoints (x, y) (0 nose, 5/6 shoulders, 7/8 elbows, 9/10 wrists, 11/12 hips, 13/14
    knees, 15/16 ankles)."""

    box_xyxy: tuple[int, int, int, int]
    keypoints_px: tuple[tuple[float, float], ...]

    def point(self, index: int) -> NDArray[np.float64]:
        return np.array(self.keypoints_px[index], dtype=np.float64)

    @property
    def shoulder_mid(self) -> NDArray[np.float64]:
        return (self.point(5) + self.point(6)) / 2

    @property
    def hip_mid(self) -> NDArray[np.float64]:
        return (self.point(11) + self.point(12)) / 2

    @property
    def sh_px(self) -> float:
        return float(np.linalg.norm(self.hip_mid - self.shoulder_mid))

    @property
    def shoulder_width_px(self) -> float:
        return float(np.linalg.norm(self.point(5) - self.point(6)))


# YOLO11n-pose on bus.jpg (810x1080), the left-most man: box (48, 400, 244, 906), every
# keypoint used here at confidence >= 0.9 (the S-H four at >= 0.99); S-H length 151.1 px.
BUS_PERSON = PersonInPhoto(
    box_xyxy=(40, 392, 252, 912),
    keypoints_px=(
        (142.4, 441.9),
        (148.0, 431.4),
        (130.5, 433.4),
        (152.3, 437.5),
        (107.2, 440.7),
        (157.4, 493.1),
        (94.3, 499.3),
        (176.5, 551.0),
        (110.7, 567.6),
        (174.2, 532.3),
        (162.0, 534.4),
        (148.8, 645.1),
        (99.7, 649.4),
        (178.9, 749.3),
        (94.8, 756.5),
        (186.0, 849.8),
        (74.0, 858.1),
    ),
)
# Limbs drawn as sure foreground to seed GrabCut (COCO skeleton without the face).
_LIMBS = (
    (5, 7),
    (7, 9),
    (6, 8),
    (8, 10),
    (5, 6),
    (11, 12),
    (5, 11),
    (6, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
    (0, 5),
    (0, 6),
)


@dataclass(frozen=True)
class CutOut:
    """The person as BGR pixels with an alpha mask, in crop coordinates."""

    bgr: NDArray[np.uint8]
    alpha: NDArray[np.float32]
    shoulder_mid_px: NDArray[np.float64]
    hip_mid_px: NDArray[np.float64]
    shoulder_width_px: float


def bus_photo() -> NDArray[np.uint8]:
    """ultralytics' bus.jpg as BGR (found through importlib.resources, not copied)."""
    import cv2

    path = importlib.resources.files("ultralytics") / "assets" / "bus.jpg"
    data = np.frombuffer(path.read_bytes(), dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image is None:
        raise FileNotFoundError(f"cannot read {path}")
    return np.asarray(image, dtype=np.uint8)


@functools.lru_cache(maxsize=1)
def cut_out_person(person: PersonInPhoto = BUS_PERSON) -> CutOut:
    """Segment the person inside the crop box with GrabCut (seeded by the box; deterministic)."""
    import cv2

    photo = bus_photo()
    x0, y0, x1, y1 = person.box_xyxy
    crop = np.ascontiguousarray(photo[y0:y1, x0:x1])
    offset = np.array([x0, y0], dtype=np.float64)
    # Seed GrabCut: outside the box is background, the skeleton and torso are foreground.
    pts = [tuple(int(v) for v in np.rint(person.point(i) - offset)) for i in range(17)]
    torso = np.array([pts[5], pts[6], pts[12], pts[11]], dtype=np.int32)
    # Pixels more than ~40 px from the skeleton are surely background (the neighbours, the bus).
    near = np.zeros(crop.shape[:2], np.uint8)
    for a, b in _LIMBS:
        cv2.line(near, pts[a], pts[b], 1, 80)
    cv2.fillConvexPoly(near, torso, 1)
    cv2.circle(near, pts[0], 42, 1, -1)
    mask = np.where(near > 0, cv2.GC_PR_BGD, cv2.GC_BGD).astype(np.uint8)
    for a, b in _LIMBS:
        cv2.line(mask, pts[a], pts[b], int(cv2.GC_PR_FGD), 28)
    for a, b in _LIMBS:
        cv2.line(mask, pts[a], pts[b], int(cv2.GC_FGD), 8)
    cv2.fillConvexPoly(mask, torso, int(cv2.GC_FGD))
    cv2.circle(mask, pts[0], 26, int(cv2.GC_PR_FGD), -1)
    cv2.circle(mask, pts[0], 12, int(cv2.GC_FGD), -1)
    bgd = np.zeros((1, 65), np.float64)
    fgd = np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(0)
    cv2.grabCut(crop, mask, None, bgd, fgd, 3, cv2.GC_INIT_WITH_MASK)  # type: ignore[call-overload]
    fg = ((mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)).astype(np.uint8)
    # Keep the largest blob (the man), close small holes, soften the edge by a pixel or two.
    n, labels, stats, _ = cv2.connectedComponentsWithStats(fg)
    if n > 1:
        biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        fg = (labels == biggest).astype(np.uint8)
    fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, np.ones((7, 7), np.uint8))
    alpha = cv2.GaussianBlur(fg.astype(np.float32), (5, 5), 0)
    return CutOut(
        bgr=crop,
        alpha=alpha.astype(np.float32),
        shoulder_mid_px=person.shoulder_mid - offset,
        hip_mid_px=person.hip_mid - offset,
        shoulder_width_px=person.shoulder_width_px,
    )


@dataclass(frozen=True)
class PersonPlacement:
    """Where the composited person lands in the frame, pixels."""

    shoulder_mid_px: NDArray[np.float64]
    hip_mid_px: NDArray[np.float64]
    half_width_px: float
    scale: float

    @property
    def sh_px(self) -> float:
        return float(np.linalg.norm(self.hip_mid_px - self.shoulder_mid_px))


def composite(
    background: NDArray[np.uint8],
    cut: CutOut,
    *,
    sh_target_px: float,
    sh_mid_target_px: tuple[float, float],
) -> tuple[NDArray[np.uint8], PersonPlacement]:
    """`background` with the person scaled so the S-H line is `sh_target_px` long and its
    midpoint at `sh_mid_target_px` (x, y). Returns the frame and where the person went."""
    import cv2

    sh_src = float(np.linalg.norm(cut.hip_mid_px - cut.shoulder_mid_px))
    scale = sh_target_px / sh_src
    h, w = cut.bgr.shape[:2]
    new_w, new_h = max(1, round(w * scale)), max(1, round(h * scale))
    sx, sy = new_w / w, new_h / h
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    person = cv2.resize(cut.bgr, (new_w, new_h), interpolation=interp).astype(np.float32)
    alpha = cv2.resize(cut.alpha, (new_w, new_h), interpolation=interp)[:, :, None]
    mid_src = (cut.shoulder_mid_px + cut.hip_mid_px) / 2 * np.array([sx, sy])
    ox = round(sh_mid_target_px[0] - mid_src[0])
    oy = round(sh_mid_target_px[1] - mid_src[1])
    frame = background.astype(np.float32).copy()
    H, W = frame.shape[:2]
    # Paste the part of the resized person that falls inside the frame.
    fx0, fy0 = max(ox, 0), max(oy, 0)
    fx1, fy1 = min(ox + new_w, W), min(oy + new_h, H)
    if fx1 > fx0 and fy1 > fy0:
        px0, py0 = fx0 - ox, fy0 - oy
        px1, py1 = px0 + (fx1 - fx0), py0 + (fy1 - fy0)
        a = alpha[py0:py1, px0:px1]
        frame[fy0:fy1, fx0:fx1] = a * person[py0:py1, px0:px1] + (1 - a) * frame[fy0:fy1, fx0:fx1]
    out = np.clip(np.rint(frame), 0, 255).astype(np.uint8)
    offset = np.array([ox, oy], dtype=np.float64)
    placement = PersonPlacement(
        shoulder_mid_px=cut.shoulder_mid_px * np.array([sx, sy]) + offset,
        hip_mid_px=cut.hip_mid_px * np.array([sx, sy]) + offset,
        half_width_px=cut.shoulder_width_px * scale / 2,
        scale=scale,
    )
    return out, placement
