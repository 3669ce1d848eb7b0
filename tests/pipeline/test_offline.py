"""`cbgraph run` end to end: bags written with rosbags through the real front end (YOLO11n-pose
on a real person), the estimators and the sinks; every frame accounted for; bad input."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cbgraph.camera import D435I_COLOR_640x480 as CAM
from cbgraph.cli.main import main
from cbgraph.sample.person import composite, cut_out_person
from cbgraph.sample.recording import RecordingWriter

os.environ.setdefault("YOLO_OFFLINE", "1")

MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 66_666_667
N = 8
BLANK = 2  # no person in this frame
NO_DEPTH = 5  # no depth message for this frame: unpaired colour
CAMERA_WORLD = (0.0, 0.0, 1.0)


def z_of(k: int) -> float:
    return 2.5 + 0.05 * k


def frame_image(k: int) -> np.ndarray:
    background = np.full((CAM.height_px, CAM.width_px, 3), 170, np.uint8)
    if k == BLANK:
        return background
    sh_px = CAM.fx_px * 0.5 / z_of(k)  # pinhole projection of a 0.50 m S-H line
    image, _ = composite(
        background, cut_out_person(), sh_target_px=sh_px, sh_mid_target_px=(320.0, 240.0)
    )
    return image


def write_run(
    path: Path,
    storage: str,
    *,
    no_depth: tuple[int, ...] = (NO_DEPTH,),
    bad_color: int | None = None,
    pose_window: tuple[int, int] | None = None,
    pose_gap: tuple[int, int] | None = None,
) -> None:
    """N frames at 15 Hz; depth a plane at z_of(k) (mm); mocap poses every 10 ms.

    pose_window: (first, last) frame the poses cover (default all); pose_gap: no poses from
    20 ms before frame a to 20 ms after frame b.
    """
    with RecordingWriter(path, storage) as w:  # type: ignore[arg-type]
        first, last = pose_window or (0, N - 1)
        pose_stamps = list(
            range(T0 + first * PERIOD - 5 * MS, T0 + last * PERIOD + 10 * MS, 10 * MS)
        )
        if pose_gap is not None:
            lo, hi = T0 + pose_gap[0] * PERIOD - 20 * MS, T0 + pose_gap[1] * PERIOD + 20 * MS
            pose_stamps = [t for t in pose_stamps if not lo < t < hi]
        for t_pose in pose_stamps:
            # Body z_of(k) m in front of the camera (world x forward), linear in time.
            kk = (t_pose - T0) / PERIOD
            w.write_pose(w.topics["camera_pose"], t_pose, CAMERA_WORLD)
            w.write_pose(w.topics["body_pose"], t_pose, (2.5 + 0.05 * kk, 0.0, 1.0))
        for k in range(N):
            t = T0 + k * PERIOD
            w.write_camera_info(t, CAM)
            if k == bad_color:
                msg = w.image_msg(
                    t, np.zeros((CAM.height_px, CAM.width_px, 2), np.uint8), "yuv422", "cam"
                )
                w.write(w.topics["color"], t, msg)
            else:
                raw = storage == "ros1" or bad_color is not None  # one colour topic
                w.write_color(t, frame_image(k), jpeg_quality=None if raw else 90)
            if k not in no_depth:
                w.write_depth(
                    t + 2 * MS,
                    np.full((CAM.height_px, CAM.width_px), round(1000 * z_of(k)), np.uint16),
                )


def read_topic(bag: Path, topic: str) -> list[tuple[int, Any]]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [
            (t, reader.deserialize(raw, c.msgtype))
            for c, t, raw in reader.messages(connections=conns)
        ]


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_confirm_auto_confirms_the_captured_target(tmp_path: Path) -> None:
    bag = tmp_path / "in"
    write_run(bag, "mcap")
    out = tmp_path / "out"
    args = ["run", "--input", str(bag), "--output", str(out), "--no-progress"]
    assert main([*args, "--confirm", "auto"]) == 0
    identity = json.loads((out / "summary.json").read_text())["counts"]["identity"]
    assert (identity["state"], identity["confirm"]) == ("confirmed", "auto")
    captured, confirmed = identity["events"]
    assert (captured["kind"], confirmed["kind"], confirmed["how"]) == (
        "captured",
        "confirmed",
        "auto",
    )
    assert captured["frame"] == confirmed["frame"] and captured["t_ns"] == confirmed["t_ns"]
    per_frame = [r["identity"] for r in rows(out / "frames.csv")]
    assert per_frame[captured["frame"]] == "confirmed"


@pytest.mark.parametrize(("storage", "suffix"), [("sqlite3", ""), ("mcap", ""), ("ros1", ".bag")])
def test_round_trip(
    tmp_path: Path, storage: str, suffix: str, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / f"in{suffix}"
    write_run(bag, storage)
    out = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "--input",
                str(bag),
                "--output",
                str(out),
                "--estimator",
                "ekf",
                "--no-progress",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "frames read 8, processed 7, unpaired colour 1 / depth 0, without person 1" in printed

    summary = json.loads((out / "summary.json").read_text())
    c = summary["counts"]
    assert summary["completed"] is True
    # Every colour frame is accounted for: processed or unpaired; of the processed, one has
    # no person.
    assert c["frames_read"] == c["processed"] + c["unpaired_color"] + c["out_of_order_color"] == 8
    assert (c["processed"], c["unpaired_color"], c["without_person"]) == (7, 1, 1)
    assert c["with_ground_truth"] == 7 and c["no_ground_truth"] == 0

    # The target was captured on the first frame with a person (no reference image) and,
    # with nobody to confirm it, stays unconfirmed; frames.csv says so frame by frame.
    identity = c["identity"]
    assert (identity["state"], identity["confirm"], identity["swaps_undone"]) == (
        "unconfirmed",
        "operator",
        0,
    )
    per_frame = [r["identity"] for r in rows(out / "frames.csv")]
    first = per_frame.index("unconfirmed")
    assert set(per_frame[:first]) <= {"none"} and set(per_frame[first:]) == {"unconfirmed"}
    assert [(e["kind"], e["frame"], e["how"]) for e in identity["events"]] == [
        ("captured", first, "body")
    ]
    assert f"target identity: unconfirmed (captured at frame {first} (body" in printed

    measured = rows(out / "measurements.csv")
    estimates = rows(out / "estimates_ekf.csv")
    frames = [k for k in range(N) if k != NO_DEPTH]
    assert [int(r["t_ns"]) for r in measured] == [T0 + k * PERIOD for k in frames]
    assert [int(r["t_ns"]) for r in estimates] == [T0 + k * PERIOD for k in frames]
    for k, r in zip(frames, measured, strict=True):
        if k == BLANK:
            assert r["depth_m"] == "" and r["keypoint_m"] == ""
        else:
            # Depth along the S-H line of a plane at z: z (1 mm steps); the pinhole model
            # with the network's S-H length: within 10% of z.
            assert float(r["depth_m"]) == pytest.approx(z_of(k), abs=0.001)
            assert float(r["keypoint_m"]) == pytest.approx(z_of(k), rel=0.10)

    # The estimate bag: one Range per frame with the CSV's distance and variance.
    out_bag = out / "bag_ekf"
    dist = read_topic(out_bag, "/cbgraph/distance")
    assert [t for t, _ in dist] == [T0 + k * PERIOD for k in frames]
    for (t, msg), r in zip(dist, estimates, strict=True):
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t
        assert msg.range == pytest.approx(float(r["distance_m"]), rel=1e-6)
        assert msg.variance == pytest.approx(float(r["variance_m2"]), rel=1e-6)
    depth = read_topic(out_bag, "/cbgraph/depth_reading")
    assert [round(m.range, 3) for _, m in depth] == [
        round(z_of(k), 3) for k in frames if k != BLANK
    ]
    used = read_topic(out_bag, "/cbgraph/depth_used")
    assert [m.data for _, m in used] == [r["depth_used"] == "1" for r in estimates]
    lines = read_topic(out_bag, "/cbgraph/sh_line")
    assert len(lines) == 6 and all(len(m.points) == 2 for _, m in lines)
    for (_, m), r in zip(lines, [r for r in rows(out / "frames.csv") if r["sh_px"]], strict=True):
        assert math.dist(
            (m.points[0].x, m.points[0].y), (m.points[1].x, m.points[1].y)
        ) == pytest.approx(float(r["sh_px"]))
    gt = read_topic(out_bag, "/cbgraph/ground_truth")
    assert [m.range for _, m in gt] == pytest.approx([z_of(k) for k in frames], abs=1e-6)

    table = (out / "table.md").read_text()
    assert "| ekf (online) |" in table and (out / "plot.png").stat().st_size > 10_000


def test_both_estimators_and_ground_truth_gaps(tmp_path: Path) -> None:
    bag = tmp_path / "gaps"
    # Poses start at frame 2 and miss frames 4-5 (a 107 ms hole, over the 100 ms max gap).
    write_run(bag, "mcap", no_depth=(), pose_window=(2, N - 1), pose_gap=(4, 5))
    out = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "--input",
                str(bag),
                "--output",
                str(out),
                "--estimator",
                "ekf",
                "--estimator",
                "smoother",
                "--no-progress",
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    c = summary["counts"]
    assert c["processed"] == 8 and c["with_ground_truth"] == 4 and c["no_ground_truth"] == 4
    assert c["ground_truth"]["frames_without_ground_truth"] == {"before_start": 2, "in_gap": 2}
    assert (
        summary["warnings"][0] == "ground truth starts 0.128 s after the first frame"
    )  # 2 periods - 5 ms
    frames = rows(out / "frames.csv")
    assert [r["ground_truth_m"] == "" for r in frames] == [
        True,
        True,
        False,
        False,
        True,
        True,
        False,
        False,
    ]
    names = [r["name"] for r in summary["table_cm"]]
    assert names == [
        "keypoint (monocular)",
        "depth (S-H line)",
        "ekf (online)",
        "smoother (online)",
        "smoother (smoothed, fixed lag)",
    ]
    assert summary["table_cm"][1]["n"] == 3 and summary["table_cm"][1]["frames"] == 8
    assert len(rows(out / "estimates_smoother.csv")) == 8
    assert "smoothed_distance_m" in rows(out / "estimates_smoother.csv")[0]


def test_ground_truth_csv_option(tmp_path: Path) -> None:
    bag = tmp_path / "in"
    write_run(bag, "sqlite3", no_depth=(), pose_window=(0, 0))
    gt = tmp_path / "gt.csv"
    gt.write_text("t_ns,distance_m\n" + "".join(f"{T0 + k * PERIOD},{z_of(k)}\n" for k in range(N)))
    out = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "--input",
                str(bag),
                "--output",
                str(out),
                "--ground-truth",
                str(gt),
                "--no-progress",
            ]
        )
        == 0
    )
    c = json.loads((out / "summary.json").read_text())["counts"]
    assert c["with_ground_truth"] == 8 and c["ground_truth"]["source"] == str(gt)


def test_error_mid_run_keeps_the_outputs_so_far(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "bad"
    write_run(bag, "mcap", no_depth=(), bad_color=4)
    out = tmp_path / "out"
    argv = ["run", "--input", str(bag), "--output", str(out), "--no-progress", "--strict"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cbgraph run: error: unsupported colour encoding 'yuv422'" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False
    assert summary["error"].startswith(
        "UnsupportedEncodingError: unsupported colour encoding 'yuv422'"
    )
    assert summary["counts"]["processed"] == 4
    assert len(rows(out / "measurements.csv")) == 4
    kind = summary["estimators"][0]
    assert len(rows(out / f"estimates_{kind}.csv")) == 4
    assert len(read_topic(out / f"bag_{kind}", "/cbgraph/distance")) == 4
    assert (out / "table.md").exists()


def test_missing_topic_and_truncated_bag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "nocolor"
    with RecordingWriter(bag, "mcap") as w:
        w.write_camera_info(T0, CAM)
    assert (
        main(["run", "--input", str(bag), "--output", str(tmp_path / "o1"), "--no-progress"]) == 2
    )
    err = capsys.readouterr().err
    assert "no colour image topic; looked for /camera/camera/color/image_raw" in err
    assert "the bag has: /camera/camera/color/camera_info [sensor_msgs/msg/CameraInfo]" in err

    bag = tmp_path / "cut.bag"
    write_run(bag, "ros1")
    bag.write_bytes(bag.read_bytes()[:5000])
    assert (
        main(["run", "--input", str(bag), "--output", str(tmp_path / "o2"), "--no-progress"]) == 2
    )
    assert "(truncated or corrupt?)" in capsys.readouterr().err


def test_corrupt_frame_is_counted_and_the_run_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "bad"
    write_run(bag, "mcap", no_depth=(), bad_color=4)
    out = tmp_path / "out"
    assert main(["run", "--input", str(bag), "--output", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "warning: corrupt frame skipped: frame " in printed
    assert "unsupported colour encoding 'yuv422'" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True
    counts = summary["counts"]
    assert counts["corrupt_frames"] == 1 and counts["processed"] == N
    # Every frame has its rows: the corrupt one as a frame without readings.
    measurements = rows(out / "measurements.csv")
    assert len(measurements) == N
    assert measurements[4]["keypoint_m"] == "" and measurements[4]["depth_m"] == ""
    frames = rows(out / "frames.csv")
    assert (frames[4]["keypoint_reason"], frames[4]["depth_reason"]) == (
        "corrupt_frame",
        "corrupt_frame",
    )
    kind = summary["estimators"][0]
    assert len(rows(out / f"estimates_{kind}.csv")) == N
    stats = counts["estimator_stats"][kind]
    assert stats["updates"] == N and stats["depth_used"] + stats["depth_gated"] <= N - 1


def test_output_bag_is_never_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    (out / "bag_ekf").mkdir(parents=True)
    bag = tmp_path / "in"
    write_run(bag, "mcap")
    assert (
        main(
            [
                "run",
                "--input",
                str(bag),
                "--output",
                str(out),
                "--estimator",
                "ekf",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "bag_ekf exists already; choose an empty output directory" in capsys.readouterr().err


def test_unknown_estimator(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "run",
                "--input",
                str(tmp_path),
                "--output",
                str(tmp_path / "o"),
                "--estimator",
                "kalman",
            ]
        )
        == 2
    )
    assert "unknown estimator kind 'kalman'; known kinds: ekf, smoother" in capsys.readouterr().err
