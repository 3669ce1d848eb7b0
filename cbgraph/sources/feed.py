"""How frames reach the online loop: always the newest one, never a growing queue.

A `FrameSource` yields `Arrival`s (a frame, its stamp, and when it was captured on the loop's
clock). A `Feed` hands the loop the newest arrival and counts the ones it overtook:

- `ThreadedFeed`: a producer thread drains the source at the source's own rate into a
  one-slot `Mailbox`; a new frame replaces an unread one (counted as skipped).
- `ScheduledFeed`: the same policy on a `ManualClock`, without threads: arrivals become
  available at their `capture_ns`, and the loop's work moves the clock. Deterministic, for
  tests and for running simulated hours in seconds.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

from cbgraph.clock import ManualClock
from cbgraph.sources.errors import SourceError

__all__ = [
    "Arrival",
    "Feed",
    "FrameSource",
    "LockstepFeed",
    "Mailbox",
    "PushFeed",
    "ScheduledFeed",
    "ThreadedFeed",
]


@dataclass(frozen=True, slots=True)
class Arrival:
    """One frame as the loop receives it.

    Attributes:
        frame: the frame record (whatever the front end takes).
        t_ns: the frame's own stamp, nanoseconds, as the estimator must see it (camera or
            bag time; its differences are the true dt).
        capture_ns: when the frame was captured, on the loop's clock, nanoseconds; the age
            of everything derived from it is measured from here.
    """

    frame: Any
    t_ns: int
    capture_ns: int


class FrameSource(Protocol):
    """Yields arrivals at the source's own pace (blocking until the next frame exists)."""

    def __iter__(self) -> Iterator[Arrival]: ...


class Feed(Protocol):
    """What the loop reads frames from."""

    @property
    def skipped(self) -> int:
        """Arrivals replaced by a newer one before the loop took them."""
        ...

    def take(self, timeout_ns: int) -> Arrival | None:
        """The newest unread arrival, waiting at most `timeout_ns`; None when none came.

        Raises:
            SourceError: the source failed (its exception is the cause).
        """
        ...

    @property
    def finished(self) -> bool:
        """True once the source is exhausted and nothing is left to read."""
        ...

    def close(self) -> None: ...


class Mailbox:
    """A one-slot, thread-safe mailbox: `put` replaces an unread item and counts it."""

    def __init__(self) -> None:
        self._item: Arrival | None = None
        self._cond = threading.Condition()
        self.replaced = 0
        self.closed = False

    def put(self, item: Arrival) -> None:
        with self._cond:
            if self._item is not None:
                self.replaced += 1
            self._item = item
            self._cond.notify()

    def close(self) -> None:
        with self._cond:
            self.closed = True
            self._cond.notify_all()

    def get(self, timeout_s: float) -> Arrival | None:
        """The item, waiting up to `timeout_s`; None on timeout or once closed and empty."""
        with self._cond:
            if self._item is None and not self.closed:
                self._cond.wait_for(lambda: self._item is not None or self.closed, timeout_s)
            item, self._item = self._item, None
            return item

    def __len__(self) -> int:
        with self._cond:
            return 0 if self._item is None else 1


class PushFeed:
    """A feed filled from outside (a ROS callback): `push` replaces an unread arrival."""

    def __init__(self) -> None:
        self.mailbox = Mailbox()

    def push(self, arrival: Arrival) -> None:
        self.mailbox.put(arrival)

    @property
    def skipped(self) -> int:
        return self.mailbox.replaced

    def take(self, timeout_ns: int) -> Arrival | None:
        return self.mailbox.get(timeout_ns * 1e-9)

    @property
    def finished(self) -> bool:
        return self.mailbox.closed and len(self.mailbox) == 0

    def close(self) -> None:
        self.mailbox.close()


