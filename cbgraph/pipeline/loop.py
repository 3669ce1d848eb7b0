"""The one frame loop: feed -> front end -> estimator(s) -> sinks, with telemetry and
explicit, counted handling of every fault (see docs/online.md and docs/architecture.md).

Per frame the loop takes an arrival from its `Feed` (lockstep: every frame in turn;
newest-frame: older ones are skipped and counted), checks the frame, runs the network and
the rest of the front end (`FrontEnd.measure`, which reports its network time), updates
every estimator with the frame's own stamp, and hands a `LoopOutput` to each sink. Each
stage's latency goes to `LatencyTelemetry`.

Faults never stop the loop and never pass a stale distance off as fresh: the output is
marked stale with its reason, and the loop carries on with the next frame.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Protocol

import numpy as np

from cbgraph.camera import CameraIntrinsics
from cbgraph.clock import Clock, MonotonicClock
from cbgraph.errors import InputError
from cbgraph.frontend.errors import NetworkError
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.pipeline.records import LoopOutput, Reason, grow_stale
from cbgraph.pipeline.telemetry import LatencyTelemetry, format_summary
from cbgraph.sources.errors import CorruptFrameError, StreamError
from cbgraph.sources.feed import Arrival, Feed, LockstepFeed
from estimators.base import Estimator, forget_track
from estimators.records import Estimate, Measurement

__all__ = [
    "FrameLoop",
    "FrontEnd",
    "MeasurementFrontEnd",
    "Sink",
    "StagedFrontEnd",
    "validate_frame",
]

Sink = Callable[[LoopOutput], None]


class FrontEnd(Protocol):
    """The front end: one `Measurement` per frame.

    `last_network_ns` is how long the last `measure` spent in the network (0 without one);
    the loop books it as the `network` stage and the rest of `measure` as `frontend`. A
    failure inside the network is raised as `NetworkError`, a bad frame as `InputError`.
    """

    last_network_ns: int

    def measure(self, frame: Any, t_ns: int) -> Measurement:
        """The frame's `Measurement`, stamped `t_ns`."""
        ...


class StagedFrontEnd(FrontEnd, Protocol):
    """A front end in two stages, so that the loop can pipeline them (`OnlineConfig.pipeline`):
    `infer` (the network) on frame k+1 runs on the loop's worker thread while `finish` (the
    rest) handles frame k. `measure` is `finish(frame, infer(frame), t_ns)`. `pipelinable`
    says whether the two may overlap now (they must not share a model)."""

    @property
    def pipelinable(self) -> bool: ...

    def infer(self, frame: Any) -> Any:
        """The network pass; raises `NetworkError` (or `InputError` for a bad frame)."""
        ...

    def finish(self, frame: Any, inferred: Any, t_ns: int) -> Measurement:
        """The rest, in frame order; sets `last_network_ns` for the frame."""
        ...


@dataclasses.dataclass
class _Begun:
    """A frame's first stage: checked (and, pipelined, through the network) on the clock
    from `t0_ns` to `t1_ns`; `error` is what the check or the network raised."""

    t_take_ns: int
    t0_ns: int
    t1_ns: int
    inferred: Any = None
    error: Exception | None = None


class MeasurementFrontEnd:
    """For sources whose frames already are `Measurement`s (the simulation's measurement
    stream, the soak): no network; the measurement passes through with the arrival's stamp."""

    last_network_ns = 0

    def measure(self, frame: Any, t_ns: int) -> Measurement:
        if not isinstance(frame, Measurement):
            raise CorruptFrameError(f"expected a Measurement, got {type(frame).__name__}")
        if frame.t_ns != t_ns:
            return dataclasses.replace(frame, t_ns=t_ns)
        return frame


def _ego_of(frame: Any) -> float | None:
    """The frame's ego velocity (m/s), when it carries a number."""
    ego = getattr(frame, "ego_velocity_mps", None)
    return float(ego) if isinstance(ego, int | float) else None


