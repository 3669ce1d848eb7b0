"""Frame streams on a manual clock, and a front end whose cost moves that clock."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from cbgraph.camera import CameraIntrinsics
from cbgraph.clock import ManualClock
from cbgraph.frontend.errors import NetworkError
from cbgraph.sources.bag import Frame
from cbgraph.sources.feed import Arrival
from estimators.records import Measurement

CAMERA = CameraIntrinsics(8, 6, 6.0, 6.0, 4.0, 3.0)


def stamps_ns(rate_hz: float, duration_s: float, t0_s: float = 0.0) -> list[int]:
    """Stamps of a camera at `rate_hz` from t0 for `duration_s` (both ends inclusive)."""
    n = int(round(duration_s * rate_hz)) + 1
    return [round((t0_s + k / rate_hz) * 1e9) for k in range(n)]


def truth_m(t_ns: int) -> float:
    """The person walking away at 0.5 m/s from 3 m."""
    return 3.0 + 0.5 * t_ns * 1e-9


def camera_frame(t_ns: int, depth_m: float | None = None) -> Frame:
    """A tiny real `Frame`: grey colour, depth filled with the distance."""
    d = truth_m(t_ns) if depth_m is None else depth_m
    return Frame(
        t_ns=t_ns,
        color=np.full((6, 8, 3), 128, dtype=np.uint8),
        depth_m=np.full((6, 8), d, dtype=np.float32),
        intrinsics=CAMERA,
        depth_t_ns=t_ns,
    )


def arrivals(stamps: list[int], make=camera_frame) -> Iterator[Arrival]:
    """Frames captured at their stamps (the manual clock and the camera share a time base)."""
    for t in stamps:
        yield Arrival(frame=make(t), t_ns=t, capture_ns=t)


@dataclass
class CentreDepthFrontEnd:
    """Reads the depth at the image centre as the depth reading (and, with
    `keypoint=True`, the same value as the keypoint reading); `network_ns` of the clock is
    the "network", `rest_ns` the rest. `fail_at` stamps raise in the network."""

    clock: ManualClock
    network_ns: int = 0
    rest_ns: int = 0
    fail_at: set[int] = field(default_factory=set)
    last_network_ns: int = 0
    calls: int = 0

    def measure(self, frame: Frame, t_ns: int) -> Measurement:
        self.calls += 1
        self.clock.advance(self.network_ns)
        self.last_network_ns = self.network_ns
        if t_ns in self.fail_at:
            raise NetworkError(
                "pose network failed: RuntimeError: CUDA error: an illegal memory access"
            )
        self.clock.advance(self.rest_ns)
        h, w = frame.depth_m.shape
        d = float(frame.depth_m[h // 2, w // 2])
        return Measurement(t_ns=t_ns, depth_m=d, keypoint_m=d, depth_valid_count=1)


@dataclass
class StagedCentreDepthFrontEnd:
    """`CentreDepthFrontEnd` in the two stages of `StagedFrontEnd`, on real threads: `infer`
    notes which thread ran it and sets the frame's `started` event; with `wait_for_next`,
    `finish` of frame k waits (at most 5 s) for frame k+1's `infer` to start and records
    whether it did, which shows the overlap without timing anything."""

    stamps: list[int]
    fail_at: set[int] = field(default_factory=set)
    wait_for_next: bool = False
    pipelinable: bool = True
    last_network_ns: int = 0
    last_report: object = None
    infer_threads: list[str] = field(default_factory=list)
    overlapped: list[bool] = field(default_factory=list)

    def __post_init__(self) -> None:
        import threading

        self.started = {t: threading.Event() for t in self.stamps}

    def infer(self, frame: Frame) -> float:
        import threading

        self.infer_threads.append(threading.current_thread().name)
        self.started[frame.t_ns].set()
        if frame.t_ns in self.fail_at:
            raise NetworkError("pose network failed: RuntimeError: CUDA error")
        h, w = frame.depth_m.shape
        return float(frame.depth_m[h // 2, w // 2])

    def finish(self, frame: Frame, inferred: float, t_ns: int) -> Measurement:
        if self.wait_for_next:
            i = self.stamps.index(frame.t_ns)
            if i + 1 < len(self.stamps):
                self.overlapped.append(self.started[self.stamps[i + 1]].wait(5.0))
        self.last_network_ns = 1
        return Measurement(t_ns=t_ns, depth_m=inferred, keypoint_m=inferred, depth_valid_count=1)

    def measure(self, frame: Frame, t_ns: int) -> Measurement:
        return self.finish(frame, self.infer(frame), t_ns)
