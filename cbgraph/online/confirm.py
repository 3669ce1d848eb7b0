"""The operator's confirmation of a captured target in `cbgraph online`: a console prompt.

When the front end captures a target without a reference image (`frontend.identity.confirm:
operator`), the console prints a prompt once; a line `y` (or `yes`) confirms it, `n` (or
`no`) rejects it (the front end then captures someone else and asks again). Answers are
read on a thread of their own from any text stream (the terminal's stdin, a pipe) and
passed to the front end, which applies them on its next frame. Until the target is
confirmed the loop's outputs say `identity: unconfirmed` and the controller holds.
"""

from __future__ import annotations

import sys
import threading
from typing import IO, Any

from cbgraph.pipeline.records import LoopOutput

__all__ = ["ConsoleConfirmation"]

YES = ("y", "yes")
NO = ("n", "no")


class ConsoleConfirmation:
    """Reads the operator's answers from `stream` and passes them to `front_end`
    (`request_confirmation`); as a sink of the frame loop it prompts when a target waits.

    Attributes:
        answers: the answers passed on, in order (True: confirmed).
        answered: set each time an answer was passed on.
    """

    def __init__(
        self, front_end: Any, stream: IO[str] | None = None, out: IO[str] | None = None
    ) -> None:
        self.front_end = front_end
        self.stream = stream if stream is not None else sys.stdin
        self.out = out if out is not None else sys.stdout
        self.answers: list[bool] = []
        self.answered = threading.Event()
        self._prompted = False
        self._thread = threading.Thread(target=self._read, name="cbgraph-confirm", daemon=True)
        self._thread.start()

    def answer(self, line: str) -> bool | None:
        """One typed line: True (confirm), False (reject) or None (not an answer; ignored)."""
        word = line.strip().lower()
        if word in YES:
            return True
        if word in NO:
            return False
        return None

    def _read(self) -> None:
        try:
            for line in self.stream:
                self._take(line)
        except (OSError, ValueError) as exc:  # no console to read (closed, captured)
            print(f"no operator console ({exc}); use --confirm auto", file=self.out, flush=True)

    def _take(self, line: str) -> None:
        value = self.answer(line)
        if value is None:
            if line.strip():
                print(f"answer y or n (got {line.strip()!r})", file=self.out, flush=True)
            return
        self.front_end.request_confirmation(value)
        self.answers.append(value)
        self._prompted = False
        self.answered.set()

    def __call__(self, output: LoopOutput) -> None:
        """The loop's sink: prompt once per captured target."""
        if output.awaiting_confirmation and not self._prompted:
            self._prompted = True
            track = output.measurement.track_id if output.measurement is not None else None
            print(
                f"target captured (track {track}): is this the person to follow? [y/n]",
                file=self.out,
                flush=True,
            )
