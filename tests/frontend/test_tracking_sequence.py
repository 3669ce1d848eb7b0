"""The whole front end (real network, BoT-SORT/ByteTrack, target lock) on a synthetic
sequence: two real people cut from bus.jpg walk across a background, cross, and the target
leaves the frame for a few frames and comes back."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.frontend.config import FrontendConfig, TrackerConfig
from cbgraph.frontend.runner import VisionFrontend

K = CameraIntrinsics(640, 480, 500.0, 500.0, 320.0, 240.0)
N = 28
GAP = range(18, 21)  # frames where the target is out of view


def sprite(image: np.ndarray, box: tuple[float, ...], height: int) -> np.ndarray:
    x0, y0, x1, y1 = (round(v) for v in box)
    crop = image[y0:y1, x0:x1]
    s = height / crop.shape[0]
    return cv2.resize(crop, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)


def paste(canvas: np.ndarray, img: np.ndarray, cx: int, top: int) -> tuple[int, int, int, int]:
    h, w = img.shape[:2]
    x0 = max(0, cx - w // 2)
    x1 = min(canvas.shape[1], cx - w // 2 + w)
    canvas[top : top + h, x0:x1] = img[:, x0 - (cx - w // 2) : x1 - (cx - w // 2)]
    return x0, top, x1, top + h


@pytest.fixture(scope="module")
def frames(bus_image, bus_people):  # type: ignore[no-untyped-def]
    whole = sorted(
        (p for p in bus_people if p.keypoint_conf[[5, 6, 11, 12]].min() > 0.9),
        key=lambda p: p.box_xyxy_px[0],
    )
    a = sprite(bus_image, whole[0].box_xyxy_px, 330)  # the target, nearer
    b = sprite(bus_image, whole[1].box_xyxy_px, 280)
    rng = np.random.default_rng(5)
    background = cv2.GaussianBlur(rng.integers(80, 160, (480, 640, 3), dtype=np.uint8), (0, 0), 4)
    out = []
    for k in range(N):
        canvas = background.copy()
        ax, bx = 110 + 16 * k, 530 - 16 * k
        paste(canvas, b, bx, 150)  # behind
        a_box = None if k in GAP else paste(canvas, a, ax, 120)
        out.append((canvas, a_box))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "stages"), [("botsort", "single"), ("bytetrack", "two")])
def test_target_is_kept_through_crossing_and_loss(frames, kind: str, stages: str) -> None:  # type: ignore[no-untyped-def]
    base = FrontendConfig()
    cfg = replace(
        base,
        tracker=TrackerConfig(kind=kind, stages=stages),
        target=replace(base.target, lost_frames=2, max_jump=0.15),
    )
    fe = VisionFrontend(cfg, K)
    statuses, ambiguous = [], []
    for k, (img, a_box) in enumerate(frames):
        r = fe.process(k * 33_333_333, img, None)
        statuses.append(r.target.status)
        ambiguous.append(r.target.ambiguous)
        m = r.report.measurement
        if r.target.person is None:
            assert m.keypoint_m is None and m.depth_m is None
            continue
        assert a_box is not None, f"frame {k}: a target while A is out of view"
        # the target is person A: its box centre is where A was pasted
        cx = (a_box[0] + a_box[2]) / 2
        assert abs(r.target.person.box_center_px[0] - cx) < 25, f"frame {k}"
        assert m.keypoint_m is not None and m.track_id == r.target.track_id
    assert statuses[0] == "acquired"
    # through the crossing (B hidden behind A) the target keeps its id
    assert statuses[1 : GAP[0]] == ["tracking"] * (GAP[0] - 1)
    assert any(ambiguous[10:18]) and not any(ambiguous[:8])
    assert [statuses[k] for k in GAP] == ["lost"] * len(GAP)
    # A comes back under a new id (the tracker confirms a new track one frame late, and the
    # lock takes it by position after lost_frames): re-acquired within two frames
    after = statuses[GAP[-1] + 1 :]
    assert "reacquired" in after[:2]
    assert after[after.index("reacquired") + 1 :] == ["tracking"] * (
        len(after) - after.index("reacquired") - 1
    )
