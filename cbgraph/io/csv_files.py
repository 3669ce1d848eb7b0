"""The measurement and estimate CSV formats.

Measurements: `t_ns,keypoint_m,keypoint_sigma_m,depth_m,depth_sigma_m`, optionally followed
by `ego_velocity_mps`; an empty cell is a missing reading. Estimates: `t_ns,distance_m,
rate_mps,variance_m2,depth_used`, then for the smoother `smoothed_t_ns,smoothed_distance_m,
smoothed_variance_m2`. One estimate row per measurement row, in order.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from cbgraph.errors import InputError
from estimators.records import Estimate, Measurement

__all__ = [
    "ESTIMATE_COLUMNS",
    "MEASUREMENT_COLUMNS",
    "SMOOTHED_COLUMNS",
    "STATUS_COLUMN",
    "BadCell",
    "EstimateCsvWriter",
    "MeasurementCsvWriter",
    "MeasurementFile",
    "float_cell",
    "read_measurements",
]

MEASUREMENT_COLUMNS = ("t_ns", "keypoint_m", "keypoint_sigma_m", "depth_m", "depth_sigma_m")
OPTIONAL_MEASUREMENT_COLUMNS = ("ego_velocity_mps",)
ESTIMATE_COLUMNS = ("t_ns", "distance_m", "rate_mps", "variance_m2", "depth_used")
# Written after ESTIMATE_COLUMNS: `tracking` | `coasting` | `lost` (the frame loop's
# `Estimate.status`); readers accept files without it (written before it existed).
STATUS_COLUMN = "status"
SMOOTHED_COLUMNS = ("smoothed_t_ns", "smoothed_distance_m", "smoothed_variance_m2")


@dataclass(frozen=True)
class BadCell:
    """A cell that was read as a missing reading: its 1-based line, column and text."""

    line: int
    column: str
    text: str
    reason: str

    def __str__(self) -> str:
        return f"line {self.line}, {self.column}: {self.text!r} ({self.reason})"


@dataclass
class MeasurementFile:
    """A measurement CSV read whole: its measurements and the cells read as missing."""

    path: Path
    measurements: list[Measurement] = field(default_factory=list)
    bad_cells: list[BadCell] = field(default_factory=list)


def _reading(
    text: str, line: int, column: str, bad: list[BadCell], *, signed: bool
) -> float | None:
    """A cell as a float; empty is missing, anything unusable is missing and recorded."""
    text = text.strip()
    if text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        bad.append(BadCell(line, column, text, "not a number"))
        return None
    if not math.isfinite(value):
        bad.append(BadCell(line, column, text, "not finite"))
        return None
    if not signed and value <= 0:
        bad.append(BadCell(line, column, text, "not positive"))
        return None
    return value


def read_measurements(path: Path) -> MeasurementFile:
    """Read a measurement CSV.

    Raises:
        InputError: a wrong header, a stamp that is not an integer, or stamps out of order,
            naming the file and the line.
    """
    result = MeasurementFile(path=Path(path))
    try:
        handle = open(path, newline="", encoding="utf-8")  # noqa: SIM115 (closed by `with` below)
    except OSError as exc:
        raise InputError(f"{path}: cannot read measurements: {exc.strerror or exc}") from exc
    with handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header is None:
            raise InputError(
                f"{path}: empty file; expected the header {','.join(MEASUREMENT_COLUMNS)}"
            )
        header = [h.strip() for h in header]
        extra = header[len(MEASUREMENT_COLUMNS) :]
        if tuple(header[: len(MEASUREMENT_COLUMNS)]) != MEASUREMENT_COLUMNS or any(
            c not in OPTIONAL_MEASUREMENT_COLUMNS for c in extra
        ):
            raise InputError(
                f"{path}: line 1: wrong header {','.join(header)!r}; expected "
                f"{','.join(MEASUREMENT_COLUMNS)} (optionally followed by "
                f"{','.join(OPTIONAL_MEASUREMENT_COLUMNS)})"
            )
        last_t_ns: int | None = None
        for line, row in enumerate(reader, start=2):
            if not row or all(not cell.strip() for cell in row):
                continue
            if len(row) != len(header):
                raise InputError(
                    f"{path}: line {line}: expected {len(header)} cells, got {len(row)}"
                )
            try:
                t_ns = int(row[0].strip())
            except ValueError:
                raise InputError(
                    f"{path}: line {line}: t_ns {row[0]!r} is not an integer"
                ) from None
            if last_t_ns is not None and t_ns <= last_t_ns:
                raise InputError(
                    f"{path}: line {line}: stamps out of order: {t_ns} is not after {last_t_ns}"
                )
            last_t_ns = t_ns
            cells = dict(zip(header, row, strict=False))
            bad = result.bad_cells
            ego = cells.get("ego_velocity_mps")
            result.measurements.append(
                Measurement(
                    t_ns=t_ns,
                    keypoint_m=_reading(cells["keypoint_m"], line, "keypoint_m", bad, signed=False),
                    keypoint_sigma_m=_reading(
                        cells["keypoint_sigma_m"], line, "keypoint_sigma_m", bad, signed=False
                    ),
                    depth_m=_reading(cells["depth_m"], line, "depth_m", bad, signed=False),
                    depth_sigma_m=_reading(
                        cells["depth_sigma_m"], line, "depth_sigma_m", bad, signed=False
                    ),
                    ego_velocity_mps=None
                    if ego is None
                    else _reading(ego, line, "ego_velocity_mps", bad, signed=True),
                )
            )
    return result


def float_cell(value: float | None) -> str:
    """A float as every cbgraph CSV writes it: the shortest text that reads back to the same
    float (`repr`), and an empty cell for a value that does not exist (None, NaN, inf)."""
    return "" if value is None or not math.isfinite(value) else repr(float(value))


class MeasurementCsvWriter:
    """Writes measurements row by row (flushed, so a crash leaves a valid file so far)."""

    def __init__(self, handle: IO[str], *, with_ego: bool = False) -> None:
        self._handle = handle
        self._with_ego = with_ego
        self._writer = csv.writer(handle, lineterminator="\n")
        header = MEASUREMENT_COLUMNS + (OPTIONAL_MEASUREMENT_COLUMNS if with_ego else ())
        self._writer.writerow(header)

    def write(self, m: Measurement) -> None:
        row = [
            str(m.t_ns),
            float_cell(m.keypoint_m),
            float_cell(m.keypoint_sigma_m),
            float_cell(m.depth_m),
            float_cell(m.depth_sigma_m),
        ]
        if self._with_ego:
            row.append(float_cell(m.ego_velocity_mps))
        self._writer.writerow(row)
        self._handle.flush()

    def write_all(self, measurements: Iterable[Measurement]) -> None:
        for m in measurements:
            self.write(m)


class EstimateCsvWriter:
    """Writes estimates row by row: `ESTIMATE_COLUMNS`, the status, and with
    `smoothed=True` the smoother's lagged columns. A `lost` or uninitialised row has an
    empty distance, rate and variance."""

    def __init__(self, handle: IO[str], *, smoothed: bool) -> None:
        self._handle = handle
        self._smoothed = smoothed
        self._writer = csv.writer(handle, lineterminator="\n")
        self._writer.writerow(
            (*ESTIMATE_COLUMNS, STATUS_COLUMN, *(SMOOTHED_COLUMNS if smoothed else ()))
        )

    def write(self, e: Estimate) -> None:
        initialized = e.initialized
        row = [
            str(e.t_ns),
            float_cell(e.distance_m) if initialized else "",
            float_cell(e.rate_mps) if initialized else "",
            float_cell(e.variance_m2) if initialized else "",
            "1" if e.depth_used else "0",
            e.status,
        ]
        if self._smoothed:
            s = e.smoothed
            row += (
                ["", "", ""]
                if s is None
                else [str(s.t_ns), float_cell(s.distance_m), float_cell(s.variance_m2)]
            )
        self._writer.writerow(row)
        self._handle.flush()


def read_estimate_rows(path: Path) -> Iterator[dict[str, str]]:
    """The rows of an estimate CSV as dicts of text (for tests and plots)."""
    with open(path, newline="", encoding="utf-8") as handle:
        yield from csv.DictReader(handle)
