"""The pipelined frame loop (`OnlineConfig.pipeline`): the next frame's network pass runs on
the worker thread while this frame finishes; the outputs are those of the serial loop, in
order, with the same fault handling."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from cbgraph.clock import MonotonicClock
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.pipeline.records import LoopOutput
from cbgraph.sources.errors import SourceError
from cbgraph.sources.feed import LockstepFeed
from estimators.config import EstimatorConfig
from estimators.registry import create


def run_loop(front, frames, *, pipeline: bool) -> tuple[FrameLoop, list[LoopOutput]]:  # type: ignore[no-untyped-def]
    clock = MonotonicClock()
    outputs: list[LoopOutput] = []
    loop = FrameLoop(
        LockstepFeed(frames, clock),
        front,
        create(EstimatorConfig(kind="smoother")),
        config=dataclasses.replace(OnlineConfig(), pipeline=pipeline),
        clock=clock,
        sinks=[outputs.append],
    )
    loop.run()
    return loop, outputs


def summary(outputs: list[LoopOutput]) -> list[tuple]:  # type: ignore[type-arg]
    return [
        (o.frame_t_ns, o.reason, o.estimate.status, o.estimate.distance_m, o.estimate.variance_m2)
        for o in outputs
    ]


def test_pipelined_outputs_are_the_serial_ones_and_the_stages_overlap(kit) -> None:  # type: ignore[no-untyped-def]
    stamps = kit.stamps_ns(30.0, 1.0)
    serial_front = kit.StagedCentreDepthFrontEnd(stamps)
    _, serial = run_loop(serial_front, [kit.camera_frame(t) for t in stamps], pipeline=False)
    front = kit.StagedCentreDepthFrontEnd(stamps, wait_for_next=True)
    loop, piped = run_loop(front, [kit.camera_frame(t) for t in stamps], pipeline=True)
    assert summary(piped) == summary(serial)
    assert [o.frame_t_ns for o in piped] == stamps
    # every frame but the last finished only after the next one's network pass had begun
    assert front.overlapped == [True] * (len(stamps) - 1)
    assert set(front.infer_threads) == {t for t in front.infer_threads if "cbgraph-net" in t}
    assert set(serial_front.infer_threads) == {threading.current_thread().name}
    assert loop._worker is None  # closed when the feed ended
    assert loop.telemetry.counters()["frames"] == len(stamps)


def test_not_pipelinable_runs_one_stage_after_the_other(kit) -> None:  # type: ignore[no-untyped-def]
    stamps = kit.stamps_ns(30.0, 0.3)
    front = kit.StagedCentreDepthFrontEnd(stamps, pipelinable=False)
    _, outputs = run_loop(front, [kit.camera_frame(t) for t in stamps], pipeline=True)
    assert len(outputs) == len(stamps)
    assert set(front.infer_threads) == {threading.current_thread().name}


def test_faults_on_the_worker_are_answered_in_frame_order(kit) -> None:  # type: ignore[no-untyped-def]
    stamps = kit.stamps_ns(30.0, 0.5)
    bad_net, bad_frame = stamps[4], stamps[7]
    frames = [kit.camera_frame(t) for t in stamps]
    frames[7] = dataclasses.replace(frames[7], depth_m=np.full((6, 8), np.nan, np.float32))
    front = kit.StagedCentreDepthFrontEnd(stamps, fail_at={bad_net})
    loop, outputs = run_loop(front, frames, pipeline=True)
    reasons = {o.frame_t_ns: o.reason for o in outputs}
    assert [o.frame_t_ns for o in outputs] == stamps
    assert reasons[bad_net] == "network_error" and reasons[bad_frame] == "corrupt_frame"
    assert loop.last_errors["network_error"] == "pose network failed: RuntimeError: CUDA error"
    assert loop.last_errors["corrupt_frame"] == "depth holds NaN or infinite values"
    counters = loop.telemetry.counters()
    assert counters["network_error"] == 1 and counters["corrupt_frame"] == 1
    assert all(not o.stale for o in outputs if o.frame_t_ns not in (bad_net, bad_frame))


def test_a_feed_failure_comes_after_the_frame_in_the_network(kit) -> None:  # type: ignore[no-untyped-def]
    stamps = kit.stamps_ns(30.0, 0.2)

    def frames():  # type: ignore[no-untyped-def]
        for t in stamps[:4]:
            yield kit.camera_frame(t)
        raise SourceError("bag: truncated chunk")

    clock = MonotonicClock()
    outputs: list[LoopOutput] = []
    loop = FrameLoop(
        LockstepFeed(frames(), clock),
        kit.StagedCentreDepthFrontEnd(stamps),
        create(EstimatorConfig(kind="smoother")),
        clock=clock,
        sinks=[outputs.append],
    )
    with pytest.raises(SourceError, match=r"^bag: truncated chunk$"):
        loop.run()
    assert [o.frame_t_ns for o in outputs] == stamps[:4]
    loop.close()
