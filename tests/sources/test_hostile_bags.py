"""Recordings that are well-formed but hostile: a zero-length compressed colour message,
depth that can never be aligned (another resolution, the rvl codec), absurd or NaN focal
lengths in camera_info, a camera restart (stamps jump back), and bags whose names say the
wrong format. Each is a counted fallback or a clear error naming the bag; nothing good is lost.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.sample.recording import RecordingWriter
from cbgraph.sources.bag import BagSource
from cbgraph.sources.errors import (
    BagError,
    EncodingError,
    SizeMismatchError,
    StreamError,
    TopicError,
)
from cbgraph.sources.images import decode_color, decode_depth_m

T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 66_666_667
K = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)


def color_of(k: int) -> np.ndarray:
    return np.full((24, 32, 3), 10 * k, np.uint8)


def depth_of(k: int, shape: tuple[int, int] = (24, 32)) -> np.ndarray:
    return np.full(shape, 1000 * (k + 1), np.uint16)


def test_a_zero_length_compressed_colour_message_is_an_encoding_error() -> None:
    """OpenCV raises cv2.error on an empty buffer; it ended `run` and `online`."""
    msg = SimpleNamespace(format="bgr8; jpeg compressed bgr8", data=np.zeros(0, np.uint8))
    with pytest.raises(EncodingError, match=r"^empty compressed colour image \(0 bytes\)$"):
        decode_color(msg)
    depth = SimpleNamespace(format="16UC1; compressedDepth png", data=np.zeros(20, np.uint8))
    with pytest.raises(EncodingError, match="cannot decode the PNG of a compressedDepth image"):
        decode_depth_m(depth)


def test_an_empty_colour_frame_is_counted_and_the_good_ones_kept(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    with RecordingWriter(bag, "mcap") as w:
        for k in range(4):
            t = T0 + k * PERIOD
            w.write_camera_info(t, K)
            if k == 2:
                msg = w.compressed_msg(t, b"", "bgr8; jpeg compressed bgr8", "cam")
                w.write(w.topics["color_compressed"], t, msg)
            else:
                w.write_color(t, color_of(k), jpeg_quality=95)
            w.write_depth(t, depth_of(k))
    with BagSource(bag, lazy=True) as source:
        frames = list(source)
    assert len(frames) == 4
    good = [f for f in frames if f.t_ns != T0 + 2 * PERIOD]
    assert all(f.color.shape == (24, 32, 3) for f in good)
    with pytest.raises(EncodingError, match=r"empty compressed colour image"):
        _ = frames[2].color


def test_depth_at_another_resolution_is_a_stream_error(tmp_path: Path) -> None:
    """Every frame was counted corrupt and `run` ended with rc 0 and a table of NaN."""
    bag = tmp_path / "run"
    with RecordingWriter(bag, "mcap") as w:
        for k in range(3):
            t = T0 + k * PERIOD
            w.write_camera_info(t, K)
            w.write_color(t, color_of(k), encoding="bgr8")
            w.write_depth(t, depth_of(k, (12, 16)))
    with (
        BagSource(bag) as source,
        pytest.raises(SizeMismatchError, match=r"colour .* is 32x24 but depth .* is 16x12"),
    ):
        list(source)
    assert issubclass(SizeMismatchError, StreamError)


def test_rvl_compressed_depth_is_a_stream_error() -> None:
    msg = SimpleNamespace(format="16UC1; compressedDepth rvl", data=np.zeros(64, np.uint8))
    with pytest.raises(StreamError, match=r"unsupported compressedDepth format .*rvl"):
        decode_depth_m(msg)


@pytest.mark.parametrize("fx", [1e-160, 1e300, math.nan, -5.0])
def test_an_absurd_focal_length_is_skipped_and_named(tmp_path: Path, fx: float) -> None:
    """1e-160 or 1e300 crashed the smoother or the bag writer; NaN was reported as
    'intrinsics changed mid-run' with two identical values."""
    bag = tmp_path / "run"
    bad = SimpleNamespace(width_px=32, height_px=24, fx_px=fx, fy_px=fx, cx_px=16.0, cy_px=12.0)
    with RecordingWriter(bag, "mcap") as w:
        for k in range(3):
            t = T0 + k * PERIOD
            w.write_camera_info(t, bad if k == 1 else K)  # type: ignore[arg-type]
            w.write_color(t, color_of(k), encoding="bgr8")
            w.write_depth(t, depth_of(k))
    with BagSource(bag) as source:
        frames = list(source)
        assert source.stats.bad_camera_infos == 1
        assert any("1 unusable camera_info message(s)" in n for n in source.notes)
    assert [f.intrinsics for f in frames] == [K, K, K]


def test_camera_info_that_is_never_usable_is_an_error_naming_the_bag(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    bad = SimpleNamespace(width_px=32, height_px=24, fx_px=math.nan, fy_px=30.0, cx_px=16.0,
                          cy_px=12.0)  # fmt: skip
    with RecordingWriter(bag, "mcap") as w:
        w.write_camera_info(T0, bad)  # type: ignore[arg-type]
        w.write_color(T0, color_of(0), encoding="bgr8")
        w.write_depth(T0, depth_of(0))
    message = (
        f"{bag}: camera_info topic /camera/camera/color/camera_info; every message is "
        "unusable, first: 1700000000000000000 ns: camera_info is not usable: focal lengths "
        "must be numbers in [1, 100000] px, got nan, 30.0"
    )
    with pytest.raises(TopicError, match=re.escape(message)):
        BagSource(bag)


def write_restart_bag(path: Path, storage: str = "mcap") -> None:
    """16 frames, then the camera restarts: its header stamps start again 100 s earlier,
    while the recorder's log time goes on (as a real recording's does)."""
    with RecordingWriter(path, storage) as w:  # type: ignore[arg-type]
        log_ns = T0
        for segment, base in enumerate((T0, T0 - 100 * 10**9)):
            for k in range(16 if segment == 0 else 15):
                t = base + k * PERIOD
                log_ns += PERIOD
                if segment == 0 and k == 0:
                    w.write_camera_info(t, K)
                frame = "camera_color_optical_frame"
                w.write(w.topics["color"], log_ns, w.image_msg(t, color_of(k), "bgr8", frame))
                w.write(w.topics["depth"], log_ns, w.image_msg(t, depth_of(k), "16UC1", frame))


def test_a_camera_restart_starts_a_new_segment_and_keeps_every_frame(tmp_path: Path) -> None:
    """Stamps jumping back used to drop every later frame (15 of 31) as out of order."""
    bag = tmp_path / "restart"
    write_restart_bag(bag)
    with BagSource(bag) as source:
        frames = list(source)
        stats = source.stats
        notes = source.notes
    assert len(frames) == 31
    assert [f.segment for f in frames] == [0] * 16 + [1] * 15
    assert (stats.segments, stats.out_of_order_color, stats.unpaired_color) == (2, 0, 0)
    assert len(notes) == 1 and notes[0].startswith("camera restart: color stamps jump back")


def test_a_small_step_back_is_still_one_message_out_of_order(tmp_path: Path) -> None:
    bag = tmp_path / "jitter"
    with RecordingWriter(bag, "mcap") as w:
        for k in (0, 1, 2, 1, 3):  # frame 1 repeated: 67 ms back, not a restart
            t = T0 + k * PERIOD
            w.write_camera_info(t, K)
            w.write_color(t, color_of(k), encoding="bgr8")
        for k in range(4):
            w.write_depth(T0 + k * PERIOD, depth_of(k))
    with BagSource(bag) as source:
        frames = list(source)
        assert source.stats.segments == 1 and source.stats.out_of_order_color == 1
    assert len(frames) == 4


def test_a_ros2_bag_directory_named_dot_bag_is_read_as_ros2(tmp_path: Path) -> None:
    """AnyReader took it for a ROS 1 file ('Is a directory')."""
    bag = tmp_path / "run"
    with RecordingWriter(bag, "mcap") as w:
        w.write_camera_info(T0, K)
        w.write_color(T0, color_of(1), encoding="bgr8")
        w.write_depth(T0, depth_of(1))
    named = tmp_path / "run.bag"
    shutil.move(bag, named)
    with BagSource(named) as source:
        assert len(list(source)) == 1


def test_a_ros1_file_named_without_dot_bag_says_how_to_read_it(tmp_path: Path) -> None:
    bag = tmp_path / "run.bag"
    with RecordingWriter(bag, "ros1") as w:
        w.write_camera_info(T0, K)
    plain = tmp_path / "recording"
    shutil.move(bag, plain)
    message = (
        f"{plain}: a ROS 1 bag, which rosbags reads only under a name ending in .bag; "
        "rename it to recording.bag"
    )
    with pytest.raises(BagError, match=re.escape(message)):
        BagSource(plain)
