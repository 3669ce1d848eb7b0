"""What the far bands would cost with each unknown known: the smoother's online RMSE per
range band on the development worlds of `bench/dev_sweep.py` (never the held-back seeds)
as default.yaml runs it, then given what no estimator in the field has (issue 14's 10 and
25 cm targets at 4-7 and 7-10 m):

- `scale known`: the person's scale (true S-H length / assumed) is the world's, with a
  sigma of 0.01 that counts as taught from the first frame;
- `overshoot known`: the same world with the depth camera's overshoot removed (the
  camera's other errors, the noise draws and the person unchanged), and the estimator told
  so (its overshoot prior 0.001 m per metre, no untaught floor);
- `both known`;
- `amplitude fitted`: the same world with the camera's overshoot replaced by what is left
  of it after an oracle-assisted fit of its amplitude from the keypoint, the estimator as
  shipped: the fit knows the overshoot's shape and start, and the person's true scale,
  and uses every upright frame of the run, later ones too (`fit_amplitude`, a Huber
  fit of d - s kp = a g(s kp), g the shape at 1 m at 9 m; the family `none` is fitted
  as a quadratic). No estimator in the field knows as much: one oracle-assisted answer
  to what learning the overshoot's mean from the keypoint could give, not a bound;
- and the two single sources with what they lack given: the keypoint distance times the
  true scale, and the depth without its overshoot; and, over the frames with a depth
  reading, the overshoot itself and its error after the fit (`overshoot`, `fit error`).

An oracle row is a bound, not a config anyone can ship: it says how much of a band's
error each unknown makes, and what is left when neither is unknown (the sensors' own
noise, spikes and gaps).

    PYTHONPATH=. python bench/far_bound.py [--seeds 5]

Writes bench/results/development/far_bound.md.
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
from cbgraph.metrics import (  # noqa: E402
    RANGE_BANDS_M,
    band_label,
    online_series,
)
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.pipeline.evaluate import run_estimators  # noqa: E402
from cbgraph.sim import SCENARIOS, simulate  # noqa: E402
from cbgraph.sim.config import DepthSimConfig  # noqa: E402
from cbgraph.sim.depth import overshoot_m  # noqa: E402
from cbgraph.sim.families import FAMILIES, draw_world  # noqa: E402
from estimators.config import EstimatorConfig  # noqa: E402
from estimators.records import Measurement  # noqa: E402

CASES = ("default.yaml", "scale known", "overshoot known", "both known", "amplitude fitted")
SOURCES = ("keypoint x true scale", "depth without overshoot", "overshoot", "fit error")
ORACLE_SCALE_SIGMA = 0.01  # the known scale's sigma: taught (below every taught threshold)
UPRIGHT_WIDTH_RATIO = 0.9  # the frames the fit uses: shoulder width <= this * S-H length
HUBER_K = 1.345  # the fit's Huber threshold, in robust sigmas of its residuals


def fit_amplitude(
    depth: DepthSimConfig, measurements: list[Measurement], scale: float
) -> DepthSimConfig:
    """`depth` with its overshoot replaced by the residual after the amplitude fit (module
    docstring): the shape and start kept, `overshoot_at_9m_m` minus the fitted one."""
    shape = "quadratic" if depth.overshoot_shape == "none" else depth.overshoot_shape
    unit = replace(depth, overshoot_shape=shape, overshoot_at_9m_m=1.0)
    r, g = [], []
    for m in measurements:
        if m.depth_m is None or m.keypoint_m is None:
            continue
        width, sh = m.shoulder_width_px, m.sh_px
        if width is not None and sh is not None and width > UPRIGHT_WIDTH_RATIO * sh:
            continue
        kp = m.keypoint_m * scale
        shape_at_kp = float(overshoot_m(unit, kp))
        if shape_at_kp > 0.0:
            r.append(m.depth_m - kp)
            g.append(shape_at_kp)
    residual, basis = np.asarray(r), np.asarray(g)
    amplitude = 0.0
    for _ in range(20) if len(basis) else ():  # iteratively reweighted least squares
        res = residual - amplitude * basis
        spread = 1.4826 * float(np.median(np.abs(res))) + 1e-9
        w = np.minimum(1.0, HUBER_K * spread / np.maximum(np.abs(res), 1e-12))
        amplitude = float(np.sum(w * basis * residual) / np.sum(w * basis * basis))
    return replace(unit, overshoot_at_9m_m=depth.overshoot_at_9m_m - amplitude)


def oracle(estimator: EstimatorConfig, scale: float | None, unbiased: bool) -> EstimatorConfig:
    """`estimator` told the person's `scale` (None: not told) and, with `unbiased`, that
    the depth does not overshoot."""
    if scale is not None:
        taught = ORACLE_SCALE_SIGMA * 0.99
        estimator = replace(
            estimator,
            scale=replace(estimator.scale, initial=scale, initial_sigma=ORACLE_SCALE_SIGMA),
            keypoint_check=replace(estimator.keypoint_check, shoulders_taught_sigma=taught),
            depth_noise=replace(estimator.depth_noise, overshoot_taught_scale_sigma=taught),
        )
    if unbiased:
        estimator = replace(
            estimator,
            depth_noise=replace(
                estimator.depth_noise,
                overshoot_sigma_per_m=0.001,
                overshoot_untaught_sigma_per_m=0.0,
            ),
        )
    return estimator


def one_run(job: tuple[str, str, int]) -> dict[str, tuple[NDArray[np.float64], ...]]:
    """{row: (truth, estimate)} of one world for every case and single source; NaN where a
    row has no value."""
    scenario, family, seed = job
    own = load_config(config_path("default"))
    sim_cfg, draw = draw_world(own.sim, family, seed)  # type: ignore[arg-type]
    flat = replace(sim_cfg, depth=replace(sim_cfg.depth, overshoot_at_9m_m=0.0))
    base = replace(own.estimator, smoother=replace(own.estimator.smoother, lag_s=LAG_S))
    out: dict[str, tuple[NDArray[np.float64], ...]] = {}
    fitted = None
    for case in CASES:
        unbiased = case in ("overshoot known", "both known")
        scale = draw.person_scale if case in ("scale known", "both known") else None
        world = flat if unbiased else sim_cfg
        if case == "amplitude fitted":
            assert fitted is not None
            world = replace(sim_cfg, depth=fitted)
        run = simulate(scenario, seed, world)
        measurements = run.measurements(own.frontend)
        if case == "default.yaml":
            fitted = fit_amplitude(sim_cfg.depth, measurements, draw.person_scale)
            seen = np.array([m.depth_m is not None for m in measurements])
        config = oracle(base, scale, unbiased)
        estimates, _ = run_estimators({"smoother": config}, measurements)["smoother"]
        truth = np.asarray(run.truth_m, dtype=np.float64)
        out[case] = (truth, online_series(estimates).distance_m)
        if case == "both known":
            nan = float("nan")
            kp = [nan if m.keypoint_m is None else m.keypoint_m * scale for m in measurements]
            depth = [nan if m.depth_m is None else m.depth_m for m in measurements]
            out[SOURCES[0]] = (truth, np.asarray(kp, dtype=np.float64))
            out[SOURCES[1]] = (truth, np.asarray(depth, dtype=np.float64))
    # The overshoot where a depth reading has it, and what the fit leaves of it (the
    # residual world's overshoot), as errors about the true distance.
    assert fitted is not None
    truth = np.asarray(run.truth_m, dtype=np.float64)
    over = np.where(seen, overshoot_m(sim_cfg.depth, truth), np.nan)
    left = np.where(seen, overshoot_m(fitted, truth), np.nan)
    out[SOURCES[2]] = (truth, truth + over)
    out[SOURCES[3]] = (truth, truth + left)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=5, help="development seeds 0..N-1")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--output", type=Path, default=REPO / "bench" / "results" / "development")
    args = parser.parse_args(argv)
    jobs = [(sc, fam, seed) for sc in SCENARIOS for fam in FAMILIES for seed in range(args.seeds)]
    rows = (*CASES, *SOURCES)
    # (row, band) -> [frames with a value, sum of squared errors, frames in the band]
    cells = {(r, b): [0.0, 0.0, 0.0] for r in rows for b in range(len(RANGE_BANDS_M))}
    with ProcessPoolExecutor(args.jobs) as pool:
        for result in pool.map(one_run, jobs):
            for row, (truth, est) in result.items():
                err = est - truth
                for b, (lo, hi) in enumerate(RANGE_BANDS_M):
                    band = (truth >= lo) & (truth < hi)
                    valued = band & np.isfinite(err)
                    cell = cells[(row, b)]
                    cell[0] += float(valued.sum())
                    cell[1] += float(np.sum(err[valued] ** 2))
                    cell[2] += float(band.sum())
    given = argv if argv is not None else sys.argv[1:]
    command = " ".join(["PYTHONPATH=.", "python", "bench/far_bound.py", *map(shlex.quote, given)])
    header = ["", *(f"{band_label(b)} [cm]" for b in RANGE_BANDS_M)]
    body = []
    for row in rows:
        values = []
        for b in range(len(RANGE_BANDS_M)):
            n, sq, frames = cells[(row, b)]
            rmse = f"{100 * np.sqrt(sq / n):.2f}" if n else "-"
            values.append(rmse if row in CASES else f"{rmse} ({n / frames:.0%} of frames)")
        body.append([row, *values])
    lines = [
        "# The far bands with each unknown known (oracle bounds, not configs)",
        "",
        f"Command: `{command}`  ",
        f"Development seeds 0-{args.seeds - 1}, {len(jobs)} worlds (6 scenarios x every "
        "overshoot family, person scales 0.85-1.12), each run five times. The smoother's "
        "online RMSE at a 1 s lag; the single sources over the frames that have them "
        "(share in brackets); `overshoot` and `fit error`: the RMS of the camera's overshoot "
        "and of what `amplitude fitted` leaves of it, over the frames with a depth reading. "
        "Issue 14's targets: 10 cm at 4-7 m, 25 cm at 7-10 m.",
        "",
        table(header, body),
        "",
    ]
    write_report(lines, args.output / "far_bound.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
