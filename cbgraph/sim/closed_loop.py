"""Closed-loop following: the person moves, the drone follows under the follow controller,
and every frame's readings come from the true relative geometry through the sim's sensors.

World frame (horizontal, metres): X along the drone's initial heading, Y to its right;
heading psi in radians from +X towards +Y (clockwise seen from above, as FRD yaw). The
person walks the scenario's path in this frame: at time t they stand at X = z_m(t),
Y = x_m(t) of the scenario (its distances from a still camera at the drone's start), with
the scenario's posture (y_m, pitch, body yaw). The drone starts at the origin, at rest.

Per frame k (stamp t_k):
1. the person's pose relative to the drone's level camera (optical axis along the heading);
2. the sim's sensor model on that pose: keypoints from `cbgraph.sim.body`, jitter, lean and
   the depth image's frame-level errors from a `SimRun` of the same seed, depth pixels from
   `cbgraph.sim.depth.render_depth`, and the front end's S-H line, depth sampling and
   monocular model through `cbgraph.sim.run.measurement_from_frame`;
   the measurement carries the drone's velocity along the camera axis (`ego_velocity_mps`);
3. the estimator (`ekf`, `smoother`, or `truth`: an oracle that returns the true distance);
4. the controller's command, held until t_{k+1};
5. the drone's first-order velocity response: v' = (v_cmd - v) / tau, integrated exactly.

The true distance is the optical-axis depth of the S-H midpoint (the quantity the estimators
estimate; never more than the Euclidean range, so safety figures on it are conservative).
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics
from cbgraph.control import ControlConfig, VelocityCommand
from cbgraph.frontend.config import FrontendConfig
from cbgraph.frontend.shline import ShLineMissing, sh_line_from_keypoints
from cbgraph.io.csv_files import float_cell
from cbgraph.sim.body import keypoints_camera_m, torso_half_width_m
from cbgraph.sim.config import SimConfig
from cbgraph.sim.depth import render_depth
from cbgraph.sim.run import PAPER_FRONTEND, SimFrame, SimRun, measurement_from_frame
from cbgraph.sim.scenarios import OUTDOOR_SCENARIOS, Trajectory
from estimators.config import EstimatorConfig
from estimators.records import Measurement
from estimators.registry import known_kinds

__all__ = [
    "FOLLOW_SCENARIOS",
    "SAFETY_BAND_M",
    "ClosedLoopSensor",
    "DroneState",
    "FollowMetrics",
    "FollowRun",
    "RelativePose",
    "estimator_kinds",
    "follow_metrics",
    "plot_follow_run",
]

# The paper's outdoor operating range.
SAFETY_BAND_M: tuple[float, float] = (3.0, 10.0)
FOLLOW_SCENARIOS: tuple[str, ...] = OUTDOOR_SCENARIOS
TRUTH = "truth"

# Random streams of the closed loop's own per-frame draws, offset from SimRun's (0..10) so
# that a seed gives the same person, jitter and depth errors as the open-loop run.
_DETECT, _CONF, _MOTION = 100, 101, 102


class LoopConfig(Protocol):
    """The sections a closed loop needs (a `cbgraph.config.Config` has them all); a protocol,
    so that the simulation does not import the composed config that imports it."""

    @property
    def estimator(self) -> EstimatorConfig: ...

    @property
    def control(self) -> ControlConfig: ...

    @property
    def sim(self) -> SimConfig: ...

    @property
    def frontend(self) -> FrontendConfig: ...


def estimator_kinds() -> list[str]:
    """The estimators a follow run can close the loop with: the registry's and the oracle."""
    return [*known_kinds(), TRUTH]


@dataclass(frozen=True)
class RelativePose:
    """The person's S-H midpoint in the camera frame (x right, y down, z forward), metres,
    with the body's tilt towards the camera and its yaw (0: facing the camera), radians."""

    x_m: float
    y_m: float
    z_m: float
    pitch_rad: float
    yaw_rad: float

    @property
    def range_m(self) -> float:
        return math.sqrt(self.x_m**2 + self.y_m**2 + self.z_m**2)


