"""The drone's own motion as a known input (`use_ego_velocity`): the prediction adds the
camera's travel away from the person, the state's rate is the person's own, the estimate's
rate is the distance's; a missing ego velocity is counted.

Parametrized over the estimators that support the input (`EGO_KINDS`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from estimators.base import EstimatorStats
from estimators.config import EkfConfig, EstimatorConfig, GateConfig, ScaleConfig, SmootherConfig
from estimators.records import Measurement
from estimators.registry import REGISTRY, capabilities, create
from estimators.scale import EgoInput

MS = 1_000_000
EGO_KINDS = [k for k in sorted(REGISTRY) if capabilities(k).ego_input]


def ego_config(kind: str, use_ego: bool = True) -> EstimatorConfig:
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="none"),
        ekf=EkfConfig(variant="constant_velocity"),
        smoother=SmootherConfig(robust="none"),
        use_ego_velocity=use_ego,
    )


@pytest.mark.parametrize("kind", EGO_KINDS)
@pytest.mark.parametrize("ego_mps", [1.5, -0.8, 0.0])
def test_still_person_prediction_moves_by_the_drones_travel(kind: str, ego_mps: float) -> None:
    est = create(ego_config(kind))
    first = est.update(Measurement(t_ns=0, depth_m=5.0, ego_velocity_mps=ego_mps))
    # The person's own rate starts at 0; the estimate reports the distance's rate v + u.
    assert first.rate_mps == pytest.approx(ego_mps)
    # No readings: the estimate is the prediction, p + dt (v + u) with v = 0.
    predicted = est.update(Measurement(t_ns=250 * MS, ego_velocity_mps=ego_mps))
    assert predicted.distance_m == pytest.approx(5.0 + 0.25 * ego_mps, abs=1e-12)
    assert predicted.rate_mps == pytest.approx(ego_mps, abs=1e-12)


@pytest.mark.parametrize("kind", EGO_KINDS)
def test_changing_ego_velocity_uses_the_trapezoid(kind: str) -> None:
    est = create(ego_config(kind))
    est.update(Measurement(t_ns=0, depth_m=5.0, ego_velocity_mps=1.0))
    predicted = est.update(Measurement(t_ns=100 * MS, ego_velocity_mps=2.0))
    # Travel = dt (u0 + u1) / 2 = 0.1 * 1.5 = 0.15 m.
    assert predicted.distance_m == pytest.approx(5.15, abs=1e-12)


@pytest.mark.parametrize("kind", EGO_KINDS)
def test_without_the_switch_the_ego_velocity_is_ignored(kind: str) -> None:
    est = create(ego_config(kind, use_ego=False))
    est.update(Measurement(t_ns=0, depth_m=5.0, ego_velocity_mps=1.5))
    predicted = est.update(Measurement(t_ns=250 * MS, ego_velocity_mps=1.5))
    assert predicted.distance_m == pytest.approx(5.0, abs=1e-12)
    assert est.stats.ego_missing == 0
    # With readings too: every estimate equals the one without any ego velocity.
    a, b = create(ego_config(kind, use_ego=False)), create(ego_config(kind, use_ego=False))
    for k, z in enumerate([5.0, 5.1, 5.3, 5.2]):
        ea = a.update(Measurement(t_ns=k * 100 * MS, depth_m=z))
        eb = b.update(Measurement(t_ns=k * 100 * MS, depth_m=z, ego_velocity_mps=2.0))
        assert ea == eb


@pytest.mark.parametrize("kind", EGO_KINDS)
def test_missing_ego_velocity_is_held_and_counted(kind: str) -> None:
    est = create(ego_config(kind))
    est.update(Measurement(t_ns=0, depth_m=5.0, ego_velocity_mps=1.0))
    # Missing at the end of the interval: the start's 1.0 m/s is held, 0.1 m; the reported
    # rate v + u adds the same held 1.0 m/s (v = 0: no reading has moved it).
    a = est.update(Measurement(t_ns=100 * MS, ego_velocity_mps=None))
    assert a.distance_m == pytest.approx(5.1, abs=1e-12)
    assert a.rate_mps == pytest.approx(1.0, abs=1e-12)
    # Missing at both ends: no travel, and no ego velocity in the rate.
    b = est.update(Measurement(t_ns=200 * MS, ego_velocity_mps=math.nan))
    assert b.distance_m == pytest.approx(5.1, abs=1e-12)
    assert b.rate_mps == pytest.approx(0.0, abs=1e-12)
    assert est.stats.ego_missing == 2


def test_ego_input_hand_values() -> None:
    stats = EstimatorStats()
    ego = EgoInput(stats)
    assert ego.displacement_m(Measurement(t_ns=0, ego_velocity_mps=2.0), None) == 0.0
    assert ego.displacement_m(Measurement(t_ns=1, ego_velocity_mps=4.0), 0.5) == pytest.approx(1.5)
    assert ego.displacement_m(Measurement(t_ns=2, ego_velocity_mps=math.inf), 0.5) == pytest.approx(
        2.0
    )
    # The missing end held the previous 4.0 m/s: the travel's velocity at this end.
    assert ego.current_mps == 4.0 and stats.ego_missing == 1
    # The next interval starts from the missing one: only its end, -1 m/s, is known.
    assert ego.displacement_m(Measurement(t_ns=3, ego_velocity_mps=-1.0), 0.5) == pytest.approx(
        -0.5
    )
    assert ego.current_mps == -1.0
    # Missing at both ends: no travel, and 0 m/s at this end.
    ego.displacement_m(Measurement(t_ns=4, ego_velocity_mps=None), 0.5)
    assert ego.displacement_m(Measurement(t_ns=5, ego_velocity_mps=None), 0.5) == 0.0
    assert ego.current_mps == 0.0 and stats.ego_missing == 3


def oscillating_drone_stream(seed: int, n: int) -> tuple[list[Measurement], np.ndarray]:
    """A still person 6 m from the drone's start; the drone flies u(t) = 1.5 sin(2 pi t / 3)
    m/s along the axis; depth = truth + N(0, 0.15^2) at 30 Hz. Returns the stream, truth."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / 30.0
    t = np.arange(n) * dt
    u = 1.5 * np.sin(2 * np.pi * t / 3.0)
    truth = 6.0 + 1.5 * 3.0 / (2 * np.pi) * (1 - np.cos(2 * np.pi * t / 3.0))  # integral of u
    stream = [
        Measurement(
            t_ns=round(k * dt * 1e9),
            depth_m=float(truth[k] + rng.normal(0, 0.15)),
            ego_velocity_mps=float(u[k]),
        )
        for k in range(n)
    ]
    return stream, truth


