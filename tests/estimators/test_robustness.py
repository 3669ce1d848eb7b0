"""Beyond the paper: the keypoint cross-check (`MeasurementGuard.readings`) and the gate's
lock-out recovery (`LockoutRecovery`). Hand-worked decisions, properties that hold for any
input, and both estimators on a lock-out stream (a person lying down: the keypoint reads 3x
too far while the depth is right)."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimators.base import EstimatorStats, MeasurementGuard, Readings
from estimators.config import (
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    KeypointCheckConfig,
    KeypointNoiseConfig,
    ScaleConfig,
)
from estimators.gates import (
    ChiSquareGate,
    JumpWatch,
    LockoutRecovery,
    PaperDerivativeGate,
    make_gate,
)
from estimators.noise import depth_sigma_m
from estimators.records import Measurement
from estimators.registry import REGISTRY, create
from estimators.scale import readings_config

TENTH_S_NS = 100_000_000
SIGMA_D = math.sqrt(0.018)  # the paper's depth noise, m
SIGMA_KP = 0.2  # constant keypoint noise, m


# --- configuration ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"k_sigma": 0.0}, "keypoint_check.k_sigma must be a positive number, got 0.0"),
        ({"history_s": math.nan}, "keypoint_check.history_s must be a positive number, got nan"),
        ({"max_rate_mps": -1.0}, "keypoint_check.max_rate_mps must be a number >= 0, got -1.0"),
        ({"hold_s": -0.5}, "keypoint_check.hold_s must be a number >= 0, got -0.5"),
        (
            {"release_k_sigma": 3.5},
            "keypoint_check.release_k_sigma must be in (0, k_sigma (3.0)], got 3.5",
        ),
        ({"history": 0}, "keypoint_check.history must be an integer >= 1, got 0"),
        (
            {"history": 3, "min_agree": 4},
            "keypoint_check.min_agree must be an integer in 1..history (3), got 4",
        ),
    ],
)
def test_keypoint_check_config_rejects_bad_values(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        KeypointCheckConfig(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"recover_after": 2}, "gate.recover_after must be an integer >= 3, got 2"),
        (
            {"recover_tolerance_sigma": 0.0},
            "gate.recover_tolerance_sigma must be a positive number, got 0.0",
        ),
    ],
)
def test_gate_config_rejects_bad_recovery_values(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        GateConfig(**kwargs)


def test_both_are_off_by_default_and_on_in_the_shipped_default_config() -> None:
    config = EstimatorConfig()
    assert not config.keypoint_check.enabled and not config.gate.recover
    assert config.gate.recover_max_rate_mps == 0.0
    from cbgraph.config import load_config
    from cbgraph.paths import config_path

    default = load_config(config_path("default")).estimator
    assert default.keypoint_check.enabled and default.gate.recover
    assert default.gate.recover_max_rate_mps == 6.0
    paper = load_config(config_path("paper")).estimator
    assert not paper.keypoint_check.enabled and not paper.gate.recover


def test_make_gate_wraps_only_chi2() -> None:
    gate = make_gate(GateConfig(kind="chi2", recover=True, recover_after=5))
    assert isinstance(gate, LockoutRecovery) and isinstance(gate.inner, ChiSquareGate)
    assert gate.after == 5 and gate.tolerance_sigma == 3.0
    # The paper's Algorithm 2 stays exactly as published, whatever `recover` says.
    assert isinstance(make_gate(GateConfig(kind="paper", recover=True)), PaperDerivativeGate)
    assert isinstance(make_gate(GateConfig(kind="chi2")), ChiSquareGate)


# --- the keypoint cross-check ----------------------------------------------------------------


def guard_config(
    enabled: bool = True, hold_s: float = 0.5, release_k_sigma: float = 3.0
) -> EstimatorConfig:
    """The check with the paper's constant depth noise and a constant keypoint sigma; no
    hysteresis unless `release_k_sigma` < 3."""
    return EstimatorConfig(
        depth_noise=DepthNoiseConfig(kind="paper"),  # sigma_d = sqrt(0.018) = 0.13416 m
        keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=SIGMA_KP),
        keypoint_check=KeypointCheckConfig(
            enabled=enabled,
            k_sigma=3.0,
            history=6,
            min_agree=2,
            history_s=2.0,
            max_rate_mps=3.0,
            hold_s=hold_s,
            release_k_sigma=release_k_sigma,
        ),
    )


def frame(k: int, keypoint_m: float | None, depth_m: float | None) -> Measurement:
    return Measurement(t_ns=k * TENTH_S_NS, keypoint_m=keypoint_m, depth_m=depth_m)


def test_keypoint_check_hand_worked() -> None:
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(), stats)
    # Keypoint against depth: drop when |kp - d| > 3 sqrt(0.2^2 + 0.018) = 3 * 0.24083 =
    # 0.72250 m. Depth against its history (0.1 s apart): agree when |d - d_j| <=
    # 3 sqrt(2 * 0.018) + 3 m/s * age = 0.56921 + 3 * age m; consistent with >= 2 agreeing
    # and more than half.
    kept_both = [
        # (keypoint, depth): the first two frames have fewer than 2 depth readings behind them.
        (5.0, 5.0),
        (6.0, 5.0),
    ]
    for k, (kp, d) in enumerate(kept_both):
        # Unjudged, so neither may teach the person's scale (`Readings.teaches`).
        assert guard.readings(frame(k, kp, d)) == Readings(kp, SIGMA_KP, d, SIGMA_D, False)
    # Frame 2: depth 5.0 agrees with 5.0 and 5.0 behind it: consistent; |6.0 - 5.0| = 1.0 >
    # 0.7225: the keypoint is dropped, the depth kept.
    assert guard.readings(frame(2, 6.0, 5.0)) == Readings(None, None, 5.0, SIGMA_D)
    assert stats.keypoint_rejected == 1
    # Frame 3: |5.7 - 5.0| = 0.7 <= 0.7225: kept.
    assert guard.readings(frame(3, 5.7, 5.0)) == Readings(5.7, SIGMA_KP, 5.0, SIGMA_D)
    # Frame 4: a reflection spike, depth 8.0: the nearest history reading allows
    # 0.56921 + 0.3 = 0.869 m, |8 - 5| = 3: nothing agrees, the depth is not trusted, and a
    # good keypoint survives it; both go on to the estimator and its gate.
    assert guard.readings(frame(4, 5.0, 8.0)) == Readings(5.0, SIGMA_KP, 8.0, SIGMA_D, False)
    assert stats.keypoint_rejected == 1
    # Frames 5-7 have no depth: the newest consistent depth (frame 3, 5.0 m) judges, with the
    # tolerance widened by 3 m/s times its age.
    # Frame 5, age 0.2 s: tolerance 0.7225 + 0.6 = 1.3225; |6.3 - 5.0| = 1.3: kept.
    # A frame without depth teaches nothing either.
    assert guard.readings(frame(5, 6.3, None)) == Readings(6.3, SIGMA_KP, None, None, False)
    # Frame 6, age 0.3 s: 0.7225 + 0.9 = 1.6225; |9.0 - 5.0| = 4.0: dropped.
    assert guard.readings(frame(6, 9.0, None)) == Readings(None, None, None, None, False)
    assert stats.keypoint_rejected == 2
    # Frame 9, age 0.6 s > hold_s 0.5 s: no depth left to judge by, and the keypoint was
    # found biased at frame 6: it stays dropped (lying down beyond the depth's range).
    assert guard.readings(frame(9, 9.0, None)) == Readings(None, None, None, None, False)
    assert stats.keypoint_rejected == 3
    # Frame 10: depth 5.0 agrees with frames 0-3 (8.0 at frame 4 does not: 4 of 5) and
    # judges |5.2 - 5.0| = 0.2 <= 0.7225: kept, and the keypoint is trusted again.
    assert guard.readings(frame(10, 5.2, 5.0)) == Readings(5.2, SIGMA_KP, 5.0, SIGMA_D)
    # Frame 16, age 0.6 s > hold_s: no judge, and nothing found it biased: kept.
    assert guard.readings(frame(16, 9.0, None)) == Readings(9.0, SIGMA_KP, None, None, False)
    assert stats.keypoint_rejected == 3


def surfaces(k: int, depth_m: float, alt_m: float | None) -> Measurement:
    return Measurement(t_ns=k * TENTH_S_NS, depth_m=depth_m, depth_alt_m=alt_m)


def test_the_depth_history_chooses_between_two_surfaces() -> None:
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(), stats)
    # Agree with a kept reading when |d - d_j| <= 0.56921 + 3 m/s * age (see above).
    for k in range(4):
        assert guard.readings(surfaces(k, 5.0, None)).depth_m == 5.0
    # Frame 4: a reflection on most of the line reads 8.0, the rest 5.05. 8.0 agrees with
    # no kept reading (|8 - 5| = 3 > 0.869), 5.05 with all four: the second surface.
    assert guard.readings(surfaces(4, 8.0, 5.05)) == Readings(None, None, 5.05, SIGMA_D)
    assert stats.depth_second_surface == 1
    # Frame 5: both agree with the history (|5.6 - 5.0| = 0.6 <= 0.569 + 0.3 * 2 for the
    # older ones); the nearer to the newest kept reading (5.05, frame 4) in sigmas of the
    # difference: |5.1 - 5.05| < |5.6 - 5.05|: 5.1.
    assert guard.readings(surfaces(5, 5.6, 5.1)).depth_m == 5.1
    assert stats.depth_second_surface == 2
    # Frame 6: neither agrees (9.0 and 1.0 against 5.0-5.1); 9.0 is nearer the newest (5.1).
    assert guard.readings(surfaces(6, 9.0, 1.0)).depth_m == 9.0
    # Frame 7: the larger surface agrees and the smaller does not: it stays.
    assert guard.readings(surfaces(7, 5.1, 7.0)).depth_m == 5.1
    assert stats.depth_second_surface == 2
    # An alternative that is no reading (NaN, 0, negative) is ignored and not counted.
    for k, bad in enumerate((math.nan, 0.0, -5.0), start=8):
        assert guard.readings(surfaces(k, 8.0, bad)).depth_m == 8.0
    assert stats.depth_second_surface == 2 and stats.invalid_depths == 0


def test_the_keypoint_breaks_a_tie_between_two_surfaces_where_asked() -> None:
    """`keypoint_check.surface_judge: keypoint`: frame 5 above (both surfaces agree with the
    history, 5.1 is nearer the newest kept reading) with a keypoint at 5.55 m: 5.6 is
    |5.6 - 5.55| / sqrt(0.134^2 + 0.2^2) = 0.21 sigmas from it, 5.1 1.87: the larger
    surface stays. Without a keypoint, or with a torso tilted past
    `scale.teach_max_width_ratio` (0.9: a shoulder width of 100 px over an S-H line of
    100), the newest kept reading judges as before."""
    base = guard_config()
    config = dataclasses.replace(
        base,
        keypoint_check=dataclasses.replace(base.keypoint_check, surface_judge="keypoint"),
        scale=dataclasses.replace(base.scale, teach_max_width_ratio=0.9),
    )

    def chosen(keypoint_m: float | None, width_px: float | None = None) -> float | None:
        guard = MeasurementGuard(config, EstimatorStats())
        for k in range(4):
            guard.readings(surfaces(k, 5.0, None))
        guard.readings(surfaces(4, 8.0, 5.05))
        m = dataclasses.replace(
            surfaces(5, 5.6, 5.1),
            keypoint_m=keypoint_m,
            sh_px=None if width_px is None else 100.0,
            shoulder_width_px=width_px,
        )
        return guard.readings(m).depth_m

    assert chosen(5.55) == 5.6
    assert chosen(5.55, width_px=80.0) == 5.6  # upright: ratio 0.8
    assert chosen(5.55, width_px=100.0) == 5.1  # tilted
    assert chosen(None) == 5.1
    assert chosen(5.15) == 5.1


def test_without_the_keypoint_check_the_larger_surface_is_read() -> None:
    """No depth history, no choice: the paper's front end and filter read one surface."""
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(enabled=False), stats)
    for k in range(4):
        guard.readings(surfaces(k, 5.0, None))
    assert guard.readings(surfaces(4, 8.0, 5.05)).depth_m == 8.0
    assert stats.depth_second_surface == 0


