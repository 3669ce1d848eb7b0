"""`cbgraph follow-sim`: closed-loop following simulation (person, drone, sensors, estimator,
follow controller). Writes the run's CSV and plot, prints its figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from cbgraph.cli.options import add_config_option

__all__ = ["register"]

DEFAULT_SCENARIO = "outdoor_walk"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "follow-sim",
        help="simulate the drone following a person under the follow controller",
        description=(
            "Closed-loop following: the person walks a simulated outdoor run, the drone "
            "follows under the PID follow controller, and each frame's readings come from "
            "the true relative geometry through the simulated D435i and pose network. "
            "Writes follow.csv and follow.png to --output and prints set-point RMSE, "
            "minimum distance and time outside the 3-10 m band."
        ),
    )
    add_config_option(parser)
    parser.add_argument(
        "--estimator",
        default=None,
        help="ekf, smoother, or truth (an oracle); default: the config's estimator.kind",
    )
    parser.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        help=f"a simulation scenario (default: {DEFAULT_SCENARIO}; outdoor runs: "
        "outdoor_walk, outdoor_run, outdoor_postures)",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="cut the run to S seconds (default: the whole scenario)",
    )
    parser.add_argument(
        "--output",
        type=Path,
        default=Path("follow-sim"),
        help="folder for follow.csv and follow.png (default: ./follow-sim)",
    )
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cbgraph.config import load_config
    from cbgraph.pipeline.follow import simulate_follow
    from cbgraph.sim.closed_loop import (
        SAFETY_BAND_M,
        estimator_kinds,
        follow_metrics,
        plot_follow_run,
    )
    from cbgraph.sim.scenarios import SCENARIOS

    config = load_config(args.config)
    if args.estimator is not None and args.estimator not in estimator_kinds():
        raise ValueError(
            f"--estimator: unknown estimator {args.estimator!r}; "
            f"known: {', '.join(estimator_kinds())}"
        )
    if args.scenario not in SCENARIOS:
        raise ValueError(
            f"--scenario: unknown scenario {args.scenario!r}; "
            f"known scenarios: {', '.join(SCENARIOS)}"
        )
    run = simulate_follow(
        config,
        args.scenario,
        estimator=args.estimator,
        seed=args.seed,
        max_duration_s=args.duration,
    )
    m = follow_metrics(run)
    out: Path = args.output
    csv_path = run.write_csv(out / "follow.csv")
    png_path = plot_follow_run(run, out / "follow.png")
    lo, hi = SAFETY_BAND_M
    print(
        f"follow-sim: {run.scenario}, estimator {run.estimator}, seed {run.seed}, "
        f"{m.commands} frames ({run.t_s[-1]:.1f} s)"
    )
    print(f"  set-point RMSE      {m.setpoint_rmse_m:.3f} m (set point {run.setpoint_m:g} m)")
    print(f"  minimum distance    {m.min_distance_m:.3f} m")
    print(
        f"  time outside {lo:g}-{hi:g} m {m.outside_s:.2f} s "
        f"(below {m.below_s:.2f} s, above {m.above_s:.2f} s)"
    )
    print(f"  estimate RMSE       {m.estimate_rmse_m:.3f} m")
    print(f"  rate RMSE           {m.rate_rmse_mps:.3f} m/s (what the derivative term reads)")
    print(f"  stale commands      {m.stale_commands} of {m.commands}")
    print(f"  control effort      {m.effort_mps:.1f} m/s (sum of |change of command|)")
    print(f"  commands by reason  {', '.join(f'{k} {v}' for k, v in sorted(m.reasons.items()))}")
    print(f"wrote {csv_path} and {png_path}")
    return 0
