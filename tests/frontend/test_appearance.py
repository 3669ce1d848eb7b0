"""The body appearance descriptor: hand-worked histograms on painted images, and the real
people of bus.jpg, zidane.jpg and five_people told apart."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from cbgraph.frontend.appearance import (
    GREY_BINS,
    HUE_BINS,
    SAT_BINS,
    Appearance,
    appearance_distance,
    describe_body,
)

N_BINS = HUE_BINS * SAT_BINS + GREY_BINS


def painted(top_bgr: tuple[int, int, int], bottom_bgr: tuple[int, int, int]) -> np.ndarray:
    """A 100 x 40 'person': the upper 55% one colour, the rest another."""
    img = np.zeros((100, 40, 3), dtype=np.uint8)
    img[:55] = top_bgr
    img[55:] = bottom_bgr
    return img


def test_one_colour_falls_in_one_bin() -> None:
    red, blue = (0, 0, 255), (255, 0, 0)
    a = describe_body(painted(red, blue), (0, 0, 40, 100))
    # OpenCV HSV: pure red is hue 0, saturation 255 -> bin 0 * SAT_BINS + 3
    assert a.torso.shape == (N_BINS,) and a.torso[SAT_BINS - 1] == 1.0
    # pure blue: hue 120 -> bin 120 * 12 // 180 = 8
    assert a.legs[8 * SAT_BINS + SAT_BINS - 1] == 1.0


def test_grey_and_black_are_binned_by_value() -> None:
    black, white = (10, 10, 10), (240, 240, 240)
    a = describe_body(painted(black, white), (0, 0, 40, 100))
    grey0 = HUE_BINS * SAT_BINS
    assert a.torso[grey0] == 1.0  # value 10 -> the darkest grey bin
    assert a.legs[grey0 + GREY_BINS - 1] == 1.0  # value 240 -> the lightest


def test_hellinger_distance_hand_worked() -> None:
    p = np.zeros(N_BINS)
    q = np.zeros(N_BINS)
    p[0] = 1.0
    q[0], q[1] = 0.25, 0.75  # BC = sqrt(0.25) = 0.5 -> sqrt(1 - 0.5)
    a, b = Appearance(p, p), Appearance(q, np.zeros(0))
    assert appearance_distance(a, a) == 0.0
    assert appearance_distance(a, b) == pytest.approx(math.sqrt(0.5))  # legs missing in b
    assert appearance_distance(Appearance(np.zeros(0), p), b) is None  # no part in common
    other = np.zeros(N_BINS)
    other[5] = 1.0
    assert appearance_distance(a, Appearance(other, other)) == 1.0


def test_blend_moves_towards_the_other_and_keeps_unit_mass() -> None:
    p = np.zeros(N_BINS)
    q = np.zeros(N_BINS)
    p[0], q[1] = 1.0, 1.0
    mixed = Appearance(p, np.zeros(0)).blend(Appearance(q, q), 0.25)
    assert mixed.torso[0] == pytest.approx(0.75) and mixed.torso[1] == pytest.approx(0.25)
    assert mixed.legs[1] == 1.0  # missing on one side: the other's


def test_keypoints_pick_the_torso() -> None:
    img = painted((0, 0, 255), (255, 0, 0))
    img[10:30] = (0, 255, 0)  # green shoulders-to-hips band
    kp = np.zeros((17, 2))
    kp[[5, 6], :] = [[5, 10], [35, 10]]
    kp[[11, 12], :] = [[5, 30], [35, 30]]
    a = describe_body(img, (0, 0, 40, 100), kp, np.ones(17))
    green = 60 * HUE_BINS // 180 * SAT_BINS + SAT_BINS - 1
    assert a.torso[green] == 1.0
    # without keypoints the box's 20-55% band is used: green and red
    b = describe_body(img, (0, 0, 40, 100))
    assert 0 < b.torso[green] < 1


def test_too_small_a_box_has_no_descriptor() -> None:
    a = describe_body(np.zeros((50, 50, 3), dtype=np.uint8), (10, 10, 12, 14))
    assert a.torso.size == 0 and a.legs.size == 0


def _altered(image: np.ndarray, person) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The person's crop at 60% size, blurred and 10% darker (another frame of them)."""
    x0, y0, x1, y1 = (round(v) for v in person.box_xyxy_px)
    x0, y0 = max(0, x0), max(0, y0)
    crop = image[y0:y1, x0:x1]
    small = cv2.GaussianBlur(cv2.resize(crop, None, fx=0.6, fy=0.6), (0, 0), 1.0)
    small = np.clip(small.astype(np.float64) * 0.9, 0, 255).astype(np.uint8)
    return small, (person.keypoints_xy_px - (x0, y0)) * 0.6


def test_real_people_are_nearest_to_themselves(  # type: ignore[no-untyped-def]
    bus_image, bus_people, zidane_image, zidane_people, five_people, five_people_people
) -> None:
    people = [
        (img, p)
        for img, ps in (
            (bus_image, bus_people),
            (zidane_image, zidane_people),
            (five_people[0], five_people_people),
        )
        for p in ps
    ]
    assert len(people) >= 10
    refs = [
        describe_body(img, p.box_xyxy_px, p.keypoints_xy_px, p.keypoint_conf) for img, p in people
    ]
    for i, (img, p) in enumerate(people):
        small, kp = _altered(img, p)
        probe = describe_body(small, (0, 0, small.shape[1], small.shape[0]), kp, p.keypoint_conf)
        d = [appearance_distance(probe, r) for r in refs]
        assert all(v is not None for v in d)
        nearest = int(np.argmin(d))
        assert nearest == i, f"person {i}: nearest is {nearest}, distances {np.round(d, 3)}"
