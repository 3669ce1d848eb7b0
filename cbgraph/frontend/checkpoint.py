"""Loading ultralytics safely: its import kept off stdout, and a `.pt` checkpoint checked
before anything unpickles it.

A `.pt` file is a pickle, and ultralytics unpickles it with `weights_only=False`: any
global the pickle names is imported and may be called, so a checkpoint from elsewhere can
run code. `check_checkpoint` reads the pickle's opcodes without executing them and refuses
a file that names anything but torch and ultralytics classes, torch's tensor rebuild
functions, a few plain containers, and `getattr` on them, or that spells a dunder attribute
(`__globals__`, `__builtins__`, ... the way out of an allowed class). This is a filter
against the payloads seen in the wild, not a sandbox: a config file, which names the
weights, is as trusted as code (README, "Configuration").
"""

from __future__ import annotations

import contextlib
import importlib
import pickletools
import re
import sys
import types
import zipfile
from pathlib import Path
from typing import Any

from cbgraph.frontend.errors import InputError

__all__ = ["UnsafeCheckpointError", "check_checkpoint", "import_ultralytics"]

# Modules whose classes a YOLO checkpoint is built from.
_ALLOWED_PACKAGES = ("torch", "ultralytics", "collections", "numpy")
# The builtins a torch checkpoint uses (containers, and getattr for attribute lookups).
_ALLOWED_BUILTINS = frozenset(
    [
        "getattr",
        "set",
        "frozenset",
        "dict",
        "list",
        "tuple",
        "slice",
        "range",
        "complex",
        "bytearray",
        "bytes",
        "int",
        "float",
        "bool",
        "str",
    ]
)
_BUILTIN_MODULES = ("__builtin__", "builtins")
# Functions (not classes) a checkpoint may call: torch's and numpy's rebuild helpers.
_ALLOWED_FUNCTIONS = re.compile(
    r"^(torch\._utils\._rebuild_\w+|torch\._tensor\._rebuild_\w+|torch\.serialization\.\w+"
    r"|numpy\.(core|_core)\.multiarray\._reconstruct|numpy\.(core|_core)\.multiarray\.scalar"
    r"|_codecs\.encode)$"
)
_DUNDER = re.compile(r"^__\w+__$")
_STRING_OPS = frozenset(
    [
        "SHORT_BINUNICODE",
        "BINUNICODE",
        "BINUNICODE8",
        "UNICODE",
        "SHORT_BINSTRING",
        "BINSTRING",
        "STRING",
    ]
)


class UnsafeCheckpointError(InputError):
    """A `.pt` file that is not, or not only, an ultralytics/torch checkpoint."""


def import_ultralytics() -> types.ModuleType:
    """`import ultralytics` with whatever it prints on first use (it announces the settings
    file it creates on a fresh machine) sent to stderr, so that stdout stays the command's
    own (`cbgraph frame --json` is parsed by other programs)."""
    with contextlib.redirect_stdout(sys.stderr):
        return importlib.import_module("ultralytics")


def _globals(pickle_bytes: bytes) -> tuple[list[tuple[str, str]], set[str]]:
    """The (module, name) pairs a pickle imports and the strings it holds, read from its
    opcodes (nothing is executed). STACK_GLOBAL takes its two strings from the stack: the
    last two pushed, directly or from the memo."""
    found: list[tuple[str, str]] = []
    strings: list[str] = []
    seen: set[str] = set()
    memo: dict[int, str | None] = {}
    last: str | None = None
    for op, arg, _ in pickletools.genops(pickle_bytes):
        name = op.name
        if name in _STRING_OPS:
            last = arg if isinstance(arg, str) else bytes(arg or b"").decode("latin-1")
            strings.append(last)
            seen.add(last)
        elif name == "MEMOIZE":
            memo[len(memo)] = last
        elif name in ("BINPUT", "LONG_BINPUT", "PUT"):
            memo[_index(arg)] = last
        elif name in ("BINGET", "LONG_BINGET", "GET"):
            value = memo.get(_index(arg))
            last = value
            if value is not None:
                strings.append(value)
        elif name in ("GLOBAL", "INST"):
            module, _, attr = str(arg).partition(" ")
            found.append((module, attr))
            last = None
        elif name == "STACK_GLOBAL":
            if len(strings) < 2:
                raise UnsafeCheckpointError("STACK_GLOBAL without its two names")
            found.append((strings[-2], strings[-1]))
            last = None
        else:
            last = None
    return found, seen


def _index(arg: Any) -> int:
    """A memo index operand (PUT and GET carry it as text in protocol 0)."""
    return int(arg)


def _allowed(module: str, attr: str) -> bool:
    if module in _BUILTIN_MODULES:
        return attr in _ALLOWED_BUILTINS
    if _ALLOWED_FUNCTIONS.match(f"{module}.{attr}"):
        return True
    if module.split(".")[0] not in _ALLOWED_PACKAGES:
        return False
    try:
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        return False
    # A class is built, not called for effect; a module or a function (torch.load,
    # ultralytics' own os re-export, ...) is the way out.
    return isinstance(obj, type)


def check_checkpoint(path: Path) -> None:
    """Refuse `path` (a `.pt` file) unless it is a torch zip checkpoint whose pickle names
    only allowed globals and at least one ultralytics class.

    Raises:
        UnsafeCheckpointError: naming the file and the first offending global.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            pickles = [n for n in archive.namelist() if n.endswith("data.pkl")]
            if not pickles:
                raise UnsafeCheckpointError(
                    f"pose weights {path}: not a torch checkpoint (no data.pkl in the archive)"
                )
            data = archive.read(pickles[0])
    except zipfile.BadZipFile:
        raise UnsafeCheckpointError(
            f"pose weights {path}: not an ultralytics checkpoint (not a torch zip archive)"
        ) from None
    except OSError as exc:
        raise UnsafeCheckpointError(f"pose weights {path}: cannot read: {exc}") from exc
    try:
        found, strings = _globals(data)
    except (ValueError, IndexError) as exc:  # pickletools on a broken stream
        raise UnsafeCheckpointError(f"pose weights {path}: corrupt pickle: {exc}") from exc
    import_ultralytics()  # `_allowed` imports its modules: keep its first-use notice off stdout
    for module, attr in found:
        if not _allowed(module, attr):
            raise UnsafeCheckpointError(
                f"pose weights {path}: refused, the checkpoint imports {module}.{attr}, which "
                "no ultralytics checkpoint needs (it could run code when unpickled)"
            )
    dunders = sorted(s for s in strings if _DUNDER.match(s) and s not in _BUILTIN_MODULES)
    if dunders:
        raise UnsafeCheckpointError(
            f"pose weights {path}: refused, the checkpoint names {dunders[0]}, an attribute "
            "no ultralytics checkpoint uses (a way to reach code from an allowed class)"
        )
    if not any(module.startswith("ultralytics.") for module, _ in found):
        raise UnsafeCheckpointError(
            f"pose weights {path}: not an ultralytics checkpoint (it holds no ultralytics model)"
        )