def test_a_tilted_torso_drops_the_keypoint_whatever_the_depth() -> None:
    stats = EstimatorStats()
    config = guard_config()
    config = dataclasses.replace(
        config, keypoint_check=dataclasses.replace(config.keypoint_check, max_width_ratio=1.0)
    )
    guard = MeasurementGuard(config, stats)

    def tilted(k: int, width_px: float | None, depth_m: float | None) -> Measurement:
        return Measurement(
            t_ns=k * TENTH_S_NS,
            keypoint_m=5.0,
            depth_m=depth_m,
            sh_px=100.0,
            shoulder_width_px=width_px,
        )

    # Upright (76 px wide over a 100 px S-H line), exactly at the ratio, one shoulder unseen:
    # kept.
    for k, width in enumerate((76.0, 100.0, None)):
        assert guard.readings(tilted(k, width, 5.0)).keypoint_m == 5.0
    # 101 px over 100 px: tilted beyond the ratio: dropped, with or without depth.
    # The depth is trusted (`scale.teach_max_width_ratio` is 0, off, in this config).
    assert guard.readings(tilted(3, 101.0, 5.0)) == Readings(None, None, 5.0, SIGMA_D, True)
    assert guard.readings(tilted(4, 220.0, None)) == Readings(None, None, None, None, False)
    assert (stats.keypoint_foreshortened, stats.keypoint_rejected) == (2, 2)
    # Upright again (the last trusted depth, 5.0 m, agrees): kept at once; the tilt is
    # judged frame by frame.
    assert guard.readings(tilted(5, 80.0, None)).keypoint_m == 5.0


