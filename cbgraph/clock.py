"""Clocks the online loop reads: the monotonic clock when flying, a manual one in tests.

All times are integer nanoseconds on the clock's own time base.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol

__all__ = ["Clock", "ManualClock", "MonotonicClock"]


class Clock(Protocol):
    """A source of time for the loop and the paced sources."""

    def now_ns(self) -> int:
        """The current time, nanoseconds."""
        ...

    def sleep_until_ns(self, t_ns: int) -> None:
        """Return once `now_ns() >= t_ns` (at once if that time has passed)."""
        ...


class MonotonicClock:
    """`time.monotonic_ns`: never jumps with NTP or the user setting the wall clock."""

    def now_ns(self) -> int:
        return time.monotonic_ns()

    def sleep_until_ns(self, t_ns: int) -> None:
        remaining = t_ns - time.monotonic_ns()
        if remaining > 0:
            time.sleep(remaining * 1e-9)


class ManualClock:
    """A clock that moves only when told to: `advance`, or `sleep_until_ns` jumping ahead.

    Lets tests run hours of simulated time deterministically, in no real time.
    """

    def __init__(self, start_ns: int = 0) -> None:
        self._now_ns = int(start_ns)
        self._lock = threading.Lock()

    def now_ns(self) -> int:
        return self._now_ns

    def advance(self, dt_ns: int) -> None:
        if dt_ns < 0:
            raise ValueError(f"a clock cannot go back: advance by {dt_ns} ns")
        with self._lock:
            self._now_ns += int(dt_ns)

    def sleep_until_ns(self, t_ns: int) -> None:
        with self._lock:
            self._now_ns = max(self._now_ns, int(t_ns))
