"""Front-end timing at 1280x720: the network against everything else, single-stage against
two-stage. Checks correctness first (a real person from bus.jpg composited at a known
distance with matching depth), then times. Writes bench/results/frontend.md.

    YOLO_OFFLINE=1 PYTHONPATH=. python bench/frontend.py [--frames 30]
"""

from __future__ import annotations

import argparse
import importlib.resources
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cbgraph.camera import D435I_COLOR_1280x720 as K
from cbgraph.frontend.config import FrontendConfig, TrackerConfig
from cbgraph.frontend.measurement import MeasurementBuilder
from cbgraph.frontend.pose import read_color
from cbgraph.frontend.runner import VisionFrontend
from cbgraph.frontend.shline import ShLine, sh_line_from_keypoints

RESULTS = Path(__file__).resolve().parent / "results" / "frontend.md"
Z_M = 4.0
L_M = 0.50


def scene(network_detect) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """A 1280x720 frame: the largest bus.jpg person at Z_M metres, depth to match."""
    import cv2

    bus = read_color(Path(str(importlib.resources.files("ultralytics") / "assets" / "bus.jpg")))
    src = max(network_detect(bus), key=lambda p: p.box_height_px)
    line = sh_line_from_keypoints(src.keypoints_xy_px, src.keypoint_conf, 0.5)
    assert isinstance(line, ShLine)
    x0, y0, x1, y1 = (round(v) for v in src.box_xyxy_px)
    s = K.fx_px * L_M / Z_M / line.sh_px  # pinhole: S-H of fx L / Z pixels
    person = cv2.resize(bus[y0:y1, x0:x1], None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur(
        rng.integers(90, 140, (K.height_px, K.width_px, 3), dtype=np.uint8), (0, 0), 3
    )
    h, w = person.shape[:2]
    top, left = (K.height_px - h) // 2, (K.width_px - w) // 2
    img[top : top + h, left : left + w] = person
    depth = np.full((K.height_px, K.width_px), 9.0)
    depth[top : top + h, left : left + w] = Z_M
    depth += rng.normal(0, 1, depth.shape) * depth**2 * 0.08 / (645 * 0.05)
    depth[rng.random(depth.shape) < 0.05] = 0.0
    return img, depth


def stats_ms(values: list[float]) -> str:
    a = np.asarray(values) * 1e3
    return f"{np.median(a):8.3f} | {np.percentile(a, 95):8.3f}"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=30)
    args = ap.parse_args()
    rows = []
    base = FrontendConfig()
    img = depth = None
    for stages in ("single", "two"):
        cfg = replace(base, tracker=TrackerConfig(kind="botsort", stages=stages))
        fe = VisionFrontend(cfg, K)
        if img is None:
            img, depth = scene(fe.pose.detect)
        # correctness first
        r = fe.process(0, img, depth)
        m = r.report.measurement
        assert m.depth_m is not None and abs(m.depth_m - Z_M) < 0.05, m
        assert m.keypoint_m is not None and abs(m.keypoint_m - Z_M) / Z_M < 0.08, m
        for k in range(3):  # warm-up
            fe.process((k + 1) * 33_000_000, img, depth)
        net, other = [], []
        for k in range(args.frames):
            r = fe.process((k + 10) * 33_000_000, img, depth)
            assert r.report.measurement.depth_m is not None
            net.append(r.network_s)
            other.append(r.other_s)
        rows.append((stages, net, other, m))
    # "everything else" alone, many times, for a stable figure
    builder = MeasurementBuilder(base, K)
    lock_fe = VisionFrontend(base, K)
    people = lock_fe.people(img)
    target = max(people, key=lambda p: p.box_height_px)
    n = 2000
    t = time.perf_counter()
    for k in range(n):
        lock_fe.lock.update(people, img.shape[:2])
        builder.build(k, target, depth)
    other_only_ms = (time.perf_counter() - t) / n * 1e3

    lines = [
        "# Front end timing (bench/frontend.py)",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPU cores, Python {platform.python_version()}; "
        f"YOLO11n-pose (.pt) on CPU, imgsz {base.pose.imgsz}, 1280x720 frames, BoT-SORT, {args.frames} frames after 3 warm-up.",
        f"Correctness first: a real person from bus.jpg composited at {Z_M} m (pinhole L = {L_M} m) with matching noisy depth.",
        "",
        "| form | keypoint_m (m) | depth_m (m) | network median ms | network p95 ms | rest median ms | rest p95 ms |",
        "|---|---|---|---|---|---|---|",
    ]
    for stages, net, other, m in rows:
        a, b = np.asarray(net) * 1e3, np.asarray(other) * 1e3
        lines.append(
            f"| {stages}-stage | {m.keypoint_m:.3f} | {m.depth_m:.3f} | {np.median(a):.1f} | {np.percentile(a, 95):.1f} "
            f"| {np.median(b):.3f} | {np.percentile(b, 95):.3f} |"
        )
    lines += [
        "",
        f"Everything else alone (target lock + S-H line + depth median along the line + sigma + "
        f"pinhole model + Measurement), {n} repetitions: **{other_only_ms:.3f} ms per frame** "
        f"(budget < 2 ms: {'met' if other_only_ms < 2 else 'NOT met'}).",
        "",
        "Network: single-stage is one pass (detect + keypoints + BoT-SORT); two-stage is a tracking "
        "pass of the detector (here the pose model itself, the only weights offline) plus a pose "
        "pass on the target's crop, so it costs about a second network call for the same keypoints.",
    ]
    text = "\n".join(lines) + "\n"
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
