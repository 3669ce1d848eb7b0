"""Outlier gates on the depth reading, shared by every estimator.

Each gate answers one question per depth reading: use it, or run only the prediction.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from typing import TYPE_CHECKING, Protocol

from estimators.base import calibrated_keypoint
from estimators.config import GateConfig

if TYPE_CHECKING:
    from estimators.base import EstimatorStats, Readings

__all__ = [
    "ChiSquareGate",
    "Gate",
    "LockoutRecovery",
    "NoGate",
    "PaperDerivativeGate",
    "make_gate",
]


class Gate(Protocol):
    """Decides whether a depth reading is an inlier."""

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        """True to use the reading.

        Args:
            t_ns: stamp of the reading, nanoseconds.
            depth_m: the reading, metres.
            innovation_m: reading minus predicted distance, metres.
            innovation_variance_m2: S = H P H^T + R of that innovation, m^2.
        """
        ...

    def reset(self) -> None: ...


class NoGate:
    """Accepts every reading."""

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        return True

    def reset(self) -> None:
        pass


class ChiSquareGate:
    """Rejects a reading whose normalised innovation y^2 / S exceeds a chi-square threshold
    (one degree of freedom), as robot_localization's Mahalanobis gate does."""

    def __init__(self, threshold: float) -> None:
        if threshold <= 0:
            raise ValueError(f"chi2_threshold must be positive, got {threshold}")
        self.threshold = threshold

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        return innovation_m * innovation_m <= self.threshold * innovation_variance_m2

    def reset(self) -> None:
        pass


class PaperDerivativeGate:
    """The paper's Algorithm 2, taken literally.

    The derivative of consecutive depth readings, d_k = (z_k - z_{k-1}) / dt, is an outlier
    when |d_k| > factor * |mean(d over the last `window` derivatives)|. The window holds
    every derivative, flagged or not ("the mean of the deviations in the last 10 samples"),
    and z_{k-1} is the previous reading whether or not it was used. With no earlier
    derivative there is nothing to compare with, and the reading is accepted.
    """

    def __init__(self, factor: float, window: int) -> None:
        if factor <= 0 or window < 1:
            raise ValueError(f"paper gate needs factor > 0 and window >= 1, got {factor}, {window}")
        self.factor = factor
        self.window = window
        self._derivatives: deque[float] = deque(maxlen=window)
        self._last: tuple[int, float] | None = None

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        last, self._last = self._last, (t_ns, depth_m)
        if last is None:
            return True
        dt_s = (t_ns - last[0]) * 1e-9
        derivative = (depth_m - last[1]) / dt_s
        history = list(self._derivatives)
        self._derivatives.append(derivative)
        if not history:
            return True
        mean = sum(history) / len(history)
        return abs(derivative) <= self.factor * abs(mean)

    def reset(self) -> None:
        self._derivatives.clear()
        self._last = None


_Sample = tuple[int, float, float]  # (t_ns, depth_m, innovation variance S m^2)


