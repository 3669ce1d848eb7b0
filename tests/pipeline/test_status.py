"""The status of every estimate (issue 14): `tracking` while readings come, `coasting` (a
prediction) for at most `online.max_coast_s` after the last one, then `lost` with an empty
distance; never a negative distance; a person who comes back starts a fresh track. Checked
through the frame loop as `cbgraph estimate`, `cbgraph run` and the benchmarks run it, and
in the files and the bag."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from cbgraph.cli.main import main
from cbgraph.pipeline.config import OnlineConfig
from cbgraph.pipeline.evaluate import evaluate
from cbgraph.sinks.bag_writer import TOPICS, EstimateBagWriter
from estimators.config import EstimatorConfig
from estimators.records import Measurement
from estimators.registry import REGISTRY

KINDS = sorted(REGISTRY)
FRAME_NS = 33_333_333


def walk_out_and_back() -> list[Measurement]:
    """30 Hz: 2 s of depth readings of a person walking away at 1 m/s from 3 m, 5 s without
    any reading (out of view), then 2 s of readings at 2 m (they came back, closer)."""
    out = []
    for k in range(270):
        t = k * FRAME_NS
        if k < 60:
            out.append(Measurement(t_ns=t, depth_m=3.0 + k / 30.0))
        elif k < 210:
            out.append(Measurement(t_ns=t))
        else:
            out.append(Measurement(t_ns=t, depth_m=2.0))
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_tracking_coasting_lost_and_a_fresh_track(kind: str) -> None:
    ms = walk_out_and_back()
    estimates, loop = evaluate({kind: EstimatorConfig(kind=kind)}, ms)
    es = estimates[kind]
    status = [e.status for e in es]
    last_reading = 59
    config = OnlineConfig()
    for k, e in enumerate(es[: last_reading + 1]):
        assert e.status == "tracking" or (k == 0 and not e.initialized), (k, e)
    for k in range(last_reading + 1, 210):
        age_s = (k - last_reading) * FRAME_NS / 1e9
        if age_s <= config.max_reading_age_s:
            assert status[k] == "tracking", k
        elif age_s <= config.max_coast_s:
            assert status[k] == "coasting", k
            assert es[k].distance_m > es[last_reading].distance_m  # still walking away
        else:
            assert status[k] == "lost" and math.isnan(es[k].distance_m), k
    assert loop.telemetry.counters()["tracks_lost"] == 1
    # Back at 2 m: a fresh track, at the new reading at once (not pulled from 5 m).
    assert status[210] == "tracking" and es[210].distance_m == pytest.approx(2.0, abs=0.01)
    assert all(s == "tracking" for s in status[210:])


@pytest.mark.parametrize("kind", KINDS)
def test_a_coast_that_would_go_negative_is_lost_instead(kind: str) -> None:
    """A person closing in at 3 m/s from 1.5 m, then no reading: the motion model would
    pass through zero within the coasting time; the row says lost, never a negative
    distance."""
    ms = [Measurement(t_ns=k * FRAME_NS, depth_m=1.5 - 3.0 * k / 30.0) for k in range(12)]
    ms += [Measurement(t_ns=k * FRAME_NS) for k in range(12, 60)]
    es = evaluate({kind: EstimatorConfig(kind=kind)}, ms)[0][kind]
    finite = [e.distance_m for e in es if math.isfinite(e.distance_m)]
    assert min(finite) >= 0.0
    assert es[-1].status == "lost" and math.isnan(es[-1].distance_m)
    first_lost = next(k for k, e in enumerate(es) if e.status == "lost")
    # Lost before the coast's own 2 s limit: at the first frame it would have gone negative.
    assert first_lost * FRAME_NS / 1e9 < 12 * FRAME_NS / 1e9 + OnlineConfig().max_coast_s


def test_the_estimate_csv_says_lost_with_an_empty_distance(tmp_path: Path) -> None:
    ms = walk_out_and_back()
    measurements = tmp_path / "m.csv"
    with measurements.open("w", encoding="utf-8") as fh:
        fh.write("t_ns,keypoint_m,keypoint_sigma_m,depth_m,depth_sigma_m\n")
        for m in ms:
            fh.write(f"{m.t_ns},,,{'' if m.depth_m is None else m.depth_m},\n")
    out = tmp_path / "e.csv"
    argv = ["estimate", "--estimator", "ekf", "--measurements", str(measurements)]
    assert main([*argv, "--output", str(out)]) == 0
    with out.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(ms)
    assert {r["status"] for r in rows} == {"tracking", "coasting", "lost"}
    lost = [r for r in rows if r["status"] == "lost"]
    assert lost and all(r["distance_m"] == r["variance_m2"] == "" for r in lost)
    assert all(float(r["distance_m"]) >= 0 for r in rows if r["distance_m"])


def test_the_bag_carries_the_status_as_a_string(tmp_path: Path) -> None:
    ms = walk_out_and_back()
    es = evaluate({"ekf": EstimatorConfig(kind="ekf")}, ms)[0]["ekf"]
    bag = tmp_path / "bag"
    with EstimateBagWriter(bag) as writer:
        for m, e in zip(ms, es, strict=True):
            writer.write(m, e)
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == TOPICS["status"]]
        assert [c.msgtype for c in conns] == ["std_msgs/msg/String"]
        got = [(t, reader.deserialize(raw, c.msgtype).data) for c, t, raw in reader.messages(conns)]
        dist = [c for c in reader.connections if c.topic == TOPICS["distance"]]
        ranges = [reader.deserialize(raw, c.msgtype).range for c, _, raw in reader.messages(dist)]
    assert [s for _, s in got] == [e.status for e in es]
    assert [t for t, _ in got] == [m.t_ns for m in ms]
    lost = np.array([s == "lost" for _, s in got])
    assert np.isnan(np.array(ranges)[lost]).all()


@pytest.mark.parametrize("kind", KINDS)
def test_a_lost_track_keeps_the_readings_that_judge_the_next_keypoint(kind: str) -> None:
    """The loop's `lost` forgets the track, not the depth history (`forget_track`): the
    first absurd keypoint after it is still dropped by the cross-check, where a full
    `reset` would let it start the new track (bench/robustness.py, outdoor_postures)."""
    from cbgraph.config import load_config
    from estimators.base import forget_track
    from estimators.registry import create

    config = dataclasses.replace(load_config().estimator, kind=kind)
    assert config.keypoint_check.enabled
    history = [Measurement(t_ns=k * FRAME_NS, depth_m=9.0) for k in range(10)]
    absurd = Measurement(t_ns=10 * FRAME_NS, depth_m=9.0, keypoint_m=50.0)
    kept, wiped = create(config), create(config)
    for m in history:
        kept.update(m)
        wiped.update(m)
    forget_track(kept)
    wiped.reset()
    after = kept.update(absurd)
    assert kept.stats.keypoint_rejected == 1 and not after.keypoint_used
    assert wiped.update(absurd).keypoint_used and wiped.stats.keypoint_rejected == 0
