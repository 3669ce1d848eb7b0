"""bench/held_out.py's verdicts: a target it reports as met is met, and a miss says so."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from types import ModuleType

import numpy as np
import pytest


@pytest.fixture()
def bench(load_bench: Callable[[str], ModuleType]) -> ModuleType:
    return load_bench("held_out")


def verdicts(report: str) -> dict[str, tuple[str, str]]:
    out = {}
    for line in report.split("## Issue 14's targets")[1].splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 4 and cells[3] in ("met", "**missed**"):
            out[cells[0]] = (cells[1], cells[3])
    return out


def test_verdicts_on_hand_made_errors(bench: ModuleType) -> None:
    # One run at 5 m (the 4-7 m band): keypoint error 0.20 m, depth 0.10 m (median) and
    # 0.09 m (mean), smoother 0.12 m with sigma 0.12 m (NEES 1, all within 2 sigma), EKFs
    # 0.20 m, the paper EKF on default.yaml's stream 0.16 m; one negative distance in the
    # paper EKF's row. The better single source is the lowest of the three, the paper
    # baseline the lower of the two.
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
            bench.DEPTH_MEAN: series(0.09),
            bench.PAPER_EKF: series(0.20, 0.04, negative=1),
            bench.PAPER_EKF_OWN: series(0.16, 0.04),
            bench.EKF: series(0.20, 0.04),
            bench.SMOOTHER: series(0.12, 0.0144),
            bench.SMOOTHED: series(0.12, 0.0144),
        }
    }
    text = bench.report(runs, {k: "draw" for k in runs}, ["discrete"], [1000], ["x"], 1.0)
    v = verdicts(text)
    assert v["discrete: smoother <= better single source"] == ("12.00 vs 9.00", "**missed**")
    assert v["discrete: smoother / paper EKF"] == ("0.75", "met")
    assert v["discrete: smoother NEES"] == ("1.00", "met")
    assert v["discrete: smoother within 2 sigma"] == ("100.0%", "**missed**")  # above 98%
    assert v["discrete 4-7 m: smoother <= better single source"][1] == "**missed**"
    assert v["4-7 m pooled: smoother RMSE"] == ("12.00 cm", "**missed**")
    assert "7-10 m pooled: smoother RMSE" not in v  # no frames there: no verdict
    assert v["negative distances, every method"] == ("1", "**missed**")
    assert "2 of 7 targets met." in text


def test_the_same_frames_table_takes_only_frames_both_have(bench: ModuleType) -> None:
    # 100 frames at 5 m; the depth (median) has no value on the last 20, where the smoother
    # is 1 m off (a gap): its own RMSE pools them, the same-frames cell does not.
    n = 100
    truth = np.full(n, 5.0)
    depth = truth + 0.10
    depth[80:] = np.nan
    smoother = truth + 0.05
    smoother[80:] = truth[80:] + 1.0
    pool = {
        bench.KEYPOINT: bench.Series([truth + 0.20], [np.full(n, np.nan)], [truth]),
        bench.DEPTH: bench.Series([depth], [np.full(n, np.nan)], [truth]),
        bench.DEPTH_MEAN: bench.Series([np.full(n, np.nan)], [np.full(n, np.nan)], [truth]),
        bench.SMOOTHER: bench.Series([smoother], [np.full(n, 0.01)], [truth]),
    }
    assert bench.same_frames(pool[bench.DEPTH], pool[bench.SMOOTHER]) == pytest.approx(
        (10.0, 5.0, 80)
    )
    # The whole smoother row: sqrt((80 * 0.05^2 + 20 * 1^2) / 100) = sqrt(0.202) = 0.4494 m.
    assert bench.cell(pool[bench.SMOOTHER]).rmse_cm == pytest.approx(44.944, abs=1e-3)
    assert bench.same_frames_cells(pool) == [
        "20.00 / 44.94 (100)",
        "10.00 / 5.00 (80)",
        "-",
    ]
    far = bench.same_frames(pool[bench.DEPTH], pool[bench.SMOOTHER], lambda t: t > 7.0)
    assert far[2] == 0 and np.isnan(far[0])


def test_each_row_runs_on_the_stream_of_the_rule(bench: ModuleType) -> None:
    """docs/paper-mapping.md's streams rule: the depth alone as the whole line's median and
    as the paper's mean, the paper EKF on the paper's front end and on default.yaml's; the
    report says so."""
    _, _, rows = bench.one_run(("lateral", "none", 0, 3.0, "default"))
    assert set(rows) == set(bench.METHODS)

    def values(label: str) -> np.ndarray:
        return np.concatenate(rows[label].est)

    for a, b in ((bench.DEPTH, bench.DEPTH_MEAN), (bench.PAPER_EKF, bench.PAPER_EKF_OWN)):
        ok = np.isfinite(values(a)) & np.isfinite(values(b))
        assert ok.sum() > 50 and not np.allclose(values(a)[ok], values(b)[ok]), (a, b)
    # The median row reads the whole line, not the larger of two surfaces (the stream the
    # smoother gets with `second_surface`): the one-surface front end's depth, frame by frame.
    from cbgraph.config import load_config
    from cbgraph.paths import config_path
    from cbgraph.sim import simulate
    from cbgraph.sim.families import draw_world

    cfg = load_config(config_path("default"))
    assert cfg.frontend.depth.second_surface
    sim_cfg, _ = draw_world(cfg.sim, "none", 0)
    run = simulate("lateral", 0, sim_cfg, max_duration_s=3.0)
    one = dataclasses.replace(cfg.frontend.depth, second_surface=False)
    whole = [m.depth_m for m in run.measurements(dataclasses.replace(cfg.frontend, depth=one))]
    expected = np.array([np.nan if d is None else d for d in whole])
    np.testing.assert_array_equal(values(bench.DEPTH), expected)
    runs = {("lateral", "none", 0): rows}
    text = bench.report(runs, {k: "draw" for k in runs}, ["lateral"], [0], ["x"], 1.0)
    assert "Each row runs on the stream the rule of docs/paper-mapping.md" in text
    assert "the front end of default.yaml" in text
