"""The ground-truth CSV: `t_ns,distance_m`, one row per frame."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cbgraph.errors import InputError

__all__ = ["TRUTH_COLUMNS", "read_truth_csv", "write_truth_csv"]

TRUTH_COLUMNS = ("t_ns", "distance_m")


def write_truth_csv(path: Path | str, t_ns: ArrayLike, distance_m: ArrayLike) -> Path:
    """Write `t_ns,distance_m` rows (stamps as integers, distances with full precision)."""
    out = Path(path)
    t = np.asarray(t_ns, dtype=np.int64)
    d = np.asarray(distance_m, dtype=np.float64)
    if t.shape != d.shape:
        raise ValueError(f"t_ns and distance_m differ in length: {t.size} and {d.size}")
    with open(out, "w", newline="", encoding="utf-8") as h:
        w = csv.writer(h, lineterminator="\n")
        w.writerow(TRUTH_COLUMNS)
        w.writerows((str(int(a)), repr(float(b))) for a, b in zip(t, d, strict=True))
    return out


def read_truth_csv(path: Path | str) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Read a truth CSV. Raises `InputError` naming the file and line on a bad header, a
    stamp that is not an integer, stamps out of order, or a distance that is not a number."""
    t: list[int] = []
    d: list[float] = []
    try:
        handle = open(path, newline="", encoding="utf-8")  # noqa: SIM115 (closed by the with below)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ground truth: {exc.strerror or exc}") from exc
    with handle:
        reader = csv.reader(handle)
        header = [c.strip() for c in next(reader, [])]
        if tuple(header) != TRUTH_COLUMNS:
            raise InputError(
                f"{path}: line 1: wrong header {','.join(header)!r}; expected t_ns,distance_m"
            )
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != 2:
                raise InputError(f"{path}: line {line}: expected 2 cells, got {len(row)}")
            try:
                stamp = int(row[0])
            except ValueError:
                raise InputError(
                    f"{path}: line {line}: t_ns {row[0]!r} is not an integer"
                ) from None
            try:
                dist = float(row[1])
            except ValueError:
                raise InputError(
                    f"{path}: line {line}: distance_m {row[1]!r} is not a number"
                ) from None
            if not math.isfinite(dist):
                raise InputError(f"{path}: line {line}: distance_m {row[1]!r} is not finite")
            if t and stamp <= t[-1]:
                raise InputError(
                    f"{path}: line {line}: stamps out of order: {stamp} is not after {t[-1]}"
                )
            t.append(stamp)
            d.append(dist)
    return np.array(t, dtype=np.int64), np.array(d, dtype=np.float64)
