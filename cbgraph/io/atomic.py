"""Files written whole or not at all: a temporary file beside the target, renamed into
place only when every byte is written, so that a crash or a kill never leaves a truncated
file that still parses, nor takes the previous file with it."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["atomic_text", "refuse_overwriting_input", "write_text_atomic"]


@contextlib.contextmanager
def atomic_text(path: Path | str) -> Iterator[IO[str]]:
    """A text handle whose contents replace `path` when the block ends without an error;
    after an error (or a signal that raises) `path` is as it was and nothing is left."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent)
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: Path | str, text: str) -> None:
    """`text` written to `path` whole or not at all (see `atomic_text`)."""
    with atomic_text(path) as handle:
        handle.write(text)


def refuse_overwriting_input(output: Path | str, *inputs: Path | str) -> None:
    """Raise `InputError` when `output` is one of `inputs` (the same file, by any path)."""
    from cbgraph.errors import InputError

    out = Path(output)
    for given in inputs:
        src = Path(given)
        same = out.resolve() == src.resolve()
        if not same and out.exists() and src.exists():
            same = os.path.samefile(out, src)
        if same:
            raise InputError(f"{output}: the output is the input {given}; choose another file")
