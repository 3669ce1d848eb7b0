"""Benchmark of the online mode (issue 6). Correctness first, then timings.

1. `loop`: the sample recording (cbgraph.sample, a real person composited into RealSense-like
   frames). First the throughput per backend (torch, and OpenVINO where installed): the
   bare network's frames per second against the whole loop's on the same frames,
   pipelined and serial. Then the default config replayed at its recorded rate through
   the whole online loop with the real YOLO11n-pose network: frames per second, frames
   skipped, the per-stage split and the estimator's share of each frame, and a lockstep
   pass (every frame, back to back). Checked first: the fresh outputs against the
   recording's ground truth.
2. `soak`: one hour of simulated frames at 30 Hz (108,000 frames, run as fast as possible)
   through the online loop and the fixed-lag smoother, without the network: RSS and p99
   latency per simulated minute, first minute against last. Checked first: the estimates
   against the simulation's truth.

    PYTHONPATH=. python bench/online.py [--device cpu|cuda] [--only loop|soak] [--minutes 60]
        [--config CFG]   (e.g. jetson: the TensorRT engine; scripts/jetson_bench.sh)

Writes bench/results/online.json and bench/results/online.md (or --out-dir).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from cbgraph.clock import MonotonicClock
from cbgraph.config import load_config
from cbgraph.io.json_files import write_json
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.pipeline.loop import FrameLoop, MeasurementFrontEnd
from cbgraph.sources.feed import LockstepFeed, ThreadedFeed
from estimators.records import Measurement
from estimators.registry import create

PROCESS_STAGES = ("network", "frontend", "estimator", "output")


def rss_mb() -> float:
    import psutil

    return psutil.Process().memory_info().rss / 2**20


def device_name(device: str) -> str:
    if device.startswith("cuda") or device.isdigit():
        import torch

        return torch.cuda.get_device_name(0)
    return f"{platform.processor() or platform.machine()} CPU, {os.cpu_count()} logical cores"


def stage_table(runner: FrameLoop) -> dict[str, dict[str, float]]:
    return {k: dataclasses.asdict(v) for k, v in runner.telemetry.summary().items()}


def estimator_share(runner: FrameLoop) -> dict[str, float]:
    """Per-frame estimator time over the frame's processing time (network to output)."""
    values = {s: runner.telemetry.window_values_ns(s).astype(np.float64) for s in PROCESS_STAGES}
    work = sum(values.values())
    share = values["estimator"] / np.maximum(work, 1.0)
    return {
        "median": float(np.median(share)),
        "p99": float(np.percentile(share, 99)),
        "mean": float(share.mean()),
    }


def truth_lookup(csv_path: Path) -> tuple[np.ndarray, np.ndarray]:
    import csv

    with open(csv_path, newline="") as f:
        rows = [(int(r["t_ns"]), float(r["distance_m"])) for r in csv.DictReader(f)]
    t, d = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    return t, d


def with_pose(config, device: str, backend: str):  # type: ignore[no-untyped-def]
    pose = dataclasses.replace(
        config.frontend.pose, device=device, half=device != "cpu", backend=backend
    )
    return dataclasses.replace(config, frontend=dataclasses.replace(config.frontend, pose=pose))


def bench_throughput(config, bag: Path, backend: str, rounds: int = 6, chunk: int = 50) -> dict:  # type: ignore[no-untyped-def]
    """The bare network's frames per second on the recording's frames (decoded first), and
    the whole loop's on the same frames in lockstep (every frame, read and decoded by the
    loop), pipelined and serial: one backend. On a shared machine the speed drifts by tens
    of per cent within a minute, so the three run in interleaved rounds of `chunk` frames
    (the order rotating each round), and each figure is frames over time summed over the
    rounds."""
    from cbgraph.pipeline.frontends import CameraFrontEnd
    from cbgraph.sources.bag import BagSource

    decoded = list(BagSource(bag, config.source, lazy=False))
    front = CameraFrontEnd(config, decoded[0].intrinsics)
    vision = front.vision
    for f in decoded[:3]:  # warm-up
        vision.infer(f.color)

    def bare(k0: int) -> tuple[int, float]:
        frames = decoded[k0 : k0 + chunk]
        t = time.perf_counter()
        for f in frames:
            vision.infer(f.color)
        return len(frames), time.perf_counter() - t

    def loop(k0: int, pipeline: bool) -> tuple[int, float]:
        lazy = list(BagSource(bag, config.source, lazy=True))[k0 : k0 + chunk]
        online = dataclasses.replace(config.online, pipeline=pipeline)
        clock = MonotonicClock()
        runner = FrameLoop(
            LockstepFeed(iter(lazy), clock),
            front,
            create(config.estimator),
            config=online,
            clock=clock,
        )
        t = time.perf_counter()
        n = runner.run()
        wall = time.perf_counter() - t
        loops[pipeline] = runner
        return n, wall

    loops: dict[bool, FrameLoop] = {}
    methods = {
        "network": bare,
        "pipelined": lambda k0: loop(k0, True),
        "serial": lambda k0: loop(k0, False),
    }
    totals = {name: [0, 0.0] for name in methods}
    names = list(methods)
    for r in range(rounds):
        k0 = (r * chunk) % max(len(decoded) - chunk, 1)
        for name in names[r % 3 :] + names[: r % 3]:
            n, wall = methods[name](k0)
            totals[name][0] += n
            totals[name][1] += wall
    fps = {name: n / wall for name, (n, wall) in totals.items()}
    out: dict = {"backend": vision.pose.runtime, "network_fps": fps["network"]}
    for key in ("pipelined", "serial"):
        out[f"{key}_fps"] = fps[key]
        out[f"{key}_ratio"] = fps[key] / fps["network"]
        out[f"{key}_stages"] = stage_table(loops[key == "pipelined"])
    out["rounds"], out["chunk"] = rounds, chunk
    print(
        f"throughput {out['backend']}: network {fps['network']:.2f} fps, loop pipelined "
        f"{fps['pipelined']:.2f} fps ({out['pipelined_ratio']:.3f}x), serial "
        f"{fps['serial']:.2f} fps ({out['serial_ratio']:.3f}x); {rounds} rounds of {chunk}"
    )
    return out


