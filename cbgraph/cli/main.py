"""`cbgraph` entry point: dispatches to one module per subcommand.

Each module in `COMMANDS` defines `register(subparsers)`, which adds its parser and sets
`func` to a callable `(args) -> int`. Heavy imports (torch, ultralytics, rosbags) happen
inside those callables, so `cbgraph --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

__all__ = ["COMMANDS", "build_parser", "main"]

# Subcommand modules under cbgraph.cli, in the order `--help` lists them.
COMMANDS: tuple[str, ...] = (
    "estimate",
    "frame",
    "calibrate",
    "follow_sim",
    "online",
    "run",
    "make_sample",
    "demo",
    "simulate",
    "eval",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cbgraph",
        description="Camera-to-body distance for UAV person following (depth + YOLO11-pose).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"cbgraph.cli.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from cbgraph.errors import CbgraphError
    from estimators.errors import EstimatorError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (CbgraphError, EstimatorError, ValueError, OSError) as exc:
        print(f"cbgraph {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