@pytest.mark.parametrize("kind", EGO_KINDS)
def test_ego_input_explains_the_drones_manoeuvres(kind: str) -> None:
    # With a tight motion model (the EKF's Q as a rate), the drone's oscillation is
    # unexplained acceleration without the input and a known one with it.
    stream, truth = oscillating_drone_stream(seed=2, n=600)
    errors = {}
    for use_ego in (False, True):
        config = dataclasses.replace(
            ego_config(kind, use_ego),
            ekf=EkfConfig(
                variant="constant_velocity", q_per_second=True, q_p_m2=1e-4, q_v_m2ps2=0.05
            ),
            smoother=SmootherConfig(robust="none", accel_sigma_mps2=0.3),
        )
        est = create(config)
        d = np.array([est.update(m).distance_m for m in stream])
        errors[use_ego] = float(np.sqrt(np.mean((d[60:] - truth[60:]) ** 2)))
    # Measured (seed 2): EKF RMSE 0.21 m without and 0.045 m with the input; smoother
    # (accel sigma 0.3 m/s^2) 0.16 m and 0.050 m.
    assert errors[True] < 0.4 * errors[False]
    assert errors[True] < 0.06


def test_smoother_reports_the_distance_rate_online_and_smoothed() -> None:
    # A still person, the drone backing away at 0.5 m/s: depth = 4 + 0.5 t (noise-free).
    est = create(
        dataclasses.replace(
            ego_config("smoother"), smoother=SmootherConfig(robust="none", lag_s=0.5)
        )
    )
    for k in range(90):
        t_s = k / 30.0
        out = est.update(
            Measurement(
                t_ns=round(k * 1e9 / 30),
                depth_m=4.0 + 0.5 * t_s,
                depth_sigma_m=0.02,
                ego_velocity_mps=0.5,
            )
        )
    assert out.distance_m == pytest.approx(4.0 + 0.5 * 89 / 30.0, abs=1e-6)
    # The state's rate is the person's own (0); both estimates report v + u = 0.5 m/s.
    assert out.rate_mps == pytest.approx(0.5, abs=1e-6)
    assert out.smoothed is not None
    assert out.smoothed.rate_mps == pytest.approx(0.5, abs=1e-6)
    state = est.state  # type: ignore[attr-defined]
    assert state is not None and state[0][1] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("kind", EGO_KINDS)
def test_with_the_scale_a_still_persons_prediction_moves_by_the_drones_travel(kind: str) -> None:
    # The scale's third state / third row of the motion factor leaves the known input alone.
    config = dataclasses.replace(
        ego_config(kind),
        ekf=EkfConfig(variant="keypoint_measurement"),
        scale=ScaleConfig(enabled=True),
    )
    est = create(config)
    est.update(Measurement(t_ns=0, depth_m=5.0, ego_velocity_mps=1.2))
    predicted = est.update(Measurement(t_ns=500 * MS, ego_velocity_mps=1.2))
    assert predicted.distance_m == pytest.approx(5.0 + 0.5 * 1.2, abs=1e-12)
    assert predicted.rate_mps == pytest.approx(1.2, abs=1e-12)
