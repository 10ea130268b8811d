"""What the fuzz suites share: a deadline for calls that might hang."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from types import FrameType


class Deadline(BaseException):
    """Raised by the alarm: not an Exception, so neither a reader nor the CLI's
    funnel can swallow it."""


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Fail a call that runs longer than ``seconds`` (a hang is a failure too)."""

    def _alarm(signum: int, frame: FrameType | None) -> None:
        raise Deadline(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
