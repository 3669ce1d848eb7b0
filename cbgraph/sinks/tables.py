"""The paper's table (Tables I-III): one row per method, |mean error|, RMSE and standard
deviation against ground truth in cm, and how many frames had a value. The one formatter
of it: `cbgraph run` (table.md, table.csv, summary.json), `cbgraph demo` and
`bench/accuracy.py` all write it here."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cbgraph.io.csv_files import float_cell
from cbgraph.metrics import ErrorStats

__all__ = ["TableRow", "paper_table", "write_table_csv"]

HEADER = ("method", "abs(mean) [cm]", "RMSE [cm]", "std [cm]", "frames with a value")
CSV_HEADER = ("name", "abs_mean_cm", "rmse_cm", "std_cm", "n", "frames")


@dataclass(frozen=True)
class TableRow:
    """One row: errors (estimate - truth) in cm over `n` of `frames` frames."""

    name: str
    abs_mean_cm: float
    rmse_cm: float
    std_cm: float
    n: int
    frames: int

    @staticmethod
    def of(name: str, stats: ErrorStats) -> TableRow:
        a, r, d = stats.cm()
        return TableRow(name, a, r, d, stats.n, stats.frames)

    def cells(self) -> tuple[str, ...]:
        share = f" ({100.0 * self.n / self.frames:.1f}%)" if self.frames else ""
        return (
            self.name,
            f"{self.abs_mean_cm:.2f}",
            f"{self.rmse_cm:.2f}",
            f"{self.std_cm:.2f}",
            f"{self.n}/{self.frames}{share}",
        )


def paper_table(rows: Sequence[TableRow], *, markdown: bool = True) -> str:
    """The table as Markdown, or as aligned plain text for a terminal."""
    body = [r.cells() for r in rows]
    if markdown:
        lines = ["| " + " | ".join(HEADER) + " |"]
        lines.append("|" + "|".join(["---"] + ["---:"] * (len(HEADER) - 1)) + "|")
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines)
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(HEADER)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        )

    return "\n".join([line(HEADER), *(line(r) for r in body)])


def write_table_csv(path: Path, rows: Sequence[TableRow]) -> None:
    """The table as CSV (`CSV_HEADER`; cm, empty where a value does not exist)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(CSV_HEADER)
        for r in rows:
            w.writerow(
                [
                    r.name,
                    float_cell(r.abs_mean_cm),
                    float_cell(r.rmse_cm),
                    float_cell(r.std_cm),
                    r.n,
                    r.frames,
                ]
            )
