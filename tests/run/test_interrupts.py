"""``dde.run.job.interrupts_win``: an interrupt during a run's block ends it in
KeyboardInterrupt, wherever Python first saw it (docs/reliability.md, "Interruption")."""

from __future__ import annotations

import gc
import signal

import pytest

from dde.run.job import interrupts_win


class _Finalized:
    """An object whose finalizer is where the interrupt lands: Python only prints an
    exception raised there ("Exception ignored in ...") and goes on."""

    def __del__(self):
        signal.raise_signal(signal.SIGINT)  # the handler runs at the next bytecode: here
        total = 0
        for i in range(1000):
            total += i


def test_an_interrupt_inside_a_finalizer_is_delivered_again_not_printed(capfd):
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts_win(stop_after=False):  # only the re-delivery can end the block
            _Finalized()
            gc.collect()
            for i in range(10_000_000):  # the rest of the block: interrupted at once
                reached.append(i) if i % 1_000_000 == 0 else None
    assert len(reached) <= 1, reached  # not the whole loop: the interrupt was not lost
    err = capfd.readouterr().err
    assert "Exception ignored" not in err and "Traceback" not in err, err


def test_the_finalizer_hook_is_the_previous_one_after_the_block():
    import sys

    before = sys.unraisablehook
    with interrupts_win():
        assert sys.unraisablehook is not before
    assert sys.unraisablehook is before
