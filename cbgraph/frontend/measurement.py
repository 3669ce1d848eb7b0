"""From one person's keypoints and the aligned depth image to an `estimators.Measurement`.

One `Measurement` per frame whatever happened: with no person both halves are None, with
no S-H line both are None too, and each missing half has its reason in the `FrameReport`
and a count in `FrontendCounters`. Pure numpy.

Depth must be aligned to colour pixel for pixel: a source delivers it so
(`cbgraph.sources.registration.register_depth_to_color` aligns depth taken by another
camera); depth of another size than colour is an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.monocular import MonocularEstimate, MonocularModel, build_model
from cbgraph.frontend.shline import (
    DepthSamples,
    ShLine,
    ShLineMissing,
    depth_reading,
    edge_fraction,
    sample_depth_along_line,
    sh_line_from_keypoints,
    unreadable,
)
from estimators.config import DepthNoiseConfig
from estimators.records import Measurement

__all__ = [
    "FrameReport",
    "FrontendCounters",
    "MeasurementBuilder",
    "PersonAnalysis",
    "PersonObservation",
    "check_depth_matches",
]


@dataclass(frozen=True)
class PersonObservation:
    """One person as the pose network saw them.

    box_xyxy_px: (x0, y0, x1, y1) box, pixels. score: detection confidence.
    keypoints_xy_px: (17, 2) COCO keypoints, pixels. keypoint_conf: (17,) confidences.
    track_id: the tracker's id, None when untracked.
    """

    box_xyxy_px: tuple[float, float, float, float]
    score: float
    keypoints_xy_px: NDArray[np.float64]
    keypoint_conf: NDArray[np.float64]
    track_id: int | None = None

    @property
    def box_height_px(self) -> float:
        return self.box_xyxy_px[3] - self.box_xyxy_px[1]

    @property
    def box_center_px(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.box_xyxy_px
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)


@dataclass(frozen=True)
class PersonAnalysis:
    """Everything the front end computed for one person (`cbgraph frame` prints it).

    line / line_missing: the S-H line or why there is none.
    samples: depth samples along the line (None without a line or depth image).
    depth_m, depth_sigma_m: the configured statistic and its sigma, or None with
        `depth_reason` saying why.
    monocular: the configured model's estimate; `all_monocular`: every model's.
    depth_alt_m, depth_alt_sigma_m: a second surface's reading (`depth.second_surface`).
    """

    person: PersonObservation
    line: ShLine | None
    line_missing: ShLineMissing | None
    samples: DepthSamples | None
    depth_m: float | None
    depth_sigma_m: float | None
    depth_reason: str | None
    monocular: MonocularEstimate | None
    all_monocular: tuple[MonocularEstimate, ...] = ()
    depth_alt_m: float | None = None
    depth_alt_sigma_m: float | None = None


@dataclass(frozen=True)
class FrameReport:
    """One frame's `Measurement` and what produced it (`analysis` None: no person)."""

    measurement: Measurement
    analysis: PersonAnalysis | None

    @property
    def keypoint_reason(self) -> str | None:
        a = self.analysis
        if a is None:
            return "no person"
        if a.line is None:
            return a.line_missing.detail if a.line_missing else "no S-H line"
        if a.monocular is not None and not a.monocular.ok:
            return a.monocular.reason
        return None

    @property
    def depth_reason(self) -> str | None:
        a = self.analysis
        if a is None:
            return "no person"
        if a.line is None:
            return a.line_missing.detail if a.line_missing else "no S-H line"
        return a.depth_reason


@dataclass
class FrontendCounters:
    """What the front end could not measure, frame by frame (explicit, counted fallbacks)."""

    frames: int = 0
    no_person: int = 0
    no_line: int = 0
    partial_line: int = 0
    keypoint_missing: int = 0
    depth_missing: int = 0
    two_surfaces: int = 0  # lines whose depth crossed two surfaces (`depth.second_surface`)
    line_missing_reasons: dict[str, int] = field(default_factory=dict)


def check_depth_matches(depth_shape: tuple[int, ...], color_shape: tuple[int, int]) -> None:
    """Raise a clear `InputError` unless the depth image is (H, W) of the colour image."""
    from cbgraph.frontend.errors import InputError

    if len(depth_shape) != 2:
        raise InputError(f"depth image must be 2-D (H, W), got shape {tuple(depth_shape)}")
    if tuple(depth_shape) != tuple(color_shape):
        h, w = depth_shape
        raise InputError(
            f"depth image is {w}x{h} px but the colour image is "
            f"{color_shape[1]}x{color_shape[0]} px: "
            "give depth aligned to colour, or register it with register_depth_to_color "
            "(needs the depth and colour intrinsics and the colour_T_depth extrinsics)"
        )


