"""`cbgraph eval`: the paper's metrics (and ours) for one estimate CSV against ground truth."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["evaluate_files", "register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "eval",
        help="score an estimate CSV against a truth CSV",
        description="Print |mean error|, RMSE and std (cm) of the online estimates (and of the "
        "smoothed ones, where the file has them), by range band, and the consistency of the "
        "reported variances. Truth is interpolated linearly to the estimate stamps; stamps "
        "outside the truth's span are not scored and are counted.",
    )
    p.add_argument("--estimates", type=Path, required=True, help="estimate CSV (cbgraph estimate)")
    p.add_argument("--truth", type=Path, required=True, help="truth CSV: t_ns,distance_m")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=run)


def _column(rows: list[dict[str, str]], name: str) -> NDArray[np.float64]:
    return np.array([float(r[name]) if r.get(name) else math.nan for r in rows], dtype=np.float64)


def _truth_at(
    t_ns: NDArray[np.float64], truth_t_ns: NDArray[np.int64], truth_m: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Truth interpolated to `t_ns`; NaN outside the truth's span or where `t_ns` is NaN."""
    inside = np.isfinite(t_ns) & (t_ns >= truth_t_ns[0]) & (t_ns <= truth_t_ns[-1])
    out = np.full(t_ns.shape, math.nan)
    out[inside] = np.interp(t_ns[inside], truth_t_ns.astype(np.float64), truth_m)
    return out


def evaluate_files(estimates: Path, truth: Path) -> dict[str, Any]:
    """The figures `cbgraph eval` prints, as a dict (cm for errors)."""
    from cbgraph.errors import InputError
    from cbgraph.io.csv_files import ESTIMATE_COLUMNS, read_estimate_rows
    from cbgraph.metrics import consistency, error_by_band, error_stats
    from cbgraph.sim.truth import read_truth_csv

    truth_t, truth_m = read_truth_csv(truth)
    if truth_t.size < 2:
        raise InputError(f"{truth}: needs at least 2 rows to interpolate, got {truth_t.size}")
    rows = list(read_estimate_rows(estimates))
    if not rows or any(c not in rows[0] for c in ESTIMATE_COLUMNS):
        raise InputError(
            f"{estimates}: not an estimate CSV (expected {','.join(ESTIMATE_COLUMNS)})"
        )
    t_ns = _column(rows, "t_ns")
    truth_here = _truth_at(t_ns, truth_t, truth_m)
    result: dict[str, Any] = {
        "frames": len(rows),
        "frames_without_truth": int(np.sum(~np.isfinite(truth_here))),
    }

    def scored(
        distance: NDArray[np.float64], variance: NDArray[np.float64], at: NDArray[np.float64]
    ) -> dict[str, Any]:
        stats = error_stats(distance, at)
        cons = consistency(distance, variance, at)
        return {
            "frames_scored": stats.n,
            "abs_mean_cm": stats.cm()[0],
            "rmse_cm": stats.cm()[1],
            "std_cm": stats.cm()[2],
            "nees": cons.nees,
            "within_1sigma": cons.within_1sigma,
            "within_2sigma": cons.within_2sigma,
            "by_band_rmse_cm": {
                band: s.cm()[1] for band, s in error_by_band(distance, at).items() if s.n
            },
        }

    result["online"] = scored(_column(rows, "distance_m"), _column(rows, "variance_m2"), truth_here)
    if "smoothed_distance_m" in rows[0]:
        smoothed_t = _column(rows, "smoothed_t_ns")
        result["smoothed"] = scored(
            _column(rows, "smoothed_distance_m"),
            _column(rows, "smoothed_variance_m2"),
            _truth_at(smoothed_t, truth_t, truth_m),
        )
    return result


def run(args: argparse.Namespace) -> int:
    from cbgraph.io.json_files import json_text

    result = evaluate_files(args.estimates, args.truth)
    if args.json:
        print(json_text(result), end="")
        return 0
    print(
        f"{args.estimates}: {result['frames']} rows, "
        f"{result['frames_without_truth']} outside the truth"
    )
    print(
        "| output | frames scored | abs(mean) [cm] | RMSE [cm] | std [cm] | NEES "
        "| within 1 sigma | within 2 sigma |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in ("online", "smoothed"):
        if name not in result:
            continue
        r = result[name]
        print(
            f"| {name} | {r['frames_scored']} | {r['abs_mean_cm']:.2f} | {r['rmse_cm']:.2f} | "
            f"{r['std_cm']:.2f} | {r['nees']:.2f} | {r['within_1sigma']:.3f} "
            f"| {r['within_2sigma']:.3f} |"
        )
    for name in ("online", "smoothed"):
        if name in result and result[name]["by_band_rmse_cm"]:
            bands = ", ".join(f"{b}: {v:.1f}" for b, v in result[name]["by_band_rmse_cm"].items())
            print(f"{name} RMSE by range band [cm]: {bands}")
    return 0
