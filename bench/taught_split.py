"""Where the far bands' error lies: the smoother's online error at 4-7 m and 7-10 m split
by whether the person's scale was taught on that frame (its sigma at most
`depth_noise.overshoot_taught_scale_sigma`), per overshoot family, on the development
worlds of `bench/dev_sweep.py` (never the held-back seeds; as there, the worlds are
default.yaml's `sim:` and `--config` sets the estimator and the front end). A frame whose
scale is not taught cannot tell a long depth from a tall person; one whose scale is
taught can.

    PYTHONPATH=. python bench/taught_split.py [--seeds 5] [--config default]

Writes bench/results/development/taught_split-<config>.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.accuracy import table  # noqa: E402
from bench.held_out import LAG_S  # noqa: E402
from bench.report import write_report  # noqa: E402
from cbgraph.config import load_config  # noqa: E402
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.sim import SCENARIOS, simulate  # noqa: E402
from cbgraph.sim.families import FAMILIES, draw_world  # noqa: E402
from estimators.registry import create  # noqa: E402

BANDS_M = ((4.0, 7.0), (7.0, 10.0))
Arrays = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]


def one_run(job: tuple[str, str, int, str]) -> tuple[str, Arrays]:
    """(family, (truth, online estimate, variance, scale taught)) of one run; a frame
    without an estimate is NaN."""
    scenario, family, seed, config_name = job
    own = load_config(config_path(config_name))
    sim_cfg, _ = draw_world(load_config(config_path("default")).sim, family, seed)  # type: ignore[arg-type]
    run = simulate(scenario, seed, sim_cfg)
    estimator = create(
        replace(own.estimator, smoother=replace(own.estimator.smoother, lag_s=LAG_S)),
        "smoother",
    )
    taught_sigma = own.estimator.depth_noise.overshoot_taught_scale_sigma
    n = len(run.truth_m)
    est, var, taught = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, dtype=bool)
    for i, m in enumerate(run.measurements(own.frontend)):
        # The scale the frame's readings are judged with: the one before its update.
        scale = estimator.scale_estimate  # type: ignore[attr-defined]
        taught[i] = scale is not None and scale[1] <= taught_sigma
        e = estimator.update(m)
        if e.initialized and not e.dropped:
            est[i], var[i] = e.distance_m, e.variance_m2
    return family, (np.asarray(run.truth_m, dtype=np.float64), est, var, taught)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--config", default="default")
    parser.add_argument("--seeds", type=int, default=5, help="development seeds 0..N-1")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--output", type=Path, default=REPO / "bench" / "results" / "development")
    args = parser.parse_args(argv)
    jobs = [
        (sc, fam, seed, args.config)
        for sc in SCENARIOS
        for fam in FAMILIES
        for seed in range(args.seeds)
    ]
    # (band, taught, family) -> [frames, sum of squared errors, sum of e^2 / variance]
    cells: dict[tuple[int, bool, str], list[float]] = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for family, (truth, est, var, taught) in pool.map(one_run, jobs):
            err = est - truth
            for b, (lo, hi) in enumerate(BANDS_M):
                band = np.isfinite(err) & (truth >= lo) & (truth < hi)
                for is_taught in (True, False):
                    m = band & (taught == is_taught)
                    cell = cells.setdefault((b, is_taught, family), [0.0, 0.0, 0.0])
                    cell[0] += float(m.sum())
                    cell[1] += float(np.sum(err[m] ** 2))
                    cell[2] += float(np.sum(err[m] ** 2 / var[m]))
    given = argv if argv is not None else sys.argv[1:]
    command = " ".join(
        ["PYTHONPATH=.", "python", "bench/taught_split.py", *map(shlex.quote, given)]
    )
    lines = [
        "# Where the far bands' error lies: the scale taught or not",
        "",
        f"Command: `{command}`  ",
        f"Development seeds 0-{args.seeds - 1}, {len(jobs)} runs (6 scenarios x every "
        "overshoot family), the smoother's online estimate at a 1 s lag. Taught: the "
        "person's scale sigma at most `depth_noise.overshoot_taught_scale_sigma` on that "
        "frame. Share: of the band's squared error, every family pooled.",
        "",
    ]
    for b, (lo, hi) in enumerate(BANDS_M):
        total = sum(c[1] for k, c in cells.items() if k[0] == b)
        frames = sum(c[0] for k, c in cells.items() if k[0] == b)
        rows = []
        for is_taught in (True, False):
            for family in FAMILIES:
                n, sq, z2 = cells[(b, is_taught, family)]
                if n:
                    rows.append(
                        [
                            "taught" if is_taught else "untaught",
                            family,
                            str(int(n)),
                            f"{100 * np.sqrt(sq / n):.2f}",
                            f"{sq / total:.3f}",
                            f"{z2 / n:.2f}",
                        ]
                    )
        pooled = 100 * np.sqrt(total / frames) if frames else float("nan")
        lines += [
            f"## {lo:g}-{hi:g} m (pooled RMSE {pooled:.2f} cm over {int(frames)} frames)",
            "",
            table(["scale", "family", "frames", "RMSE [cm]", "share", "NEES"], rows),
            "",
        ]
    write_report(lines, args.output / f"taught_split-{Path(args.config).stem}.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
