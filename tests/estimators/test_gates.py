"""The outlier gates: hand-worked decisions, and what the literal paper gate flags on a
person standing still."""

from __future__ import annotations

import re

import numpy as np
import pytest
from numpy.typing import NDArray

from estimators.config import EkfConfig, EstimatorConfig, GateConfig
from estimators.ekf import PaperEkf
from estimators.gates import ChiSquareGate, NoGate, PaperDerivativeGate, make_gate
from estimators.records import Measurement

QUARTER_S_NS = 250_000_000


def test_chi_square_gate_hand_worked() -> None:
    gate = ChiSquareGate(4.0)
    # S = 0.0625 m^2, threshold 4: accept while y^2 <= 4 * 0.0625 = 0.25, i.e. |y| <= 0.5 m.
    assert gate.accept(0, 5.0, 0.5, 0.0625)  # 0.25 <= 0.25: the boundary is accepted
    assert gate.accept(1, 5.0, -0.5, 0.0625)
    assert not gate.accept(2, 5.0, 0.5001, 0.0625)  # 0.25010001 > 0.25
    assert not gate.accept(3, 5.0, -0.6, 0.0625)  # 0.36 > 0.25
    # A larger S widens the gate: S = 0.25 -> |y| <= 1.0.
    assert gate.accept(4, 5.0, 0.9, 0.25)


def test_chi_square_gate_rejects_a_non_positive_threshold() -> None:
    with pytest.raises(ValueError, match=re.escape("chi2_threshold must be positive, got 0.0")):
        ChiSquareGate(0.0)


def test_paper_gate_hand_worked() -> None:
    gate = PaperDerivativeGate(factor=1.25, window=3)
    # (reading m, expected decision), one per 0.25 s; d = (z_k - z_{k-1}) / 0.25 s.
    cases = [
        (5.00, True),  # first reading: no derivative yet
        (5.25, True),  # d = 1.0; no earlier derivative -> accepted; window [1]
        (5.50, True),  # d = 1.0 <= 1.25 * |1.0|; window [1, 1]
        (6.50, False),  # d = 4.0 > 1.25 * |1.0| = 1.25: outlier; window [1, 1, 4]
        (6.75, True),  # d = (6.75 - 6.50) / 0.25 = 1.0 (the flagged reading is the previous
        #               one); mean [1, 1, 4] = 2.0 -> 1.0 <= 2.5; window [1, 4, 1]
        (6.25, True),  # d = -2.0; mean [1, 4, 1] = 2.0 -> 2.0 <= 2.5; window [4, 1, -2]
        (6.00, True),  # d = -1.0; mean [4, 1, -2] = 1.0 -> 1.0 <= 1.25; window [1, -2, -1]
        (6.00, True),  # d = 0.0; mean [1, -2, -1] = -2/3 -> 0.0 <= 0.833; window [-2, -1, 0]
        (6.25, True),  # d = 1.0; |mean [-2, -1, 0]| = 1.0 -> 1.0 <= 1.25: the absolute value
        #               of the signed mean, so a falling history still admits a rise
    ]
    decisions = [gate.accept(k * QUARTER_S_NS, z, 0.0, 1.0) for k, (z, _) in enumerate(cases)]
    assert decisions == [expected for _, expected in cases]


def test_paper_gate_flags_a_standing_person_whose_signed_mean_is_zero() -> None:
    gate = PaperDerivativeGate(factor=1.25, window=10)
    # 5.0, 5.25, 5.0, 5.25: d = 1, -1, 1. The third derivative meets mean [1, -1] = 0, and
    # 1.0 > 1.25 * 0: flagged although the person has not moved.
    decisions = [
        gate.accept(k * QUARTER_S_NS, z, 0.0, 1.0) for k, z in enumerate([5.0, 5.25, 5.0, 5.25])
    ]
    assert decisions == [True, True, True, False]


def test_paper_gate_reset_forgets_the_history() -> None:
    gate = PaperDerivativeGate(factor=1.25, window=10)
    for k, z in enumerate([5.0, 5.25, 5.5]):
        gate.accept(k * QUARTER_S_NS, z, 0.0, 1.0)
    gate.reset()
    # After a reset a 3 m jump is accepted: no previous reading, then no earlier derivative.
    assert gate.accept(10 * QUARTER_S_NS, 2.0, 0.0, 1.0)
    assert gate.accept(11 * QUARTER_S_NS, 5.0, 0.0, 1.0)


def test_paper_gate_rejects_bad_parameters() -> None:
    with pytest.raises(
        ValueError, match=re.escape("paper gate needs factor > 0 and window >= 1, got 1.25, 0")
    ):
        PaperDerivativeGate(factor=1.25, window=0)


def test_make_gate_builds_the_named_gate() -> None:
    assert isinstance(make_gate(GateConfig(kind="paper")), PaperDerivativeGate)
    assert isinstance(make_gate(GateConfig(kind="chi2")), ChiSquareGate)
    assert isinstance(make_gate(GateConfig(kind="none")), NoGate)
    with pytest.raises(
        ValueError,
        match=re.escape("unknown gate kind 'mahalanobis'; known kinds: chi2, none, paper"),
    ):
        make_gate(GateConfig(kind="mahalanobis"))  # type: ignore[arg-type]


def _standing_person(seed: int, n: int) -> tuple[list[int], NDArray[np.float64]]:
    """A person standing still at 5 m, 1 cm depth noise, 30 Hz stamps."""
    rng = np.random.default_rng(seed)
    stamps_ns = [round(k * 1e9 / 30.0) for k in range(n)]
    depths_m = 5.0 + rng.normal(0.0, 0.01, n)
    return stamps_ns, depths_m


def test_literal_paper_gate_flags_most_frames_of_a_standing_person() -> None:
    stamps_ns, depths_m = _standing_person(seed=20250101, n=3000)
    gate = PaperDerivativeGate(factor=1.25, window=10)
    flagged = [
        not gate.accept(t, float(z), 0.0, 1.0) for t, z in zip(stamps_ns, depths_m, strict=True)
    ]
    share = float(np.mean(flagged[11:]))  # once the 10-derivative window is full
    print(f"literal paper gate flags {share:.1%} of a standing person's 30 Hz frames (1 cm noise)")
    # DESIGN.md quotes "about 80%" from a quick simulation; this implementation of the literal
    # reading (every derivative in the window, the previous reading whether used or not)
    # flags about 93%: derivatives have sigma sqrt(2) * 0.01 * 30 = 0.42 m/s while the mean of
    # ten telescopes to (z_{k-1} - z_{k-11}) / (10 dt), sigma 0.042 m/s.
    assert 0.88 <= share <= 0.97


def test_chi_square_gate_in_the_ekf_flags_almost_nothing_on_the_same_stream() -> None:
    stamps_ns, depths_m = _standing_person(seed=20250101, n=3000)
    config = EstimatorConfig(
        kind="ekf", gate=GateConfig(kind="chi2"), ekf=EkfConfig(variant="constant_velocity")
    )
    ekf = PaperEkf(config)
    for t, z in zip(stamps_ns, depths_m, strict=True):
        ekf.update(Measurement(t_ns=t, depth_m=float(z), depth_sigma_m=0.01))
    share = ekf.stats.depth_gated / len(stamps_ns)
    print(f"chi-square gate (threshold 9) in the EKF flags {share:.2%} of the same frames")
    assert ekf.stats.depth_used + ekf.stats.depth_gated == len(stamps_ns)
    assert share < 0.01
