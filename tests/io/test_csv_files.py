"""The measurement and estimate CSV formats."""

from __future__ import annotations

import io
import math
from pathlib import Path

import pytest

from cbgraph.errors import InputError
from cbgraph.io.csv_files import (
    EstimateCsvWriter,
    MeasurementCsvWriter,
    read_measurements,
)
from estimators.records import Estimate, Measurement, SmoothedEstimate

HEADER = "t_ns,keypoint_m,keypoint_sigma_m,depth_m,depth_sigma_m\n"


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "m.csv"
    path.write_text(text, encoding="utf-8")
    return path


def test_reads_values_and_missing_cells(tmp_path: Path) -> None:
    path = write(tmp_path, HEADER + "100,2.5,0.2,2.4,\n200,,,,\n300,,,2.6,0.05\n")
    data = read_measurements(path)
    assert data.bad_cells == []
    assert data.measurements == [
        Measurement(t_ns=100, keypoint_m=2.5, keypoint_sigma_m=0.2, depth_m=2.4),
        Measurement(t_ns=200),
        Measurement(t_ns=300, depth_m=2.6, depth_sigma_m=0.05),
    ]


def test_bad_cells_are_missing_and_reported_with_lines(tmp_path: Path) -> None:
    path = write(tmp_path, HEADER + "100,nan,,inf,\n200,-1,,abc,\n300,0,,2.0,\n")
    data = read_measurements(path)
    assert [m.keypoint_m for m in data.measurements] == [None, None, None]
    assert [m.depth_m for m in data.measurements] == [None, None, 2.0]
    assert [str(c) for c in data.bad_cells] == [
        "line 2, keypoint_m: 'nan' (not finite)",
        "line 2, depth_m: 'inf' (not finite)",
        "line 3, keypoint_m: '-1' (not positive)",
        "line 3, depth_m: 'abc' (not a number)",
        "line 4, keypoint_m: '0' (not positive)",
    ]


def test_wrong_header(tmp_path: Path) -> None:
    path = write(tmp_path, "t,keypoint_m,keypoint_sigma_m,depth_m,depth_sigma_m\n1,,,,\n")
    with pytest.raises(InputError, match=r"m\.csv: line 1: wrong header 't,keypoint_m"):
        read_measurements(path)


def test_stamps_out_of_order_name_the_line(tmp_path: Path) -> None:
    path = write(tmp_path, HEADER + "100,,,1,\n300,,,1,\n200,,,1,\n")
    with pytest.raises(InputError, match=r"m\.csv: line 4: stamps out of order: 200 is not after 300"):
        read_measurements(path)
    path = write(tmp_path, HEADER + "100,,,1,\n100,,,1,\n")
    with pytest.raises(InputError, match=r"m\.csv: line 3: stamps out of order: 100 is not after 100"):
        read_measurements(path)


def test_non_integer_stamp_and_short_row(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"line 2: t_ns '1.5' is not an integer"):
        read_measurements(write(tmp_path, HEADER + "1.5,,,1,\n"))
    with pytest.raises(InputError, match=r"line 2: expected 5 cells, got 3"):
        read_measurements(write(tmp_path, HEADER + "1,,\n"))


def test_ego_velocity_column(tmp_path: Path) -> None:
    path = write(tmp_path, HEADER.strip() + ",ego_velocity_mps\n100,,,2,,-0.5\n")
    assert read_measurements(path).measurements[0].ego_velocity_mps == -0.5


def test_measurement_round_trip(tmp_path: Path) -> None:
    rows = [
        Measurement(t_ns=1, keypoint_m=3.0, keypoint_sigma_m=0.1, depth_m=2.9, depth_sigma_m=0.03),
        Measurement(t_ns=2, depth_m=0.1 + 0.2),
        Measurement(t_ns=3),
    ]
    path = tmp_path / "rt.csv"
    with open(path, "w", newline="") as handle:
        MeasurementCsvWriter(handle).write_all(rows)
    assert read_measurements(path).measurements == rows


def test_estimate_rows() -> None:
    buf = io.StringIO()
    writer = EstimateCsvWriter(buf, smoothed=True)
    writer.write(Estimate.uninitialized(5, "lost"))
    writer.write(
        Estimate(
            t_ns=10,
            distance_m=2.0,
            rate_mps=-0.5,
            variance_m2=0.01,
            depth_used=True,
            smoothed=SmoothedEstimate(t_ns=7, distance_m=1.9, rate_mps=0.0, variance_m2=0.004),
            status="coasting",
        )
    )
    writer.write(Estimate(t_ns=11, distance_m=2.0, rate_mps=0.0, variance_m2=0.01))
    assert buf.getvalue().splitlines() == [
        "t_ns,distance_m,rate_mps,variance_m2,depth_used,status,"
        "smoothed_t_ns,smoothed_distance_m,smoothed_variance_m2",
        "5,,,,0,lost,,,",
        "10,2.0,-0.5,0.01,1,coasting,7,1.9,0.004",
        "11,2.0,0.0,0.01,0,,,,",  # an estimator called outside the loop: no verdict
    ]
    assert math.isnan(Estimate.uninitialized(5).distance_m)
