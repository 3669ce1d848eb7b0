"""Errors raised by the estimator layer."""

from __future__ import annotations

__all__ = ["EstimatorError", "StampError", "UnknownEstimatorError"]


class EstimatorError(Exception):
    """Base class of the estimator layer's errors."""


class StampError(EstimatorError, ValueError):
    """A measurement stamp is not strictly after the previous one."""


class UnknownEstimatorError(EstimatorError, KeyError):
    """An estimator kind that the registry does not know."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])
