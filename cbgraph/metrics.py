"""Accuracy against ground truth: the paper's table, errors by range band, consistency of the
reported variances, and what the outlier gate rejected.

The paper's columns are |mean error|, RMSE and standard deviation of error = estimate -
truth, in cm; its numbers satisfy RMSE^2 = mean^2 + std^2 (e.g. 17.16^2 = 0.83^2 + 17.14^2),
so the standard deviation is the population one (ddof = 0). Arrays are aligned per frame;
NaN marks a frame without a value (not initialised, no reading) and is left out, counted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from estimators.records import Estimate

__all__ = [
    "RANGE_BANDS_M",
    "Consistency",
    "ErrorStats",
    "GateStats",
    "Series",
    "band_label",
    "consistency",
    "error_by_band",
    "error_stats",
    "gate_stats",
    "online_series",
    "smoothed_series",
]

# The benchmark's range bands, metres: [lo, hi), the last one closed.
RANGE_BANDS_M: tuple[tuple[float, float], ...] = ((0.0, 2.0), (2.0, 4.0), (4.0, 7.0), (7.0, 10.0))


def _pair(
    estimate_m: ArrayLike, truth_m: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    e = np.asarray(estimate_m, dtype=np.float64).ravel()
    t = np.asarray(truth_m, dtype=np.float64).ravel()
    if e.shape != t.shape:
        raise ValueError(f"estimate and truth differ in length: {e.size} and {t.size}")
    return e, t


@dataclass(frozen=True)
class ErrorStats:
    """Error statistics, metres. `n`: frames with a value; `frames`: frames in all."""

    n: int
    frames: int
    mean_m: float
    rmse_m: float
    std_m: float

    @property
    def abs_mean_m(self) -> float:
        return abs(self.mean_m)

    @property
    def coverage(self) -> float:
        """Share of frames with a value."""
        return self.n / self.frames if self.frames else math.nan

    def cm(self) -> tuple[float, float, float]:
        """The paper's columns: (|mean error|, RMSE, standard deviation), cm."""
        return (100.0 * self.abs_mean_m, 100.0 * self.rmse_m, 100.0 * self.std_m)


def error_stats(estimate_m: ArrayLike, truth_m: ArrayLike) -> ErrorStats:
    """|mean|, RMSE and population std of estimate - truth over the frames with a value."""
    e, t = _pair(estimate_m, truth_m)
    err = e - t
    err = err[np.isfinite(err)]
    if err.size == 0:
        return ErrorStats(0, int(e.size), math.nan, math.nan, math.nan)
    return ErrorStats(
        n=int(err.size),
        frames=int(e.size),
        mean_m=float(np.mean(err)),
        rmse_m=float(np.sqrt(np.mean(err * err))),
        std_m=float(np.std(err)),
    )


def band_label(band: tuple[float, float]) -> str:
    return f"{band[0]:g}-{band[1]:g} m"


def error_by_band(
    estimate_m: ArrayLike,
    truth_m: ArrayLike,
    bands: Sequence[tuple[float, float]] = RANGE_BANDS_M,
) -> dict[str, ErrorStats]:
    """`error_stats` per range band of the ground truth ([lo, hi), the last band closed)."""
    e, t = _pair(estimate_m, truth_m)
    out: dict[str, ErrorStats] = {}
    for i, (lo, hi) in enumerate(bands):
        last = i == len(bands) - 1
        mask = (t >= lo) & ((t <= hi) if last else (t < hi))
        out[band_label((lo, hi))] = error_stats(e[mask], t[mask])
    return out


@dataclass(frozen=True)
class Consistency:
    """Whether the reported variances match the errors.

    nees: mean of err^2 / variance (1 for a consistent estimator of a scalar).
    within_1sigma, within_2sigma: shares of |err| <= 1 and 2 sigma (Gaussian: 0.683, 0.954).
    """

    n: int
    nees: float
    within_1sigma: float
    within_2sigma: float


