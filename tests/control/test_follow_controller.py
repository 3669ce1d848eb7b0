"""The follow controller against hand-worked values, its guards as properties, its errors."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbgraph.camera import CameraIntrinsics, D435I_COLOR_640x480
from cbgraph.control import (
    MAV_FRAME_BODY_NED,
    VELOCITY_YAW_RATE_TYPE_MASK,
    ControlConfig,
    ControlError,
    FollowController,
    VelocityCommand,
    bearing_rad,
)
from estimators.records import Estimate

K: CameraIntrinsics = D435I_COLOR_640x480  # fx = 612 px, cx = 320 px
MS = 1_000_000  # nanoseconds per millisecond


def est(
    t_ns: int, d_m: float, rate_mps: float = 0.0, sigma_m: float = 0.1, used: bool = True
) -> Estimate:
    return Estimate(t_ns, d_m, rate_mps, sigma_m**2, depth_used=used)


# Gains chosen so each term is easy to follow by hand; no feedforward.
STEP_CFG = ControlConfig(
    kp_per_s=0.5,
    ki_per_s2=0.1,
    kd=0.2,
    ego_feedforward=0.0,
    integral_limit_m_s=10.0,
    integral_band_m=100.0,
    max_speed_mps=1.0,
    max_accel_mps2=3.0,  # 0.3 m/s per 0.1 s command
)


def test_step_in_distance_hand_worked() -> None:
    ctl = FollowController(STEP_CFG, K)
    # k=0, t=0: d=5.0, e=0. First command: dt=0, so no integration and no change allowed
    # from the initial 0 m/s: vx = 0.
    c0 = ctl.step(0, est(0, 5.0))
    assert (c0.vx_mps, c0.p_term_mps, c0.i_term_mps, c0.d_term_mps) == (0.0, 0.0, 0.0, 0.0)
    assert c0.reason == "tracking"

    # k=1, t=0.1 s: step to d=5.6, e=+0.6. integral candidate 0 + 0.6*0.1 = 0.06 m s.
    # P = 0.5*0.6 = 0.3; I = 0.1*0.06 = 0.006; D = 0.2*0 = 0; raw = 0.306 m/s.
    # Speed limit 1.0 passes it; accel limit 3.0*0.1 = 0.3 caps the change: vx = 0.3.
    # The limit cut the output in the error's direction, so the integral is NOT updated.
    c1 = ctl.step(100 * MS, est(100 * MS, 5.6))
    assert c1.p_term_mps == pytest.approx(0.3)
    assert c1.i_term_mps == pytest.approx(0.006)
    assert c1.d_term_mps == 0.0
    assert c1.vx_mps == pytest.approx(0.3)
    assert ctl.integral_m_s == 0.0

    # k=2, t=0.2 s: same reading. candidate 0 + 0.06 = 0.06; raw = 0.306 again; change
    # from 0.3 is 0.006 < 0.3: vx = 0.306, not limited, so the integral becomes 0.06.
    c2 = ctl.step(200 * MS, est(200 * MS, 5.6))
    assert c2.vx_mps == pytest.approx(0.306)
    assert ctl.integral_m_s == pytest.approx(0.06)

    # k=3, t=0.3 s: d=5.4 closing at 2 m/s. e=0.4; candidate 0.06 + 0.04 = 0.10.
    # P = 0.2; I = 0.1*0.10 = 0.01; D = 0.2*(-2) = -0.4; raw = -0.19.
    # Accel: 0.306 + clip(-0.496, 0.3) = 0.006. Limited, but against the error's sign
    # (raw - vx = -0.196 while e > 0), so the integral still integrates: 0.10.
    c3 = ctl.step(300 * MS, est(300 * MS, 5.4, rate_mps=-2.0))
    assert (c3.p_term_mps, c3.i_term_mps, c3.d_term_mps) == pytest.approx((0.2, 0.01, -0.4))
    assert c3.vx_mps == pytest.approx(0.006)
    assert ctl.integral_m_s == pytest.approx(0.10)

    # k=4, t=0.4 s: closing at 20 m/s. candidate 0.14; P 0.2, I 0.014, D -4.0: raw -3.786,
    # speed limit -1.0, accel 0.006 + clip(-1.006, 0.3) = -0.294.
    c4 = ctl.step(400 * MS, est(400 * MS, 5.4, rate_mps=-20.0))
    assert c4.vx_mps == pytest.approx(-0.294)
    assert ctl.integral_m_s == pytest.approx(0.14)
    assert c4.reason == "tracking" and not c4.stale and not c4.uncertain


def test_speed_limit_and_integral_freeze() -> None:
    # A large error saturates the speed: P = 0.5*10 = 5 m/s is limited to 1 m/s; the
    # integral does not wind up while the output stays saturated.
    cfg = replace(STEP_CFG, max_accel_mps2=100.0)
    ctl = FollowController(cfg, K)
    ctl.step(0, est(0, 15.0))
    for k in range(1, 6):
        c = ctl.step(k * 100 * MS, est(k * 100 * MS, 15.0))
        assert c.vx_mps == pytest.approx(1.0)
    assert ctl.integral_m_s == 0.0


def test_integral_clamped_at_its_limit() -> None:
    # I only (kp = kd = 0), e = +1 m, dt = 0.1 s: the integral grows 0.1 per step and
    # stops at integral_limit_m_s = 0.35; vx = ki * integral.
    cfg = replace(
        STEP_CFG, kp_per_s=0.0, kd=0.0, ki_per_s2=1.0, integral_limit_m_s=0.35, max_accel_mps2=100.0
    )
    ctl = FollowController(cfg, K)
    expected = [0.0, 0.1, 0.2, 0.3, 0.35, 0.35]
    for k, integral in enumerate(expected):
        c = ctl.step(k * 100 * MS, est(k * 100 * MS, 6.0))
        assert ctl.integral_m_s == pytest.approx(integral)
        assert c.vx_mps == pytest.approx(integral)


def test_integral_only_within_its_band() -> None:
    # integral_band_m = 0.5: e = +2 m is not integrated, e = +0.4 m is (0.4 * 0.1 = 0.04).
    cfg = replace(STEP_CFG, integral_band_m=0.5, max_accel_mps2=100.0, max_speed_mps=10.0)
    ctl = FollowController(cfg, K)
    ctl.step(0, est(0, 7.0))
    ctl.step(100 * MS, est(100 * MS, 7.0))
    assert ctl.integral_m_s == 0.0
    ctl.step(200 * MS, est(200 * MS, 5.4))
    assert ctl.integral_m_s == pytest.approx(0.04)


def test_ego_feedforward_term() -> None:
    # The drone moving away from the person at 1 m/s is flying backwards: its forward
    # speed is -1 m/s, and ff = 0.6 * -1 = -0.6 m/s.
    ctl = FollowController(replace(STEP_CFG, ego_feedforward=0.6), K)
    c = ctl.step(0, est(0, 5.0), ego_velocity_mps=1.0)
    assert c.ff_term_mps == pytest.approx(-0.6)


def test_minimum_distance_guard_blocks_approach_and_allows_back_off() -> None:
    cfg = ControlConfig(max_accel_mps2=100.0)
    ctl = FollowController(cfg, K)
    ctl.step(0, est(0, 5.0))
    # d = 6 m is above the set point (PID would approach) but 6 - 2*1.6 = 2.8 < 3 m.
    c = ctl.step(100 * MS, Estimate(100 * MS, 6.0, 0.0, 0.9**2, depth_used=True))
    assert c.reason == "tracking"  # sigma 0.9 -> 6 - 1.8 = 4.2: no guard
    c = ctl.step(200 * MS, Estimate(200 * MS, 6.0, 0.0, 1.6**2, depth_used=True))
    # sigma 1.6 > max_sigma_m 1.0: uncertain, so hold (which never approaches either).
    assert c.reason == "hold" and c.uncertain and c.vx_mps <= 0.0
    cfg2 = replace(cfg, max_sigma_m=2.0)
    ctl = FollowController(cfg2, K)
    ctl.step(0, est(0, 5.0))
    c = ctl.step(100 * MS, Estimate(100 * MS, 6.0, 0.0, 1.6**2, depth_used=True))
    assert c.reason == "min_distance_guard" and c.vx_mps == 0.0 and c.p_term_mps > 0
    # Inside the minimum distance the PID backs off and the guard lets it.
    c = ctl.step(200 * MS, est(200 * MS, 2.0))
    assert c.reason == "min_distance_guard" and c.vx_mps < 0.0


def test_guard_lookahead_judges_the_distance_ahead_at_the_closing_rate() -> None:
    """guard_lookahead_s 0.5: at 4 m closing at 2.5 m/s the guard sees 4 - 1.25 = 2.75 m
    (< 3 m) and blocks the approach; at 4 m opening at 1 m/s it sees 4 m; with no
    lookahead, 4 m closing passes. An opening rate never relaxes the guard: at 3.05 m
    opening at 1 m/s it sees 3.05 - 2 sigma = 2.95 m (3.55 - 0.1 would pass)."""
    sigma2 = 0.05**2  # 2 sigma = 0.1 m
    for lookahead, d, setpoint, rate, reason in (
        (0.5, 4.0, 3.5, -2.5, "min_distance_guard"),
        (0.5, 4.0, 3.5, 1.0, "tracking"),
        (0.0, 4.0, 3.5, -2.5, "tracking"),
        (0.5, 3.05, 3.01, 1.0, "min_distance_guard"),
    ):
        cfg = ControlConfig(
            max_accel_mps2=100.0, setpoint_m=setpoint, kd=0.0, ki_per_s2=0.0,
            guard_lookahead_s=lookahead,
        )  # fmt: skip
        ctl = FollowController(cfg, K)
        ctl.step(0, Estimate(0, d, rate, sigma2, depth_used=True))
        c = ctl.step(100 * MS, Estimate(100 * MS, d, rate, sigma2, depth_used=True))
        # The PID approaches at kp (d - set point) unless the guard clips it to 0.
        approach = d - setpoint
        assert c.reason == reason and c.p_term_mps == pytest.approx(approach)
        assert c.vx_mps == (0.0 if reason == "min_distance_guard" else pytest.approx(approach))


def test_stale_estimate_holds_then_backs_off_then_holds() -> None:
    cfg = ControlConfig(
        max_estimate_age_s=0.5,
        hold_timeout_s=1.0,
        lost_action="back_off",
        back_off_speed_mps=0.5,
        lost_action_max_s=2.0,
        max_accel_mps2=100.0,
    )
    ctl = FollowController(cfg, K)
    ctl.step(0, est(0, 9.0))
    c = ctl.step(100 * MS, est(100 * MS, 9.0))
    assert c.vx_mps > 0  # approaching a far person
    reasons = {}
    for k in range(2, 50):
        t = k * 100 * MS
        # The estimator keeps predicting (far, confident) but uses no reading.
        c = ctl.step(t, Estimate(t, 9.0, 0.0, 0.01, depth_used=False, keypoint_used=False))
        reasons[k] = c.reason
        age = (k - 1) * 0.1
        assert c.estimate_age_s == pytest.approx(age)
        assert c.stale == (k >= 7)
        if c.stale:
            assert not c.approaches
    # Stale from k=7 (age 0.6 s): tracking before, though with no new reading, vx > 0 there.
    assert reasons[6] == "tracking"
    # Degraded since k=7: hold up to 1.0 s (k=17), back off for 2 s (k=18..37), hold after.
    assert [reasons[k] for k in (7, 17)] == ["hold", "hold"]
    assert [reasons[k] for k in (18, 37)] == ["back_off", "back_off"]
    assert reasons[38] == "hold"
    # A fresh reading resumes tracking.
    c = ctl.step(5 * 10**9, est(5 * 10**9, 9.0))
    assert c.reason == "tracking" and not c.stale


def test_climb_action_commands_up_in_frd() -> None:
    cfg = ControlConfig(
        hold_timeout_s=0.2, lost_action="climb", climb_speed_mps=0.5, max_accel_mps2=100.0
    )
    ctl = FollowController(cfg, K)
    cmds = [ctl.step(k * 100 * MS, None) for k in range(6)]
    assert [c.reason for c in cmds] == ["hold", "hold", "hold", "climb", "climb", "climb"]
    assert cmds[-1].vz_mps == pytest.approx(-0.5)  # FRD: z down, so climbing is negative
    assert all(c.stale and c.vx_mps == 0.0 for c in cmds)


def test_uninitialized_estimate_is_stale() -> None:
    ctl = FollowController(ControlConfig(), K)
    c = ctl.step(0, Estimate.uninitialized(0))
    assert c.stale and c.reason == "hold" and math.isnan(c.distance_m)
    assert c.estimate_age_s == math.inf


@pytest.mark.parametrize(
    ("bearing", "expected_rps"),
    [(0.2, 0.3), (-0.2, -0.3), (0.0, 0.0), (0.9, 1.0), (-0.9, -1.0)],
)
def test_yaw_rate_sign_and_magnitude(bearing: float, expected_rps: float) -> None:
    # u = cx + fx tan(bearing): yaw = 1.5 * bearing, limited to 1 rad/s; a target right
    # of centre gives a positive (clockwise from above, turn right) FRD yaw rate.
    u = K.cx_px + K.fx_px * math.tan(bearing)
    assert bearing_rad(u, K) == pytest.approx(bearing)
    ctl = FollowController(ControlConfig(), K)
    c = ctl.step(0, est(0, 5.0), target_u_px=u)
    assert c.yaw_rate_rps == pytest.approx(expected_rps)
    assert ctl.step(1, est(1, 5.0), target_u_px=None).yaw_rate_rps == 0.0


def test_command_frames_for_the_flight_stack() -> None:
    c = VelocityCommand(0, 1.0, 0.5, -0.2, 0.1, "tracking", False, False, 0.0, 5.0)
    # Facing east (yaw = +90 deg): forward (1 m/s) is east, right (0.5 m/s) is south.
    n, e, d, yawspeed = c.to_local_ned(math.pi / 2)
    assert (n, e, d, yawspeed) == pytest.approx((-0.5, 1.0, -0.2, 0.1))
    fields = c.mavlink_fields()
    assert fields["coordinate_frame"] == MAV_FRAME_BODY_NED == 8
    assert fields["type_mask"] == VELOCITY_YAW_RATE_TYPE_MASK == 0b0000_0101_1100_0111


def test_bad_stamps_and_future_estimates_are_errors() -> None:
    ctl = FollowController(ControlConfig(), K)
    ctl.step(1000, est(1000, 5.0))
    with pytest.raises(
        ControlError, match=r"^duplicate stamp: 1000 ns is not after the previous command 1000 ns$"
    ):
        ctl.step(1000, est(1000, 5.0))
    with pytest.raises(
        ControlError, match=r"^backwards stamp: 999 ns is not after the previous command 1000 ns$"
    ):
        ctl.step(999, est(999, 5.0))
    with pytest.raises(
        ControlError, match=r"^estimate stamp 3000 ns is after the command stamp 2000 ns$"
    ):
        ctl.step(2000, est(3000, 5.0))
    with pytest.raises(
        ControlError, match=r"^command stamp must be an integer number of nanoseconds, got 1.5$"
    ):
        ctl.step(1.5, None)  # type: ignore[arg-type]


def test_config_rejects_set_point_inside_minimum() -> None:
    with pytest.raises(
        ValueError, match=r"^setpoint_m \(2.0\) must be above min_distance_m \(3.0\)$"
    ):
        ControlConfig(setpoint_m=2.0)
    with pytest.raises(ValueError, match=r"^max_accel_mps2 must be a positive number, got 0.0$"):
        ControlConfig(max_accel_mps2=0.0)


frames = st.lists(
    st.tuples(
        st.integers(1 * MS, 1000 * MS),  # dt
        st.one_of(st.none(), st.floats(0.05, 30.0)),  # distance (None: uninitialized)
        st.floats(0.0, 5.0),  # sigma
        st.floats(-15.0, 15.0),  # rate
        st.booleans(),  # used a reading
        st.one_of(st.none(), st.floats(-5.0, 5.0)),  # ego velocity
        st.one_of(st.none(), st.floats(-200.0, 900.0)),  # target u
    ),
    min_size=1,
    max_size=60,
)


@settings(max_examples=300, deadline=None)
@given(
    frames=frames, k_sigma=st.floats(0.0, 3.0), lost=st.sampled_from(["hold", "back_off", "climb"])
)
def test_guard_and_staleness_never_approach(frames: list, k_sigma: float, lost: str) -> None:
    cfg = ControlConfig(guard_sigma_k=k_sigma, lost_action=lost, max_sigma_m=2.0)  # type: ignore[arg-type]
    ctl = FollowController(cfg, K)
    t = 0
    last_reading: int | None = None
    for dt, d, sigma, rate, used, ego, u in frames:
        t += dt
        if d is None:
            e = Estimate.uninitialized(t)
        else:
            e = Estimate(t, d, rate, sigma**2, depth_used=used)
            if used:
                last_reading = t
        c = ctl.step(t, e, target_u_px=u, ego_velocity_mps=ego)
        stale = (
            d is None or last_reading is None or (t - last_reading) / 1e9 > cfg.max_estimate_age_s
        )
        assert c.stale == stale
        if d is not None and (d < cfg.min_distance_m or d - k_sigma * sigma < cfg.min_distance_m):
            assert not c.approaches, c
        if stale or sigma > cfg.max_sigma_m:
            assert not c.approaches, c
            assert c.reason in ("hold", "back_off", "climb")
        assert abs(c.vx_mps) <= cfg.max_speed_mps + 1e-12
        assert abs(c.yaw_rate_rps) <= cfg.max_yaw_rate_rps


def test_control_section_loads_from_yaml_with_errors_naming_file_and_key(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from cbgraph.config import ConfigError, load_config

    good = tmp_path / "good.yaml"
    good.write_text(
        "control:\n  setpoint_m: 6.0\n  lost_action: climb\n"
        "  drone:\n    velocity_time_constant_s: 0.3\n"
    )
    cfg = load_config(good).control
    assert (cfg.setpoint_m, cfg.lost_action, cfg.drone.velocity_time_constant_s) == (
        6.0,
        "climb",
        0.3,
    )
    bad = tmp_path / "bad.yaml"
    bad.write_text("control:\n  lost_action: land\n")
    with pytest.raises(
        ConfigError,
        match=rf"^{bad}: control.lost_action: 'land' is not one of 'hold', 'back_off', 'climb'$",
    ):
        load_config(bad)


@pytest.mark.parametrize("status", ["coasting", "lost"])
def test_a_coasting_or_lost_estimate_never_brings_the_drone_closer(status: str) -> None:
    """The frame loop's verdict overrides a recent reading stamp: far from the set point,
    a tracking estimate approaches, the same estimate marked coasting or lost holds."""

    def fly(status_now: str) -> object:
        ctl = FollowController(ControlConfig(), K)
        ctl.step(0, replace(est(0, 12.0), status="tracking"))
        return ctl.step(100 * MS, replace(est(100 * MS, 12.0), status=status_now))

    tracking = fly("tracking")
    assert tracking.reason == "tracking" and tracking.vx_mps > 0  # type: ignore[attr-defined]
    held = fly(status)
    assert held.stale and held.reason == "hold" and held.vx_mps == 0.0  # type: ignore[attr-defined]
