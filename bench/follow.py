"""Closed-loop following benchmark: does the estimator keep the person safe?

For each estimator (the paper's EKF, the fixed-lag smoother, and the `truth` oracle as the
controller's own limit) over several seeds and the outdoor-like runs: RMSE of the true
distance from the set point, the minimum range reached, time below 3 m and above 10 m,
commands issued on a stale estimate, control effort. Writes bench/results/follow.md and
PNG plots there.

    PYTHONPATH=. python bench/follow.py [--seeds 4] [--config CFG] [--output bench/results]
    PYTHONPATH=. python bench/follow.py --first-seed 4 --output /tmp/tuning   # seeds 4-7: to choose
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from bench.report import write_report
from cbgraph.config import load_config
from cbgraph.paths import config_path
from cbgraph.pipeline.follow import run_closed_loop, simulate_follow
from cbgraph.sim.closed_loop import (
    FOLLOW_SCENARIOS,
    FollowMetrics,
    follow_metrics,
    plot_follow_run,
)
from cbgraph.sim.scenarios import Trajectory

ESTIMATORS = ("ekf", "smoother", "truth")


def _shown(path: str) -> str:
    """A config path relative to the repository where it lies inside it."""
    from cbgraph.paths import REPO_ROOT

    p = Path(path).resolve()
    return str(p.relative_to(REPO_ROOT)) if p.is_relative_to(REPO_ROOT) else path


def _check(config) -> None:  # type: ignore[no-untyped-def]
    """Correctness first: the oracle loop settles on a still person, and runs repeat by seed."""
    n = 20 * 30 + 1
    t_ns = np.rint(np.arange(n) * (1e9 / config.sim.rate_hz)).astype(np.int64)
    zeros = np.zeros(n)
    still = Trajectory("still", t_ns, np.full(n, 8.0), zeros, zeros, zeros, zeros, outdoor=True)
    run = run_closed_loop(config, still, estimator="truth")
    err = float(np.max(np.abs(run.true_distance_m[-60:] - config.control.setpoint_m)))
    if err > 0.05:
        sys.exit(f"check failed: the oracle loop ends {err:.3f} m off the set point")
    a = simulate_follow(config, "outdoor_walk", estimator="ekf", seed=1, max_duration_s=3.0)
    b = simulate_follow(config, "outdoor_walk", estimator="ekf", seed=1, max_duration_s=3.0)
    if not np.array_equal(a.estimate_m, b.estimate_m):
        sys.exit("check failed: the same seed gave different runs")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument(
        "--first-seed",
        type=int,
        default=0,
        help="the first seed (default 0: the table's seeds; 4: the tuning seeds 4-7)",
    )
    parser.add_argument("--config", default=None)
    parser.add_argument("--output", type=Path, default=Path("bench/results"))
    args = parser.parse_args(argv)
    config = load_config(None if args.config is None else config_path(args.config))
    _check(config)

    from tqdm import tqdm

    jobs = [
        (sc, est, seed)
        for sc in FOLLOW_SCENARIOS
        for est in ESTIMATORS
        for seed in range(args.first_seed, args.first_seed + args.seeds)
    ]
    results: dict[tuple[str, str], list[FollowMetrics]] = defaultdict(list)
    plots_dir = args.output / "follow"
    for sc, est, seed in tqdm(jobs, desc="follow runs", unit="run"):
        run = simulate_follow(config, sc, estimator=est, seed=seed)
        results[(sc, est)].append(follow_metrics(run))
        if seed == args.first_seed:
            plot_follow_run(run, plots_dir / f"{sc}_{est}.png")
    summary = _summary_plot(results, args.output / "follow_summary.png")

    given = argv if argv is not None else sys.argv[1:]
    command = " ".join(["PYTHONPATH=.", "python", "bench/follow.py", *map(shlex.quote, given)])
    lines = [
        "# Closed-loop following benchmark",
        "",
        f"Command: `{command}`",
        "",
        f"Config: `{_shown(config.source_file)}`; {args.seeds} seeds "
        f"({args.first_seed}..{args.first_seed + args.seeds - 1}) per "
        f"scenario and estimator; set point {config.control.setpoint_m:g} m, minimum distance "
        f"{config.control.min_distance_m:g} m, {config.sim.rate_hz:g} Hz, drone velocity time "
        f"constant {config.control.drone.velocity_time_constant_s:g} s. `truth` is an oracle "
        "estimator (the true distance): the controller's own limit.",
        "",
        "Per cell: mean over seeds; `min range` is the minimum over all seeds (worst case). "
        "Range is the Euclidean camera-to-person distance; set-point RMSE is on the "
        "optical-axis distance the controller holds. Effort: sum of |change of commanded "
        "velocity| (m/s) per run. Stale: commands issued while the estimate had used no "
        "reading for more than max_estimate_age_s.",
        "",
    ]
    for sc in FOLLOW_SCENARIOS:
        lines += [
            f"## {sc}",
            "",
            "| estimator | set-point RMSE (m) | estimate RMSE (m) | rate RMSE (m/s) "
            "| min range (m) | below 3 m (s) | above 10 m (s) | stale cmds | guard cmds "
            "| effort (m/s) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for est in ESTIMATORS:
            ms = results[(sc, est)]
            lines.append(
                f"| {est} | {_mean([m.setpoint_rmse_m for m in ms]):.3f} "
                f"| {_mean([m.estimate_rmse_m for m in ms]):.3f} "
                f"| {_mean([m.rate_rmse_mps for m in ms]):.3f} "
                f"| {min(m.min_distance_m for m in ms):.2f} "
                f"| {_mean([m.below_s for m in ms]):.2f} "
                f"| {_mean([m.above_s for m in ms]):.2f} "
                f"| {_mean([m.stale_commands for m in ms]):.1f} "
                f"| {_mean([m.reasons.get('min_distance_guard', 0) for m in ms]):.1f} "
                f"| {_mean([m.effort_mps for m in ms]):.1f} |"
            )
        lines += ["", f"![{sc}](follow/{sc}_smoother.png) ![{sc}](follow/{sc}_ekf.png)", ""]
    lines += [f"![summary]({summary.name})", ""]
    write_report(lines, args.output / "follow.md")
    return 0


def _mean(values: list[float] | list[int]) -> float:
    finite = [float(v) for v in values if math.isfinite(v)]
    return sum(finite) / len(finite) if finite else math.nan


def _summary_plot(results: dict[tuple[str, str], list[FollowMetrics]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    x = np.arange(len(FOLLOW_SCENARIOS))
    width = 0.8 / len(ESTIMATORS)
    panels = (
        ("set-point RMSE (m)", lambda ms: _mean([m.setpoint_rmse_m for m in ms])),
        ("min range, worst seed (m)", lambda ms: min(m.min_distance_m for m in ms)),
        ("time outside 3-10 m (s)", lambda ms: _mean([m.outside_s for m in ms])),
    )
    for ax, (label, fn) in zip(axes, panels, strict=True):
        for i, est in enumerate(ESTIMATORS):
            ax.bar(
                x + i * width, [fn(results[(sc, est)]) for sc in FOLLOW_SCENARIOS], width, label=est
            )
        ax.set_xticks(x + width * (len(ESTIMATORS) - 1) / 2, FOLLOW_SCENARIOS, fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[1].axhline(3.0, color="tab:red", lw=0.8, ls="--")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    sys.exit(main())
