"""The sample recording: a short RealSense-style bag made from a simulated run.

Colour: a real person (cut from ultralytics' `bus.jpg`) composited into a synthetic room,
scaled so that the S-H line has the length the simulation's pinhole projection gives at
the simulated distance, and placed at the simulated S-H midpoint; jpeg `CompressedImage`.
Depth: the simulation's D435i depth image of the same frame (its noise, holes, bands,
reflection spikes and motion bleed), aligned to colour, 16UC1 as compressedDepth (png) or
raw. camera_info per frame. Ground truth: two `geometry_msgs/PoseStamped` topics at the
motion-capture rate (camera rig and body, as vrpn_client_ros publishes them).

Deterministic in `seed`; no network is run to make it.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cbgraph.sample.person import composite, cut_out_person
from cbgraph.sample.recording import RecordingWriter, Storage

__all__ = [
    "SAMPLE_NAME",
    "SampleInfo",
    "make_background",
    "make_sample",
    "sample_path",
    "sample_run",
]

SAMPLE_NAME = "cbgraph_sample"
CAMERA_HEIGHT_M = 1.0  # the camera rig above the floor, metres (S-H midpoint height)
DEPTH_STAMP_OFFSET_NS = 2_000_000  # aligned depth arrives 2 ms after colour, as on a D435i
T0_NS = 1_700_000_000_000_000_000  # a wall-clock-like first stamp (2023-11-14)


@dataclass(frozen=True)
class SampleInfo:
    """What `make_sample` wrote: the bag, the truth CSV and the frame count."""

    bag: Path
    truth_csv: Path
    frames: int
    rate_hz: float
    seconds: float
    storage: str


def sample_path(directory: Path | str, storage: Storage = "sqlite3") -> Path:
    """Where `make_sample` puts the bag in `directory`."""
    suffix = ".bag" if storage == "ros1" else ""
    return Path(directory) / f"{SAMPLE_NAME}{suffix}"


def make_background(
    width: int, height: int, fy_px: float, cy_px: float, wall_m: float
) -> NDArray[np.uint8]:
    """A plain room: a wall with a soft gradient, the floor below the wall's foot (BGR)."""
    rng = np.random.default_rng(12345)
    rows = np.arange(height, dtype=np.float64)[:, None]
    cols = np.arange(width, dtype=np.float64)[None, :]
    horizon = cy_px + fy_px * CAMERA_HEIGHT_M / wall_m
    wall = np.stack(
        [200 - 0.03 * rows + 0 * cols, 205 - 0.02 * rows + 0 * cols, 210 - 0.02 * rows + 0 * cols],
        axis=-1,
    )
    depth_below = np.maximum(rows - horizon, 1.0)
    floor = np.stack(
        [
            110 + 0.1 * depth_below + 0 * cols,
            120 + 0.1 * depth_below + 0 * cols,
            135 + 0.1 * depth_below + 0 * cols,
        ],
        axis=-1,
    )
    image = np.where((rows >= horizon)[..., None], floor, wall)
    image += rng.normal(0.0, 1.5, size=(height, width, 1))
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def _mocap_positions(run: Any, t_rel_ns: NDArray[np.int64]) -> NDArray[np.float64]:
    """Body origin in the camera optical frame (x right, y down, z forward) at `t_rel_ns`,
    linearly interpolated between the simulated frames (ends held)."""
    tr = run.trajectory
    t = tr.t_ns.astype(np.float64)
    q = t_rel_ns.astype(np.float64)
    return np.stack([np.interp(q, t, tr.x_m), np.interp(q, t, tr.y_m), np.interp(q, t, tr.z_m)], -1)


def sample_run(
    *, seconds: float, rate_hz: float = 15.0, seed: int = 2, scenario: str = "continuous"
) -> Any:
    """The simulated run behind the sample (a `cbgraph.sim.run.SimRun`), 640x480 colour."""
    from cbgraph.sim.config import DepthSimConfig, SimConfig
    from cbgraph.sim.run import simulate

    # Beyond 8 m the depth reads 0 (the wall at 9 m): a realistic range cut that also keeps
    # the bag small (a noisy far wall does not compress).
    depth_cfg = dataclasses.replace(DepthSimConfig(), max_range_m=8.0)
    cfg = SimConfig(rate_hz=rate_hz, camera="d435i_640x480", depth=depth_cfg)
    return simulate(scenario, seed, cfg, max_duration_s=seconds)


