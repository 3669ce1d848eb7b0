"""The self-calibrating person scale (`scale.enabled`): the keypoint model h(p, s) = p / s and
its Jacobian, the EKF's three-state filter against an independent numpy EKF, convergence on
a simulated run, the consider (frozen) update beyond the teaching range, and the reset on a
change of target.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from estimators.config import (
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    KeypointCheckConfig,
    KeypointNoiseConfig,
    ScaleConfig,
)
from estimators.ekf import PaperEkf
from estimators.records import Measurement
from estimators.scale import (
    TargetWatch,
    keypoint_jacobian,
    keypoint_model,
    teach_inflation,
)

MS = 1_000_000
DT_NS = 33 * MS


def scaled_config(**scale: object) -> EstimatorConfig:
    """keypoint_measurement EKF, no gate, constant sigmas (depth 0.05 m, keypoint 0.2 m)."""
    return EstimatorConfig(
        kind="ekf",
        gate=GateConfig(kind="none"),
        depth_noise=DepthNoiseConfig(kind="paper", paper_variance_m2=0.05**2),
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=0.2),
        ekf=EkfConfig(variant="keypoint_measurement"),
        scale=ScaleConfig(enabled=True, **scale),  # type: ignore[arg-type]
    )


# --- the measurement model ---------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(
    p_m=st.floats(0.3, 30.0),
    scale=st.floats(0.5, 1.5),
)
def test_keypoint_jacobian_matches_central_differences(p_m: float, scale: float) -> None:
    h = 1e-6
    dh_dp, dh_ds = keypoint_jacobian(p_m, scale)
    num_dp = (keypoint_model(p_m + h, scale) - keypoint_model(p_m - h, scale)) / (2 * h)
    num_ds = (keypoint_model(p_m, scale + h) - keypoint_model(p_m, scale - h)) / (2 * h)
    assert dh_dp == pytest.approx(num_dp, rel=1e-6)
    assert dh_ds == pytest.approx(num_ds, rel=1e-6)


def test_keypoint_model_hand_values() -> None:
    # A person 10% taller than assumed at 5.5 m: the pinhole model reads 5.5 / 1.1 = 5 m.
    assert keypoint_model(5.5, 1.1) == pytest.approx(5.0)
    # dh/dp = 1 / 1.1, dh/ds = -5.5 / 1.21 = -4.545...
    assert keypoint_jacobian(5.5, 1.1) == pytest.approx((1 / 1.1, -5.5 / 1.21))


# --- an independent EKF --------------------------------------------------------------------


def reference_ekf(
    config: EstimatorConfig, stream: list[Measurement]
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Textbook EKF on [p, v, s] with 3x3 numpy matrices (no gate): F, Q, Joseph-form
    updates, the keypoint h = p / s linearised after the depth update, and the s row of
    every gain zeroed on frames without a used depth within the teaching range; a teaching
    keypoint's variance times (1 + phi) / (1 - phi), phi = exp(-dt / tau), with tau =
    `teach_correlation_s` > 0 (1 on the first frame)."""
    ekf, sc = config.ekf, config.scale
    R_d = config.depth_noise.paper_variance_m2
    R_k = config.keypoint_noise.sigma_m**2
    out = []
    x: NDArray[np.float64] | None = None
    P = np.zeros((3, 3))
    last_t = 0

    def update(x, P, H, y, R, freeze):  # type: ignore[no-untyped-def]
        S = H @ P @ H + R
        K = P @ H / S
        if freeze:
            K[2] = 0.0
        A = np.eye(3) - np.outer(K, H)
        return x + K * y, A @ P @ A.T + R * np.outer(K, K)

    for m in stream:
        teach = m.depth_m is not None and m.depth_m <= sc.teach_max_depth_m
        inflation = 1.0
        if x is None:
            assert m.depth_m is not None
            x = np.array([m.depth_m, 0.0, sc.initial])
            P = np.diag(
                [ekf.initial_variance_m2, ekf.initial_rate_variance_m2ps2, sc.initial_sigma**2]
            )
        else:
            dt = (m.t_ns - last_t) * 1e-9
            if sc.teach_correlation_s > 0:
                phi = math.exp(-dt / sc.teach_correlation_s)
                inflation = (1 + phi) / (1 - phi)
            F = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            Q = np.diag([ekf.q_p_m2, ekf.q_v_m2ps2, sc.random_walk_sigma_per_sqrt_s**2 * dt])
            x, P = F @ x, F @ P @ F.T + Q
            if m.depth_m is not None:
                x, P = update(x, P, np.array([1.0, 0.0, 0.0]), m.depth_m - x[0], R_d, not teach)
        if m.keypoint_m is not None:
            H = np.array([1.0 / x[2], 0.0, -x[0] / x[2] ** 2])
            R = R_k * inflation if teach else R_k
            x, P = update(x, P, H, m.keypoint_m - x[0] / x[2], R, not teach)
        last_t = m.t_ns
        out.append((x.copy(), P.copy()))
    return out


