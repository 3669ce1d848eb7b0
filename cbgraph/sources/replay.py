"""Paced sources for the online loop: a bag replayed at its recorded rate (or faster by a
factor) and the simulation at a set rate. Each yields `Arrival`s on the loop's clock.

The live camera is `cbgraph.sources.realsense.RealSenseSource`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

from cbgraph.clock import Clock
from cbgraph.sources.feed import Arrival

__all__ = ["BagReplaySource", "SimSource", "paced"]

T = TypeVar("T")
_RESTART_NS = 1_000_000_000  # a step back this large starts the pacing anew


def paced(
    items: Iterable[T],
    stamp_ns: Callable[[T], int],
    clock: Clock,
    *,
    speed: float = 1.0,
    start_ns: int | None = None,
) -> Iterator[Arrival]:
    """`items` released on `clock` at the pace of their stamps divided by `speed`.

    Item k is released at start + (t_k - t_0) / speed and its `capture_ns` is that time
    (a replay's "capture" is its release); its `t_ns` stays the recorded stamp, so the
    estimator sees the recorded dt whatever the speed. `speed=math.inf` releases at once.
    A stamp before its predecessor by up to a second is released at once, never waited for
    backwards; one further back (a camera restart, a looped bag) starts a new stretch, paced
    from one interval (the last one seen) after the previous release.
    """
    if not speed > 0:
        raise ValueError(f"replay speed must be positive, got {speed}")
    t0: int | None = None
    base = 0
    previous_ns: int | None = None
    last_due: int | None = None
    last_step_ns = 0
    for item in items:
        t_ns = int(stamp_ns(item))
        if previous_ns is not None and t_ns < previous_ns - _RESTART_NS:
            t0 = None  # a new stream
            start_ns = None if last_due is None else last_due + max(last_step_ns, 1)
        elif previous_ns is not None and t_ns > previous_ns:
            last_step_ns = round((t_ns - previous_ns) / speed) if not math.isinf(speed) else 0
        previous_ns = t_ns
        if t0 is None:
            t0 = t_ns
            base = clock.now_ns() if start_ns is None else start_ns
        if math.isinf(speed):
            yield Arrival(frame=item, t_ns=t_ns, capture_ns=clock.now_ns())
            continue
        due = base + round((t_ns - t0) / speed)
        clock.sleep_until_ns(due)
        last_due = due
        yield Arrival(frame=item, t_ns=t_ns, capture_ns=due)


class BagReplaySource:
    """A recorded run (ROS 2 or ROS 1 bag) replayed through `cbgraph.sources.bag.BagSource`.

    Frames are `cbgraph.sources.bag.LazyFrame` records; pairing and intrinsics are the bag
    source's (its `stats` count unpaired frames). They are decoded on first access, in the
    loop's thread, so a frame the feed skips (the loop fell behind) is never decoded
    (`stats.decoded` counts the ones that were); an undecodable frame then surfaces as the
    loop's counted corrupt frame instead of ending the replay.
    """

    def __init__(
        self,
        path: Path | str,
        clock: Clock,
        *,
        speed: float = 1.0,
        source_config: Any = None,
    ) -> None:
        from cbgraph.sources.bag import BagSource

        if not speed > 0:
            raise ValueError(f"replay speed must be positive, got {speed}")
        self.bag = BagSource(path, source_config, lazy=True)
        self.clock = clock
        self.speed = speed

    @property
    def stats(self) -> Any:
        return self.bag.stats

    def __iter__(self) -> Iterator[Arrival]:
        return paced(iter(self.bag), lambda f: f.t_ns, self.clock, speed=self.speed)

    def close(self) -> None:
        self.bag.close()


class SimSource:
    """The simulation released at its frame rate (`simulate(...)`'s stamps), or faster.

    kind: `frames` yields `cbgraph.sim.run.SimFrame` raw inputs (keypoints and aligned
    depth, for a front end without the network); `measurements` yields the run's
    `Measurement`s (for the estimator alone, e.g. the soak).
    """

    def __init__(
        self, run: Any, clock: Clock, *, kind: str = "measurements", speed: float = 1.0
    ) -> None:
        if kind not in ("frames", "measurements"):
            raise ValueError(f"unknown sim source kind {kind!r}; known kinds: frames, measurements")
        self.run = run
        self.clock = clock
        self.kind = kind
        self.speed = speed
        # The measurements come as one list: computed now, before the clock starts.
        self._measurements = run.measurements() if kind == "measurements" else None

    def __iter__(self) -> Iterator[Arrival]:
        items: Iterable[Any] = (
            self.run.frames() if self._measurements is None else self._measurements
        )
        return paced(items, lambda f: f.t_ns, self.clock, speed=self.speed)
