"""Closed-loop following through the one frame loop: the simulated drone's camera is the
loop's source and the follow controller flying that drone its sink (the pair shares the
drone's state), with the simulation's front end (`SimFrameFrontEnd`) between them.

Per frame k (stamp t_k), see `cbgraph.sim.closed_loop` for the geometry and sensor model:
1. the source applies the last command to the drone up to t_k, then renders the frame from
   the person's pose relative to the drone's camera; the frame carries the drone's velocity
   along the camera axis (`ego_velocity_mps`), which the front end puts in the measurement;
2. the loop runs the front end and the estimator (`ekf`, `smoother`, any registered kind,
   or `truth`: an oracle that returns the true distance);
3. the sink gives the estimate to the controller and records the frame's row; the command
   is held until t_{k+1}.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from cbgraph.clock import MonotonicClock
from cbgraph.control import ControlConfig, FollowController, VelocityCommand
from cbgraph.frontend.config import FrontendConfig
from cbgraph.pipeline.frontends import SimFrameFrontEnd
from cbgraph.pipeline.loop import FrameLoop
from cbgraph.pipeline.records import LoopOutput
from cbgraph.sim.closed_loop import (
    TRUTH,
    ClosedLoopSensor,
    DroneState,
    FollowRun,
    LoopConfig,
    RelativePose,
    estimator_kinds,
    relative_pose,
)
from cbgraph.sim.run import SimFrame, SimRun, camera_for
from cbgraph.sim.scenarios import Trajectory, make_trajectory
from cbgraph.sources.feed import LockstepFeed
from estimators.base import Capabilities, EstimatorStats
from estimators.config import EstimatorConfig
from estimators.records import Estimate, Measurement
from estimators.registry import create

__all__ = ["run_closed_loop", "simulate_follow"]

# The per-frame rows the pilot records, by their `FollowRun` field names.
_ROWS = (
    "true_distance_m",
    "range_m",
    "lateral_m",
    "estimate_m",
    "sigma_m",
    "rate_mps",
    "keypoint_m",
    "depth_m",
    "drone_x_m",
    "drone_y_m",
    "drone_alt_m",
    "drone_heading_rad",
    "drone_forward_mps",
    "ego_velocity_mps",
)


@dataclass
class _Flight:
    """What the source and the sink share: the drone, the frame just rendered, the command
    to hold until the next frame."""

    drone: DroneState
    tau_v_s: float
    tau_r_s: float
    pose: RelativePose | None = None
    target_u_px: float | None = None
    command: VelocityCommand | None = None
    last_t_ns: int | None = None
    previous_truth: tuple[int, float] | None = None
    rows: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    commands: list[VelocityCommand] = field(default_factory=list)


class _DroneCamera:
    """The source: per frame, the drone flies the held command up to the frame's stamp,
    then the sensor renders what its camera sees."""

    def __init__(self, trajectory: Trajectory, sim_run: SimRun, sensor: ClosedLoopSensor,
                 flight: _Flight) -> None:  # fmt: skip
        self.trajectory = trajectory
        self.sim_run = sim_run
        self.sensor = sensor
        self.flight = flight

    def __iter__(self) -> Iterator[SimFrame]:
        f = self.flight
        for k in range(len(self.trajectory)):
            t_ns = int(self.trajectory.t_ns[k])
            if f.command is not None and f.last_t_ns is not None:
                f.drone.step(f.command, (t_ns - f.last_t_ns) / 1e9, f.tau_v_s, f.tau_r_s)
            f.last_t_ns = t_ns
            run = self.sim_run
            pose = relative_pose(
                f.drone, self.trajectory, k, float(run.pitch_rad[k]), float(run.yaw_rad[k])
            )
            # Camera axis velocity, positive away from the person (Measurement's convention).
            ego = -f.drone.forward_speed_mps()
            frame, f.target_u_px = self.sensor.frame(k, t_ns, pose, ego)
            f.pose = pose
            yield frame


class _Oracle:
    """The `truth` estimator: the true distance and rate of the frame just rendered, with a
    nominal 1 mm sigma, "using a reading"; it also gives the controller the true bearing."""

    capabilities: ClassVar[Capabilities] = Capabilities()

    def __init__(self, config: EstimatorConfig, flight: _Flight, sensor: ClosedLoopSensor) -> None:
        self.config = config
        self.flight = flight
        self.sensor = sensor
        self.stats = EstimatorStats()

    def reset(self) -> None:
        self.flight.previous_truth = None

    def update(self, m: Measurement) -> Estimate:
        pose = self.flight.pose
        assert pose is not None
        prev = self.flight.previous_truth
        rate = 0.0 if prev is None else (pose.z_m - prev[1]) / ((m.t_ns - prev[0]) / 1e9)
        self.flight.previous_truth = (m.t_ns, pose.z_m)
        cam = self.sensor.camera
        self.flight.target_u_px = cam.cx_px + cam.fx_px * pose.x_m / pose.z_m
        return Estimate(m.t_ns, pose.z_m, rate, 1e-6, depth_used=True, keypoint_used=True)


class _Pilot:
    """The sink: the controller's command from the loop's estimate, and the frame's row."""

    def __init__(self, controller: FollowController, flight: _Flight, n: int) -> None:
        self.controller = controller
        self.flight = flight
        self.k = 0
        flight.rows = {name: np.full(n, np.nan) for name in _ROWS}

    def __call__(self, out: LoopOutput) -> None:
        f = self.flight
        pose, m, estimate = f.pose, out.measurement, out.estimate
        assert pose is not None and m is not None and out.frame_t_ns is not None
        ego = m.ego_velocity_mps
        command = self.controller.step(
            out.frame_t_ns, estimate, target_u_px=f.target_u_px, ego_velocity_mps=ego
        )
        f.command = command
        f.commands.append(command)
        drone = f.drone
        values = (
            pose.z_m,
            pose.range_m,
            pose.x_m,
            estimate.distance_m,
            math.sqrt(estimate.variance_m2),
            estimate.rate_mps,
            m.keypoint_m if m.has_keypoint else math.nan,
            m.depth_m if m.has_depth else math.nan,
            drone.x_m,
            drone.y_m,
            drone.alt_m,
            drone.heading_rad,
            drone.forward_speed_mps(),
            ego,
        )
        for name, value in zip(_ROWS, values, strict=True):
            f.rows[name][self.k] = float(value) if value is not None else math.nan
        self.k += 1


