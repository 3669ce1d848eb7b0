"""The reference of every config key, generated from the dataclasses themselves.

`python -m cbgraph.config.reference > docs/config.md` rewrites it; a test checks that the
committed file is current, so the reference cannot drift from the code.
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from collections.abc import Iterator
from typing import Any

from estimators.bounds import bounds_of

__all__ = ["reference_markdown"]


def _type_name(hint: Any) -> str:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is typing.Literal:
        return " \\| ".join(repr(a) for a in args)
    if origin is not None and args:
        inner = ", ".join(_type_name(a) for a in args if a is not Ellipsis)
        if str(origin).endswith("UnionType'>") or origin is typing.Union:
            return " or ".join(_type_name(a) for a in args)
        name = getattr(origin, "__name__", str(origin))
        return f"{name}[{inner}{', ...' if Ellipsis in args else ''}]"
    if hint is type(None):
        return "null"
    return getattr(hint, "__name__", str(hint))


def _format(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    if isinstance(value, tuple):
        return "[" + ", ".join(_format(v) for v in value) + "]"
    return f"`{value}`"


def _range(field: dataclasses.Field[Any]) -> str:
    bounds = bounds_of(field)
    return "" if bounds is None else f"`{bounds}`"


def _sections(
    instance: Any, prefix: str
) -> Iterator[tuple[str, type, list[tuple[str, str, str, str]]]]:
    """Walk a default instance, so that defaults set by a parent's factory are the ones shown."""
    cls = type(instance)
    hints = typing.get_type_hints(cls)
    rows: list[tuple[str, str, str, str]] = []
    nested: list[tuple[str, Any]] = []
    for f in dataclasses.fields(cls):
        if f.name == "source_file":
            continue
        value = getattr(instance, f.name)
        key = f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            nested.append((key, value))
        else:
            rows.append((key, _type_name(hints[f.name]), _format(value), _range(f)))
    if prefix:
        yield prefix, cls, rows
    for key, sub in nested:
        yield from _sections(sub, key)


def reference_markdown() -> str:
    """The Markdown reference of every key of `cbgraph.config.Config`."""
    from cbgraph.config import Config

    out = [
        "# Configuration reference",
        "",
        "Every key of the YAML config, its type and its default, generated from the frozen",
        "dataclasses that hold it (`python -m cbgraph.config.reference > docs/config.md`).",
        "A file gives only what differs from the file it builds on; an unknown key, a wrong",
        "type, a value out of its choices or a number outside its range fails at load with the",
        "file and the key named. A range `[a, b]` includes its ends, `(a, b)` excludes them;",
        "NaN is in no range, and infinity only where the range names it.",
        "Shipped files: `data/configs/default.yaml` (the smoother), `paper.yaml` (the paper's",
        "EKF and gate), `jetson.yaml` (TensorRT on the Jetson); every command's `--config`",
        "takes a file or a shipped name (`--config paper`).",
        "",
        "## `extends`",
        "",
        "What the file builds on: a shipped config by name (`default`, `paper`, `jetson`) or a",
        "path, relative to the file. Without the key a file builds on the shipped",
        "`default.yaml`; `extends: null` builds on the code's own defaults (the values in the",
        "tables below), as `default.yaml` itself does. Mappings merge key by key, the file's",
        "own value winning; a list or a value replaces the one below it.",
        "",
        "The tables give each key's code default, which `default.yaml` may change.",
        "",
    ]
    for key, cls, rows in _sections(Config(), ""):
        out.append(f"## `{key}`")
        out.append("")
        doc = inspect.cleandoc(cls.__doc__ or "")
        if doc and not doc.startswith(cls.__name__ + "("):
            out.append(doc)
            out.append("")
        if rows:
            out.append("| key | type | default | range |")
            out.append("|---|---|---|---|")
            out += [f"| `{k}` | {t} | {d} | {r} |" for k, t, d, r in rows]
            out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(reference_markdown(), end="")
