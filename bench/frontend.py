"""Front-end timing: the inference backends, then the network against everything else.

1. Backends (torch, OpenVINO, ONNX Runtime, each where installed): the pose network's time
   per frame on the same real frames (bus.jpg, zidane.jpg, five_people, a 1280x720 scene),
   in interleaved rounds, as a ratio to torch; each backend's S-H lengths against torch's.
   Then the cost of re-identification for exported weights (ultralytics' `ReID` encoder,
   the `.pt` run on every person's crop), and `cbgraph run` over the sample recording with
   each backend: wall time, and the share of frames whose keypoint distance is within 2%
   of torch's.
2. At 1280x720, single-stage against two-stage: correctness first (a real person from
   bus.jpg composited at a known distance with matching depth), then times.

Writes bench/results/frontend.md.

    YOLO_OFFLINE=1 PYTHONPATH=. python bench/frontend.py [--frames 30] [--rounds 10]
"""

from __future__ import annotations

import argparse
import importlib.resources
import os
import platform
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cbgraph.camera import D435I_COLOR_1280x720 as K
from cbgraph.frontend.backends import export_model, missing_packages
from cbgraph.frontend.config import FrontendConfig, PoseConfig, TrackerConfig
from cbgraph.frontend.measurement import MeasurementBuilder
from cbgraph.frontend.pose import PoseNetwork, read_color, resolve_weights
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


def backend_networks(tmp: Path) -> dict[str, PoseNetwork]:
    """torch, OpenVINO and ONNX Runtime networks of the packaged weights, where installed."""
    weights = resolve_weights(None)
    nets = {"torch": PoseNetwork(PoseConfig(backend="torch"))}
    if not missing_packages("openvino"):
        nets["openvino"] = PoseNetwork(PoseConfig(backend="openvino"))
    if not missing_packages("onnx"):
        nets["onnx"] = PoseNetwork(PoseConfig(weights=export_model(weights, "onnx", tmp)))
    return nets


def sh_by_person(net: PoseNetwork, image: np.ndarray) -> list[float | None]:
    out: list[float | None] = []
    for p in sorted(net.detect(image), key=lambda p: p.box_xyxy_px[0]):
        line = sh_line_from_keypoints(
            p.keypoints_xy_px, p.keypoint_conf, 0.5, image_shape=image.shape[:2]
        )
        out.append(line.sh_px if isinstance(line, ShLine) else None)
    return out


def bench_backends(frames: dict[str, np.ndarray], rounds: int, tmp: Path) -> tuple[list[str], dict]:
    nets = backend_networks(tmp)
    # Parity first: the same people and S-H lengths as torch.
    parity: dict[str, float] = {}
    for name, net in nets.items():
        worst = 0.0
        for image in frames.values():
            ref, got = sh_by_person(nets["torch"], image), sh_by_person(net, image)
            assert len(ref) == len(got), f"{name}: {len(got)} people, torch {len(ref)}"
            for r, g in zip(ref, got, strict=True):
                assert (r is None) == (g is None), f"{name}: an S-H line torch has not"
                if r is not None and g is not None:
                    worst = max(worst, abs(g - r) / r)
        parity[name] = worst
    for net in nets.values():  # warm-up
        for image in frames.values():
            net.detect(image)
    times: dict[str, list[float]] = {name: [] for name in nets}
    for _ in range(rounds):  # interleaved: each round runs every backend on every frame
        for name, net in nets.items():
            for image in frames.values():
                t = time.perf_counter()
                net.detect(image)
                times[name].append(time.perf_counter() - t)
    torch_ms = float(np.median(times["torch"])) * 1e3
    lines = [
        "## Backends: the pose network on the same frames",
        "",
        f"Frames: {', '.join(f'{k} ({v.shape[1]}x{v.shape[0]})' for k, v in frames.items())}; "
        f"imgsz 640; {rounds} interleaved rounds after a warm-up; median per frame. OpenVINO and "
        "ONNX models are dynamic-shape exports (`cbgraph export`), so they see the same "
        "letterboxed input as torch.",
        "",
        "| backend | network median ms | p95 ms | ratio to torch | worst S-H difference to torch |",
        "|---|---:|---:|---:|---:|",
    ]
    result: dict = {"torch_ms": torch_ms}
    for name, values in times.items():
        a = np.asarray(values) * 1e3
        ratio = float(np.median(a)) / torch_ms
        result[name] = ratio
        lines.append(
            f"| {name} | {np.median(a):.1f} | {np.percentile(a, 95):.1f} | {ratio:.2f}x "
            f"| {100 * parity[name]:.3f}% |"
        )
    return lines, result


