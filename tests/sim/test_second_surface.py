"""A reflection on most of the S-H line (the simulation's spikes covering 50-60% of it):
with `frontend.depth.second_surface` the estimators read the person's surface instead."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cbgraph.config import load_config
from cbgraph.metrics import online_series
from cbgraph.paths import config_path
from cbgraph.pipeline.evaluate import run_estimators
from cbgraph.sim import simulate


def test_the_smoother_reads_the_person_through_a_reflection_on_most_of_the_line() -> None:
    cfg = load_config(config_path("default"))
    run = simulate("discrete", 3, cfg.sim, max_duration_s=30.0)
    spikes = run.spike_id >= 0
    share = np.where(spikes, run._spikes[np.maximum(run.spike_id, 0), 1], 0.0)
    scale = np.where(spikes, run._spikes[np.maximum(run.spike_id, 0), 2], 1.0)
    # The frames where a reflection at least 15% off covers most of the line.
    major = (share >= 0.5) & (np.abs(scale - 1.0) >= 0.15)
    assert major.sum() >= 15  # this seed has such reflections to test against
    smoother = replace(cfg.estimator, kind="smoother")
    errors = {}
    for on in (False, True):
        frontend = replace(cfg.frontend, depth=replace(cfg.frontend.depth, second_surface=on))
        stream = run.measurements(frontend)
        ((estimates, estimator),) = run_estimators({"s": smoother}, stream).values()
        errors[on] = online_series(estimates).distance_m - run.truth_m
        used = estimator.stats.depth_second_surface
        if on:
            # The reflection's frames have the person's surface as the alternative, and
            # the history chose it in most of them.
            alt = np.array([m.depth_alt_m is not None for m in stream])
            assert alt[major].mean() > 0.6 and used >= 0.5 * major.sum()
        else:
            assert used == 0 and all(m.depth_alt_m is None for m in stream)
    rms = {on: float(np.sqrt(np.nanmean(e[major] ** 2))) for on, e in errors.items()}
    assert rms[True] < 0.5 * rms[False], rms
    # Elsewhere it costs nothing (measured: 0.366 -> 0.094 m on the reflection's frames,
    # 0.147 -> 0.135 m on the others).
    rest = {on: float(np.sqrt(np.nanmean(e[~major] ** 2))) for on, e in errors.items()}
    assert rest[True] < 1.05 * rest[False], rest
