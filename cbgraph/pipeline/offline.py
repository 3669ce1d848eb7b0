"""The whole pipeline over a recording: bag -> front end -> estimator(s) -> sinks.

One front-end pass feeds every requested estimator the same `Measurement` stream, so
`cbgraph demo` (`cbgraph.cli.demo.run_sample_demo`) compares the EKF and the smoother on
the same frames. Outputs go to one
directory and are written frame by frame (CSV rows flushed, the bags closed in a
`finally`), so a run that fails half-way leaves valid outputs of the frames so far, and a
`summary.json` that says it did not complete and why.

Outputs (`RunOutputs` names them): `measurements.csv`, `estimates_<kind>.csv` (the formats
of `cbgraph estimate`), `frames.csv` (per-frame ground truth, S-H line and reasons),
`bag_<kind>/` (ROS 2 bag of the estimates, see `cbgraph.sinks.bag_writer`), and where
ground truth is present `table.md` / `table.csv` (the paper's table) and `plot.png`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from itertools import islice
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from cbgraph.errors import InputError, interrupts_held
from cbgraph.io.csv_files import float_cell
from cbgraph.io.json_files import write_json
from cbgraph.sinks.tables import TableRow, paper_table, write_table_csv
from estimators.records import STATUSES, Estimate, Measurement
from estimators.registry import capabilities

if TYPE_CHECKING:
    from cbgraph.pipeline.config import RunSections
    from cbgraph.pipeline.loop import FrontEnd
    from cbgraph.pipeline.records import LoopOutput
    from estimators.base import Estimator
    from estimators.config import EstimatorConfig

__all__ = ["RunOutputs", "RunResult", "run_offline"]


@dataclass(frozen=True)
class RunOutputs:
    """The files of one run, under `directory`."""

    directory: Path
    kinds: tuple[str, ...]

    @property
    def measurements_csv(self) -> Path:
        return self.directory / "measurements.csv"

    def estimates_csv(self, kind: str) -> Path:
        return self.directory / f"estimates_{kind}.csv"

    def bag(self, kind: str) -> Path:
        return self.directory / f"bag_{kind}"

    @property
    def frames_csv(self) -> Path:
        return self.directory / "frames.csv"

    @property
    def summary_json(self) -> Path:
        return self.directory / "summary.json"

    @property
    def table_md(self) -> Path:
        return self.directory / "table.md"

    @property
    def table_csv(self) -> Path:
        return self.directory / "table.csv"

    @property
    def plot_png(self) -> Path:
        return self.directory / "plot.png"


@dataclass
class RunResult:
    """What a run did: counts, warnings, the table (empty without ground truth), outputs."""

    outputs: RunOutputs
    counts: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    table: list[TableRow] = field(default_factory=list)
    completed: bool = False
    error: str | None = None
    seconds: float = 0.0

    def summary(self) -> dict[str, Any]:
        return {
            "completed": self.completed,
            "error": self.error,
            "seconds": round(self.seconds, 3),
            "estimators": list(self.outputs.kinds),
            "counts": self.counts,
            "warnings": self.warnings,
            "table_cm": [asdict(r) for r in self.table],
        }

    def table_markdown(self) -> str:
        return paper_table(self.table)


_FRAME_COLUMNS = (
    "t_ns",
    "ground_truth_m",
    "sh_px",
    "shoulder_x_px",
    "shoulder_y_px",
    "hip_x_px",
    "hip_y_px",
    "depth_valid_count",
    "track_id",
    "keypoint_reason",
    "depth_reason",
    "identity",
)


class _Outputs:
    """The open writers of a run; `close` finishes every file even after an error."""

    def __init__(
        self,
        outputs: RunOutputs,
        kinds: Sequence[str],
        ground_truth: Any,
        *,
        bag_storage: str,
        with_ego: bool = False,
    ) -> None:
        from cbgraph.io.csv_files import EstimateCsvWriter, MeasurementCsvWriter
        from cbgraph.sinks.bag_writer import EstimateBagWriter

        self.ground_truth = ground_truth
        self.records: list[tuple[int, float | None, Measurement]] = []  # (t_ns, gt, m)
        self.estimates_by_kind: dict[str, list[Estimate]] = {k: [] for k in kinds}
        self.corrupt: list[str] = []
        self.handles: list[IO[str]] = []
        self.bags: dict[str, EstimateBagWriter] = {}
        self.estimates: dict[str, EstimateCsvWriter] = {}
        try:
            self.measurements = MeasurementCsvWriter(
                self._open(outputs.measurements_csv), with_ego=with_ego
            )
            frames = self._open(outputs.frames_csv)
            self.frames = csv.writer(frames, lineterminator="\n")
            self.frames.writerow(_FRAME_COLUMNS)
            self._frames_handle = frames
            for kind in kinds:
                self.estimates[kind] = EstimateCsvWriter(
                    self._open(outputs.estimates_csv(kind)), smoothed=capabilities(kind).smoothed
                )
                self.bags[kind] = EstimateBagWriter(outputs.bag(kind), storage=bag_storage)  # type: ignore[arg-type]
        except BaseException:
            self.close()
            raise

    def _open(self, path: Path) -> IO[str]:
        # Kept open for the whole run (closed in `close`), so no context manager here.
        handle = open(  # noqa: SIM115
            path, "w", newline="", encoding="utf-8"
        )
        self.handles.append(handle)
        return handle

    def output(self, out: LoopOutput) -> None:
        """One frame's rows in every file (a sink of the frame loop), whole: a SIGTERM
        waits until they are written (`interrupts_held`), so that frames.csv, the estimate
        files and the summary's count agree."""
        if out.frame_t_ns is None or out.measurement is None:
            return  # no frame (a lockstep feed never waits); nothing to write
        with interrupts_held():
            self._write(out)

    def _write(self, out: LoopOutput) -> None:
        assert out.frame_t_ns is not None and out.measurement is not None
        t_ns, m, report = out.frame_t_ns, out.measurement, out.report
        if out.reason == "corrupt_frame":
            self.corrupt.append(f"frame {t_ns} ns: {out.message}")
        gt = self.ground_truth.lookup(t_ns).distance_m if self.ground_truth is not None else None
        line = report.analysis.line if report is not None and report.analysis is not None else None
        sh_line_px = None if line is None else (line.shoulder_xy_px, line.hip_xy_px)
        self.measurements.write(m)
        # Why a reading is missing: the front end's reason, or the frame's fault.
        keypoint_reason = out.reason if report is None else report.keypoint_reason or ""
        depth_reason = out.reason if report is None else report.depth_reason or ""
        self.frames.writerow(
            [
                str(t_ns),
                float_cell(gt),
                float_cell(m.sh_px),
                *(
                    ("", "", "", "")
                    if line is None
                    else (
                        float_cell(line.shoulder_xy_px[0]),
                        float_cell(line.shoulder_xy_px[1]),
                        float_cell(line.hip_xy_px[0]),
                        float_cell(line.hip_xy_px[1]),
                    )
                ),
                str(m.depth_valid_count),
                "" if m.track_id is None else str(m.track_id),
                keypoint_reason,
                depth_reason,
                out.identity,
            ]
        )
        self._frames_handle.flush()
        for kind, e in out.answers().items():
            self.estimates[kind].write(e)
            self.bags[kind].write(m, e, sh_line_px=sh_line_px, ground_truth_m=gt)
            self.estimates_by_kind[kind].append(e)
        self.records.append((t_ns, gt, m))

    def close(self) -> None:
        for bag in self.bags.values():
            bag.close()
        for handle in self.handles:
            handle.close()


