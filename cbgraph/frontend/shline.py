"""The shoulder-hip (S-H) line and the depth sampled along it. Pure numpy.

COCO keypoints: 5/6 left/right shoulder, 11/12 left/right hip. The S-H line joins the
shoulder midpoint and the hip midpoint (the paper, Algorithm 1).

One side missing: with ``on_partial="same_side"`` (the default) a line from the visible
side's shoulder to the same side's hip is used and flagged ``partial=True``; for a torso that
is roughly a parallelogram the side line has the midpoint line's length and direction. A
shoulder of one side with the hip of the other (a diagonal, longer by the torso width) is
never used. With ``on_partial="refuse"`` any missing keypoint gives `ShLineMissing`.

A keypoint on the image border (given `image_shape`) counts as missing: ultralytics clips
keypoints of body parts outside the frame to the border (zidane.jpg's hips), and a line
ending there would be too short.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from estimators.config import DepthNoiseConfig
from estimators.noise import depth_sigma_m

if TYPE_CHECKING:
    from cbgraph.frontend.config import DepthSamplingConfig

__all__ = [
    "L_HIP",
    "L_SHOULDER",
    "R_HIP",
    "R_SHOULDER",
    "SH_KEYPOINTS",
    "DepthReading",
    "DepthSamples",
    "DepthStatistic",
    "OnPartial",
    "ShLine",
    "ShLineMissing",
    "depth_reading",
    "depth_sigma_from_samples",
    "sample_count",
    "sample_depth_along_line",
    "sh_line_from_keypoints",
    "split_surfaces",
]

L_SHOULDER, R_SHOULDER, L_HIP, R_HIP = 5, 6, 11, 12
SH_KEYPOINTS: tuple[int, int, int, int] = (L_SHOULDER, R_SHOULDER, L_HIP, R_HIP)
KEYPOINT_NAMES = {
    L_SHOULDER: "left shoulder",
    R_SHOULDER: "right shoulder",
    L_HIP: "left hip",
    R_HIP: "right hip",
}
OnPartial = Literal["same_side", "refuse"]
DepthStatistic = Literal["mean", "median", "trimmed_mean"]

# Shortest S-H line accepted, pixels: below this the keypoints coincide and no
# direction or length can be trusted.
MIN_SH_PX = 2.0


@dataclass(frozen=True, slots=True)
class ShLine:
    """An S-H line in image pixels (x right, y down).

    Attributes:
        shoulder_xy_px: shoulder midpoint (or the visible shoulder when `partial`).
        hip_xy_px: hip midpoint (or the same side's hip when `partial`).
        sh_px: line length, pixels.
        used: COCO indices of the keypoints that built the line.
        min_confidence: lowest confidence among `used`.
        partial: built from one side only (see the module docstring).
        shoulder_width_px: distance between the two shoulders, pixels, when both are
            visible (else None): an upright torso facing the camera is about 0.76 S-H
            lengths wide, and the width does not shorten when the torso tilts towards the
            camera while the S-H line does (lying down: 2 or more).
    """

    shoulder_xy_px: tuple[float, float]
    hip_xy_px: tuple[float, float]
    sh_px: float
    used: tuple[int, ...]
    min_confidence: float
    partial: bool = False
    shoulder_width_px: float | None = None


@dataclass(frozen=True, slots=True)
class ShLineMissing:
    """Why no S-H line was built. `reason` is a short code, `detail` says it in words.

    reason: `no_shoulders`, `no_hips`, `one_side_only`
    (a keypoint is missing and `on_partial="refuse"`), `no_side` (no side has both its
    shoulder and its hip), `degenerate` (the line is shorter than 2 px).
    """

    reason: str
    detail: str
    missing: tuple[int, ...] = ()


def sh_line_from_keypoints(
    keypoints_xy: NDArray[np.floating],
    confidences: NDArray[np.floating],
    min_confidence: float,
    *,
    on_partial: OnPartial = "same_side",
    image_shape: tuple[int, int] | None = None,
) -> ShLine | ShLineMissing:
    """The S-H line of one person.

    Args:
        keypoints_xy: (17, 2) COCO keypoints, pixels.
        confidences: (17,) keypoint confidences, 0..1.
        min_confidence: a keypoint counts as visible when its confidence is >= this and its
            coordinates are finite.
        on_partial: what to do when one shoulder or hip is missing (module docstring).
        image_shape: (H, W); keypoints within 1 px of the border count as missing.

    Raises:
        ValueError: arrays of the wrong shape.
    """
    kp = np.asarray(keypoints_xy, dtype=np.float64)
    conf = np.asarray(confidences, dtype=np.float64)
    if kp.shape != (17, 2):
        raise ValueError(f"keypoints_xy must have shape (17, 2), got {kp.shape}")
    if conf.shape != (17,):
        raise ValueError(f"confidences must have shape (17,), got {conf.shape}")
    visible = {
        i: bool(np.all(np.isfinite(kp[i])) and np.isfinite(conf[i]) and conf[i] >= min_confidence)
        for i in SH_KEYPOINTS
    }
    if image_shape is not None:
        h, w = image_shape
        for i in SH_KEYPOINTS:
            x, y = kp[i]
            if visible[i] and not (1.0 <= x <= w - 2.0 and 1.0 <= y <= h - 2.0):
                visible[i] = False
    missing = tuple(i for i in SH_KEYPOINTS if not visible[i])

    def names(idx: tuple[int, ...]) -> str:
        return ", ".join(KEYPOINT_NAMES[i] for i in idx)

    if not visible[L_SHOULDER] and not visible[R_SHOULDER]:
        return ShLineMissing(
            "no_shoulders", f"no shoulder keypoint with confidence >= {min_confidence}", missing
        )
    if not visible[L_HIP] and not visible[R_HIP]:
        return ShLineMissing(
            "no_hips", f"no hip keypoint with confidence >= {min_confidence}", missing
        )

    if not missing:
        shoulder = (kp[L_SHOULDER] + kp[R_SHOULDER]) / 2.0
        hip = (kp[L_HIP] + kp[R_HIP]) / 2.0
        used: tuple[int, ...] = SH_KEYPOINTS
        partial = False
    elif on_partial == "refuse":
        return ShLineMissing(
            "one_side_only", f"missing {names(missing)} and on_partial is 'refuse'", missing
        )
    else:
        sides = [
            (s, h)
            for s, h in ((L_SHOULDER, L_HIP), (R_SHOULDER, R_HIP))
            if visible[s] and visible[h]
        ]
        if not sides:
            return ShLineMissing(
                "no_side",
                f"missing {names(missing)}: no side has both its shoulder and its hip",
                missing,
            )
        # Both sides complete cannot happen here (something is missing), so one side.
        s, h = sides[0]
        shoulder, hip = kp[s], kp[h]
        used = (s, h)
        partial = True

    sh_px = float(math.hypot(*(hip - shoulder)))
    min_conf = float(min(conf[i] for i in used))
    width_px = (
        float(math.hypot(*(kp[L_SHOULDER] - kp[R_SHOULDER])))
        if visible[L_SHOULDER] and visible[R_SHOULDER]
        else None
    )
    if sh_px < MIN_SH_PX:
        return ShLineMissing(
            "degenerate", f"S-H line is {sh_px:.2f} px long (shorter than {MIN_SH_PX} px)", missing
        )
    return ShLine(
        shoulder_xy_px=(float(shoulder[0]), float(shoulder[1])),
        hip_xy_px=(float(hip[0]), float(hip[1])),
        sh_px=sh_px,
        used=used,
        min_confidence=min_conf,
        partial=partial,
        shoulder_width_px=width_px,
    )


@dataclass(frozen=True, slots=True)
class DepthSamples:
    """Depth samples along an S-H line.

    Attributes:
        values_m: (n_valid,) the valid samples, metres, in line order.
        n_total: samples taken (line points times band offsets).
        n_outside: samples that fell outside the image.
        n_zero: samples that were 0 (the sensor's "no depth").
        n_nonfinite: NaN or infinite samples.
        n_out_of_range: finite non-zero samples outside [min_m, max_m].
    """

    values_m: NDArray[np.float64]
    n_total: int
    n_outside: int
    n_zero: int
    n_nonfinite: int
    n_out_of_range: int

    @property
    def n_valid(self) -> int:
        return int(self.values_m.size)

    def mean(self) -> float | None:
        """The paper's statistic: the mean of the valid samples, metres (None if none)."""
        return float(np.mean(self.values_m)) if self.n_valid else None

    def median(self) -> float | None:
        return float(np.median(self.values_m)) if self.n_valid else None

    def trimmed_mean(self, trim_fraction: float = 0.1) -> float | None:
        """Mean after dropping `trim_fraction` of the samples at each end (0 <= f < 0.5)."""
        if not 0.0 <= trim_fraction < 0.5:
            raise ValueError(f"trim_fraction must be in [0, 0.5), got {trim_fraction}")
        n = self.n_valid
        if n == 0:
            return None
        k = math.floor(trim_fraction * n)
        ordered = np.sort(self.values_m)
        return float(np.mean(ordered[k : n - k]))

    def statistic(self, kind: DepthStatistic, trim_fraction: float = 0.1) -> float | None:
        """The named statistic, metres (None when there are no valid samples)."""
        if kind == "mean":
            return self.mean()
        if kind == "median":
            return self.median()
        if kind == "trimmed_mean":
            return self.trimmed_mean(trim_fraction)
        raise ValueError(f"unknown depth statistic {kind!r}; known: mean, median, trimmed_mean")


def sample_count(
    sh_px: float, samples: int | None, min_samples: int = 50, max_samples: int = 350
) -> int:
    """Points along the line: `samples` if given, else one per pixel of length clamped to
    the paper's 50-350."""
    if samples is not None:
        if samples < 2:
            raise ValueError(f"samples must be at least 2, got {samples}")
        return int(samples)
    return int(np.clip(round(sh_px) + 1, min_samples, max_samples))


def sample_depth_along_line(
    depth_m: NDArray[np.floating],
    line: ShLine,
    *,
    samples: int | None = None,
    band_px: int = 0,
    min_m: float = 0.1,
    max_m: float = 20.0,
    min_samples: int = 50,
    max_samples: int = 350,
) -> DepthSamples:
    """Sample an aligned depth image along the S-H line (nearest pixel).

    Args:
        depth_m: (H, W) depth aligned to the colour image, metres; 0 = no depth.
        line: the S-H line in the same pixel frame.
        samples: points along the line; None: one per pixel of length, clamped to
            [min_samples, max_samples] (the paper uses 50-350 pixels).
        band_px: also sample lines offset by 1..band_px pixels on both sides,
            perpendicular to the line (2 * band_px + 1 lines in all).
        min_m, max_m: valid depth range, metres; samples outside are invalid.
    """
    depth = np.asarray(depth_m)
    if depth.ndim != 2:
        raise ValueError(f"depth image must be 2-D (H, W), got shape {depth.shape}")
    if band_px < 0:
        raise ValueError(f"band_px must be >= 0, got {band_px}")
    n = sample_count(line.sh_px, samples, min_samples, max_samples)
    p0 = np.asarray(line.shoulder_xy_px, dtype=np.float64)
    p1 = np.asarray(line.hip_xy_px, dtype=np.float64)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = p0 + t * (p1 - p0)  # (n, 2)
    if band_px:
        direction = (p1 - p0) / max(line.sh_px, 1e-9)
        normal = np.array([-direction[1], direction[0]])
        offsets = np.arange(-band_px, band_px + 1, dtype=np.float64)
        pts = (pts[None, :, :] + offsets[:, None, None] * normal).reshape(-1, 2)
    cols = np.rint(pts[:, 0]).astype(np.int64)
    rows = np.rint(pts[:, 1]).astype(np.int64)
    h, w = depth.shape
    inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    vals = depth[rows[inside], cols[inside]].astype(np.float64)
    finite = np.isfinite(vals)
    zero = finite & (vals == 0.0)
    in_range = finite & (vals >= min_m) & (vals <= max_m)
    return DepthSamples(
        values_m=vals[in_range],
        n_total=int(pts.shape[0]),
        n_outside=int(np.count_nonzero(~inside)),
        n_zero=int(np.count_nonzero(zero)),
        n_nonfinite=int(np.count_nonzero(~finite)),
        n_out_of_range=int(np.count_nonzero(finite & ~zero & ~in_range)),
    )


def depth_sigma_from_samples(
    samples: DepthSamples,
    value_m: float,
    kind: DepthStatistic,
    noise: DepthNoiseConfig,
    *,
    mixture: bool = False,
) -> float:
    """Standard deviation of the per-frame depth statistic, metres.

    sigma^2 = sensor^2 + c^2 * spread^2 / n: the sensor term (`estimators.noise.depth_sigma_m`)
    stands for the spatially correlated error that does not average out along one line
    (RealSense noise is wavy); the second is the statistic's standard error from the
    samples' own spread (a line that crosses the background or a hole spreads wide). For the
    median and trimmed mean the spread is the MAD scaled to a Gaussian sigma (1.4826 MAD),
    and c = 1.2533 for the median (its asymptotic efficiency), 1 otherwise.

    With `mixture` (`depth.sigma: mixture`): a line partly on something else (a
    reflection, the background, an arm) has a second cluster of samples, and the truth may
    be that cluster rather than the statistic's. The samples farther than 3 sensor sigmas
    from the statistic (share q, mean squared distance g^2) add the mixture's variance
    q g^2 = mean over all samples of dev^2 [|dev| > 3 sensor]. A clean line adds about
    0.03 sensor^2.
    """
    sensor = depth_sigma_m(noise, value_m, None)
    n = samples.n_valid
    if n < 2:
        return sensor
    v = samples.values_m
    if kind == "mean":
        spread, c = float(np.std(v, ddof=1)), 1.0
    else:
        spread = 1.4826 * float(np.median(np.abs(v - np.median(v))))
        c = 1.2533 if kind == "median" else 1.0
    variance = sensor**2 + (c * spread) ** 2 / n
    if mixture:
        dev = v - value_m
        variance += float(np.mean(np.where(np.abs(dev) > 3.0 * sensor, dev * dev, 0.0)))
    return float(math.sqrt(variance))


def split_surfaces(
    samples: DepthSamples, sensor_sigma_m: float, gap_sigma: float, min_share: float
) -> tuple[DepthSamples, DepthSamples] | None:
    """The samples split into two surfaces (larger part first), or None for one surface.

    A line partly on something else (a reflection, the background through a gap, an arm)
    reads two clusters of depth. They are split at the widest gap between consecutive
    sorted samples when that gap exceeds `gap_sigma` sensor sigmas (`sensor_sigma_m`, the
    per-frame sensor term at the line's depth) and each side holds at least `min_share` of
    the samples. The larger part is first, so ties go to the nearer surface.
    """
    v = samples.values_m
    n = v.size
    if n < 4 or not 0.0 < min_share <= 0.5:
        return None
    order = np.sort(v)
    lo = max(1, math.ceil(min_share * n))  # the first index of the upper part may be lo..n-lo
    if lo > n - lo:
        return None
    gaps = np.diff(order)[lo - 1 : n - lo]  # gap before index lo..n-lo
    i = int(np.argmax(gaps))
    if gaps[i] <= gap_sigma * sensor_sigma_m:
        return None
    cut = order[lo - 1 + i]  # the largest value of the lower part
    near, far = v[v <= cut], v[v > cut]
    first, second = (near, far) if near.size >= far.size else (far, near)
    return (
        dataclasses.replace(samples, values_m=first),
        dataclasses.replace(samples, values_m=second),
    )


def edge_fraction(line: ShLine, width_px: int) -> float:
    """`Measurement.edge_fraction` of `line` in an image `width_px` wide: its midpoint's
    distance from the nearer side, a share of the width (0..0.5; 0 beyond a side)."""
    x = 0.5 * (line.shoulder_xy_px[0] + line.hip_xy_px[0])
    return float(min(max(min(x, width_px - x) / width_px, 0.0), 0.5))


@dataclass(frozen=True, slots=True)
class DepthReading:
    """One frame's depth reading, metres: the configured statistic and its sigma (None:
    the estimator's noise model decides), and with `second_surface` on and a line that
    crosses two surfaces, the smaller surface's reading (`alt_m`, `alt_sigma_m`); the
    estimator picks whichever its depth history vouches for (`estimators.base`)."""

    depth_m: float
    sigma_m: float | None
    alt_m: float | None = None
    alt_sigma_m: float | None = None


def unreadable(samples: DepthSamples, config: DepthSamplingConfig) -> str | None:
    """Why `samples` give no depth reading under the `frontend.depth` config, or None.

    Fewer than `min_valid` valid samples, or fewer than `min_valid_share` of the samples
    inside the image: the sensor returns 0 beyond its range as in a hole, so when most of
    the line has no depth the valid samples are a censored minority (the near tail, a
    reflection) whose median is not the line's."""
    if samples.n_valid < config.min_valid:
        return f"fewer than min_valid {config.min_valid}"
    seen = samples.n_total - samples.n_outside
    if samples.n_valid < config.min_valid_share * seen:
        return f"under min_valid_share {config.min_valid_share:g} of the {seen} in the image"
    return None


def depth_reading(
    samples: DepthSamples, config: DepthSamplingConfig, noise: DepthNoiseConfig
) -> DepthReading | None:
    """The depth reading of `samples` under the `frontend.depth` config (None when
    `unreadable` says why). With `second_surface` and two surfaces found
    (`split_surfaces`) the reading is the larger surface's statistic and sigma, the smaller
    one's the alternative; otherwise the statistic over every sample."""
    if unreadable(samples, config) is not None:
        return None
    value = samples.statistic(config.statistic, config.trim_fraction)
    if value is None:
        return None
    parts = None
    if config.second_surface:
        sensor = depth_sigma_m(noise, value, None)
        parts = split_surfaces(samples, sensor, config.surface_gap_sigma, config.surface_min_share)

    def sigma_of(part: DepthSamples, at_m: float) -> float | None:
        if config.sigma == "none":
            return None
        return depth_sigma_from_samples(
            part, at_m, config.statistic, noise, mixture=config.sigma == "mixture"
        )

    if parts is None:
        return DepthReading(value, sigma_of(samples, value))
    first, second = parts
    v1 = first.statistic(config.statistic, config.trim_fraction)
    v2 = second.statistic(config.statistic, config.trim_fraction)
    assert v1 is not None and v2 is not None
    return DepthReading(v1, sigma_of(first, v1), v2, sigma_of(second, v2))
