"""The simulation's single sources against the paper's (issue 14, part 3): keypoint alone and
depth alone, RMSE and mean error against the truth, in the paper's three indoor scenarios,
next to the paper's Tables I-III (motion capture). A sensor model is held to within 25% of
the paper's figure; this bench says where it is, and what in the model makes the gap:

- `as shipped`: `default.yaml`'s `sim:` section (people of both sexes and all sizes, the
  estimator assuming a 0.50 m S-H line);
- `the model's man`: the person eq. 1 and the pinhole's L = 0.50 m were made for (male,
  no spread of sizes), as the paper's subject was for its own model;
- `the model's man, no lean events`: and without the deliberate leans towards the camera.

It changes no default: the numbers are a measurement, for the calibration to come.

    PYTHONPATH=. python bench/single_source.py            # seeds 0-4
    PYTHONPATH=. python bench/single_source.py --seeds 2

Writes bench/results/single_source.md.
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
from cbgraph.config import load_config  # noqa: E402
from cbgraph.metrics import error_by_band, error_stats  # noqa: E402
from cbgraph.sim import PAPER_FRONTEND, simulate  # noqa: E402
from cbgraph.sim.config import SimConfig  # noqa: E402
from cbgraph.sim.evaluate import raw_series  # noqa: E402

SCENARIOS = ("discrete", "continuous", "lateral")
TOLERANCE = 0.25  # within 25% of the paper's figure


def variants(shipped: SimConfig) -> dict[str, SimConfig]:
    man = replace(shipped, body=replace(shipped.body, male_fraction=1.0, relative_spread=0.0))
    return {
        "as shipped": shipped,
        "the model's man": man,
        "the model's man, no lean events": replace(
            man, keypoints=replace(man.keypoints, lean_event_rate_hz=0.0)
        ),
    }


def cell(sim_cm: float, paper_cm: float) -> str:
    ok = abs(sim_cm - paper_cm) <= TOLERANCE * abs(paper_cm)
    return f"{sim_cm:.1f} / {paper_cm:.1f} {'ok' if ok else 'off'}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    parser.add_argument(
        "--output", type=Path, default=REPO / "bench" / "results", help="results folder"
    )
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    started = time.perf_counter()
    shipped = load_config().sim
    rows: list[str] = []
    bands: dict[str, dict[str, str]] = {}
    for name, config in variants(shipped).items():
        cells = [name]
        for scenario in SCENARIOS:
            kp, dp, truth = [], [], []
            for seed in range(args.seeds):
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
            if name == "as shipped":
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
        f"Date: {dt.datetime.now().strftime('%Y-%m-%d %H:%M')}; seeds 0-{args.seeds - 1}; "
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
        "Depth alone by range band, as shipped: RMSE (mean error, frames), cm:",
        "",
        "| scenario | " + " | ".join(band_names) + " |",
        "|" + "|".join(["---"] * (len(band_names) + 1)) + "|",
        *("| " + " | ".join([s, *(bands[s][b] for b in band_names)]) + " |" for s in SCENARIOS),
        "",
    ]
    args.output.mkdir(parents=True, exist_ok=True)
    out = args.output / "single_source.md"
    out.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
