"""Ground truth: interpolation, gaps, late start, the pose-pair distance, the CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cbgraph.sample.recording import RecordingWriter
from cbgraph.sources.bag import open_reader
from cbgraph.sources.errors import GroundTruthError, TopicError
from cbgraph.sources.ground_truth import (
    GroundTruth,
    Track,
    ground_truth_from_bag,
    ground_truth_from_csv,
)

MS = 1_000_000


def track(t_ms: list[int], values: list[float]) -> Track:
    return Track("d", np.array(t_ms, np.int64) * MS, np.array(values, float).reshape(-1, 1))


def test_linear_interpolation_by_hand() -> None:
    gt = GroundTruth("x", max_gap_s=0.1, distance=track([0, 10, 20], [2.0, 3.0, 5.0]))
    # 5 ms: halfway between 2.0 and 3.0; 15 ms: halfway between 3.0 and 5.0; 10 ms exact.
    assert gt.lookup(5 * MS).distance_m == pytest.approx(2.5)
    assert gt.lookup(15 * MS).distance_m == pytest.approx(4.0)
    assert gt.lookup(10 * MS).distance_m == 3.0
    assert gt.found == 3


def test_gap_late_start_and_early_end_are_counted_not_filled() -> None:
    # Samples at 100..200 ms, then a 300 ms gap, then 500..600 ms; max gap 50 ms.
    t = [100, 150, 200, 500, 550, 600]
    gt = GroundTruth("x", max_gap_s=0.05, distance=track(t, [1, 1, 1, 2, 2, 2]))
    answers = [gt.lookup(ms * MS) for ms in (0, 50, 120, 300, 520, 700)]
    assert [a.reason for a in answers] == [
        "before_start",
        "before_start",
        None,
        "in_gap",
        None,
        "after_end",
    ]
    assert [a.distance_m for a in answers] == [None, None, 1.0, None, 2.0, None]
    rep = gt.report()
    assert rep["gaps"] == {"d": [[200 * MS, 500 * MS]]}
    assert rep["starts_late_s"] == pytest.approx(0.1)
    assert rep["ends_early_s"] == pytest.approx(0.1)
    assert rep["frames_without_ground_truth"] == {"before_start": 2, "in_gap": 1, "after_end": 1}
    warnings = gt.warnings()
    assert warnings[0] == "ground truth starts 0.100 s after the first frame"
    assert "ground truth d: gap of 0.300 s from 200000000 ns" in warnings
    assert warnings[-1] == "4 frames have no ground truth (after_end 1, before_start 2, in_gap 1)"


def test_unordered_stamps_are_an_error() -> None:
    with pytest.raises(
        GroundTruthError,
        match=r"d: stamps must increase; sample 2 \(10000000 ns\) is not after sample 1",
    ):
        track([0, 20, 10], [1, 2, 3])


def test_csv(tmp_path: Path) -> None:
    p = tmp_path / "gt.csv"
    p.write_text("t_ns,distance_m\n0,2.0\n100000000,4.0\n")
    gt = ground_truth_from_csv(p, max_gap_s=0.2)
    assert gt.lookup(25_000_000).distance_m == pytest.approx(2.5)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,d\n0,1\n", r"the header must be 't_ns,distance_m'"),
        (
            "t_ns,distance_m\n0.5,1\n",
            r"line 2: expected an integer t_ns and a number distance_m, got \['0.5', '1'\]",
        ),
        ("t_ns,distance_m\n0,1,2\n", r"line 2: expected 2 columns, got 3"),
        ("t_ns,distance_m\n", r"no ground-truth samples"),
    ],
)
def test_bad_csv(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "gt.csv"
    p.write_text(text)
    with pytest.raises(GroundTruthError, match=message):
        ground_truth_from_csv(p, 0.1)


def test_pose_pair_gives_euclidean_distance_between_origins(tmp_path: Path) -> None:
    bag = tmp_path / "poses"
    with RecordingWriter(bag, "mcap") as w:
        for k in range(3):
            t = 1_000 * MS + k * 10 * MS
            # Camera at (1, 1, 1); body 3 m along x and 4 m along z from it at k = 0,
            # moving 0.1 m per sample along x: distances 5, sqrt(3.1^2 + 16), sqrt(3.2^2 + 16).
            w.write_pose(w.topics["camera_pose"], t, (1.0, 1.0, 1.0))
            w.write_pose(w.topics["body_pose"], t, (4.0 + 0.1 * k, 1.0, 5.0))
    reader = open_reader(bag)
    try:
        gt = ground_truth_from_bag(
            reader, "/vrpn_client_node/camera/pose", "/vrpn_client_node/body/pose", 0.1, bag
        )
    finally:
        reader.close()
    assert gt is not None
    assert gt.lookup(1_000 * MS).distance_m == pytest.approx(5.0)
    assert gt.lookup(1_015 * MS).distance_m == pytest.approx(np.hypot(3.15, 4.0))
    assert gt.lookup(1_020 * MS).distance_m == pytest.approx(np.hypot(3.2, 4.0))


def test_one_pose_topic_missing_lists_the_topics(tmp_path: Path) -> None:
    bag = tmp_path / "one"
    with RecordingWriter(bag, "sqlite3") as w:
        w.write_pose(w.topics["camera_pose"], 1, (0.0, 0.0, 0.0))
    reader = open_reader(bag)
    try:
        with pytest.raises(
            TopicError,
            match=r"no ground-truth pose topic /body; the bag has: "
            r"/vrpn_client_node/camera/pose \[geometry_msgs/msg/PoseStamped\]",
        ):
            ground_truth_from_bag(reader, "/vrpn_client_node/camera/pose", "/body", 0.1, bag)
        assert ground_truth_from_bag(reader, "/a", "/b", 0.1, bag) is None
    finally:
        reader.close()