def test_hysteresis_keeps_dropping_a_keypoint_near_the_threshold() -> None:
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(release_k_sigma=1.5), stats)
    for k in range(2):
        guard.readings(frame(k, 5.0, 5.0))
    # Thresholds: 3 x 0.24083 = 0.72250 m to start dropping, 1.5 x 0.24083 = 0.36125 m to
    # stop. (keypoint, expected kept) against depth 5.0:
    cases = [
        (5.7, True),  # 0.7 <= 0.7225: kept
        (5.8, False),  # 0.8 > 0.7225: dropped
        (5.7, False),  # 0.7 > 0.36125 (dropping): still dropped
        (5.4, False),  # 0.4 > 0.36125: still dropped
        (5.3, True),  # 0.3 <= 0.36125: kept, dropping ends
        (5.7, True),  # 0.7 <= 0.7225 again
    ]
    kept = [
        guard.readings(frame(2 + i, kp, 5.0)).keypoint_m is not None
        for i, (kp, _) in enumerate(cases)
    ]
    assert kept == [expected for _, expected in cases]
    assert stats.keypoint_rejected == 3


def test_keypoint_check_off_keeps_every_keypoint() -> None:
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(enabled=False), stats)
    for k in range(5):
        assert guard.readings(frame(k, 9.0, 5.0)) == Readings(9.0, SIGMA_KP, 5.0, SIGMA_D)
    assert stats.keypoint_rejected == 0


def test_a_lasting_depth_change_becomes_the_history() -> None:
    """The history keeps every valid reading, so depth that moves to a new level for good
    (a new target) is trusted again once it holds the majority of the history."""
    guard = MeasurementGuard(guard_config(), EstimatorStats())
    for k in range(6):
        guard.readings(frame(k, 5.0, 5.0))
    # Depth jumps to 9.0 and stays; the keypoint (a stale 5.0) disagrees by 4 m.
    kept = [guard.readings(frame(6 + i, 5.0, 9.0)).keypoint_m is not None for i in range(6)]
    # Readings 9.0 at frames 6..11 against the last 6 readings: frame 6+i has i agreeing
    # (the earlier 9.0s; a 5.0 is 4 m away, beyond 0.569 + 3 m/s * 0.6 s) of 6: consistent
    # from i = 4 (4 of 6 is more than half).
    assert kept == [True, True, True, True, False, False]


