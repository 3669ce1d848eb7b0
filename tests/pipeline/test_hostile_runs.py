"""`cbgraph run`, `online`, `estimate`, `eval` and `frame` under hostile input and
interruption, through the real front end (YOLO11n-pose) and real bags: a stream that can
never be read is an error, a camera restart a counted new segment, SIGTERM a clean stop
with readable outputs, an output never half-written nor written over its input, JSON that
strict parsers read, and weights that are not a checkpoint refused before they are loaded.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.cli.main import main
from cbgraph.io.atomic import atomic_text
from cbgraph.sample.recording import RecordingWriter

os.environ.setdefault("YOLO_OFFLINE", "1")

T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 66_666_667
SMALL = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
VGA = CameraIntrinsics(640, 480, 612.0, 612.0, 320.0, 240.0)
FRAME_ID = "camera_color_optical_frame"


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def strict_json(text: str) -> object:
    """json.loads that refuses NaN and Infinity, as strict parsers (JavaScript, jq) do."""

    def refuse(token: str) -> object:
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def read_bag_messages(path: Path) -> int:
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        return sum(1 for _ in reader.messages())


def write_frames(path: Path, n: int, camera: CameraIntrinsics, *, depth_shape=None) -> None:  # type: ignore[no-untyped-def]
    """n frames of a grey scene with a plane at 3 m, raw bgr8 colour and 16UC1 depth."""
    h, w = camera.height_px, camera.width_px
    with RecordingWriter(path, "mcap") as writer:
        for k in range(n):
            t = T0 + k * PERIOD
            writer.write_camera_info(t, camera)
            writer.write_color(t, np.full((h, w, 3), 120, np.uint8), encoding="bgr8")
            writer.write_depth(t, np.full(depth_shape or (h, w), 3000, np.uint16))


def test_depth_that_never_matches_colour_ends_the_run_with_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every frame used to be counted corrupt, with rc 0 and a table of NaN."""
    bag = tmp_path / "run"
    write_frames(bag, 3, SMALL, depth_shape=(12, 16))
    out = tmp_path / "out"
    assert main(["run", "--input", str(bag), "--output", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "cbgraph run: error: " in err and "is 32x24 but depth" in err and "is 16x12" in err
    summary = strict_json((out / "summary.json").read_text())
    assert summary["completed"] is False  # type: ignore[index]
    assert summary["error"].startswith("SizeMismatchError: ")  # type: ignore[index]


def test_a_camera_restart_resets_the_estimators_and_keeps_every_frame(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """16 of 31 frames used to be dropped, said only in summary.json."""
    bag = tmp_path / "restart"
    write_restart_bag(bag)
    out = tmp_path / "out"
    argv = ["run", "--input", str(bag), "--output", str(out), "--no-progress"]
    assert main([*argv, "--estimator", "ekf", "--estimator", "smoother"]) == 0
    printed = capsys.readouterr().out
    assert "warning: camera restart: color stamps jump back" in printed
    summary = strict_json((out / "summary.json").read_text())
    counts = summary["counts"]  # type: ignore[index]
    assert counts["processed"] == 31 and counts["stream_restarts"] == 1
    assert counts["out_of_order_color"] == 0
    for kind in ("ekf", "smoother"):
        assert len(rows(out / f"estimates_{kind}.csv")) == 31


def write_restart_bag(path: Path) -> None:
    """15 frames, then a camera restart: header stamps start again 100 s earlier while the
    recorder's log time goes on, as in a real recording; 16 frames after it."""
    h, w = SMALL.height_px, SMALL.width_px
    with RecordingWriter(path, "mcap") as writer:
        log_ns = T0
        writer.write_camera_info(T0 - 200 * 10**9, SMALL)
        for segment, base in enumerate((T0, T0 - 100 * 10**9)):
            for k in range(15 if segment == 0 else 16):
                t, log_ns = base + k * PERIOD, log_ns + PERIOD
                color = writer.image_msg(t, np.full((h, w, 3), 90, np.uint8), "bgr8", FRAME_ID)
                depth = writer.image_msg(t, np.full((h, w), 3000, np.uint16), "16UC1", FRAME_ID)
                writer.write(writer.topics["color"], log_ns, color)
                writer.write(writer.topics["depth"], log_ns, depth)


def test_the_online_replay_goes_on_through_a_camera_restart(tmp_path: Path) -> None:
    """The replay used to end silently at the restart (every later frame out of order)."""
    from cbgraph.clock import ManualClock
    from cbgraph.config import load_config
    from cbgraph.pipeline.frontends import CameraFrontEnd
    from cbgraph.pipeline.loop import FrameLoop
    from cbgraph.sources.feed import ScheduledFeed
    from cbgraph.sources.replay import BagReplaySource
    from estimators.registry import create

    bag = tmp_path / "restart"
    write_restart_bag(bag)
    config = load_config()
    source = BagReplaySource(bag, ManualClock(), speed=1.0, source_config=config.source)
    clock = ManualClock()  # the network's time is not on this clock: nothing is skipped
    outputs: list[object] = []
    runner = FrameLoop(
        ScheduledFeed(iter(source), clock),
        CameraFrontEnd(config),
        create(config.estimator),
        config=config.online,
        clock=clock,
        sinks=[outputs.append],
    )
    runner.run()
    frames = [o.frame_t_ns for o in outputs if o.frame_t_ns is not None]  # type: ignore[attr-defined]
    assert len(frames) == 31
    assert runner.telemetry.counters()["stamp_resets"] == 1
    assert "stamp_resets 1" in runner.report()


def _wait_for_rows(path: Path, n: int, process: subprocess.Popen[str], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"the command ended early: {process.communicate()}")
        if path.exists() and len(path.read_text(encoding="utf-8").splitlines()) > n:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} did not reach {n} rows in {timeout_s} s")


def _command(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "cbgraph.cli.main", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "YOLO_OFFLINE": "1", "MPLBACKEND": "Agg"},
    )


def test_sigterm_during_run_leaves_readable_bags_and_a_summary(tmp_path: Path) -> None:
    """Both estimate bags used to be unreadable (a 0-byte mcap, no metadata.yaml) and no
    summary.json was written."""
    bag = tmp_path / "long"
    write_frames(bag, 120, VGA)
    out = tmp_path / "out"
    process = _command(
        "run", "--input", str(bag), "--output", str(out), "--no-progress",
        "--estimator", "ekf", "--estimator", "smoother",
    )  # fmt: skip
    _wait_for_rows(out / "frames.csv", 4, process, timeout_s=120)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM == 143
    assert err.strip().splitlines()[-1] == (
        "cbgraph run: interrupted by SIGTERM; the outputs written so far are closed and readable"
    )
    summary = strict_json((out / "summary.json").read_text())
    assert summary["completed"] is False  # type: ignore[index]
    assert summary["error"] == "Interrupted: SIGTERM"  # type: ignore[index]
    processed = summary["counts"]["processed"]  # type: ignore[index]
    assert 4 <= processed < 120
    for kind in ("ekf", "smoother"):
        assert len(rows(out / f"estimates_{kind}.csv")) == processed
        assert (out / f"bag_{kind}" / "metadata.yaml").is_file()
        assert read_bag_messages(out / f"bag_{kind}") > 0


def test_sigterm_during_online_writes_the_telemetry(tmp_path: Path) -> None:
    out = tmp_path / "online"
    process = _command(
        "online", "--source", "sim", "--duration", "60", "--output", str(out),
    )  # fmt: skip
    _wait_for_rows(out / "outputs.csv", 10, process, timeout_s=60)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert "cbgraph online: interrupted by SIGTERM" in err
    telemetry = strict_json((out / "telemetry.json").read_text())
    assert telemetry["completed"] is False  # type: ignore[index]


def test_estimate_refuses_to_overwrite_its_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    measurements = tmp_path / "m.csv"
    text = "t_ns,keypoint_m,keypoint_sigma_m,depth_m,depth_sigma_m\n1,5.0,,5.1,\n2,5.0,,5.0,\n"
    measurements.write_text(text, encoding="utf-8")
    same = tmp_path / "." / "m.csv"
    assert main(["estimate", "--measurements", str(measurements), "--output", str(same)]) == 2
    assert "the output is the input" in capsys.readouterr().err
    assert measurements.read_text(encoding="utf-8") == text


def test_an_interrupted_write_leaves_the_previous_file(tmp_path: Path) -> None:
    """`estimate` wrote in place: a crash left a truncated CSV that still parsed, with the
    previous file already gone."""
    target = tmp_path / "out.csv"
    target.write_text("previous\n", encoding="utf-8")
    with pytest.raises(KeyboardInterrupt), atomic_text(target) as handle:
        handle.write("t_ns,distance_m\n1,5.0\n")
        raise KeyboardInterrupt
    assert target.read_text(encoding="utf-8") == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]  # no temporary left behind


