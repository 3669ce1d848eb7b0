"""Errors of the `cbgraph` package that are not the estimator layer's."""

from __future__ import annotations

from cbgraph.config.loader import ConfigError

__all__ = ["CbgraphError", "ConfigError", "InputError"]


class CbgraphError(Exception):
    """Base class of cbgraph's own errors."""


class InputError(CbgraphError, ValueError):
    """An input file or stream that cannot be used; the message says which and why."""
