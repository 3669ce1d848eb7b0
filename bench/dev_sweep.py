"""Choosing a setting: one estimator of a config on the development worlds, fast enough to
compare configs (issue 14). The same worlds as `bench/held_out.py --development` (6 scenarios
x every overshoot family x person scales 0.85-1.12, default.yaml's calibrated `sim:`), on
more development seeds and without the rows that do not depend on the config (the single
sources, the paper baseline): the online RMSE, NEES and share within 2 sigma per scenario,
range band and family, then the closed loop on the follow tuning seeds 4-7 (set-point RMSE
and worst minimum optical-axis distance; `bench/follow.py --first-seed 4` reports the
Euclidean range).

    PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/consider.yaml --seeds 10
    PYTHONPATH=. python bench/dev_sweep.py --config default --estimator ekf

Seeds 0-9 by default: on seeds 0-4 alone the `relative` family drew small overshoots (1.2 m
at 9 m on average; 2.6 m on seeds 5-9), so a setting chosen there looked consistent
(smoother NEES 1.20 for that family) where seeds 5-9 give 3.01; for the same reason the
rule of docs/depth-bias.md now runs `--seeds 20` (the default stays 10, so that the
commands the earlier sweeps name rerun as they ran). Writes
bench/results/development/sweep-<config>-<estimator>.md. Never on the held-back seeds.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.accuracy import f2, table  # noqa: E402
from bench.held_out import LAG_S, band_mask  # noqa: E402
from cbgraph.config import load_config  # noqa: E402
from cbgraph.metrics import (  # noqa: E402
    RANGE_BANDS_M,
    band_label,
    consistency,
    error_stats,
    online_series,
)
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.pipeline.evaluate import run_estimators  # noqa: E402
from cbgraph.pipeline.follow import simulate_follow  # noqa: E402
from cbgraph.sim import SCENARIOS, simulate  # noqa: E402
from cbgraph.sim.closed_loop import follow_metrics  # noqa: E402
from cbgraph.sim.families import DEVELOPMENT_SEEDS, FAMILIES, draw_world  # noqa: E402

FOLLOW_SCENARIOS = ("outdoor_walk", "outdoor_run", "outdoor_postures")
FOLLOW_TUNING_SEEDS = (4, 5, 6, 7)

Run = tuple[str, str, int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def one_run(job: tuple[str, str, int, str, str]) -> Run:
    """(scenario, family, seed, truth, online estimate, variance) of `job`'s estimator."""
    scenario, family, seed, config, kind = job
    world = load_config(config_path("default")).sim
    own = load_config(config_path(config))
    sim_cfg, _ = draw_world(world, family, seed)  # type: ignore[arg-type]
    run = simulate(scenario, seed, sim_cfg)
    estimator = replace(
        own.estimator, kind=kind, smoother=replace(own.estimator.smoother, lag_s=LAG_S)
    )
    estimates, _ = run_estimators({kind: estimator}, run.measurements(own.frontend))[kind]
    s = online_series(estimates)
    return scenario, family, seed, run.truth_m, s.distance_m, s.variance_m2


def one_follow(job: tuple[str, str, int, str]) -> tuple[str, int, float, float]:
    """(scenario, seed, set-point RMSE m, minimum optical-axis distance m) of one
    closed-loop run (`follow_metrics`' set-point RMSE; its minimum range is Euclidean)."""
    config, scenario, seed, kind = job
    run = simulate_follow(load_config(config_path(config)), scenario, estimator=kind, seed=seed)
    return scenario, seed, follow_metrics(run).setpoint_rmse_m, float(np.min(run.true_distance_m))


def cells(
    truth: NDArray[np.float64], est: NDArray[np.float64], var: NDArray[np.float64]
) -> list[str]:
    e, c = error_stats(est, truth), consistency(est, var, truth)
    return [f2(100 * e.rmse_m), f2(c.nees), f"{100 * c.within_2sigma:.1f}%", str(e.n)]


def report(runs: list[Run], follow: list[tuple[str, int, float, float]], head: list[str]) -> str:
    def pooled(keep) -> tuple[NDArray[np.float64], ...]:  # type: ignore[no-untyped-def]
        chosen = [r for r in runs if keep(r)]
        return tuple(np.concatenate([r[i] for r in chosen]) for i in (3, 4, 5))

    header = ["", "RMSE [cm]", "NEES", "within 2 sigma", "frames"]
    present = {r[0] for r in runs}, {r[1] for r in runs}
    scen = [[s, *cells(*pooled(lambda r, s=s: r[0] == s))] for s in SCENARIOS if s in present[0]]
    truth, est, var = pooled(lambda r: True)
    bands = []
    for band in RANGE_BANDS_M:
        m = band_mask(truth, band)
        bands.append([band_label(band), *cells(truth[m], est[m], var[m])])
    fam = [[f, *cells(*pooled(lambda r, f=f: r[1] == f))] for f in FAMILIES if f in present[1]]
    lines = [*head, "", "## Per scenario", "", table(header, scen), "", "## Per range band", ""]
    lines += [table(header, bands), "", "## Per overshoot family", "", table(header, fam), ""]
    if follow:
        rows = []
        for scenario in FOLLOW_SCENARIOS:
            got = [f for f in follow if f[0] == scenario]
            rms = float(np.sqrt(np.mean([f[2] ** 2 for f in got])))
            rows.append([scenario, f"{rms:.3f}", f"{min(f[3] for f in got):.2f}"])
        lines += [
            "## Closed loop, follow tuning seeds 4-7",
            "",
            table(
                [
                    "scenario",
                    "set-point RMSE [m] (rms over seeds)",
                    "min distance [m] (optical axis)",
                ],
                rows,
            ),
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--config", default="default")
    parser.add_argument("--estimator", default="smoother", choices=("smoother", "ekf"))
    parser.add_argument("--seeds", type=int, default=10, help="development seeds 0..N-1")
    parser.add_argument("--no-follow", action="store_true", help="skip the closed loop")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--output", type=Path, default=REPO / "bench" / "results" / "development")
    args = parser.parse_args(argv)
    if not 1 <= args.seeds <= len(DEVELOPMENT_SEEDS):
        parser.error(f"--seeds must be in 1..{len(DEVELOPMENT_SEEDS)}")
    seeds = list(DEVELOPMENT_SEEDS)[: args.seeds]
    started = time.perf_counter()
    jobs = [
        (s, f, k, args.config, args.estimator) for s in SCENARIOS for f in FAMILIES for k in seeds
    ]
    loop = [
        (args.config, s, k, args.estimator) for s in FOLLOW_SCENARIOS for k in FOLLOW_TUNING_SEEDS
    ]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        runs = list(pool.map(one_run, jobs))
        follow = [] if args.no_follow else list(pool.map(one_follow, loop))
    command = ["python", "bench/dev_sweep.py", *(sys.argv[1:] if argv is None else argv)]
    head = [
        f"# Development sweep: {args.estimator}, {args.config}",
        "",
        f"Command: `PYTHONPATH=. {shlex.join(command)}`  ",
        f"Development seeds 0-{seeds[-1]}, {len(jobs)} runs, "
        f"{time.perf_counter() - started:.0f} s on this machine. Online estimate, 1 s lag.",
    ]
    text = report(runs, follow, head)
    args.output.mkdir(parents=True, exist_ok=True)
    out = args.output / f"sweep-{Path(args.config).stem}-{args.estimator}.md"
    out.write_text(text, encoding="utf-8")
    print(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
