"""Per-update latency and memory of the estimators at 30 Hz (a script, not a test).

Checks correctness first (the smoother's online estimate equals a Kalman filter on a linear
stream; every estimator tracks the simulated truth), then times `update` over N frames for
the EKF and the smoother at lags 0.5, 1 and 2 s, and reports p50/p99/max, the flatness
ratio p99(last 1,000) / p99(first 1,000) and the RSS growth between frame 1,000 and the end.
Writes bench/results/latency.md and bench/results/latency.json.

    PYTHONPATH=. python bench/latency.py                 # 100,000 frames each
    PYTHONPATH=. python bench/latency.py --frames 20000  # shorter
    PYTHONPATH=. python bench/latency.py --frames 20000 --scale  # also with scale.enabled

`--scale` times every estimator with and without the self-calibrating scale
(docs/scale-and-ego.md; the EKF as `keypoint_measurement`, the variant the scale needs) and
with the scale and the depth bias (docs/depth-bias.md: four states), after checking that the
scaled smoother equals a three-state EKF with its Q, and writes bench/results/latency-scale.md
and latency-scale.json instead.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cbgraph.config import load_config
from cbgraph.paths import config_path
from estimators.base import Estimator
from estimators.config import (
    ConsiderConfig,
    DepthBiasConfig,
    DepthNoiseConfig,
    EkfConfig,
    EstimatorConfig,
    GateConfig,
    ScaleConfig,
    SmootherConfig,
)
from estimators.records import Measurement
from estimators.registry import create

FRAME_NS = 33_333_333  # 30 Hz
RESULTS = Path(__file__).resolve().parent / "results"
BUDGETS = {
    "ekf_p99_ms": 0.1,
    "smoother_p99_ms_at_1s": 1.0,
    "flatness": 1.2,
    "memory_growth_mb": 20.0,
}


def simulate(n: int, seed: int) -> tuple[list[Measurement], np.ndarray]:
    """A person walking to and fro (3-7 m) at 30 Hz: depth with the D435i-like noise and 2%
    outliers, a keypoint distance with 6% noise, 5% of frames without a person."""
    rng = np.random.default_rng(seed)
    t_s = np.arange(n) * (FRAME_NS * 1e-9)
    truth = 5.0 + 1.5 * np.sin(2 * np.pi * t_s / 20.0) + 0.5 * np.sin(2 * np.pi * t_s / 7.0)
    depth_sigma = 0.01 + 0.0025 * truth**2
    depth = truth + rng.normal(0.0, 1.0, n) * depth_sigma
    outlier = rng.random(n) < 0.02
    depth[outlier] += rng.uniform(-2.0, 2.0, outlier.sum())
    keypoint = truth * (1.0 + rng.normal(0.0, 0.06, n))
    missing = rng.random(n) < 0.05
    ms = []
    for k in range(n):
        if missing[k]:
            ms.append(Measurement(t_ns=k * FRAME_NS))
        else:
            ms.append(
                Measurement(
                    t_ns=k * FRAME_NS,
                    depth_m=float(depth[k]),
                    depth_sigma_m=float(depth_sigma[k]),
                    keypoint_m=float(keypoint[k]),
                )
            )
    return ms, truth


def rss_mb() -> float:
    """Current resident set size, MiB (Linux /proc; falls back to the peak elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def check_smoother_equals_kf() -> float:
    """Largest |smoother - KF| over a 600-frame linear-Gaussian stream (robust none, no gate)."""
    config = EstimatorConfig(
        kind="smoother", gate=GateConfig(kind="none"), smoother=SmootherConfig(robust="none")
    )
    smoother = create(config)
    rng = np.random.default_rng(1)
    sigma = 0.05
    x = np.zeros(2)
    P = np.zeros((2, 2))
    worst = 0.0
    for k in range(600):
        z = 4.0 + 0.3 * k / 30 + rng.normal(0.0, sigma)
        est = smoother.update(Measurement(t_ns=k * FRAME_NS, depth_m=z, depth_sigma_m=sigma))
        if k == 0:
            x = np.array([z, 0.0])
            P = np.diag([sigma**2, config.smoother.initial_rate_sigma_mps**2])
        else:
            dt = FRAME_NS * 1e-9
            F = np.array([[1.0, dt], [0.0, 1.0]])
            q = config.smoother.accel_sigma_mps2**2
            Q = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
            x, P = F @ x, F @ P @ F.T + Q
            S = P[0, 0] + sigma**2
            K = P[:, 0] / S
            x, P = x + K * (z - x[0]), P - np.outer(K, K) * S
        worst = max(worst, abs(est.distance_m - x[0]), abs(est.variance_m2 - P[0, 0]))
    return worst


def check_scaled_smoother_equals_ekf() -> float:
    """Largest |smoother - EKF| (p, s, Var p) with `scale.enabled` over a 600-frame stream
    whose every frame teaches (depth within `teach_max_depth_m`, robust none, no gate): the
    EKF on [p, v, s] with the smoother's Q, the keypoint h = p / s linearised after the depth."""
    scale = ScaleConfig(enabled=True, keypoint_relative=None)
    config = EstimatorConfig(
        kind="smoother",
        gate=GateConfig(kind="none"),
        smoother=SmootherConfig(robust="none"),
        scale=scale,
    )
    smoother = create(config)
    rng = np.random.default_rng(2)
    sigma_d, true_scale = 0.05, 0.9
    q = config.smoother.accel_sigma_mps2**2
    x = np.zeros(3)
    P = np.zeros((3, 3))
    worst = 0.0

    def correct(
        x: np.ndarray, P: np.ndarray, H: np.ndarray, y: float, R: float
    ) -> tuple[np.ndarray, np.ndarray]:
        S = H @ P @ H + R
        K = P @ H / S
        return x + K * y, P - np.outer(K, K) * S

    for k in range(600):
        truth = 3.0 + 0.5 * math.sin(k / 40)
        z = truth + rng.normal(0.0, sigma_d)
        kp = truth / true_scale * (1 + rng.normal(0.0, 0.03))
        sigma_k = config.keypoint_noise.floor_m + config.keypoint_noise.relative * kp
        est = smoother.update(
            Measurement(t_ns=k * FRAME_NS, depth_m=z, depth_sigma_m=sigma_d, keypoint_m=kp)
        )
        if k == 0:
            x = np.array([z, 0.0, scale.initial])
            P = np.diag(
                [sigma_d**2, config.smoother.initial_rate_sigma_mps**2, scale.initial_sigma**2]
            )
        else:
            dt = FRAME_NS * 1e-9
            F = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            Q = np.zeros((3, 3))
            Q[:2, :2] = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
            Q[2, 2] = scale.random_walk_sigma_per_sqrt_s**2 * dt
            x, P = F @ x, F @ P @ F.T + Q
            x, P = correct(x, P, np.array([1.0, 0.0, 0.0]), z - x[0], sigma_d**2)
        H = np.array([1 / x[2], 0.0, -x[0] / x[2] ** 2])
        x, P = correct(x, P, H, kp - x[0] / x[2], sigma_k**2)
        s = smoother.scale_estimate  # type: ignore[attr-defined]
        worst = max(
            worst, abs(est.distance_m - x[0]), abs(est.variance_m2 - P[0, 0]), abs(s[0] - x[2])
        )
    return worst


@dataclass
class Run:
    name: str
    frames: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    p99_first_ms: float
    p99_last_ms: float
    flatness: float
    rss_growth_mb: float
    rmse_m: float
    smoothed_rmse_m: float | None
    recoveries: int
    cpu_p50_ms: float
    cpu_p99_ms: float


def time_estimator(
    name: str, estimator: Estimator, ms: list[Measurement], truth: np.ndarray
) -> Run:
    n = len(ms)
    times = np.empty(n)
    cpu_times = np.empty(n)
    errors = np.empty(n)
    smoothed_sq: list[float] = []
    index = {m.t_ns: k for k, m in enumerate(ms)}
    rss_start = 0.0
    clock = time.perf_counter_ns
    cpu_clock = time.thread_time_ns  # CPU time of this thread: blind to preemption
    for k, m in enumerate(ms):
        if k == 1000:
            rss_start = rss_mb()
        c0 = cpu_clock()
        t0 = clock()
        est = estimator.update(m)
        times[k] = clock() - t0
        cpu_times[k] = cpu_clock() - c0
        errors[k] = est.distance_m - truth[k]
        if est.smoothed is not None and k % 10 == 0:
            smoothed_sq.append((est.smoothed.distance_m - truth[index[est.smoothed.t_ns]]) ** 2)
    rss_end = rss_mb()
    ms_times = times * 1e-6
    first = float(np.percentile(ms_times[:1000], 99))
    last = float(np.percentile(ms_times[-1000:], 99))
    return Run(
        name=name,
        frames=n,
        p50_ms=float(np.percentile(ms_times, 50)),
        p99_ms=float(np.percentile(ms_times, 99)),
        max_ms=float(ms_times.max()),
        p99_first_ms=first,
        p99_last_ms=last,
        flatness=last / first,
        rss_growth_mb=rss_end - rss_start,
        rmse_m=float(np.sqrt(np.mean(errors[30:] ** 2))),
        smoothed_rmse_m=float(np.sqrt(np.mean(smoothed_sq))) if smoothed_sq else None,
        recoveries=estimator.stats.solver_recoveries,
        cpu_p50_ms=float(np.percentile(cpu_times, 50)) * 1e-6,
        cpu_p99_ms=float(np.percentile(cpu_times, 99)) * 1e-6,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=100_000, help="frames per estimator")
    parser.add_argument("--lags", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, default=RESULTS)
    parser.add_argument(
        "--scale",
        action="store_true",
        help="time each estimator with and without scale.enabled (writes latency-scale.*)",
    )
    args = parser.parse_args(argv)
    if args.frames < 2000:
        parser.error("--frames must be at least 2000 (first and last 1,000 are compared)")

    # Correctness before timing.
    worst = check_smoother_equals_kf()
    if worst > 1e-6:
        print(f"FAIL: smoother differs from the Kalman filter by {worst:.3g}", file=sys.stderr)
        return 1
    print(f"check: smoother = KF on a linear stream to {worst:.1e}")
    worst_scaled: float | None = None
    if args.scale:
        worst_scaled = check_scaled_smoother_equals_ekf()
        if worst_scaled > 1e-6:
            print(
                f"FAIL: the scaled smoother differs from the 3-state EKF by {worst_scaled:.3g}",
                file=sys.stderr,
            )
            return 1
        print(f"check: scaled smoother = 3-state EKF with its Q to {worst_scaled:.1e}")

    ms, truth = simulate(args.frames, args.seed)
    configs: list[tuple[str, EstimatorConfig]] = [("ekf", EstimatorConfig(kind="ekf"))]
    # default.yaml's variance (docs/variance.md): the errors every frame shares considered,
    # the overshoot's prior sigma 0.1 per metre past 4 m, next to the same filter without.
    consider = {
        "consider": ConsiderConfig(enabled=True),
        "depth_noise": DepthNoiseConfig(overshoot_sigma_per_m=0.1),
    }
    measurement_ekf = EkfConfig(variant="keypoint_measurement")
    configs.append(("ekf keypoint_measurement", EstimatorConfig(kind="ekf", ekf=measurement_ekf)))
    configs.append(
        (
            "ekf keypoint_measurement, consider",
            EstimatorConfig(kind="ekf", ekf=measurement_ekf, **consider),  # type: ignore[arg-type]
        )
    )
    # Four states: the scale and the depth bias (its prior sigma per metre past 4 m).
    bias = {
        "depth_bias": DepthBiasConfig(enabled=True),
        "depth_noise": DepthNoiseConfig(overshoot_sigma_per_m=0.1),
    }
    if args.scale:
        for label, extra in (("scale", {}), ("scale + bias", bias)):
            configs.append(
                (
                    f"ekf, {label}",
                    EstimatorConfig(
                        kind="ekf",
                        ekf=EkfConfig(variant="keypoint_measurement"),
                        scale=ScaleConfig(enabled=True),
                        **extra,  # type: ignore[arg-type]
                    ),
                )
            )
    for lag in args.lags:
        configs.append(
            (
                f"smoother lag {lag:g} s",
                EstimatorConfig(kind="smoother", smoother=SmootherConfig(lag_s=lag)),
            )
        )
        if lag == 1.0:
            configs.append(
                (
                    f"smoother lag {lag:g} s, consider",
                    EstimatorConfig(
                        kind="smoother",
                        smoother=SmootherConfig(lag_s=lag),
                        **consider,  # type: ignore[arg-type]
                    ),
                )
            )
        if args.scale:
            for label, extra in (("scale", {}), ("scale + bias", bias)):
                configs.append(
                    (
                        f"smoother lag {lag:g} s, {label}",
                        EstimatorConfig(
                            kind="smoother",
                            smoother=SmootherConfig(lag_s=lag),
                            scale=ScaleConfig(enabled=True),
                            **extra,  # type: ignore[arg-type]
                        ),
                    )
                )
    # What ships: default.yaml's estimator section as it is (the scale with its lasting
    # teaching error, the consider analysis, the gate and the keypoint check), at a 1 s lag.
    shipped = load_config(config_path("default")).estimator
    for kind in ("ekf", "smoother"):
        configs.append(
            (
                f"{kind}, default.yaml",
                dataclasses.replace(
                    shipped, kind=kind, smoother=dataclasses.replace(shipped.smoother, lag_s=1.0)
                ),
            )
        )
    load_start = os.getloadavg()
    runs = []
    for name, config in configs:
        run = time_estimator(name, create(config), ms, truth)
        # A wrong estimator is not worth timing: it must track the truth (the EKF's paper
        # parameters and gate are looser, hence its wider bound).
        bound = 0.5 if config.kind == "ekf" else 0.15
        if not (run.rmse_m < bound and run.recoveries == 0):
            print(
                f"FAIL: {name}: RMSE {run.rmse_m:.3f} m, recoveries {run.recoveries}",
                file=sys.stderr,
            )
            return 1
        print(
            f"{name:22s} p50 {run.p50_ms:.3f} p99 {run.p99_ms:.3f} max {run.max_ms:.2f} ms; "
            f"CPU p50 {run.cpu_p50_ms:.3f} p99 {run.cpu_p99_ms:.3f} ms; "
            f"flat {run.flatness:.2f}; RSS +{run.rss_growth_mb:.1f} MiB; RMSE {run.rmse_m:.3f} m"
        )
        runs.append(run)
    load_end = os.getloadavg()

    machine: dict[str, object] = {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "load_average_start": load_start,
        "load_average_end": load_end,
    }
    command = " ".join(["python", *sys.argv])
    verdicts = budget_verdicts(runs)
    args.output.mkdir(parents=True, exist_ok=True)
    stem = "latency-scale" if args.scale else "latency"
    from cbgraph.io.json_files import write_json  # strict JSON: a missing value is null

    write_json(
        args.output / f"{stem}.json",
        {
            "command": command,
            "machine": machine,
            "budgets": BUDGETS,
            "kf_check_max_abs_diff": worst,
            "runs": [r.__dict__ for r in runs],
            "verdicts": verdicts,
        },
    )
    (args.output / f"{stem}.md").write_text(
        markdown(runs, machine, command, verdicts, worst, worst_scaled)
    )
    print(f"wrote {args.output / stem}.md and {stem}.json")
    return 0


def budget_verdicts(runs: list[Run]) -> dict[str, str]:
    out = {}
    for r in runs:
        if r.name.startswith("ekf"):
            label = f"ekf with {r.name[5:]}" if r.name.startswith("ekf, ") else r.name
            out[f"{label} p99 < 0.1 ms"] = _pass(r.p99_ms < BUDGETS["ekf_p99_ms"])
        if r.name == "smoother lag 1 s" or r.name.startswith("smoother lag 1 s, "):
            states = r.name.removeprefix("smoother lag 1 s").removeprefix(", ")
            label = "smoother" + (f" with {states}" if states else "")
            out[f"{label} p99 < 1 ms at 1 s lag"] = _pass(
                r.p99_ms < BUDGETS["smoother_p99_ms_at_1s"]
            )
        if r.name == "smoother, default.yaml":  # what ships, at a 1 s lag
            out["smoother with default.yaml p99 < 1 ms at 1 s lag"] = _pass(
                r.p99_ms < BUDGETS["smoother_p99_ms_at_1s"]
            )
        out[f"{r.name}: flatness < 1.2"] = _pass(r.flatness < BUDGETS["flatness"])
        out[f"{r.name}: RSS growth < 20 MB"] = _pass(r.rss_growth_mb < BUDGETS["memory_growth_mb"])
    return out


def _pass(ok: bool) -> str:
    return "pass" if ok else "FAIL"


def markdown(
    runs: list[Run],
    machine: dict[str, object],
    command: str,
    verdicts: dict[str, str],
    worst: float,
    worst_scaled: float | None = None,
) -> str:
    lines = [
        "# Estimator update latency",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine['platform']}, {machine['processor']}, {machine['cpu_count']} CPUs, "
        f"Python {machine['python']}; load average {_load(machine['load_average_start'])} at the "
        f"start, {_load(machine['load_average_end'])} at the end (the cores are shared).",
        "",
        f"Correctness first: the smoother equals a Kalman filter on a linear stream to {worst:.1e};"
        + (
            ""
            if worst_scaled is None
            else " with `scale.enabled` it equals a three-state EKF with its Q (every frame"
            f" teaching) to {worst_scaled:.1e};"
        )
        + " each estimator's RMSE against the simulated truth is below its bound.",
        "",
        "| estimator | frames | p50 ms | p99 ms | max ms | p99 first 1k | p99 last 1k | flatness |"
        " RSS growth MiB | RMSE m | smoothed RMSE m | CPU p50 ms | CPU p99 ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        smoothed = "" if r.smoothed_rmse_m is None else f"{r.smoothed_rmse_m:.3f}"
        lines.append(
            f"| {r.name} | {r.frames} | {r.p50_ms:.3f} | {r.p99_ms:.3f} | {r.max_ms:.2f} | "
            f"{r.p99_first_ms:.3f} | {r.p99_last_ms:.3f} | {r.flatness:.2f} | "
            f"{r.rss_growth_mb:.1f} | {r.rmse_m:.3f} | {smoothed} | {r.cpu_p50_ms:.3f} | "
            f"{r.cpu_p99_ms:.3f} |"
        )
    lines += [
        "",
        "Wall-clock columns time `update` as a caller sees it, including preemption by other "
        "processes on shared cores; the CPU columns (this thread's CPU time) do not. Budgets "
        "are judged on wall-clock p99.",
        "",
        "| budget | verdict |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v} |" for k, v in verdicts.items()]
    return "\n".join(lines) + "\n"


def _load(values: object) -> str:
    assert isinstance(values, tuple)
    return "/".join(f"{v:.1f}" for v in values if isinstance(v, float) and math.isfinite(v))


if __name__ == "__main__":
    raise SystemExit(main())
