"""`cbgraph demo`: the README's main job.

By default (`--source sample`) it makes the sample recording (a ROS 2 bag with a real person
composited at simulated distances), runs the real front end (YOLO11n-pose) and both
estimators over it and prints the paper's table. `--source sim` simulates one of the paper's
scenarios instead (no network), runs the paper's EKF and the smoother on it, prints the
table and writes the plot and CSVs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cbgraph.config import Config
    from cbgraph.pipeline.offline import RunResult

__all__ = ["register", "run", "run_sample_demo"]

DEFAULT_SCENARIO = "discrete"


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from cbgraph.sim.scenarios import SCENARIOS

    p = sub.add_parser(
        "demo",
        help="compare the paper's EKF with the smoother on the sample recording or a simulation",
        description="--source sample (default): make the sample recording, run the real front "
        "end (YOLO11n-pose) and the paper's EKF (data/configs/paper.yaml) and the smoother "
        "(data/configs/default.yaml) over it, print the paper's table and write the outputs of "
        "`cbgraph run` into --output/run. --source sim: simulate one scenario (no network), run "
        "both estimators on the same measurements, print the paper's table (|mean error|, "
        "RMSE, std in cm) and write distance.png, measurements.csv, truth.csv, "
        "estimates_ekf.csv and estimates_smoother.csv into --output.",
    )
    p.add_argument(
        "--source",
        choices=("sample", "sim"),
        default="sample",
        help="input: the sample recording through the real network (default), or a simulation",
    )
    p.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        choices=list(SCENARIOS),
        help=f"scenario (default {DEFAULT_SCENARIO})",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--output",
        type=Path,
        default=Path("cbgraph-demo"),
        help="output folder (default ./cbgraph-demo)",
    )
    p.add_argument(
        "--max-seconds", type=float, default=None, help="cut the scenario to this many seconds"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.source == "sample":
        return run_sample(args)
    return run_sim(args)


def run_sample(args: argparse.Namespace) -> int:
    from cbgraph.cli.run import print_result

    if args.scenario != DEFAULT_SCENARIO or args.seed != 0 or args.max_seconds is not None:
        print("note: --scenario, --seed and --max-seconds apply to --source sim only")
    result = run_sample_demo(args.output)
    print_result(result)
    return 0 if result.completed else 1


def run_sim(args: argparse.Namespace) -> int:
    from cbgraph.config import load_config
    from cbgraph.io.csv_files import EstimateCsvWriter, MeasurementCsvWriter
    from cbgraph.metrics import error_stats, online_series, smoothed_series
    from cbgraph.paths import config_path
    from cbgraph.pipeline.evaluate import run_estimators
    from cbgraph.plots import plot_distance_and_error
    from cbgraph.sim import PAPER_FRONTEND, simulate
    from cbgraph.sim.evaluate import raw_series
    from cbgraph.sim.truth import write_truth_csv
    from cbgraph.sinks.tables import TableRow, paper_table
    from estimators.registry import capabilities

    default = load_config(config_path("default"))
    paper = load_config(config_path("paper"))
    sim = simulate(args.scenario, args.seed, default.sim, max_duration_s=args.max_seconds)
    measurements = sim.measurements(PAPER_FRONTEND)
    truth = sim.truth_m
    out: Path = args.output
    out.mkdir(parents=True, exist_ok=True)

    runs = run_estimators({"ekf": paper.estimator, "smoother": default.estimator}, measurements)
    ekf, smoother = runs["ekf"][0], runs["smoother"][0]
    raw = raw_series(measurements)
    ekf_m = online_series(ekf).distance_m
    sm_on = online_series(smoother).distance_m
    sm_lag = smoothed_series(smoother, sim.t_ns).distance_m
    lag = default.estimator.smoother.lag_s
    rows = [
        ("keypoint only", error_stats(raw.keypoint_m, truth)),
        ("depth only", error_stats(raw.depth_m, truth)),
        ("paper EKF (paper.yaml)", error_stats(ekf_m, truth)),
        ("smoother, online (default.yaml)", error_stats(sm_on, truth)),
        (f"smoother, smoothed {lag:g} s later", error_stats(sm_lag, truth)),
    ]

    with open(out / "measurements.csv", "w", newline="", encoding="utf-8") as h:
        MeasurementCsvWriter(h).write_all(measurements)
    write_truth_csv(out / "truth.csv", sim.t_ns, truth)
    for name, estimates in (("ekf", ekf), ("smoother", smoother)):
        with open(out / f"estimates_{name}.csv", "w", newline="", encoding="utf-8") as h:
            writer = EstimateCsvWriter(h, smoothed=capabilities(name).smoothed)
            for e in estimates:
                writer.write(e)
    plot = plot_distance_and_error(
        out / "distance.png",
        sim.trajectory.t_s,
        truth,
        {
            "keypoint only": raw.keypoint_m,
            "depth only": raw.depth_m,
            "paper EKF": ekf_m,
            "smoother (online)": sm_on,
            f"smoother (smoothed, {lag:g} s lag)": sm_lag,
        },
        title=f"cbgraph demo: {args.scenario}, seed {args.seed}",
    )
    ratio = rows[3][1].rmse_m / rows[2][1].rmse_m
    print(
        f"scenario {args.scenario}, seed {args.seed}: {sim.n_frames} frames, "
        f"{sim.trajectory.t_s[-1]:.1f} s, {truth.min():.1f}-{truth.max():.1f} m, "
        f"person S-H length {sim.person.sh_length_m:.3f} m"
    )
    print(paper_table([TableRow.of(label, s) for label, s in rows], markdown=False))
    print(f"smoother / paper EKF RMSE: {ratio:.2f}")
    print(
        f"wrote {plot}, {out / 'measurements.csv'}, {out / 'truth.csv'}, "
        f"{out / 'estimates_ekf.csv'}, {out / 'estimates_smoother.csv'}"
    )
    return 0


def run_sample_demo(
    output_dir: Path | str,
    *,
    config: Config | None = None,
    progress: bool = True,
    max_frames: int | None = None,
) -> RunResult:
    """The README's main job: make the sample recording (once) in `output_dir/sample`, then
    run the real front end and both estimators (EKF and smoother) over it into
    `output_dir/run`. Returns the run's result (its table, counts and outputs). Here, with
    the other entry points, because it composes configs (`cbgraph.config`), which the
    pipeline below it does not import (docs/architecture.md)."""
    from cbgraph.config import load_config
    from cbgraph.paths import config_path
    from cbgraph.pipeline.offline import RunOutputs, run_offline
    from cbgraph.sample.make import make_sample, sample_path

    output_dir = Path(output_dir)
    cfg = config if config is not None else load_config()
    paper = load_config(config_path("paper"))
    bag = sample_path(output_dir / "sample")
    if not bag.exists():
        make_sample(output_dir / "sample")
    run_dir = output_dir / "run"
    kinds = ("ekf", "smoother")
    if (run_dir / "summary.json").exists():
        # A previous demo's outputs: its bags are replaced (rosbags never overwrites one).
        import shutil

        for kind in kinds:
            shutil.rmtree(RunOutputs(run_dir, kinds).bag(kind), ignore_errors=True)
    return run_offline(
        cfg,
        bag,
        run_dir,
        kinds=kinds,
        progress=progress,
        max_frames=max_frames,
        estimator_configs={"ekf": paper.estimator},
    )