def _prepare_directory(directory: Path, kinds: Sequence[str]) -> RunOutputs:
    outputs = RunOutputs(Path(directory), tuple(kinds))
    directory.mkdir(parents=True, exist_ok=True)
    existing = [outputs.bag(k) for k in kinds if outputs.bag(k).exists()]
    if existing:
        raise InputError(
            f"{directory}: output bag {existing[0]} exists already; choose an empty output "
            "directory (rosbags never overwrites a bag)"
        )
    return outputs


def run_offline(
    config: RunSections,
    input_path: Path | str,
    output_dir: Path | str,
    *,
    kinds: Sequence[str] | None = None,
    ground_truth_csv: Path | str | None = None,
    max_frames: int | None = None,
    progress: bool = True,
    bag_storage: str = "mcap",
    front_end: FrontEnd | None = None,
    estimator_configs: Mapping[str, EstimatorConfig] | None = None,
    strict: bool = False,
) -> RunResult:
    """Run the bag `input_path` through the frame loop (lockstep: every frame, in order),
    writing into `output_dir`.

    Args:
        config: a `cbgraph.config.Config` (the sections of `RunSections`).
        kinds: estimators to run (default: `config.estimator.kind`); all see the same
            measurements.
        ground_truth_csv: a `t_ns,distance_m` file (else `config.source.ground_truth`).
        max_frames: stop after this many paired frames (quick demos).
        front_end: the loop's front end (default: `CameraFrontEnd`, the configured network
            and weights).
        estimator_configs: an `EstimatorConfig` per kind that should not use
            `config.estimator` (the demo runs the EKF with the paper's settings).
        strict: stop at the first frame fault. By default the loop's fault policy applies
            (`FrameLoop`): an undecodable frame is counted (`corrupt_frames`, its stamp and
            error in the warnings), the estimators see it as a frame without readings, and
            the run goes on.

    Raises:
        InputError (and subclasses): a bag that cannot be read, a missing topic, a stream
            whose encoding or sizes cannot be read at all; the outputs of the frames before
            the error are complete and `summary.json` records the error.
    """
    from dataclasses import replace

    from cbgraph.clock import MonotonicClock
    from cbgraph.pipeline.frontends import CameraFrontEnd
    from cbgraph.pipeline.loop import FrameLoop
    from cbgraph.sources.bag import BagSource
    from cbgraph.sources.feed import LockstepFeed
    from estimators.registry import create

    started = time.monotonic()
    kinds = tuple(kinds) if kinds else (config.estimator.kind,)
    outputs = _prepare_directory(Path(output_dir), kinds)
    result = RunResult(outputs)
    gt_cfg = config.source.ground_truth
    if ground_truth_csv is not None:
        gt_cfg = replace(gt_cfg, csv=Path(ground_truth_csv))

    # Lazy frames decode on access, so that one undecodable frame can be counted and skipped.
    source = BagSource(input_path, config.source, lazy=not strict)
    writers: _Outputs | None = None
    loop: FrameLoop | None = None
    front = front_end if front_end is not None else CameraFrontEnd(config)
    ground_truth = None
    estimators: dict[str, Estimator] = {}
    try:
        ground_truth = source.ground_truth(gt_cfg)
        own = estimator_configs or {}
        estimators = {k: create(own.get(k, config.estimator), k) for k in kinds}
        writers = _Outputs(
            outputs, kinds, ground_truth, bag_storage=bag_storage, with_ego=source.ego is not None
        )
        total = source.message_count(source.color_topic)
        frames: Iterable[Any] = source
        if max_frames is not None:
            total = min(total, max_frames)
            frames = islice(source, max_frames)
        bar = _progress(total, progress)
        clock = MonotonicClock()
        loop = FrameLoop(
            LockstepFeed(frames, clock),
            front,
            estimators,
            config=config.online,
            clock=clock,
            sinks=[writers.output, lambda _: bar.update(1)],
            strict=strict,
        )
        try:
            loop.run()
        finally:
            bar.close()
        result.completed = True
    except BaseException as exc:
        result.error = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        if writers is not None:
            writers.close()
        source.close()
        records = writers.records if writers is not None else []
        estimates = writers.estimates_by_kind if writers is not None else {k: [] for k in kinds}
        faults = loop.telemetry.counters() if loop is not None else {}
        result.counts = _counts(
            source,
            len(records),
            getattr(front, "counters", None),
            ground_truth,
            estimates,
            max_frames,
        )
        corrupt = writers.corrupt if writers is not None else []
        result.counts["corrupt_frames"] = len(corrupt)
        result.counts["stream_restarts"] = faults.get("stamp_resets", 0)
        for fault in ("network_error", "frontend_error", "estimator_error", "intrinsics_changes"):
            if faults.get(fault):
                result.counts[fault] = faults[fault]
        result.warnings += source.notes
        result.counts["estimator_stats"] = {
            kind: dataclasses.asdict(est.stats) for kind, est in estimators.items()
        }
        result.warnings += [f"corrupt frame skipped: {c}" for c in corrupt[:20]]
        if len(corrupt) > 20:
            result.warnings.append(f"... and {len(corrupt) - 20} more corrupt frames")
        if loop is not None:
            result.warnings += [
                f"{fault}: {message}"
                for fault, message in loop.last_errors.items()
                if fault not in ("corrupt_frame", "not_initialized", "no_reading")
            ]
        if ground_truth is not None:
            result.warnings += ground_truth.warnings()
        result.warnings += list(getattr(front, "notes", []))
        identity = getattr(front, "identity_summary", None)
        if identity is not None:
            result.counts["identity"] = identity
        if ground_truth is not None and records:
            try:
                result.table = _table(records, estimates)
                _write_table(outputs, result.table)
                _plot(outputs, records, estimates)
            except Exception as exc:  # a failed plot must not hide the run
                result.warnings.append(f"table/plot not written: {type(exc).__name__}: {exc}")
        result.seconds = time.monotonic() - started
        write_json(outputs.summary_json, result.summary())
    return result


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc="cbgraph run", leave=False)


