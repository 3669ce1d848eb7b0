"""`run_sample_demo`: the README's main job, the real front end and both estimators over the
whole sample recording (slow: about 150 frames through the network)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

os.environ.setdefault("YOLO_OFFLINE", "1")


@pytest.mark.slow
def test_sample_demo(tmp_path: Path) -> None:
    from cbgraph.cli.demo import run_sample_demo

    result = run_sample_demo(tmp_path, progress=False)
    c = result.counts
    assert result.completed and c["frames_read"] == c["processed"] == 151
    assert c["with_ground_truth"] == 151 and c["unpaired_color"] == 0
    rows = {r.name: r for r in result.table}
    assert list(rows) == [
        "keypoint (monocular)",
        "depth (S-H line)",
        "ekf (online)",
        "smoother (online)",
        "smoother (smoothed, fixed lag)",
    ]
    # The person is found in every frame; the smoother's fusion beats the monocular model
    # alone. The paper's EKF (paper.yaml: Algorithm 2's gate drops about 40% of the good depth
    # readings here, and the keypoint stands in for them) stays within a few decimetres.
    assert rows["keypoint (monocular)"].n == 151
    assert rows["smoother (online)"].rmse_cm < rows["keypoint (monocular)"].rmse_cm
    assert rows["smoother (smoothed, fixed lag)"].rmse_cm < rows["keypoint (monocular)"].rmse_cm
    assert rows["ekf (online)"].n == 151 and rows["ekf (online)"].rmse_cm < 40.0
    gated = c["estimators"]["ekf"]["depth_gated"]
    assert 0.2 * 151 < gated < 0.6 * 151  # Algorithm 2 taken literally (docs/paper-mapping.md)
    assert c["estimators"]["ekf"]["keypoint_used"] > 0  # the paper's EKF fuses the keypoint
    assert (tmp_path / "run" / "plot.png").exists()
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["table_cm"][2]["name"] == "ekf (online)"
    # A second demo in the same directory reuses the sample and replaces the run's bags.
    again = run_sample_demo(tmp_path, progress=False, max_frames=5)
    assert again.counts["processed"] == 5
