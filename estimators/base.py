"""The `Estimator` protocol and what every implementation shares: stamp checks, reading
validation with counters, and the noise models applied to each reading."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

from estimators.config import EstimatorConfig
from estimators.errors import StampError
from estimators.noise import depth_sigma_m, keypoint_sigma_m
from estimators.records import Estimate, Measurement

__all__ = ["Estimator", "EstimatorStats", "MeasurementGuard", "Readings"]


@runtime_checkable
class Estimator(Protocol):
    """A C-B distance estimator: one `Estimate` per `Measurement`, in stamp order."""

    config: EstimatorConfig
    stats: EstimatorStats

    def update(self, measurement: Measurement) -> Estimate:
        """Take one frame's readings (either or both may be missing) and return the estimate."""
        ...

    def reset(self) -> None:
        """Forget the state, the gate's history and the stamps (the counters are kept)."""
        ...


@dataclass
class EstimatorStats:
    """Counters of what an estimator did with its input (explicit, counted fallbacks)."""

    updates: int = 0
    dropped_stamps: int = 0
    invalid_keypoints: int = 0
    invalid_depths: int = 0
    depth_used: int = 0
    depth_gated: int = 0
    keypoint_used: int = 0
    solver_recoveries: int = 0


class Readings(NamedTuple):
    """The usable readings of one measurement with their sigmas (metres); None = missing."""

    keypoint_m: float | None
    keypoint_sigma_m: float | None
    depth_m: float | None
    depth_sigma_m: float | None


class MeasurementGuard:
    """Checks stamps and cleans readings the same way for every estimator.

    `admit` returns the interval to the previous admitted stamp in seconds (None for the
    first), raises `StampError` for a duplicate or backwards stamp, or returns `DROP` when
    the config says `on_bad_stamp: drop` (counted in `stats.dropped_stamps`).
    """

    DROP = -1.0

    def __init__(self, config: EstimatorConfig, stats: EstimatorStats) -> None:
        self.config = config
        self.stats = stats
        self.last_t_ns: int | None = None

    def admit(self, t_ns: int) -> float | None:
        if isinstance(t_ns, bool) or not isinstance(t_ns, int):
            raise StampError(f"stamp must be an integer number of nanoseconds, got {t_ns!r}")
        last = self.last_t_ns
        if last is not None and t_ns <= last:
            if self.config.on_bad_stamp == "drop":
                self.stats.dropped_stamps += 1
                return self.DROP
            kind = "duplicate" if t_ns == last else "backwards"
            raise StampError(
                f"{kind} stamp: {t_ns} ns is not after the previous stamp {last} ns"
            )
        self.last_t_ns = t_ns
        return None if last is None else (t_ns - last) * 1e-9

    def readings(self, measurement: Measurement) -> Readings:
        cfg = self.config
        keypoint_m = measurement.keypoint_m
        kp_sigma: float | None = None
        if measurement.has_keypoint:
            assert keypoint_m is not None
            kp_sigma = keypoint_sigma_m(cfg.keypoint_noise, keypoint_m, measurement.keypoint_sigma_m)
        else:
            if keypoint_m is not None:
                self.stats.invalid_keypoints += 1
            keypoint_m = None
        depth_m = measurement.depth_m
        d_sigma: float | None = None
        if measurement.has_depth:
            assert depth_m is not None
            d_sigma = depth_sigma_m(cfg.depth_noise, depth_m, measurement.depth_sigma_m)
        else:
            if depth_m is not None:
                self.stats.invalid_depths += 1
            depth_m = None
        return Readings(keypoint_m, kp_sigma, depth_m, d_sigma)

    def reset(self) -> None:
        self.last_t_ns = None