def make_sample(
    directory: Path | str,
    *,
    storage: Storage = "sqlite3",
    seconds: float = 10.0,
    rate_hz: float = 15.0,
    mocap_rate_hz: float = 100.0,
    seed: int = 2,
    scenario: str = "continuous",
    jpeg_quality: int = 80,
    compressed_depth: bool = True,
) -> SampleInfo:
    """Write the sample recording into `directory` (created; the bag must not exist yet)."""
    from cbgraph.sim.depth import render_depth

    if not seconds > 0:
        raise ValueError(f"seconds must be positive, got {seconds}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    bag = sample_path(directory, storage)
    if bag.exists():
        raise FileExistsError(f"{bag} exists already; remove it or choose another directory")
    run = sample_run(seconds=seconds, rate_hz=rate_hz, seed=seed, scenario=scenario)
    depth_cfg = run.config.depth
    cam = run.camera
    background = make_background(
        cam.width_px, cam.height_px, cam.fy_px, cam.cy_px, depth_cfg.background_m
    )
    cut = cut_out_person()

    truth_csv = directory / f"{SAMPLE_NAME}_truth.csv"
    # Mocap: the camera rig fixed in the world (x forward, y left, z up), the body moving.
    cam_world = np.array([0.0, 0.0, CAMERA_HEIGHT_M])
    mocap_rng = np.random.default_rng((seed, 99))
    n_mocap = math.floor(run.n_frames / rate_hz * mocap_rate_hz) + int(mocap_rate_hz)
    mocap_rel_ns = np.rint(
        (np.arange(n_mocap) - 0.5 * mocap_rate_hz) * (1e9 / mocap_rate_hz)
    ).astype(np.int64)
    body_opt = _mocap_positions(run, mocap_rel_ns)
    body_world = cam_world + np.stack([body_opt[:, 2], -body_opt[:, 0], -body_opt[:, 1]], -1)
    mocap_noise_m = 0.0003  # OptiTrack-like sub-millimetre jitter
    with RecordingWriter(bag, storage) as writer, open(truth_csv, "w", newline="") as fh:
        out = csv.writer(fh, lineterminator="\n")
        out.writerow(["t_ns", "distance_m"])
        m = 0
        for k in range(run.n_frames):
            t_ns = T0_NS + int(run.t_ns[k])
            # Mocap samples up to this frame go first (their log time is earlier).
            while m < n_mocap and T0_NS + int(mocap_rel_ns[m]) <= t_ns:
                tm = T0_NS + int(mocap_rel_ns[m])
                c = cam_world + mocap_rng.normal(0.0, mocap_noise_m, 3)
                b = body_world[m] + mocap_rng.normal(0.0, mocap_noise_m, 3)
                writer.write_pose(writer.topics["camera_pose"], tm, (c[0], c[1], c[2]))
                writer.write_pose(writer.topics["body_pose"], tm, (b[0], b[1], b[2]))
                m += 1
            state = run.depth_state(k)
            sh_target = float(np.linalg.norm(state.hip_px - state.shoulder_px))
            mid = (state.shoulder_px + state.hip_px) / 2.0
            color, placement = composite(
                background,
                cut,
                sh_target_px=sh_target,
                sh_mid_target_px=(float(mid[0]), float(mid[1])),
            )
            state = dataclasses.replace(
                state, shoulder_px=placement.shoulder_mid_px, hip_px=placement.hip_mid_px
            )
            depth_m = render_depth(depth_cfg, cam, state)
            depth_mm = np.clip(np.rint(depth_m * 1000.0), 0, 65535).astype(np.uint16)
            writer.write_camera_info(t_ns, cam)
            writer.write_color(
                t_ns, color, jpeg_quality=None if storage == "ros1" else jpeg_quality
            )
            writer.write_depth(
                t_ns + DEPTH_STAMP_OFFSET_NS,
                depth_mm,
                compressed=compressed_depth and storage != "ros1",
            )
            out.writerow([t_ns, repr(float(run.truth_m[k]))])
        while m < n_mocap:
            tm = T0_NS + int(mocap_rel_ns[m])
            writer.write_pose(writer.topics["camera_pose"], tm, tuple(cam_world))
            writer.write_pose(writer.topics["body_pose"], tm, tuple(body_world[m]))
            m += 1
    return SampleInfo(bag, truth_csv, run.n_frames, rate_hz, seconds, storage)
