"""One Measurement per frame from keypoints and aligned depth; depth registration."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from cbgraph.camera import CameraIntrinsics
from cbgraph.frontend.config import DepthSamplingConfig, FrontendConfig, ShLineConfig
from cbgraph.frontend.errors import InputError
from cbgraph.frontend.measurement import (
    MeasurementBuilder,
    PersonObservation,
)
from cbgraph.frontend.monocular import MonocularConfig
from cbgraph.sources.registration import register_depth_to_color
from estimators.config import DepthNoiseConfig

K = CameraIntrinsics(640, 480, 500.0, 500.0, 320.0, 240.0)


def person(conf: float = 0.9, track_id: int | None = 3) -> PersonObservation:
    # shoulder midpoint (320, 150), hip midpoint (320, 250): sh_px = 100
    kp = np.zeros((17, 2))
    kp[5], kp[6], kp[11], kp[12] = (300, 150), (340, 150), (305, 250), (335, 250)
    c = np.full(17, conf)
    return PersonObservation((280.0, 100.0, 360.0, 400.0), 0.9, kp, c, track_id)


def test_full_measurement_hand_worked() -> None:
    b = MeasurementBuilder(FrontendConfig(), K, DepthNoiseConfig(kind="paper"))
    depth = np.full((480, 640), 2.5)
    m = b.build(1_000, person(), depth).measurement
    assert m.t_ns == 1_000 and m.track_id == 3
    assert m.edge_fraction == 0.5  # the line at x = 320 of 640 px
    assert m.sh_px == 100.0
    assert m.keypoint_m == pytest.approx(500 * 0.50 / 100)  # 2.5 m
    assert m.keypoint_sigma_m == pytest.approx(2.5 * math.hypot(0.06, 2.0 / 100))
    assert m.depth_m == 2.5 and m.depth_valid_count == 101
    # no spread: the sigma is the sensor model's, sqrt(0.018)
    assert m.depth_sigma_m == pytest.approx(math.sqrt(0.018))
    assert m.keypoint_confidence == pytest.approx(0.9)


def test_paper_settings_leave_sigmas_to_the_estimator() -> None:
    cfg = FrontendConfig(
        depth=DepthSamplingConfig(statistic="mean", sigma="none"),
        monocular=MonocularConfig(kind="paper", sigma="none"),
    )
    m = MeasurementBuilder(cfg, K).build(1, person(), np.full((480, 640), 2.5)).measurement
    assert m.depth_m == 2.5 and m.depth_sigma_m is None
    # sh_px = 100 is below eq. 1's range: no keypoint distance, the reason says why
    assert m.keypoint_m is None and m.keypoint_sigma_m is None


def test_out_of_range_reason_reaches_the_report() -> None:
    cfg = FrontendConfig(monocular=MonocularConfig(kind="paper"))
    b = MeasurementBuilder(cfg, K)
    r = b.build(1, person(), None)
    assert r.keypoint_reason == "S-H length 100.0 px is out of the paper model's range (> 179.4 px)"
    assert r.depth_reason == "no depth image"
    assert b.counters.keypoint_missing == 1 and b.counters.depth_missing == 1


def test_zero_confidence_keypoints_give_an_empty_measurement() -> None:
    b = MeasurementBuilder(FrontendConfig(), K)
    r = b.build(7, person(conf=0.0), np.full((480, 640), 2.0))
    m = r.measurement
    assert (m.keypoint_m, m.depth_m, m.sh_px, m.keypoint_confidence, m.track_id) == (
        None,
        None,
        None,
        0.0,
        3,
    )
    assert r.keypoint_reason == "no shoulder keypoint with confidence >= 0.5"
    assert b.counters.no_line == 1 and b.counters.line_missing_reasons == {"no_shoulders": 1}


def test_all_zero_depth_keeps_the_keypoint_half() -> None:
    b = MeasurementBuilder(FrontendConfig(), K)
    r = b.build(7, person(), np.zeros((480, 640)))
    assert r.measurement.keypoint_m == pytest.approx(2.5)
    assert r.measurement.depth_m is None and r.measurement.depth_valid_count == 0
    assert r.depth_reason == (
        "0 valid depth samples of 101 (fewer than min_valid 10; 101 zero, 0 out of range, 0 outside)"
    )


def test_a_torso_mostly_beyond_range_gives_no_depth_reading() -> None:
    # The line runs x = 320 from row 150 to 250 (101 samples); the sensor returns 0 (beyond
    # range) on all but its top 30 rows, which read a near reflection at 4 m.
    depth = np.zeros((480, 640))
    depth[150:180, 320] = 4.0
    on = MeasurementBuilder(FrontendConfig(depth=DepthSamplingConfig(min_valid_share=0.5)), K)
    r = on.build(7, person(), depth)
    assert r.measurement.depth_m is None and r.measurement.depth_valid_count == 30
    assert r.measurement.keypoint_m == pytest.approx(2.5)
    assert r.depth_reason == (
        "30 valid depth samples of 101 (under min_valid_share 0.5 of the 101 in the image; "
        "71 zero, 0 out of range, 0 outside)"
    )
    assert on.counters.depth_missing == 1
    # Off, the 30 near samples are the reading.
    off = MeasurementBuilder(FrontendConfig(), K).build(7, person(), depth)
    assert off.measurement.depth_m == pytest.approx(4.0)


def test_depth_of_another_size_is_refused() -> None:
    b = MeasurementBuilder(FrontendConfig(), K)
    with pytest.raises(
        InputError,
        match=(
            r"depth image is 320x240 px but the colour image is 640x480 px: give depth aligned to "
            r"colour, or register it with register_depth_to_color"
        ),
    ):
        b.build(1, person(), np.ones((240, 320)))


def test_partial_line_is_counted() -> None:
    p = person()
    p.keypoint_conf[12] = 0.0
    b = MeasurementBuilder(FrontendConfig(), K)
    m = b.build(1, p, np.full((480, 640), 3.0)).measurement
    assert m.depth_m == 3.0 and b.counters.partial_line == 1
    refuse = replace(FrontendConfig(), shline=ShLineConfig(on_partial="refuse"))
    m2 = MeasurementBuilder(refuse, K).build(1, p, np.full((480, 640), 3.0)).measurement
    assert m2.depth_m is None and m2.keypoint_m is None


def intrinsic(f: float, cx: float, cy: float) -> np.ndarray:
    return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])


def test_registration_identity_returns_the_image() -> None:
    rng = np.random.default_rng(2)
    depth = rng.uniform(1.0, 5.0, (48, 64))
    depth[rng.random(depth.shape) < 0.1] = 0.0
    Kd = intrinsic(50.0, 31.5, 23.5)
    out = register_depth_to_color(depth, Kd, Kd, np.eye(4), (48, 64))
    np.testing.assert_allclose(out, depth)


def test_registration_shifts_by_the_baseline() -> None:
    # a wall at 2 m; colour camera 5 cm to the right of depth (x_colour = x_depth - 0.05):
    # the wall moves by fx * B / Z = 500 * 0.05 / 2 = 12.5 px to the left
    depth = np.zeros((100, 200))
    depth[:, 100:150] = 2.0  # a vertical strip
    Kd = intrinsic(500.0, 99.5, 49.5)
    T = np.eye(4)
    T[0, 3] = -0.05
    out = register_depth_to_color(depth, Kd, Kd, T, (100, 200))
    cols = np.flatnonzero(out[50] > 0)
    # strip [99.5, 149.5] in pixel-edge coordinates shifts to [87, 137]: columns 87..136
    assert (cols.min(), cols.max()) == (87, 136)
    assert np.all(out[50, cols] == 2.0)


def test_registration_upsamples_without_holes() -> None:
    # depth at half the colour resolution: every colour pixel of a full wall gets depth
    depth = np.full((60, 80), 3.0)
    out = register_depth_to_color(
        depth, intrinsic(50.0, 39.5, 29.5), intrinsic(100.0, 79.5, 59.5), np.eye(4), (120, 160)
    )
    assert out.shape == (120, 160) and np.all(out == 3.0)


def test_registration_keeps_the_nearest() -> None:
    # two depth pixels landing on the same colour pixel (a coarser colour image)
    depth = np.array([[2.0, 1.0]])
    out = register_depth_to_color(
        depth, intrinsic(100.0, 0.5, 0.0), intrinsic(50.0, 0.0, 0.0), np.eye(4), (1, 1)
    )
    assert out[0, 0] == 1.0


def test_registration_checks_shapes() -> None:
    with pytest.raises(ValueError, match=r"color_T_depth must have shape \(4, 4\), got \(3, 4\)"):
        register_depth_to_color(np.ones((4, 4)), np.eye(3), np.eye(3), np.eye(4)[:3], (4, 4))


def test_the_frame_ego_velocity_travels_in_every_measurement() -> None:
    """The builder is the one place the drone's own velocity enters (it was patched in after
    the front end, in three places): with no person, no S-H line, or a full reading."""
    builder = MeasurementBuilder(FrontendConfig(), K)
    nobody = builder.build(1, None, None, ego_velocity_mps=-1.5).measurement
    assert nobody.ego_velocity_mps == -1.5 and not nobody.has_depth
    full = builder.build(2, person(), np.full((480, 640), 2.5), ego_velocity_mps=0.25)
    assert full.measurement.ego_velocity_mps == 0.25
    assert full.measurement.has_depth and full.measurement.has_keypoint
    no_line = builder.build(3, person(conf=0.0), None, ego_velocity_mps=2.0).measurement
    assert no_line.ego_velocity_mps == 2.0 and not no_line.has_keypoint
    assert builder.build(4, person(), None).measurement.ego_velocity_mps is None
