"""The front end's raw readings of a simulated run (keypoint alone, depth alone), shared by
`bench/accuracy.py` and `cbgraph demo`; the estimators run through the frame loop
(`cbgraph.pipeline.evaluate.run_estimators`), the table is `cbgraph.sinks.tables`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from estimators.records import Measurement

__all__ = ["RawSeries", "raw_series"]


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
