"""The held-back worlds: overshoot families, person scales and the seed split."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbgraph.config import load_config
from cbgraph.paths import config_path
from cbgraph.sim.config import SimConfig
from cbgraph.sim.depth import overshoot_m
from cbgraph.sim.families import (
    FAMILIES,
    HELD_BACK_SEEDS,
    PERSON_SCALE_RANGE,
    TURN_SIGMA_RANGE_DEG,
    draw_world,
    seed_use,
)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(min_value=0, max_value=10**6), family=st.sampled_from(FAMILIES))
def test_every_draw_lies_in_its_familys_ranges(seed: int, family: str) -> None:
    cfg, draw = draw_world(SimConfig(), family, seed)  # type: ignore[arg-type]
    assert PERSON_SCALE_RANGE[0] <= draw.person_scale <= PERSON_SCALE_RANGE[1]
    assert 3.5 <= draw.start_m <= 4.5
    b9 = draw.at_9m_m
    expected = {
        "none": (0.0, 0.0),
        "quadratic": (0.3, 2.0),
        "exponential": (0.3, 2.5),
        "relative": (0.0, 4.5),  # 0-50% of 9 m
        "undershoot": (-0.4, -0.05),
    }[family]
    assert expected[0] <= b9 <= expected[1]
    # The sim's overshoot at 9 m is the drawn value, zero before the start.
    at = overshoot_m(cfg.depth, [draw.start_m - 0.1, 9.0])
    assert at[0] == 0.0
    assert at[1] == pytest.approx(b9, abs=1e-12)
    assert cfg.body.male_sh_m == pytest.approx(0.50 * draw.person_scale)
    assert cfg.body.male_fraction == 1.0 and cfg.body.relative_spread == 0.0
    assert TURN_SIGMA_RANGE_DEG[0] <= draw.turn_sigma_deg <= TURN_SIGMA_RANGE_DEG[1]
    assert cfg.keypoints.turn_sigma_deg == draw.turn_sigma_deg


def test_a_draw_changes_only_the_overshoot_and_the_person() -> None:
    # (the person: size and turning)
    base = SimConfig()
    cfg, draw = draw_world(base, "exponential", 1000)
    same_depth = replace(
        cfg.depth,
        overshoot_shape=base.depth.overshoot_shape,
        overshoot_start_m=base.depth.overshoot_start_m,
        overshoot_at_9m_m=base.depth.overshoot_at_9m_m,
        overshoot_curvature=base.depth.overshoot_curvature,
    )
    assert same_depth == base.depth
    assert replace(cfg.keypoints, turn_sigma_deg=0.0) == base.keypoints
    assert cfg.rate_hz == base.rate_hz
    assert cfg.depth.overshoot_shape == "exponential"
    # Deterministic in (family, seed); another family or seed draws anew.
    assert draw_world(base, "exponential", 1000) == (cfg, draw)
    assert draw_world(base, "exponential", 1001)[1] != draw
    assert draw_world(base, "quadratic", 1000)[1].person_scale != draw.person_scale


def test_relative_family_is_a_share_of_the_range_at_9_m() -> None:
    shares = [draw_world(SimConfig(), "relative", s)[1].at_9m_m / 9.0 for s in range(400)]
    assert min(shares) >= 0.0 and max(shares) <= 0.5
    # U(0, 0.5): the mean of 400 draws is 0.25 give or take 4 x 0.144 / 20.
    assert np.mean(shares) == pytest.approx(0.25, abs=4 * 0.5 / math.sqrt(12) / 20)


def test_unknown_family_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="unknown overshoot family 'cubic'; known: none, "):
        draw_world(SimConfig(), "cubic", 0)  # type: ignore[arg-type]


def test_seeds_are_split_by_use() -> None:
    assert [seed_use(s) for s in (0, 99, 100, 104, 105, 200, 204, 1000, 1004, 1005)] == [
        "development",
        "development",
        "selection",
        "selection",
        "development",
        "calibration",
        "calibration",
        "held back",
        "held back",
        "development",
    ]
    assert list(HELD_BACK_SEEDS) == [1000, 1001, 1002, 1003, 1004]


def test_the_turning_is_drawn_after_the_rest() -> None:
    """Drawn last from the family's stream (seed, 7919, family index), so that every earlier
    draw, the overshoot and the person's size, is the one the worlds had before turning was
    added: the stream replayed by hand for seed 1000's exponential world."""
    draw = draw_world(SimConfig(), "exponential", 1000)[1]
    rng = np.random.default_rng((1000, 7919, FAMILIES.index("exponential")))
    start, scale = rng.uniform(3.5, 4.5), rng.uniform(0.85, 1.12)
    at_9m, curvature = rng.uniform(0.3, 2.5), rng.uniform(1.5, 4.0)
    turn = rng.uniform(0.0, 25.0)
    got = (draw.start_m, draw.person_scale, draw.at_9m_m, draw.curvature, draw.turn_sigma_deg)
    assert got == pytest.approx((start, scale, at_9m, curvature, turn), rel=0, abs=0)


@pytest.mark.parametrize("name", ["default", "paper"])
def test_no_estimator_config_holds_the_simulations_truth(name: str) -> None:
    cfg = load_config(config_path(name))
    # The estimators assume 0.50 m; the calibrated subject is 0.49 m and the held-back people
    # 0.425-0.56 m. The estimator knows no overshoot shape or size, only that one may exist
    # (an uncertainty per metre past 4 m).
    assert cfg.frontend.monocular.pinhole.sh_length_m == 0.50
    assert cfg.sim.body.male_sh_m != cfg.frontend.monocular.pinhole.sh_length_m
    names = {f.name for f in dataclasses.fields(cfg.estimator.depth_noise)}
    assert not names & {"overshoot_shape", "overshoot_at_9m_m", "overshoot_curvature"}
    assert not any("overshoot" in f.name for f in dataclasses.fields(cfg.estimator))
