"""Ground-truth trajectories of the person relative to the camera.

The camera frame is x right, y down, z forward (optical axis). The ground truth distance is
`z_m`: the optical-axis depth of the torso surface at the S-H midpoint (what the depth image
and the pinhole model both measure; the paper's motion-capture marker sat on the abdomen at
that midpoint). The paper's three indoor scenarios span 1-7 m; the outdoor ones 3-10 m.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cbgraph.camera import CameraIntrinsics

__all__ = [
    "INDOOR_SCENARIOS",
    "OUTDOOR_SCENARIOS",
    "PAPER_SCENARIOS",
    "SCENARIOS",
    "Trajectory",
    "UnknownScenarioError",
    "make_trajectory",
]


class UnknownScenarioError(KeyError):
    """A scenario name that `SCENARIOS` does not know."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class Trajectory:
    """Sampled ground truth, one row per frame (N frames).

    Attributes:
        name: scenario name.
        t_ns: (N,) int64 stamps, nanoseconds.
        z_m: (N,) optical-axis distance of the S-H midpoint (the ground truth), metres.
        x_m: (N,) lateral offset of the S-H midpoint, metres (positive right).
        y_m: (N,) vertical offset below the camera axis, metres (crouching, lying down).
        pitch_rad: (N,) torso tilt towards the camera from posture (crouch, lying), radians;
            the S-H line's image length shrinks by cos(pitch).
        yaw_rad: (N,) body yaw: 0 facing the camera, pi/2 side on.
        outdoor: outdoor run (background beyond the depth range).
    """

    name: str
    t_ns: NDArray[np.int64]
    z_m: NDArray[np.float64]
    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    pitch_rad: NDArray[np.float64]
    yaw_rad: NDArray[np.float64]
    outdoor: bool = False

    def __len__(self) -> int:
        return int(self.t_ns.size)

    @property
    def t_s(self) -> NDArray[np.float64]:
        t_s: NDArray[np.float64] = (self.t_ns - self.t_ns[0]).astype(np.float64) * 1e-9
        return t_s

    def speed_mps(self) -> NDArray[np.float64]:
        """(N,) speed of the S-H midpoint in the x-z plane, m/s (central differences)."""
        t = self.t_s
        if t.size < 2:
            return np.zeros_like(t)
        vz = np.gradient(self.z_m, t)
        vx = np.gradient(self.x_m, t)
        return np.hypot(vz, vx)


# A piecewise path: knots (t_s, value); between knots the value follows a half cosine, so
# the speed is zero at every knot (a walker starts and stops smoothly).
Knots = list[tuple[float, float]]


def _cosine_path(knots: Knots, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
    ts = np.array([k[0] for k in knots])
    vs = np.array([k[1] for k in knots])
    idx = np.clip(np.searchsorted(ts, t_s, side="right") - 1, 0, len(ts) - 2)
    t0, t1 = ts[idx], ts[idx + 1]
    v0, v1 = vs[idx], vs[idx + 1]
    s = np.clip((t_s - t0) / np.maximum(t1 - t0, 1e-12), 0.0, 1.0)
    eased: NDArray[np.float64] = v0 + (v1 - v0) * (1.0 - np.cos(np.pi * s)) / 2.0
    return eased


def _legs(stops: list[float], speed_mps: float, pause_s: float, t0: float = 0.0) -> Knots:
    """Knots walking between `stops` at mean speed `speed_mps`, pausing `pause_s` at each."""
    knots: Knots = [(t0, stops[0])]
    t = t0
    if pause_s > 0:
        t += pause_s
        knots.append((t, stops[0]))
    for a, b in itertools.pairwise(stops):
        t += abs(b - a) / speed_mps
        knots.append((t, b))
        if pause_s > 0:
            t += pause_s
            knots.append((t, b))
    return knots


@dataclass(frozen=True)
class _Paths:
    z: Knots
    x: Knots | None = None
    y: Knots | None = None
    pitch_deg: Knots | None = None
    yaw_deg: float | Knots = 0.0
    outdoor: bool = False


def _discrete_steps(cam: CameraIntrinsics) -> _Paths:
    # Steps of 1 m with 4 s pauses, towards 7 m and back (the paper's first scenario).
    stops = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]
    return _Paths(z=_legs(stops, speed_mps=0.8, pause_s=4.0))


def _continuous(cam: CameraIntrinsics) -> _Paths:
    # Continuous walking towards and away with growing, then shrinking amplitudes.
    stops = [2.0, 3.5, 1.5, 5.0, 1.2, 7.0, 2.0, 6.0, 3.0, 4.5, 2.5]
    return _Paths(z=_legs(stops, speed_mps=1.0, pause_s=0.0))