def validate_frame(frame: Any) -> None:
    """Reject a camera frame that cannot be used (`CorruptFrameError` says why).

    A `color` array must be HxWx3 uint8; a `depth_m` array HxW float, finite, of the
    colour's size; `intrinsics` of the image's size. `cbgraph.sources.bag.Frame` (replay,
    RealSense, ROS) has all three, the simulation's `SimFrame` only depth; a `Measurement`
    passes unchecked.
    """
    if isinstance(frame, Measurement):
        return
    color = getattr(frame, "color", None)
    depth = getattr(frame, "depth_m", None)
    size: tuple[int, ...] | None = None
    if color is not None:
        if not isinstance(color, np.ndarray) or color.ndim != 3 or color.shape[2] != 3:
            raise CorruptFrameError(
                f"colour must be an HxWx3 array, got shape {getattr(color, 'shape', None)}"
            )
        if color.dtype != np.uint8:
            raise CorruptFrameError(f"colour must be uint8, got {color.dtype}")
        size = color.shape[:2]
    if depth is not None:
        if not isinstance(depth, np.ndarray) or depth.ndim != 2:
            raise CorruptFrameError(
                f"depth must be an HxW array, got shape {getattr(depth, 'shape', None)}"
            )
        if size is not None and depth.shape != size:
            raise CorruptFrameError(f"depth shape {depth.shape} does not match colour {size}")
        if depth.dtype.kind != "f":
            raise CorruptFrameError(f"depth must be float metres, got {depth.dtype}")
        if not np.isfinite(depth).all():
            raise CorruptFrameError("depth holds NaN or infinite values")
        size = depth.shape
    intrinsics = getattr(frame, "intrinsics", None)
    if (
        size is not None
        and isinstance(intrinsics, CameraIntrinsics)
        and (
            intrinsics.height_px,
            intrinsics.width_px,
        )
        != size
    ):
        raise CorruptFrameError(
            f"intrinsics are for {intrinsics.width_px}x{intrinsics.height_px}, the image is "
            f"{size[1]}x{size[0]}"
        )


