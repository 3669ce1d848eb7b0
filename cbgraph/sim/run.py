"""One simulated run: ground truth, the person, every frame's raw inputs, and the measurements.

`simulate(scenario, seed)` draws everything that is per run or per frame up front (the
person, detections, keypoint jitter and confidences, lean, the depth image's frame-level
errors); the depth pixels are drawn lazily by `noise_field` from (seed, frame, pixel). Two
ways to get measurements, which give identical results:

- the image path: `run.frame(k)` renders the full aligned depth image and the keypoints, and
  `measurement_from_frame` runs the front end's S-H line, depth sampling and monocular model
  on them, as on a real frame;
- the fast path: `run.measurements()` runs the same front-end code but renders only the
  window of the depth image that the S-H line crosses.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics, D435I_COLOR_640x480, D435I_COLOR_1280x720
from cbgraph.frontend.config import DepthSamplingConfig, FrontendConfig
from cbgraph.frontend.monocular import MonocularConfig, build_model
from cbgraph.frontend.shline import (
    DepthSamples,
    ShLine,
    ShLineMissing,
    depth_reading,
    edge_fraction,
    sample_depth_along_line,
    sh_line_from_keypoints,
)
from cbgraph.sim.body import Person, draw_person, keypoints_camera_m, torso_half_width_m
from cbgraph.sim.config import SimConfig
from cbgraph.sim.depth import DepthFrameState, render_depth
from cbgraph.sim.scenarios import Trajectory, make_trajectory
from estimators.config import DepthNoiseConfig
from estimators.records import Measurement

__all__ = [
    "PAPER_FRONTEND",
    "SimFrame",
    "SimRun",
    "camera_for",
    "measurement_from_frame",
    "simulate",
]

# The paper's front end: the mean of the depth along the S-H line, no per-frame sigmas (each
# estimator's own noise model decides, as in the paper), the pinhole monocular model (eq. 1
# is undefined beyond about 2.6 m at 1280x720; see docs/simulation.md).
PAPER_FRONTEND = FrontendConfig(
    depth=DepthSamplingConfig(statistic="mean", sigma="none"),
    monocular=MonocularConfig(kind="pinhole", sigma="none"),
)

TRACK_ID = 1

# Random streams per run (np.random.default_rng((seed, stream))): adding one does not change
# the others.
_PERSON, _DETECT, _JITTER, _CONF, _LEAN, _COMMON, _EDGE, _SPIKE, _MOTION, _PLACE, _TURN = range(11)


def camera_for(config: SimConfig) -> CameraIntrinsics:
    return D435I_COLOR_1280x720 if config.camera == "d435i_1280x720" else D435I_COLOR_640x480


@dataclass(frozen=True)
class SimFrame:
    """One frame's raw inputs, as a real source would give them to the front end.

    keypoints_xy: (17, 2) COCO keypoints, pixels, or None (the person was not detected).
    confidences: (17,) keypoint confidences, or None.
    depth_m: (H, W) depth aligned to the colour image, metres, 0 = no depth.
    truth_m: the ground-truth distance (not something a front end sees).
    ego_velocity_mps: the camera's own velocity along its axis, m/s, positive away from
        the person (the closed loop's drone), or None; it enters the measurement.
    """

    index: int
    t_ns: int
    keypoints_xy: NDArray[np.float64] | None
    confidences: NDArray[np.float64] | None
    depth_m: NDArray[np.float64]
    truth_m: float
    camera: CameraIntrinsics
    ego_velocity_mps: float | None = None


def _ar1(rng: np.random.Generator, n: int, dt_s: float, tau_s: float) -> NDArray[np.float64]:
    """A unit-variance AR(1) sequence with correlation time tau_s (white when tau_s <= 0)."""
    w = rng.standard_normal(n)
    if tau_s <= 0 or n == 0:
        return w
    a = math.exp(-dt_s / tau_s)
    b = math.sqrt(1.0 - a * a)
    out = np.empty(n)
    out[0] = w[0]
    for k in range(1, n):
        out[k] = a * out[k - 1] + b * w[k]
    return out


def _ar1_columns(
    rng: np.random.Generator, shape: tuple[int, ...], dt_s: float, tau_s: float
) -> NDArray[np.float64]:
    """Unit-variance AR(1) sequences along axis 0 of `shape`, one per remaining index."""
    w = rng.standard_normal(shape)
    if tau_s <= 0 or shape[0] == 0:
        return w
    a = math.exp(-dt_s / tau_s)
    b = math.sqrt(1.0 - a * a)
    out = np.empty(shape)
    out[0] = w[0]
    for k in range(1, shape[0]):
        out[k] = a * out[k - 1] + b * w[k]
    return out


def _events(
    rng: np.random.Generator, n: int, dt_s: float, rate_hz: float, duration_s: float
) -> NDArray[np.int64]:
    """(n,) event id per frame (-1: none): Poisson onsets, exponential durations."""
    ids = np.full(n, -1, dtype=np.int64)
    onsets = np.flatnonzero(rng.random(n) < rate_hz * dt_s)
    lengths = np.maximum(1, np.rint(rng.exponential(duration_s / dt_s, onsets.size))).astype(int)
    for i, (k, m) in enumerate(zip(onsets, lengths, strict=True)):
        ids[k : k + m] = i
    return ids


class SimRun:
    """A simulated run (see the module docstring). Build it with `simulate`."""

    def __init__(self, trajectory: Trajectory, seed: int, config: SimConfig) -> None:
        self.trajectory = trajectory
        self.seed = int(seed)
        self.config = config
        self.camera = camera_for(config)
        n = len(trajectory)
        self.n_frames = n
        dt_s = 1.0 / config.rate_hz
        kc, dc = config.keypoints, config.depth
        cam = self.camera

        def rng(stream: int) -> np.random.Generator:
            return np.random.default_rng((self.seed, stream))

        self.person: Person = draw_person(rng(_PERSON), config.body)
        z = trajectory.z_m

        # Lean: slow sway plus deliberate leans towards the camera.
        lean_rng = rng(_LEAN)
        lean_deg = kc.lean_sigma_deg * _ar1(lean_rng, n, dt_s, kc.lean_tau_s)
        lean_ids = _events(lean_rng, n, dt_s, kc.lean_event_rate_hz, kc.lean_event_duration_s)
        lean_deg = np.where(lean_ids >= 0, lean_deg + kc.lean_event_deg, lean_deg)
        self.lean_rad = np.radians(lean_deg)
        self.pitch_rad = trajectory.pitch_rad + self.lean_rad
        # Turning: a slow yaw about the body's vertical axis (its own stream: the others'
        # draws do not change with it).
        self.yaw_rad = trajectory.yaw_rad
        if kc.turn_sigma_deg > 0:
            turn = kc.turn_sigma_deg * _ar1(rng(_TURN), n, dt_s, kc.turn_tau_s)
            self.yaw_rad = trajectory.yaw_rad + np.radians(turn)

        # True keypoints, projected.
        kp3 = np.stack(
            [
                keypoints_camera_m(
                    self.person,
                    trajectory.x_m[k],
                    trajectory.y_m[k],
                    z[k],
                    self.pitch_rad[k],
                    self.yaw_rad[k],
                )
                for k in range(n)
            ]
        )  # (n, 17, 3)
        zk = np.maximum(kp3[..., 2], 1e-3)
        true_px = np.stack(
            [cam.cx_px + cam.fx_px * kp3[..., 0] / zk, cam.cy_px + cam.fy_px * kp3[..., 1] / zk],
            axis=-1,
        )
        self.true_keypoints_xy = true_px
        self.keypoints_xy = true_px + kc.jitter_px * rng(_JITTER).standard_normal(true_px.shape)
        if kc.placement_sigma > 0:
            # The network's placement error scales with the person's S-H length in the image.
            sh_px = np.linalg.norm(
                (true_px[:, 5] + true_px[:, 6]) / 2.0 - (true_px[:, 11] + true_px[:, 12]) / 2.0,
                axis=-1,
            )
            place = _ar1_columns(rng(_PLACE), true_px.shape, dt_s, kc.placement_tau_s)
            self.keypoints_xy = (
                self.keypoints_xy + kc.placement_sigma * sh_px[:, None, None] * place
            )
        conf = kc.confidence_mean - kc.confidence_drop_per_m * z[:, None]
        conf = conf + kc.confidence_sigma * rng(_CONF).standard_normal((n, 17))
        inside = (
            (self.keypoints_xy[..., 0] >= 0)
            & (self.keypoints_xy[..., 0] <= cam.width_px - 1)
            & (self.keypoints_xy[..., 1] >= 0)
            & (self.keypoints_xy[..., 1] <= cam.height_px - 1)
        )
        self.confidences = np.where(inside, np.clip(conf, 0.0, 1.0), 0.0)
        p_miss = np.clip(kc.miss_rate + kc.miss_rate_per_m * z, 0.0, 1.0)
        self.detected = rng(_DETECT).random(n) >= p_miss

        # Frame-level depth errors.
        self.common = _ar1(rng(_COMMON), n, dt_s, dc.temporal_tau_s)
        self.edge = _ar1(rng(_EDGE), n, dt_s, dc.temporal_tau_s)
        spike_rng = rng(_SPIKE)
        self.spike_id = _events(spike_rng, n, dt_s, dc.spike_rate_hz, dc.spike_duration_s)
        n_spikes = int(self.spike_id.max()) + 1
        fraction = spike_rng.uniform(dc.spike_fraction_min, dc.spike_fraction_max, n_spikes)
        self._spikes = (
            np.stack(
                [
                    spike_rng.uniform(0.0, 1.0 - fraction),
                    fraction,
                    spike_rng.uniform(dc.spike_scale_min, dc.spike_scale_max, n_spikes),
                ],
                axis=-1,
            )
            if n_spikes
            else np.zeros((0, 3))
        )
        motion_rng = rng(_MOTION)
        speed = trajectory.speed_mps()
        p_motion = np.clip(dc.motion_outlier_per_mps * (speed - dc.motion_threshold_mps), 0.0, 1.0)
        motion = motion_rng.random(n) < p_motion
        self.bleed = np.where(motion, motion_rng.uniform(dc.bleed_min, dc.bleed_max, n), 0.0)
        self.background_m = math.inf if trajectory.outdoor else dc.background_m
        # Depth samples by (frame, line, sampling settings): front ends that differ only in
        # what they make of the samples (statistic, sigma, surfaces) sample each frame once.
        self._samples: dict[tuple[object, ...], DepthSamples] = {}

    # ---- ground truth ---------------------------------------------------------------

    @property
    def t_ns(self) -> NDArray[np.int64]:
        return self.trajectory.t_ns

    @property
    def truth_m(self) -> NDArray[np.float64]:
        """(N,) ground-truth distance, metres (see `scenarios`)."""
        return self.trajectory.z_m

    # ---- raw frames (the image path) --------------------------------------------------

    def depth_state(self, k: int) -> DepthFrameState:
        tr, cam = self.trajectory, self.camera
        true = self.true_keypoints_xy[k]
        sid = int(self.spike_id[k])
        return DepthFrameState(
            seed=self.seed,
            frame=k,
            mid_m=np.array([tr.x_m[k], tr.y_m[k], tr.z_m[k]]),
            pitch_rad=float(self.pitch_rad[k]),
            shoulder_px=(true[5] + true[6]) / 2.0,
            hip_px=(true[11] + true[12]) / 2.0,
            half_width_px=cam.fx_px * torso_half_width_m(self.person, self.yaw_rad[k]) / tr.z_m[k],
            common=float(self.common[k]),
            edge=float(self.edge[k]),
            spike=None if sid < 0 else tuple(float(v) for v in self._spikes[sid]),  # type: ignore[arg-type]
            bleed=float(self.bleed[k]),
            background_m=self.background_m,
        )

    def depth_image(
        self, k: int, rows: slice = slice(None), cols: slice = slice(None)
    ) -> NDArray[np.float64]:
        """Frame k's aligned depth image (H, W) in metres, or a window of it."""
        return render_depth(self.config.depth, self.camera, self.depth_state(k), rows, cols)

    def frame(self, k: int) -> SimFrame:
        """Frame k's raw inputs (renders the full depth image: about 0.1 s at 1280x720)."""
        if not 0 <= k < self.n_frames:
            raise IndexError(f"frame {k} is outside the run's {self.n_frames} frames")
        kp, conf = self._keypoints(k)
        return SimFrame(
            index=k,
            t_ns=int(self.t_ns[k]),
            keypoints_xy=kp,
            confidences=conf,
            depth_m=self.depth_image(k),
            truth_m=float(self.truth_m[k]),
            camera=self.camera,
        )

    def frames(self) -> Iterator[SimFrame]:
        """Every frame's raw inputs, one at a time (images are large: a generator)."""
        for k in range(self.n_frames):
            yield self.frame(k)

    def _keypoints(self, k: int) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
        if not self.detected[k]:
            return None, None
        return self.keypoints_xy[k].copy(), self.confidences[k].copy()

    # ---- measurements (the fast path) -------------------------------------------------

    def measurements(self, frontend: FrontendConfig = PAPER_FRONTEND) -> list[Measurement]:
        """One `Measurement` per frame, identical to `measurement_from_frame(run.frame(k))`
        but rendering only the depth pixels the S-H line crosses."""
        out = []
        for k in range(self.n_frames):
            kp, conf = self._keypoints(k)

            def sampler(line: ShLine, k: int = k) -> DepthSamples:
                return self._sample_window(k, line, frontend.depth)

            out.append(_measure(int(self.t_ns[k]), kp, conf, self.camera, frontend, sampler))
        return out

    def _sample_window(self, k: int, line: ShLine, cfg: DepthSamplingConfig) -> DepthSamples:
        key = (
            k,
            line.shoulder_xy_px,
            line.hip_xy_px,
            cfg.samples,
            cfg.band_px,
            cfg.min_m,
            cfg.max_m,
            cfg.min_samples,
            cfg.max_samples,
        )
        cached = self._samples.get(key)
        if cached is None:
            cached = self._samples[key] = self._render_samples(k, line, cfg)
        return cached

    def _render_samples(self, k: int, line: ShLine, cfg: DepthSamplingConfig) -> DepthSamples:
        # The window is the bounding box of every sample point, clipped to the image. Points
        # left of (above) the image keep x < 0 since c0 = 0 then; points right of (below) it
        # land at >= the window's width, which then reaches the image edge. So the counts
        # match the full image's; rint(x - c0) == rint(x) - c0 for integer c0.
        cam = self.camera
        pad = cfg.band_px + 1
        xs = (line.shoulder_xy_px[0], line.hip_xy_px[0])
        ys = (line.shoulder_xy_px[1], line.hip_xy_px[1])
        c0 = int(np.clip(math.floor(min(xs)) - pad, 0, cam.width_px))
        c1 = int(np.clip(math.ceil(max(xs)) + pad + 1, 0, cam.width_px))
        r0 = int(np.clip(math.floor(min(ys)) - pad, 0, cam.height_px))
        r1 = int(np.clip(math.ceil(max(ys)) + pad + 1, 0, cam.height_px))
        window = self.depth_image(k, slice(r0, r1), slice(c0, c1))
        shifted = replace(
            line,
            shoulder_xy_px=(line.shoulder_xy_px[0] - c0, line.shoulder_xy_px[1] - r0),
            hip_xy_px=(line.hip_xy_px[0] - c0, line.hip_xy_px[1] - r0),
        )
        return _sample(window, shifted, cfg)


def _sample(depth_m: NDArray[np.float64], line: ShLine, cfg: DepthSamplingConfig) -> DepthSamples:
    """The front end's `sample_depth_along_line` with the config's settings."""
    return sample_depth_along_line(
        depth_m,
        line,
        samples=cfg.samples,
        band_px=cfg.band_px,
        min_m=cfg.min_m,
        max_m=cfg.max_m,
        min_samples=cfg.min_samples,
        max_samples=cfg.max_samples,
    )


_SENSOR_NOISE = DepthNoiseConfig(kind="d435i")


def _measure(
    t_ns: int,
    keypoints_xy: NDArray[np.float64] | None,
    confidences: NDArray[np.float64] | None,
    camera: CameraIntrinsics,
    frontend: FrontendConfig,
    sampler: Callable[[ShLine], DepthSamples],
    ego_velocity_mps: float | None = None,
) -> Measurement:
    """The front end on one frame's keypoints, with `sampler` giving the depth samples."""
    if keypoints_xy is None or confidences is None:
        return Measurement(t_ns=t_ns, ego_velocity_mps=ego_velocity_mps)
    line = sh_line_from_keypoints(
        keypoints_xy,
        confidences,
        frontend.shline.min_confidence,
        on_partial=frontend.shline.on_partial,
    )
    if isinstance(line, ShLineMissing):
        return Measurement(t_ns=t_ns, track_id=TRACK_ID, ego_velocity_mps=ego_velocity_mps)
    mono = build_model(frontend.monocular).estimate(line.sh_px, camera.fx_px)
    samples = sampler(line)
    reading = depth_reading(samples, frontend.depth, _SENSOR_NOISE)
    return Measurement(
        t_ns=t_ns,
        keypoint_m=mono.distance_m,
        keypoint_sigma_m=mono.sigma_m if frontend.monocular.sigma == "model" else None,
        depth_m=None if reading is None else reading.depth_m,
        depth_sigma_m=None if reading is None else reading.sigma_m,
        depth_alt_m=None if reading is None else reading.alt_m,
        depth_alt_sigma_m=None if reading is None else reading.alt_sigma_m,
        sh_px=line.sh_px,
        depth_valid_count=samples.n_valid,
        keypoint_confidence=line.min_confidence,
        track_id=TRACK_ID,
        ego_velocity_mps=ego_velocity_mps,
        shoulder_width_px=line.shoulder_width_px,
        edge_fraction=edge_fraction(line, camera.width_px),
    )


def measurement_from_frame(
    frame: SimFrame, frontend: FrontendConfig = PAPER_FRONTEND
) -> Measurement:
    """The front end on one raw frame (the image path)."""
    return _measure(
        frame.t_ns,
        frame.keypoints_xy,
        frame.confidences,
        frame.camera,
        frontend,
        lambda line: _sample(frame.depth_m, line, frontend.depth),
        frame.ego_velocity_mps,
    )


def simulate(
    scenario: str,
    seed: int = 0,
    config: SimConfig | None = None,
    *,
    max_duration_s: float | None = None,
) -> SimRun:
    """Simulate `scenario` (a name in `cbgraph.sim.scenarios.SCENARIOS`), deterministic in
    `seed`; `max_duration_s` cuts the run short (tests, quick demos)."""
    cfg = config or SimConfig()
    trajectory = make_trajectory(
        scenario, camera_for(cfg), cfg.rate_hz, max_duration_s=max_duration_s
    )
    return SimRun(trajectory, seed, cfg)