def _counts(
    source: Any,
    processed: int,
    counters: Any,
    ground_truth: Any,
    estimates: dict[str, list[Any]],
    max_frames: int | None,
) -> dict[str, Any]:
    s = source.stats
    out: dict[str, Any] = {
        "frames_read": s.color_messages,
        "depth_messages": s.depth_messages,
        "processed": processed,
        "unpaired_color": s.unpaired_color,
        "unpaired_depth": s.unpaired_depth,
        "out_of_order_color": s.out_of_order_color,
        "out_of_order_depth": s.out_of_order_depth,
        "not_processed_max_frames": max(0, s.paired - processed) if max_frames is not None else 0,
        "topics": source.topics,
    }
    if s.registered:
        out["depth_registered"] = s.registered
    if source.ego is not None:
        out["ego"] = source.ego.stats.as_dict()
    if counters is not None:
        out.update(
            without_person=counters.no_person,
            no_sh_line=counters.no_line,
            keypoint_missing=counters.keypoint_missing,
            depth_missing=counters.depth_missing,
        )
    if ground_truth is not None:
        out["with_ground_truth"] = ground_truth.found
        out["no_ground_truth"] = sum(ground_truth.missing.values())
        out["ground_truth"] = ground_truth.report()
    else:
        out["no_ground_truth"] = processed
    out["estimators"] = {
        kind: {
            "estimates": len(es),
            "initialized": sum(1 for e in es if e.initialized),
            "depth_used": sum(1 for e in es if e.depth_used),
            "depth_gated": sum(1 for e in es if e.depth_gated),
            "keypoint_used": sum(1 for e in es if e.keypoint_used),
            **{status: sum(1 for e in es if e.status == status) for status in STATUSES},
        }
        for kind, es in estimates.items()
    }
    return out


