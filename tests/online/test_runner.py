"""The online loop on a manual clock: skips, stamps and ages against a naive schedule, and
every fault (a 3 s dropout, corrupt frames, a network exception, an estimator failure)
reported, held stale with growing variance, and recovered from."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from cbgraph.clock import ManualClock
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.pipeline.records import LoopOutput, grow_stale
from cbgraph.sources.feed import ScheduledFeed
from estimators.config import EstimatorConfig
from estimators.records import Estimate, Measurement
from estimators.registry import REGISTRY, create

KINDS = sorted(REGISTRY)
MS = 1_000_000


def make_runner(
    kit,
    stamps,
    *,
    kind="smoother",
    network_ns=6 * MS,
    rest_ns=4 * MS,
    make=None,
    estimator=None,
    config=None,
    fail_at=(),
):
    clock = ManualClock()
    feed = ScheduledFeed(kit.arrivals(stamps, make or kit.camera_frame), clock)
    front = kit.CentreDepthFrontEnd(clock, network_ns, rest_ns, set(fail_at))
    outputs: list[LoopOutput] = []
    runner = FrameLoop(
        feed,
        front,
        estimator or create(EstimatorConfig(kind=kind)),
        config=config or OnlineConfig(),
        clock=clock,
        sinks=[outputs.append],
    )
    return runner, outputs, clock, front


def reference_schedule(stamps: list[int], cost_ns: int) -> tuple[list[tuple[int, int]], int]:
    """Naive newest-frame policy: (stamp, start of processing) per processed frame, skipped."""
    processed, skipped, now, i = [], 0, 0, 0
    while i < len(stamps):
        now = max(now, stamps[i])
        j = max(k for k in range(i, len(stamps)) if stamps[k] <= now)
        processed.append((stamps[j], now))
        skipped += j - i
        i = j + 1
        now += cost_ns
    return processed, skipped


def assert_never_stale_as_fresh(outputs: list[LoopOutput], max_age_ns: int) -> None:
    last_reading: int | None = None
    for out in outputs:
        e = out.estimate
        if not out.stale and (e.depth_used or e.keypoint_used):
            last_reading = e.t_ns
        if not out.stale:
            assert out.reason == "" and e.initialized and out.frame_t_ns == e.t_ns
            assert last_reading is not None and e.t_ns - last_reading <= max_age_ns


@pytest.mark.parametrize("kind", KINDS)
def test_faster_than_real_time_processes_every_frame(kit, kind: str) -> None:
    stamps = kit.stamps_ns(30.0, 3.0)
    runner, outputs, _, _ = make_runner(kit, stamps, kind=kind)
    runner.run()
    assert runner.skipped == 0
    assert [o.frame_t_ns for o in outputs] == stamps
    assert [o.estimate.t_ns for o in outputs] == stamps  # the estimator saw the true stamps
    assert all(o.age_ns == 10 * MS for o in outputs)  # 6 ms network + 4 ms rest
    assert all(not o.stale for o in outputs)
    s = runner.telemetry.summary()
    assert s["network"].p50_ms == pytest.approx(6.0) and s["frontend"].p50_ms == pytest.approx(4.0)
    assert s["capture"].max_ms == 0.0 and s["total"].p99_ms == pytest.approx(10.0)
    assert outputs[-1].estimate.distance_m == pytest.approx(kit.truth_m(stamps[-1]), abs=0.05)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("cost_ms", [70, 100, 250])
def test_slower_than_real_time_skips_to_the_newest_frame(kit, kind: str, cost_ms: int) -> None:
    stamps = kit.stamps_ns(30.0, 3.0)
    runner, outputs, _, front = make_runner(
        kit, stamps, kind=kind, network_ns=(cost_ms - 2) * MS, rest_ns=2 * MS
    )
    runner.run()
    expected, skipped = reference_schedule(stamps, cost_ms * MS)
    assert runner.skipped == skipped > 0
    assert len(outputs) == len(expected) == front.calls
    assert len(outputs) + runner.skipped == len(stamps)  # every frame processed or counted
    for out, (t_ns, start_ns) in zip(outputs, expected, strict=True):
        assert out.frame_t_ns == out.estimate.t_ns == t_ns
        assert out.age_ns == start_ns + cost_ms * MS - t_ns  # waited in the mailbox, then worked
        assert not out.stale
    dts = np.diff([o.estimate.t_ns for o in outputs])
    assert (dts >= cost_ms * MS - 34 * MS).all()  # dt follows the processing, not the camera
    captures = runner.telemetry.window_values_ns("capture")
    assert captures.tolist() == [start - t for t, start in expected]
    assert runner.summary()["skipped"] == skipped


@pytest.mark.parametrize("kind", KINDS)
def test_three_second_dropout_goes_stale_and_recovers(kit, kind: str) -> None:
    stamps = kit.stamps_ns(30.0, 2.0) + kit.stamps_ns(30.0, 2.0, t0_s=5.0)
    config = OnlineConfig(stale_after_s=0.3)
    runner, outputs, _, _ = make_runner(kit, stamps, kind=kind, config=config)
    runner.run()
    gap = [o for o in outputs if o.reason == "no_frames"]
    # The loop finished frame 2.0 s at 2.01 s, then timed out every 0.3 s until a wait
    # would reach past the first frame back (5.0 s).
    t, expected = 2.01, 0
    while t + 0.3 < 5.0:
        t, expected = t + 0.3, expected + 1
    assert len(gap) == expected == 9
    last_fresh = [o for o in outputs if o.frame_t_ns == stamps[60]][0]
    assert not last_fresh.stale
    # Held (coasting) while the last reading is at most max_coast_s = 2 s old, then lost:
    # an empty distance, never an invented one, and the estimator reset.
    coasting = [o for o in gap if o.estimate.status == "coasting"]
    lost = [o for o in gap if o.estimate.status == "lost"]
    assert len(coasting) == 6 and len(lost) == 3 and gap[:6] == coasting
    for k, out in enumerate(gap):
        assert out.stale and out.frame_t_ns is None
        assert out.age_ns == round((2.01 + 0.3 * (k + 1)) * 1e9) - stamps[60]
        if out in lost:
            assert math.isnan(out.estimate.distance_m) and not out.estimate.initialized
            continue
        assert out.estimate.t_ns == last_fresh.estimate.t_ns  # the last good estimate, held
        assert out.estimate.distance_m == last_fresh.estimate.distance_m
        expect = grow_stale(
            last_fresh.estimate, out.age_s, rate_sigma_mps=0.5, accel_sigma_mps2=1.0
        )
        assert out.estimate.variance_m2 == pytest.approx(expect.variance_m2)
    assert runner.telemetry.counters()["tracks_lost"] == 1
    variances = [o.estimate.variance_m2 for o in coasting]
    assert all(b > a for a, b in itertools.pairwise(variances))
    after = [o for o in outputs if o.frame_t_ns is not None and o.frame_t_ns >= round(5e9)]
    assert len(after) == 61
    assert any(not o.stale for o in after[:3])  # fresh again within three frames
    assert all(not o.stale for o in after[3:])
    assert after[-1].estimate.distance_m == pytest.approx(
        kit.truth_m(after[-1].estimate.t_ns), abs=0.1
    )
    assert runner.telemetry.counters()["no_frames"] == 9
    assert_never_stale_as_fresh(outputs, round(0.5e9))


def test_corrupt_frames_are_counted_and_coasted(kit) -> None:
    """The one fault policy (`cbgraph run` and `cbgraph online` agree): the estimator sees a
    corrupt frame as a frame without readings, so the output answers the frame's own stamp
    with the estimator's prediction, marked stale."""
    stamps = kit.stamps_ns(30.0, 1.0)
    bad_depth, bad_colour = stamps[10], stamps[15]

    def make(t_ns):
        frame = kit.camera_frame(t_ns)
        if t_ns == bad_depth:
            depth = frame.depth_m.copy()
            depth[2, 3] = np.nan
            return dataclasses.replace(frame, depth_m=depth)
        if t_ns == bad_colour:
            return dataclasses.replace(frame, color=frame.color[:, :, 0])
        return frame

    runner, outputs, _, front = make_runner(kit, stamps, make=make)
    runner.run()
    by_t = {o.frame_t_ns: o for o in outputs}
    messages = {
        bad_depth: "depth holds NaN or infinite values",
        bad_colour: "colour must be an HxWx3 array, got shape (6, 8)",
    }
    for bad, previous in ((bad_depth, stamps[9]), (bad_colour, stamps[14])):
        out = by_t[bad]
        assert out.message == messages[bad]
        assert out.stale and out.reason == "corrupt_frame"
        assert out.estimate.t_ns == bad and not out.estimate.depth_used
        assert out.estimate.variance_m2 > by_t[previous].estimate.variance_m2
        assert out.measurement == Measurement(t_ns=bad)
        nxt = by_t[stamps[stamps.index(bad) + 1]]
        assert not nxt.stale  # recovered on the next frame
    assert runner.telemetry.counters()["corrupt_frame"] == 2
    assert front.calls == len(stamps) - 2  # the front end never saw them
    assert runner.last_errors["corrupt_frame"] == "colour must be an HxWx3 array, got shape (6, 8)"
    assert_never_stale_as_fresh(outputs, round(0.5e9))