@dataclass
class DroneState:
    """World-frame position (m), altitude above the person's torso centre (m, up), heading
    (rad), velocity (m/s, world X/Y and up) and yaw rate (rad/s)."""

    x_m: float = 0.0
    y_m: float = 0.0
    alt_m: float = 0.0
    heading_rad: float = 0.0
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    vup_mps: float = 0.0
    yaw_rate_rps: float = 0.0

    def forward_speed_mps(self) -> float:
        """Velocity along the heading (the camera axis), m/s."""
        return math.cos(self.heading_rad) * self.vx_mps + math.sin(self.heading_rad) * self.vy_mps

    def step(self, command: VelocityCommand, dt_s: float, tau_v_s: float, tau_r_s: float) -> None:
        """Advance `dt_s` under `command` (held), first-order per axis, exact for a held input:
        v(t) = c + (v0 - c) e^(-t/tau), x(t) = x0 + c t + (v0 - c) tau (1 - e^(-t/tau))."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        targets = (
            c * command.vx_mps - s * command.vy_mps,
            s * command.vx_mps + c * command.vy_mps,
            -command.vz_mps,  # FRD down -> up
        )
        a = math.exp(-dt_s / tau_v_s)
        gain = tau_v_s * (1.0 - a)
        moved = [
            cmd * dt_s + (v - cmd) * gain
            for v, cmd in zip((self.vx_mps, self.vy_mps, self.vup_mps), targets, strict=True)
        ]
        self.x_m += moved[0]
        self.y_m += moved[1]
        self.alt_m += moved[2]
        self.vx_mps, self.vy_mps, self.vup_mps = (
            cmd + (v - cmd) * a
            for v, cmd in zip((self.vx_mps, self.vy_mps, self.vup_mps), targets, strict=True)
        )
        ar = math.exp(-dt_s / tau_r_s)
        r_cmd = command.yaw_rate_rps
        self.heading_rad += r_cmd * dt_s + (self.yaw_rate_rps - r_cmd) * tau_r_s * (1.0 - ar)
        self.yaw_rate_rps = r_cmd + (self.yaw_rate_rps - r_cmd) * ar


def relative_pose(
    drone: DroneState, trajectory: Trajectory, k: int, pitch_rad: float, yaw_rad: float
) -> RelativePose:
    """Frame k's person (world X = z_m[k], Y = x_m[k]) seen from the drone's level camera,
    with the body's pitch and yaw of the open-loop run (its lean and turning included)."""
    dx = float(trajectory.z_m[k]) - drone.x_m
    dy = float(trajectory.x_m[k]) - drone.y_m
    c, s = math.cos(drone.heading_rad), math.sin(drone.heading_rad)
    return RelativePose(
        x_m=-s * dx + c * dy,
        y_m=float(trajectory.y_m[k]) + drone.alt_m,
        z_m=c * dx + s * dy,
        pitch_rad=pitch_rad,
        yaw_rad=yaw_rad,
    )


