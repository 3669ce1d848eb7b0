"""The front end's raw readings of a simulated run, and the paper's table of errors against
ground truth. Shared by `bench/accuracy.py` and `cbgraph demo`; the estimators run through
the frame loop (`cbgraph.pipeline.evaluate.run_estimators`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cbgraph.metrics import ErrorStats
from estimators.records import Measurement

__all__ = ["RawSeries", "paper_table", "raw_series"]


@dataclass(frozen=True)
class RawSeries:
    """The front end's readings per frame, metres (NaN: no reading)."""

    keypoint_m: NDArray[np.float64]
    depth_m: NDArray[np.float64]


def raw_series(measurements: Sequence[Measurement]) -> RawSeries:
    """Keypoint-only and depth-only distances per frame (unusable readings are NaN)."""
    return RawSeries(
        keypoint_m=np.array([m.keypoint_m if m.has_keypoint else math.nan for m in measurements]),
        depth_m=np.array([m.depth_m if m.has_depth else math.nan for m in measurements]),
    )


def paper_table(rows: Sequence[tuple[str, ErrorStats]], *, markdown: bool = True) -> str:
    """The paper's table: one row per method, |mean error|, RMSE, std (cm) and coverage."""
    header = ("method", "abs(mean) [cm]", "RMSE [cm]", "std [cm]", "frames with a value")
    lines = []
    body = [
        (
            label,
            f"{s.cm()[0]:.2f}",
            f"{s.cm()[1]:.2f}",
            f"{s.cm()[2]:.2f}",
            f"{100.0 * s.coverage:.1f}%",
        )
        for label, s in rows
    ]
    if markdown:
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|")
        lines += ["| " + " | ".join(r) + " |" for r in body]
    else:
        widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(header)]
        lines.append(
            "  ".join(
                h.ljust(w) if i == 0 else h.rjust(w)
                for i, (h, w) in enumerate(zip(header, widths, strict=True))
            )
        )
        for r in body:
            lines.append(
                "  ".join(
                    c.ljust(w) if i == 0 else c.rjust(w)
                    for i, (c, w) in enumerate(zip(r, widths, strict=True))
                )
            )
    return "\n".join(lines)
