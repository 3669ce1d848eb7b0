"""S-H line from keypoints, depth sampled along it, its statistics and sigma."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbgraph.frontend.config import DepthSamplingConfig
from cbgraph.frontend.shline import (
    DepthReading,
    DepthSamples,
    ShLine,
    ShLineMissing,
    depth_reading,
    depth_sigma_from_samples,
    edge_fraction,
    sample_count,
    sample_depth_along_line,
    sh_line_from_keypoints,
    split_surfaces,
    unreadable,
)
from estimators.config import DepthNoiseConfig


def person(conf: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """Shoulders at (100,100), (140,100); hips at (110,200), (130,200)."""
    kp = np.zeros((17, 2))
    kp[5], kp[6], kp[11], kp[12] = (100, 100), (140, 100), (110, 200), (130, 200)
    c = np.zeros(17)
    c[[5, 6, 11, 12]] = conf
    return kp, c


def test_full_line_joins_the_midpoints() -> None:
    kp, c = person()
    c[12] = 0.7
    line = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(line, ShLine)
    # shoulder midpoint (120, 100), hip midpoint (120, 200): 100 px apart
    assert line.shoulder_xy_px == (120.0, 100.0)
    assert line.hip_xy_px == (120.0, 200.0)
    assert line.sh_px == 100.0
    assert line.used == (5, 6, 11, 12)
    assert line.min_confidence == 0.7
    assert not line.partial
    assert line.shoulder_width_px == 40.0  # (100, 100) to (140, 100)


def test_shoulder_width_needs_both_shoulders() -> None:
    kp, c = person()
    c[11] = 0.1  # one hip missing: a partial line, both shoulders still seen
    line = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(line, ShLine) and line.partial and line.shoulder_width_px == 40.0
    kp, c = person()
    c[6] = 0.1  # right shoulder missing: no width
    line = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(line, ShLine) and line.shoulder_width_px is None


def test_one_hip_missing_uses_the_visible_side_flagged_partial() -> None:
    kp, c = person()
    c[12] = 0.1  # right hip below threshold
    line = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(line, ShLine)
    assert line.partial
    assert line.used == (5, 11)  # left shoulder (100,100) to left hip (110,200)
    assert line.sh_px == pytest.approx(math.hypot(10, 100))


def test_one_hip_missing_refused_when_configured() -> None:
    kp, c = person()
    c[12] = 0.1
    miss = sh_line_from_keypoints(kp, c, 0.5, on_partial="refuse")
    assert isinstance(miss, ShLineMissing)
    assert miss.reason == "one_side_only"
    assert miss.detail == "missing right hip and on_partial is 'refuse'"
    assert miss.missing == (12,)


def test_diagonal_is_never_used() -> None:
    kp, c = person()
    c[6] = 0.0  # right shoulder
    c[11] = 0.0  # left hip: left shoulder + right hip remain, a diagonal
    miss = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(miss, ShLineMissing)
    assert miss.reason == "no_side"
    assert (
        miss.detail == "missing right shoulder, left hip: no side has both its shoulder and its hip"
    )


@pytest.mark.parametrize(
    ("zero", "reason"),
    [((5, 6), "no_shoulders"), ((11, 12), "no_hips"), ((5, 6, 11, 12), "no_shoulders")],
)
def test_missing_pairs(zero: tuple[int, ...], reason: str) -> None:
    kp, c = person()
    c[list(zero)] = 0.0
    miss = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(miss, ShLineMissing)
    assert miss.reason == reason


def test_zero_confidence_keypoints_give_no_line() -> None:
    kp, _ = person()
    miss = sh_line_from_keypoints(kp, np.zeros(17), 0.5)
    assert isinstance(miss, ShLineMissing)
    assert miss.detail == "no shoulder keypoint with confidence >= 0.5"


def test_nan_coordinates_count_as_missing() -> None:
    kp, c = person()
    kp[6] = np.nan
    line = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(line, ShLine) and line.partial and line.used == (5, 11)


def test_degenerate_line() -> None:
    kp, c = person()
    kp[[5, 6, 11, 12]] = (50.0, 50.0)
    miss = sh_line_from_keypoints(kp, c, 0.5)
    assert isinstance(miss, ShLineMissing)
    assert miss.reason == "degenerate"


def test_bad_shapes() -> None:
    with pytest.raises(ValueError, match=r"keypoints_xy must have shape \(17, 2\), got \(16, 2\)"):
        sh_line_from_keypoints(np.zeros((16, 2)), np.zeros(17), 0.5)
    with pytest.raises(ValueError, match=r"confidences must have shape \(17,\), got \(17, 1\)"):
        sh_line_from_keypoints(np.zeros((17, 2)), np.zeros((17, 1)), 0.5)


def horizontal(x0: float, x1: float, y: float) -> ShLine:
    return ShLine((x0, y), (x1, y), abs(x1 - x0), (5, 6, 11, 12), 1.0)


def test_sample_count_rule() -> None:
    assert sample_count(100.0, None) == 101  # one per pixel, both ends
    assert sample_count(10.0, None) == 50  # the paper's minimum
    assert sample_count(1000.0, None) == 350  # the paper's maximum
    assert sample_count(1000.0, 60) == 60
    with pytest.raises(ValueError, match="samples must be at least 2, got 1"):
        sample_count(10.0, 1)


def test_samples_on_a_ramp_hand_worked() -> None:
    # depth = 1 + 0.01 * column; line from column 10 to 109 at row 5, 100 samples:
    # one per column, values 1.10 .. 2.09, mean (1.10 + 2.09) / 2 = 1.595
    cols = np.arange(200)
    depth = np.tile(1.0 + 0.01 * cols, (20, 1))
    s = sample_depth_along_line(depth, horizontal(10, 109, 5), samples=100)
    assert s.n_valid == 100 and s.n_total == 100
    np.testing.assert_allclose(s.values_m, 1.0 + 0.01 * np.arange(10, 110))
    assert s.mean() == pytest.approx(1.595)
    assert s.median() == pytest.approx(1.595)


def test_invalid_samples_are_counted() -> None:
    depth = np.full((20, 200), 2.0)
    depth[5, 10:20] = 0.0  # holes
    depth[5, 20:25] = np.nan
    depth[5, 25:28] = 30.0  # beyond max_m
    # line from column 10 to 209: columns 200..209 are outside the image
    s = sample_depth_along_line(depth, horizontal(10, 209, 5), samples=200, max_m=10.0)
    assert (s.n_total, s.n_zero, s.n_nonfinite, s.n_out_of_range, s.n_outside) == (
        200,
        10,
        5,
        3,
        10,
    )
    assert s.n_valid == 200 - 10 - 5 - 3 - 10
    assert np.all(s.values_m == 2.0)


def test_all_zero_depth_gives_no_statistic() -> None:
    s = sample_depth_along_line(np.zeros((50, 50)), horizontal(5, 40, 10))
    assert s.n_valid == 0 and s.n_zero == s.n_total == 50
    assert s.mean() is None and s.median() is None and s.trimmed_mean() is None


def test_band_samples_parallel_lines() -> None:
    # vertical line at column 10; band 1 also samples columns 9 and 11
    depth = np.tile(np.arange(30, dtype=float), (40, 1)) * 0.1 + 1.0
    line = ShLine((10.0, 5.0), (10.0, 34.0), 29.0, (5, 6, 11, 12), 1.0)
    s = sample_depth_along_line(depth, line, samples=30, band_px=1)
    assert s.n_total == 90
    assert sorted(set(np.round(s.values_m, 6))) == [1.9, 2.0, 2.1]


def test_depth_must_be_2d() -> None:
    with pytest.raises(
        ValueError, match=r"depth image must be 2-D \(H, W\), got shape \(4, 4, 3\)"
    ):
        sample_depth_along_line(np.zeros((4, 4, 3)), horizontal(0, 3, 1))


def samples_of(values: list[float]) -> DepthSamples:
    return DepthSamples(np.array(values, dtype=float), len(values), 0, 0, 0, 0)


def test_statistics_hand_worked() -> None:
    s = samples_of([1.0, 2.0, 3.0, 4.0, 100.0])
    assert s.mean() == pytest.approx(22.0)
    assert s.median() == 3.0
    assert s.trimmed_mean(0.2) == pytest.approx(3.0)  # drops 1.0 and 100.0
    assert s.statistic("trimmed_mean", 0.2) == pytest.approx(3.0)
    with pytest.raises(ValueError, match=r"trim_fraction must be in \[0, 0.5\), got 0.5"):
        s.trimmed_mean(0.5)


def test_sigma_combines_sensor_and_spread() -> None:
    noise = DepthNoiseConfig(kind="paper")  # sensor sigma sqrt(0.018)
    s = samples_of([1.0, 2.0, 3.0])
    # mean: sample std (ddof 1) = 1, n = 3: sigma^2 = 0.018 + 1/3
    assert depth_sigma_from_samples(s, 2.0, "mean", noise) == pytest.approx(
        math.sqrt(0.018 + 1 / 3)
    )
    # median: MAD = 1, spread = 1.4826; c = 1.2533: sigma^2 = 0.018 + (1.2533*1.4826)^2 / 3
    expected = math.sqrt(0.018 + (1.2533 * 1.4826) ** 2 / 3)
    assert depth_sigma_from_samples(s, 2.0, "median", noise) == pytest.approx(expected)
    # d435i sensor model at 2 m: 4 * 0.08 / (645 * 0.05) + 0.02, no spread
    d435 = DepthNoiseConfig(kind="d435i")
    flat = samples_of([2.0] * 10)
    assert depth_sigma_from_samples(flat, 2.0, "mean", d435) == pytest.approx(
        4 * 0.08 / (645 * 0.05) + 0.02
    )


def test_mixture_sigma_counts_a_second_cluster() -> None:
    d435 = DepthNoiseConfig(kind="d435i")
    sensor = 4 * 0.08 / (645 * 0.05) + 0.02  # at 2 m
    # 7 samples at 2 m, 3 on a reflection at 2.6 m: the median is 2 m; q = 0.3, g = 0.6
    s = samples_of([2.0] * 7 + [2.6] * 3)
    plain = depth_sigma_from_samples(s, 2.0, "median", d435)
    mixed = depth_sigma_from_samples(s, 2.0, "median", d435, mixture=True)
    assert mixed == pytest.approx(math.sqrt(plain**2 + 0.3 * 0.6**2))
    # within 3 sensor sigmas nothing is added
    near = samples_of([2.0] * 7 + [2.0 + 2.9 * sensor] * 3)
    assert depth_sigma_from_samples(near, 2.0, "median", d435, mixture=True) == pytest.approx(
        depth_sigma_from_samples(near, 2.0, "median", d435)
    )


def test_split_surfaces_hand_worked() -> None:
    # 6 samples near 3.0 m and 4 on a reflection near 3.6 m: the widest gap, 3.02 -> 3.58,
    # is 0.56 m > 4 x 0.1 m, and each side holds >= 20%: the larger part comes first.
    s = samples_of([3.58, 3.0, 3.01, 3.6, 2.99, 3.02, 3.61, 3.0, 3.62, 2.98])
    parts = split_surfaces(s, 0.1, gap_sigma=4.0, min_share=0.2)
    assert parts is not None
    first, second = parts
    assert sorted(first.values_m) == [2.98, 2.99, 3.0, 3.0, 3.01, 3.02]
    assert sorted(second.values_m) == [3.58, 3.6, 3.61, 3.62]
    assert first.n_total == s.n_total  # the counts of the whole line stay
    # A gap of 0.56 m is not wider than 4 x 0.15 m: one surface.
    assert split_surfaces(s, 0.15, gap_sigma=4.0, min_share=0.2) is None
    # The reflection on the larger part: it comes first.
    t = samples_of([3.0] * 4 + [3.6] * 6)
    parts = split_surfaces(t, 0.1, gap_sigma=4.0, min_share=0.2)
    assert parts is not None and list(parts[0].values_m) == [3.6] * 6
    # A gap that leaves fewer than min_share of the samples on one side is no surface: one
    # far sample of ten (10% < 20%), the gap between the others is 0.
    u = samples_of([3.0] * 9 + [5.0])
    assert split_surfaces(u, 0.1, gap_sigma=4.0, min_share=0.2) is None
    assert split_surfaces(u, 0.1, gap_sigma=4.0, min_share=0.1) is not None
    # Equal parts: the nearer one first.
    v = samples_of([3.0] * 5 + [4.0] * 5)
    parts = split_surfaces(v, 0.1, gap_sigma=4.0, min_share=0.5)
    assert parts is not None and list(parts[0].values_m) == [3.0] * 5


@settings(max_examples=60, deadline=None)
@given(
    center=st.floats(0.5, 9.0),
    n=st.integers(50, 350),
    seed=st.integers(0, 10_000),
)
def test_one_gaussian_surface_is_never_split(center: float, n: int, seed: int) -> None:
    """The samples of one surface with the sensor's noise (sigma at that depth) never
    split at 4 sigmas: within the middle 60% of a Gaussian no gap comes near that."""
    d435 = DepthNoiseConfig(kind="d435i")
    sigma = center * center * 0.08 / (645 * 0.05) + 0.02
    values = center + sigma * np.random.default_rng(seed).standard_normal(n)
    assert split_surfaces(samples_of(list(values)), sigma, 4.0, 0.2) is None
    reading = depth_reading(
        samples_of(list(values)), DepthSamplingConfig(second_surface=True), d435
    )
    assert reading is not None and reading.alt_m is None


def test_depth_reading_of_two_surfaces() -> None:
    d435 = DepthNoiseConfig(kind="d435i")
    # 6 samples at 2.0 m, 4 at 2.6 m (the d435i sensor sigma at 2 m is 0.0299 m).
    s = samples_of([2.0] * 6 + [2.6] * 4)
    off = depth_reading(s, DepthSamplingConfig(), d435)
    # Without second_surface: the median of all, its sigma from every sample.
    assert off == DepthReading(2.0, depth_sigma_from_samples(s, 2.0, "median", d435))
    on = depth_reading(s, DepthSamplingConfig(second_surface=True), d435)
    near, far = samples_of([2.0] * 6), samples_of([2.6] * 4)
    assert on == DepthReading(
        2.0,
        depth_sigma_from_samples(near, 2.0, "median", d435),
        2.6,
        depth_sigma_from_samples(far, 2.6, "median", d435),
    )
    # Each part's sigma is its own: no spread, the sensor term at its depth.
    assert on.sigma_m == pytest.approx(4 * 0.08 / (645 * 0.05) + 0.02)
    # The reflection on most of the line: the median of all (2.6) is the reflection's and
    # so is the reading; the person's surface is the alternative.
    t = samples_of([2.0] * 4 + [2.6] * 6)
    on = depth_reading(t, DepthSamplingConfig(second_surface=True), d435)
    assert on is not None and (on.depth_m, on.alt_m) == (2.6, 2.0)
    # sigma: none leaves both sigmas to the estimator; too few samples give no reading.
    cfg = DepthSamplingConfig(second_surface=True, sigma="none")
    assert depth_reading(t, cfg, d435) == DepthReading(2.6, None, 2.0, None)
    few = DepthSamplingConfig(second_surface=True, min_valid=11)
    assert depth_reading(t, few, d435) is None


def test_edge_fraction_is_the_midpoints_share_of_the_width_from_the_nearer_side() -> None:
    # Midpoint x = (100 + 120) / 2 = 110 in a 640 px image: 110 / 640 from the left; at
    # 600 px, 40 / 640 from the right; the centre 0.5; beyond a side 0.
    def line(x0: float, x1: float) -> ShLine:
        return ShLine((x0, 50.0), (x1, 150.0), 100.0, (5, 6, 11, 12), 0.9)

    assert edge_fraction(line(100, 120), 640) == pytest.approx(110 / 640)
    assert edge_fraction(line(590, 610), 640) == pytest.approx(40 / 640)
    assert edge_fraction(line(320, 320), 640) == 0.5
    assert edge_fraction(line(-30, -10), 640) == 0.0


def test_a_line_mostly_without_depth_is_unreadable() -> None:
    # 12 valid of 30 samples, 10 of them outside the image: 12 of the 20 inside (60%).
    s = DepthSamples(np.full(12, 5.0), 30, 10, 8, 0, 0)
    half = DepthSamplingConfig(min_valid_share=0.5)
    assert unreadable(s, half) is None
    assert depth_reading(s, half, DepthNoiseConfig(kind="d435i")) is not None
    most = DepthSamplingConfig(min_valid_share=0.61)
    assert unreadable(s, most) == "under min_valid_share 0.61 of the 20 in the image"
    assert depth_reading(s, most, DepthNoiseConfig(kind="d435i")) is None
    # Off (the code's default): a censored minority still reads; min_valid is checked first.
    assert unreadable(s, DepthSamplingConfig()) is None
    assert unreadable(s, DepthSamplingConfig(min_valid=13, min_valid_share=0.9)) == (
        "fewer than min_valid 13"
    )
    # Every sample outside the image and none valid: min_valid speaks, never a division.
    assert unreadable(DepthSamples(np.empty(0), 5, 5, 0, 0, 0), half) == "fewer than min_valid 10"


@settings(max_examples=60, deadline=None)
@given(
    x0=st.floats(-20, 120),
    y0=st.floats(-20, 100),
    x1=st.floats(-20, 120),
    y1=st.floats(-20, 100),
    band=st.integers(0, 3),
    value=st.floats(0.3, 9.0),
)
def test_counts_partition_and_constant_depth_returned(
    x0: float, y0: float, x1: float, y1: float, band: int, value: float
) -> None:
    length = math.hypot(x1 - x0, y1 - y0)
    if length < 2:
        return
    line = ShLine((x0, y0), (x1, y1), length, (5, 6, 11, 12), 1.0)
    s = sample_depth_along_line(np.full((80, 100), value), line, band_px=band)
    assert s.n_valid + s.n_outside + s.n_zero + s.n_nonfinite + s.n_out_of_range == s.n_total
    assert s.n_total == sample_count(length, None) * (2 * band + 1)
    assert np.all(s.values_m == value)


def test_keypoints_on_the_image_border_count_as_missing() -> None:
    kp, c = person()
    kp[12] = (130.0, 479.0)  # right hip clipped to the bottom row of a 480-row image
    line = sh_line_from_keypoints(kp, c, 0.5, image_shape=(480, 640))
    assert isinstance(line, ShLine) and line.partial and line.used == (5, 11)
    kp[11] = (110.0, 479.5)
    miss = sh_line_from_keypoints(kp, c, 0.5, image_shape=(480, 640))
    assert isinstance(miss, ShLineMissing) and miss.reason == "no_hips"
    # without the image shape the border is not checked
    assert isinstance(sh_line_from_keypoints(kp, c, 0.5), ShLine)