class LockstepFeed:
    """Every frame, one at a time, read when the loop asks (nothing is ever skipped):
    throughput runs and soaks, where the loop should see each frame as fast as it can.
    `capture_ns` is the time of the read, on `clock`."""

    skipped = 0

    def __init__(self, frames: Iterable[Any], clock: Any, stamp_ns: Any = None) -> None:
        self._it = iter(frames)
        self._clock = clock
        self._stamp = stamp_ns if stamp_ns is not None else (lambda f: f.t_ns)
        self._done = False

    def take(self, timeout_ns: int) -> Arrival | None:
        if self._done:
            return None
        try:
            frame = next(self._it)
        except StopIteration:
            self._done = True
            return None
        return Arrival(frame=frame, t_ns=int(self._stamp(frame)), capture_ns=self._clock.now_ns())

    @property
    def finished(self) -> bool:
        return self._done

    def close(self) -> None:
        self._done = True


class ThreadedFeed:
    """A producer thread reading `source` into a one-slot mailbox (see the module doc)."""

    def __init__(self, source: FrameSource, *, name: str = "cbgraph-frames") -> None:
        self._source = source
        self.mailbox = Mailbox()
        self._error: BaseException | None = None
        self._done = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._produce, name=name, daemon=True)
        self._thread.start()

    def _produce(self) -> None:
        try:
            for arrival in self._source:
                if self._stop.is_set():
                    break
                self.mailbox.put(arrival)
        except BaseException as exc:  # reported to the loop by `take`
            self._error = exc
        finally:
            self._done.set()
            self.mailbox.close()
            close = getattr(self._source, "close", None)
            if callable(close):
                close()

    @property
    def skipped(self) -> int:
        return self.mailbox.replaced

    def take(self, timeout_ns: int) -> Arrival | None:
        item = self.mailbox.get(timeout_ns * 1e-9)
        if item is None and self._error is not None:
            raise SourceError(f"frame source failed: {self._error}") from self._error
        return item

    @property
    def finished(self) -> bool:
        return self._done.is_set() and len(self.mailbox) == 0

    def wait_until_drained(self, timeout_s: float | None = None) -> bool:
        """Block until the producer has read the whole source (tests, finite sources)."""
        return self._done.wait(timeout_s)

    def close(self) -> None:
        """Ask the producer to stop after its current frame (a live source may block until
        its next frame or its own timeout)."""
        self._stop.set()
        request_stop = getattr(self._source, "request_stop", None)
        if callable(request_stop):  # a live source blocked in its wait leaves it sooner
            request_stop()
        self._thread.join(timeout=2.0)


class ScheduledFeed:
    """The newest-frame policy on a manual clock, no threads (see the module doc).

    `arrivals` must come in `capture_ns` order; it is read lazily (one ahead), so an
    hour-long stream needs no memory.
    """

    def __init__(self, arrivals: Iterable[Arrival], clock: ManualClock) -> None:
        self._it = iter(arrivals)
        self._clock = clock
        self._next: Arrival | None = None
        self._exhausted = False
        self.skipped = 0
        self._last_capture_ns: int | None = None
        self._pull()

    def _pull(self) -> None:
        try:
            self._next = next(self._it)
        except StopIteration:
            self._next = None
            self._exhausted = True
            return
        if self._last_capture_ns is not None and self._next.capture_ns < self._last_capture_ns:
            raise SourceError(
                f"arrivals out of order: capture {self._next.capture_ns} ns after "
                f"{self._last_capture_ns} ns"
            )
        self._last_capture_ns = self._next.capture_ns

    def take(self, timeout_ns: int) -> Arrival | None:
        now = self._clock.now_ns()
        if self._next is None:
            return None
        if self._next.capture_ns > now:
            wake = now + timeout_ns
            if self._next.capture_ns > wake:
                self._clock.sleep_until_ns(wake)
                return None
            self._clock.sleep_until_ns(self._next.capture_ns)
            now = self._clock.now_ns()
        # Everything captured by now is available; keep the newest, count the rest.
        newest = self._next
        self._pull()
        while self._next is not None and self._next.capture_ns <= now:
            self.skipped += 1
            newest = self._next
            self._pull()
        return newest

    @property
    def finished(self) -> bool:
        return self._exhausted and self._next is None

    def close(self) -> None:
        self._next = None
        self._exhausted = True