def consistency(estimate_m: ArrayLike, variance_m2: ArrayLike, truth_m: ArrayLike) -> Consistency:
    """NEES and sigma shares over the frames with a finite estimate and a positive variance."""
    e, t = _pair(estimate_m, truth_m)
    v, _ = _pair(variance_m2, truth_m)
    err = e - t
    ok = np.isfinite(err) & np.isfinite(v) & (v > 0)
    if not np.any(ok):
        return Consistency(0, math.nan, math.nan, math.nan)
    err, v = err[ok], v[ok]
    z = np.abs(err) / np.sqrt(v)
    return Consistency(
        n=int(err.size),
        nees=float(np.mean(err * err / v)),
        within_1sigma=float(np.mean(z <= 1.0)),
        within_2sigma=float(np.mean(z <= 2.0)),
    )


@dataclass(frozen=True)
class GateStats:
    """What an outlier gate did with the depth readings.

    A reading is `bad` when |depth - truth| > k * sigma (sigma: the sensor's nominal accuracy
    at that range). precision: share of rejections that were bad (a right rejection);
    recall: share of bad readings that were rejected.
    """

    readings: int
    rejected: int
    bad: int
    rejected_bad: int
    k_sigma: float

    @property
    def rejection_rate(self) -> float:
        return self.rejected / self.readings if self.readings else math.nan

    @property
    def precision(self) -> float:
        return self.rejected_bad / self.rejected if self.rejected else math.nan

    @property
    def recall(self) -> float:
        return self.rejected_bad / self.bad if self.bad else math.nan


def gate_stats(
    depth_m: ArrayLike,
    truth_m: ArrayLike,
    rejected: ArrayLike,
    sigma_m: ArrayLike,
    k_sigma: float = 3.0,
) -> GateStats:
    """Gate statistics over the frames with a depth reading (finite `depth_m`).

    Args:
        depth_m: (N,) depth readings, metres; NaN where the frame had none.
        truth_m: (N,) ground truth, metres.
        rejected: (N,) the gate rejected the frame's reading.
        sigma_m: (N,) or scalar, the reading's nominal standard deviation, metres.
    """
    d, t = _pair(depth_m, truth_m)
    r = np.asarray(rejected, dtype=bool).ravel()
    s = np.broadcast_to(np.asarray(sigma_m, dtype=np.float64), d.shape)
    if r.shape != d.shape:
        raise ValueError(f"rejected and depth differ in length: {r.size} and {d.size}")
    has = np.isfinite(d)
    bad = has & (np.abs(d - t) > k_sigma * s)
    rej = has & r
    return GateStats(
        readings=int(np.count_nonzero(has)),
        rejected=int(np.count_nonzero(rej)),
        bad=int(np.count_nonzero(bad)),
        rejected_bad=int(np.count_nonzero(rej & bad)),
        k_sigma=float(k_sigma),
    )


@dataclass(frozen=True)
class Series:
    """Per-frame arrays of one estimator's output (NaN where it had none)."""

    distance_m: NDArray[np.float64]
    variance_m2: NDArray[np.float64]
    depth_gated: NDArray[np.bool_]


def online_series(estimates: Sequence[Estimate]) -> Series:
    """The online estimates, one per frame (NaN while not initialised or dropped)."""
    ok = [e.initialized and not e.dropped for e in estimates]
    return Series(
        distance_m=np.array(
            [e.distance_m if o else math.nan for e, o in zip(estimates, ok, strict=True)]
        ),
        variance_m2=np.array(
            [e.variance_m2 if o else math.nan for e, o in zip(estimates, ok, strict=True)]
        ),
        depth_gated=np.array([e.depth_gated for e in estimates], dtype=bool),
    )


def smoothed_series(
    estimates: Sequence[Estimate], t_ns: Sequence[int] | NDArray[np.int64]
) -> Series:
    """The smoother's lagged estimates, placed at the frames whose stamps they carry.

    A frame keeps the last smoothed value given for its stamp; frames never smoothed (the
    last `lag` of a run, or an estimator without a smoothed output) are NaN.
    """
    index: Mapping[int, int] = {int(t): i for i, t in enumerate(t_ns)}
    n = len(index)
    dist = np.full(n, math.nan)
    var = np.full(n, math.nan)
    for e in estimates:
        s = e.smoothed
        if s is None:
            continue
        i = index.get(int(s.t_ns))
        if i is not None:
            dist[i], var[i] = s.distance_m, s.variance_m2
    return Series(distance_m=dist, variance_m2=var, depth_gated=np.zeros(n, dtype=bool))
