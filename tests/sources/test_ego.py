"""The drone's own velocity from a `geometry_msgs/TwistStamped` topic in bags written with
rosbags: value, axis and sign, the age cut-off, every twist and frame counted, the missing
topic, and the pipeline's `ego_velocity_mps` column."""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.sample.recording import RecordingWriter
from cbgraph.sources.bag import BagSource
from cbgraph.sources.config import SourceConfig
from cbgraph.sources.errors import TopicError

MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 66_666_667
K = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
N = 8
EGO = "/mavros/local_position/velocity_body"
STORAGES = [("sqlite3", ""), ("mcap", ""), ("ros1", ".bag")]
NAN = math.nan


def f(k: int) -> int:
    """Stamp of frame k."""
    return T0 + k * PERIOD


# (header stamp, log time, linear (x, y, z)), in bag (log time) order. With max age 50 ms:
# f0 has no twist before it; f1 takes B (20 ms old); f2 takes C (stamped exactly f2); the
# next message is stamped before C (out of order, dropped); f3's newest is C, 66.7 ms old
# (too old); f4 takes D, exactly 50 ms old (the cut-off is inclusive); f5's newest E is
# 1 ns past 50 ms (too old); the NaN twist is dropped, so f6's newest is E, 116 ms old
# (too old); f7 takes F.
TWISTS = [
    (f(0) + 10 * MS, f(0) + 10 * MS, (1.0, 10.0, 100.0)),  # A
    (f(1) - 20 * MS, f(1) - 20 * MS, (2.0, 20.0, 200.0)),  # B
    (f(2), f(2), (3.0, 30.0, 300.0)),  # C
    (f(2) - 5 * MS, f(2) + 1 * MS, (9.0, 90.0, 900.0)),  # out of order
    (f(4) - 50 * MS, f(4) - 50 * MS, (4.0, 40.0, 400.0)),  # D
    (f(5) - 50 * MS - 1, f(5) - 50 * MS - 1, (5.0, 50.0, 500.0)),  # E
    (f(6) - 10 * MS, f(6) - 10 * MS, (NAN, NAN, NAN)),  # not finite
    (f(7) - 1 * MS, f(7) - 1 * MS, (7.0, 70.0, 700.0)),  # F
]
# The linear velocity each frame takes (None: none usable), before axis and sign.
TAKEN = [None, 2.0, 3.0, None, 4.0, None, None, 7.0]


def write_twist(w: RecordingWriter, topic: str, stamp_ns: int, log_ns: int, xyz) -> None:  # type: ignore[no-untyped-def]
    types = w.typestore.types
    vec = types["geometry_msgs/msg/Vector3"]
    twist = types["geometry_msgs/msg/Twist"](
        linear=vec(x=xyz[0], y=xyz[1], z=xyz[2]), angular=vec(x=0.0, y=0.0, z=0.0)
    )
    msg = types["geometry_msgs/msg/TwistStamped"](
        header=w.header(stamp_ns, "base_link"), twist=twist
    )
    w.write(topic, log_ns, msg)


def write_ego_bag(
    path: Path, storage: str, *, size: CameraIntrinsics = K, twists: bool = True
) -> None:
    with RecordingWriter(path, storage) as w:  # type: ignore[arg-type]
        events = []
        for k in range(N):
            events.append((f(k), "frame", k))
        if twists:
            for i, (_, log_ns, _) in enumerate(TWISTS):
                events.append((log_ns, "twist", i))
        for _, kind, i in sorted(events):
            if kind == "twist":
                stamp_ns, log_ns, xyz = TWISTS[i]
                write_twist(w, EGO, stamp_ns, log_ns, xyz)
            else:
                t = f(i)
                w.write_camera_info(t, size)
                w.write_color(t, np.full((size.height_px, size.width_px, 3), 90, np.uint8))
                w.write_depth(t, np.full((size.height_px, size.width_px), 3000, np.uint16))


def config(**kw) -> SourceConfig:  # type: ignore[no-untyped-def]
    return SourceConfig(ego_topic=EGO, ego_max_age_s=0.05, **kw)


@pytest.mark.parametrize(("storage", "suffix"), STORAGES)
def test_each_frame_takes_the_newest_twist_not_too_old(
    tmp_path: Path, storage: str, suffix: str
) -> None:
    bag = tmp_path / f"run{suffix}"
    write_ego_bag(bag, storage)
    with BagSource(bag, config()) as source:
        frames = list(source)
        assert source.topics["ego"] == EGO
        assert source.ego is not None
        stats = source.ego.stats.as_dict()
    assert [fr.t_ns for fr in frames] == [f(k) for k in range(N)]
    # Default axis x, sign -1: a drone flying forward (+vx body) closes on the person, so
    # the camera moves towards them: negative ego velocity.
    assert [fr.ego_velocity_mps for fr in frames] == [None if v is None else -v for v in TAKEN]
    assert stats == {
        "ego_messages": 8,
        "ego_out_of_order": 1,
        "ego_not_finite": 1,
        "frames_with_ego": 4,
        "frames_ego_too_old": 3,
        "frames_ego_none_before": 1,
    }
    # Every twist and every frame lands in exactly one count.
    assert stats["ego_messages"] == len(TWISTS)
    assert sum(v for k, v in stats.items() if k.startswith("frames_")) == N