def bench_loop(device: str, seconds: float, config_name: str | None = None) -> dict:
    from cbgraph.frontend.backends import missing_packages, runtime_of
    from cbgraph.pipeline.frontends import CameraFrontEnd
    from cbgraph.sample.make import make_sample
    from cbgraph.sources.replay import BagReplaySource

    loaded = load_config(config_name)
    config = with_pose(loaded, device, loaded.frontend.pose.backend)
    weights = config.frontend.pose.weights
    exported = weights is not None and runtime_of(Path(weights)) != "torch"
    with tempfile.TemporaryDirectory() as tmp:
        info = make_sample(tmp, seconds=seconds, rate_hz=15.0)
        t_truth, d_truth = truth_lookup(info.truth_csv)
        results: dict = {
            "recording": {"frames": info.frames, "rate_hz": info.rate_hz, "seconds": info.seconds}
        }
        if exported:  # an exported model (a Jetson's engine): that one only
            backends = [config.frontend.pose.backend]
        else:
            cpu_openvino = device == "cpu" and not missing_packages("openvino")
            backends = ["torch"] + (["openvino"] if cpu_openvino else [])
        results["throughput"] = [
            bench_throughput(with_pose(config, device, b), info.bag, b) for b in backends
        ]
        for mode in ("lockstep", "realtime"):
            clock = MonotonicClock()
            front = CameraFrontEnd(config)
            source = BagReplaySource(info.bag, clock, speed=1.0, source_config=config.source)
            # Warm the network up (first-call setup is not the loop's steady state).
            first = next(iter(source.bag))
            front.measure(first, first.t_ns)
            front.measure(first, first.t_ns + 1)
            front.vision.lock = type(front.vision.lock)(config.frontend.target)
            outputs = []
            if mode == "lockstep":
                feed = LockstepFeed(iter(source.bag), clock)
            else:
                feed = ThreadedFeed(source)
            runner = FrameLoop(
                feed,
                front,
                create(config.estimator),
                config=config.online,
                clock=clock,
                sinks=[outputs.append],
            )
            start = time.perf_counter()
            runner.run()
            wall_s = time.perf_counter() - start
            feed.close()
            fresh = [o for o in outputs if not o.stale]
            t = np.array([o.estimate.t_ns for o in fresh])
            d = np.array([o.estimate.distance_m for o in fresh])
            idx = np.clip(np.searchsorted(t_truth, t), 0, len(t_truth) - 1)
            err = d - d_truth[idx]
            rmse = float(np.sqrt(np.mean(err**2))) if err.size else math.nan
            assert err.size > 0.5 * runner.summary()["frames"], f"{mode}: too few fresh outputs"
            assert rmse < 0.5, f"{mode}: fresh estimates off the ground truth (RMSE {rmse:.3f} m)"
            frames = runner.summary()["frames"]
            results[mode] = {
                "frames_processed": frames,
                "frames_skipped": runner.skipped,
                "fps": frames / wall_s,
                "wall_s": wall_s,
                "rmse_vs_truth_m": rmse,
                "fresh": len(fresh),
                "stages": stage_table(runner),
                "estimator_share": estimator_share(runner),
                "counters": runner.telemetry.counters(),
            }
            print(
                f"loop {mode}: {frames} frames, {runner.skipped} skipped, {frames / wall_s:.2f} fps, "
                f"RMSE {rmse:.3f} m, estimator share median {results[mode]['estimator_share']['median']:.4f}"
            )
            print(runner.report())
    return results


