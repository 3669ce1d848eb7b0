"""`cbgraph simulate`, `cbgraph estimate` and `cbgraph eval` chained, and `eval` on hand-made files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from cbgraph.cli.eval import evaluate_files
from cbgraph.cli.main import main
from cbgraph.errors import InputError
from cbgraph.io.csv_files import read_measurements
from cbgraph.sim.truth import read_truth_csv
from estimators.registry import REGISTRY, capabilities


def test_eval_hand_worked(tmp_path: Path) -> None:
    truth = tmp_path / "truth.csv"
    truth.write_text("t_ns,distance_m\n0,2.0\n100,2.0\n200,4.0\n", encoding="utf-8")
    est = tmp_path / "est.csv"
    # Stamp 150 is between truth rows: truth there is 3.0 by linear interpolation.
    # Errors: 0.1 (at 0), -0.1 (at 100), 0.3 (at 150); stamp 300 is past the truth: unscored.
    est.write_text(
        "t_ns,distance_m,rate_mps,variance_m2,depth_used\n"
        "0,2.1,0,0.0121,1\n100,1.9,0,0.0121,1\n150,3.3,0,0.0121,0\n300,4.0,0,0.0121,1\n",
        encoding="utf-8",
    )
    r = evaluate_files(est, truth)
    assert r["frames"] == 4 and r["frames_without_truth"] == 1
    online = r["online"]
    assert online["frames_scored"] == 3
    mean = (0.1 - 0.1 + 0.3) / 3
    rmse = math.sqrt((0.01 + 0.01 + 0.09) / 3)
    assert online["abs_mean_cm"] == pytest.approx(100 * mean)
    assert online["rmse_cm"] == pytest.approx(100 * rmse)
    assert online["std_cm"] == pytest.approx(100 * math.sqrt(rmse**2 - mean**2))
    # NEES: (0.01 + 0.01 + 0.09) / 0.0121 / 3; within 1 sigma (0.11 m): the two 0.1 m errors.
    assert online["nees"] == pytest.approx(0.11 / 0.0121 / 3)
    assert online["within_1sigma"] == pytest.approx(2 / 3)
    assert "smoothed" not in r


def test_eval_rejects_a_non_estimate_file(tmp_path: Path) -> None:
    truth = tmp_path / "truth.csv"
    truth.write_text("t_ns,distance_m\n0,2.0\n100,2.0\n", encoding="utf-8")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.csv: not an estimate CSV"):
        evaluate_files(bad, truth)


def test_simulate_estimate_eval_chain(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", "discrete", "--seed", "3", "--max-seconds", "5", "--output", str(out)]) == 0
    measurements = read_measurements(out / "measurements.csv").measurements
    t_ns, truth_m = read_truth_csv(out / "truth.csv")
    assert len(measurements) == t_ns.size == 151  # 5 s at 30 Hz, both ends
    assert [m.t_ns for m in measurements] == t_ns.tolist()
    for kind in sorted(REGISTRY):
        est = tmp_path / f"{kind}.csv"
        assert main(["estimate", "--estimator", kind, "--measurements", str(out / "measurements.csv"), "--output", str(est)]) == 0
        capsys.readouterr()
        assert main(["eval", "--estimates", str(est), "--truth", str(out / "truth.csv"), "--json"]) == 0
        figures = json.loads(capsys.readouterr().out)
        assert figures["frames"] == 151 and figures["frames_without_truth"] == 0
        # A person within 0.5-7 m and a working estimator: well under a metre of RMSE.
        assert 0 < figures["online"]["rmse_cm"] < 100
        assert ("smoothed" in figures) == capabilities(kind).smoothed
