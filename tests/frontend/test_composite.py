"""A real person cut from bus.jpg, scaled to known distances on a background with a
matching synthetic depth image: the monocular distance follows the known one and the depth
along the S-H line returns it."""

from __future__ import annotations

import itertools

import cv2
import numpy as np
import pytest

from cbgraph.camera import D435I_COLOR_1280x720
from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.measurement import MeasurementBuilder
from cbgraph.frontend.shline import ShLine, sh_line_from_keypoints

DISTANCES_M = (3.0, 4.0, 5.0, 6.0, 7.0)
L_M = 0.50  # the S-H length the composite person is given
BACKGROUND_M = 9.0


@pytest.fixture(scope="module")
def sweep(network, bus_image, bus_people):  # type: ignore[no-untyped-def]
    """(distance, observation of the largest person, depth image) per distance."""
    source = max(bus_people, key=lambda p: p.box_height_px)
    line = sh_line_from_keypoints(source.keypoints_xy_px, source.keypoint_conf, 0.5)
    assert isinstance(line, ShLine)
    x0, y0, x1, y1 = (round(v) for v in source.box_xyxy_px)
    crop = bus_image[y0:y1, x0:x1]
    K = D435I_COLOR_1280x720
    rng = np.random.default_rng(11)
    out = []
    for z in DISTANCES_M:
        # pinhole: the person's S-H line must be fx * L / z pixels long at distance z
        scale = K.fx_px * L_M / z / line.sh_px
        person = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        h, w = person.shape[:2]
        canvas = rng.integers(90, 140, size=(K.height_px, K.width_px, 3), dtype=np.uint8)
        canvas = cv2.GaussianBlur(canvas, (0, 0), 3)
        top, left = (K.height_px - h) // 2, (K.width_px - w) // 2
        canvas[top : top + h, left : left + w] = person
        # depth: the pasted rectangle at z, the rest a wall at 9 m; D435-like noise
        # sigma = z^2 * 0.08 / (645 * 0.05) and 5 % holes
        depth = np.full((K.height_px, K.width_px), BACKGROUND_M)
        depth[top : top + h, left : left + w] = z
        depth += rng.normal(0.0, 1.0, depth.shape) * depth**2 * 0.08 / (645 * 0.05)
        depth[rng.random(depth.shape) < 0.05] = 0.0
        people = network.detect(canvas)
        assert len(people) >= 1
        target = max(people, key=lambda p: p.box_height_px)
        out.append((z, target, depth))
    return out


def test_monocular_follows_the_known_distance(sweep) -> None:  # type: ignore[no-untyped-def]
    builder = MeasurementBuilder(FrontendConfig(), D435I_COLOR_1280x720)
    got = []
    for z, person, depth in sweep:
        m = builder.build(int(z * 1e9), person, depth).measurement
        assert m.keypoint_m is not None and m.sh_px is not None
        print(
            f"z {z:.1f} m: sh {m.sh_px:6.1f} px, pinhole {m.keypoint_m:.3f} m, depth {m.depth_m:.3f} m"
        )
        # the network's keypoints on the rescaled person: within 8 % of the known distance
        assert abs(m.keypoint_m - z) / z < 0.08
        got.append(m.keypoint_m)
    assert all(a < b for a, b in itertools.pairwise(got))


def test_depth_along_line_returns_the_distance(sweep) -> None:  # type: ignore[no-untyped-def]
    builder = MeasurementBuilder(FrontendConfig(), D435I_COLOR_1280x720)
    for z, person, depth in sweep:
        m = builder.build(int(z * 1e9), person, depth).measurement
        assert m.depth_m is not None and m.depth_sigma_m is not None
        # median of ~95 % valid samples with sigma z^2 * 0.0025: a few cm even at 7 m
        assert m.depth_m == pytest.approx(z, abs=0.06)
        assert abs(m.depth_m - z) < 3 * m.depth_sigma_m
        assert m.depth_valid_count > 0.85 * (round(m.sh_px or 0) + 1)
