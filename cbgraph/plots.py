"""Paper-style plots (matplotlib, Agg): distance against ground truth over time, and the
error over time, as one PNG."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["plot_distance_and_error"]


def plot_distance_and_error(
    path: Path | str,
    t_s: ArrayLike,
    truth_m: ArrayLike,
    series_m: Mapping[str, ArrayLike],
    *,
    title: str = "",
) -> Path:
    """Write a two-panel PNG: each series and the ground truth against time (top), and each
    series' error (estimate - truth, cm) against time (bottom). NaN frames leave gaps.

    Args:
        path: the PNG to write (its folder is created).
        t_s: (N,) time, seconds.
        truth_m: (N,) ground truth, metres.
        series_m: label -> (N,) distance, metres, in drawing order.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(t_s, dtype=np.float64)
    truth = np.asarray(truth_m, dtype=np.float64)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax_d, ax_e) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    try:
        ax_d.plot(t, truth, color="black", linewidth=2.0, label="ground truth")
        for label, values in series_m.items():
            v = np.asarray(values, dtype=np.float64)
            if v.shape != truth.shape:
                raise ValueError(f"series {label!r} has {v.size} frames, the truth {truth.size}")
            ax_d.plot(t, v, linewidth=0.9, label=label)
            ax_e.plot(t, 100.0 * (v - truth), linewidth=0.9, label=label)
        # Errors of a failed model (a person lying down) would flatten the rest: clip the
        # error axis at 1.2x the largest 99th percentile of |error|.
        spans = [
            np.nanpercentile(np.abs(np.asarray(v, dtype=np.float64) - truth), 99)
            for v in series_m.values()
            if np.any(np.isfinite(np.asarray(v, dtype=np.float64)))
        ]
        if spans:
            lim = 120.0 * max(float(np.nanmin(spans)) * 3.0, float(np.median(spans)))
            ax_e.set_ylim(-lim, lim)
        ax_d.set_ylabel("C-B distance [m]")
        ax_d.legend(loc="upper right", fontsize=8)
        ax_d.grid(alpha=0.3)
        ax_e.axhline(0.0, color="black", linewidth=0.8)
        ax_e.set_ylabel("error [cm]")
        ax_e.set_xlabel("time [s]")
        ax_e.grid(alpha=0.3)
        if title:
            ax_d.set_title(title)
        fig.tight_layout()
        fig.savefig(out, dpi=110)
    finally:
        plt.close(fig)
    return out