class MeasurementBuilder:
    """Turns a target observation and an aligned depth image into a `FrameReport`.

    Args:
        config: the `frontend:` section.
        intrinsics: the colour camera's (depth is aligned to it).
        depth_noise: the sensor model for the per-frame depth sigma (the estimator's
            `depth_noise` section, so both speak of the same sensor).
    """

    def __init__(
        self,
        config: FrontendConfig,
        intrinsics: CameraIntrinsics,
        depth_noise: DepthNoiseConfig | None = None,
    ) -> None:
        self.config = config
        self.intrinsics = intrinsics
        self.depth_noise = depth_noise or DepthNoiseConfig()
        self.model: MonocularModel = build_model(config.monocular)
        self.models: tuple[MonocularModel, ...] = tuple(
            build_model(config.monocular, k) for k in ("pinhole", "paper")
        )
        self.counters = FrontendCounters()

    def analyse(
        self,
        person: PersonObservation,
        depth_m: NDArray[np.floating] | None,
        *,
        all_models: bool = False,
    ) -> PersonAnalysis:
        """S-H line, depth along it and the monocular distance of one person."""
        cfg = self.config
        found = sh_line_from_keypoints(
            person.keypoints_xy_px,
            person.keypoint_conf,
            cfg.shline.min_confidence,
            on_partial=cfg.shline.on_partial,
            image_shape=(self.intrinsics.height_px, self.intrinsics.width_px),
        )
        if isinstance(found, ShLineMissing):
            return PersonAnalysis(person, None, found, None, None, None, found.detail, None)
        line = found
        fx = self.intrinsics.fx_px
        mono = self.model.estimate(line.sh_px, fx)
        every = tuple(m.estimate(line.sh_px, fx) for m in self.models) if all_models else ()
        samples: DepthSamples | None = None
        depth: float | None = None
        sigma: float | None = None
        alt: tuple[float | None, float | None] = (None, None)
        reason: str | None = None
        if depth_m is None:
            reason = "no depth image"
        else:
            d = cfg.depth
            samples = sample_depth_along_line(
                depth_m,
                line,
                samples=d.samples,
                band_px=d.band_px,
                min_m=d.min_m,
                max_m=d.max_m,
                min_samples=d.min_samples,
                max_samples=d.max_samples,
            )
            reading = depth_reading(samples, d, self.depth_noise)
            if reading is None:
                reason = (
                    f"{samples.n_valid} valid depth samples of {samples.n_total} "
                    f"({unreadable(samples, d)}; {samples.n_zero} zero, "
                    f"{samples.n_out_of_range} out of range, {samples.n_outside} outside)"
                )
            else:
                depth, sigma = reading.depth_m, reading.sigma_m
                alt = (reading.alt_m, reading.alt_sigma_m)
                self.counters.two_surfaces += reading.alt_m is not None
        return PersonAnalysis(person, line, None, samples, depth, sigma, reason, mono, every, *alt)

    def build(
        self,
        t_ns: int,
        person: PersonObservation | None,
        depth_m: NDArray[np.floating] | None,
        ego_velocity_mps: float | None = None,
    ) -> FrameReport:
        """The frame's `Measurement` (always one) with the analysis behind it;
        `ego_velocity_mps`, the drone's own velocity that came with the frame (m/s, positive
        away from the person), travels in it whatever the front end saw.

        Raises:
            InputError: depth of another size than the colour intrinsics.
        """
        c = self.counters
        c.frames += 1
        if depth_m is not None:
            check_depth_matches(
                np.shape(depth_m), (self.intrinsics.height_px, self.intrinsics.width_px)
            )
        if person is None:
            c.no_person += 1
            c.keypoint_missing += 1
            c.depth_missing += 1
            return FrameReport(Measurement(t_ns=t_ns, ego_velocity_mps=ego_velocity_mps), None)
        a = self.analyse(person, depth_m)
        min_conf = float(
            min(person.keypoint_conf[i] for i in (5, 6, 11, 12))
            if a.line is None
            else a.line.min_confidence
        )
        if a.line is None:
            c.no_line += 1
            c.keypoint_missing += 1
            c.depth_missing += 1
            key = a.line_missing.reason if a.line_missing else "unknown"
            c.line_missing_reasons[key] = c.line_missing_reasons.get(key, 0) + 1
            m = Measurement(
                t_ns=t_ns,
                keypoint_confidence=min_conf,
                track_id=person.track_id,
                ego_velocity_mps=ego_velocity_mps,
            )
            return FrameReport(m, a)
        if a.line.partial:
            c.partial_line += 1
        mono = a.monocular
        keypoint_m = mono.distance_m if mono is not None else None
        keypoint_sigma = (
            mono.sigma_m if mono is not None and self.config.monocular.sigma == "model" else None
        )
        if keypoint_m is None:
            c.keypoint_missing += 1
            keypoint_sigma = None
        if a.depth_m is None:
            c.depth_missing += 1
        depth_sigma = a.depth_sigma_m if self.config.depth.sigma != "none" else None
        m = Measurement(
            t_ns=t_ns,
            keypoint_m=keypoint_m,
            keypoint_sigma_m=keypoint_sigma,
            depth_m=a.depth_m,
            depth_sigma_m=depth_sigma if a.depth_m is not None else None,
            sh_px=a.line.sh_px,
            depth_valid_count=a.samples.n_valid if a.samples is not None else 0,
            keypoint_confidence=min_conf,
            track_id=person.track_id,
            ego_velocity_mps=ego_velocity_mps,
            shoulder_width_px=a.line.shoulder_width_px,
            depth_alt_m=a.depth_alt_m,
            depth_alt_sigma_m=a.depth_alt_sigma_m,
            edge_fraction=edge_fraction(a.line, self.intrinsics.width_px),
        )
        return FrameReport(m, a)


def depth_from_png(raw: NDArray[np.integer], depth_scale_m: float) -> NDArray[np.float64]:
    """A 16-bit depth PNG's values times `depth_scale_m` (0.001 for millimetres), metres."""
    if not (math.isfinite(depth_scale_m) and depth_scale_m > 0):
        raise ValueError(f"depth scale must be a positive number, got {depth_scale_m}")
    return np.asarray(raw, dtype=np.float64) * depth_scale_m
