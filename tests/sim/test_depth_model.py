"""The D435i depth model against its formulas: the Z^2 RMS law, the overshoot past 4 m, the
hole rate, the invalid left band and the edge error."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cbgraph.camera import D435I_COLOR_1280x720 as CAM
from cbgraph.sim.config import DepthSimConfig
from cbgraph.sim.depth import DepthFrameState, overshoot_m, render_depth, rms_m


def wall_state(
    z_m: float, *, frame: int = 0, common: float = 0.0, edge: float = 0.0
) -> DepthFrameState:
    """A torso so wide it fills the image: every pixel sees a plane at z_m."""
    return DepthFrameState(
        seed=11,
        frame=frame,
        mid_m=np.array([0.0, 0.0, z_m]),
        pitch_rad=0.0,
        shoulder_px=np.array([640.0, 0.0]),
        hip_px=np.array([640.0, 600.0]),
        half_width_px=5000.0,
        common=common,
        edge=edge,
        spike=None,
        bleed=0.0,
        background_m=9.0,
    )


def test_rms_law_hand_values() -> None:
    cfg = DepthSimConfig()
    # Z^2 * 0.08 / (645 * 0.050) = Z^2 * 0.0024806...: 2 m -> 9.92 mm, 4 m -> 39.7 mm,
    # 7 m -> 121.6 mm (DESIGN.md: about 10, 40 and 120 mm).
    np.testing.assert_allclose(
        rms_m(cfg, [2.0, 4.0, 7.0]), [0.0099225, 0.0396899, 0.1215504], rtol=1e-5
    )


def test_overshoot_hand_values() -> None:
    cfg = DepthSimConfig()
    # Calibrated default: 1.75 * u^2 with u = (Z - 4) / 5 past 4 m, i.e. 0.07 (Z - 4)^2:
    # 0 at 2 and 4 m, 0.07 at 5 m, 0.63 at 7 m, 1.75 at 9 m, 2.52 at 10 m.
    np.testing.assert_allclose(
        overshoot_m(cfg, [2.0, 4.0, 5.0, 7.0, 9.0, 10.0]), [0, 0, 0.07, 0.63, 1.75, 2.52]
    )


@pytest.mark.parametrize(
    ("shape", "b9", "c", "expected"),
    [
        # (e^(2 u) - 1) / (e^2 - 1) at u = 0.2, 0.6, 1: 0.07698, 0.36314, 1.
        ("exponential", 1.0, 2.0, [0.0, 0.0769792, 0.3631392, 1.0]),
        # u^3 * 4.5 (50% of 9 m at 9 m): 0.036, 0.972, 4.5.
        ("power", 4.5, 3.0, [0.0, 0.036, 0.972, 4.5]),
        # A slight undershoot: -0.2 u^2.
        ("quadratic", -0.2, 2.0, [0.0, -0.008, -0.072, -0.2]),
        ("none", 1.0, 2.0, [0.0, 0.0, 0.0, 0.0]),
    ],
)
def test_overshoot_shapes_hand_values(
    shape: str, b9: float, c: float, expected: list[float]
) -> None:
    cfg = DepthSimConfig(overshoot_shape=shape, overshoot_at_9m_m=b9, overshoot_curvature=c)  # type: ignore[arg-type]
    np.testing.assert_allclose(
        overshoot_m(cfg, [3.0, 5.0, 7.0, 9.0]), expected, rtol=1e-6, atol=1e-12
    )


@pytest.mark.parametrize("z_m", [2.0, 4.0, 7.0])
def test_pixel_error_std_and_bias_follow_the_formulas(z_m: float) -> None:
    cfg = DepthSimConfig(hole_rate=0.0, edge_hole_rate=0.0, edge_error_m=0.0)
    depth = render_depth(cfg, CAM, wall_state(z_m), slice(100, 600), slice(200, 1080))
    err = depth.ravel() - z_m
    n = err.size
    sigma = float(rms_m(cfg, z_m))
    # Sample std of n normals has relative standard error 1/sqrt(2n) (0.1% here); 1 mm
    # quantisation adds 0.29 mm in quadrature.
    expected_std = np.hypot(sigma, 0.001 / np.sqrt(12.0))
    assert np.std(err) == pytest.approx(expected_std, rel=5.0 / np.sqrt(2.0 * n) + 1e-3)
    assert np.mean(err) == pytest.approx(float(overshoot_m(cfg, z_m)), abs=4.0 * sigma / np.sqrt(n))


def test_common_mode_error_shifts_every_pixel_by_its_share_of_rms() -> None:
    cfg = DepthSimConfig(hole_rate=0.0, edge_hole_rate=0.0, edge_error_m=0.0, quantum_m=0.0)
    a = render_depth(cfg, CAM, wall_state(3.0, common=0.0), slice(200, 300), slice(400, 500))
    b = render_depth(cfg, CAM, wall_state(3.0, common=2.0), slice(200, 300), slice(400, 500))
    np.testing.assert_allclose(
        b - a, 2.0 * cfg.temporal_fraction * float(rms_m(cfg, 3.0)), rtol=1e-9
    )


def test_hole_rate() -> None:
    cfg = DepthSimConfig(hole_rate=0.04, edge_hole_rate=0.0)
    depth = render_depth(cfg, CAM, wall_state(3.0), slice(0, 720), slice(300, 980))
    n = depth.size
    rate = np.mean(depth == 0.0)
    assert rate == pytest.approx(0.04, abs=4.0 * np.sqrt(0.04 * 0.96 / n))


def test_invalid_left_band_is_fx_b_over_z_wide() -> None:
    cfg = DepthSimConfig(hole_rate=0.0, edge_hole_rate=0.0, edge_error_m=0.0)
    depth = render_depth(cfg, CAM, wall_state(2.0), slice(300, 310), slice(0, 60))
    # 919 px * 0.050 m / 2 m = 22.975 px: columns 0..22 read 0, column 23 on do not.
    assert np.all(depth[:, :23] == 0.0)
    assert np.all(depth[:, 23:] > 0.0)


def test_edge_error_ramps_to_the_image_border() -> None:
    cfg = DepthSimConfig(hole_rate=0.0, edge_hole_rate=0.0, quantum_m=0.0, left_band=False)
    base = render_depth(cfg, CAM, wall_state(3.0, edge=0.0), slice(300, 301), slice(None))
    bent = render_depth(cfg, CAM, wall_state(3.0, edge=1.0), slice(300, 301), slice(None))
    diff = (bent - base)[0]
    band = 0.08 * 1280  # 102.4 px, up to 0.2 m at the border (the calibrated defaults)
    assert np.all(diff[110:1170] == 0.0)
    # Column 1279 is 0.5 px from the border: ramp = (102.4 - 0.5) / 102.4.
    assert diff[1279] == pytest.approx(0.2 * (band - 0.5) / band)
    assert diff[0] == pytest.approx(0.2 * (band - 0.5) / band)
    assert diff[1200] == pytest.approx(0.2 * (band - (1280 - 0.5 - 1200)) / band)


def test_a_window_holds_exactly_the_full_image_pixels() -> None:
    cfg = DepthSimConfig()
    state = replace(
        wall_state(5.0, frame=7, common=0.3, edge=-1.2), spike=(0.2, 0.3, 1.4), bleed=0.3
    )
    full = render_depth(cfg, CAM, state)
    window = render_depth(cfg, CAM, state, slice(50, 333), slice(1000, 1280))
    np.testing.assert_array_equal(window, full[50:333, 1000:1280])


def test_out_of_range_reads_zero() -> None:
    cfg = DepthSimConfig(hole_rate=0.0, edge_hole_rate=0.0, max_range_m=5.0)
    depth = render_depth(cfg, CAM, wall_state(6.0), slice(300, 320), slice(600, 620))
    assert np.all(depth == 0.0)