def test_eval_json_writes_null_for_a_value_that_does_not_exist(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bare NaN used to be written, which strict parsers reject."""
    estimates = tmp_path / "e.csv"
    estimates.write_text(
        "t_ns,distance_m,rate_mps,variance_m2,depth_used\n1,,,,0\n2,,,,0\n", encoding="utf-8"
    )
    truth = tmp_path / "truth.csv"
    truth.write_text("t_ns,distance_m\n1,5.0\n2,5.0\n", encoding="utf-8")
    assert main(["eval", "--estimates", str(estimates), "--truth", str(truth), "--json"]) == 0
    result = strict_json(capsys.readouterr().out)
    assert result["online"]["rmse_cm"] is None  # type: ignore[index]


def test_frame_annotate_without_an_extension_is_refused_before_the_network(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2

    color = tmp_path / "c.png"
    cv2.imwrite(str(color), np.full((24, 32, 3), 100, np.uint8))
    argv = ["frame", "--color", str(color), "--fx", "30", "--fy", "30", "--cx", "16", "--cy", "12"]
    assert main([*argv, "--annotate", str(tmp_path / "ann")]) == 2
    assert "--annotate" in capsys.readouterr().err


def _frame_with_weights(tmp_path: Path, weights: Path) -> subprocess.CompletedProcess[str]:
    import cv2

    color = tmp_path / "c.png"
    cv2.imwrite(str(color), np.full((24, 32, 3), 100, np.uint8))
    config = tmp_path / "cfg.yaml"
    config.write_text(f"frontend:\n  pose:\n    weights: {weights}\n", encoding="utf-8")
    argv = ["frame", "--color", str(color), "--fx", "30", "--fy", "30", "--cx", "16", "--cy", "12"]
    return subprocess.run(
        [sys.executable, "-m", "cbgraph.cli.main", *argv, "--config", str(config)],
        capture_output=True,
        text=True,
        env={**os.environ, "YOLO_OFFLINE": "1"},
        timeout=120,
    )


class _Payload:
    """Unpickled, it would create a file: the test's stand-in for code a config could run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (os.mkdir, (str(self.marker),))


def test_weights_that_would_run_code_are_refused_unopened(tmp_path: Path) -> None:
    """A config's pose.weights was unpickled with weights_only=False: a payload ran."""
    import torch

    marker = tmp_path / "payload-ran"
    weights = tmp_path / "evil.pt"
    torch.save({"model": _Payload(marker)}, weights)
    done = _frame_with_weights(tmp_path, weights)
    assert done.returncode == 2, done.stderr
    assert "refused, the checkpoint imports posix.mkdir" in done.stderr
    assert not marker.exists()


def test_weights_that_are_not_an_ultralytics_checkpoint_are_a_clear_error(
    tmp_path: Path,
) -> None:
    """A plain torch file gave a TypeError traceback from inside ultralytics."""
    import torch

    weights = tmp_path / "plain.pt"
    torch.save({"weights": torch.zeros(3)}, weights)
    done = _frame_with_weights(tmp_path, weights)
    assert done.returncode == 2
    assert "not an ultralytics checkpoint (it holds no ultralytics model)" in done.stderr
    assert "Traceback" not in done.stderr


def test_frame_json_stays_parseable_on_a_machine_without_ultralytics_settings(
    tmp_path: Path,
) -> None:
    """On a fresh machine ultralytics announces the settings file it creates on stdout,
    which made `cbgraph frame --json` unparseable."""
    import cv2

    color = tmp_path / "c.png"
    cv2.imwrite(str(color), np.full((48, 64, 3), 100, np.uint8))
    argv = ["frame", "--color", str(color), "--fx", "60", "--fy", "60", "--cx", "32", "--cy", "24"]
    done = subprocess.run(
        [sys.executable, "-m", "cbgraph.cli.main", *argv, "--json"],
        capture_output=True,
        text=True,
        env={**os.environ, "YOLO_OFFLINE": "1", "YOLO_CONFIG_DIR": str(tmp_path / "fresh")},
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "fresh").is_dir()  # ultralytics did create its settings there
    data = strict_json(done.stdout)
    assert data["people"] == []  # type: ignore[index]
    assert math.isfinite(len(done.stdout))