def run_closed_loop(
    config: LoopConfig,
    trajectory: Trajectory,
    *,
    estimator: str | None = None,
    seed: int = 0,
    frontend: FrontendConfig | None = None,
) -> FollowRun:
    """Fly the follow controller around `trajectory`'s person (see the module docstring).

    `estimator`: a registry kind or `truth`; None: `config.estimator.kind`. `frontend`: the
    S-H line, depth sampling and monocular model the readings go through; None: the
    config's own (`config.frontend`), as `cbgraph run` would use it. The trajectory must be
    sampled at `config.sim.rate_hz` (it sets the frames of the sensor model).
    """
    if frontend is None:
        frontend = config.frontend
    kind = config.estimator.kind if estimator is None else estimator
    if kind not in estimator_kinds():
        raise ValueError(f"unknown estimator {kind!r}; known: {', '.join(estimator_kinds())}")
    ctl_cfg: ControlConfig = config.control
    sim_run = SimRun(trajectory, seed, config.sim)
    sensor = ClosedLoopSensor(sim_run, frontend)
    flight = _Flight(
        DroneState(alt_m=ctl_cfg.drone.start_altitude_m),
        ctl_cfg.drone.velocity_time_constant_s,
        ctl_cfg.drone.yaw_rate_time_constant_s,
    )
    n = len(trajectory)
    pilot = _Pilot(FollowController(ctl_cfg, sensor.camera), flight, n)
    clock = MonotonicClock()
    loop = FrameLoop(
        LockstepFeed(_DroneCamera(trajectory, sim_run, sensor, flight), clock),
        SimFrameFrontEnd(frontend),
        {
            kind: _Oracle(config.estimator, flight, sensor)
            if kind == TRUTH
            else create(config.estimator, kind)
        },
        clock=clock,
        sinks=[pilot],
    )
    loop.run()
    if pilot.k != n:
        raise RuntimeError(f"closed loop: {pilot.k} of {n} frames flown ({loop.last_errors})")
    return FollowRun(
        scenario=trajectory.name,
        estimator=kind,
        seed=seed,
        setpoint_m=ctl_cfg.setpoint_m,
        t_ns=trajectory.t_ns.copy(),
        person_x_m=trajectory.z_m.astype(np.float64).copy(),
        person_y_m=trajectory.x_m.astype(np.float64).copy(),
        commands=tuple(flight.commands),
        out_of_view_frames=sensor.out_of_view,
        rate_hz=config.sim.rate_hz,
        **flight.rows,
    )


def simulate_follow(
    config: LoopConfig,
    scenario: str = "outdoor_walk",
    *,
    estimator: str | None = None,
    seed: int = 0,
    max_duration_s: float | None = None,
) -> FollowRun:
    """`run_closed_loop` on the sim's scenario `scenario` at `config.sim.rate_hz`."""
    trajectory = make_trajectory(
        scenario, camera_for(config.sim), config.sim.rate_hz, max_duration_s=max_duration_s
    )
    return run_closed_loop(config, trajectory, estimator=estimator, seed=seed)