@pytest.mark.parametrize(
    ("axis", "sign", "scale"), [("y", 1.0, 10.0), ("z", -0.5, -50.0), ("x", 2.0, 2.0)]
)
def test_axis_and_sign(tmp_path: Path, axis: str, sign: float, scale: float) -> None:
    bag = tmp_path / "run"
    write_ego_bag(bag, "mcap")
    with BagSource(bag, config(ego_axis=axis, ego_sign=sign)) as source:
        got = [fr.ego_velocity_mps for fr in source]
    # The y components are 10x, the z components 100x the x components.
    assert got == [None if v is None else scale * v for v in TAKEN]


def test_without_ego_topic_frames_carry_none(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    write_ego_bag(bag, "sqlite3")
    with BagSource(bag) as source:
        assert source.ego is None and "ego" not in source.topics
        assert [fr.ego_velocity_mps for fr in source] == [None] * N


def test_missing_ego_topic_lists_the_bags_topics(tmp_path: Path) -> None:
    bag = tmp_path / "noego"
    write_ego_bag(bag, "mcap", twists=False)
    with pytest.raises(TopicError) as info:
        BagSource(bag, config())
    assert str(info.value) == (
        f"{bag}: no ego velocity (geometry_msgs/TwistStamped) topic; looked for {EGO}; "
        "the bag has: "
        "/camera/camera/aligned_depth_to_color/image_raw [sensor_msgs/msg/Image], "
        "/camera/camera/color/camera_info [sensor_msgs/msg/CameraInfo], "
        "/camera/camera/color/image_raw [sensor_msgs/msg/Image]"
    )


def test_ego_topic_of_wrong_type(tmp_path: Path) -> None:
    bag = tmp_path / "posego"
    with RecordingWriter(bag, "mcap") as w:
        w.write_pose(EGO, f(0), (1.0, 0.0, 0.0))
        w.write_camera_info(f(0), K)
        w.write_color(f(0), np.zeros((24, 32, 3), np.uint8))
        w.write_depth(f(0), np.zeros((24, 32), np.uint16))
    with pytest.raises(
        TopicError,
        match=r"ego velocity \(geometry_msgs/TwistStamped\) topic "
        r"/mavros/local_position/velocity_body has type geometry_msgs/msg/PoseStamped, "
        r"expected geometry_msgs/msg/TwistStamped",
    ):
        BagSource(bag, config())


def test_bad_ego_settings_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"ego_max_age_s must be positive, got 0\.0"):
        SourceConfig(ego_max_age_s=0.0)
    with pytest.raises(ValueError, match=r"ego_sign must be a finite non-zero factor, got 0\.0"):
        SourceConfig(ego_sign=0.0)
    with pytest.raises(ValueError, match=r"ego_axis must be x, y or z, got 'w'"):
        SourceConfig(ego_axis="w")  # type: ignore[arg-type]


def test_ego_settings_load_from_yaml(tmp_path: Path) -> None:
    from cbgraph.config import ConfigError, load_config

    good = tmp_path / "ego.yaml"
    good.write_text(f"source:\n  ego_topic: {EGO}\n  ego_axis: z\n  ego_sign: -1.0\n")
    cfg = load_config(good).source
    assert (cfg.ego_topic, cfg.ego_axis, cfg.ego_sign, cfg.ego_max_age_s) == (EGO, "z", -1.0, 0.1)
    bad = tmp_path / "bad.yaml"
    bad.write_text("source:\n  ego_axis: forward\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: source.ego_axis: 'forward' is not one of"):
        load_config(bad)


def test_pipeline_writes_the_ego_column(tmp_path: Path) -> None:
    """`cbgraph run`'s measurements carry the bag's ego velocity (real front end: the
    YOLO11n-pose network finds nobody in these plain frames, the ego value passes anyway)."""
    os.environ.setdefault("YOLO_OFFLINE", "1")
    from dataclasses import replace

    from cbgraph.config import load_config
    from cbgraph.pipeline.offline import run_offline

    cam = CameraIntrinsics(160, 120, 150.0, 150.0, 80.0, 60.0)
    bag = tmp_path / "run"
    write_ego_bag(bag, "mcap", size=cam)
    cfg = load_config()
    cfg = replace(cfg, source=replace(cfg.source, ego_topic=EGO, ego_max_age_s=0.05))
    result = run_offline(cfg, bag, tmp_path / "out", progress=False)
    assert result.completed
    with open(result.outputs.measurements_csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["t_ns"]) for r in rows] == [f(k) for k in range(N)]
    assert [r["ego_velocity_mps"] for r in rows] == ["" if v is None else repr(-v) for v in TAKEN]
    assert result.counts["ego"]["frames_with_ego"] == 4
    assert result.counts["topics"]["ego"] == EGO
    # Read back by the measurement reader, the column becomes Measurement.ego_velocity_mps.
    from cbgraph.io.csv_files import read_measurements

    back = read_measurements(result.outputs.measurements_csv)
    assert [m.ego_velocity_mps for m in back.measurements] == [
        None if v is None else -v for v in TAKEN
    ]
