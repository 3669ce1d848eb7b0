"""What the frame loop emits: an estimate per estimator with its age and whether it may be
trusted."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal, get_args

from estimators.records import Estimate, Measurement

__all__ = ["REASONS", "LoopOutput", "Reason", "grow_stale"]

# Why an output is stale ("" when fresh):
#   no_frames: no frame arrived for `stale_after_s`; corrupt_frame: a frame failed its
#   checks; network_error / frontend_error: the front end raised (each of these three: the
#   estimators saw the frame as one without readings); estimator_error: the
#   estimator raised (it is reset); no_reading: the estimator ran but its newest reading is
#   older than `max_reading_age_s`; not_initialized: no reading yet since the start or a reset;
#   dropped_stamp: the estimator dropped the frame's stamp (`on_bad_stamp: drop`).
Reason = Literal[
    "",
    "no_frames",
    "corrupt_frame",
    "network_error",
    "frontend_error",
    "estimator_error",
    "no_reading",
    "not_initialized",
    "dropped_stamp",
]
REASONS: tuple[str, ...] = tuple(r for r in get_args(Reason) if r)


@dataclass(frozen=True, slots=True)
class LoopOutput:
    """One output of the online loop.

    Attributes:
        estimate: the estimate. Fresh: the estimator's answer to this frame. Stale after a
            fault: the last good estimate (its own `t_ns`) with its variance grown for
            the time since (`grow_stale`), its used/gated flags cleared.
        emitted_ns: when the output was made, on the loop's clock, nanoseconds.
        age_ns: `emitted_ns` minus the capture time of the frame `estimate` answers.
        stale: True when the distance must not be used as a current reading.
        reason: why it is stale (see `REASONS`), "" when fresh.
        frame_t_ns: stamp of the frame that triggered this output (None for `no_frames`).
        measurement: what the estimators were given for that frame: the front end's
            measurement, or after a frame fault (corrupt frame, network or front-end error)
            a measurement without readings at the frame's stamp (None without a frame).
        estimates: every estimator's estimate by kind (`estimate` is the first kind's).
        report: the front end's `cbgraph.frontend.measurement.FrameReport` for the frame
            where it makes one (the S-H line, why a reading is missing), else None.
        message: what went wrong, for a fault (the exception's text), else "".
        identity: the target identity's state after the frame (`none`, `unconfirmed`,
            `confirmed`, `cbgraph.frontend.identity`); "" for a front end without one (the
            simulation's). Until it is `confirmed` the controller does not approach.
    """

    estimate: Estimate
    emitted_ns: int
    age_ns: int
    stale: bool
    reason: Reason = ""
    frame_t_ns: int | None = None
    measurement: Measurement | None = None
    estimates: Mapping[str, Estimate] = field(default_factory=dict)
    report: Any = None
    message: str = ""
    identity: str = ""

    def __post_init__(self) -> None:
        if self.stale == (self.reason == ""):
            raise ValueError(
                f"stale={self.stale} needs {'a' if self.stale else 'no'} reason, "
                f"got {self.reason!r}"
            )

    @property
    def awaiting_confirmation(self) -> bool:
        """A target is captured and the operator has not confirmed it yet."""
        return self.identity == "unconfirmed"

    @property
    def age_s(self) -> float:
        return self.age_ns * 1e-9

    def answers(self) -> dict[str, Estimate]:
        """Each kind's answer to this output's frame, as a per-frame file records it: an
        estimator that failed on the frame (its held estimate is of an earlier frame)
        answers it uninitialised. Empty for an output without a frame."""
        t_ns = self.frame_t_ns
        if t_ns is None:
            return {}
        return {
            kind: e if e.t_ns == t_ns else Estimate.uninitialized(t_ns)
            for kind, e in self.estimates.items()
        }


def grow_stale(
    last: Estimate, age_s: float, *, rate_sigma_mps: float, accel_sigma_mps2: float
) -> Estimate:
    """`last` held for `age_s` more seconds: the same distance, a larger variance.

    The held distance ignores the rate, so its error after tau seconds is the rate's drift
    r*tau (the last rate, plus `rate_sigma_mps` of unknown) plus a white-acceleration walk:
    var(tau) = var0 + (r^2 + sigma_v^2) tau^2 + q tau^3 / 3, with q = accel_sigma^2
    (the position variance of the constant-velocity model driven by white acceleration).
    """
    if not last.initialized:
        return last
    tau = max(age_s, 0.0)
    rate = last.rate_mps if math.isfinite(last.rate_mps) else 0.0
    variance = (
        last.variance_m2
        + (rate * rate + rate_sigma_mps**2) * tau * tau
        + accel_sigma_mps2**2 * tau**3 / 3.0
    )
    return replace(
        last,
        variance_m2=variance,
        depth_used=False,
        keypoint_used=False,
        depth_gated=False,
        dropped=False,
        smoothed=None,
    )