def test_network_exception_is_counted_and_recovered(kit) -> None:
    stamps = kit.stamps_ns(30.0, 1.0)
    runner, outputs, _, _ = make_runner(kit, stamps, fail_at={stamps[12], stamps[13]})
    runner.run()
    by_t = {o.frame_t_ns: o for o in outputs}
    assert by_t[stamps[12]].reason == by_t[stamps[13]].reason == "network_error"
    # The estimator coasts through the failed frames, each answered at its own stamp.
    assert [by_t[stamps[k]].estimate.t_ns for k in (12, 13)] == [stamps[12], stamps[13]]
    assert by_t[stamps[13]].estimate.variance_m2 > by_t[stamps[12]].estimate.variance_m2
    assert by_t[stamps[12]].estimate.variance_m2 > by_t[stamps[11]].estimate.variance_m2
    assert not by_t[stamps[13]].estimate.depth_used
    assert not by_t[stamps[14]].stale
    assert runner.telemetry.counters()["network_error"] == 2
    assert "CUDA error" in runner.last_errors["network_error"]
    assert len(outputs) == len(stamps)


class FailingOnce:
    """A real estimator that raises once, at one stamp (as gtsam does on an
    IndeterminantLinearSystem), to see the loop reset it and recover."""

    def __init__(self, inner, fail_t_ns: int) -> None:
        self.inner, self.fail_t_ns = inner, fail_t_ns
        self.config, self.stats = inner.config, inner.stats
        self.resets = 0

    def update(self, m):
        if m.t_ns == self.fail_t_ns:
            self.fail_t_ns = -1
            raise RuntimeError("Indeterminant linear system detected while working near variable 7")
        return self.inner.update(m)

    def reset(self) -> None:
        self.resets += 1
        self.inner.reset()


