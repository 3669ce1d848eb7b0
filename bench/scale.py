"""Self-calibrating person scale and ego-motion input (issue 8): do they help?

1. Correctness first: on each estimator that supports them, the scale converges on a short
   simulated run with good depth, and with the ego input a still person's predicted distance
   moves by exactly the drone's travel. An estimator that ignores the switches is reported
   as unsupported, not benchmarked.
2. Error by range band (0-2, 2-4, 4-7, 7-10 m) with and without the scale, for each
   estimator, on simulated runs whose people are drawn from body statistics (one person per
   seed; the assumed S-H length is the pinhole model's 0.50 m).
3. Seconds of good depth the scale needs to reach, and stay within, 2% of the truth.
4. Closed-loop following with and without the ego-motion input (`cbgraph.sim.closed_loop`).

    PYTHONPATH=. python bench/scale.py            # full: 4 scenarios x 8 seeds, follow 3 x 3
    PYTHONPATH=. python bench/scale.py --quick    # 2 scenarios x 3 seeds, follow 1 x 2

Writes bench/results/scale.md (scale-quick.md with --quick).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import shlex
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.report import write_report  # noqa: E402
from cbgraph.clock import MonotonicClock  # noqa: E402
from cbgraph.config import Config, load_config  # noqa: E402
from cbgraph.frontend.monocular import PinholeModelConfig  # noqa: E402
from cbgraph.metrics import RANGE_BANDS_M, band_label, error_by_band  # noqa: E402
from cbgraph.pipeline.evaluate import evaluate  # noqa: E402
from cbgraph.pipeline.follow import simulate_follow  # noqa: E402
from cbgraph.pipeline.loop import FrameLoop, MeasurementFrontEnd  # noqa: E402
from cbgraph.sim import PAPER_FRONTEND, simulate  # noqa: E402
from cbgraph.sim.closed_loop import follow_metrics  # noqa: E402
from cbgraph.sim.config import BodySimConfig, KeypointSimConfig, SimConfig  # noqa: E402
from cbgraph.sources.feed import LockstepFeed  # noqa: E402
from estimators.config import EstimatorConfig  # noqa: E402
from estimators.records import Measurement  # noqa: E402
from estimators.registry import create, known_kinds  # noqa: E402

ASSUMED_SH_M = PinholeModelConfig().sh_length_m
# People of both sexes and all sizes (ANSUR II: men 0.50 m, women 0.45 m, 6% spread), not the
# calibrated sim's one subject: the scale is what this bench is about.
ANSUR_PEOPLE = BodySimConfig(male_fraction=0.5, male_sh_m=0.50, relative_spread=0.06)
CONVERGED = 0.02  # relative error of the scale


def base_config(config: Config, kind: str) -> EstimatorConfig:
    """The default config's estimator; the EKF as `keypoint_measurement` (the variant the
    scale needs: the keypoint as a reading of the state)."""
    est = dataclasses.replace(config.estimator, kind=kind)
    if kind == "ekf":
        est = dataclasses.replace(
            est, ekf=dataclasses.replace(est.ekf, variant="keypoint_measurement")
        )
    return est


def with_scale(cfg: EstimatorConfig, enabled: bool) -> EstimatorConfig:
    return dataclasses.replace(cfg, scale=dataclasses.replace(cfg.scale, enabled=enabled))


def scale_of(estimator: object) -> tuple[float, float] | None:
    value = getattr(estimator, "scale_estimate", None)
    return value  # type: ignore[return-value]


# --- 1. correctness and support ---------------------------------------------------------------


def check_scale(cfg: EstimatorConfig) -> str | None:
    """None when the scale works on `cfg.kind`; else why not."""
    try:
        est = create(with_scale(cfg, True))
    except ValueError as e:
        return f"rejected: {e}"
    # White keypoint noise, as the estimators' model assumes (tests/estimators/test_scale.py).
    sim = SimConfig(body=ANSUR_PEOPLE, keypoints=KeypointSimConfig(placement_sigma=0.0))
    run = simulate("discrete", seed=5, config=sim, max_duration_s=20.0)
    for m in run.measurements(PAPER_FRONTEND):
        est.update(m)
    scale = scale_of(est)
    if scale is None:
        return "no scale_estimate (the switch is ignored)"
    truth = run.person.sh_length_m / ASSUMED_SH_M
    if abs(scale[0] / truth - 1.0) > CONVERGED:
        sys.exit(f"check failed: {cfg.kind} scale {scale[0]:.4f} vs true {truth:.4f}")
    return None


def check_ego(cfg: EstimatorConfig) -> str | None:
    """None when the ego input moves a still person's prediction by the drone's travel."""
    est = create(dataclasses.replace(cfg, use_ego_velocity=True))
    est.update(Measurement(t_ns=0, depth_m=5.0, ego_velocity_mps=1.2))
    predicted = est.update(Measurement(t_ns=500_000_000, ego_velocity_mps=1.2))
    if abs(predicted.distance_m - 5.0) < 1e-9:
        return "the ego input is ignored"
    if abs(predicted.distance_m - 5.6) > 1e-9:
        sys.exit(f"check failed: {cfg.kind} predicted {predicted.distance_m} m, expected 5.6 m")
    return None


# --- 2. and 3. accuracy by band, convergence ----------------------------------------------------


@dataclasses.dataclass
class Pool:
    est: list[NDArray[np.float64]] = dataclasses.field(default_factory=list)
    truth: list[NDArray[np.float64]] = dataclasses.field(default_factory=list)

    def add(self, est: NDArray[np.float64], truth: NDArray[np.float64]) -> None:
        self.est.append(est)
        self.truth.append(truth)

    def bands(self) -> dict[str, float]:
        stats = error_by_band(np.concatenate(self.est), np.concatenate(self.truth))
        return {k: v.rmse_m for k, v in stats.items()}


def convergence(
    est_scale: NDArray[np.float64],
    teaching: NDArray[np.bool_],
    t_s: NDArray[np.float64],
    truth: float,
) -> tuple[float, float]:
    """(run time, seconds of teaching depth) until the scale enters and stays within 2%."""
    bad = np.flatnonzero(~(np.abs(est_scale / truth - 1.0) <= CONVERGED))
    if bad.size and bad[-1] == est_scale.size - 1:
        return math.inf, math.inf
    k = 0 if bad.size == 0 else int(bad[-1]) + 1
    dt = np.diff(t_s, prepend=t_s[0])
    return float(t_s[k] - t_s[0]), float(np.sum(dt[: k + 1][teaching[: k + 1]]))


def convergence_runs(
    config: Config, kinds: list[str], seeds: list[int], duration_s: float = 30.0
) -> list[dict[str, object]]:
    """The scale from three priors (the default 1.0, and 10% above and below the truth) on
    the discrete scenario's first `duration_s` (1 m, 2 m, 3 m, 4 m: good depth)."""
    conv: list[dict[str, object]] = []
    for seed in seeds:
        run = simulate("discrete", seed=seed, config=config.sim, max_duration_s=duration_s)
        ms = run.measurements(PAPER_FRONTEND)
        true_scale = run.person.sh_length_m / ASSUMED_SH_M
        for kind in kinds:
            base = with_scale(base_config(config, kind), True)
            priors = {
                "1.0 (default)": 1.0,
                "truth + 10%": 1.1 * true_scale,
                "truth - 10%": 0.9 * true_scale,
            }
            for prior_label, prior in priors.items():
                cfg = dataclasses.replace(
                    base, scale=dataclasses.replace(base.scale, initial=prior)
                )
                # Through the frame loop; a sink reads the scale after every frame.
                est = create(cfg)
                values: list[float] = []

                def read_scale(_out, est=est, values=values) -> None:
                    value = scale_of(est)
                    values.append(math.nan if value is None else value[0])

                clock = MonotonicClock()
                FrameLoop(
                    LockstepFeed(ms, clock), MeasurementFrontEnd(), {kind: est},
                    clock=clock, sinks=[read_scale],
                ).run()  # fmt: skip
                s = np.array(values)
                teaching = np.array(
                    [
                        m.has_depth
                        and m.depth_m is not None
                        and m.depth_m <= cfg.scale.teach_max_depth_m
                        for m in ms
                    ]
                )
                run_s, teach_s = convergence(s, teaching, run.trajectory.t_s, true_scale)
                conv.append(
                    {
                        "seed": seed,
                        "kind": kind,
                        "prior": prior_label,
                        "true": true_scale,
                        "final": float(s[-1]),
                        "run_s": run_s,
                        "teach_s": teach_s,
                    }
                )
    return conv


