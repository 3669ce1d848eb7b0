"""JSON as strict parsers read it: a NaN or an infinity (a value that does not exist, such
as an RMSE over no frames) is written as null, never as the bare `NaN` of Python's json."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cbgraph.io.atomic import write_text_atomic

__all__ = ["json_text", "strict_json", "write_json"]


def strict_json(value: Any) -> Any:
    """`value` with every non-finite float replaced by None, recursively (mappings, lists,
    tuples; numpy scalars through `float`/`int`); other objects as `str`."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    if hasattr(value, "item"):  # a numpy scalar
        return strict_json(value.item())
    if isinstance(value, Path):
        return str(value)
    return str(value)


def json_text(value: Any) -> str:
    """`value` as indented strict JSON (`strict_json`), with a final newline."""
    return json.dumps(strict_json(value), indent=2, allow_nan=False) + "\n"


def write_json(path: Path | str, value: Any) -> None:
    """`value` written to `path` as strict JSON, whole or not at all."""
    write_text_atomic(path, json_text(value))
