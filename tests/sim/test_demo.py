"""`cbgraph demo` end to end on a short run, and the truth CSV it writes."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from cbgraph.cli.main import main
from cbgraph.errors import InputError
from cbgraph.io.csv_files import read_measurements
from cbgraph.sim import simulate
from cbgraph.sim.truth import read_truth_csv, write_truth_csv


def test_demo_writes_its_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    rc = main(
        [
            "demo",
            "--source",
            "sim",
            "--scenario",
            "discrete",
            "--seed",
            "3",
            "--max-seconds",
            "6",
            "--output",
            str(out),
        ]
    )
    assert rc == 0
    printed = capsys.readouterr().out
    assert "paper EKF (paper.yaml)" in printed and "smoother / paper EKF RMSE:" in printed
    for name in (
        "distance.png",
        "measurements.csv",
        "truth.csv",
        "estimates_ekf.csv",
        "estimates_smoother.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    assert (out / "distance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The measurement CSV reads back as the simulation's stream (what `cbgraph estimate` takes).
    expected = simulate("discrete", 3, max_duration_s=6.0).measurements()
    back = read_measurements(out / "measurements.csv").measurements
    assert [m.t_ns for m in back] == [m.t_ns for m in expected]
    assert [m.depth_m for m in back] == [m.depth_m for m in expected]
    t_ns, truth = read_truth_csv(out / "truth.csv")
    assert t_ns.size == 181 and truth[0] == 1.0
    with open(out / "estimates_smoother.csv", newline="") as h:
        rows = list(csv.DictReader(h))
    assert len(rows) == 181 and "smoothed_distance_m" in rows[0]


def test_truth_csv_round_trip(tmp_path: Path) -> None:
    t = np.array([0, 33_333_333, 66_666_667], dtype=np.int64)
    d = np.array([1.0, 1.0000001, 2.5])
    path = write_truth_csv(tmp_path / "truth.csv", t, d)
    t2, d2 = read_truth_csv(path)
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(d2, d)


def test_truth_csv_rejects_stamps_out_of_order(tmp_path: Path) -> None:
    path = tmp_path / "truth.csv"
    path.write_text("t_ns,distance_m\n100,1.0\n100,1.1\n")
    with pytest.raises(
        InputError, match=r"truth.csv: line 3: stamps out of order: 100 is not after 100$"
    ):
        read_truth_csv(path)


def test_truth_csv_rejects_a_wrong_header(tmp_path: Path) -> None:
    path = tmp_path / "truth.csv"
    path.write_text("t,d\n1,2\n")
    with pytest.raises(InputError, match=r"line 1: wrong header 't,d'; expected t_ns,distance_m$"):
        read_truth_csv(path)
