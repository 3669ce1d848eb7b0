"""Errors of the recorded sources; all are `InputError`s (bad input, named clearly)."""

from __future__ import annotations

from cbgraph.errors import InputError

__all__ = ["BagError", "EncodingError", "GroundTruthError", "TopicError"]


class BagError(InputError):
    """A bag that cannot be opened or read (missing, truncated, corrupt)."""


class TopicError(InputError):
    """A topic the run needs is missing or of the wrong type (the message lists the topics)."""


class EncodingError(InputError):
    """An image whose encoding or format cannot be decoded."""


class GroundTruthError(InputError):
    """Ground truth that cannot be used at all (bad CSV, empty or unordered topic)."""