class FrameLoop:
    """The one frame loop: a feed through the front end into one or more estimators and the
    sinks. `cbgraph run`, `cbgraph online`, `cbgraph demo`, `follow-sim`, the ROS 2 node and
    the benchmarks all run frames through it; they differ only in the feed (lockstep for
    recordings and evaluation, newest-frame live), the front end and the sinks.

    Args:
        feed: where frames come from (`LockstepFeed` offline, `ThreadedFeed` live,
            `ScheduledFeed` in tests).
        front_end: frame -> `Measurement` (the `FrontEnd` protocol).
        estimators: one estimator, or several by kind (all see the same measurements; the
            first kind decides freshness and is the output's `estimate`).
        config: the `online:` section (staleness rules, telemetry window).
        clock: the loop's clock; must be the clock the feed's `capture_ns` uses.
        sinks: called with every output, fresh or stale, in order.
        validate: frame check before the front end (default `validate_frame`).
        strict: raise the first frame fault (an `InputError`) instead of counting it.

    The fault policy, the same for every caller (each fault is counted in
    `telemetry.counters()` under its name, its last message in `last_errors`):

    - a corrupt frame (fails `validate`, or the front end raises `InputError`), a network
      error or a front-end error: the estimators see the frame as one without readings (its
      stamp and ego velocity only), and the output is stale with the fault as its reason. A
      `StreamError` before any frame was measured stops the loop (the stream cannot be read).
    - a stamp more than `restart_jump_s` before the previous one, or a new `segment` (a
      camera restart, a looped bag): every estimator is reset (`stamp_resets`), since it
      would refuse every later stamp. A smaller step back, or a repeated stamp, goes to the
      estimators, whose own `on_bad_stamp` policy answers it (`dropped_stamp`).
    - new intrinsics (another resolution mid-stream): counted (`intrinsics_changes`); the
      front end rebuilds what depends on them.
    - an estimator that raises: it is reset (`estimator_error`); the output holds its last
      good estimate.
    - no frame for `stale_after_s`: the last good estimates held, their variance grown.

    Every estimate leaves the loop with its `status`: `tracking` while its newest reading is
    at most `max_reading_age_s` old, `coasting` (a prediction) up to `max_coast_s`, then
    `lost`: an empty distance, never a coasted or negative one, and the estimator is reset
    so that a person who comes back starts a fresh track (`tracks_lost`).
    """

    def __init__(
        self,
        feed: Feed,
        front_end: FrontEnd,
        estimators: Estimator | Mapping[str, Estimator],
        *,
        config: OnlineConfig | None = None,
        clock: Clock | None = None,
        sinks: Iterable[Sink] = (),
        validate: Callable[[Any], None] = validate_frame,
        strict: bool = False,
    ) -> None:
        self.feed = feed
        self.front_end = front_end
        if isinstance(estimators, Mapping):
            if not estimators:
                raise ValueError("the loop needs at least one estimator")
            self.estimators: dict[str, Estimator] = dict(estimators)
        else:
            self.estimators = {type(estimators).__name__: estimators}
        self.primary = next(iter(self.estimators))
        self.config = config if config is not None else OnlineConfig()
        self.clock: Clock = clock if clock is not None else MonotonicClock()
        self.sinks = list(sinks)
        self.validate = validate
        self.strict = strict
        self.telemetry = LatencyTelemetry(self.config.telemetry_window)
        self.last_errors: dict[str, str] = {}
        self._stale_after_ns = int(self.config.stale_after_s * 1e9)
        self._max_reading_age_ns = int(self.config.max_reading_age_s * 1e9)
        self._restart_jump_ns = round(self.config.restart_jump_s * 1e9)
        self._start_ns = self.clock.now_ns()
        self._last_good: dict[str, tuple[Estimate, int]] = {}  # kind: (estimate, capture_ns)
        self._good_capture_ns: int | None = None  # the primary's last good, kept when lost
        self._last_reading_t_ns: int | None = None
        self._reading_t_ns: dict[str, int] = {}  # kind: stamp of its newest used reading
        self._max_coast_ns = round(self.config.max_coast_s * 1e9)
        self._last_t_ns: int | None = None
        self._segment: object = None
        self._intrinsics: object = None
        self._measured = 0  # frames through the front end (see `_raise_if_unreadable`)
        self._worker: Any = None  # the pipelined loop's network thread (`_submit`)
        self._pending: tuple[Arrival, Any] | None = None  # a frame in the network
        self._deferred: Exception | None = None  # the feed's failure, raised next step
        self._ready: tuple[Arrival, _Begun] | None = None  # read ahead, checked (lockstep)

    @property
    def estimator(self) -> Estimator:
        """The first (primary) estimator."""
        return self.estimators[self.primary]

    # --- the loop ------------------------------------------------------------------------

    def step(self) -> LoopOutput | None:
        """One turn: the next frame's output, a stale output after `stale_after_s` without
        frames, or None once the feed is finished.

        Pipelined (`OnlineConfig.pipeline`, with a `StagedFrontEnd` that is `pipelinable`):
        once frame k is through the network, frame k+1 is taken (if it has arrived) and
        sent to the network on the worker thread, and frame k's rest, estimators and sinks
        run meanwhile. Outputs stay in frame order, one per frame, each as fresh as before;
        the throughput is the network's rather than the sum of the stages."""
        if self._pending is not None:
            return self._finish_pending()
        if self._deferred is not None:
            error, self._deferred = self._deferred, None
            raise error
        arrival = self.feed.take(self._stale_after_ns)
        if arrival is None:
            if self.feed.finished:
                self.close()
                return None
            return self._hold("no_frames", None, f"no frame for {self.config.stale_after_s:.3f} s")
        if self._can_pipeline():
            self._submit(arrival)
            return self._finish_pending()
        return self._process(arrival, self._begin(arrival, infer=False))

    def close(self) -> None:
        """Stop the worker thread of the pipelined loop (a later `step` starts another)."""
        if self._worker is not None:
            self._worker.shutdown(wait=True)
            self._worker = None

    def _can_pipeline(self) -> bool:
        return (
            self.config.pipeline
            and hasattr(self.front_end, "infer")
            and bool(getattr(self.front_end, "pipelinable", False))
        )

    def _submit(self, arrival: Arrival, checked: _Begun | None = None) -> None:
        if self._worker is None:
            from concurrent.futures import ThreadPoolExecutor

            self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cbgraph-net")
        future = self._worker.submit(self._begin, arrival, infer=True, checked=checked)
        self._pending = (arrival, future)

    def _take_now(self) -> Arrival | None:
        """The feed's next arrival if there is one now; a feed failure is raised after the
        frames already taken are out (`_deferred`)."""
        try:
            return self.feed.take(0)
        except Exception as exc:
            self._deferred = exc
            return None

    def _finish_pending(self) -> LoopOutput:
        assert self._pending is not None
        arrival, future = self._pending
        self._pending = None
        begun = future.result()
        # The next frame into the network while this one finishes: the one read ahead
        # (lockstep), else the newest there is now.
        if self._ready is not None:
            (ahead, checked), self._ready = self._ready, None
            self._submit(ahead, checked)
        elif self._deferred is None and (following := self._take_now()) is not None:
            self._submit(following)
        output = self._process(arrival, begun)
        if self._pending is not None and isinstance(self.feed, LockstepFeed):
            # A lockstep feed gives every frame in turn: read and decode the one after
            # while the network works, so that decoding is off the network's path too.
            ahead = self._take_now() if self._deferred is None else None
            if ahead is not None:
                self._ready = (ahead, self._begin(ahead, infer=False))
        return output

    def _begin(self, arrival: Arrival, *, infer: bool, checked: _Begun | None = None) -> _Begun:
        """The frame's check (a lazy frame decodes here, before the front end's clock
        starts; `checked`: done already) and, with `infer`, its network pass. Errors are
        kept, not raised: on the worker thread they are answered in `_process`, in frame
        order."""
        clock = self.clock
        if checked is None:
            t_take = clock.now_ns()
            try:
                self.validate(arrival.frame)
            except InputError as exc:
                now = clock.now_ns()
                return _Begun(t_take, now, now, error=exc)
        else:
            t_take = checked.t_take_ns
            if checked.error is not None:
                return checked
        t0 = clock.now_ns()
        if not infer:
            return _Begun(t_take, t0, t0)
        try:
            inferred = self.front_end.infer(arrival.frame)  # type: ignore[attr-defined]
        except Exception as exc:
            return _Begun(t_take, t0, clock.now_ns(), error=exc)
        return _Begun(t_take, t0, clock.now_ns(), inferred)

    def run(
        self,
        *,
        duration_s: float | None = None,
        max_outputs: int | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> int:
        """Step until the feed ends, `duration_s` of clock time passed, `max_outputs` were
        made, or `should_stop()` is true. Returns the number of outputs."""
        end_ns = None if duration_s is None else self._start_ns + int(duration_s * 1e9)
        outputs = 0
        while True:
            if should_stop is not None and should_stop():
                break
            if end_ns is not None and self.clock.now_ns() >= end_ns:
                break
            if max_outputs is not None and outputs >= max_outputs:
                break
            if self.step() is None:
                break
            outputs += 1
        return outputs

    def _restart_if_needed(self, arrival: Arrival) -> None:
        frame = arrival.frame
        segment = getattr(frame, "segment", None)
        back = (
            self._last_t_ns is not None and self._last_t_ns - arrival.t_ns > self._restart_jump_ns
        )
        if back or (self._last_t_ns is not None and segment != self._segment):
            # A camera restart or a looped bag: the estimators would refuse the stamp.
            for estimator in self.estimators.values():
                estimator.reset()
            self._last_reading_t_ns = None
            self._reading_t_ns.clear()
            self.telemetry.count("stamp_resets")
        self._segment = segment
        self._last_t_ns = arrival.t_ns
        intrinsics = getattr(frame, "intrinsics", None)
        if intrinsics is not None:
            if self._intrinsics is not None and intrinsics != self._intrinsics:
                self.telemetry.count("intrinsics_changes")
                self.last_errors["intrinsics_changes"] = (
                    f"camera intrinsics changed at {arrival.t_ns} ns: {self._intrinsics} -> "
                    f"{intrinsics}"
                )
            self._intrinsics = intrinsics

    def _process(self, arrival: Arrival, begun: _Begun) -> LoopOutput:
        clock = self.clock
        t_take = begun.t_take_ns
        frame = arrival.frame
        self._restart_if_needed(arrival)
        front_end = self.front_end
        front_end.last_network_ns = 0
        fault: Reason = ""
        message = ""
        report: Any = None
        staged = begun.inferred is not None
        t0 = begun.t0_ns
        t_rest = clock.now_ns()  # pipelined: the rest starts now, after the network
        try:
            if begun.error is not None:
                raise begun.error
            if staged:
                measurement = front_end.finish(frame, begun.inferred, arrival.t_ns)  # type: ignore[attr-defined]
            else:
                measurement = front_end.measure(frame, arrival.t_ns)
            report = getattr(front_end, "last_report", None)
            self._measured += 1
        except InputError as exc:
            self._raise_if_unreadable(exc)
            fault, message = "corrupt_frame", str(exc)
        except NetworkError as exc:
            fault, message = "network_error", str(exc)
        except Exception as exc:  # a front-end failure must not stop the loop; counted
            fault, message = "frontend_error", f"{type(exc).__name__}: {exc}"
        if fault:
            # The frame exists, its readings do not: the estimators still see its stamp.
            measurement = Measurement(t_ns=arrival.t_ns, ego_velocity_mps=_ego_of(frame))
            self.telemetry.count(fault)
            self.last_errors[fault] = message
        t2 = clock.now_ns()
        # The front end's time: its network pass and its rest (pipelined, the two are apart).
        front_ns = (begun.t1_ns - t0) + (t2 - t_rest) if staged else t2 - t0
        network_ns = min(int(front_end.last_network_ns), front_ns)
        estimates: dict[str, Estimate] = {}
        for kind, estimator in self.estimators.items():
            try:
                estimates[kind] = estimator.update(measurement)
            except Exception as exc:  # e.g. gtsam's IndeterminantLinearSystem: reset, recover
                estimator.reset()
                self.telemetry.count("estimator_error")
                self.last_errors["estimator_error"] = f"{kind}: {type(exc).__name__}: {exc}"
                if kind == self.primary:
                    self._last_reading_t_ns = None
                estimates[kind] = self._held(kind, clock.now_ns(), arrival.t_ns)
                if kind == self.primary and not fault:
                    fault, message = "estimator_error", self.last_errors["estimator_error"]
        for kind, e in estimates.items():
            if e.initialized and not e.dropped and (e.depth_used or e.keypoint_used):
                self._reading_t_ns[kind] = arrival.t_ns
            last = self._reading_t_ns.setdefault(kind, arrival.t_ns) if e.initialized else None
            age_ns = None if last is None else arrival.t_ns - last
            estimates[kind] = self._judge(kind, e, age_ns, arrival.t_ns)
        t3 = clock.now_ns()
        estimate = estimates[self.primary]
        reason: Reason = fault or self._freshness(estimate, arrival.t_ns)
        if reason == "":
            self.telemetry.count("fresh")
        else:
            self.telemetry.count("stale")
            if not fault:
                self.telemetry.count(reason)
        if fault != "estimator_error":
            for kind, e in estimates.items():
                if e.initialized and not e.dropped:
                    self._last_good[kind] = (e, arrival.capture_ns)
                    if kind == self.primary:
                        self._good_capture_ns = arrival.capture_ns
        if fault == "estimator_error":
            good = self._last_good.get(self.primary)
            age_ns = t3 - (good[1] if good is not None else arrival.capture_ns)
        else:
            age_ns = t3 - arrival.capture_ns
        output = LoopOutput(
            estimate=estimate,
            emitted_ns=t3,
            age_ns=age_ns,
            stale=reason != "",
            reason=reason,
            frame_t_ns=arrival.t_ns,
            measurement=measurement,
            estimates=estimates,
            report=report,
            message=message,
            identity=str(getattr(front_end, "last_identity", "")),
        )
        for sink in self.sinks:
            sink(output)
        t4 = clock.now_ns()
        self.telemetry.count("frames")
        if estimate.depth_gated:
            self.telemetry.count("gate_rejections")
        self.telemetry.record(
            {
                "capture": t_take - arrival.capture_ns,
                "network": network_ns,
                "frontend": front_ns - network_ns,
                "estimator": t3 - t2,
                "output": t4 - t3,
                "total": t4 - arrival.capture_ns,
            }
        )
        return output

    def _freshness(self, estimate: Estimate, t_ns: int) -> Reason:
        if estimate.dropped:
            return "dropped_stamp"
        if not estimate.initialized:
            return "not_initialized"
        if estimate.depth_used or estimate.keypoint_used:
            self._last_reading_t_ns = t_ns
        if self._last_reading_t_ns is None:
            return "not_initialized"
        if t_ns - self._last_reading_t_ns > self._max_reading_age_ns:
            return "no_reading"
        return ""

    def _raise_if_unreadable(self, exc: InputError) -> None:
        """A `StreamError` before any frame was measured: the stream as it is sent (its
        encoding, its sizes) cannot be read at all, so the loop stops with the error instead
        of reporting every frame corrupt. After good frames, one such frame is corrupt. In
        `strict` mode every frame fault stops the loop."""
        if self.strict or (isinstance(exc, StreamError) and self._measured == 0):
            raise exc

    def _judge(
        self, kind: str, e: Estimate, age_ns: int | None, t_ns: int, *, held: bool = False
    ) -> Estimate:
        """`e` with its status, by the age of its newest reading (`age_ns`, None: no
        track): `tracking`, `coasting`, or `lost`. A lost track is never a number: the
        answer is an empty distance, and the estimator is reset so that the person, when
        back, starts a fresh track (counted `tracks_lost`). A distance that is negative or
        not finite is lost too, whatever its age. A `held` estimate (no frame came) is at
        best coasting. The estimator forgets the track, not the readings' history
        (`estimators.base.forget_track`)."""
        plausible = e.initialized and math.isfinite(e.distance_m) and e.distance_m >= 0.0
        if age_ns is not None and plausible:
            if age_ns <= self._max_reading_age_ns and not held:
                return dataclasses.replace(e, status="tracking")
            if age_ns <= self._max_coast_ns:
                return dataclasses.replace(e, status="coasting")
        if e.initialized:
            forget_track(self.estimators[kind])
            self._last_good.pop(kind, None)
            self.telemetry.count("tracks_lost")
            if kind == self.primary:
                self._last_reading_t_ns = None
        self._reading_t_ns.pop(kind, None)
        return Estimate.uninitialized(t_ns, "lost")

    def _held(self, kind: str, now_ns: int, t_ns: int) -> Estimate:
        """`kind`'s last good estimate held until `now_ns`, its variance grown."""
        good = self._last_good.get(kind)
        if good is None:
            return Estimate.uninitialized(t_ns)
        estimate, capture_ns = good
        return grow_stale(
            estimate,
            (now_ns - capture_ns) * 1e-9,
            rate_sigma_mps=self.config.stale_rate_sigma_mps,
            accel_sigma_mps2=self.config.stale_accel_sigma_mps2,
        )

    def _hold(self, reason: Reason, arrival: Arrival | None, message: str) -> LoopOutput:
        """The last good estimates, held and marked stale, when no frame came."""
        now = self.clock.now_ns()
        self.telemetry.count(reason)
        self.telemetry.count("stale")
        self.last_errors[reason] = message
        t_ns = arrival.t_ns if arrival is not None else (self._last_t_ns or 0)
        estimates: dict[str, Estimate] = {}
        for kind in self.estimators:
            held = self._held(kind, now, t_ns)
            good, last = self._last_good.get(kind), self._reading_t_ns.get(kind)
            age_ns = (
                None
                if good is None or last is None or not held.initialized
                else good[0].t_ns - last + now - good[1]
            )
            estimates[kind] = self._judge(kind, held, age_ns, t_ns, held=True)
        if self._good_capture_ns is not None:
            age_ns = now - self._good_capture_ns
        else:
            age_ns = now - (arrival.capture_ns if arrival is not None else self._start_ns)
        output = LoopOutput(
            estimate=estimates[self.primary],
            emitted_ns=now,
            age_ns=age_ns,
            stale=True,
            reason=reason,
            frame_t_ns=None if arrival is None else arrival.t_ns,
            estimates=estimates,
            message=message,
            identity=str(getattr(self.front_end, "last_identity", "")),
        )
        for sink in self.sinks:
            sink(output)
        return output

    # --- reports -------------------------------------------------------------------------

    @property
    def skipped(self) -> int:
        return int(self.feed.skipped)

    def summary(self) -> dict[str, Any]:
        """Everything a report needs, as plain data (safe to call from another thread)."""
        counters = self.telemetry.counters()
        elapsed_s = (self.clock.now_ns() - self._start_ns) * 1e-9
        frames = counters.get("frames", 0)
        return {
            "elapsed_s": elapsed_s,
            "frames": frames,
            "skipped": self.skipped,
            "rate_hz": frames / elapsed_s if elapsed_s > 0 else math.nan,
            "counters": counters,
            "last_errors": dict(self.last_errors),
            "estimator": dataclasses.asdict(self.estimator.stats),
            "telemetry": self.telemetry.to_json(),
        }

    def report(self) -> str:
        """A human-readable summary: counts, then p50 / p99 / max per stage."""
        s = self.summary()
        c = s["counters"]
        quiet = ("frames", "fresh", "stale", "gate_rejections")
        faults = ", ".join(f"{k} {v}" for k, v in sorted(c.items()) if k not in quiet)
        lines = [
            f"{s['frames']} frames processed in {s['elapsed_s']:.2f} s ({s['rate_hz']:.2f} Hz); "
            f"skipped {s['skipped']}; gate rejections {c.get('gate_rejections', 0)}; "
            f"fresh {c.get('fresh', 0)}, stale {c.get('stale', 0)}"
            + (f" ({faults})" if faults else ""),
            format_summary(self.telemetry.summary()),
        ]
        return "\n".join(lines)
