"""The paper's eq. 1 and the pinhole model, their domains, sigmas and fits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbgraph.frontend.errors import OutOfModelRangeError
from cbgraph.frontend.monocular import (
    LogBranch,
    MonocularConfig,
    MonocularModel,
    PaperModel,
    PaperModelConfig,
    PinholeModel,
    PinholeModelConfig,
    build_model,
    fit_paper,
    fit_pinhole,
)


def test_paper_low_branch_hand_worked() -> None:
    # x = 179.4 + e: ln(x - 179.4) = 1, so -48.03 + 401 = 352.97 cm
    assert PaperModel().distance_m(179.4 + math.e, 1.0) == pytest.approx(3.5297)


def test_paper_high_branch_hand_worked() -> None:
    # x = 47.3 + e^5.5 = 291.99 px: -240.2 * 5.5 + 1457 = 135.9 cm
    assert PaperModel().distance_m(47.3 + math.exp(5.5), 1.0) == pytest.approx(1.359)


def test_paper_branch_switch_at_200_px() -> None:
    m = PaperModel()
    # 199.99 uses the low branch, 200 the high one: -240.2 ln(152.7) + 1457 cm
    assert m.distance_m(199.99, 1.0) == pytest.approx((-48.03 * math.log(20.59) + 401) / 100)
    assert m.distance_m(200.0, 1.0) == pytest.approx((-240.2 * math.log(152.7) + 1457) / 100)


@pytest.mark.parametrize("sh_px", [179.4, 150.0, 1.0])
def test_paper_out_of_range_below(sh_px: float) -> None:
    m = PaperModel()
    est = m.estimate(sh_px, 1.0)
    assert est.distance_m is None and est.sigma_m is None
    assert est.reason == f"S-H length {sh_px:.1f} px is out of the paper model's range (> 179.4 px)"
    with pytest.raises(
        OutOfModelRangeError, match=r"out of the paper model's range \(> 179.4 px\)"
    ):
        m.distance_m(sh_px, 1.0)


def test_paper_out_of_range_above() -> None:
    # the high branch reaches 0 cm at x = 47.3 + exp(1457 / 240.2) = 478.16 px
    m = PaperModel()
    assert m.max_px == pytest.approx(47.3 + math.exp(1457 / 240.2))
    with pytest.raises(
        OutOfModelRangeError,
        match=r"S-H length 500.0 px is out of the paper model's range \(< 478.2 px\)",
    ):
        m.distance_m(500.0, 1.0)


def test_paper_reference_focal_length_rescales() -> None:
    # fitted at fx 1000; an image at fx 500 sees half the length: 146 px there is 292 px
    m = PaperModel(PaperModelConfig(reference_fx_px=1000.0))
    assert m.distance_m(146.0, 500.0) == pytest.approx(PaperModel().distance_m(292.0, 1.0))


def test_pinhole_hand_worked() -> None:
    est = PinholeModel().estimate(100.0, 525.0)
    assert est.distance_m == pytest.approx(525 * 0.50 / 100)  # 2.625 m
    # relative sigma: hypot(0.06, 2 px / 100 px)
    assert est.sigma_m == pytest.approx(2.625 * math.hypot(0.06, 0.02))


@pytest.mark.parametrize("sh_px", [0.0, -3.0, math.nan, math.inf])
def test_non_positive_lengths_are_refused(sh_px: float) -> None:
    for model in (PinholeModel(), PaperModel()):
        est = model.estimate(sh_px, 500.0)
        assert not est.ok
        assert est.reason == f"S-H length {sh_px} px is not a positive number"


def test_models_share_the_protocol_and_are_built_by_name() -> None:
    cfg = MonocularConfig()
    for kind, cls in (("pinhole", PinholeModel), ("paper", PaperModel)):
        model = build_model(cfg, kind)
        assert isinstance(model, cls) and isinstance(model, MonocularModel)
    assert isinstance(build_model(cfg), PinholeModel)
    with pytest.raises(
        ValueError, match="unknown monocular model 'sonar'; known models: paper, pinhole"
    ):
        build_model(cfg, "sonar")
    with pytest.raises(ValueError, match="sh_length_m must be a positive number, got 0.0"):
        PinholeModelConfig(sh_length_m=0.0)


def test_fit_pinhole_recovers_length() -> None:
    rng = np.random.default_rng(4)
    d = rng.uniform(1.0, 7.0, 200)
    fx = 612.0
    sh = fx * 0.47 / d
    fit = fit_pinhole(sh, d + rng.normal(0, 0.01, d.size), fx)
    assert fit.config.sh_length_m == pytest.approx(0.47, abs=0.002)
    assert fit.rms_m == pytest.approx(0.01, abs=0.003)
    assert fit.n == 200


def test_fit_paper_recovers_coefficients() -> None:
    truth = PaperModelConfig(
        low=LogBranch(-50.0, 178.0, 410.0), high=LogBranch(-230.0, 40.0, 1420.0)
    )
    x = np.concatenate([np.linspace(185, 199, 10), np.linspace(200, 400, 30)])
    d = np.array([PaperModel(truth).distance_m(float(v), 1.0) for v in x])
    fit = fit_paper(x, d)
    assert fit.kept == ()
    assert fit.rms_m < 1e-4
    # held-out lengths agree with the truth
    for v in (190.0, 250.0, 350.0):
        assert PaperModel(fit.config).distance_m(v, 1.0) == pytest.approx(
            PaperModel(truth).distance_m(v, 1.0), abs=1e-3
        )


def test_fit_paper_keeps_a_branch_with_too_few_pairs() -> None:
    x = np.linspace(210, 400, 12)
    d = np.array([PaperModel().distance_m(float(v), 1.0) for v in x]) * 1.1
    fit = fit_paper(x, d)
    assert fit.kept == ("low",)
    assert fit.config.low == PaperModelConfig().low


def test_fit_rejects_bad_pairs() -> None:
    with pytest.raises(
        ValueError, match=r"pair 1 is not two positive numbers: sh_px=-1.0, distance_m=2.0"
    ):
        fit_pinhole([100.0, -1.0], [2.0, 2.0], 500.0)
    with pytest.raises(ValueError, match="sh_px and distance_m differ in length: 2 and 1"):
        fit_pinhole([100.0, 90.0], [2.0], 500.0)
    with pytest.raises(
        ValueError,
        match=r"need at least 4 \(sh_px, distance_m\) pairs to fit the paper model, got 2",
    ):
        fit_paper([200.0, 250.0], [2.0, 1.5])


def test_shipped_configs_select_the_models(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from cbgraph.config import ConfigError, load_config
    from cbgraph.paths import CONFIG_DIR

    paper = load_config(CONFIG_DIR / "paper.yaml").frontend
    assert (paper.monocular.kind, paper.depth.statistic, paper.depth.sigma) == ("paper", "mean", "none")
    default = load_config(CONFIG_DIR / "default.yaml").frontend
    assert (default.monocular.kind, default.monocular.pinhole.sh_length_m) == ("pinhole", 0.5)
    assert default.depth.statistic == "median"
    bad = tmp_path / "bad.yaml"
    bad.write_text("frontend:\n  depth:\n    statistic: mode\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: frontend.depth.statistic: 'mode' is not one of"):
        load_config(bad)
    bad.write_text("frontend:\n  pose:\n    imgsz: 100\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: frontend.pose: imgsz must be a positive multiple of 32, got 100"):
        load_config(bad)


@pytest.mark.parametrize(("width", "fx"), [(640, 612.0), (848, 612.0 * 848 / 640), (1280, 919.0)])
def test_paper_yaml_eq1_answers_at_every_d435i_resolution(width: int, fx: float) -> None:
    """paper.yaml's eq. 1 is scaled to the camera by its focal length (reference 919 px,
    docs/paper-mapping.md): a 0.50 m S-H line at 1.5 to 2.4 m has a distance at 640x480,
    848x480 and 1280x720 alike, the same at each, within 0.5 m of the truth; at 4 m it is
    past eq. 1's domain (179.4 px at 919 px) at every resolution, and says so."""
    from cbgraph.config import load_config
    from cbgraph.paths import config_path

    paper = load_config(config_path("paper")).frontend.monocular
    assert paper.kind == "paper" and paper.paper.reference_fx_px == 919.0
    model = PaperModel(paper.paper)
    for distance_m in (1.5, 2.0, 2.4):
        sh_px = fx * 0.50 / distance_m
        got = model.estimate(sh_px, fx)
        assert got.distance_m is not None, (width, distance_m, got.reason)
        same = model.estimate(919.0 * 0.50 / distance_m, 919.0).distance_m
        assert got.distance_m == pytest.approx(same, rel=1e-12)
        assert abs(got.distance_m - distance_m) < 0.5
    far = model.estimate(fx * 0.50 / 4.0, fx)
    assert far.distance_m is None and "out of the paper model's range" in str(far.reason)
