"""Estimators over a measurement stream through the frame loop (lockstep, no network):
what `cbgraph estimate`, `cbgraph demo --source sim`, `bench/accuracy.py`,
`bench/robustness.py` and `bench/scale.py` run. Estimators are built only through
`estimators.registry.create`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from cbgraph.clock import MonotonicClock
from cbgraph.pipeline.loop import FrameLoop, MeasurementFrontEnd, Sink
from cbgraph.pipeline.records import LoopOutput
from cbgraph.sources.feed import LockstepFeed
from estimators.base import Estimator
from estimators.config import EstimatorConfig
from estimators.records import Estimate, Measurement
from estimators.registry import create

__all__ = ["evaluate", "run_estimator", "run_estimators"]


def evaluate(
    configs: Mapping[str, EstimatorConfig],
    measurements: Iterable[Measurement],
    *,
    sinks: Iterable[Sink] = (),
) -> tuple[dict[str, list[Estimate]], FrameLoop]:
    """A fresh estimator per `configs` entry (keyed by a label of the caller's choosing),
    all over the same measurements in one pass of the frame loop, under its fault policy.

    `sinks` see every output as well. Returns, per label, one estimate per measurement (an
    estimator that failed on a measurement answers it uninitialized; the loop counts the
    fault), and the loop (its estimators, counters and telemetry: the estimator stage
    times the updates alone).
    """
    estimators = {label: create(config) for label, config in configs.items()}
    outputs: list[LoopOutput] = []
    clock = MonotonicClock()
    loop = FrameLoop(
        LockstepFeed(measurements, clock),
        MeasurementFrontEnd(),
        estimators,
        clock=clock,
        sinks=[outputs.append, *sinks],
    )
    loop.run()
    estimates: dict[str, list[Estimate]] = {label: [] for label in estimators}
    for out in outputs:
        for label, e in out.answers().items():
            estimates[label].append(e)
    return estimates, loop


def run_estimators(
    configs: Mapping[str, EstimatorConfig],
    measurements: Sequence[Measurement],
    *,
    sinks: Iterable[Sink] = (),
) -> dict[str, tuple[list[Estimate], Estimator]]:
    """`evaluate` for a benchmark, which must see every estimator's own answer: label ->
    (one estimate per measurement, the estimator after the last one).

    Raises:
        RuntimeError: an estimator raised, or answered another stamp (a broken contract:
            one estimate per measurement, answering its stamp).
    """
    estimates, loop = evaluate(configs, measurements, sinks=sinks)
    if "estimator_error" in loop.last_errors:
        raise RuntimeError(f"estimator failed: {loop.last_errors['estimator_error']}")
    result: dict[str, tuple[list[Estimate], Estimator]] = {}
    for label, es in estimates.items():
        if len(es) != len(measurements):
            raise RuntimeError(f"{label}: {len(es)} estimates for {len(measurements)} frames")
        for m, e in zip(measurements, es, strict=True):
            if e.t_ns != m.t_ns:
                raise RuntimeError(
                    f"{configs[label].kind}: estimate stamp {e.t_ns} answers measurement {m.t_ns}"
                )
        result[label] = (es, loop.estimators[label])
    return result


def run_estimator(
    config: EstimatorConfig, measurements: Sequence[Measurement]
) -> tuple[list[Estimate], Estimator]:
    """`run_estimators` for one config: its estimates and the estimator."""
    return run_estimators({config.kind: config}, measurements)[config.kind]
