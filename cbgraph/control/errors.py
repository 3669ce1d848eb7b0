"""Errors of the follow controller."""

from __future__ import annotations

from cbgraph.errors import CbgraphError

__all__ = ["ControlError"]


class ControlError(CbgraphError, ValueError):
    """A controller input that cannot be used (bad stamp, estimate from the future)."""
