"""The final tables (issue 14): every scenario x the held-back seeds x every overshoot family,
with person scales 0.85-1.12 (`cbgraph.sim.families`), none of which any estimator config or
any other table has seen. Each row runs on the stream the rule of docs/paper-mapping.md
("Which stream each row runs on") gives it: default.yaml's EKF and smoother (1 s lag, online
and smoothed) and the keypoint alone on default.yaml's front end, the depth alone as the
median over the whole line and as the paper's mean, the paper baseline (paper.yaml) on the
paper's front end and on default.yaml's.

It reports, per scenario, per range band and per family: the paper's |mean|, RMSE and std,
NEES and the share of errors within 2 sigma, and then checks issue 14's targets one by one
(the check says by how much a target is missed; nothing is relaxed to pass).

    PYTHONPATH=. python bench/accuracy.py --held-out          # the same, from the accuracy bench
    PYTHONPATH=. python bench/held_out.py                     # 6 scenarios x 5 seeds x 5 families
    PYTHONPATH=. python bench/held_out.py --quick             # 20 s runs, 1 seed
    PYTHONPATH=. python bench/held_out.py --jobs 2            # worker processes (default 2)
    PYTHONPATH=. python bench/held_out.py --development       # seeds 0-4: to choose settings

Writes bench/results/held_out.md (held_out-quick.md with --quick, held_out-development.md
with --development). Settings are chosen on --development, never on the held-back seeds.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import shlex
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.accuracy import f2, table  # noqa: E402
from cbgraph.config import load_config  # noqa: E402
from cbgraph.metrics import (  # noqa: E402
    RANGE_BANDS_M,
    band_label,
    consistency,
    error_stats,
    online_series,
    smoothed_series,
)
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.pipeline.evaluate import run_estimators  # noqa: E402
from cbgraph.sim import PAPER_FRONTEND, SCENARIOS, simulate  # noqa: E402
from cbgraph.sim.evaluate import raw_series  # noqa: E402
from cbgraph.sim.families import (  # noqa: E402
    DEVELOPMENT_SEEDS,
    FAMILIES,
    HELD_BACK_SEEDS,
    Family,
    draw_world,
    seed_use,
)
from cbgraph.sinks.tables import TableRow, paper_table  # noqa: E402

KEYPOINT, DEPTH, DEPTH_MEAN = "keypoint only", "depth only (median)", "depth only (mean)"
PAPER_EKF = "paper EKF (paper.yaml)"
PAPER_EKF_OWN = "paper EKF on default.yaml's front end"
EKF = "EKF (default.yaml)"
SMOOTHER = "smoother 1 s (online)"
SMOOTHED = "smoother 1 s (smoothed)"
METHODS = (KEYPOINT, DEPTH, DEPTH_MEAN, PAPER_EKF, PAPER_EKF_OWN, EKF, SMOOTHER, SMOOTHED)
SINGLE_SOURCES = (KEYPOINT, DEPTH, DEPTH_MEAN)  # the better single source: the lowest
PAPER_BASELINES = (PAPER_EKF, PAPER_EKF_OWN)  # the paper baseline: the lower
LAG_S = 1.0

# Issue 14's targets.
PAPER_RATIO = 0.8
BAND_LIMIT_CM = {"4-7 m": 10.0, "7-10 m": 25.0}
NEES_RANGE = (0.7, 1.5)
COVERAGE_2SIGMA = (0.92, 0.98)


@dataclass
class Series:
    """Per-frame values of one method over many runs: estimate, variance, truth, status."""

    est: list[NDArray[np.float64]] = field(default_factory=list)
    var: list[NDArray[np.float64]] = field(default_factory=list)
    truth: list[NDArray[np.float64]] = field(default_factory=list)
    lost: int = 0
    negative: int = 0

    def add(self, other: Series) -> None:
        self.est += other.est
        self.var += other.var
        self.truth += other.truth
        self.lost += other.lost
        self.negative += other.negative

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        return np.concatenate(self.est), np.concatenate(self.var), np.concatenate(self.truth)


def one_run(
    job: tuple[str, Family, int, float | None, str],
) -> tuple[tuple[str, Family, int], str, dict[str, Series]]:
    """Every method on one (scenario, family, seed) world, each on its stream (the module
    docstring): the EKF and smoother rows and their front end come from the config `job[4]`
    (default.yaml unless --config says otherwise); the world is always default.yaml's
    calibrated `sim:` section."""
    scenario, family, seed, max_duration_s, config = job
    cfg = load_config(config_path("default"))
    own = load_config(config_path(config))
    paper = load_config(config_path("paper")).estimator
    sim_cfg, draw = draw_world(cfg.sim, family, seed)
    run = simulate(scenario, seed, sim_cfg, max_duration_s=max_duration_s)
    stream = run.measurements(own.frontend)
    whole_line = replace(own.frontend, depth=replace(own.frontend.depth, second_surface=False))
    one_surface = stream if whole_line == own.frontend else run.measurements(whole_line)
    paper_stream = run.measurements(PAPER_FRONTEND)
    truth = run.truth_m
    out: dict[str, Series] = {}
    for label, values in (
        (KEYPOINT, raw_series(stream).keypoint_m),
        (DEPTH, raw_series(one_surface).depth_m),
        (DEPTH_MEAN, raw_series(paper_stream).depth_m),
    ):
        out[label] = Series([values], [np.full_like(values, np.nan)], [truth])
    estimator = own.estimator
    smoother = replace(
        estimator, kind="smoother", smoother=replace(estimator.smoother, lag_s=LAG_S)
    )
    results = run_estimators(
        {PAPER_EKF_OWN: paper, EKF: replace(estimator, kind="ekf"), SMOOTHER: smoother}, stream
    )
    results.update(run_estimators({PAPER_EKF: paper}, paper_stream))
    for label, (estimates, _) in results.items():
        s = online_series(estimates)
        lost = sum(e.status == "lost" for e in estimates)
        negative = int(np.sum(s.distance_m[np.isfinite(s.distance_m)] < 0))
        out[label] = Series([s.distance_m], [s.variance_m2], [truth], lost, negative)
        if label == SMOOTHER:
            sm = smoothed_series(estimates, run.t_ns)
            negative = int(np.sum(sm.distance_m[np.isfinite(sm.distance_m)] < 0))
            out[SMOOTHED] = Series([sm.distance_m], [sm.variance_m2], [truth], 0, negative)
    return (scenario, family, seed), draw.describe(), out


def band_mask(truth: NDArray[np.float64], band: tuple[float, float]) -> NDArray[np.bool_]:
    lo, hi = band
    last = band == RANGE_BANDS_M[-1]
    return (truth >= lo) & ((truth <= hi) if last else (truth < hi))


@dataclass(frozen=True)
class Cell:
    """One method on one pool of frames."""

    rmse_cm: float
    mean_cm: float
    std_cm: float
    n: int
    nees: float
    within_2sigma: float


def cell(series: Series, mask_of=None) -> Cell:  # type: ignore[no-untyped-def]
    est, var, truth = series.arrays()
    if mask_of is not None:
        m = mask_of(truth)
        est, var, truth = est[m], var[m], truth[m]
    e = error_stats(est, truth)
    c = consistency(est, var, truth)
    return Cell(100 * e.rmse_m, 100 * e.mean_m, 100 * e.std_m, e.n, c.nees, c.within_2sigma)


def pooled(runs: dict[tuple[str, Family, int], dict[str, Series]], keep) -> dict[str, Series]:  # type: ignore[no-untyped-def]
    out: dict[str, Series] = defaultdict(Series)
    for key, series in runs.items():
        if keep(key):
            for label, s in series.items():
                out[label].add(s)
    return out


def same_frames(source: Series, smoother: Series, mask_of=None) -> tuple[float, float, int]:  # type: ignore[no-untyped-def]
    """(source RMSE, smoother RMSE, frames) in cm over the frames where both have a value
    (and `mask_of(truth)`): the rows' own RMSEs pool different frames, since the smoother
    answers through gaps where a single source has nothing."""
    a, _, truth = source.arrays()
    b, _, _ = smoother.arrays()
    m = np.isfinite(a) & np.isfinite(b) & np.isfinite(truth)
    if mask_of is not None:
        m &= mask_of(truth)
    if not m.any():
        return math.nan, math.nan, 0
    ea, eb = error_stats(a[m], truth[m]), error_stats(b[m], truth[m])
    return 100 * ea.rmse_m, 100 * eb.rmse_m, int(m.sum())


def same_frames_cells(pool: dict[str, Series], mask_of=None) -> list[str]:  # type: ignore[no-untyped-def]
    out = []
    for m in SINGLE_SOURCES:
        a, b, n = same_frames(pool[m], pool[SMOOTHER], mask_of)
        out.append("-" if n == 0 else f"{f2(a)} / {f2(b)} ({n})")
    return out


def consistency_cells(c: Cell) -> list[str]:
    if not math.isfinite(c.nees):
        return ["-", "-"]
    return [f2(c.nees), f"{100 * c.within_2sigma:.1f}%"]


def report(
    runs: dict[tuple[str, Family, int], dict[str, Series]],
    draws: dict[tuple[str, Family, int], str],
    scenarios: list[str],
    seeds: list[int],
    argv: list[str],
    elapsed_s: float,
    config: str = "default",
) -> str:
    n_frames = sum(s[KEYPOINT].truth[0].size for s in runs.values())
    own_name = "default.yaml" if config == "default" else config
    lines = [
        f"# {'Final tables' if seed_use(seeds[0]) == 'held back' else 'Development run'}: "
        f"{seed_use(seeds[0])} seeds, every overshoot family, person scales 0.85-1.12",
        "",
        f"Command: `{' '.join(shlex.quote(a) for a in argv)}`  ",
        f"Date: {dt.datetime.now().strftime('%Y-%m-%d %H:%M')}; scenarios {', '.join(scenarios)}; "
        f"{seed_use(seeds[0])} seeds {', '.join(map(str, seeds))}; families {', '.join(FAMILIES)}; "
        f"{len(runs)} runs, {n_frames} frames at 30 Hz; {elapsed_s:.0f} s on this machine.",
        "",
        "The simulation is calibrated to the paper's single sources (docs/simulation.md); each",
        "run then draws the depth overshoot from its family and the person's scale (no estimator",
        "config holds either). Each row runs on the stream the rule of docs/paper-mapping.md",
        '("Which stream each row runs on", fixed before these numbers) gives it: the EKF, the',
        f"smoother and the keypoint on the front end of {own_name}; the depth alone as the",
        "median over the whole S-H line and as the paper's mean; `paper EKF` (paper.yaml, the",
        "baseline rule's choice) on the paper's front end and on default.yaml's. The better",
        "single source is the lowest of the three single-source rows, the paper baseline the",
        "lower of the two paper EKF rows. Errors are pooled over every run of a row;",
        "NEES (1 is right) and the share within 2 sigma are over the frames with a variance.",
        "",
    ]
    by_scenario = {s: pooled(runs, lambda k, s=s: k[0] == s) for s in scenarios}
    everything = pooled(runs, lambda k: True)
    present = [f for f in FAMILIES if any(k[1] == f for k in runs)]
    by_family = {f: pooled(runs, lambda k, f=f: k[1] == f) for f in present}

    header = ["scenario", *(f"{m} RMSE" for m in METHODS), "smoother NEES", "smoother in 2 sigma"]
    rows = []
    for s in scenarios:
        cells = {m: cell(by_scenario[s][m]) for m in METHODS}
        rows.append(
            [s, *(f2(cells[m].rmse_cm) for m in METHODS), *consistency_cells(cells[SMOOTHER])]
        )
    lines += ["## RMSE [cm] per scenario", "", table(header, rows), ""]

    same_header = [*(f"{m} / smoother (frames)" for m in SINGLE_SOURCES)]
    same_rows = [[s, *same_frames_cells(by_scenario[s])] for s in scenarios]
    same_rows += [
        [band_label(b), *same_frames_cells(everything, lambda t, b=b: band_mask(t, b))]
        for b in RANGE_BANDS_M
    ]
    lines += [
        "## On the same frames: each single source against the smoother [cm]",
        "",
        "Each row above pools the frames where that row has a value; a single source has none",
        "in a gap (no depth in holes or past 10 m, no keypoint when it is dropped), where the",
        "smoother answers from the other sensor or its prediction. Here each single source and",
        "the smoother are taken on the frames where both have a value (per scenario, then per",
        "band with every scenario pooled). Informative only: the targets below keep each row's",
        "own frames.",
        "",
        table(["scenario or band", *same_header], same_rows),
        "",
    ]

    band_rows = []
    for band in RANGE_BANDS_M:
        cells = {m: cell(everything[m], lambda t, b=band: band_mask(t, b)) for m in METHODS}
        band_rows.append(
            [
                band_label(band),
                str(cells[SMOOTHER].n),
                *(f2(cells[m].rmse_cm) for m in METHODS),
                *consistency_cells(cells[SMOOTHER]),
            ]
        )
    lines += [
        "## RMSE [cm] per range band (every scenario pooled)",
        "",
        table(["band", "frames", *header[1:]], band_rows),
        "",
    ]

    fam_rows = []
    for f in present:
        cells = {m: cell(by_family[f][m]) for m in METHODS}
        fam_rows.append(
            [f, *(f2(cells[m].rmse_cm) for m in METHODS), *consistency_cells(cells[SMOOTHER])]
        )
    lines += [
        "## RMSE [cm] per overshoot family (every scenario pooled)",
        "",
        table(["family", *header[1:]], fam_rows),
        "",
    ]

    lines += ["## The paper's table per scenario (|mean|, RMSE, std [cm])", ""]
    for s in scenarios:
        est_rows = []
        for m in METHODS:
            est, _, truth = by_scenario[s][m].arrays()
            est_rows.append(TableRow.of(m, error_stats(est, truth)))
        lines += [f"### {s}", "", paper_table(est_rows), ""]

    lines += ["## Issue 14's targets", ""]
    checks: list[list[str]] = []

    def check(what: str, value: str, target: str, ok: bool) -> None:
        checks.append([what, value, target, "met" if ok else "**missed**"])

    for s in scenarios:
        c = {m: cell(by_scenario[s][m]) for m in METHODS}
        best = min(c[m].rmse_cm for m in SINGLE_SOURCES)
        check(
            f"{s}: smoother <= better single source",
            f"{f2(c[SMOOTHER].rmse_cm)} vs {f2(best)}",
            "<=",
            c[SMOOTHER].rmse_cm <= best,
        )
        ratio = c[SMOOTHER].rmse_cm / min(c[m].rmse_cm for m in PAPER_BASELINES)
        check(
            f"{s}: smoother / paper EKF", f"{ratio:.2f}", f"<= {PAPER_RATIO}", ratio <= PAPER_RATIO
        )
        nees = c[SMOOTHER].nees
        check(
            f"{s}: smoother NEES",
            f2(nees),
            f"{NEES_RANGE[0]}-{NEES_RANGE[1]}",
            NEES_RANGE[0] <= nees <= NEES_RANGE[1],
        )
        cov = c[SMOOTHER].within_2sigma
        check(
            f"{s}: smoother within 2 sigma",
            f"{100 * cov:.1f}%",
            f"{100 * COVERAGE_2SIGMA[0]:.0f}-{100 * COVERAGE_2SIGMA[1]:.0f}%",
            COVERAGE_2SIGMA[0] <= cov <= COVERAGE_2SIGMA[1],
        )
        for band in RANGE_BANDS_M:
            cb = {
                m: cell(by_scenario[s][m], lambda t, b=band: band_mask(t, b))
                for m in (*SINGLE_SOURCES, SMOOTHER)
            }
            if cb[SMOOTHER].n == 0:
                continue
            best_b = min(cb[m].rmse_cm for m in SINGLE_SOURCES)
            check(
                f"{s} {band_label(band)}: smoother <= better single source",
                f"{f2(cb[SMOOTHER].rmse_cm)} vs {f2(best_b)}",
                "<=",
                cb[SMOOTHER].rmse_cm <= best_b,
            )
    for name, limit in BAND_LIMIT_CM.items():
        band = next(b for b in RANGE_BANDS_M if band_label(b) == name)
        c_b = cell(everything[SMOOTHER], lambda t, b=band: band_mask(t, b))
        if c_b.n:
            check(
                f"{name} pooled: smoother RMSE",
                f"{f2(c_b.rmse_cm)} cm",
                f"<= {limit:g} cm",
                c_b.rmse_cm <= limit,
            )
    negative = sum(everything[m].negative for m in METHODS)
    check("negative distances, every method", str(negative), "0", negative == 0)
    met = sum(row[3] == "met" for row in checks)
    lines += [
        table(["target", "measured", "target", "verdict"], checks),
        "",
        f"{met} of {len(checks)} targets met.",
        "",
    ]
    lost = {m: everything[m].lost for m in (*PAPER_BASELINES, EKF, SMOOTHER)}
    lines += [
        "Rows the frame loop marked `lost` (an empty distance): "
        + ", ".join(f"{m} {n}" for m, n in lost.items())
        + ".",
        "",
        "## The draws",
        "",
        table(
            ["scenario", "family", "seed", "draw"],
            [[k[0], k[1], str(k[2]), d] for k, d in sorted(draws.items())],
        ),
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="20 s runs, the first held-back seed")
    parser.add_argument(
        "--development",
        action="store_true",
        help="the same worlds on development seeds 0-4: for choosing settings, not for tables",
    )
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument(
        "--config",
        default="default",
        help="config for the EKF and smoother rows and their front end (default: "
        "default.yaml); with --development",
    )
    parser.add_argument(
        "--output", type=Path, default=REPO / "bench" / "results", help="results folder"
    )
    args = parser.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    if args.config != "default" and not args.development:
        parser.error("--config chooses settings: use --development")
    unknown = sorted(set(scenarios) - set(SCENARIOS))
    if unknown:
        parser.error(f"unknown scenarios: {', '.join(unknown)}")
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    seeds = list(DEVELOPMENT_SEEDS if args.development else HELD_BACK_SEEDS)[:5]
    seeds = seeds[: 1 if args.quick else None]
    max_duration_s = 20.0 if args.quick else None
    jobs = [
        (s, f, seed, max_duration_s, args.config)
        for s in scenarios
        for f in FAMILIES
        for seed in seeds
    ]
    started = time.perf_counter()
    runs: dict[tuple[str, Family, int], dict[str, Series]] = {}
    draws: dict[tuple[str, Family, int], str] = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for i, (key, draw, series) in enumerate(pool.map(one_run, jobs), 1):
            runs[key], draws[key] = series, draw
            print(f"[{i}/{len(jobs)}] {key[0]} {key[1]} seed {key[2]}", flush=True)
    command = ["python", "bench/held_out.py", *(sys.argv[1:] if argv is None else argv)]
    elapsed = time.perf_counter() - started
    text = report(runs, draws, scenarios, seeds, command, elapsed, args.config)
    args.output.mkdir(parents=True, exist_ok=True)
    stem = "held_out-development" if args.development else "held_out"
    out = args.output / (f"{stem}-quick.md" if args.quick else f"{stem}.md")
    out.write_text(text, encoding="utf-8")
    print(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
