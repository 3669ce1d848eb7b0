"""The estimate bag on its own: what each topic carries for hand-made records."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from cbgraph.sinks.bag_writer import TOPICS, EstimateBagWriter
from estimators.records import Estimate, Measurement, SmoothedEstimate

T = 1_700_000_000_123_456_789


def messages(bag: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag]) as reader:
        for c, t, raw in reader.messages():
            out.setdefault(c.topic, []).append((t, reader.deserialize(raw, c.msgtype)))
    return out


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_topics_carry_the_records(tmp_path: Path, storage: str) -> None:
    bag = tmp_path / "est"
    with EstimateBagWriter(bag, storage=storage) as w:  # type: ignore[arg-type]
        # Frame 1: before initialisation, no readings, no person.
        w.write(Measurement(t_ns=T), Estimate.uninitialized(T))
        # Frame 2: both readings, a smoothed value for an earlier frame, ground truth, S-H line.
        m = Measurement(
            t_ns=T + 10, keypoint_m=3.1, keypoint_sigma_m=0.2, depth_m=2.95, depth_sigma_m=0.03
        )
        e = Estimate(
            t_ns=T + 10,
            distance_m=2.97,
            rate_mps=0.1,
            variance_m2=0.0004,
            depth_used=True,
            smoothed=SmoothedEstimate(t_ns=T - 5, distance_m=2.9, rate_mps=0.0, variance_m2=0.0001),
        )
        w.write(m, e, sh_line_px=((100.0, 50.0), (102.0, 150.0)), ground_truth_m=3.0)
    got = messages(bag)
    dist = got[TOPICS["distance"]]
    assert [t for t, _ in dist] == [T, T + 10]
    assert math.isnan(dist[0][1].range) and math.isinf(dist[0][1].variance)
    assert dist[1][1].range == pytest.approx(2.97) and dist[1][1].variance == pytest.approx(0.0004)
    assert dist[1][1].header.stamp.sec == (T + 10) // 10**9
    assert dist[1][1].header.stamp.nanosec == (T + 10) % 10**9
    ((t_s, sm),) = got[TOPICS["distance_smoothed"]]
    # Logged when it was computed, stamped with the frame it is for.
    assert (
        t_s == T + 10
        and sm.header.stamp.nanosec == (T - 5) % 10**9
        and sm.range == pytest.approx(2.9)
    )
    ((_, dr),) = got[TOPICS["depth_reading"]]
    assert dr.range == pytest.approx(2.95) and dr.variance == pytest.approx(0.03**2)
    ((_, kr),) = got[TOPICS["keypoint_reading"]]
    assert kr.range == pytest.approx(3.1) and kr.variance == pytest.approx(0.04)
    ((_, gt),) = got[TOPICS["ground_truth"]]
    assert gt.range == pytest.approx(3.0) and gt.variance == 0.0
    assert [m.data for _, m in got[TOPICS["depth_used"]]] == [False, True]
    ((_, line),) = got[TOPICS["sh_line"]]
    assert line.type == 1 and [(p.x, p.y) for p in line.points] == [(100.0, 50.0), (102.0, 150.0)]


def test_unknown_storage(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"unknown bag storage 'zip'; known: mcap, sqlite3"):
        EstimateBagWriter(tmp_path / "x", storage="zip")  # type: ignore[arg-type]