def accuracy(
    config: Config, kinds: list[str], scenarios: list[str], seeds: list[int]
) -> tuple[dict[str, Pool], dict[str, float], dict[int, float]]:
    pools: dict[str, Pool] = defaultdict(Pool)
    scales: dict[int, float] = {}
    per_update_us: dict[str, list[float]] = defaultdict(list)
    for scenario in scenarios:
        for seed in seeds:
            run = simulate(scenario, seed=seed, config=config.sim)
            ms = run.measurements(PAPER_FRONTEND)
            truth = run.truth_m
            scales[seed] = run.person.sh_length_m / ASSUMED_SH_M
            kp = np.array([m.keypoint_m if m.has_keypoint else math.nan for m in ms])
            pools["keypoint only (s = 1)"].add(kp, truth)
            for kind in kinds:
                for enabled in (False, True):
                    cfg = with_scale(base_config(config, kind), enabled)
                    results, loop = evaluate({kind: cfg}, ms)
                    d = np.array([e.distance_m for e in results[kind]])
                    # The loop's estimator stage: the update alone, not the loop around it.
                    per_update_us[f"{kind} {'scale' if enabled else 'fixed'}"].append(
                        loop.telemetry.summary()["estimator"].mean_ms * 1e3
                    )
                    label = f"{kind}, {'estimated scale' if enabled else 'fixed scale'}"
                    pools[label].add(d, truth)
    timing = {k: float(np.median(v)) for k, v in per_update_us.items()}
    return pools, timing, scales


