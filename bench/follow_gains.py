"""Choosing the follow controller's gains on the oracle loop alone (docs/control.md, "How
the gains are chosen"): `kp_per_s` x `kd` x `ego_feedforward` over the rule's grid, the
`truth` estimator (the true distance and rate) on the follow scenarios (one seed: the
oracle's runs do not depend on it). A gain is admissible when, in each scenario, the
oracle's minimum range is not lower than with the config's gains and its time below 3 m
not higher; the admissible gain with the lowest mean relative set-point RMSE is chosen,
and adopted only if it is at least 2% lower. No estimator runs here. Writes
bench/results/follow_gains.md.

    PYTHONPATH=. python bench/follow_gains.py [--config CFG] [--jobs 2]
"""

from __future__ import annotations

import argparse
import itertools
import shlex
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.accuracy import table  # noqa: E402
from bench.report import write_report  # noqa: E402
from cbgraph.config import load_config  # noqa: E402
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.pipeline.follow import simulate_follow  # noqa: E402
from cbgraph.sim.closed_loop import follow_metrics  # noqa: E402

SCENARIOS = ("outdoor_walk", "outdoor_run", "outdoor_postures")
# The oracle does not depend on the seed (each scenario's trajectory is fixed and `truth`
# reads no sensor noise: seeds 4-7 gave the same figures to the last digit), so one seed
# stands for the follow tuning seeds 4-7.
SEEDS = (4,)
GRID = {
    "kp_per_s": (0.8, 1.0, 1.2, 1.5),
    "kd": (0.6, 0.8, 1.0),
    "ego_feedforward": (0.6, 0.8, 1.0),
}
ADOPT_BELOW = 0.98  # the chosen gain's mean relative set-point RMSE must be at most this

Gains = tuple[float, float, float]  # (kp_per_s, kd, ego_feedforward)


def one_run(job: tuple[str, Gains, str, int]) -> tuple[Gains, str, float, float, float]:
    """(gains, scenario, set-point RMSE m, minimum range m, time below 3 m s) of one
    oracle run."""
    config_name, gains, scenario, seed = job
    config = load_config(config_path(config_name))
    kp, kd, ff = gains
    config = replace(
        config, control=replace(config.control, kp_per_s=kp, kd=kd, ego_feedforward=ff)
    )
    m = follow_metrics(simulate_follow(config, scenario, estimator="truth", seed=seed))
    return gains, scenario, m.setpoint_rmse_m, m.min_distance_m, m.below_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--config", default="default")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--output", type=Path, default=REPO / "bench" / "results")
    args = parser.parse_args(argv)
    control = load_config(config_path(args.config)).control
    current: Gains = (control.kp_per_s, control.kd, control.ego_feedforward)
    grid: list[Gains] = [tuple(g) for g in itertools.product(*GRID.values())]  # type: ignore[misc]
    if current not in grid:
        grid.append(current)
    jobs = [(args.config, g, sc, seed) for g in grid for sc in SCENARIOS for seed in SEEDS]
    runs: dict[tuple[Gains, str], list[tuple[float, float, float]]] = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for gains, sc, rmse, low, below in pool.map(one_run, jobs, chunksize=4):
            runs.setdefault((gains, sc), []).append((rmse, low, below))

    def cell(gains: Gains, sc: str) -> tuple[float, float, float]:
        got = runs[(gains, sc)]
        return (
            float(np.mean([r[0] for r in got])),
            min(r[1] for r in got),
            float(np.mean([r[2] for r in got])),
        )

    base = {sc: cell(current, sc) for sc in SCENARIOS}
    rows = []
    for gains in grid:
        cells = {sc: cell(gains, sc) for sc in SCENARIOS}
        relative = float(np.mean([cells[sc][0] / base[sc][0] for sc in SCENARIOS]))
        admissible = all(
            cells[sc][1] >= base[sc][1] and cells[sc][2] <= base[sc][2] for sc in SCENARIOS
        )
        rows.append((relative, admissible, gains, cells))
    rows.sort(key=lambda r: r[0])
    chosen = next(r for r in rows if r[1])
    adopted = chosen[2] != current and chosen[0] <= ADOPT_BELOW
    given = argv if argv is not None else sys.argv[1:]
    command = " ".join(
        ["PYTHONPATH=.", "python", "bench/follow_gains.py", *map(shlex.quote, given)]
    )
    header = ["kp /s", "kd", "ff", "mean relative set-point RMSE", "admissible"]
    header += [f"{sc[8:]} RMSE / min / below 3 m" for sc in SCENARIOS]
    body = [
        [
            f"{g[0]:g}",
            f"{g[1]:g}",
            f"{g[2]:g}",
            f"{rel:.3f}",
            "yes" if adm else "no",
            *(f"{c[sc][0]:.3f} / {c[sc][1]:.2f} / {c[sc][2]:.2f}" for sc in SCENARIOS),
        ]
        for rel, adm, g, c in rows
    ]
    lines = [
        "# Follow controller gains chosen on the oracle loop",
        "",
        f"Command: `{command}`",
        "",
        f"The `truth` estimator, seed {SEEDS[0]} (the oracle does not depend on the seed); "
        'the rule: docs/control.md, "How the gains are chosen". Per cell: mean set-point RMSE (m), '
        "minimum range (m), time below 3 m (s). The config's gains: "
        f"kp {current[0]:g}, kd {current[1]:g}, ff {current[2]:g}.",
        "",
        table(header, body),
        "",
        f"Chosen: kp {chosen[2][0]:g}, kd {chosen[2][1]:g}, ff {chosen[2][2]:g} "
        f"(mean relative {chosen[0]:.3f}); "
        + ("adopt it." if adopted else "the config's gains stay."),
        "",
    ]
    write_report(lines, args.output / "follow_gains.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
