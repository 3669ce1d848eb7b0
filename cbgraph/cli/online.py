"""`cbgraph online`: the real-time loop over a live camera, a replayed bag or the simulation.

With `--duration` it stops by itself; without, it runs until Ctrl-C. Either way it prints
the latency summary (p50 / p99 / max per stage) and the skipped-frame count; SIGUSR1 prints
it while running. `--output DIR` writes measurements.csv, estimates.csv (the estimator's
answer to every processed frame, as `cbgraph estimate` writes them), outputs.csv (every
output with its age and staleness) and telemetry.json.
"""

from __future__ import annotations

import argparse
import csv
import math
import signal
from pathlib import Path
from typing import IO, Any

from cbgraph.cli.options import add_config_option, add_confirm_option, with_confirm

__all__ = ["register", "run"]

SOURCES = ("realsense", "bag", "sim")
OUTPUT_COLUMNS = (
    "emitted_ns",
    "t_ns",
    "frame_t_ns",
    "distance_m",
    "variance_m2",
    "rate_mps",
    "age_s",
    "stale",
    "reason",
    "status",
    "identity",
)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "online",
        help="run the real-time loop (RealSense, bag replay or simulation)",
        description="The online fixed-lag mode: newest frame -> front end -> estimator, with "
        "per-stage latency telemetry and counted faults (docs/online.md).",
    )
    p.add_argument("--source", choices=SOURCES, required=True, help="where frames come from")
    p.add_argument("--input", type=Path, default=None, help="the bag to replay (--source bag)")
    add_config_option(p)
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="stop after SECONDS (default: run until Ctrl-C)",
    )
    p.add_argument("--output", type=Path, default=None, help="write CSVs and telemetry.json to DIR")
    p.add_argument("--estimator", default=None, help="override estimator.kind (ekf, smoother)")
    p.add_argument(
        "--speed",
        type=float,
        default=None,
        help="replay/simulation speed factor (default: online.replay_speed)",
    )
    p.add_argument("--scenario", default="continuous", help="simulation scenario (--source sim)")
    p.add_argument("--seed", type=int, default=0, help="simulation seed (--source sim)")
    p.add_argument(
        "--sim-input",
        choices=("measurements", "frames"),
        default="measurements",
        help="simulation: raw frames through the front end's S-H/depth code, or its measurements",
    )
    add_confirm_option(p)
    p.set_defaults(func=run)


class _Files:
    """The --output files, written as the loop goes (flushed per row)."""

    def __init__(self, directory: Path, smoothed: bool) -> None:
        from cbgraph.io.csv_files import EstimateCsvWriter, MeasurementCsvWriter, float_cell

        directory.mkdir(parents=True, exist_ok=True)
        self.directory = directory
        self._handles: list[IO[str]] = [
            open(directory / name, "w", newline="", encoding="utf-8")  # noqa: SIM115 (closed in `close`)
            for name in ("estimates.csv", "outputs.csv", "measurements.csv")
        ]
        self.estimates = EstimateCsvWriter(self._handles[0], smoothed=smoothed)
        self._outputs = csv.writer(self._handles[1], lineterminator="\n")
        self._outputs.writerow(OUTPUT_COLUMNS)
        # The ego column always: a live source may or may not carry the drone's velocity.
        self.measurements = MeasurementCsvWriter(self._handles[2], with_ego=True)
        self._cell = float_cell

    def output(self, out: Any) -> None:
        e = out.estimate
        if out.frame_t_ns is not None and out.measurement is not None:
            # Every frame, faulty ones too (as `cbgraph run`): the estimator's answer to it.
            if e.t_ns == out.frame_t_ns:
                self.estimates.write(e)
            self.measurements.write(out.measurement)
        self._outputs.writerow(
            [
                out.emitted_ns,
                e.t_ns,
                "" if out.frame_t_ns is None else out.frame_t_ns,
                self._cell(e.distance_m),
                self._cell(e.variance_m2),
                self._cell(e.rate_mps),
                f"{out.age_s:.6f}",
                int(out.stale),
                out.reason,
                e.status,
                out.identity,
            ]
        )
        self._handles[1].flush()

    def close(self) -> None:
        for h in self._handles:
            h.close()


def _source(args: argparse.Namespace, config: Any, clock: Any) -> tuple[Any, str]:
    """The frame source and the front-end kind it needs."""
    online = config.online
    speed = args.speed if args.speed is not None else online.replay_speed
    if args.source == "realsense":
        from cbgraph.sources.realsense import RealSenseSource

        return RealSenseSource(online.realsense, clock), "camera"
    if args.source == "bag":
        from cbgraph.sources.replay import BagReplaySource

        if args.input is None:
            raise ValueError("--source bag needs --input BAG")
        return BagReplaySource(
            args.input, clock, speed=speed, source_config=config.source
        ), "camera"
    from cbgraph.sim.config import SimConfig
    from cbgraph.sim.run import simulate
    from cbgraph.sources.replay import SimSource

    sim_config = getattr(config, "sim", None) or SimConfig(rate_hz=online.sim_rate_hz)
    run = simulate(args.scenario, args.seed, sim_config)
    kind = "sim_frames" if args.sim_input == "frames" else "measurements"
    return SimSource(run, clock, kind=args.sim_input, speed=speed), kind


def run(args: argparse.Namespace) -> int:
    from cbgraph.clock import MonotonicClock
    from cbgraph.config import load_config, with_estimator
    from cbgraph.io.json_files import write_json
    from cbgraph.pipeline.frontends import build_front_end
    from cbgraph.pipeline.loop import FrameLoop
    from cbgraph.sources.feed import ThreadedFeed
    from estimators.registry import capabilities, create

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be a positive number of seconds, got {args.duration}")
    config = with_confirm(with_estimator(load_config(args.config), args.estimator), args.confirm)
    clock = MonotonicClock()
    source, front_kind = _source(args, config, clock)
    front_end = build_front_end(config, front_kind)
    smoothed = capabilities(config.estimator.kind).smoothed
    files = _Files(args.output, smoothed) if args.output else None
    sinks: list[Any] = [files.output] if files else []
    if front_kind == "camera" and config.frontend.identity.confirm == "operator":
        # The operator answers on the console (stdin); the loop prompts when a target waits.
        from cbgraph.online.confirm import ConsoleConfirmation

        sinks.append(ConsoleConfirmation(front_end))
    feed = ThreadedFeed(source)
    runner = FrameLoop(
        feed,
        front_end,
        create(config.estimator),
        config=config.online,
        clock=clock,
        sinks=sinks,
    )
    if hasattr(signal, "SIGUSR1"):
        signal.signal(signal.SIGUSR1, lambda *_: print(runner.report(), flush=True))
    completed = False
    try:
        runner.run(duration_s=args.duration)
        completed = True
    finally:
        # Also on Ctrl-C or SIGTERM (`Interrupted`, which `cbgraph.cli.main` turns into exit
        # 130 or 143): the files are closed and the telemetry written, marked incomplete.
        feed.close()
        if files is not None:
            files.close()
            summary = {"completed": completed, **runner.summary()}
            summary["source"] = {
                "kind": args.source,
                "input": str(args.input) if args.input else None,
            }
            write_json(args.output / "telemetry.json", summary)
        print(runner.report())
        if files is not None:
            print(
                f"wrote {files.directory}/measurements.csv, estimates.csv, outputs.csv, "
                "telemetry.json"
            )
    return 0
