"""Scenarios, the person, determinism by seed, and the fast path against the image path."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cbgraph.camera import D435I_COLOR_1280x720 as CAM
from cbgraph.frontend.config import DepthSamplingConfig, FrontendConfig
from cbgraph.frontend.monocular import MonocularConfig
from cbgraph.sim import (
    INDOOR_SCENARIOS,
    OUTDOOR_SCENARIOS,
    SCENARIOS,
    SimConfig,
    UnknownScenarioError,
    make_trajectory,
    measurement_from_frame,
    simulate,
)
from cbgraph.sim.body import draw_person
from cbgraph.sim.config import BodySimConfig, DepthSimConfig, KeypointSimConfig


@pytest.mark.parametrize("name", INDOOR_SCENARIOS)
def test_indoor_scenarios_span_half_a_metre_to_seven(name: str) -> None:
    tr = make_trajectory(name, CAM)
    assert tr.z_m.min() >= 0.5 and tr.z_m.max() <= 7.0 + 1e-9
    assert tr.z_m.max() - tr.z_m.min() >= 3.0
    assert not tr.outdoor


@pytest.mark.parametrize("name", OUTDOOR_SCENARIOS)
def test_outdoor_scenarios_span_three_to_ten_metres(name: str) -> None:
    tr = make_trajectory(name, CAM)
    assert tr.z_m.min() >= 3.0 - 1e-9 and tr.z_m.max() <= 10.0 + 1e-9
    assert tr.z_m.max() - tr.z_m.min() >= 4.0
    assert tr.outdoor


def test_discrete_steps_pause_at_every_metre_from_1_to_7() -> None:
    tr = make_trajectory("discrete", CAM)
    for z in range(1, 8):
        assert np.any(np.abs(tr.z_m - z) < 1e-9)
    # Pauses: at least a quarter of the frames stand still.
    assert np.mean(tr.speed_mps() < 1e-6) > 0.25


def test_lateral_reaches_the_image_edges() -> None:
    tr = make_trajectory("lateral", CAM)
    u = CAM.cx_px + CAM.fx_px * tr.x_m / tr.z_m
    assert u.max() > 0.95 * CAM.width_px and u.min() < 0.05 * CAM.width_px


def test_postures_shorten_the_sh_line() -> None:
    tr = make_trajectory("outdoor_postures", CAM)
    assert np.degrees(tr.pitch_rad.max()) == pytest.approx(70.0)
    assert np.any(np.abs(np.degrees(tr.pitch_rad) - 40.0) < 1e-9)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_stamps_are_int_ns_at_30_hz(name: str) -> None:
    tr = make_trajectory(name, CAM, 30.0)
    assert tr.t_ns.dtype == np.int64
    assert set(np.unique(np.diff(tr.t_ns)).tolist()) <= {33_333_333, 33_333_334}


def test_unknown_scenario_lists_the_known_ones() -> None:
    with pytest.raises(
        UnknownScenarioError,
        match=r"^unknown scenario 'stairs'; known scenarios: discrete, continuous, lateral, "
        r"outdoor_walk, outdoor_run, outdoor_postures$",
    ):
        make_trajectory("stairs", CAM)


def test_max_duration_cuts_the_run() -> None:
    run = simulate("discrete", 0, max_duration_s=2.0)
    assert run.n_frames == 61


def test_default_person_is_the_papers_calibrated_subject() -> None:
    # One man, 0.49 m, no spread: the subject the sensor models were calibrated on.
    people = [draw_person(np.random.default_rng(k), BodySimConfig()) for k in range(20)]
    assert all(p.male and p.sh_length_m == pytest.approx(0.49, abs=1e-12) for p in people)


def test_person_sh_length_statistics() -> None:
    rng = np.random.default_rng(5)
    cfg = BodySimConfig(male_fraction=0.5, male_sh_m=0.50, relative_spread=0.06)
    people = [draw_person(rng, cfg) for _ in range(6000)]
    men = np.array([p.sh_length_m for p in people if p.male])
    women = np.array([p.sh_length_m for p in people if not p.male])
    assert len(men) / len(people) == pytest.approx(0.5, abs=0.03)
    assert men.mean() == pytest.approx(0.50, abs=0.003)
    assert women.mean() == pytest.approx(0.45, abs=0.003)
    assert men.std() / 0.50 == pytest.approx(0.06, rel=0.08)
    assert women.std() / 0.45 == pytest.approx(0.06, rel=0.08)


def test_monocular_is_wrong_by_the_person_specific_factor() -> None:
    # No jitter, no lean, no misses: the pinhole model with L = 0.50 m reads Z * 0.50 / L.
    kp = KeypointSimConfig(
        jitter_px=0.0,
        miss_rate=0.0,
        miss_rate_per_m=0.0,
        lean_sigma_deg=0.0,
        lean_event_rate_hz=0.0,
        placement_sigma=0.0,
    )
    run = simulate("continuous", 3, SimConfig(keypoints=kp), max_duration_s=10.0)
    ms = run.measurements()
    ratio = np.array([m.keypoint_m for m in ms]) / run.truth_m
    np.testing.assert_allclose(ratio, 0.50 / run.person.sh_length_m, rtol=1e-9)


def test_missed_detection_rate() -> None:
    cfg = SimConfig(keypoints=KeypointSimConfig(miss_rate=0.1, miss_rate_per_m=0.0))
    run = simulate("discrete", 4, cfg)
    n = run.n_frames
    assert 1.0 - run.detected.mean() == pytest.approx(0.1, abs=4 * np.sqrt(0.09 / n))
    ms = run.measurements()
    assert all(
        m.keypoint_m is None and m.depth_m is None
        for m, d in zip(ms, run.detected, strict=True)
        if not d
    )


def test_line_mean_depth_overshoots_past_4_m() -> None:
    # Standing still at 7 m (the discrete scenario's top step), no outliers and no common-mode
    # error (its 0.5 s correlation leaves only ~4 independent values in a 4 s pause): the
    # mean depth error is the overshoot 0.07 * 3^2 = 0.63 m, give or take the per-pixel
    # noise averaged over ~60 pixels and 120 frames (0.12 m / sqrt(7000) = 1.5 mm).
    depth = DepthSimConfig(
        spike_rate_hz=0.0, motion_outlier_per_mps=0.0, edge_error_m=0.0, temporal_fraction=0.0
    )
    run = simulate("discrete", 2, SimConfig(depth=depth))
    ms = run.measurements()
    at7 = np.abs(run.truth_m - 7.0) < 1e-9
    err = np.array(
        [m.depth_m - z for m, z, a in zip(ms, run.truth_m, at7, strict=True) if a and m.depth_m]
    )
    assert err.size > 60
    assert err.mean() == pytest.approx(0.63, abs=0.01)


def test_same_seed_same_run_other_seed_other_run() -> None:
    a = simulate("lateral", 9, max_duration_s=5.0).measurements()
    b = simulate("lateral", 9, max_duration_s=5.0).measurements()
    c = simulate("lateral", 10, max_duration_s=5.0).measurements()
    assert a == b
    assert [m.depth_m for m in a] != [m.depth_m for m in c]
    fa = simulate("lateral", 9, max_duration_s=5.0).frame(40)
    fb = simulate("lateral", 9, max_duration_s=5.0).frame(40)
    np.testing.assert_array_equal(fa.depth_m, fb.depth_m)


FRONTENDS = [
    FrontendConfig(
        depth=DepthSamplingConfig(statistic="mean", sigma="none"),
        monocular=MonocularConfig(sigma="none"),
    ),
    FrontendConfig(depth=DepthSamplingConfig(statistic="median", sigma="samples", band_px=2)),
]


@pytest.mark.parametrize("frontend", FRONTENDS, ids=["paper", "median-band"])
def test_fast_path_equals_the_image_path(frontend: FrontendConfig) -> None:
    # The lateral scenario walks into the image edges (left band, edge errors, keypoints
    # outside the image); raise the outlier rates so spikes and bleed occur in a short run.
    depth = DepthSimConfig(spike_rate_hz=3.0, motion_threshold_mps=0.2, motion_outlier_per_mps=1.0)
    run = simulate("lateral", 21, SimConfig(depth=depth))
    fast = run.measurements(frontend)
    frames = [
        *list(range(0, run.n_frames, 160)),
        int(np.argmax(run.bleed > 0)),
        int(np.argmax(run.spike_id >= 0)),
    ]
    edge = int(np.argmax(np.abs(run.trajectory.x_m)))
    frames += [edge - 3, edge, edge + 3]
    for k in frames:
        assert measurement_from_frame(run.frame(k), frontend) == fast[k], k
    assert any(fast[k].depth_m is not None for k in frames)


def test_frame_out_of_range() -> None:
    run = simulate("discrete", 0, max_duration_s=1.0)
    with pytest.raises(IndexError, match=r"^frame 31 is outside the run's 31 frames$"):
        run.frame(31)


def test_sim_config_rejects_bad_rates() -> None:
    with pytest.raises(ValueError, match=r"^hole_rate must be in \[0, 1\), got 1.5$"):
        DepthSimConfig(hole_rate=1.5)
    with pytest.raises(ValueError, match=r"^rate_hz must be a positive number, got 0.0$"):
        SimConfig(rate_hz=0.0)
    assert replace(SimConfig(), rate_hz=15.0).rate_hz == 15.0


def test_sim_section_loads_from_yaml_and_names_bad_keys(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from cbgraph.config import ConfigError, load_config

    path = tmp_path / "c.yaml"
    path.write_text("sim:\n  depth:\n    hole_rate: 0.1\n  body:\n    male_fraction: 1.0\n")
    cfg = load_config(path)
    assert cfg.sim.depth.hole_rate == 0.1 and cfg.sim.body.male_fraction == 1.0
    path.write_text("sim:\n  depth:\n    holes: 0.1\n")
    with pytest.raises(
        ConfigError, match=r"c\.yaml: unknown key 'sim\.depth\.holes'; known keys: fx_px, "
    ):
        load_config(path)


def test_turning_narrows_the_shoulders_and_leaves_the_sh_line() -> None:
    """`keypoints.turn_sigma_deg`: the true shoulder width shrinks by cos(yaw) of the drawn
    turn while the true S-H length stays what it was without turning (the S-H midpoints lie
    on the axis the body turns about); the other streams do not change."""
    still = simulate("continuous", 3, max_duration_s=4.0)
    turning_cfg = replace(SimConfig(), keypoints=replace(KeypointSimConfig(), turn_sigma_deg=20.0))
    turning = simulate("continuous", 3, turning_cfg, max_duration_s=4.0)
    yaw = turning.yaw_rad - still.yaw_rad
    assert 5.0 < np.degrees(np.std(yaw)) < 35.0  # an AR(1) of sigma 20 deg over 4 s

    def lengths(run):  # type: ignore[no-untyped-def]
        kp = run.true_keypoints_xy
        width = np.linalg.norm(kp[:, 5] - kp[:, 6], axis=-1)
        sh = np.linalg.norm((kp[:, 5] + kp[:, 6]) / 2 - (kp[:, 11] + kp[:, 12]) / 2, axis=-1)
        return width, sh

    (w0, sh0), (w1, sh1) = lengths(still), lengths(turning)
    np.testing.assert_allclose(sh1, sh0, rtol=2e-3)  # perspective only: the midpoint moves
    # continuous faces the camera (yaw 0): the width scales by cos(turn), to perspective
    np.testing.assert_allclose(w1 / w0, np.cos(yaw), rtol=0.02)
    np.testing.assert_array_equal(turning.truth_m, still.truth_m)
    # The other streams draw what they drew: the lean, the keypoints' jitter and placement
    # around the true points, the reflection spikes
    np.testing.assert_array_equal(turning.lean_rad, still.lean_rad)
    # (the placement error scales with the S-H length in the image, which perspective moves
    # by under 0.2%: a few hundredths of a pixel)
    np.testing.assert_allclose(
        turning.keypoints_xy - turning.true_keypoints_xy,
        still.keypoints_xy - still.true_keypoints_xy,
        rtol=0,
        atol=0.05,
    )
    np.testing.assert_array_equal(turning.spike_id, still.spike_id)
