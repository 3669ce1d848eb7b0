"""Ablation of the two beyond-the-paper guards: the keypoint cross-check and the chi2 gate's
lock-out recovery (docs/paper-mapping.md, "Beyond the paper").

Per scenario and seed, one simulated stream (the paper's front end, as bench/accuracy.py);
on it: depth only, the smoother (data/configs/default.yaml, lag 1 s) and every EKF variant
with the chi2 gate (data/configs/paper.yaml with `gate.kind: chi2`, as bench/accuracy.py's
variant table), each with both guards off (the state before), the cross-check only, the
recovery only, and both. Checks first that with both off every estimator gives exactly the
estimates of the config without the new keys (the guards are inert when off).

    PYTHONPATH=. python bench/robustness.py                     # 6 scenarios x seeds 0-4
    PYTHONPATH=. python bench/robustness.py --seeds 2 --scenarios outdoor_postures

Writes bench/results/robustness.md.
"""

from __future__ import annotations

import argparse
import datetime as dt
import shlex
import sys
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from cbgraph.config import load_config  # noqa: E402
from cbgraph.metrics import error_stats, online_series  # noqa: E402
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.pipeline.evaluate import run_estimator  # noqa: E402
from cbgraph.sim import PAPER_FRONTEND, SCENARIOS, simulate  # noqa: E402
from cbgraph.sim.evaluate import raw_series  # noqa: E402
from estimators.config import EstimatorConfig  # noqa: E402
from estimators.ekf import VARIANTS  # noqa: E402

GUARDS = ("off", "keypoint check", "recovery", "both")


def with_guards(config: EstimatorConfig, base: EstimatorConfig, guards: str) -> EstimatorConfig:
    """`config` with the cross-check and the recovery set as `guards` says; their
    parameters (when on) from `base` (data/configs/default.yaml)."""
    check = replace(base.keypoint_check, enabled=guards in ("keypoint check", "both"))
    gate = replace(
        config.gate,
        recover=guards in ("recovery", "both"),
        recover_after=base.gate.recover_after,
        recover_tolerance_sigma=base.gate.recover_tolerance_sigma,
    )
    return replace(config, keypoint_check=check, gate=gate)


def estimators(default: EstimatorConfig, paper: EstimatorConfig) -> dict[str, EstimatorConfig]:
    out = {"smoother 1 s": replace(default, smoother=replace(default.smoother, lag_s=1.0))}
    for variant in VARIANTS:
        out[f"ekf {variant} / chi2"] = replace(
            paper, ekf=replace(paper.ekf, variant=variant), gate=replace(paper.gate, kind="chi2")
        )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--output", type=Path, default=REPO / "bench" / "results")
    args = parser.parse_args(argv)
    scenarios = args.scenarios.split(",")
    seeds = list(range(args.seeds))

    cfg = load_config(config_path("default"))
    default = cfg.estimator
    paper = load_config(config_path("paper")).estimator
    methods = estimators(default, paper)

    from tqdm import tqdm

    started = time.perf_counter()
    sq: dict[tuple[str, str, str], list[np.ndarray]] = defaultdict(list)
    counts: dict[tuple[str, str, str], list[int]] = defaultdict(lambda: [0, 0, 0])
    depth_err: dict[str, list[np.ndarray]] = defaultdict(list)
    checked = False
    for scenario, seed in tqdm(
        [(s, k) for s in scenarios for k in seeds], desc="robustness", unit="run"
    ):
        run = simulate(scenario, seed, cfg.sim)
        stream = run.measurements(PAPER_FRONTEND)
        truth = run.truth_m
        depth_err[scenario].append(raw_series(stream).depth_m - truth)
        for name, config in methods.items():
            if not checked:
                # Correctness first: with the guards off the estimator is the one before them.
                plain = replace(
                    config,
                    keypoint_check=type(config.keypoint_check)(),
                    gate=replace(config.gate, recover=False),
                )
                a = online_series(run_estimator(plain, stream)[0]).distance_m
                b = online_series(run_estimator(with_guards(config, default, "off"), stream)[0])
                if not np.array_equal(a, b.distance_m, equal_nan=True):
                    sys.exit(f"check failed: {name} with the guards off differs from before")
            for guards in GUARDS:
                estimates, est = run_estimator(with_guards(config, default, guards), stream)
                err = online_series(estimates).distance_m - truth
                sq[(scenario, name, guards)].append(err)
                c = counts[(scenario, name, guards)]
                c[0] += est.stats.keypoint_rejected
                c[1] += est.stats.depth_gated
                c[2] += sum(e.depth_used for e in estimates)
        checked = True
    elapsed = time.perf_counter() - started

    def rmse_cm(errs: list[np.ndarray]) -> float:
        return 100.0 * error_stats(np.concatenate(errs), np.zeros(sum(e.size for e in errs))).rmse_m

    given = argv if argv is not None else sys.argv[1:]
    command = " ".join(["PYTHONPATH=.", "python", "bench/robustness.py", *map(shlex.quote, given)])
    lines = [
        "# Robustness: keypoint cross-check and gate lock-out recovery (simulation)",
        "",
        f"Command: `{command}`  ",
        f"Date: {dt.datetime.now().strftime('%Y-%m-%d %H:%M')}; "
        f"seeds {', '.join(map(str, seeds))}; "
        f"{elapsed:.0f} s on this machine.",
        "",
        "Online RMSE [cm], pooled over seeds, on the paper's front end stream (as "
        "bench/accuracy.py). `off` is each estimator as before the guards; parameters when on: "
        "data/configs/default.yaml (`keypoint_check`, `gate.recover*`). The smoother is "
        "default.yaml at a 1 s lag; the EKF variants are paper.yaml with the chi2 gate. "
        "Checked first: with both guards off every estimator gives bit-identical estimates to "
        "the config without the new keys.",
        "",
    ]
    header = "| estimator | " + " | ".join(scenarios) + " |"
    rule = "|---|" + "---:|" * len(scenarios)
    lines += [
        "## Depth only",
        "",
        header,
        rule,
        "| depth only | " + " | ".join(f"{rmse_cm(depth_err[s]):.2f}" for s in scenarios) + " |",
        "",
    ]
    for name in methods:
        lines += [f"## {name}", "", header.replace("estimator", "guards"), rule]
        for guards in GUARDS:
            cells = [f"{rmse_cm(sq[(s, name, guards)]):.2f}" for s in scenarios]
            lines.append(f"| {guards} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Keypoints dropped / depth readings gated / depth readings used (off, both):",
            "",
        ]
        lines += [header.replace("estimator", "counts"), rule]
        for guards in ("off", "both"):
            cells = ["{} / {} / {}".format(*counts[(s, name, guards)]) for s in scenarios]
            lines.append(f"| {guards} | " + " | ".join(cells) + " |")
        lines.append("")
    out = args.output / "robustness.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