def test_reset_forgets_the_depth_history() -> None:
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(), stats)
    for k in range(3):
        guard.readings(frame(k, 5.0, 5.0))
    guard.reset()
    # Without history the depth cannot vouch for itself: the keypoint stays.
    assert guard.readings(frame(3, 9.0, 5.0)).keypoint_m == 9.0
    assert guard.readings(frame(4, 9.0, None)).keypoint_m == 9.0
    assert stats.keypoint_rejected == 0


def test_with_the_scale_the_check_judges_the_calibrated_keypoint() -> None:
    # The keypoint reads p / s; a person of scale 0.85 at 3 m reads 3 / 0.85 = 3.529412 m.
    # Keypoint sigma 0.1 m, depth sigma sqrt(0.018) = 0.134164 m, k = 3, no hysteresis.
    config = dataclasses.replace(
        guard_config(), keypoint_noise=KeypointNoiseConfig(kind="constant", sigma_m=0.1)
    )
    stats = EstimatorStats()
    guard = MeasurementGuard(config, stats)
    for k in range(2):
        guard.readings(frame(k, None, 3.0))  # two readings: the third depth has history
    kp = 3.0 / 0.85
    kept = Readings(kp, 0.1, 3.0, SIGMA_D)
    dropped = Readings(None, None, 3.0, SIGMA_D)
    # Raw (no scale, or s = 1 known exactly): |3.529412 - 3| = 0.529412 >
    # 3 sqrt(0.1^2 + 0.018) = 0.501996: dropped.
    assert guard.readings(frame(2, kp, 3.0)) == dropped
    assert guard.readings(frame(3, kp, 3.0), keypoint_scale=(1.0, 0.0)) == dropped
    # s = 0.9 known: s kp = 3.176471, |diff| = 0.176471 <= 3 sqrt(0.09^2 + 0.018) = 0.484665.
    # The estimator still gets the raw keypoint and its sigma (its model is kp = p / s).
    assert guard.readings(frame(4, kp, 3.0), keypoint_scale=(0.9, 0.0)) == kept
    # s = 1 +- 0.1: sigma = hypot(1 * 0.1, 3.529412 * 0.1) = 0.366835, tolerance
    # 3 sqrt(0.366835^2 + 0.018) = 1.171800 >= 0.529412: an unknown scale widens the check.
    assert guard.readings(frame(5, kp, 3.0), keypoint_scale=(1.0, 0.1)) == kept
    # s = 0.7 known: s kp = 2.470588, |diff| = 0.529412 > 3 sqrt(0.07^2 + 0.018) = 0.453981.
    assert guard.readings(frame(6, kp, 3.0), keypoint_scale=(0.7, 0.0)) == dropped
    assert stats.keypoint_rejected == 3


def scaled_person_stream(seed: int, n: int, scale: float = 0.85) -> list[Measurement]:
    """30 Hz, a person of scale `scale` walking p = 3.5 + 0.3 sin(0.5 t) m (within the scale's
    teaching range): the keypoint reads p / scale with 2 % noise, the depth p with the
    D435i's noise."""
    rng = np.random.default_rng(seed)
    noise = DepthNoiseConfig(kind="d435i")
    out = []
    for k in range(n):
        t_ns = round(k * 1e9 / 30)
        p = 3.5 + 0.3 * math.sin(0.5 * t_ns * 1e-9)
        kp = p / scale * (1.0 + rng.normal(0.0, 0.02))
        d = p + rng.normal(0.0, depth_sigma_m(noise, p, None))
        out.append(Measurement(t_ns=t_ns, keypoint_m=float(kp), depth_m=float(d)))
    return out


def scaled_check_config(kind: str, scale: bool) -> EstimatorConfig:
    """The check on, the keypoint as a reading with sigma 0.05 + 0.03 kp (the scale's own
    `keypoint_relative`, used for the run without the scale too)."""
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="chi2"),
        depth_noise=DepthNoiseConfig(kind="d435i"),
        keypoint_noise=KeypointNoiseConfig(kind="proportional", relative=0.03),
        ekf=EkfConfig(variant="keypoint_measurement"),
        scale=ScaleConfig(enabled=scale),
        keypoint_check=KeypointCheckConfig(enabled=True),
    )


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_the_check_keeps_the_keypoints_that_teach_a_persons_scale(kind: str) -> None:
    ms = scaled_person_stream(seed=5, n=600)
    estimator = create(scaled_check_config(kind, scale=True))
    scales, rejected = [], []
    for m in ms:
        before = estimator.stats.keypoint_rejected
        estimator.update(m)
        rejected.append(estimator.stats.keypoint_rejected - before)
        assert estimator.scale_estimate is not None
        scales.append(estimator.scale_estimate[0])
    # The scale converges within 2 % and stays there; the check then keeps the keypoints
    # (measured: none rejected at all, both estimators). Judged raw, at sigma 0.05 + 0.03 kp
    # the 18 % keypoint excess (0.62 m) exceeds 3 combined sigmas (0.53 m) and 598 of 600
    # keypoints would be rejected, leaving s to the first two frames.
    assert all(abs(s - 0.85) < 0.02 * 0.85 for s in scales[150:])
    assert sum(rejected[150:]) <= 5
    assert estimator.stats.keypoint_used >= 590


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_without_the_scale_the_check_judges_the_raw_keypoint_as_before(kind: str) -> None:
    # The same person with the scale off: the check compares the raw keypoint, exactly as a
    # bare guard does, and drops nearly all of them (18 % too far is over 3 sigmas).
    ms = scaled_person_stream(seed=5, n=600)
    config = scaled_check_config(kind, scale=False)
    estimator = create(config)
    for m in ms:
        estimator.update(m)
    guard_stats = EstimatorStats()
    guard = MeasurementGuard(readings_config(config), guard_stats)
    kept = [guard.readings(m).keypoint_m is not None for m in ms]
    assert estimator.stats.keypoint_rejected == guard_stats.keypoint_rejected
    assert estimator.stats.keypoint_used == sum(kept)
    assert guard_stats.keypoint_rejected > 590


