"""Errors of the vision front end."""

from __future__ import annotations

from cbgraph.errors import CbgraphError, InputError

__all__ = [
    "FrontendError",
    "InputError",
    "NetworkError",
    "OutOfModelRangeError",
    "WeightsNotFoundError",
]


class FrontendError(CbgraphError):
    """Base class of the front end's own errors."""


class WeightsNotFoundError(FrontendError, FileNotFoundError):
    """The pose weights are nowhere to be found; the message says how to get them."""


class OutOfModelRangeError(FrontendError, ValueError):
    """A monocular model was asked for a distance outside the S-H lengths it is defined for."""


class NetworkError(FrontendError):
    """The pose network raised while processing a frame (its exception is chained)."""
