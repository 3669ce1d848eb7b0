"""Lazy decoding: with `lazy=True` a frame's images are decoded on first access, once, so
frames the online loop skips are never decoded; the default source decodes every frame."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.clock import ManualClock
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.sample.recording import RecordingWriter
from cbgraph.sources.bag import BagSource, Frame, LazyFrame
from cbgraph.sources.errors import EncodingError
from cbgraph.sources.feed import ScheduledFeed
from cbgraph.sources.replay import BagReplaySource
from estimators.config import EstimatorConfig
from estimators.records import Measurement
from estimators.registry import create

MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 66_666_667
K = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)


def write_bag(path: Path, n: int, *, bad_color: int | None = None) -> None:
    """n frames at 15 Hz: colour of grey 10 k (jpeg; raw bgr8 where `bad_color` makes one
    frame yuv422 on the raw topic), compressedDepth of (k + 1) m."""
    with RecordingWriter(path, "mcap") as w:
        for k in range(n):
            t = T0 + k * PERIOD
            w.write_camera_info(t, K)
            if k == bad_color:
                msg = w.image_msg(t, np.zeros((24, 32, 2), np.uint8), "yuv422", "cam")
                w.write(w.topics["color"], t, msg)
            elif bad_color is not None:
                w.write_color(t, np.full((24, 32, 3), 10 * k, np.uint8), encoding="bgr8")
            else:
                w.write_color(t, np.full((24, 32, 3), 10 * k, np.uint8), jpeg_quality=95)
            w.write_depth(t, np.full((24, 32), 1000 * (k + 1), np.uint16), compressed=True)


def test_default_source_decodes_every_frame(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    write_bag(bag, 5)
    with BagSource(bag) as source:
        frames = list(source)
        assert all(type(fr) is Frame for fr in frames)
        assert source.stats.decoded == source.stats.paired == 5


def test_lazy_frames_decode_on_first_access_only(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    write_bag(bag, 5)
    with BagSource(bag) as source:
        eager = list(source)
    with BagSource(bag, lazy=True) as source:
        frames = list(source)
        assert all(isinstance(fr, LazyFrame) for fr in frames)
        assert source.stats.paired == 5 and source.stats.decoded == 0
        assert not any(fr.decoded for fr in frames)
        # Stamps, intrinsics and the ego slot need no decoding.
        assert [fr.t_ns for fr in frames] == [fr.t_ns for fr in eager]
        assert frames[3].intrinsics == K and frames[3].ego_velocity_mps is None
        assert source.stats.decoded == 0
        color = frames[3].color
        assert source.stats.decoded == 1 and frames[3].decoded
        depth = frames[3].depth_m  # decoded with the colour: not again
        assert frames[3].color is color
        assert source.stats.decoded == 1
        np.testing.assert_array_equal(color, eager[3].color)
        np.testing.assert_array_equal(depth, eager[3].depth_m)
        assert float(depth[0, 0]) == pytest.approx(4.0)
        assert [fr.decoded for fr in frames] == [False, False, False, True, False]


def test_lazy_frame_decodes_once_across_threads(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    write_bag(bag, 2)
    with BagSource(bag, lazy=True) as source:
        frame = list(source)[1]
        barrier = threading.Barrier(4)
        got = []

        def take() -> None:
            barrier.wait()
            got.append(frame.depth_m)

        threads = [threading.Thread(target=take) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert source.stats.decoded == 1
        assert all(g is got[0] for g in got)


def test_lazy_decoding_error_is_raised_on_access_and_kept(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    write_bag(bag, 4, bad_color=2)
    with BagSource(bag) as source, pytest.raises(EncodingError, match=r"'yuv422'"):
        list(source)  # the offline source stops at the bad frame, as before
    with BagSource(bag, lazy=True) as source:
        frames = list(source)  # pairing needs no decoding: all four come
        assert len(frames) == 4
        for _ in range(2):
            with pytest.raises(EncodingError, match=r"unsupported colour encoding 'yuv422'"):
                _ = frames[2].color
        assert frames[2].decoded and source.stats.decoded == 0
        assert float(frames[3].depth_m[0, 0]) == pytest.approx(4.0)


class SlowCentreDepth:
    """A front end that reads the centre depth and takes 150 ms of the loop's clock (the
    network at 15 Hz input is slower than the frames: the feed skips some)."""

    last_network_ns = 0

    def __init__(self, clock: ManualClock) -> None:
        self.clock = clock

    def measure(self, frame: object, t_ns: int) -> Measurement:
        depth = frame.depth_m  # type: ignore[attr-defined]
        self.clock.advance(150 * MS)
        d = float(depth[depth.shape[0] // 2, depth.shape[1] // 2])
        return Measurement(t_ns=t_ns, depth_m=d, keypoint_m=d, depth_valid_count=1)


def test_frames_skipped_by_the_online_loop_are_never_decoded(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    n = 15
    write_bag(bag, n)
    source = BagReplaySource(bag, ManualClock(), speed=1.0)
    seen: list[LazyFrame] = []

    def arrivals():  # type: ignore[no-untyped-def]
        for arrival in source:
            seen.append(arrival.frame)
            yield arrival

    loop_clock = ManualClock()
    feed = ScheduledFeed(arrivals(), loop_clock)
    outputs: list = []
    runner = FrameLoop(
        feed,
        SlowCentreDepth(loop_clock),
        create(EstimatorConfig(kind="ekf")),
        config=OnlineConfig(),
        clock=loop_clock,
        sinks=[outputs.append],
    )
    runner.run()
    source.close()
    processed = [o.frame_t_ns for o in outputs if o.frame_t_ns is not None]
    assert len(seen) == n and feed.skipped > 0
    assert len(processed) + feed.skipped == n
    decoded = [fr.t_ns for fr in seen if fr.decoded]
    assert decoded == processed
    assert source.stats.decoded == len(processed) < n