readings_strategy = st.lists(
    st.tuples(
        st.one_of(st.none(), st.floats(0.3, 60.0)),
        st.one_of(st.none(), st.floats(0.3, 12.0)),
    ),
    min_size=1,
    max_size=40,
)


@settings(max_examples=200, deadline=None)
@given(readings_strategy)
def test_keypoint_check_only_drops_a_keypoint_that_disagrees(
    pairs: list[tuple[float | None, float | None]],
) -> None:
    """For any stream: depth is never touched, and a dropped keypoint is further than the
    k-sigma tolerance from this frame's depth (or, without one, from some earlier depth)."""
    stats = EstimatorStats()
    guard = MeasurementGuard(guard_config(hold_s=2.0), stats)
    tolerance_m = 3.0 * math.sqrt(SIGMA_KP**2 + SIGMA_D**2)
    dropped = 0
    depths_so_far: list[float] = []
    for k, (kp, d) in enumerate(pairs):
        r = guard.readings(frame(k, kp, d))
        assert r.depth_m == d
        if d is not None:
            depths_so_far.append(d)
        if kp is not None and r.keypoint_m is None:
            dropped += 1
            if d is not None:
                assert abs(kp - d) > tolerance_m
            else:
                assert any(abs(kp - x) > tolerance_m for x in depths_so_far)
        else:
            assert r.keypoint_m == kp
    assert stats.keypoint_rejected == dropped


# --- the gate's lock-out recovery ------------------------------------------------------------

REJECT = (1.0, 0.01)  # y = 1 m, S = 0.01 m^2: y^2 / S = 100 > 9, chi2 rejects
ACCEPT = (0.0, 0.01)  # y = 0: chi2 accepts


def recovering(stats: EstimatorStats | None = None) -> LockoutRecovery:
    # sqrt(S) = 0.1 m and tolerance 1 sigma: every reading within 0.1 m of the line.
    return LockoutRecovery(ChiSquareGate(9.0), after=3, tolerance_sigma=1.0, stats=stats)


def feed(gate: LockoutRecovery, k: int, depth_m: float, yS: tuple[float, float]) -> bool:
    return gate.accept(k * TENTH_S_NS, depth_m, *yS)


def test_recovery_needs_a_consistent_run_of_rejections() -> None:
    stats = EstimatorStats()
    gate = recovering(stats)
    # 5.0, 5.6, 5.0: the line through them is d = 5.2 (slope 0), residuals -0.2, 0.4, -0.2:
    # beyond 0.1. Then [5.6, 5.0, 5.0]: d = 5.5 - 3 t, residuals 0.1, -0.2, 0.1: beyond.
    # Then [5.0, 5.0, 5.0]: on the line: the third clean rejection is accepted.
    depths = [5.0, 5.6, 5.0, 5.0, 5.0]
    decisions = [feed(gate, k, d, REJECT) for k, d in enumerate(depths)]
    assert decisions == [False, False, False, False, True]
    assert gate.recoveries == 1 and stats.gate_recoveries == 1 and gate.reanchoring


def test_recovery_follows_a_moving_line() -> None:
    gate = recovering()
    # The person walks away at 1 m/s: 5.0, 5.1, 5.2 lie on d = 5.0 + 1.0 t exactly.
    assert [feed(gate, k, 5.0 + 0.1 * k, REJECT) for k in range(3)] == [False, False, True]


def test_an_inner_acceptance_breaks_the_run() -> None:
    gate = recovering()
    assert not feed(gate, 0, 5.0, REJECT)
    assert not feed(gate, 1, 5.0, REJECT)
    assert feed(gate, 2, 5.0, ACCEPT)  # the inner gate's own decision; the run restarts
    assert not feed(gate, 3, 5.0, REJECT)
    assert not feed(gate, 4, 5.0, REJECT)
    assert feed(gate, 5, 5.0, REJECT)  # three in a row again
    assert gate.recoveries == 1


