"""Writing a benchmark's Markdown report: the one way every `bench/` script ends."""

from __future__ import annotations

from pathlib import Path


def write_report(lines: list[str], out: Path) -> Path:
    """Write `lines` (joined by newlines) to `out`, making its folder; print them and the
    path. Returns `out`."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    print(f"wrote {out}")
    return out
