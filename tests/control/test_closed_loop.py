"""The closed-loop following simulation: drone dynamics, the sensor on relative poses, the
loop's convergence, determinism, and the `follow-sim` command."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from cbgraph.cli.main import main
from cbgraph.config import Config
from cbgraph.control import VelocityCommand
from cbgraph.pipeline.follow import run_closed_loop, simulate_follow
from cbgraph.sim.closed_loop import (
    ClosedLoopSensor,
    DroneState,
    RelativePose,
    follow_metrics,
)
from cbgraph.sim.run import PAPER_FRONTEND, simulate
from cbgraph.sim.scenarios import Trajectory


def still_person(z_m: float, duration_s: float, rate_hz: float = 30.0) -> Trajectory:
    n = int(duration_s * rate_hz) + 1
    t_ns = np.rint(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)
    zeros = np.zeros(n)
    return Trajectory("still", t_ns, np.full(n, z_m), zeros, zeros, zeros, zeros, outdoor=True)


def cmd(vx: float = 0.0, vz: float = 0.0, yaw_rate: float = 0.0) -> VelocityCommand:
    return VelocityCommand(0, vx, 0.0, vz, yaw_rate, "tracking", False, False, 0.0, 5.0)


def test_drone_first_order_response_hand_worked() -> None:
    # tau = 0.5 s, dt = 0.5 s, from rest, command 1 m/s forward:
    # v = 1 - e^-1 = 0.63212; x = 1*0.5 - 1*0.5*(1 - e^-1) = 0.5 - 0.31606 = 0.18394.
    d = DroneState()
    d.step(cmd(vx=1.0), 0.5, 0.5, 0.2)
    assert d.vx_mps == pytest.approx(1 - math.exp(-1))
    assert d.x_m == pytest.approx(0.5 - 0.5 * (1 - math.exp(-1)))
    assert (d.y_m, d.vy_mps, d.alt_m) == (0.0, 0.0, 0.0)
    # Facing +Y (heading 90 deg), forward is world +Y; a FRD vz of -1 (up) raises altitude.
    d = DroneState(heading_rad=math.pi / 2)
    d.step(cmd(vx=1.0, vz=-1.0), 0.5, 0.5, 0.2)
    assert d.vy_mps == pytest.approx(1 - math.exp(-1))
    assert d.vx_mps == pytest.approx(0.0, abs=1e-12)
    assert d.vup_mps == pytest.approx(1 - math.exp(-1))
    # Yaw: tau 0.2 s, 1 rad/s for 0.2 s: heading += 0.2 - 0.2*(1 - e^-1).
    d = DroneState()
    d.step(cmd(yaw_rate=1.0), 0.2, 0.5, 0.2)
    assert d.heading_rad == pytest.approx(0.2 - 0.2 * (1 - math.exp(-1)))


def test_sensor_on_open_loop_poses_matches_the_sims_measurements() -> None:
    # With the drone still at the start, the relative poses are the scenario's own, so the
    # closed-loop sensor must read what the sim's open-loop fast path reads (same person,
    # jitter, lean, depth errors). Detections and confidences are the loop's own draws, so
    # compare where both detected; fast-motion outliers are switched off (also own draws).
    base = Config()
    sim_cfg = replace(base.sim, depth=replace(base.sim.depth, motion_outlier_per_mps=0.0))
    run = simulate("continuous", seed=3, config=sim_cfg, max_duration_s=12.0)
    reference = run.measurements()
    sensor = ClosedLoopSensor(run)
    tr = run.trajectory
    compared = 0
    for k in range(run.n_frames):
        pose = RelativePose(
            float(tr.x_m[k]),
            float(tr.y_m[k]),
            float(tr.z_m[k]),
            float(run.pitch_rad[k]),
            float(tr.yaw_rad[k]),
        )
        m, target_u = sensor.observe(k, int(tr.t_ns[k]), pose)
        ref = reference[k]
        if m.has_keypoint and ref.has_keypoint:
            compared += 1
            assert m.keypoint_m == ref.keypoint_m
            assert m.depth_m == ref.depth_m
            assert m.depth_valid_count == ref.depth_valid_count
            assert target_u is not None and abs(target_u - run.camera.cx_px) < 40.0
    assert compared > 0.9 * run.n_frames


@pytest.mark.parametrize("start_m", [8.0, 3.5])
def test_perfect_estimator_converges_to_set_point_on_a_still_person(start_m: float) -> None:
    config = Config()
    run = run_closed_loop(config, still_person(start_m, 20.0), estimator="truth", seed=0)
    tail = run.true_distance_m[-60:]  # the last 2 s
    assert np.max(np.abs(tail - config.control.setpoint_m)) < 0.02
    assert abs(run.drone_forward_mps[-1]) < 0.02
    # Approaching from 8 m or backing off from 3.5 m: never inside the minimum distance.
    assert np.min(run.true_distance_m) >= config.control.min_distance_m
    # The ego velocity handed to the estimator is the drone's motion away from the person.
    np.testing.assert_allclose(run.ego_velocity_mps, -run.drone_forward_mps)


def test_the_loop_reads_through_the_configs_own_front_end() -> None:
    # The oracle flies the same path whatever the readings, so the readings alone differ:
    # the config's front end (the median along the S-H line) unless one is passed, and the
    # paper's (the mean, `PAPER_FRONTEND`) when it is the config's or is passed.
    config = Config()
    assert config.frontend.depth.statistic == "median"
    person = still_person(6.0, 4.0)
    own = run_closed_loop(config, person, estimator="truth", seed=2)
    passed = run_closed_loop(config, person, estimator="truth", seed=2, frontend=PAPER_FRONTEND)
    paper = run_closed_loop(
        replace(config, frontend=PAPER_FRONTEND), person, estimator="truth", seed=2
    )
    np.testing.assert_array_equal(own.true_distance_m, paper.true_distance_m)
    np.testing.assert_array_equal(passed.depth_m, paper.depth_m)
    both = np.isfinite(own.depth_m) & np.isfinite(paper.depth_m)
    assert both.sum() > 100
    assert np.any(own.depth_m[both] != paper.depth_m[both])


def test_closed_loop_with_an_estimator_is_deterministic_by_seed() -> None:
    config = Config()
    a = simulate_follow(config, "outdoor_walk", estimator="ekf", seed=5, max_duration_s=6.0)
    b = simulate_follow(config, "outdoor_walk", estimator="ekf", seed=5, max_duration_s=6.0)
    c = simulate_follow(config, "outdoor_walk", estimator="ekf", seed=6, max_duration_s=6.0)
    np.testing.assert_array_equal(a.true_distance_m, b.true_distance_m)
    np.testing.assert_array_equal(a.estimate_m, b.estimate_m)
    assert a.commands == b.commands
    assert not np.array_equal(a.estimate_m, c.estimate_m)


def test_metrics_hand_worked() -> None:
    # 3 frames at 1 Hz: ranges 2.5, 5, 11 m; each frame counts 1 s (the last one period).
    config = Config()
    run = run_closed_loop(config, still_person(5.0, 2.0, rate_hz=1.0), estimator="truth")
    run = replace(
        run,
        true_distance_m=np.array([2.5, 5.0, 11.0]),
        range_m=np.array([2.5, 5.0, 11.0]),
        rate_mps=np.array([1.0, 3.5, 5.0]),
        rate_hz=1.0,
    )
    m = follow_metrics(run)
    # RMSE from 5 m: sqrt((2.5^2 + 0 + 6^2) / 3) = sqrt(42.25 / 3) = 3.7528
    assert m.setpoint_rmse_m == pytest.approx(math.sqrt(42.25 / 3))
    assert (m.min_distance_m, m.max_distance_m, m.below_s, m.above_s) == (2.5, 11.0, 1.0, 1.0)
    assert m.commands == 3 and m.stale_commands == 0
    # True rates 2.5 and 6 m/s over the two intervals (the first frame has none), the
    # estimate's 3.5 and 5: sqrt((1^2 + 1^2) / 2) = 1.
    assert m.rate_rmse_mps == pytest.approx(1.0)
    # A frame without an estimate (NaN rate) drops out: only the last one, 1 m/s off.
    gap = follow_metrics(replace(run, rate_mps=np.array([1.0, math.nan, 5.0])))
    assert gap.rate_rmse_mps == pytest.approx(1.0)
    # Errors 0 and 2 m/s: sqrt(4 / 2).
    exact = follow_metrics(replace(run, rate_mps=np.array([1.0, 2.5, 8.0])))
    assert exact.rate_rmse_mps == pytest.approx(math.sqrt(2.0))


def test_the_oracles_rate_is_the_true_distances() -> None:
    """The `truth` estimator's rate is the backward difference the rate RMSE judges by (0);
    an estimator's is not."""
    config = Config()
    truth = simulate_follow(config, "outdoor_walk", estimator="truth", seed=1, max_duration_s=4.0)
    assert follow_metrics(truth).rate_rmse_mps == pytest.approx(0.0, abs=1e-9)
    ekf = simulate_follow(config, "outdoor_walk", estimator="ekf", seed=1, max_duration_s=4.0)
    assert 0.05 < follow_metrics(ekf).rate_rmse_mps < 2.0