@pytest.mark.parametrize("kind", KINDS)
def test_estimator_failure_resets_and_recovers(kit, kind: str) -> None:
    stamps = kit.stamps_ns(30.0, 1.0)
    est = FailingOnce(create(EstimatorConfig(kind=kind)), stamps[20])
    runner, outputs, _, _ = make_runner(kit, stamps, estimator=est)
    runner.run()
    by_t = {o.frame_t_ns: o for o in outputs}
    assert (
        by_t[stamps[20]].reason == "estimator_error"
        and by_t[stamps[20]].estimate.t_ns == stamps[19]
    )
    assert est.resets == 1
    assert not by_t[stamps[21]].stale  # the reset estimator starts again from the reading
    assert by_t[stamps[21]].estimate.distance_m == pytest.approx(kit.truth_m(stamps[21]), abs=0.3)
    assert runner.telemetry.counters()["estimator_error"] == 1


def test_no_reading_turns_stale_after_max_reading_age(kit) -> None:
    stamps = kit.stamps_ns(30.0, 2.0)

    def make(t_ns):  # the person vanishes after 1 s: depth 0 is no reading
        return kit.camera_frame(t_ns, depth_m=0.0 if t_ns > 1e9 else None)

    runner, outputs, _, _ = make_runner(
        kit, stamps, kind="ekf", make=make, config=OnlineConfig(max_reading_age_s=0.5)
    )
    runner.run()
    for out in outputs:
        age = out.frame_t_ns - round(1e9)
        assert out.stale == (age > round(0.5e9)), out
        if out.stale:
            assert out.reason == "no_reading"
    assert_never_stale_as_fresh(outputs, round(0.5e9))


def test_first_frame_without_reading_is_not_initialized(kit) -> None:
    stamps = kit.stamps_ns(30.0, 0.2)
    runner, outputs, _, _ = make_runner(
        kit, stamps, make=lambda t: kit.camera_frame(t, depth_m=0.0)
    )
    runner.run()
    assert all(o.stale and o.reason == "not_initialized" for o in outputs)
    assert all(not o.estimate.initialized for o in outputs)


def test_duration_and_report(kit) -> None:
    stamps = kit.stamps_ns(30.0, 10.0)
    runner, outputs, clock, _ = make_runner(kit, stamps)
    runner.run(duration_s=2.0)
    assert (
        clock.now_ns() >= 2_000_000_000 and outputs[-1].frame_t_ns == 2_000_000_000
    )  # taken at 1.99 s, before the end
    text = runner.report()
    assert "skipped 0" in text and "p99 ms" in text and "estimator" in text