def test_reanchoring_accepts_the_line_rejects_spikes_and_ends() -> None:
    gate = recovering()
    for k in range(3):
        feed(gate, k, 5.0, REJECT)  # recovery on the line d = 5.0 (frames 0-2)
    assert feed(gate, 3, 5.05, REJECT)  # on the line (0.05 <= 0.1): accepted
    assert not feed(gate, 4, 7.0, REJECT)  # a spike off the line: rejected
    assert feed(gate, 5, 5.0, REJECT)  # back on the line
    assert gate.reanchoring
    # The estimate is back: the inner gate accepts 3 in a row, and re-anchoring ends.
    assert [feed(gate, 6 + i, 5.0, ACCEPT) for i in range(3)] == [True, True, True]
    assert not gate.reanchoring
    assert not feed(gate, 9, 5.0, REJECT)  # a normal rejection again
    assert gate.recoveries == 1


def test_a_track_that_leaves_the_line_for_good_starts_a_new_recovery() -> None:
    gate = recovering()
    for k in range(3):
        feed(gate, k, 5.0, REJECT)
    # Three readings in a row off the 5.0 line end the track; they lie on their own line.
    assert [feed(gate, 3 + i, 7.0, REJECT) for i in range(3)] == [False, False, True]
    assert gate.recoveries == 2 and gate.reanchoring


def test_reset_forgets_the_run() -> None:
    gate = recovering()
    feed(gate, 0, 5.0, REJECT)
    feed(gate, 1, 5.0, REJECT)
    gate.reset()
    assert not feed(gate, 2, 5.0, REJECT)
    assert not gate.reanchoring


def test_recovery_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match=re.escape("recover_after must be an integer >= 3, got 2")):
        LockoutRecovery(ChiSquareGate(9.0), after=2, tolerance_sigma=1.0)
    message = "recover_tolerance_sigma must be positive, got -1.0"
    with pytest.raises(ValueError, match=re.escape(message)):
        LockoutRecovery(ChiSquareGate(9.0), after=3, tolerance_sigma=-1.0)
    message = "recover_max_rate_mps must be a number >= 0, got -1.0"
    with pytest.raises(ValueError, match=re.escape(message)):
        LockoutRecovery(ChiSquareGate(9.0), after=3, tolerance_sigma=1.0, max_rate_mps=-1.0)


def rate_limited(stats: EstimatorStats | None = None) -> LockoutRecovery:
    # As `recovering`, and a run must continue the last accepted reading at 6 m/s.
    return LockoutRecovery(ChiSquareGate(9.0), 3, 1.0, stats, max_rate_mps=6.0)


def test_a_run_that_jumped_away_from_a_track_starts_no_recovery() -> None:
    """Three readings accepted at 5.0 m (frames 0-2: a track), then the line reads 9.0 m.
    The oldest of the last three rejected readings must lie within 0.1 m (one sigma) plus 6
    m/s times its age past frame 2 of 5.0: at frame k it is frame k - 2, so 4.0 m is allowed
    once 0.1 + 0.6 (k - 4) >= 4.0, at frame 11 (0.9 s after the jump); without the limit
    the third rejection, frame 5, recovers."""
    stats = EstimatorStats()
    limited, plain = rate_limited(stats), recovering()
    for gate in (limited, plain):
        assert [feed(gate, k, 5.0, ACCEPT) for k in range(3)] == [True] * 3
    assert [feed(limited, k, 9.0, REJECT) for k in range(3, 12)] == [False] * 8 + [True]
    assert [feed(plain, k, 9.0, REJECT) for k in range(3, 6)] == [False, False, True]
    assert (limited.refused, stats.gate_recoveries_refused, limited.recoveries) == (1, 1, 1)
    assert plain.refused == 0


def test_a_run_that_continues_the_track_still_recovers() -> None:
    """The estimate drifted off the readings it had accepted (the lock-out the recovery is
    for): the rejected readings continue at 5.0 m, and the third recovers as without the
    limit; so does a jump before any track (one reading accepted: a bad first frame)."""
    drifted = rate_limited()
    for k in range(3):
        feed(drifted, k, 5.0, ACCEPT)
    assert [feed(drifted, k, 5.0 + 0.1 * (k - 2), REJECT) for k in range(3, 6)] == [
        False,
        False,
        True,
    ]
    early = rate_limited()
    assert feed(early, 0, 5.0, ACCEPT)
    assert [feed(early, k, 9.0, REJECT) for k in range(1, 4)] == [False, False, True]
    assert drifted.refused == early.refused == 0
    # A reset forgets the track: a jump after it recovers.
    limited = rate_limited()
    for k in range(3):
        feed(limited, k, 5.0, ACCEPT)
    limited.reset()
    assert [feed(limited, k, 9.0, REJECT) for k in range(3, 6)] == [False, False, True]


gate_stream = st.lists(
    st.tuples(st.floats(0.3, 12.0), st.floats(-5.0, 5.0), st.floats(1e-4, 4.0)),
    min_size=1,
    max_size=60,
)


@settings(max_examples=200, deadline=None)
@given(gate_stream, st.integers(3, 8), st.sampled_from([0.0, 6.0]))
def test_recovery_only_adds_acceptances_after_a_run_of_rejections(
    stream: list[tuple[float, float, float]], after: int, max_rate_mps: float
) -> None:
    """Whatever the stream: the wrapper accepts everything the inner gate accepts, and it
    accepts anything else only after `after` consecutive inner rejections (with or without
    the rate limit)."""
    inner = ChiSquareGate(9.0)
    wrapped = LockoutRecovery(ChiSquareGate(9.0), after, 3.0, max_rate_mps=max_rate_mps)
    run = 0
    recovered = False
    for k, (d, y, S) in enumerate(stream):
        inner_ok = inner.accept(k, d, y, S)
        ok = wrapped.accept(k, d, y, S)
        run = 0 if inner_ok else run + 1
        if inner_ok:
            assert ok
        elif ok and not recovered:
            assert run >= after  # the first extra acceptance needs a full run
            recovered = True
    assert (wrapped.recoveries > 0) == recovered


