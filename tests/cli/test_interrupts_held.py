"""`interrupts_held`: a SIGINT or SIGTERM inside the block is raised when it ends, so that
one frame's rows reach every output file or none do (`cbgraph.pipeline.offline`)."""

from __future__ import annotations

import signal

import pytest

from cbgraph.errors import Interrupted, deliver_interrupt, interrupts_held


def test_outside_a_block_the_interrupt_is_raised_at_once() -> None:
    with pytest.raises(Interrupted) as raised:
        deliver_interrupt(signal.SIGTERM)
    assert raised.value.signum == signal.SIGTERM


def test_inside_a_block_it_waits_for_the_outermost_end() -> None:
    written = []
    with pytest.raises(Interrupted) as raised:
        with interrupts_held():
            written.append("frames.csv")
            with interrupts_held():
                deliver_interrupt(signal.SIGTERM)
                written.append("estimates.csv")
            written.append("bag")  # the inner block's end does not raise
        written.append("never")
    assert raised.value.signum == signal.SIGTERM
    assert written == ["frames.csv", "estimates.csv", "bag"]
    # Delivered once: the next block runs through.
    with interrupts_held():
        written.append("next")
    assert written[-1] == "next"
