"""Errors of the `cbgraph` package that are not the estimator layer's."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = [
    "CbgraphError",
    "ConfigError",
    "InputError",
    "Interrupted",
    "deliver_interrupt",
    "interrupts_held",
]


class CbgraphError(Exception):
    """Base class of cbgraph's own errors."""


class ConfigError(CbgraphError, ValueError):
    """A configuration file that cannot be loaded; the message names the file and the key."""


class InputError(CbgraphError, ValueError):
    """An input file or stream that cannot be used; the message says which and why."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: raised in the main thread so that every `finally` closes
    its writers (bags, CSVs) and writes its summary before the command exits 128 + signum.
    A KeyboardInterrupt, so code that handles Ctrl-C handles SIGTERM the same way."""

    def __init__(self, signum: int) -> None:
        import signal

        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)


class _Hold:
    """How many `interrupts_held` blocks are open, and a signal that arrived in one."""

    depth = 0
    pending: int | None = None


def deliver_interrupt(signum: int) -> None:
    """Raise `Interrupted(signum)` now, or, inside `interrupts_held`, when the block ends
    (what `cbgraph.cli.main`'s SIGINT and SIGTERM handler calls)."""
    if _Hold.depth > 0:
        _Hold.pending = int(signum)
        return
    raise Interrupted(signum)


@contextmanager
def interrupts_held() -> Iterator[None]:
    """A block a signal does not cut in two: an `Interrupted` that arrives inside it is
    raised when the outermost block ends (one frame's rows then reach every output file,
    or none do)."""
    _Hold.depth += 1
    try:
        yield
    finally:
        _Hold.depth -= 1
    if _Hold.depth == 0 and _Hold.pending is not None:
        signum, _Hold.pending = _Hold.pending, None
        raise Interrupted(signum)
