"""What a change costs in update time: this tree's estimators against another revision's, on
one host in one run, as ratios (the host is shared and its speed drifts by tens of per cent
between runs, so milliseconds from different runs cannot be compared).

    PYTHONPATH=. python bench/latency_compare.py --base fa7d79e
    PYTHONPATH=. python bench/latency_compare.py --base HEAD~1 --frames 4000 --rounds 6

A git worktree of `--base` is made in a temporary folder. Rounds alternate between the two
trees; each round runs one child Python process per tree that times `update` for every
configuration over the same stream (`bench/latency.py`'s `simulate`, from that tree), so both
trees see the same host conditions in turn. Per configuration: the median over rounds of
each tree's p50 and p99, and the ratio this tree / base. Writes
bench/results/latency-compare.md.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "bench" / "results"

# name -> the EstimatorConfig expression (evaluated in the child, with its own tree's classes).
CONFIGS = {
    "ekf": "EstimatorConfig(kind='ekf')",
    "ekf, scale": (
        "EstimatorConfig(kind='ekf', ekf=EkfConfig(variant='keypoint_measurement'), "
        "scale=ScaleConfig(enabled=True))"
    ),
    "smoother lag 1 s": "EstimatorConfig(kind='smoother', smoother=SmootherConfig(lag_s=1.0))",
    "smoother lag 1 s, scale": (
        "EstimatorConfig(kind='smoother', smoother=SmootherConfig(lag_s=1.0), "
        "scale=ScaleConfig(enabled=True))"
    ),
    # What ships: that tree's own default.yaml estimator section (the smoother's at a 1 s lag).
    "ekf, default.yaml": "replace(SHIPPED, kind='ekf')",
    "smoother, default.yaml": (
        "replace(SHIPPED, kind='smoother', smoother=replace(SHIPPED.smoother, lag_s=1.0))"
    ),
}

CHILD = """
import json, sys, time
sys.path.insert(0, {root!r})
from bench.latency import simulate
from estimators.config import EkfConfig, EstimatorConfig, ScaleConfig, SmootherConfig
from estimators.registry import create
from dataclasses import replace
from cbgraph.config import load_config
from cbgraph.paths import config_path
SHIPPED = load_config(config_path("default")).estimator
ms, _ = simulate({frames}, 0)
out = {{}}
for name, expr in {configs!r}.items():
    estimator = create(eval(expr))
    times = []
    for m in ms:
        t0 = time.perf_counter()
        estimator.update(m)
        times.append(time.perf_counter() - t0)
    times.sort()
    out[name] = (1e3 * times[len(times) // 2], 1e3 * times[int(len(times) * 0.99)])
print(json.dumps(out))
"""


def time_tree(root: Path, frames: int) -> dict[str, tuple[float, float]]:
    """(p50, p99) in ms per configuration, from a child process on `root`'s code."""
    code = CHILD.format(root=str(root), frames=frames, configs=CONFIGS)
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True
    )
    result: dict[str, tuple[float, float]] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the git revision to compare against")
    parser.add_argument("--frames", type=int, default=4000)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.frames < 100 or args.rounds < 1:
        parser.error("--frames must be at least 100 and --rounds at least 1")
    base_rev = subprocess.run(
        ["git", "rev-parse", "--short", args.base],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    head_rev = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True
    ).stdout.strip()
    samples: dict[str, dict[str, list[tuple[float, float]]]] = {"base": {}, "this": {}}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "-q", str(base), base_rev],
            cwd=REPO,
            check=True,
        )
        try:
            for k in range(args.rounds):
                # Alternate which tree goes first, so neither always gets the warmer host.
                order = [("base", base), ("this", REPO)]
                for label, root in order if k % 2 == 0 else order[::-1]:
                    for name, pair in time_tree(root, args.frames).items():
                        samples[label].setdefault(name, []).append(pair)
                print(f"round {k + 1}/{args.rounds} done", flush=True)
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(base)], cwd=REPO, check=False
            )
    lines = [
        f"# Update time: this tree ({head_rev}, working tree) against {base_rev}",
        "",
        f"Command: `python {' '.join(['bench/latency_compare.py', *sys.argv[1:]])}`  ",
        f"Date: {dt.datetime.now():%Y-%m-%d %H:%M}; {args.rounds} interleaved rounds of "
        f"{args.frames} frames at 30 Hz (bench/latency.py's stream), one child process per "
        "tree and round; the median over rounds of each round's p50 and p99.  ",
        f"Python {platform.python_version()}, gtsam {importlib.metadata.version('gtsam')}, "
        f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f} at the end.",
        "",
        "| configuration | base p50 (ms) | this p50 (ms) | p50 ratio | base p99 (ms) | "
        "this p99 (ms) | p99 ratio |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name in CONFIGS:
        if name not in samples["base"] or name not in samples["this"]:
            continue
        b50 = statistics.median(p for p, _ in samples["base"][name])
        t50 = statistics.median(p for p, _ in samples["this"][name])
        b99 = statistics.median(p for _, p in samples["base"][name])
        t99 = statistics.median(p for _, p in samples["this"][name])
        lines.append(
            f"| {name} | {b50:.3f} | {t50:.3f} | {t50 / b50:.2f} | {b99:.3f} | {t99:.3f} "
            f"| {t99 / b99:.2f} |"
        )
    text = "\n".join(lines) + "\n"
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "latency-compare.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
