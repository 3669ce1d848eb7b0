"""`cbgraph` entry point: dispatches to one module per subcommand.

Each module in `COMMANDS` defines `register(subparsers)`, which adds its parser and sets
`func` to a callable `(args) -> int`. Heavy imports (torch, ultralytics, rosbags) happen
inside those callables, so `cbgraph --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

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
    "export",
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
    previous = _raise_on_signals()
    try:
        return int(args.func(args))
    except (CbgraphError, EstimatorError, ValueError, OSError) as exc:
        print(f"cbgraph {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        signum = int(getattr(exc, "signum", signal.SIGINT))
        print(
            f"cbgraph {args.command}: interrupted by {signal.Signals(signum).name}; "
            "the outputs written so far are closed and readable",
            file=sys.stderr,
        )
        return 128 + signum
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _raise_on_signals() -> dict[int, Any]:
    """SIGINT and SIGTERM raise `Interrupted` in the main thread (once: a second one during
    the clean-up is ignored, so that it cannot cut a bag's closing short). Returns the
    handlers they replaced. Off the main thread (a test runner's worker) nothing changes."""
    from cbgraph.errors import deliver_interrupt

    if threading.current_thread() is not threading.main_thread():
        return {}

    def handler(signum: int, _frame: Any) -> None:
        for s in _SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        deliver_interrupt(signum)  # raises `Interrupted`, at the latest after a held block

    return {s: signal.signal(s, handler) for s in _SIGNALS}


_SIGNALS = (signal.SIGINT, signal.SIGTERM)


if __name__ == "__main__":
    sys.exit(main())