def hour_of_measurements(n_frames: int, rate_hz: float) -> tuple[Iterator[Measurement], np.ndarray]:
    """The `continuous` scenario's measurements tiled forwards and backwards (so the
    distance stays continuous) to `n_frames` frames at `rate_hz`; and the tiled truth."""
    from cbgraph.sim.config import SimConfig
    from cbgraph.sim.run import simulate

    run = simulate("continuous", 0, SimConfig(rate_hz=rate_hz))
    base = run.measurements()
    truth = np.asarray(run.truth_m)
    n = len(base)
    order = np.concatenate([np.arange(n), np.arange(n)[::-1]])
    idx = np.resize(order, n_frames)

    def gen() -> Iterator[Measurement]:
        for k, i in enumerate(idx):
            yield dataclasses.replace(base[i], t_ns=round(k * 1e9 / rate_hz))

    return gen(), truth[idx]


def bench_soak(minutes: int, rate_hz: float = 30.0) -> dict:
    config = load_config()
    frames_per_min = int(round(60 * rate_hz))
    n = frames_per_min * minutes
    measurements, truth = hour_of_measurements(n, rate_hz)
    clock = MonotonicClock()
    online = dataclasses.replace(OnlineConfig(), telemetry_window=frames_per_min)
    sq_err = np.zeros(minutes)
    count = np.zeros(minutes, dtype=np.int64)
    k_out = [0]

    def check(out) -> None:
        k = k_out[0]
        k_out[0] += 1
        if not out.stale:
            m = k // frames_per_min
            sq_err[m] += (out.estimate.distance_m - truth[k]) ** 2
            count[m] += 1

    runner = FrameLoop(
        LockstepFeed(measurements, clock),
        MeasurementFrontEnd(),
        create(config.estimator),
        config=online,
        clock=clock,
        sinks=[check],
    )
    per_minute = []
    start = time.perf_counter()
    for minute in range(minutes):
        runner.run(max_outputs=frames_per_min)
        s = runner.telemetry.summary()
        per_minute.append(
            {
                "minute": minute + 1,
                "estimator_p50_ms": s["estimator"].p50_ms,
                "estimator_p99_ms": s["estimator"].p99_ms,
                "estimator_window_max_ms": s["estimator"].window_max_ms,
                "total_p99_ms": s["total"].p99_ms,
                "rss_mb": rss_mb(),
                "rmse_m": float(np.sqrt(sq_err[minute] / max(count[minute], 1))),
            }
        )
        if minute in (0, minutes - 1) or (minute + 1) % 10 == 0:
            print(
                f"soak minute {minute + 1}: estimator p99 {s['estimator'].p99_ms:.3f} ms, "
                f"RSS {per_minute[-1]['rss_mb']:.1f} MB, RMSE {per_minute[-1]['rmse_m']:.3f} m"
            )
    wall_s = time.perf_counter() - start
    frames = runner.summary()["frames"]
    assert frames == n, f"soak processed {frames} of {n} frames"
    rmse = [p["rmse_m"] for p in per_minute]
    assert max(rmse) < 0.3, (
        f"soak estimates drift from the truth (worst minute RMSE {max(rmse):.3f} m)"
    )
    first, last = per_minute[0], per_minute[-1]
    return {
        "frames": frames,
        "minutes": minutes,
        "wall_s": wall_s,
        "frames_per_s": frames / wall_s,
        "first_minute": first,
        "last_minute": last,
        "max_minute_p99_ms": max(p["estimator_p99_ms"] for p in per_minute),
        "rss_growth_mb": last["rss_mb"] - per_minute[min(1, minutes - 1)]["rss_mb"],
        "per_minute": per_minute,
        "counters": runner.telemetry.counters(),
        "estimator_stats": dataclasses.asdict(runner.estimator.stats),
    }


