"""`cbgraph make-sample`: write the sample recording (a simulated run with a real person)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "make-sample",
        help="write the sample recording (RealSense-style bag from a simulated run)",
        description="Write DIR/cbgraph_sample (ROS 2 bag; cbgraph_sample.bag for ros1) with "
        "colour (a real person from ultralytics' bus.jpg composited at the simulated "
        "distance), aligned depth, camera_info and motion-capture poses, plus "
        "DIR/cbgraph_sample_truth.csv (t_ns,distance_m).",
    )
    p.add_argument("--output", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--storage", choices=("sqlite3", "mcap", "ros1"), default="sqlite3")
    p.add_argument("--seconds", type=float, default=10.0, help="length, seconds (default 10)")
    p.add_argument("--seed", type=int, default=2, help="simulation seed (default 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cbgraph.sample.make import make_sample

    info = make_sample(args.output, storage=args.storage, seconds=args.seconds, seed=args.seed)
    size = sum(
        p.stat().st_size
        for p in ([info.bag] if info.bag.is_file() else info.bag.rglob("*"))
        if p.is_file()
    )
    print(
        f"{info.frames} frames at {info.rate_hz:g} Hz -> {info.bag} ({size / 1e6:.1f} MB); "
        f"truth {info.truth_csv}"
    )
    return 0
