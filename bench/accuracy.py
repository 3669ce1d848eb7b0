"""Accuracy benchmark: the paper's EKF against the fixed-lag smoother on simulated runs.

For each scenario and seed, one simulated run gives one measurement stream (the paper's
front end: mean depth along the S-H line, pinhole monocular distance, no per-frame sigmas);
every method runs on that same stream: keypoint only, depth only, each EKF variant with each
gate (paper, chi2, none), and the smoother at lags 0.5, 1 and 2 s (online output, what a
controller gets, and the smoothed output at t - lag, reported apart). One more row runs the
smoother on the default front end (median depth, per-frame sigmas) over the same raw frames.

    PYTHONPATH=. python bench/accuracy.py               # full: 6 scenarios x 5 seeds
    PYTHONPATH=. python bench/accuracy.py --quick       # 3 paper scenarios x 2 seeds, 20 s
    PYTHONPATH=. python bench/accuracy.py --seeds 3 --scenarios discrete,lateral
    PYTHONPATH=. python bench/accuracy.py --held-out    # the final tables (bench/held_out.py)

Writes bench/results/accuracy.md (accuracy-quick.md with --quick) and accuracy_<scenario>.png.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import shlex
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import get_args

import numpy as np
from numpy.typing import NDArray

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from cbgraph.config import load_config  # noqa: E402
from cbgraph.metrics import (  # noqa: E402
    RANGE_BANDS_M,
    band_label,
    consistency,
    error_by_band,
    error_stats,
    gate_stats,
    online_series,
    smoothed_series,
)
from cbgraph.paths import config_path  # noqa: E402
from cbgraph.pipeline.evaluate import run_estimator, run_estimators  # noqa: E402
from cbgraph.plots import plot_distance_and_error  # noqa: E402
from cbgraph.sim import PAPER_FRONTEND, SCENARIOS, simulate  # noqa: E402
from cbgraph.sim import families  # noqa: E402
from cbgraph.sim.evaluate import raw_series  # noqa: E402
from cbgraph.sinks.tables import TableRow, paper_table  # noqa: E402
from estimators.config import (  # noqa: E402
    DepthNoiseConfig,
    EkfVariant,
    EstimatorConfig,
    GateKind,
    KeypointDerivativeConfig,
    OnGatedDepth,
)
from estimators.noise import depth_sigma_m  # noqa: E402
from estimators.registry import capabilities, known_kinds  # noqa: E402

from bench.paper_tables import PAPER_RESULTS_CM  # noqa: E402

LAGS_S = (0.5, 1.0, 2.0)
GATES: tuple[str, ...] = get_args(GateKind)
VARIANTS: tuple[str, ...] = get_args(EkfVariant)
ON_GATED: tuple[str, ...] = get_args(OnGatedDepth)
# The baseline rule (docs/paper-mapping.md, "Which EKF the tables call paper EKF"): chosen on
# the paper's three indoor scenarios with seeds that no other table uses.
SELECTION_SEEDS: tuple[int, ...] = tuple(families.SELECTION_SEEDS)
SELECTION_SCENARIOS: tuple[str, ...] = ("discrete", "continuous", "lateral")
PAPER_EKF = "paper EKF (paper.yaml)"
HEADLINE_LAG_S = 1.0
# A depth reading is "bad" (a rejection was right) when it is off the truth by more than
# K_SIGMA times the D435i's nominal accuracy at that range (rms(Z) + 2 cm).
K_SIGMA = 3.0
NOMINAL = DepthNoiseConfig(kind="d435i")


def smoother_label(lag_s: float, output: str, frontend: str = "paper") -> str:
    fe = "" if frontend == "paper" else ", default front end"
    return f"smoother {lag_s:g} s ({output}{fe})"


@dataclass(frozen=True)
class Method:
    label: str
    config: EstimatorConfig | None = None  # None: a raw reading
    raw: str | None = None  # "keypoint" | "depth"
    frontend: str = "paper"  # "paper" | "default"
    outputs: tuple[str, ...] = ("online",)
    name: str | None = None  # the stem of each output's label (default: `label`)


def methods(paper: EstimatorConfig, default: EstimatorConfig) -> list[Method]:
    out = [
        Method("keypoint only", raw="keypoint"),
        Method("depth only", raw="depth"),
        Method(PAPER_EKF, paper),
    ]
    for variant in VARIANTS:
        for gate in GATES:
            cfg = replace(
                paper, ekf=replace(paper.ekf, variant=variant), gate=replace(paper.gate, kind=gate)
            )
            out.append(Method(f"ekf {variant} / {gate} gate", cfg))
            if gate != "none" and variant in ("constant_velocity", "keypoint_drives_prediction"):
                # Algorithm 2's "use only keypoint-based S-H" for a flagged reading (the other
                # two variants use the keypoint there anyway).
                kp = replace(cfg, ekf=replace(cfg.ekf, on_gated_depth="keypoint"))
                out.append(Method(f"ekf {variant} / {gate} gate / keypoint when flagged", kp))
    for lag in LAGS_S:
        cfg = replace(default, smoother=replace(default.smoother, lag_s=lag))
        out.append(Method(f"smoother {lag:g} s", cfg, outputs=("online", "smoothed")))
    cfg = replace(default, smoother=replace(default.smoother, lag_s=HEADLINE_LAG_S))
    out.append(
        Method(
            f"smoother {HEADLINE_LAG_S:g} s default front end",
            cfg,
            frontend="default",
            outputs=("online", "smoothed"),
            name=f"smoother {HEADLINE_LAG_S:g} s",
        )
    )
    # Any other registered estimator, with default.yaml's settings: a new one shows up in
    # the tables without this file knowing its name.
    listed = {m.config.kind for m in out if m.config is not None}
    for kind in known_kinds():
        if kind not in listed:
            smoothed = capabilities(kind).smoothed
            outputs = ("online", "smoothed") if smoothed else ("online",)
            config = replace(default, kind=kind)
            out.append(Method(f"{kind} (default.yaml)", config, outputs=outputs))
    return out


def output_label(m: Method, output: str) -> str:
    """`smoother 1 s (online)`, `smoother 1 s (smoothed, default front end)`: a method with
    several outputs names each; one with a single output is its label."""
    if len(m.outputs) == 1:
        return m.label
    fe = "" if m.frontend == "paper" else ", default front end"
    return f"{m.name or m.label} ({output}{fe})"


@dataclass
class Pool:
    """Per-frame arrays of one (scenario, method output), concatenated over seeds."""

    est: list[NDArray[np.float64]] = field(default_factory=list)
    var: list[NDArray[np.float64]] = field(default_factory=list)
    truth: list[NDArray[np.float64]] = field(default_factory=list)
    gated: list[NDArray[np.bool_]] = field(default_factory=list)
    depth: list[NDArray[np.float64]] = field(default_factory=list)
    rmse_per_seed: list[float] = field(default_factory=list)

    def add(self, est, var, truth, gated, depth) -> None:  # type: ignore[no-untyped-def]
        self.est.append(est)
        self.var.append(var)
        self.truth.append(truth)
        self.gated.append(gated)
        self.depth.append(depth)
        self.rmse_per_seed.append(error_stats(est, truth).rmse_m)

    def cat(self, name: str) -> NDArray[np.float64]:
        return np.concatenate(getattr(self, name))


# Algorithm 1's S-H derivative filter as the paper words it (a derivative beyond the
# fastest approach, no noise allowance): one more reading of the paper for the rule.
PAPER_SH_FILTER = KeypointDerivativeConfig(enabled=True, max_rate_mps=3.0, k_sigma=0.0)


def baseline_candidates(paper: EstimatorConfig) -> dict[str, EstimatorConfig]:
    """Every reading of the paper's EKF that the rule considers: variant x on_gated_depth x
    Algorithm 1's S-H derivative filter off / on, Algorithm 2's gate, everything else as
    paper.yaml. Without the filter first (a tie goes to it)."""
    out = {}
    for with_filter in (False, True):
        for variant in VARIANTS:
            for on_gated in ON_GATED:
                label = f"{variant} / {on_gated}" + (" / S-H filter" if with_filter else "")
                out[label] = replace(
                    paper,
                    ekf=replace(paper.ekf, variant=variant, on_gated_depth=on_gated),
                    gate=replace(paper.gate, kind="paper"),
                    keypoint_derivative=(
                        PAPER_SH_FILTER
                        if with_filter
                        else replace(paper.keypoint_derivative, enabled=False)
                    ),
                )
    return out


def select_baseline(max_duration_s: float | None) -> tuple[str, dict[str, list[float]], bool]:
    """The rule of docs/paper-mapping.md on the selection seeds: (the chosen candidate,
    each candidate's pooled online RMSE per selection scenario in m, whether paper.yaml is
    the chosen one)."""
    cfg = load_config(config_path("default"))
    paper = load_config(config_path("paper")).estimator
    candidates = baseline_candidates(paper)
    rmse: dict[str, list[float]] = {label: [] for label in candidates}
    for scenario in SELECTION_SCENARIOS:
        est: dict[str, list[NDArray[np.float64]]] = defaultdict(list)
        truth: list[NDArray[np.float64]] = []
        for seed in SELECTION_SEEDS:
            run = simulate(scenario, seed, cfg.sim, max_duration_s=max_duration_s)
            results = run_estimators(candidates, run.measurements(PAPER_FRONTEND))
            for label, (estimates, _) in results.items():
                est[label].append(online_series(estimates).distance_m)
            truth.append(run.truth_m)
        for label in candidates:
            rmse[label].append(
                error_stats(np.concatenate(est[label]), np.concatenate(truth)).rmse_m
            )
    # min() keeps the first of equal values: the order of EkfVariant, then skip first.
    chosen = min(candidates, key=lambda label: float(np.mean(rmse[label])))
    c = candidates[chosen]
    shipped = (
        paper.ekf.variant,
        paper.ekf.on_gated_depth,
        paper.gate.kind,
        paper.keypoint_derivative.enabled,
    ) == (c.ekf.variant, c.ekf.on_gated_depth, "paper", c.keypoint_derivative.enabled)
    return chosen, rmse, shipped


def selection_section(chosen: str, rmse: dict[str, list[float]], shipped: bool) -> list[str]:
    lines = [
        '## The baseline: which reading of the paper\'s EKF is "paper EKF"',
        "",
        "Chosen by the rule of docs/paper-mapping.md (written before these numbers): every",
        "`ekf.variant` x `ekf.on_gated_depth` x Algorithm 1's S-H derivative filter off / on",
        "(as the paper words it) with Algorithm 2's gate and paper.yaml's",
        "constants, on the paper's three indoor scenarios with the selection seeds "
        f"{', '.join(map(str, SELECTION_SEEDS))}",
        "(used by no other table); the lowest mean online RMSE wins. RMSE [cm]:",
        "",
    ]
    rows = []
    for label, values in rmse.items():
        mark = " **(chosen)**" if label == chosen else ""
        rows.append(
            [label + mark, *(f2(100 * v) for v in values), f2(100 * float(np.mean(values)))]
        )
    lines.append(table(["candidate", *SELECTION_SCENARIOS, "mean"], rows))
    lines.append("")
    if shipped:
        lines.append(f"data/configs/paper.yaml is the chosen candidate (`{chosen}`).")
    else:
        lines.append(
            f"**WARNING: data/configs/paper.yaml is not the chosen candidate (`{chosen}`); "
            "the tables' paper EKF is not the rule's baseline. Update paper.yaml.**"
        )
    lines.append("")
    return lines


def run_all(
    scenarios: list[str], seeds: list[int], max_duration_s: float | None, out_dir: Path
) -> tuple[dict, dict]:
    from tqdm import tqdm

    cfg = load_config(config_path("default"))
    paper = load_config(config_path("paper")).estimator
    default = cfg.estimator
    default_frontend = cfg.frontend
    sim_cfg = cfg.sim
    ms = methods(paper, default)
    pools: dict[tuple[str, str], Pool] = defaultdict(Pool)
    counts: dict[str, int] = defaultdict(int)
    jobs = [(s, seed) for s in scenarios for seed in seeds]
    for scenario, seed in tqdm(jobs, desc="accuracy", unit="run"):
        run = simulate(scenario, seed, sim_cfg, max_duration_s=max_duration_s)
        streams = {
            "paper": run.measurements(PAPER_FRONTEND),
            "default": run.measurements(default_frontend),
        }
        truth = run.truth_m
        counts[scenario] += run.n_frames
        plot_series: dict[str, NDArray[np.float64]] = {}
        for m in ms:
            stream = streams[m.frontend]
            raw = raw_series(stream)
            depth = raw.depth_m
            if m.raw is not None:
                values = raw.keypoint_m if m.raw == "keypoint" else raw.depth_m
                pools[(scenario, m.label)].add(
                    values, np.full_like(values, np.nan), truth, np.zeros(values.size, bool), depth
                )
                plot_series.setdefault(m.label, values)
                continue
            assert m.config is not None
            estimates, _ = run_estimator(m.config, stream)
            for output in m.outputs:
                s = (
                    online_series(estimates)
                    if output == "online"
                    else smoothed_series(estimates, run.t_ns)
                )
                label = output_label(m, output)
                pools[(scenario, label)].add(
                    s.distance_m, s.variance_m2, truth, s.depth_gated, depth
                )
                if label in (
                    PAPER_EKF,
                    smoother_label(HEADLINE_LAG_S, "online"),
                    smoother_label(HEADLINE_LAG_S, "smoothed"),
                ):
                    plot_series[label] = s.distance_m
        if seed == seeds[0]:
            plot_distance_and_error(
                out_dir / f"accuracy_{scenario}.png",
                run.trajectory.t_s,
                truth,
                plot_series,
                title=f"{scenario}, seed {seed} (person S-H {run.person.sh_length_m:.3f} m)",
            )
    return pools, counts


def f2(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.2f}"


def table(header: list[str], rows: list[list[str]]) -> str:
    out = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|",
    ]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def report(
    pools: dict,
    counts: dict,
    scenarios: list[str],
    seeds: list[int],
    argv: list[str],
    elapsed_s: float,
    selection: list[str] | None = None,
) -> str:
    labels = list(dict.fromkeys(label for (_, label) in pools))
    # Other registered estimators (`methods`: "<kind> (default.yaml)").
    others = [label for label in labels if "(default.yaml)" in label]
    on1 = smoother_label(HEADLINE_LAG_S, "online")
    sm1 = smoother_label(HEADLINE_LAG_S, "smoothed")

    def stats(scenario: str, label: str):  # type: ignore[no-untyped-def]
        p = pools[(scenario, label)]
        return error_stats(p.cat("est"), p.cat("truth"))

    lines = [
        "# Accuracy: the paper's EKF against the fixed-lag smoother (simulation)",
        "",
        f"Command: `{' '.join(shlex.quote(a) for a in argv)}`  ",
        f"Date: {dt.datetime.now().strftime('%Y-%m-%d %H:%M')}; {len(seeds)} seeds ({', '.join(map(str, seeds))}); "
        f"{sum(counts.values())} frames at 30 Hz; {elapsed_s:.0f} s on this machine.",
        "",
        "Every method runs on the same simulated measurement stream per run (the paper's front end:",
        "mean depth along the S-H line, pinhole monocular distance with L = 0.50 m, no per-frame",
        "sigmas). Errors are pooled over all frames of all seeds; a method's frames without a",
        "value (no reading, not initialised) are left out and the coverage says how many remain.",
        "`paper EKF` is data/configs/paper.yaml; the smoother is data/configs/default.yaml with",
        "the lag changed. *Online* is the estimate at frame k (what a controller gets);",
        "*smoothed* is the smoother's estimate of frame k - lag, available lag seconds later.",
        "See docs/simulation.md for the models.",
        "",
        *(selection or []),
        "## Headline: RMSE [cm]",
        "",
    ]
    # The strongest EKF reading, chosen once over every scenario (mean of per-scenario RMSE),
    # so that the smoother is also measured against the best the paper's filter can do.
    ekf_labels = [label for label in labels if label.startswith("ekf ")]
    best_ekf = min(
        ekf_labels, key=lambda lab: float(np.mean([stats(s, lab).rmse_m for s in scenarios]))
    )
    rows = []
    for s in scenarios:
        p_ekf = pools[(s, PAPER_EKF)]
        p_sm = pools[(s, on1)]
        ratio = stats(s, on1).rmse_m / stats(s, PAPER_EKF).rmse_m
        per_seed = np.array(p_sm.rmse_per_seed) / np.array(p_ekf.rmse_per_seed)
        rows.append(
            [
                s,
                f2(100 * stats(s, "keypoint only").rmse_m),
                f2(100 * stats(s, "depth only").rmse_m),
                f2(100 * stats(s, PAPER_EKF).rmse_m),
                f2(100 * stats(s, best_ekf).rmse_m),
                f2(100 * stats(s, on1).rmse_m),
                f"{ratio:.2f} ({per_seed.min():.2f}-{per_seed.max():.2f})",
                f"{stats(s, on1).rmse_m / stats(s, best_ekf).rmse_m:.2f}",
                f2(100 * stats(s, sm1).rmse_m),
            ]
        )
    lines.append(
        table(
            [
                "scenario",
                "keypoint only",
                "depth only",
                "paper EKF",
                "best EKF",
                f"smoother {HEADLINE_LAG_S:g} s online",
                "ratio smoother / paper EKF (per-seed range)",
                "ratio smoother / best EKF",
                f"smoother {HEADLINE_LAG_S:g} s smoothed",
            ],
            rows,
        )
    )
    lines += [
        "",
        f"`paper EKF`: paper.yaml as shipped ({PAPER_EKF}). `best EKF`: `{best_ekf}`, the EKF",
        "variant and gate with the lowest mean RMSE over these scenarios (paper noise constants).",
    ]
    beaten = [s for s in scenarios if stats(s, on1).rmse_m < stats(s, PAPER_EKF).rmse_m]
    lines += [
        "",
        f"The online smoother beats the paper's EKF on RMSE in {len(beaten)} of {len(scenarios)} scenarios"
        + (
            "."
            if len(beaten) == len(scenarios)
            else f" (not in: {', '.join(s for s in scenarios if s not in beaten)}; see docs/simulation.md, Results)."
        ),
        "",
    ]

    lines += ["## The paper's table per scenario", ""]
    for s in scenarios:
        lines += [f"### {s}", ""]
        show = (
            ["keypoint only", "depth only", PAPER_EKF]
            + [smoother_label(lag, o) for o in ("online", "smoothed") for lag in LAGS_S]
            + [smoother_label(HEADLINE_LAG_S, o, "default") for o in ("online", "smoothed")]
            + others
        )
        lines.append(paper_table([TableRow.of(label, stats(s, label)) for label in show]))
        if s in PAPER_RESULTS_CM:
            ref = PAPER_RESULTS_CM[s]
            lines += [
                "",
                "The paper reports (cm, |mean| / RMSE / std): "
                + "; ".join(f"{k} {v[0]:.2f} / {v[1]:.2f} / {v[2]:.2f}" for k, v in ref.items())
                + ".",
            ]
        lines.append("")

    lines += [
        "## Online against smoothed on the same frames: RMSE [cm]",
        "",
        "The smoothed output has no value for the last lag seconds of a run (and skips a few",
        "frames where the window's oldest stamp moves by two frames), so the tables above pool",
        "different frames. Here every column uses only the frames that have a smoothed value",
        "for every lag.",
        "",
    ]
    lag_rows = []
    for s in scenarios:
        sm = {lag: pools[(s, smoother_label(lag, "smoothed"))].cat("est") for lag in LAGS_S}
        common = np.logical_and.reduce([np.isfinite(v) for v in sm.values()])
        tru = pools[(s, on1)].cat("truth")[common]
        cells = [
            s,
            str(int(common.sum())),
            f2(100 * error_stats(pools[(s, PAPER_EKF)].cat("est")[common], tru).rmse_m),
            f2(100 * error_stats(pools[(s, on1)].cat("est")[common], tru).rmse_m),
        ]
        cells += [f2(100 * error_stats(sm[lag][common], tru).rmse_m) for lag in LAGS_S]
        lag_rows.append(cells)
    lines.append(
        table(
            ["scenario", "frames", "paper EKF", "smoother online"]
            + [f"smoothed, lag {lag:g} s" for lag in LAGS_S],
            lag_rows,
        )
    )
    lines.append("")

    lines += [
        "## Which reading of the paper's EKF reproduces its claims",
        "",
        "The paper's tables show the fused distance beating both the keypoint and the depth",
        "distance on RMSE in the discrete and lateral scenarios (and on |mean error| in all",
        "three). A cell is `yes` when the EKF's RMSE (|mean|) is below both baselines' here.",
        "",
    ]
    indoor = [s for s in ("discrete", "continuous", "lateral") if s in scenarios]
    claim_rows = []
    reproduces = []
    for label in ekf_labels:
        cells = [label]
        ok_all = True
        for s in indoor:
            e = stats(s, label)
            k, d = stats(s, "keypoint only"), stats(s, "depth only")
            rmse_ok = e.rmse_m < min(k.rmse_m, d.rmse_m)
            mean_ok = e.abs_mean_m < min(k.abs_mean_m, d.abs_mean_m)
            cells.append(f"{'yes' if rmse_ok else 'no'} ({'yes' if mean_ok else 'no'})")
            if s in ("discrete", "lateral"):
                ok_all = ok_all and rmse_ok
        claim_rows.append(cells)
        if ok_all and indoor:
            reproduces.append(label)
    if indoor:
        lines.append(table(["method"] + [f"{s}: RMSE (abs mean)" for s in indoor], claim_rows))
        lines += [
            "",
            "Readings that reproduce the RMSE claim in discrete and lateral: "
            + (", ".join(f"`{r}`" for r in reproduces) if reproduces else "none")
            + ".",
            "",
        ]

    lines += [
        "## Every EKF variant with every gate: RMSE [cm] (coverage 100% once initialised)",
        "",
    ]
    lines.append(
        table(
            ["method"] + scenarios,
            [
                [label] + [f2(100 * stats(s, label).rmse_m) for s in scenarios]
                for label in ekf_labels
            ],
        )
    )
    lines.append("")

    lines += ["## RMSE by range band [cm], all scenarios pooled (frames in band)", ""]
    key = [
        "keypoint only",
        "depth only",
        PAPER_EKF,
        on1,
        sm1,
        smoother_label(HEADLINE_LAG_S, "online", "default"),
    ]
    band_rows = []
    for label in key:
        est = np.concatenate([pools[(s, label)].cat("est") for s in scenarios])
        tru = np.concatenate([pools[(s, label)].cat("truth") for s in scenarios])
        by = error_by_band(est, tru)
        band_rows.append(
            [label]
            + [
                f"{f2(100 * by[band_label(b)].rmse_m)} ({by[band_label(b)].n})"
                for b in RANGE_BANDS_M
            ]
        )
    lines.append(table(["method"] + [band_label(b) for b in RANGE_BANDS_M], band_rows))
    lines.append("")

    lines += [
        "## Consistency of the reported variance, all scenarios pooled",
        "",
        "NEES = mean(err^2 / variance): 1 when the variance is right, above 1 when it is",
        "overconfident. A Gaussian puts 68.3% within 1 sigma and 95.4% within 2 sigma.",
        "",
    ]
    cons_rows = []
    for label in (
        [PAPER_EKF]
        + [x for x in labels if x.startswith("ekf ") and "chi2" in x]
        + [smoother_label(lag, o) for o in ("online", "smoothed") for lag in LAGS_S]
        + [smoother_label(HEADLINE_LAG_S, o, "default") for o in ("online", "smoothed")]
        + others
    ):
        est = np.concatenate([pools[(s, label)].cat("est") for s in scenarios])
        var = np.concatenate([pools[(s, label)].cat("var") for s in scenarios])
        tru = np.concatenate([pools[(s, label)].cat("truth") for s in scenarios])
        c = consistency(est, var, tru)
        cons_rows.append(
            [label, f2(c.nees), f"{100 * c.within_1sigma:.1f}%", f"{100 * c.within_2sigma:.1f}%"]
        )
    lines.append(table(["method", "NEES", "within 1 sigma", "within 2 sigma"], cons_rows))
    lines.append("")

    lines += [
        "## Gates: how often they rejected a depth reading, and how often rightly",
        "",
        f"A rejection is right when the reading was off the truth by more than {K_SIGMA:g} x the D435i's",
        "nominal accuracy at that range (rms(Z) + 2 cm). Rejected = share of readings rejected;",
        "precision = share of rejections that were right; recall = share of bad readings rejected.",
        "",
    ]
    gate_rows = []
    gate_labels = [
        x
        for x in labels
        if x.startswith("ekf constant_velocity") or x.startswith("ekf keypoint_replaces")
    ] + [on1, smoother_label(HEADLINE_LAG_S, "online", "default")]
    for label in gate_labels:
        if label.endswith("none gate"):
            continue
        cells = [label]
        for s in scenarios:
            p = pools[(s, label)]
            tru = p.cat("truth")
            g = gate_stats(
                p.cat("depth"), tru, np.concatenate(p.gated), depth_sigma_m_array(tru), K_SIGMA
            )
            cells.append(
                f"{100 * g.rejection_rate:.0f}% / {f2(100 * g.precision) if g.rejected else 'n/a'}% / {f2(100 * g.recall) if g.bad else 'n/a'}%"
            )
        gate_rows.append(cells)
    lines.append(table(["method (rejected / precision / recall)"] + scenarios, gate_rows))
    lines.append("")
    bad_rows = []
    for s in scenarios:
        p = pools[(s, "depth only")]
        tru = p.cat("truth")
        g = gate_stats(
            p.cat("depth"), tru, np.zeros(tru.size, bool), depth_sigma_m_array(tru), K_SIGMA
        )
        bad_rows.append([s, str(g.readings), f"{100 * g.bad / max(g.readings, 1):.1f}%"])
    lines += [
        "Bad readings in the stream (the most any gate could rightly reject):",
        "",
        table(["scenario", "depth readings", f"off by > {K_SIGMA:g} sigma"], bad_rows),
        "",
    ]
    lines += ["## Plots", ""] + [
        f"- `accuracy_{s}.png`: seed {seeds[0]}, distance and error against time" for s in scenarios
    ]
    lines += [
        "",
        "What these numbers mean, and where the smoother falls short: docs/simulation.md, Results.",
    ]
    return "\n".join(lines) + "\n"


def depth_sigma_m_array(truth_m: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([depth_sigma_m(NOMINAL, float(z), None) for z in truth_m])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--seeds", type=int, default=None, help="seeds 0..N-1 (default 5; 2 with --quick)"
    )
    parser.add_argument(
        "--scenarios",
        default=None,
        help=f"comma-separated, from {', '.join(SCENARIOS)} (default all; the paper's three with --quick)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="short runs (20 s), 2 seeds, the paper's scenarios"
    )
    parser.add_argument(
        "--output", type=Path, default=REPO / "bench" / "results", help="results folder"
    )
    parser.add_argument(
        "--held-out",
        action="store_true",
        help="the final tables instead: held-back seeds x every overshoot family (bench/held_out.py)",
    )
    args = parser.parse_args(argv)
    if args.held_out:
        from bench import held_out

        forward = ["--output", str(args.output)]
        forward += ["--quick"] if args.quick else []
        forward += ["--scenarios", args.scenarios] if args.scenarios else []
        return held_out.main(forward)
    seeds = list(range(args.seeds if args.seeds is not None else (2 if args.quick else 5)))
    if args.scenarios:
        scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    else:
        scenarios = ["discrete", "continuous", "lateral"] if args.quick else list(SCENARIOS)
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown:
        parser.error(f"unknown scenario {unknown[0]!r}; known scenarios: {', '.join(SCENARIOS)}")
    if not seeds:
        parser.error("--seeds must be at least 1")
    kept = [seed for seed in seeds if families.seed_use(seed) != "development"]
    if kept:
        parser.error(
            f"seed {kept[0]} is kept for {families.seed_use(kept[0])} (cbgraph.sim.families)"
        )
    args.output.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    chosen, selection_rmse, shipped = select_baseline(20.0 if args.quick else None)
    if not shipped:
        print(f"WARNING: paper.yaml is not the rule's baseline ({chosen})", file=sys.stderr)
    pools, counts = run_all(scenarios, seeds, 20.0 if args.quick else None, args.output)
    text = report(
        pools,
        counts,
        scenarios,
        seeds,
        ["python", "bench/accuracy.py", *(sys.argv[1:] if argv is None else argv)],
        time.perf_counter() - start,
        selection_section(chosen, selection_rmse, shipped),
    )
    name = "accuracy-quick.md" if args.quick else "accuracy.md"
    (args.output / name).write_text(text, encoding="utf-8")
    print(text.split("## The paper's table")[0])
    print(f"wrote {args.output / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