class ClosedLoopSensor:
    """The sim's camera and pose network on poses known only frame by frame.

    Everything that does not depend on where the drone is comes from a `SimRun` of the same
    scenario and seed (the person, keypoint jitter, lean, the depth image's common-mode and
    edge errors, reflection spikes); what does (detections and confidences falling with
    distance, keypoints leaving the image, fast-motion outliers from the relative speed) is
    drawn here per frame with the sim config's formulas, from the same seed.
    """

    def __init__(self, run: SimRun, frontend: FrontendConfig = PAPER_FRONTEND) -> None:
        self.run = run
        self.frontend = frontend
        self.camera: CameraIntrinsics = run.camera
        n = run.n_frames
        seed = run.seed
        self._detect_u = np.random.default_rng((seed, _DETECT)).random(n)
        self._conf_n = np.random.default_rng((seed, _CONF)).standard_normal((n, 17))
        motion_rng = np.random.default_rng((seed, _MOTION))
        self._motion_u = motion_rng.random(n)
        self._bleed = motion_rng.uniform(run.config.depth.bleed_min, run.config.depth.bleed_max, n)
        self._jitter_px = run.keypoints_xy - run.true_keypoints_xy
        self._last: tuple[int, RelativePose] | None = None
        self.out_of_view = 0

    def observe(self, k: int, t_ns: int, pose: RelativePose) -> tuple[Measurement, float | None]:
        """Frame k's measurement and the target's horizontal image position (pixels; None
        when the front end found no S-H line)."""
        frame, target_u = self.frame(k, t_ns, pose)
        return measurement_from_frame(frame, self.frontend), target_u

    def frame(
        self, k: int, t_ns: int, pose: RelativePose, ego_velocity_mps: float | None = None
    ) -> tuple[SimFrame, float | None]:
        """Frame k's raw inputs (keypoints and the depth window the S-H line can reach)
        and the target's horizontal image position (pixels; None when the front end will
        find no S-H line)."""
        cfg = self.run.config
        kc, dc = cfg.keypoints, cfg.depth
        cam = self.camera
        speed = 0.0
        if self._last is not None and t_ns > self._last[0]:
            prev = self._last[1]
            dt_s = (t_ns - self._last[0]) / 1e9
            speed = math.hypot(pose.x_m - prev.x_m, pose.z_m - prev.z_m) / dt_s
        self._last = (t_ns, pose)
        if pose.z_m <= dc.min_range_m:
            # Behind or at the lens: nothing to see (counted).
            self.out_of_view += 1
            return self._empty_frame(k, t_ns, pose, ego_velocity_mps), None

        person = self.run.person
        kp3 = keypoints_camera_m(person, pose.x_m, pose.y_m, pose.z_m, pose.pitch_rad, pose.yaw_rad)
        zk = np.maximum(kp3[:, 2], 1e-3)
        true_px = np.stack(
            [cam.cx_px + cam.fx_px * kp3[:, 0] / zk, cam.cy_px + cam.fy_px * kp3[:, 1] / zk],
            axis=-1,
        )
        kp_px = true_px + self._jitter_px[k]
        inside = (
            (kp_px[:, 0] >= 0)
            & (kp_px[:, 0] <= cam.width_px - 1)
            & (kp_px[:, 1] >= 0)
            & (kp_px[:, 1] <= cam.height_px - 1)
        )
        conf = (
            kc.confidence_mean
            - kc.confidence_drop_per_m * pose.z_m
            + kc.confidence_sigma * self._conf_n[k]
        )
        conf = np.where(inside, np.clip(conf, 0.0, 1.0), 0.0)
        p_miss = min(max(kc.miss_rate + kc.miss_rate_per_m * pose.z_m, 0.0), 1.0)
        if not inside.any():
            self.out_of_view += 1
        p_motion = min(max(dc.motion_outlier_per_mps * (speed - dc.motion_threshold_mps), 0.0), 1.0)
        bleed = float(self._bleed[k]) if self._motion_u[k] < p_motion else 0.0

        state = replace(
            self.run.depth_state(k),
            mid_m=np.array([pose.x_m, pose.y_m, pose.z_m]),
            pitch_rad=pose.pitch_rad,
            shoulder_px=(true_px[5] + true_px[6]) / 2.0,
            hip_px=(true_px[11] + true_px[12]) / 2.0,
            half_width_px=cam.fx_px * torso_half_width_m(person, pose.yaw_rad) / pose.z_m,
            bleed=bleed,
        )
        detected = bool(self._detect_u[k] >= p_miss)
        keypoints = kp_px if detected else None
        confidences = conf if detected else None
        target_u: float | None = None
        depth = np.zeros((cam.height_px, cam.width_px))
        if keypoints is not None and confidences is not None:
            line = sh_line_from_keypoints(
                keypoints,
                confidences,
                self.frontend.shline.min_confidence,
                on_partial=self.frontend.shline.on_partial,
            )
            if not isinstance(line, ShLineMissing):
                target_u = (line.shoulder_xy_px[0] + line.hip_xy_px[0]) / 2.0
                # Render only the window the S-H line's samples can reach (as SimRun's fast
                # path), into an otherwise empty image: the same pixels as the full render.
                pad = self.frontend.depth.band_px + 1
                xs = (line.shoulder_xy_px[0], line.hip_xy_px[0])
                ys = (line.shoulder_xy_px[1], line.hip_xy_px[1])
                c0 = int(np.clip(math.floor(min(xs)) - pad, 0, cam.width_px))
                c1 = int(np.clip(math.ceil(max(xs)) + pad + 1, 0, cam.width_px))
                r0 = int(np.clip(math.floor(min(ys)) - pad, 0, cam.height_px))
                r1 = int(np.clip(math.ceil(max(ys)) + pad + 1, 0, cam.height_px))
                depth[r0:r1, c0:c1] = render_depth(dc, cam, state, slice(r0, r1), slice(c0, c1))
        frame = SimFrame(
            index=k,
            t_ns=t_ns,
            keypoints_xy=keypoints,
            confidences=confidences,
            depth_m=depth,
            truth_m=pose.z_m,
            camera=cam,
            ego_velocity_mps=ego_velocity_mps,
        )
        return frame, target_u

    def _empty_frame(
        self, k: int, t_ns: int, pose: RelativePose, ego_velocity_mps: float | None
    ) -> SimFrame:
        cam = self.camera
        return SimFrame(
            index=k,
            t_ns=t_ns,
            keypoints_xy=None,
            confidences=None,
            depth_m=np.zeros((cam.height_px, cam.width_px)),
            truth_m=pose.z_m,
            camera=cam,
            ego_velocity_mps=ego_velocity_mps,
        )