def test_grow_stale_hand_worked() -> None:
    last = Estimate(t_ns=0, distance_m=4.0, rate_mps=0.5, variance_m2=0.01, depth_used=True)
    grown = grow_stale(last, 2.0, rate_sigma_mps=0.5, accel_sigma_mps2=1.0)
    # 0.01 + (0.5^2 + 0.5^2) * 2^2 + 1^2 * 2^3 / 3
    assert grown.variance_m2 == pytest.approx(0.01 + 2.0 + 8.0 / 3.0)
    assert grown.distance_m == 4.0 and not grown.depth_used


def test_output_needs_a_reason_exactly_when_stale() -> None:
    e = Estimate.uninitialized(0)
    with pytest.raises(ValueError, match="stale=True needs a reason, got ''"):
        LoopOutput(e, 0, 0, stale=True)
    with pytest.raises(ValueError, match="stale=False needs no reason, got 'no_frames'"):
        LoopOutput(e, 0, 0, stale=False, reason="no_frames")


# --- the one loop's rules, shared by `cbgraph run`, `online`, `demo` and `follow-sim` ---


def test_several_estimators_see_the_same_measurements_as_when_run_alone(kit) -> None:
    stamps = kit.stamps_ns(30.0, 1.0)
    clock = ManualClock()
    feed = ScheduledFeed(kit.arrivals(stamps), clock)
    front = kit.CentreDepthFrontEnd(clock, 0, 0)
    outputs: list[LoopOutput] = []
    estimators = {k: create(EstimatorConfig(kind=k)) for k in KINDS}
    loop = FrameLoop(feed, front, estimators, clock=clock, sinks=[outputs.append])
    loop.run()
    assert loop.primary == KINDS[0] and loop.estimator is estimators[KINDS[0]]
    assert len(outputs) == len(stamps) and front.calls == len(stamps)
    for kind in KINDS:
        alone = create(EstimatorConfig(kind=kind))
        expected = [alone.update(o.measurement) for o in outputs]
        # The same estimates; the loop adds its verdict (all tracking on this stream).
        assert [dataclasses.replace(o.estimates[kind], status="") for o in outputs] == expected
        assert {o.estimates[kind].status for o in outputs} == {"tracking"}
    assert [o.estimate for o in outputs] == [o.estimates[KINDS[0]] for o in outputs]


def test_an_intrinsics_change_is_counted_and_the_run_goes_on(kit) -> None:
    stamps = kit.stamps_ns(30.0, 1.0)
    wider = dataclasses.replace(kit.CAMERA, fx_px=9.0, fy_px=9.0)

    def make(t_ns):
        frame = kit.camera_frame(t_ns)
        return dataclasses.replace(frame, intrinsics=wider) if t_ns >= stamps[15] else frame

    runner, outputs, _, _ = make_runner(kit, stamps, make=make)
    runner.run()
    assert runner.telemetry.counters()["intrinsics_changes"] == 1
    assert runner.last_errors["intrinsics_changes"].startswith(
        f"camera intrinsics changed at {stamps[15]} ns: "
    )
    assert all(not o.stale for o in outputs[3:])


@pytest.mark.parametrize("policy", ["drop", "error"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_small_step_back_goes_to_the_estimator_a_large_one_restarts(kit, kind, policy) -> None:
    stamps = kit.stamps_ns(30.0, 1.0)
    # Frame 20 repeats frame 19's stamp minus 10 ms (a reordered frame); frame 25 on come
    # from a restarted camera whose clock began 5 s earlier.
    shifted = stamps[:20] + [stamps[19] - 10 * MS] + stamps[21:25]
    shifted += [t - round(5e9) + stamps[25] for t in stamps[:6]]
    clock = ManualClock()
    feed = ScheduledFeed(
        (kit.Arrival(frame=kit.camera_frame(t), t_ns=t, capture_ns=c) for t, c in
         zip(shifted, stamps, strict=False)),
        clock,
    )
    outputs: list[LoopOutput] = []
    loop = FrameLoop(
        feed, kit.CentreDepthFrontEnd(clock, 0, 0),
        create(EstimatorConfig(kind=kind, on_bad_stamp=policy)),
        clock=clock, sinks=[outputs.append],
    )  # fmt: skip
    loop.run()
    if policy == "drop":
        assert outputs[20].reason == "dropped_stamp" and outputs[20].estimate.dropped
    else:  # the estimator refuses it: reset and counted, the track restarts
        assert outputs[20].reason == "estimator_error"
        assert "stamp" in outputs[20].message
        assert loop.telemetry.counters()["estimator_error"] == 1
    assert loop.telemetry.counters()["stamp_resets"] == 1
    assert not outputs[24].stale
    assert outputs[25].estimate.t_ns == shifted[25] and outputs[25].estimate.initialized