def synthetic_stream(seed: int, n: int, true_scale: float) -> list[Measurement]:
    """A walk from 2 m to 8 m and back; depth N(0, 0.05^2) (missing beyond 7 m and on every
    9th frame); keypoint = truth / s (1 + N(0, 0.02^2)), missing on every 13th frame."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        truth = 5.0 - 3.0 * math.cos(2 * math.pi * k / n)
        depth = None if (k % 9 == 8 or truth > 7.0) else float(truth + rng.normal(0, 0.05))
        if k == 0:
            depth = float(truth)
        kp = None if k % 13 == 12 else float(truth / true_scale * (1 + rng.normal(0, 0.02)))
        out.append(Measurement(t_ns=k * DT_NS, depth_m=depth, keypoint_m=kp))
    return out


@pytest.mark.parametrize("teach_correlation_s", [0.0, 1.0])
def test_scaled_ekf_matches_an_independent_numpy_ekf(teach_correlation_s: float) -> None:
    config = scaled_config(
        random_walk_sigma_per_sqrt_s=0.01,
        keypoint_relative=None,
        teach_correlation_s=teach_correlation_s,
    )
    stream = synthetic_stream(seed=3, n=400, true_scale=1.12)
    ekf = PaperEkf(config)
    reference = reference_ekf(config, stream)
    for m, (x, P) in zip(stream, reference, strict=True):
        est = ekf.update(m)
        scale = ekf.scale_estimate
        assert scale is not None
        got = np.array([est.distance_m, est.rate_mps, scale[0]])
        np.testing.assert_allclose(got, x, rtol=1e-9, atol=1e-12)
        assert est.variance_m2 == pytest.approx(P[0, 0], rel=1e-9)
        assert scale[1] == pytest.approx(math.sqrt(P[2, 2]), rel=1e-9)
        state = ekf.state
        assert state is not None
        np.testing.assert_allclose(state[1], P[:2, :2], rtol=1e-9, atol=1e-12)


def test_teach_inflation_hand_values() -> None:
    # (1 + e^-x) / (1 - e^-x) with x = dt / tau: 30 Hz and tau = 1 s, x = 1/30, e^-x =
    # 0.9672161 -> 1.9672161 / 0.0327839 = 60.0056 (2 tau / dt = 60); x = 1: 1.3678794 /
    # 0.6321206 = 2.1639534; a track's first frame and tau = 0: 1.
    one_s = ScaleConfig(teach_correlation_s=1.0)
    assert teach_inflation(one_s, 1 / 30) == pytest.approx(60.0056, abs=1e-4)
    assert teach_inflation(one_s, 1.0) == pytest.approx(2.1639534, abs=1e-7)
    assert teach_inflation(one_s, None) == 1.0
    assert teach_inflation(ScaleConfig(), 1 / 30) == 1.0


def test_with_a_known_scale_it_is_the_fixed_scale_filter() -> None:
    # A prior sigma of 1e-9 and no random walk pin s = 1: the three-state filter must equal
    # the two-state keypoint_measurement EKF (h = p), frame by frame.
    scaled = PaperEkf(
        scaled_config(initial_sigma=1e-9, random_walk_sigma_per_sqrt_s=0.0, keypoint_relative=None)
    )
    fixed = PaperEkf(dataclasses.replace(scaled.config, scale=ScaleConfig(enabled=False)))
    for m in synthetic_stream(seed=4, n=300, true_scale=1.0):
        a, b = scaled.update(m), fixed.update(m)
        assert a.distance_m == pytest.approx(b.distance_m, rel=1e-7)
        assert a.rate_mps == pytest.approx(b.rate_mps, rel=1e-6, abs=1e-9)
        assert a.variance_m2 == pytest.approx(b.variance_m2, rel=1e-6)


def test_scale_converges_on_the_synthetic_walk() -> None:
    ekf = PaperEkf(scaled_config())
    for m in synthetic_stream(seed=5, n=600, true_scale=0.9):
        ekf.update(m)
    scale = ekf.scale_estimate
    assert scale is not None
    # 2% keypoint noise over ~400 teaching frames: s within 0.5% of 0.9 (about 4 sigma).
    assert scale[0] == pytest.approx(0.9, rel=0.005)


def test_scale_converges_to_the_simulated_persons_scale() -> None:
    from cbgraph.frontend.monocular import PinholeModelConfig
    from cbgraph.sim import simulate
    from cbgraph.sim.config import BodySimConfig, KeypointSimConfig, SimConfig

    # The paper's discrete steps, first 20 s: 1 m, 2 m and 3 m with the D435i's good depth.
    # Seed 5 draws, from ANSUR II's people (both sexes, 6% spread), a woman with an S-H length of 0.414 m: scale 0.83 against the model's
    # assumed 0.50 m (17% off). Tolerance 2% of the true scale.
    # The keypoint noise is white here, as the estimators' model assumes: with the calibrated
    # placement error (3.5% of the S-H length, correlated over 0.5 s) the scale lands 2.1%
    # off at 7 of its own sigmas unless `teach_correlation_s` says the error lasts (the
    # next test).
    ansur = BodySimConfig(male_fraction=0.5, male_sh_m=0.50, relative_spread=0.06)
    white = KeypointSimConfig(placement_sigma=0.0)
    run = simulate(
        "discrete", seed=5, config=SimConfig(body=ansur, keypoints=white), max_duration_s=20.0
    )
    true_scale = run.person.sh_length_m / PinholeModelConfig().sh_length_m
    assert true_scale == pytest.approx(0.8285, abs=1e-3)
    ekf = PaperEkf(
        dataclasses.replace(
            scaled_config(),
            depth_noise=DepthNoiseConfig(kind="d435i"),
            keypoint_noise=KeypointNoiseConfig(),
            gate=GateConfig(kind="chi2"),
        )
    )
    for m in run.measurements():
        ekf.update(m)
    scale = ekf.scale_estimate
    assert scale is not None
    assert scale[0] == pytest.approx(true_scale, rel=0.02)
    assert scale[1] < 0.02 * true_scale  # and it knows it


@pytest.mark.parametrize("seed", [5, 6])
def test_the_scales_sigma_holds_when_the_keypoint_error_lasts(seed: int) -> None:
    from cbgraph.frontend.monocular import PinholeModelConfig
    from cbgraph.sim import simulate
    from cbgraph.sim.config import BodySimConfig, SimConfig
    from estimators.smoother import FixedLagSmoother

    # The calibrated keypoint model: each joint misplaced by 3.5% of the S-H length, an AR(1)
    # error over 0.5 s. As if white (tau 0), 20 s of teaching frames claim sigma_s ~ 0.3% and
    # miss by 4.7-7.9 sigma (seed 5: +2.1% EKF, +2.3% smoother; seed 6: -1.3%, -2.2%). With
    # tau = 1 s (about a gait cycle, not the simulation's 0.5 s) each frame is worth 1/60 of
    # an independent reading: sigma_s ~ 1.5%, the same misses within 1.5 sigma.
    ansur = BodySimConfig(male_fraction=0.5, male_sh_m=0.50, relative_spread=0.06)
    run = simulate("discrete", seed=seed, config=SimConfig(body=ansur), max_duration_s=20.0)
    true_scale = run.person.sh_length_m / PinholeModelConfig().sh_length_m
    stream = run.measurements()
    for tau in (0.0, 1.0):
        for kind in ("ekf", "smoother"):
            config = dataclasses.replace(
                scaled_config(teach_correlation_s=tau),
                kind=kind,
                depth_noise=DepthNoiseConfig(kind="d435i"),
                keypoint_noise=KeypointNoiseConfig(),
                gate=GateConfig(kind="chi2"),
            )
            estimator = PaperEkf(config) if kind == "ekf" else FixedLagSmoother(config)
            for m in stream:
                estimator.update(m)
            scale = estimator.scale_estimate
            assert scale is not None
            z = (scale[0] - true_scale) / scale[1]
            if tau == 0.0:
                assert abs(z) > 4.0, (kind, z)
            else:
                assert abs(z) < 2.0, (kind, z)
                assert 0.01 < scale[1] < 0.03


# --- teaching range, reset on a new target --------------------------------------------------


def test_far_frames_use_the_scale_without_changing_it() -> None:
    ekf = PaperEkf(scaled_config(teach_max_depth_m=4.0, random_walk_sigma_per_sqrt_s=0.0))
    t = 0
    for _ in range(60):  # 2 s at 3 m: depth teaches s = 3 / 2.5 = 1.2
        ekf.update(Measurement(t_ns=t, depth_m=3.0, keypoint_m=2.5))
        t += DT_NS
    taught = ekf.scale_estimate
    assert taught is not None and taught[0] == pytest.approx(1.2, rel=0.01)
    for _ in range(60):  # beyond 4 m: depth and keypoint disagree, s must not move
        est = ekf.update(Measurement(t_ns=t, depth_m=6.5, keypoint_m=5.0))
        t += DT_NS
        assert est.keypoint_used and est.depth_used
        assert ekf.scale_estimate == (taught[0], pytest.approx(taught[1], rel=1e-6))
    # Keypoint alone at range: the distance follows s * kp = 1.2 * 7 = 8.4 m.
    for _ in range(90):
        est = ekf.update(Measurement(t_ns=t, keypoint_m=7.0))
        t += DT_NS
    assert est.distance_m == pytest.approx(taught[0] * 7.0, rel=0.01)


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_tilted_torso_does_not_teach_the_scale(kind: str) -> None:
    from estimators.registry import create

    config = dataclasses.replace(
        scaled_config(teach_max_depth_m=4.0, teach_max_width_ratio=0.9), kind=kind
    )
    est = create(config)
    t = 0

    def frame(keypoint_m: float, width_px: float) -> Measurement:
        return Measurement(
            t_ns=t, depth_m=3.0, keypoint_m=keypoint_m, sh_px=100.0, shoulder_width_px=width_px
        )

    for _ in range(60):  # upright (76 px over 100 px): depth teaches s = 3 / 2.5 = 1.2
        est.update(frame(2.5, 76.0))
        t += DT_NS
    taught = est.scale_estimate  # type: ignore[attr-defined]
    assert taught is not None and taught[0] == pytest.approx(1.2, rel=0.01)
    for _ in range(60):  # crouched (95 px over 100 px > 0.9): kp 2.0 would teach 1.5
        e = est.update(frame(2.0, 95.0))
        t += DT_NS
        assert e.depth_used and e.keypoint_used
    after = est.scale_estimate  # type: ignore[attr-defined]
    # The EKF's consider update leaves s exactly; in the smoother a reading of p alone moves
    # it through Cov(p, s) only (0.013% here, where teaching would move it 25%).
    assert after is not None
    assert after[0] == pytest.approx(taught[0], rel=1e-9 if kind == "ekf" else 1e-3)
    # Upright again: it teaches again (towards 3 / 2.0 = 1.5).
    for _ in range(30):
        est.update(frame(2.0, 76.0))
        t += DT_NS
    again = est.scale_estimate  # type: ignore[attr-defined]
    assert again is not None and again[0] > taught[0] + 0.05


@pytest.mark.parametrize("kind", ["ekf", "smoother"])
def test_a_frame_the_depth_history_does_not_vouch_for_does_not_teach(kind: str) -> None:
    """With the keypoint check on, the first frames (no depth history yet) cannot judge the
    keypoint, so they do not teach: one whose keypoint read 3.5x its depth taught 0.86."""
    from estimators.registry import create

    config = dataclasses.replace(
        scaled_config(), kind=kind, keypoint_check=KeypointCheckConfig(enabled=True)
    )
    est = create(config)
    est.update(Measurement(t_ns=0, depth_m=3.67, keypoint_m=12.75))
    first = est.scale_estimate  # type: ignore[attr-defined]
    assert first is not None and first[0] == 1.0
    # Once the history vouches for the depth (min_agree = 2 earlier readings agree), the
    # frames teach: s -> 3.0 / 2.5 = 1.2.
    for k in range(1, 60):
        est.update(Measurement(t_ns=k * DT_NS, depth_m=3.0, keypoint_m=2.5))
    taught = est.scale_estimate  # type: ignore[attr-defined]
    assert taught is not None and taught[0] == pytest.approx(1.2, rel=0.01)


def test_scale_resets_on_a_new_track_and_says_so() -> None:
    ekf = PaperEkf(scaled_config(initial=1.0, initial_sigma=0.1))
    t = 0
    for _ in range(60):
        ekf.update(Measurement(t_ns=t, depth_m=3.0, keypoint_m=2.5, track_id=4))
        t += DT_NS
    scale = ekf.scale_estimate
    assert scale is not None and scale[0] == pytest.approx(1.2, rel=0.01)
    # No person (track id None) and the same id again: no reset.
    ekf.update(Measurement(t_ns=t, track_id=None))
    t += DT_NS
    ekf.update(Measurement(t_ns=t, track_id=4))
    t += DT_NS
    assert ekf.stats.scale_resets == 0
    # A different id: s back to its prior before this frame's readings are used.
    ekf.update(Measurement(t_ns=t, track_id=9))
    assert ekf.stats.scale_resets == 1
    scale = ekf.scale_estimate
    assert scale is not None
    assert scale[0] == 1.0
    # Only the random walk over one frame is added to the prior's variance.
    assert scale[1] ** 2 == pytest.approx(0.1**2 + 0.0005**2 * 0.033, rel=1e-9)


def test_reset_policy_never_keeps_the_scale() -> None:
    ekf = PaperEkf(scaled_config(reset="never"))
    ekf.update(Measurement(t_ns=0, depth_m=3.0, keypoint_m=2.5, track_id=1))
    before = ekf.scale_estimate
    ekf.update(Measurement(t_ns=DT_NS, track_id=2))
    assert ekf.stats.scale_resets == 0
    after = ekf.scale_estimate
    assert before is not None and after is not None and after[0] == before[0]


def test_target_watch() -> None:
    watch = TargetWatch()
    assert [watch.changed(i) for i in (None, 3, 3, None, 3, 5, None, 5, 3)] == [
        False,
        False,
        False,
        False,
        False,
        True,
        False,
        False,
        True,
    ]
    watch.reset()
    assert watch.changed(8) is False


# --- config ---------------------------------------------------------------------------------


def test_scale_needs_the_keypoint_measurement_variant() -> None:
    config = dataclasses.replace(
        scaled_config(), ekf=EkfConfig(variant="keypoint_replaces_prediction")
    )
    with pytest.raises(
        ValueError,
        match=r"^scale.enabled needs ekf.variant keypoint_measurement "
        r"\(the keypoint as a reading p / s of the state\), got "
        r"'keypoint_replaces_prediction'$",
    ):
        PaperEkf(config)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"initial": 0.0}, "scale.initial must be a positive number, got 0.0"),
        ({"initial_sigma": math.nan}, "scale.initial_sigma must be a positive number, got nan"),
        (
            {"random_walk_sigma_per_sqrt_s": -1.0},
            "scale.random_walk_sigma_per_sqrt_s must be a number >= 0, got -1.0",
        ),
        ({"keypoint_relative": math.inf}, "scale.keypoint_relative must be a number >= 0, got inf"),
        ({"reset": "sometimes"}, "scale.reset must be new_track or never, got 'sometimes'"),
        (
            {"teach_correlation_s": math.nan},
            "scale.teach_correlation_s must be a number >= 0, got nan",
        ),
    ],
)
def test_scale_config_rejects_bad_values(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}$"):
        ScaleConfig(**kwargs)  # type: ignore[arg-type]


def test_scale_is_off_by_default() -> None:
    config = EstimatorConfig()
    assert config.scale.enabled is False and config.use_ego_velocity is False
    ekf = PaperEkf(dataclasses.replace(config, kind="ekf"))
    ekf.update(Measurement(t_ns=0, depth_m=3.0, keypoint_m=2.5))
    assert ekf.scale_estimate is None


# --- robustness -------------------------------------------------------------------------------

reading = st.one_of(
    st.none(), st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e9]), st.floats(0.2, 15.0)
)


@settings(max_examples=60, deadline=None)
@given(
    rows=st.lists(
        st.tuples(
            st.integers(1, 3_000),
            reading,
            reading,
            st.sampled_from([None, 1, 2]),
            st.one_of(st.none(), st.just(math.nan), st.floats(-3.0, 3.0)),
        ),
        min_size=1,
        max_size=60,
    ),
    gate=st.sampled_from(["paper", "chi2", "none"]),
)
def test_any_stream_keeps_the_scale_finite_and_positive(rows: list, gate: str) -> None:  # type: ignore[type-arg]
    config = dataclasses.replace(
        scaled_config(),
        gate=GateConfig(kind=gate),
        use_ego_velocity=True,  # type: ignore[arg-type]
        depth_noise=DepthNoiseConfig(kind="d435i"),
        keypoint_noise=KeypointNoiseConfig(),
    )
    ekf = PaperEkf(config)
    t = 0
    for step_ms, depth, kp, track, ego in rows:
        t += step_ms * MS
        est = ekf.update(
            Measurement(t_ns=t, depth_m=depth, keypoint_m=kp, track_id=track, ego_velocity_mps=ego)
        )
        if est.initialized:
            assert math.isfinite(est.distance_m) and math.isfinite(est.rate_mps)
            assert est.variance_m2 > 0
            scale = ekf.scale_estimate
            assert scale is not None and scale[0] > 0 and scale[1] > 0