# --- 4. following with and without the ego input -------------------------------------------------


def follow(
    config: Config, kinds: list[str], scenarios: list[str], seeds: list[int]
) -> dict[tuple[str, str, bool], list[object]]:
    out: dict[tuple[str, str, bool], list[object]] = defaultdict(list)
    for scenario in scenarios:
        for kind in kinds:
            for use_ego in (False, True):
                est_cfg = dataclasses.replace(base_config(config, kind), use_ego_velocity=use_ego)
                cfg = dataclasses.replace(config, estimator=est_cfg)
                for seed in seeds:
                    run = simulate_follow(cfg, scenario, estimator=kind, seed=seed)
                    out[(scenario, kind, use_ego)].append(follow_metrics(run))
    return out


# --- report ---------------------------------------------------------------------------------


def cm(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{100.0 * value:.1f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--output", type=Path, default=REPO / "bench" / "results")
    args = parser.parse_args(argv)
    config = load_config()
    config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, body=ANSUR_PEOPLE))
    if args.quick:
        scenarios, seeds = ["discrete", "outdoor_walk"], [0, 1, 2]
        follow_scenarios, follow_seeds = ["outdoor_walk"], [0, 1]
    else:
        scenarios, seeds = ["discrete", "continuous", "lateral", "outdoor_walk"], list(range(8))
        follow_scenarios, follow_seeds = (
            ["outdoor_walk", "outdoor_run", "outdoor_postures"],
            [0, 1, 2],
        )
    started = time.perf_counter()

    unsupported: dict[str, str] = {}
    scale_kinds, ego_kinds = [], []
    for kind in known_kinds():
        why = check_scale(base_config(config, kind))
        if why is None:
            scale_kinds.append(kind)
        else:
            unsupported[f"{kind} scale"] = why
        why = check_ego(base_config(config, kind))
        if why is None:
            ego_kinds.append(kind)
        else:
            unsupported[f"{kind} ego"] = why

    pools, timing, person_scales = accuracy(config, scale_kinds, scenarios, seeds)
    conv = convergence_runs(config, scale_kinds, seeds)
    follows = follow(config, ego_kinds, follow_scenarios, follow_seeds)
    elapsed = time.perf_counter() - started

    given = argv if argv is not None else sys.argv[1:]
    command = " ".join(["PYTHONPATH=.", "python", "bench/scale.py", *map(shlex.quote, given)])
    scales = sorted(person_scales.items())
    lines = [
        "# Self-calibrating scale and ego-motion input (issue 8)",
        "",
        f"Command: `{command}` ({elapsed:.0f} s). Config: `data/configs/default.yaml` "
        "(D435i depth noise, chi2 gate); the EKF as `keypoint_measurement`; the paper's front "
        "end (mean depth, pinhole monocular model with L = 0.50 m, sigmas from the estimators' "
        "noise models; the closed loop reads through default.yaml's own front end). Scale on: "
        "`scale.enabled: true` with default.yaml's scale section "
        f"({dataclasses.replace(config.estimator.scale, enabled=True)}).",
        "",
        f"Scenarios {', '.join(scenarios)}; seeds {seeds[0]}..{seeds[-1]}; the person's true "
        "scale (S-H length / 0.50 m) per seed: "
        + ", ".join(f"{seed}: {s:.3f}" for seed, s in scales)
        + ".",
        "",
    ]
    if unsupported:
        lines += ["Not benchmarked (the estimator does not support the switch yet):", ""]
        lines += [f"- {k}: {v}" for k, v in unsupported.items()]
        lines += [""]
    lines += [
        "## RMSE by range band of the truth [cm], pooled over runs",
        "",
        "| method | " + " | ".join(band_label(b) for b in RANGE_BANDS_M) + " |",
        "|---|" + "---:|" * len(RANGE_BANDS_M),
    ]
    for label, pool in pools.items():
        bands = pool.bands()
        lines.append(
            f"| {label} | " + " | ".join(cm(bands[band_label(b)]) for b in RANGE_BANDS_M) + " |"
        )
    lines += [
        "",
        "Median time per update [us] (this machine, shared): "
        + ", ".join(f"{k} {v:.0f}" for k, v in timing.items()),
        "",
    ]

    lines += [
        "## Convergence of the scale to within 2% of the truth",
        "",
        "The discrete scenario's first 30 s (the person at 1, 2, 3 and 4 m: good depth), the "
        "same seeds (people) as above, from three priors. Seconds of teaching depth (frames "
        "with depth within `teach_max_depth_m`) until the scale enters 2% of the truth and "
        "stays there to the end; a person whose scale is within 2% of the prior needs 0 s. "
        "Final error: at 30 s.",
        "",
        "| estimator | prior | runs | converged | median run time (s) | median teaching depth (s) "
        "| max teaching depth (s) | median final error (%) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for kind in scale_kinds:
        for prior in ("1.0 (default)", "truth + 10%", "truth - 10%"):
            rows = [c for c in conv if c["kind"] == kind and c["prior"] == prior]
            ok = [c for c in rows if math.isfinite(float(c["run_s"]))]  # type: ignore[arg-type]
            errs = [100 * abs(float(c["final"]) / float(c["true"]) - 1) for c in rows]  # type: ignore[arg-type]

            def med(key: str, ok: list[dict[str, object]] = ok) -> float:
                return float(np.median([float(c[key]) for c in ok])) if ok else math.nan  # type: ignore[arg-type]

            mx = max((float(c["teach_s"]) for c in ok), default=math.nan)  # type: ignore[arg-type]
            lines.append(
                f"| {kind} | {prior} | {len(rows)} | {len(ok)} | {med('run_s'):.1f} "
                f"| {med('teach_s'):.1f} | {mx:.1f} | {float(np.median(errs)):.2f} |"
            )

    lines += [
        "",
        "## Following with and without the ego-motion input",
        "",
        f"Closed loop (`cbgraph.sim.closed_loop.simulate_follow`), seeds {follow_seeds}; "
        "mean over seeds, min range the worst seed. The controller's own ego feed-forward is "
        "on in both columns; only the estimator's use of the input changes.",
        "",
        "| scenario | estimator | ego input | set-point RMSE (m) | estimate RMSE (m) "
        "| min range (m) | outside 3-10 m (s) | effort (m/s) |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for (scenario, kind, use_ego), ms in follows.items():
        fm = ms  # list of FollowMetrics
        lines.append(
            f"| {scenario} | {kind} | {'yes' if use_ego else 'no'} "
            f"| {np.mean([m.setpoint_rmse_m for m in fm]):.3f} "  # type: ignore[attr-defined]
            f"| {np.mean([m.estimate_rmse_m for m in fm]):.3f} "  # type: ignore[attr-defined]
            f"| {min(m.min_distance_m for m in fm):.2f} "  # type: ignore[attr-defined]
            f"| {np.mean([m.outside_s for m in fm]):.2f} "  # type: ignore[attr-defined]
            f"| {np.mean([m.effort_mps for m in fm]):.1f} |"  # type: ignore[attr-defined]
        )
    lines.append("")
    name = "scale-quick.md" if args.quick else "scale.md"
    write_report(lines, args.output / name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