def _table(
    records: list[tuple[int, float | None, Any]], estimates: dict[str, list[Any]]
) -> list[TableRow]:
    from cbgraph.metrics import error_stats, online_series, smoothed_series

    truth = np.array([math.nan if g is None else g for _, g, _ in records])
    t_ns = np.array([t for t, _, _ in records], dtype=np.int64)
    n = len(records)

    def row(name: str, values: Any) -> TableRow:
        return TableRow.of(name, error_stats(values, truth))

    kp = np.array([m.keypoint_m if m.has_keypoint else math.nan for _, _, m in records])
    dp = np.array([m.depth_m if m.has_depth else math.nan for _, _, m in records])
    rows = [row("keypoint (monocular)", kp), row("depth (S-H line)", dp)]
    for kind, es in estimates.items():
        rows.append(row(f"{kind} (online)", online_series(es[:n]).distance_m))
        if capabilities(kind).smoothed:
            rows.append(
                row(f"{kind} (smoothed, fixed lag)", smoothed_series(es[:n], t_ns).distance_m)
            )
    return rows


def _write_table(outputs: RunOutputs, rows: list[TableRow]) -> None:
    outputs.table_md.write_text(paper_table(rows) + "\n", encoding="utf-8")
    write_table_csv(outputs.table_csv, rows)


def _plot(
    outputs: RunOutputs,
    records: list[tuple[int, float | None, Any]],
    estimates: dict[str, list[Any]],
) -> None:
    from cbgraph.metrics import online_series, smoothed_series
    from cbgraph.plots import plot_distance_and_error

    t_ns = np.array([t for t, _, _ in records], dtype=np.int64)
    n = len(records)
    truth = np.array([math.nan if g is None else g for _, g, _ in records])
    series: dict[str, Any] = {
        "keypoint": np.array([m.keypoint_m if m.has_keypoint else math.nan for _, _, m in records]),
        "depth": np.array([m.depth_m if m.has_depth else math.nan for _, _, m in records]),
    }
    for kind, es in estimates.items():
        series[kind] = online_series(es[:n]).distance_m
        if capabilities(kind).smoothed:
            series[f"{kind} (smoothed)"] = smoothed_series(es[:n], t_ns).distance_m
    t_s = (t_ns - t_ns[0]) * 1e-9
    plot_distance_and_error(outputs.plot_png, t_s, truth, series, title="C-B distance")
