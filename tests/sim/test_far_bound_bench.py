"""bench/far_bound.py's amplitude fit: what it leaves of an overshoot it can see."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from types import ModuleType

import numpy as np
import pytest

from cbgraph.sim.config import DepthSimConfig
from cbgraph.sim.depth import overshoot_m
from estimators.records import Measurement


@pytest.fixture()
def far_bound(load_bench: Callable[[str], ModuleType]) -> ModuleType:
    return load_bench("far_bound")


def frames(depth: DepthSimConfig, scale: float, z_m: np.ndarray) -> list[Measurement]:
    """Readings of a person at `z_m` whose keypoint reads z / scale and whose depth reads
    z plus the camera's overshoot, upright (shoulders 0.5 S-H lengths wide)."""
    over = overshoot_m(depth, z_m)
    return [
        Measurement(
            t_ns=int(i * 1e9 / 30),
            keypoint_m=float(z / scale),
            depth_m=float(z + o),
            sh_px=100.0,
            shoulder_width_px=50.0,
        )
        for i, (z, o) in enumerate(zip(z_m, over, strict=True))
    ]


def test_an_exact_overshoot_is_fitted_away(far_bound: ModuleType) -> None:
    # Quadratic from 4 m, 1.2 m at 9 m; the keypoint reads z / 1.1 and the fit is told the
    # scale 1.1, so d - s kp = 1.2 g(z) exactly: nothing is left (0 at 9 m).
    depth = replace(
        DepthSimConfig(), overshoot_shape="quadratic", overshoot_start_m=4.0, overshoot_at_9m_m=1.2
    )
    left = far_bound.fit_amplitude(depth, frames(depth, 1.1, np.linspace(2.0, 9.5, 200)), 1.1)
    assert left.overshoot_shape == "quadratic"
    assert left.overshoot_start_m == 4.0
    assert left.overshoot_at_9m_m == pytest.approx(0.0, abs=1e-9)


def test_the_fit_uses_only_upright_frames_past_the_start(far_bound: ModuleType) -> None:
    # Half the frames past the start read 1 m longer with the torso tilted (shoulders 0.95
    # S-H lengths wide, past the 0.9 of the fit): they are left out, and frames within the
    # start (g = 0) say nothing. An unbiased camera (`none`) is fitted as a quadratic and
    # nothing is left either.
    depth = replace(
        DepthSimConfig(), overshoot_shape="none", overshoot_start_m=4.0, overshoot_at_9m_m=0.0
    )
    z = np.linspace(3.0, 9.0, 120)
    measurements = frames(depth, 1.0, z)
    for i in range(0, len(measurements), 2):
        m = measurements[i]
        assert m.depth_m is not None
        measurements[i] = replace(m, depth_m=m.depth_m + 1.0, shoulder_width_px=95.0)
    left = far_bound.fit_amplitude(depth, measurements, 1.0)
    assert left.overshoot_shape == "quadratic"
    assert left.overshoot_at_9m_m == pytest.approx(0.0, abs=1e-9)


def test_a_robust_fit_leaves_what_a_spike_cannot_move(far_bound: ModuleType) -> None:
    # Exponential (c = 2) from 4 m, 0.8 m at 9 m, and one frame in twenty reading 3 m long:
    # the Huber fit's reweighting drives the other frames' residuals, and so their robust
    # spread and the spikes' weights, to 0: what is left at 9 m is 0 to 1e-6 m (a
    # least-squares fit would leave -0.23 m, one reweighting step -0.043 m).
    depth = replace(
        DepthSimConfig(),
        overshoot_shape="exponential",
        overshoot_start_m=4.0,
        overshoot_at_9m_m=0.8,
        overshoot_curvature=2.0,
    )
    measurements = frames(depth, 1.0, np.linspace(4.5, 9.0, 200))
    for i in range(0, len(measurements), 20):
        m = measurements[i]
        assert m.depth_m is not None
        measurements[i] = replace(m, depth_m=m.depth_m + 3.0)
    left = far_bound.fit_amplitude(depth, measurements, 1.0)
    assert abs(left.overshoot_at_9m_m) < 1e-6
