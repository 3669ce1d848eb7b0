"""Outlier gates on the depth reading, shared by every estimator.

Each gate answers one question per depth reading: use it, or run only the prediction.
"""

from __future__ import annotations

from collections import deque
from typing import Protocol

from estimators.config import GateConfig

__all__ = ["ChiSquareGate", "Gate", "NoGate", "PaperDerivativeGate", "make_gate"]


class Gate(Protocol):
    """Decides whether a depth reading is an inlier."""

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        """True to use the reading.

        Args:
            t_ns: stamp of the reading, nanoseconds.
            depth_m: the reading, metres.
            innovation_m: reading minus predicted distance, metres.
            innovation_variance_m2: S = H P H^T + R of that innovation, m^2.
        """
        ...

    def reset(self) -> None: ...


class NoGate:
    """Accepts every reading."""

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        return True

    def reset(self) -> None:
        pass


class ChiSquareGate:
    """Rejects a reading whose normalised innovation y^2 / S exceeds a chi-square threshold
    (one degree of freedom), as robot_localization's Mahalanobis gate does."""

    def __init__(self, threshold: float) -> None:
        if threshold <= 0:
            raise ValueError(f"chi2_threshold must be positive, got {threshold}")
        self.threshold = threshold

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        return innovation_m * innovation_m <= self.threshold * innovation_variance_m2

    def reset(self) -> None:
        pass


class PaperDerivativeGate:
    """The paper's Algorithm 2, taken literally.

    The derivative of consecutive depth readings, d_k = (z_k - z_{k-1}) / dt, is an outlier
    when |d_k| > factor * |mean(d over the last `window` derivatives)|. The window holds
    every derivative, flagged or not ("the mean of the deviations in the last 10 samples"),
    and z_{k-1} is the previous reading whether or not it was used. With no earlier
    derivative there is nothing to compare with, and the reading is accepted.
    """

    def __init__(self, factor: float, window: int) -> None:
        if factor <= 0 or window < 1:
            raise ValueError(f"paper gate needs factor > 0 and window >= 1, got {factor}, {window}")
        self.factor = factor
        self.window = window
        self._derivatives: deque[float] = deque(maxlen=window)
        self._last: tuple[int, float] | None = None

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        last, self._last = self._last, (t_ns, depth_m)
        if last is None:
            return True
        dt_s = (t_ns - last[0]) * 1e-9
        derivative = (depth_m - last[1]) / dt_s
        history = list(self._derivatives)
        self._derivatives.append(derivative)
        if not history:
            return True
        mean = sum(history) / len(history)
        return abs(derivative) <= self.factor * abs(mean)

    def reset(self) -> None:
        self._derivatives.clear()
        self._last = None


def make_gate(config: GateConfig) -> Gate:
    """The gate the config names."""
    if config.kind == "paper":
        return PaperDerivativeGate(config.paper_factor, config.paper_window)
    if config.kind == "chi2":
        return ChiSquareGate(config.chi2_threshold)
    if config.kind == "none":
        return NoGate()
    raise ValueError(f"unknown gate kind {config.kind!r}; known kinds: chi2, none, paper")
