"""The simulation's single sources against the paper's (issue 14, part 3): keypoint alone and
depth alone, RMSE and mean error against the truth, in the paper's three indoor scenarios,
next to the paper's Tables I-III (motion capture). A sensor model is held to within 25% of
the paper's figure; the `sim:` defaults are calibrated to it on the calibration seeds
200-204 (`cbgraph.sim.families.CALIBRATION_SEEDS`), and checked on development seeds:

- `calibrated (default.yaml)`: the shipped `sim:` section, the paper's subject (one man,
  S-H 0.49 m against the assumed 0.50 m);
- `ANSUR II people`: the same sensors with people of both sexes and all sizes (men 0.50 m,
  women 0.45 m, 6% spread), as the simulation drew them before the calibration;
- `before the calibration`: the sensor and body models as they were (issue 14's 58.4 / 52.0
  / 60.6 cm keypoint, 26.8 / 52.7 / 44.6 cm depth).

    PYTHONPATH=. python bench/single_source.py                 # calibration seeds 200-204
    PYTHONPATH=. python bench/single_source.py --seeds 0-4     # development seeds

Writes bench/results/single_source.md (single_source-<seeds>.md for other seeds).
"""

from __future__ import annotations

import argparse
import datetime as dt
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.paper_tables import PAPER_RESULTS_CM  # noqa: E402
from bench.report import write_report  # noqa: E402
from cbgraph.config import load_config  # noqa: E402
from cbgraph.metrics import error_by_band, error_stats  # noqa: E402
from cbgraph.sim import PAPER_FRONTEND, simulate  # noqa: E402
from cbgraph.sim.config import SimConfig  # noqa: E402
from cbgraph.sim.evaluate import raw_series  # noqa: E402
from cbgraph.sim.families import seed_use  # noqa: E402

SCENARIOS = ("discrete", "continuous", "lateral")
TOLERANCE = 0.25  # within 25% of the paper's figure


def variants(shipped: SimConfig) -> dict[str, SimConfig]:
    ansur = replace(shipped.body, male_fraction=0.5, male_sh_m=0.50, relative_spread=0.06)
    before = replace(
        shipped,
        depth=replace(
            shipped.depth,
            overshoot_at_9m_m=0.75,  # 0.03 (Z - 4)^2
            spike_rate_hz=0.3,
            spike_scale_max=1.6,
            motion_outlier_per_mps=0.15,
            edge_error_m=0.4,
            edge_band_fraction=0.12,
        ),
        keypoints=replace(shipped.keypoints, placement_sigma=0.0),
        body=ansur,
    )
    return {
        "calibrated (default.yaml)": shipped,
        "ANSUR II people": replace(shipped, body=ansur),
        "before the calibration": before,
    }


def parse_seeds(text: str) -> list[int]:
    """`200-204` or `0,3,7`."""
    if "-" in text:
        lo, hi = (int(v) for v in text.split("-", 1))
        return list(range(lo, hi + 1))
    return [int(v) for v in text.split(",") if v]


def cell(sim_cm: float, paper_cm: float) -> str:
    ok = abs(sim_cm - paper_cm) <= TOLERANCE * abs(paper_cm)
    return f"{sim_cm:.1f} / {paper_cm:.1f} {'ok' if ok else 'off'}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--seeds", default="200-204", help="seeds, `lo-hi` or comma-separated (default 200-204)"
    )
    parser.add_argument(
        "--output", type=Path, default=REPO / "bench" / "results", help="results folder"
    )
    args = parser.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    if not seeds:
        parser.error("--seeds must name at least one seed")
    started = time.perf_counter()
    shipped = load_config().sim
    rows: list[str] = []
    bands: dict[str, dict[str, str]] = {}
    for name, config in variants(shipped).items():
        cells = [name]
        for scenario in SCENARIOS:
            kp, dp, truth = [], [], []
            for seed in seeds:
                run = simulate(scenario, seed, config)
                raw = raw_series(run.measurements(PAPER_FRONTEND))
                kp.append(raw.keypoint_m)
                dp.append(raw.depth_m)
                truth.append(run.truth_m)
            t = np.concatenate(truth)
            k, d = error_stats(np.concatenate(kp), t), error_stats(np.concatenate(dp), t)
            ref = PAPER_RESULTS_CM[scenario]
            cells += [
                cell(100 * k.rmse_m, ref["keypoint"][1]),
                cell(100 * abs(k.mean_m), ref["keypoint"][0]),
                cell(100 * d.rmse_m, ref["depth"][1]),
                cell(100 * abs(d.mean_m), ref["depth"][0]),
            ]
            if name == "calibrated (default.yaml)":
                by_band = error_by_band(np.concatenate(dp), t)
                bands[scenario] = {
                    band: f"{100 * s.rmse_m:.1f} ({100 * s.mean_m:+.1f}, {s.n})" if s.n else "-"
                    for band, s in by_band.items()
                }
        rows.append("| " + " | ".join(cells) + " |")
    header = ["simulation"]
    for scenario in SCENARIOS:
        header += [
            f"{scenario}: keypoint RMSE",
            "keypoint abs(mean)",
            "depth RMSE",
            "depth abs(mean)",
        ]
    band_names = list(next(iter(bands.values())))
    command = ["python", "bench/single_source.py", *(sys.argv[1:] if argv is None else argv)]
    lines = [
        "# The simulation's single sources against the paper's (indoor scenarios)",
        "",
        f"Command: `{' '.join(shlex.quote(a) for a in command)}`  ",
        f"Date: {dt.datetime.now().strftime('%Y-%m-%d %H:%M')}; seeds {args.seeds} "
        f"({seed_use(seeds[0])}); "
        f"{time.perf_counter() - started:.0f} s on this machine.",
        "",
        "Each cell: simulation / paper (Tables I-III), cm; `ok` within 25% of the paper's figure.",
        "The paper's front end (mean depth along the S-H line, pinhole keypoint distance with",
        "L = 0.50 m), pooled over seeds.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---"] * len(header)) + "|",
        *rows,
        "",
        "Depth alone by range band, calibrated: RMSE (mean error, frames), cm:",
        "",
        "| scenario | " + " | ".join(band_names) + " |",
        "|" + "|".join(["---"] * (len(band_names) + 1)) + "|",
        *("| " + " | ".join([s, *(bands[s][b] for b in band_names)]) + " |" for s in SCENARIOS),
        "",
    ]
    name = "single_source.md" if args.seeds == "200-204" else f"single_source-{args.seeds}.md"
    write_report(lines, args.output / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