class LockoutRecovery:
    """Wraps a gate so that it cannot lock the estimator out of its depth for good.

    Gate lock-out: once the estimate has drifted from the truth (dragged by a wrong keypoint,
    say), every correct depth reading has a large innovation, the gate rejects it, and
    nothing pulls the estimate back. A run of wrong readings looks different from a run of
    right ones only in how they relate to each other: sensor outliers are brief (a spike of
    0.2 s) or scattered, while a lock-out rejects a steady, mutually consistent track.

    So: after `after` consecutive rejections whose readings all lie within `tolerance_sigma`
    innovation sigmas sqrt(S_i) of the least-squares line through them (a line, not a
    constant: the person moves), the reading is accepted (counted in `recoveries` and, when
    given, `stats.gate_recoveries`) and the gate re-anchors: it accepts what the inner gate
    accepts and, besides, every reading within `tolerance_sigma` sqrt(S) of that line
    (extrapolated, and refitted to the last `after` readings on it), until the inner gate has
    accepted `after` readings in a row (the estimate is back on the depth) or `after`
    readings in a row have left the line (the track is gone; they may start a new recovery).
    The inner gate sees every reading, so its own state is kept. With the estimator's own S
    (`gate.variance: filter`) sqrt(S) >= the reading's own sigma, so the test is no tighter
    than the sensor noise; the run length carries the evidence. With the promised S
    (`considered`) the errors the prediction shares with the reading are out of S, and the
    line's tolerance narrows with it (below the reading's sigma on a quarter of
    default.yaml's depth frames in a review's runs).

    With `max_rate_mps` > 0 the `after` rejected readings must also continue the last
    accepted one: the oldest of them within `tolerance_sigma` sqrt(S) plus `max_rate_mps`
    times the time between them of it, once the gate has accepted at least `after` readings
    since its reset (an established track; after a bad first frame the recovery stays as it
    was). A lock-out leaves an estimate that drifted off a depth track it had followed, so
    its rejected readings continue the accepted ones; a background the line sees for a
    second jumps away from them (counted once a run in `refused`, and in
    `stats.gate_recoveries_refused`). The window slides, so the allowance grows with the
    run: a jump is refused until the person could have covered it, not for good (6.8 m
    at 6 m/s: about 1 s), and a run that outlasts that then recovers. The reference is one
    reading: where the inner gate itself took a few background readings (a state grown
    uncertain), the person's return is the jump and waits as long, unless the keypoint
    agrees with it (`JumpWatch`, which restarts the track and this gate). A new target
    under the same gate keeps the last person's reading as the reference in the same way.
    """

    def __init__(
        self,
        inner: Gate,
        after: int,
        tolerance_sigma: float,
        stats: EstimatorStats | None = None,
        max_rate_mps: float = 0.0,
    ) -> None:
        if isinstance(after, bool) or after < 3:
            raise ValueError(f"recover_after must be an integer >= 3, got {after}")
        if not (math.isfinite(tolerance_sigma) and tolerance_sigma > 0):
            raise ValueError(f"recover_tolerance_sigma must be positive, got {tolerance_sigma}")
        self.inner = inner
        self.after = after
        self.tolerance_sigma = tolerance_sigma
        self.stats = stats
        if not (math.isfinite(max_rate_mps) and max_rate_mps >= 0):
            raise ValueError(f"recover_max_rate_mps must be a number >= 0, got {max_rate_mps}")
        self.max_rate_mps = max_rate_mps
        self.recoveries = 0
        self.refused = 0  # runs that jumped away and would otherwise have recovered
        self._accepted = 0  # readings accepted since the reset
        self._last: tuple[int, float] | None = None  # the last accepted (t_ns, depth_m)
        self._refused_run = False  # the current run of rejections is counted in `refused`
        self._rejected: deque[_Sample] = deque(maxlen=after)
        self._track: deque[_Sample] | None = None  # re-anchoring: the readings on the line
        self._settled = 0  # re-anchoring: consecutive readings the inner gate accepted

    @property
    def reanchoring(self) -> bool:
        """True between a recovery and the end of its re-anchoring."""
        return self._track is not None

    def accept(
        self, t_ns: int, depth_m: float, innovation_m: float, innovation_variance_m2: float
    ) -> bool:
        sample = (t_ns, depth_m, innovation_variance_m2)
        accepted = self._accept(sample, innovation_m)
        if accepted:
            self._accepted += 1
            self._last = (t_ns, depth_m)
            self._refused_run = False
        return accepted

    def _jumped(self) -> bool:
        """Whether the rejected readings jumped away from the established track before
        them (the class docstring)."""
        if not self.max_rate_mps > 0 or self._last is None or self._accepted < self.after:
            return False
        t_ns, depth_m, S = self._rejected[0]
        t_last, d_last = self._last
        allowed = self.tolerance_sigma * math.sqrt(S) + self.max_rate_mps * (t_ns - t_last) * 1e-9
        return abs(depth_m - d_last) > allowed

    def _accept(self, sample: _Sample, innovation_m: float) -> bool:
        t_ns, depth_m, innovation_variance_m2 = sample
        inner_ok = self.inner.accept(t_ns, depth_m, innovation_m, innovation_variance_m2)
        track = self._track
        if track is not None:
            on_line = _on_line(track, sample, self.tolerance_sigma)
            if inner_ok or on_line:
                if on_line:
                    track.append(sample)
                self._rejected.clear()
                self._settled = self._settled + 1 if inner_ok else 0
                if self._settled >= self.after:
                    self._track = None
                return True
            self._settled = 0
            self._rejected.append(sample)
            if len(self._rejected) < self.after:
                return False
            self._track = None  # `after` readings off the line: the track is gone
        elif inner_ok:
            self._rejected.clear()
            return True
        else:
            self._rejected.append(sample)
        full = len(self._rejected) == self.after
        if not (full and _consistent(self._rejected, self.tolerance_sigma)):
            return False
        if self._jumped():
            if not self._refused_run:
                self._refused_run = True
                self.refused += 1
                if self.stats is not None:
                    self.stats.gate_recoveries_refused += 1
            return False
        self.recoveries += 1
        if self.stats is not None:
            self.stats.gate_recoveries += 1
        self._track = deque(self._rejected, maxlen=self.after)
        self._settled = 0
        self._rejected.clear()
        return True

    def reset(self) -> None:
        self.inner.reset()
        self._rejected.clear()
        self._track = None
        self._settled = 0
        self._accepted = 0
        self._last = None
        self._refused_run = False


def _line_fit(samples: Iterable[_Sample], t0_ns: int) -> tuple[float, float]:
    """(a, b) of the least-squares line d = a + b (t - t0) in metres and m/s."""
    ts = [(t - t0_ns) * 1e-9 for t, _, _ in samples]
    ds = [d for _, d, _ in samples]
    n = len(ts)
    t_mean, d_mean = sum(ts) / n, sum(ds) / n
    s_tt = sum((t - t_mean) ** 2 for t in ts)
    s_td = sum((t - t_mean) * (d - d_mean) for t, d in zip(ts, ds, strict=True))
    b = s_td / s_tt if s_tt > 0.0 else 0.0
    return d_mean - b * t_mean, b