def test_follow_sim_command_writes_csv_and_plot(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    rc = main(["follow-sim", "--estimator", "ekf", "--duration", "3", "--output", str(tmp_path)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "set-point RMSE" in printed and "minimum distance" in printed
    assert "rate RMSE" in printed
    assert "time outside 3-10 m" in printed
    with (tmp_path / "follow.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 91  # 3 s at 30 Hz, both ends
    assert float(rows[0]["true_distance_m"]) == pytest.approx(5.0)
    assert rows[0]["cmd_reason"] in ("tracking", "hold")
    assert "rate_mps" in rows[0]
    assert (tmp_path / "follow.png").stat().st_size > 10_000


def test_follow_sim_rejects_unknown_names(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["follow-sim", "--estimator", "kalman", "--output", "/tmp/unused"]) == 2
    err = capsys.readouterr().err
    assert "--estimator: unknown estimator 'kalman'; known: ekf, smoother, truth" in err
    assert main(["follow-sim", "--scenario", "moon", "--output", "/tmp/unused"]) == 2
    assert "--scenario: unknown scenario 'moon'; known scenarios:" in capsys.readouterr().err


def test_with_the_scale_the_smoothers_sigma_stays_bounded_past_the_teaching_range() -> None:
    """The drone holds the person at 5 m, past `teach_max_depth_m` (4 m), so no frame after
    the first half second teaches the scale. The rows that kept s fixed there (orthogonal to
    s) never let a reading shrink Cov(p, s), the motion model pumped it, and the reported
    sigma grew from 0.06 m to 0.46 m in 4 s (0.9 m in 8 s; then one depth reading swung the
    estimate by a metre). Now each reading is of p alone."""
    from cbgraph.config import load_config

    config = load_config("default")
    # The density the bound was measured with (default.yaml's is 3 m/s^2 now: its honest
    # growth over 0.3 s without a reading, sqrt(q t^3 / 3), is 0.28 m): the regression is
    # the scale's rows, not the motion model's.
    smoother = replace(config.estimator.smoother, accel_sigma_mps2=1.0)
    # Nor the overshoot's floor while the scale is untaught (default.yaml's 0.15 m per metre
    # since 2026-12-23), which widens the sigma at 5 m on purpose (bounded below).
    depth_noise = replace(config.estimator.depth_noise, overshoot_untaught_sigma_per_m=0.0)
    config = replace(
        config,
        estimator=replace(
            config.estimator,
            scale=replace(config.estimator.scale, enabled=True),
            smoother=smoother,
            depth_noise=depth_noise,
        ),
    )
    run = simulate_follow(
        config, "outdoor_postures", estimator="smoother", seed=4, max_duration_s=4.0
    )
    sigma = run.sigma_m[np.isfinite(run.sigma_m)]
    assert len(sigma) > 100
    assert float(sigma.max()) < 0.2, float(sigma.max())
    assert float(sigma[-30:].mean()) < 0.12
    # With the floor (default.yaml's): wider by what the untaught overshoot adds at 5 m.
    config = replace(
        config,
        estimator=replace(
            config.estimator,
            depth_noise=replace(depth_noise, overshoot_untaught_sigma_per_m=0.15),
        ),
    )
    run = simulate_follow(
        config, "outdoor_postures", estimator="smoother", seed=4, max_duration_s=4.0
    )
    floored = run.sigma_m[np.isfinite(run.sigma_m)]
    assert float(floored.max()) < 0.25, float(floored.max())
    assert float(floored.max()) > float(sigma.max())