def bench_reid(image: np.ndarray, network_ms: float) -> list[str]:
    """ultralytics' `ReID` encoder with the packaged `.pt` (the offline re-ID route for
    exported weights) on the people of `image`."""
    from ultralytics.trackers.utils.reid import ReID

    net = PoseNetwork(PoseConfig(backend="torch"))
    boxes = np.asarray([p.box_xyxy_px for p in net.detect(image)], dtype=np.float64)
    xywh = np.column_stack(
        [
            (boxes[:, 0] + boxes[:, 2]) / 2,
            (boxes[:, 1] + boxes[:, 3]) / 2,
            boxes[:, 2] - boxes[:, 0],
            boxes[:, 3] - boxes[:, 1],
        ]
    )
    encoder = ReID(str(resolve_weights(None)), device="cpu")
    encoder(image, xywh)
    t = []
    for _ in range(5):
        t0 = time.perf_counter()
        feats = encoder(image, xywh)
        t.append(time.perf_counter() - t0)
    assert all(f is not None and f.ndim == 1 for f in feats)
    ms = float(np.median(t)) * 1e3
    return [
        "",
        f"Re-identification with exported weights: ultralytics' `ReID` encoder with the "
        f"packaged `.pt` (the only re-ID model offline) on bus.jpg's {len(xywh)} people takes "
        f"**{ms:.0f} ms** per frame, {ms / network_ms:.1f}x the OpenVINO network itself; so "
        "exported weights run without ReID (a note says so) and `backend: torch` keeps it.",
    ]


def bench_run(tmp: Path, backends: list[str]) -> list[str]:
    """`cbgraph run` over the sample recording with each backend (the export cached first)."""
    import csv
    import subprocess

    sample = tmp / "sample"
    subprocess.run(
        [sys.executable, "-m", "cbgraph.cli.main", "make-sample", "--output", str(sample)],
        check=True,
        capture_output=True,
    )
    bag = next(p for p in sample.iterdir() if p.name == "cbgraph_sample")
    walls, keypoints = {}, {}
    for backend in backends:
        cfg = tmp / f"{backend}.yaml"
        cfg.write_text(f"extends: default\nfrontend:\n  pose:\n    backend: {backend}\n")
        out = tmp / f"run-{backend}"
        t = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "cbgraph.cli.main",
                "run",
                "--config",
                str(cfg),
                "--input",
                str(bag),
                "--output",
                str(out),
                "--no-progress",
            ],
            check=True,
            capture_output=True,
        )
        walls[backend] = time.perf_counter() - t
        with open(out / "measurements.csv", newline="") as f:
            keypoints[backend] = [
                float(r["keypoint_m"]) if r["keypoint_m"] else None for r in csv.DictReader(f)
            ]
    lines = [
        "",
        "## `cbgraph run` over the sample recording",
        "",
        f"`cbgraph run --input cbgraph_sample` ({len(keypoints['torch'])} frames, 640x480), "
        "one backend after the other in this run (the OpenVINO export cached before); wall "
        "time of the whole command, start-up included.",
        "",
        "| backend | wall s | ratio to torch | frames with a keypoint distance within 2% of torch's |",
        "|---|---:|---:|---:|",
    ]
    ref = keypoints["torch"]
    for backend in backends:
        got = keypoints[backend]
        assert len(got) == len(ref)
        both = [(r, g) for r, g in zip(ref, got, strict=True) if r is not None or g is not None]
        close = sum(
            1 for r, g in both if r is not None and g is not None and abs(g - r) <= 0.02 * r
        )
        lines.append(
            f"| {backend} | {walls[backend]:.1f} | {walls[backend] / walls['torch']:.2f}x "
            f"| {close}/{len(both)} ({100 * close / max(len(both), 1):.1f}%) |"
        )
    return lines


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=10)
    args = ap.parse_args()
    lines_backends: list[str] = []
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = Path(tmp_dir)
        photos = {
            "bus.jpg": read_color(
                Path(str(importlib.resources.files("ultralytics") / "assets" / "bus.jpg"))
            ),
            "zidane.jpg": read_color(
                Path(str(importlib.resources.files("ultralytics") / "assets" / "zidane.jpg"))
            ),
        }
        five = (
            Path(__file__).resolve().parents[2]
            / "shared"
            / "data"
            / "five_people"
            / "five_people_rgb.png"
        )
        if five.is_file():
            photos["five_people"] = read_color(five)
        scene_img, _ = scene(PoseNetwork(PoseConfig(backend="torch")).detect)
        photos["scene 1280x720"] = scene_img
        table, ratios = bench_backends(photos, args.rounds, tmp)
        lines_backends += table
        if "openvino" in ratios:
            lines_backends += bench_reid(photos["bus.jpg"], ratios["openvino"] * ratios["torch_ms"])
            lines_backends += bench_run(tmp, ["torch", "openvino"])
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
        f"Machine: {platform.machine()} ({platform.processor() or 'CPU'}), {os.cpu_count()} CPU "
        f"cores, Python {platform.python_version()}; command `python bench/frontend.py "
        f"{' '.join(sys.argv[1:])}`; load average at the end {os.getloadavg()[0]:.2f}.",
        "",
        *lines_backends,
        "",
        "## Single-stage against two-stage at 1280x720",
        "",
        f"YOLO11n-pose ({lock_fe.pose.runtime}, `backend: {base.pose.backend}`) on CPU, imgsz {base.pose.imgsz}, 1280x720 frames, BoT-SORT, {args.frames} frames after 3 warm-up.",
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
