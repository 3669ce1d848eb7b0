"""Bags written with rosbags (ROS 2 sqlite3 and mcap, ROS 1) read back as paired frames."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.errors import InputError
from cbgraph.sample.recording import RecordingWriter
from cbgraph.sources.bag import BagSource
from cbgraph.sources.config import SourceConfig
from cbgraph.sources.errors import BagError, EncodingError, TopicError

MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000
K = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
PERIOD = 66_666_667
# Depth offsets from the colour stamp, ms; None: no depth for that colour frame. 30 ms is
# beyond the 20 ms tolerance (from k=4 and from k=5), so both go unpaired.
DEPTH_OFFSETS_MS = [1, -3, None, 5, 30, 0, 2, 0]
STORAGES = [("sqlite3", ""), ("mcap", ""), ("ros1", ".bag")]


def color_of(k: int) -> np.ndarray:
    return np.full((24, 32, 3), 10 * k, np.uint8)


def write_pairing_bag(path: Path, storage: str) -> None:
    with RecordingWriter(path, storage) as w:  # type: ignore[arg-type]
        for k, off in enumerate(DEPTH_OFFSETS_MS):
            t = T0 + k * PERIOD
            w.write_camera_info(t, K)
            w.write_color(t, color_of(k), encoding="bgr8")
            if k == 3:  # a repeated colour stamp: out of order, dropped and counted
                w.write_color(t, color_of(25), encoding="bgr8")
            if off is not None:
                w.write_depth(t + off * MS, np.full((24, 32), 1000 * (k + 1), np.uint16))
        # A depth frame 500 ms in, 33 ms from the last colour frame: unpaired.
        w.write_depth(T0 + 500 * MS, np.full((24, 32), 9000, np.uint16))


@pytest.mark.parametrize(("storage", "suffix"), STORAGES)
def test_pairing_accounts_for_every_message(tmp_path: Path, storage: str, suffix: str) -> None:
    bag = tmp_path / f"run{suffix}"
    write_pairing_bag(bag, storage)
    with BagSource(bag) as source:
        frames = list(source)
        stats = source.stats
    assert [round((f.t_ns - T0) / PERIOD) for f in frames] == [0, 1, 3, 5, 6, 7]
    for f in frames:
        k = round((f.t_ns - T0) / PERIOD)
        assert f.color.shape == (24, 32, 3) and int(f.color[0, 0, 0]) == 10 * k
        assert np.allclose(f.depth_m, k + 1.0)
        assert f.intrinsics == K
        assert f.depth_t_ns - f.t_ns == DEPTH_OFFSETS_MS[k] * MS  # type: ignore[operator]
    assert stats.color_messages == 9 and stats.depth_messages == 8
    assert (stats.paired, stats.unpaired_color, stats.out_of_order_color) == (6, 2, 1)
    assert stats.unpaired_depth == 2
    assert stats.color_messages == stats.paired + stats.unpaired_color + stats.out_of_order_color
    assert stats.depth_messages == stats.paired + stats.unpaired_depth + stats.out_of_order_depth


def test_topics_resolve_per_driver(tmp_path: Path) -> None:
    bag = tmp_path / "viewer.bag"
    write_pairing_bag(bag, "ros1")
    with BagSource(bag) as source:
        assert source.topics == {
            "color": "/device_0/sensor_1/Color_0/image/data",
            "depth": "/device_0/sensor_0/Depth_0/image/data",
            "camera_info": "/device_0/sensor_1/Color_0/info/camera_info",
        }


def test_missing_topic_lists_the_bags_topics(tmp_path: Path) -> None:
    bag = tmp_path / "nodepth"
    with RecordingWriter(bag, "mcap") as w:
        w.write_camera_info(T0, K)
        w.write_color(T0, color_of(0))
    with pytest.raises(TopicError) as info:
        BagSource(bag)
    assert str(info.value) == (
        f"{bag}: no aligned depth image topic; looked for "
        "/camera/camera/aligned_depth_to_color/image_raw, "
        "/camera/camera/aligned_depth_to_color/image_raw/compressedDepth, "
        "/camera/aligned_depth_to_color/image_raw, "
        "/camera/aligned_depth_to_color/image_raw/compressedDepth, "
        "/device_0/sensor_0/Depth_0/image/data; the bag has: "
        "/camera/camera/color/camera_info [sensor_msgs/msg/CameraInfo], "
        "/camera/camera/color/image_raw [sensor_msgs/msg/Image]"
    )


def test_topic_of_wrong_type(tmp_path: Path) -> None:
    bag = tmp_path / "wrong"
    with RecordingWriter(bag, "sqlite3") as w:
        w.write_pose("/camera/camera/color/image_raw", T0, (0.0, 0.0, 0.0))
    with pytest.raises(
        TopicError,
        match=r"colour image topic /camera/camera/color/image_raw has type "
        r"geometry_msgs/msg/PoseStamped, expected sensor_msgs/msg/Image or "
        r"sensor_msgs/msg/CompressedImage",
    ):
        BagSource(bag)


def test_configured_topics_override_the_defaults(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    write_pairing_bag(bag, "mcap")
    cfg = SourceConfig(color_topics=("/other",))
    with pytest.raises(TopicError, match=r"no colour image topic; looked for /other; the bag has"):
        BagSource(bag, cfg)


def test_missing_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"nothere: no such bag"):
        BagSource(tmp_path / "nothere")


def test_not_a_bag(tmp_path: Path) -> None:
    p = tmp_path / "junk.bag"
    p.write_bytes(b"this is not a rosbag\n" * 10)
    with pytest.raises(BagError, match=r"junk.bag: cannot open bag \(truncated or corrupt\?\)"):
        BagSource(p)


@pytest.mark.parametrize(("storage", "suffix"), STORAGES)
def test_truncated_bag_is_a_clear_error(tmp_path: Path, storage: str, suffix: str) -> None:
    bag = tmp_path / f"run{suffix}"
    write_pairing_bag(bag, storage)
    if storage == "ros1":
        target = bag
    else:
        target = next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    pattern = r"(cannot open bag|cannot read messages) \(truncated or corrupt\?\)"
    with pytest.raises(BagError, match=pattern), BagSource(bag) as source:
        list(source)


def test_unsupported_encoding_mid_bag(tmp_path: Path) -> None:
    bag = tmp_path / "yuv"
    with RecordingWriter(bag, "mcap") as w:
        for k in range(3):
            t = T0 + k * PERIOD
            w.write_camera_info(t, K)
            if k < 2:
                w.write_color(t, color_of(k))
            else:
                msg = w.image_msg(t, np.zeros((24, 32, 2), np.uint8), "yuv422", "cam")
                w.write(w.topics["color"], t, msg)
            w.write_depth(t, np.full((24, 32), 1000, np.uint16))
    with BagSource(bag) as source:
        it = iter(source)
        assert [next(it).t_ns, next(it).t_ns] == [T0, T0 + PERIOD]
        with pytest.raises(EncodingError, match=r"unsupported colour encoding 'yuv422'"):
            next(it)


def test_depth_of_another_size_without_registration(tmp_path: Path) -> None:
    bag = tmp_path / "sizes"
    with RecordingWriter(bag, "sqlite3") as w:
        w.write_camera_info(T0, K)
        w.write_color(T0, color_of(0))
        w.write_depth(T0, np.full((12, 16), 1000, np.uint16))
    with (
        BagSource(bag) as source,
        pytest.raises(
            InputError,
            match=r"colour \(/camera/camera/color/image_raw\) is 32x24 but depth "
            r"\(/camera/camera/aligned_depth_to_color/image_raw\) is 16x12; depth must be "
            r"aligned to colour and this bag has no registration data",
        ),
    ):
        list(source)


def test_copy_of_bag_reads_the_same(tmp_path: Path) -> None:
    # A bag directory is self-contained: moved elsewhere it reads the same.
    bag = tmp_path / "run"
    write_pairing_bag(bag, "sqlite3")
    moved = tmp_path / "moved"
    shutil.copytree(bag, moved)
    with BagSource(moved) as source:
        assert len(list(source)) == 6
