"""A one-line progress display for long solves, fed by the refinement loop's log.

The loops log each plan and refinement failure on ``coast_z3.refine`` (``-v`` prints them).
Without ``-v``, :class:`ProgressLine` turns the same records into one status line on a
terminal's stderr, rewritten in place, once a solve has run for ``after_s`` seconds: a user
sees that COAST is working, not hanging, and nothing is printed for quick runs, into pipes or
into files.
"""

from __future__ import annotations

import logging
import sys
import time
from typing import TextIO


class ProgressLine(logging.Handler):
    """Counts plans and refinement failures from the loop's records; shows them in place."""

    def __init__(self, stream: TextIO | None = None, after_s: float = 2.0) -> None:
        super().__init__(level=logging.INFO)
        self.stream = sys.stderr if stream is None else stream
        self.after_s = after_s
        self.start = time.monotonic()
        self.plans = 0
        self.failures = 0
        self.shown = False
        self.saved: tuple[int, bool] = (logging.NOTSET, True)

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if message.startswith(("plan ", "set of ")):
            self.plans += 1
        elif message.startswith("refinement failure "):
            self.failures += 1
        elif message.startswith("finished: "):
            self.end_line()  # the result is printed next
            return
        else:
            return
        elapsed = time.monotonic() - self.start
        if elapsed < self.after_s:
            return
        self.stream.write(f"\rsolving: {self.plans} plan(s), {self.failures} refinement "
                          f"failure(s), {elapsed:.0f} s ")
        self.stream.flush()
        self.shown = True

    def end_line(self) -> None:
        if self.shown:  # leave the terminal on a fresh line for what follows
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False

    def close(self) -> None:
        self.end_line()
        super().close()


def attach(stream: TextIO | None = None) -> ProgressLine | None:
    """A progress line on ``coast_z3.refine`` when ``stream`` (stderr) is a terminal; call
    :func:`detach` with it when the command ends."""
    stream = sys.stderr if stream is None else stream
    if not getattr(stream, "isatty", lambda: False)():
        return None
    handler = ProgressLine(stream)
    logger = logging.getLogger("coast_z3.refine")
    handler.saved = (logger.level, logger.propagate)
    logger.addHandler(handler)
    if logger.getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)
        logger.propagate = False  # the records feed the line only; -v is not on
    return handler


def detach(handler: ProgressLine | None) -> None:
    """Undo :func:`attach`: the logger as it was, the line ended."""
    if handler is None:
        return
    logger = logging.getLogger("coast_z3.refine")
    logger.removeHandler(handler)
    logger.setLevel(handler.saved[0])
    logger.propagate = handler.saved[1]
    handler.close()