def write_markdown(path: Path, result: dict) -> None:
    lines = [
        "# Online mode benchmark",
        "",
        f"Machine: {result['machine']}; device: {result['device']} "
        f"({result['device_name']}); command: `{result['command']}`.",
        f"Load average (1, 5, 15 min) at start {result['load_average_start']}, at end "
        f"{result['load_average_end']}: on a shared machine p99 and max are the scheduler's.",
        "",
    ]
    loop = result.get("loop")
    if loop:
        lines += [
            "## Throughput: the bare network against the whole loop, on the same frames",
            "",
            f"The sample recording's frames (640x480): the network alone on the decoded "
            "frames, back to back; the whole loop in lockstep (it reads and decodes each "
            "frame, runs the front end and the smoother), pipelined (`online.pipeline: "
            "true`, the default) and serial. The three in interleaved rounds of 50 frames "
            "(6 rounds, the order rotating), frames over time summed over the rounds; one "
            "backend after the other, in one run.",
            "",
            "| backend | network alone fps | loop pipelined fps | ratio | loop serial fps | ratio |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for r in loop.get("throughput", []):
            lines.append(
                f"| {r['backend']} | {r['network_fps']:.2f} | {r['pipelined_fps']:.2f} | "
                f"{r['pipelined_ratio']:.3f}x | {r['serial_fps']:.2f} | {r['serial_ratio']:.3f}x |"
            )
        lines += [
            "",
            "## The whole loop over the sample recording (real YOLO11n-pose, default config)",
            "",
            f"Recording: {loop['recording']['frames']} frames at {loop['recording']['rate_hz']} Hz.",
            "",
            "| mode | frames | skipped | fps | RMSE vs truth (m) | estimator share (median) |",
            "|---|---|---|---|---|---|",
        ]
        for mode in ("lockstep", "realtime"):
            r = loop[mode]
            lines.append(
                f"| {mode} | {r['frames_processed']} | {r['frames_skipped']} | {r['fps']:.2f} | "
                f"{r['rmse_vs_truth_m']:.3f} | {r['estimator_share']['median']:.4f} |"
            )
        lines += [
            "",
            "Per-stage latency, realtime replay (ms):",
            "",
            "| stage | p50 | p99 | max |",
            "|---|---|---|---|",
        ]
        for stage, s in loop["realtime"]["stages"].items():
            lines.append(f"| {stage} | {s['p50_ms']:.3f} | {s['p99_ms']:.3f} | {s['max_ms']:.3f} |")
        lines += [
            "",
            "Lockstep (every frame back to back, ms):",
            "",
            "| stage | p50 | p99 | max |",
            "|---|---|---|---|",
        ]
        for stage, s in loop["lockstep"]["stages"].items():
            lines.append(f"| {stage} | {s['p50_ms']:.3f} | {s['p99_ms']:.3f} | {s['max_ms']:.3f} |")
    soak = result.get("soak")
    if soak:
        f, last = soak["first_minute"], soak["last_minute"]
        lines += [
            "",
            f"## Soak: {soak['frames']} simulated frames at 30 Hz ({soak['minutes']} min), smoother, no network",
            "",
            f"Ran in {soak['wall_s']:.1f} s ({soak['frames_per_s']:.0f} frames/s).",
            "",
            "| | estimator p50 (ms) | estimator p99 (ms) | RSS (MB) | RMSE (m) |",
            "|---|---|---|---|---|",
            f"| first minute | {f['estimator_p50_ms']:.3f} | {f['estimator_p99_ms']:.3f} | {f['rss_mb']:.1f} | {f['rmse_m']:.3f} |",
            f"| last minute | {last['estimator_p50_ms']:.3f} | {last['estimator_p99_ms']:.3f} | {last['rss_mb']:.1f} | {last['rmse_m']:.3f} |",
            "",
            f"Worst minute p99: {soak['max_minute_p99_ms']:.3f} ms; RSS growth from minute 2 to the last: "
            f"{soak['rss_growth_mb']:+.1f} MB.",
        ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--device", default="cpu", help="cpu, cuda, cuda:0 (the pose network's device)"
    )
    parser.add_argument("--only", choices=("loop", "soak"), default=None)
    parser.add_argument(
        "--config", default=None, help="config of the loop part (default: default.yaml)"
    )
    parser.add_argument("--minutes", type=int, default=60, help="soak length in simulated minutes")
    parser.add_argument("--seconds", type=float, default=10.0, help="sample recording length")
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parent / "results")
    args = parser.parse_args()
    device = "0" if args.device == "cuda" else args.device
    name = device_name(device)
    print(f"device: {args.device} ({name})")
    result: dict = {
        "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}, {os.cpu_count()} cores",
        "device": args.device,
        "device_name": name,
        "command": "python bench/online.py " + " ".join(sys.argv[1:]),
        "load_average_start": os.getloadavg(),
    }
    if args.only in (None, "loop"):
        result["loop"] = bench_loop(device, args.seconds, args.config)
    if args.only in (None, "soak"):
        result["soak"] = bench_soak(args.minutes)
    result["load_average_end"] = os.getloadavg()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    suffix = "" if args.device == "cpu" else f"_{args.device.replace(':', '')}"
    write_json(args.out_dir / f"online{suffix}.json", result)  # strict: a missing value is null
    write_markdown(args.out_dir / f"online{suffix}.md", result)
    print(f"wrote {args.out_dir}/online{suffix}.json and .md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
