"""A third estimator, registered by this test alone, runs through `cbgraph run`, `cbgraph
online`, `cbgraph estimate`, `cbgraph follow-sim` and `bench/accuracy.py` with no other
file touched: they find estimators through the registry and ask their `capabilities`,
never their names; and every one of its updates happens inside the one frame loop
(`FrameLoop`), whichever command runs it (issue 12)."""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any, ClassVar

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.cli.main import main
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.sample.recording import RecordingWriter
from estimators.base import Capabilities, EstimatorStats
from estimators.config import EstimatorConfig
from estimators.records import Estimate, Measurement, usable
from estimators.registry import REGISTRY

T0 = 1_700_000_000 * 1_000_000_000
PERIOD = 66_666_667


class LatestReading:
    """The newest depth reading, else the newest keypoint, with a fixed 0.2 m sigma."""

    capabilities: ClassVar[Capabilities] = Capabilities()
    updates: ClassVar[int] = 0  # every instance's updates, for the one-loop check

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        self.stats = EstimatorStats()
        self._last: float | None = None

    def update(self, measurement: Measurement) -> Estimate:
        self.stats.updates += 1
        LatestReading.updates += 1
        for value in (measurement.depth_m, measurement.keypoint_m):
            if usable(value):
                assert value is not None
                self._last = value
                break
        if self._last is None:
            return Estimate.uninitialized(measurement.t_ns)
        return Estimate(
            measurement.t_ns, self._last, 0.0, 0.04, depth_used=usable(measurement.depth_m)
        )

    def reset(self) -> None:
        self._last = None


@pytest.fixture
def toy(monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """The toy registered; afterwards, a check that the loop made every one of its updates:
    `FrameLoop._process` is wrapped to count the frames it hands a toy."""
    monkeypatch.setitem(REGISTRY, "toy", LatestReading)
    monkeypatch.setattr(LatestReading, "updates", 0)
    in_loop = [0]
    process = FrameLoop._process

    def counting(self: FrameLoop, arrival: Any, begun: Any) -> Any:
        in_loop[0] += sum(isinstance(e, LatestReading) for e in self.estimators.values())
        return process(self, arrival, begun)

    monkeypatch.setattr(FrameLoop, "_process", counting)
    yield "toy"
    assert LatestReading.updates > 0
    assert in_loop[0] == LatestReading.updates, "the toy was updated outside FrameLoop"


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_the_toy_runs_through_run(tmp_path: Path, toy: str) -> None:
    camera = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
    bag = tmp_path / "bag"
    with RecordingWriter(bag, "mcap") as writer:
        for k in range(4):
            t = T0 + k * PERIOD
            writer.write_camera_info(t, camera)
            writer.write_color(t, np.full((24, 32, 3), 100, np.uint8), encoding="bgr8")
            writer.write_depth(t, np.full((24, 32), 3000, np.uint16))
    out = tmp_path / "out"
    argv = ["run", "--input", str(bag), "--output", str(out), "--no-progress"]
    assert main([*argv, "--estimator", toy, "--estimator", "smoother"]) == 0
    estimates = rows(out / f"estimates_{toy}.csv")
    assert len(estimates) == 4
    assert "smoothed_distance_m" not in estimates[0]  # it declares no smoothed output
    assert "smoothed_distance_m" in rows(out / "estimates_smoother.csv")[0]
    assert (out / f"bag_{toy}" / "metadata.yaml").is_file()


def test_the_toy_runs_through_estimate_and_online(tmp_path: Path, toy: str) -> None:
    measurements = tmp_path / "m.csv"
    measurements.write_text(
        "t_ns,keypoint_m,keypoint_sigma_m,depth_m,depth_sigma_m\n1,5.0,,,\n2,5.0,,4.0,\n",
        encoding="utf-8",
    )
    out = tmp_path / "e.csv"
    argv = ["estimate", "--estimator", toy, "--measurements", str(measurements)]
    assert main([*argv, "--output", str(out)]) == 0
    assert [float(r["distance_m"]) for r in rows(out)] == [5.0, 4.0]
    online = tmp_path / "online"
    argv = ["online", "--source", "sim", "--estimator", toy, "--duration", "1"]
    assert main([*argv, "--speed", "4", "--output", str(online)]) == 0
    assert len(rows(online / "estimates.csv")) > 10


def test_the_toy_closes_the_follow_loop(tmp_path: Path, toy: str) -> None:
    out = tmp_path / "follow"
    argv = ["follow-sim", "--estimator", toy, "--scenario", "outdoor_walk", "--duration", "3"]
    assert main([*argv, "--output", str(out)]) == 0
    follow = rows(out / "follow.csv")
    assert len(follow) > 30
    # The controller flew on the toy's estimate: the newest depth reading, as it reports it.
    tracked = [r for r in follow if r["cmd_reason"] == "tracking"]
    assert tracked and all(r["estimate_m"] == r["depth_m"] for r in tracked if r["depth_m"])


def test_the_toy_gets_its_rows_in_bench_accuracy(
    tmp_path: Path, toy: str, load_bench: Callable[[str], ModuleType]
) -> None:
    """bench/accuracy.py runs every registered estimator; the toy appears in the paper's
    table and the consistency table of a short run."""
    bench = load_bench("accuracy")
    argv = ["--quick", "--seeds", "1", "--scenarios", "discrete", "--output", str(tmp_path)]
    assert bench.main(argv) == 0
    report = (tmp_path / "accuracy-quick.md").read_text(encoding="utf-8")
    rows = [line for line in report.splitlines() if line.startswith(f"| {toy} (default.yaml)")]
    assert len(rows) == 2, report  # the scenario's paper table and the consistency table
