"""Errors of the `cbgraph` package that are not the estimator layer's."""

from __future__ import annotations

__all__ = ["CbgraphError", "ConfigError", "InputError"]


class CbgraphError(Exception):
    """Base class of cbgraph's own errors."""


class ConfigError(CbgraphError, ValueError):
    """A configuration file that cannot be loaded; the message names the file and the key."""


class InputError(CbgraphError, ValueError):
    """An input file or stream that cannot be used; the message says which and why."""
