"""bench/held_out.py's verdicts: a target it reports as met is met, and a miss says so."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest


@pytest.fixture()
def bench(monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    path = Path(__file__).resolve().parents[2] / "bench" / "held_out.py"
    spec = importlib.util.spec_from_file_location("bench_held_out", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # its dataclasses look themselves up
    spec.loader.exec_module(module)
    return module


def verdicts(report: str) -> dict[str, tuple[str, str]]:
    out = {}
    for line in report.split("## Issue 14's targets")[1].splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 4 and cells[3] in ("met", "**missed**"):
            out[cells[0]] = (cells[1], cells[3])
    return out


def test_verdicts_on_hand_made_errors(bench: ModuleType) -> None:
    # One run at 5 m (the 4-7 m band): keypoint error 0.20 m, depth 0.10 m, smoother 0.12 m
    # with sigma 0.12 m (NEES 1, all within 2 sigma), EKFs 0.20 m; one negative distance in
    # the paper EKF's row.
    n = 100
    truth = np.full(n, 5.0)
    nan = np.full(n, np.nan)

    def series(error_m: float, var_m2: float | None = None, negative: int = 0):  # type: ignore[no-untyped-def]
        var = nan if var_m2 is None else np.full(n, var_m2)
        return bench.Series([truth + error_m], [var], [truth], 0, negative)

    runs = {
        ("discrete", "none", 1000): {
            bench.KEYPOINT: series(0.20),
            bench.DEPTH: series(0.10),
            bench.PAPER_EKF: series(0.20, 0.04, negative=1),
            bench.EKF: series(0.20, 0.04),
            bench.SMOOTHER: series(0.12, 0.0144),
            bench.SMOOTHED: series(0.12, 0.0144),
        }
    }
    text = bench.report(runs, {k: "draw" for k in runs}, ["discrete"], [1000], ["x"], 1.0)
    v = verdicts(text)
    assert v["discrete: smoother <= better single source"] == ("12.00 vs 10.00", "**missed**")
    assert v["discrete: smoother / paper EKF"] == ("0.60", "met")
    assert v["discrete: smoother NEES"] == ("1.00", "met")
    assert v["discrete: smoother within 2 sigma"] == ("100.0%", "**missed**")  # above 98%
    assert v["discrete 4-7 m: smoother <= better single source"][1] == "**missed**"
    assert v["4-7 m pooled: smoother RMSE"] == ("12.00 cm", "**missed**")
    assert "7-10 m pooled: smoother RMSE" not in v  # no frames there: no verdict
    assert v["negative distances, every method"] == ("1", "**missed**")
    assert "2 of 7 targets met." in text


def test_stream_frontend_puts_every_method_on_that_stream(bench: ModuleType) -> None:
    """--stream-frontend: the stream from a config's front end (here default.yaml's median
    depth) instead of the paper's (mean depth); the single sources change with it, and the
    report says which front end it was."""
    repo = Path(__file__).resolve().parents[2]
    own = str(repo / "bench" / "configs" / "own_frontend.yaml")
    job = ("lateral", "none", 0, 3.0, "default")
    _, _, paper = bench.one_run((*job, None))
    _, _, median = bench.one_run((*job, own))
    d_paper = np.concatenate(paper[bench.DEPTH].est)
    d_median = np.concatenate(median[bench.DEPTH].est)
    assert d_paper.shape == d_median.shape
    ok = np.isfinite(d_paper) & np.isfinite(d_median)
    assert ok.sum() > 50 and not np.allclose(d_paper[ok], d_median[ok])
    runs = {("lateral", "none", 0): median}
    text = bench.report(runs, {k: "draw" for k in runs}, ["lateral"], [0], ["x"], 1.0, "default", own)
    assert f"Every method runs on the same stream (the front end of {own})." in text
