"""Errors of the online mode."""

from __future__ import annotations

from cbgraph.errors import CbgraphError, InputError
from cbgraph.frontend.errors import NetworkError  # raised by the front end, handled here

__all__ = [
    "CorruptFrameError",
    "DependencyMissingError",
    "NetworkError",
    "OnlineError",
    "SourceError",
]


class OnlineError(CbgraphError):
    """Base class of the online mode's errors."""


class SourceError(OnlineError):
    """A live or replayed source failed for good (its cause is chained)."""


class CorruptFrameError(InputError):
    """A frame that cannot be used (wrong shape or type, non-finite depth); counted, skipped."""


class DependencyMissingError(OnlineError, ImportError):
    """An optional dependency (pyrealsense2, rclpy) is not installed; the message says how."""
