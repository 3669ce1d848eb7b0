"""Telemetry: ring buffer order, quantiles against numpy, flat memory."""

from __future__ import annotations

import numpy as np
import pytest

from cbgraph.pipeline.telemetry import LatencyTelemetry, RingBuffer, format_summary


def test_ring_buffer_keeps_the_last_values_oldest_first() -> None:
    ring = RingBuffer(4)
    for v in range(1, 4):
        ring.append(v)
    assert ring.values().tolist() == [1, 2, 3]
    for v in range(4, 11):
        ring.append(v)
    assert ring.values().tolist() == [7, 8, 9, 10]
    assert len(ring) == 4 and ring.capacity == 4


def test_ring_buffer_rejects_zero_capacity() -> None:
    with pytest.raises(ValueError, match="ring buffer capacity must be at least 1, got 0"):
        RingBuffer(0)


def test_quantiles_match_numpy_over_the_window() -> None:
    rng = np.random.default_rng(7)
    data_ns = rng.lognormal(mean=15.0, sigma=0.6, size=10_000).astype(np.int64)
    t = LatencyTelemetry(window=1000, stages=("network",))
    for v in data_ns:
        t.record({"network": int(v)})
    s = t.summary()["network"]
    window = data_ns[-1000:]
    p50, p99 = np.percentile(window, [50, 99])
    assert s.count == 10_000 and s.window == 1000
    assert s.p50_ms == pytest.approx(p50 * 1e-6, rel=1e-12)
    assert s.p99_ms == pytest.approx(p99 * 1e-6, rel=1e-12)
    assert s.window_max_ms == pytest.approx(window.max() * 1e-6, rel=1e-12)
    # max and mean cover the whole run, not just the window
    assert s.max_ms == pytest.approx(data_ns.max() * 1e-6, rel=1e-12)
    assert s.mean_ms == pytest.approx(data_ns.mean() * 1e-6, rel=1e-9)
    assert t.window_values_ns("network").tolist() == window.tolist()


def test_hand_worked_quantiles() -> None:
    # 1..100 ms: linear interpolation gives p50 = 50.5 ms, p99 = 99.01 ms.
    t = LatencyTelemetry(window=100, stages=("total",))
    for ms in range(1, 101):
        t.record({"total": ms * 1_000_000})
    s = t.summary()["total"]
    assert s.p50_ms == pytest.approx(50.5)
    assert s.p99_ms == pytest.approx(99.01)
    assert s.max_ms == pytest.approx(100.0)
    assert "total" in format_summary(t.summary())


def test_unknown_stage_is_named() -> None:
    t = LatencyTelemetry(window=8, stages=("network", "total"))
    with pytest.raises(
        ValueError, match="unknown telemetry stage 'gpu'; known stages: network, total"
    ):
        t.record({"gpu": 1})


def test_memory_is_fixed_whatever_the_run_length() -> None:
    t = LatencyTelemetry(window=64)
    for k in range(20_000):
        t.record({stage: k for stage in t.stages})
    for stage in t.stages:
        assert t.window_values_ns(stage).size == 64
    assert t.summary()["total"].count == 20_000


def test_counters_and_empty_stage() -> None:
    t = LatencyTelemetry(window=8)
    t.count("skipped", 3)
    t.count("skipped")
    assert t.counters() == {"skipped": 4}
    s = t.summary()["network"]
    assert s.count == 0 and np.isnan(s.p99_ms)
    assert t.to_json()["counters"] == {"skipped": 4}
