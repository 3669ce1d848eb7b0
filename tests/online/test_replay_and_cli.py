"""The sample recording replayed through the real front end (YOLO11n-pose on the CPU), and
`cbgraph online` end to end on the simulation."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import pytest

from cbgraph.clock import ManualClock
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.sources.feed import ScheduledFeed
from cbgraph.sources.replay import BagReplaySource, paced


def test_paced_keeps_stamps_and_divides_the_waits() -> None:
    clock = ManualClock(1_000)
    stamps = [5_000_000_000, 5_100_000_000, 5_150_000_000]
    got = list(paced(stamps, lambda t: t, clock, speed=2.0))
    assert [a.t_ns for a in got] == stamps
    assert [a.capture_ns for a in got] == [1_000, 1_000 + 50_000_000, 1_000 + 75_000_000]
    assert clock.now_ns() == 1_000 + 75_000_000
    with pytest.raises(ValueError, match=r"replay speed must be positive, got 0\.0"):
        list(paced(stamps, lambda t: t, clock, speed=0.0))


def test_paced_restarts_after_a_camera_restart() -> None:
    """Stamps 4 s back: a new stretch one interval after the last release (it used to be
    released at once, so the replay's newest-frame feed skipped frames and ended early)."""
    clock = ManualClock(1_000)
    stamps = [5_000_000_000, 5_100_000_000, 1_000_000_000, 1_100_000_000, 1_050_000_000]
    got = list(paced(stamps, lambda t: t, clock, speed=1.0))
    assert [a.t_ns for a in got] == stamps
    step = 100_000_000
    # The last stamp is 50 ms back, not a restart: released at once, never waited for.
    assert [a.capture_ns - 1_000 for a in got] == [0, step, 2 * step, 3 * step, int(2.5 * step)]


@pytest.mark.slow
def test_sample_bag_replayed_through_the_network(tmp_path: Path) -> None:
    os.environ.setdefault("YOLO_OFFLINE", "1")
    from cbgraph.config import load_config
    from cbgraph.pipeline.frontends import CameraFrontEnd
    from cbgraph.sample.make import make_sample
    from estimators.registry import create

    info = make_sample(tmp_path, seconds=1.0, rate_hz=15.0)
    config = load_config()
    source = BagReplaySource(info.bag, ManualClock(), speed=1.0, source_config=config.source)
    loop_clock = ManualClock()  # the network's time is not on this clock: nothing is skipped
    outputs = []
    runner = FrameLoop(
        ScheduledFeed(iter(source), loop_clock),
        CameraFrontEnd(config),
        create(config.estimator),
        config=config.online,
        clock=loop_clock,
        sinks=[outputs.append],
    )
    runner.run()
    with open(info.truth_csv, newline="") as f:
        truth = {int(r["t_ns"]): float(r["distance_m"]) for r in csv.DictReader(f)}
    stamps = [o.frame_t_ns for o in outputs]
    assert len(stamps) == info.frames and stamps == sorted(stamps)
    assert stamps[0] in truth or min(abs(stamps[0] - t) for t in truth) < 20_000_000
    fresh = [o for o in outputs if not o.stale]
    assert len(fresh) >= info.frames - 2
    last = fresh[-1].estimate
    nearest = min(truth, key=lambda t: abs(t - last.t_ns))
    assert last.distance_m == pytest.approx(truth[nearest], abs=0.5)
    assert runner.telemetry.summary()["network"].count == info.frames


def test_cli_online_sim_writes_its_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from cbgraph.cli.main import main

    out = tmp_path / "run"
    code = main(
        [
            "online",
            "--source",
            "sim",
            "--duration",
            "0.6",
            "--output",
            str(out),
            "--sim-input",
            "measurements",
            "--speed",
            "4",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "skipped" in text and "p50 ms" in text and "p99 ms" in text and "max ms" in text
    summary = json.loads((out / "telemetry.json").read_text())
    assert summary["frames"] > 0 and summary["source"]["kind"] == "sim"
    assert set(summary["telemetry"]["stages"]) == {
        "capture",
        "network",
        "frontend",
        "estimator",
        "output",
        "total",
    }
    with open(out / "outputs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= summary["frames"]
    with open(out / "estimates.csv", newline="") as f:
        estimates = list(csv.DictReader(f))
    assert len(estimates) == summary["frames"]
    # The measurements it promised and did not write: one row per estimate, same stamps.
    with open(out / "measurements.csv", newline="") as f:
        measurements = list(csv.DictReader(f))
    assert [m["t_ns"] for m in measurements] == [e["t_ns"] for e in estimates]
    assert any(m["depth_m"] for m in measurements)


def test_cli_bag_needs_input() -> None:
    from cbgraph.cli.main import main

    assert main(["online", "--source", "bag", "--duration", "1"]) == 2


def test_jetson_config_loads() -> None:
    from cbgraph.config import load_config
    from cbgraph.paths import CONFIG_DIR

    c = load_config(CONFIG_DIR / "jetson.yaml")
    assert str(c.frontend.pose.weights) == "yolo11n-pose.engine"
    assert (c.frontend.pose.half, c.frontend.pose.imgsz, c.frontend.pose.device) == (True, 640, "0")
    assert (c.online.realsense.width_px, c.online.realsense.height_px, c.online.realsense.fps) == (
        640,
        480,
        30,
    )
    assert c.estimator.kind == "smoother"
