"""The D435i depth model: the RMS law, the overshoot past 4 m, and the aligned depth image.

`render_depth` draws any rectangular window of the aligned depth image of one frame; every
random number comes from `noise_field`, so a window holds exactly the pixels of the full image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.sim.config import DepthSimConfig
from cbgraph.sim.noise_field import pixel_normals, pixel_uniforms

__all__ = ["OVERSHOOT_REFERENCE_M", "DepthFrameState", "overshoot_m", "render_depth", "rms_m"]

# Random streams of one frame (see noise_field): normals use uniform streams 0 and 1.
_NOISE, _HOLE, _BLEED = 0, 4, 5


def rms_m(config: DepthSimConfig, z_m: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Per-pixel RMS error, metres: Z^2 * subpixel / (fx * B) (Intel's D4xx depth RMS)."""
    z = np.asarray(z_m, dtype=np.float64)
    return z * z * config.subpixel_px / (config.fx_px * config.baseline_m)


# The overshoot's shapes are pinned at this range: `overshoot_at_9m_m` is the bias there.
OVERSHOOT_REFERENCE_M = 9.0


def overshoot_m(config: DepthSimConfig, z_m: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Bias, metres: zero up to `overshoot_start_m`, then the config's shape (see
    `DepthSimConfig`), equal to `overshoot_at_9m_m` at 9 m."""
    z = np.asarray(z_m, dtype=np.float64)
    u = np.maximum(z - config.overshoot_start_m, 0.0) / (
        OVERSHOOT_REFERENCE_M - config.overshoot_start_m
    )
    b9, c = config.overshoot_at_9m_m, config.overshoot_curvature
    shape = config.overshoot_shape
    if shape == "none":
        return np.zeros_like(z)
    if shape == "quadratic":
        return b9 * u * u
    if shape == "exponential":
        return b9 * np.expm1(c * u) / math.expm1(c)
    return b9 * u**c


@dataclass(frozen=True)
class DepthFrameState:
    """What one frame's depth image depends on (all truth, no observation noise).

    Attributes:
        seed, frame: keys of the per-pixel random numbers.
        mid_m: (3,) S-H midpoint in the camera frame, metres.
        pitch_rad: torso tilt towards the camera (posture plus lean).
        shoulder_px, hip_px: (2,) true shoulder and hip midpoints in the image, pixels.
        half_width_px: half the torso's width in the image, pixels.
        common: this frame's common-mode error, in units of rms(Z).
        edge: this frame's edge error, in units of `edge_error_m`.
        spike: (offset, fraction, scale) of a reflection spike along the S-H line, or None.
        bleed: share of torso pixels that read the background (fast motion), 0 if none.
        background_m: depth of the background, metres (inf: nothing within range).
    """

    seed: int
    frame: int
    mid_m: NDArray[np.float64]
    pitch_rad: float
    shoulder_px: NDArray[np.float64]
    hip_px: NDArray[np.float64]
    half_width_px: float
    common: float
    edge: float
    spike: tuple[float, float, float] | None
    bleed: float
    background_m: float


# The torso silhouette runs past the S-H midpoints (neck above, pelvis below), as a share of
# the S-H line.
_NECK, _PELVIS = 0.15, 0.2


def render_depth(
    config: DepthSimConfig,
    camera: CameraIntrinsics,
    state: DepthFrameState,
    rows: slice = slice(None),
    cols: slice = slice(None),
) -> NDArray[np.float64]:
    """The aligned depth image (metres, 0 = no depth) of `state`, or its window rows x cols."""
    r0, r1, _ = rows.indices(camera.height_px)
    c0, c1, _ = cols.indices(camera.width_px)
    rr, cc = np.meshgrid(np.arange(r0, r1), np.arange(c0, c1), indexing="ij")
    rr_f = rr.astype(np.float64)
    cc_f = cc.astype(np.float64)

    # Which pixels see the torso: within half_width of the S-H segment (extended).
    p0 = state.shoulder_px
    axis = state.hip_px - p0
    length2 = max(float(axis @ axis), 1e-12)
    dx, dy = cc_f - p0[0], rr_f - p0[1]
    along = (dx * axis[0] + dy * axis[1]) / length2
    across = np.abs(dx * axis[1] - dy * axis[0]) / np.sqrt(length2)
    torso = (along >= -_NECK) & (along <= 1.0 + _PELVIS) & (across <= state.half_width_px)

    # Torso surface: the plane through the midpoint spanned by the camera x axis and the
    # tilted S-H axis (0, cos p, sin p); normal n = (0, -sin p, cos p). A ray t * (x~, y~, 1)
    # meets it at depth Z = t = (n . M) / (n . r).
    sp, cp = np.sin(state.pitch_rad), np.cos(state.pitch_rad)
    m = state.mid_m
    y_ray = (rr_f - camera.cy_px) / camera.fy_px
    n_dot_m = -sp * m[1] + cp * m[2]
    n_dot_r = np.maximum(-sp * y_ray + cp, 1e-6)
    truth = np.where(torso, n_dot_m / n_dot_r, state.background_m)

    w = camera.width_px
    noise = pixel_normals(state.seed, state.frame, _NOISE, rr, cc, w)
    finite = np.isfinite(truth)
    safe = np.where(finite, truth, 0.0)
    measured = (
        safe
        + overshoot_m(config, safe)
        + rms_m(config, safe) * (config.temporal_fraction * state.common + noise)
    )

    # Bad readings at the image edges: an error ramping from 0 at the band's inner border to
    # edge_error_m at the image border, and extra holes.
    band = config.edge_band_fraction * w
    ramp = np.zeros_like(cc_f)
    if band > 0:
        to_edge = np.minimum(cc_f + 0.5, w - 0.5 - cc_f)
        ramp = np.clip((band - to_edge) / band, 0.0, 1.0)
    measured += ramp * config.edge_error_m * state.edge

    if state.spike is not None:
        offset, fraction, scale = state.spike
        hit = torso & (along >= offset) & (along <= offset + fraction)
        measured = np.where(hit, safe * scale + rms_m(config, safe * scale) * noise, measured)
    if state.bleed > 0:
        bled = torso & (pixel_uniforms(state.seed, state.frame, _BLEED, rr, cc, w) < state.bleed)
        bg = state.background_m
        bg_reading = (
            bg + overshoot_m(config, bg) + rms_m(config, bg) * noise if np.isfinite(bg) else 0.0
        )
        measured = np.where(bled, bg_reading, measured)
        finite = np.where(bled, np.isfinite(bg), finite)

    hole_rate = config.hole_rate + config.edge_hole_rate * ramp
    hole = pixel_uniforms(state.seed, state.frame, _HOLE, rr, cc, w) < hole_rate
    if config.left_band:
        # The left imager sees a strip the right one does not: fx * B / Z pixels wide.
        with np.errstate(divide="ignore"):
            band_px = camera.fx_px * config.baseline_m / np.where(finite, safe, np.inf)
        hole |= cc_f < band_px
    bad = hole | ~finite | (measured < config.min_range_m) | (measured > config.max_range_m)
    measured = np.where(bad, 0.0, measured)
    if config.quantum_m > 0:
        measured = np.rint(measured / config.quantum_m) * config.quantum_m
    return measured