# --- both estimators on a lock-out stream ----------------------------------------------------


def lockout_stream() -> list[Measurement]:
    """30 Hz: 1 s standing at 5 m (both readings right), 0.4 s lying down with no depth (the
    keypoint reads 15 m), then 3 s with the depth back (5 m) and the keypoint still 15 m."""
    frames = [(5.0, 5.0)] * 30 + [(15.0, None)] * 12 + [(15.0, 5.0)] * 90
    return [
        Measurement(t_ns=round(k * 1e9 / 30), keypoint_m=kp, depth_m=d)
        for k, (kp, d) in enumerate(frames)
    ]


def lockout_config(
    kind: str, *, check: bool, recover: bool, max_rate_mps: float = 0.0
) -> EstimatorConfig:
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(
            kind="chi2", recover=recover, recover_after=10, recover_max_rate_mps=max_rate_mps
        ),
        depth_noise=DepthNoiseConfig(kind="d435i"),
        keypoint_noise=KeypointNoiseConfig(kind="proportional"),
        # The keypoint as a reading of the distance with its own sigma (the smoother's model).
        ekf=EkfConfig(variant="keypoint_measurement"),
        keypoint_check=KeypointCheckConfig(enabled=check),
    )


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_without_either_the_estimator_stays_locked_out(kind: str) -> None:
    estimator = create(lockout_config(kind, check=False, recover=False))
    estimates = [estimator.update(m) for m in lockout_stream()]
    # The keypoint dragged the estimate away; the correct depth is then gated out for good.
    assert estimates[-1].distance_m > 8.0
    assert sum(e.depth_gated for e in estimates[42:]) == 90
    assert estimator.stats.gate_recoveries == 0


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_gate_recovery_reanchors_to_the_depth(kind: str) -> None:
    estimator = create(lockout_config(kind, check=False, recover=True))
    estimates = [estimator.update(m) for m in lockout_stream()]
    # The first 10 depth readings are rejected, then the run is consistent and the estimate
    # re-anchors; the keypoint (15 m, sigma 0.95 m) still pulls, the depth (sigma 0.08 m)
    # holds it within a few cm.
    assert all(e.depth_gated for e in estimates[42:51])
    assert abs(estimates[-1].distance_m - 5.0) < 0.2
    assert sum(e.depth_used for e in estimates[-60:]) == 60


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_the_estimators_count_the_gates_recoveries(kind: str) -> None:
    # One lock-out, ended once: the 10th consistent rejected depth reading (frame 51).
    estimator = create(lockout_config(kind, check=False, recover=True))
    counts = []
    for m in lockout_stream():
        estimator.update(m)
        counts.append(estimator.stats.gate_recoveries)
    assert counts[50] == 0 and counts[51] == 1 and counts[-1] == 1
    # The counter is kept over a reset and counts the next lock-out too.
    estimator.reset()
    for m in lockout_stream():
        estimator.update(m)
    assert estimator.stats.gate_recoveries == 2


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_keypoint_check_keeps_the_estimate_on_the_depth(kind: str) -> None:
    estimator = create(lockout_config(kind, check=True, recover=False))
    estimates = [estimator.update(m) for m in lockout_stream()]
    # Lying down without depth, the last depth (5 m, under hold_s = 2 s old) vetoes the
    # 15 m keypoint; with the depth back and consistent with its history (under 2 s old), it
    # vetoes it again: 12 + 90.
    assert estimator.stats.keypoint_rejected == 102
    assert max(abs(e.distance_m - 5.0) for e in estimates) < 0.1
    assert not any(e.keypoint_used for e in estimates[30:])


def background_stream() -> list[Measurement]:
    """30 Hz: 3 s standing at 2.5 m (both readings right), then 0.6 s in which the torso's
    line reads the background at 9.3 m while the keypoint stays right, then 1 s with the
    depth back: the trace of docs/depth-bias.md, "A lock-out recovery that does not follow
    a jump" (there 0.95 s; coasting longer, these configs' process noise lets the inner
    gate take 6.8 m by itself)."""
    frames = [(2.5, 2.5)] * 90 + [(2.5, 9.3)] * 18 + [(2.5, 2.5)] * 30
    return [
        Measurement(t_ns=round(k * 1e9 / 30), keypoint_m=kp, depth_m=d)
        for k, (kp, d) in enumerate(frames)
    ]


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_a_background_the_line_sees_is_not_taken_for_a_lost_track(kind: str) -> None:
    """Without the rate limit the background vouches for itself in the depth history after
    4 frames (more than half of the 6 readings `keypoint_check.history` keeps by default),
    the keypoint check then drops the keypoint, and the recovery takes the background after
    10 rejections: the estimate runs metres off. With it the run jumped 6.8 m in one frame
    from a track of 90 readings, no recovery starts, and the estimate coasts without
    readings until the depth comes back."""
    plain = create(lockout_config(kind, check=True, recover=True))
    limited = create(lockout_config(kind, check=True, recover=True, max_rate_mps=6.0))
    errors = []
    for estimator in (plain, limited):
        estimates = [estimator.update(m) for m in background_stream()]
        errors.append(max(abs(e.distance_m - 2.5) for e in estimates))
    assert errors[0] > 3.0, errors
    assert errors[1] < 0.5, errors
    assert plain.stats.gate_recoveries == 1 and plain.stats.gate_recoveries_refused == 0
    assert limited.stats.gate_recoveries == 0 and limited.stats.gate_recoveries_refused == 1


