"""Feeds: the newest frame only, skipped frames counted, nothing queued."""

from __future__ import annotations

import gc
import threading
import weakref

import pytest

from cbgraph.clock import ManualClock
from cbgraph.sources.errors import SourceError
from cbgraph.sources.feed import Arrival, Mailbox, PushFeed, ScheduledFeed, ThreadedFeed


class Payload:
    """A frame stand-in that can be weakly referenced (to see what is still held)."""

    def __init__(self, k: int) -> None:
        self.k = k


def test_mailbox_replaces_and_counts() -> None:
    box = Mailbox()
    for k in range(5):
        box.put(Arrival(Payload(k), k, k))
    assert len(box) == 1 and box.replaced == 4
    got = box.get(0.0)
    assert got is not None and got.t_ns == 4
    assert box.get(0.0) is None


def test_threaded_feed_keeps_only_the_newest_frame() -> None:
    n = 1000
    refs: list[weakref.ref[Payload]] = []

    def source():
        for k in range(n):
            p = Payload(k)
            refs.append(weakref.ref(p))
            yield Arrival(p, k, k)

    feed = ThreadedFeed(source())
    assert feed.wait_until_drained(10.0)  # the producer never waited for the consumer
    gc.collect()
    alive = [r() for r in refs if r() is not None]
    assert [p.k for p in alive] == [n - 1]  # no queue: every older frame is gone
    got = feed.take(0)
    assert got is not None and got.t_ns == n - 1
    assert feed.skipped == n - 1
    assert feed.take(0) is None and feed.finished


def test_threaded_feed_reports_a_failing_source() -> None:
    def source():
        yield Arrival(Payload(0), 0, 0)
        raise RuntimeError("Frame didn't arrive within 5000")

    feed = ThreadedFeed(source())
    feed.wait_until_drained(10.0)
    assert feed.take(0) is not None
    with pytest.raises(SourceError, match="frame source failed: Frame didn't arrive within 5000"):
        feed.take(0)


def test_push_feed_from_another_thread() -> None:
    feed = PushFeed()
    t = threading.Thread(target=lambda: [feed.push(Arrival(Payload(k), k, k)) for k in range(50)])
    t.start()
    t.join()
    got = feed.take(0)
    assert got is not None and got.t_ns == 49 and feed.skipped == 49
    feed.close()
    assert feed.take(0) is None and feed.finished


def test_scheduled_feed_takes_the_newest_available() -> None:
    clock = ManualClock()
    feed = ScheduledFeed((Arrival(Payload(k), k * 10, k * 10) for k in range(10)), clock)
    first = feed.take(5)
    assert first is not None and first.t_ns == 0 and feed.skipped == 0
    clock.advance(35)  # frames 10, 20, 30 have arrived meanwhile
    got = feed.take(5)
    assert got is not None and got.t_ns == 30 and feed.skipped == 2
    # nothing within the timeout: the clock moves to the timeout and the answer is None
    assert feed.take(4) is None and clock.now_ns() == 39
    got = feed.take(100)  # waits for frame 40
    assert got is not None and got.t_ns == 40 and clock.now_ns() == 40


def test_scheduled_feed_rejects_out_of_order_arrivals() -> None:
    clock = ManualClock()
    items = [Arrival(Payload(0), 0, 10), Arrival(Payload(1), 1, 5)]
    feed = ScheduledFeed(items, clock)
    with pytest.raises(SourceError, match="arrivals out of order: capture 5 ns after 10 ns"):
        feed.take(100)


def test_manual_clock_never_goes_back() -> None:
    clock = ManualClock(100)
    clock.sleep_until_ns(50)
    assert clock.now_ns() == 100
    with pytest.raises(ValueError, match="a clock cannot go back: advance by -1 ns"):
        clock.advance(-1)
