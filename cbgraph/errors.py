"""Errors of the `cbgraph` package that are not the estimator layer's."""

from __future__ import annotations

__all__ = ["CbgraphError", "ConfigError", "InputError", "Interrupted"]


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
