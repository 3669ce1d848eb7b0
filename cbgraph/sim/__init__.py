"""Simulation of the paper's scenarios: ground truth, the person, the D435i and the pose
network, giving both raw frames (keypoints + aligned depth) and the `Measurement` stream.

    run = simulate("discrete", seed=0)
    measurements = run.measurements()      # fast path
    frame = run.frame(10)                  # raw inputs of frame 10 (image path)
"""

from cbgraph.sim.config import BodySimConfig, DepthSimConfig, KeypointSimConfig, SimConfig
from cbgraph.sim.run import PAPER_FRONTEND, SimFrame, SimRun, measurement_from_frame, simulate
from cbgraph.sim.scenarios import (
    INDOOR_SCENARIOS,
    OUTDOOR_SCENARIOS,
    PAPER_SCENARIOS,
    SCENARIOS,
    Trajectory,
    UnknownScenarioError,
    make_trajectory,
)

__all__ = [
    "INDOOR_SCENARIOS",
    "OUTDOOR_SCENARIOS",
    "PAPER_FRONTEND",
    "PAPER_SCENARIOS",
    "SCENARIOS",
    "BodySimConfig",
    "DepthSimConfig",
    "KeypointSimConfig",
    "SimConfig",
    "SimFrame",
    "SimRun",
    "Trajectory",
    "UnknownScenarioError",
    "make_trajectory",
    "measurement_from_frame",
    "simulate",
]
