"""`cbgraph frame` and `cbgraph calibrate` end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cbgraph.cli.main import main
from cbgraph.config import load_config
from cbgraph.frontend.monocular import PaperModel

from .conftest import FIVE_PEOPLE


def test_calibrate_pinhole_writes_a_loadable_config(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(8)
    d = rng.uniform(1.5, 6.0, 40)
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("sh_px,distance_m\n" + "".join(f"{612 * 0.46 / z:.4f},{z:.4f}\n" for z in d))
    out = tmp_path / "cal.yaml"
    assert (
        main(
            [
                "calibrate",
                "--input",
                str(pairs),
                "--model",
                "pinhole",
                "--fx",
                "612",
                "--output",
                str(out),
            ]
        )
        == 0
    )
    cfg = load_config(out)
    assert cfg.frontend.monocular.kind == "pinhole"
    assert cfg.frontend.monocular.pinhole.sh_length_m == pytest.approx(0.46, abs=1e-4)
    assert "sh_length_m = 0.4600 m from 40 pairs" in capsys.readouterr().out


def test_calibrate_paper(tmp_path: Path) -> None:
    x = np.linspace(185, 420, 30)
    d = [PaperModel().distance_m(float(v), 1.0) * 1.05 for v in x]
    pairs = tmp_path / "pairs.csv"
    pairs.write_text(
        "sh_px,distance_m\n" + "".join(f"{a},{b}\n" for a, b in zip(x, d, strict=False))
    )
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "--input", str(pairs), "--model", "paper", "--output", str(out)]) == 0
    fitted = PaperModel(load_config(out).frontend.monocular.paper)
    assert fitted.distance_m(300.0, 1.0) == pytest.approx(
        PaperModel().distance_m(300.0, 1.0) * 1.05, rel=0.01
    )


def test_calibrate_keeps_reference_fx_and_the_base_config(tmp_path: Path) -> None:
    """The written file used to hold the fitted coefficients alone: used as --config it
    reset the noise model and dropped reference_fx_px."""
    base = tmp_path / "base.yaml"
    base.write_text(
        "extends: paper\nfrontend:\n  monocular:\n    paper:\n      reference_fx_px: 919.0\n",
        encoding="utf-8",
    )
    x = np.linspace(185, 420, 30)
    d = [PaperModel().distance_m(float(v), 1.0) * 1.05 for v in x]
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("sh_px,distance_m\n" + "".join(f"{a},{b}\n" for a, b in zip(x, d, strict=True)))
    out = tmp_path / "cal.yaml"
    argv = ["calibrate", "--input", str(pairs), "--model", "paper", "--fx", "919"]
    assert main([*argv, "--output", str(out), "--config", str(base)]) == 0
    calibrated = load_config(out)
    assert calibrated.frontend.monocular.paper.reference_fx_px == 919.0
    # Everything the fit does not touch is the base config's (paper.yaml's, through base).
    assert calibrated.estimator == load_config(base).estimator
    assert calibrated.estimator.depth_noise.kind == "paper"
    assert calibrated.frontend.monocular.sigma == load_config("paper").frontend.monocular.sigma
    # A shipped base is named by its name.
    out2 = tmp_path / "cal2.yaml"
    assert main([*argv, "--output", str(out2), "--config", "paper"]) == 0
    assert "extends: paper\n" in out2.read_text(encoding="utf-8")


def test_calibrate_bad_csv(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("sh_px,dist\n100,2\n")
    assert (
        main(
            [
                "calibrate",
                "--input",
                str(pairs),
                "--model",
                "pinhole",
                "--fx",
                "600",
                "--output",
                str(tmp_path / "o.yaml"),
            ]
        )
        == 2
    )
    assert "missing column 'distance_m' (have: sh_px, dist)" in capsys.readouterr().err
    pairs.write_text("sh_px,distance_m\n100,abc\n")
    assert (
        main(
            [
                "calibrate",
                "--input",
                str(pairs),
                "--model",
                "pinhole",
                "--fx",
                "600",
                "--output",
                str(tmp_path / "o.yaml"),
            ]
        )
        == 2
    )
    assert "line 2: not a number" in capsys.readouterr().err


def test_frame_on_five_people(five_people, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    ann = tmp_path / "ann.png"
    argv = [
        "frame",
        "--color",
        str(FIVE_PEOPLE / "five_people_rgb.png"),
        "--depth",
        str(FIVE_PEOPLE / "five_people_depth_mm.png"),
        "--fx",
        "525",
        "--fy",
        "525",
        "--cx",
        "319.5",
        "--cy",
        "239.5",
        "--json",
        "--annotate",
        str(ann),
    ]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    people = data["people"]
    assert len(people) == 5
    for p in people:
        assert set(p["keypoints"]) == {"left_shoulder", "right_shoulder", "left_hip", "right_hip"}
        assert p["sh_px"] > 50 and 1.7 < p["depth_m"] < 2.9
        assert abs(p["keypoint_m"]["pinhole"] - p["depth_m"]) < 0.25
        assert (
            p["keypoint_m"]["paper"] is None
            and "out of the paper model's range" in p["keypoint_reason"]["paper"]
        )
        assert p["depth_valid_count"] > 0
    import cv2

    image = cv2.imread(str(ann))
    assert image.shape == (480, 1280, 3)  # colour | depth side by side


def test_frame_refuses_depth_of_another_size(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    import cv2

    from .conftest import asset

    small = tmp_path / "d.png"
    cv2.imwrite(str(small), np.full((10, 10), 1000, np.uint16))
    argv = [
        "frame",
        "--color",
        str(asset("bus.jpg")),
        "--depth",
        str(small),
        "--fx",
        "600",
        "--fy",
        "600",
        "--cx",
        "405",
        "--cy",
        "540",
    ]
    assert main(argv) == 2
    assert "depth image is 10x10 px but the colour image is 810x1080 px" in capsys.readouterr().err