@dataclass(frozen=True)
class FollowRun:
    """One closed-loop run, one row per frame (N frames); arrays are (N,)."""

    scenario: str
    estimator: str
    seed: int
    setpoint_m: float
    t_ns: NDArray[np.int64]
    true_distance_m: NDArray[np.float64]
    range_m: NDArray[np.float64]
    lateral_m: NDArray[np.float64]
    estimate_m: NDArray[np.float64]
    sigma_m: NDArray[np.float64]
    rate_mps: NDArray[np.float64]
    keypoint_m: NDArray[np.float64]
    depth_m: NDArray[np.float64]
    person_x_m: NDArray[np.float64]
    person_y_m: NDArray[np.float64]
    drone_x_m: NDArray[np.float64]
    drone_y_m: NDArray[np.float64]
    drone_alt_m: NDArray[np.float64]
    drone_heading_rad: NDArray[np.float64]
    drone_forward_mps: NDArray[np.float64]
    ego_velocity_mps: NDArray[np.float64]
    commands: tuple[VelocityCommand, ...]
    out_of_view_frames: int = 0
    rate_hz: float = 30.0

    @property
    def t_s(self) -> NDArray[np.float64]:
        t_s: NDArray[np.float64] = (self.t_ns - self.t_ns[0]).astype(np.float64) / 1e9
        return t_s

    def write_csv(self, path: Path | str) -> Path:
        """The trajectories and commands, one row per frame (units in the column names)."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        columns = {
            "t_ns": self.t_ns,
            "true_distance_m": self.true_distance_m,
            "range_m": self.range_m,
            "lateral_m": self.lateral_m,
            "estimate_m": self.estimate_m,
            "sigma_m": self.sigma_m,
            "rate_mps": self.rate_mps,
            "keypoint_m": self.keypoint_m,
            "depth_m": self.depth_m,
            "person_x_m": self.person_x_m,
            "person_y_m": self.person_y_m,
            "drone_x_m": self.drone_x_m,
            "drone_y_m": self.drone_y_m,
            "drone_alt_m": self.drone_alt_m,
            "drone_heading_rad": self.drone_heading_rad,
            "drone_forward_mps": self.drone_forward_mps,
            "ego_velocity_mps": self.ego_velocity_mps,
        }
        cmd_cols = ("vx_mps", "vy_mps", "vz_mps", "yaw_rate_rps", "reason", "stale", "uncertain")
        with out.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow([*columns, *(f"cmd_{c}" for c in cmd_cols)])
            for i, cmd in enumerate(self.commands):
                row: list[object] = [int(self.t_ns[i])]
                row += [float_cell(float(columns[name][i])) for name in list(columns)[1:]]
                row += [
                    float_cell(cmd.vx_mps),
                    float_cell(cmd.vy_mps),
                    float_cell(cmd.vz_mps),
                    float_cell(cmd.yaw_rate_rps),
                    cmd.reason,
                    int(cmd.stale),
                    int(cmd.uncertain),
                ]
                writer.writerow(row)
        return out


@dataclass(frozen=True)
class FollowMetrics:
    """Figures of one follow run, metres and seconds.

    setpoint_rmse_m: RMSE of the true distance (optical-axis depth, what the controller
        holds) from the set point.
    estimate_rmse_m: RMSE of the estimate against the true distance (initialized frames).
    rate_rmse_mps: RMSE of the estimate's rate (what the controller's derivative term reads)
        against the true distance's, its backward difference over each frame's interval
        (the `truth` oracle's rate), m/s; frames with an estimated rate (initialized),
        the run's first frame (no interval) excluded.
    min_distance_m, max_distance_m: extremes of the range (the Euclidean camera-to-person
        distance: the physical separation, which stays positive when a person runs past).
    below_s, above_s: time with the range below / above the safety band, s.
    stale_commands: commands issued on a stale estimate; commands: all of them.
    effort_mps: control effort, sum of |change of commanded velocity| over vx and vz,
        m/s (the integral of |commanded acceleration| dt).
    reasons: how many commands of each reason.
    """

    setpoint_rmse_m: float
    estimate_rmse_m: float
    rate_rmse_mps: float
    min_distance_m: float
    max_distance_m: float
    below_s: float
    above_s: float
    stale_commands: int
    commands: int
    effort_mps: float
    out_of_view_frames: int
    reasons: dict[str, int] = field(default_factory=dict)

    @property
    def outside_s(self) -> float:
        return self.below_s + self.above_s


def follow_metrics(run: FollowRun, band_m: tuple[float, float] = SAFETY_BAND_M) -> FollowMetrics:
    """The figures of `run` (see `FollowMetrics`); each frame counts for its interval to
    the next (the last frame for one nominal frame period)."""
    d = run.true_distance_m
    r = run.range_m
    dt = np.diff(run.t_ns).astype(np.float64) / 1e9
    dt = np.append(dt, 1.0 / run.rate_hz)
    est = run.estimate_m
    ok = np.isfinite(est)
    # The true distance's rate as the oracle gives it: (d_k - d_{k-1}) / (t_k - t_{k-1}).
    true_rate = np.full(len(d), math.nan)
    true_rate[1:] = np.diff(d) / (np.diff(run.t_ns) / 1e9)
    rate_ok = np.isfinite(run.rate_mps) & np.isfinite(true_rate)
    rate_err = run.rate_mps[rate_ok] - true_rate[rate_ok]
    vx = np.array([c.vx_mps for c in run.commands])
    vz = np.array([c.vz_mps for c in run.commands])
    return FollowMetrics(
        setpoint_rmse_m=float(np.sqrt(np.mean((d - run.setpoint_m) ** 2))),
        estimate_rmse_m=float(np.sqrt(np.mean((est[ok] - d[ok]) ** 2))) if ok.any() else math.nan,
        rate_rmse_mps=float(np.sqrt(np.mean(rate_err**2))) if rate_ok.any() else math.nan,
        min_distance_m=float(np.min(r)),
        max_distance_m=float(np.max(r)),
        below_s=float(np.sum(dt[r < band_m[0]])),
        above_s=float(np.sum(dt[r > band_m[1]])),
        stale_commands=sum(1 for c in run.commands if c.stale),
        commands=len(run.commands),
        effort_mps=float(np.sum(np.abs(np.diff(vx))) + np.sum(np.abs(np.diff(vz)))),
        out_of_view_frames=run.out_of_view_frames,
        reasons=dict(Counter(c.reason for c in run.commands)),
    )


def plot_follow_run(
    run: FollowRun, path: Path | str, band_m: tuple[float, float] = SAFETY_BAND_M
) -> Path:
    """Two panels: true and estimated distance, set point and safety band (top); commanded
    and actual forward speed, with the frames on a stale estimate marked (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    t = run.t_s
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, height_ratios=(2, 1))
    ax.axhspan(
        band_m[0],
        band_m[1],
        color="tab:green",
        alpha=0.08,
        label=f"safety band {band_m[0]:g}-{band_m[1]:g} m",
    )
    for edge in band_m:
        ax.axhline(edge, color="tab:green", lw=0.8, ls=":")
    ax.axhline(run.setpoint_m, color="k", lw=1.0, ls="--", label=f"set point {run.setpoint_m:g} m")
    ax.plot(t, run.person_x_m, color="0.7", lw=1.0, label="person's path (from start)")
    ax.plot(t, run.true_distance_m, color="tab:blue", lw=1.6, label="true distance")
    ax.plot(t, run.estimate_m, color="tab:orange", lw=1.0, label=f"estimate ({run.estimator})")
    ax.set_ylabel("distance (m)")
    ax.set_title(f"follow-sim: {run.scenario}, {run.estimator}, seed {run.seed}")
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    vx = np.array([c.vx_mps for c in run.commands])
    stale = np.array([c.stale for c in run.commands])
    ax2.plot(t, vx, color="tab:red", lw=1.0, label="commanded vx")
    ax2.plot(t, run.drone_forward_mps, color="tab:purple", lw=1.0, label="drone forward speed")
    if stale.any():
        ax2.plot(t[stale], vx[stale], "k.", ms=3, label="on a stale estimate")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("speed (m/s)")
    ax2.legend(loc="upper right", fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
