"""Errors of the sources: a recording or frame that cannot be used (`InputError`s, bad
input named clearly), a live source that failed for good, an optional driver not installed."""

from __future__ import annotations

from cbgraph.errors import CbgraphError, InputError

__all__ = [
    "BagError",
    "CorruptFrameError",
    "DependencyMissingError",
    "EncodingError",
    "GroundTruthError",
    "SizeMismatchError",
    "SourceError",
    "StreamError",
    "TopicError",
    "UnsupportedEncodingError",
]


class BagError(InputError):
    """A bag that cannot be opened or read (missing, truncated, corrupt)."""


class TopicError(InputError):
    """A topic the run needs is missing or of the wrong type (the message lists the topics)."""


class EncodingError(InputError):
    """An image whose encoding or format cannot be decoded."""


class GroundTruthError(InputError):
    """Ground truth that cannot be used at all (bad CSV, empty or unordered topic)."""


class StreamError(InputError):
    """What the stream declares (an encoding, a compression format, image sizes that
    disagree) makes every one of its frames unusable: a run stops with this error, rather
    than count every frame as corrupt and end with a table of nothing."""


class UnsupportedEncodingError(EncodingError, StreamError):
    """An image encoding or compression format that cbgraph cannot decode at all."""


class SizeMismatchError(StreamError):
    """Colour, depth and camera_info that disagree about the image size."""


class CorruptFrameError(InputError):
    """A frame that cannot be used (wrong shape or type, non-finite depth); counted, skipped."""


class SourceError(CbgraphError):
    """A live or replayed source failed for good (its cause is chained)."""


class DependencyMissingError(CbgraphError, ImportError):
    """An optional dependency (pyrealsense2, rclpy) is not installed; the message says how."""