def _consistent(samples: deque[_Sample], tolerance_sigma: float) -> bool:
    """Every reading within `tolerance_sigma` sqrt(S_i) of the line through all of them."""
    t0 = samples[0][0]
    a, b = _line_fit(samples, t0)
    return all(
        abs(d - (a + b * (t - t0) * 1e-9)) <= tolerance_sigma * math.sqrt(S) for t, d, S in samples
    )


def _on_line(track: deque[_Sample], sample: _Sample, tolerance_sigma: float) -> bool:
    """`sample` within `tolerance_sigma` sqrt(S) of the track's line extrapolated to it."""
    t0 = track[0][0]
    a, b = _line_fit(track, t0)
    t, d, S = sample
    return abs(d - (a + b * (t - t0) * 1e-9)) <= tolerance_sigma * math.sqrt(S)


class JumpWatch:
    """Both sensors moved together, away from the estimate (`gate.restart_after`).

    A frame counts when the gate rejected its depth reading while the keypoint (calibrated
    by the scale where one is estimated) agrees with that reading, |kp - d| <= k
    sqrt(sigma_kp^2 + sigma_d^2), and not with the prediction, |kp - p^-| > k
    sqrt(P^- + sigma_kp^2), k = sqrt(`chi2_threshold`). A person cannot do that between
    frames; a target swap the tracker kept one id through, or an estimate started from a bad
    frame, can. After `restart_after` such frames in a row, `jumped` says so and the
    estimator starts its track anew from the readings rather than fitting a rate through
    the jump: the smoother, its window still holding the old readings, rang for two
    seconds after a 3.7 -> 9.0 m step of both sensors (a rate of up to 19 m/s, 1.7 m past
    9.0 m, its variance claiming 0.13 m). Any other frame starts the count again.
    """

    def __init__(self, config: GateConfig) -> None:
        self.after = config.restart_after
        self.k = math.sqrt(config.chi2_threshold)
        self._count = 0

    def jumped(
        self,
        depth: tuple[float, float] | None,
        keypoint: tuple[float, float] | None,
        predicted: tuple[float, float],
    ) -> bool:
        """This frame's gated (depth_m, sigma_m) (None: no depth, or the gate accepted it),
        calibrated (keypoint_m, sigma_m) and predicted (p_m, variance_m2): True when the
        count reaches `after` (the count starts again)."""
        if self.after == 0 or depth is None or keypoint is None:
            self._count = 0
            return False
        (d, sigma_d), (kp, sigma_kp), (p, var_p) = depth, keypoint, predicted
        agrees = abs(kp - d) <= self.k * math.hypot(sigma_kp, sigma_d)
        departs = abs(kp - p) > self.k * math.sqrt(var_p + sigma_kp * sigma_kp)
        self._count = self._count + 1 if agrees and departs else 0
        if self._count < self.after:
            return False
        self._count = 0
        return True

    def frame(
        self,
        r: Readings,
        depth_gated: bool,
        scale: tuple[float, float] | None,
        predicted: tuple[float, float],
    ) -> bool:
        """`jumped` on one frame's readings: its depth where the gate rejected it, its
        keypoint calibrated by (s, sigma_s) where the scale is estimated (None: the raw
        keypoint), against the prediction (p_m, variance_m2)."""
        gated = None
        if depth_gated and r.depth_m is not None and r.depth_sigma_m is not None:
            gated = (r.depth_m, r.depth_sigma_m)
        keypoint = None
        if r.keypoint_m is not None and r.keypoint_sigma_m is not None:
            keypoint = (r.keypoint_m, r.keypoint_sigma_m)
            if scale is not None:
                keypoint = calibrated_keypoint(*keypoint, *scale)
        return self.jumped(gated, keypoint, predicted)

    def reset(self) -> None:
        self._count = 0


def make_gate(config: GateConfig, stats: EstimatorStats | None = None) -> Gate:
    """The gate the config names; `chi2` wrapped in `LockoutRecovery` with `config.recover`
    (recoveries counted in `stats.gate_recoveries` when `stats` is given)."""
    if config.kind == "paper":
        return PaperDerivativeGate(config.paper_factor, config.paper_window)
    if config.kind == "chi2":
        gate: Gate = ChiSquareGate(config.chi2_threshold)
        if config.recover:
            gate = LockoutRecovery(
                gate,
                config.recover_after,
                config.recover_tolerance_sigma,
                stats,
                config.recover_max_rate_mps,
            )
        return gate
    if config.kind == "none":
        return NoGate()
    raise ValueError(f"unknown gate kind {config.kind!r}; known kinds: chi2, none, paper")
