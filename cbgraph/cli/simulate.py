"""`cbgraph simulate`: write a simulated run as a measurement CSV and its ground truth, so
that any run can be replayed through any config with `cbgraph estimate` and scored with
`cbgraph eval`."""

from __future__ import annotations

import argparse
from pathlib import Path

from cbgraph.cli.options import add_config_option

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from cbgraph.sim.scenarios import SCENARIOS

    p = sub.add_parser(
        "simulate",
        help="write a simulated run: measurements.csv and truth.csv",
        description="Simulate one scenario and write DIR/measurements.csv (the format "
        "`cbgraph estimate` reads) and DIR/truth.csv (t_ns,distance_m).",
    )
    p.add_argument("--scenario", default="discrete", choices=list(SCENARIOS))
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    add_config_option(p, "config whose sim: section is used")
    p.add_argument("--max-seconds", type=float, default=None, help="cut the run to this length")
    p.add_argument("--output", type=Path, default=Path("cbgraph-sim"), help="output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cbgraph.config import load_config
    from cbgraph.io.csv_files import MeasurementCsvWriter
    from cbgraph.sim import PAPER_FRONTEND, simulate
    from cbgraph.sim.truth import write_truth_csv

    config = load_config(args.config)
    sim = simulate(args.scenario, args.seed, config.sim, max_duration_s=args.max_seconds)
    measurements = sim.measurements(PAPER_FRONTEND)
    out: Path = args.output
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "measurements.csv", "w", newline="", encoding="utf-8") as handle:
        MeasurementCsvWriter(handle).write_all(measurements)
    write_truth_csv(out / "truth.csv", sim.t_ns, sim.truth_m)
    print(
        f"{args.scenario} seed {args.seed}: {len(measurements)} frames -> "
        f"{out / 'measurements.csv'}, {out / 'truth.csv'}"
    )
    return 0