def _lateral(cam: CameraIntrinsics) -> _Paths:
    # At 2.5, 4 and 5.5 m, walk side on to each image edge and back (the third scenario):
    # the S-H line reaches 92% of the half width, into the depth image's bad edge band.
    z_knots: Knots = []
    x_knots: Knots = []
    yaw: Knots = []
    t = 0.0
    z_prev: float | None = None
    for z in (2.5, 4.0, 5.5):
        if z_prev is not None:
            t_walk = abs(z - z_prev) / 0.8
            z_knots.append((t + t_walk, z))
            x_knots.append((t + t_walk, 0.0))
            yaw += [(t, 0.0), (t + t_walk, 0.0)]
            t += t_walk
        else:
            z_knots.append((t, z))
            x_knots.append((t, 0.0))
            yaw.append((t, 0.0))
        edge_m = 0.92 * z * cam.cx_px / cam.fx_px
        for x in (edge_m, -edge_m, 0.0):
            x_prev = x_knots[-1][1]
            t_walk = abs(x - x_prev) / 0.8
            t += 1.0  # pause at each turn
            z_knots.append((t, z))
            x_knots.append((t, x_prev))
            yaw.append((t, 90.0))
            t += t_walk
            z_knots.append((t, z))
            x_knots.append((t, x))
            yaw.append((t, 90.0))
        z_prev = z
    t += 1.0
    z_knots.append((t, z_knots[-1][1]))
    x_knots.append((t, 0.0))
    yaw.append((t, 0.0))
    return _Paths(z=z_knots, x=x_knots, yaw_deg=yaw)


def _outdoor_walk(cam: CameraIntrinsics) -> _Paths:
    stops = [5.0, 9.0, 3.5, 10.0, 3.0, 7.0, 5.0]
    return _Paths(z=_legs(stops, speed_mps=1.3, pause_s=1.0), outdoor=True)


def _outdoor_run(cam: CameraIntrinsics) -> _Paths:
    stops = [5.0, 10.0, 3.0, 9.0, 4.0, 8.0, 5.0]
    return _Paths(z=_legs(stops, speed_mps=3.0, pause_s=2.0), outdoor=True)


def _outdoor_postures(cam: CameraIntrinsics) -> _Paths:
    # Walk, crouch (torso tilted 40 deg, 0.45 m lower), stand, walk, lie down head towards
    # the camera (70 deg, 1.0 m lower), get up, walk back, crouch again.
    z = [
        (0.0, 4.0),
        (3.0, 6.0),
        (14.0, 6.0),
        (17.0, 8.5),
        (29.0, 8.5),
        (33.0, 3.5),
        (43.0, 3.5),
        (45.0, 5.0),
    ]
    pitch = [
        (0.0, 0.0),
        (4.0, 0.0),
        (5.5, 40.0),
        (10.5, 40.0),
        (12.0, 0.0),
        (18.0, 0.0),
        (20.0, 70.0),
        (26.0, 70.0),
        (28.0, 0.0),
        (34.0, 0.0),
        (35.5, 40.0),
        (40.5, 40.0),
        (42.0, 0.0),
        (45.0, 0.0),
    ]
    y = [(t, 0.45 * p / 40.0 if p <= 40.0 else 1.0) for t, p in pitch]
    return _Paths(z=z, y=y, pitch_deg=pitch, outdoor=True)


SCENARIOS: Mapping[str, Callable[[CameraIntrinsics], _Paths]] = {
    "discrete": _discrete_steps,
    "continuous": _continuous,
    "lateral": _lateral,
    "outdoor_walk": _outdoor_walk,
    "outdoor_run": _outdoor_run,
    "outdoor_postures": _outdoor_postures,
}
PAPER_SCENARIOS: tuple[str, ...] = ("discrete", "continuous", "lateral")
INDOOR_SCENARIOS = PAPER_SCENARIOS
OUTDOOR_SCENARIOS: tuple[str, ...] = ("outdoor_walk", "outdoor_run", "outdoor_postures")


def make_trajectory(
    name: str,
    camera: CameraIntrinsics,
    rate_hz: float = 30.0,
    *,
    max_duration_s: float | None = None,
    t0_ns: int = 0,
) -> Trajectory:
    """The scenario `name` sampled at `rate_hz` (int-ns stamps `t0_ns + round(k * 1e9 / rate)`).

    Raises:
        UnknownScenarioError: `name` is not in `SCENARIOS` (the message lists them).
    """
    try:
        build = SCENARIOS[name]
    except KeyError:
        raise UnknownScenarioError(
            f"unknown scenario {name!r}; known scenarios: {', '.join(SCENARIOS)}"
        ) from None
    paths = build(camera)
    duration_s = paths.z[-1][0]
    if max_duration_s is not None:
        duration_s = min(duration_s, max_duration_s)
    n = math.floor(duration_s * rate_hz) + 1
    k = np.arange(n, dtype=np.int64)
    t_ns = t0_ns + np.rint(k * (1e9 / rate_hz)).astype(np.int64)
    t_s = (t_ns - t0_ns).astype(np.float64) * 1e-9

    def sample(knots: Knots | float | None, default: float = 0.0) -> NDArray[np.float64]:
        if knots is None:
            return np.full(n, default)
        if isinstance(knots, float | int):
            return np.full(n, float(knots))
        return _cosine_path(knots, t_s)

    return Trajectory(
        name=name,
        t_ns=t_ns,
        z_m=sample(paths.z),
        x_m=sample(paths.x),
        y_m=sample(paths.y),
        pitch_rad=np.radians(sample(paths.pitch_deg)),
        yaw_rad=np.radians(sample(paths.yaw_deg)),
        outdoor=paths.outdoor,
    )
