"""Per-stage latency telemetry with flat memory: a fixed-size ring buffer per stage.

Quantiles (p50, p99) and the window's max come from the last `window` samples; the count,
the mean and the all-time max cover the whole run. Memory does not grow with the run length.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["STAGES", "LatencyTelemetry", "RingBuffer", "StageSummary", "format_summary"]

# capture: frame capture to the loop taking it (transport and waiting in the mailbox);
# network: the pose network; frontend: the rest of the front end (S-H line, depth sampling,
# monocular model); estimator: the estimator update; output: the sinks (CSV, publishers);
# total: capture to the end of output.
STAGES: tuple[str, ...] = ("capture", "network", "frontend", "estimator", "output", "total")


class RingBuffer:
    """The last `capacity` int64 samples, oldest first in `values()`."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"ring buffer capacity must be at least 1, got {capacity}")
        self._data = np.zeros(capacity, dtype=np.int64)
        self._next = 0
        self._size = 0

    @property
    def capacity(self) -> int:
        return int(self._data.size)

    def __len__(self) -> int:
        return self._size

    def append(self, value: int) -> None:
        self._data[self._next] = value
        self._next = (self._next + 1) % self._data.size
        self._size = min(self._size + 1, self._data.size)

    def values(self) -> NDArray[np.int64]:
        """A copy of the samples held, oldest first."""
        if self._size < self._data.size:
            held: NDArray[np.int64] = self._data[: self._size].copy()
            return held
        ordered: NDArray[np.int64] = np.concatenate(
            (self._data[self._next :], self._data[: self._next])
        )
        return ordered


@dataclass(frozen=True)
class StageSummary:
    """One stage's latency, milliseconds. Quantiles and `window_max_ms` over the window."""

    count: int
    window: int
    p50_ms: float
    p99_ms: float
    window_max_ms: float
    max_ms: float
    mean_ms: float


class _Stage:
    def __init__(self, window: int) -> None:
        self.ring = RingBuffer(window)
        self.count = 0
        self.total_ns = 0
        self.max_ns = 0

    def add(self, value_ns: int) -> None:
        self.ring.append(value_ns)
        self.count += 1
        self.total_ns += value_ns
        self.max_ns = max(self.max_ns, value_ns)

    def summary(self) -> StageSummary:
        values = self.ring.values()
        if values.size == 0:
            nan = float("nan")
            return StageSummary(0, 0, nan, nan, nan, nan, nan)
        # numpy's default (linear interpolation between order statistics).
        p50, p99 = np.percentile(values, [50.0, 99.0])
        return StageSummary(
            count=self.count,
            window=int(values.size),
            p50_ms=float(p50) * 1e-6,
            p99_ms=float(p99) * 1e-6,
            window_max_ms=float(values.max()) * 1e-6,
            max_ms=self.max_ns * 1e-6,
            mean_ms=self.total_ns / self.count * 1e-6,
        )


class LatencyTelemetry:
    """Latency per stage (nanoseconds in, milliseconds out) and named event counters.

    Thread-safe: the loop records while another thread (a signal handler, a ROS timer)
    asks for a summary.
    """

    def __init__(self, window: int = 4096, stages: tuple[str, ...] = STAGES) -> None:
        self.window = window
        self._stages = {name: _Stage(window) for name in stages}
        self._counters: dict[str, int] = {}
        self._lock = threading.Lock()

    @property
    def stages(self) -> tuple[str, ...]:
        return tuple(self._stages)

    def record(self, latencies_ns: Mapping[str, int]) -> None:
        """Add one frame's latencies; every key must be a known stage."""
        with self._lock:
            for name, value in latencies_ns.items():
                try:
                    stage = self._stages[name]
                except KeyError:
                    raise ValueError(
                        f"unknown telemetry stage {name!r}; known stages: {', '.join(self._stages)}"
                    ) from None
                stage.add(int(value))

    def count(self, name: str, n: int = 1) -> None:
        """Add `n` to the counter `name`."""
        with self._lock:
            self._counters[name] = self._counters.get(name, 0) + n

    def counters(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counters)

    def summary(self) -> dict[str, StageSummary]:
        with self._lock:
            return {name: stage.summary() for name, stage in self._stages.items()}

    def window_values_ns(self, stage: str) -> NDArray[np.int64]:
        """The samples of `stage` now in the window, oldest first (for tests and benches)."""
        with self._lock:
            return self._stages[stage].ring.values()

    def to_json(self) -> dict[str, Any]:
        """Stages and counters as plain data (NaN for a stage never measured)."""
        return {
            "window": self.window,
            "stages": {name: asdict(s) for name, s in self.summary().items()},
            "counters": self.counters(),
        }


def format_summary(summary: Mapping[str, StageSummary]) -> str:
    """A fixed-width table: one row per stage, p50 / p99 / max in milliseconds."""
    lines = [f"{'stage':<10} {'count':>8} {'p50 ms':>9} {'p99 ms':>9} {'max ms':>9}"]
    for name, s in summary.items():
        lines.append(f"{name:<10} {s.count:>8d} {s.p50_ms:>9.3f} {s.p99_ms:>9.3f} {s.max_ms:>9.3f}")
    return "\n".join(lines)