# --- a jump of both sensors (`gate.restart_after`) --------------------------------------------


def test_jump_watch_hand_worked() -> None:
    # k = sqrt(9) = 3. Depth 9.0 (sigma 0.1), keypoint 9.2 (sigma 0.3): |0.2| <= 3 * 0.316.
    # Prediction 3.7 (variance 0.01): |9.2 - 3.7| = 5.5 > 3 * sqrt(0.01 + 0.09) = 0.95.
    watch = JumpWatch(GateConfig(kind="chi2", chi2_threshold=9.0, restart_after=3))
    jump = ((9.0, 0.1), (9.2, 0.3), (3.7, 0.01))
    assert [watch.jumped(*jump) for _ in range(7)] == [False, False, True] * 2 + [False]
    watch.reset()
    assert [watch.jumped(*jump) for _ in range(2)] == [False, False]
    # The keypoint disagrees with the depth (|9.2 - 8.0| = 1.2 > 0.95): a depth outlier,
    # not a jump, and the count starts again.
    assert not watch.jumped((8.0, 0.1), (9.2, 0.3), (3.7, 0.01))
    assert [watch.jumped(*jump) for _ in range(3)] == [False, False, True]
    # The keypoint agrees with the prediction (|4.5 - 3.7| = 0.8 <= 3 * sqrt(0.01 + 0.09)).
    watch.jumped(*jump)
    assert not watch.jumped((4.6, 0.1), (4.5, 0.3), (3.7, 0.01))
    assert not watch.jumped(*jump)
    # No gated depth this frame, or no keypoint: the count starts again.
    watch.jumped(*jump)
    assert not watch.jumped(None, (9.2, 0.3), (3.7, 0.01))
    assert not watch.jumped((9.0, 0.1), None, (3.7, 0.01))
    assert [watch.jumped(*jump) for _ in range(3)] == [False, False, True]


def test_jump_watch_off_never_fires() -> None:
    watch = JumpWatch(GateConfig(kind="chi2"))  # restart_after 0 unless a config says so
    assert not any(watch.jumped((9.0, 0.1), (9.0, 0.3), (3.7, 0.01)) for _ in range(100))


def step_stream(after_m: float = 9.0) -> list[Measurement]:
    """Both sensors at 3.67 m for 30 frames, then both at `after_m` for 60 (30 Hz, agreeing:
    a swap under one track id)."""
    return [
        Measurement(
            t_ns=(k + 1) * 33_333_333,
            keypoint_m=3.67 if k < 30 else after_m,
            depth_m=3.67 if k < 30 else after_m,
            keypoint_sigma_m=0.3,
            depth_sigma_m=0.05,
            track_id=1,
        )
        for k in range(90)
    ]


def step_config(kind: str, restart_after: int) -> EstimatorConfig:
    return EstimatorConfig(
        kind=kind,
        gate=GateConfig(kind="chi2", recover=True, restart_after=restart_after),
        depth_noise=DepthNoiseConfig(kind="d435i"),
        keypoint_noise=KeypointNoiseConfig(kind="proportional"),
        ekf=EkfConfig(variant="keypoint_measurement"),
        keypoint_check=KeypointCheckConfig(enabled=True),
    )


def test_a_jump_of_both_sensors_restarts_the_smoother_instead_of_ringing() -> None:
    plain = create(step_config("smoother", 0))
    without = [plain.update(m) for m in step_stream()]
    # Without the restart the window, still holding the 3.67 m readings, rings: more than
    # 1 m past 9.0 m at a rate above 10 m/s, its sigma a tenth of that error (14 sigma).
    peak = max(without[30:], key=lambda e: e.distance_m)
    assert peak.distance_m > 10.0 and peak.distance_m - 9.0 > 10 * math.sqrt(peak.variance_m2)
    assert max(e.rate_mps for e in without[30:]) > 10.0
    smoother = create(step_config("smoother", 3))
    with_ = [smoother.update(m) for m in step_stream()]
    # Frames 30-31 gated, the third restarts the track from its readings.
    assert [e.depth_gated for e in with_[30:33]] == [True, True, False]
    assert smoother.stats.jump_restarts == 1 and smoother.stats.depth_gated == 2
    assert with_[32].distance_m == pytest.approx(9.0, abs=1e-6) and with_[32].rate_mps == 0.0
    assert max(abs(e.distance_m - 9.0) for e in with_[32:]) < 0.01


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_a_depth_step_the_keypoint_does_not_share_is_no_jump(kind: str) -> None:
    stream = [
        dataclasses.replace(m, keypoint_m=3.67) if m.depth_m == 9.0 else m for m in step_stream()
    ]
    estimator = create(step_config(kind, 3))
    for m in stream:
        estimator.update(m)
    assert estimator.stats.jump_restarts == 0
