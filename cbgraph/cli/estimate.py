"""`cbgraph estimate`: run the configured estimator over a measurement CSV."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from cbgraph.cli.options import add_config_option

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "estimate",
        help="run the configured estimator over a measurement CSV",
        description="Run the estimator over IN.csv (t_ns,keypoint_m,keypoint_sigma_m,depth_m,"
        "depth_sigma_m) and write one estimate row per input row to OUT.csv.",
    )
    add_config_option(p)
    p.add_argument("--measurements", type=Path, required=True, help="input measurement CSV")
    p.add_argument("--output", type=Path, required=True, help="output estimate CSV")
    p.add_argument("--estimator", default=None, help="override estimator.kind (ekf, smoother)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cbgraph.config import load_config, with_estimator
    from cbgraph.io.atomic import atomic_text, refuse_overwriting_input
    from cbgraph.io.csv_files import EstimateCsvWriter, read_measurements
    from cbgraph.pipeline.evaluate import evaluate
    from estimators.registry import capabilities

    refuse_overwriting_input(args.output, args.measurements)
    config = with_estimator(load_config(args.config), args.estimator)
    data = read_measurements(args.measurements)
    kind = config.estimator.kind
    # Written beside the target and renamed into place at the end: an interrupted run
    # leaves the previous OUT.csv as it was, never a truncated one that still parses.
    with atomic_text(args.output) as handle:
        writer = EstimateCsvWriter(handle, smoothed=capabilities(kind).smoothed)
        estimates, loop = evaluate({kind: config.estimator}, data.measurements)
        for e in estimates[kind]:
            writer.write(e)
    for cell in data.bad_cells:
        print(f"{args.measurements}: {cell}: read as a missing reading", file=sys.stderr)
    for fault, message in loop.last_errors.items():
        if fault == "estimator_error":
            n = loop.telemetry.counters()[fault]
            print(f"{args.measurements}: {n} estimator error(s), last: {message}", file=sys.stderr)
    stats = loop.estimators[kind].stats
    counters = ", ".join(f"{k} {v}" for k, v in dataclasses.asdict(stats).items())
    resets = loop.telemetry.counters().get("stamp_resets", 0)
    print(
        f"{len(data.measurements)} rows -> {args.output} ({kind}); "
        f"bad cells {len(data.bad_cells)}; {counters}"
        + (f"; stamp resets {resets}" if resets else "")
    )
    return 0
