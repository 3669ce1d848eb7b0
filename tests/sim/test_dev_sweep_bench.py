"""bench/dev_sweep.py's tables: the numbers it prints are the pooled errors it was given."""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np
import pytest


@pytest.fixture()
def sweep(load_bench: Callable[[str], ModuleType]) -> ModuleType:
    return load_bench("dev_sweep")


def row(text: str, label: str, section: str) -> list[str]:
    part = text.split(f"## {section}")[1].split("\n## ")[0]
    for line in part.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] == label:
            return cells[1:]
    raise AssertionError(f"no row {label!r} in {section}")


def test_the_tables_pool_the_runs_errors(sweep: ModuleType) -> None:
    # Two discrete runs at 3 m (the 2-4 m band), families none and relative: errors +0.1 m
    # with sigma 0.1 m (z = 1) and -0.3 m with sigma 0.1 m (z = 3), 10 frames each, and one
    # frame without an estimate. Pooled: RMSE sqrt((0.01 + 0.09) / 2) = 22.36 cm, NEES
    # (1 + 9) / 2 = 5.00, within 2 sigma 50%; per family 10.00 cm / NEES 1 / 100% and 30.00
    # cm / 9 / 0%. Closed loop: set-point RMSE over seeds rms(0.3, 0.4) = 0.354 m, worst
    # minimum range 3.10 m.
    truth = np.full(11, 3.0)
    var = np.full(11, 0.01)
    a, b = truth + 0.1, truth - 0.3
    a[10] = b[10] = np.nan
    runs = [
        ("discrete", "none", 0, truth, a, var),
        ("discrete", "relative", 0, truth, b, var),
    ]
    follow = [
        (s, seed, rms, low)
        for s in ("outdoor_walk", "outdoor_run", "outdoor_postures")
        for seed, rms, low in ((4, 0.3, 3.2), (5, 0.4, 3.1))
    ]
    text = sweep.report(runs, follow, ["# head"])
    assert row(text, "discrete", "Per scenario") == ["22.36", "5.00", "50.0%", "20"]
    assert row(text, "2-4 m", "Per range band") == ["22.36", "5.00", "50.0%", "20"]
    assert row(text, "none", "Per overshoot family") == ["10.00", "1.00", "100.0%", "10"]
    assert row(text, "relative", "Per overshoot family") == ["30.00", "9.00", "0.0%", "10"]
    assert row(text, "outdoor_walk", "Closed loop") == ["0.354", "3.10"]
